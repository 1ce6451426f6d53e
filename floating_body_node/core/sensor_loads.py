"""
The wave loads from several sensors jointly in a short-crested sea: one filter per sensor (a Wiener estimate).

In a sea of directional spectrum ``S(omega) D(theta)`` (cos-2s spreading
about the heading, :func:`.waves.cos_2s_directions`) the elevation at a sensor
``j`` at ``(x_j, y_j)`` is the sum over the directions of the waves shifted
by ``s_j(theta) = x_j cos(theta) + y_j sin(theta)`` along each, and the force
the sum of each direction's ``F(omega, theta)`` (:mod:`.excitation`).  The
linear estimate of the force from all the sensors' records with the least
error variance is, frequency by frequency,

``F^(omega) = W(omega) eta(omega)``, ``W = C G^-1``, with
``G_jl = integral D(theta) exp(i k (s_j - s_l)) d theta + noise delta_jl`` (the
elevations' coherence) and ``C_mj = integral D(theta) F_m(omega, theta)
exp(-i k s_j) d theta`` (the forces' cross spectrum with each elevation), both
over ``S(omega)``, which cancels; ``noise`` is the sensors' noise variance
over the elevation's.  For one sensor at the origin without noise ``W`` is
the force averaged over the directions (:func:`.excitation.excitation_filter`
with ``spreading_s``): the buoys add what the spread of directions hides from
one point, the force's own directional content (the yaw moment a buoy to
either side sees, the part of the roll moment that is not coherent with the
elevation at the origin).

Each column of ``W`` is made a FIR filter as the excitation filter is: the
reference's drives the vessel (:attr:`.simulator.Simulator.excitation`), the
other sensors' (:class:`SensorLoads`) add their loads, from their samples
``delay`` steps behind the reference's (:mod:`.wave_sensors`): their lead is
capped so that the confirmed step has every sample it needs.  Over the
horizon a sensor's samples not yet known count as zero: the loads keep what
its past tells.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .database import HydroDatabase
from .errors import FloatingBodyError
from .excitation import (ExcitationFilter, directional_forces, fine_frequency_grid, fitted_support, splined_force,
                         transfer_impulse_response)
from .wave_sensors import along_waves_m, wavenumber
from .waves import cos_2s_directions

__all__ = ["joint_filters", "SensorLoads", "residual_spectrum", "markov_parameters", "sum_stride", "FILTER_NOISE_FLOOR"]

#: The joint filters are made for sensors at least this noisy (their noise variance over the elevation's),
#: whatever the sensors' own: made for exact sensors, they amplify the error of the sensors' forecasts
#: over the horizon (a cos-2s sea of s = 10, the origin and three buoys 150 m upwave, heave 20 s ahead:
#: skill 0.710 made for 0.01, 0.667 for 0.001, 0.608 for 0.0001).  The bands take the sensors' own noise
#: (:func:`residual_spectrum`).
FILTER_NOISE_FLOOR = 0.01


def _coherence(k: np.ndarray, shifts: np.ndarray, weights: np.ndarray, noise: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Return ``exp(i k s_j(theta))`` (n_w, n_s, n_dir) and the coherence ``G`` (n_w, n_s, n_s) with the noise."""
    phase = np.exp(1j * k[:, None, None] * shifts[None])
    coherence = np.einsum("d,wjd,wld->wjl", weights, phase, phase.conj())
    coherence += noise * np.eye(shifts.shape[0])
    return phase, coherence


