"""
The building blocks of every kind of mode: the parts of the vessel, the mode field, the mass element.

A mode is a displacement field ``h(x)`` with its Jacobian ``[grad h](x)``
(``d h_a / d x_b``), defined on named *parts* of the vessel: the ``"hull"``
(:data:`HULL`, its structure and wetted surface) and, for a crane, the
``"payload"`` (:data:`PAYLOAD`).  :class:`Mode` is the affine-by-part field of
the rigid and pendulum modes (:mod:`.modes`); the flexible hull modes
(:mod:`.flexible`) subclass it.  :class:`MassElement` is a lumped part of the
mass distribution that the modes move.  Positions are in metres, body frame
(:mod:`.conventions`); masses in kg.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["HULL", "PAYLOAD", "Mode", "MassElement"]

HULL = "hull"
PAYLOAD = "payload"


@dataclass(frozen=True)
class Mode:
    """
    An affine-by-part mode ``h(x) = t + [grad h] (x - o)`` on the parts it moves.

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


@dataclass(frozen=True)
class MassElement:
    """
    A lumped part of the mass distribution: its mass, centroid and second moment about the centroid.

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
