"""
The fine grid of a forecast made on a coarser one: the Lagrange stencil and the error it leaves.

A forecaster forecasts the elevation on a grid of ``step`` fine steps (1 s for the AR
model, 0.25 s for the direct one's targets) and fills the fine samples (``dt``) between
by a 6-point Lagrange stencil.  Even grid values known exactly leave the fine samples
between them in error by the stencil's miss of each frequency: an error coherent with
the sea, in its band, which :func:`interpolation_patterns` gives as independent
components from the sea's measured spectrum, as the forecast's own errors are given
(:meth:`.forecast.DirectForecaster.error_patterns`).

Times in seconds, frequencies in rad/s, elevations in metres.
"""

from __future__ import annotations

import numpy as np

__all__ = ["STENCIL_BACK", "STENCIL_AHEAD", "INTERPOLATION_BANDS", "lagrange_stencil", "stencil_miss",
           "interpolation_bands", "interpolation_patterns"]

#: Coarse samples before and after each coarse interval that interpolate the fine grid: a 6-point
#: Lagrange stencil (quintic).  Linear interpolation over 1 s loses about (omega h)^2 / 12 of the
#: amplitude in the wave band (7 % at Tp 7 s), an error the innovations do not describe: it left
#: about 6 % of each response's std unexplained even with a perfect coarse forecast; the 6-point
#: stencil leaves 0.1 to 0.2 %.
STENCIL_BACK = 2
STENCIL_AHEAD = 3

#: Frequency bands (log-spaced over the measured spectrum) that carry the stencil's error on the sea's
#: own elevation, two independent components each.  The variance of smooth weightings of that error
#: over the horizon (what a vessel makes of it) changes by under 5 % from 16 bands to 48.
INTERPOLATION_BANDS = 16


def lagrange_stencil(n_fine: int, step: int, n_back: int) -> tuple[np.ndarray, np.ndarray]:
    """
    Lagrange interpolation of the fine offsets ``1 .. n_fine`` from grid values every ``step`` fine steps.

    Per fine offset: the grid offsets of its stencil (``n_back`` before its interval, 3 after),
    shifted by ``n_back`` to index values that start at grid offset ``-n_back``, and their weights;
    (n_fine, n_back + 4) each.
    """
    grid = np.arange(-n_back, STENCIL_AHEAD + 1)
    i, r = np.divmod(np.arange(1, n_fine + 1), step)
    w = r / step
    weights = np.ones((n_fine, len(grid)))
    for j, o in enumerate(grid):
        for m in grid:
            if m != o:
                weights[:, j] *= (w - m) / (o - m)
    return i[:, None] + grid[None, :] + n_back, weights


def stencil_miss(omega: np.ndarray, step: int, dt: float) -> np.ndarray:
    """
    Return the stencil's miss ``d_r(omega)`` (len(omega), step) at each phase ``r`` of an interval.

    Interpolated minus true of ``exp(i omega t)``, ``t`` from the interval's start (a grid value):
    ``d_r = sum_j w_rj exp(i omega t_j) - exp(i omega r dt)``; zero at phase 0.  The stencil of a
    later interval is this one's shifted by whole grid steps, its miss this one's times
    ``exp(i omega t_start)``.
    """
    omega = np.asarray(omega, dtype=float)
    out = np.zeros((len(omega), step), dtype=complex)
    if step == 1:
        return out
    index, weights = lagrange_stencil(step - 1, step, STENCIL_BACK)
    t_grid = (index - STENCIL_BACK) * step * dt                          # (step - 1, 6)
    t_fine = np.arange(1, step) * dt
    out[:, 1:] = np.einsum("ro,wro->wr", weights, np.exp(1j * omega[:, None, None] * t_grid[None])) \
        - np.exp(1j * omega[:, None] * t_fine[None, :])
    return out


def interpolation_bands(omega: np.ndarray, density: np.ndarray, step: int, dt: float,
                        n_bands: int = INTERPOLATION_BANDS, floor: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the bands' frequencies [rad/s] and elevation variances [m^2] that carry the stencil's error.

    From a one-sided spectrum (``omega``, ``density`` [m^2 s/rad]): the bins whose variance and whose
    interpolation error (variance times the stencil's mean square miss) are both above ``floor`` of
    their largest, in ``n_bands`` log-spaced bands.  A band stands at the mean frequency of its bins'
    interpolation errors, with the variance that gives their sum there.
    """
    omega, density = np.asarray(omega, dtype=float), np.asarray(density, dtype=float)
    if len(omega) < 2 or step == 1:
        return np.zeros(0), np.zeros(0)
    power = np.clip(density, 0.0, None) * np.gradient(omega)
    keep = (omega > 0) & np.isfinite(power) & (power > 0)
    if not keep.any():
        return np.zeros(0), np.zeros(0)
    omega, power = omega[keep], power[keep]
    error = power * np.mean(np.abs(stencil_miss(omega, step, dt)) ** 2, axis=1)
    keep = (power >= floor * power.max()) & (error >= floor * error.max()) & (error > 0)
    if not keep.any():
        return np.zeros(0), np.zeros(0)
    omega, error = omega[keep], error[keep]
    edges = np.geomspace(omega[0], omega[-1] * (1 + 1e-12), n_bands + 1)
    band = np.clip(np.searchsorted(edges, omega, side="right") - 1, 0, n_bands - 1)
    total = np.bincount(band, error, n_bands)
    used = total > 0
    centre = np.bincount(band, error * omega, n_bands)[used] / total[used]
    miss_centre = np.mean(np.abs(stencil_miss(centre, step, dt)) ** 2, axis=1)
    return centre, total[used] / miss_centre


def interpolation_patterns(n_fine: int, step: int, dt: float, spectrum: tuple | None) -> np.ndarray:
    """
    Return the stencil's error on the sea's elevation at the fine offsets ``1 .. n_fine`` (n_fine, 2 n_bands).

    As independent unit components: a band of elevation variance ``P`` at ``omega``
    (:func:`interpolation_bands` of ``spectrum``, (omega, one-sided density)) gives
    ``sqrt(P) Re d_m`` and ``sqrt(P) Im d_m``, ``d_m`` the stencil's miss at offset ``m``
    (:func:`stencil_miss`); the sum of their outer products is the error's covariance.  None
    (no spectrum) or a stencil on the fine grid itself: none.
    """
    if spectrum is None or step == 1:
        return np.zeros((n_fine, 0))
    omega_b, power_b = interpolation_bands(*spectrum, step, dt)
    if len(omega_b) == 0:
        return np.zeros((n_fine, 0))
    interval, phase = np.divmod(np.arange(1, n_fine + 1), step)
    miss = np.exp(1j * omega_b[:, None] * (interval * step * dt)[None, :]) \
        * stencil_miss(omega_b, step, dt)[:, phase]                          # (n_bands, n_fine)
    scaled = np.sqrt(power_b)[:, None] * miss
    return np.vstack([scaled.real, scaled.imag]).T
