"""Assemble the database: generalized matrices of the case plus the BEM coefficients of its wetted modes."""

from __future__ import annotations

import numpy as np

from .. import __version__
from ..core.case import Case
from ..core.database import HydroDatabase
from ..core.errors import CaseError
from ..core.generalized import Formulation, case_matrix_parts
from .bem import BemResult


def build_database(case: Case, bem: BemResult, formulation: Formulation = "new") -> HydroDatabase:
    """
    Assemble the database of ``case``: ``[M]``, ``[C] + [K]`` of all modes, ``A``, ``B``, ``F`` on the wetted ones.

    The wetted modes are the BEM's (rigid, and the flexible hull modes); the
    pendulum has no wetted surface, so its rows and columns of ``A``, ``B``
    and ``F`` are zero, as in the paper.  ``stiffness`` is the total
    ``C^hs + C^g + K``; the structural ``K`` alone is also stored, as
    ``structural_stiffness``.
    """
    parts = case_matrix_parts(case, formulation)
    names, mass, stiffness = parts.names, parts.mass, parts.stiffness
    missing = [d for d in bem.dof_names if d not in names]
    if missing:
        raise CaseError(f"the BEM data has modes {missing} that {case.name} does not have")
    wet = [names.index(d) for d in bem.dof_names]
    n, n_om, n_hd = len(names), len(bem.omega), len(bem.heading_deg)
    added_mass = np.zeros((n_om, n, n))
    damping = np.zeros((n_om, n, n))
    added_mass_inf = np.zeros((n, n))
    excitation = np.zeros((n_om, n_hd, n), dtype=complex)
    froude_krylov = np.zeros((n_om, n_hd, n), dtype=complex)
    ww = np.ix_(wet, wet)
    for k in range(n_om):
        added_mass[k][ww] = bem.added_mass[k]
        damping[k][ww] = bem.radiation_damping[k]
    added_mass_inf[ww] = bem.added_mass_inf
    excitation[..., wet] = bem.excitation
    froude_krylov[..., wet] = bem.froude_krylov
    wetted = np.zeros(n, dtype=bool)
    wetted[wet] = True
    metadata = {**case.metadata(), **bem.metadata(), "restoring_formulation": formulation,
                "created_by": f"floating_body_node {__version__}"}
    if case.structure is not None:
        metadata["structural_stiffness"] = parts.structural
    if bem.section_x is not None:
        if list(bem.dof_names) != names:
            raise CaseError(f"sectional loads need every mode of {case.name} in the BEM run")
        metadata.update(bem.section_arrays())
    return HydroDatabase(names, bem.omega, bem.heading_deg, mass, stiffness, added_mass, damping,
                         added_mass_inf, excitation, case.rho, case.g, case.water_depth,
                         wetted_dof=wetted, froude_krylov=froude_krylov,
                         metadata=metadata, source=f"<precompute of {case.name}>")


def bem_from_database(db: HydroDatabase) -> BemResult:
    """Recover the BEM coefficients of the wetted modes of an existing database (to re-use them for a new mass)."""
    r = np.flatnonzero(np.asarray(db.wetted_dof, dtype=bool))
    meta = db.metadata

    def get(key, default):
        return meta[key].item() if key in meta else default

    fk = db.froude_krylov if db.froude_krylov is not None else np.zeros_like(db.excitation)
    rr = np.ix_(r, r)
    return BemResult(db.omega, db.heading_deg, db.added_mass[:, r][:, :, r], db.radiation_damping[:, r][:, :, r],
                     db.added_mass_inf[rr], db.excitation[..., r], fk[..., r],
                     int(get("bem_n_hull_panels", 0)), int(get("bem_n_lid_panels", 0)),
                     float(get("bem_panel_size", np.nan)), float(get("bem_lid_depth", np.nan)),
                     float(get("bem_lid_inset", np.nan)), str(get("capytaine_version", "unknown")),
                     float(get("bem_wall_time_s", 0.0)), 0.0, tuple(db.dof_names[i] for i in r),
                     **{k: meta[k] for k in ("section_x", "section_added_mass", "section_radiation_damping",
                                             "section_added_mass_inf", "section_excitation",
                                             "section_froude_krylov") if k in meta})
