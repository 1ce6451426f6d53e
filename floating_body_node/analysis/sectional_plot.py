"""
The paper's Figure 2 for our barge: the horizontal bending moment at midship in oblique waves.

Three curves per heading, from one database (the hydrodynamics do not depend on
the restoring): the rigid barge (its 6 modes, the loads by force summation), and
the elastic barge with the restoring of eqs. (17)-(18) without their second
terms (old) and with them (new), the same formulation in the global restoring
and in the sectional one (:mod:`..core.sectional`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..core.conventions import RIGID_DOF_NAMES
from ..core.database import HydroDatabase
from ..core.frequency_domain import rao
from ..core.generalized import case_matrix_parts
from ..core.modes import case_modes
from ..core.sectional import LOAD_NAMES, case_from_flexible_database, section_matrices, sectional_loads


def formulation_database(db: HydroDatabase, formulation: str) -> HydroDatabase:
    """Return the database with its stiffness recomputed in ``formulation`` (``C^hs + C^g + K``)."""
    case = case_from_flexible_database(db)
    parts = case_matrix_parts(case, formulation)
    if parts.names != list(db.dof_names):
        raise ValueError(f"{db.source}: its modes are not the case's")
    other = db.subset(db.dof_names)
    other.stiffness = parts.stiffness
    other.metadata = {**other.metadata, "restoring_formulation": formulation}
    return other


def midship_load_variants(db: HydroDatabase, omega: np.ndarray, heading_deg: float, load: str,
                          extra_damping: Mapping[str, float] | None = None, x_section: float = 0.0,
                          station_keeping: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
    """
    Complex load ``load`` at ``x_section`` (n_omega,) for the rigid, elastic old and elastic new barge.

    ``extra_damping`` and ``station_keeping`` are ``{mode: value}`` [N s/m, N m s/rad; N/m, N m/rad];
    the rigid barge keeps those of its rigid modes.
    """
    q = LOAD_NAMES.index(load)
    extra = dict(extra_damping or {})
    keeping = dict(station_keeping or {})
    out = {}
    rigid = formulation_database(db, "new").subset(list(RIGID_DOF_NAMES))
    case = case_from_flexible_database(db)
    rigid_modes = [m for m in case_modes(case) if m.is_rigid]
    mats = section_matrices(case, [x_section], "new", modes=rigid_modes)
    xi = rao(rigid, omega, heading_deg, {k: v for k, v in extra.items() if k in RIGID_DOF_NAMES},
             {k: v for k, v in keeping.items() if k in RIGID_DOF_NAMES})
    out["rigid"] = sectional_loads(rigid, omega, heading_deg, xi, [x_section], mats).total[:, 0, q]
    for formulation in ("old", "new"):
        flex = formulation_database(db, formulation)
        xi = rao(flex, omega, heading_deg, extra, keeping)
        out[f"elastic {formulation}"] = sectional_loads(flex, omega, heading_deg, xi, [x_section]).total[:, 0, q]
    return out


def horizontal_bending_figure(db: HydroDatabase, omega: np.ndarray, headings_deg: Sequence[float] | None,
                              output: str | Path, extra_damping: Mapping[str, float] | None = None,
                              station_keeping: Mapping[str, float] | None = None) -> None:
    """
    Write the Figure 2-like plot (|M_z| at midship per metre of wave amplitude) to ``output``.

    The curves are drawn at the database's frequencies within the range of ``omega``:
    between them the linear interpolation of the complex wave loads, whose phase turns
    quickly along a 100 m hull in short waves, would draw false dips.  ``extra_damping``
    and ``station_keeping``: as in :func:`midship_load_variants`.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    headings = list(headings_deg or (120.0, 150.0))
    omega = np.asarray(omega, dtype=float)
    grid = db.omega[(db.omega >= omega.min() - 1e-9) & (db.omega <= omega.max() + 1e-9)]
    omega = grid if len(grid) >= 2 else omega
    fig, axes = plt.subplots(1, len(headings), figsize=(5.5 * len(headings), 4.2), constrained_layout=True,
                             squeeze=False)
    styles = {"rigid": dict(color="0.45", lw=1.6), "elastic old": dict(color="C3", lw=1.6, ls="--"),
              "elastic new": dict(color="C0", lw=2.0)}
    for ax, heading in zip(axes[0], headings):
        for label, values in midship_load_variants(db, omega, heading, "horizontal_bending_moment",
                                                   extra_damping, station_keeping=station_keeping).items():
            ax.plot(omega, np.abs(values) / 1e6, label=label, marker="o", ms=2.5, **styles[label])
        ax.set_xlabel("wave frequency ω [rad/s]")
        ax.set_ylabel("|M_z| at midship [MN m/m]")
        ax.set_title(f"heading {heading:g}°")
        ax.grid(True, alpha=0.3)
        ax.set_ylim(bottom=0)
    axes[0][0].legend(fontsize=8.5)
    fig.suptitle("Elastic barge: horizontal bending moment at midship by force summation "
                 "(old / new: hydrostatic restoring without / with the second terms of eqs. (17)-(18))",
                 fontsize=9.5)
    fig.savefig(output, dpi=130)
    plt.close(fig)
