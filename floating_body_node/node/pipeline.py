"""
The node's work, without the node: elevation messages in, output messages out.

The live node (:mod:`.ros_node`) and the replay both call this class, so a replayed bag goes through
exactly the conversions, checks, simulator and predictor that run on the vessel.  Everything is
driven by the stamps of the input (not the wall clock): the same input gives the same output.

:class:`VesselPipeline` steps the simulator and the predictor on the reference sensor's samples, one
at a time (:meth:`VesselPipeline.on_sample`, the node) or a block at once
(:meth:`VesselPipeline.on_samples`, the replay: the same messages to round-off), and says when a
prediction or a scene is due; those are the two ways samples come in (the node decodes its bytes
with :meth:`VesselPipeline.decode_elevation` first), and :meth:`VesselPipeline.hindcast_sample` the
replay's ``--hindcast``.  What each topic carries, and when, is in :mod:`.topics`; the topics a
vessel has are :attr:`VesselPipeline.output_topics`.  The pipeline owns and calls:

- :mod:`.wave_inputs`: the ``wave_elevation`` and ``wave_forecast`` messages, checked;
- :mod:`.sensor_routing`: which wave sensor a sample is, and what becomes of it;
- :mod:`.load_sensors`: in a short-crested sea, the sensors the loads are estimated from;
- :mod:`.configuration`: the vessel the parameters make, and a run-time change checked;
- :mod:`.nowcast_ahead`: the one-sample route's next nowcast, summed ahead;
- :mod:`.block_plan`: the block route's plan and numerics;
- :mod:`.motion_correction`, :mod:`.model_estimates`: the motion filter along the steps, and when the
  model is estimated from the measured motions;
- :mod:`.output_messages`: the outgoing messages, built;
- :mod:`.pipeline_status`: the statuses on ``/diagnostics``.

Measured motions (``measured_motions``, ``imu``; :mod:`.motion_inputs`) correct the state the outputs
come from (:mod:`..core.motion_filter`) and, once sure, the model itself
(:mod:`..core.model_identification`): in :meth:`VesselPipeline.on_motion` and among the samples of
:meth:`VesselPipeline.on_samples`, the same in both routes.
"""

from __future__ import annotations

import functools
import time
from typing import Any, Callable, Iterator

import numpy as np

from ..core.database import HydroDatabase, load_database
from ..core.elevation_stream import StreamUpdate
from ..core.errors import FloatingBodyError
from ..core.motion_filter import MotionMeasurement
from ..core.predictor import Predictor
from ..core.radiation.cache import fitted_radiation
from ..core.scene import PayloadPath
from ..core.sectional_model import sectional_outputs
from ..core.simulator import Simulator
from ..core.wave_sensors import SensorPosition, WaveSensorSet
from ..resources import resolve_database
from . import conversions as cv
from .block_plan import Between, BlockPlan, Measured, Planned
from .configuration import (ParameterChange, PreparedChange, adopt_change, check_changes, vessel_from,
                            lift_thresholds, new_predictor, per_mode, prepare_change, sensor_stream, settling_time)
from .load_sensors import LoadSensorSchedule, drive_of, follow_drive
from .model_estimates import ESTIMATE_TAKE_S, EstimateSchedule
from .motion_correction import MotionCorrector
from .motion_inputs import MotionInputs
from .nowcast_ahead import NowcastAhead
from .output_messages import OutputMessages, every_topic
from .parameters import ParameterError
from .pipeline_status import Timing, input_status, simulator_status
from .sensor_routing import SensorRouting
from .topics import (DIAGNOSTICS_TOPIC, INPUT_TOPICS, OUTPUT_TOPICS, PARAMETER_EVENT_TYPE, PARAMETER_EVENTS_TOPIC,
                     PREDICTION_TOPICS, SECTIONAL_TOPICS, Cadence, Outgoing, PredictionRequest, SampleOutput,
                     parameter_changes, parameter_event)
from .wave_inputs import ForecastInput, decode_elevation, restart_cause, restarts

__all__ = ["VesselPipeline",
           # re-exported from where they are made, for the node, the replay, the tools and the tests
           "INPUT_TOPICS", "OUTPUT_TOPICS", "SECTIONAL_TOPICS", "PREDICTION_TOPICS", "DIAGNOSTICS_TOPIC",
           "PARAMETER_EVENTS_TOPIC", "PARAMETER_EVENT_TYPE", "Outgoing", "SampleOutput", "PredictionRequest",
           "parameter_event", "parameter_changes", "Timing", "resolve_database", "ESTIMATE_TAKE_S"]


