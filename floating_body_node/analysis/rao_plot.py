"""
The paper's Figure 4 for our barge: sway and roll in waves, with and without the pendulum.

The generalized-mode route (the database's 8 x 8 ``[M]``, ``[C]``) and the old
two-body route (:mod:`..core.multibody`, the same hydrodynamics) are overlaid.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Mapping

import numpy as np

from ..core.conventions import RIGID_DOF_NAMES
from ..core.database import HydroDatabase
from ..core.frequency_domain import rao


def two_body_database(db: HydroDatabase) -> HydroDatabase:
    """Return the database with ``[M]``, ``[C]`` replaced by the two-body (old route) derivation of the same case."""
    from ..core.multibody import TwoBodyCraneBarge, two_body_matrices

    meta = db.metadata
    case = TwoBodyCraneBarge(
        length=float(meta["case_hull_length"]), beam=float(meta["case_hull_beam"]),
        draft=float(meta["case_hull_draft"]), total_mass=float(meta["case_total_mass"]),
        centre_of_gravity=tuple(meta["case_centre_of_gravity"]),
        radii_of_gyration=tuple(meta["case_radii_of_gyration"]),
        payload_mass=float(meta["case_payload_mass"]), crane_tip=tuple(meta["case_crane_tip"]),
        wire_length=float(meta["case_wire_length"]), rho=db.rho, g=db.g)
    mass, stiffness = two_body_matrices(case)
    other = db.subset(db.dof_names)
    other.mass, other.stiffness = mass, stiffness
    return other


def pendulum_rao_figure(db: HydroDatabase, omega: np.ndarray, heading_deg: float,
                        extra_damping: Mapping[str, float] | None, output: str | Path,
                        station_keeping: Mapping[str, float] | None = None) -> None:
    """
    Write the sway and roll RAO figure (payload free, payload fixed; new and old routes) to ``output``.

    ``extra_damping`` and ``station_keeping`` are ``{mode: value}`` [N s/m, N m s/rad; N/m, N m/rad].
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    extra = dict(extra_damping or {})
    keeping = dict(station_keeping or {})
    rigid = db.subset(list(RIGID_DOF_NAMES))
    # the lightly damped pendulum peaks are narrower than the table's step: draw the lines finely
    dense = np.linspace(omega[0], omega[-1], 10 * len(omega) + 1)
    free_new = rao(db, dense, heading_deg, extra, keeping)
    free_old = rao(two_body_database(db), omega, heading_deg, extra, keeping)
    fixed = rao(rigid, dense, heading_deg, {k: v for k, v in extra.items() if k in RIGID_DOF_NAMES},
                {k: v for k, v in keeping.items() if k in RIGID_DOF_NAMES})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for ax, name, scale, unit in ((axes[0], "sway", 1.0, "m/m"), (axes[1], "roll", np.degrees(1.0), "deg/m")):
        k = db.index(name)
        ax.plot(dense, scale * np.abs(fixed[:, k]), color="0.45", lw=1.6, label="payload fixed (6 modes)")
        ax.plot(dense, scale * np.abs(free_new[:, k]), color="C0", lw=2.0,
                label="pendulum, generalized modes (new)")
        ax.plot(omega, scale * np.abs(free_old[:, k]), color="C3", lw=0, marker="o", ms=3.0,
                label="pendulum, two-body route (old)")
        ax.set_xlabel("wave frequency ω [rad/s]")
        ax.set_ylabel(f"|{name}| [{unit}]")
        ax.set_title(f"{name.capitalize()}, heading {heading_deg:g}°")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(omega[0], omega[-1])
        ax.set_ylim(bottom=0)
    axes[0].legend(loc="upper right", fontsize=8.5)

    def listed(values: Mapping[str, float], digits: int, translation: str, rotation: str) -> str:
        # one entry per mode, wrapped between entries only (no-break spaces within them)
        units = {"surge": translation, "sway": translation, "heave": translation}
        return ", ".join(f"{k} {v:.{digits}g} {units.get(k, rotation)}".replace(" ", "\u00a0")
                         for k, v in values.items())

    lines = ["extra linear damping: " + (listed(extra, 2, "N s/m", "N m s/rad") or "none")]
    if keeping:
        lines.append("station keeping: " + listed(keeping, 3, "N/m", "N m/rad"))
    fig.suptitle("Crane barge with hanging payload: RAOs per metre of wave amplitude\n"
                 + "\n".join(textwrap.fill(line, 130) for line in lines), fontsize=10)
    fig.savefig(output, dpi=130)
    plt.close(fig)
