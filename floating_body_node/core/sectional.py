"""
Sectional loads in the frequency domain, by force summation, and from the beam's modal curvature.

The load at a section ``x = x_s`` is the force and moment that the part of the
hull forward of the section exerts on the part aft of it (``x < x_s``), about
the point ``c = (x_s, y_a, z_a)`` of the beam axis, in the body frame of
:mod:`.conventions`, per metre of wave amplitude:

====================== ============ ==========================================
 name                   component    unit
====================== ============ ==========================================
 horizontal_shear       F_y          N
 vertical_shear         F_z          N
 torsional_moment       M_x          N m
 vertical_bending_moment  M_y        N m
 horizontal_bending_moment M_z       N m
====================== ============ ==========================================

Force summation
---------------
Newton for the aft part gives the load as its inertia minus the external forces
on it.  Each of the five components is the generalized force of a *section
mode* ``s``: the rigid motion of the aft part alone (a translation ``e`` or a
rotation ``e x (x - c)`` for ``x < x_s``, zero forward), taken as a material
mode (it follows the material, so no term arises at the cut).  With the motions
``xi`` of the 6 + N modes, the load is therefore the aft part's row of the
equation of motion,

``L_s = [-omega^2 (M^s + A^s(omega)) - i omega B^s(omega) + C^s] xi - F^s(omega, beta)``

with, over the aft part only,

* ``M^s_j = sum_aft m_n h_s . h_j`` the inertia of the beam's mass points (rigid +
  flexible accelerations ``-omega^2 xi``);
* ``C^s_j`` the hydrostatic and gravity restoring of eqs. (17)-(18) with ``i = s``
  (the change of the pressure on the aft panels, of their normals, and of the
  weight of the aft material with its rotation), with the same formulation switch
  (``new`` / ``old`` / ``divergence``) as the global restoring: the second
  (Kronecker-delta) terms enter here too;
* ``A^s, B^s`` the radiation pressure of each mode integrated over the aft panels
  against ``h_s . n``, and ``F^s`` the incident + diffracted wave pressure,
  stored by the precompute as ``section_*`` arrays (:mod:`..precompute.bem`).

The structural stiffness ``[K]`` is internal and does not enter.  At the bow
section (the whole hull) the section modes are combinations of the rigid modes,
so the load is a combination of the rigid rows of the equation of motion and
vanishes; at the stern (nothing aft) it vanishes trivially.

The loads are the dynamic part, in the body frame (G, rotated by the rigid
rotations only, as the forces of eq. (8)).  In still water the box carries a
static internal load too, the axial compression ``rho g B T^2 / 2`` of the end
walls' pressure, eccentric to the beam axis; in the frame of a section turned by
the local slope ``w'`` it would add ``w'`` times that compression to the shear.
That frame is not used here.

Modal loads
-----------
The beam's own internal loads from the modal curvature, with the signs of the
table above (``w``, ``v``, ``theta`` of :mod:`.flexible`):
``M_y = -EI_v w''``, ``F_z = -EI_v w'''``, ``M_z = EI_h v''``, ``F_y = -EI_h v'''``,
``M_x = GJ theta'``.  With all the beam's modes they equal the force summation;
with a few, the difference is the modal truncation.

Arrays are indexed ``[frequency, section, load]``.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .case import BeamStructure, Case
from .database import HydroDatabase
from .errors import FloatingBodyError
from .flexible import N_GAUSS_X, HorizontalBendingMode, TorsionMode, VerticalBendingMode, beam_mass_points
from .generalized import FLEXIBLE_SURFACE_PANEL_SIZE, Formulation, gravity_stiffness, hydrostatic_stiffness
from .hull import box_wetted_surface
from .model import case_from_database
from .modes import HULL, Mode, case_modes, skew

__all__ = ["LOAD_NAMES", "section_modes", "section_dof_arrays", "case_from_flexible_database", "SectionMatrices",
           "section_matrices", "SectionHydro", "SectionalLoads", "sectional_loads"]

LOAD_NAMES: tuple[str, ...] = ("horizontal_shear", "vertical_shear", "torsional_moment",
                               "vertical_bending_moment", "horizontal_bending_moment")

_E = np.eye(3)


def section_modes(x_section: float, axis: tuple[float, float]) -> list[Mode]:
    """
    Return the five section modes of ``x_section`` (module docstring), as affine modes about ``c``.

    They are defined everywhere; :func:`aft` selects where they act.
    """
    c = np.array([float(x_section), float(axis[0]), float(axis[1])])
    return [Mode("section_fy", translation=_E[1].copy(), origin=c, is_rigid=True),
            Mode("section_fz", translation=_E[2].copy(), origin=c, is_rigid=True),
            Mode("section_mx", jacobian=skew(_E[0]), origin=c, is_rigid=True),
            Mode("section_my", jacobian=skew(_E[1]), origin=c, is_rigid=True),
            Mode("section_mz", jacobian=skew(_E[2]), origin=c, is_rigid=True)]


def section_dof_arrays(x_section: float, axis: tuple[float, float], points: np.ndarray,
                       normals: np.ndarray | None = None) -> np.ndarray:
    """
    Displacements (5, n, 3) of the section modes at ``points`` (n, 3), zero forward of the section.

    A point belongs to the aft part if ``x < x_section``, or if it lies on the plane
    of the section with an outward normal ``+x`` (``normals``): the bow wall, when
    the section is at the bow.  For the panels of a BEM mesh, the section should
    fall on panel edges (the test is on the centres).
    """
    points = np.atleast_2d(points)
    aft = points[:, 0] < x_section - 1e-9
    if normals is not None:
        aft |= np.isclose(points[:, 0], x_section, atol=1e-9) & (np.atleast_2d(normals)[:, 0] > 0.5)
    aft = aft[:, None]
    return np.stack([np.where(aft, m.displacement(points, HULL), 0.0) for m in section_modes(x_section, axis)])


def structure_from_database(db: HydroDatabase) -> BeamStructure | None:
    """Return the beam of a flexible database's case, from its ``case_structure_*`` metadata (None if rigid)."""
    meta = db.metadata
    if "case_structure_mass_per_length" not in meta:
        return None
    n_v, n_h, n_t = (int(v) for v in meta["case_structure_n_modes"])
    r = tuple(float(v) for v in meta["case_structure_section_radii"])
    a = tuple(float(v) for v in meta["case_structure_axis"])
    return BeamStructure(float(meta["case_hull_length"]), float(meta["case_structure_mass_per_length"]),
                         r, a, float(meta["case_structure_ei_vertical"]),
                         float(meta["case_structure_ei_horizontal"]), float(meta["case_structure_gj"]),
                         n_v, n_h, n_t)


