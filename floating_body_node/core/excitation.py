"""
Wave excitation from the measured elevation (at the origin, or at a sensor): an impulse response, as a FIR filter.

The excitation per metre of wave amplitude ``F(omega)`` (database, heading
``beta``) is the transfer function from the elevation at the origin ``eta(t)``
to the force: with ``eta = Re[exp(-i omega t)]``, ``F_exc = Re[F exp(-i omega t)]``.
Its impulse response

``h(tau) = (1/pi) Re integral_0^inf W(omega) F(omega) exp(-i omega tau) d omega``,
``F_exc(t) = integral h(tau) eta(t - tau) d tau``

is non-causal: for this barge in beam seas the force leads the elevation at the
origin by about two seconds (the crest meets the hull before the origin), and
1 % of its energy lies earlier than -4 s (heave) to -9 s (sway, roll).
``W`` tapers ``F`` smoothly to zero at the top of the database (a sharp cut
would make ``h`` ring), and ``h`` is kept on ``[-lead, lag]`` where all but a
its discrete frequency response matches ``F`` to a tolerance (0.2 % of each
mode's largest force by default), with a short taper at both ends.

What this means for the simulator
---------------------------------
The force at step ``n`` needs the elevation up to ``n + n_lead`` steps ahead
(``lead_time = n_lead dt`` seconds).  Offline (hindcast), the whole record is
known and the force is exact.  Live, the elevation ahead of now is not known:
the simulator keeps its exact ("confirmed") state ``lead_time`` behind the last
sample, and what it reports for *now* is a prediction over ``lead_time`` from
that state, with the elevation ahead taken from a forecast (a wave radar's, or
the autoregressive one of :mod:`.forecast`), and its uncertainty.

Measured elsewhere (a wave buoy at ``(x, y)``, :mod:`.wave_sensors`), the
elevation reaches the origin after travelling ``s = x cos(beta) + y sin(beta)``
along the waves, so the transfer is ``F(omega) exp(-i k s)`` and the filter's
support moves by the group delay ``-s / c_g``: later for a buoy upwave.

Discrete taps are ``taps[k] = h((k - n_lead) dt) dt`` for ``k = 0 .. n_taps - 1``,
so that ``F[n] = sum_k taps[k] eta[n + n_lead - k]``; arrays are (time, mode).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from .database import HydroDatabase
from .errors import FloatingBodyError
from .wave_sensors import along_waves_m, wavenumber
from .waves import cos_2s_directions

__all__ = ["ExcitationFilter", "excitation_filter", "impulse_response", "directional_forces", "fitted_support",
           "fine_frequency_grid", "splined_force", "transfer_impulse_response"]


@dataclass(frozen=True)
class ExcitationFilter:
    """FIR filter from elevation at the origin [m] to the generalized excitation forces [N, N m]."""

    dt: float
    taps: np.ndarray          # (n_taps, N)
    n_lead: int
    heading_deg: float
    shift_m: float = 0.0      # where the elevation is measured, along the waves from the origin [m]
    spreading_s: float = 0.0  # cos-2s spreading of the sea the filter is made for (0: long-crested)

    @property
    def lead_time(self) -> float:
        """How far ahead of a step the elevation must be known [s]."""
        return self.n_lead * self.dt

    @property
    def n_taps(self) -> int:
        """Number of taps."""
        return self.taps.shape[0]

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """Discrete-time transfer ``sum_k taps[k] exp(i omega (k - n_lead) dt)``, (n_omega, N)."""
        lags = (np.arange(self.n_taps) - self.n_lead) * self.dt
        return np.exp(1j * np.outer(np.atleast_1d(omega), lags)) @ self.taps

    def force(self, eta: np.ndarray) -> np.ndarray:
        """
        Excitation (n_t, N) of a whole elevation record ``eta`` (n_t,) sampled at ``dt``.

        Every sample sees the elevation ahead of it (hindcast).  Before the first
        and after the last sample the elevation is taken as zero.  Modes the
        heading does not excite (all taps zero) get zeros without an FFT.
        """
        from scipy.signal import oaconvolve

        eta = np.asarray(eta, dtype=float)
        n_t = len(eta)
        out = np.zeros((n_t, self.taps.shape[1]))
        active = np.nonzero(np.any(self.taps != 0.0, axis=0))[0]
        if n_t and len(active):
            full = oaconvolve(eta[:, None], self.taps[:, active], axes=0)   # overlap-add FFT convolution
            out[:, active] = full[self.n_lead:self.n_lead + n_t]
        return out


def _taper(omega: np.ndarray, omega_start: float, omega_end: float) -> np.ndarray:
    x = np.clip((omega - omega_start) / (omega_end - omega_start), 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * x))


#: Rows of the Fourier kernel made per numpy call in :func:`impulse_response`.
KERNEL_BLOCK_ROWS = 128


def fine_frequency_grid(omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the uniform grid from 0 to ``omega[-1]`` the impulse responses are integrated on, and its weights."""
    omega = np.asarray(omega, dtype=float)
    d_omega = min(0.25 * np.min(np.diff(omega)), 0.005)
    grid = np.arange(0.0, omega[-1] + 0.5 * d_omega, d_omega)
    weights = np.full(len(grid), d_omega)
    weights[0] = weights[-1] = 0.5 * d_omega
    return grid, weights