def _cross(forces: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """``C`` (n_w, N, n_s), each force's cross spectrum with each sensor, from the weighted forces per direction."""
    return np.einsum("wdm,wjd->wmj", forces, phase.conj())


def _wiener(cross: np.ndarray, coherence: np.ndarray) -> np.ndarray:
    """``W = C G^-1`` (n_w, N, n_s)."""
    return np.linalg.solve(coherence.transpose(0, 2, 1), cross.transpose(0, 2, 1)).transpose(0, 2, 1)


def _weights(forces: np.ndarray, phase: np.ndarray, coherence: np.ndarray) -> np.ndarray:
    """``W = C G^-1`` (n_w, N, n_s) from the weighted forces per direction (n_w, n_dir, N)."""
    return _wiener(_cross(forces, phase), coherence)


def joint_filters(db: HydroDatabase, heading_deg: float, spreading_s: float, positions, dt: float, *,
                  noise: float = 0.01, delay_steps: int = 0, tolerance: float = 2e-3, max_time: float = 60.0,
                  extra_at=None, extra_scale=None) -> tuple[list[ExcitationFilter], list[ExcitationFilter]]:
    """
    Return the FIR filters (one per sensor at ``positions``, ``(x, y)`` [m]) of the joint estimate of the loads.

    And, per other sensor, the filter of its elevation expected from the reference's
    (``G_j0 / G_00``: what stands for its samples not yet known, :attr:`SensorLoads.fills`).

    ``positions[0]`` is the reference: its filter is searched as :func:`.excitation.excitation_filter`'s
    (the shortest support within ``tolerance``); the others' leads are capped at the reference's
    minus ``delay_steps`` (their samples come that many steps behind).  ``spreading_s`` > 0 (a
    long-crested sea has one sensor tell everything: use :func:`.excitation.excitation_filter`).
    """
    if not spreading_s > 0:
        raise FloatingBodyError("a joint estimate of the loads needs a short-crested sea: wave_spreading > 0")
    if not (np.isfinite(noise) and noise > 0):
        raise FloatingBodyError(f"the sensors' relative noise variance must be positive, found {noise}")
    if np.pi / dt < db.omega[-1]:
        raise FloatingBodyError(f"time step {dt} s is too coarse for the database: use dt <= "
                                f"{np.pi / db.omega[-1]:.3g} s")
    positions = [(float(x), float(y)) for x, y in positions]
    directions, forces, scale = directional_forces(db, heading_deg, spreading_s, None, extra_scale, extra_at)
    _, weights = cos_2s_directions(heading_deg, spreading_s)
    shifts = np.array([[along_waves_m(x, y, d) for d in directions] for x, y in positions])     # (n_s, n_dir)
    # a force the directions excite, even if their mean cancels (the yaw moment of a beam sea spread to
    # both sides: the sensors to either side tell it apart)
    kept = weights >= 1e-3 * weights.max()
    raw = np.abs(forces[:, kept]) / weights[kept][:, None]
    active = np.max(raw, axis=(0, 1)) > 1e-6 * np.where(scale > 0, scale, 1.0)
    forces = np.where(active, forces, 0.0)
    # on the fine grid of the transform, and on the database's frequencies (the fit of the support)
    grid, grid_weights = fine_frequency_grid(db.omega)
    phase, coherence = _coherence(wavenumber(grid, db.water_depth, db.g), shifts, weights, noise)
    fine = _weights(splined_force(db.omega, forces, grid), phase, coherence)          # (n_grid, N, n_s)
    band = db.omega <= 0.7 * db.omega[-1]
    phase_b, coherence_b = _coherence(wavenumber(db.omega[band], db.water_depth, db.g), shifts, weights, noise)
    target = _weights(forces[band], phase_b, coherence_b)
    max_time += 2.0 * db.omega[-1] * float(np.max(np.abs(shifts))) / db.g
    n_max = int(np.ceil(max_time / dt))
    tau = np.arange(-n_max, n_max + 1) * dt
    n_s, n_f = len(positions), fine.shape[1]
    h = transfer_impulse_response(grid, grid_weights, fine.reshape(len(grid), -1), tau).reshape(len(tau), n_f, n_s)
    allowed = tolerance * np.maximum(scale, 1e-300)
    filters = []
    for j, (x, y) in enumerate(positions):
        cap = None if j == 0 else filters[0].n_lead - int(delay_steps)
        taps, n_lead = fitted_support(h[:, :, j], n_max, dt, db.omega[band], target[:, :, j], active, allowed,
                                      lead_min=0 if j == 0 else -n_max, lead_max=cap)
        filters.append(ExcitationFilter(float(dt), taps, n_lead, float(heading_deg),
                                        shift_m=along_waves_m(x, y, heading_deg), spreading_s=float(spreading_s)))
    # each other sensor's elevation expected from the reference's: G_j0 / G_00 (the samples not yet known)
    taper = splined_force(db.omega, np.ones((len(db.omega), 1)), grid)[:, 0]
    expected = coherence[:, 1:, 0] / coherence[:, :1, 0] * taper[:, None]                 # (n_grid, n_s - 1)
    h_fill = transfer_impulse_response(grid, grid_weights, expected, tau)
    target_fill = coherence_b[:, 1:, 0] / coherence_b[:, :1, 0]
    fills = []
    for j in range(1, n_s):
        taps, n_lead = fitted_support(h_fill[:, j - 1:j], n_max, dt, db.omega[band], target_fill[:, j - 1:j],
                                      np.ones(1, bool), np.full(1, tolerance), lead_min=-n_max)
        fills.append(ExcitationFilter(float(dt), taps, n_lead, float(heading_deg), spreading_s=float(spreading_s)))
    return filters, fills


@dataclass(frozen=True)
class SensorLoads:
    """
    The loads from the other sensors of a joint estimate (:func:`joint_filters`), applied to their samples.

    ``names`` the sensors, ``positions`` where they were when the filters were made, ``filters``
    theirs; their samples are ``delay_steps`` behind the reference's, whose filter has ``n_lead``.
    The load at the confirmed step ``c = n - n_lead`` (``n`` samples) from sensor ``j`` is
    ``sum_k taps[k] eta_j(c + lead_j - k)``, ``eta_j(t)`` the sample counted ``t + delay_steps``:
    its last :meth:`span` samples hold every one it needs, now and over the horizon (the later ones
    are not known yet: they count as zero, or, given the reference's samples and forecast, as
    the elevation ``fills[j]`` expects from them).
    """

    names: tuple[str, ...]
    positions: tuple[tuple[float, float], ...]
    filters: tuple[ExcitationFilter, ...]
    delay_steps: int
    n_lead: int
    fills: tuple[ExcitationFilter, ...] = ()

    def offset(self, j: int) -> int:
        """Return the steps from sensor ``j``'s newest sample to the newest its confirmed load needs (<= 0)."""
        return self.filters[j].n_lead + self.delay_steps - self.n_lead

    def span(self, j: int) -> int:
        """Return how many samples of sensor ``j`` the loads read (the newest last)."""
        return self.filters[j].n_taps - self.offset(j)

    @property
    def max_span(self) -> int:
        """The longest :meth:`span`."""
        return max(self.span(j) for j in range(len(self.filters)))

    @cached_property
    def strides(self) -> tuple[int, ...]:
        """Per sensor, the stride of the sums that make its loads at a step (:func:`sum_stride`)."""
        return tuple(sum_stride(f.taps, f.dt) for f in self.filters)

    @cached_property
    def _taps_reversed(self) -> tuple[tuple[int, np.ndarray], ...]:
        """Per sensor, the first sample its strided sum reads (oldest first) and its taps there, reversed."""
        return tuple(_strided(f.taps[::-1], m) for f, m in zip(self.filters, self.strides))

    def confirmed(self, windows) -> np.ndarray:
        """
        Return the loads (len, N) at confirmed steps from each sensor's last :meth:`span` samples there.

        ``windows[j]`` (len, span_j), oldest first; a sample not known (NaN) counts as zero.  The
        sum over the taps reads every :attr:`strides` ``[j]``-th sample (:func:`sum_stride`).
        """
        out = 0.0
        for j, w in enumerate(windows):
            first, taps = self._taps_reversed[j]
            n_taps = self.filters[j].n_taps
            out = out + _known_product(np.asarray(w)[:, first:n_taps:self.strides[j]], taps)
        return out

    def over_horizon(self, windows, n_steps: int, reference=None, n_known: int = 0, own=None) -> np.ndarray:
        """
        Return the loads (len, n_steps, N) from the confirmed step on.

        ``windows`` as :meth:`confirmed`.  Each sensor's later samples are its own forecast where
        ``own`` (len, n_sensors, n_ahead) has one (not NaN), else, with ``reference`` (len, n_ref)
        the reference's samples at the same points (its latest known at ``n_known - 1``, then its
        forecast), the elevation :attr:`fills` expects from those; else zero.
        """
        import scipy.fft as sfft

        k_max = max(f.n_taps for f in self.filters)
        extended = []
        for j, w in enumerate(windows):
            k = self.filters[j].n_taps
            w = np.nan_to_num(np.asarray(w, dtype=float))
            span = w.shape[1]
            n_after = k + n_steps - 1 - span
            parts = [np.zeros((len(w), k_max - k)), w]      # padded: every sensor's loads start at k_max - 1
            if n_after > 0 and (own is not None or (reference is not None and self.fills)):
                after = np.zeros((len(w), n_after))
                given = np.zeros(len(w), dtype=bool)
                if own is not None:
                    forecast = own[:, j, :n_after]
                    given = np.isfinite(forecast).all(axis=1)
                    after[given, :forecast.shape[1]] = forecast[given]
                if not given.all() and reference is not None and self.fills:   # expected from the reference's
                    after[~given] = self._expected(j, reference[~given], n_known, n_after)
                parts.append(after)
            extended.append(np.concatenate(parts, axis=1))
        n_fft = sfft.next_fast_len(max(e.shape[1] for e in extended) + k_max - 1, real=True)
        # the loads' spectra summed over the sensors, one inverse transform for all
        spec = 0.0
        for j, e in enumerate(extended):
            spec = spec + sfft.rfft(e, n_fft, axis=1)[:, :, None] * self._taps_spectrum(j, n_fft)[None]
        full = sfft.irfft(spec, n_fft, axis=1)
        out = np.zeros((len(extended[0]), n_steps, full.shape[2]))
        m = min(n_steps, n_fft - (k_max - 1))
        out[:, :m] = full[:, k_max - 1:k_max - 1 + m]
        return out

    def _taps_spectrum(self, j: int, n_fft: int) -> np.ndarray:
        """Return the transform (n_fft // 2 + 1, N) of sensor ``j``'s taps, kept per length."""
        key = (j, n_fft)
        cache = self._spectra
        if key not in cache:
            import scipy.fft as sfft

            cache[key] = sfft.rfft(self.filters[j].taps, n_fft, axis=0)
        return cache[key]

    @cached_property
    def _spectra(self) -> dict:
        return {}

    def _expected(self, j: int, reference: np.ndarray, n_known: int, n_after: int) -> np.ndarray:
        """
        Sensor ``j``'s ``n_after`` samples after its latest, expected from the reference's (len, n_after).

        Its sample counted ``n + u`` is its elevation at the step ``n + u - delay_steps``, which
        :attr:`fills` gives from the reference's up to ``lead`` steps after it (zero beyond those given).
        """
        from scipy.signal import fftconvolve

        if n_after <= 0:
            return np.zeros((len(reference), 0))
        fill = self.fills[j]
        conv = fftconvolve(reference, fill.taps[None, :, 0], axes=1)        # [p] = sum_k taps[k] ref[p - k]
        # the step n + u - delay needs ref[n_known - 1 + u - delay + lead]: conv index p = that
        first = n_known - 1 + 1 - self.delay_steps + fill.n_lead
        p = first + np.arange(n_after)
        out = np.zeros((len(reference), n_after))
        ok = (p >= 0) & (p < conv.shape[1])
        out[:, ok] = conv[:, p[ok]]
        return out

    def nowcast_map(self, j: int, markov: np.ndarray, n_lead: int) -> np.ndarray:
        """
        Return (span_j, n_rows): ``y[c + n_lead] = sum_i markov[n_lead - i] F_j(c + i)`` from sensor ``j``'s samples.

        ``markov`` (>= n_lead + 1, n_rows, N) are the Markov parameters (``d``, then ``c phi^(i-1) gamma``).
        Sample ``l`` of the window enters ``F_j(c + i)`` through ``taps[k - 1 + i - l]``, so its row is
        ``sum_u markov[u] taps[n_lead + k - 1 - l - u]``: a convolution of the two.
        """
        from scipy.signal import fftconvolve

        taps = self.filters[j].taps                                       # (k, N)
        k, span = taps.shape[0], self.span(j)
        full = fftconvolve(taps[:, None, :], markov[:n_lead + 1], axes=0).sum(axis=-1)   # (k + n_lead, n_rows)
        t = n_lead + k - 1 - np.arange(span)
        rows = np.zeros((span, markov.shape[1]))
        ok = (t >= 0) & (t < full.shape[0])
        rows[ok] = full[t[ok]]
        return rows

    # -- the loads at the predictor's steps, from its histories of the other sensors -----------------
    def _windows(self, j: int, aux_names, histories, counts) -> np.ndarray:
        """Sensor ``j``'s last :meth:`span` samples at each of ``counts`` (zeros while it has no slot)."""
        name = self.names[j]
        if name not in aux_names:
            return np.zeros((len(counts), self.span(j)))
        hist = histories[list(aux_names).index(name)]
        if len(counts) == 1 and counts[0] == hist.count:
            return hist.last(self.span(j))[None]                  # the latest: a plain view (the node's)
        return hist.windows(self.span(j), counts)

    def confirmed_at(self, aux_names, histories, counts, chunk: int = 256) -> np.ndarray:
        """Return the loads (len(counts), N) at the confirmed step of each of ``counts`` (the predictor's)."""
        counts = np.asarray(counts, dtype=np.int64)
        out = np.zeros((len(counts), self.filters[0].taps.shape[1]))
        for lo in range(0, len(counts), chunk):
            part = counts[lo:lo + chunk]
            out[lo:lo + chunk] = self.confirmed([self._windows(j, aux_names, histories, part)
                                                 for j in range(len(self.names))])
        return out

    def nowcast_maps(self, system) -> list[np.ndarray]:
        """
        Return per sensor (span_j, ny): its samples' share of the outputs now (``n_lead`` after the confirmed).

        Read whole: the share is cut at the confirmed step (the loads before it are in the confirmed
        state), an edge that a strided sum (:func:`sum_stride`) would fold in at 1e-3 of it.
        """
        markov = markov_parameters(system, self.n_lead + 1)
        return [self.nowcast_map(j, markov, self.n_lead) for j in range(len(self.names))]

    def nowcast_at(self, aux_names, histories, counts, maps, chunk: int = 256) -> np.ndarray:
        """Return the loads' share of the outputs now (len(counts), ny), ``maps`` from :meth:`nowcast_maps`."""
        counts = np.asarray(counts, dtype=np.int64)
        out = np.zeros((len(counts), maps[0].shape[1]))
        for lo in range(0, len(counts), chunk):
            part = counts[lo:lo + chunk]
            for j, rows in enumerate(maps):
                out[lo:lo + chunk] += _known_product(self._windows(j, aux_names, histories, part), rows)
        return out

    def own_forecasts(self, points, counts, n_future: int, forecasts, aux_names, states_of) -> np.ndarray:
        """
        Return the sensors' own forecasts after each point (len(points), n_sensors, n_future); NaN: none.

        ``points`` the predictor's (their forecast fits: :class:`.forecast.SensorForecast`),
        ``states_of(counts, fit)`` their forecast states; a point given a forecast has none.
        """
        out = np.full((len(points), len(self.names), n_future), np.nan)
        for ar in {id(p.ar): p.ar for p in points if p.ar is not None and p.ar.aux_weights}.values():
            rows = [i for i, p in enumerate(points) if p.ar is ar and (forecasts is None or forecasts[i] is None)]
            if not rows:
                continue
            own = ar.fit.sensors
            states = states_of(np.asarray(counts)[rows], own)
            for j, name in enumerate(self.names):
                slot = list(aux_names).index(name) if name in aux_names else -1
                if slot in own.aux:
                    i = own.aux.index(slot)
                    out[rows, j] = states @ ar.aux_weights[i][:n_future].T + own.aux_means[i]
        return out

    def horizon_at(self, aux_names, histories, counts, n_steps: int, reference=None, n_known: int = 0,
                   own=None) -> np.ndarray:
        """Return the loads (len(counts), n_steps, N) from the confirmed step at each of ``counts`` on."""
        return self.over_horizon([self._windows(j, aux_names, histories, np.asarray(counts, dtype=np.int64))
                                  for j in range(len(self.names))], n_steps, reference, n_known, own)


def sum_stride(taps: np.ndarray, dt: float, floor: float = 1e-4) -> int:
    """
    Return the stride of a strided sum that gives a FIR filter's output at a step as the full sum does.

    ``sum_k taps[k] eta[n - k]`` samples ``g(k) = taps[k] eta[n - k]``; with both band-limited
    (the filter's band ``W``, where its response is above ``floor`` of its largest, and the sea's
    in it) ``g`` is band-limited to ``2 W``, and ``m sum_i g(i m)`` is its sum as long as the
    strided grid's Nyquist frequency ``pi / (m dt)`` is above ``2 W``: taken at 3 W.  A buoy's
    samples interpolated onto the fine grid and its noise leave images that the strided sum folds
    in at some 1e-4 of the loads at most (measured: 3e-7 to 4e-4 at strides 2, 5 and 10 for a 5 Hz
    buoy), far within the filters' own fit (2e-3).  A filter's sums read a fifth of its samples
    at the 0.05 s step.
    """
    taps = np.asarray(taps, dtype=float)
    n_fft = 4 * len(taps)
    response = np.abs(np.fft.rfft(taps, n_fft, axis=0)).max(axis=1)
    if not np.any(response > 0):
        return 1
    omega = 2 * np.pi * np.fft.rfftfreq(n_fft, dt)
    band = float(omega[response > floor * response.max()].max())
    return max(1, int(np.pi / (3.0 * band * dt))) if band > 0 else 1


def _strided(rows: np.ndarray, stride: int) -> tuple[int, np.ndarray]:
    """Return the first of every ``stride``-th row ending at the last (the newest sample), and those rows times it."""
    first = (len(rows) - 1) % stride
    return first, np.ascontiguousarray(stride * rows[first::stride])


def _known_product(windows: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``windows @ matrix``, a sample not known (NaN) counting as zero (copied only for the rows that have one)."""
    out = windows @ matrix
    bad = ~np.isfinite(out).all(axis=1)
    if bad.any():
        out[bad] = np.nan_to_num(windows[bad]) @ matrix
    return out


def markov_parameters(system, n: int) -> np.ndarray:
    """Return ``h`` (n, ny, N) of a discrete system: ``h[0] = d``, ``h[i] = c phi^(i-1) gamma``."""
    out = np.empty((n, system.c.shape[0], system.gamma.shape[1]))
    out[0] = system.d
    rows = system.c
    for i in range(1, n):
        out[i] = rows @ system.gamma
        rows = rows @ system.phi
    return out


def residual_spectrum(db: HydroDatabase, heading_deg: float, spreading_s: float, positions, *, noise: float = 0.0,
                      sensor_noise: float | None = None, extra_at=None, extra_scale=None) -> np.ndarray:
    """
    Return the cross spectrum (n_omega, N, N) of the loads the sensors at ``positions`` leave unexplained.

    Per unit elevation spectrum, on the database's frequencies, the error of the estimate ``W eta``
    (module docstring) whichever way it is made (one sensor's :func:`.excitation.excitation_filter`
    with ``noise`` 0, or :func:`joint_filters` with ``noise``), for sensors of noise ``sensor_noise``
    (default ``noise``): ``E[F F^H] - C G^-1 C^H - (noise - sensor_noise) W W^H``, ``G`` with
    ``noise`` on its diagonal.  Zero in a long-crested sea with one sensor; the model error of the
    bands (:mod:`.prediction_operators`).
    """
    directions, forces, scale = directional_forces(db, heading_deg, spreading_s, None, extra_scale, extra_at)
    _, weights = cos_2s_directions(heading_deg, spreading_s)
    shifts = np.array([[along_waves_m(x, y, d) for d in directions] for x, y in positions])
    phase, coherence = _coherence(wavenumber(db.omega, db.water_depth, db.g), shifts, weights, noise)
    total = np.einsum("wdm,wdn->wmn", forces, forces.conj() / weights[None, :, None])
    cross = _cross(forces, phase)
    w = _wiener(cross, coherence)
    sensor_noise = noise if sensor_noise is None else float(sensor_noise)
    # C G^-1 C^H = W C^H; the filters made for sensors of ``noise`` err by (sensor_noise - noise) W W^H more
    # with sensors of ``sensor_noise``
    residual = total - w @ cross.conj().transpose(0, 2, 1) - (noise - sensor_noise) * (w @ w.conj().transpose(0, 2, 1))
    return 0.5 * (residual + residual.conj().transpose(0, 2, 1))
