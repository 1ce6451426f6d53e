"""
The task engine: a Dask ``LocalCluster`` by default, an existing cluster by its scheduler's address.

``workers`` > 0 starts a ``distributed.LocalCluster`` of that many worker
processes of one thread each (the nanny gives each one BLAS thread:
``distributed.nanny.pre-spawn-environ``); ``scheduler`` (``tcp://HOST:PORT``)
sends the same tasks to a running ``dask scheduler`` and its ``dask worker``
processes (which need this package and its dependencies installed);
``workers = 0`` runs the tasks one after another in this process (no Dask).

The results go to ``on_result`` as they finish, in whatever order; a task
that raises, or whose worker died, reaches ``on_result`` as its exception.
What a task computes must not depend on where it runs: the callers give every
task its own seeds, and numpy's BLAS runs on one thread inside every task
(:func:`one_thread`), so the numbers are the same on one worker or many.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
import uuid
from typing import Any, Callable, Iterator, Sequence

from ..core.errors import FloatingBodyError


class EngineError(FloatingBodyError):
    """The cluster cannot be started or reached (the message says how to fix it)."""


def default_workers() -> int:
    """Return the machine's cores (the default ``--workers``)."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Run numpy's BLAS on one thread for the duration (the same round-off wherever a task runs)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """Open a ``distributed.Client`` on the scheduler at ``scheduler``, or on a new LocalCluster of ``workers``."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise EngineError("the Dask engine needs the 'dask' and 'distributed' packages: "
                          "pip install dask distributed") from None
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise EngineError(f"cannot reach the Dask scheduler at {scheduler} ({exc}): start one with "
                              "'dask scheduler' and workers with 'dask worker ADDRESS --nthreads 1'") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = default_workers() if workers is None else int(workers)
    if n < 1:
        raise EngineError(f"--workers must be >= 1 for a LocalCluster, found {n}")
    # the nanny sets OMP/OPENBLAS/MKL_NUM_THREADS, PYTHONHASHSEED and more in this process's environment
    # for its workers and leaves them: processes started here later (the node's prediction process)
    # would inherit them, so the environment is put back as it was
    environment = dict(os.environ)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()
        os.environ.clear()
        os.environ.update(environment)


class ProgressBar:
    """A one-line progress bar on stderr: tasks done, failed, elapsed and the time left."""

    def __init__(self, total: int, label: str, enabled: bool) -> None:
        self.total, self.label, self.enabled = max(int(total), 1), label, enabled
        self.t0 = time.perf_counter()

    def update(self, done: int, failed: int = 0) -> None:
        """Redraw with ``done`` tasks finished, ``failed`` of them failed."""
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.t0
        left = elapsed / done * (self.total - done) if done else float("nan")
        filled = 25 * done // self.total
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (25 - filled)}] {done}/{self.total}"
                         f"{f' ({failed} failed)' if failed else ''} {elapsed:6.1f} s, ~{left:.0f} s left ")
        sys.stderr.flush()

    def close(self) -> None:
        """End the line."""
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def run_tasks(func: Callable[..., Any], items: Sequence[Any], shared: Sequence[Any] = (), *,
              workers: int | None = None, scheduler: str | None = None, client=None,
              on_result: Callable[[int, Any, BaseException | None], None],
              names: Sequence[str] | None = None, progress: ProgressBar | None = None) -> None:
    """
    Run ``func(item, *shared)`` for every item; ``on_result(index, result, error)`` as each finishes.

    ``shared`` (a database, a fitted model) goes to each worker once (scattered
    with ``broadcast``), not with every task.  ``client``: an open
    ``distributed.Client`` (else one of :func:`dask_client`); ``workers = 0``
    and no scheduler: in this process.
    """
    failed = 0

    def report(index: int, result: Any, error: BaseException | None) -> None:
        nonlocal failed
        failed += error is not None
        on_result(index, result, error)
        if progress is not None:
            progress.update(done, failed)

    done = 0
    if client is None and workers == 0 and not scheduler:
        for index, item in enumerate(items):
            try:
                result, error = func(item, *shared), None
            except Exception as exc:  # noqa: BLE001 - a failed task is reported, the others go on
                result, error = None, exc
            done += 1
            report(index, result, error)
        return
    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(dask_client(workers, scheduler))
        from distributed import as_completed

        scattered = [client.scatter(value, broadcast=True, hash=False) for value in shared]
        token = uuid.uuid4().hex[:8]
        names = names or [str(i) for i in range(len(items))]
        futures = {client.submit(func, item, *scattered, key=f"{name}-{token}", pure=False): index
                   for index, (item, name) in enumerate(zip(items, names))}
        for future in as_completed(futures):
            index = futures[future]
            try:
                result, error = future.result(), None
            except Exception as exc:  # noqa: BLE001 - a task that raised or whose worker died
                result, error = None, exc
            done += 1
            report(index, result, error)
            future.release()
