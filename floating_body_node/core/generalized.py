"""
Generalized inertia and restoring of 6 + N modes (Malenica & Bigot, eqs. (6), (17), (18)).

Given mode shapes ``h_i`` and their Jacobians ``J_i = [grad h_i]`` (see
:mod:`.modes` and :mod:`.conventions`), the mass elements and the wetted
surface, this module builds

* the generalized mass ``M_ij = integral h_i . h_j dm`` (eq. (6), which for the
  rigid modes about G is the classical 6 x 6 and for the payload gives the
  paper's pendulum block);
* the restoring ``C = C^hs + C^g`` of eqs. (17) and (18).

Restoring, as implemented
-------------------------
Both terms are ``C_ij = -d F_i / d xi_j`` of the linearized generalized forces
of eq. (9), with the forces in the body frame (eq. (8)): the pressure acts on
the deformed oriented surface element of eq. (14), ``(1 + div u_f - J_u^T) n dS``,
on the deformed mode shape of eq. (12), ``h_i + J_i u_f``, and gravity rotates
in the body frame, ``-m g A^T k`` with ``A^T = 1 - [theta]``.  Rigid motions do
not deform the body, flexible ones do not rotate it.  This gives, with ``Z``
the height of the surface point at rest and ``delta_j = 1`` for a rigid ``j``,

``C^hs_ij = -rho g  integral_SB [ h_jz h_i.n + Z (h_i.(div h_j - J_j^T) n + (J_i h_j).n) ] dS``
``        + rho g delta_j integral_SB Z ((J_i h_j).n - (J_j h_i).n) dS``            (eq. 17)

``C^g_ij  = g sum_n m_n [ (J_i h_j).k + delta_j ((J_j h_i).k - (J_i h_j).k) ]``     (eq. 18)

Eq. (17) is the paper's as printed (``(J_i h_j).n = {h_j}^T [grad h_i]^T {n}``).
For eq. (18), the printed first term ``-m g ({h_i}^T[grad h_j]^T + {h_j}^T
[grad h_i]^T){k}`` read with either gradient convention does not give the
paper's own pendulum block ``[c]`` (it gives ``C_77 = -2 m g l`` or ``+2 m g l``
where the block has ``+m g l``); the form above is the same linearization
carried out directly, and reproduces ``[c]`` and the two-body derivation of
:mod:`.multibody` exactly.  In both equations the Kronecker-delta terms are
the paper's "second terms", the ones the older formulation [2] lacks:
``formulation="old"`` drops them.

A third formulation, ``formulation="divergence"``, is Newman's (1994) as
Capytaine implements it for generalized dofs (``compute_hydrostatic_stiffness``
with ``divergence=``): for every pair with a non-rigid mode,

``C^hs_ij = -rho g integral_SB (h_j . n) (h_iz + Z div h_i) dS``

(Capytaine's ``[influenced_dof i, radiating_dof j]``), and, as Capytaine, the
exact rigid hydrostatics for the rigid-rigid pairs.  Capytaine adds no weight
term for generalized dofs; here the gravity part of those pairs is the first
term of eq. (18), the part common to the paper's two formulations.

The structural stiffness [K] of eq. (5) (:func:`.flexible.structural_stiffness`)
is not a restoring term, but it joins it in the equation of motion:
:func:`case_matrices` returns ``C^hs + C^g + K``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from .case import Case
from .errors import CaseError
from .flexible import structural_stiffness
from .hull import SurfaceQuadrature, box_wetted_surface
from .modes import HULL, MassElement, Mode, case_modes, mass_model

__all__ = ["Formulation", "FORMULATIONS", "FLEXIBLE_SURFACE_PANEL_SIZE", "generalized_mass", "gravity_stiffness",
           "hydrostatic_stiffness", "check_equilibrium", "CaseMatrices", "case_matrix_parts", "case_matrices"]

Formulation = Literal["new", "old", "divergence"]
FORMULATIONS: tuple[str, ...] = ("new", "old", "divergence")
_K = np.array([0.0, 0.0, 1.0])


def _fields(modes: Sequence[Mode], points: np.ndarray, part: str):
    """Displacements (N, n, 3) and Jacobians (N, n, 3, 3) of every mode at ``points``."""
    h = np.stack([m.displacement(points, part) for m in modes])
    jac = np.stack([m.gradient(points, part) for m in modes])
    return h, jac


def _rigid_mask(modes: Sequence[Mode]) -> np.ndarray:
    return np.array([m.is_rigid for m in modes], dtype=float)


def generalized_mass(modes: Sequence[Mode], elements: Sequence[MassElement]) -> np.ndarray:
    """
    Generalized mass of eq. (6), ``M_ij = integral h_i . h_j dm``.

    Exact for modes that are affine over each element (rigid and pendulum
    modes): ``m h_i(c).h_j(c) + trace(J_i^T J_j S)`` with ``S`` the second moment
    of the element about its centroid ``c``.
    """
    n = len(modes)
    mass = np.zeros((n, n))
    for el in elements:
        h, jac = _fields(modes, el.centroid[None, :], el.part)
        h, jac = h[:, 0], jac[:, 0]
        mass += el.mass * h @ h.T
        mass += np.einsum("iab,jac,bc->ij", jac, jac, el.second_moment)
    return mass


def gravity_stiffness(modes: Sequence[Mode], elements: Sequence[MassElement], g: float,
                      formulation: Formulation = "new") -> np.ndarray:
    """Gravity part of the restoring, eq. (18) as written in the module docstring [SI]."""
    rigid = _rigid_mask(modes)
    n = len(modes)
    c = np.zeros((n, n))
    for el in elements:
        h, jac = _fields(modes, el.centroid[None, :], el.part)
        h, jac = h[:, 0], jac[:, 0]
        # a[i, j] = (J_i h_j) . k
        a = np.einsum("iab,jb->ija", jac, h)[..., 2]
        term = a.copy()
        if formulation in ("new", "divergence"):
            # divergence: the rigid-rigid block is the exact one, which is the new formulation's
            pairs = rigid[None, :] if formulation == "new" else rigid[None, :] * rigid[:, None]
            term += pairs * (a.T - a)
        c += g * el.mass * term
    return c


def hydrostatic_stiffness(modes: Sequence[Mode], surface: SurfaceQuadrature, rho: float, g: float,
                          formulation: Formulation = "new") -> np.ndarray:
    """Hydrostatic part of the restoring, eq. (17), over the wetted surface at rest [SI]."""
    rigid = _rigid_mask(modes)
    h, jac = _fields(modes, surface.points, HULL)      # (N, n, 3), (N, n, 3, 3)
    nrm, z = surface.normals, surface.points[:, 2]
    h_dot_n = np.einsum("ina,na->in", h, nrm)
    div = np.trace(jac, axis1=2, axis2=3)                # (N, n)
    jt_n = np.einsum("inba,nb->ina", jac, nrm)           # J_j^T n, (N, n, 3)
    # (J_i h_j) . n  as  b[i, j, point]
    jh_n = np.einsum("inab,jnb,na->ijn", jac, h, nrm)
    hi_dot_jtn = np.einsum("ina,jna->ijn", h, jt_n)      # h_i . J_j^T n  = (J_j h_i) . n
    first = h[None, :, :, 2] * h_dot_n[:, None, :]      # h_jz (h_i . n)
    first = first + z * (h_dot_n[:, None, :] * div[None, :, :] - hi_dot_jtn + jh_n)
    c = -rho * g * np.einsum("n,ijn->ij", surface.weights, first)
    if formulation in ("new", "divergence"):
        second = z * (jh_n - hi_dot_jtn)
        c += rho * g * rigid[None, :] * np.einsum("n,ijn->ij", surface.weights, second)
    if formulation == "divergence":
        # Newman: (h_j . n) (h_iz + Z div h_i), index [influenced i, radiating j]
        newman = (h[:, None, :, 2] + z * div[:, None, :]) * h_dot_n[None, :, :]
        c_newman = -rho * g * np.einsum("n,ijn->ij", surface.weights, newman)
        both_rigid = (rigid[:, None] * rigid[None, :]).astype(bool)
        c = np.where(both_rigid, c, c_newman)
    return c


def check_equilibrium(case: Case, rtol: float = 1e-6) -> None:
    """Raise :class:`CaseError` unless the case floats at rest: mass = rho V and G over B."""
    volume = case.hull.displaced_volume
    buoyant_mass = case.rho * volume
    if abs(case.total_mass - buoyant_mass) > rtol * buoyant_mass:
        raise CaseError(
            f"{case.source}: the vessel is not in equilibrium at the given draft: total_mass is "
            f"{case.total_mass:.6g} kg but rho x displaced volume is {buoyant_mass:.6g} kg "
            f"({case.rho} x {volume:.6g} m^3); change mass.total_mass or hull.draft")
    x_g, y_g, _ = case.centre_of_gravity
    # The box's centre of buoyancy is at x = y = 0.
    if abs(x_g) > rtol * case.hull.length or abs(y_g) > rtol * case.hull.beam:
        raise CaseError(f"{case.source}: G = {list(case.centre_of_gravity)} is not above the centre of "
                        "buoyancy (0, 0): the box would trim or heel; put G on x = y = 0")


#: Panel size of the surface quadrature when the case has flexible modes [m]: their integrands are
#: not polynomial; 2x2 Gauss points on 1 m panels integrate them to ~1e-6 (5 m: ~1e-3).
FLEXIBLE_SURFACE_PANEL_SIZE = 1.0


@dataclass(frozen=True)
class CaseMatrices:
    """The generalized matrices of a case, by part, over ``names`` (see :func:`case_matrix_parts`)."""

    names: list[str]
    mass: np.ndarray           # eq. (6)
    hydrostatic: np.ndarray    # C^hs, eq. (17)
    gravity: np.ndarray        # C^g, eq. (18)
    structural: np.ndarray     # [K], eq. (5)

    @property
    def stiffness(self) -> np.ndarray:
        """Return the total stiffness of the equation of motion, ``C^hs + C^g + K``."""
        return self.hydrostatic + self.gravity + self.structural


def case_matrix_parts(case: Case, formulation: Formulation = "new",
                      surface_panel_size: float | None = None) -> CaseMatrices:
    """
    Generalized mass, the two restoring parts and the structural stiffness of ``case``.

    ``surface_panel_size`` [m] defaults to 5 m for rigid-body cases (the
    quadrature is then exact) and to :data:`FLEXIBLE_SURFACE_PANEL_SIZE` with
    flexible modes.
    """
    if formulation not in FORMULATIONS:
        raise CaseError(f"unknown restoring formulation {formulation!r}; use one of {', '.join(FORMULATIONS)}")
    check_equilibrium(case)
    modes = case_modes(case)
    elements = mass_model(case)
    if surface_panel_size is None:
        surface_panel_size = 5.0 if case.structure is None else FLEXIBLE_SURFACE_PANEL_SIZE
    surface = box_wetted_surface(case.hull, surface_panel_size)
    return CaseMatrices([m.name for m in modes], generalized_mass(modes, elements),
                        hydrostatic_stiffness(modes, surface, case.rho, case.g, formulation),
                        gravity_stiffness(modes, elements, case.g, formulation),
                        structural_stiffness(modes, case.structure))


def case_matrices(case: Case, formulation: Formulation = "new", surface_panel_size: float | None = None
                  ) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Mode names, generalized mass ``M`` and stiffness ``C^hs + C^g + K`` of ``case`` (K = 0 if rigid)."""
    parts = case_matrix_parts(case, formulation, surface_panel_size)
    return parts.names, parts.mass, parts.stiffness
