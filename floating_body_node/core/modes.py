"""
The modes of a case and the mass model they act on.

A mode is a displacement field ``h(x)`` with its Jacobian ``[grad h](x)``
(``d h_a / d x_b``), defined on named *parts* of the vessel: the ``"hull"`` (its
structure and wetted surface) and, for a crane, the ``"payload"``
(:mod:`.mode_base`, whose names this module also offers).  Rigid modes move
every part; a pendulum mode moves its payload only; the flexible hull modes of
:mod:`.flexible` move the hull.  The generalized matrices of :mod:`.generalized`
are built from these fields alone, so every kind of mode enters through the
same code.

See :mod:`.conventions` for the order, names and signs of the modes.
"""

from __future__ import annotations

import numpy as np

from .case import Case
from .conventions import PENDULUM_DOF_NAMES, RIGID_DOF_NAMES
from .flexible import beam_mass_points, beam_modes
from .mode_base import HULL, PAYLOAD, MassElement, Mode

__all__ = ["HULL", "PAYLOAD", "Mode", "MassElement", "skew", "rigid_modes", "mass_model", "case_modes"]

_E = np.eye(3)


def skew(v: np.ndarray) -> np.ndarray:
    """Return the skew-symmetric matrix ``[v]`` of the paper: ``[v] a = v x a``."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rigid_modes(centre_of_gravity) -> list[Mode]:
    """Return the six rigid modes: translations of G and rotations about G (eq. 15)."""
    g = np.asarray(centre_of_gravity, dtype=float)
    modes = [Mode(name, translation=_E[a].copy(), origin=g, is_rigid=True)
             for a, name in enumerate(RIGID_DOF_NAMES[:3])]
    modes += [Mode(name, jacobian=skew(_E[a]), origin=g, is_rigid=True)
              for a, name in enumerate(RIGID_DOF_NAMES[3:])]
    return modes


def pendulum_modes(crane_tip) -> list[Mode]:
    """Return the two payload modes of the paper: ``h_7 = [j](x - T)``, ``h_8 = [i](x - T)`` on the payload."""
    tip = np.asarray(crane_tip, dtype=float)
    payload_only = frozenset({PAYLOAD})
    return [Mode(PENDULUM_DOF_NAMES[0], jacobian=skew(_E[1]), origin=tip, parts=payload_only),
            Mode(PENDULUM_DOF_NAMES[1], jacobian=skew(_E[0]), origin=tip, parts=payload_only)]


def second_moment_from_inertia(inertia: np.ndarray) -> np.ndarray:
    """Invert ``I = trace(S) 1 - S`` for the second moment ``S``."""
    inertia = np.asarray(inertia, dtype=float)
    return 0.5 * np.trace(inertia) * np.eye(3) - inertia


def mass_model(case: Case) -> list[MassElement]:
    """
    Split the total mass of ``case`` into the hull structure and the payload point mass.

    With a flexible structure, the hull is the beam's mass points instead
    (:func:`.flexible.beam_mass_points`), which give the same total mass, G
    and radii of gyration.

    The case gives the total (payload included, at its hanging position): its
    mass, G and radii of gyration about G.  The hull element is what remains
    once the payload point mass is taken out (parallel-axis theorem).
    """
    if case.structure is not None:
        # the hull is a beam of uniform mass per length (mass points, see .flexible)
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
    """
    Return the modes of ``case`` in the order of :mod:`.conventions`.

    Rigid, then pendulum if a payload hangs, then the flexible hull modes if the case has a structure.
    """
    modes = rigid_modes(case.centre_of_gravity)
    if case.payload is not None:
        modes += pendulum_modes(case.payload.crane_tip)
    if case.structure is not None:
        modes += beam_modes(case.structure)
    return modes
