"""
Sectional loads of the elastic barge: residuals, moments, convergence.

Sectional loads of the elastic barge: end-load residuals per formulation, old vs new midship
moments, and their convergence with the number of flexible modes and with the mesh.

    /work/venv/bin/python bench/sectional_convergence.py --out /tmp/sections

Runs coarse precomputes (0.2-2.4 rad/s every 0.2, headings every 30 deg): 5 m panels with 1 to 4
bending modes per plane, and 2.5 m panels with the case's 2 + 2 + 1 (about a minute on 2 cores).
Prints, at midship, the peak over frequency of |VBM| (heading 0) and |HBM| (120, 150 deg) by force
summation, with the modal (EI w'') value's difference, for the new and old formulations.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from floating_body_node.analysis.sectional_plot import formulation_database  # noqa: E402
from floating_body_node.core.conventions import RIGID_DOF_NAMES  # noqa: E402
from floating_body_node.core.database import load_database  # noqa: E402
from floating_body_node.core.frequency_domain import rao  # noqa: E402
from floating_body_node.core.sectional import sectional_loads  # noqa: E402
from floating_body_node.precompute.run import precompute  # noqa: E402

SECTIONS = [-50.0, -25.0, 0.0, 25.0, 50.0]


def run(out: Path, panel: float, n_bending: int, n_torsion: int) -> Path:
    path = out / f"elastic_p{panel:g}_b{n_bending}_t{n_torsion}.npz"
    if path.exists():
        return path
    data = yaml.safe_load((ROOT / "config" / "elastic_barge.yaml").read_text())
    data["structure"]["n_modes"] = {"vertical": n_bending, "horizontal": n_bending, "torsion": n_torsion}
    case_file = out / f"{path.stem}.yaml"
    case_file.write_text(yaml.safe_dump(data))
    precompute(case_file, path, panel_size=panel, omega_min=0.2, omega_max=2.4, omega_step=0.2,
               heading_step_deg=30.0, quiet=True)
    return path


def residuals(db) -> str:
    """Largest bow load over frequencies and headings 0/120/150, relative to the largest part."""
    out = []
    for variant in ("new", "old", "divergence", "rigid"):
        model = formulation_database(db, "new" if variant == "rigid" else variant)
        if variant == "rigid":
            model = model.subset(list(RIGID_DOF_NAMES))
        worst = 0.0
        for heading in (0.0, 120.0, 150.0):
            xi = rao(model, model.omega, heading)
            loads = sectional_loads(model, model.omega, heading, xi, SECTIONS)
            parts = np.abs(np.stack([loads.inertia, loads.restoring, loads.radiation, loads.wave]))
            force, moment = parts[..., :2].max(), parts[..., 2:].max()
            bow = np.abs(loads.total[:, -1])
            worst = max(worst, bow[:, :2].max() / force, bow[:, 2:].max() / moment)
        out.append(f"{variant} {worst:.1e}")
    return ", ".join(out)


def midship(db, formulation: str) -> list[str]:
    model = formulation_database(db, formulation)
    cells = []
    for heading, q, label in ((0.0, 3, "VBM 0"), (120.0, 4, "HBM 120"), (150.0, 4, "HBM 150")):
        xi = rao(model, model.omega, heading)
        loads = sectional_loads(model, model.omega, heading, xi, [0.0])
        fs, modal = loads.total[:, 0, q], loads.modal[:, 0, q]
        k = int(np.argmax(np.abs(fs)))
        cells.append(f"{label}: {np.abs(fs).max() / 1e6:6.2f} MN m at {model.omega[k]:.1f} "
                     f"(modal {np.abs(modal).max() / 1e6:6.2f}; |fs-modal| {np.abs(fs - modal).max() / 1e6:5.2f}; "
                     f"at 0.2 rad/s {np.abs(fs[0]) / 1e6:5.2f})")
    return cells


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/sectional_convergence"))
    args = parser.parse_args()
    logging.getLogger("capytaine").setLevel(logging.ERROR)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = [(5.0, n, 1) for n in (1, 2, 3, 4)] + [(5.0, 4, 2), (2.5, 2, 1)]
    for panel, n_b, n_t in runs:
        db = load_database(run(args.out, panel, n_b, n_t))
        print(f"panel {panel:g} m, {n_b} + {n_b} bending, {n_t} torsion modes")
        print(f"  bow residual (max |load| / max |part|): {residuals(db)}")
        for formulation in ("new", "old"):
            for cell in midship(db, formulation):
                print(f"  {formulation}  {cell}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
