"""
Estimates of the model's uncertain parameters from the measured motions: roll damping, metacentric height, wave loads.

The motion filter (:mod:`.motion_filter`) follows the real vessel now, but its
predictions ahead run on the model, and the model's error (roll damping wrong
by a factor of two or three, the metacentric height moved with the loading,
the wave loads a few per cent off) shows there.  This module fits those three
parameters to what the vessel does, in the frequency domain:

- over the latest ``window_s`` of input, the elevation at the reference sensor
  ``eta`` and each measured channel ``z_c`` are averaged onto a ``block_s`` grid
  and their cross-spectra estimated (Welch, Hann segments of ``segment_s``, half
  overlapping); the measured transfer is ``H_c = conj(S_z eta / S_eta eta)`` (the
  time dependence ``exp(-i omega t)`` of :mod:`.conventions`);
- the model's transfer of the same channel, as such an estimate sees it (averaged
  over the Hann window's kernel ``|W(w_k - w)|^2`` weighted by the record's own
  periodogram on the whole window's finer grid: without it a resonance narrower
  than a few bins, the roll's, looks more damped than it is), is the row of the
  channel over the outputs (:class:`.motion_filter.Channel`) times the outputs' RAOs
  (:func:`.frequency_domain.rao`, :func:`.model.load_raos`) of the vessel with
  roll damping ``B_rad(w_n) + b = k_B (B_rad(w_n) + b_0)`` (the total at the roll
  natural frequency, times ``k_B``), roll restoring ``k_C C[roll, roll]`` and wave
  loads ``k_F F``, by the sensor's phase ``exp(-i k s)``;
- ``(ln k_B, ln k_C, ln k_F)`` minimize the squared differences over the
  frequencies where the sea has energy (``S_eta eta`` at least 2 % of its peak),
  each over the standard deviation of its estimate, ``S_nn / (2 n S_eta eta)``
  with ``S_nn`` the part of the channel the elevation does not explain (noise;
  at least 2 % of ``|H|``, the model's own accuracy; ``n`` the independent
  segments), so that a channel that hardly responds (pitch in beam seas) does
  not pull the fit, by :func:`scipy.optimize.least_squares` within bounds;
  their standard deviations come from its Jacobian (times the misfit per degree
  of freedom, if above 1).

:class:`ModelIdentification` keeps the samples and fits every ``refit_s``;
the caller applies an estimate (:meth:`.simulator.Simulator.set_extra_damping`,
:meth:`.simulator.Simulator.set_corrections`).  Times are counted in simulator
steps of ``dt``; SI units.
"""

from __future__ import annotations

import collections
import dataclasses
from dataclasses import dataclass

import numpy as np

from .background import Background
from .database import HydroDatabase
from .errors import FloatingBodyError
from .frequency_domain import extra_damping_vector, rao, roll_radiation_damping_at_resonance
from .model import Crane, crane_matrices, load_raos
from .wave_sensors import along_waves_m, wavenumber

__all__ = ["VesselEstimate", "ModelIdentification", "EstimateJob"]

#: Bounds of the estimated factors (roll damping, roll restoring, wave loads).
FACTOR_BOUNDS = ((0.2, 10.0), (0.5, 1.5), (0.5, 1.5))
#: Least relative energy of the sea at a frequency used by the fit.
MIN_SEA_SHARE = 0.02
#: Half-width of the window's kernel taken into account [segment bins] (the Hann kernel beyond is below 1e-4).
SMOOTHING_BINS = 4


@dataclass(frozen=True)
class VesselEstimate:
    """The estimated factors with their standard deviations, and the fit's quality."""

    roll_damping_factor: float        # k_B: the total roll damping at the roll natural frequency
    roll_restoring_factor: float      # k_C: the roll restoring rho g V GM
    wave_load_factor: float           # k_F
    std: tuple[float, float, float]   # of the three factors
    extra_roll_damping: float         # the roll entry of extra_damping it gives [N m s/rad]
    residual: float                   # the fit's weighted residual relative to the measured response [-]
    channels: tuple[str, ...]
    count: int                        # the step it was made at

    @property
    def factors(self) -> np.ndarray:
        """Return the three factors as an array."""
        return np.array([self.roll_damping_factor, self.roll_restoring_factor, self.wave_load_factor])


