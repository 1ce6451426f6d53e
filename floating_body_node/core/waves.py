"""
Irregular and regular waves: spectra, long- and short-crested seas, elevation records at a point.

The elevation at the earth-frame origin is what the vessel's wave sensor
measures, and the phase reference of every excitation force (see
:mod:`floating_body_node.core.conventions`).  A sea state is a finite sum of
regular components,

``eta(t) = sum_k a_k cos(omega_k t - phase_k) = Re[sum_k X_k exp(-i omega_k t)]``,
``X_k = a_k exp(i phase_k)``,

so a positive phase is a lag, as everywhere in the package.  Units: ``omega``
in rad/s, amplitudes and elevations in m, phases in rad, times in s, spectral
densities in m^2 s/rad (one-sided, per rad/s).  Arrays of components are
indexed ``[component]``; records ``[time]``.

Random sea states (:func:`jonswap_components`) draw every random number from
``numpy.random.default_rng(seed)``: the same arguments give the same record,
bit for bit.
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from scipy import integrate

from .errors import FloatingBodyError
from .wave_sensors import wavenumber

__all__ = [
    "WaveError",
    "WaveWarning",
    "WaveComponents",
    "cos_2s_directions",
    "SpectralMoments",
    "jonswap_spectrum",
    "pierson_moskowitz",
    "regular_wave",
    "jonswap_components",
    "sample",
    "spectral_moments",
    "measured_spectrum",
]

#: Peak-width parameters of the JONSWAP enhancement, below and above the peak (DNV-RP-C205 3.5.5).
SIGMA_BELOW_PEAK = 0.07
SIGMA_ABOVE_PEAK = 0.09

#: A band that misses more than this fraction of the spectrum's variance triggers a WaveWarning
#: (2 % of the variance is 1 % of Hs).
BAND_VARIANCE_LOSS_WARNING = 0.02

#: Largest number of (time x component) elements evaluated at once.  2**21 float64 is 16 MB, so
#: a 3 h record at 100 Hz with 1000 components is computed in pieces, never as one 8.6 GB matrix.
_CHUNK_ELEMENTS = 2**21


class WaveError(FloatingBodyError):
    """A wave or spectrum parameter is out of range (the message names it and its valid range)."""


class WaveWarning(UserWarning):
    """A wave record is valid but probably not what was meant (e.g. a truncated spectrum)."""


# --------------------------------------------------------------------------- validation helpers

def _positive(name: str, value: float, unit: str) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise a WaveError naming it."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise WaveError(f"{name} must be a finite number > 0 {unit}, got {value!r}") from None
    if not (math.isfinite(x) and x > 0.0):
        raise WaveError(f"{name}={value!r} is out of range: it must be finite and > 0 {unit}")
    return x


def _finite(name: str, value: float, unit: str) -> float:
    """Return ``value`` as a float if it is finite, else raise a WaveError naming it."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise WaveError(f"{name} must be a finite number {unit}, got {value!r}") from None
    if not math.isfinite(x):
        raise WaveError(f"{name}={value!r} is out of range: it must be finite {unit}")
    return x


