"""
Flexible hull modes: a free-free beam along x, its mode shapes, mass points and stiffness [K].

The hull structure is a free-free Euler-Bernoulli beam of length ``L`` along x
(``x`` in ``[-L/2, L/2]``), its axis through G (``y = 0``, ``z = z_G``), with a
uniform mass per length ``m' = total_mass / L``, section radii of gyration
``r_y`` (across, about z) and ``r_z`` (vertical, about y) about the axis,
bending stiffnesses ``EI_vertical`` (about y), ``EI_horizontal`` (about z) and
torsional stiffness ``GJ``.  Plane sections stay plane and normal to the axis,
so a mode moves a point ``x`` of the hull (structure or wetted surface) by

* vertical bending ``w(x)``:    ``h = (-(z - z_a) w', 0, w)``
* horizontal bending ``v(x)``:  ``h = (-(y - y_a) v', v, 0)``
* torsion ``theta(x)``:         ``h = theta (0, -(z - z_a), y - y_a)`` (the section
  rotates about the beam axis)

with Jacobians ``[grad h]`` (``d h_a / d x_b``) written out in the classes.
Shapes (analytic, ``s = x + L/2``):

* bending, the free-free Euler-Bernoulli modes ``phi_n(s) = cosh + cos - sigma (sinh + sin)``
  of ``beta_n s``, ``cos(beta L) cosh(beta L) = 1`` (``beta_1 L = 4.7300``, 2 nodes;
  ``beta_2 L = 7.8532``, 3 nodes), scaled to a unit displacement at the bow
  (``x = +L/2``): mode amplitudes are metres at the bow;
* torsion, ``theta_n = -cos(n pi s / L)``: radians at the bow.

Mass and orthogonality.  Eq. (6) integrates ``h_i . h_j dm`` over the real
mass distribution, so the bending modes carry the rotary inertia of the
section (``m' r_z^2 w'^2``) and torsion its polar inertia ``m' (r_y^2 + r_z^2)``.
With rotary inertia the Euler-Bernoulli shapes of the antisymmetric (3-node)
modes are no longer mass-orthogonal to pitch and yaw (by ``m' r^2 [w]_ends``);
a rigid rotation is added to them (``w -> w - c x``) so that they are.  It has
no curvature, so [K] is unchanged.  The symmetric modes and torsion are
orthogonal as they are.

[K] of eq. (5) is the strain energy ``1/2 integral (EI w''^2 + EI v''^2 +
GJ theta'^2) dx``: analytically ``K = EI beta^4 L / 4`` per bending mode
(``integral phi''^2 = beta^4 integral phi^2 = beta^4 L`` with ``|phi(L)| = 2``),
``K = GJ (n pi / L)^2 L / 2`` per torsion mode, and zero between different
modes (orthogonality of the free-free modes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Sequence

import numpy as np

from .case import BeamStructure
from .mode_base import HULL, MassElement, Mode

__all__ = ["N_GAUSS_X", "BendingShape", "TorsionShape", "VerticalBendingMode",
           "HorizontalBendingMode", "TorsionMode", "beam_modes", "beam_mass_points", "structural_stiffness"]

#: Points of the Gauss-Legendre rule along the beam for the mass points.
N_GAUSS_X = 64


def free_free_beta_l(n: int) -> float:
    """``beta_n L`` of the n-th free-free bending mode (n = 1: 2 nodes): root of ``cos b cosh b = 1``."""
    f = lambda b: np.cos(b) * np.cosh(b) - 1.0  # noqa: E731
    guess = (n + 0.5) * np.pi
    from scipy.optimize import brentq      # 0.5 s to import: not at the node's start-up

    return float(brentq(f, guess - 0.3, guess + 0.3, xtol=1e-14))


class BendingShape:
    """Free-free bending shape ``w(x)`` (unit bow displacement) plus a rigid rotation ``-c x``."""

    def __init__(self, n: int, length: float, rotation: float = 0.0):
        self.n, self.length, self.rotation = n, length, rotation
        self.beta = free_free_beta_l(n) / length
        bl = self.beta * length
        self.sigma = (np.cosh(bl) - np.cos(bl)) / (np.sinh(bl) - np.sin(bl))
        self.scale = 1.0 / self._phi(np.array([length]), 0)[0]   # phi(L) = +-2

    def _phi(self, s: np.ndarray, order: int) -> np.ndarray:
        b, bs = self.beta, self.beta * s
        ch, c, sh, sn = np.cosh(bs), np.cos(bs), np.sinh(bs), np.sin(bs)
        # derivatives of cosh, cos, sinh, sin in turn
        terms = [(ch, c, sh, sn), (sh, -sn, ch, c), (ch, -c, sh, -sn), (sh, sn, ch, -c)][order]
        return b ** order * (terms[0] + terms[1] - self.sigma * (terms[2] + terms[3]))

    def __call__(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """Evaluate the shape (order 0) or its ``order``-th derivative along x at ``x``."""
        x = np.asarray(x, dtype=float)
        value = self.scale * self._phi(x + 0.5 * self.length, order)
        if order == 0:
            value = value - self.rotation * x
        elif order == 1:
            value = value - self.rotation
        return value

    @property
    def curvature_integral(self) -> float:
        """``integral w''^2 dx`` over the beam, analytically ``beta^4 L / 4``."""
        return self.beta ** 4 * self.length / 4.0


class TorsionShape:
    """Free-free torsion shape ``theta_n(x) = -cos(n pi (x + L/2) / L)`` (unit bow rotation)."""

    def __init__(self, n: int, length: float):
        self.n, self.length = n, length
        self.k = n * np.pi / length
        self.sign = -1.0 if n % 2 == 1 else 1.0

    def __call__(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """Evaluate the shape (order 0) or its first derivative (order 1) at ``x``."""
        s = np.asarray(x, dtype=float) + 0.5 * self.length
        if order == 0:
            return self.sign * np.cos(self.k * s)
        return -self.sign * self.k * np.sin(self.k * s)

    @property
    def twist_integral(self) -> float:
        """``integral theta'^2 dx``, analytically ``(n pi / L)^2 L / 2``."""
        return self.k ** 2 * self.length / 2.0