def case_from_flexible_database(db: HydroDatabase) -> Case:
    """Return the case of a database (hull, mass, and the beam if it has flexible modes)."""
    return dataclasses.replace(case_from_database(db), structure=structure_from_database(db))


@dataclass(frozen=True)
class SectionMatrices:
    """Rows of the aft part's equation of motion for each section: ``(n_section, 5, N)`` arrays."""

    x: np.ndarray               # (n_section,) section abscissae [m]
    mass: np.ndarray            # M^s
    hydrostatic: np.ndarray     # C^hs rows, eq. (17) over the aft surface
    gravity: np.ndarray         # C^g rows, eq. (18) over the aft mass points
    modal: np.ndarray           # modal (beam) loads per unit modal amplitude, zero on rigid modes

    @property
    def stiffness(self) -> np.ndarray:
        """``C^hs + C^g`` rows (no [K]: it is internal)."""
        return self.hydrostatic + self.gravity


def modal_load_rows(modes: Sequence[Mode], beam: BeamStructure | None, x_section: float) -> np.ndarray:
    """Beam loads (5, N) per unit amplitude of each mode at ``x_section`` (module docstring, signs)."""
    out = np.zeros((5, len(modes)))
    if beam is None:
        return out
    x = np.array([float(x_section)])
    for j, mode in enumerate(modes):
        if isinstance(mode, VerticalBendingMode):
            out[1, j] = -beam.ei_vertical * mode.shape(x, 3)[0]
            out[3, j] = -beam.ei_vertical * mode.shape(x, 2)[0]
        elif isinstance(mode, HorizontalBendingMode):
            out[0, j] = -beam.ei_horizontal * mode.shape(x, 3)[0]
            out[4, j] = beam.ei_horizontal * mode.shape(x, 2)[0]
        elif isinstance(mode, TorsionMode):
            out[2, j] = beam.gj * mode.shape(x, 1)[0]
    return out


