"""
The live node's recorder in a process of its own: the callbacks only write bytes into a pipe.

Writing a bag (MCAP records, zstd, fsync, metadata.yaml) is Python work that,
in the node's process, would share the interpreter with the callbacks. Here
the node frames each recorded message (topic index, log time, CDR bytes) into
a pipe; a child process (``python -m floating_body_node.node.recorder_process``)
runs the same :class:`.recorder.Recorder` over :class:`..bag.writer.BagWriter`.

The frames are sent in batches, every ``send_interval_s`` (0.1 s) or 256 kB:
a write per message would wake the child at every sample, and on a 2-core
machine the child's work then competes with the node and its subscribers
exactly when a sample's outputs go out.  A SIGKILL of the node loses what it
had not sent yet, at most ``send_interval_s`` of messages.

The child is in a session of its own: a Ctrl-C in the terminal reaches the
node, which closes the pipe; the child then finalizes the bag and exits. If
the node dies (SIGKILL), the child sees the pipe close and finalizes the bag
too: what the node had sent is kept, with a footer. The child reports its
state on its stdout, one line a second, which the node shows on /diagnostics.
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import struct
import subprocess
import sys
import threading
import time
from typing import Any, Callable

from ..bag import cdr
from ..bag.writer import _qos_to_dict
from . import conversions as cv
from .recorder import Decimator, Recorder, message_stamp_ns, stamp_offsets, with_decimation

FRAME = struct.Struct("<HqI")            # topic index, log time [ns], length of the CDR bytes
_PIPE_SIZE = 1 << 20                     # the pipe's buffer [bytes] (Linux default max)
_MAX_PENDING = 64 << 20                  # bytes kept in the node while the child is behind
_BATCH_BYTES = 256 << 10                 # send at once when this much is waiting


class RecorderProcess:
    """Same interface as :class:`.recorder.Recorder` (write_raw, write, would_keep, close, status)."""

    def __init__(self, path: str, topics: dict[str, str], *, compression: str = "zstd",
                 max_file_size_bytes: int = 0, max_duration_s: float = 0.0, flush_interval_s: float = 1.0,
                 log: Callable[[str, str], None] | None = None, qos: dict[str, list] | None = None,
                 custom_data: dict[str, str] | None = None, decimate: dict[str, float] | None = None,
                 send_interval_s: float = 0.1) -> None:
        self.path = str(path)
        self.send_interval_s = float(send_interval_s)
        # True: a write sends the batch once it is due; the node sets False and sends it itself between
        # samples (flush_pending), so that the writer never wakes while a sample's outputs go out
        self.send_inline = True
        self._last_send = time.monotonic()
        self.log = log or (lambda level, message: None)
        self.messages = 0
        self.errors = 0
        self.dropped = 0
        self.state = "recording"
        self._child_messages = 0
        self._names = list(topics)
        self._index = {name: i for i, name in enumerate(self._names)}
        self._decimator = Decimator({t: p for t, p in (decimate or {}).items() if t in topics})
        self._stamp_offsets = stamp_offsets(topics)
        config = {
            "path": self.path,
            "topics": [[name, topics[name], [_qos_to_dict(p) for p in (qos or {}).get(name) or []] or None]
                       for name in self._names],
            "compression": compression, "max_file_size_bytes": int(max_file_size_bytes),
            "max_duration_s": float(max_duration_s), "flush_interval_s": float(flush_interval_s),
            "custom_data": with_decimation(custom_data, self._decimator) or {},
        }
        self._proc = subprocess.Popen([sys.executable, "-m", "floating_body_node.node.recorder_process",
                                       json.dumps(config)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      start_new_session=True, text=False)
        self._fd = self._proc.stdin.fileno()
        try:
            fcntl.fcntl(self._fd, fcntl.F_SETPIPE_SZ, _PIPE_SIZE)
        except OSError:
            pass                                    # a smaller pipe only means more buffering here
        os.set_blocking(self._fd, False)
        self._out = bytearray()
        self._lock = threading.Lock()
        self._reported = False
        self._reader = threading.Thread(target=self._read_status, daemon=True, name="recorder-status")
        self._reader.start()

    @property
    def recording(self) -> bool:
        """Return True while the child writes."""
        return self.state == "recording"

    def _read_status(self) -> None:
        for raw in self._proc.stdout:
            line = raw.decode("utf-8", "replace").strip()
            state, _, count = line.rpartition(" messages ")
            if not state.startswith("state "):
                continue
            self._child_messages = int(count) if count.isdigit() else self._child_messages
            state = state[len("state "):]
            if state.startswith("stopped") and not self._reported:
                self._reported = True
                self.errors += 1
                self.log("error", f"recording to {self.path} {state}; the node goes on without recording")
            if self.state != "closed":
                self.state = state

    def would_keep(self, topic: str, stamp_ns: int) -> bool:
        """Whether a message stamped ``stamp_ns`` would be kept (decimation), without writing it."""
        return self._decimator.would_keep(topic, stamp_ns)

    def write_raw(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Send serialized CDR bytes to the writer process."""
        if self.state != "recording":
            return
        with self._lock:
            if len(self._out) > _MAX_PENDING:
                self.dropped += 1
                return
            self._out += FRAME.pack(self._index[topic], int(log_time_ns), len(data))
            self._out += data
            self.messages += 1
            if len(self._out) >= _BATCH_BYTES or (self.send_inline and
                                                  time.monotonic() - self._last_send >= self.send_interval_s):
                self._send()

    @property
    def send_due(self) -> bool:
        """Return True when a batch waits longer than ``send_interval_s`` (the node then sends it at a quiet moment)."""
        return bool(self._out) and time.monotonic() - self._last_send >= self.send_interval_s

    def _send(self) -> None:
        self._last_send = time.monotonic()
        try:
            while self._out:
                n = os.write(self._fd, self._out)
                del self._out[:n]
        except BlockingIOError:
            pass                                    # the pipe is full: the rest goes with the next write
        except (BrokenPipeError, OSError) as exc:
            self._out.clear()
            if self.state == "recording":
                self.state = f"stopped: the recorder process ended ({exc})"
                self.errors += 1
                self.log("error", f"recording to {self.path} stopped: {exc}; the node goes on without recording")

    def write(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """Record a message object or its CDR bytes (decimated topics: one per period of their stamp)."""
        if topic in self._decimator and not self._decimator.keep(
                topic, message_stamp_ns(msg, log_time_ns, self._stamp_offsets.get(topic, 0))):
            return
        self.write_raw(topic, msg if isinstance(msg, (bytes, bytearray)) else cdr.serialize(msg), log_time_ns)

    def flush_pending(self) -> None:
        """Pass on what is waiting: a batch not sent yet, or what a full pipe held back (called from a timer)."""
        with self._lock:
            if self._out and self.state == "recording":
                self._send()

    def close(self, timeout: float = 60.0) -> None:
        """Send what is left, close the pipe, wait for the child to finalize the bag."""
        with self._lock:
            try:
                os.set_blocking(self._fd, True)
                if self._out and self.state == "recording":
                    os.write(self._fd, bytes(self._out))
                self._out.clear()
            except OSError:
                pass
            try:
                self._proc.stdin.close()
            except OSError:
                pass
        try:
            self._proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self._proc.kill()
        self._reader.join(5)
        if self._proc.returncode == 0 and not self.state.startswith("stopped"):
            self.state = "closed"

    def status(self):
        """Return a ``DiagnosticStatus`` of the recording."""
        values = {"path": self.path, "state": self.state, "messages_sent": self.messages,
                  "messages_written": self._child_messages, "errors": self.errors,
                  "dropped_backlog_full": self.dropped, "backlog_bytes": len(self._out),
                  "writer_pid": self._proc.pid}
        if self.state == "recording":
            return cv.status("floating_body: recorder", 0, f"recording to {self.path}", values)
        if self.state.startswith("stopped"):
            return cv.status("floating_body: recorder", 2, self.state, values)
        return cv.status("floating_body: recorder", 0, self.state, values)


def _child(config_json: str) -> int:
    """Run the writer process: frames from stdin into a bag; state lines on stdout."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)           # it ends when the node closes the pipe
    config = json.loads(config_json)
    names = [t[0] for t in config["topics"]]
    recorder = Recorder(config["path"], {t[0]: t[1] for t in config["topics"]},
                        compression=config["compression"], max_file_size_bytes=config["max_file_size_bytes"],
                        max_duration_s=config["max_duration_s"], flush_interval_s=config["flush_interval_s"],
                        qos={t[0]: t[2] for t in config["topics"] if t[2]},
                        custom_data=config["custom_data"] or None)
    out = sys.stdout

    def report() -> None:
        out.write(f"state {recorder.state} messages {recorder.messages}\n")
        out.flush()

    report()
    stop = threading.Event()

    def reporter() -> None:
        while not stop.wait(1.0):
            report()

    threading.Thread(target=reporter, daemon=True).start()
    stream = sys.stdin.buffer
    header = FRAME.size
    while True:
        head = stream.read(header)
        if len(head) < header:
            break                                            # the node closed the pipe (or died)
        index, log_time, length = FRAME.unpack(head)
        data = stream.read(length)
        if len(data) < length:
            break
        recorder.write_raw(names[index], data, log_time)
    stop.set()
    recorder.close()
    report()
    return 0


if __name__ == "__main__":
    sys.exit(_child(sys.argv[1]))