def _gamma(value: float) -> float:
    """Validate the JONSWAP peak-enhancement factor (>= 1, so that tp is the peak period)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise WaveError(f"gamma must be a finite number >= 1, got {value!r}") from None
    if not (math.isfinite(x) and x >= 1.0):
        raise WaveError(f"gamma={value!r} is out of range: the peak-enhancement factor must be "
                        f"finite and >= 1 (1 is Pierson-Moskowitz, 3.3 the JONSWAP mean; "
                        f"DNV-RP-C205 recommends 1 to 7)")
    return x


def _omega_array(omega: npt.ArrayLike) -> np.ndarray:
    """Return ``omega`` as a float array, checking that every frequency is finite and >= 0."""
    try:
        w = np.asarray(omega, dtype=float)
    except (TypeError, ValueError):
        raise WaveError(f"omega must be an array of finite numbers >= 0 rad/s, "
                        f"got {omega!r}") from None
    bad = ~np.isfinite(w) | (w < 0.0)
    if np.any(bad):
        first = w[bad].flat[0]
        raise WaveError(f"omega must be finite and >= 0 rad/s (a one-sided spectrum), "
                        f"got {first!r} among {np.count_nonzero(bad)} bad value(s)")
    return w


# --------------------------------------------------------------------------- spectra

@lru_cache(maxsize=64)
def _enhancement_integral(gamma: float) -> float:
    """
    Return ``I(gamma) = int_0^inf 5 x^-5 exp(-5/4 x^-4) gamma^r(x) dx`` (dimensionless).

    With ``x = omega / omega_p`` the Pierson-Moskowitz shape ``5 x^-5 exp(-5/4 x^-4)``
    integrates to 1 exactly (substitute ``u = 5/4 x^-4``), so ``I = 1 + int shape (gamma^r - 1)``,
    and the correction vanishes (below 1e-30) outside ``|x - 1| < 14 sigma``: two adaptive
    quadratures either side of the kink at ``x = 1`` give ``I`` to ~1e-14.
    """
    if gamma == 1.0:
        return 1.0
    log_gamma = math.log(gamma)

    def correction(x: float, sigma: float) -> float:
        shape = 5.0 * x**-5 * math.exp(-1.25 * x**-4)
        return shape * math.expm1(log_gamma * math.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2)))

    below, _ = integrate.quad(correction, max(1.0 - 14.0 * SIGMA_BELOW_PEAK, 1e-3), 1.0,
                              args=(SIGMA_BELOW_PEAK,), epsabs=1e-15, epsrel=1e-13, limit=200)
    above, _ = integrate.quad(correction, 1.0, 1.0 + 14.0 * SIGMA_ABOVE_PEAK,
                              args=(SIGMA_ABOVE_PEAK,), epsabs=1e-15, epsrel=1e-13, limit=200)
    return 1.0 + below + above


def _jonswap_unchecked(w: np.ndarray, hs: float, tp: float, gamma: float) -> np.ndarray:
    """JONSWAP density [m^2 s/rad] of validated inputs (``w`` a float array >= 0)."""
    wp = 2.0 * math.pi / tp
    out = np.zeros_like(w)
    pos = w > 0.0
    x = w[pos] / wp
    shape = 5.0 * x**-5 * np.exp(-1.25 * x**-4)
    if gamma != 1.0:
        sigma = np.where(x <= 1.0, SIGMA_BELOW_PEAK, SIGMA_ABOVE_PEAK)
        shape *= gamma ** np.exp(-((x - 1.0) ** 2) / (2.0 * sigma**2))
    out[pos] = hs**2 / 16.0 / wp / _enhancement_integral(gamma) * shape
    return out


def jonswap_spectrum(omega: npt.ArrayLike, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """
    One-sided JONSWAP wave spectrum ``S(omega)`` [m^2 s/rad].

    ``S = (5/16) hs^2 omega_p^4 omega^-5 exp(-5/4 (omega_p/omega)^4) gamma^r / I(gamma)`` with
    ``r = exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2))``, ``omega_p = 2 pi / tp`` and
    ``sigma = 0.07`` for ``omega <= omega_p``, 0.09 above (DNV-RP-C205, sec. 3.5.5).  The
    normalization ``I(gamma)`` is computed by adaptive quadrature rather than taken from Goda's
    fit ``1 - 0.287 ln(gamma)`` (0.24 % high at gamma = 3.3, 1.8 % low at 7), so that
    ``int_0^inf S d omega = hs^2 / 16`` to about 1e-12 relative.  The peak is at ``omega_p``.

    Parameters
    ----------
    omega : array_like
        Angular frequencies [rad/s], finite and >= 0 (``S(0) = 0``).
    hs : float
        Significant wave height ``4 sqrt(m0)`` [m], finite and > 0.
    tp : float
        Peak period [s], finite and > 0.
    gamma : float, optional
        Peak-enhancement factor [-], finite and >= 1; 1 gives Pierson-Moskowitz.

    Returns
    -------
    numpy.ndarray
        ``S(omega)`` [m^2 s/rad], same shape as ``omega`` (a 0-d array for a scalar).

    Raises
    ------
    WaveError
        If a parameter is out of range; the message names it.

    """
    hs = _positive("hs", hs, "m")
    tp = _positive("tp", tp, "s")
    gamma = _gamma(gamma)
    return _jonswap_unchecked(_omega_array(omega), hs, tp, gamma)


def pierson_moskowitz(omega: npt.ArrayLike, hs: float, tp: float) -> np.ndarray:
    """
    One-sided Pierson-Moskowitz spectrum [m^2 s/rad]: :func:`jonswap_spectrum` with gamma = 1.

    Parameters
    ----------
    omega : array_like
        Angular frequencies [rad/s], finite and >= 0.
    hs : float
        Significant wave height [m], finite and > 0.
    tp : float
        Peak period [s], finite and > 0.

    Returns
    -------
    numpy.ndarray
        ``S(omega) = (5/16) hs^2 omega_p^4 omega^-5 exp(-5/4 (omega_p/omega)^4)`` [m^2 s/rad].

    """
    return jonswap_spectrum(omega, hs, tp, gamma=1.0)


class SpectralMoments(NamedTuple):
    """Moments of a one-sided spectrum and the wave heights and periods derived from them."""

    m0: float
    """Zeroth moment, the variance of the elevation [m^2]."""
    m1: float
    """First moment [m^2 rad/s]."""
    m2: float
    """Second moment [m^2 rad^2/s^2]."""
    hs: float
    """Significant wave height ``4 sqrt(m0)`` [m]."""
    tm01: float
    """Mean period ``2 pi m0 / m1`` [s]."""
    tz: float
    """Mean zero-upcrossing period ``2 pi sqrt(m0 / m2)`` [s]."""
    tp: float
    """Peak period ``2 pi / omega[argmax S]`` [s], as resolved by the grid."""


def spectral_moments(omega: npt.ArrayLike, spectrum: npt.ArrayLike) -> SpectralMoments:
    """
    Spectral moments ``m_n = int omega^n S d omega`` (trapezoid rule) and derived periods.

    Parameters
    ----------
    omega : array_like
        Strictly increasing angular frequencies [rad/s], shape (n,), n >= 2, finite and >= 0.
    spectrum : array_like
        One-sided spectral density [m^2 s/rad] at ``omega``, shape (n,), finite and >= 0.

    Returns
    -------
    SpectralMoments
        ``m0, m1, m2, hs, tm01, tz, tp`` (periods are ``inf`` for a zero spectrum).

    Raises
    ------
    WaveError
        If the arrays have different shapes, fewer than two points, or bad values.

    """
    w = _omega_array(omega)
    s = np.asarray(spectrum, dtype=float)
    if w.ndim != 1 or w.shape != s.shape or w.size < 2:
        raise WaveError(f"omega and spectrum must be 1-D arrays of the same length >= 2, "
                        f"got shapes {w.shape} and {s.shape}")
    if np.any(np.diff(w) <= 0.0):
        raise WaveError("omega must be strictly increasing for spectral_moments")
    if not np.all(np.isfinite(s)) or np.any(s < 0.0):
        raise WaveError("spectrum must be finite and >= 0 m^2 s/rad everywhere")
    m0 = float(np.trapezoid(s, w))
    m1 = float(np.trapezoid(w * s, w))
    m2 = float(np.trapezoid(w**2 * s, w))
    k = int(np.argmax(s))
    with np.errstate(divide="ignore", invalid="ignore"):
        tm01 = 2.0 * math.pi * m0 / m1 if m1 > 0.0 else math.inf
        tz = 2.0 * math.pi * math.sqrt(m0 / m2) if m2 > 0.0 else math.inf
        tp = 2.0 * math.pi / w[k] if s[k] > 0.0 and w[k] > 0.0 else math.inf
    return SpectralMoments(m0=m0, m1=m1, m2=m2, hs=4.0 * math.sqrt(m0), tm01=tm01, tz=tz,
                           tp=float(tp))


def measured_spectrum(x: npt.ArrayLike, dt: float, segment_s: float, detrend: str = "constant"
                      ) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the one-sided spectral density of a record sampled every ``dt`` [s]: (omega [rad/s], S [unit^2 s/rad]).

    Welch's average over segments of ``segment_s`` (at least 16 samples, at most the record), each
    detrended (``detrend``: scipy's, "constant" or "linear").
    """
    from scipy.signal import welch

    x = np.asarray(x, dtype=float)
    f, density = welch(x, fs=1.0 / dt, nperseg=int(min(len(x), max(16, round(segment_s / dt)))), detrend=detrend)
    return 2.0 * np.pi * f, density / (2.0 * np.pi)