def splined_force(omega: np.ndarray, force: np.ndarray, grid: np.ndarray, taper_start: float = 0.7) -> np.ndarray:
    """
    ``force`` (n_omega, ...) on ``grid``: extended linearly to 0, a cubic spline, tapered from ``taper_start``.

    The taper is a raised cosine from ``taper_start omega_max`` to zero at the top of the database
    (a sharp cut would make the impulse response ring).
    """
    slope = (force[1] - force[0]) / (omega[1] - omega[0])
    f0 = force[0] - slope * omega[0]
    ext_omega = np.concatenate([[0.0], omega])
    ext_force = np.concatenate([f0[None], force])
    fine = CubicSpline(ext_omega, ext_force, axis=0)(grid)
    taper = _taper(grid, taper_start * omega[-1], omega[-1])
    fine *= taper.reshape(-1, *([1] * (fine.ndim - 1)))
    return fine


def transfer_impulse_response(grid: np.ndarray, weights: np.ndarray, fine: np.ndarray, tau: np.ndarray
                              ) -> np.ndarray:
    """``(1/pi) Re sum_g weights[g] fine[g] exp(-i grid[g] tau)`` (n_tau, N): a transfer on the fine grid in time."""
    # the kernel made in blocks of rows (the same numbers): each numpy call stays short, so that a
    # worker thread making a filter (a run-time change) leaves the interpreter to the sample callbacks
    kernel = np.empty((len(tau), len(grid)), dtype=complex)
    for start in range(0, len(tau), KERNEL_BLOCK_ROWS):
        rows = slice(start, start + KERNEL_BLOCK_ROWS)
        np.multiply(np.exp(-1j * np.outer(tau[rows], grid)), weights, out=kernel[rows])
    return (kernel @ fine).real / np.pi


