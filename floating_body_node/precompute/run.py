"""The ``floating-body precompute`` job: case file -> database file."""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..core.case import Case, load_case
from ..core.database import load_database
from ..core.errors import CaseError
from ..core.generalized import Formulation, check_equilibrium
from ..core.modes import HULL, case_modes
from .assemble import bem_from_database, build_database


def _hydro_matches(case: Case, db) -> str | None:
    """Why the BEM data of ``db`` cannot serve ``case`` (None if it can)."""
    meta = db.metadata
    for key, value in (("case_hull_length", case.hull.length), ("case_hull_beam", case.hull.beam),
                       ("case_hull_draft", case.hull.draft)):
        if key not in meta or not np.isclose(float(meta[key]), value):
            return f"{key} differs ({meta.get(key)} there, {value} here)"
    if "case_centre_of_gravity" not in meta or not np.allclose(meta["case_centre_of_gravity"],
                                                               case.centre_of_gravity):
        return "the centre of gravity (the rotation centre of the BEM modes) differs"
    if not (np.isclose(db.rho, case.rho) and np.isclose(db.g, case.g)):
        return "rho or g differ"
    wetted = [m.name for m in case_modes(case) if m.is_rigid or HULL in m.parts]
    have = [n for n, w in zip(db.dof_names, db.wetted_dof) if w]
    if have != wetted:
        return f"its wetted modes are {have}, the case's are {wetted}"
    # the mode shapes depend on these, not on the stiffnesses (a new EI needs no BEM run)
    for key in ("case_structure_section_radii", "case_structure_axis", "case_structure_n_modes"):
        value = case.metadata().get(key)
        if value is not None and (key not in meta or not np.allclose(meta[key], value)):
            return f"{key} differs (the flexible mode shapes would not be the BEM's)"
    return None


def default_sections(case: Case) -> list[float]:
    """
    Return the default sections of the sectional loads.

    Sections of the sectional loads by default: none for a rigid case; else the stern, the quarter
    lengths, midship and the bow (the ends check the force summation, which must vanish there).
    """
    if case.structure is None:
        return []
    half = 0.5 * case.hull.length
    return [-half, -0.5 * half, 0.0, 0.5 * half, half]


def precompute(case_path: str | Path, output: str | Path, *, panel_size: float | None = None,
               omega_min: float | None = None, omega_max: float | None = None,
               omega_step: float | None = None, heading_step_deg: float | None = None,
               hydro_from: str | Path | None = None, formulation: Formulation = "new",
               sections: Sequence[float] | None = None, quiet: bool = False, run_bem_with=None) -> Path:
    """
    Build the database of the case file ``case_path`` and write it to ``output``.

    The keyword overrides replace the case's ``bem`` settings (CI runs a
    coarse version this way).  With ``hydro_from``, the BEM coefficients of an
    existing database of the same hull are re-used and only the generalized
    matrices are recomputed (a new payload or wire length needs no BEM run).
    ``sections`` [m] are the abscissae of the sectional loads of a case with a
    structure (:mod:`..core.sectional`); default the stern, quarter lengths,
    midship and bow.  ``run_bem_with``: a callable with the arguments of
    :func:`.bem.run_bem` that solves instead of it (:class:`.parallel.DaskBem`).
    """
    case = load_case(case_path)
    check_equilibrium(case)
    overrides = {k: v for k, v in (("panel_size", panel_size), ("omega_min", omega_min),
                                   ("omega_max", omega_max), ("omega_step", omega_step)) if v is not None}
    if panel_size is not None:
        overrides["lid_inset"] = 0.5 * panel_size
    if heading_step_deg is not None:
        overrides["headings_deg"] = tuple(float(h) for h in np.arange(0.0, 360.0 - 1e-9, heading_step_deg))
    settings = dataclasses.replace(case.bem, **overrides)
    case = dataclasses.replace(case, bem=settings)
    log = (lambda *a: None) if quiet else (lambda *a: print(*a, file=sys.stderr, flush=True))
    if hydro_from is not None:
        old = load_database(hydro_from)
        why = _hydro_matches(case, old)
        if why:
            raise CaseError(f"--hydro-from {hydro_from}: its BEM data does not fit {case_path}: {why}; "
                            "run the precompute without --hydro-from")
        bem = bem_from_database(old)
        log(f"re-using the BEM coefficients of {hydro_from}")
    else:
        from .bem import run_bem
        solve = run_bem if run_bem_with is None else run_bem_with
        log(f"BEM: {len(settings.omega)} frequencies x {len(settings.headings_deg)} headings, "
            f"panel size {settings.panel_size} m")
        t0 = time.perf_counter()

        def progress(done: int, total: int, elapsed: float) -> None:
            eta = elapsed / done * (total - done)
            log(f"  {done}/{total} frequencies, {elapsed:.0f} s elapsed, ~{eta:.0f} s left")

        flexible = [m for m in case_modes(case) if not m.is_rigid and HULL in m.parts]
        if sections is None:
            sections = default_sections(case)
        elif case.structure is None and len(sections):
            raise CaseError(f"{case_path}: sectional loads need a 'structure' section (the hull as a beam)")
        axis = case.structure.axis if case.structure is not None else (0.0, 0.0)
        try:
            bem = solve(case.hull, case.centre_of_gravity, settings, rho=case.rho, g=case.g,
                        progress=None if quiet else progress, flexible_modes=flexible,
                        sections=sections, section_axis=axis)
        except ValueError as exc:
            raise CaseError(f"{case_path}: {exc}") from None
        log(f"BEM done in {time.perf_counter() - t0:.1f} s, {bem.n_hull_panels} hull + "
            f"{bem.n_lid_panels} lid panels, peak memory {bem.peak_rss_mb:.0f} MB")
    db = build_database(case, bem, formulation)
    output = Path(output)
    db.save(output)
    load_database(output)  # what we wrote must read back
    log(f"wrote {output}")
    return output