def section_matrices(case: Case, x_sections: Sequence[float], formulation: Formulation = "new",
                     surface_panel_size: float | None = None, n_gauss: int | None = None,
                     modes: Sequence[Mode] | None = None) -> SectionMatrices:
    """
    Inertia and restoring rows of the section modes of ``x_sections`` against the case's modes.

    ``modes`` defaults to :func:`.modes.case_modes`; the mass points and the wetted
    surface are those of :mod:`.generalized`, restricted to ``x < x_s`` (each part with
    its own quadrature, so that the mass and the surface aft are exact).
    """
    modes = list(case_modes(case) if modes is None else modes)
    beam = case.structure
    if beam is None:
        raise FloatingBodyError(f"{case.name}: sectional loads need the hull as a beam (a 'structure' "
                                "section in the case file): its mass distribution along x")
    if surface_panel_size is None:
        surface_panel_size = FLEXIBLE_SURFACE_PANEL_SIZE
    n_gauss = N_GAUSS_X if n_gauss is None else n_gauss
    half = 0.5 * case.hull.length
    xs = np.asarray(x_sections, dtype=float)
    n_mode = len(modes)
    out = {k: np.zeros((len(xs), 5, n_mode)) for k in ("mass", "hs", "g", "modal")}
    for k, x_s in enumerate(xs):
        out["modal"][k] = modal_load_rows(modes, beam, x_s)
        if x_s <= -half:
            continue
        both = modes + section_modes(x_s, beam.axis)
        rows = slice(n_mode, n_mode + 5)
        elements = beam_mass_points(beam, n_gauss, (-half, x_s))
        for el in elements:
            h = np.stack([m.displacement(el.centroid[None, :], el.part)[0] for m in both])
            out["mass"][k] += el.mass * (h[rows] @ h[:n_mode].T)
        out["g"][k] = gravity_stiffness(both, elements, case.g, formulation)[rows, :n_mode]
        surface = box_wetted_surface(case.hull, surface_panel_size, (-half, x_s))
        out["hs"][k] = hydrostatic_stiffness(both, surface, case.rho, case.g, formulation)[rows, :n_mode]
    return SectionMatrices(xs, out["mass"], out["hs"], out["g"], out["modal"])


@functools.lru_cache(maxsize=32)
def _case_section_matrices(case: Case, x_sections: tuple[float, ...], formulation: str,
                           dof_names: tuple[str, ...]) -> SectionMatrices:
    """
    Cache the section matrices of a case's modes.

    :func:`section_matrices` over the modes ``dof_names`` of ``case``, kept for re-use (a few
    tenths of a second per section: the RAO tables and figures ask for the same ones repeatedly).
    """
    modes = [m for m in case_modes(case) if m.name in dof_names]
    if tuple(m.name for m in modes) != dof_names:
        raise FloatingBodyError(f"the modes {list(dof_names)} are not those of the case {case.name}")
    return section_matrices(case, x_sections, formulation, modes=modes)  # type: ignore[arg-type]


@dataclass(frozen=True)
class SectionHydro:
    """The BEM's sectional arrays of a database (keys ``section_*``, see :mod:`.database`)."""

    x: np.ndarray                 # (n_section,)
    heading_deg: np.ndarray       # (n_heading,)
    dof_names: list[str]          # the radiating modes of the arrays (the database's at the precompute)
    added_mass: np.ndarray        # (n_omega, n_section, 5, N)
    radiation_damping: np.ndarray
    excitation: np.ndarray        # (n_omega, n_heading, n_section, 5) complex

    @classmethod
    def from_database(cls, db: HydroDatabase) -> "SectionHydro":
        """Read the ``section_*`` keys; raise if the precompute did not store them."""
        meta = db.metadata
        if "section_x" not in meta:
            raise FloatingBodyError(f"{db.source}: no sectional hydrodynamics (keys section_*); re-run "
                                    "'floating-body precompute' on a case with a structure")
        return cls(np.asarray(meta["section_x"], float), np.asarray(db.heading_deg, float),
                   [str(v) for v in meta["section_dof_names"]], np.asarray(meta["section_added_mass"]),
                   np.asarray(meta["section_radiation_damping"]), np.asarray(meta["section_excitation"]))

    def section_index(self, x_section: float) -> int:
        """Index of the stored section at ``x_section`` [m]."""
        hit = np.flatnonzero(np.isclose(self.x, x_section, atol=1e-6))
        if len(hit) == 0:
            raise FloatingBodyError(f"no sectional data at x = {x_section:g} m; the database has sections at "
                                    f"x = {', '.join(f'{v:g}' for v in self.x)} m (precompute --sections)")
        return int(hit[0])

    def excitation_at_heading(self, heading_deg: float) -> np.ndarray:
        """``F^s`` (n_omega, n_section, 5) at ``heading_deg``, linear between the stored headings."""
        return _heading_interp(self.excitation, self.heading_deg, heading_deg)

    def columns(self, dof_names: Sequence[str]) -> list[int]:
        """Positions of ``dof_names`` among the arrays' radiating modes."""
        missing = [d for d in dof_names if d not in self.dof_names]
        if missing:
            raise FloatingBodyError(f"no sectional radiation data for the modes {missing}")
        return [self.dof_names.index(d) for d in dof_names]


