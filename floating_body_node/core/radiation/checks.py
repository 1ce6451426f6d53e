"""
Checks of a fitted radiation system: passivity on a frequency grid, and the R^2 of the fit report.

Fit quality of the kernel
-------------------------
``r2_kernel`` (:class:`.state_space.CouplingFit`) compares the fit's impulse
response with the cosine transform of the screened data, tapered to zero over
the top 10 % of the band (:func:`.kernel.retardation_kernel`), on
:func:`.grids.kernel_time_grid`.  Where ``B`` is still large at the top
frequency (surge, sway and yaw keep 15 - 25 % of their peak at 3 rad/s) the
truncation, not the fit, limits this value; ``r2_kernel_tail`` compares with
the data's transform continued by the ``1 / omega^2`` tail instead.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import RadiationFitError
from .state_space import RadiationStateSpace

__all__ = ["check_passivity", "r2_score"]


def check_passivity(ss: RadiationStateSpace, omega: np.ndarray, *, tol: float = 1e-10
                    ) -> tuple[bool, float, float]:
    """
    Check that the Hermitian part of ``K_fit(i omega)`` is positive semi-definite on a grid.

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


def r2_score(reference: np.ndarray, estimate: np.ndarray) -> float:
    """
    Coefficient of determination ``1 - sum (est - ref)^2 / sum (ref - mean ref)^2``.

    A constant reference gives 1 for an exact estimate and ``-inf`` otherwise.
    """
    reference = np.asarray(reference, dtype=float).ravel()
    estimate = np.asarray(estimate, dtype=float).ravel()
    ss_res = float(np.sum((estimate - reference) ** 2))
    ss_tot = float(np.sum((reference - reference.mean()) ** 2))
    if ss_tot == 0.0:
        return 1.0 if ss_res == 0.0 else -math.inf
    return 1.0 - ss_res / ss_tot
