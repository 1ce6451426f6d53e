"""
Live prediction: from measured elevation samples to motions now and over a horizon, with bands.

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
import dataclasses
import functools

import numpy as np
import scipy.fft as sfft

from .errors import FloatingBodyError
from .forecast import ArFit, ArForecaster, DirectForecaster, same_fit
from .forecast_job import FitJob
from .lift import LiftThresholds, LiftWindow, lift_probability, lift_windows
from .motion_filter import MotionCorrection, force_noise_table
from .prediction_operators import (LIFT_MAP_MIN_BATCH, PredictorOperators, apply_response, ar_products, band_std,
                                   build_operators, lift_forced, lift_route_map)
from .prediction_state import ArProducts, NextNowcast, Prediction, PredictionInput, PreparedMatrices, StatePoint
from .sample_history import SampleHistory
from .simulator import Simulator

# the state and lift types are defined in .prediction_state and .lift; they are imported here for
# the predictor's users, which take them with it
__all__ = ["Predictor", "Prediction", "PredictionInput", "StatePoint", "NextNowcast", "ArProducts", "LiftThresholds",
           "LiftWindow", "lift_probability", "lift_windows"]


def _falls_short(forecaster, m_total: int) -> bool:
    """Whether a direct forecaster cannot reach ``m_total`` steps (a new heading needs the elevation further ahead)."""
    return isinstance(forecaster, DirectForecaster) and forecaster.n_fine_max < m_total


class Predictor:
    """
    Live predictor over one :class:`.simulator.Simulator` (whose state it advances).

    Samples come one at a time (:meth:`push`, :meth:`nowcast`: the node,
    which must answer each sample within a millisecond) or by blocks
    (:meth:`advance`, the replay); nowcasts and predictions of the points a
    block passed are then made all at once (:meth:`nowcasts`,
    :meth:`predictions`).  The two routes are the same equations, the block
    one in fewer, larger array operations: they agree to round-off (tested).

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
                 stride: int = 2, lift: LiftThresholds | None = LiftThresholds(),
                 forecast_method: str = "direct", forecast_row_step_s: float = 0.5,
                 fit_delay_s: float = 5.0, background_fits: bool = True, aux_order: int = 120) -> None:
        if not (np.isfinite(horizon_s) and horizon_s > 0):
            raise FloatingBodyError(f"horizon must be positive [s], found {horizon_s}")
        self.sim = simulator
        self.dt = simulator.dt
        self.horizon_steps = int(round(horizon_s / self.dt))
        self.stride = max(1, int(stride))
        if forecast_method == "direct":
            n_fine = simulator.excitation.n_lead + self.horizon_steps + 1
            self.forecaster = DirectForecaster(self.dt, ar_order, ar_step_s, ar_window_s, n_fine_max=n_fine,
                                               row_step_s=forecast_row_step_s, aux_order=aux_order)
        elif forecast_method == "ar":
            self.forecaster = ArForecaster(self.dt, ar_order, ar_step_s, ar_window_s)
        else:
            raise FloatingBodyError(f"forecast method must be 'direct' or 'ar', found {forecast_method!r}")
        self.refit_steps = max(1, int(round(refit_interval_s / self.dt)))
        self.fit_delay_steps = max(1, int(round(fit_delay_s / self.dt)))
        self.background_fits = bool(background_fits)
        self.lift = lift
        self.refit_count = 0
        self.aux_names: list[str] = []      # the other sensors, by slot (:meth:`add_sensor`)
        self._build()
        self._start()

    # -- precomputation -------------------------------------------------------------------------
    def _build(self, ops: PredictorOperators | None = None) -> None:
        """
        Matrices that depend on the discrete system and the excitation filter (not on the AR model).

        ``ops``: those already built for the simulator's system as it now is (:meth:`prepare`).
        """
        exc = self.sim.excitation
        self.n_lead = exc.n_lead
        self.n_taps = exc.n_taps
        self.m_total = self.n_lead + self.horizon_steps + 1    # steps c = n - n_lead .. n + horizon
        fc = self.forecaster
        if _falls_short(fc, self.m_total):
            # a new heading that needs the elevation further ahead: a forecaster that reaches there
            # (its fits start again from the history kept)
            self.forecaster = fc.reaching(self.m_total)
        if ops is not None and (ops.m_total, ops.n_lead) != (self.m_total, self.n_lead):
            raise FloatingBodyError(f"prepared matrices of {ops.m_total} steps, {ops.n_lead} of lead, for a system "
                                    f"of {self.m_total} and {self.n_lead}: prepare them for this simulator")
        self.ops = build_operators(self.sim, self.m_total, self.stride) if ops is None else ops
        # the other sensors' share of the loads in a short-crested sea (:mod:`.sensor_loads`)
        self.loads = self.sim.loads
        self._load_maps = self.ops.load_maps
        if isinstance(self.forecaster, DirectForecaster):   # the loads read the sensors' own forecasts
            self.forecaster.forecast_aux = self.loads is not None
        self._force_noise_table: np.ndarray | None = None             # _band_points'
        self._nowcast_columns: dict[bytes, tuple] = {}     # next_nowcast's matrices, per outputs
        self._lift_map_cache = None
        self._products_kept: ArProducts | None = None     # standing_at: of the last fit taken elsewhere

    def _start(self) -> None:
        """Set the state before the first sample: no history, no AR model, the simulator's state as it is."""
        fc = self.forecaster
        self.history = SampleHistory(max(fc.n_history, self.ops.n_known + 1, fc.order * fc.k + 1,
                                         0 if self.loads is None else self.loads.max_span + 1))
        self._aux = [SampleHistory(self.history.length, np.nan, zeroed=True) for _ in self.aux_names]
        self.forecaster.forget()
        self._since_refit = 0
        self._job: FitJob | None = None
        self._point = StatePoint(0, self.sim.xi.copy(), None)
        self._ar: ArProducts | None = None
        self._trust_kept: tuple = (None, None, -1, False)

    def reset(self) -> None:
        """Back to before the first sample (a gap): the simulator at rest, no history or AR model, the matrices kept."""
        self.sim.reset()
        self._start()

    def add_sensor(self, name: str) -> int:
        """Add a slot for another wave sensor's elevations (:mod:`.wave_sensors`), NaN until known; return it."""
        if name in self.aux_names:
            return self.aux_names.index(name)
        self.aux_names.append(name)
        hist = SampleHistory(self.history.length, np.nan, zeroed=True)
        hist.count = hist.zeroed.count = self.history.count
        self._aux.append(hist)
        return len(self.aux_names) - 1

    def _states(self, counts, fit) -> np.ndarray:
        """
        Return the forecast states of ``fit`` when there were ``counts`` samples (len(counts), n_state).

        They are the reference's coarse samples, then those of the other sensors it uses
        (:class:`.forecast.DirectFit`).
        """
        fc = self.forecaster
        counts = np.asarray(counts, dtype=np.int64)
        ref = self.history.coarse(counts, fc.order, fc.k) - fit.mean
        slots = getattr(fit, "aux", ())
        if not slots:
            return ref
        return np.hstack([ref] + [self._aux[slot].coarse(counts, fit.aux_order, fc.k) - m
                                  for slot, m in zip(slots, fit.aux_means)])

    @property
    def _loads_aux(self) -> list[SampleHistory]:
        """The other sensors' histories with a sample not known as zero: what their loads' sums read."""
        return [h.zeroed for h in self._aux]

    def _aux_values(self, aux, n: int) -> np.ndarray:
        """``aux`` (n, <= n_slots) as (n_slots, n), NaN where not given."""
        out = np.full((len(self._aux), n), np.nan)
        if aux is not None:
            aux = np.asarray(aux, dtype=float).reshape(n, -1)
            out[:aux.shape[1]] = aux.T
        return out

    def snapshot(self) -> "Predictor":
        """
        Return a copy that predicts from the current state while this one steps on (e.g. in a worker thread).

        The matrices and the AR products are shared (they are replaced, never
        changed in place, on a rebuild or a refit); the history and the
        simulator's current system are copied or pinned.
        """
        snap = copy.copy(self)
        snap.history = self.history.copy()
        snap._aux = [h.copy() for h in self._aux]
        snap.aux_names = list(self.aux_names)
        snap.forecaster = copy.copy(self.forecaster)
        snap.sim = copy.copy(self.sim)
        snap._job = None
        return snap

    def prediction_input(self) -> PredictionInput:
        """Return what a prediction from the latest sample needs (:class:`PredictionInput`), copied out."""
        point, fc = self._point, self.forecaster
        n_window = max(self.ops.n_known, fc.order * fc.k, 0 if self.loads is None else self.loads.max_span)
        fit = None if point.ar is None else point.ar.fit
        if getattr(fit, "fallback", None) is not None:
            fit = dataclasses.replace(fit, fallback=None)     # the point's choice is made: not needed there
        aux = np.array([h.last(n_window) for h in self._aux]) if self._aux else None
        return PredictionInput(point.count, point.xi.copy(), self.history.last(n_window).copy(),
                               fit, point.refits, point.ar, aux, point.motion)

    def standing_at(self, state: PredictionInput) -> "Predictor":
        """
        Return a copy of this predictor standing where ``state`` was taken, to predict from (:meth:`predict`).

        ``state`` comes from a predictor with the same matrices (the same
        simulator and settings), here or in another process.  The AR products
        of its fit are remade if it does not carry them, once per fit.
        """
        snap = copy.copy(self)
        snap.history = SampleHistory.of_window(state.window, state.count)
        aux = () if state.aux_window is None else state.aux_window
        snap._aux = [SampleHistory.of_window(w, state.count) for w in aux]
        snap.forecaster = copy.copy(self.forecaster)
        snap.forecaster.fit_result = state.fit
        products = state.products
        if products is None and state.fit is not None:
            products = self._products_of(state.fit)
        snap._ar = products
        snap._point = StatePoint(state.count, state.xi, products, state.refits, state.motion)
        snap.sim = copy.copy(self.sim)
        snap._job = None
        return snap

    def _products_of(self, fit: ArFit) -> ArProducts:
        """Return the products of a fit taken elsewhere: kept for the next predictions of the same fit."""
        kept = self._products_kept
        if kept is not None and same_fit(kept.fit, fit):
            return kept
        self._products_kept = self._products_for(fit)
        return self._products_kept

    def _products_for(self, fit, ops: PredictorOperators | None = None) -> ArProducts:
        """
        Return the products of a fit this predictor's forecaster does not hold (taken elsewhere, a fallback).

        ``ops``: under those operators (default ours).
        """
        holder = self.forecaster.clone()
        holder.fit_result = fit
        return ar_products(self.ops if ops is None else ops, fit, holder)

    def prepare(self, sim: Simulator) -> PreparedMatrices:
        """
        Build the matrices of a changed simulator and the current fit's products under them, for :meth:`rebuild`.

        ``sim``: the change, made on a copy (:meth:`.simulator.Simulator.prepared`).  This reads
        the predictor but changes nothing, so it may run in a worker thread while the samples go
        on; it takes a few hundred milliseconds.
        """
        m_total = sim.excitation.n_lead + self.horizon_steps + 1
        ops = build_operators(sim, m_total, self.stride)
        fc = self.forecaster
        fit = fc.fit_result if fc.ready else None
        products = None
        if fit is not None and not _falls_short(fc, m_total):    # (else rebuild takes a new forecaster)
            products = self._products_for(fit, ops)
        return PreparedMatrices(ops, fit, products)

    def rebuild(self, prepared: PreparedMatrices | None = None) -> None:
        """
        Take the simulator's new system (damping, crane, heading); the history and the state are kept.

        ``prepared``: its matrices from :meth:`prepare` (then this costs microseconds, unless a fit
        was taken since: its products are made here); default: built here.  A fit still running is
        given the new matrices: its products are remade after it, in its thread.
        """
        point = self._point
        forecaster = self.forecaster
        self._build(None if prepared is None else prepared.ops)
        if self.forecaster is not forecaster:
            self._ar, self._job = None, None
        elif self._job is not None:
            self._job = self._job.remade(functools.partial(ar_products, self.ops))
        if self.forecaster.ready:
            fit = self.forecaster.fit_result
            if prepared is not None and prepared.products is not None and prepared.fit is fit:
                self._ar = prepared.products
            else:
                self._ar = self._products(fit)
        self._point = StatePoint(point.count, point.xi, self._ar, point.refits)

    # -- AR model -------------------------------------------------------------------------------
    def _fit_step(self, count: int) -> None:
        """
        Take the running fit if due, then start the next one if due, at the step that made ``count`` samples.

        The next one is due every ``refit_steps`` steps, and each step from ``n_first`` on until a fit
        succeeds.  A fit runs on a copy of the history and the forecaster, in a thread
        (``background_fits``), and is taken ``fit_delay_steps`` later: the same step whatever the
        thread's speed, so a run gives the same numbers with or without threads.
        """
        self._since_refit += 1
        job = self._job
        if job is not None and count >= job.take_at:
            self._job = None
            products, forecaster = job.result()
            if products is not None:
                self.forecaster = forecaster
                self.refit_count += 1
                self._ar = products
        if self._job is None and count >= self.forecaster.n_first and (
                self._since_refit >= self.refit_steps or not self.forecaster.ready):
            self._since_refit = 0
            n = min(count, self.forecaster.n_history, self.history.length)   # (a window grown by reaching)
            aux = np.array([h.segment(count, n) for h in self._aux]) if self._aux else None
            self._job = FitJob(self.forecaster, self.history.segment(count, n), count,
                               count + self.fit_delay_steps, aux, functools.partial(ar_products, self.ops),
                               self.background_fits)

    def _steps_to_fit_event(self, count: int) -> int:
        """
        Count the steps from the one that makes ``count`` samples to the next that takes or starts a fit.

        The fit is taken or started by :meth:`_fit_step`; 0: at that one.
        """
        if self._job is not None:
            return max(self._job.take_at - count, 0)
        wait = max(self.refit_steps - self._since_refit - 1, 0) if self.forecaster.ready else 0
        return max(wait, self.forecaster.n_first - count)

    def _next_step_changes_fit(self) -> bool:
        """Return True if the next sample's step takes a fit (its nowcast then uses the new model)."""
        return self._job is not None and self.history.count + 1 >= self._job.take_at

    def _products(self, fit, forecaster=None) -> ArProducts:
        """Return the fit's forecast weights, nowcast terms and band table; ``forecaster`` holds it (default ours)."""
        return ar_products(self.ops, fit, self.forecaster if forecaster is None else forecaster)

    def _fallback(self, ar: ArProducts) -> ArProducts:
        """
        Return the products of ``ar``'s most cautious candidate.

        They are made the first time a state needs them (a change of the sea: rarely), then kept with
        ``ar``.
        """
        made = ar.fallback_cache.get("products")
        if made is None:
            made = ar.fallback_cache["products"] = self._products_for(ar.fallback_fit)
        return made

    def _trusted(self, ar: ArProducts | None, counts) -> list:
        """
        Return the model for the steps that make ``counts`` samples: ``ar``, or its fallback.

        The fallback is taken where the state before the step would take the forecast beyond what the sea
        allows (:meth:`.forecast.DirectFit.trusted`), and where the step's own state reads another sensor's
        sample that is not known (a buoy that stopped: its newest sample, then each lag the gap reaches).
        """
        counts = np.asarray(counts, dtype=np.int64)
        if ar is None or ar.fallback_fit is None:
            return [ar] * len(counts)
        ok = np.array([self._trusted_after(ar.fit, counts[0] - 1)]) if len(counts) == 1 else \
            ar.fit.trusted(self._states(counts - 1, ar.fit))
        if getattr(ar.fit, "aux", ()):
            ok &= np.isfinite(self._states(counts, ar.fit)).all(axis=1)
        return [ar if good else self._fallback(ar) for good in ok]

    def _trusted_after(self, fit, count: int) -> bool:
        """Whether ``fit`` trusts its state after ``count`` samples (the last answer kept: the sum ahead asks first)."""
        kept = self._trust_kept
        if not (kept[0] is fit and kept[1] is self.history and kept[2] == count):
            kept = self._trust_kept = (fit, self.history, int(count), bool(fit.trusted(self._states([count], fit))[0]))
        return kept[3]

    # -- stepping -------------------------------------------------------------------------------
    def push(self, eta: float, aux=None) -> np.ndarray:
        """
        Take the next elevation sample [m]; advance the confirmed state; return its outputs.

        ``aux``: the other sensors' elevations at this step, by slot (NaN or
        missing: not known; :meth:`add_sensor`).

        The outputs returned are those of the confirmed step ``n - n_lead`` (exact given the samples so far;
        NaN while that step is before the first sample); :meth:`nowcast` and :meth:`predict` give now and
        ahead.  The one-sample route of :meth:`advance` (the live node's): the same steps, fewer array operations.
        """
        if not np.isfinite(eta):
            raise FloatingBodyError(f"elevation sample must be finite, found {eta}")
        hist = self.history
        hist.push(float(eta))
        if self._aux:
            for h, value in zip(self._aux, self._aux_values(aux, 1)[:, 0]):
                h.push(value)
        if hist.count <= self.n_lead:
            # the confirmed time n - n_lead is before the first sample: the vessel is
            # at rest there, as in a whole-record run that starts with this sample
            self._point = StatePoint(hist.count, self._point.xi, self._ar, self.refit_count)
            return np.full(len(self.sim.system.y0), np.nan)
        force = np.zeros(self.ops.n_inputs)
        force[self.ops.active] = hist.last(self.n_taps) @ self.ops.taps_rev
        if self.loads is not None:
            force += self.loads.confirmed_at(self.aux_names, self._loads_aux, [hist.count])[0]
        self.sim.align(force)
        xi_c = self.sim.xi.copy()                     # xi_c, before the force at c is applied
        y = self.sim.step(force)
        self._fit_step(hist.count)
        self._point = StatePoint(hist.count, xi_c, self._trusted(self._ar, [hist.count])[0], self.refit_count)
        return y

    def next_nowcast(self, outputs: np.ndarray | None = None) -> NextNowcast | None:
        """
        Return the nowcast after the next sample, made ahead: linear in that step's new samples (:class:`NextNowcast`).

        The next step's samples (the reference's ``z``, each other sensor's) enter the nowcast through the
        newest tap, the newest AR lag of each sensor and the newest row of each sensor's loads only: the
        rest is summed before they come (the node does so after publishing a sample).  None when the next
        :meth:`push` is not a plain step: the confirmed time still before the first sample, a refit due, a
        rebuild pending.  Equal to :meth:`push` then :meth:`nowcast` to round-off (the model trusted is the
        one :meth:`push` takes: it is decided on the state before the step).  ``outputs``: the indices of
        the outputs wanted (default: all); the sums are then of those only (their columns kept apart).
        """
        hist = self.history
        count = hist.count + 1
        if count <= self.n_lead or self._next_step_changes_fit() or self.sim.change_pending:
            return None
        free, g, y0, maps = self._nowcast_terms(outputs)                # (nx, n_o), (n_known, n_o), (n_o,)
        # [a; b; per_slot]: per other sensor (slot), its new sample's share (its newest AR lag, its loads' newest row)
        terms = np.zeros((2 + len(self._aux), len(y0)))
        a, b, per_slot = terms[0], terms[1], terms[2:]
        a += self.sim.xi @ free + hist.last(self.ops.n_known - 1) @ g[:-1] + y0
        b += g[-1]
        ar_slots, ar = (), self._ar
        if ar is not None:
            blocks = self._lags_after(ar.fit)
            if ar.fallback_fit is not None and not (self._trusted_after(ar.fit, hist.count)
                                                    and all(np.isfinite(older).all() for older, *_ in blocks[1:])):
                # the model push takes (_trusted); the new samples are asked to be known by NextNowcast.at
                ar = self._fallback(ar)
                blocks = self._lags_after(ar.fit)
            fit = ar.fit
            g_ar_t, g_mean = ar.columns(outputs)
            # the state after the step: per sensor its new sample (row ``col``), then its older lags, less its mean
            for older, m, col, order in blocks:
                a += (older - m) @ g_ar_t[col + 1:col + order] - m * g_ar_t[col]
            a += g_mean * fit.mean
            b += g_ar_t[0]
            ar_slots = tuple(getattr(fit, "aux", ()))
            for slot, (_, _, col, _) in zip(ar_slots, blocks[1:]):
                per_slot[slot] += g_ar_t[col]
        if maps is not None:
            # each sensor's loads: its samples so far, then its new one (:meth:`.sensor_loads.SensorLoads.nowcast_at`)
            for name, rows in zip(self.loads.names, maps):
                if name in self.aux_names:
                    slot = self.aux_names.index(name)
                    a += self._aux[slot].zeroed.last(len(rows) - 1) @ rows[:-1]
                    per_slot[slot] += rows[-1]
        return NextNowcast(terms, ar_slots)

    def _lags_after(self, fit) -> list[tuple[np.ndarray, float, int, int]]:
        """
        Return per sensor of the forecast state of ``fit`` (:meth:`_states`) what is known of it after the next step.

        ``(older, mean, col, order)``: its lags but the new sample (every k-th sample back from k samples before
        it), its mean, the state's column of its new sample, and its lags in all; the reference's first, then the
        other sensors of ``fit.aux``.
        """
        fc = self.forecaster
        blocks = [(self.history, fc.order, fit.mean, 0)]
        blocks += [(self._aux[slot], fit.aux_order, m, fc.order + i * fit.aux_order)
                   for i, (slot, m) in enumerate(zip(getattr(fit, "aux", ()), getattr(fit, "aux_means", ())))]
        return [(samples.last(order * fc.k)[::-1][fc.k - 1::fc.k][:order - 1], m, col, order)
                for samples, order, m, col in blocks]

    def _nowcast_terms(self, outputs: np.ndarray | None):
        """
        Return the nowcast's matrices for ``outputs`` (None: all): from the state, the known samples, y0, the loads'.

        The loads' (one per other sensor, :meth:`.sensor_loads.SensorLoads.nowcast_maps`) are None without them.
        """
        if outputs is None:
            return self.ops.free_now_t, self.ops.g_now_known_t, self.sim.system.y0, self._load_maps
        key = np.asarray(outputs, dtype=np.intp).tobytes()
        terms = self._nowcast_columns.get(key)
        if terms is None:           # made with the matrices (_build), so never older than they are
            maps = None if self._load_maps is None else [np.ascontiguousarray(m[:, outputs]) for m in self._load_maps]
            terms = (np.ascontiguousarray(self.ops.free_now_t[:, outputs]),
                     np.ascontiguousarray(self.ops.g_now_known_t[:, outputs]), maps)
            self._nowcast_columns[key] = terms
        return (*terms[:2], self.sim.system.y0[outputs], terms[2])

    def advance(self, etas: np.ndarray, marks=None, aux=None) -> tuple[np.ndarray, list[StatePoint]]:
        """
        Take the next elevation samples [m] (one per step): the confirmed outputs and the points asked for.

        Returns the outputs (len(etas), ny) of the confirmed step after each
        sample (NaN rows while it is before the first sample: the vessel is at
        rest there, as in a whole-record run that starts with that sample), and
        the :class:`StatePoint` after each sample of ``marks`` (indices into
        ``etas``), whose nowcasts and predictions can be made until the next call.
        Nothing is taken if a sample is not finite.  ``aux`` (len(etas), <= n_slots):
        the other sensors' elevations at the same steps (NaN: not known).
        """
        etas = np.asarray(etas, dtype=float).ravel()
        if not np.all(np.isfinite(etas)):
            bad = etas[~np.isfinite(etas)][0]
            raise FloatingBodyError(f"elevation sample must be finite, found {bad}")
        k_all = len(etas)
        ny = len(self.sim.system.y0)
        hist = self.history
        start = hist.count
        hist.extend(etas)
        if self._aux:
            for h, values in zip(self._aux, self._aux_values(aux, k_all)):
                h.extend(values)
        counts = start + 1 + np.arange(k_all)
        # the confirmed time n - n_lead is before the first sample while count <= n_lead: no step
        first = int(np.searchsorted(counts, self.n_lead + 1))
        out = np.full((k_all, ny), np.nan)
        xi_before = np.empty((k_all, len(self.sim.xi)))
        xi_before[:first] = self._point.xi
        if first < k_all:
            forces = np.zeros((k_all - first, self.ops.n_inputs))
            if k_all - first < 64:
                windows = hist.windows(self.n_taps, counts[first:])      # (K, n_taps), a strided view
                forces[:, self.ops.active] = windows @ self.ops.taps_rev
            else:                                                      # a replay's block: by FFT
                segment = hist.last(k_all - first + self.n_taps - 1)      # counts[-1] is the latest
                from scipy.signal import oaconvolve    # the block route only (a replay): not at start-up

                forces[:, self.ops.active] = oaconvolve(segment[:, None], self.ops.taps_rev[::-1], mode="valid", axes=0)
            if self.loads is not None:
                forces += self.loads.confirmed_at(self.aux_names, self._loads_aux, counts[first:])
            xi_before[first:], out[first:] = self.sim.advance(forces)
        # the fits started and taken where the one-sample route would have, and the model at each step
        ar_at = [self._ar] * k_all
        refits_at = [self.refit_count] * k_all
        i = first
        while i < k_all:
            j = i + self._steps_to_fit_event(int(counts[i]))
            if j >= k_all:
                self._since_refit += k_all - i
                break
            self._since_refit += j - i
            before = self.refit_count
            self._fit_step(int(counts[j]))
            if self.refit_count != before:
                ar_at[j:] = [self._ar] * (k_all - j)
                refits_at[j:] = [self.refit_count] * (k_all - j)
            i = j + 1
        marks = [] if marks is None else marks
        for i in {*marks, k_all - 1} if k_all else ():
            ar_at[i] = self._trusted(ar_at[i], [counts[i]])[0]
        if k_all:
            self._point = StatePoint(int(counts[-1]), xi_before[-1].copy(), ar_at[-1], refits_at[-1])
        return out, [StatePoint(int(counts[i]), xi_before[i].copy(), ar_at[i], refits_at[i]) for i in marks]

    @property
    def point(self) -> StatePoint:
        """The predictor at the latest sample."""
        return self._point

    @property
    def ready(self) -> bool:
        """True once the AR model is fitted (before that, predictions assume a calm sea ahead)."""
        return self.forecaster.ready

    # -- the elevation ahead --------------------------------------------------------------------
    def _futures(self, points: list[StatePoint], n_future: int, forecasts) -> np.ndarray:
        """Return the elevation after each point's latest sample (len(points), n_future): forecast samples, then AR."""
        out = np.zeros((len(points), n_future))
        fc = self.forecaster
        counts = np.array([p.count for p in points], dtype=np.int64)
        for ar in {id(p.ar): p.ar for p in points}.values():
            rows = [i for i, p in enumerate(points) if p.ar is ar and (forecasts is None or forecasts[i] is None)]
            if ar is None or not rows:
                continue
            states = self._states(counts[rows], ar.fit)
            out[rows] = states @ ar.weights[:n_future].T + ar.fit.mean
        for i, p in enumerate(points):
            known = None if forecasts is None else forecasts[i]
            if known is None:
                continue
            known = np.asarray(known, dtype=float)[:n_future]
            out[i, :len(known)] = known
            rest = n_future - len(known)
            if p.ar is None or rest <= 0:
                continue
            ar = p.ar
            if getattr(ar.fit, "aux", ()):
                ar = self._fallback(ar)     # the other sensors' samples over the forecast given are not known
            recent = np.concatenate([self.history.windows(fc.order * fc.k, [p.count])[0], known])
            state = recent[::-1][::fc.k][:fc.order] - ar.fit.mean
            if rest <= len(ar.weights):
                weights = ar.weights[:rest]
            else:
                holder = fc.clone()
                holder.fit_result = ar.fit
                weights = holder.forecast_weights(rest)
            out[i, len(known):] = weights @ state + ar.fit.mean
        return out

    # -- now --------------------------------------------------------------------------------------
    def nowcast(self, forecast: np.ndarray | None = None, with_std: bool = True
                ) -> tuple[np.ndarray, np.ndarray | None]:
        """
        Return the outputs at the latest sample time (mean, std), (n_outputs,) each (std None if not asked for).

        :meth:`nowcasts` of the latest point (the node's where no nowcast was summed ahead, :meth:`next_nowcast`).
        """
        mean, std = self.nowcasts([self._point], None if forecast is None else [forecast], with_std)
        return mean[0], None if std is None else std[0]

    def correct(self, motion: MotionCorrection | None) -> None:
        """Set the measured motions' correction of the latest step (:mod:`.motion_filter`); None: none."""
        self._point = dataclasses.replace(self._point, motion=motion)

    def nowcasts(self, points: list[StatePoint], forecasts=None, with_std: bool = False):
        """Return the outputs at each point's sample time: mean (len(points), ny), and std (or None)."""
        counts = np.array([p.count for p in points], dtype=np.int64)
        xi = np.array([p.xi for p in points])
        mean = xi @ self.ops.free_now_t + self.sim.system.y0
        for lo in range(0, len(points), 256):                            # bounded copies of the windows
            mean[lo:lo + 256] += self.history.windows(self.ops.n_known, counts[lo:lo + 256]) @ self.ops.g_now_known_t
        plain = [forecasts is None or forecasts[i] is None for i in range(len(points))]
        for ar in {id(p.ar): p.ar for p in points if p.ar is not None}.values():
            rows = [i for i, p in enumerate(points) if p.ar is ar and plain[i]]
            if rows:
                rows = slice(None) if len(rows) == len(points) else rows          # all (one point): a view
                mean[rows] += self._states(counts[rows], ar.fit) @ ar.g_ar.T + ar.g_mean * ar.fit.mean
        other = [i for i in range(len(points)) if not plain[i]]
        if other:
            future = self._futures([points[i] for i in other], self.n_lead, [forecasts[i] for i in other])
            mean[other] += future @ self.ops.g_now_future.T
        corrected = [i for i, p in enumerate(points) if p.motion is not None]
        if corrected:
            mean[corrected] += np.array([points[i].motion.delta for i in corrected]) @ self.sim.system.c.T
        if self.loads is not None:
            mean += self.loads.nowcast_at(self.aux_names, self._loads_aux, counts, self._load_maps)
        if not with_std:
            return mean, None
        std = np.array([band_std(p.ar, np.array([self.n_lead]), 0 if forecasts is None or forecasts[i] is None
                                 else len(forecasts[i]), mean.shape[1])[0]
                        for i, p in enumerate(points)]).reshape(len(points), -1)
        for i in corrected:
            std[i] = np.sqrt(std[i] ** 2 + points[i].motion.variance_now(self.sim.system.c))
        return mean, std

    def _std_points(self, ar: ArProducts | None, n_forecast: int) -> np.ndarray:
        """Return the bands at the published points (the same for every prediction of one AR fit)."""
        if ar is None:
            return band_std(None, self.ops.points, n_forecast, self.sim.system.y0.size)
        if n_forecast not in ar.std_cache:
            ar.std_cache[n_forecast] = band_std(ar, self.ops.points, n_forecast, self.sim.system.y0.size)
        return ar.std_cache[n_forecast]

    # -- ahead ------------------------------------------------------------------------------------
    def predict(self, forecast: np.ndarray | None = None) -> Prediction:
        """Mean and std of every output from now to the horizon, every ``stride`` steps."""
        return self.predictions([self._point], [forecast])[0]

    def predictions(self, points: list[StatePoint], forecasts=None, trajectories=True) -> list[Prediction]:
        """
        Return the prediction from each point (see :meth:`predict`), all in the same array operations.

        ``trajectories`` (one flag, or one per point) False: the lift window only, from the three rows
        it needs (``mean``, ``std`` None; without a lift window, nothing).  A batch of
        :data:`.prediction_operators.LIFT_MAP_MIN_BATCH` or more (a replay's) takes the state now and
        the lift rows through one matrix, :meth:`_lift_map`.
        """
        if not (n_p := len(points)):
            return []
        full = np.broadcast_to(np.asarray(trajectories, dtype=bool), (n_p,))
        n_f, n_known, n_lead = self.m_total, self.ops.n_known, self.n_lead
        counts = np.array([p.count for p in points], dtype=np.int64)
        eta_ext = np.empty((n_p, n_known + n_f - 1))
        eta_ext[:, :n_known] = self.history.windows(n_known, counts)
        eta_ext[:, n_known:] = self._futures(points, n_f - 1, forecasts)
        aux_future = None if self.loads is None else \
            self.loads.own_forecasts(points, counts, n_f - 1, forecasts, self.aux_names, self._states)
        xi, pts, y0 = np.array([p.xi for p in points]), self.ops.points, self.sim.system.y0
        offsets = (pts - n_lead) * self.dt
        lift = self.lift is not None and self.ops.lift_rows is not None
        lift_map = self._lift_map() if lift and n_p >= LIFT_MAP_MIN_BATCH and self.loads is None else None
        corrected = [i for i, p in enumerate(points) if p.motion is not None]
        if lift_map is not None:
            response = eta_ext @ lift_map[0] + xi @ lift_map[1]
            nx = xi.shape[1]
            xi_now, lift_mean, u_spec = response[:, :nx], response[:, nx:].reshape(n_p, len(pts), -1), None
            if corrected:
                # the correction of the state now moves the lift rows by its free response
                delta = np.array([points[i].motion.delta for i in corrected])
                xi_now[corrected] += delta
                lift_mean[corrected] += (delta @ self.ops.free_lift_t).reshape(len(corrected), len(pts), -1)
        elif lift:
            xi_now, u_spec = self._state_now(eta_ext, xi, counts, aux_future)
            if corrected:
                xi_now[corrected] += np.array([points[i].motion.delta for i in corrected])
            lift_mean = lift_forced(self.ops, xi_now, u_spec, self.n_lead)
        else:
            xi_now = u_spec = None          # no lift window: only the trajectories need the state now (below)
        n_forecast = [0 if forecasts is None or forecasts[i] is None else len(forecasts[i]) for i in range(n_p)]
        stds = [self._band_points(p, n_forecast[i]) for i, p in enumerate(points)]
        windows = [None] * n_p
        if lift:
            rows = self.ops.lift_rows
            lift_std = np.array([std[:, rows] for std in stds])
            weight = self.sim.crane.payload_mass * self.sim.db.g
            prob = lift_probability(lift_mean + y0[rows], lift_std, self.lift, weight)
            windows = lift_windows(offsets, prob, self.lift, self.dt)
        out = [Prediction(offsets, None, None, self.sim.output_names, windows[i]) for i in range(n_p)]
        for i in np.flatnonzero(full):
            # one at a time: a prediction's trajectories do not depend on which others of the batch have theirs
            # (a matrix product's rounding can depend on its number of rows), so a replay that keeps a few gives
            # them byte for byte as one that keeps all; the state now is made here on the lift map's route, no lift
            if u_spec is not None:
                now, spec = xi_now[i], u_spec[i]
            else:
                now, spec = (one[0] for one in self._state_now(eta_ext[i:i + 1], xi[i:i + 1], counts[i:i + 1],
                                                               None if aux_future is None else aux_future[i:i + 1]))
                if xi_now is not None:
                    now = xi_now[i]
                elif points[i].motion is not None:
                    now = now + points[i].motion.delta
            y_forced = np.fft.irfft(apply_response(self.ops.h_spec_ahead, spec), self.ops.n_fft_h, axis=0)[pts - n_lead]
            base = (self.ops.free_points_t.T @ now).reshape(len(pts), -1) + y_forced
            out[i] = Prediction(offsets, base @ self.ops.w_out_t + y0, stds[i].copy(), self.sim.output_names,
                                windows[i])
        return out

    def _band_points(self, point: StatePoint, n_forecast: int) -> np.ndarray:
        """Return the std at the published points: the forecast's, with the motion filter's where it corrects."""
        std = self._std_points(point.ar, n_forecast)
        if point.motion is None:
            return std
        return np.sqrt(std ** 2 + point.motion.variance_ahead(self.ops.free_points, self.ops.w_out,
                                                              self._force_noise()))

    def _force_noise(self) -> np.ndarray:
        """Return the motion filter's force noise carried to each point (:func:`.motion_filter.force_noise_table`)."""
        if self._force_noise_table is None:
            self._force_noise_table = force_noise_table(self.sim.system, self.sim.db.n_dof,
                                                        self.ops.points - self.n_lead)
        return self._force_noise_table

    def _state_now(self, eta_ext: np.ndarray, xi: np.ndarray, counts, aux_future=None
                   ) -> tuple[np.ndarray, np.ndarray]:
        """
        Compute the states now and the spectra of the forces from now on, by FFT convolutions.

        From the elevation (n, n_known + m_total - 1), the confirmed states (n, nx) and the samples counted
        at each (``counts``, and ``aux_future`` their forecasts, for the other sensors' loads): the states now
        (n, nx) and the spectra of the forces from now on (n, nf, n_active).
        """
        n_p = len(eta_ext)
        n_f, n_known, n_lead = self.m_total, self.ops.n_known, self.n_lead
        n1, n2 = self.ops.n_fft_u, self.ops.n_fft_h
        workers = 2 if n_p >= 16 else 1          # many at once: both cores (each transform whole)
        spec = sfft.rfft(eta_ext, n1, axis=1, workers=workers)
        u = sfft.irfft(spec[:, :, None] * self.ops.taps_spec[None], n1, axis=1, workers=workers)
        u = u[:, n_known - 1:n_known - 1 + n_f]                      # U[c + j], j = 0..n_f-1 (excited)
        if self.loads is not None:                                   # the other sensors' share, at ``counts``
            u = u + self.loads.horizon_at(self.aux_names, self._loads_aux, counts, n_f, eta_ext, n_known,
                                          aux_future)[:, :, self.ops.active]
        xi_now = xi @ self.ops.phi_lead_t + u[:, :n_lead].reshape(n_p, -1) @ self.ops.lead_map_t
        return xi_now, sfft.rfft(u[:, n_lead:], n2, axis=1, workers=workers)

    def _lift_map(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Return the lift-window route as one matrix (:func:`.prediction_operators.lift_route_map`), once."""
        if self._lift_map_cache is None:
            self._lift_map_cache = lift_route_map(self.sim.excitation.taps[:, self.ops.active], self.ops.n_known,
                                                  self.m_total, self.n_lead, self.ops.points, self.ops.lead_map_t,
                                                  self.ops.h_lift, self.ops.free_lift_t, self.ops.phi_lead_t) or ()
        return self._lift_map_cache or None