def _band_fraction(w_lo: float, w_hi: float, hs: float, tp: float, gamma: float) -> float:
    """Fraction [-] of the variance ``hs^2 / 16`` that lies in ``[w_lo, w_hi]`` rad/s."""
    wp = 2.0 * math.pi / tp

    def density(w: float) -> float:
        return float(_jonswap_unchecked(np.array([w]), hs, tp, gamma)[0])

    points = [wp] if w_lo < wp < w_hi else None
    inside, _ = integrate.quad(density, w_lo, w_hi, points=points, epsabs=0.0, epsrel=1e-8,
                               limit=200)
    return inside / (hs**2 / 16.0)


# --------------------------------------------------------------------------- components

@dataclass(frozen=True, eq=False)
class WaveComponents:
    """
    A long-crested sea state as a sum of regular components, seen at the earth-frame origin.

    ``eta(t) = sum_k amplitude_k cos(omega_k t - phase_k)`` [m]: see the module docstring and
    :mod:`floating_body_node.core.conventions`.  The arrays are stored as read-only float64
    copies.  ``heading_deg`` (direction of travel, 0 toward +x, 90 toward +y) does not change
    the elevation at the origin; it is carried for the excitation forces.

    Attributes
    ----------
    omega : numpy.ndarray
        Angular frequencies [rad/s], shape (n,), finite and > 0.
    amplitude : numpy.ndarray
        Amplitudes [m], shape (n,), finite and >= 0.
    phase : numpy.ndarray
        Phase lags [rad], shape (n,), finite.
    heading_deg : float
        Direction of travel [deg], finite (the mean direction of a short-crested sea).
    direction_deg : numpy.ndarray or None
        Each component's own direction of travel [deg], shape (n,), for a
        short-crested sea (:func:`jonswap_components` with ``spreading_s``);
        None: all travel toward ``heading_deg``.

    """

    omega: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    heading_deg: float
    direction_deg: np.ndarray | None = None

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("omega", "amplitude", "phase"):
            a = np.array(getattr(self, name), dtype=float, copy=True)
            if a.ndim == 0:
                a = a.reshape(1)
            if a.ndim != 1:
                raise WaveError(f"WaveComponents.{name} must be 1-D, got shape {a.shape}")
            if not np.all(np.isfinite(a)):
                raise WaveError(f"WaveComponents.{name} must be finite everywhere")
            a.setflags(write=False)
            arrays[name] = a
        if not arrays["omega"].shape == arrays["amplitude"].shape == arrays["phase"].shape:
            raise WaveError(f"WaveComponents: omega, amplitude and phase must have the same "
                            f"length, got {arrays['omega'].size}, {arrays['amplitude'].size} "
                            f"and {arrays['phase'].size}")
        if arrays["omega"].size == 0:
            raise WaveError("WaveComponents needs at least one component")
        if np.any(arrays["omega"] <= 0.0):
            raise WaveError("WaveComponents.omega must be > 0 rad/s")
        if np.any(arrays["amplitude"] < 0.0):
            raise WaveError("WaveComponents.amplitude must be >= 0 m (put the sign in the phase)")
        for name, a in arrays.items():
            object.__setattr__(self, name, a)
        object.__setattr__(self, "heading_deg", _finite("heading_deg", self.heading_deg, "deg"))
        if self.direction_deg is not None:
            d = np.array(self.direction_deg, dtype=float, copy=True).reshape(-1)
            if d.shape != arrays["omega"].shape or not np.all(np.isfinite(d)):
                raise WaveError("WaveComponents.direction_deg must be finite, one per component")
            d.setflags(write=False)
            object.__setattr__(self, "direction_deg", d)

    @property
    def n_components(self) -> int:
        """Number of components."""
        return int(self.omega.size)

    @property
    def complex_amplitudes(self) -> np.ndarray:
        """``X_k = a_k exp(i phase_k)`` [m], so that ``eta(t) = Re[sum_k X_k exp(-i omega_k t)]``."""
        return self.amplitude * np.exp(1j * self.phase)

    @property
    def directions_deg(self) -> np.ndarray:
        """Each component's direction of travel [deg] (``heading_deg`` for a long-crested sea)."""
        if self.direction_deg is None:
            return np.full(self.omega.shape, self.heading_deg)
        return self.direction_deg

    def complex_amplitudes_at(self, x_m: float = 0.0, y_m: float = 0.0, depth_m: float = math.inf,
                              g: float = 9.81) -> np.ndarray:
        """
        Return the complex amplitudes [m] at the point ``(x_m, y_m)`` of the earth frame.

        With linear dispersion at ``depth_m``: ``X_k exp(i k_k (x cos(beta_k) + y sin(beta_k)))``,
        :mod:`.conventions`.
        """
        x = self.complex_amplitudes
        if x_m == 0.0 and y_m == 0.0:
            return x
        beta = np.radians(self.directions_deg)
        k = wavenumber(self.omega, depth_m, g)
        return x * np.exp(1j * k * (x_m * np.cos(beta) + y_m * np.sin(beta)))

    @property
    def variance(self) -> float:
        """Variance of the elevation, ``sum_k a_k^2 / 2`` [m^2] (``hs = 4 sqrt(variance)``)."""
        return float(0.5 * np.sum(self.amplitude**2))

    def elevation(self, t: npt.ArrayLike) -> np.ndarray:
        """
        Wave elevation at the origin, ``sum_k a_k cos(omega_k t - phase_k)`` [m].

        Evaluated directly, in chunks of at most ``2**21`` (time x component) elements, so
        memory stays bounded for long records; :func:`sample` is faster on a regular grid.

        Parameters
        ----------
        t : array_like
            Times [s], any shape, finite.

        Returns
        -------
        numpy.ndarray
            ``eta(t)`` [m], same shape as ``t``.

        """
        t_arr = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t_arr)):
            raise WaveError("elevation: every time t must be finite (s)")
        flat = t_arr.reshape(-1)
        out = np.empty(flat.size)
        step = max(1, _CHUNK_ELEMENTS // self.n_components)
        for start in range(0, flat.size, step):
            arg = np.multiply.outer(flat[start:start + step], self.omega)
            arg -= self.phase
            np.cos(arg, out=arg)
            out[start:start + step] = arg @ self.amplitude
        return out.reshape(t_arr.shape)


def regular_wave(amplitude: float, omega: float, heading_deg: float,
                 phase: float = 0.0) -> WaveComponents:
    """
    Return a regular (one-component) wave, ``eta(t) = amplitude cos(omega t - phase)`` at the origin.

    Parameters
    ----------
    amplitude : float
        Amplitude [m], finite and >= 0.
    omega : float
        Angular frequency [rad/s], finite and > 0.
    heading_deg : float
        Direction of travel [deg], 0 toward +x, 90 toward +y.
    phase : float, optional
        Phase lag [rad] relative to ``cos(omega t)``.

    Returns
    -------
    WaveComponents
        One component.

    """
    a = _finite("amplitude", amplitude, "m")
    if a < 0.0:
        raise WaveError(f"amplitude={amplitude!r} is out of range: it must be >= 0 m "
                        f"(shift phase by pi for a negative amplitude)")
    w = _positive("omega", omega, "rad/s")
    return WaveComponents(omega=np.array([w]), amplitude=np.array([a]),
                          phase=np.array([_finite("phase", phase, "rad")]),
                          heading_deg=_finite("heading_deg", heading_deg, "deg"))


def jonswap_components(hs: float, tp: float, gamma: float, heading_deg: float, seed: int, *,
                       omega_min: float = 0.2, omega_max: float = 2.5, n_components: int = 600,
                       duration_hint: float | None = None, spreading_s: float = 0.0) -> WaveComponents:
    """
    Random-phase components of a JONSWAP sea state, long-crested or (``spreading_s`` > 0) short-crested.

    ``[omega_min, omega_max]`` is cut into ``n`` equal bins of width ``d omega``; component
    ``k`` has a frequency drawn uniformly inside bin ``k`` (so the record does not repeat
    every ``2 pi / d omega``), the deterministic amplitude ``a_k = sqrt(2 S(omega_k) d omega)``
    and a phase uniform in ``[0, 2 pi)``.  ``rng = numpy.random.default_rng(seed)`` draws the
    ``n`` frequency offsets first, then the ``n`` phases: the same arguments give the same
    components, bit for bit.  The variance is that of ``S`` inside the band only; a
    :class:`WaveWarning` is issued when the band misses more than 2 % of ``hs^2 / 16`` (1 % of
    Hs; the default band does so for ``tp`` below about 6.4 s at gamma = 3.3, 7 s at 1).

    Parameters
    ----------
    hs : float
        Significant wave height of the spectrum [m], finite and > 0.
    tp : float
        Peak period [s], finite and > 0.
    gamma : float
        Peak-enhancement factor [-], finite and >= 1.
    heading_deg : float
        Direction of travel [deg], 0 toward +x, 90 toward +y.
    seed : int
        Seed of ``numpy.random.default_rng``, an integer >= 0.
    omega_min, omega_max : float, optional
        Band of the components [rad/s], ``0 < omega_min < omega_max``, finite.
    n_components : int, optional
        Number of components (>= 1); see ``duration_hint``.
    duration_hint : float or None, optional
        Length of the record that will be sampled [s].  When given, ``n`` is raised to
        ``ceil(duration_hint (omega_max - omega_min) / (2 pi))`` if needed, so that
        ``2 pi / d omega >= duration_hint``: the spectrum is then resolved as finely as a
        record of that length can resolve it.
    spreading_s : float, optional
        0 (default): long-crested.  Else the exponent ``s`` of the cos-2s spreading
        ``D(theta) ~ cos(theta / 2)^(2 s)`` about ``heading_deg`` (DNV-RP-C205 3.5.8):
        each component travels in its own direction, drawn from ``D`` after the
        phases (one direction per frequency: the sea is ergodic, and the
        long-crested components of the same seed are unchanged).

    Returns
    -------
    WaveComponents
        ``n`` components with increasing frequencies.

    Raises
    ------
    WaveError
        If a parameter is out of range; the message names it.

    """
    hs = _positive("hs", hs, "m")
    tp = _positive("tp", tp, "s")
    gamma = _gamma(gamma)
    heading = _finite("heading_deg", heading_deg, "deg")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise WaveError(f"seed must be an integer >= 0 (it makes the record reproducible), "
                        f"got {seed!r}")
    w_lo = _positive("omega_min", omega_min, "rad/s")
    w_hi = _positive("omega_max", omega_max, "rad/s")
    if w_hi <= w_lo:
        raise WaveError(f"omega_max={omega_max!r} must be greater than omega_min={omega_min!r} "
                        f"(rad/s)")
    if (isinstance(n_components, bool) or not isinstance(n_components, numbers.Integral)
            or n_components < 1):
        raise WaveError(f"n_components must be an integer >= 1, got {n_components!r}")
    n = int(n_components)
    if duration_hint is not None:
        duration = _positive("duration_hint", duration_hint, "s")
        n = max(n, math.ceil(duration * (w_hi - w_lo) / (2.0 * math.pi)))

    rng = np.random.default_rng(int(seed))
    d_omega = (w_hi - w_lo) / n
    omega = w_lo + d_omega * (np.arange(n) + rng.random(n))
    phase = rng.uniform(0.0, 2.0 * math.pi, n)
    amplitude = np.sqrt(2.0 * _jonswap_unchecked(omega, hs, tp, gamma) * d_omega)
    spreading = _finite("spreading_s", spreading_s, "")
    if spreading < 0:
        raise WaveError(f"spreading_s must be >= 0 (0: long-crested), got {spreading_s!r}")
    directions = None
    if spreading > 0:
        directions = heading + np.degrees(_cos_2s_draws(spreading, rng.random(n)))
    components = WaveComponents(omega=omega, amplitude=amplitude, phase=phase,
                                heading_deg=heading, direction_deg=directions)

    captured = _band_fraction(w_lo, w_hi, hs, tp, gamma)
    if captured < 1.0 - BAND_VARIANCE_LOSS_WARNING:
        warnings.warn(f"the band [{w_lo:g}, {w_hi:g}] rad/s holds only {100 * captured:.1f} % "
                      f"of the variance of the JONSWAP spectrum (hs={hs:g} m, tp={tp:g} s), so "
                      f"the record's Hs is {100 * (1 - math.sqrt(captured)):.1f} % low: widen "
                      f"omega_min/omega_max around omega_p={2 * math.pi / tp:.3g} rad/s",
                      WaveWarning, stacklevel=2)
    return components


def _cos_2s_density(theta: np.ndarray, s: float) -> np.ndarray:
    """Return the cos-2s spreading ``cos(theta / 2)^(2 s)`` (not normalized) at ``theta`` in [-pi, pi] [rad]."""
    return np.cos(0.5 * np.asarray(theta, dtype=float)) ** (2.0 * s)


def cos_2s_directions(heading_deg: float, s: float, step_deg: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """
    Directions [deg] and weights (summing to 1) of a quadrature of the cos-2s spreading about ``heading_deg``.

    ``D(theta) ~ cos(theta / 2)^(2 s)`` (:func:`jonswap_components`), on ``(-180, 180]`` deg about
    the heading every ``step_deg``, directions whose weight is below 1e-9 of the largest left out.
    ``s`` must be > 0 (0 is the long-crested sea: one direction).
    """
    spreading = _positive("s", s, "")
    step = _positive("step_deg", step_deg, "deg")
    n = max(1, int(round(180.0 / step)))
    offsets = np.arange(-n + 1, n + 1) * (180.0 / n)
    weights = _cos_2s_density(np.radians(offsets), spreading)
    kept = weights > 1e-9 * weights.max()
    weights = weights[kept] / weights[kept].sum()
    return float(heading_deg) + offsets[kept], weights


def _cos_2s_draws(s: float, u: np.ndarray) -> np.ndarray:
    """
    Angles [rad] from the cos-2s density ``~ cos(theta / 2)^(2 s)`` on (-pi, pi).

    They are drawn by its inverse distribution at the uniform draws ``u`` (tabulated on 20,001 points).
    """
    theta = np.linspace(-math.pi, math.pi, 20001)
    density = _cos_2s_density(theta, s)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]))])
    return np.interp(u, cdf / cdf[-1], theta)


