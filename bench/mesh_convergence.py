"""
Mesh convergence of the BEM coefficients at the roll and heave resonances.

Runs the precompute's BEM (Capytaine) for the reference case at a few
frequencies for several panel sizes and prints A, B and |F| (beam seas) of
heave, roll and sway, and the relative difference to the finest mesh.

    .venv/bin/python bench/mesh_convergence.py                       # 2.5, 1.25 (bundled), 0.833 m
    .venv/bin/python bench/mesh_convergence.py --panel-sizes 2.5 1.25 --cache out/mesh

The finest run takes about 6 minutes and 5 GB on 2 cores.  Results are cached
as ``.npz`` files in ``--cache`` (re-used when present; a cached run over more
frequencies, such as a full precompute's, serves too).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from floating_body_node.core.case import load_case  # noqa: E402
from floating_body_node.precompute.bem import BemResult, run_bem  # noqa: E402

#: gamma-roll (0.52), payload-fixed roll (0.68), heave (0.78), roll with the payload free (0.84) [rad/s]
RESONANCES = (0.52, 0.68, 0.78, 0.84)


def bem_at(case, panel_size: float, omega, cache: Path) -> BemResult:
    path = cache / f"bem_{panel_size:g}.npz"
    if path.is_file():
        raw = np.load(path)
        result = BemResult(**{k: (raw[k].item() if raw[k].ndim == 0 else raw[k]) for k in raw.files})
        pick = [int(np.argmin(np.abs(result.omega - w))) for w in omega]
        if np.allclose(result.omega[pick], omega) and np.isclose(result.lid_depth, case.bem.lid_depth):
            return dataclasses.replace(result, omega=result.omega[pick], added_mass=result.added_mass[pick],
                                       radiation_damping=result.radiation_damping[pick],
                                       excitation=result.excitation[pick], froude_krylov=result.froude_krylov[pick])
    settings = dataclasses.replace(case.bem, panel_size=panel_size, lid_inset=panel_size / 2)
    result = run_bem(case.hull, case.centre_of_gravity, settings, rho=case.rho, g=case.g, omega=omega)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, **dataclasses.asdict(result))
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--panel-sizes", type=float, nargs="+", default=[2.5, 1.25, 0.8333])
    parser.add_argument("--cache", type=Path, default=ROOT / "out" / "mesh_convergence")
    args = parser.parse_args(argv)
    case = load_case(ROOT / "config" / "crane_barge.yaml")
    omega = np.array(RESONANCES)
    runs = [bem_at(case, ps, omega, args.cache) for ps in sorted(args.panel_sizes, reverse=True)]
    finest = runs[-1]
    i90 = int(np.argmin(np.abs(finest.heading_deg - 90.0)))
    sizes = ", ".join(f"{r.panel_size:g} ({r.n_hull_panels} hull + {r.n_lid_panels} lid)" for r in runs)
    print(f"panel sizes [m]: {sizes}")
    for name, i in (("heave", 2), ("roll", 3), ("sway", 1)):
        for label, get in (("A", lambda r, k: r.added_mass[k, i, i]), ("B", lambda r, k: r.radiation_damping[k, i, i]),
                           ("|F| 90deg", lambda r, k: abs(r.excitation[k, i90, i]))):
            for k, w in enumerate(omega):
                ref = get(finest, k)
                cells = "  ".join(f"{get(r, k):12.5g} ({100 * (get(r, k) / ref - 1):+6.2f}%)" for r in runs)
                print(f"{name:6s} {label:9s} w={w:4.2f}  {cells}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
