"""Mode shapes, their gradients, and the mass model they act on.

A mode is a displacement field ``h(x)`` with its Jacobian ``[grad h](x)``
(``d h_a / d x_b``), defined on named *parts* of the vessel: the ``"hull"`` (its
structure and wetted surface) and, for a crane, the ``"payload"``.  Rigid modes
move every part; a pendulum mode moves its payload only.  The generalized
matrices of :mod:`.generalized` are built from these fields alone, so new kinds
of modes (flexible hull modes) enter through the same code.

See :mod:`.conventions` for the order, names and signs of the modes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .case import Case
from .conventions import PENDULUM_DOF_NAMES, RIGID_DOF_NAMES

HULL = "hull"
PAYLOAD = "payload"

_E = np.eye(3)


def skew(v: np.ndarray) -> np.ndarray:
    """The skew-symmetric matrix ``[v]`` of the paper: ``[v] a = v x a``."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True)
class Mode:
    """An affine-by-part mode ``h(x) = t + [grad h] (x - o)`` on the parts it moves.

    Rigid and pendulum modes are affine; a flexible mode subclasses this and
    overrides :meth:`displacement` and :meth:`gradient`.
    """

    name: str
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    jacobian: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    parts: frozenset[str] = frozenset({HULL, PAYLOAD})
    is_rigid: bool = False

    def displacement(self, points: np.ndarray, part: str) -> np.ndarray:
        """Displacement ``h`` at ``points`` (n, 3) of ``part`` per unit modal amplitude, shape (n, 3)."""
        points = np.atleast_2d(points)
        if part not in self.parts:
            return np.zeros_like(points, dtype=float)
        return self.translation + (points - self.origin) @ self.jacobian.T

    def gradient(self, points: np.ndarray, part: str) -> np.ndarray:
        """Jacobian ``[grad h]`` at ``points`` (n, 3) of ``part``, shape (n, 3, 3)."""
        points = np.atleast_2d(points)
        jac = self.jacobian if part in self.parts else np.zeros((3, 3))
        return np.broadcast_to(jac, (len(points), 3, 3))


def rigid_modes(centre_of_gravity) -> list[Mode]:
    """The six rigid modes: translations of G and rotations about G (eq. 15)."""
    g = np.asarray(centre_of_gravity, dtype=float)
    modes = [Mode(name, translation=_E[a].copy(), origin=g, is_rigid=True)
             for a, name in enumerate(RIGID_DOF_NAMES[:3])]
    modes += [Mode(name, jacobian=skew(_E[a]), origin=g, is_rigid=True)
              for a, name in enumerate(RIGID_DOF_NAMES[3:])]
    return modes


def pendulum_modes(crane_tip) -> list[Mode]:
    """The two payload modes of the paper: ``h_7 = [j](x - T)``, ``h_8 = [i](x - T)`` on the payload."""
    tip = np.asarray(crane_tip, dtype=float)
    payload_only = frozenset({PAYLOAD})
    return [Mode(PENDULUM_DOF_NAMES[0], jacobian=skew(_E[1]), origin=tip, parts=payload_only),
            Mode(PENDULUM_DOF_NAMES[1], jacobian=skew(_E[0]), origin=tip, parts=payload_only)]


@dataclass(frozen=True)
class MassElement:
    """A lumped part of the mass distribution: its mass, centroid and second moment about the centroid.

    ``second_moment`` is ``S = integral (x - c)(x - c)^T dm``; the inertia
    tensor about the centroid is ``trace(S) 1 - S``.
    """

    part: str
    mass: float
    centroid: np.ndarray
    second_moment: np.ndarray

    @property
    def inertia(self) -> np.ndarray:
        """Inertia tensor about the centroid [kg m^2]."""
        return np.trace(self.second_moment) * np.eye(3) - self.second_moment


def second_moment_from_inertia(inertia: np.ndarray) -> np.ndarray:
    """Invert ``I = trace(S) 1 - S`` for the second moment ``S``."""
    inertia = np.asarray(inertia, dtype=float)
    return 0.5 * np.trace(inertia) * np.eye(3) - inertia


def mass_model(case: Case) -> list[MassElement]:
    """Split the total mass of ``case`` into the hull structure and the payload point mass.

    With a flexible structure, the hull is the beam's mass points instead
    (:func:`.flexible.beam_mass_points`), which give the same total mass, G
    and radii of gyration.

    The case gives the total (payload included, at its hanging position): its
    mass, G and radii of gyration about G.  The hull element is what remains
    once the payload point mass is taken out (parallel-axis theorem).
    """
    if case.structure is not None:
        # the hull is a beam of uniform mass per length (mass points, see .flexible)
        from .flexible import beam_mass_points
        return beam_mass_points(case.structure)
    m = case.total_mass
    g = np.asarray(case.centre_of_gravity, dtype=float)
    inertia_total = m * np.diag(np.asarray(case.radii_of_gyration, dtype=float) ** 2)
    s_total = second_moment_from_inertia(inertia_total)
    if case.payload is None:
        return [MassElement(HULL, m, g, s_total)]
    mp = case.payload.mass
    p = case.payload.position
    mh = m - mp
    gh = (m * g - mp * p) / mh
    # S about G of the whole = S_hull about G + mp (p-G)(p-G)^T; shift the hull part to its own centroid.
    s_hull_about_g = s_total - mp * np.outer(p - g, p - g)
    s_hull = s_hull_about_g - mh * np.outer(gh - g, gh - g)
    return [MassElement(HULL, mh, gh, s_hull), MassElement(PAYLOAD, mp, p, np.zeros((3, 3)))]


def case_modes(case: Case) -> list[Mode]:
    """The modes of ``case`` in the order of :mod:`.conventions`: rigid, then pendulum if a payload
    hangs, then the flexible hull modes if the case has a structure."""
    modes = rigid_modes(case.centre_of_gravity)
    if case.payload is not None:
        modes += pendulum_modes(case.payload.crane_tip)
    if case.structure is not None:
        from .flexible import beam_modes
        modes += beam_modes(case.structure)
    return modes
