"""
A computation run in a thread of its own, or at once: the one shape of every background job here.

The node runs its slow work (a forecast refit, a model estimate, the matrices
of a run-time change) in threads so that the sample callbacks keep their
pace; a replay runs the same work at once.  Both take the result at the same
step of the input, so a run gives the same numbers whichever way it ran.
"""

from __future__ import annotations

import atexit
import threading
import weakref
from typing import Callable, Generic, TypeVar

__all__ = ["Background"]

T = TypeVar("T")

#: How long the interpreter's exit waits for each computation still running [s].
EXIT_WAIT_S = 10.0

_running: "weakref.WeakSet[threading.Thread]" = weakref.WeakSet()


@atexit.register
def _finish_running() -> None:
    """
    Let the computations still running end before the interpreter does.

    Their threads are daemons (a node that stops does not wait for a fit it no longer needs), but one
    stopped inside scipy's FFT, whose C++ worker pool is torn down at exit, aborts the process
    ("terminate called without an active exception").
    """
    for thread in list(_running):
        thread.join(EXIT_WAIT_S)


class Background(Generic[T]):
    """
    ``compute()`` in a daemon thread named ``name`` (``background``), else at once; :meth:`result` gives its value.

    ``deferred`` (not in the background): run when :meth:`result` is first called instead, so
    that it runs where the value is taken.  What ``compute`` raised is raised again by
    :meth:`result`, where the value is taken.
    """

    def __init__(self, compute: Callable[[], T], background: bool, name: str = "background",
                 deferred: bool = False) -> None:
        self._value: T | None = None
        self._error: BaseException | None = None
        self._deferred: Callable[[], None] | None = None

        def run() -> None:
            try:
                self._value = compute()
            except BaseException as exc:          # raised again where the result is taken
                self._error = exc

        self._thread: threading.Thread | None = None
        if background:
            self._thread = threading.Thread(target=run, name=name, daemon=True)
            self._thread.start()
            _running.add(self._thread)
        elif deferred:
            self._deferred = run
        else:
            run()

    @property
    def done(self) -> bool:
        """Whether the computation has ended (:meth:`result` would not wait)."""
        return self._deferred is None and (self._thread is None or not self._thread.is_alive())

    def result(self) -> T:
        """Wait for the computation; return its value, or raise what it raised."""
        if self._deferred is not None:
            run, self._deferred = self._deferred, None
            run()
        if self._thread is not None:
            self._thread.join()
        if self._error is not None:
            raise self._error
        return self._value
