"""Live prediction: from measured elevation samples to motions now and over a horizon, with bands.

The excitation needs the elevation ``lead_time`` ahead (:mod:`.excitation`), so
the live simulator keeps its exact *confirmed* state ``n_lead`` steps behind the
latest sample ``n``.  Everything after it is predicted from that state with the
elevation known so far plus, ahead of it, forecast samples when the input
carries them (a wave radar's) and beyond them the autoregressive forecast of
:mod:`.forecast`.  The motion reported for *now* is the prediction at step
``n``; the horizon runs to ``n + horizon``.

Uncertainty: a forecast error is a moving sum of AR innovations; each leaves a
shifted copy of one error pattern, which propagates through the (linear)
excitation filter and vessel into a response ``R(m)``.  The variance of an
output ``m`` steps after the confirmed state is ``sigma_eps^2 sum_q R(m - q k)^2``
(``k`` fine steps per AR step), computed once per AR refit.

Arrays are (horizon step, output); outputs as :mod:`.model`; times in seconds.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from scipy.fft import next_fast_len
from scipy.special import ndtr

from .errors import FloatingBodyError
from .forecast import ArForecaster
from .model import payload_maps
from .simulator import Simulator


@dataclass(frozen=True)
class LiftThresholds:
    """Limits of a safe lift: wire angle [rad] from the vertical (each axis) and dynamic tension [N]."""

    wire_angle: float = np.radians(1.0)
    dynamic_tension: float = 0.05 * 9.81 * 400000.0
    min_duration: float = 5.0
    confidence: float = 0.9


@dataclass(frozen=True)
class LiftWindow:
    """The next interval in which every limit holds with at least the required confidence."""

    found: bool
    start: float          # [s] from now (nan if not found)
    end: float            # [s] from now; the horizon end if the window is still open there
    confidence: float     # the least probability over the window that all limits hold
    open_ended: bool      # the window reaches the end of the horizon


@dataclass(frozen=True)
class Prediction:
    """Predicted outputs: ``mean`` and ``std`` (n_points, n_outputs) at ``time_offsets`` [s] from now."""

    time_offsets: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    output_names: tuple[str, ...]
    lift_window: LiftWindow | None


class _History:
    """A fixed-length window of the latest samples, contiguous in memory."""

    def __init__(self, length: int) -> None:
        self.length = length
        self._buf = np.zeros(2 * length)
        self._pos = length
        self.count = 0

    def push(self, value: float) -> None:
        if self._pos == 2 * self.length:
            self._buf[:self.length] = self._buf[self.length:]
            self._pos = self.length
        self._buf[self._pos] = value
        self._pos += 1
        self.count += 1

    def last(self, n: int) -> np.ndarray:
        """The last ``n`` samples, oldest first (zeros before the first sample)."""
        return self._buf[self._pos - n:self._pos]


def _output_basis(sim: Simulator) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``base`` of the outputs and ``w`` (n_outputs, n_base) with ``[c d] = w [c d][base]``.

    The payload outputs are ``on_q q + on_acc q''`` (:func:`.model.payload_maps`): combinations of
    the modes' positions and accelerations, taken with those exact coefficients (a least-squares
    fit of them loses digits to the near-dependence of the mode rows).  Without a crane, or if the
    relation does not hold, every output is its own base row.
    """
    sysd = sim.system
    ny = sysd.c.shape[0]
    n = sim.db.n_dof
    names = sim.output_names
    identity = (np.arange(ny), np.eye(ny))
    if sim.crane is None or ny <= 3 * n:
        return identity
    maps = payload_maps(sim.db, sim.crane)
    if tuple(names[3 * n:]) != tuple(maps.names):
        return identity
    w = np.zeros((ny, 3 * n))
    w[:3 * n] = np.eye(3 * n)
    w[3 * n:, :n] = maps.on_q
    w[3 * n:, 2 * n:] = maps.on_acc
    cd = np.hstack([sysd.c, sysd.d])
    misfit = np.abs(w[3 * n:] @ cd[:3 * n] - cd[3 * n:]).max(axis=1)
    if np.any(misfit > 1e-9 * np.maximum(np.abs(cd[3 * n:]).max(axis=1), 1e-300)):
        return identity
    return np.arange(3 * n), w


