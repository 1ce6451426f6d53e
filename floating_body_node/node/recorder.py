"""
The node's recorder: what it receives and what it publishes, into a rosbag2-layout MCAP bag.

A thin guard over :class:`..bag.writer.BagWriter`: a failure (unwritable
directory, full disk) stops the recording, says why on /diagnostics and in the
log, and never stops the node; what was flushed before stays readable.

Live (``threaded=True``) the callbacks only queue what they record; one
thread serializes and writes it, in order, so the disk's flushes (every
second, with ``fsync``) never sit on the path from a sample to its motions.
The replay writes in its own thread (``threaded=False``).
"""

from __future__ import annotations

import datetime as _dt
import queue
import threading
import time
from pathlib import Path
from typing import Any, Callable

from ..bag import cdr
from ..bag.cdr_read import read_stamp
from ..bag.errors import BagError
from ..bag.writer import BagWriter, default_qos_profiles
from . import conversions as cv


def best_effort_profiles(depth: int = 100) -> list[dict]:
    """Return the offered QoS of a sensor-data publisher (best effort, keep last ``depth``), rosbag2 form."""
    profile = dict(default_qos_profiles()[0], reliability="best_effort", depth=depth)
    return [profile]


def default_bag_path(now: _dt.datetime | None = None) -> str:
    """``floating_body_YYYY_MM_DD-HH_MM_SS`` in the working directory (UTC), as ``ros2 bag record`` names bags."""
    now = now or _dt.datetime.now(_dt.timezone.utc)
    return now.strftime("floating_body_%Y_%m_%d-%H_%M_%S")


class Decimator:
    """
    Keeps one message of each listed topic per period of its stamp (the predictions, the per-sample outputs).

    The periods are cells of the stamps (``stamp // period``): the first
    message in a cell is kept.  Every message of one sample shares its stamp,
    so the topics of a sample are kept or left together, and the exact
    response (``*/confirmed``, stamped ``lead_time`` behind) is kept on the
    same grid of stamps as the nowcast; jitter in the arrival does not change
    the rate.  ``stamp_ns`` is the message's ``header.stamp``
    (:func:`message_stamp_ns`).
    """

    def __init__(self, periods_s: dict[str, float] | None = None) -> None:
        self._period = {t: int(round(p * 1e9)) for t, p in (periods_s or {}).items() if p > 0}
        self._last: dict[str, int] = {}

    def __contains__(self, topic: str) -> bool:
        return topic in self._period

    def would_keep(self, topic: str, stamp_ns: int) -> bool:
        """Whether a message of ``topic`` stamped ``stamp_ns`` would be kept, without counting it."""
        period = self._period.get(topic)
        return period is None or self._last.get(topic) != stamp_ns // period

    def keep(self, topic: str, stamp_ns: int) -> bool:
        """Whether to keep it; a kept message fills its cell."""
        period = self._period.get(topic)
        if period is None:
            return True
        cell = stamp_ns // period
        if self._last.get(topic) == cell:
            return False
        self._last[topic] = cell
        return True

    def planner(self) -> "Decimator":
        """Return a copy to plan ahead with: its :meth:`keep` says what this one keeps of messages in that order."""
        copy = Decimator()
        copy._period, copy._last = self._period, dict(self._last)
        return copy

    def describe(self) -> str:
        """Return what is decimated, for the bag's ``custom_data`` (empty: nothing)."""
        groups: dict[int, list[str]] = {}
        for topic, period in self._period.items():
            groups.setdefault(period, []).append(topic)
        return "; ".join(f"one per {period * 1e-9:g} s of stamp: {' '.join(sorted(topics))}"
                         for period, topics in sorted(groups.items()))


#: Types without a header of their own: how far into the payload the stamp they are decimated by is (a
#: MarkerArray's: its first marker's, after the count).
STAMP_OFFSETS = {"visualization_msgs/msg/MarkerArray": 4}


def stamp_offsets(topics: dict[str, str]) -> dict[str, int]:
    """Topic -> :data:`STAMP_OFFSETS` of its type, for the topics whose stamp is not the first field."""
    return {topic: STAMP_OFFSETS[type_name] for topic, type_name in topics.items() if type_name in STAMP_OFFSETS}


