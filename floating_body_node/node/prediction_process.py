"""
The live node's predictions in a process of their own, at low CPU priority.

A prediction over the horizon takes milliseconds (2-5 ms at a 0.01 s step).
In a thread of the node it shares the interpreter with the sample callbacks:
each time a callback gives up the interpreter lock (every publish does) it
waits for the prediction to give it back, and at 100 Hz input that put the
round trip's p99 at twice the echo node's (README, "Latency").  Here a child
process (``python -m floating_body_node.node.prediction_process``) holds a
pipeline of its own, built from the node's database, fitted radiation model
and parameters, and the node sends it per prediction only what changes:
:class:`.topics.PredictionRequest` (the confirmed state, the latest
samples, the AR fit: 15 kB at a 0.05 s step, 72 kB at 0.01 s).  The child makes the messages with
:meth:`.pipeline.VesselPipeline.predict_request`, the same code and
arithmetic as in the node (tested byte for byte), and sends their CDR bytes
back; the node publishes and records them.

Parameter changes go to the child in the order the node took them among the
requests, so that each prediction uses the parameters of its own sample.
The child runs at ``nice`` 19: it gets the CPU that the node and its
subscribers leave, and still a share when the machine is saturated.

Frames both ways: a 4-byte little-endian length, then a pickle.  The node
sends ``("start", params, database, radiation)``, ``("predict", request,
now_ns)`` and ``("set", changes)``; the child answers ``("ready", seconds)``,
``("result", now_ns, messages, seconds, lift_window, error, payload_path)`` per request
(``error`` the reason a prediction failed, else None), ``("error", text)``
for a parameter change it could not apply and ``("fatal", text)`` if it
cannot start.
The child is in a session of its own (a Ctrl-C reaches the node only) and
ends when the node closes the pipe or dies.
"""

from __future__ import annotations

import fcntl
import os
import pickle
import signal
import struct
import subprocess
import sys
import threading
import time
from typing import Any, Callable

LENGTH = struct.Struct("<I")
_PIPE_SIZE = 1 << 20                     # a request (72 kB at a 0.01 s step) goes in one write
#: The child's CPU priority (``nice``: 19 is the lowest).
CHILD_NICE = 19


