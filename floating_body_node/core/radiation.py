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
residual is the complex misfit ``K_fit(i omega) - K_data(i omega)`` times a
weight ("Weighting" below) at the data frequencies up to ``omega_fit_max``
(default 2.4 rad/s; above it the crane-barge mesh of 1.25 m panels is
marginal).  No pseudo-data are added beyond the data: the unconstrained
linearised fit of Perez & Fossen (Levy / Sanathanan-Koerner) needs a
posteriori pole reflection and, on this barge, put nearly undamped poles above
the data range, and an unconstrained fit uses the poles that the data barely
see to bend the added mass inside the band at the price of a negative damping
outside it; both are excluded by the pole bounds and by fitting the poles with
passive residues ("Passivity").

Weighting
---------
The fit is meant to reproduce the motions.  A misfit ``dK`` changes the
dynamic stiffness by ``dZ = -i omega conj(dK)`` (time convention of the
database), hence the motions by ``-H dZ xi`` with ``H = Z^-1``, ``Z = -omega^2
(M + A) - i omega B + C``.  With ``mass`` and ``stiffness`` given, the misfit of
``K_ij`` is weighted by ``omega sqrt(|H_ii| |H_jj|)`` (the relative change of
the motions, to first order; ``H`` of the coupled system, so that a lightly
damped coupled mode, e.g. the payload pendulum coupled to roll, is seen), plus
``SENSITIVITY_FLOOR`` times the relative misfit ``|dK| / sqrt(|K_ii| |K_jj|)``
so that the kernel stays close to the data where the motions do not care.
For a group of coupled modes the passivity enforcement minimises the sum over
the group of ``|omega Shat^-1 H D Shat|^2`` (``D`` the misfit matrix, ``Shat =
diag(sqrt(|H_ii|))``): the misfits of ``K_22``, ``K_24``, ``K_44`` may cancel in
the motions.  Without ``mass`` and ``stiffness`` the weight is the relative
misfit, 1 in ``motion_band`` (default 0.3 - 1.4 rad/s) and
``OUT_OF_BAND_WEIGHT`` elsewhere.

A passive causal kernel satisfies the Kramers-Kronig relation ``A(omega) -
A_inf = (2/pi) PV int B(nu) / (nu^2 - omega^2) dnu``.  Where the database's
``A_inf`` does not (on the crane-barge database the added masses at finite
frequency imply ``A_inf`` lower by 0.8 % in heave, 0.5 % in pitch, 0.1 % in
roll), no passive fit reproduces ``A(omega)`` exactly: the response weighting
puts the unavoidable misfit where the motions do not feel it (the heave
motions then keep an error of about 0.55 %, against 1.6 % for a fit exact in
``B`` and consistent in ``A``).

Infinite-frequency added mass
-----------------------------
The BEM ``A_inf`` (a separate solve at infinite frequency) need not satisfy
the Kramers-Kronig relation with the finite-frequency data, and then no
passive kernel fits ``A(omega)``.  With ``consistent_added_mass_inf=True`` (the
default of :func:`fit_database`) the ``A_inf`` of a mode is replaced by the
value its own ``A(omega)``, ``B(omega)`` imply
(:func:`kramers_kronig_added_mass_inf`, the median over the fitted band) where
the data resolve it: its damping at ``omega_fit_max`` below ``KK_MAX_TAIL`` (20 %)
of its peak (the rest of the integral is carried by the ``1 / omega^2`` tail).
On the crane barge that is heave (-0.83 %, the estimates spread by 0.10 % over
the band), pitch (-0.54 %, 0.10 %) and roll (-0.13 %, 0.04 %); surge, sway and
yaw keep 30 % of their peak damping at 2.4 rad/s and the database's ``A_inf``.
A free
``A_inf`` parameter in the rational fit was tried and rejected: a pole near
the top of the band mimics ``i omega A_inf`` and the two trade off (roll's
damping R^2 fell to 0.87).  :attr:`RadiationStateSpace.added_mass_inf` holds
the ``A_inf`` that goes with the kernel; the time-domain model uses it, and
the frequency-domain reference (``rao``) keeps the database's ``A(omega)``,
``B(omega)``.

Passivity
---------
The Hermitian part of ``K_fit(i omega)`` restricted to each group of coupled
modes must be positive semi-definite at all frequencies, including the two
asymptotes (``Re K ~ c_0 omega^2`` as omega -> 0 and ``~ c_inf / omega^2`` as
omega -> inf).  For a single mode this is ``B_fit,ii(omega) >= 0``.

1. The poles of each diagonal coupling are refitted with residues constrained
   by ``Re K(i omega_g) >= 0`` on a log grid of ``FIT_PASSIVITY_POINTS``
   points (from ``omega_min / 10`` to 20 times the top of the band) and at
   both asymptotes: for fixed poles this is a least-squares problem with linear
   inequalities (Lawson & Hanson 1974, ch. 23, solved by NNLS); its active
   constraints enter Kaufman's Jacobian as equalities.
2. Then, poles fixed, the residues are perturbed (in the spirit of Gustavsen &
   Semlyen 2001) on a logarithmic grid from ``omega_min / 100`` to ``20`` times
   the top of the band, fine enough for a pole of damping ``zeta_min``:
   ``v^H Herm K(i omega) v >= 0`` is linear in the residues for a fixed ``v``,
   so it is imposed by cutting planes (the eigenvector of the most negative
   eigenvalue at each local minimum, located on the grid and refined by a
   scalar search), solving each time the quadratic programme "least increase
   of the weighted fit cost" (a least-distance problem, by NNLS).  This is
   done for each diagonal coupling, then for each group with its off-diagonal
   couplings.

Reciprocity
-----------
``A_ij = A_ji``, ``B_ij = B_ji`` hold for the exact potential flow solution; the
BEM matrices are only nearly symmetric (on the crane barge ``A_inf,24`` and
``A_inf,42`` differ by 20 %), and the time-domain model uses the database's
``A_inf``.  Symmetrizing the data would cost up to 0.5 deg of sway phase near
the pendulum-roll mode, so each ordered coupling is fitted to its own data
``K_ij = B_ij + i omega (A_ij - A_inf,ij)``; ``K_ij`` and ``K_ji`` share their
poles (each keeps its own block of states, as required for a realization
with one input and one output per block) and obey two more linear equalities:
equal ``lim s K(s) = K(t = 0+)`` and equal ``K'(0)``.  Their antisymmetric part,
which enters ``Herm K`` as ``i (Im K_ij - Im K_ji) / 2``, then vanishes like
``omega^3`` at 0 and ``1 / omega^3`` at infinity, faster than the diagonal
``omega^2`` and ``1 / omega^2``: without these two equalities no fit of both
from their own data can be passive at the ends of the frequency axis.

Data screening
--------------
BEM data can be wrong at some frequencies (irregular frequencies that the lid
does not remove, meshes too coarse for the shortest waves).  Such points are
not fitted (``screen_data=True``), coupling by coupling:

* physically impossible data: the damping matrix of ``(i, j)`` (``B_ii`` alone
  for a diagonal coupling, the 2 x 2 block of ``i`` and ``j`` otherwise), scaled
  to a unit diagonal peak, has an eigenvalue below ``-PSD_TOL``: a negative
  radiated power;
* outliers: a weighted misfit of ``K`` above ``OUTLIER_SIGMA`` robust standard
  deviations and a misfit above ``OUTLIER_FLOOR`` of the peak of ``|K|``,
  found after a first fit (up to ``omega_fit_max``) and refitted without them
  (up to three times).

:attr:`CouplingFit.omega_excluded` lists the frequencies not fitted (above
``omega_fit_max`` or screened out); the R^2 values are computed on those that
pass the screening (also above ``omega_fit_max``, where the fit extrapolates),
and ``r2_added_mass_all`` / ``r2_damping_all`` on all of them.  On the
crane-barge database the screening removes most frequencies above 2.3 rad/s
from the off-diagonal couplings (the 2 x 2 damping blocks are slightly
indefinite there, by up to 0.4 % of the scaled damping).

Fit quality of the kernel
-------------------------
``r2_kernel`` compares the fit's impulse response with the cosine transform of
the screened data, tapered to zero over the top 10 % of the band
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
    "kramers_kronig_added_mass_inf",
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
#: Weighting of the fit (module docstring, "Weighting").  Without mass and stiffness: the band
#: where the relative misfit counts fully [rad/s] (the default of fit_radiation(motion_band=...)),
#: its weight outside, and the floor of its reference magnitude as a fraction of the peak.
MOTION_BAND = (0.3, 1.4)
OUT_OF_BAND_WEIGHT = 0.1
REFERENCE_FLOOR = 0.05
#: With mass and stiffness: the weight of the relative misfit added to the response sensitivity,
#: the band where it counts fully [rad/s], its weight outside, and its reference floor.
SENSITIVITY_FLOOR = 0.01
SENSITIVITY_BAND = (0.2, 1.6)
SENSITIVITY_OUT_OF_BAND = 0.3
SENSITIVITY_REFERENCE_FLOOR = 0.02
#: fit_radiation(consistent_added_mass_inf=True) replaces A_inf of a mode by its Kramers-Kronig value
#: only where the mode's damping has fallen below this fraction of its peak at the top of the fitted
#: data (module docstring, "Infinite-frequency added mass").
KK_MAX_TAIL = 0.2
#: Top of the fitted data [rad/s] (the default of fit_radiation(omega_fit_max=...)).
OMEGA_FIT_MAX = 2.4
#: Points of the log grid of the passivity rows of the pole fit.
FIT_PASSIVITY_POINTS = 150
#: Function evaluations allowed per start of the pole optimisation.
FIT_MAX_NFEV = 400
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
        screened data ``B_ij``, on :func:`kernel_time_grid`.
    r2_added_mass, r2_damping : float
        R^2 of ``A_fit = A_inf + Im K_fit(i omega) / omega`` and of ``B_fit = Re
        K_fit(i omega)`` against the data ``A_ij``, ``B_ij`` at the frequencies
        that pass the data screening (also those above ``omega_fit_max``).
    poles : np.ndarray
        The ``order`` complex poles [rad/s], by increasing modulus.
    passivity_repaired : bool
        True if the passivity constraints moved the residues away from the
        unconstrained least-squares optimum for the final poles.
    omega_excluded : np.ndarray
        Frequencies [rad/s] not fitted: above ``omega_fit_max`` or left out by
        the data screening.
    r2_added_mass_all, r2_damping_all : float
        The same R^2 at all the frequencies of the data.
    r2_kernel_tail : float
        R^2 of ``K_fit(t)`` against the transform of the screened data continued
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
    added_mass_inf : np.ndarray or None
        (N, N) the ``A_inf`` that goes with this kernel in the Cummins equation
        (the data's, or its Kramers-Kronig value, ``fit_radiation(...,
        consistent_added_mass_inf=True)``); None if unknown (a hand-built system).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    couplings: tuple[CouplingFit, ...]
    added_mass_inf: np.ndarray | None = None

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

    def coefficients(self, omega: np.ndarray, added_mass_inf: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """Added mass and damping reconstructed from the fit, ``(A_fit, B_fit)``, each (n_omega, N, N).

        ``A_fit = A_inf + Im K_fit(i omega) / omega`` and ``B_fit = Re K_fit(i omega)``
        (``omega > 0``); ``A_inf`` is the system's own :attr:`added_mass_inf`
        unless given.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        if np.any(omega <= 0):
            raise RadiationFitError("coefficients: the added mass needs omega > 0")
        if added_mass_inf is None:
            if self.added_mass_inf is None:
                raise RadiationFitError("coefficients: this system carries no A_inf; pass added_mass_inf")
            added_mass_inf = self.added_mass_inf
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


def kramers_kronig_added_mass_inf(omega: np.ndarray, added_mass: np.ndarray, damping: np.ndarray,
                                  band: tuple[float, float]) -> tuple[float, float]:
    """``A_inf`` implied by tabulated ``A(omega)``, ``B(omega)`` of one coupling (Kramers-Kronig).

    ``A_inf = A(omega) - (2/pi) PV int_0^inf B(nu) / (nu^2 - omega^2) dnu`` at each
    data frequency in ``band``, written as the regular integral of ``(B(nu) -
    B(omega)) / (nu^2 - omega^2)`` (``PV int_0^inf dnu / (nu^2 - omega^2) = 0``),
    trapezoidal on the data (``B(0) = 0``), the ``nu = omega`` point by the slope
    of ``B``; above the top frequency ``B`` continues as ``B_top (top / nu)^2``
    (the law of a rational kernel), integrated exactly.

    Parameters
    ----------
    omega : np.ndarray
        (n_omega,) increasing positive frequencies [rad/s].
    added_mass, damping : np.ndarray
        (n_omega,) ``A_ij``, ``B_ij``.
    band : (float, float)
        The frequencies [rad/s] whose estimates are combined (their median).

    Returns
    -------
    a_inf : float
        The median of the estimates.
    spread : float
        Their 5 - 95 % range: about zero for data consistent with some ``A_inf``.
    """
    omega = np.asarray(omega, dtype=float)
    _check_omega(omega, allow_zero=False)
    nu = np.concatenate([[0.0], omega])
    b_nu = np.concatenate([[0.0], np.asarray(damping, dtype=float)])
    slope = np.gradient(b_nu, nu)
    top, b_top = omega[-1], float(b_nu[-1])
    estimates = []
    for k in np.flatnonzero((omega >= band[0]) & (omega <= band[1]) & (omega < top)):
        w, b_w = omega[k], b_nu[k + 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            f = (b_nu - b_w) / (nu ** 2 - w ** 2)
        f[k + 1] = slope[k + 1] / (2.0 * w)
        log = math.log((top + w) / (top - w)) / (2.0 * w)      # int_top^inf dnu / (nu^2 - w^2)
        tail = b_top * top ** 2 / w ** 2 * (log - 1.0 / top) - b_w * log
        estimates.append(added_mass[k] - (2.0 / np.pi) * (np.trapezoid(f, nu) + tail))
    if not estimates:
        raise RadiationFitError(f"kramers_kronig_added_mass_inf: no data frequency in the band {band} rad/s")
    estimates = np.array(estimates)
    return float(np.median(estimates)), float(np.percentile(estimates, 95) - np.percentile(estimates, 5))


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

    def asymptote_rows(self) -> np.ndarray:
        """(2, n_coef), see :func:`_asymptote_rows`."""
        return _asymptote_rows(self.omega_n, self.zeta, self.sigma)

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


def _basis_derivative(omega: np.ndarray, omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray,
                      coef: np.ndarray) -> np.ndarray:
    """(n_omega, n_theta) complex: derivatives of ``basis @ coef`` with respect to the pole parameters
    ``theta = (log omega_k, zeta_k, log sigma)`` at fixed residues."""
    m = omega_n.size
    s = 1j * omega[:, None]
    den = s ** 2 + 2.0 * zeta * omega_n * s + omega_n ** 2
    ca, cb = coef[0:2 * m:2], coef[1:2 * m:2]
    num = ca * omega_n * s + cb * omega_n ** 2
    d_den_dw = 2.0 * zeta * s + 2.0 * omega_n
    cols = [omega_n * ((ca * s + 2.0 * cb * omega_n) / den - num * d_den_dw / den ** 2),
            -num * 2.0 * omega_n * s / den ** 2]
    if sigma.size:
        sg = sigma[0]
        cols.append((coef[-1] * sg * s[:, 0] / (s[:, 0] + sg) ** 2)[:, None])
    return np.concatenate(cols, axis=1)


def _asymptote_rows(omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Rows (2, n_coef): ``Re K(i omega) ~ (row_0 @ coef) omega^2`` as omega -> 0 (given ``K(0) = 0``)
    and ``~ (row_1 @ coef) / omega^2`` as omega -> inf."""
    m = omega_n.size
    out = np.zeros((2, 2 * m + sigma.size))
    out[0, 0:2 * m:2] = 2.0 * zeta / omega_n ** 2
    out[0, 1:2 * m:2] = (1.0 - 4.0 * zeta ** 2) / omega_n ** 2
    out[1, 0:2 * m:2] = 2.0 * zeta * omega_n ** 2
    out[1, 1:2 * m:2] = -omega_n ** 2
    if sigma.size:
        out[:, -1] = [-1.0 / sigma[0] ** 2, sigma[0] ** 2]
    return out


def _asymptote_derivative(omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray,
                          coef: np.ndarray) -> np.ndarray:
    """(2, n_theta): derivatives of ``_asymptote_rows(...) @ coef`` with respect to ``theta``."""
    m = omega_n.size
    alpha, beta = coef[0:2 * m:2], coef[1:2 * m:2]
    out = np.zeros((2, 2 * m + sigma.size))
    out[0, :m] = -2.0 * (2.0 * zeta * alpha + (1.0 - 4.0 * zeta ** 2) * beta) / omega_n ** 2
    out[0, m:2 * m] = (2.0 * alpha - 8.0 * zeta * beta) / omega_n ** 2
    out[1, :m] = 2.0 * (2.0 * zeta * alpha - beta) * omega_n ** 2
    out[1, m:2 * m] = 2.0 * alpha * omega_n ** 2
    if sigma.size:
        out[:, -1] = [2.0 * coef[-1] / sigma[0] ** 2, 2.0 * coef[-1] * sigma[0] ** 2]
    return out


def _moment_rows(omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Rows (3, n_coef) giving, from the scaled residues, ``K(0)``, ``lim s K(s)`` and ``K'(0)``.

    A section ``omega_k (alpha_k s + beta_k omega_k) / (s^2 + 2 zeta_k omega_k s + omega_k^2)``
    contributes ``beta_k``, ``omega_k alpha_k`` and ``(alpha_k - 2 zeta_k beta_k) / omega_k``; the
    real pole ``rho sigma / (s + sigma)`` contributes ``rho``, ``rho sigma`` and ``-rho / sigma``.
    """
    m = omega_n.size
    rows = np.zeros((3, 2 * m + sigma.size))
    rows[0, 1:2 * m:2] = 1.0
    rows[1, 0:2 * m:2] = omega_n
    rows[2, 0:2 * m:2] = 1.0 / omega_n
    rows[2, 1:2 * m:2] = -2.0 * zeta / omega_n
    if sigma.size:
        rows[:, -1] = [1.0, sigma[0], -1.0 / sigma[0]]
    return rows


def _moment_derivative(omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """(3, n_theta): derivatives of ``_moment_rows(...) @ coef`` with respect to ``theta``."""
    m = omega_n.size
    alpha, beta = coef[0:2 * m:2], coef[1:2 * m:2]
    out = np.zeros((3, 2 * m + sigma.size))
    out[1, :m] = omega_n * alpha
    out[2, :m] = -(alpha - 2.0 * zeta * beta) / omega_n
    out[2, m:2 * m] = -2.0 * beta / omega_n
    if sigma.size:
        out[1, -1] = coef[-1] * sigma[0]
        out[2, -1] = coef[-1] / sigma[0]
    return out


def _lsi(lhs: np.ndarray, rhs: np.ndarray, g: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``argmin |lhs z - rhs|`` subject to ``g z >= h``, and the indices of the active constraints.

    Lawson & Hanson (1974), ch. 23: the problem is turned into a least-distance
    problem and solved by non-negative least squares.  The constraints must be
    feasible (``z = 0`` is, for the passivity rows of the pole fit; if they are
    not, the unconstrained solution is returned); they are scaled to unit norm
    first.
    """
    u, sv, vt = np.linalg.svd(lhs, full_matrices=False)
    keep = sv > 1e-12 * sv[0]
    u, sv, vt = u[:, keep], sv[keep], vt[keep]
    z_of_y = vt.T / sv                        # z = z_of_y @ (y + u^T rhs)
    y0 = u.T @ rhs
    e = g @ z_of_y
    norm = np.linalg.norm(e, axis=1)
    rows = np.flatnonzero(norm > 1e-300)
    e = e[rows] / norm[rows, None]
    f = (h[rows] - g[rows] @ (z_of_y @ y0)) / norm[rows]
    if np.all(f <= 0.0):                      # the unconstrained solution is feasible
        return z_of_y @ y0, np.zeros(0, int)
    mat = np.vstack([e.T, f[None]])
    target = np.zeros(mat.shape[0])
    target[-1] = 1.0
    x, _ = optimize.nnls(mat, target, maxiter=20 * mat.shape[1])
    r = mat @ x - target
    if abs(r[-1]) < 1e-14:                    # numerically infeasible: keep the unconstrained solution
        return z_of_y @ y0, np.zeros(0, int)
    return z_of_y @ (y0 - r[:-1] / r[-1]), rows[x > 0.0]


class _PassivityRows:
    """Linear inequalities ``G(theta) coef >= 0`` that keep a diagonal unit passive while its poles are
    fitted: ``Re K(i omega_g) >= 0`` on ``grid`` and at both asymptotes."""

    def __init__(self, grid: np.ndarray) -> None:
        self.grid = grid

    def rows(self, omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = np.vstack([_basis(self.grid, omega_n, zeta, sigma).real, _asymptote_rows(omega_n, zeta, sigma)])
        return g, np.zeros(g.shape[0])

    def derivative(self, omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray, coef: np.ndarray,
                   which: np.ndarray) -> np.ndarray:
        """(which.size, n_theta): derivatives of ``(G coef)[which]`` with respect to ``theta``."""
        full = np.vstack([_basis_derivative(self.grid, omega_n, zeta, sigma, coef).real,
                          _asymptote_derivative(omega_n, zeta, sigma, coef)])
        return full[which]


@dataclass
class _UnitFit:
    """A fitted unit, with what the passivity step needs: a diagonal coupling ``(i, i)``, or the pair
    ``(i, j)``, ``(j, i)`` (``i < j``) whose two models share their poles."""

    i: int
    j: int
    models: list[_Rational]   # one per output: [(i, i)] or [(i, j), (j, i)]
    null: np.ndarray          # (n_out n_coef, n_z): stacked residues = null @ z
    lhs: np.ndarray           # (n_rows, n_z) weighted least-squares matrix
    rhs: np.ndarray           # (n_rows,)
    z_opt: np.ndarray         # unconstrained optimum for these poles
    z_fit: np.ndarray         # the residues of the fit (constrained on the coarse grid)
    used: np.ndarray          # (n_omega,) bool, the frequencies fitted
    theta: np.ndarray         # the pole parameters (warm start of a refit)
    repaired: bool = False

    @property
    def outputs(self) -> list[tuple[int, int]]:
        return [(self.i, self.j)] if self.i == self.j else [(self.i, self.j), (self.j, self.i)]

    def model(self, i: int, j: int) -> _Rational:
        return self.models[self.outputs.index((i, j))]

    def set_z(self, z: np.ndarray) -> None:
        coef = self.null @ z
        n = self.models[0].coef.size
        for k, model in enumerate(self.models):
            model.coef = coef[k * n:(k + 1) * n]


class _CouplingProblem:
    """Variable-projection least squares for one unit (:class:`_UnitFit`).

    ``k_data`` and ``weight`` are (n_out, n_rows): the complex data of each
    output and the weight of its misfit ``|K_fit - K_data|`` at each row.  The
    stacked residues of the outputs obey ``E(theta) coef = 0`` (``constraints``)
    and, if ``passivity`` is set, ``G(theta) coef >= 0``; for fixed poles they
    solve that (in)equality-constrained linear least-squares problem.
    """

    def __init__(self, omega: np.ndarray, k_data: np.ndarray, weight: np.ndarray, order: int,
                 band: tuple[float, float], zeta_min: float) -> None:
        self.omega = omega
        self.n_out = k_data.shape[0]
        self.m = order // 2
        self.odd = bool(order % 2)
        self.n_coef = order
        self.band = band
        self.zeta_min = zeta_min
        self.weight = weight
        self.rhs = np.concatenate([np.concatenate([k.real * w, k.imag * w]) for k, w in zip(k_data, weight)])
        self.passivity: _PassivityRows | None = None
        self._cache: tuple | None = None

    def unpack(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = self.m
        return np.exp(theta[:m]), theta[m:2 * m], np.exp(theta[2 * m:])

    def constraints(self, theta: np.ndarray) -> np.ndarray:
        """``E`` (n_con, n_out n_coef): ``K(0) = 0`` for each output and, for a pair, equal
        ``lim s K(s)`` and equal ``K'(0)`` (module docstring, "Reciprocity")."""
        rows = _moment_rows(*self.unpack(theta))
        if self.n_out == 1:
            return rows[:1]
        zero = np.zeros_like(rows[0])
        return np.array([np.r_[rows[0], zero], np.r_[zero, rows[0]], np.r_[rows[1], -rows[1]],
                         np.r_[rows[2], -rows[2]]])

    def _constraint_derivative(self, theta: np.ndarray, coef: np.ndarray) -> np.ndarray | None:
        """``d(E coef) / d theta`` (n_con, n_theta), or None where ``E`` does not depend on ``theta``."""
        if self.n_out == 1:
            return None
        poles = self.unpack(theta)
        d = [_moment_derivative(*poles, coef[k * self.n_coef:(k + 1) * self.n_coef]) for k in range(2)]
        zero = np.zeros(theta.size)
        return np.array([zero, zero, d[0][1] - d[1][1], d[0][2] - d[1][2]])

    def _weighted(self, values: list[np.ndarray]) -> np.ndarray:
        """Weighted real rows of per-output complex values [(n_rows, p)] * n_out: (2 n_out n_rows, n_out p),
        block diagonal."""
        n, p = self.omega.size, values[0].shape[1]
        out = np.zeros((2 * self.n_out * n, self.n_out * p))
        for k, (v, w) in enumerate(zip(values, self.weight)):
            out[2 * k * n:(2 * k + 1) * n, k * p:(k + 1) * p] = v.real * w[:, None]
            out[(2 * k + 1) * n:(2 * k + 2) * n, k * p:(k + 1) * p] = v.imag * w[:, None]
        return out

    def _solve(self, theta: np.ndarray) -> tuple:
        """For poles ``theta``: ``z``, the matrix in ``z``, the residual, the range basis ``U`` of the
        matrix restricted to the active constraints, the matrix in the stacked residues, the null basis,
        the stacked residues, and the active constraint matrix with its ``theta``-derivative."""
        key = theta.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        poles = self.unpack(theta)
        basis = _basis(self.omega, *poles)
        full = self._weighted([basis] * self.n_out)
        e = self.constraints(theta)
        null = linalg.null_space(e)
        lhs = full @ null
        if self.passivity is None:
            u, sv, vt = np.linalg.svd(lhs, full_matrices=False)
            keep = sv > 1e-12 * sv[0]
            z = vt[keep].T @ ((u[:, keep].T @ self.rhs) / sv[keep])
            active = np.zeros(0, int)
        else:
            g, h = self.passivity.rows(*poles)
            z, active = _lsi(lhs, self.rhs, g @ null, h)
        coef = null @ z
        d_e = self._constraint_derivative(theta, coef)
        if active.size:
            e = np.vstack([e, g[active]])
            d_active = self.passivity.derivative(*poles, coef, active)
            d_e = np.vstack([np.zeros((e.shape[0] - active.size, theta.size)) if d_e is None else d_e, d_active])
            free = linalg.null_space(e)
            u = linalg.orth(full @ free) if free.shape[1] else np.zeros((lhs.shape[0], 0))
        else:
            u = linalg.orth(lhs)
        out = (z, lhs, lhs @ z - self.rhs, u, full, null, coef, e, d_e)
        self._cache = (key, out)
        return out

    def solve_linear(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z, lhs, _, _, _, null, *_ = self._solve(theta)
        return z, lhs, null

    def residual(self, theta: np.ndarray) -> np.ndarray:
        return self._solve(theta)[2]

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Kaufman's variable-projection Jacobian ``P_perp (d Phi / d theta) z``, ``Phi = M null(E)``.

        ``E`` holds the equality constraints and, with passivity rows, the active
        inequalities.  Where ``E`` depends on the poles, the null basis moves as
        ``d null = -pinv(E) dE null`` (the projection of the current basis on the
        new null space), which adds ``-M pinv(E) (dE coef)`` to the derivative
        ``(dM) coef`` at fixed residues; the same holds for the particular
        solution of active inequalities with a non-zero bound.
        """
        _, _, _, u, full, _, coef, e, d_e = self._solve(theta)
        poles = self.unpack(theta)
        d = [_basis_derivative(self.omega, *poles, coef[k * self.n_coef:(k + 1) * self.n_coef])
             for k in range(self.n_out)]
        dm_z = self._weighted(d)
        dm_z = dm_z.reshape(dm_z.shape[0], self.n_out, theta.size).sum(axis=1)
        if d_e is not None:
            dm_z = dm_z - full @ (np.linalg.pinv(e) @ d_e)
        return dm_z - u @ (u.T @ dm_z)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo_w, hi_w = np.log(self.band[0]), np.log(self.band[1])
        m, n_real = self.m, int(self.odd)
        lower = np.concatenate([np.full(m, lo_w), np.full(m, self.zeta_min), np.full(n_real, lo_w)])
        upper = np.concatenate([np.full(m, hi_w), np.full(m, 1.0), np.full(n_real, hi_w)])
        return lower, upper

    def starts(self, magnitude: np.ndarray) -> list[np.ndarray]:
        """Deterministic starting poles: spread over where ``magnitude`` (|K| at the rows) lives,
        and over the whole band."""
        weight = np.cumsum(magnitude)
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

    def fit(self, starts: list[np.ndarray]) -> tuple[np.ndarray, float]:
        """The best pole parameters, and their cost, from the starting sets ``starts``."""
        lower, upper = self.bounds()
        best = None
        for theta0 in starts:
            sol = optimize.least_squares(self.residual, np.clip(theta0, lower, upper), jac=self.jacobian,
                                         bounds=(lower, upper), method="trf", x_scale=1.0, ftol=1e-12,
                                         xtol=1e-12, gtol=1e-12, max_nfev=FIT_MAX_NFEV)
            if best is None or sol.cost < best.cost:
                best = sol
        return best.x, float(best.cost)


def _fit_unit(i: int, j: int, omega: np.ndarray, k_data: np.ndarray, weight: np.ndarray, used: np.ndarray,
              order: int, band: tuple[float, float], zeta_min: float, warm: _UnitFit | None = None,
              passivity: _PassivityRows | None = None) -> _UnitFit:
    """Fit the outputs ``k_data`` (n_out, n_omega) with weights (n_out, n_omega) on the frequencies ``used``.

    Without ``warm``, from the deterministic starting sets; with it, from its
    poles (a refit after the screening dropped a few frequencies).  With
    ``passivity``, the residues are constrained by it and the starts are those
    of the unconstrained fit plus ``warm``'s poles.
    """
    problem = _CouplingProblem(omega[used], k_data[:, used], weight[:, used], order, band, zeta_min)
    starts = problem.starts(np.abs(k_data[:, used]).sum(axis=0))
    if warm is not None and passivity is None:
        starts = [warm.theta]
    elif warm is not None:
        starts = starts + [warm.theta]
    problem.passivity = passivity
    theta, _ = problem.fit(starts)
    z_fit = problem.solve_linear(theta)[0].copy()
    problem.passivity = None
    z, lhs, null = problem.solve_linear(theta)
    wn, zeta, sigma = problem.unpack(theta)
    coef = null @ z_fit
    models = [_Rational(wn, zeta, sigma, coef[k * order:(k + 1) * order]) for k in range(k_data.shape[0])]
    return _UnitFit(i, j, models, null, lhs, problem.rhs, z.copy(), z_fit, used.copy(), theta)


def _outliers(unit: _UnitFit, omega: np.ndarray, k_data: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Frequencies where the data of ``unit`` (n_out, n_omega) depart from its fit far more than the rest do.

    A point is an outlier if, for one output, its weighted misfit ``weight |K_fit -
    K_data|`` (weights (n_out, n_omega), those of the fit) exceeds
    ``OUTLIER_SIGMA`` robust standard deviations (1.4826 x the median over the
    frequencies used) and its misfit exceeds ``OUTLIER_FLOOR`` of the peak of
    ``|K_data|``.
    """
    flags = np.zeros(omega.size, bool)
    for model, k, w in zip(unit.models, k_data, weight):
        misfit = np.abs(model.response(omega) - k)
        sigma = 1.4826 * float(np.median((w * misfit)[unit.used]))
        floor = OUTLIER_FLOOR * float(np.max(np.abs(k[unit.used])))
        flags |= (w * misfit > OUTLIER_SIGMA * sigma) & (misfit > floor)
    return flags


def _inverse_impedance(omega: np.ndarray, added_mass: np.ndarray, damping: np.ndarray, mass: np.ndarray,
                       stiffness: np.ndarray) -> np.ndarray:
    """(n_omega, N, N): ``H = Z^-1``, ``Z = -omega^2 (M + A) - i omega B + C``.

    A misfit ``dK_ii`` changes the motion of mode ``i`` by the relative amount
    ``omega |H_ii| |dK_ii|`` to first order (``dZ = -i omega conj(dK)`` in the
    database's time convention); ``H`` holds the coupled modes (e.g. a lightly
    damped pendulum mode), which the diagonal impedance alone would miss.
    """
    w = omega[:, None, None]
    z = -w ** 2 * (mass[None] + added_mass) - 1j * w * damping + stiffness[None]
    try:
        h = np.linalg.inv(z)
    except np.linalg.LinAlgError:
        raise RadiationFitError("fit_radiation: the impedance -omega^2 (M + A) - i omega B + C is singular at "
                                "some frequency; check mass and stiffness") from None
    return h


def _relative_weights(omega: np.ndarray, k_own: np.ndarray, outputs: list[tuple[int, int]],
                      band: tuple[float, float], out_of_band: float, floor: float) -> np.ndarray:
    """(n_out, n_omega): ``w / max(ref, floor max(ref))``, ``ref = sqrt(|K_ii| |K_jj|)``, ``w = 1`` in
    ``band`` and ``out_of_band`` elsewhere: the weights of the relative misfit of each output."""
    in_band = (omega >= band[0]) & (omega <= band[1])
    weight = np.where(in_band, 1.0, out_of_band)
    out = []
    for i, j in outputs:
        ref = np.sqrt(np.abs(k_own[:, i, i]) * np.abs(k_own[:, j, j]))
        out.append(weight / np.maximum(ref, floor * ref.max()))
    return np.array(out)


def _fit_weights(omega: np.ndarray, k_own: np.ndarray, outputs: list[tuple[int, int]],
                 motion_band: tuple[float, float], sensitivity: np.ndarray | None) -> np.ndarray:
    """(n_out, n_omega) weights of the misfit ``|K_fit - K_data|`` of each output (module docstring).

    With ``sensitivity`` (n_omega, N), ``sqrt(s_i s_j)`` (the relative change of
    the motions, to first order) plus ``SENSITIVITY_FLOOR`` times the relative
    misfit (:func:`_sensitivity_floor`); without, the relative misfit weighing 1
    in ``motion_band`` and ``OUT_OF_BAND_WEIGHT`` outside.
    """
    if sensitivity is None:
        return _relative_weights(omega, k_own, outputs, motion_band, OUT_OF_BAND_WEIGHT, REFERENCE_FLOOR)
    response = np.array([np.sqrt(sensitivity[:, i] * sensitivity[:, j]) for i, j in outputs])
    return np.hypot(response, _sensitivity_floor(omega, k_own, outputs))


def _sensitivity_floor(omega: np.ndarray, k_own: np.ndarray, outputs: list[tuple[int, int]]) -> np.ndarray:
    """(n_out, n_omega): the relative-misfit part of the response weighting (module docstring)."""
    return SENSITIVITY_FLOOR * _relative_weights(omega, k_own, outputs, SENSITIVITY_BAND, SENSITIVITY_OUT_OF_BAND,
                                                 SENSITIVITY_REFERENCE_FLOOR)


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
    """Log grid with 128 points per half-power width of a pole of damping ``zeta_min`` (the smallest
    eigenvalue of a nearly singular group, e.g. sway and roll, has much sharper dips than one pole)."""
    lo = min(omega[0], band[0]) / 100.0
    hi = 20.0 * max(omega[-1], band[1])
    ratio = 1.0 + zeta_min / 128.0
    n = int(math.ceil(math.log(hi / lo) / math.log(ratio))) + 1
    return np.unique(np.concatenate([np.geomspace(lo, hi, n), omega]))


def _fit_grid(omega: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """The coarse log grid of the passivity rows of the pole fit (``FIT_PASSIVITY_POINTS`` points)."""
    return np.geomspace(min(omega[0], band[0]) / 10.0, 20.0 * max(omega[-1], band[1]), FIT_PASSIVITY_POINTS)


def _enforce_passivity(dofs: list[int], units: list[_UnitFit], grid: np.ndarray, dof_scale: np.ndarray,
                       cost: tuple[np.ndarray, np.ndarray] | None = None, max_iter: int = 40) -> None:
    """Perturb the residues of ``units`` (poles fixed) so that Herm K over ``dofs`` is PSD; in place.

    Cutting planes: at each local minimum of the smallest eigenvalue (located
    on ``grid``, then refined by a bounded scalar search) and at the two
    asymptotes, a violated ``v^H Herm K v >= margin`` is added, and the least
    increase of the fit cost under all cuts so far is solved for (a
    least-distance problem, by NNLS as in :func:`_lsi`), the first cuts being
    those of the residues of the fit.  The cost is ``|lhs z - rhs|^2`` in
    the stacked ``z`` of the units: ``cost`` if given (:func:`_group_cost`),
    else the sum of the units' own costs.  For a pair ``(i, j)``, ``(j, i)``,
    ``Herm K_ij = (Re K_ij + Re K_ji) / 2 + i (Im K_ij - Im K_ji) / 2``; the
    imaginary part vanishes faster than the real parts at both asymptotes (the
    constraints of :class:`_CouplingProblem`), so the asymptotic cuts hold the
    real parts only.
    """
    pos = {d: k for k, d in enumerate(dofs)}
    n = len(dofs)
    scale = 1.0 / np.sqrt(dof_scale[dofs])
    sizes = [u.z_fit.size for u in units]
    starts = np.cumsum([0] + sizes)
    # whitening: the cost is |w - w*|^2 + const with w = S V^T z, per unit (block diagonal) or for the
    # group's cost
    blocks = [(u.lhs, u.rhs) for u in units] if cost is None else [cost]
    to_z, of_z, w_opt = [], [], []
    for lhs, rhs in blocks:
        u_, sv, vt = np.linalg.svd(lhs, full_matrices=False)
        keep = sv > 1e-12 * sv[0]
        w_opt.append(np.where(keep, u_.T @ rhs, 0.0))         # = S V^T z*, z* the least-squares optimum
        sv = np.maximum(sv, 1e-8 * sv[0])
        to_z.append(vt.T / sv)
        of_z.append(sv[:, None] * vt)
    to_z, of_z, w_opt = linalg.block_diag(*to_z), linalg.block_diag(*of_z), np.concatenate(w_opt)
    z_fit = np.concatenate([u.z_fit for u in units])
    to_coef = []                              # per unit, per output: (n_coef, n_w)
    for u, a, b in zip(units, starts[:-1], starts[1:]):
        full = u.null @ to_z[a:b]
        n_coef = u.models[0].coef.size
        to_coef.append([full[k * n_coef:(k + 1) * n_coef] for k in range(len(u.models))])

    def unit_rows(maps: list[np.ndarray], values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows (n_eval, n_w) of the real and of the imaginary part of the Hermitian entry of a unit."""
        if len(maps) == 1:
            return (values @ maps[0]).real, np.zeros((values.shape[0], maps[0].shape[1]))
        k_ij, k_ji = values @ maps[0], values @ maps[1]
        return 0.5 * (k_ij.real + k_ji.real), 0.5 * (k_ij.imag - k_ji.imag)

    def rows(omegas: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        return [unit_rows(maps, u.models[0].basis(omegas)) for u, maps in zip(units, to_coef)]

    def asymptote_rows(k: int) -> list[tuple[np.ndarray, np.ndarray]]:
        out = []
        for u, maps in zip(units, to_coef):
            re = sum(m.asymptote_rows()[k:k + 1] @ t for m, t in zip(u.models, maps)) / len(maps)
            out.append((re, np.zeros_like(re)))
        return out

    grid_rows = rows(grid)

    def hermitian(w: np.ndarray, u_rows: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        """Diagonally scaled Herm K (n_eval, n, n), complex."""
        h = np.zeros((u_rows[0][0].shape[0], n, n), dtype=complex)
        for u, (re, im) in zip(units, u_rows):
            val = re @ w + 1j * (im @ w)
            p, q = pos[u.i], pos[u.j]
            h[:, p, q] = val
            h[:, q, p] = np.conj(val)
        return h * scale[None, :, None] * scale[None, None, :]

    def smallest(w: np.ndarray, u_rows: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h = hermitian(w, u_rows)
        lam, vec = np.linalg.eigh(h)
        return lam[:, 0], vec[:, :, 0], h

    def cut(w: np.ndarray, u_rows: list) -> tuple[np.ndarray, float] | None:
        """The cut ``g @ w >= margin`` at one evaluation point, if it is violated."""
        lam, vec, h = smallest(w, u_rows)
        if lam[0] >= -_PASSIVITY_TOL:
            return None
        v = vec[0] * scale
        g = np.zeros(w.size)
        for u, (re, im) in zip(units, u_rows):
            p, q = pos[u.i], pos[u.j]
            if p == q:
                g += abs(v[p]) ** 2 * re[0]
            else:
                x = np.conj(v[p]) * v[q]
                g += 2.0 * (x.real * re[0] - x.imag * im[0])
        norm = float(np.linalg.norm(g))
        if norm == 0.0:
            return None
        margin = _PASSIVITY_MARGIN * float(np.sum(np.abs(vec[0]) ** 2 * np.abs(np.diagonal(h[0]).real)))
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
            found.append(cut(w, asymptote_rows(k)))
        return [c for c in found if c is not None]

    w = of_z @ z_fit
    cuts_g: list[np.ndarray] = []
    cuts_h: list[float] = []
    for _ in range(max_iter):
        cuts = new_cuts(w)
        if not cuts:
            break
        cuts_g += [g for g, _ in cuts]
        cuts_h += [h for _, h in cuts]
        # the nearest point to w* that satisfies all the cuts so far (a least-distance problem)
        w = _lsi(np.eye(w.size), w_opt, np.array(cuts_g), np.array(cuts_h))[0]
    else:
        if new_cuts(w):
            warnings.warn(f"fit_radiation: passivity enforcement of modes {dofs} did not converge in "
                          f"{max_iter} iterations; check_passivity reports the residual violation",
                          RuntimeWarning, stacklevel=3)
    z = to_z @ w
    for u, a, b in zip(units, starts[:-1], starts[1:]):
        u.repaired = u.repaired or bool(cuts_g) or not np.allclose(u.z_fit, u.z_opt)
        u.set_z(z[a:b])
        u.z_fit = z[a:b]


def _group_cost(units: list[_UnitFit], omega: np.ndarray, data: dict, floor: dict,
                response: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The response-weighted cost of a group of coupled modes, ``|lhs z - rhs|^2`` in the stacked ``z``.

    ``D(omega)``, the misfit matrix of the group's couplings, moves the motions
    by ``omega H D xi`` to first order, ``H`` (n_omega, n, n) being the group's
    block of the inverse impedance.  With the motions scaled as
    ``Shat = diag(sqrt(|H_ii|))`` (the scaling of the units' own weights), the
    cost sums ``|omega Shat^-1 H D Shat|^2`` and the relative misfits of
    :func:`_sensitivity_floor` (``floor``), on the frequencies all the units
    used.  Unlike the sum of the units' own costs, it sees that the misfits of
    ``K_ii``, ``K_ij``, ``K_jj`` add up or cancel in the motions (e.g. along the
    non-radiating combination of sway and roll).
    """
    used = np.logical_and.reduce([u.used for u in units])
    w = omega[used]
    sizes = [u.z_fit.size for u in units]
    starts = np.cumsum([0] + sizes)
    dofs = sorted({u.i for u in units} | {u.j for u in units})
    pos = {d: k for k, d in enumerate(dofs)}
    maps, values, rel = {}, {}, {}
    for u, a, b in zip(units, starts[:-1], starts[1:]):
        basis = u.models[0].basis(w)
        n_coef = basis.shape[1]
        for k, key in enumerate(u.outputs):
            m = np.zeros((w.size, starts[-1]), dtype=complex)
            m[:, a:b] = basis @ u.null[k * n_coef:(k + 1) * n_coef]
            maps[key] = m
            values[key] = data[(u.i, u.j)][k, used]
            rel[key] = floor[(u.i, u.j)][k, used]
    blocks, targets = [], []
    size = np.abs(np.diagonal(response[used], axis1=1, axis2=2))      # (n_used, n): |H_dd|
    for (p, q) in maps:
        # omega (H D)_pq sqrt(|H_qq| / |H_pp|), (H D)_pq = sum_c H_pc D_cq over the fitted couplings (c, q)
        f = w * np.sqrt(size[:, pos[q]] / size[:, pos[p]])
        m = sum((f * response[used, pos[p], pos[c]])[:, None] * maps[(c, q2)] for (c, q2) in maps if q2 == q)
        y = sum(f * response[used, pos[p], pos[c]] * values[(c, q2)] for (c, q2) in maps if q2 == q)
        blocks += [m, rel[(p, q)][:, None] * maps[(p, q)]]
        targets += [y, rel[(p, q)] * values[(p, q)]]
    m = np.concatenate(blocks)
    y = np.concatenate(targets)
    return np.concatenate([m.real, m.imag]), np.concatenate([y.real, y.imag])


# --------------------------------------------------------------------------- the fit


def fit_radiation(omega: np.ndarray, added_mass: np.ndarray, damping: np.ndarray, added_mass_inf: np.ndarray,
                  wetted_dof: np.ndarray | None = None, *, order: int | Mapping[tuple[int, int], int] = 8,
                  zeta_min: float = 0.05, threshold: float = 1e-6,
                  pole_band: tuple[float, float] | None = None, screen_data: bool = True,
                  mass: np.ndarray | None = None, stiffness: np.ndarray | None = None,
                  motion_band: tuple[float, float] = MOTION_BAND,
                  omega_fit_max: float | None = OMEGA_FIT_MAX,
                  consistent_added_mass_inf: bool = False) -> RadiationStateSpace:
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
        default of 8 for the couplings not listed (``(i, j)`` and ``(j, i)`` share
        their poles; a value given for either is used).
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
    mass, stiffness : np.ndarray or None
        (N, N) generalized mass ``M`` and restoring ``C`` (the database's), both
        or neither.  With them the misfit is weighted by the sensitivity of the
        motions to it (module docstring, "Weighting"), which is what makes the
        fit reproduce the RAOs; without, by the relative misfit in
        ``motion_band``.
    motion_band : (float, float)
        Without ``mass`` and ``stiffness``: the frequencies [rad/s] where the
        relative misfit weighs 1 (elsewhere ``OUT_OF_BAND_WEIGHT``).
    omega_fit_max : float or None
        Data above this frequency [rad/s] are not fitted (None: all are); the
        passivity enforcement still covers all frequencies.
    consistent_added_mass_inf : bool
        Replace ``A_inf`` of the modes whose data resolve it by the value that
        ``A(omega)``, ``B(omega)`` imply (module docstring, "Infinite-frequency
        added mass"); the result's ``added_mass_inf`` is the one the model must
        use with this kernel.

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
    motion_band = (float(motion_band[0]), float(motion_band[1]))
    if not 0.0 <= motion_band[0] < motion_band[1]:
        raise RadiationFitError(f"fit_radiation: motion_band must be 0 <= low < high [rad/s], found {motion_band}")
    in_fit = np.ones(omega.size, bool) if omega_fit_max is None else omega <= omega_fit_max
    if (mass is None) != (stiffness is None):
        raise RadiationFitError("fit_radiation: give both mass and stiffness (for the response weighting) "
                                "or neither")
    sensitivity = None
    if mass is not None:
        mass = np.asarray(mass, dtype=float)
        stiffness = np.asarray(stiffness, dtype=float)
        if mass.shape != (n_dof, n_dof) or stiffness.shape != (n_dof, n_dof):
            raise RadiationFitError(f"fit_radiation: mass and stiffness must be ({n_dof}, {n_dof}), "
                                    f"found {mass.shape} and {stiffness.shape}")
        if not (np.all(np.isfinite(mass)) and np.all(np.isfinite(stiffness))):
            raise RadiationFitError("fit_radiation: mass and stiffness must be finite")
        inverse_impedance = _inverse_impedance(omega, added_mass, damping, mass, stiffness)
        sensitivity = omega[:, None] * np.abs(np.diagonal(inverse_impedance, axis1=1, axis2=2))

    def order_of(i: int, j: int) -> int:
        if isinstance(order, Mapping):
            value = order.get((i, j), order.get((j, i), 8))
        else:
            value = order
        if int(value) != value or value < 2:
            raise RadiationFitError(f"fit_radiation: the order of coupling ({i}, {j}) must be an integer >= 2, "
                                    f"found {value}")
        return int(value)

    added_mass_inf = added_mass_inf.copy()
    if consistent_added_mass_inf:
        top = int(np.flatnonzero(in_fit)[-1])
        for d in np.flatnonzero(wetted):
            b_d = damping[:, d, d]
            if np.abs(b_d).max() > 0 and abs(b_d[top]) <= KK_MAX_TAIL * np.abs(b_d).max():
                added_mass_inf[d, d] = kramers_kronig_added_mass_inf(omega, added_mass[:, d, d], b_d,
                                                                     (omega[0], omega[top]))[0]
    # each ordered coupling is fitted to its own data (module docstring, "Reciprocity")
    k_own = damping + 1j * omega[:, None, None] * (added_mass - added_mass_inf[None])
    b_sym = 0.5 * (damping + np.swapaxes(damping, 1, 2))
    peak = np.abs(k_own).max(axis=0)     # (N, N)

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
    screened: dict[tuple[int, int], np.ndarray] = {}
    for group in _groups(sorted(kept_diag), [p for p in pairs if p[0] != p[1]]):
        members = [p for p in pairs if p[0] in group]
        outputs = {(i, j): [(i, j)] if i == j else [(i, j), (j, i)] for i, j in members}
        data = {key: np.array([k_own[:, p, q] for p, q in outputs[key]]) for key in members}
        weights = {key: _fit_weights(omega, k_own, outputs[key], motion_band, sensitivity) for key in members}
        floor = {key: _sensitivity_floor(omega, k_own, outputs[key]) for key in members}
        physical = {(i, j): _physical(sorted({i, j}), b_sym, dof_scale) if screen_data
                    else np.ones(omega.size, bool) for i, j in members}
        valid = dict(physical)            # the screened data, also above omega_fit_max (for the report)
        fitted: dict[tuple[int, int], _UnitFit] = {}
        for _ in range(4 if screen_data else 1):
            used = {key: valid[key] & in_fit for key in members}
            for key in members:
                if used[key].sum() < max(8, omega.size // 4):
                    raise RadiationFitError(
                        f"fit_radiation: only {int(used[key].sum())} of {omega.size} frequencies of coupling "
                        f"{key} pass the data screening (damping matrix positive semi-definite, no "
                        "outliers) and omega_fit_max; the BEM data are not usable: check the mesh and the "
                        "irregular-frequency lid, or pass screen_data=False")
            fitted = {(i, j): _fit_unit(i, j, omega, data[(i, j)], weights[(i, j)], used[(i, j)], order_of(i, j),
                                        band, zeta_min, fitted.get((i, j))) for i, j in members}
            if not screen_data:
                break
            # outliers are looked for where the fit has data, not where it extrapolates
            new_valid = {key: physical[key] & ~(_outliers(unit, omega, data[key], weights[key]) & in_fit)
                         for key, unit in fitted.items()}
            if all(np.array_equal(new_valid[key], valid[key]) for key in members):
                break
            valid = new_valid
        # passivity (module docstring, "Passivity"): the poles of the diagonal couplings are refitted
        # with passive residues, each is made exactly passive, then the group with its pairs
        fit_grid = _fit_grid(omega, band)
        for i, j in members:
            if i == j:
                fitted[(i, i)] = _fit_unit(i, i, omega, data[(i, i)], weights[(i, i)], fitted[(i, i)].used,
                                           order_of(i, i), band, zeta_min, fitted[(i, i)],
                                           _PassivityRows(fit_grid))
                _enforce_passivity([i], [fitted[(i, i)]], grid, dof_scale)
        if len(members) > 1:
            group_units = [fitted[key] for key in members]
            cost = None if sensitivity is None else \
                _group_cost(group_units, omega, data, floor, inverse_impedance[:, group][:, :, group])
            _enforce_passivity(group, group_units, grid, dof_scale, cost)
        units.update(fitted)
        screened.update(valid)

    # report and realization
    t = kernel_time_grid(omega)
    ordered = sorted(list(pairs) + [(j, i) for i, j in pairs if i != j])
    fits, blocks = [], []
    for i, j in ordered:
        unit = units[(min(i, j), max(i, j))]
        model, used = unit.model(i, j), screened[(min(i, j), max(i, j))]
        k_fit = model.response(omega)
        a_fit = added_mass_inf[i, j] + k_fit.imag / omega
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
            omega_excluded=omega[~unit.used],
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
    return RadiationStateSpace(a=a, b=b, c=c, couplings=tuple(fits), added_mass_inf=added_mass_inf)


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


def fit_database(db, *, order: int = 8, consistent_added_mass_inf: bool = True) -> RadiationStateSpace:
    """The radiation fit of a :class:`~floating_body_node.core.database.HydroDatabase`, weighted by its motions.

    The database's generalized mass and restoring weight the misfit of each
    coupling by how much it moves the vessel, and ``A_inf`` is made consistent
    with ``A(omega)``, ``B(omega)`` where they resolve it (see
    :func:`fit_radiation`): the time-domain model uses ``M +
    result.added_mass_inf``.
    """
    return fit_radiation(db.omega, db.added_mass, db.radiation_damping, db.added_mass_inf, db.wetted_dof,
                         order=order, mass=db.mass, stiffness=db.stiffness,
                         consistent_added_mass_inf=consistent_added_mass_inf)