def message_stamp_ns(msg: Any, default: int, offset: int = 0) -> int:
    """
    ``header.stamp`` [ns] of a message object or of its CDR bytes; ``default`` if it has none.

    ``offset``: where the stamp is in the bytes' payload (:data:`STAMP_OFFSETS`); an object without a
    header is read by its first marker's.
    """
    if isinstance(msg, (bytes, bytearray, memoryview)):
        try:
            return read_stamp(bytes(msg), offset)
        except BagError:
            return default
    if not hasattr(msg, "header") and getattr(msg, "markers", None):
        msg = msg.markers[0]
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    return default if stamp is None else cv.from_time(stamp)


def record_periods(params: dict[str, Any], topics=None) -> dict[str, float]:
    """
    Relative topic -> recording period [s] for :class:`Decimator`, from the ``record_*_period`` parameters.

    The predictions (their trajectories) every ``record_prediction_period``;
    the outputs published with every sample (motions, loads, payload, sectional
    loads, their ``/confirmed``, crane_tip_wrench, vessel_pose) every
    ``record_output_period``; the 3D scene every ``record_scene_period``.  The
    inputs, the lift windows and /diagnostics are kept whole: with the inputs
    whole, a replay of the bag gives every output back.
    ``topics``: the vessel's output topics (default: a rigid vessel's, :data:`.topics.OUTPUT_TOPICS`).
    """
    # here, not at the top: the writer process imports this module and needs no simulator
    from .topics import OUTPUT_TOPICS, PREDICTION_TOPICS

    topics = OUTPUT_TOPICS if topics is None else topics
    periods = {t: params["record_prediction_period"] for t in PREDICTION_TOPICS if t in topics}
    periods.update({t: params["record_output_period"] for t in topics
                    if t not in PREDICTION_TOPICS and t not in ("lift_window", "scene")})
    if "scene" in topics:
        periods["scene"] = params["record_scene_period"]
    return periods


def with_decimation(custom_data: dict[str, str] | None, decimator: Decimator) -> dict[str, str] | None:
    """``custom_data`` with what ``decimator`` leaves out said (key ``decimation``), so the bag tells."""
    text = decimator.describe()
    if not text:
        return custom_data
    return {**(custom_data or {}), "decimation": text}


