"""
The node's work, without the node: elevation messages in, output messages out.

The live node (:mod:`.ros_node`) and the replay both call this class, so a
replayed bag goes through exactly the conversions, checks, simulator and
predictor that run on the vessel.  Everything is driven by the stamps of the
input (not the wall clock): the same input gives the same output.

Per accepted sample, at the latest simulator step ``t_k`` it closes (the grid
of :mod:`..core.elevation_stream`; a 10 Hz probe with the 0.05 s step closes
two steps per sample, and the outputs go out once, at the sample's time):

- ``motions``: the modes now (the nowcast: prediction from the confirmed state
  over the excitation's lead time), position and velocity;
- ``motions/confirmed``, ``loads/confirmed``, ``payload/confirmed``: the exact
  response ``lead_time`` behind now, stamped with its own time (equal to a
  whole-record run on the same input);
- ``loads``, ``payload``, ``crane_tip_wrench``, ``vessel_pose``: the payload
  and the loads now, and the vessel's pose (for RViz, Foxglove);
- with a flexible hull's database, ``sectional_loads`` and
  ``sectional_loads/confirmed``: shears, torsional and bending moments at the
  sections (:mod:`..core.sectional_model`), now and ``lead_time`` behind.

Every ``1 / prediction_rate`` seconds of input time: ``prediction`` (modes
over the horizon: positions, velocities, accelerations), ``prediction/std``
(their standard deviations, same layout), ``prediction/loads`` and
``prediction/loads_std`` (payload and loads), ``prediction/sectional_loads``
and ``prediction/sectional_loads_std`` (with sections), and ``lift_window``.

Every ``1 / scene_rate`` seconds of input time: ``scene``, the operator's 3D
view (:mod:`..core.scene`): the vessel, crane, wire and payload now, and the
payload's path as the latest prediction made before now has it, coloured by
whether the lift limits hold.
The topics a vessel has are :attr:`VesselPipeline.output_topics`.

Measured motions (``measured_motions``, ``imu``; :mod:`.motion_inputs`) correct the
state the outputs come from (:mod:`..core.motion_filter`) and, once sure, the model
itself (:mod:`..core.model_identification`): in :meth:`VesselPipeline.on_motion` and
among the samples of :meth:`VesselPipeline.on_samples`, the same in both routes.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import numpy as np
from threadpoolctl import threadpool_limits

from ..core.database import HydroDatabase, load_database
from ..bag.errors import StampError
from ..core.elevation_stream import ElevationStream, StreamUpdate
from ..core.errors import FloatingBodyError
from ..core.input_checks import Rejection, StampRules, valid_stamp
from ..core.model import Crane, case_from_database, crane_matrices, crane_of
from ..core.motion_filter import MotionMeasurement
from ..core.predictor import LiftThresholds, PredictionInput, Predictor, lift_probability
from ..core.radiation.cache import fitted_radiation
from ..core.scene import PayloadPath, scene_geometry, scene_markers
from ..core.sectional_model import sectional_outputs
from ..core.simulator import Simulator
from ..core.wave_sensors import SensorPosition, WaveSensorSet
from . import conversions as cv
from .motion_inputs import MOTION_TOPICS, MotionInputs
from .parameters import SPEC_BY_NAME, ParameterError, check_value

INPUT_TOPICS = {
    "wave_elevation": "geometry_msgs/msg/PointStamped",
    "wave_forecast": "trajectory_msgs/msg/JointTrajectory",
    **MOTION_TOPICS,
}
#: An estimate of the model from the measured motions is fitted in a thread and taken this long after [s].
ESTIMATE_TAKE_S = 10.0
#: Run-time parameter changes, recorded by the node (the standard topic and type) so that a replay
#: of its bag applies them where they happened: :func:`parameter_changes`.
PARAMETER_EVENTS_TOPIC = "/parameter_events"
PARAMETER_EVENT_TYPE = "rcl_interfaces/msg/ParameterEvent"
OUTPUT_TOPICS = {
    "motions": "sensor_msgs/msg/JointState",
    "motions/confirmed": "sensor_msgs/msg/JointState",
    "loads/confirmed": "sensor_msgs/msg/JointState",
    "payload/confirmed": "sensor_msgs/msg/JointState",
    "loads": "sensor_msgs/msg/JointState",
    "payload": "sensor_msgs/msg/JointState",
    "crane_tip_wrench": "geometry_msgs/msg/WrenchStamped",
    "vessel_pose": "geometry_msgs/msg/PoseStamped",
    "prediction": "trajectory_msgs/msg/JointTrajectory",
    "prediction/std": "trajectory_msgs/msg/JointTrajectory",
    "prediction/loads": "trajectory_msgs/msg/JointTrajectory",
    "prediction/loads_std": "trajectory_msgs/msg/JointTrajectory",
    "lift_window": "diagnostic_msgs/msg/DiagnosticArray",
    "scene": "visualization_msgs/msg/MarkerArray",
}
SECTIONAL_TOPICS = {
    "sectional_loads": "sensor_msgs/msg/JointState",
    "sectional_loads/confirmed": "sensor_msgs/msg/JointState",
    "prediction/sectional_loads": "trajectory_msgs/msg/JointTrajectory",
    "prediction/sectional_loads_std": "trajectory_msgs/msg/JointTrajectory",
}
PREDICTION_TOPICS = ("prediction", "prediction/std", "prediction/loads", "prediction/loads_std",
                     "prediction/sectional_loads", "prediction/sectional_loads_std")
DIAGNOSTICS_TOPIC = "/diagnostics"

Outgoing = tuple[str, Any]          # (relative topic, message object or its CDR bytes)


@dataclass(frozen=True)
class SampleOutput:
    """What one sample of :meth:`VesselPipeline.on_samples` gives: its messages, and statuses if asked."""

    messages: list[Outgoing]
    statuses: list[tuple[str, int, str, dict]] | None = None
    now: np.ndarray | None = None          # the outputs at the sample's grid time (a sample that closes one)
    prediction: Any = None                 # the prediction made there (:class:`..core.predictor.Prediction`)


@dataclass(frozen=True)
class PredictionRequest:
    """A prediction due after a sample: the sample's time [ns], the predictor's state then, the forecast ahead."""

    t_ns: int
    state: PredictionInput
    forecast: np.ndarray | None
    model: tuple | None = None       # (version, estimate) the model ran with (:mod:`.motion_inputs`), None: none


@dataclass
class _Planned:
    """
    An accepted sample of a block: its (last) grid time, the index of that step, what is known ahead, its stamp.

    Its own stamp ``sample_ns`` is at or after ``t_ns``, before the next grid point.
    """

    t_ns: int
    step: int
    forecast: np.ndarray | None
    predict: bool = False
    sample_ns: int | None = None
    scene: bool = False


@dataclass
class _Between:
    """An accepted sample of a block that closes no grid point (its stamp falls before the next one)."""

    sample_ns: int


@dataclass
class _Measured:
    """A measured motion of a block, where it came among the samples."""

    measurement: MotionMeasurement


def _restarts(update: StreamUpdate) -> bool:
    """Whether an accepted sample restarts the vessel (after a gap, or a re-acquired stream)."""
    return update.restarted and (update.gap_s > 0 or update.reacquired)


def _every_topic(topic: str, stamp_ns: int) -> bool:
    """Return True, the default ``wanted``: every message has a taker."""
    return True


@dataclass
class _Ahead:
    """
    The next sample's nowcast summed ahead (prepare_next): ``a + b z`` at ``t_ns``.

    It is for the topics ``topics`` (None: all), whose outputs are ``outputs`` (None: all), if the
    predictor is then still ``predictor`` after ``count`` samples.
    """

    predictor: Predictor
    count: int
    t_ns: int
    topics: tuple[str, ...] | None
    outputs: np.ndarray | None
    a: np.ndarray
    b: np.ndarray


@dataclass
class Timing:
    """Recent processing times [s] of one kind of work."""

    name: str
    recent: deque

    @classmethod
    def new(cls, name: str, length: int = 2000) -> "Timing":
        return cls(name, deque(maxlen=length))

    def add(self, seconds: float) -> None:
        self.recent.append(seconds)

    def summary(self, scale: float, unit: str) -> dict[str, float]:
        if not self.recent:
            return {}
        a = np.fromiter(self.recent, float) * scale
        return {f"{self.name}_p50_{unit}": float(np.median(a)), f"{self.name}_p99_{unit}": float(np.quantile(a, 0.99)),
                f"{self.name}_max_{unit}": float(a.max())}


def resolve_database(path: str) -> str:
    """
    Return the database file of the ``database`` parameter.

    The parameter is empty, the bundled crane barge; a path to a file; or the name of a file in the
    package's ``config/`` directory (``elastic_barge.npz``).
    """
    from pathlib import Path

    from ..resources import bundled_database, share_directory
    if not path:
        return str(bundled_database())
    if not Path(path).exists() and Path(path).name == path:
        try:
            shared = share_directory() / "config" / path
        except FileNotFoundError:
            return path
        if shared.is_file():
            return str(shared)
    return path


def parameter_event(changes: dict[str, Any], stamp_ns: int, node: str):
    """Return a ``rcl_interfaces/msg/ParameterEvent`` saying that ``node`` changed ``changes`` at ``stamp_ns``."""
    from rclpy.parameter import Parameter

    from rcl_interfaces.msg import ParameterEvent
    return ParameterEvent(stamp=cv.to_time(stamp_ns), node=node,
                          changed_parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in changes.items()])


def parameter_changes(event, node_name: str) -> dict[str, Any]:
    """Return the node's parameters an event sets (new or changed), by name; empty if it is another node's."""
    import array

    from rclpy.parameter import Parameter

    if event.node.rstrip("/").split("/")[-1] != node_name:
        return {}
    out = {}
    for p in list(event.new_parameters) + list(event.changed_parameters):
        value = Parameter.from_parameter_msg(p).value          # a double array comes as array.array
        out[p.name] = list(value) if isinstance(value, array.array) else value
    return {k: v for k, v in out.items() if k in SPEC_BY_NAME}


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
        self.case = case_from_database(self.db)
        crane = self._crane_from(self.params)
        extra = self._extra_damping_from(self.params)
        keeping = self._per_mode(self.params, "station_keeping_stiffness")
        try:
            self.sections = sectional_outputs(self.db, params.get("sections"))
        except FloatingBodyError as exc:
            raise ParameterError(f"parameter 'sections': {exc}") from None
        self.sim = Simulator(self.db, self.radiation, dt=params["time_step"], heading_deg=params["heading_deg"],
                             extra_damping=extra, crane=crane, sections=self.sections, station_keeping=keeping)
        self.stream = self._sensor_stream(params["elevation_frame"])
        # the wave sensors: the reference drives the vessel (self.stream checks its samples), the others'
        # pasts feed the forecast
        self.sensors = WaveSensorSet(lambda name: self._sensor_stream(""),
                                     reference_name=params["wave_reference_sensor"],
                                     delay_s=params["wave_sensor_delay"],
                                     position_tolerance_m=params["wave_sensor_position_tolerance"],
                                     confirm=params["reacquire_samples"], gap_bridge_s=params["input_gap_bridge"])
        self._aux_names: list[str] = []          # the predictor's sensor slots, in order
        # the same rules for the forecasts' stamps (each forecast after the previous one)
        self.forecast_rules = StampRules("wave_forecast", stamp_tolerance_s=params["stamp_tolerance"],
                                         gap_bridge_s=params["input_gap_bridge"],
                                         reacquire_samples=params["reacquire_samples"])
        self.predictor = self._new_predictor()
        self.motions = MotionInputs(self.sim, self.case, self.params)
        self._latest_step: tuple[int, int] | None = None     # (count, grid time [ns]) of the latest step
        self._estimate_job = None        # a fit of the model running: (job, the step it is taken after, its owner)
        self._estimate_take_steps = max(1, int(round(ESTIMATE_TAKE_S / params["time_step"])))
        self._last_open: np.ndarray | None = None            # its open-loop outputs (before the motion filter)
        self.names = self.sim.output_names
        idx = {n: i for i, n in enumerate(self.names)}
        n = len(self.dof_names)
        self._q = np.arange(n)
        self._qd = np.arange(n, 2 * n)
        self._qdd = np.arange(2 * n, 3 * n)
        self.has_crane = all(name in idx for name in cv.LOAD_OUTPUTS + cv.PAYLOAD_OUTPUTS)
        self._loads = np.array([idx[k] for k in cv.LOAD_OUTPUTS]) if self.has_crane else np.zeros(0, int)
        self._payload = np.array([idx[k] for k in cv.PAYLOAD_OUTPUTS]) if self.has_crane else np.zeros(0, int)
        self.section_names = () if self.sections is None else self.sections.names
        self.has_sections = bool(self.section_names)
        self._sectional = np.array([idx[k] for k in self.section_names], dtype=int)
        # the outputs each per-sample topic reads (now_messages): a nowcast summed ahead for some topics
        # sums those outputs only
        # (the motions read the accelerations too: a sample between two steps is answered from them)
        self._topic_outputs = {"motions": np.concatenate([self._q, self._qd, self._qdd]), "loads": self._loads,
                               "payload": self._payload, "crane_tip_wrench": self._loads, "vessel_pose": self._q,
                               "sectional_loads": self._sectional,
                               "scene": np.concatenate([self._q[:6], self._payload])}
        # the lift rows of a prediction (wire angles, tension), for the scene's colours
        self._lift_cols = (np.array([idx[k] for k in ("wire_angle_x", "wire_angle_y", "wire_tension")])
                           if self.has_crane else np.zeros(0, int))
        self._forecast: tuple[np.ndarray, np.ndarray] | None = None
        self._next_nowcast: _Ahead | None = None      # prepare_next's
        self._next_prediction_ns: int | None = None
        self._next_scene_ns: int | None = None
        self._prediction_due: int | None = None
        self.step_timing = Timing.new("step")
        self.sample_timing = Timing.new("sample")
        self.prediction_timing = Timing.new("prediction")
        self.rebuild_timing = Timing.new("rebuild", 100)
        self._last_now: tuple[int, np.ndarray] | None = None    # the latest step's nowcast (time [ns], outputs)
        self.forecasts_received = 0
        self.reinitialisations = 0
        self.settling_time_s = self._settling_time()
        self.transient_until_ns: int | None = None
        self.last_event = ""
        self.last_lift_window = None
        self.last_payload_path: PayloadPath | None = None     # the latest prediction's, for the scene

    @property
    def output_topics(self) -> dict[str, str]:
        """The relative topics this vessel publishes and their types (the sectional ones with sections)."""
        return {**OUTPUT_TOPICS, **(SECTIONAL_TOPICS if self.has_sections else {})}

    @functools.cached_property
    def now_topics(self) -> tuple[str, ...]:
        """The topics of :meth:`now_messages` (what a hindcast writes), in its order."""
        return tuple(topic for topic, _ in self.now_messages(0, np.zeros(len(self.names))))

    # -- configuration ---------------------------------------------------------------------------
    def _sensor_stream(self, expected_frame: str) -> ElevationStream:
        """Return a new elevation stream with the input rules of the parameters (one per wave sensor)."""
        p = self.params
        return ElevationStream(p["time_step"], gap_bridge_s=p["input_gap_bridge"], max_elevation_m=p["max_elevation"],
                               expected_frame=expected_frame, stamp_tolerance_s=p["stamp_tolerance"],
                               reacquire_samples=p["reacquire_samples"])

    def _crane_from(self, params: dict[str, Any]) -> Crane | None:
        base = crane_of(self.db)
        if base is None:
            return None
        crane = Crane(base.payload_mass if params["payload_mass"] is None else params["payload_mass"],
                      base.wire_length if params["wire_length"] is None else params["wire_length"],
                      tuple(base.crane_tip if params["crane_tip"] is None else params["crane_tip"]))
        crane_matrices(self.db, crane)           # raises with the reason if this crane cannot be
        return crane

    def _extra_damping_from(self, params: dict[str, Any]) -> np.ndarray:
        return self._per_mode(params, "extra_damping")

    def _per_mode(self, params: dict[str, Any], name: str) -> np.ndarray:
        """Return a per-mode list parameter (``extra_damping``, ``station_keeping_stiffness``) as a vector."""
        values = params[name]
        if values is None:
            return np.zeros(len(self.dof_names))
        if len(values) != len(self.dof_names):
            raise ParameterError(f"parameter {name!r} has {len(values)} values; the database has "
                                 f"{len(self.dof_names)} modes ({', '.join(self.dof_names)}): give one per mode")
        return np.asarray(values, dtype=float)

    def _lift(self) -> LiftThresholds | None:
        p = self.params
        if crane_of(self.db) is None:
            return None
        return LiftThresholds(np.radians(p["lift_max_wire_angle_deg"]), p["lift_max_dynamic_tension"],
                              p["lift_min_duration"], p["lift_confidence"])

    def _new_predictor(self) -> Predictor:
        p = self.params
        return Predictor(self.sim, horizon_s=p["horizon"], ar_order=p["ar_order"], ar_step_s=p["ar_step"],
                         ar_window_s=p["ar_window"], refit_interval_s=p["ar_refit_interval"],
                         stride=p["prediction_stride"], lift=self._lift(),
                         forecast_method=p["wave_forecast_method"], aux_order=p["wave_sensor_order"])

    def set_parameters(self, changes: dict[str, Any]) -> None:
        """Apply run-time changes, all or none; raises :class:`ParameterError` saying why one is refused."""
        checked = {}
        for name, value in changes.items():
            spec = SPEC_BY_NAME.get(name)
            if spec is not None and spec.read_only:
                if check_value(name, value) == self.params.get(name):
                    continue
                raise ParameterError(f"parameter {name!r} is read-only while the node runs (it sizes the "
                                     "simulator or the recording): set it in the parameter file and restart")
            checked[name] = check_value(name, value)
        if not checked:
            return
        new = dict(self.params, **checked)
        crane_keys = {"payload_mass", "wire_length", "crane_tip"} & checked.keys()
        if crane_keys and crane_of(self.db) is None:
            raise ParameterError(f"this vessel ({self.db.source}) has no crane payload: "
                                 f"{', '.join(sorted(crane_keys))} cannot be set")
        try:
            crane = self._crane_from(new) if crane_keys else None
        except FloatingBodyError as exc:
            raise ParameterError(str(exc)) from None
        extra = self._extra_damping_from(new) if "extra_damping" in checked else None
        keeping = self._per_mode(new, "station_keeping_stiffness") if "station_keeping_stiffness" in checked else None
        t0 = time.perf_counter()
        self.params = new
        self._next_nowcast = None
        if crane is not None:
            self.sim.set_crane(crane)
        if extra is not None:
            self.sim.set_extra_damping(extra)
        if keeping is not None:
            self.sim.set_station_keeping(keeping)
        if extra is not None and self.motions.applied is not None:
            # the estimate's roll damping was relative to the damping given: the model is the database's again
            self.sim.set_corrections(1.0, 1.0)
            self.motions.applied = None
            self.motions.model_version += 1
        if "heading_deg" in checked:
            self.sim.set_heading(new["heading_deg"])
        if crane is not None or extra is not None or keeping is not None or "heading_deg" in checked:
            self.predictor.rebuild()
        self.motions.configure(new)             # the filter takes the new system there too
        if crane is not None or extra is not None or keeping is not None or "heading_deg" in checked:
            self.motions.renew_identification(new)
        if {"lift_max_wire_angle_deg", "lift_max_dynamic_tension", "lift_min_duration",
                "lift_confidence"} & checked.keys():
            self.predictor.lift = self._lift()
        rules = dict(gap_bridge_s=new["input_gap_bridge"], stamp_tolerance_s=new["stamp_tolerance"],
                     reacquire_samples=new["reacquire_samples"])
        for stream in [self.stream] + [aux.stream for aux in self.sensors.aux.values()]:
            stream.configure(max_elevation_m=new["max_elevation"], **rules)
        self.forecast_rules.configure(**rules)
        if crane is not None or extra is not None or keeping is not None:
            self.settling_time_s = self._settling_time()
        self.rebuild_timing.add(time.perf_counter() - t0)
        self.last_event = f"parameters set: {', '.join(sorted(checked))}"

    # -- input -----------------------------------------------------------------------------------
    @property
    def forecasts_rejected(self) -> int:
        """Forecasts refused so far, whatever the reason."""
        return sum(self.forecast_rules.stats.rejected.values())

    def on_forecast(self, msg, arrival_ns: int | None = None) -> None:
        """
        Keep a ``wave_forecast`` for the next steps (the rules of :mod:`..core.input_checks`).

        ``msg``: the message, or None if its bytes did not decode.  Raises
        ValueError saying what is wrong with a refused one (counted by reason).
        """
        self.forecasts_received += 1
        rules = self.forecast_rules

        def refused(reason: Rejection, detail: str) -> ValueError:
            rules.refuse(reason, f"wave_forecast: {detail}")
            return ValueError(rules.stats.last_detail)

        if msg is None:
            raise refused(Rejection.UNDECODABLE, "bytes that are not a JointTrajectory")
        stamp = msg.header.stamp
        if not valid_stamp(stamp.sec, stamp.nanosec):
            raise refused(Rejection.INVALID_STAMP, f"header.stamp sec = {stamp.sec}, nanosec = {stamp.nanosec}")
        try:
            times, values = cv.forecast_of(msg)
        except ValueError as exc:
            raise refused(Rejection.MALFORMED, str(exc)) from None
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            raise refused(Rejection.NOT_FINITE, f"point {bad[0]}: elevation is {values[bad[0]]}")
        if np.any(np.abs(values) > self.stream.max_elevation_m):
            raise refused(Rejection.OUT_OF_RANGE, f"elevation beyond max_elevation = {self.stream.max_elevation_m} m")
        issued_ns = cv.from_time(stamp)              # when the forecast was made (its points lie ahead)
        reason, _ = rules.check(issued_ns, arrival_ns)
        if reason is not None:
            raise ValueError(rules.stats.last_detail)
        rules.accept(issued_ns, arrival_ns)
        self._forecast = (times, values) if len(times) else None

    def _forecast_after(self, t_ns: int) -> np.ndarray | None:
        """
        Forecast elevation at ``t + j dt`` (j = 1, 2, ...) while the stored forecast covers it.

        The forecast's points after the last measured sample are joined to that
        sample and interpolated linearly onto the grid, as the measured
        samples are; a forecast that starts more than ``input_gap_bridge``
        after the last sample, or ends before the next step, is not used.
        """
        if self._forecast is None or self.stream.last_time_ns is None:
            return None
        times, values = self._forecast
        t_last, z_last = self.stream.last_time_ns, self.stream.last_elevation
        ahead = times > t_last
        if not np.any(ahead):
            return None
        times, values = times[ahead], values[ahead]
        dt = self.stream.dt_ns
        if times[0] - t_last > self.stream.gap_bridge_s * 1e9 or times[-1] < t_ns + dt:
            return None
        n = min(int((times[-1] - t_ns) // dt), self.predictor.m_total)
        grid = t_ns + dt * np.arange(1, n + 1, dtype=np.int64)
        knots_t = np.concatenate([[t_last], times]).astype(float)
        return np.interp(grid.astype(float), knots_t, np.concatenate([[z_last], values]))

    def decode_elevation(self, data: bytes, arrival_ns: int | None = None
                         ) -> tuple[int, float, str, float, float] | None:
        """
        Decode a ``wave_elevation`` message's CDR bytes: (stamp [ns], elevation [m], frame id, x [m], y [m]), or None.

        None: the bytes are refused (counted on the input by reason: not a
        PointStamped, a stamp no sensor sends, a non-finite position); the
        node and the replay decode with this, so both count alike.
        """
        try:
            t_ns, frame, x, y, z = cv.point_stamped_of_cdr(data)
        except StampError as exc:
            self.stream.refuse(Rejection.INVALID_STAMP, f"wave_elevation: {exc}", arrival_ns)
            return None
        except ValueError as exc:
            self.stream.refuse(Rejection.UNDECODABLE, f"wave_elevation: {exc}", arrival_ns)
            return None
        if not (math.isfinite(x) and math.isfinite(y)):
            self.stream.refuse(Rejection.NOT_FINITE, f"wave_elevation point x = {x}, y = {y}", arrival_ns)
            return None
        return t_ns, z, frame, x, y

    def on_elevation(self, msg, arrival_ns: int | None = None) -> list[Outgoing]:
        """One ``wave_elevation`` sample (a message, or its CDR bytes): the messages to publish (none if refused)."""
        if isinstance(msg, (bytes, bytearray, memoryview)):
            sample = self.decode_elevation(bytes(msg), arrival_ns)
            if sample is None:
                return []
            t_ns, z, frame, x, y = sample
        else:
            stamp = msg.header.stamp
            if not valid_stamp(stamp.sec, stamp.nanosec):
                self.stream.refuse(Rejection.INVALID_STAMP, f"wave_elevation header.stamp sec = {stamp.sec}, "
                                   f"nanosec = {stamp.nanosec}", arrival_ns)
                return []
            x, y = float(msg.point.x), float(msg.point.y)
            if not (math.isfinite(x) and math.isfinite(y)):
                self.stream.refuse(Rejection.NOT_FINITE, f"wave_elevation point x = {x}, y = {y}", arrival_ns)
                return []
            t_ns, z, frame = cv.elevation_of(msg)
        return self.on_sample(t_ns, z, frame, arrival_ns, position=(x, y))

    def on_sample(self, t_ns: int, z: float, frame: str = "", arrival_ns: int | None = None,
                  early: Callable[[str, Any], None] | None = None,
                  wanted: Callable[[str, int], bool] | None = None,
                  position: tuple[float, float] = (0.0, 0.0)) -> list[Outgoing]:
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
        """
        t_start = time.perf_counter()
        self._estimate_due()
        if not self._reference_sample(t_ns, z, frame, arrival_ns, position):
            return []
        update = self.stream.add(t_ns, z, frame, arrival_ns)
        if update.rejected is not None:
            return []
        if _restarts(update):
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
        ahead, self._next_nowcast = self._next_nowcast, None
        now = out = None
        later: tuple[str, ...] = ()                   # topics wanted now that the sum ahead left out
        scene_due = self._scene_now(t_now)            # and wanted: asked once the motions are out
        scene_row = None                              # the outputs the scene reads, once known
        wanted_scene = wanted or _every_topic
        if (ahead is not None and ahead.predictor is pred and ahead.count == pred.history.count
                and ahead.t_ns == t_now and len(update.elevations) == 1 and self._forecast is None):
            # made after the previous sample: the motions go out before the step is taken
            now = self._filtered(ahead.count + 1, t_now, ahead.a + ahead.b * update.elevations[0])
            summed = ahead.topics
            if summed is None:
                out = self.now_messages(t_now, now, early, wanted, sample_ns)
                scene_row = now
            else:
                now, some = np.full(len(self.names), np.nan), now     # the outputs summed, the others NaN
                now[ahead.outputs] = some
                wanted = wanted or _every_topic
                out = self.now_messages(t_now, now, early,
                                        lambda topic, stamp_ns: topic in summed and wanted(topic, stamp_ns),
                                        sample_ns)
                # asked after the motions are out: a subscriber that came since prepare_next
                later = tuple(t for t in self.now_topics if t not in summed and wanted(t, t_now))
                if "scene" in summed:
                    scene_row = now
            if scene_due and scene_row is None:
                scene_due = wanted_scene("scene", t_now)
        aux = self._aux_at(update.times_ns)
        count0 = pred.history.count
        for i, zk in enumerate(update.elevations):
            confirmed = pred.push(zk, None if aux is None else aux[i])
        self._keep_elevations(count0, update.elevations)
        t0 = time.perf_counter()
        if now is None or later or (scene_due and scene_row is None):
            full, _ = pred.nowcast(self._forecast_after(t_now), with_std=False)
            full = self._filtered(pred.history.count, t_now, full)
            if now is None:
                now = full
                out = self.now_messages(t_now, full, early, wanted, sample_ns)
                scene_due = scene_due and wanted_scene("scene", t_now)
            elif later:                                # in now_messages' order, motions (out already) first
                out += self.now_messages(t_now, full, None, lambda topic, stamp_ns: topic in later, sample_ns)
                out.sort(key=lambda message: self.now_topics.index(message[0]))
            if scene_row is None:
                scene_row = full
        self._last_now = (t_now, now)
        self._start_estimate(background=True)
        out += self._confirmed_messages(t_now, confirmed, wanted)
        if scene_due:
            out.append(("scene", self.scene_cdr(t_now, scene_row)))
        if self._prediction_now(t_now):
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
        pred = self.predictor
        self._next_nowcast = None
        t_last = self.stream.latest_grid_time_ns
        if self._forecast is None and t_last is not None:
            t_next = t_last + self.stream.dt_ns
            topics = outputs = None
            if wanted is not None and not self.motions.filter.active:     # the filter reads all outputs
                topics = tuple(t for t in self.now_topics if wanted(t, t_next))
                if self._scene_due_at(t_next) and wanted("scene", t_next):
                    topics += ("scene",)
                outputs = np.unique(np.concatenate([self._topic_outputs[t] for t in topics] + [np.zeros(0, int)]))
            ahead = pred.next_nowcast(outputs)
            if ahead is not None:
                self._next_nowcast = _Ahead(pred, pred.history.count, t_next, topics, outputs, *ahead)

    def _scene_due_at(self, t_ns: int) -> bool:
        """Whether a scene is due at the grid time ``t_ns`` (every 1 / scene_rate of input time), not counting it."""
        return self.params["scene_rate"] > 0 and (self._next_scene_ns is None or t_ns >= self._next_scene_ns)

    def _scene_now(self, t_now: int) -> bool:
        """Whether a scene is due at the grid time ``t_now``; if so, the next one is 1 / scene_rate later."""
        if not self._scene_due_at(t_now):
            return False
        self._next_scene_ns = t_now + int(round(1e9 / self.params["scene_rate"]))
        return True

    def _prediction_now(self, t_now: int) -> bool:
        """Whether a prediction is due at the grid time ``t_now`` (every 1 / prediction_rate of input time)."""
        rate = self.params["prediction_rate"]
        if rate > 0 and (self._next_prediction_ns is None or t_now >= self._next_prediction_ns):
            self._next_prediction_ns = t_now + int(round(1e9 / rate))
            return True
        return False

    def on_samples(self, samples, keep: Callable[[str, int], bool] | None = None,
                   trajectories: Callable[[int], bool] | None = None,
                   statuses_due: Callable[[int], bool] | None = None) -> Iterator[SampleOutput]:
        """
        Many samples (stamp [ns], elevation [m], frame id, arrival [ns]) at once, as a replay has them.

        Gives, for each sample in turn, what :meth:`on_sample` and then
        :meth:`take_prediction` give it, to round-off: the numerics of the
        block are done together (:meth:`..core.predictor.Predictor.advance`,
        ``nowcasts``, ``predictions``).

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
        etas: list[float] = []
        auxs: list[np.ndarray] = []
        plan: list[_Planned | None] = []
        inputs: dict[int, tuple] = {}               # plan index -> the input's status after that sample
        for sample in samples:
            if isinstance(sample, MotionMeasurement):
                plan.append(_Measured(sample))
                steps = self.predictor.history.count + len(etas)
                if self.motions.estimating and steps > 0:
                    self.motions.identification.start(steps)     # as the filter will when it takes it
                continue
            change = self._model_change_step()
            if change is not None and etas and self.predictor.history.count + len(etas) >= change:
                # the model may change before this sample's steps (an estimate from the measured motions,
                # taken before the first sample after the step `change`): the block ends here
                yield from self._run(etas, plan, keep, trajectories, inputs, auxs)
                etas, auxs, plan, inputs = [], [], [], {}
            t_ns, z, frame, arrival_ns = sample[:4]
            position = (float(sample[4]), float(sample[5])) if len(sample) > 4 else (0.0, 0.0)
            route = self._route(frame, position, t_ns)
            if route in ("switch", "moved"):
                yield from self._run(etas, plan, keep, trajectories, inputs, auxs)
                etas, auxs, plan, inputs = [], [], [], {}
            update = None
            if self._reference_sample(t_ns, z, frame, arrival_ns, position, route):
                update = self.stream.add(t_ns, z, frame, arrival_ns)
                if update.rejected is None and _restarts(update):
                    yield from self._run(etas, plan, keep, trajectories, inputs, auxs)
                    etas, auxs, plan, inputs = [], [], [], {}
                    self._reinitialise(update)
            entry = None
            if update is not None and update.rejected is None and update.times_ns:
                etas.extend(update.elevations)
                aux = self._aux_at(update.times_ns)
                auxs.extend(aux if aux is not None else [None] * len(update.times_ns))
                t_now = update.times_ns[-1]
                entry = _Planned(t_now, len(etas) - 1, self._forecast_after(t_now), self._prediction_now(t_now),
                                 update.sample_ns, self._scene_now(t_now))
            elif update is not None and update.rejected is None:
                entry = _Between(update.sample_ns)
            if statuses_due is not None and arrival_ns is not None and statuses_due(arrival_ns):
                inputs[len(plan)] = self._input_status(arrival_ns)
            plan.append(entry)
        yield from self._run(etas, plan, keep, trajectories, inputs, auxs)

    def _run(self, etas: list[float], plan: list, keep, trajectories, inputs: dict, auxs=None
             ) -> Iterator[SampleOutput]:
        """Run the numerics of one block of grid steps, then yield each sample's messages in turn."""
        if not plan:
            return
        self._estimate_due()
        t0 = time.perf_counter()
        live = [e for e in plan if isinstance(e, _Planned)]
        pred = self.predictor
        latest = pred.point                       # for statuses of samples before the block's first step
        aux = None
        if etas and self._aux_names:
            width = len(self._aux_names)
            aux = np.array([np.full(width, np.nan) if row is None else np.pad(row, (0, width - len(row)),
                                                                              constant_values=np.nan)
                            for row in auxs])
        count0 = pred.history.count
        confirmed, points = (pred.advance(np.asarray(etas, dtype=float), [e.step for e in live], aux) if etas
                             else (np.zeros((0, len(self.names))), []))
        self._keep_elevations(count0, etas)
        forecasts = [e.forecast for e in live]
        plain = all(f is None for f in forecasts)
        now, _ = pred.nowcasts(points, None if plain else forecasts) if live else (None, None)
        due = [j for j, e in enumerate(live) if e.predict]
        self._filter_block(plan, points, now, set(due))
        predictions = {}
        if due:
            flags = [True if trajectories is None else bool(trajectories(live[j].t_ns)) for j in due]
            made = pred.predictions([points[j] for j in due], None if plain else [forecasts[j] for j in due],
                                    trajectories=flags)
            predictions = dict(zip(due, made))
        if live:
            self.step_timing.add((time.perf_counter() - t0) / len(live))
        j = 0
        for i, entry in enumerate(plan):
            out: list[Outgoing] = []
            row = made = None
            if isinstance(entry, _Between):
                out = self._between_messages(entry.sample_ns, None, keep)
            elif isinstance(entry, _Planned):
                out = self._sample_messages(entry.t_ns, now[j], confirmed[entry.step], keep, entry.sample_ns)
                self._last_now = (entry.t_ns, now[j])
                if entry.scene and (keep is None or keep("scene", entry.t_ns)):
                    out.append(("scene", self.scene_cdr(entry.t_ns, now[j])))     # before this step's prediction
                if j in predictions:
                    out += self._prediction_messages(predictions[j], entry.t_ns, points[j].ar is not None)
                    made = predictions[j]
                row = now[j]
                latest = points[j]
                j += 1
            statuses = None
            if i in inputs:
                statuses = [inputs[i], self._simulator_status(False, latest)]
                motion = self._motion_status()
                if motion is not None:
                    statuses.append(motion)
            yield SampleOutput(out, statuses, row, made)

    def _filter_block(self, plan: list, points: list, now: np.ndarray | None, due: set) -> None:
        """
        Run the motion filter over a block in the order its samples and measurements came (as :meth:`on_sample`).

        The nowcasts ``now`` (open loop in, corrected out) and the points of the predictions due (``due``)
        and of the latest step take the filter's correction.
        """
        live = [e for e in plan if isinstance(e, _Planned)]
        if not live and not any(isinstance(e, _Measured) for e in plan):
            return
        filt = self.motions.filter
        fitting = self.motions.estimating and self.motions.identification.next_fit is not None
        if not filt.active and not fitting and not any(isinstance(e, _Measured) for e in plan):
            self._latest_step = (points[-1].count, live[-1].t_ns)
            self._last_open = now[-1].copy()
            filt.step_to(points[-1].count, now[-1])
            return
        j = 0
        with threadpool_limits(limits=1, user_api="blas"):    # small products, beside a fit's thread
            for entry in plan:
                if isinstance(entry, _Measured):
                    self._take_measurement(entry.measurement)
                elif isinstance(entry, _Planned):
                    now[j] = self._filtered(points[j].count, entry.t_ns, now[j])
                    self._start_estimate(background=False)
                    if filt.active and (j in due or j == len(live) - 1):
                        points[j] = dataclasses.replace(points[j], motion=filt.correction())
                    j += 1
        self._correct_predictor()

    def _filtered(self, count: int, t_ns: int, open_now: np.ndarray) -> np.ndarray:
        """Return the outputs of step ``count`` at ``t_ns`` corrected by the motion filter (open loop in)."""
        self._latest_step = (count, t_ns)
        self._last_open = np.array(open_now, dtype=float)
        filt = self.motions.filter
        if not filt.active:
            filt.step_to(count, self._last_open)
            out = open_now
        else:
            out = open_now + filt.step_to(count, self._last_open)
        return out

    def _start_estimate(self, background: bool) -> None:
        """
        Start the fit of the model's uncertain parameters if due at the latest step (its elevation kept).

        Taken before the first sample after ``take_at`` (:meth:`_estimate_due`).  The live route fits in a
        thread (the node's BLAS runs on one thread: :func:`.prediction_process.one_blas_thread`); the
        block route at once, within its one-thread section: the same numbers either way, and a replay
        does not depend on when a thread ran.
        """
        ident = self.motions.identification
        if not self.motions.estimating or self._estimate_job is not None or self._latest_step is None:
            return
        count = self._latest_step[0]
        if ident.due(count):
            self._estimate_job = (ident.start_fit(count, background), count + self._estimate_take_steps, ident)

    def _model_change_step(self) -> int | None:
        """Return the step after which the model may next change (an estimate taken), None if none is coming."""
        if self._estimate_job is not None:
            return self._estimate_job[1]
        next_fit = self.motions.identification.next_fit
        return None if next_fit is None or not self.motions.estimating else next_fit + self._estimate_take_steps

    def _keep_elevations(self, count0: int, etas) -> None:
        """Give the model's estimates the elevations of the steps after ``count0``."""
        if self.motions.estimating:
            add = self.motions.identification.add_elevation
            for i, z in enumerate(etas):
                add(count0 + 1 + i, z)

    def _estimate_due(self) -> None:
        """
        Take the fit of the model's uncertain parameters once due; run the model with its estimate if sure.

        Called before a step (of a sample, or of a block): a fit started at step ``n`` (of the samples up
        to ``n``) is taken after step ``n + ESTIMATE_TAKE_S / dt`` and changes the model from the next on,
        the same in both routes whatever the thread's speed.
        """
        job = self._estimate_job
        if job is None or self.predictor.history.count < job[1]:
            return
        self._estimate_job = None
        fit_job, _, ident = job
        if ident is not self.motions.identification:
            return                               # started anew meanwhile (a new heading, damping, crane)
        estimate = ident.take(fit_job)
        if estimate is None or not self.motions.worth_applying(estimate):
            return
        self._apply_estimate(estimate, self.motions.model_version + 1)
        self.last_event = (f"model estimated from the measured motions: roll damping "
                           f"x{estimate.roll_damping_factor:.3g}, roll restoring "
                           f"x{estimate.roll_restoring_factor:.3g}, wave loads x{estimate.wave_load_factor:.3g}")
        self.log("info", self.last_event)

    def _apply_estimate(self, estimate, version: int) -> None:
        """Run the model with an estimate (:meth:`..core.simulator.Simulator.set_corrections`); the state is kept."""
        extra = self._extra_damping_from(self.params).copy()
        extra[self.db.index("roll")] = estimate.extra_roll_damping
        self.sim.set_extra_damping(extra)
        self.sim.set_corrections(estimate.roll_restoring_factor, estimate.wave_load_factor)
        self.predictor.rebuild()
        self.motions.applied = estimate
        self.motions.model_version = version
        self.motions.rebuild()
        self.motions.filter.reset()           # its correction was of the previous model's open loop
        self._next_nowcast = None
        self.settling_time_s = self._settling_time()

    def _take_measurement(self, measurement: MotionMeasurement) -> None:
        """Give a measured motion to the filter at the step of its stamp ."""
        filt = self.motions.filter
        was_active = filt.active
        self.motions.measure(measurement, self._latest_step, self.stream.dt_ns, self._last_open)
        if filt.active and not was_active:
            self._next_nowcast = None         # summed ahead for some outputs only: the filter reads them all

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
        return PredictionRequest(t_ns, self.predictor.prediction_input(), self._forecast_after(t_ns), model)

    def _correct_predictor(self) -> None:
        """Give the predictor's latest step the motion filter's correction (before a prediction from it)."""
        if self.motions.filter.active:
            self.predictor.correct(self.motions.filter.correction())

    def predict_request(self, request: PredictionRequest) -> list[Outgoing]:
        """Return the messages of a :meth:`prediction_request` (made here, or by another pipeline)."""
        if request.model is not None and request.model[0] != self.motions.model_version:
            self._apply_estimate(request.model[1], request.model[0])    # the model the request was made on
        return self._predict(self.predictor.standing_at(request.state), request.t_ns, request.forecast)

    def take_prediction(self) -> list[Outgoing]:
        """
        Return the prediction messages due after the last sample (none if none is due), computed now.

        Kept apart from :meth:`on_elevation` so that the node publishes the
        motions of a sample before it spends milliseconds on the horizon.
        """
        job = self.prediction_job()
        return [] if job is None else job()

    def process(self, msg, arrival_ns: int | None = None) -> list[Outgoing]:
        """:meth:`on_elevation` then :meth:`take_prediction`: every message one sample gives, in order."""
        return self.on_elevation(msg, arrival_ns) + self.take_prediction()

    # -- wave sensors ---------------------------------------------------------------------------
    def _route(self, frame: str, position: tuple[float, float], t_ns: int):
        """
        Return what a sample of sensor ``frame`` is (:meth:`..core.wave_sensors.WaveSensorSet.route`).

        A sample in a frame the parameters refuse goes to the reference's stream (which counts it refused).
        """
        expected = self.params["elevation_frame"]
        if expected and frame != expected:
            return "reference"
        dropped = self.sensors.expire(t_ns)
        for _ in range(dropped):
            self.stream.refuse(Rejection.UNCONFIRMED_SENSOR, "wave_elevation: a frame id heard fewer than "
                               f"reacquire_samples = {self.sensors.confirm} times in order (not a sensor)")
        return self.sensors.route(frame, SensorPosition(*position), t_ns, self.stream.last_time_ns)

    def _reference_sample(self, t_ns: int, z: float, frame: str, arrival_ns: int | None,
                          position: tuple[float, float], route=None) -> bool:
        """
        Route a sample: True if it is the reference's (the vessel steps on it).

        An auxiliary sensor's is kept for the forecast, a new reference (a switch, a move) re-made first;
        a refused one counted on its sensor's input.
        """
        if route is None:
            route = self._route(frame, position, t_ns)
        where = SensorPosition(*position)
        if isinstance(route, Rejection):
            aux = self.sensors.aux.get(frame)
            stream = aux.stream if aux is not None else self.stream
            stream.refuse(route, f"wave_elevation from '{frame}' at ({where.x_m:g}, {where.y_m:g}) m: "
                                 + ("a position no sensor has" if route is Rejection.OUT_OF_RANGE else
                                    f"moved without {self.sensors.confirm} samples there"), arrival_ns)
            return False
        if route == "held":
            return False
        if route == "aux":
            new, _ = self.sensors.take_aux(frame, where, t_ns, z, arrival_ns)
            if new:
                self._forecast_from(frame)
            return False
        if route == "switch":
            old = self.sensors.reference
            silent = self.stream.last_time_ns is not None and t_ns - self.stream.last_time_ns > \
                self.stream.gap_bridge_s * 1e9
            self.stream = self.sensors.switch_to(frame, where, t_ns, self.stream)
            self._forecast_from(old)
            why = (f"'{old}' silent" if silent else "the one named by wave_reference_sensor"
                   if self.params["wave_reference_sensor"] else "nearer the origin than the first one heard")
            self._drive_from(where, f"wave sensor '{frame}' at ({where.x_m:g}, {where.y_m:g}) m drives the vessel "
                                    f"({why})", t_ns)
        elif route == "moved":
            self._drive_from(where, f"wave sensor '{frame}' moved to ({where.x_m:g}, {where.y_m:g}) m (beyond "
                                    f"wave_sensor_position_tolerance = {self.sensors.position_tolerance_m:g} m)",
                             t_ns)
        elif (where.x_m, where.y_m) != self.sim.sensor_xy_m and not self.stream.started:
            self._drive_from(where, "", t_ns)          # the first sample: its sensor's filter
        return True

    def _forecast_from(self, name: str) -> None:
        """Give the sensor ``name`` a slot among the forecast's regressors (if the forecast takes other sensors)."""
        if (name not in self._aux_names and self.params["wave_sensor_order"] > 0
                and self.params["wave_forecast_method"] == "direct"):
            self._aux_names.append(name)
            self.predictor.add_sensor(name)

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

    def _aux_at(self, times_ns) -> np.ndarray | None:
        """Return the other sensors' elevations at the reference's grid times (n, n_slots), None if there are none."""
        if not self._aux_names or not len(times_ns):
            return None
        return self.sensors.aux_at(self._aux_names, times_ns)

    def _reinitialise(self, update: StreamUpdate) -> None:
        """
        After a gap or a re-acquisition: the vessel from rest at this sample, the matrices kept.

        Costs what a sample does (:meth:`..core.predictor.Predictor.reset`).  The
        motions are then a transient for about :attr:`settling_time_s`, and the
        bands wait for the AR forecast's first fit (half ``ar_window``).
        """
        if update.reacquired:
            cause = (f"re-acquired wave_elevation at stamp {update.sample_ns * 1e-9:.3f} s after "
                     f"{self.stream.rules.reacquire_samples} consistent samples behind the stream (a sensor "
                     "clock reset)")
        else:
            cause = (f"re-initialised after a {update.gap_s:.3g} s gap in wave_elevation (longer than "
                     f"input_gap_bridge = {self.stream.gap_bridge_s} s)")
        self._restart(update.sample_ns, cause)

    def _restart(self, sample_ns: int, cause: str) -> None:
        """Restart the vessel from rest at the sample stamped ``sample_ns``, for ``cause`` (logged, on /diagnostics)."""
        self.reinitialisations += 1
        self.predictor.reset()
        self.motions.reset()
        self.motions.identification.clear()
        self._estimate_job = None
        self._latest_step = None
        self._last_open = None
        self._next_nowcast = None
        self._last_now = None
        self._next_prediction_ns = None
        self._next_scene_ns = None
        self.last_payload_path = None
        self._prediction_due = None
        self.transient_until_ns = sample_ns + int(self.settling_time_s * 1e9)
        self.last_event = (f"{cause}: the motions restart from rest and are a transient for "
                           f"{self.settling_time_s:.0f} s (until stamp {self.transient_until_ns * 1e-9:.3f} s)")
        self.log("warn", self.last_event)

    def _settling_time(self) -> float:
        """
        Time [s] for the slowest decaying free motion of the discrete system to fall to 1 %.

        That is how long the motions after a restart from rest are a transient.

        Modes without restoring (surge, sway, yaw of a free vessel: poles at 1,
        decay rates under 1e-6 1/s) drift rather than decay: an offset, not a
        transient, and not counted.
        """
        radii = np.abs(np.linalg.eigvals(self.sim.system.phi))
        rates = -np.log(np.clip(radii, 1e-300, None)) / self.sim.dt     # decay rates [1/s]
        decaying = rates[rates > 1e-6]
        return float(np.log(100.0) / decaying.min()) if len(decaying) else 0.0

    def _motions_at(self, outputs: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Positions and velocities ``tau_s`` after the step of ``outputs``, from its velocities and accelerations.

        A second-order Taylor step: under 1e-4 of the amplitude at 0.05 s for 6 s waves.
        """
        q, qd, qdd = outputs[self._q], outputs[self._qd], outputs[self._qdd]
        return q + tau_s * qd + (0.5 * tau_s * tau_s) * qdd, qd + tau_s * qdd

    def _between_messages(self, sample_ns: int, early, wanted) -> list[Outgoing]:
        """Return the ``motions`` of a sample closing no grid point, at its stamp, from the latest step's nowcast."""
        wanted = wanted or _every_topic
        if self._last_now is None or not wanted("motions", sample_ns):
            return []
        t_k, row = self._last_now
        if not np.all(np.isfinite(row[self._topic_outputs["motions"]])):
            # the latest step summed other outputs only (motions had no taker then): its nowcast, in full
            row, _ = self.predictor.nowcast(self._forecast_after(t_k), with_std=False)
            self._last_now = (t_k, row)
        return self.now_messages(t_k, row, early, lambda topic, stamp_ns: topic == "motions", sample_ns)

    # -- messages --------------------------------------------------------------------------------
    def _sample_messages(self, t_ns: int, now: np.ndarray, confirmed: np.ndarray, keep=None,
                         sample_ns: int | None = None) -> list[Outgoing]:
        """Return a sample's messages: its outputs now and, once one exists, the confirmed step ``lead_time`` behind."""
        return (self.now_messages(t_ns, now, wanted=keep, sample_ns=sample_ns)
                + self._confirmed_messages(t_ns, confirmed, keep))

    def _confirmed_messages(self, t_ns: int, confirmed: np.ndarray, wanted=None) -> list[Outgoing]:
        """
        Return the ``/confirmed`` messages of the step ``lead_time`` behind the sample at ``t_ns`` (none before one).

        ``wanted(topic, stamp_ns)``: as in :meth:`now_messages`.
        """
        if not np.all(np.isfinite(confirmed)):
            return []
        t_c = t_ns - self.predictor.n_lead * self.stream.dt_ns
        body = self.params["body_frame"]
        wanted = wanted or _every_topic
        out: list[Outgoing] = []
        if wanted("motions/confirmed", t_c):
            out.append(("motions/confirmed", cv.joint_state_cdr(t_c, body, self.dof_names, confirmed[self._q],
                                                                confirmed[self._qd])))
        if self.has_crane:
            if wanted("loads/confirmed", t_c):
                out.append(("loads/confirmed", cv.joint_state_cdr(t_c, body, cv.LOAD_OUTPUTS,
                                                                  effort=confirmed[self._loads])))
            if wanted("payload/confirmed", t_c):
                out.append(("payload/confirmed", cv.joint_state_cdr(t_c, self.params["earth_frame"],
                                                                    cv.PAYLOAD_OUTPUTS,
                                                                    position=confirmed[self._payload])))
        if self.has_sections and wanted("sectional_loads/confirmed", t_c):
            out.append(("sectional_loads/confirmed", cv.joint_state_cdr(t_c, body, self.section_names,
                                                                        effort=confirmed[self._sectional])))
        return out

    def now_messages(self, t_ns: int, outputs: np.ndarray, early=None, wanted=None,
                     sample_ns: int | None = None) -> list[Outgoing]:
        """
        Return the per-step messages (CDR bytes) of one row of outputs (:mod:`..core.model` order) at ``t_ns``.

        ``early(topic, msg)`` is given ``motions`` as soon as it is built.
        ``wanted(topic, stamp_ns)`` False: that topic's message has no taker
        (no subscriber, and the bag would not keep it), so it is not built;
        None: all are.  ``sample_ns``: the stamp of the sample that closed the
        step (at or after ``t_ns``, before the next step); ``motions`` is
        stamped with it and carried there from the step (:meth:`_motions_at`),
        the others stay at the step.
        """
        p = self.params
        body, earth = p["body_frame"], p["earth_frame"]
        wanted = wanted or _every_topic
        out: list[Outgoing] = []
        t_motions = t_ns if sample_ns is None else sample_ns
        if wanted("motions", t_motions):
            if t_motions == t_ns:
                q, qd = outputs[self._q], outputs[self._qd]
            else:
                q, qd = self._motions_at(outputs, (t_motions - t_ns) * 1e-9)
            motions = cv.joint_state_cdr(t_motions, body, self.dof_names, q, qd)
            if early is not None:
                early("motions", motions)
            out.append(("motions", motions))
        if self.has_crane:
            loads = outputs[self._loads]
            if wanted("loads", t_ns):
                out.append(("loads", cv.joint_state_cdr(t_ns, body, cv.LOAD_OUTPUTS, effort=loads)))
            if wanted("payload", t_ns):
                out.append(("payload", cv.joint_state_cdr(t_ns, earth, cv.PAYLOAD_OUTPUTS,
                                                          position=outputs[self._payload])))
            if wanted("crane_tip_wrench", t_ns):
                out.append(("crane_tip_wrench", cv.wrench_cdr(t_ns, p["crane_tip_frame"], loads[1:4])))
        if wanted("vessel_pose", t_ns):
            out.append(("vessel_pose", cv.vessel_pose_cdr(t_ns, earth, outputs[self._q][:6],
                                                          self.case.centre_of_gravity)))
        if self.has_sections and wanted("sectional_loads", t_ns):
            out.append(("sectional_loads", cv.joint_state_cdr(t_ns, body, self.section_names,
                                                              effort=outputs[self._sectional])))
        return out

    def hindcast_sample(self, t_ns: int, z: float, frame: str, arrival_ns: int | None,
                        position: tuple[float, float]) -> bool:
        """
        Whether a sample of a record to hindcast is the reference sensor's.

        If so, the vessel's filter is then made for its position; the other sensors' are not used there.
        """
        route = self._route(frame, position, t_ns)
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

    def _predict(self, predictor: Predictor, t_ns: int, forecast: np.ndarray | None) -> list[Outgoing]:
        t0 = time.perf_counter()
        prediction = predictor.predictions([predictor.point], [forecast])[0]
        out = self._prediction_messages(prediction, t_ns, predictor.ready)
        self.prediction_timing.add(time.perf_counter() - t0)
        return out

    def _prediction_messages(self, prediction, t_ns: int, bands_ready: bool) -> list[Outgoing]:
        """Return the trajectories of a prediction (if it has them) and its lift window."""
        out = self._trajectory_messages(t_ns, prediction) if prediction.mean is not None else []
        if prediction.mean is not None and self.has_crane:
            self.last_payload_path = self._payload_path(t_ns, prediction)
        window = prediction.lift_window
        if window is not None:
            self.last_lift_window = window
            values = {"found": window.found, "start_s": window.start, "end_s": window.end,
                      "confidence": window.confidence, "open_ended": window.open_ended,
                      "bands_ready": bands_ready}
            if window.found:
                level, message = 0, (f"lift window in {window.start:.1f} s for "
                                     f"{window.end - window.start:.1f} s{'+' if window.open_ended else ''}")
            else:
                level, message = 1, f"no lift window within {self.params['horizon']:.0f} s"
            out.append(("lift_window", cv.diagnostic_array_cdr(
                t_ns, [("floating_body: lift window", level, message, values)])))
        return out

    def _payload_path(self, t_ns: int, prediction) -> PayloadPath:
        """Return a prediction's payload path for the scene: positions, their std, where the lift limits hold."""
        xyz = self._payload[:3]
        holds = np.zeros(len(prediction.time_offsets), dtype=bool)
        lift = self.predictor.lift
        if lift is not None:
            cols = self._lift_cols
            probability = lift_probability(prediction.mean[:, cols], prediction.std[:, cols], lift,
                                           self.sim.crane.payload_mass * self.db.g)
            holds = probability >= lift.confidence
        return PayloadPath(t_ns, np.asarray(prediction.time_offsets), prediction.mean[:, xyz],
                           prediction.std[:, xyz], holds)

    def take_payload_path(self, path: PayloadPath | None) -> None:
        """Use a prediction's payload path made elsewhere (the prediction process's) in the next scenes."""
        if path is not None:
            self.last_payload_path = path

    def scene_cdr(self, t_ns: int, outputs: np.ndarray) -> bytes:
        """
        Return the ``scene`` MarkerArray (CDR bytes) at ``t_ns`` from a row of outputs now and the latest path.

        The row needs the rigid modes and the payload's position (the outputs
        ``_topic_outputs['scene']``); the path is that of the latest
        prediction taken before (:attr:`last_payload_path`).
        """
        crane = self.sim.crane
        geometry = scene_geometry(self.case, None if crane is None or not self.has_crane else crane.crane_tip)
        payload = outputs[self._payload[:3]] if self.has_crane else None
        markers = scene_markers(geometry, outputs[self._q[:6]], payload, self.last_payload_path)
        return cv.marker_array_cdr(t_ns, self.params["earth_frame"], markers)

    def _trajectory_messages(self, t_ns: int, prediction) -> list[Outgoing]:
        """Return the four trajectories of a prediction, as CDR bytes built directly (objects of 101 points cost ms)."""
        mean, std, offsets = prediction.mean, prediction.std, prediction.time_offsets
        body = self.params["body_frame"]
        q, qd, qdd = self._q, self._qd, self._qdd
        out: list[Outgoing] = [
            ("prediction", cv.trajectory_cdr(t_ns, body, self.dof_names, offsets, mean[:, q], mean[:, qd],
                                             mean[:, qdd])),
            ("prediction/std", cv.trajectory_cdr(t_ns, body, self.dof_names, offsets, std[:, q], std[:, qd],
                                                 std[:, qdd])),
        ]
        if self.has_crane:
            cols = np.concatenate([self._loads, self._payload])
            names = cv.LOAD_OUTPUTS + cv.PAYLOAD_OUTPUTS
            out.append(("prediction/loads", cv.trajectory_cdr(t_ns, body, names, offsets, mean[:, cols])))
            out.append(("prediction/loads_std", cv.trajectory_cdr(t_ns, body, names, offsets, std[:, cols])))
        if self.has_sections:
            cols, names = self._sectional, self.section_names
            out.append(("prediction/sectional_loads", cv.trajectory_cdr(t_ns, body, names, offsets, mean[:, cols])))
            out.append(("prediction/sectional_loads_std", cv.trajectory_cdr(t_ns, body, names, offsets,
                                                                            std[:, cols])))
        return out

    # -- diagnostics -----------------------------------------------------------------------------
    def statuses(self, now_ns: int, timings: bool = True) -> list:
        """Diagnostic statuses of the input and of the simulator (``timings``: with processing times)."""
        out = [cv.status(*self._input_status(now_ns)), cv.status(*self._simulator_status(timings))]
        motion = self._motion_status()
        return out + ([cv.status(*motion)] if motion is not None else [])

    def _motion_status(self) -> tuple[str, int, str, dict] | None:
        """Return the measured motions' status at the latest step's input time (None while none was heard)."""
        return self.motions.status(None if self._latest_step is None else self._latest_step[1])

    def _input_status(self, now_ns: int) -> tuple[str, int, str, dict]:
        """Return the input's status (name, level, message, values) now."""
        st = self.stream.stats
        rejected = sum(st.rejected.values())
        values: dict[str, Any] = {"accepted": st.accepted, "rejected": rejected}
        values.update({f"rejected_{k}": v for k, v in sorted(st.rejected.items())})
        last = self.stream.last_time_ns
        fst = self.forecast_rules.stats
        values.update({"gaps_reinitialised": st.gaps, "holes_bridged": st.bridged, "reacquired": st.reacquired,
                       "longest_gap_s": st.longest_gap_s, "last_gap_s": st.last_gap_s,
                       "input_rate_hz": self.stream.arrival_rate_hz(now_ns),
                       "typical_interval_s": self.stream.typical_interval_s(),
                       "last_stamp_s": float("nan") if last is None else last * 1e-9,
                       "stamp_tolerance_s": self.stream.rules.stamp_tolerance_s,
                       "settling_time_s": self.settling_time_s,
                       "forecasts_received": self.forecasts_received, "forecasts_rejected": self.forecasts_rejected})
        values.update({f"forecasts_rejected_{k}": v for k, v in sorted(fst.rejected.items())})
        if st.last_rejection:
            values["last_rejection"] = st.last_rejection
            values["last_rejection_detail"] = st.last_detail
        quiet = self._sensor_values(values, last)
        transient = self.transient_until_ns is not None and last is not None and last < self.transient_until_ns
        if transient:
            values["transient_until_s"] = self.transient_until_ns * 1e-9
            values["transient_remaining_s"] = (self.transient_until_ns - last) * 1e-9
        if not self.stream.started:
            message = "waiting for wave_elevation"
            if rejected:
                message += f": {rejected} messages refused, the last {st.last_rejection} ({st.last_detail})"
            return "floating_body: input", 1, message, values
        if transient:
            return ("floating_body: input", 1,
                    f"motions a transient after a restart for {(self.transient_until_ns - last) * 1e-9:.0f} s more "
                    f"({st.gaps} gaps, {st.reacquired} re-acquisitions, {rejected} samples refused)", values)
        if quiet:
            return ("floating_body: input", 1,
                    f"wave sensor{'s' if len(quiet) > 1 else ''} {', '.join(repr(q) for q in quiet)} silent or "
                    "refused: the forecast goes on without", values)
        if rejected or st.gaps or st.reacquired:
            return ("floating_body: input", 1,
                    f"{rejected} samples refused, {st.gaps} gaps, {st.reacquired} re-acquisitions, "
                    f"{st.bridged} holes bridged", values)
        return "floating_body: input", 0, "ok", values

    def _sensor_values(self, values: dict, last_ns: int | None) -> list[str]:
        """
        Put the wave sensors' diagnostic values into ``values``; return the names of the silent ones.

        Those are the sensors besides the reference that have been silent (or refused) for longer than
        their delay and a bridged gap.
        """
        sensors = self.sensors
        if sensors.reference is None:
            return []
        ref = sensors.reference_position
        values.update({"reference_sensor": sensors.reference, "reference_position_m": f"{ref.x_m:g} {ref.y_m:g}",
                       "reference_moves": sensors.reference_moves, "sensors": 1 + len(sensors.aux)})
        quiet = []
        allowed_ns = (sensors.delay_s + self.stream.gap_bridge_s) * 1e9
        for name, aux in sensors.aux.items():
            key = f"sensor_{name or 'unnamed'}"
            st = aux.stream.stats
            silent = last_ns is not None and (aux.last_time_ns is None or last_ns - aux.last_time_ns > allowed_ns)
            if silent:
                quiet.append(name)
            values.update({f"{key}_position_m": f"{aux.position.x_m:g} {aux.position.y_m:g}",
                           f"{key}_accepted": st.accepted, f"{key}_rejected": sum(st.rejected.values()),
                           f"{key}_moves": aux.moves, f"{key}_used": name in self._aux_names,
                           f"{key}_state": "silent" if silent else "ok"})
            if st.last_rejection:
                values[f"{key}_last_rejection"] = st.last_rejection
        return quiet

    def _simulator_status(self, timings: bool, point=None) -> tuple[str, int, str, dict]:
        """Return the simulator's status; ``point``: as it stood at that :class:`..core.predictor.StatePoint`."""
        sim = self.sim
        point = self.predictor.point if point is None else point
        ready = point.ar is not None
        values = {"modes": " ".join(self.dof_names), "states": sim.model.n_states, "time_step_s": sim.dt,
                  "sections_m": " ".join(f"{x:g}" for x in ([] if self.sections is None else self.sections.x)),
                  "lead_time_s": self.predictor.n_lead * sim.dt, "heading_deg": sim.heading_deg,
                  "horizon_s": self.params["horizon"], "ar_ready": ready,
                  "ar_refits": point.refits, "forecast_method": self.params["wave_forecast_method"],
                  "forecast_order": 0 if point.ar is None else point.ar.fit.order_used,
                  "forecast_sensors": " ".join(self._aux_names[slot] or "unnamed"
                                               for slot in getattr(getattr(point.ar, "fit", None), "aux", ())),
                  "reinitialisations": self.reinitialisations,
                  "database": self.db.source}
        if timings:
            values.update(self.sample_timing.summary(1e6, "us"))
            values.update(self.step_timing.summary(1e6, "us"))
            values.update(self.prediction_timing.summary(1e3, "ms"))
            values.update(self.rebuild_timing.summary(1e3, "ms"))
        if self.last_event:
            values["last_event"] = self.last_event
        if self.sim.crane is not None:
            c = self.sim.crane
            values.update({"payload_mass_kg": c.payload_mass, "wire_length_m": c.wire_length,
                           "crane_tip_m": " ".join(f"{v:g}" for v in c.crane_tip)})
        if not ready:
            return "floating_body: simulator", 1, "wave forecast warming up: bands not available yet", values
        return "floating_body: simulator", 0, "running", values
