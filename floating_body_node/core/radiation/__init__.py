"""
State-space replacement of the radiation memory of the Cummins equation.

The Cummins equation of the 6 + N_gen modes of :mod:`..conventions` is

``(M + A_inf) q'' + mu(t) + B_extra q' + C q = F_exc(t)``,
``mu(t) = int_0^t K(t - tau) q'(tau) dtau``,

with the retardation (memory) kernel of the radiation damping ``B``

``K(t) = (2 / pi) int_0^inf B(omega) cos(omega t) domega``    (Ogilvie 1964).

This package replaces the convolution by a linear system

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

The database (Capytaine) uses ``exp(-i omega t)`` (:mod:`..conventions`); in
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
weight (:mod:`.weights`) at the data frequencies up to ``omega_fit_max``
(default 2.4 rad/s; above it the crane-barge mesh of 1.25 m panels is
marginal).  No pseudo-data are added beyond the data: the unconstrained
linearised fit of Perez & Fossen (Levy / Sanathanan-Koerner) needs a
posteriori pole reflection and, on this barge, put nearly undamped poles above
the data range, and an unconstrained fit uses the poles that the data barely
see to bend the added mass inside the band at the price of a negative damping
outside it; both are excluded by the pole bounds and by fitting the poles with
passive residues (:mod:`.passivity`).

Modules
-------
* :mod:`.options`: the tuning constants (:class:`RadiationFitOptions`);
* :mod:`.state_space`: the result, :class:`RadiationStateSpace` and its
  per-coupling report :class:`CouplingFit`;
* :mod:`.kernel`: the kernel of tabulated damping by cosine transform
  (:func:`retardation_kernel`);
* :mod:`.kramers_kronig`: the ``A_inf`` that ``A(omega)``, ``B(omega)`` imply;
* :mod:`.grids`: the frequency and time grids, the check of the data's frequencies;
* :mod:`.basis`: the rational model of one coupling, its basis and realization;
* :mod:`.lsi`: least squares with linear inequalities (Lawson & Hanson);
* :mod:`.pole_fit`: the variable-projection fit of one coupling (or pair);
* :mod:`.weights`: the weighting of the misfit by the motions;
* :mod:`.screening`: the data left out of the fit;
* :mod:`.passivity`: the passivity enforcement of a group of coupled modes;
* :mod:`.checks`: the passivity check and the R^2 of the fit report;
* :mod:`.fit`: :func:`fit_radiation` and :func:`fit_database`, which put them together.
"""

import importlib

from ..errors import RadiationFitError
from .grids import kernel_time_grid
from .kernel import retardation_kernel
from .kramers_kronig import kramers_kronig_added_mass_inf
from .options import DEFAULT_OPTIONS, MOTION_BAND, OMEGA_FIT_MAX, RadiationFitOptions
from .state_space import CouplingFit, RadiationStateSpace

__all__ = [
    "RadiationFitError",
    "RadiationFitOptions",
    "DEFAULT_OPTIONS",
    "MOTION_BAND",
    "OMEGA_FIT_MAX",
    "CouplingFit",
    "RadiationStateSpace",
    "retardation_kernel",
    "fit_radiation",
    "fit_database",
    "check_passivity",
    "kernel_time_grid",
    "r2_score",
    "kramers_kronig_added_mass_inf",
]

# the fit and its checks need scipy.optimize (about 0.5 s to import): loaded when first asked for, so
# that a node whose fit comes from the cache (:mod:`.cache`) starts without it
_LAZY = {"fit_radiation": ".fit", "fit_database": ".fit", "check_passivity": ".checks", "r2_score": ".checks"}


def __getattr__(name: str):
    """Return the fit's functions on first use (:data:`_LAZY`)."""
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