def one_blas_thread() -> None:
    """
    From now on, numpy's BLAS in this process runs in the calling thread only.

    OpenBLAS splits a large enough product (the node's per-sample nowcast
    sums 8,851 taps at a 0.01 s step, a prediction far more) over every
    core and then keeps its helper threads spinning for a while.  On a
    2-core machine that takes the core the subscribers and the other
    process need: at 100 Hz the round trip's p99 was 1.3-1.4 times the echo
    node's with OpenBLAS's threads, 1.0-1.2 with one (README, "Latency").
    Both the node and its prediction process call this once they are built
    (the start-up, the radiation fit and the matrices, keeps all threads).
    """
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def _write_frame(stream, obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(LENGTH.pack(len(data)))
    stream.write(data)
    stream.flush()


def _read_frame(stream) -> Any | None:
    """Read the next frame's object, or None at the end of the stream."""
    head = stream.read(LENGTH.size)
    if len(head) < LENGTH.size:
        return None
    (length,) = LENGTH.unpack(head)
    data = stream.read(length)
    if len(data) < length:
        return None
    return pickle.loads(data)


class PredictionProcess:
    """
    The child that makes the node's predictions.

    Parameters
    ----------
    pipeline
        The node's pipeline: the child builds its own from its parameters,
        database and radiation model.
    on_result
        Called in a reader thread with ``(messages, now_ns, seconds,
        lift_window)`` for each prediction made, in order; the prediction's
        payload path goes to ``pipeline.take_payload_path`` just before (the
        node's scenes draw it).
    on_failure
        Called in the reader thread with the reason when the child stops
        (cannot start, crashed): the node then predicts in a thread.
    log
        Called with (level, message).

    """

    def __init__(self, pipeline, on_result: Callable[[list, int, float, Any], None],
                 on_failure: Callable[[str], None], log: Callable[[str, str], None] | None = None) -> None:
        self.log = log or (lambda level, message: None)
        self._on_result = on_result
        self._on_failure = on_failure
        self._pipeline = pipeline
        self.state = "starting"
        self.errors = 0
        self.made = 0
        self.startup_s = float("nan")
        self._proc = subprocess.Popen([sys.executable, "-m", "floating_body_node.node.prediction_process"],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, start_new_session=True)
        try:
            fcntl.fcntl(self._proc.stdin.fileno(), fcntl.F_SETPIPE_SZ, _PIPE_SIZE)
        except OSError:
            pass                                     # a smaller pipe: a request takes two writes
        self._lock = threading.Lock()
        self._send(("start", pipeline.params, pipeline.db, pipeline.radiation))
        self._reader = threading.Thread(target=self._read, daemon=True, name="prediction-results")
        self._reader.start()

    @property
    def running(self) -> bool:
        """Return True while the child takes requests (also while it is still building its pipeline)."""
        return self.state in ("starting", "running")

    @property
    def pid(self) -> int:
        return self._proc.pid

    def _send(self, obj: Any) -> bool:
        with self._lock:
            if not self.running:
                return False
            try:
                _write_frame(self._proc.stdin, obj)
                return True
            except (BrokenPipeError, OSError, ValueError) as exc:
                self._stop(f"the prediction process ended ({exc})")
                return False

    def submit(self, request, now_ns: int) -> bool:
        """Send a :class:`.topics.PredictionRequest`; False if the child is not running."""
        return self._send(("predict", request, int(now_ns)))

    def set_parameters(self, changes: dict[str, Any]) -> bool:
        """Pass on parameter changes the node took (after the requests sent before them)."""
        return self._send(("set", dict(changes)))

    def prepare_parameters(self, changes: dict[str, Any]) -> bool:
        """Pass on parameter changes the node accepted: the child makes their matrices until they are taken."""
        return self._send(("prepare", dict(changes)))

    def _stop(self, reason: str) -> None:
        if self.running:
            self.state = f"stopped: {reason}"
            self._on_failure(reason)

    def _read(self) -> None:
        stream = self._proc.stdout
        while True:
            try:
                frame = _read_frame(stream)
            except Exception as exc:  # noqa: BLE001 - a garbled frame: the child is not to be trusted
                frame = ("fatal", f"unreadable answer ({type(exc).__name__}: {exc})")
            if frame is None:
                if self.state != "closed":
                    self._stop(f"the prediction process ended (exit code {self._proc.poll()})")
                return
            kind = frame[0]
            if kind == "ready":
                self.startup_s = float(frame[1])
                if self.state == "starting":
                    self.state = "running"
            elif kind == "result":
                _, now_ns, messages, seconds, window, error, path = frame
                self._pipeline.take_payload_path(path)
                if error is None:
                    self.made += 1
                else:
                    self.errors += 1
                    self.log("error", f"prediction failed: {error}")
                self._on_result(messages, now_ns, seconds, window)
            elif kind == "error":
                self.errors += 1
                self.log("error", f"the prediction process: {frame[1]}")
            elif kind == "fatal":
                self._stop(str(frame[1]))
                return

    def close(self, timeout: float = 10.0) -> None:
        """Let the child finish what it was sent, then end it."""
        with self._lock:
            was = self.state
            self.state = "closed"
            try:
                self._proc.stdin.close()
            except OSError:
                pass
        try:
            self._proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._reader.join(timeout)
        if was.startswith("stopped"):
            self.state = was

    def values(self) -> dict[str, Any]:
        """Return what /diagnostics says of it."""
        return {"prediction_process": self.state, "prediction_process_pid": self._proc.pid,
                "prediction_process_startup_s": self.startup_s, "prediction_process_errors": self.errors}


def _child() -> int:
    """Run the prediction process: requests from stdin, results on the stdout it was started with."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)           # it ends when the node closes the pipe
    results = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)                  # whatever a library prints goes to stderr, not into the frames
    requests = sys.stdin.buffer
    t0 = time.perf_counter()
    start = _read_frame(requests)
    if start is None:
        return 0
    try:
        from .pipeline import VesselPipeline

        _, params, database, radiation = start
        pipeline = VesselPipeline(params, database=database, radiation=radiation)
    except Exception as exc:  # noqa: BLE001 - said to the node, which then predicts in a thread
        _write_frame(results, ("fatal", f"cannot build the pipeline: {type(exc).__name__}: {exc}"))
        return 1
    try:
        os.nice(CHILD_NICE)
    except OSError:
        pass
    one_blas_thread()
    from .parameter_changes import PendingChanges

    pending = PendingChanges(pipeline)            # changes accepted by the node, made here meanwhile
    _write_frame(results, ("ready", time.perf_counter() - t0))
    while True:
        frame = _read_frame(requests)
        if frame is None:
            return 0                                        # the node closed the pipe (or died)
        try:
            if frame[0] == "predict":
                _write_frame(results, _predict(pipeline, *frame[1:]))
            elif frame[0] == "prepare":
                try:
                    pending.accept(frame[1])
                except Exception as exc:  # noqa: BLE001 - said to the node; made at "set" instead
                    _write_frame(results, ("error", f"parameter change {frame[1]} not made ahead here: "
                                                    f"{type(exc).__name__}: {exc}"))
            elif frame[0] == "set":
                try:
                    if not pending.adopt_next(frame[1]):
                        pipeline.set_parameters(frame[1])
                except Exception as exc:  # noqa: BLE001 - said to the node; the next requests still go
                    _write_frame(results, ("error", f"parameter change {frame[1]} failed here: "
                                                    f"{type(exc).__name__}: {exc}"))
        except BrokenPipeError:
            return 0


def _predict(pipeline, request, now_ns: int) -> tuple:
    """Make a ``result`` frame: one request's messages (CDR bytes), time, lift window or error, payload path."""
    t1 = time.perf_counter()
    try:
        messages, lift_window, payload_path = pipeline.answer_request(request)
        messages = [(topic, bytes(msg)) for topic, msg in messages]
    except Exception as exc:  # noqa: BLE001 - one failed prediction is reported; the next may go
        return ("result", now_ns, [], time.perf_counter() - t1, None, f"{type(exc).__name__}: {exc}", None)
    return ("result", now_ns, messages, time.perf_counter() - t1, lift_window, None, payload_path)


if __name__ == "__main__":
    sys.exit(_child())
