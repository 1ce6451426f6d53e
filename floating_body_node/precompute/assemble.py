"""Assemble the database: generalized matrices of the case plus the BEM coefficients of the rigid modes."""

from __future__ import annotations

import numpy as np

from .. import __version__
from ..core.case import Case
from ..core.conventions import N_RIGID
from ..core.database import HydroDatabase
from ..core.generalized import Formulation, case_matrices
from .bem import BemResult


def build_database(case: Case, bem: BemResult, formulation: Formulation = "new") -> HydroDatabase:
    """The database of ``case``: ``[M]``, ``[C]`` of all modes, ``A``, ``B``, ``F`` on the rigid ones.

    The generalized modes (the pendulum) have no wetted surface, so their rows
    and columns of ``A``, ``B`` and ``F`` are zero, as in the paper.
    """
    names, mass, stiffness = case_matrices(case, formulation)
    n, n_om, n_hd = len(names), len(bem.omega), len(bem.heading_deg)
    added_mass = np.zeros((n_om, n, n))
    damping = np.zeros((n_om, n, n))
    added_mass_inf = np.zeros((n, n))
    excitation = np.zeros((n_om, n_hd, n), dtype=complex)
    froude_krylov = np.zeros((n_om, n_hd, n), dtype=complex)
    r = slice(0, N_RIGID)
    added_mass[:, r, r] = bem.added_mass
    damping[:, r, r] = bem.radiation_damping
    added_mass_inf[r, r] = bem.added_mass_inf
    excitation[..., r] = bem.excitation
    froude_krylov[..., r] = bem.froude_krylov
    metadata = {**case.metadata(), **bem.metadata(), "restoring_formulation": formulation,
                "created_by": f"floating_body_node {__version__}"}
    return HydroDatabase(names, bem.omega, bem.heading_deg, mass, stiffness, added_mass, damping,
                         added_mass_inf, excitation, case.rho, case.g, case.water_depth,
                         wetted_dof=np.arange(n) < N_RIGID, froude_krylov=froude_krylov,
                         metadata=metadata, source=f"<precompute of {case.name}>")


def bem_from_database(db: HydroDatabase) -> BemResult:
    """Recover the rigid-mode BEM coefficients of an existing database (to re-use them for a new mass)."""
    r = slice(0, N_RIGID)
    meta = db.metadata

    def get(key, default):
        return meta[key].item() if key in meta else default

    fk = db.froude_krylov if db.froude_krylov is not None else np.zeros_like(db.excitation)
    return BemResult(db.omega, db.heading_deg, db.added_mass[:, r, r], db.radiation_damping[:, r, r],
                     db.added_mass_inf[r, r], db.excitation[..., r], fk[..., r],
                     int(get("bem_n_hull_panels", 0)), int(get("bem_n_lid_panels", 0)),
                     float(get("bem_panel_size", np.nan)), float(get("bem_lid_depth", np.nan)),
                     float(get("bem_lid_inset", np.nan)), str(get("capytaine_version", "unknown")),
                     float(get("bem_wall_time_s", 0.0)), 0.0)