def _apply(h_spec: np.ndarray, u_spec: np.ndarray) -> np.ndarray:
    """``sum_a h_spec[a, f, y] u_spec[f, a]``: the frequency response on the excited force columns."""
    out = h_spec[0] * u_spec[:, 0, None]
    for a in range(1, len(h_spec)):
        out += h_spec[a] * u_spec[:, a, None]
    return out


class Predictor:
    """Live predictor over one :class:`.simulator.Simulator` (whose state it advances).

    Parameters
    ----------
    simulator
        The vessel; its step, heading and excitation filter are used.
    horizon_s
        Prediction horizon after now [s].
    ar_order, ar_step_s, ar_window_s
        Autoregressive forecast: order, coarse step [s], fit window [s].
    refit_interval_s
        How often the AR model is refitted [s] (each refit costs a few ms).
    stride
        Fine steps between published prediction points.
    lift
        Lift-window limits, or None for no lift windows.
    """

    def __init__(self, simulator: Simulator, *, horizon_s: float = 20.0, ar_order: int = 24,
                 ar_step_s: float = 1.0, ar_window_s: float = 600.0, refit_interval_s: float = 10.0,
                 stride: int = 2, lift: LiftThresholds | None = LiftThresholds()) -> None:
        if not (np.isfinite(horizon_s) and horizon_s > 0):
            raise FloatingBodyError(f"horizon must be positive [s], found {horizon_s}")
        self.sim = simulator
        self.dt = simulator.dt
        self.horizon_steps = int(round(horizon_s / self.dt))
        self.stride = max(1, int(stride))
        self.forecaster = ArForecaster(self.dt, ar_order, ar_step_s, ar_window_s)
        self.refit_steps = max(1, int(round(refit_interval_s / self.dt)))
        self.lift = lift
        self._since_refit = 0
        self.refit_count = 0
        self._build()

    # -- precomputation -------------------------------------------------------------------------
    def _build(self) -> None:
        """Matrices that depend on the discrete system and the excitation filter (not on the AR model)."""
        sim = self.sim
        exc = sim.excitation
        self.n_lead = exc.n_lead
        self.n_taps = exc.n_taps
        self.m_total = self.n_lead + self.horizon_steps + 1    # steps c = n - n_lead .. n + horizon
        sysd = sim.system
        nx = sysd.c.shape[1]
        # F[c] = last(n_taps) @ taps_rev, on the modes this heading excites only
        self._active = np.nonzero(np.any(exc.taps != 0.0, axis=0))[0]
        self._taps_rev = exc.taps[::-1][:, self._active].copy()
        self._force = np.zeros(exc.taps.shape[1])
        m = self.m_total
        act = self._active
        # Some outputs are fixed combinations of others (the payload, wire angles, tension and
        # tip force of the modes' positions and accelerations): [c d] = w_out [c d][base].
        # The horizon is computed on the base rows only, then mapped to all outputs.
        base, w_out = _output_basis(sim)
        self._w_out_t = w_out.T.copy()                                # (n_base, ny)
        c_b = sysd.c[base]
        gamma_a = sysd.gamma[:, act]
        n_b, n_a = len(base), len(act)
        # Markov parameters h[0] = d, h[i] = c phi^(i-1) gamma, and free responses c phi^i (base
        # rows, excited columns); lead_map takes the forces U[c .. n - 1] to the state at now:
        # xi_n = phi^n_lead xi_c + sum_j phi^(n_lead - 1 - j) gamma U[c + j].
        # The row sequence c phi^i and the column sequence phi^i gamma are stepped on their own
        # (n_b or n_a columns per product, not the n_x of phi^i itself), and only the free
        # responses at the published points are kept.
        self._points = np.unique(np.concatenate([
            np.arange(self.n_lead, m, self.stride), [self.n_lead, m - 1]]))
        keep = {int(p) - self.n_lead: k for k, p in enumerate(self._points)}
        h = np.empty((m, n_b, n_a))
        free_points = np.empty((len(self._points), n_b, nx))
        lead_map = np.empty((nx, self.n_lead, n_a))
        h[0] = sysd.d[np.ix_(base, act)]
        rows = c_b.copy()                     # c phi^i
        for i in range(m):
            if i in keep:
                free_points[keep[i]] = rows
            if i + 1 < m:
                h[i + 1] = rows @ gamma_a
                rows = rows @ sysd.phi
        cols = gamma_a.copy()                 # phi^i gamma
        for i in range(self.n_lead):
            lead_map[:, self.n_lead - 1 - i] = cols
            cols = sysd.phi @ cols
        self._phi_lead = np.linalg.matrix_power(sysd.phi, self.n_lead)
        self._lead_map = lead_map.reshape(nx, -1)
        self._free_points = free_points.reshape(-1, nx)              # from the state at now
        self._free_now = sysd.c @ self._phi_lead
        # FFT lengths: a circular convolution equals the linear one on the samples kept
        n_ahead = m - self.n_lead                                     # steps now .. now + horizon
        self._n_fft_u = next_fast_len(self.n_taps + m - 1, real=True)    # eta_ext (n_taps + m - 1) * taps
        self._n_fft_h = next_fast_len(2 * n_ahead - 1, real=True)       # the horizon from now
        self._n_fft_e = next_fast_len(2 * m - 1, real=True)             # error response from c (refit)
        self._taps_spec = np.fft.rfft(exc.taps[:, act], self._n_fft_u, axis=0)    # (nf, n_a)
        self._h_spec_ahead = np.ascontiguousarray(
            np.fft.rfft(h[:n_ahead], self._n_fft_h, axis=0).transpose(2, 0, 1))   # (n_a, nf, n_b)
        self._h_spec_err = np.ascontiguousarray(
            np.fft.rfft(h, self._n_fft_e, axis=0).transpose(2, 0, 1))
        # nowcast y[n] = y[c + n_lead] = c phi^n_lead xi_c + sum_j h[n_lead - j] U[c + j], where
        # U[c + j] = sum_k taps[k] eta[n + j - k]: linear in the last n_taps samples and the next n_lead.
        n_known = self.n_taps
        self._n_known = n_known
        g_now = np.zeros((n_b, n_known + self.n_lead))
        taps_t = exc.taps[:, act].T
        for j in range(self.n_lead + 1):
            idx = n_known - 1 + j - np.arange(self.n_taps)            # into [known..., future...]
            g_now[:, idx] += h[self.n_lead - j] @ taps_t
        g_now = w_out @ g_now
        self._g_now_known = g_now[:, :n_known]
        self._g_now_future = g_now[:, n_known:]
        self.history = _History(max(self.forecaster.n_history, n_known + 1))
        self._xi_confirmed = self.sim.xi.copy()
        self._std_table = None
        self._g_ar = None

    def snapshot(self) -> "Predictor":
        """A copy that predicts from the current state while this one steps on (e.g. in a worker thread).

        The matrices are shared (they are replaced, never changed in place, on
        a rebuild or a refit); the state, the history and the simulator's
        current system are copied or pinned.
        """
        snap = copy.copy(self)
        snap.history = copy.copy(self.history)
        snap.history._buf = self.history._buf.copy()
        snap._xi_confirmed = self._xi_confirmed.copy()
        snap.forecaster = copy.copy(self.forecaster)
        snap.sim = copy.copy(self.sim)
        return snap

    def rebuild(self) -> None:
        """Recompute after the simulator changed (damping, crane, heading); the history is kept."""
        old = self.history
        self._build()
        self.history = old
        if self.forecaster.ready:
            self._refit_products()

    # -- AR model -------------------------------------------------------------------------------
    def _refit(self) -> None:
        if self.forecaster.fit(self.history.last(min(self.history.count, self.forecaster.n_history))):
            self.refit_count += 1
            self._refit_products()

    def _refit_products(self) -> None:
        fc = self.forecaster
        n_f = self.m_total
        self._ar_weights = fc.forecast_weights(n_f)                   # (n_f, p)
        self._g_ar = self._g_now_future @ self._ar_weights[:self.n_lead]
        self._g_mean = self._g_now_future.sum(axis=1)
        # error response to a unit innovation at the first AR step: the elevation
        # error e[s] at n + s (s >= 1) enters U[c + j] through taps[j - s]
        error = np.concatenate([[0.0], fc.error_pattern(n_f - 1)])   # e[0] = 0: eta[n] is known
        n1, n2 = self._n_fft_u, self._n_fft_e
        du = np.fft.irfft(np.fft.rfft(error, n1)[:, None] * self._taps_spec, n1, axis=0)[:n_f]
        dy = np.fft.irfft(_apply(self._h_spec_err, np.fft.rfft(du, n2, axis=0)), n2, axis=0)[:n_f]
        dy = dy @ self._w_out_t                                      # (n_f, ny)
        var = np.zeros_like(dy)
        k = fc.k
        for r in range(k):
            var[r::k] = np.cumsum(dy[r::k] ** 2, axis=0)
        self._std_table = fc.fit_result.sigma * np.sqrt(var)
        self._std_table[0] = 0.0        # y[c] sees the elevation up to n only: known

    # -- live stepping --------------------------------------------------------------------------
    def push(self, eta: float) -> np.ndarray:
        """Take the next elevation sample [m]; advance the confirmed state; return its outputs.

        The outputs returned are those of the confirmed step ``n - n_lead``
        (exact given the samples so far).  Use :meth:`nowcast` or
        :meth:`predict` for now and ahead.
        """
        if not np.isfinite(eta):
            raise FloatingBodyError(f"elevation sample must be finite, found {eta}")
        self.history.push(float(eta))
        if self.history.count <= self.n_lead:
            # the confirmed time n - n_lead is before the first sample: the vessel is
            # at rest there, as in a whole-record run that starts with this sample
            return np.full(len(self.sim.system.y0), np.nan)
        force = self._force.copy()
        force[self._active] = self.history.last(self.n_taps) @ self._taps_rev
        self.sim.align(force)
        self._xi_confirmed = self.sim.xi.copy()       # xi_c, before the force at c is applied
        y = self.sim.step(force)
        self._since_refit += 1
        enough_history = self.history.count >= self.forecaster.n_history // 2
        if enough_history and (self._since_refit >= self.refit_steps or not self.forecaster.ready):
            self._since_refit = 0
            self._refit()
        return y

    @property
    def ready(self) -> bool:
        """True once the AR model is fitted (before that, predictions assume a calm sea ahead)."""
        return self.forecaster.ready

    def _future(self, n_future: int, forecast: np.ndarray | None) -> np.ndarray:
        """The elevation after the latest sample: forecast samples first, then the AR forecast."""
        known = np.zeros(0) if forecast is None else np.asarray(forecast, dtype=float)[:n_future]
        if not self.forecaster.ready:
            return np.concatenate([known, np.zeros(n_future - len(known))])
        rest = n_future - len(known)
        if rest <= 0:
            return known
        fc = self.forecaster
        state = fc.coarse_state(np.concatenate([self.history.last(fc.order * fc.k), known]))
        weights = self._ar_weights[:rest] if rest <= len(self._ar_weights) else fc.forecast_weights(rest)
        return np.concatenate([known, weights @ state + fc.fit_result.mean])

    def nowcast(self, forecast: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Outputs at the latest sample time (mean, std), (n_outputs,) each."""
        known = self.history.last(self._n_known)
        base = self._free_now @ self._xi_confirmed + self._g_now_known @ known + self.sim.system.y0
        if forecast is None and self._g_ar is not None:
            fc = self.forecaster
            state = fc.coarse_state(self.history.last(fc.order * fc.k))
            mean = base + self._g_ar @ state + self._g_mean * fc.fit_result.mean
        else:
            mean = base + self._g_now_future @ self._future(self.n_lead, forecast)
        return mean, self._std(np.array([self.n_lead]), 0 if forecast is None else len(forecast))[0]

    def _std(self, m: np.ndarray, n_forecast: int) -> np.ndarray:
        ny = len(self.sim.system.y0)
        if self._std_table is None:
            return np.full((len(m), ny), np.nan)
        # y[c + m] needs the elevation up to n + m: it is uncertain once m passes the known samples
        shifted = m - n_forecast
        out = np.zeros((len(m), ny))
        ok = shifted >= 1
        out[ok] = self._std_table[np.minimum(shifted[ok], len(self._std_table) - 1)]
        return out

    def predict(self, forecast: np.ndarray | None = None) -> Prediction:
        """Mean and std of every output from now to the horizon, every ``stride`` steps."""
        n_f = self.m_total
        eta_ext = np.concatenate([self.history.last(self._n_known), self._future(n_f - 1, forecast)])
        n1, n2 = self._n_fft_u, self._n_fft_h
        u = np.fft.irfft(np.fft.rfft(eta_ext, n1)[:, None] * self._taps_spec, n1, axis=0)
        u = u[self._n_known - 1:self._n_known - 1 + n_f]             # U[c + j], j = 0..n_f-1 (excited)
        xi_now = self._phi_lead @ self._xi_confirmed + self._lead_map @ u[:self.n_lead].ravel()
        y_forced = np.fft.irfft(_apply(self._h_spec_ahead, np.fft.rfft(u[self.n_lead:], n2, axis=0)),
                                n2, axis=0)
        pts = self._points
        base = (self._free_points @ xi_now).reshape(len(pts), -1) + y_forced[pts - self.n_lead]
        mean = base @ self._w_out_t + self.sim.system.y0
        std = self._std(pts, 0 if forecast is None else len(forecast))
        offsets = (pts - self.n_lead) * self.dt
        window = None if self.lift is None or self.sim.crane is None else self._lift_window(offsets, mean, std)
        return Prediction(offsets, mean, std, self.sim.output_names, window)

    # -- lift windows ---------------------------------------------------------------------------
    def _lift_window(self, offsets: np.ndarray, mean: np.ndarray, std: np.ndarray) -> LiftWindow:
        lim = self.lift
        names = self.sim.output_names
        crane = self.sim.crane
        static = crane.payload_mass * self.sim.db.g
        rows = [(names.index("wire_angle_x"), 0.0, lim.wire_angle),
                (names.index("wire_angle_y"), 0.0, lim.wire_angle),
                (names.index("wire_tension"), static, lim.dynamic_tension)]
        prob = np.ones(len(offsets))
        for row, centre, limit in rows:
            mu, sd = mean[:, row] - centre, np.maximum(std[:, row], 1e-12 * max(limit, 1e-300))
            prob *= np.clip(ndtr((limit - mu) / sd) - ndtr((-limit - mu) / sd), 0.0, 1.0)
        good = prob >= lim.confidence
        step = offsets[1] - offsets[0] if len(offsets) > 1 else self.dt
        need = max(1, int(np.ceil(lim.min_duration / step)))
        # the first run of `need` good points: where the run length (points since the last bad one) reaches it
        idx = np.arange(len(good))
        run = idx - np.maximum.accumulate(np.where(good, -1, idx))
        reached = np.flatnonzero(run >= need)
        if len(reached):
            start = int(reached[0]) - need + 1
            bad_after = np.flatnonzero(~good[start:])
            end = start + int(bad_after[0]) - 1 if len(bad_after) else len(good) - 1
            return LiftWindow(True, float(offsets[start]), float(offsets[end]),
                              float(prob[start:end + 1].min()), end == len(good) - 1)
        return LiftWindow(False, float("nan"), float("nan"), 0.0, False)


def prediction_errors(predictor: Predictor, eta: np.ndarray, truth: np.ndarray, names, horizons, *,
                      start: int, every: int = 20) -> tuple[dict, dict]:
    """Feed ``eta`` to ``predictor`` and compare its predictions with ``truth`` (the hindcast, (n_t, ny)).

    From sample ``start`` on, every ``every`` samples (while the horizon stays
    inside the record), each output in ``names`` at each horizon [s] in
    ``horizons``: returns the errors ``truth - mean`` and whether each lay in
    the +-2 sigma band, as dicts keyed ``(name, horizon)`` of lists.
    """
    sim = predictor.sim
    err = {(n, h): [] for n in names for h in horizons}
    hit = {(n, h): [] for n in names for h in horizons}
    rows = {n: sim.output_names.index(n) for n in names}
    for n in range(len(eta)):
        predictor.push(eta[n])
        if n >= start and n % every == 0 and n + predictor.m_total < len(eta):
            p = predictor.predict()
            for h in horizons:
                j = int(np.argmin(np.abs(p.time_offsets - h)))
                k = n + int(round(p.time_offsets[j] / sim.dt))
                for name, i in rows.items():
                    e = truth[k, i] - p.mean[j, i]
                    err[(name, h)].append(e)
                    hit[(name, h)].append(abs(e) <= 2 * p.std[j, i])
    return err, hit
