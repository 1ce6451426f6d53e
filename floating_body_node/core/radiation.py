"""State-space replacement of the radiation memory of the Cummins equation.

The Cummins equation of the 6 + N_gen modes of :mod:`.conventions` is

``(M + A_inf) q'' + mu(t) + B_extra q' + C q = F_exc(t)``,
``mu(t) = int_0^t K(t - tau) q'(tau) dtau``,

with the retardation (memory) kernel of the radiation damping ``B``

``K(t) = (2 / pi) int_0^inf B(omega) cos(omega t) domega``    (Ogilvie 1964).

This module replaces the convolution by a linear system

``x_r' = Ar x_r + Br q'``,  ``mu = Cr x_r``   (no direct term),

identified in the frequency domain, coupling by coupling (Perez & Fossen 2008,
"Time- vs. frequency-domain identification of parametric radiation force
models for marine structures at zero speed", MIC 29(1)).

Time dependence and signs
-------------------------
Transfer functions use the Laplace variable ``s`` and the control-engineering
time dependence ``exp(+i omega t)``: ``K(s) = int_0^inf K(t) exp(-s t) dt``, so
that, from Ogilvie's relations,

``K(i omega) = B(omega) + i omega (A(omega) - A_inf)``.

The database (Capytaine) uses ``exp(-i omega t)`` (:mod:`.conventions`); in
that convention the same kernel reads ``conj(K(i omega)) = B - i omega (A -
A_inf)``.  ``A``, ``B`` are real, so only the sign of the imaginary part
differs; every function here takes and returns the ``exp(+i omega t)`` form.
Back from a fit: ``A_fit = A_inf + Im K_fit(i omega) / omega`` and ``B_fit =
Re K_fit(i omega)``.

Arrays, indices, units
----------------------
SI units.  ``omega`` [rad/s], ``t`` [s].  Coefficient arrays are indexed
``[omega, influenced i, radiating j]`` as in the database; kernels ``[t, i, j]``;
transfer functions ``[omega, i, j]``.  ``K_ij`` has the unit of ``B_ij`` per
second (N/m/s, N/rad/s, N m/m/s or N m/rad/s); ``mu_i`` is a force [N] or a
moment [N m]; the radiation states ``x_r`` have no prescribed unit (each block
is scaled for conditioning).  Indices ``i``, ``j`` are 0-based mode positions.

Method
------
Per kept coupling ``(i, j)``, ``K_ij(s)`` is a strictly proper rational function
of order ``n`` written as a sum of second-order sections (plus one first-order
one if ``n`` is odd),

``K(s) = sum_k (a_k s + b_k) / (s^2 + 2 zeta_k omega_k s + omega_k^2) [+ r / (s + sigma)]``,

which is the same model as Perez & Fossen's ``P(s) / Q(s)`` (relative degree 1,
since ``K(t = 0+) = (2/pi) int B > 0``) in a parametrisation where the pole
constraints are simple bounds:

* ``zeta_min <= zeta_k <= 1`` and ``omega_k``, ``sigma`` in the pole band
  (default ``[omega[0], 1.2 omega[-1]]``): stable, and no nearly undamped pole
  above the data range;
* the zero at the origin ``P(0) = 0``, i.e. ``K(0) = sum_k b_k / omega_k^2
  [+ r / sigma] = 0``, is a linear equality on the residues.

For fixed poles the residues solve a linear least-squares problem (equality
constrained, by a null-space basis); the poles are found by bounded nonlinear
least squares on the projected residual (variable projection, Golub & Pereyra
1973, with Kaufman's Jacobian) from four deterministic starting sets.  The
residual is the misfit of ``B`` and of ``A - A_inf``, each divided by the spread
of its data about its mean, so the cost is ``(1 - R^2_A) + (1 - R^2_B)``.  The
unconstrained linearised fit of Perez & Fossen (Levy / Sanathanan-Koerner)
needs a posteriori pole reflection and, on this barge, put nearly undamped
poles above the data range; with the bounds these cannot occur.  Poles near
the ends of the band are still barely seen by the data, so the cost also holds
pseudo-data beyond the ends (``TAIL_POINTS`` points on each side, out to a
factor ``TAIL_EXTENT``): above ``omega_max`` the rational model's own
asymptotics ``B, A - A_inf ~ 1 / omega^2`` started from the last data, below
``omega_min`` ``B ~ omega^2`` and ``A = A(omega_min)``.  They remove the
spurious resonances of ``B_fit`` that an unused pole makes just outside the
data (without them the heave and pitch kernels of the crane barge came out
with R^2 < 0 although ``A`` and ``B`` were fitted to R^2 > 0.9999 in the band);
the price is a small bias, e.g. poles of an exactly rational kernel recovered
to ~0.5 % instead of to round-off.

Passivity is then enforced with the poles fixed, by perturbing the residues
(in the spirit of Gustavsen & Semlyen 2001): on a logarithmic grid from
``omega_min / 100`` to ``20`` times the top of the band, fine enough for a pole
of damping ``zeta_min``, and in the two asymptotes (``Re K ~ c_0 omega^2`` as
omega -> 0 and ``~ c_inf / omega^2`` as omega -> inf), the Hermitian part of
``K_fit(i omega)`` restricted to each group of coupled modes must be positive
semi-definite.  ``v^H Herm K(i omega) v >= 0`` is linear in the residues for a
fixed ``v``, so it is imposed by cutting planes (the eigenvector of the most
negative eigenvalue at each local minimum, located on the grid and refined by
a scalar search), solving each time the quadratic programme "least increase of
the fit cost" (SLSQP).  For a single mode this is ``B_fit,ii(omega) >= 0``.

Reciprocity (``A_ij = A_ji``, ``B_ij = B_ji``) holds for the exact potential
flow solution; the BEM matrices are only nearly symmetric, and a fit of
``K_ij`` and ``K_ji`` from their own slightly different data cannot be passive at
the ends of the frequency axis (the antisymmetric part of ``i omega (A_ij -
A_ji)`` decays like ``1/omega`` while the diagonal decays like ``1/omega^2``).
The data are therefore symmetrized before fitting and ``K_ji = K_ij`` share
their parameters (each keeps its own block of states, as required for a
realization with one input and one output per block).  The fit quality of
each ordered coupling is reported against its own, unsymmetrized data.

Data screening
--------------
BEM data can be wrong at some frequencies (irregular frequencies that the lid
does not remove, meshes too coarse for the shortest waves).  Such points are
not fitted (``screen_data=True``), coupling by coupling:

* physically impossible data: the damping matrix of ``(i, j)`` (``B_ii`` alone
  for a diagonal coupling, the 2 x 2 block of ``i`` and ``j`` otherwise), scaled
  to a unit diagonal peak, has an eigenvalue below ``-PSD_TOL``: a negative
  radiated power;
* outliers: a misfit of ``A`` or ``B`` above ``OUTLIER_SIGMA`` robust standard
  deviations and above ``OUTLIER_FLOOR`` of the peak of the data, found after
  a first fit and refitted without them (up to three times).

:attr:`CouplingFit.omega_excluded` lists the frequencies left out; the R^2
values are computed on the others, and ``r2_added_mass_all`` /
``r2_damping_all`` on all of them.  On the first crane-barge database the
screening removes most frequencies above 2.36 rad/s from the off-diagonal
couplings (the 2 x 2 damping blocks are indefinite there) and the spikes of
2.46 - 2.98 rad/s from the diagonal ones.

Fit quality of the kernel
-------------------------
``r2_kernel`` compares the fit's impulse response with the cosine transform of
the (retained) data, tapered to zero over the top 10 % of the band
(:func:`retardation_kernel`), on :func:`kernel_time_grid`.  Where ``B`` is still
large at the top frequency (surge, sway and yaw keep 15 - 25 % of their peak at
3 rad/s) the truncation, not the fit, limits this value;
``r2_kernel_tail`` compares with the data's transform continued by the
``1 / omega^2`` tail instead.

Realization
-----------
Each section is the real block ``[[0, omega_k], [-omega_k, -2 zeta_k omega_k]]``
with input ``[0, g]`` and output ``[b / omega_k, a] / g``, ``g = sqrt(|(b /
omega_k, a)|)``: its eigenvalues are the section's poles, its state matrix
entries are of the order of ``omega_k`` and its gain is split evenly between
input and output whatever the magnitude of ``K`` (``K_44 ~ 1e9``, ``K_33 ~ 1e7``
for the crane barge).  The blocks are stacked block-diagonally; ``Br`` feeds
``q'_j`` into the blocks of coupling ``(i, j)`` and ``Cr`` writes them into row
``i``, so the number of states is the sum of the orders.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from scipy import linalg, optimize, special

from .errors import FloatingBodyError

__all__ = [
    "RadiationFitError",
    "CouplingFit",
    "RadiationStateSpace",
    "retardation_kernel",
    "fit_radiation",
    "check_passivity",
    "kernel_time_grid",
    "r2_score",
]

#: Default upper end of the pole band, as a multiple of the top data frequency.
POLE_BAND_TOP_FACTOR = 1.2
#: Fraction of [0, omega_max] over which :func:`retardation_kernel` tapers B to zero.
TAPER_FRACTION = 0.1
#: Data screening (fit_radiation(screen_data=True)): smallest eigenvalue allowed for the
#: diagonally scaled damping matrix of a group of coupled modes, ...
PSD_TOL = 1e-3
#: ... and the outlier test: misfit above this many robust standard deviations ...
OUTLIER_SIGMA = 6.0
#: ... and above this fraction of the peak of the data.
OUTLIER_FLOOR = 0.01
#: Pseudo-data of the fit beyond the data: this many points from omega_max to TAIL_EXTENT omega_max
#: and as many from omega_min / TAIL_EXTENT to omega_min, ...
TAIL_POINTS = 20
TAIL_EXTENT = 3.0
#: ... each weighing this much of a data point.
TAIL_WEIGHT = 1.0
#: Relative margin kept by the passivity enforcement at its cutting planes.
_PASSIVITY_MARGIN = 1e-3
#: Eigenvalues (of the diagonally scaled Hermitian part) below -this count as violations.
_PASSIVITY_TOL = 1e-12


class RadiationFitError(FloatingBodyError):
    """The radiation data cannot be fitted (bad shapes, frequencies or fit options)."""


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class CouplingFit:
    """Fit of one coupling ``K_ij(s)`` and its quality.

    Attributes
    ----------
    i, j : int
        Influenced and radiating mode (0-based, order of :mod:`.conventions`).
    order : int
        Number of poles (states of the coupling's block).
    r2_kernel : float
        R^2 of ``K_fit(t)`` against :func:`retardation_kernel` (tapered) of the
        retained data ``B_ij``, on :func:`kernel_time_grid`.
    r2_added_mass, r2_damping : float
        R^2 of ``A_fit = A_inf + Im K_fit(i omega) / omega`` and of ``B_fit = Re
        K_fit(i omega)`` against the data ``A_ij``, ``B_ij`` at the retained
        frequencies.
    poles : np.ndarray
        The ``order`` complex poles [rad/s], by increasing modulus.
    passivity_repaired : bool
        True if the residues were changed by the passivity enforcement.
    omega_excluded : np.ndarray
        Frequencies [rad/s] left out of the fit by the data screening.
    r2_added_mass_all, r2_damping_all : float
        The same R^2 at all the frequencies of the data.
    r2_kernel_tail : float
        R^2 of ``K_fit(t)`` against the transform of the retained data continued
        by the ``1 / omega^2`` tail (``retardation_kernel(..., taper=False, tail=True)``).
    """

    i: int
    j: int
    order: int
    r2_kernel: float
    r2_added_mass: float
    r2_damping: float
    poles: np.ndarray
    passivity_repaired: bool = False
    omega_excluded: np.ndarray = field(default_factory=lambda: np.zeros(0))
    r2_added_mass_all: float = math.nan
    r2_damping_all: float = math.nan
    r2_kernel_tail: float = math.nan

    @property
    def min_damping_ratio(self) -> float:
        """Smallest damping ratio ``-Re(p) / |p|`` of the poles."""
        return float(np.min(-self.poles.real / np.abs(self.poles)))

    @property
    def natural_frequencies(self) -> np.ndarray:
        """``|p|`` of the poles [rad/s]."""
        return np.abs(self.poles)


@dataclass(frozen=True)
class RadiationStateSpace:
    """The radiation system ``x_r' = a x_r + b q'``, ``mu = c x_r`` (no direct term).

    Attributes
    ----------
    a : np.ndarray
        (n_r, n_r) state matrix [1/s], block diagonal, one block per section.
    b : np.ndarray
        (n_r, N) input matrix (from the velocities ``q'``).
    c : np.ndarray
        (N, n_r) output matrix (to the memory forces ``mu``).
    couplings : tuple of CouplingFit
        The kept couplings, sorted by ``(i, j)``; their states follow in ``a`` in
        that order.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    couplings: tuple[CouplingFit, ...]

    @property
    def n_states(self) -> int:
        """Number of radiation states ``n_r`` (the sum of the coupling orders)."""
        return int(self.a.shape[0])

    @property
    def n_dof(self) -> int:
        """Number of modes N."""
        return int(self.c.shape[0])

    def transfer(self, omega: np.ndarray) -> np.ndarray:
        """Transfer matrix ``K_fit(i omega) = c (i omega I - a)^-1 b``.

        Parameters
        ----------
        omega : np.ndarray
            (n_omega,) frequencies [rad/s]; 0 is allowed.

        Returns
        -------
        np.ndarray
            (n_omega, N, N) complex, ``[omega, i, j]``, time dependence
            ``exp(+i omega t)`` (module docstring).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        out = np.zeros((omega.size, self.n_dof, self.n_dof), dtype=complex)
        for idx in _diagonal_blocks(self.a):
            ab, bb, cb = self.a[np.ix_(idx, idx)], self.b[idx], self.c[:, idx]
            eye = np.eye(idx.size)
            for chunk in np.array_split(np.arange(omega.size), max(1, omega.size * idx.size ** 2 // 2_000_000)):
                lhs = 1j * omega[chunk, None, None] * eye - ab
                x = np.linalg.solve(lhs, np.broadcast_to(bb, (chunk.size,) + bb.shape))
                out[chunk] += cb @ x
        return out

    def kernel(self, t: np.ndarray) -> np.ndarray:
        """Impulse response ``K_fit(t) = c expm(a t) b`` (n_t, N, N) [t, i, j], for ``t >= 0`` [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if np.any(t < 0):
            raise RadiationFitError("kernel: times must be >= 0 (the kernel is causal)")
        out = np.zeros((t.size, self.n_dof, self.n_dof))
        for idx in _diagonal_blocks(self.a):
            ab, bb, cb = self.a[np.ix_(idx, idx)], self.b[idx], self.c[:, idx]
            phi = linalg.expm(t[:, None, None] * ab)
            out += cb @ phi @ bb
        return out

    def coefficients(self, omega: np.ndarray, added_mass_inf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Added mass and damping reconstructed from the fit, ``(A_fit, B_fit)``, each (n_omega, N, N).

        ``A_fit = A_inf + Im K_fit(i omega) / omega`` and ``B_fit = Re K_fit(i omega)``
        (``omega > 0``).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if np.any(omega <= 0):
            raise RadiationFitError("coefficients: the added mass needs omega > 0")
        k = self.transfer(omega)
        return np.asarray(added_mass_inf)[None] + k.imag / omega[:, None, None], k.real

    def summary(self) -> str:
        """A plain-text table of the couplings: order, fit quality, smallest pole damping, screening.

        Modes are numbered from 1 here, as in the usual ``K_11 ... K_66`` notation.
        """
        lines = [" i  j  order  R2 K(t)   R2 K tail  R2 A      R2 B      zeta_min  excluded  repaired"]
        for f in self.couplings:
            lines.append(f"{f.i + 1:2d} {f.j + 1:2d}  {f.order:5d}  {f.r2_kernel:.6f}  {f.r2_kernel_tail:.6f}   "
                         f"{f.r2_added_mass:.6f}  {f.r2_damping:.6f}  {f.min_damping_ratio:.4f}    "
                         f"{f.omega_excluded.size:8d}  {'yes' if f.passivity_repaired else 'no'}")
        lines.append(f"{self.n_states} states")
        return "\n".join(lines)


# --------------------------------------------------------------------------- kernel by cosine transform


def retardation_kernel(omega: np.ndarray, damping: np.ndarray, t: np.ndarray, *, taper: bool = True,
                       taper_fraction: float = TAPER_FRACTION, tail: bool = False) -> np.ndarray:
    """Retardation kernel ``K(t) = (2/pi) int_0^inf B(omega) cos(omega t) domega`` from tabulated ``B``.

    ``B`` is taken piecewise linear between the given frequencies (the integral
    of each segment is exact, so there is no aliasing whatever ``t``) and
    linear from ``B(0) = 0`` to the first frequency if that is above 0.  Above
    the top frequency ``omega_max`` it is, by default, zero: the integral is cut
    there, and with ``taper`` the values are first multiplied by a half-cosine
    window falling from 1 to 0 over the top ``taper_fraction`` of ``[0,
    omega_max]`` (from ``0.9 omega_max`` to ``omega_max`` by default), which
    removes the ``sin(omega_max t) / t`` ripple of the cut at the price of the
    damping in that band.  With ``tail`` (and ``taper=False``) it continues
    instead as ``B(omega_max) (omega_max / omega)^2``, the high-frequency law of a
    strictly proper rational kernel, integrated exactly with the sine integral.

    Parameters
    ----------
    omega : np.ndarray
        (n_omega,) increasing frequencies [rad/s], ``omega[0] >= 0``.
    damping : np.ndarray
        (n_omega, ...) radiation damping, e.g. (n_omega, N, N) ``[omega, i, j]``.
    t : np.ndarray
        (n_t,) times [s], ``>= 0``.
    taper : bool
        Apply the cosine taper at the top (not with ``tail``).
    taper_fraction : float
        Width of the taper as a fraction of ``omega_max``.
    tail : bool
        Add the ``1 / omega^2`` tail above ``omega_max`` instead of cutting.

    Returns
    -------
    np.ndarray
        (n_t, ...) kernel, ``[t, i, j]`` [unit of B per second].

    Raises
    ------
    RadiationFitError
        On bad shapes or options (``taper`` and ``tail`` together).
    """
    omega = np.asarray(omega, dtype=float)
    values = np.asarray(damping, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    _check_omega(omega, allow_zero=True)
    if values.shape[:1] != omega.shape:
        raise RadiationFitError(f"retardation_kernel: damping has {values.shape[0] if values.ndim else 0} "
                                f"frequencies, omega {omega.size}; index it [omega, i, j]")
    if not 0.0 < taper_fraction < 1.0:
        raise RadiationFitError(f"retardation_kernel: taper_fraction must be in (0, 1), found {taper_fraction}")
    if taper and tail:
        raise RadiationFitError("retardation_kernel: choose either the taper or the tail (taper=False, tail=True)")
    if np.any(t < 0):
        raise RadiationFitError("retardation_kernel: times must be >= 0")
    trailing = values.shape[1:]
    values = values.reshape(omega.size, -1)
    if omega[0] > 0:
        omega = np.concatenate([[0.0], omega])
        values = np.concatenate([np.zeros((1, values.shape[1])), values])
    top = omega[-1]
    if taper:
        start = (1.0 - taper_fraction) * top
        x = np.clip((omega - start) / (top - start), 0.0, 1.0)
        values = values * (0.5 * (1.0 + np.cos(np.pi * x)))[:, None]
    h = np.diff(omega)                       # (n_seg,)
    mid = 0.5 * (omega[1:] + omega[:-1])
    f_mid = 0.5 * (values[1:] + values[:-1])  # (n_seg, P)
    slope = np.diff(values, axis=0) / h[:, None]
    theta = 0.5 * h[None, :] * t[:, None]     # (n_t, n_seg)
    # int_seg (f_m + s (w - m)) cos(w t) dw = f_m h sinc(theta) cos(m t) - s (h^2 / 2) j1(theta) sin(m t)
    c_mid = h * np.sinc(theta / np.pi) * np.cos(mid * t[:, None])
    c_slope = -0.5 * h ** 2 * special.spherical_jn(1, theta) * np.sin(mid * t[:, None])
    kernel = c_mid @ f_mid + c_slope @ slope
    if tail:
        # int_top^inf (top / w)^2 cos(w t) dw = top cos(top t) - top^2 t (pi / 2 - Si(top t))
        si = special.sici(top * t)[0]
        kernel = kernel + (top * np.cos(top * t) - top ** 2 * t * (0.5 * np.pi - si))[:, None] * values[-1]
    return ((2.0 / np.pi) * kernel).reshape((t.size,) + trailing)


def kernel_time_grid(omega: np.ndarray) -> np.ndarray:
    """Times [s] on which the kernel R^2 is computed: ``[0, pi / d_omega]`` with step ``pi / (4 omega_max)``.

    ``pi / d_omega`` (157 s for a 0.02 rad/s step) is half the time after which a
    spectrum sampled every ``d_omega`` cannot resolve the kernel any more; the
    step resolves the top frequency with 8 points per period.
    """
    omega = np.asarray(omega, dtype=float)
    d_omega = float(np.min(np.diff(omega)))
    dt = np.pi / (4.0 * omega[-1])
    return np.arange(0.0, np.pi / d_omega + 0.5 * dt, dt)


def r2_score(reference: np.ndarray, estimate: np.ndarray) -> float:
    """Coefficient of determination ``1 - sum (est - ref)^2 / sum (ref - mean ref)^2``.

    A constant reference gives 1 for an exact estimate and ``-inf`` otherwise.
    """
    reference = np.asarray(reference, dtype=float).ravel()
    estimate = np.asarray(estimate, dtype=float).ravel()
    ss_res = float(np.sum((estimate - reference) ** 2))
    ss_tot = float(np.sum((reference - reference.mean()) ** 2))
    if ss_tot == 0.0:
        return 1.0 if ss_res == 0.0 else -math.inf
    return 1.0 - ss_res / ss_tot


# --------------------------------------------------------------------------- one coupling


@dataclass
class _Rational:
    """``K(s) = sum_k omega_k (alpha_k s + beta_k omega_k) / (s^2 + 2 zeta_k omega_k s + omega_k^2)
    [+ rho sigma / (s + sigma)]``: the scaled residues ``coef = (alpha_1, beta_1, ..., [rho])``
    are O(K) at the poles whatever the poles, which keeps the least squares well scaled."""

    omega_n: np.ndarray   # (m,) natural frequencies of the second-order sections [rad/s]
    zeta: np.ndarray      # (m,) their damping ratios
    sigma: np.ndarray     # (0,) or (1,) the real pole's -p [rad/s]
    coef: np.ndarray      # (2 m [+ 1],) scaled residues

    @property
    def order(self) -> int:
        return 2 * self.omega_n.size + self.sigma.size

    def basis(self, omega: np.ndarray) -> np.ndarray:
        """(n_omega, n_coef) complex: ``K(i omega) = basis @ coef``."""
        return _basis(np.asarray(omega, dtype=float), self.omega_n, self.zeta, self.sigma)

    def response(self, omega: np.ndarray) -> np.ndarray:
        return self.basis(omega) @ self.coef

    def asymptote_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``l0``, ``linf`` with ``Re K(i omega) ~ (l0 @ coef) omega^2`` as omega -> 0 (given K(0) = 0)
        and ``~ (linf @ coef) / omega^2`` as omega -> inf."""
        wn, z = self.omega_n, self.zeta
        low = np.zeros(self.coef.size)
        high = np.zeros(self.coef.size)
        low[0:2 * wn.size:2] = 2.0 * z / wn ** 2
        low[1:2 * wn.size:2] = (1.0 - 4.0 * z ** 2) / wn ** 2
        high[0:2 * wn.size:2] = 2.0 * z * wn ** 2
        high[1:2 * wn.size:2] = -wn ** 2
        if self.sigma.size:
            low[-1] = -1.0 / self.sigma[0] ** 2
            high[-1] = self.sigma[0] ** 2
        return low, high

    def kernel(self, t: np.ndarray) -> np.ndarray:
        """Impulse response ``K(t)`` (n_t,), exact."""
        t = np.asarray(t, dtype=float)[:, None]
        wn, z = self.omega_n, self.zeta
        a = self.coef[0:2 * wn.size:2] * wn
        b = self.coef[1:2 * wn.size:2] * wn ** 2
        decay = z * wn
        wd = wn * np.sqrt(np.clip(1.0 - z ** 2, 0.0, None))
        # e^{-decay t} [a cos(wd t) + (b - a decay) sin(wd t) / wd]; sin(wd t)/wd -> t at zeta = 1
        k = np.exp(-decay * t) * (a * np.cos(wd * t) + (b - a * decay) * t * np.sinc(wd * t / np.pi))
        out = k.sum(axis=1)
        if self.sigma.size:
            out = out + self.coef[-1] * self.sigma[0] * np.exp(-self.sigma[0] * t[:, 0])
        return out

    def poles(self) -> np.ndarray:
        wn, z = self.omega_n, self.zeta
        root = np.sqrt((z ** 2 - 1.0).astype(complex))
        p = np.concatenate([wn * (-z + root), wn * (-z - root), -self.sigma])
        return p[np.lexsort((p.imag, np.abs(p)))]

    def realization(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Real block-diagonal ``(a, b, c)`` of this coupling: (n, n), (n,), (n,)."""
        n = self.order
        a = np.zeros((n, n))
        b = np.zeros(n)
        c = np.zeros(n)
        for k, (wn, z) in enumerate(zip(self.omega_n, self.zeta)):
            s = slice(2 * k, 2 * k + 2)
            a[s, s] = [[0.0, wn], [-wn, -2.0 * z * wn]]
            # section (A s + B)/(s^2 + 2 z wn s + wn^2) with A = alpha wn, B = beta wn^2:
            # output [B / wn, A] against input [0, 1]; split the gain evenly between b and c.
            out = np.array([self.coef[2 * k + 1] * wn, self.coef[2 * k] * wn])
            gain = math.sqrt(float(np.linalg.norm(out))) or 1.0
            b[2 * k + 1] = gain
            c[s] = out / gain
        if self.sigma.size:
            r = self.coef[-1] * self.sigma[0]
            gain = math.sqrt(abs(r)) or 1.0
            a[-1, -1] = -self.sigma[0]
            b[-1] = gain
            c[-1] = r / gain
        return a, b, c


def _basis(omega: np.ndarray, omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    s = 1j * omega[:, None]
    den = s ** 2 + 2.0 * zeta * omega_n * s + omega_n ** 2
    m = omega_n.size
    out = np.empty((omega.size, 2 * m + sigma.size), dtype=complex)
    out[:, 0:2 * m:2] = omega_n * s / den
    out[:, 1:2 * m:2] = omega_n ** 2 / den
    if sigma.size:
        out[:, -1] = sigma[0] / (s[:, 0] + sigma[0])
    return out


def _null_space_of_dc(m: int, odd: bool) -> np.ndarray:
    """Orthonormal basis of the residues with ``K(0) = sum beta_k [+ rho] = 0``: (n_coef, n_coef - 1)."""
    row = np.zeros(2 * m + int(odd))
    row[1:2 * m:2] = 1.0
    if odd:
        row[-1] = 1.0
    return linalg.null_space(row[None, :])


@dataclass
class _UnitFit:
    """A fitted coupling (shared by (i, j) and (j, i)) with what the passivity step needs."""

    i: int
    j: int
    model: _Rational
    null: np.ndarray     # (n_coef, n_z): coef = null @ z
    lhs: np.ndarray      # (2 n_omega, n_z) weighted least-squares matrix
    rhs: np.ndarray      # (2 n_omega,)
    z_opt: np.ndarray    # unconstrained optimum
    used: np.ndarray     # (n_omega,) bool, the frequencies fitted
    theta: np.ndarray    # the pole parameters (warm start of a refit)
    repaired: bool = False

    def set_z(self, z: np.ndarray) -> None:
        self.model.coef = self.null @ z


class _CouplingProblem:
    """Variable-projection least squares for one coupling."""

    def __init__(self, omega: np.ndarray, k_data: np.ndarray, order: int, band: tuple[float, float],
                 zeta_min: float) -> None:
        self.omega = omega
        self.m = order // 2
        self.odd = bool(order % 2)
        self.band = band
        self.zeta_min = zeta_min
        b_data = k_data.real
        a_data = k_data.imag / omega              # A - A_inf
        self.scale_b = _spread(b_data, np.abs(k_data).max())
        self.scale_a = _spread(a_data, np.abs(a_data).max())
        # pseudo-data beyond both ends of the data (module docstring): above the top, B and A - A_inf
        # decay like 1 / omega^2; below the bottom, B falls like omega^2 and A stays at A(omega_min)
        top = omega[-3:]
        omega_high = np.geomspace(omega[-1], TAIL_EXTENT * omega[-1], TAIL_POINTS + 1)[1:]
        decay = (omega[-1] / omega_high) ** 2
        b_high = float(np.mean(b_data[-3:] * (top / omega[-1]) ** 2)) * decay
        a_high = float(np.mean(a_data[-3:] * (top / omega[-1]) ** 2)) * decay
        omega_low = np.geomspace(omega[0] / TAIL_EXTENT, omega[0], TAIL_POINTS + 1)[:-1]
        b_low = b_data[0] * (omega_low / omega[0]) ** 2
        a_low = np.full(TAIL_POINTS, a_data[0])
        self.omega_rows = np.concatenate([omega, omega_low, omega_high])
        weight = np.concatenate([np.ones(omega.size), np.full(2 * TAIL_POINTS, math.sqrt(TAIL_WEIGHT))])
        self.weight_b = weight / self.scale_b
        self.weight_a = weight / (self.omega_rows * self.scale_a)
        self.rhs = np.concatenate([np.r_[b_data, b_low, b_high] * self.weight_b,
                                   np.r_[a_data, a_low, a_high] * self.omega_rows * self.weight_a])
        self.null = _null_space_of_dc(self.m, self.odd)
        self._cache: tuple | None = None

    def unpack(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = self.m
        return np.exp(theta[:m]), theta[m:2 * m], np.exp(theta[2 * m:])

    def lhs(self, theta: np.ndarray) -> np.ndarray:
        return self._real_rows(_basis(self.omega_rows, *self.unpack(theta)) @ self.null)

    def _real_rows(self, values: np.ndarray) -> np.ndarray:
        """Stack the weighted real and imaginary parts of complex rows (n_rows, ...)."""
        wb = self.weight_b.reshape((-1,) + (1,) * (values.ndim - 1))
        wa = self.weight_a.reshape((-1,) + (1,) * (values.ndim - 1))
        return np.concatenate([values.real * wb, values.imag * wa])

    def _solve(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``z``, the matrix, the residual and the range basis ``U`` of the matrix, for poles ``theta``."""
        key = theta.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        lhs = self.lhs(theta)
        u, sv, vt = np.linalg.svd(lhs, full_matrices=False)
        keep = sv > 1e-12 * sv[0]
        u, sv, vt = u[:, keep], sv[keep], vt[keep]
        z = vt.T @ ((u.T @ self.rhs) / sv)
        out = (z, lhs, lhs @ z - self.rhs, u)
        self._cache = (key, out)
        return out

    def solve_linear(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z, lhs, _, _ = self._solve(theta)
        return z, lhs

    def residual(self, theta: np.ndarray) -> np.ndarray:
        return self._solve(theta)[2]

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Kaufman's variable-projection Jacobian ``P_perp (dM / dtheta) z``."""
        z, _, _, u = self._solve(theta)
        c = self.null @ z
        wn, zeta, sigma = self.unpack(theta)
        m = self.m
        s = 1j * self.omega_rows[:, None]
        den = s ** 2 + 2.0 * zeta * wn * s + wn ** 2
        ca, cb = c[0:2 * m:2], c[1:2 * m:2]
        num = ca * wn * s + cb * wn ** 2                 # the sections' numerators
        d_den_dw = 2.0 * zeta * s + 2.0 * wn
        # d/d(log wn) and d/d zeta of num / den
        d_logw = wn * ((ca * s + 2.0 * cb * wn) / den - num * d_den_dw / den ** 2)
        d_zeta = -num * 2.0 * wn * s / den ** 2
        cols = [d_logw, d_zeta]
        if self.odd:
            sg = sigma[0]
            cols.append((c[-1] * sg * s[:, 0] / (s[:, 0] + sg) ** 2)[:, None])
        dm_z = self._real_rows(np.concatenate(cols, axis=1))
        return dm_z - u @ (u.T @ dm_z)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo_w, hi_w = np.log(self.band[0]), np.log(self.band[1])
        m, n_real = self.m, int(self.odd)
        lower = np.concatenate([np.full(m, lo_w), np.full(m, self.zeta_min), np.full(n_real, lo_w)])
        upper = np.concatenate([np.full(m, hi_w), np.full(m, 1.0), np.full(n_real, hi_w)])
        return lower, upper

    def starts(self, k_data: np.ndarray) -> list[np.ndarray]:
        """Deterministic starting poles: spread over where |K| lives, and over the whole band."""
        weight = np.cumsum(np.abs(k_data))
        weight = weight / weight[-1]
        w_lo = float(np.interp(0.02, weight, self.omega))
        w_hi = float(np.interp(0.98, weight, self.omega))
        lo, hi = self.band
        spreads = [(w_lo, w_hi, 0.5), (w_lo, w_hi, 0.2), (0.5 * w_lo, 2.0 * w_hi, 0.35), (lo, hi, 0.5)]
        lower, upper = self.bounds()
        out = []
        n_poles = self.m + int(self.odd)
        for a, b, zeta in spreads:
            a, b = max(a, lo), min(b, hi)
            if not b > a:
                a, b = lo, hi
            w = np.geomspace(a, b, n_poles + 2)[1:-1] if n_poles > 1 else np.array([math.sqrt(a * b)])
            sec = w[:self.m] if not self.odd else np.delete(w, n_poles // 2)
            real = w[n_poles // 2:n_poles // 2 + 1] if self.odd else np.zeros(0)
            theta = np.concatenate([np.log(sec), np.full(self.m, max(zeta, self.zeta_min)), np.log(real)])
            eps = 1e-9 * (upper - lower)
            out.append(np.clip(theta, lower + eps, upper - eps))
        return out

    def fit(self, k_data: np.ndarray, theta_warm: np.ndarray | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        lower, upper = self.bounds()
        # a refit (a few frequencies dropped) starts from the previous poles only
        starts = self.starts(k_data) if theta_warm is None else [np.clip(theta_warm, lower, upper)]
        best = None
        for theta0 in starts:
            sol = optimize.least_squares(self.residual, theta0, jac=self.jacobian, bounds=(lower, upper),
                                         method="trf", x_scale=1.0, ftol=1e-12, xtol=1e-12, gtol=1e-12,
                                         max_nfev=400)
            if best is None or sol.cost < best.cost:
                best = sol
        z, lhs = self.solve_linear(best.x)
        return best.x, z, lhs


def _spread(values: np.ndarray, scale: float) -> float:
    """sqrt(sum (v - mean)^2): the R^2 denominator, floored for (nearly) constant data."""
    spread = float(np.sqrt(np.sum((values - values.mean()) ** 2)))
    return max(spread, 1e-12 * scale * math.sqrt(values.size), 1e-300)


def _fit_unit(i: int, j: int, omega: np.ndarray, k_data: np.ndarray, used: np.ndarray, order: int,
              band: tuple[float, float], zeta_min: float, warm: _UnitFit | None = None) -> _UnitFit:
    """Fit ``k_data`` (n_omega,) on the frequencies ``used`` (bool mask)."""
    problem = _CouplingProblem(omega[used], k_data[used], order, band, zeta_min)
    theta, z, lhs = problem.fit(k_data[used], None if warm is None else warm.theta)
    wn, zeta, sigma = problem.unpack(theta)
    model = _Rational(wn, zeta, sigma, problem.null @ z)
    return _UnitFit(i, j, model, problem.null, lhs, problem.rhs, z.copy(), used.copy(), theta)


def _outliers(unit: _UnitFit, omega: np.ndarray, k_data: np.ndarray) -> np.ndarray:
    """Frequencies where the data of ``unit`` depart from its fit far more than the rest do.

    A point is an outlier if its misfit of B (or of A - A_inf) exceeds both
    ``OUTLIER_SIGMA`` robust standard deviations (1.4826 x the median absolute
    misfit over the frequencies used) and ``OUTLIER_FLOOR`` of the peak of that
    data.
    """
    fit = unit.model.response(omega)
    flags = np.zeros(omega.size, bool)
    for data, model in ((k_data.real, fit.real), (k_data.imag / omega, fit.imag / omega)):
        misfit = np.abs(model - data)
        sigma = 1.4826 * float(np.median(misfit[unit.used]))
        floor = OUTLIER_FLOOR * float(np.max(np.abs(data[unit.used])))
        flags |= misfit > max(OUTLIER_SIGMA * sigma, floor)
    return flags


def _physical(group: list[int], damping_sym: np.ndarray, dof_scale: np.ndarray) -> np.ndarray:
    """Frequencies where the group's damping matrix is positive semi-definite within ``PSD_TOL``.

    The radiated power ``omega^2 xi^H B xi / 2`` cannot be negative, so a
    damping matrix with an eigenvalue below ``-PSD_TOL`` (after scaling its
    diagonal to at most 1 over the band) is a BEM failure (irregular
    frequencies, too coarse a mesh for the wavelength).
    """
    scale = 1.0 / np.sqrt(dof_scale[group])
    block = damping_sym[:, group][:, :, group] * scale[None, :, None] * scale[None, None, :]
    return np.linalg.eigvalsh(block)[:, 0] >= -PSD_TOL


# --------------------------------------------------------------------------- passivity enforcement


def _passivity_grid(omega: np.ndarray, band: tuple[float, float], zeta_min: float) -> np.ndarray:
    """Log grid fine enough to resolve a pole of damping ``zeta_min`` (8 points per half-power width)."""
    lo = min(omega[0], band[0]) / 100.0
    hi = 20.0 * max(omega[-1], band[1])
    ratio = 1.0 + zeta_min / 8.0
    n = int(math.ceil(math.log(hi / lo) / math.log(ratio))) + 1
    return np.unique(np.concatenate([np.geomspace(lo, hi, n), omega]))


def _enforce_passivity(dofs: list[int], units: list[_UnitFit], grid: np.ndarray, dof_scale: np.ndarray,
                       max_iter: int = 40) -> None:
    """Perturb the residues of ``units`` (poles fixed) so that Re K over ``dofs`` is PSD; in place.

    Cutting planes: at each local minimum of the smallest eigenvalue (located
    on ``grid``, then refined by a bounded scalar search) and at the two
    asymptotes, a violated ``v^T Re K v >= margin`` is added, and the least
    increase of the fit cost under all cuts so far is solved for (SLSQP).
    """
    pos = {d: k for k, d in enumerate(dofs)}
    n = len(dofs)
    scale = 1.0 / np.sqrt(dof_scale[dofs])
    # whitening: the fit cost of unit u is |w_u - w_u*|^2 + const with w_u = S V^T z_u
    to_z, w_parts, offsets = [], [], [0]
    for u in units:
        _, sv, vt = np.linalg.svd(u.lhs, full_matrices=False)
        sv = np.maximum(sv, 1e-8 * sv[0])
        to_z.append(vt.T / sv)
        w_parts.append(sv * (vt @ u.z_opt))
        offsets.append(offsets[-1] + sv.size)
    w_opt = np.concatenate(w_parts)
    slices = [slice(a, b) for a, b in zip(offsets[:-1], offsets[1:])]
    asymptotes = [np.vstack(u.model.asymptote_rows()) @ u.null @ tz for u, tz in zip(units, to_z)]

    def rows(omegas: np.ndarray) -> list[np.ndarray]:
        """Per unit, (n_eval, n_w) rows with Re K_u = rows @ w_u."""
        return [u.model.basis(omegas).real @ u.null @ tz for u, tz in zip(units, to_z)]

    grid_rows = rows(grid)

    def hermitian(w: np.ndarray, unit_rows: list[np.ndarray]) -> np.ndarray:
        """Diagonally scaled Re K (n_eval, n, n)."""
        h = np.zeros((unit_rows[0].shape[0], n, n))
        for u, r, s in zip(units, unit_rows, slices):
            val = r @ w[s]
            p, q = pos[u.i], pos[u.j]
            h[:, p, q] = val
            h[:, q, p] = val
        return h * scale[None, :, None] * scale[None, None, :]

    def smallest(w: np.ndarray, unit_rows: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h = hermitian(w, unit_rows)
        lam, vec = np.linalg.eigh(h)
        return lam[:, 0], vec[:, :, 0], h

    def cut(w: np.ndarray, unit_rows: list[np.ndarray]) -> tuple[np.ndarray, float] | None:
        """The cut ``g @ w >= margin`` at one evaluation point, if it is violated."""
        lam, vec, h = smallest(w, unit_rows)
        if lam[0] >= -_PASSIVITY_TOL:
            return None
        v = vec[0] * scale
        g = np.zeros(w.size)
        for u, r, s in zip(units, unit_rows, slices):
            p, q = pos[u.i], pos[u.j]
            g[s] += (v[p] ** 2 if p == q else 2.0 * v[p] * v[q]) * r[0]
        norm = float(np.linalg.norm(g))
        if norm == 0.0:
            return None
        margin = _PASSIVITY_MARGIN * float(np.sum(vec[0] ** 2 * np.abs(np.diagonal(h[0]))))
        return g / norm, margin / norm

    def new_cuts(w: np.ndarray) -> list[tuple[np.ndarray, float]]:
        lam = smallest(w, grid_rows)[0]
        peak = max(float(np.max(np.abs(lam))), 1e-300)
        local = np.flatnonzero((lam <= np.r_[np.inf, lam[:-1]]) & (lam <= np.r_[lam[1:], np.inf])
                               & (lam < 1e-3 * peak))
        found = []
        for e in local[np.argsort(lam[local])][:25]:
            lo, hi = np.log(grid[max(e - 1, 0)]), np.log(grid[min(e + 1, grid.size - 1)])
            res = optimize.minimize_scalar(
                lambda x: float(smallest(w, rows(np.array([np.exp(x)])))[0][0]),
                bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
            x = res.x if res.fun < lam[e] else np.log(grid[e])
            found.append(cut(w, rows(np.array([np.exp(x)]))))
        for k in range(2):
            found.append(cut(w, [a[k:k + 1] for a in asymptotes]))
        return [c for c in found if c is not None]

    w = w_opt.copy()
    cuts_g: list[np.ndarray] = []
    cuts_h: list[float] = []
    for _ in range(max_iter):
        cuts = new_cuts(w)
        if not cuts:
            break
        cuts_g += [g for g, _ in cuts]
        cuts_h += [h for _, h in cuts]
        g_mat, h_vec = np.array(cuts_g), np.array(cuts_h)
        sol = optimize.minimize(lambda x: (float(np.sum((x - w_opt) ** 2)), 2.0 * (x - w_opt)), w, jac=True,
                                method="SLSQP",
                                constraints=[{"type": "ineq", "fun": lambda x: g_mat @ x - h_vec,
                                              "jac": lambda x: g_mat}],
                                options={"ftol": 1e-15, "maxiter": 500})
        w = sol.x
    else:
        if new_cuts(w):
            warnings.warn(f"fit_radiation: passivity enforcement of modes {dofs} did not converge in "
                          f"{max_iter} iterations; check_passivity reports the residual violation",
                          RuntimeWarning, stacklevel=3)
    if cuts_g:
        for u, tz, s in zip(units, to_z, slices):
            u.repaired = True
            u.set_z(tz @ w[s])


# --------------------------------------------------------------------------- the fit


def fit_radiation(omega: np.ndarray, added_mass: np.ndarray, damping: np.ndarray, added_mass_inf: np.ndarray,
                  wetted_dof: np.ndarray | None = None, *, order: int | Mapping[tuple[int, int], int] = 8,
                  zeta_min: float = 0.05, threshold: float = 1e-6,
                  pole_band: tuple[float, float] | None = None, screen_data: bool = True) -> RadiationStateSpace:
    """Identify a stable, passive state-space model of the radiation memory ``mu(t)``.

    See the module docstring for the model, the constraints and the method.

    Parameters
    ----------
    omega : np.ndarray
        (n_omega,) strictly increasing positive frequencies [rad/s].
    added_mass, damping : np.ndarray
        (n_omega, N, N) ``A(omega)``, ``B(omega)`` indexed ``[omega, influenced i, radiating j]``.
    added_mass_inf : np.ndarray
        (N, N) ``A_inf``.
    wetted_dof : np.ndarray or None
        (N,) bool, the modes with hydrodynamic coefficients (the database key);
        None means all.  The other rows and columns are not fitted.
    order : int or mapping
        Number of poles per coupling (>= 2), or ``{(i, j): order}`` with a
        default of 8 for the couplings not listed (``(i, j)`` and ``(j, i)`` are
        the same fit; a value given for either is used).
    zeta_min : float
        Lower bound of the damping ratio of every pole, in (0, 1).
    threshold : float
        A coupling ``i != j`` is kept only if ``max_omega |K_ij(i omega)| >=
        threshold * sqrt(max |K_ii| max |K_jj|)`` (the others are zero by
        symmetry, up to BEM round-off).
    pole_band : (float, float) or None
        Bounds of the natural frequencies ``|p|`` of the poles [rad/s]; default
        ``(omega[0], 1.2 omega[-1])``.
    screen_data : bool
        Leave physically impossible data and outliers out of the fit (module
        docstring, "Data screening").

    Returns
    -------
    RadiationStateSpace
        The block-diagonal realization and the per-coupling fit report.

    Raises
    ------
    RadiationFitError
        On inconsistent shapes, bad frequencies or bad options, or when the
        screening leaves fewer than a quarter of the frequencies of a coupling.

    Warns
    -----
    RuntimeWarning
        If the passivity enforcement did not converge (then
        :func:`check_passivity` shows the residual violation).
    """
    omega = np.asarray(omega, dtype=float)
    added_mass = np.asarray(added_mass, dtype=float)
    damping = np.asarray(damping, dtype=float)
    added_mass_inf = np.asarray(added_mass_inf, dtype=float)
    _check_omega(omega, allow_zero=False)
    if omega.size < 8:
        raise RadiationFitError(f"fit_radiation: need at least 8 frequencies, found {omega.size}")
    if added_mass.ndim != 3 or added_mass.shape[0] != omega.size or added_mass.shape[1] != added_mass.shape[2]:
        raise RadiationFitError(f"fit_radiation: added_mass must be (n_omega={omega.size}, N, N) "
                                f"[omega, i, j], found {added_mass.shape}")
    n_dof = added_mass.shape[1]
    if damping.shape != added_mass.shape:
        raise RadiationFitError(f"fit_radiation: damping must have the shape of added_mass {added_mass.shape}, "
                                f"found {damping.shape}")
    if added_mass_inf.shape != (n_dof, n_dof):
        raise RadiationFitError(f"fit_radiation: added_mass_inf must be ({n_dof}, {n_dof}), "
                                f"found {added_mass_inf.shape}")
    for name, arr in (("added_mass", added_mass), ("damping", damping), ("added_mass_inf", added_mass_inf)):
        if not np.all(np.isfinite(arr)):
            raise RadiationFitError(f"fit_radiation: {name} has non-finite values")
    wetted = np.ones(n_dof, bool) if wetted_dof is None else np.asarray(wetted_dof, dtype=bool)
    if wetted.shape != (n_dof,):
        raise RadiationFitError(f"fit_radiation: wetted_dof must have {n_dof} flags, found shape {wetted.shape}")
    if not 0.0 < zeta_min < 1.0:
        raise RadiationFitError(f"fit_radiation: zeta_min must be in (0, 1), found {zeta_min}")
    if not threshold >= 0.0:
        raise RadiationFitError(f"fit_radiation: threshold must be >= 0, found {threshold}")
    band = (float(omega[0]), POLE_BAND_TOP_FACTOR * float(omega[-1])) if pole_band is None else \
        (float(pole_band[0]), float(pole_band[1]))
    if not 0.0 < band[0] < band[1] or not np.all(np.isfinite(band)):
        raise RadiationFitError(f"fit_radiation: pole_band must be 0 < low < high [rad/s], found {pole_band}")

    def order_of(i: int, j: int) -> int:
        if isinstance(order, Mapping):
            value = order.get((i, j), order.get((j, i), 8))
        else:
            value = order
        if int(value) != value or value < 2:
            raise RadiationFitError(f"fit_radiation: the order of coupling ({i}, {j}) must be an integer >= 2, "
                                    f"found {value}")
        return int(value)

    # reciprocity: fit the symmetric part (module docstring)
    a_sym = 0.5 * (added_mass + np.swapaxes(added_mass, 1, 2))
    b_sym = 0.5 * (damping + np.swapaxes(damping, 1, 2))
    a_inf_sym = 0.5 * (added_mass_inf + added_mass_inf.T)
    k_sym = b_sym + 1j * omega[:, None, None] * (a_sym - a_inf_sym[None])
    k_own = damping + 1j * omega[:, None, None] * (added_mass - added_mass_inf[None])
    peak = np.abs(np.concatenate([k_sym, k_own], axis=0)).max(axis=0)     # (N, N)

    pairs = []
    for i in range(n_dof):
        if wetted[i] and peak[i, i] > 0.0:
            pairs.append((i, i))
    kept_diag = {i for i, _ in pairs}
    for i in range(n_dof):
        for j in range(i + 1, n_dof):
            if i in kept_diag and j in kept_diag and \
                    max(peak[i, j], peak[j, i]) >= threshold * math.sqrt(peak[i, i] * peak[j, j]):
                pairs.append((i, j))

    dof_scale = np.array([np.abs(b_sym[:, d, d]).max() if d in kept_diag else 1.0 for d in range(n_dof)])
    dof_scale[dof_scale == 0] = 1.0
    grid = _passivity_grid(omega, band, zeta_min)
    units: dict[tuple[int, int], _UnitFit] = {}
    for group in _groups(sorted(kept_diag), [p for p in pairs if p[0] != p[1]]):
        members = [p for p in pairs if p[0] in group]
        physical = {(i, j): _physical(sorted({i, j}), b_sym, dof_scale) if screen_data
                    else np.ones(omega.size, bool) for i, j in members}
        used = dict(physical)
        fitted: dict[tuple[int, int], _UnitFit] = {}
        for _ in range(4 if screen_data else 1):
            for key in members:
                if used[key].sum() < max(8, omega.size // 4):
                    raise RadiationFitError(
                        f"fit_radiation: only {int(used[key].sum())} of {omega.size} frequencies of coupling "
                        f"{key} pass the data screening (damping matrix positive semi-definite, no "
                        "outliers); the BEM data are not usable: check the mesh and the irregular-frequency "
                        "lid, or pass screen_data=False")
            fitted = {(i, j): _fit_unit(i, j, omega, k_sym[:, i, j], used[(i, j)], order_of(i, j), band,
                                        zeta_min, fitted.get((i, j))) for i, j in members}
            if not screen_data:
                break
            new_used = {key: physical[key] & ~_outliers(unit, omega, k_sym[:, key[0], key[1]])
                        for key, unit in fitted.items()}
            if all(np.array_equal(new_used[key], used[key]) for key in members):
                break
            used = new_used
        _enforce_passivity(group, list(fitted.values()), grid, dof_scale)
        units.update(fitted)

    # report and realization
    t = kernel_time_grid(omega)
    ordered = sorted(list(pairs) + [(j, i) for i, j in pairs if i != j])
    fits, blocks = [], []
    for i, j in ordered:
        unit = units[(min(i, j), max(i, j))]
        model, used = unit.model, unit.used
        k_fit = model.response(omega)
        a_fit = a_inf_sym[i, j] + k_fit.imag / omega
        kernel_data = retardation_kernel(omega[used], damping[used, i, j], t)
        kernel_fit = model.kernel(t)
        fits.append(CouplingFit(
            i=i, j=j, order=model.order,
            r2_kernel=r2_score(kernel_data, kernel_fit),
            r2_kernel_tail=r2_score(retardation_kernel(omega[used], damping[used, i, j], t, taper=False,
                                                       tail=True), kernel_fit),
            r2_added_mass=r2_score(added_mass[used, i, j], a_fit[used]),
            r2_damping=r2_score(damping[used, i, j], k_fit.real[used]),
            poles=model.poles(), passivity_repaired=unit.repaired,
            omega_excluded=omega[~used],
            r2_added_mass_all=r2_score(added_mass[:, i, j], a_fit),
            r2_damping_all=r2_score(damping[:, i, j], k_fit.real)))
        blocks.append((i, j, *model.realization()))
    n_r = sum(blk[2].shape[0] for blk in blocks)
    a = np.zeros((n_r, n_r))
    b = np.zeros((n_r, n_dof))
    c = np.zeros((n_dof, n_r))
    start = 0
    for i, j, ab, bb, cb in blocks:
        s = slice(start, start + bb.size)
        a[s, s] = ab
        b[s, j] = bb
        c[i, s] = cb
        start += bb.size
    return RadiationStateSpace(a=a, b=b, c=c, couplings=tuple(fits))


# --------------------------------------------------------------------------- passivity check


def check_passivity(ss: RadiationStateSpace, omega: np.ndarray, *, tol: float = 1e-10
                    ) -> tuple[bool, float, float]:
    """Check that the Hermitian part of ``K_fit(i omega)`` is positive semi-definite on a grid.

    Parameters
    ----------
    ss : RadiationStateSpace
        The radiation system.
    omega : np.ndarray
        (n_omega,) frequencies [rad/s] (a dense grid, e.g. up to several times
        the top data frequency).
    tol : float
        Round-off allowance: eigenvalues down to ``-tol`` times the largest
        eigenvalue over the grid count as zero.

    Returns
    -------
    is_passive : bool
        True if ``min eig (K + K^H) / 2 >= -tol * max eig`` at every frequency.
    min_eigenvalue : float
        The smallest eigenvalue over the grid, in the SI units of ``K`` (the
        modes that no coupling touches, e.g. dry pendulum modes, are left out:
        their rows are exactly zero).
    at_omega : float
        The frequency [rad/s] where it occurs.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if omega.size == 0 or not np.all(np.isfinite(omega)):
        raise RadiationFitError("check_passivity: omega must be a non-empty array of finite frequencies")
    active = np.flatnonzero(np.any(ss.c != 0, axis=1) | np.any(ss.b != 0, axis=0))
    if active.size == 0:
        return True, 0.0, float(omega[0])
    k = ss.transfer(omega)[:, active][:, :, active]
    herm = 0.5 * (k + np.conj(np.swapaxes(k, 1, 2)))
    lam = np.linalg.eigvalsh(herm)
    where = int(np.argmin(lam[:, 0]))
    min_eig = float(lam[where, 0])
    top = float(np.max(lam[:, -1]))
    return bool(min_eig >= -tol * max(top, 0.0)), min_eig, float(omega[where])


# --------------------------------------------------------------------------- helpers


def _check_omega(omega: np.ndarray, *, allow_zero: bool) -> None:
    if omega.ndim != 1 or omega.size < 2:
        raise RadiationFitError(f"omega must be a 1-D array of at least 2 frequencies [rad/s], "
                                f"found shape {omega.shape}")
    if not np.all(np.isfinite(omega)) or np.any(np.diff(omega) <= 0):
        raise RadiationFitError("omega must be finite and strictly increasing [rad/s]")
    if omega[0] < 0 or (omega[0] == 0 and not allow_zero):
        raise RadiationFitError(f"omega must be positive [rad/s], found omega[0] = {omega[0]}")


def _groups(nodes: list[int], edges: list[tuple[int, int]]) -> list[list[int]]:
    """Connected components of the coupling graph."""
    parent = {n: n for n in nodes}

    def root(n: int) -> int:
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    for i, j in edges:
        parent[root(i)] = root(j)
    out: dict[int, list[int]] = {}
    for n in nodes:
        out.setdefault(root(n), []).append(n)
    return list(out.values())


def _diagonal_blocks(a: np.ndarray) -> list[np.ndarray]:
    """Index sets of the diagonal blocks of a block-diagonal (after permutation) square matrix."""
    n = a.shape[0]
    nodes = list(range(n))
    rows, cols = np.nonzero(a)
    return [np.array(g) for g in _groups(nodes, list(zip(rows.tolist(), cols.tolist())))]
