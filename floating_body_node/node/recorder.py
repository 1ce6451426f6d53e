"""The node's recorder: what it receives and what it publishes, into a rosbag2-layout MCAP bag.

A thin guard over :class:`..bag.writer.BagWriter`: a failure (unwritable
directory, full disk) stops the recording, says why on /diagnostics and in the
log, and never stops the node; what was flushed before stays readable.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Any, Callable

from ..bag import cdr
from ..bag.writer import BagError, BagWriter
from . import conversions as cv

# as rosbag2 records them: reliable, volatile, keep-last 10 (publisher side)
RELIABLE = {"history": 1, "depth": 10, "reliability": 1, "durability": 2}
BEST_EFFORT = {"history": 1, "depth": 100, "reliability": 2, "durability": 2}


def default_bag_path(now: _dt.datetime | None = None) -> str:
    """``floating_body_YYYY_MM_DD-HH_MM_SS`` in the working directory (UTC), as ``ros2 bag record`` names bags."""
    now = now or _dt.datetime.now(_dt.timezone.utc)
    return now.strftime("floating_body_%Y_%m_%d-%H_%M_%S")


class Recorder:
    """Records topics into one bag; ``state`` is 'off', 'recording', 'stopped: <why>' or 'closed'.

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
    """

    def __init__(self, path: str, topics: dict[str, str], *, compression: str = "zstd",
                 max_file_size_bytes: int = 0, max_duration_s: float = 0.0, flush_interval_s: float = 1.0,
                 log: Callable[[str, str], None] | None = None, qos: dict[str, dict] | None = None) -> None:
        self.path = str(Path(path))
        self.log = log or (lambda level, message: None)
        self.messages = 0
        self.errors = 0
        self.state = "off"
        self._writer: BagWriter | None = None
        try:
            self._writer = BagWriter(self.path, compression=compression, max_file_size_bytes=max_file_size_bytes,
                                     max_duration_s=max_duration_s, flush_interval_s=flush_interval_s)
            for name, type_name in topics.items():
                profile = (qos or {}).get(name, RELIABLE)
                self._writer.add_topic(name, type_name, offered_qos_profiles=[profile])
            self.state = "recording"
        except (BagError, OSError) as exc:
            self._fail(exc)

    @property
    def recording(self) -> bool:
        """True while messages are written."""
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

    def write_raw(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Record serialized CDR bytes (as received)."""
        if self._writer is None:
            return
        try:
            self._writer.write(topic, bytes(data), int(log_time_ns))
            self.messages += 1
        except (BagError, OSError) as exc:
            self._fail(exc)

    def write(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Record a message object (serialized exactly, :mod:`..bag.cdr`)."""
        if self._writer is None:
            return
        self.write_raw(topic, cdr.serialize(msg), log_time_ns)

    def close(self) -> None:
        """Finalize the bag (footer, metadata.yaml)."""
        if self._writer is not None:
            try:
                self._writer.close()
                self.state = "closed"
            except (BagError, OSError) as exc:
                self._fail(exc)
            self._writer = None

    def status(self):
        """A ``DiagnosticStatus`` of the recording."""
        values = {"path": self.path, "state": self.state, "messages": self.messages, "errors": self.errors}
        if self.state == "recording":
            return cv.status("floating_body: recorder", 0, f"recording to {self.path}", values)
        if self.state.startswith("stopped"):
            return cv.status("floating_body: recorder", 2, self.state, values)
        return cv.status("floating_body: recorder", 0, self.state, values)