# --------------------------------------------------------------------------- records

def sample(components: WaveComponents, rate_hz: float, duration_s: float,
           t0: float = 0.0, *, x_m: float = 0.0, y_m: float = 0.0, depth_m: float = math.inf,
           g: float = 9.81) -> tuple[np.ndarray, np.ndarray]:
    """
    Regularly sampled elevation record at the origin (or at ``(x_m, y_m)``, water depth ``depth_m``).

    The record has ``n = floor(duration_s rate_hz)`` samples at ``t = t0 + j / rate_hz``,
    ``j = 0 .. n-1`` (the half-open interval ``[t0, t0 + duration_s)``).  It is computed by
    rotating phasors: for blocks of ``L`` samples starting at ``t_c``,
    ``eta(t_c + j dt) = Re[sum_k exp(-i omega_k j dt) (X_k exp(-i omega_k t_c))]``, one matrix
    product per group of blocks, with bounded memory; the result equals
    :meth:`WaveComponents.elevation` to rounding (~1e-12 m).

    Parameters
    ----------
    components : WaveComponents
        The sea state.
    rate_hz : float
        Sampling rate [Hz], finite and > 0, and above the Nyquist rate of the components,
        ``max(omega) / pi``.
    duration_s : float
        Length of the record [s], finite, > 0 and at least one sample period.
    t0 : float, optional
        Time of the first sample [s], finite.
    x_m, y_m : float, optional
        Point of the earth frame [m] where the elevation is sampled; default the origin.
    depth_m : float, optional
        Water depth [m] of the linear dispersion; default infinite (deep water).
    g : float, optional
        Acceleration of gravity [m/s^2].

    Returns
    -------
    t : numpy.ndarray
        Sample times [s], float64, shape (n,).
    eta : numpy.ndarray
        Elevation [m], shape (n,).

    Raises
    ------
    WaveError
        If a parameter is out of range or the rate would alias the highest component.

    """
    if not isinstance(components, WaveComponents):
        raise WaveError(f"components must be a WaveComponents, got {type(components).__name__}")
    rate = _positive("rate_hz", rate_hz, "Hz")
    duration = _positive("duration_s", duration_s, "s")
    t_start = _finite("t0", t0, "s")
    w_max = float(np.max(components.omega))
    if w_max >= math.pi * rate:
        raise WaveError(f"rate_hz={rate_hz!r} aliases the components: their highest frequency "
                        f"{w_max:.4g} rad/s is above the Nyquist frequency pi*rate_hz = "
                        f"{math.pi * rate:.4g} rad/s; use rate_hz > {w_max / math.pi:.4g} Hz")
    # The small tolerance keeps e.g. 0.3 s * 10 Hz = 2.9999999999999996 at 3 samples.
    n = int(math.floor(duration * rate * (1.0 + 1e-12)))
    if n < 1:
        raise WaveError(f"duration_s={duration_s!r} is shorter than one sample period "
                        f"1/rate_hz = {1.0 / rate:g} s: it must be >= 1/rate_hz")
    t = t_start + np.arange(n) / rate
    return t, _phasor_record(components, t, 1.0 / rate, components.complex_amplitudes_at(x_m, y_m, depth_m, g))


