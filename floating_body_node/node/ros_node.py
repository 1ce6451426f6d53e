"""
The ``floating_body`` ROS 2 node: wave elevation in, motions, loads and predictions out, recorded.

``ros2 run floating_body_node floating_body_node --ros-args --params-file config/params.yaml``
(or ``.venv/bin/floating_body_node ...``).  The work is :class:`.pipeline.VesselPipeline`;
this module wires it to topics, parameters, /diagnostics, the recorder
(:mod:`.recorder_process`) and the process that makes the predictions
(:mod:`.prediction_process`).

Subscriptions take raw CDR bytes (``raw=True``): the recorder stores exactly
what arrived, and the node deserializes it once.  The input QoS is best
effort, which matches both sensor-data (best-effort) and reliable publishers.
"""

from __future__ import annotations

import functools
import gc
import signal
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_system_default)
from rclpy.serialization import deserialize_message

from ..core.errors import FloatingBodyError
from . import conversions as cv
from .motion_inputs import MOTION_TOPICS
from .parameter_changes import PendingChanges
from .parameters import NODE_NAME, SPECS, ParameterSpec, check_value
from .pipeline import VesselPipeline
from .pipeline_status import Timing
from .recorder import Recorder, default_bag_path, record_periods
from .prediction_process import PredictionProcess, one_blas_thread
from .recorder_process import RecorderProcess
from .topics import (DIAGNOSTICS_TOPIC, INPUT_TOPICS, PARAMETER_EVENT_TYPE, PARAMETER_EVENTS_TOPIC, PredictionRequest,
                     parameter_event)

INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)

_ROS_TYPES = {"float": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
              "str": ParameterType.PARAMETER_STRING, "bool": ParameterType.PARAMETER_BOOL,
              "float_list": ParameterType.PARAMETER_DOUBLE_ARRAY}
_UNSET = {"float": Parameter.Type.DOUBLE, "float_list": Parameter.Type.DOUBLE_ARRAY}
#: How long after a sample its background work (a prediction, a batch for the writer process) starts [s].
QUIET_DELAY_S = 0.002


