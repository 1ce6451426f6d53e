"""
The infinite-frequency added mass implied by ``A(omega)``, ``B(omega)`` (Kramers-Kronig).

Infinite-frequency added mass
-----------------------------
The BEM ``A_inf`` (a separate solve at infinite frequency) need not satisfy
the Kramers-Kronig relation with the finite-frequency data, and then no
passive kernel fits ``A(omega)``.  With ``consistent_added_mass_inf=True`` (the
default of :func:`.fit.fit_database`) the ``A_inf`` of a mode is replaced by the
value its own ``A(omega)``, ``B(omega)`` imply
(:func:`kramers_kronig_added_mass_inf`, the median over the fitted band) where
the data resolve it: its damping at ``omega_fit_max`` below
``RadiationFitOptions.kk_max_tail`` (20 %) of its peak (the rest of the
integral is carried by the ``1 / omega^2`` tail).
On the crane barge that is heave (-0.83 %, the estimates spread by 0.10 % over
the band), pitch (-0.54 %, 0.10 %) and roll (-0.13 %, 0.04 %); surge, sway and
yaw keep 30 % of their peak damping at 2.4 rad/s and the database's ``A_inf``.
A free ``A_inf`` parameter in the rational fit was tried and rejected: a pole
near the top of the band mimics ``i omega A_inf`` and the two trade off (roll's
damping R^2 fell to 0.87).  :attr:`.state_space.RadiationStateSpace.added_mass_inf`
holds the ``A_inf`` that goes with the kernel; the time-domain model uses it,
and the frequency-domain reference (``rao``) keeps the database's ``A(omega)``,
``B(omega)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import RadiationFitError
from .grids import check_omega

__all__ = ["kramers_kronig_added_mass_inf"]


def kramers_kronig_added_mass_inf(omega: np.ndarray, added_mass: np.ndarray, damping: np.ndarray,
                                  band: tuple[float, float]) -> tuple[float, float]:
    """
    ``A_inf`` implied by tabulated ``A(omega)``, ``B(omega)`` of one coupling (Kramers-Kronig).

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
    check_omega(omega, allow_zero=False)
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
