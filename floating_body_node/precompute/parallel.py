"""
The BEM precompute on the Dask engine: blocks of frequencies, and the loading conditions, as tasks.

``floating-body precompute CASE... --workers N | --scheduler ADDRESS`` solves
the same problems as the serial run (:func:`.bem.run_bem`), split into
contiguous blocks of frequencies, about two per worker (:data:`TASKS_PER_WORKER`),
each block a task; with several case files (loading conditions) every case's
blocks are queued together.  The blocks are joined in frequency order
(:func:`merge_blocks`), so the database is the serial one to round-off
(each frequency is solved alone in both; only the BLAS threads differ).

Capytaine's memory: in 3.0.0 its block-circulant matrices memoize their
conversions in class-level caches that hold every matrix ever built (see
:func:`.bem._clear_solver_caches`, which clears what it can; without it a
150-frequency sweep of the crane barge ran out of 24 GB).  So that nothing a
task leaves behind can accumulate in a long-lived worker, each task runs its
block in a Python process of its own (``python -m
floating_body_node.precompute.parallel IN OUT``), started for the task and
ended with it: the worker's memory goes back to the system after every block,
and a task's peak is that of one block (the precompute's "peak memory" line
gives the largest over the tasks).  The cost is one Capytaine import and one mesh per task (about
2 s), and one infinite-frequency radiation solve per task (the first block's
``A_inf`` is kept; they are all the same).

Data moved per task: the settings and the block's frequencies in (< 10 kB,
mode shapes included), and its coefficients out: ``(n_b^2 (2 + 2 s) +
n_heading (n_b + 5 s) 4) 8`` bytes per frequency, ``s`` the sections (for the
crane barge 6 modes, 24 headings, no sections: 5 kB per frequency).
"""

from __future__ import annotations

import pickle
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .bem import BemResult

#: Tasks per worker: blocks small enough to balance the load, large enough that a task's start (a Python
#: process, the Capytaine import, the mesh, the infinite-frequency solve) stays a small part of it.
TASKS_PER_WORKER = 2
#: The arrays of :class:`.bem.BemResult` that run along the frequencies (axis 0).
_PER_FREQUENCY = ("omega", "added_mass", "radiation_damping", "excitation", "froude_krylov", "section_added_mass",
                  "section_radiation_damping", "section_excitation", "section_froude_krylov")


def frequency_blocks(omega: np.ndarray, n_blocks: int) -> list[np.ndarray]:
    """``omega`` cut into ``n_blocks`` contiguous blocks of nearly equal length (none empty)."""
    omega = np.asarray(omega, dtype=float)
    return [b for b in np.array_split(omega, max(1, min(int(n_blocks), len(omega)))) if len(b)]


def merge_blocks(parts: Sequence[BemResult], wall_time_s: float) -> BemResult:
    """Join the blocks into the result of the whole sweep from its blocks (in frequency order)."""
    parts = sorted(parts, key=lambda p: float(p.omega[0]))
    first = parts[0]
    joined: dict[str, Any] = {}
    for name in first.__dataclass_fields__:
        value = getattr(first, name)
        if name in _PER_FREQUENCY and value is not None:
            joined[name] = np.concatenate([getattr(p, name) for p in parts], axis=0)
        else:
            joined[name] = value
    joined["wall_time_s"] = wall_time_s
    joined["peak_rss_mb"] = max(p.peak_rss_mb for p in parts)
    return BemResult(**joined)


def solve_block(spec: dict[str, Any]) -> BemResult:
    """Run the task: :func:`.bem.run_bem` of ``spec`` (its keyword arguments) in a Python process of its own."""
    with tempfile.TemporaryDirectory(prefix="floating_body_bem_") as tmp:
        spec_path, result_path = Path(tmp) / "spec.pickle", Path(tmp) / "result.pickle"
        spec_path.write_bytes(pickle.dumps(spec))
        proc = subprocess.run([sys.executable, "-m", "floating_body_node.precompute.parallel", str(spec_path),
                               str(result_path)], capture_output=True, text=True)
        if not result_path.exists():
            raise RuntimeError(f"the BEM process of {len(spec['omega'])} frequencies from {spec['omega'][0]:g} "
                               f"rad/s ended with exit code {proc.returncode} and no result: "
                               f"{proc.stderr.strip()[-2000:]}")
        outcome = pickle.loads(result_path.read_bytes())   # noqa: S301 - written by our own child process
    if isinstance(outcome, BaseException):
        raise outcome
    return outcome


