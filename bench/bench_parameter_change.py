"""
What a run-time parameter change costs the sample callback: made at the sample, or in the worker and taken later.

    .venv/bin/python bench/bench_parameter_change.py [--params config/params.yaml] [--rate 20]
                                                     [--changes 6] [--every 4] [--rounds 2]

A pipeline (:class:`..node.pipeline.VesselPipeline`, BLAS on one thread and the
interpreter's switch interval 0.5 ms, as in the node) is fed a wave record at
``--rate`` Hz of wall time, as the node's callback is; every ``--every``
seconds the heading changes (alternately 60 and 90 deg: a new excitation
filter and predictor matrices, the costliest change there is).
Two ways, in turn (``--rounds`` times each, interleaved):

* ``at the sample``: :meth:`~..node.pipeline.VesselPipeline.set_parameters` in the
  sample's time, as a callback that applies the change at once would;
* ``worker``: :class:`..node.parameter_changes.PendingChanges`, as the node does:
  checked at once, made in a worker thread, taken before a later sample.

Printed per way: the time of each sample's work (taking any change ready, the
sample, the prediction due), its median, 99th percentile and maximum over all
samples, over the samples while a change was being made and over those that took
one, and how many samples a change took from accepted to taken.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

NS = 1_000_000_000


def _record(n: int, rate_hz: float):
    t = np.arange(n) / rate_hz
    z = 0.5 * np.cos(0.55 * t + 0.3) + 0.4 * np.cos(0.62 * t + 1.9) + 0.3 * np.cos(0.8 * t + 4.0)
    return (100 * NS + np.round(t * NS)).astype(np.int64), z


def run(way: str, params, db, radiation, args) -> dict:
    from floating_body_node.node.parameter_changes import PendingChanges
    from floating_body_node.node.pipeline import VesselPipeline

    pipe = VesselPipeline(params, database=db, radiation=radiation)
    pending = PendingChanges(pipe)
    n = int(round(args.rate * args.every * (args.changes + 1)))
    t, z = _record(n, args.rate)
    period = 1.0 / args.rate
    every = int(round(args.every * args.rate))
    times, during, waits, taking = [], [], [], []
    accepted_at = None
    start = time.perf_counter()
    for i in range(n):
        due = start + i * period
        delay = due - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        change = i > 0 and i % every == 0 and i // every <= args.changes
        heading = 60.0 if (i // every) % 2 else 90.0
        t0 = time.perf_counter()
        if change and way == "at the sample":
            pipe.set_parameters({"heading_deg": heading})
        elif change:
            pending.accept({"heading_deg": heading})
            accepted_at = i
        took = False
        if pending.pending and pending.adopt_ready():
            waits.append(i - accepted_at)
            accepted_at, took = None, True
        pipe.on_sample(int(t[i]), float(z[i]))
        pipe.take_prediction()
        elapsed = time.perf_counter() - t0
        times.append(elapsed)
        if took:
            taking.append(elapsed)
        elif change or accepted_at is not None:
            during.append(elapsed)
    pending.close()
    return {"all": times, "during": during, "waits": waits, "taking": taking}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--params", default=str(ROOT / "config" / "params.yaml"))
    parser.add_argument("--rate", type=float, default=20.0, help="samples per second of wall time")
    parser.add_argument("--changes", type=int, default=6, help="heading changes per run")
    parser.add_argument("--every", type=float, default=4.0, help="seconds between changes")
    parser.add_argument("--rounds", type=int, default=2, help="runs of each way, interleaved")
    args = parser.parse_args()

    from threadpoolctl import threadpool_limits

    from floating_body_node.core.database import load_database
    from floating_body_node.core.radiation.cache import fitted_radiation
    from floating_body_node.node.parameters import load_parameter_file
    from floating_body_node.resources import resolve_database

    sys.setswitchinterval(0.0005)                  # as the node (ros_node.main)
    params = dict(load_parameter_file(args.params), prediction_process=False)
    db = load_database(resolve_database(params["database"]))
    radiation = fitted_radiation(db)
    ways = ("at the sample", "worker")
    results = {way: {"all": [], "during": [], "waits": [], "taking": []} for way in ways}
    with threadpool_limits(limits=1, user_api="blas"):          # as the node (one_blas_thread)
        for _ in range(args.rounds):
            for way in ways:
                got = run(way, params, db, radiation, args)
                for key in got:
                    results[way][key] += got[key]
    print(f"{args.rate:g} Hz, a heading change every {args.every:g} s, {args.changes} per run, "
          f"{args.rounds} runs per way interleaved; a sample's work [ms]")
    print("way             | all: p50   p99    max | while a change is made: p50   p99    max | "
          "the sample that takes it: p50 max | samples to take")
    for way in ways:
        a, d = np.array(results[way]["all"]) * 1e3, np.array(results[way]["during"]) * 1e3
        w = results[way]["waits"]
        waits = f"{statistics.median(w):.0f} ({min(w)}-{max(w)})" if w else "at once"
        k = np.array(results[way]["taking"]) * 1e3
        taking = f"{np.median(k):31.2f} {k.max():5.1f}" if len(k) else f"{'(the change is made there)':>37s}"
        print(f"{way:15s} | {np.median(a):9.2f} {np.percentile(a, 99):5.2f} {a.max():6.1f} | "
              f"{np.median(d):26.2f} {np.percentile(d, 99):5.2f} {d.max():6.1f} | {taking} | {waits}")


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        main()
    record_results("Parameter change", printed.getvalue(), command_line())
