r"""
Two-body (barge + hanging payload) linear model of a crane barge.

This is the "old route" of Malenica & Bigot: the barge and a point-mass
payload hanging from the crane tip on a rigid massless wire are treated as
TWO bodies.  The kinetic energy ``T`` and the potential energy ``V`` of the
system are written *exactly* (finite rotations, exact kinematics, exact
hydrostatics of a wall-sided box) with :mod:`sympy`, and then linearised:

* ``M_ij = d2 T / (d qdot_i d qdot_j)`` at the rest state,
* ``C_ij = d2 V / (d q_i d q_j)`` at the rest state,

both obtained by symbolic differentiation followed by substitution of
``q = 0`` (and, for ``M``, of ``q = 0`` in the configuration-dependent mass
matrix), so the resulting matrices are exact to second order.

Conventions (SI units)
----------------------
Earth frame: origin at the calm waterline, midship, centreline; ``x``
forward, ``y`` to port, ``z`` up; gravity ``-g k``.

Generalised coordinates, in this order (see :data:`COORDINATE_NAMES`):

``surge, sway, heave``
    translation ``t`` of the point ``G`` (centre of gravity of the WHOLE
    system, with the payload at its rest position), in metres.
``roll, pitch, yaw``
    finite rotation of the barge about ``G``, parametrised as
    ``R_barge = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (intrinsic z-y'-x''), in
    radians.  A barge point ``x`` moves to ``G + t + R_barge (x - G)``.
``pendulum_alpha, pendulum_gamma``
    rotation of the wire RELATIVE to the barge, parametrised as
    ``R_wire = Ry(alpha) @ Rx(gamma)`` (in barge axes), in radians.  The
    payload is at ``G + t + R_barge [(T - G) + R_wire (0, 0, -l)]``; small
    positive ``alpha`` moves it by ``-l alpha`` along ``x``, small positive
    ``gamma`` by ``+l gamma`` along ``y``.

Potential energy
----------------
``V = m_b g z_Gb + m_p g z_p + E_hydro`` with the hydrostatic energy of the
hull ``E_hydro = -rho g \int_{submerged} z_earth dV``.  (The minus sign is
what makes ``-dE_hydro/dz`` the *upward* buoyancy force ``rho g V_sub``:
the displaced water is lifted from depth ``-z`` to the free surface.)

The hull is a box ``L x B x D`` (vertical walls, bottom at ``z = -D`` at
rest, symmetric about ``x = 0`` and ``y = 0``).  In body coordinates
``(x', y', z')`` (equal to earth coordinates at rest) the still-water plane
``z_earth = 0`` is, for a rigid motion, the plane

``z' = f(x', y') = z_G - (z_G + t_z + R31 (x'-x_G) + R32 (y'-y_G)) / R33``

(solved exactly from ``z_earth = z_G + t_z + R3. (x' - G) = 0``).  The
submerged volume is ``{|x'| <= L/2, |y'| <= B/2, -D <= z' <= f}``, the volume
element is unchanged by the rotation, and ``z_earth`` is linear in
``(x', y', z')``, so ``E_hydro`` is integrated EXACTLY (by sympy) over that
volume.  This closed form is exact for any motion that keeps the waterline
on the vertical walls (no deck immersion, no bottom emergence), which
includes a neighbourhood of the rest state, hence the Hessian at rest is
exact.  The water does not feel the payload.

Notes
-----
The symbolic derivation is done once per process (``functools.lru_cache``)
with all case parameters as symbols and lambdified; later calls only
evaluate the generated numerical functions.

This module deliberately does not import ``rclpy``.

"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np
import sympy as sp

__all__ = [
    "COORDINATE_NAMES",
    "TwoBodyCraneBarge",
    "two_body_matrices",
    "fixed_payload_matrices",
]

#: Names of the generalised coordinates, in matrix order.
COORDINATE_NAMES: tuple[str, ...] = (
    "surge",
    "sway",
    "heave",
    "roll",
    "pitch",
    "yaw",
    "pendulum_alpha",
    "pendulum_gamma",
)


@dataclass(frozen=True)
class TwoBodyCraneBarge:
    """
    Crane barge (box hull) with a point-mass payload on a rigid wire.

    Parameters
    ----------
    length : float
        Hull length ``L`` along ``x`` [m].
    beam : float
        Hull beam ``B`` along ``y`` [m].
    draft : float
        Hull draft ``D`` at rest [m]; the bottom is at ``z = -D``.
    total_mass : float
        Mass ``m`` of the whole system, barge + payload [kg].
    centre_of_gravity : tuple of float
        ``G = (x_G, y_G, z_G)`` of the whole system, payload at rest [m].
    radii_of_gyration : tuple of float
        ``(k_xx, k_yy, k_zz)`` of the whole system about ``G`` [m]; the
        total inertia tensor about ``G`` is ``diag(m k_xx^2, m k_yy^2,
        m k_zz^2)`` and includes the payload as a point mass at ``P``.
    payload_mass : float
        Point-mass payload ``m_p`` [kg], ``0 < m_p < m``.
    crane_tip : tuple of float
        Crane tip (wire suspension point) ``T`` at rest [m].
    wire_length : float
        Wire length ``l`` [m]; the payload hangs at ``P = T - (0, 0, l)``.
    rho : float, optional
        Water density [kg/m^3].
    g : float, optional
        Gravitational acceleration [m/s^2].

    """

    length: float
    beam: float
    draft: float
    total_mass: float
    centre_of_gravity: tuple[float, float, float]
    radii_of_gyration: tuple[float, float, float]
    payload_mass: float
    crane_tip: tuple[float, float, float]
    wire_length: float
    rho: float = 1025.0
    g: float = 9.81

    @property
    def payload_position(self) -> np.ndarray:
        """Rest position ``P = T - (0, 0, l)`` of the payload [m]."""
        return np.asarray(self.crane_tip, dtype=float) - np.array(
            [0.0, 0.0, self.wire_length]
        )

    @property
    def displaced_volume(self) -> float:
        """Displaced volume at rest ``L B D`` [m^3]."""
        return self.length * self.beam * self.draft

    @property
    def barge_mass(self) -> float:
        """Barge mass (payload excluded) ``m_b = m - m_p`` [kg]."""
        return self.total_mass - self.payload_mass

    @property
    def barge_centre_of_gravity(self) -> np.ndarray:
        """Barge-only CG ``G_b = (m G - m_p P) / m_b`` [m]."""
        G = np.asarray(self.centre_of_gravity, dtype=float)
        return (self.total_mass * G - self.payload_mass * self.payload_position) / self.barge_mass

    @property
    def barge_inertia(self) -> np.ndarray:
        """
        Barge-only inertia tensor about ``G_b`` in barge axes [kg m^2].

        Total inertia about ``G`` minus the payload point-mass contribution
        about ``G``, then shifted from ``G`` to ``G_b`` (parallel axes).
        """
        G = np.asarray(self.centre_of_gravity, dtype=float)
        k = np.asarray(self.radii_of_gyration, dtype=float)
        I_total = np.diag(self.total_mass * k**2)
        r = self.payload_position - G
        d = self.barge_centre_of_gravity - G
        I_bG = I_total - self.payload_mass * (r @ r * np.eye(3) - np.outer(r, r))
        return I_bG - self.barge_mass * (d @ d * np.eye(3) - np.outer(d, d))


# ----------------------------------------------------------------------------
# Symbolic derivation (cached once per process)
# ----------------------------------------------------------------------------

_PARAM_NAMES: tuple[str, ...] = (
    "L", "B", "D", "m", "x_G", "y_G", "z_G", "k_xx", "k_yy", "k_zz",
    "m_p", "x_T", "y_T", "z_T", "l", "rho", "g",
)


def _params(case: TwoBodyCraneBarge) -> tuple[float, ...]:
    """Numerical parameter vector in the order of ``_PARAM_NAMES``."""
    return (
        float(case.length), float(case.beam), float(case.draft),
        float(case.total_mass),
        *(float(v) for v in case.centre_of_gravity),
        *(float(v) for v in case.radii_of_gyration),
        float(case.payload_mass),
        *(float(v) for v in case.crane_tip),
        float(case.wire_length), float(case.rho), float(case.g),
    )


def _rx(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def _ry(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def _rz(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def _skew_inverse(S: sp.Matrix) -> sp.Matrix:
    """Axial vector of a skew-symmetric 3x3 matrix."""
    return sp.Matrix([S[2, 1], S[0, 2], S[1, 0]])


def _hydrostatic_energy(
    t_z: sp.Expr, R: sp.Matrix, G: sp.Matrix, L: sp.Symbol, B: sp.Symbol,
    D: sp.Symbol, rho: sp.Symbol, g: sp.Symbol,
) -> sp.Expr:
    """
    Exact hydrostatic energy ``-rho g int_sub z_earth dV`` of the box hull.

    Valid while the still-water plane cuts only the vertical walls.
    """
    xp, yp, zp = sp.symbols("x_b y_b z_b", real=True)
    # Earth height of the body point (xp, yp, zp) after the rigid motion.
    z_earth = G[2] + t_z + R[2, 0] * (xp - G[0]) + R[2, 1] * (yp - G[1]) + R[2, 2] * (zp - G[2])
    # Still-water plane z_earth = 0 in body coordinates (exact, linear in xp, yp).
    f = sp.solve(sp.Eq(z_earth, 0), zp)[0]
    inner = sp.integrate(z_earth, (zp, -D, f))  # polynomial in xp, yp
    inner = sp.expand(inner, trig=False)
    vol = sp.integrate(inner, (yp, -B / 2, B / 2), (xp, -L / 2, L / 2))
    return -rho * g * vol


@functools.lru_cache(maxsize=None)
def _derive(fixed_payload: bool) -> tuple[Callable, Callable, Callable]:
    """
    Build and lambdify ``M(0)``, Hessian of ``V`` at 0 and gradient of ``V`` at 0.

    Parameters
    ----------
    fixed_payload : bool
        If True, derive the independent 6-DOF single-rigid-body model
        (barge + payload frozen at ``P``); otherwise the 8-DOF two-body model.

    Returns
    -------
    tuple of callable
        ``(mass, stiffness, gradient)``, each taking the parameters in
        ``_PARAM_NAMES`` order and returning nested lists.

    """
    (L, B, D, m, xG, yG, zG, kxx, kyy, kzz, mp, xT, yT, zT, l, rho, g) = params = sp.symbols(
        " ".join(_PARAM_NAMES), real=True
    )
    n = 6 if fixed_payload else 8
    q = sp.Matrix(sp.symbols(" ".join(f"q_{c}" for c in COORDINATE_NAMES[:n]), real=True))
    qd = sp.Matrix(sp.symbols(" ".join(f"qdot_{c}" for c in COORDINATE_NAMES[:n]), real=True))
    t = q[0:3, 0]
    roll, pitch, yaw = q[3], q[4], q[5]
    rest = {s: 0 for s in q}

    G = sp.Matrix([xG, yG, zG])
    Tip = sp.Matrix([xT, yT, zT])
    P = Tip - sp.Matrix([0, 0, l])
    I_total = sp.diag(m * kxx**2, m * kyy**2, m * kzz**2)

    R = _rz(yaw) * _ry(pitch) * _rx(roll)

    def velocity(pos: sp.Matrix) -> sp.Matrix:
        return pos.jacobian(q) * qd

    # Body-frame angular velocity of the barge: skew(omega_b) = R^T dR/dt.
    Rdot = sp.zeros(3, 3)
    for k in range(n):
        Rdot += R.diff(q[k]) * qd[k]
    omega_b = _skew_inverse(R.T * Rdot)

    if fixed_payload:
        # Single rigid body: whole system frozen, CG at G, inertia I_total.
        kinetic = sp.Rational(1, 2) * m * (velocity(G + t).T * velocity(G + t))[0] \
            + sp.Rational(1, 2) * (omega_b.T * I_total * omega_b)[0]
        gravity = m * g * (G + t)[2]
    else:
        alpha, gamma = q[6], q[7]
        mb = m - mp
        Gb = (m * G - mp * P) / mb
        r = P - G
        d = Gb - G
        eye = sp.eye(3)
        I_bG = I_total - mp * ((r.T * r)[0] * eye - r * r.T)
        I_b = I_bG - mb * ((d.T * d)[0] * eye - d * d.T)  # about G_b, barge axes

        x_Gb = G + t + R * (Gb - G)
        R_wire = _ry(alpha) * _rx(gamma)
        x_p = G + t + R * ((Tip - G) + R_wire * sp.Matrix([0, 0, -l]))

        v_Gb = velocity(x_Gb)
        v_p = velocity(x_p)
        kinetic = sp.Rational(1, 2) * mb * (v_Gb.T * v_Gb)[0] \
            + sp.Rational(1, 2) * (omega_b.T * I_b * omega_b)[0] \
            + sp.Rational(1, 2) * mp * (v_p.T * v_p)[0]
        gravity = mb * g * x_Gb[2] + mp * g * x_p[2]

    potential = gravity + _hydrostatic_energy(t[2], R, G, L, B, D, rho, g)

    mass = sp.Matrix(n, n, lambda i, j: sp.diff(kinetic, qd[i], qd[j]).subs(rest))
    stiffness = sp.Matrix(n, n, lambda i, j: sp.diff(potential, q[i], q[j]).subs(rest))
    gradient = sp.Matrix([sp.diff(potential, q[i]).subs(rest) for i in range(n)])

    mass = mass.applyfunc(sp.simplify)
    stiffness = stiffness.applyfunc(sp.simplify)
    gradient = gradient.applyfunc(sp.simplify)

    return (
        sp.lambdify(params, mass, modules="numpy"),
        sp.lambdify(params, stiffness, modules="numpy"),
        sp.lambdify(params, gradient, modules="numpy"),
    )


# ----------------------------------------------------------------------------
# Validation
# ----------------------------------------------------------------------------

def _validate(case: TwoBodyCraneBarge, rtol: float) -> None:
    """
    Check physical admissibility and hydrostatic equilibrium at rest.

    Raises
    ------
    ValueError
        If a dimension/mass is non-positive, the payload is not lighter than
        the total, the barge-only inertia is not positive definite, or the
        rest state is not an equilibrium (``m != rho L B D`` or ``G`` not
        vertically above the centre of buoyancy ``(0, 0, -D/2)``) within the
        relative tolerance ``rtol``.

    """
    if rtol < 0.0:
        raise ValueError(f"rtol must be non-negative, got {rtol!r}")
    for name in ("length", "beam", "draft", "total_mass", "payload_mass", "wire_length", "rho", "g"):
        value = float(getattr(case, name))
        if not np.isfinite(value) or value <= 0.0:
            raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    for name in ("centre_of_gravity", "radii_of_gyration", "crane_tip"):
        vec = np.asarray(getattr(case, name), dtype=float)
        if vec.shape != (3,) or not np.all(np.isfinite(vec)):
            raise ValueError(f"{name} must be three finite numbers, got {getattr(case, name)!r}")
    if np.any(np.asarray(case.radii_of_gyration, dtype=float) <= 0.0):
        raise ValueError(f"radii_of_gyration must be positive, got {case.radii_of_gyration!r}")
    if case.payload_mass >= case.total_mass:
        raise ValueError(
            f"payload_mass ({case.payload_mass} kg) must be smaller than total_mass "
            f"({case.total_mass} kg)"
        )

    m = float(case.total_mass)
    displaced = case.rho * case.displaced_volume
    if abs(m - displaced) > rtol * m:
        raise ValueError(
            "rest state is not in hydrostatic equilibrium: total_mass = "
            f"{m:.9g} kg but rho*L*B*D = {displaced:.9g} kg "
            f"(relative difference {abs(m - displaced) / m:.3e} > rtol = {rtol:.1e})"
        )
    x_G, y_G, _ = (float(v) for v in case.centre_of_gravity)
    # Moment balance about the vertical through the centre of buoyancy (0, 0, -D/2):
    # |m x_G - rho V x_B| <= rtol * m * L, idem in y with B.
    if abs(x_G) > rtol * case.length or abs(y_G) > rtol * case.beam:
        raise ValueError(
            "rest state is not in hydrostatic equilibrium: the centre of gravity "
            f"(x_G, y_G) = ({x_G:.9g}, {y_G:.9g}) m is not on the vertical through the "
            "centre of buoyancy (0, 0) m of the symmetric box hull "
            f"(tolerance rtol*L = {rtol * case.length:.3e} m, rtol*B = {rtol * case.beam:.3e} m)"
        )

    eig = np.linalg.eigvalsh(case.barge_inertia)
    if np.any(eig <= 0.0):
        raise ValueError(
            "the barge-only inertia tensor (total inertia minus the payload point mass, "
            f"about G_b) is not positive definite: eigenvalues {eig} kg m^2; "
            "increase the radii of gyration"
        )


def _check_gradient(grad: np.ndarray, case: TwoBodyCraneBarge, rtol: float) -> None:
    """Defensive check that the exact gradient of ``V`` vanishes at rest."""
    m_g = case.total_mass * case.g
    lever = max(case.length, case.beam, case.draft, case.wire_length,
                float(np.max(np.abs(case.crane_tip))), float(np.max(np.abs(case.centre_of_gravity))))
    scale = np.full(grad.shape, m_g * lever)
    scale[:3] = m_g
    tol = max(rtol, 1e-12) * 10.0
    if np.any(np.abs(grad) > tol * scale):
        raise ValueError(
            f"the potential energy has a non-zero gradient at rest ({grad}); "
            "the inputs are not an equilibrium state"
        )


def _evaluate(case: TwoBodyCraneBarge, fixed_payload: bool, rtol: float) -> tuple[np.ndarray, np.ndarray]:
    _validate(case, rtol)
    mass_f, stiff_f, grad_f = _derive(fixed_payload)
    p = _params(case)
    grad = np.asarray(grad_f(*p), dtype=float).ravel()
    _check_gradient(grad, case, rtol)
    M = np.asarray(mass_f(*p), dtype=float)
    C = np.asarray(stiff_f(*p), dtype=float)
    # Exact symmetry (the Hessians are symmetric; remove round-off only), no -0.0.
    return 0.5 * (M + M.T) + 0.0, 0.5 * (C + C.T) + 0.0


# ----------------------------------------------------------------------------
# Public API
# ----------------------------------------------------------------------------

def two_body_matrices(case: TwoBodyCraneBarge, *, rtol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """
    8x8 (M, C) in the order surge, sway, heave, roll, pitch, yaw, pendulum_alpha, pendulum_gamma.

    Parameters
    ----------
    case : TwoBodyCraneBarge
        Barge, payload and environment data.
    rtol : float, optional
        Relative tolerance of the equilibrium check (mass vs. ``rho L B D``
        relative to the mass; ``x_G`` and ``y_G`` relative to ``L`` and ``B``).

    Returns
    -------
    M : numpy.ndarray, shape (8, 8)
        Mass matrix ``d2 T / d qdot d qdot`` at rest [kg, kg m, kg m^2].
    C : numpy.ndarray, shape (8, 8)
        Stiffness matrix ``d2 V / d q d q`` at rest [N/m, N, N m].

    Raises
    ------
    ValueError
        If the inputs are not physical or not an equilibrium state.

    """
    return _evaluate(case, fixed_payload=False, rtol=rtol)


def fixed_payload_matrices(case: TwoBodyCraneBarge, *, rtol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """
    6x6 (M, C) of the barge with the payload rigidly fixed at its hanging position (same coordinates, first 6).

    Derived independently as a single rigid body of mass ``m`` and inertia
    ``diag(m k^2)`` about ``G`` with the same exact hydrostatics.

    Parameters
    ----------
    case : TwoBodyCraneBarge
        Barge, payload and environment data.
    rtol : float, optional
        Relative tolerance of the equilibrium check, see
        :func:`two_body_matrices`.

    Returns
    -------
    M : numpy.ndarray, shape (6, 6)
        Rigid-body mass matrix about ``G`` [kg, kg m^2].
    C : numpy.ndarray, shape (6, 6)
        Hydrostatic + gravity stiffness matrix [N/m, N, N m].

    Raises
    ------
    ValueError
        If the inputs are not physical or not an equilibrium state.

    """
    return _evaluate(case, fixed_payload=True, rtol=rtol)