class ModelIdentification:
    """
    Samples of the elevation and of the measured channels, and the fits of the model's uncertain parameters.

    Parameters
    ----------
    db
        The database of the model.
    crane
        The crane of the model (None: none or the database's).
    heading_deg
        Wave heading [deg].
    extra_damping, station_keeping
        The model's (the node's parameters), per mode.
    dt
        Simulator step [s].
    rows
        Each measurable channel's row over the model's outputs, by name.
    output_names
        The model's outputs (the rows are over them).
    window_s, segment_s, block_s, refit_s
        The span fitted, the Welch segments, the averaging grid and how often a fit is made [s].

    """

    def __init__(self, db: HydroDatabase, crane: Crane | None, heading_deg: float, extra_damping, station_keeping,
                 dt: float, rows: dict[str, np.ndarray], output_names, *, window_s: float = 1800.0,
                 segment_s: float = 512.0, block_s: float = 0.5, refit_s: float = 300.0) -> None:
        self.db = db
        self.crane = crane
        self._matrices: tuple[np.ndarray, np.ndarray] | None = None      # _mass_and_stiffness's
        self.heading_deg = float(heading_deg)
        self.extra = extra_damping_vector(db, extra_damping)
        self.station_keeping = station_keeping
        self.dt = float(dt)
        self.rows = rows
        self.output_names = tuple(output_names)
        self.window_steps = int(round(window_s / dt))
        # segments of segment_s, or a third of the window if shorter (at least three, half overlapping: five)
        self.segment_blocks = int(round(min(segment_s, window_s / 3.0) / block_s))
        self.block_steps = max(1, int(round(block_s / dt)))
        self.refit_steps = int(round(refit_s / dt))
        self.sensor_xy_m = (0.0, 0.0)
        self.estimate: VesselEstimate | None = None
        self.fits = 0
        self.last_failure = ""
        self._roll = db.index("roll") if "roll" in db.dof_names else None
        self._b_rad: float | None = None        # the radiation roll damping at the roll resonance, once
        self.clear()

    def clear(self) -> None:
        """Forget the samples (a restart, a new heading or sensor): the estimate is kept."""
        self._eta: collections.deque[tuple[int, float]] = collections.deque()
        self._meas: dict[str, collections.deque[tuple[int, float]]] = {}
        self._next_fit: int | None = None

    # -- samples ---------------------------------------------------------------------------------
    def add_elevation(self, count: int, eta: float) -> None:
        """Take the reference sensor's elevation [m] at step ``count``."""
        self._eta.append((count, float(eta)))
        # kept a window beyond the fit's: a block of samples may come before a fit of an earlier step
        while self._eta and self._eta[0][0] <= count - 2 * self.window_steps:
            self._eta.popleft()

    def add_measurement(self, count: int, channels, values) -> None:
        """Take measured values of channels at step ``count``."""
        for name, value in zip(channels, values):
            if name not in self.rows or not np.isfinite(value):
                continue
            q = self._meas.setdefault(name, collections.deque())
            q.append((count, float(value)))
            while q and q[0][0] <= count - 2 * self.window_steps:
                q.popleft()

    def start(self, count: int) -> None:
        """Start at step ``count`` (the first measurement): the first fit once half the window holds samples."""
        if self._roll is not None and self._next_fit is None:
            self._next_fit = count + self.window_steps // 2

    @property
    def next_fit(self) -> int | None:
        """The step of the next fit (None: not started)."""
        return self._next_fit

    def due(self, count: int) -> bool:
        """Whether a fit is due at step ``count``."""
        return self._next_fit is not None and count >= self._next_fit

    # -- the fit ---------------------------------------------------------------------------------
    def fit(self, count: int) -> VesselEstimate | None:
        """Fit the factors on the samples up to step ``count``; return the estimate (None: see ``last_failure``)."""
        return self.take(self.start_fit(count, background=False))

    def start_fit(self, count: int, background: bool = True) -> "EstimateJob":
        """
        Start the fit of step ``count`` on a copy of the samples, in a thread (``background``): :meth:`take` it.

        A fit takes one to three seconds on this 2-core machine: the node starts it at the step it is
        due and takes it a fixed number of steps later, the same step whatever the thread's speed.
        """
        self._next_fit = count + self.refit_steps
        samples = (list(self._eta), {name: list(q) for name, q in self._meas.items()})
        return EstimateJob(self, count, samples, background)

    def take(self, job: "EstimateJob") -> VesselEstimate | None:
        """Wait for a fit and keep its estimate; return it (None, and why in ``last_failure``, if none)."""
        estimate, failure = job.result()
        if estimate is None:
            self.last_failure = failure
            return None
        self.fits += 1
        self.last_failure = ""
        self.estimate = estimate
        return estimate

    def _blocks(self, samples, first: int, n_blocks: int) -> np.ndarray:
        """Average samples (count, value) onto the blocks of ``block_steps`` from ``first``; NaN where none."""
        sums = np.zeros(n_blocks)
        counts = np.zeros(n_blocks)
        for c, v in samples:
            b = (c - first) // self.block_steps
            if 0 <= b < n_blocks:
                sums[b] += v
                counts[b] += 1
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(counts > 0, sums / counts, np.nan)

    def _spectra(self, count: int, samples):
        eta_samples, measured = samples
        # the window, or the part of it since the first measurement (the first fit comes at half the window)
        starts = [q[0][0] for q in measured.values() if q] + [count - self.window_steps + 1]
        first = max(max(min(starts[:-1], default=starts[-1]), starts[-1]), eta_samples[0][0] if eta_samples else 0)
        n_blocks = (count - first + 1) // self.block_steps
        eta = _filled(self._blocks(eta_samples, first, n_blocks))
        if eta is None:
            raise FloatingBodyError("too few elevation samples in the window")
        names, ys = [], []
        for name, q in measured.items():
            y = _filled(self._blocks(q, first, n_blocks))
            if y is not None:
                names.append(name)
                ys.append(y)
        if not names:
            raise FloatingBodyError("no channel measured over most of the window")
        seg = self.segment_blocks
        if n_blocks < 2 * seg:
            raise FloatingBodyError("the window holds fewer than two segments")
        step = seg // 2
        window = np.hanning(seg)
        starts = range(0, n_blocks - seg + 1, step)
        e_spec = np.array([np.fft.rfft(window * (eta[s:s + seg] - eta[s:s + seg].mean())) for s in starts])
        see = np.mean(np.abs(e_spec) ** 2, axis=0)
        h, var = [], []
        n_seg = len(e_spec) / 2.0                   # half-overlapping segments: about half as many independent
        for y in ys:
            y_spec = np.array([np.fft.rfft(window * (y[s:s + seg] - y[s:s + seg].mean())) for s in starts])
            sye = np.mean(y_spec * np.conj(e_spec), axis=0)
            syy = np.mean(np.abs(y_spec) ** 2, axis=0)
            hk = np.conj(sye / np.maximum(see, 1e-300))
            # the variance of the estimate from the part of z the elevation does not explain (noise,
            # other inputs): S_nn / (2 n S_ee), S_nn = S_zz (1 - coherence); at least (2 % of |H|)^2, the
            # model's own accuracy
            noise = np.maximum(syy - np.abs(sye) ** 2 / np.maximum(see, 1e-300), 0.0)
            h.append(hk)
            var.append(np.maximum(noise / (2 * n_seg * np.maximum(see, 1e-300)), (0.02 * np.abs(hk)) ** 2 + 1e-300))
        block = self.block_steps * self.dt
        omega = 2 * np.pi * np.fft.rfftfreq(seg, block)
        d_omega = omega[1]
        keep = ((see >= MIN_SEA_SHARE * see.max()) & (omega >= self.db.omega[0] + SMOOTHING_BINS * d_omega)
                & (omega <= self.db.omega[-1] - SMOOTHING_BINS * d_omega))
        if np.count_nonzero(keep) < 4:
            raise FloatingBodyError("the sea has energy at fewer than 4 of the fit's frequencies")
        # What a segment's estimate sees is the transfer averaged over the window's kernel |W|^2 with the
        # sea's own spectrum as weight: the record's periodogram on the whole window's finer grid.
        fine = 2 * np.pi * np.fft.rfftfreq(n_blocks, block)
        periodogram = np.abs(np.fft.rfft(eta - eta.mean())) ** 2
        near = np.abs(omega[keep][:, None] - fine[None, :]) <= SMOOTHING_BINS * d_omega
        used = np.flatnonzero(near.any(axis=0))
        t = np.arange(seg) * block
        kernel = np.abs(np.exp(-1j * (omega[keep][:, None, None] - fine[used][None, :, None]) * t) @ window) ** 2
        weights = np.where(near[:, used], kernel * periodogram[used][None, :], 0.0)
        weights /= weights.sum(axis=1, keepdims=True)
        return omega[keep], np.array(var)[:, keep], names, np.array(h)[:, keep], (fine[used], weights)

    def _smoothed_model(self, factors: np.ndarray, names, smoothing) -> np.ndarray:
        """Return the model's transfer as the segments' estimate sees it (n_channels, n_omega kept)."""
        fine, weights = smoothing
        return self._model(fine, factors, names) @ weights.T

    def _mass_and_stiffness(self) -> tuple[np.ndarray, np.ndarray]:
        """M and C with the payload, made at the first fit (in its thread) and kept for every evaluation."""
        if self._matrices is None:
            db, crane = self.db, self.crane
            self._matrices = (db.mass, db.stiffness) if crane is None else crane_matrices(db, crane)
        return self._matrices

    def _model(self, omega: np.ndarray, factors: np.ndarray, names) -> np.ndarray:
        """Return the model's transfer (n_channels, n_omega) of each channel with the factors (k_B, k_C, k_F)."""
        k_b, k_c, k_f = factors
        db = self.db
        mass, stiffness = self._mass_and_stiffness()
        stiffness = stiffness.copy()
        stiffness[self._roll, self._roll] *= k_c
        vessel = dataclasses.replace(db, mass=mass, stiffness=stiffness)
        extra = self.extra.copy()
        extra[self._roll] = self._extra_roll(k_b)
        xi = rao(vessel, omega, self.heading_deg, extra, self.station_keeping) * k_f
        load_names, loads = load_raos(vessel, xi, omega, self.crane)
        w = omega[:, None]
        outputs = np.hstack([xi, -1j * w * xi, -w ** 2 * xi, loads])             # the model's output order
        x, y = self.sensor_xy_m
        s = along_waves_m(x, y, self.heading_deg)
        phase = np.exp(-1j * wavenumber(omega, db.g, db.water_depth) * s) if s else 1.0
        n = outputs.shape[1]
        return np.array([(self.rows[c][:n] @ outputs.T) * phase for c in names])

    def _extra_roll(self, k_b: float) -> float:
        if self._b_rad is None:
            self._b_rad = roll_radiation_damping_at_resonance(self.db, self.station_keeping)
        b_rad = self._b_rad
        return max(k_b * (b_rad + self.extra[self._roll]) - b_rad, 0.0)

    def _fit(self, count: int, samples, start_factors) -> VesselEstimate:
        from scipy.optimize import least_squares

        omega, var, names, h_meas, smoothing = self._spectra(count, samples)
        # the frequency model has the modes, their rates and the payload outputs (not the sections)
        n_model = sum(1 for name in self.output_names if "@x=" not in name)
        usable = [i for i, c in enumerate(names) if not np.any(self.rows[c][n_model:] != 0)]
        if not usable:
            raise FloatingBodyError("no measured channel the frequency model has")
        names = [names[i] for i in usable]
        h_meas, weight = h_meas[usable], 1.0 / np.sqrt(var[usable])
        lower = np.log([b[0] for b in FACTOR_BOUNDS])
        upper = np.log([b[1] for b in FACTOR_BOUNDS])
        start = np.log(start_factors) if start_factors is not None else np.zeros(3)
        start = np.clip(start, lower + 1e-9, upper - 1e-9)

        def residual(x):
            # each difference over its standard deviation (real and imaginary parts: half the variance each)
            diff = (h_meas - self._smoothed_model(np.exp(x), names, smoothing)) * weight * np.sqrt(2.0)
            return np.concatenate([diff.real.ravel(), diff.imag.ravel()])

        result = least_squares(residual, start, bounds=(lower, upper), x_scale=0.1, diff_step=1e-3)
        r = result.fun
        dof = max(len(r) - 3, 1)
        chi2 = max(1.0, float(r @ r) / dof)                # the misfit beyond the estimates' noise, if any
        try:
            cov = np.linalg.inv(result.jac.T @ result.jac) * chi2
            std_x = np.sqrt(np.maximum(np.diag(cov), 0.0))
        except np.linalg.LinAlgError:
            std_x = np.full(3, np.inf)
        factors = np.exp(result.x)
        # the weighted misfit relative to the weighted measured response
        size = h_meas * weight * np.sqrt(2.0)
        relative = float(np.sqrt(np.sum(r ** 2) / max(np.sum(np.abs(size) ** 2), 1e-300)))
        return VesselEstimate(float(factors[0]), float(factors[1]), float(factors[2]), tuple(factors * std_x),
                              self._extra_roll(factors[0]), relative, tuple(names), count)


class EstimateJob:
    """One estimate of the vessel's factors (:class:`ModelIdentification`), in a thread or at once."""

    def __init__(self, ident: ModelIdentification, count: int, samples, background: bool) -> None:
        self.count = count
        start = None if ident.estimate is None else ident.estimate.factors

        def fit() -> tuple[VesselEstimate | None, str]:
            try:
                return ident._fit(count, samples, start), ""
            except FloatingBodyError as exc:
                return None, str(exc)

        self._job = Background(fit, background, "model-estimate")

    @property
    def done(self) -> bool:
        """Whether the fit has ended."""
        return self._job.done

    def result(self) -> tuple[VesselEstimate | None, str]:
        """Return (estimate or None, why not) once the fit is done."""
        return self._job.result()


def _filled(values: np.ndarray) -> np.ndarray | None:
    """Return ``values`` with short NaN holes interpolated (None if more than a tenth is missing)."""
    bad = ~np.isfinite(values)
    if bad.mean() > 0.1:
        return None
    if bad.any():
        idx = np.arange(len(values))
        values = values.copy()
        values[bad] = np.interp(idx[bad], idx[~bad], values[~bad])
    return values