class Recorder:
    """
    Records topics into one bag; ``state`` is 'off', 'recording', 'stopped: <why>' or 'closed'.

    Parameters
    ----------
    path
        Bag directory to create.
    topics
        Fully qualified topic name -> type name.
    compression, max_file_size_bytes, max_duration_s, flush_interval_s
        As :class:`..bag.writer.BagWriter`.
    log
        Called with (level, message) on a failure.
    qos
        Offered QoS profiles per topic (default: reliable, keep last 10).
    custom_data
        String pairs for the bag's ``metadata.yaml``.
    threaded
        Queue the writes for a background thread (the live node).
    decimate
        Topic -> period [s]: keep one message of the topic per period of its stamp
        (:class:`Decimator`); ``custom_data`` then says so (key ``decimation``).

    """

    def __init__(self, path: str, topics: dict[str, str], *, compression: str = "zstd",
                 max_file_size_bytes: int = 0, max_duration_s: float = 0.0, flush_interval_s: float = 1.0,
                 log: Callable[[str, str], None] | None = None, qos: dict[str, list] | None = None,
                 custom_data: dict[str, str] | None = None, threaded: bool = False,
                 queue_length: int = 200_000, decimate: dict[str, float] | None = None) -> None:
        self.path = str(Path(path))
        self.log = log or (lambda level, message: None)
        self.messages = 0
        self.errors = 0
        self.dropped = 0
        self.state = "off"
        self._writer: BagWriter | None = None
        self._queue: queue.Queue | None = None
        self.batch_delay_s = 0.004
        self._decimator = Decimator({t: p for t, p in (decimate or {}).items() if t in topics})
        self._stamp_offsets = stamp_offsets(topics)
        self._thread: threading.Thread | None = None
        try:
            self._writer = BagWriter(self.path, compression=compression, max_file_size_bytes=max_file_size_bytes,
                                     max_duration_s=max_duration_s, flush_interval_s=flush_interval_s,
                                     custom_data=with_decimation(custom_data, self._decimator))
            for name, type_name in topics.items():
                self._writer.add_topic(name, type_name, offered_qos_profiles=(qos or {}).get(name))
            self.state = "recording"
        except (BagError, OSError) as exc:
            self._fail(exc)
        if threaded and self._writer is not None:
            self._queue = queue.Queue(maxsize=queue_length)
            self._thread = threading.Thread(target=self._drain, daemon=True, name="recorder")
            self._thread.start()

    @property
    def recording(self) -> bool:
        """Return True while messages are written."""
        return self.state == "recording"

    def _fail(self, exc: Exception) -> None:
        self.errors += 1
        self.state = f"stopped: {exc}"
        self.log("error", f"recording to {self.path} stopped: {exc}; the node goes on without recording")
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception:  # noqa: BLE001 - already failing: keep what is on disk, say the first error
                pass
            self._writer = None

    def _drain(self) -> None:
        # Wake on the first item, give the callback that queued it time to finish publishing,
        # then write everything queued in one go: the writing (Python, under the GIL) happens
        # between samples instead of inside their callbacks.
        while True:
            items = [self._queue.get()]
            time.sleep(self.batch_delay_s)
            while True:
                try:
                    items.append(self._queue.get_nowait())
                except queue.Empty:
                    break
            for item in items:
                if item is None:
                    return
                topic, payload, log_time_ns = item
                if isinstance(payload, (bytes, bytearray, memoryview)):
                    self._write_now(topic, payload, log_time_ns)
                elif self._writer is not None:
                    self._write_now(topic, cdr.serialize(payload), log_time_ns)

    def _put(self, topic: str, payload: Any, log_time_ns: int) -> None:
        try:
            self._queue.put_nowait((topic, payload, log_time_ns))
        except queue.Full:
            self.dropped += 1

    def write_raw(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Record serialized CDR bytes (as received)."""
        if self._queue is not None:
            self._put(topic, bytes(data), log_time_ns)
        else:
            self._write_now(topic, data, log_time_ns)

    def _write_now(self, topic: str, data: bytes, log_time_ns: int) -> None:
        if self._writer is None:
            return
        try:
            self._writer.write(topic, bytes(data), int(log_time_ns))
            self.messages += 1
        except (BagError, OSError) as exc:
            self._fail(exc)

    def would_keep(self, topic: str, stamp_ns: int) -> bool:
        """Whether a message of ``topic`` stamped ``stamp_ns`` would be kept (decimation), without writing it."""
        return self._decimator.would_keep(topic, stamp_ns)

    def keep_planner(self) -> Callable[[str, int], bool]:
        """
        Plan what the recorder keeps of messages not built yet.

        ``keep(topic, stamp_ns)`` for messages not built yet: what the recorder will keep of them if they
        are written in the order asked (a replay builds a prediction's trajectories only then).
        """
        return self._decimator.planner().keep

    def write(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Record a message object (serialized exactly, :mod:`..bag.cdr`) or its CDR bytes."""
        if topic in self._decimator and not self._decimator.keep(
                topic, message_stamp_ns(msg, log_time_ns, self._stamp_offsets.get(topic, 0))):
            return
        if self._queue is not None:
            self._put(topic, msg, log_time_ns)
        elif isinstance(msg, (bytes, bytearray)):
            self._write_now(topic, msg, log_time_ns)
        elif self._writer is not None:
            self._write_now(topic, cdr.serialize(msg), log_time_ns)

    def close(self) -> None:
        """Write what is queued, then finalize the bag (footer, metadata.yaml)."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
            self._queue = None
        if self._writer is not None:
            try:
                self._writer.close()
                self.state = "closed"
            except (BagError, OSError) as exc:
                self._fail(exc)
            self._writer = None

    def status(self):
        """Return a ``DiagnosticStatus`` of the recording."""
        values = {"path": self.path, "state": self.state, "messages": self.messages, "errors": self.errors,
                  "dropped_queue_full": self.dropped,
                  "queued": 0 if self._queue is None else self._queue.qsize()}
        if self.state == "recording":
            return cv.status("floating_body: recorder", 0, f"recording to {self.path}", values)
        if self.state.startswith("stopped"):
            return cv.status("floating_body: recorder", 2, self.state, values)
        return cv.status("floating_body: recorder", 0, self.state, values)
