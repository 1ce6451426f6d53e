"""
Run-time parameter changes in the live node: checked at once, their matrices made in a worker, taken at a sample.

A new heading, crane payload, damping or station keeping needs the model's
matrices made again (0.3-0.6 s on a small machine); made in the sample
callback they would hold up the samples for as long.  Here a change is checked
in the set-parameters callback (refused there, with the reason, as ros2
expects), made by :meth:`.pipeline.VesselPipeline.prepare_parameters` in a
worker thread, and taken between two samples by
:meth:`.pipeline.VesselPipeline.adopt_parameters` (microseconds; the motions
are continuous across it).  Changes are taken in the order they were accepted;
one accepted while another is being made is checked and made on top of it.
The node records each change in its bag where it was taken, so that a replay
of the bag takes it at the same sample.
"""

from __future__ import annotations

import collections
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Callable

from .configuration import ParameterChange, PreparedChange

__all__ = ["PendingChanges"]


class PendingChanges:
    """
    The changes accepted and not yet taken, in order, each with its matrices being made.

    Parameters
    ----------
    pipeline
        The node's :class:`.pipeline.VesselPipeline`.
    log
        Called with (level, message) when a change accepted could not be made.

    """

    def __init__(self, pipeline, log: Callable[[str, str], None] | None = None) -> None:
        self._pipeline = pipeline
        self._log = log or (lambda level, message: None)
        self._queue: collections.deque[tuple[dict[str, Any], ParameterChange, Future]] = collections.deque()
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="parameters")

    @property
    def pending(self) -> int:
        """Changes accepted and not yet taken."""
        return len(self._queue)

    def accept(self, changes: dict[str, Any]) -> bool:
        """
        Check ``changes`` (on top of those pending) and start making their matrices; False if nothing changes.

        Raises :class:`.parameters.ParameterError` saying why they are refused (nothing is changed).
        """
        after = self._queue[-1][1] if self._queue else None
        change = self._pipeline.check_parameters(changes, after)
        if change is None:
            return False
        previous = self._queue[-1][2] if self._queue else None
        self._queue.append((dict(changes), change, self._worker.submit(self._prepare, change, previous)))
        return True

    def _prepare(self, change: ParameterChange, previous: Future | None) -> PreparedChange:
        # the worker runs one job at a time, in order: the previous change is made by now
        after = None if previous is None else previous.result()
        return self._pipeline.prepare_parameters(change, after)

    def adopt_ready(self) -> list[dict[str, Any]]:
        """
        Take every change whose matrices are made, in order (between samples): the changes taken, as accepted.

        A change that could not be made is logged and dropped (with those made on top of it).
        """
        taken = []
        while self._queue and self._queue[0][2].done():
            changes, _, future = self._queue.popleft()
            try:
                prepared = future.result()
            except Exception as exc:  # noqa: BLE001 - checked but not made: said, the node runs on as it was
                self._log("error", f"parameter change {changes} accepted but not applied: {exc}")
                continue
            self._pipeline.adopt_parameters(prepared)
            taken.append(changes)
        return taken

    def adopt_next(self, changes: dict[str, Any]) -> bool:
        """
        Take the oldest change pending, waiting for its matrices, if it is ``changes``: whether it was.

        The prediction process's route: it makes a change when the node accepts it and takes it
        where the node took it, among the requests.
        """
        if not self._queue or self._queue[0][0] != dict(changes):
            return False
        _, _, future = self._queue.popleft()
        self._pipeline.adopt_parameters(future.result())
        return True

    def wait(self, timeout_s: float | None = None) -> None:
        """Wait until every change accepted so far is made (tests, shutdown); they are taken by :meth:`adopt_ready`."""
        for _, _, future in list(self._queue):
            future.exception(timeout=timeout_s)

    def close(self) -> None:
        """Stop the worker (the changes not made are dropped)."""
        self._worker.shutdown(wait=False, cancel_futures=True)