@dataclass(frozen=True)
class _BendingMode(Mode):
    """
    Bending in the plane of x and body axis ``_direction`` (1: y, 2: z): the section turns with the slope.

    ``h = (-(c - c_a) w'(x), w(x))`` in the (x, c) plane, ``c`` the coordinate along ``_direction``
    and ``c_a`` the beam axis's (``axis`` is (y_a, z_a)); the Jacobian follows (eq. 12-14 need it).
    """

    _direction: ClassVar[int] = 2
    shape: BendingShape | None = None
    axis: tuple[float, float] = (0.0, 0.0)
    parts: frozenset[str] = frozenset({HULL})

    def displacement(self, points: np.ndarray, part: str) -> np.ndarray:
        points = np.atleast_2d(points)
        out = np.zeros_like(points, dtype=float)
        if part in self.parts:
            k = self._direction
            x, dc = points[:, 0], points[:, k] - self.axis[k - 1]
            out[:, 0] = -dc * self.shape(x, 1)
            out[:, k] = self.shape(x, 0)
        return out

    def gradient(self, points: np.ndarray, part: str) -> np.ndarray:
        points = np.atleast_2d(points)
        jac = np.zeros((len(points), 3, 3))
        if part in self.parts:
            k = self._direction
            x, dc = points[:, 0], points[:, k] - self.axis[k - 1]
            w1 = self.shape(x, 1)
            jac[:, 0, 0] = -dc * self.shape(x, 2)
            jac[:, 0, k] = -w1
            jac[:, k, 0] = w1
        return jac


@dataclass(frozen=True)
class VerticalBendingMode(_BendingMode):
    """Vertical bending ``h = (-(z - z_a) w'(x), 0, w(x))`` on the hull (eq. 3)."""

    _direction: ClassVar[int] = 2


@dataclass(frozen=True)
class HorizontalBendingMode(_BendingMode):
    """Horizontal bending ``h = (-(y - y_a) v'(x), v(x), 0)`` on the hull."""

    _direction: ClassVar[int] = 1


@dataclass(frozen=True)
class TorsionMode(Mode):
    """Torsion ``h = theta(x) (0, -(z - z_a), y - y_a)``: the section rotates about the beam axis."""

    shape: TorsionShape | None = None
    axis: tuple[float, float] = (0.0, 0.0)
    parts: frozenset[str] = frozenset({HULL})

    def displacement(self, points: np.ndarray, part: str) -> np.ndarray:
        points = np.atleast_2d(points)
        out = np.zeros_like(points, dtype=float)
        if part in self.parts:
            x, dy, dz = points[:, 0], points[:, 1] - self.axis[0], points[:, 2] - self.axis[1]
            th = self.shape(x, 0)
            out[:, 1] = -dz * th
            out[:, 2] = dy * th
        return out

    def gradient(self, points: np.ndarray, part: str) -> np.ndarray:
        points = np.atleast_2d(points)
        jac = np.zeros((len(points), 3, 3))
        if part in self.parts:
            x, dy, dz = points[:, 0], points[:, 1] - self.axis[0], points[:, 2] - self.axis[1]
            th, th1 = self.shape(x, 0), self.shape(x, 1)
            jac[:, 1, 0] = -dz * th1
            jac[:, 1, 2] = -th
            jac[:, 2, 0] = dy * th1
            jac[:, 2, 1] = th
        return jac