def _phasor_record(components: WaveComponents, t: np.ndarray, dt: float, x: np.ndarray | None = None
                   ) -> np.ndarray:
    """
    Elevation [m] at the regular times ``t`` (spacing ``dt``), by blocked phasor rotation.

    The complex amplitudes are ``x``, default the components'.
    """
    n = t.size
    omega = components.omega
    n_comp = omega.size
    block = max(1, min(n, _CHUNK_ELEMENTS // (2 * n_comp)))       # complex: 2 floats per element
    n_blocks = -(-n // block)
    group = max(1, min(n_blocks, _CHUNK_ELEMENTS // (2 * max(n_comp, block))))
    # rotation[j, k] = exp(-i omega_k j dt), shared by every block.
    rotation = np.exp(-1j * np.multiply.outer(np.arange(block) * dt, omega))
    x = components.complex_amplitudes if x is None else x
    out = np.empty(n_blocks * block)
    for g0 in range(0, n_blocks, group):
        starts = t[np.arange(g0, min(g0 + group, n_blocks)) * block]
        start_phasors = x[:, None] * np.exp(-1j * np.multiply.outer(omega, starts))
        values = (rotation @ start_phasors).real                     # [j, block]
        out[g0 * block:(g0 + starts.size) * block] = values.T.reshape(-1)
    return out[:n]