class VesselPipeline:
    """
    Simulator, predictor and input checks behind the node, configured by the node's parameters.

    Parameters
    ----------
    params
        Checked parameter values (:mod:`.parameters`), every name present.
    database
        An already loaded database (default: load ``params['database']``).
    radiation
        An already fitted radiation model of that database (default: the cached fit of it, or a fit, a few
        seconds, stored in the cache: :mod:`..core.radiation.cache`).
    log
        Called with (level, message) for warnings at run time.

    """

    def __init__(self, params: dict[str, Any], database: HydroDatabase | None = None, radiation=None,
                 log: Callable[[str, str], None] | None = None) -> None:
        self.params = dict(params)
        self.log = log or (lambda level, message: None)
        self.db = database if database is not None else load_database(resolve_database(params["database"]))
        self.radiation = radiation if radiation is not None else fitted_radiation(self.db)
        self.dof_names = tuple(self.db.dof_names)
        # the vessel with the crane payload of the parameters, derived once and handed down
        vessel = vessel_from(self.db, self.params)       # raises with the reason if this crane cannot be
        self.case = vessel.case
        extra = per_mode(self.dof_names, self.params, "extra_damping")
        keeping = per_mode(self.dof_names, self.params, "station_keeping_stiffness")
        try:
            self.sections = sectional_outputs(self.db, params.get("sections"))
        except FloatingBodyError as exc:
            raise ParameterError(f"parameter 'sections': {exc}") from None
        self.sim = Simulator(self.db, self.radiation, dt=params["time_step"], heading_deg=params["heading_deg"],
                             spreading_s=params["wave_spreading"], extra_damping=extra, vessel=vessel,
                             sensor_delay_steps=int(round(params["wave_sensor_delay"] / params["time_step"])),
                             sensor_noise=params["wave_sensor_noise"], sections=self.sections, station_keeping=keeping)
        self.stream = sensor_stream(self.params, params["elevation_frame"])
        # the wave sensors: the reference drives the vessel (self.stream checks its samples), the others'
        # pasts feed the forecast
        self.sensors = WaveSensorSet(lambda name: sensor_stream(self.params, ""),
                                     reference_name=params["wave_reference_sensor"],
                                     delay_s=params["wave_sensor_delay"],
                                     position_tolerance_m=params["wave_sensor_position_tolerance"],
                                     confirm=params["reacquire_samples"], gap_bridge_s=params["input_gap_bridge"])
        self.routing = SensorRouting(self.sensors, self.params)     # its slots: the predictor's sensor slots
        self.load_schedule = LoadSensorSchedule(params["time_step"], self._event)  # the sensors of the loads
        self.forecasts = ForecastInput(self.params)
        self.predictor = new_predictor(self.sim, self.params, lift_thresholds(vessel, self.params))
        self.motions = MotionInputs(self.sim, self.case, self.params)
        self.estimates = EstimateSchedule(self.motions, params["time_step"], prepare=self._prepare_estimate,
                                          snapshot=self.sim.snapshot)
        self.correction = MotionCorrector(self.motions, self.estimates)
        self.names = self.sim.output_names
        self.section_names = () if self.sections is None else self.sections.names
        self.messages = OutputMessages(self.dof_names, self.names, self.section_names, self.case, self.params,
                                       self.db.g)
        self.has_crane = self.messages.has_crane
        self.has_sections = self.messages.has_sections
        self.ahead = NowcastAhead(self.messages)      # prepare_next's
        self.prediction_cadence = Cadence()           # every 1 / prediction_rate of input time
        self.scene_cadence = Cadence()                # every 1 / scene_rate
        self._prediction_due: int | None = None
        self.step_timing = Timing.new("step")
        self.sample_timing = Timing.new("sample")
        self.prediction_timing = Timing.new("prediction")
        self.rebuild_timing = Timing.new("rebuild", 100)      # a change's matrices made
        self.adopt_timing = Timing.new("adopt", 100)          # ... and taken at a sample
        self._last_now: tuple[int, np.ndarray] | None = None    # the latest step's nowcast (time [ns], outputs)
        self.reinitialisations = 0
        self.settling_time_s = settling_time(self.sim)
        self.transient_until_ns: int | None = None
        self.last_event = ""
        self.last_lift_window = None
        self.last_payload_path: PayloadPath | None = None     # the latest prediction's, for the scene

    @property
    def output_topics(self) -> dict[str, str]:
        """The relative topics this vessel publishes and their types (the sectional ones with sections)."""
        return {**OUTPUT_TOPICS, **(SECTIONAL_TOPICS if self.has_sections else {})}

    @property
    def now_topics(self) -> tuple[str, ...]:
        """The topics of :meth:`now_messages` (what a hindcast writes), in its order."""
        return self.messages.now_topics

    @property
    def _latest_step(self) -> tuple[int, int] | None:
        """The latest step (count, grid time [ns]), None before one (:mod:`.motion_correction`)."""
        return self.correction.latest_step

    # -- configuration ---------------------------------------------------------------------------
    def set_parameters(self, changes: dict[str, Any]) -> None:
        """Apply run-time changes now, all or none (check, prepare, adopt); raises :class:`ParameterError`."""
        change = self.check_parameters(changes)
        if change is not None:
            self.adopt_parameters(self.prepare_parameters(change))

    def check_parameters(self, changes: dict[str, Any], after: ParameterChange | None = None
                         ) -> ParameterChange | None:
        """Check changes, all or none, after ``after`` (accepted, not adopted): the change, None if none; raises."""
        params = self.params if after is None else after.params
        return check_changes(self.db, self.dof_names, params, changes)

    def prepare_parameters(self, change: ParameterChange, after: PreparedChange | None = None) -> PreparedChange:
        """Make a checked change's matrices after ``after`` (:func:`.configuration.prepare_change`; any thread)."""
        return prepare_change(change, self.sim if after is None else after.model, self.predictor, self.motions)

    def adopt_parameters(self, prepared: PreparedChange) -> None:
        """Run with a prepared change from the next sample on, continuously (:func:`.configuration.adopt_change`)."""
        change = prepared.change
        new = change.params
        t0 = time.perf_counter()
        self.params = new
        self.ahead.clear()
        adopt_change(prepared, self.db, self.sim, self.predictor, self.motions)
        rules = dict(gap_bridge_s=new["input_gap_bridge"], stamp_tolerance_s=new["stamp_tolerance"],
                     reacquire_samples=new["reacquire_samples"])
        for stream in [self.stream] + [aux.stream for aux in self.sensors.aux.values()]:
            stream.configure(max_elevation_m=new["max_elevation"], **rules)
        self.forecast_rules.configure(**rules)
        if change.remodels:
            self.settling_time_s = settling_time(self.sim)
        self.rebuild_timing.add(prepared.prepare_s)
        self.adopt_timing.add(time.perf_counter() - t0)
        self.last_event = f"parameters set: {', '.join(sorted(change.checked))}"

    # -- input -----------------------------------------------------------------------------------
    @property
    def forecast_rules(self):
        """The forecasts' stamp rules and counters (:class:`..core.input_checks.StampRules`)."""
        return self.forecasts.rules

    @property
    def forecasts_received(self) -> int:
        """Forecasts received so far, accepted or not."""
        return self.forecasts.received

    @property
    def forecasts_rejected(self) -> int:
        """Forecasts refused so far, whatever the reason."""
        return self.forecasts.rejected

    def on_forecast(self, msg, arrival_ns: int | None = None) -> None:
        """
        Keep a ``wave_forecast`` for the next steps (:meth:`.wave_inputs.ForecastInput.take`).

        ``msg``: the message, or None if its bytes did not decode.  Raises
        ValueError saying what is wrong with a refused one (counted by reason).
        """
        self.forecasts.take(msg, arrival_ns, self.stream.max_elevation_m)

    def _forecast_after(self, t_ns: int) -> np.ndarray | None:
        """Forecast elevation at ``t + j dt`` (j = 1, 2, ...) while the forecast covers it (None: it does not)."""
        return self.forecasts.after(t_ns, self.stream, self.predictor.m_total)

    def decode_elevation(self, data: bytes, arrival_ns: int | None = None
                         ) -> tuple[int, float, str, float, float] | None:
        """
        Decode a ``wave_elevation`` message's CDR bytes: (stamp [ns], elevation [m], frame id, x [m], y [m]), or None.

        None: the bytes are refused (counted on the input by reason:
        :func:`.wave_inputs.decode_elevation`); the node and the replay decode
        with this, so both count alike.
        """
        return decode_elevation(data, self.stream, arrival_ns)

    def on_sample(self, t_ns: int, z: float, frame: str = "", arrival_ns: int | None = None,
                  early: Callable[[str, Any], None] | None = None, wanted: Callable[[str, int], bool] | None = None,
                  position: tuple[float, float] = (0.0, 0.0), defer_scene: bool = False) -> list[Outgoing]:
        """
        One elevation sample: stamp [ns], elevation [m], frame id; the messages to publish.

        ``frame`` names the sensor and ``position`` is where it measures, (x, y)
        in the earth frame [m]: a sample of a sensor other than the reference
        (:class:`..core.wave_sensors.WaveSensorSet`) is kept for the forecast and
        gives no messages.

        A due prediction is left for :meth:`prediction_job` (the node runs it
        in a worker thread, after the motions are out).  ``early(topic, msg)``
        is given ``motions`` as soon as it is built, before the other messages
        are (the node publishes it there: the round trip an operator sees);
        it is in the list returned too.  ``wanted(topic, stamp_ns)`` False: a
        message of that topic and stamp has no taker, so it is not built (the
        node asks its subscribers and its bag; default: all are built).
        ``defer_scene``: a due scene comes as a callable that builds its CDR
        from what it shows now (the node builds it after the sample's callback,
        in its worker thread), not as the bytes.
        """
        t_start = time.perf_counter()
        self._estimate_due()
        self._loads_due()
        if not self._reference_sample(t_ns, z, frame, arrival_ns, position, background=True):
            return []
        update = self.stream.add(t_ns, z, frame, arrival_ns)
        if update.rejected is not None:
            return []
        if restarts(update):
            self._reinitialise(update)
        if not update.times_ns:
            # between two grid points: the motions at its stamp from the latest step's nowcast
            out = self._between_messages(update.sample_ns, early, wanted)
            self.sample_timing.add(time.perf_counter() - t_start)
            return out
        # the one-sample route of on_samples (tested equal): the steps, then the nowcast of the last
        pred = self.predictor
        t_now = update.times_ns[-1]
        sample_ns = update.sample_ns
        ahead = self.ahead.take(pred, t_now, update.elevations, self.forecasts.latest is not None, self.routing)
        now = out = None
        later: tuple[str, ...] = ()                   # topics wanted now that the sum ahead left out
        # a scene due, and wanted: asked once the motions are out
        scene_due = self.scene_cadence.take(t_now, self.params["scene_rate"])
        scene_row = None                              # the outputs the scene reads, once known
        wanted_scene = wanted or every_topic
        if ahead is not None:
            # made after the previous sample: the motions go out before the step is taken
            now = self.correction.filtered(ahead.count + 1, t_now, ahead.now)
            summed = ahead.topics
            if summed is None:
                out = self.messages.now_messages(t_now, now, early, wanted, sample_ns)
                scene_row = now
            else:
                now, some = np.full(len(self.names), np.nan), now     # the outputs summed, the others NaN
                now[ahead.outputs] = some
                wanted = wanted or every_topic
                out = self.messages.now_messages(t_now, now, early,
                                                 lambda topic, stamp_ns: topic in summed and wanted(topic, stamp_ns),
                                                 sample_ns)
                # asked after the motions are out: a subscriber that came since prepare_next
                later = tuple(t for t in self.now_topics if t not in summed and wanted(t, t_now))
                if "scene" in summed:
                    scene_row = now
            if scene_due and scene_row is None:
                scene_due = wanted_scene("scene", t_now)
        aux = self.routing.aux_at(update.times_ns)    # the other sensors' at the same steps, by slot
        count0 = pred.history.count
        for i, zk in enumerate(update.elevations):
            confirmed = pred.push(zk, None if aux is None else aux[i])
        self.estimates.keep_elevations(count0, update.elevations)
        t0 = time.perf_counter()
        if now is None or later or (scene_due and scene_row is None):
            full, _ = pred.nowcast(self._forecast_after(t_now), with_std=False)
            full = self.correction.filtered(pred.history.count, t_now, full)
            if now is None:
                now = full
                out = self.messages.now_messages(t_now, full, early, wanted, sample_ns)
                scene_due = scene_due and wanted_scene("scene", t_now)
            elif later:                                # in now_messages' order, motions (out already) first
                out += self.messages.now_messages(t_now, full, None, lambda topic, stamp_ns: topic in later, sample_ns)
                out.sort(key=lambda message: self.now_topics.index(message[0]))
            if scene_row is None:
                scene_row = full
        self._last_now = (t_now, now)
        self.correction.start_estimate(background=True)
        out += self._confirmed_messages(t_now, confirmed, wanted)
        if scene_due:
            out.append(("scene", functools.partial(self.messages.scene_cdr, t_now, np.array(scene_row), self.sim.crane,
                                                   self.last_payload_path) if defer_scene
                        else self.scene_cdr(t_now, scene_row)))
        if self.prediction_cadence.take(t_now, self.params["prediction_rate"]):
            self._prediction_due = t_now
        self.step_timing.add(time.perf_counter() - t0)
        self.sample_timing.add(time.perf_counter() - t_start)
        return out

    def prepare_next(self, wanted: Callable[[str, int], bool] | None = None) -> None:
        """
        Sum ahead what the next sample's nowcast needs (:meth:`..core.predictor.Predictor.next_nowcast`).

        The node calls it after a sample's messages are out; :meth:`on_sample`
        uses it if nothing changed meanwhile (a parameter, a forecast, a gap).
        ``wanted(topic, stamp_ns)`` (as in :meth:`on_sample`), asked of the
        next step's stamp: the sum is of the outputs of those topics only
        (most samples: the motions), and :meth:`on_sample` uses it if the
        next sample wants no other.
        """
        t_last = self.stream.latest_grid_time_ns
        if self.forecasts.latest is not None or t_last is None:
            self.ahead.clear()
        else:
            t_next = t_last + self.stream.dt_ns
            # with the motion filter active, of every output (the filter reads them all)
            self.ahead.prepare(self.predictor, t_next, wanted, self.motions.filter.active,
                               self.scene_cadence.due_at(t_next, self.params["scene_rate"]))
            self.ahead.fix_sensors(self.routing)

    def on_samples(self, samples, keep: Callable[[str, int], bool] | None = None,
                   trajectories: Callable[[int], bool] | None = None,
                   statuses_due: Callable[[int], bool] | None = None) -> Iterator[SampleOutput]:
        """
        Many samples (stamp [ns], elevation [m], frame id, arrival [ns]) at once, as a replay has them.

        Gives, for each sample in turn, what :meth:`on_sample` and then
        :meth:`take_prediction` give it, to round-off: the numerics of the
        block are done together (:meth:`..core.predictor.Predictor.advance`, ``nowcasts``, ``predictions``).

        - ``keep(topic, stamp_ns)`` False: the caller would not keep a sample's
          message of that topic (one of those ``now_messages`` gives, or of the
          ``/confirmed`` ones), so it is not built.  Each sample's messages are
          built when the previous ones were taken, so a ``keep`` that looks at
          what was kept stays right.
        - ``trajectories(stamp_ns)`` False: a prediction's lift window only.
        - ``statuses_due(arrival_ns)`` True (asked once per sample, in order):
          that sample's output carries the diagnostic statuses as they were
          after it (:meth:`statuses`, without timings), as plain tuples.
        """
        return self._samples(samples, keep, trajectories, statuses_due)

    def _samples(self, samples, keep, trajectories, statuses_due) -> Iterator[SampleOutput]:
        block = BlockPlan()
        for sample in samples:
            if isinstance(sample, MotionMeasurement):
                block.append(Measured(sample))
                steps = self.predictor.history.count + block.steps
                if self.motions.estimating and steps > 0:
                    self.motions.identification.start(steps)     # as the filter will when it takes it
                continue
            loads_at = self.load_schedule.change_step()
            if loads_at is not None and self.predictor.history.count + block.steps >= loads_at:
                # the filters of a new set of sensors are taken before this sample: the block ends here
                yield from self._run(block, keep, trajectories)
                block = BlockPlan()
                self._loads_due()
            change = self.estimates.change_step()
            if change is not None and block.steps and self.predictor.history.count + block.steps >= change:
                # the model may change before this sample's steps (an estimate from the measured motions,
                # taken before the first sample after the step `change`): the block ends here
                yield from self._run(block, keep, trajectories)
                block = BlockPlan()
            t_ns, z, frame, arrival_ns = sample[:4]
            position = (float(sample[4]), float(sample[5])) if len(sample) > 4 else (0.0, 0.0)
            route = self.routing.route(frame, position, t_ns, self.stream)
            if route in ("switch", "moved"):
                yield from self._run(block, keep, trajectories)
                block = BlockPlan()
            update = None
            if self._reference_sample(t_ns, z, frame, arrival_ns, position, route, ahead=block.steps):
                update = self.stream.add(t_ns, z, frame, arrival_ns)
                if update.rejected is None and restarts(update):
                    yield from self._run(block, keep, trajectories)
                    block = BlockPlan()
                    self._reinitialise(update)
            entry = None
            if update is not None and update.rejected is None and update.times_ns:
                t_now = update.times_ns[-1]
                entry = block.planned(update, self.routing.aux_at(update.times_ns), self._forecast_after(t_now),
                                      self.prediction_cadence.take(t_now, self.params["prediction_rate"]),
                                      self.scene_cadence.take(t_now, self.params["scene_rate"]))
            elif update is not None and update.rejected is None:
                entry = Between(update.sample_ns)
            status = None
            if statuses_due is not None and arrival_ns is not None and statuses_due(arrival_ns):
                status = self._input_status(arrival_ns)
            block.append(entry, status)
        yield from self._run(block, keep, trajectories)

    def _run(self, block: BlockPlan, keep, trajectories) -> Iterator[SampleOutput]:
        """Run the numerics of one block of grid steps (:meth:`.block_plan.BlockPlan.run`), then yield each sample's."""
        if not block:
            return
        self._estimate_due()
        t0 = time.perf_counter()
        latest = self.predictor.point             # for statuses of samples before the block's first step
        done = block.run(self.predictor, self.correction, self.estimates, len(self.routing.slots), len(self.names),
                         self.stream.dt_ns, trajectories)
        if done.woke:
            self.ahead.clear()                    # summed ahead for some outputs only: the filter reads them all
        live = sum(1 for entry in block.entries if isinstance(entry, Planned))
        if live:
            self.step_timing.add((time.perf_counter() - t0) / live)
        now, predictions, j = done.now, done.predictions, 0
        for i, entry in enumerate(block.entries):
            out: list[Outgoing] = []
            row = made = None
            if isinstance(entry, Between):
                out = self._between_messages(entry.sample_ns, None, keep)
            elif isinstance(entry, Planned):
                out = self._sample_messages(entry.t_ns, now[j], done.confirmed[entry.step], keep, entry.sample_ns)
                self._last_now = (entry.t_ns, now[j])
                if entry.scene and (keep is None or keep("scene", entry.t_ns)):
                    out.append(("scene", self.scene_cdr(entry.t_ns, now[j])))     # before this step's prediction
                if j in predictions:
                    out += self._prediction_messages(predictions[j], entry.t_ns, done.points[j].ar is not None)
                    made = predictions[j]
                row = now[j]
                latest = done.points[j]
                j += 1
            statuses = None
            if i in block.inputs:
                statuses = [block.inputs[i], self._simulator_status(False, latest)]
                motion = self._motion_status()
                if motion is not None:
                    statuses.append(motion)
            yield SampleOutput(out, statuses, row, made)

    def _estimate_due(self) -> None:
        """
        Take the fit of the model's uncertain parameters once due; run the model with its estimate if sure.

        Called before a step (of a sample, or of a block): a fit started at step ``n`` (of the samples up
        to ``n``) is taken after step ``n + ESTIMATE_TAKE_S / dt`` and changes the model from the next on,
        the same in both routes whatever the thread's speed.
        """
        taken = self.estimates.take(self.predictor.history.count)
        if taken is None:
            return
        estimate, prepared = taken
        self._apply_estimate(estimate, self.motions.model_version + 1, prepared)
        self._event("info", f"model estimated from the measured motions: roll damping "
                            f"x{estimate.roll_damping_factor:.3g}, roll restoring "
                            f"x{estimate.roll_restoring_factor:.3g}, wave loads x{estimate.wave_load_factor:.3g}")

    def _prepare_estimate(self, estimate, base: Simulator) -> tuple:
        """Make the model ``base`` with an estimate, and its predictor's and filter's matrices (any thread)."""
        extra = per_mode(self.dof_names, self.params, "extra_damping").copy()
        extra[self.db.index("roll")] = estimate.extra_roll_damping
        sim = base.prepared(extra_damping=extra,
                            corrections=(estimate.roll_restoring_factor, estimate.wave_load_factor))
        return sim, self.predictor.prepare(sim), self.motions.filter.prepare(sim)

    def _apply_estimate(self, estimate, version: int, prepared: tuple | None = None) -> None:
        """Run the model with an estimate, its matrices ``prepared`` (made here if None or stale); the state is kept."""
        if prepared is None or not self.sim.is_current(prepared[0]):
            prepared = self._prepare_estimate(estimate, self.sim.snapshot())
        sim, matrices, filter_matrices = prepared
        self.sim.adopt(sim)
        self.predictor.rebuild(matrices)
        self.motions.run_with(estimate, version)
        self.motions.rebuild(filter_matrices)
        self.motions.filter.reset()           # its correction was of the previous model's open loop
        self.ahead.clear()
        self.settling_time_s = settling_time(self.sim)

    def _take_measurement(self, measurement: MotionMeasurement) -> None:
        """Give a measured motion to the filter at the step of its stamp (:mod:`.motion_correction`)."""
        if self.correction.measure(measurement, self.stream.dt_ns):
            self.ahead.clear()                # summed ahead for some outputs only: the filter reads them all

    def on_motion(self, source: str, msg, arrival_ns: int | None = None) -> None:
        """
        Take one ``measured_motions`` or ``imu`` message (None: its bytes did not decode).

        It is checked (:mod:`.motion_inputs`; a refused one is counted, with why, on /diagnostics) and
        given to the motion filter; it gives no messages of its own.
        """
        measurement = self.motions.decode(source, msg, arrival_ns)
        if measurement is not None:
            self._take_measurement(measurement)

    def decode_motion(self, source: str, msg, arrival_ns: int | None = None) -> MotionMeasurement | None:
        """Return the measurement of a motion message, checked, for :meth:`on_samples` (None: refused, counted)."""
        return self.motions.decode(source, msg, arrival_ns)

    # -- predictions -----------------------------------------------------------------------------
    @property
    def prediction_due(self) -> bool:
        """True when :meth:`take_prediction` has a prediction to make."""
        return self._prediction_due is not None

    def prediction_job(self) -> Callable[[], list[Outgoing]] | None:
        """
        Return the prediction due after the last sample, as a job that may run in another thread.

        The job predicts from a snapshot of the predictor taken now, so the
        samples that arrive meanwhile do not change it; None if none is due.
        """
        if self._prediction_due is None:
            return None
        t_ns, self._prediction_due = self._prediction_due, None
        self._correct_predictor()
        snapshot = self.predictor.snapshot()
        forecast = self._forecast_after(t_ns)
        return lambda: self._predict(snapshot, t_ns, forecast)

    def skip_prediction(self) -> None:
        """Drop the prediction due (the node's last one is still being made)."""
        self._prediction_due = None

    def prediction_request(self) -> PredictionRequest | None:
        """
        Return the prediction due after the last sample, as data for another process (None if none is due).

        That process's pipeline, built on the same database and parameters
        and given the same parameter changes in the same order, makes it with
        :meth:`predict_request`: the messages :meth:`prediction_job` gives.
        """
        if self._prediction_due is None:
            return None
        t_ns, self._prediction_due = self._prediction_due, None
        self._correct_predictor()
        model = None if self.motions.applied is None else (self.motions.model_version, self.motions.applied)
        return PredictionRequest(t_ns, self.predictor.prediction_input(), self._forecast_after(t_ns), model,
                                 drive_of(self.sim, self.predictor))

    def _correct_predictor(self) -> None:
        """Give the predictor's latest step the motion filter's correction (before a prediction from it)."""
        self.correction.correct(self.predictor)

    def predict_request(self, request: PredictionRequest) -> list[Outgoing]:
        """Return the messages of a :meth:`prediction_request` (made here, or by another pipeline)."""
        if request.model is not None and request.model[0] != self.motions.model_version:
            self._apply_estimate(request.model[1], request.model[0])    # the model the request was made on
        follow_drive(self.sim, self.predictor, request.drive)            # and the sensors it was driven from
        return self._predict(self.predictor.standing_at(request.state), request.t_ns, request.forecast)

    def answer_request(self, request: PredictionRequest) -> tuple[list[Outgoing], Any, PayloadPath | None]:
        """Make a request's prediction for the node that sent it: (messages, lift window, payload path)."""
        self.last_lift_window = None
        self.last_payload_path = None
        messages = self.predict_request(request)
        return messages, self.last_lift_window, self.last_payload_path

    def take_prediction(self) -> list[Outgoing]:
        """
        Return the prediction messages due after the last sample (none if none is due), computed now.

        Kept apart from :meth:`on_sample` so that the node publishes the
        motions of a sample before it spends milliseconds on the horizon.
        """
        job = self.prediction_job()
        return [] if job is None else job()

    def _predict(self, predictor: Predictor, t_ns: int, forecast: np.ndarray | None) -> list[Outgoing]:
        t0 = time.perf_counter()
        prediction = predictor.predictions([predictor.point], [forecast])[0]
        out = self._prediction_messages(prediction, t_ns, predictor.ready)
        self.prediction_timing.add(time.perf_counter() - t0)
        return out

    # -- wave sensors ---------------------------------------------------------------------------
    def _reference_sample(self, t_ns: int, z: float, frame: str, arrival_ns: int | None, position: tuple[float, float],
                          route=None, background: bool = False, ahead: int = 0) -> bool:
        """
        Route a sample: True if it is the reference's (the vessel steps on it); a new set of sensors' loads made.

        An auxiliary sensor's is kept for the forecast, a new reference (a switch, a move) re-made first; a refused
        one counted on its sensor's input (:meth:`.sensor_routing.SensorRouting.take`).  ``ahead``: block steps.
        """
        route = self.routing.route(frame, position, t_ns, self.stream) if route is None else route
        routed = self.routing.take(route, frame, SensorPosition(*position), t_ns, z, arrival_ns, self.stream,
                                   self.sim.sensor_xy_m)
        self.stream = routed.stream
        for name in routed.new_slots:          # a slot among the forecast's regressors
            self.predictor.add_sensor(name)
            self.ahead.clear()
        if routed.drive is not None:
            self._drive_from(*routed.drive, t_ns)
        self.load_schedule.check(self.sim, self.predictor, self.sensors, self.routing.slots, background,
                                 self.predictor.history.count + ahead, t_ns)
        return routed.reference

    def _loads_due(self) -> None:
        """Take the load filters of a new set of sensors once their step is reached (:mod:`.load_sensors`)."""
        if self.load_schedule.take_due(self.sim, self.predictor, self.predictor.history.count):
            self.ahead.clear()

    def _drive_from(self, where: SensorPosition, cause: str, t_ns: int) -> None:
        """
        Drive the vessel by the elevation at ``where``: make its excitation filter there.

        With ``cause`` given, the simulator is also re-initialised from rest.
        """
        t0 = time.perf_counter()
        self.sim.set_sensor_position(where.x_m, where.y_m)
        self.predictor.rebuild()
        self.rebuild_timing.add(time.perf_counter() - t0)
        if cause:
            self._restart(t_ns, cause)
        if self.sim.excitation.n_lead * self.sim.dt > self.params["horizon"] + 60.0:
            self.log("warn", f"the wave sensor at ({where.x_m:g}, {where.y_m:g}) m is far downwave: the vessel's "
                             f"state is confirmed {self.sim.excitation.lead_time:.0f} s behind its samples")

    # -- restarts --------------------------------------------------------------------------------
    def _reinitialise(self, update: StreamUpdate) -> None:
        """
        After a gap or a re-acquisition: the vessel from rest at this sample, the matrices kept.

        Costs what a sample does (:meth:`..core.predictor.Predictor.reset`).  The
        motions are then a transient for about :attr:`settling_time_s`, and the
        bands wait for the AR forecast's first fit (half ``ar_window``).
        """
        self._restart(update.sample_ns, restart_cause(update, self.stream))

    def _restart(self, sample_ns: int, cause: str) -> None:
        """Restart the vessel from rest at the sample stamped ``sample_ns``, for ``cause`` (logged, on /diagnostics)."""
        self.reinitialisations += 1
        self.predictor.reset()
        self.motions.reset()
        self.motions.identification.clear()
        self.estimates.clear()
        self.correction.clear()
        self.ahead.clear()
        self._last_now = None
        self.prediction_cadence.reset()
        self.scene_cadence.reset()
        self.last_payload_path = None
        self._prediction_due = None
        self.transient_until_ns = sample_ns + int(self.settling_time_s * 1e9)
        self._event("warn", f"{cause}: the motions restart from rest and are a transient for "
                            f"{self.settling_time_s:.0f} s (until stamp {self.transient_until_ns * 1e-9:.3f} s)")

    def _event(self, level: str, text: str) -> None:
        """Say ``text`` on /diagnostics (``last_event``) and in the log at ``level``."""
        self.last_event = text
        self.log(level, text)

    # -- messages --------------------------------------------------------------------------------
    def _between_messages(self, sample_ns: int, early, wanted) -> list[Outgoing]:
        """Return the ``motions`` of a sample closing no grid point, at its stamp, from the latest step's nowcast."""
        wanted = wanted or every_topic
        if self._last_now is None or not wanted("motions", sample_ns):
            return []
        t_k, row = self._last_now
        if not np.all(np.isfinite(row[self.messages.topic_outputs["motions"]])):
            # the latest step summed other outputs only (motions had no taker then): its nowcast, in full
            row, _ = self.predictor.nowcast(self._forecast_after(t_k), with_std=False)
            self._last_now = (t_k, row)
        return self.messages.now_messages(t_k, row, early, lambda topic, stamp_ns: topic == "motions", sample_ns)

    def _sample_messages(self, t_ns: int, now: np.ndarray, confirmed: np.ndarray, keep=None,
                         sample_ns: int | None = None) -> list[Outgoing]:
        """Return a sample's messages: its outputs now and, once one exists, the confirmed step ``lead_time`` behind."""
        return (self.messages.now_messages(t_ns, now, wanted=keep, sample_ns=sample_ns)
                + self._confirmed_messages(t_ns, confirmed, keep))

    def _confirmed_messages(self, t_ns: int, confirmed: np.ndarray, wanted=None) -> list[Outgoing]:
        """Return the ``/confirmed`` messages of the step ``lead_time`` behind the sample at ``t_ns`` (none before)."""
        t_c = t_ns - self.predictor.n_lead * self.stream.dt_ns
        return self.messages.confirmed_messages(t_c, confirmed, wanted)

    def now_messages(self, t_ns: int, outputs: np.ndarray, early=None, wanted=None,
                     sample_ns: int | None = None) -> list[Outgoing]:
        """
        Return the per-step messages (CDR bytes) of one row of outputs (:mod:`..core.model` order) at ``t_ns``.

        ``early``, ``wanted``, ``sample_ns``: as in :meth:`.output_messages.OutputMessages.now_messages`.
        """
        return self.messages.now_messages(t_ns, outputs, early, wanted, sample_ns)

    def _prediction_messages(self, prediction, t_ns: int, bands_ready: bool) -> list[Outgoing]:
        """Return the trajectories of a prediction (if it has them) and its lift window; keep its path and window."""
        out = self.messages.trajectory_messages(t_ns, prediction) if prediction.mean is not None else []
        if prediction.mean is not None and self.has_crane:
            self.last_payload_path = self.messages.payload_path(t_ns, prediction, self.predictor.lift, self.sim.crane)
        window = prediction.lift_window
        if window is not None:
            self.last_lift_window = window
            out.append(("lift_window", self.messages.lift_window_cdr(t_ns, window, bands_ready)))
        return out

    def take_payload_path(self, path: PayloadPath | None) -> None:
        """Use a prediction's payload path made elsewhere (the prediction process's) in the next scenes."""
        if path is not None:
            self.last_payload_path = path

    def scene_cdr(self, t_ns: int, outputs: np.ndarray) -> bytes:
        """
        Return the ``scene`` MarkerArray (CDR bytes) at ``t_ns`` from a row of outputs now and the latest path.

        The row needs the rigid modes and the payload's position (the outputs
        ``messages.topic_outputs['scene']``); the path is that of the latest
        prediction taken before (:attr:`last_payload_path`).
        """
        return self.messages.scene_cdr(t_ns, outputs, self.sim.crane, self.last_payload_path)

    # -- hindcast --------------------------------------------------------------------------------
    def hindcast_sample(self, t_ns: int, z: float, frame: str, arrival_ns: int | None,
                        position: tuple[float, float]) -> bool:
        """
        Whether a sample of a record to hindcast is the reference sensor's.

        If so, the vessel's filter is then made for its position; the other sensors' are not used there.
        """
        route = self.routing.route(frame, position, t_ns, self.stream)
        if route == "aux":
            return False
        where = SensorPosition(*position)
        if route == "switch":
            self.stream = self.sensors.switch_to(frame, where, t_ns, self.stream)
        if route != "reference" or ((where.x_m, where.y_m) != self.sim.sensor_xy_m and not self.stream.started):
            self.sim.set_sensor_position(where.x_m, where.y_m)
        return True

    def hindcast(self, times_ns: np.ndarray, elevations: np.ndarray) -> np.ndarray:
        """
        Return the exact linear response (n_t, n_outputs) to a whole resampled record, from rest.

        The excitation at each step uses the elevation ahead of it too (the
        record is known), so this is the yardstick for the live predictions.
        """
        # the pipeline's own simulator: a whole-record run starts from rest and leaves its state as it
        # was, so a second Simulator (its excitation filter alone takes 0.3-0.5 s) is not needed
        return self.sim.simulate_elevation(np.asarray(elevations, dtype=float), fast=True)

    # -- diagnostics -----------------------------------------------------------------------------
    def statuses(self, now_ns: int, timings: bool = True) -> list:
        """Diagnostic statuses of the input and of the simulator (``timings``: with processing times)."""
        out = [cv.status(*self._input_status(now_ns)), cv.status(*self._simulator_status(timings))]
        motion = self._motion_status()
        return out + ([cv.status(*motion)] if motion is not None else [])

    def _motion_status(self) -> tuple[str, int, str, dict] | None:
        """Return the measured motions' status at the latest step's input time (None while none was heard)."""
        latest = self._latest_step
        return self.motions.status(None if latest is None else latest[1])

    def _input_status(self, now_ns: int) -> tuple[str, int, str, dict]:
        """Return the input's status (name, level, message, values) now (:func:`.pipeline_status.input_status`)."""
        return input_status(self.stream, self.forecast_rules, self.sensors, self.routing.slots, now_ns,
                            settling_time_s=self.settling_time_s, forecasts_received=self.forecasts_received,
                            transient_until_ns=self.transient_until_ns)

    def _simulator_status(self, timings: bool, point=None) -> tuple[str, int, str, dict]:
        """Return the simulator's status; ``point``: as it stood at that :class:`..core.predictor.StatePoint`."""
        timed = ((self.sample_timing, 1e6, "us"), (self.step_timing, 1e6, "us"),
                 (self.prediction_timing, 1e3, "ms"), (self.rebuild_timing, 1e3, "ms"), (self.adopt_timing, 1e6, "us"))
        return simulator_status(self.sim, self.predictor, self.predictor.point if point is None else point,
                                params=self.params, dof_names=self.dof_names, sections=self.sections,
                                sensor_slots=self.routing.slots, reinitialisations=self.reinitialisations,
                                source=self.db.source, last_event=self.last_event, timings=timed if timings else ())