def impulse_response(omega: np.ndarray, force: np.ndarray, tau: np.ndarray, taper_start: float = 0.7,
                     phase_factor=None) -> np.ndarray:
    """
    Impulse response ``h(tau)`` (n_tau, N) of the excitation ``force`` (n_omega, N) given on ``omega``.

    ``F`` is extended linearly to ``omega = 0`` and tapered by a raised cosine
    from ``taper_start * omega_max`` to ``omega_max``; the integral uses a fine
    uniform grid (trapezoidal rule on a cubic spline through the points).

    The interpolant sets the tail of ``h``: every kink of a piecewise-linear
    ``F`` leaves a ``1 / tau^2`` tail, and in oblique seas the phase of ``F``
    turns fast (``2 omega x / g`` per rad/s at a distance ``x`` along the
    waves), so on the crane barge's 0.02 rad/s grid the linear interpolant's
    tails kept the support at its 60 s limit at every heading but beam; the
    spline's (continuous slope) end within 32 s at 135 deg and 39 s in head
    seas.  At the database frequencies both equal ``F``.

    ``phase_factor(omega)`` (optional) multiplies ``F`` on the fine grid, after
    the interpolation: a propagation factor ``exp(-i k s)`` turns by
    ``2 omega s / g`` per rad/s (1.8 rad per database step at 3 rad/s, 150 m
    away), far too fast to interpolate, while ``F`` itself is smooth.  With
    ``force`` of shape (n_omega, n_dir, N) (one force per direction of a
    short-crested sea), ``phase_factor`` gives (n_grid, n_dir) and the
    response is that of the sum over the directions.
    """
    omega = np.asarray(omega, dtype=float)
    grid, weights = fine_frequency_grid(omega)
    fine = splined_force(omega, force, grid, taper_start)
    if fine.ndim == 3:
        fine = np.einsum("gd,gdn->gn", phase_factor(grid), fine)
    elif phase_factor is not None:
        fine *= phase_factor(grid)[:, None]
    return transfer_impulse_response(grid, weights, fine, tau)


def _window(n_lead: int, n_lag: int) -> np.ndarray:
    """Raised-cosine ends over about 5 % of each side of a support of ``n_lead + n_lag + 1`` taps."""
    window = np.ones(n_lead + n_lag + 1)
    for n_side, sl in ((n_lead, slice(0, None)), (n_lag, slice(None, None, -1))):
        n_w = max(1, int(0.05 * n_side))
        window[sl][:n_w] = 0.5 * (1 - np.cos(np.pi * (np.arange(n_w) + 0.5) / n_w))
    return window