def _orthogonalizing_rotation(shape: BendingShape, radius: float) -> float:
    """
    Return the ``c`` of ``w - c x`` making an antisymmetric bending mode mass-orthogonal to the rigid rotation.

    The rigid rotation is the one in the mode's plane, given the section radius of gyration ``radius``
    (module docstring).
    """
    length = shape.length
    jump = shape(np.array([0.5 * length]))[0] - shape(np.array([-0.5 * length]))[0]
    return radius ** 2 * jump / (length * (radius ** 2 + length ** 2 / 12.0))


def beam_modes(beam: BeamStructure) -> list[Mode]:
    """Return the flexible modes: vertical bending, horizontal bending, torsion, in that order (see conventions)."""
    r_y, r_z = beam.section_radii
    modes: list[Mode] = []
    for n in range(1, beam.n_vertical + 1):
        shape = BendingShape(n, beam.length)
        if n % 2 == 0:
            shape = BendingShape(n, beam.length, _orthogonalizing_rotation(shape, r_z))
        modes.append(VerticalBendingMode(f"vertical_bending_{n}", shape=shape, axis=beam.axis))
    for n in range(1, beam.n_horizontal + 1):
        shape = BendingShape(n, beam.length)
        if n % 2 == 0:
            shape = BendingShape(n, beam.length, _orthogonalizing_rotation(shape, r_y))
        modes.append(HorizontalBendingMode(f"horizontal_bending_{n}", shape=shape, axis=beam.axis))
    for n in range(1, beam.n_torsion + 1):
        modes.append(TorsionMode(f"torsion_{n}", shape=TorsionShape(n, beam.length), axis=beam.axis))
    return modes


def beam_mass_points(beam: BeamStructure, n_gauss: int = N_GAUSS_X,
                     x_range: tuple[float, float] | None = None) -> list[MassElement]:
    """
    Return the beam's mass as point masses: Gauss-Legendre along x, four points per section.

    With ``x_range = (x0, x1)``, the mass of that stretch of the beam only (the
    part aft of a section, for the sectional loads), with its own Gauss rule.

    The four points of a section, each a quarter of its mass, sit at
    ``(y_a +- r_y, z_a +- r_z)``: they reproduce the section's mass, centroid
    and second moments (``m' r_y^2``, ``m' r_z^2``, no product), which is all
    that ``integral h_i . h_j dm`` and eq. (18) need, since every mode is at most
    linear in y and z on a section.
    """
    x0, x1 = (-0.5 * beam.length, 0.5 * beam.length) if x_range is None else (
        max(float(x_range[0]), -0.5 * beam.length), min(float(x_range[1]), 0.5 * beam.length))
    if x1 <= x0:
        return []
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    x = 0.5 * (x0 + x1) + 0.5 * (x1 - x0) * xg
    dm = 0.5 * (x1 - x0) * wg * beam.mass_per_length / 4.0
    (y_a, z_a), (r_y, r_z) = beam.axis, beam.section_radii
    elements = []
    for xk, mk in zip(x, dm):
        for sy, sz in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            elements.append(MassElement(HULL, float(mk), np.array([xk, y_a + sy * r_y, z_a + sz * r_z]),
                                        np.zeros((3, 3))))
    return elements


def structural_stiffness(modes: Sequence[Mode], beam: BeamStructure | None) -> np.ndarray:
    """
    [K] of eq. (5) over ``modes``: the beam's strain energy, analytic (module docstring).

    [K] is zero on rigid and pendulum modes.
    """
    n = len(modes)
    k = np.zeros((n, n))
    if beam is None:
        return k
    for i, mode in enumerate(modes):
        if isinstance(mode, VerticalBendingMode):
            k[i, i] = beam.ei_vertical * mode.shape.curvature_integral
        elif isinstance(mode, HorizontalBendingMode):
            k[i, i] = beam.ei_horizontal * mode.shape.curvature_integral
        elif isinstance(mode, TorsionMode):
            k[i, i] = beam.gj * mode.shape.twist_integral
    return k
