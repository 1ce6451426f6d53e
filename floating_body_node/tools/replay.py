"""
Bag replay: the node's own code path over every wave message of a bag, as fast as the machine allows.

``floating-body replay INPUT --params config/params.yaml --output OUT [--hindcast]``

Each ``wave_elevation`` (and ``wave_forecast``, ``measured_motions``, ``imu``) message of the
input goes through :class:`..node.pipeline.VesselPipeline` -- the conversions, checks,
simulator and predictor the live node runs -- and what it gives is written
with the node's :class:`..node.recorder.Recorder`, with the input's own log
times.  Nothing depends on the wall clock: the same input and parameters give
the same bag, byte for byte.

With ``hindcast`` the whole record is known, so the excitation at each step
uses the elevation ahead of it too: the motions are the exact linear response
(the yardstick for the live predictions); no predictions are written then.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..bag.errors import BagError
from ..bag.reader import BagReader
from ..core.errors import FloatingBodyError
from ..node import conversions as cv
from ..node.parameters import NODE_NAME, ParameterError
from ..node.pipeline import VesselPipeline
from ..node.motion_inputs import MOTION_TOPICS
from ..node.recorder import Recorder, best_effort_profiles, record_periods
from ..node.topics import DIAGNOSTICS_TOPIC, INPUT_TOPICS, PARAMETER_EVENT_TYPE, PREDICTION_TOPICS, parameter_changes

ELEVATION_TYPE = INPUT_TOPICS["wave_elevation"]
#: Samples whose numerics the live replay does together (2 minutes at 10 Hz: arrays of a few MB).
BLOCK_SAMPLES = 1200
FORECAST_TYPE = INPUT_TOPICS["wave_forecast"]


@dataclass(frozen=True)
class ReplaySummary:
    """What a replay did."""

    output: str
    samples: int
    forecasts: int
    messages_written: int
    record_s: float          # span of the input's stamps [s]
    wall_s: float
    heading_deg: float
    heading_source: str
    rejected: dict
    setup_s: float = 0.0     # of wall_s: loading the database and building the model (0 for a given pipeline)

    @property
    def real_time_factor(self) -> float:
        """Seconds of record replayed per second of wall time."""
        return self.record_s / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def replay_real_time_factor(self) -> float:
        """The same without the set-up: the replay itself (reading, the node's pipeline, writing)."""
        run = self.wall_s - self.setup_s
        return self.record_s / run if run > 0 else float("inf")


def _topic(topics: dict[str, str], wanted: str | None, type_name: str, suffix: str) -> str | None:
    if wanted:
        if wanted not in topics:
            raise FloatingBodyError(f"the input bag has no topic {wanted!r}; it has: {', '.join(sorted(topics))}")
        if topics[wanted] != type_name:
            raise FloatingBodyError(f"topic {wanted!r} is {topics[wanted]}, not {type_name}")
        return wanted
    found = [t for t, ty in topics.items() if ty == type_name and t.rstrip("/").endswith(suffix)]
    if len(found) > 1:
        raise FloatingBodyError(f"the input bag has several {suffix} topics ({', '.join(found)}): choose one "
                                "with --topic")
    return found[0] if found else None


def bag_heading(reader: BagReader) -> float | None:
    """Return the wave heading a wave bag was made for (``custom_data: wave_heading_deg``), if it says."""
    return _bag_number(reader, "wave_heading_deg")


def bag_spreading(reader: BagReader) -> float | None:
    """Return the cos-2s spreading of the sea a wave bag was made for (``custom_data: spreading_s``), if it says."""
    return _bag_number(reader, "spreading_s")


def _bag_number(reader: BagReader, key: str) -> float | None:
    custom = (reader.metadata or {}).get("custom_data") or {}
    try:
        return float(custom[key]) if key in custom else None
    except (TypeError, ValueError):
        return None


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = max(total, 1), enabled
        self.t0 = time.perf_counter()
        self.last = -1

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        pct = int(100 * done / self.total)
        if pct != self.last:
            self.last = pct
            bar = "#" * (pct // 4) + "." * (25 - pct // 4)
            sys.stderr.write(f"\rreplay [{bar}] {pct:3d}% {done}/{self.total} samples "
                             f"{time.perf_counter() - self.t0:6.1f} s")
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def replay(input_path: str, output_path: str, params: dict[str, Any], *, hindcast: bool = False,
           heading_deg: float | None = None, topic: str | None = None, progress: bool = False,
           log: Callable[[str, str], None] | None = None, pipeline: VesselPipeline | None = None
           ) -> ReplaySummary:
    """
    Replay the wave messages of ``input_path`` through the node's pipeline into a new bag ``output_path``.

    Parameters
    ----------
    input_path
        A bag directory (or one .mcap file) with ``wave_elevation`` (PointStamped) messages.
    output_path
        Bag directory to create.
    params
        The node's parameters (:func:`..node.parameters.load_parameter_file`).
    hindcast
        Use the whole record (exact response; no predictions).
    heading_deg
        Wave heading [deg]; default the one the bag was made for, else the parameters'.  A bag made
        for a short-crested sea (``custom_data: spreading_s``) sets ``wave_spreading`` if the
        parameters leave it 0.
    topic
        The elevation topic when the bag has several.
    progress
        Draw a progress bar on stderr.
    log
        Called with a level and a message for each thing the replay reports; default: print it to
        stderr.
    pipeline
        An already built pipeline for these parameters (tests; it must be fresh).

    """
    t_wall = time.perf_counter()
    log = log or (lambda level, message: print(f"replay: {level}: {message}", file=sys.stderr))
    try:
        reader = BagReader(input_path)
    except BagError as exc:
        raise FloatingBodyError(f"cannot read the input bag: {exc}") from None
    topics = reader.topics()
    wave_topic = _topic(topics, topic, ELEVATION_TYPE, "wave_elevation")
    if wave_topic is None:
        raise FloatingBodyError(f"{input_path} has no wave_elevation topic of type {ELEVATION_TYPE} (topics: "
                                f"{', '.join(f'{t} [{ty}]' for t, ty in sorted(topics.items())) or 'none'})")
    forecast_topic = None if hindcast else _topic(topics, None, FORECAST_TYPE, "wave_forecast")
    # the measured motions (not in a hindcast: it is the model's own response)
    motion_topics = {} if hindcast else {
        found: source for source, type_name in MOTION_TOPICS.items()
        if (found := _topic(topics, None, type_name, source)) is not None}
    params = dict(params)
    if heading_deg is not None:
        params["heading_deg"], source = float(heading_deg), "--heading"
    elif bag_heading(reader) is not None:
        params["heading_deg"], source = bag_heading(reader), "the input bag's custom_data"
    else:
        source = "the parameters"
    if params.get("wave_spreading", 0.0) == 0.0 and bag_spreading(reader):
        # a short-crested sea the bag was made for: its loads from the elevations measured (unless set)
        params["wave_spreading"] = bag_spreading(reader)
    t_setup = time.perf_counter()
    pipe = pipeline or VesselPipeline(params, log=log)
    setup_s = time.perf_counter() - t_setup if pipeline is None else 0.0
    for name in ("heading_deg", "wave_spreading"):
        if pipeline is not None and pipe.params.get(name) != params.get(name):
            pipe.set_parameters({name: params[name]})      # a new excitation filter: 0.3 s
    prefix = "/"
    out_topics = {wave_topic: ELEVATION_TYPE}
    if forecast_topic:
        out_topics[forecast_topic] = FORECAST_TYPE
    for motion_topic, source in motion_topics.items():
        out_topics[motion_topic] = MOTION_TOPICS[source]
    # the run-time parameter changes a node recorded: applied where they happened (not in a hindcast)
    events_topic = None if hindcast else next((t for t, ty in topics.items() if ty == PARAMETER_EVENT_TYPE), None)
    if events_topic:
        out_topics[events_topic] = PARAMETER_EVENT_TYPE
    topics_of_vessel = pipe.output_topics
    names = pipe.now_topics if hindcast else tuple(topics_of_vessel)
    out_topics.update({prefix + t: topics_of_vessel[t] for t in names})
    if not hindcast:
        out_topics[DIAGNOSTICS_TOPIC] = "diagnostic_msgs/msg/DiagnosticArray"
    # the sea state the wave bag describes travels on (the plot titles use it), then what the replay did
    custom = {str(k): str(v) for k, v in ((reader.metadata or {}).get("custom_data") or {}).items()}
    custom.update({"replay_of": Path(input_path).name, "mode": "hindcast" if hindcast else "live",
                   "heading_deg": f"{params['heading_deg']:g}", "database": Path(pipe.db.source).name,
                   "wave_spreading": f"{pipe.params['wave_spreading']:g}"})
    # a recording failure ends the replay with the recorder's reason (raised below), not a log line
    recorder = Recorder(output_path, out_topics, compression=params["record_compression"],
                        max_file_size_bytes=params["record_max_file_size"],
                        max_duration_s=params["record_max_duration"], flush_interval_s=0.0,
                        log=lambda level, message: None,
                        qos={t: best_effort_profiles() for t in (wave_topic, forecast_topic, *motion_topics) if t},
                        custom_data=custom,
                        decimate={prefix + t: period for t, period in record_periods(params, topics_of_vessel).items()})
    if not recorder.recording:
        raise FloatingBodyError(f"cannot write the output bag: {recorder.state.removeprefix('stopped: ')}")
    total = reader.message_count([wave_topic]) if progress else 1
    bar = _Progress(total, progress)
    samples = forecasts = 0
    first_stamp = last_stamp = None
    diag_period = int(round(params["diagnostics_period"] * 1e9))
    next_diag = None
    wanted = [wave_topic] + [t for t in (forecast_topic, events_topic) if t] + list(motion_topics)
    record_t, record_z, record_log = [], [], []
    # live: the samples are taken by blocks (the numerics of a block at once, :meth:`VesselPipeline.on_samples`),
    # cut where something else happens: a forecast, a parameter change, a malformed message; the measured
    # motions go in the block where they came.  Each entry: (what the pipeline takes or None, topic, bytes,
    # log time)
    block: list[tuple[Any, str, bytes, int]] = []

    def keep(out_topic: str, stamp_ns: int) -> bool:
        return recorder.would_keep(prefix + out_topic, stamp_ns)

    def statuses_due(log_time: int) -> bool:
        nonlocal next_diag
        next_diag = log_time if next_diag is None else next_diag
        if log_time < next_diag:
            return False
        next_diag = log_time + diag_period
        return True

    recorder_status = ("floating_body: recorder", 0, "replay", {"path": recorder.path})

    def run_block() -> None:
        # the same predictions as live; their trajectories are made only if the bag will keep them, or the
        # scenes draw their payload paths (a vessel with a crane)
        planned = recorder.keep_planner()
        paths_drawn = pipe.params["scene_rate"] > 0 and pipe.has_crane

        def trajectories(stamp_ns: int) -> bool:
            return paths_drawn or planned(prefix + PREDICTION_TOPICS[0], stamp_ns)

        outputs = iter(pipe.on_samples([b[0] for b in block if b[0] is not None], keep=keep,
                                       statuses_due=statuses_due, trajectories=trajectories))
        for item, in_topic, data, log_time in block:
            recorder.write_raw(in_topic, data, log_time)
            if item is None:
                continue
            output = next(outputs)
            for out_topic, out in output.messages:
                recorder.write(prefix + out_topic, out, log_time)
            if output.statuses is not None:
                recorder.write(DIAGNOSTICS_TOPIC,
                               cv.diagnostic_array_cdr(log_time, output.statuses + [recorder_status]), log_time)
        block.clear()

    try:
        for t, type_name, data, log_time in reader.messages(wanted):
            if not recorder.recording:
                raise FloatingBodyError(f"writing {output_path} failed: {recorder.state.removeprefix('stopped: ')}")
            if t in motion_topics:
                try:
                    msg = BagReader.deserialize(type_name, data)
                except Exception:  # noqa: BLE001 - bytes that are not the topic's type: refused, counted
                    msg = None
                measurement = pipe.decode_motion(motion_topics[t], msg, log_time)
                if measurement is None:
                    rules = pipe.motions.rules[motion_topics[t]]
                    log("warn", f"{t} message at {log_time * 1e-9:.3f} s refused: {rules.stats.last_detail}")
                block.append((measurement, t, data, log_time))
                continue
            if t != wave_topic:
                run_block()
                recorder.write_raw(t, data, log_time)
            if t == events_topic:
                changes = parameter_changes(BagReader.deserialize(type_name, data), NODE_NAME)
                try:
                    pipe.set_parameters(changes)
                except ParameterError as exc:
                    log("warn", f"recorded parameter change at {log_time * 1e-9:.3f} s not applied: {exc}")
                continue
            if t == forecast_topic:
                forecasts += 1
                try:
                    msg = BagReader.deserialize(type_name, data)
                except Exception:  # noqa: BLE001 - bytes that are not a JointTrajectory: refused, counted
                    msg = None
                try:
                    pipe.on_forecast(msg, log_time)
                except ValueError as exc:
                    log("warn", f"wave_forecast at {log_time * 1e-9:.3f} s ignored: {exc}")
                continue
            samples += 1
            sample = pipe.decode_elevation(data, log_time)              # the node's own decoding and rules
            if sample is None:
                run_block()
                recorder.write_raw(t, data, log_time)
                log("warn", f"{wave_topic} message at {log_time * 1e-9:.3f} s refused: {pipe.stream.stats.last_detail}")
                continue
            stamp, z, frame, x, y = sample
            first_stamp = stamp if first_stamp is None else first_stamp
            last_stamp = stamp
            if hindcast:
                recorder.write_raw(t, data, log_time)
                if not pipe.hindcast_sample(stamp, z, frame, log_time, (x, y)):
                    continue                    # another sensor than the reference: not in a hindcast
                update = pipe.stream.add(stamp, z, frame, arrival_ns=log_time)
                if update.restarted and record_t:
                    _write_hindcast(pipe, recorder, record_t, record_z, record_log)
                    record_t, record_z, record_log = [], [], []
                record_t.extend(update.times_ns)
                record_z.extend(update.elevations)
                # outputs once per sample, at its last grid point, as the live node publishes
                record_log.extend([None] * (len(update.times_ns) - 1) + [log_time] * bool(update.times_ns))
            else:
                block.append(((stamp, z, frame, log_time, x, y), t, data, log_time))
                if len(block) >= BLOCK_SAMPLES:
                    run_block()
            bar.update(samples)
        run_block()
        if hindcast and record_t:
            _write_hindcast(pipe, recorder, record_t, record_z, record_log)
    finally:
        bar.close()
        recorder.close()
    if recorder.state != "closed":
        raise FloatingBodyError(f"the output bag {output_path} is incomplete: {recorder.state}")
    if samples == 0:
        raise FloatingBodyError(f"{input_path}: topic {wave_topic} has no messages")
    st = pipe.stream.stats
    return ReplaySummary(str(output_path), samples, forecasts, recorder.messages,
                         (last_stamp - first_stamp) * 1e-9, time.perf_counter() - t_wall,
                         float(params["heading_deg"]), source, dict(st.rejected), setup_s)


def _write_hindcast(pipe: VesselPipeline, recorder: Recorder, times: list, elevations: list, log_times: list
                    ) -> None:
    outputs = pipe.hindcast(np.asarray(times), np.asarray(elevations))
    for t_ns, row, log_time in zip(times, outputs, log_times):
        # a sample's messages share its stamp and its recording period: built only if the bag keeps them
        if log_time is None or not recorder.would_keep("/" + pipe.now_topics[0], int(t_ns)):
            continue
        for topic, msg in pipe.now_messages(int(t_ns), row):
            recorder.write("/" + topic, msg, log_time)
