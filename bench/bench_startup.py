"""
Where the node's start-up goes, and how long it takes to be ready beside a trivial echo node.

    .venv/bin/python bench/bench_startup.py [--params config/params.yaml] [--runs 3]
                                            [--no-parts] [--no-node]

Parts (in this process, one after the other, as :class:`..node.pipeline.VesselPipeline`
builds them; seconds of wall time):

* ``load_database``: read and validate the ``.npz``;
* ``fit_database``: the radiation fit (:mod:`..core.radiation.fit`);
* ``fitted_radiation (miss)`` and ``(hit)``: the same through the cache of
  :mod:`..core.radiation.cache`, in an empty temporary cache directory: a fit
  and its store, then a load;
* ``Simulator``: the simulator (its excitation filter);
* ``Predictor``: the predictor;
* ``VesselPipeline``: the whole pipeline from a loaded database and fit.

Whole start (processes over DDS on a domain of their own, loopback discovery):
from the start of the process to the moment this process's graph shows the
process's subscription to ``wave_elevation`` (``Node.count_subscribers``),
for the trivial echo node of ``bench_node_latency.py`` and for the
floating_body node (its parameters from ``--params``, recording off), in turn,
echo, node, echo, node (cache hit), ``--runs`` times:

* ``node (no cache)``: the node with an empty radiation cache (a new temporary
  ``FLOATING_BODY_CACHE`` each run: it fits, as at its first start on a new database);
* ``node (cache hit)``: the node with the cache filled beforehand in a temporary directory
  (:func:`..core.radiation.cache.fitted_radiation`: every later start).

Printed: each figure's median and its min-max over the runs, and the median
over the echo's (the target of issue 17: the node ready within 3 times the
echo's time).  The figures go to ``bench/RESULTS.md`` (:mod:`results`).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))
sys.path.insert(0, str(ROOT))
from ros_processes import ros_env  # noqa: E402

from bench_node_latency import ECHO  # noqa: E402

# the node's own entry point (its radiation fit from the cache in FLOATING_BODY_CACHE)
NODE = textwrap.dedent("""
    import sys
    from floating_body_node.node.ros_node import main
    sys.exit(main(sys.argv))
""")


def parts(params_path: Path) -> list[tuple[str, float]]:
    """Time the parts of the pipeline's start-up in this process (seconds)."""
    from floating_body_node.core.database import load_database
    from floating_body_node.core.radiation import cache, fit_database
    from floating_body_node.node import pipeline
    from floating_body_node.node.parameters import load_parameter_file

    out = []
    params = load_parameter_file(params_path)

    t0 = time.perf_counter()
    db = load_database(pipeline.resolve_database(params["database"]))
    out.append(("load_database", time.perf_counter() - t0))

    t0 = time.perf_counter()
    radiation = fit_database(db)
    out.append(("fit_database", time.perf_counter() - t0))

    with tempfile.TemporaryDirectory() as where:
        os.environ[cache.CACHE_ENV] = where
        for label in ("fitted_radiation (miss)", "fitted_radiation (hit)"):
            t0 = time.perf_counter()
            cache.fitted_radiation(db)
            out.append((label, time.perf_counter() - t0))
        del os.environ[cache.CACHE_ENV]

    # the simulator and the predictor as the pipeline builds them: its own classes, timed
    def timed(label: str, cls):
        def build(*args, **kwargs):
            t0 = time.perf_counter()
            obj = cls(*args, **kwargs)
            out.append((label, time.perf_counter() - t0))
            return obj
        return build

    originals = pipeline.Simulator, pipeline.Predictor
    pipeline.Simulator, pipeline.Predictor = timed("Simulator", originals[0]), timed("Predictor", originals[1])
    try:
        t0 = time.perf_counter()
        pipeline.VesselPipeline(params, database=db, radiation=radiation)
        out.append(("VesselPipeline (db, fit given)", time.perf_counter() - t0))
    finally:
        pipeline.Simulator, pipeline.Predictor = originals
    return out


def _start(kind: str, env: dict[str, str], params_path: Path) -> subprocess.Popen:
    if kind == "echo":
        cmd = [sys.executable, "-c", ECHO]
    else:
        cmd = [sys.executable, "-c", NODE, "--ros-args", "--params-file", str(params_path),
               "-p", "record:=false"]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def time_to_subscription(kind: str, env: dict[str, str], params_path: Path, watcher, timeout_s: float = 120.0
                         ) -> float:
    """Seconds from starting the process to its subscription to ``wave_elevation`` in the graph."""
    node, executor = watcher
    t0 = time.perf_counter()
    proc = _start(kind, env, params_path)
    try:
        while time.perf_counter() - t0 < timeout_s:
            if node.count_subscribers("/wave_elevation") > 0:
                return time.perf_counter() - t0
            if proc.poll() is not None:
                raise RuntimeError(f"{kind} exited ({proc.returncode}) before subscribing")
            executor.spin_once(0.005)
        raise RuntimeError(f"{kind} did not subscribe in {timeout_s} s")
    finally:
        proc.terminate()
        proc.wait(30)
        # its subscription must leave the graph before the next start is timed
        t_end = time.perf_counter() + 10.0
        while node.count_subscribers("/wave_elevation") > 0 and time.perf_counter() < t_end:
            executor.spin_once(0.05)


def whole(params_path: Path, runs: int) -> dict[str, list[float]]:
    """Time the echo node's and the node's start to subscription, A B A B (seconds)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from floating_body_node.core.database import load_database
    from floating_body_node.core.radiation import cache
    from floating_body_node.node.parameters import load_parameter_file
    from floating_body_node.node.pipeline import resolve_database

    env = ros_env(211)
    times: dict[str, list[float]] = {"echo": [], "node (no cache)": [], "node (cache hit)": []}
    with tempfile.TemporaryDirectory() as where:
        cached = dict(env, FLOATING_BODY_CACHE=where)
        os.environ[cache.CACHE_ENV] = where
        cache.fitted_radiation(load_database(resolve_database(load_parameter_file(params_path)["database"])))
        del os.environ[cache.CACHE_ENV]
        ctx = rclpy.Context()
        rclpy.init(args=[], context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
        node = rclpy.create_node("startup_bench", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        try:
            for _ in range(runs):
                with tempfile.TemporaryDirectory() as empty:
                    missing = dict(env, FLOATING_BODY_CACHE=empty)
                    for label, run_env, kind in (("echo", env, "echo"), ("node (no cache)", missing, "node"),
                                                 ("echo", env, "echo"), ("node (cache hit)", cached, "node")):
                        times[label].append(time_to_subscription(kind, run_env, params_path, (node, executor)))
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown(context=ctx)
    return times


def main() -> None:
    """Print the parts and the whole start-up."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--params", type=Path, default=ROOT / "config" / "params.yaml")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--no-parts", action="store_true")
    parser.add_argument("--no-node", action="store_true")
    args = parser.parse_args()
    if not args.no_parts:
        print("part                              s")
        for label, seconds in parts(args.params):
            print(f"{label:32s} {seconds:6.2f}")
    if not args.no_node:
        times = whole(args.params, args.runs)
        echo = statistics.median(times["echo"])
        print(f"\nstart to subscription to wave_elevation, s (in turn: echo, node, echo, node (cache hit); "
              f"{args.runs} rounds)")
        print("target              median    min    max   / echo")
        for label, values in times.items():
            med = statistics.median(values)
            print(f"{label:18s} {med:7.2f} {min(values):6.2f} {max(values):6.2f} {med / echo:7.2f}")


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        main()
    record_results("Start-up", printed.getvalue(), command_line())