class DaskBem:
    """:func:`.bem.run_bem` with the same arguments, its frequencies solved as tasks on a Dask client."""

    def __init__(self, client, tasks_per_worker: int = TASKS_PER_WORKER) -> None:
        self.client = client
        self.tasks_per_worker = tasks_per_worker

    @property
    def n_workers(self) -> int:
        """Workers of the cluster now (at least 1)."""
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def __call__(self, hull, centre_of_gravity, settings, *, rho: float, g: float, omega: np.ndarray | None = None,
                 progress: Callable[[int, int, float], None] | None = None, flexible_modes=(),
                 sections: Sequence[float] = (), section_axis: tuple[float, float] = (0.0, 0.0)) -> BemResult:
        """Solve as :func:`.bem.run_bem` does, by blocks of frequencies on the cluster."""
        from distributed import as_completed

        t0 = time.perf_counter()
        omega = settings.omega if omega is None else np.asarray(omega, dtype=float)
        blocks = frequency_blocks(omega, self.tasks_per_worker * self.n_workers)
        common = dict(hull=hull, centre_of_gravity=tuple(centre_of_gravity), settings=settings, rho=rho, g=g,
                      flexible_modes=list(flexible_modes), sections=list(sections), section_axis=section_axis)
        futures = [self.client.submit(solve_block, {**common, "omega": block}, pure=False) for block in blocks]
        parts, done = [], 0
        for future in as_completed(futures):
            part = future.result()
            parts.append(part)
            done += len(part.omega)
            future.release()
            if progress is not None:
                progress(done, len(omega), time.perf_counter() - t0)
        return merge_blocks(parts, time.perf_counter() - t0)


def precompute_on_dask(case_paths: Sequence[str | Path], output: str | Path, *, workers: int | None = None,
                       scheduler: str | None = None, **options) -> list[Path]:
    """
    :func:`.run.precompute` of each case file, the BEM tasks of all of them on one Dask cluster.

    One case file: ``output`` is the database file.  Several (loading
    conditions): ``output`` is a directory, each database ``<case stem>.npz``.
    ``options``: the keyword arguments of :func:`.run.precompute`.
    """
    from ..core.errors import CaseError
    from ..operability.engine import dask_client
    from .run import precompute

    paths = [Path(p) for p in case_paths]
    if len(paths) == 1:
        outputs = [Path(output)]
    else:
        stems = [p.stem for p in paths]
        if len(set(stems)) != len(stems):
            raise CaseError(f"the case files must have different names, found {', '.join(map(str, paths))}")
        Path(output).mkdir(parents=True, exist_ok=True)
        outputs = [Path(output) / f"{stem}.npz" for stem in stems]
    with dask_client(workers, scheduler) as client:
        bem = DaskBem(client)
        if len(paths) == 1:
            return [precompute(paths[0], outputs[0], run_bem_with=bem, **options)]
        # each case waits on its own tasks in a thread of its own, so every case's blocks are queued at once
        with ThreadPoolExecutor(max_workers=len(paths)) as pool:
            jobs = [pool.submit(precompute, p, o, run_bem_with=bem, **options) for p, o in zip(paths, outputs)]
            return [job.result() for job in jobs]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry of a task's process: solve the pickled arguments ``IN`` and pickle the result (or error) to ``OUT``."""
    spec_path, result_path = (sys.argv[1:] if argv is None else argv)[:2]
    spec = pickle.loads(Path(spec_path).read_bytes())   # noqa: S301 - written by solve_block
    from .bem import run_bem

    try:
        outcome: Any = run_bem(spec.pop("hull"), spec.pop("centre_of_gravity"), spec.pop("settings"), **spec)
    except Exception as exc:  # noqa: BLE001 - handed back to the task, which raises it
        outcome = exc
    Path(result_path).write_bytes(pickle.dumps(outcome))
    return 0


if __name__ == "__main__":
    sys.exit(main())