def _message_class(type_name: str):
    package, _, name = type_name.split("/")
    module = __import__(f"{package}.msg", fromlist=[name])
    return getattr(module, name)


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Return the ROS parameter descriptor of a spec: description, type, range, read-only."""
    d = ParameterDescriptor(name=spec.name, type=_ROS_TYPES[spec.kind], description=spec.description,
                            read_only=spec.read_only)
    if spec.kind == "float" and (spec.minimum is not None or spec.maximum is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum if spec.minimum is not None else -sys.float_info.max),
            to_value=float(spec.maximum if spec.maximum is not None else sys.float_info.max), step=0.0)]
    if spec.kind == "int" and (spec.minimum is not None or spec.maximum is not None):
        d.integer_range = [IntegerRange(from_value=int(spec.minimum if spec.minimum is not None else -2**63),
                                        to_value=int(spec.maximum if spec.maximum is not None else 2**63 - 1),
                                        step=1)]
    if spec.kind == "float_list" and spec.minimum is not None:
        d.additional_constraints = f"each value >= {spec.minimum}"
    return d


class FloatingBodyNode(Node):
    """Node ``floating_body``: see the module docstring and the README."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_NAME, **kwargs)
        values = self._declare_parameters()
        self.pipeline = VesselPipeline(values, log=self._log)
        self._changes = PendingChanges(self.pipeline, log=self._log)     # run-time parameter changes
        output_topics = self.pipeline.output_topics
        self._output_publishers = {topic: self.create_publisher(_message_class(type_name), topic, OUTPUT_QOS)
                                   for topic, type_name in output_topics.items()}
        self._diagnostics = self.create_publisher(_message_class("diagnostic_msgs/msg/DiagnosticArray"),
                                                  DIAGNOSTICS_TOPIC, qos_profile_system_default)
        self._input_types = {topic: _message_class(type_name) for topic, type_name in INPUT_TOPICS.items()}
        self.recorder: Recorder | None = None
        self._resolved = {topic: self.resolve_topic_name(topic)
                          for topic in list(INPUT_TOPICS) + list(output_topics) + [DIAGNOSTICS_TOPIC]}
        if values["record"]:
            topics = {self._resolved[t]: ty for t, ty in {**INPUT_TOPICS, **output_topics}.items()}
            topics[self._resolved[DIAGNOSTICS_TOPIC]] = "diagnostic_msgs/msg/DiagnosticArray"
            topics[PARAMETER_EVENTS_TOPIC] = PARAMETER_EVENT_TYPE
            qos = {self._resolved[t]: [INPUT_QOS] for t in INPUT_TOPICS}
            options = dict(compression=values["record_compression"],
                           max_file_size_bytes=values["record_max_file_size"],
                           max_duration_s=values["record_max_duration"],
                           flush_interval_s=values["record_flush_interval"], log=self._log, qos=qos,
                           decimate={self._resolved[t]: period
                                     for t, period in record_periods(values, output_topics).items()})
            path = values["record_path"] or default_bag_path()
            # in a writer process of its own (default) or in a thread of this one
            self.recorder = (RecorderProcess(path, topics, **options) if values["record_process"]
                             else Recorder(path, topics, threaded=True, **options))
        # the horizon (milliseconds) runs beside the samples: in a process of its own that the worker
        # thread sends requests to (default), or in that thread, from a snapshot of the predictor
        self._prediction_worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="prediction")
        self._prediction_busy = threading.Event()
        self.predictions_skipped = 0
        self.predictions: PredictionProcess | None = None
        if values["prediction_process"]:
            self.predictions = PredictionProcess(self.pipeline, self._on_prediction_result,
                                                 self._on_prediction_failure, log=self._log)
        self.callback_timing = Timing.new("callback")
        self.motions_timing = Timing.new("motions_out")     # from a sample's callback to its motions published
        self._callback_start = time.perf_counter()
        self.publish_timing = Timing.new("prediction_publish", 200)    # a prediction's messages, published
        self._last_sample = time.monotonic()
        self.create_subscription(self._input_types["wave_elevation"], "wave_elevation", self._on_elevation,
                                 INPUT_QOS, raw=True)
        self.create_subscription(self._input_types["wave_forecast"], "wave_forecast", self._on_forecast,
                                 INPUT_QOS, raw=True)
        for source in MOTION_TOPICS:
            self.create_subscription(self._input_types[source], source,
                                     functools.partial(self._on_motion, source), INPUT_QOS, raw=True)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(values["diagnostics_period"], self._publish_diagnostics)
        if isinstance(self.recorder, RecorderProcess):
            # the batch of recorded messages goes to the writer process between samples (_after_sample),
            # and from this timer when no samples come
            self.recorder.send_inline = False
            self.create_timer(self.recorder.send_interval_s, self._flush_if_idle)
        sim = self.pipeline.sim
        self.get_logger().info(
            f"floating_body: {len(self.pipeline.dof_names)} modes, {sim.model.n_states} states, dt {sim.dt} s, "
            f"lead {self.pipeline.predictor.n_lead * sim.dt:.2f} s, heading {sim.heading_deg} deg, database "
            f"{self.pipeline.db.source}; recording: {self.recorder.path if self.recorder else 'off'}")

    # -- parameters ------------------------------------------------------------------------------
    def _declare_parameters(self) -> dict[str, Any]:
        values: dict[str, Any] = {}
        for spec in SPECS:
            default = spec.default if spec.default is not None else _UNSET[spec.kind]
            param = self.declare_parameter(spec.name, default, descriptor(spec))
            values[spec.name] = check_value(spec.name, param.value)
        return values

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in parameters if p.name != "use_sim_time"}
        try:
            accepted = self._changes.accept(changes)        # checked now; made in a worker thread
        except FloatingBodyError as exc:
            self.get_logger().warning(f"parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        if accepted and self.predictions is not None:
            self.predictions.prepare_parameters(changes)   # its process makes them meanwhile too
        if accepted:
            self.get_logger().info(f"parameter change accepted: {', '.join(sorted(changes))} (taken between two "
                                   "samples once its matrices are made)")
        return SetParametersResult(successful=True)

    def _take_changes(self, now_ns: int) -> None:
        """Take the parameter changes made ready by the worker (between samples), and pass them on."""
        for changes in self._changes.adopt_ready():
            self.get_logger().info(self.pipeline.last_event)
            if self.predictions is not None:
                # after the requests of the samples before it, on the same thread
                self._prediction_worker.submit(self.predictions.set_parameters, changes)
            if self.recorder is not None:
                # in the bag where it was taken among the samples (before the sample of ``now_ns``), so
                # that a replay takes it there
                stamp = now_ns - 1
                self.recorder.write(PARAMETER_EVENTS_TOPIC,
                                    parameter_event(changes, stamp, self.get_fully_qualified_name()), stamp)

    # -- callbacks -------------------------------------------------------------------------------
    def _log(self, level: str, message: str) -> None:
        {"warn": self.get_logger().warning, "error": self.get_logger().error}.get(
            level, self.get_logger().info)(message)

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_elevation(self, data: bytes) -> None:
        self._last_sample = time.monotonic()
        t_start = self._callback_start = time.perf_counter()
        try:
            self._handle_elevation(data)
        finally:
            self.callback_timing.add(time.perf_counter() - t_start)

    def _handle_elevation(self, data: bytes) -> None:
        now = self._now_ns()
        try:
            self._process_elevation(data, now)
        finally:
            # what arrived is recorded whatever became of it (after the motions are out)
            if self.recorder is not None:
                self.recorder.write_raw(self._resolved["wave_elevation"], data, now)

    def _process_elevation(self, data: bytes, now: int) -> None:
        if self._changes.pending:
            self._take_changes(now)
        rejected = self.pipeline.stream.stats.rejected
        before = rejected.total()
        sample = self.pipeline.decode_elevation(data, now)        # the replay decodes with the same code
        if sample is None:  # a malformed message must not stop the node: refused, counted by reason
            self.get_logger().warning(f"wave_elevation message refused: {self.pipeline.stream.stats.last_detail}",
                                      throttle_duration_sec=5.0)
            return
        t_ns, z, frame, x, y = sample
        early: list[str] = []

        def publish_now(topic: str, msg) -> None:
            self._output_publishers[topic].publish(msg)
            if topic == "motions":                     # the part of the round trip that is the node's
                self.motions_timing.add(time.perf_counter() - self._callback_start)
            early.append(topic)

        outgoing = self.pipeline.on_sample(t_ns, z, frame, arrival_ns=now, early=publish_now, wanted=self._wanted,
                                           position=(x, y), defer_scene=True)
        # a scene (about 0.5 ms) is built after the callback, in the worker: not in the sample's time
        deferred = [(topic, build) for topic, build in outgoing if callable(build)]
        if deferred:
            outgoing = [(topic, msg) for topic, msg in outgoing if not callable(msg)]
        self._publish(outgoing, now, published=len(early))
        if rejected.total() != before:
            st = self.pipeline.stream.stats
            self.get_logger().warning(f"wave_elevation sample refused ({st.last_rejection}): {st.last_detail}",
                                      throttle_duration_sec=5.0)
        job = None
        if self.pipeline.prediction_due:
            if self._prediction_busy.is_set():
                self.pipeline.skip_prediction()
                self.predictions_skipped += 1          # the last one is still running: skip, say so
            else:
                self._prediction_busy.set()
                job = (self.pipeline.prediction_request() if self.predictions is not None
                       and self.predictions.running else self.pipeline.prediction_job())
        send = isinstance(self.recorder, RecorderProcess) and self.recorder.send_due
        if job is not None or send or deferred:
            self._prediction_worker.submit(self._after_sample, job, send, now, deferred)
        self.pipeline.prepare_next(self._wanted)       # the next sample's nowcast, summed ahead

    def _wanted(self, topic: str, stamp_ns: int) -> bool:
        """
        Whether a sample's message on ``topic`` (relative) stamped ``stamp_ns`` has a taker.

        A subscriber matched now (the output QoS is volatile: one that matches
        later would not be sent it anyway), or the bag, which keeps one per
        ``record_output_period`` (the scene: ``record_scene_period``) of stamp.
        Messages without a taker are not built.
        """
        return (self._output_publishers[topic].get_subscription_count() > 0
                or (self.recorder is not None and self.recorder.would_keep(self._resolved[topic], stamp_ns)))

    def _after_sample(self, job, send: bool, now_ns: int, deferred=()) -> None:
        """
        Do a sample's background work, once its outputs had time to reach their subscribers.

        On two cores, a prediction (milliseconds) or the writer process woken
        by a batch, started at once, would compete with the subscribers taking
        the motions just published; :data:`QUIET_DELAY_S` later they are done.
        ``job``: a request for the prediction process, or a prediction to make here;
        ``deferred``: messages to build (topic, builder), the scene.
        """
        time.sleep(QUIET_DELAY_S)
        if deferred:
            try:
                self._publish([(topic, build()) for topic, build in deferred], now_ns)
            except Exception as exc:  # noqa: BLE001 - a scene that fails is logged; the node goes on
                self.get_logger().error(f"scene failed: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)
        if send:
            self.recorder.flush_pending()
        if isinstance(job, PredictionRequest):
            if not self.predictions.submit(job, now_ns):
                # the process has just stopped: this one is made here, the next ones are jobs
                self._run_prediction(lambda: self.pipeline.predict_request(job), now_ns)
        elif job is not None:
            self._run_prediction(job, now_ns)

    def _on_prediction_result(self, messages, now_ns: int, seconds: float, lift_window) -> None:
        """Publish and record a prediction made by the prediction process (its reader thread)."""
        try:
            if messages:
                t0 = time.perf_counter()
                self._publish(messages, now_ns)
                self.publish_timing.add(time.perf_counter() - t0)
            self.pipeline.prediction_timing.add(seconds)
            if lift_window is not None:
                self.pipeline.last_lift_window = lift_window
        finally:
            self._prediction_busy.clear()

    def _on_prediction_failure(self, reason: str) -> None:
        self.get_logger().error(f"{reason}; the predictions go on in a thread of the node")
        self._prediction_busy.clear()                  # what it had been sent is lost

    def _flush_if_idle(self) -> None:
        if time.monotonic() - self._last_sample > 2 * self.recorder.send_interval_s:
            self.recorder.flush_pending()

    def _run_prediction(self, job, now_ns: int) -> None:
        try:
            self._publish(job(), now_ns)
        except Exception as exc:  # noqa: BLE001 - a failed prediction is logged; the node goes on
            self.get_logger().error(f"prediction failed: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)
        finally:
            self._prediction_busy.clear()

    def _on_forecast(self, data: bytes) -> None:
        now = self._now_ns()
        if self.recorder is not None:
            self.recorder.write_raw(self._resolved["wave_forecast"], data, now)
        try:
            msg = deserialize_message(data, self._input_types["wave_forecast"])
        except Exception:  # noqa: BLE001 - bytes that are not a JointTrajectory: refused, counted
            msg = None
        try:
            self.pipeline.on_forecast(msg, now)
        except ValueError as exc:  # a bad forecast is ignored, said, counted by reason
            self.get_logger().warning(f"wave_forecast ignored: {exc}", throttle_duration_sec=5.0)

    def _on_motion(self, source: str, data: bytes) -> None:
        now = self._now_ns()
        if self.recorder is not None:
            self.recorder.write_raw(self._resolved[source], data, now)
        try:
            msg = deserialize_message(data, self._input_types[source])
        except Exception:  # noqa: BLE001 - bytes that are not the topic's type: refused, counted
            msg = None
        self.pipeline.on_motion(source, msg, now)

    def _publish(self, outgoing, now_ns: int, published: int = 0) -> None:
        """Publish the messages (but the first ``published``, out already) and record them all."""
        for topic, msg in outgoing[published:]:
            self._output_publishers[topic].publish(msg)
        if self.recorder is not None:
            for topic, msg in outgoing:
                self.recorder.write(self._resolved[topic], msg, now_ns)

    def _publish_diagnostics(self) -> None:
        now = self._now_ns()
        if self._changes.pending:
            self._take_changes(now)                    # (when no samples come)
        if isinstance(self.recorder, RecorderProcess):
            self.recorder.flush_pending()
        statuses = self.pipeline.statuses(now)
        extra = {"predictions_skipped": self.predictions_skipped, "parameter_changes_pending": self._changes.pending,
                 **self.callback_timing.summary(1e6, "us"), **self.motions_timing.summary(1e6, "us")}
        if self.predictions is not None:
            extra.update(self.predictions.values())
            extra.update(self.publish_timing.summary(1e3, "ms"))
        statuses[1].values.extend(cv.key_values(extra))
        statuses.append(self.recorder.status() if self.recorder is not None
                        else cv.status("floating_body: recorder", 0, "off", {"state": "off"}))
        msg = cv.diagnostic_array(now, statuses)
        self._diagnostics.publish(msg)
        if self.recorder is not None:
            self.recorder.write(self._resolved[DIAGNOSTICS_TOPIC], msg, now)

    def close(self) -> None:
        """Finish the running prediction, then finalize the recording."""
        self._changes.close()
        self._prediction_worker.shutdown(wait=True)
        if self.predictions is not None:
            self.predictions.close()
        if self.recorder is not None:
            self.recorder.close()


def spin(node: Node, executor: str) -> None:
    """
    Run the node's callbacks until shutdown, with the executor the ``executor`` parameter names.

    rclpy's ``EventsExecutor`` (C++, experimental in Jazzy) takes a sample to
    its callback sooner than the Python ``SingleThreadedExecutor``, which
    rebuilds its wait set of every subscription, timer and parameter service
    at each wake.  Its ``spin()`` polls without sleeping in this rclpy
    (a core at 100 %), so it is driven by ``spin_once`` with a timeout.
    """
    if executor == "single_threaded":
        rclpy.spin(node)
        return
    from rclpy.experimental import EventsExecutor

    events = EventsExecutor(context=node.context)
    events.add_node(node)
    while node.context.ok():
        events.spin_once(timeout_sec=0.5)


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``floating_body_node`` executable."""
    from ..resources import ensure_ament_prefix

    ensure_ament_prefix()
    # the sample callback must not wait long for the GIL while a prediction runs in its thread
    sys.setswitchinterval(0.0005)
    try:
        rclpy.init(args=args)
    except Exception as exc:  # noqa: BLE001 - e.g. an unreadable --params-file: one line, exit 2
        print(f"floating_body_node: error: cannot start ROS: {exc}", file=sys.stderr)
        return 2
    node = None
    code = 0
    try:
        try:
            node = FloatingBodyNode()
        except (FloatingBodyError, FileNotFoundError) as exc:
            print(f"floating_body_node: error: {exc}", file=sys.stderr)
            return 2
        except Exception as exc:  # noqa: BLE001 - rclpy's own parameter exceptions (wrong type, range)
            if type(exc).__module__.startswith("rclpy"):
                print(f"floating_body_node: error: {type(exc).__name__}: {exc}", file=sys.stderr)
                return 2
            raise
        # the objects built so far (the model, its matrices, rclpy's) live as long as the node: out of
        # the cyclic collector's way, so that its passes stay short beside the sample callbacks
        gc.freeze()
        one_blas_thread()
        spin(node, node.pipeline.params["executor"])
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # finalize the bag even if a second Ctrl-C or a SIGTERM arrives meanwhile
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if node is not None:
            node.close()
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except RuntimeError:
            # rclpy's own signal handler shut the context down meanwhile: nothing left to do.  rclpy
            # raises its RCLError then, which it does not export publicly; RuntimeError is its base.
            pass
    return code


def run() -> None:
    """Console-script wrapper."""
    sys.exit(main(sys.argv))


if __name__ == "__main__":
    run()