def directional_forces(db: HydroDatabase, heading_deg: float, spreading_s: float = 0.0, extra=None,
                       extra_scale=None, extra_at=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the directions [deg], the forces per direction times its weight (n_omega, n_dir, N), their scales (N,).

    One direction (the heading, weight 1) for a long-crested sea (``spreading_s`` 0), else the
    quadrature of the cos-2s spreading (:func:`.waves.cos_2s_directions`); the force of a direction
    is the database's, linear in the complex amplitude between its headings, then the ``extra``
    columns (``extra_at(direction)`` in a short-crested sea).  The scale of a force is its largest
    value over all headings (``extra_scale`` for the extra columns; default: over the directions).
    """
    spreading = float(spreading_s)
    if not (np.isfinite(spreading) and spreading >= 0):
        raise FloatingBodyError(f"spreading exponent must be >= 0 (0: long-crested), found {spreading_s}")
    if spreading > 0 and extra is not None and extra_at is None:
        raise FloatingBodyError("a short-crested filter needs its extra columns at every direction: give extra_at")
    directions, weights = (np.array([float(heading_deg)]), np.ones(1)) if spreading == 0 else \
        cos_2s_directions(heading_deg, spreading)
    if spreading > 0 and extra_at is not None:
        extra = np.stack([extra_at(d) for d in directions], axis=1)        # (n_omega, n_dir, n_extra)
    per_direction = np.stack([db.excitation_at_heading(d) for d in directions], axis=1) * weights[:, None]
    scale = np.max(np.abs(db.excitation), axis=(0, 1))
    if extra is not None:
        extra = np.asarray(extra, dtype=complex)
        if extra.shape[0] != len(db.omega):
            raise FloatingBodyError(f"extra excitation columns: {extra.shape[0]} frequencies, the database has "
                                    f"{len(db.omega)}")
        extra_scale_of = np.max(np.abs(extra), axis=tuple(range(extra.ndim - 1)))
        if extra.ndim == 2:
            extra = extra[:, None, :]
        per_direction = np.concatenate([per_direction, extra * weights[:, None]], axis=2)
        scale = np.concatenate([scale, extra_scale_of if extra_scale is None
                                else np.asarray(extra_scale, dtype=float)])
    return directions, per_direction, scale


def excitation_filter(db: HydroDatabase, heading_deg: float, dt: float, *, tolerance: float = 2e-3,
                      max_time: float = 60.0, extra: np.ndarray | None = None,
                      extra_scale: np.ndarray | None = None, sensor_x_m: float = 0.0,
                      sensor_y_m: float = 0.0, spreading_s: float = 0.0, extra_at=None) -> ExcitationFilter:
    """
    Design the FIR excitation filter of ``db`` at ``heading_deg`` for the time step ``dt`` [s].

    The filter takes the elevation measured at ``(sensor_x_m, sensor_y_m)``
    (default the origin) to the forces: ``F(omega) exp(-i k s)``, ``s`` the
    sensor's distance along the waves and ``k`` the wavenumber at the
    database's water depth (:mod:`.wave_sensors`).  Its support may then reach
    ``|s| / c_g`` beyond ``max_time`` (the group delay at the top of the band).

    The support ``[-lead, lag]`` is the shortest (lead first, then lag) whose
    frequency response matches ``F(omega)`` on the database frequencies up to
    the taper to within ``tolerance`` of each mode's largest force.  ``extra``
    (n_omega, n_extra), on the database frequencies, adds filter columns after
    the ``N`` forces with the same support (the sections' wave loads of
    :mod:`.sectional_model`); ``extra_scale`` (n_extra,) is their largest value over
    all headings (default: at this one), below which a column counts as not excited.

    ``spreading_s`` > 0: the sea is short-crested, cos-2s about ``heading_deg``
    (:func:`.waves.cos_2s_directions`), and the filter gives the expected force
    given the sensor's elevation: with ``D(theta)`` the spreading and
    ``s(theta)`` the sensor's distance along each direction, the transfer is
    ``integral D(theta) F(omega, theta) exp(-i k s(theta)) d theta`` (the cross
    spectrum of force and elevation over the elevation's spectrum, the Wiener
    filter of one sensor).  ``extra_at(heading_deg)`` then gives the extra
    columns at each direction (instead of ``extra``, which is at the mean heading).
    """
    if not (np.isfinite(dt) and dt > 0):
        raise FloatingBodyError(f"time step must be positive, found {dt}")
    if np.pi / dt < db.omega[-1]:
        raise FloatingBodyError(f"time step {dt} s is too coarse for the database (Nyquist {np.pi / dt:.3g} "
                                f"rad/s below omega_max {db.omega[-1]:.3g} rad/s): use dt <= "
                                f"{np.pi / db.omega[-1]:.3g} s")
    directions, per_direction, scale = directional_forces(db, heading_deg, spreading_s, extra, extra_scale,
                                                          extra_at)
    spreading = float(spreading_s)
    shifts = np.array([along_waves_m(sensor_x_m, sensor_y_m, d) for d in directions])

    def shifted(w: np.ndarray) -> np.ndarray:
        return np.exp(-1j * np.outer(wavenumber(w, db.water_depth, db.g), shifts))      # (n_w, n_dir)

    if np.all(shifts == 0.0):
        # at the origin every direction's elevation is the same: the forces are summed before the spline
        force, phase_factor, mean_force = per_direction.sum(axis=1), None, per_direction.sum(axis=1)
    elif len(directions) == 1:
        force, phase_factor, mean_force = per_direction[:, 0], lambda w: shifted(w)[:, 0], per_direction[:, 0]
    else:
        force, phase_factor, mean_force = per_direction, shifted, per_direction.sum(axis=1)
    # A mode this heading does not excite (surge of a symmetric hull in beam
    # seas) carries only BEM round-off; it must not set the support.
    active = np.max(np.abs(mean_force), axis=0) > 1e-6 * np.where(scale > 0, scale, 1.0)
    force = np.where(active, force, 0.0)
    shift = along_waves_m(sensor_x_m, sensor_y_m, heading_deg)
    if np.any(shifts != 0.0):
        # the group delay |s| / c_g is at most 2 omega |s| / g (deep water; shallower water is faster)
        max_time += 2.0 * db.omega[-1] * float(np.max(np.abs(shifts))) / db.g
    n_max = int(np.ceil(max_time / dt))
    tau = np.arange(-n_max, n_max + 1) * dt
    h = impulse_response(db.omega, force, tau, phase_factor=phase_factor)
    band = db.omega <= 0.7 * db.omega[-1]
    if phase_factor is None:
        target = force[band]
    elif force.ndim == 3:
        target = np.einsum("wd,wdn->wn", phase_factor(db.omega[band]), force[band])
    else:
        target = force[band] * phase_factor(db.omega[band])[:, None]
    # the tolerance is on each force's scale over all headings: a force this heading barely
    # excites (the horizontal bending of a free-free hull in beam seas, a residual of its end
    # walls) would otherwise set the support by its own relative error, for no effect on the motions
    allowed = tolerance * np.maximum(scale, 1e-300)
    taps, n_lead = fitted_support(h, n_max, dt, db.omega[band], target, active, allowed)
    return ExcitationFilter(dt=float(dt), taps=taps, n_lead=int(n_lead), heading_deg=float(heading_deg),
                            shift_m=shift, spreading_s=spreading)


def fitted_support(h: np.ndarray, n_max: int, dt: float, omega: np.ndarray, target: np.ndarray,
                   active: np.ndarray, allowed: np.ndarray, lead_min: int = 0,
                   lead_max: int | None = None) -> tuple[np.ndarray, int]:
    """
    Return the taps and ``n_lead`` of the shortest support of ``h`` (on ``tau = -n_max .. n_max`` steps) that fits.

    The support ``[-lead, lag]`` is the shortest (lead first, then lag; the lead above
    ``lead_min``, the lag above ``max(0, -lead)``) whose windowed taps have a frequency response within
    ``allowed`` (N,) of ``target`` (n_omega, N) at ``omega`` on the ``active`` columns.
    ``lead_max`` (default ``n_max``) caps the lead (the samples ahead that are known): a
    capped filter is the best that the samples allow, not within ``allowed`` of ``target``; its
    lag is then the shortest within ``allowed`` of the capped filter of the longest lag.
    """
    lead_max = n_max if lead_max is None else max(lead_min, min(int(lead_max), n_max))

    def taps_of(n_lead: int, n_lag: int) -> np.ndarray:
        return h[n_max - n_lead:n_max + n_lag + 1] * _window(n_lead, n_lag)[:, None] * dt

    def response(n_lead: int, n_lag: int) -> np.ndarray:
        return ExcitationFilter(dt, taps_of(n_lead, n_lag), n_lead, 0.0).frequency_response(omega)

    def error(n_lead: int, n_lag: int, reference: np.ndarray = target) -> bool:
        err = np.max(np.abs(response(n_lead, n_lag) - reference), axis=0)
        return bool(np.all(err[active] <= allowed[active]))

    def shortest(fits, lo: int, hi: int) -> int:
        if not fits(hi):
            return hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if fits(mid) else (mid, hi)
        return hi

    n_lead = shortest(lambda n: error(n, n_max), lead_min, lead_max)
    reached = target if error(n_lead, n_max) else response(n_lead, n_max)     # capped: the best it reaches
    n_lag = shortest(lambda n: error(n_lead, n, reached), max(0, -n_lead), n_max)
    return taps_of(n_lead, n_lag), int(n_lead)
