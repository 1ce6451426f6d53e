"""
The retardation kernel of tabulated radiation damping, by an exact cosine transform.

``K(t) = (2/pi) int_0^inf B(omega) cos(omega t) domega`` (Ogilvie 1964) of a
damping ``B(omega)`` known at the data frequencies [rad/s], for times ``t >= 0``
[s]; the damping is indexed ``[omega, ...]`` and the kernel ``[t, ...]``.  The
fit report compares the fitted impulse response with it (:mod:`.checks`).
"""

from __future__ import annotations

import numpy as np
from scipy import special

from ..errors import RadiationFitError
from .grids import check_omega
from .options import DEFAULT_OPTIONS

__all__ = ["retardation_kernel"]


def retardation_kernel(omega: np.ndarray, damping: np.ndarray, t: np.ndarray, *, taper: bool = True,
                       taper_fraction: float = DEFAULT_OPTIONS.taper_fraction, tail: bool = False) -> np.ndarray:
    """
    Retardation kernel ``K(t) = (2/pi) int_0^inf B(omega) cos(omega t) domega`` from tabulated ``B``.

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
    check_omega(omega, allow_zero=True)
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
