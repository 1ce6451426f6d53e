"""
The frequency and time grids of the radiation fit, and the check of the data's frequencies.

* :func:`check_omega`: the data frequencies are a finite, strictly increasing
  1-D grid [rad/s];
* :func:`kernel_time_grid`: the times [s] on which the kernel R^2 of the fit
  report is computed (:mod:`.checks`);
* :func:`fit_grid`: the coarse log grid [rad/s] of the passivity rows of the
  pole fit (:mod:`.pole_fit`);
* :func:`passivity_grid`: the fine log grid [rad/s] on which the passivity
  enforcement looks for violations (:mod:`.passivity`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import RadiationFitError
from .options import RadiationFitOptions

__all__ = ["check_omega", "kernel_time_grid", "fit_grid", "passivity_grid"]


def check_omega(omega: np.ndarray, *, allow_zero: bool) -> None:
    """
    Raise :class:`RadiationFitError` unless ``omega`` [rad/s] is a valid frequency grid.

    Valid: a finite, strictly increasing 1-D grid of at least 2 frequencies, positive (from 0 with
    ``allow_zero``).
    """
    if omega.ndim != 1 or omega.size < 2:
        raise RadiationFitError(f"omega must be a 1-D array of at least 2 frequencies [rad/s], "
                                f"found shape {omega.shape}")
    if not np.all(np.isfinite(omega)) or np.any(np.diff(omega) <= 0):
        raise RadiationFitError("omega must be finite and strictly increasing [rad/s]")
    if omega[0] < 0 or (omega[0] == 0 and not allow_zero):
        raise RadiationFitError(f"omega must be positive [rad/s], found omega[0] = {omega[0]}")


def kernel_time_grid(omega: np.ndarray) -> np.ndarray:
    """
    Return the times [s] on which the kernel R^2 is computed: ``[0, pi / d_omega]`` with step ``pi / (4 omega_max)``.

    ``pi / d_omega`` (157 s for a 0.02 rad/s step) is half the time after which a
    spectrum sampled every ``d_omega`` cannot resolve the kernel any more; the
    step resolves the top frequency with 8 points per period.
    """
    omega = np.asarray(omega, dtype=float)
    d_omega = float(np.min(np.diff(omega)))
    dt = np.pi / (4.0 * omega[-1])
    return np.arange(0.0, np.pi / d_omega + 0.5 * dt, dt)


def passivity_grid(omega: np.ndarray, band: tuple[float, float], zeta_min: float) -> np.ndarray:
    """
    Log grid with 128 points per half-power width of a pole of damping ``zeta_min``.

    The smallest eigenvalue of a nearly singular group, e.g. sway and roll, has much sharper dips than
    one pole.
    """
    lo = min(omega[0], band[0]) / 100.0
    hi = 20.0 * max(omega[-1], band[1])
    ratio = 1.0 + zeta_min / 128.0
    n = int(math.ceil(math.log(hi / lo) / math.log(ratio))) + 1
    return np.unique(np.concatenate([np.geomspace(lo, hi, n), omega]))


def fit_grid(omega: np.ndarray, band: tuple[float, float], options: RadiationFitOptions) -> np.ndarray:
    """Return the coarse log grid of the passivity rows of the pole fit (``options.fit_passivity_points`` points)."""
    return np.geomspace(min(omega[0], band[0]) / 10.0, 20.0 * max(omega[-1], band[1]),
                        options.fit_passivity_points)