def _heading_interp(values: np.ndarray, headings: np.ndarray, heading_deg: float) -> np.ndarray:
    h = np.asarray(headings, dtype=float)
    beta = float(heading_deg) % 360.0
    hh = np.concatenate([h, [h[0] + 360.0]])
    ff = np.concatenate([values, values[:, :1]], axis=1)
    k = min(max(int(np.searchsorted(hh, beta, side="right") - 1), 0), len(h) - 1)
    if np.isclose(hh[k], beta):
        return ff[:, k].copy()
    w = (beta - hh[k]) / (hh[k + 1] - hh[k])
    return (1.0 - w) * ff[:, k] + w * ff[:, k + 1]


def _interp_omega(db_omega: np.ndarray, values: np.ndarray, omega: np.ndarray) -> np.ndarray:
    flat = values.reshape(len(db_omega), -1)
    out = np.empty((len(omega), flat.shape[1]), dtype=flat.dtype)
    for k in range(flat.shape[1]):
        if np.iscomplexobj(flat):
            out[:, k] = (np.interp(omega, db_omega, flat[:, k].real)
                         + 1j * np.interp(omega, db_omega, flat[:, k].imag))
        else:
            out[:, k] = np.interp(omega, db_omega, flat[:, k])
    return out.reshape((len(omega),) + values.shape[1:])


@dataclass(frozen=True)
class SectionalLoads:
    """Complex sectional loads (n_omega, n_section, 5) per metre of wave amplitude, and their parts."""

    x: np.ndarray
    total: np.ndarray          # force summation
    inertia: np.ndarray        # -omega^2 M^s xi
    restoring: np.ndarray      # C^s xi (hydrostatic + gravity)
    radiation: np.ndarray      # (-omega^2 A^s - i omega B^s) xi
    wave: np.ndarray           # -F^s (incident + diffracted)
    modal: np.ndarray          # beam loads from the modal curvature


def sectional_loads(db: HydroDatabase, omega: np.ndarray, heading_deg: float, xi: np.ndarray,
                    x_sections: Sequence[float], matrices: SectionMatrices | None = None,
                    formulation: Formulation | None = None) -> SectionalLoads:
    """
    Force-summation and modal loads at ``x_sections`` for the motions ``xi`` (n_omega, N).

    ``matrices`` (default: computed from the database's case and its
    ``restoring_formulation``, or ``formulation``) must be over the database's modes.
    The database must hold the sections (precompute).
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    hydro = SectionHydro.from_database(db)
    idx = [hydro.section_index(x) for x in x_sections]
    if matrices is None:
        case = case_from_flexible_database(db)
        if formulation is None:
            formulation = str(db.metadata.get("restoring_formulation", "new"))
        matrices = _case_section_matrices(case, tuple(float(v) for v in hydro.x[idx]), formulation,
                                          tuple(db.dof_names))
        sel = slice(None)
    else:
        sel = [int(np.flatnonzero(np.isclose(matrices.x, x, atol=1e-6))[0]) for x in x_sections]
    cols = hydro.columns(db.dof_names)
    a = _interp_omega(db.omega, hydro.added_mass[:, idx][..., cols], omega)
    b = _interp_omega(db.omega, hydro.radiation_damping[:, idx][..., cols], omega)
    f = _interp_omega(db.omega, hydro.excitation_at_heading(heading_deg)[:, idx], omega)
    w2 = (omega ** 2)[:, None, None]
    inertia = -w2 * np.einsum("slj,wj->wsl", matrices.mass[sel], xi)
    restoring = np.einsum("slj,wj->wsl", matrices.stiffness[sel], xi)
    radiation = np.einsum("wslj,wj->wsl", -w2[..., None] * a - 1j * omega[:, None, None, None] * b, xi)
    modal = np.einsum("slj,wj->wsl", matrices.modal[sel], xi)
    total = inertia + restoring + radiation - f
    return SectionalLoads(np.asarray(x_sections, float), total, inertia, restoring, radiation, -f, modal)
