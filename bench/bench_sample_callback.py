"""
CPU time of the node's sample callback, the node built in this process and fed CDR samples directly.

    .venv/bin/python bench/bench_sample_callback.py [--time-step 0.01] [--samples 6000] [--paced]

No DDS peer: the samples go straight to the callback the node's ``wave_elevation``
subscription calls (``_on_elevation``), recording on (its writer process), predictions
off (they run in a process of their own and are timed by ``bench_node_latency.py``).
Two kinds of takers, alternating in blocks of 250 samples so that the host's moods
fall on both alike:

- ``motions only``: what the node does with one subscriber to ``motions`` (the latency
  bench's case): the other per-sample messages are built for the bag's stamps only, and
  the next nowcast is summed ahead for the motions' outputs only;
- ``every topic``: as if every per-sample topic had a subscriber.

Back to back (default), the caches stay warm: the callback's own CPU time.  ``--paced``
sleeps a time step between samples, as live input does; on this 2-core VM the
callback then takes several times longer (cold caches after each sleep), and that is
what ``bench_node_latency.py`` measures.  Printed: the callback and the nowcast summed
ahead (``prepare_next``), p50 / p99 / max [us], after the first 30 % of the samples
(the lead time's steps, before the confirmed state starts, are different work).
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--time-step", type=float, default=0.01, help="simulator step = input interval [s]")
    ap.add_argument("--samples", type=int, default=6000)
    ap.add_argument("--paced", action="store_true", help="sleep a time step between samples (cold caches)")
    args = ap.parse_args()

    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message

    from floating_body_node.node import conversions as cv
    from floating_body_node.node import ros_node
    from floating_body_node.resources import ensure_ament_prefix

    ensure_ament_prefix()
    rclpy.init(args=[])
    bag = Path(tempfile.mkdtemp(prefix="bench_callback_")) / "bag"
    node = ros_node.FloatingBodyNode(parameter_overrides=[
        Parameter("time_step", value=args.time_step), Parameter("prediction_rate", value=0.0),
        Parameter("record_path", value=str(bag))])
    gc.freeze()
    ros_node.one_blas_thread()
    dt_ns = int(round(args.time_step * 1e9))
    samples = [serialize_message(cv.elevation_message(10**12 + i * dt_ns, 0.5 * np.sin(0.6 * i * args.time_step)))
               for i in range(args.samples)]
    only_motions = node._wanted
    takers = {"motions only": lambda topic, stamp_ns: topic == "motions" or only_motions(topic, stamp_ns),
              "every topic": lambda topic, stamp_ns: True}
    pipe = node.pipeline
    prepare_next = pipe.prepare_next
    ahead: list[float] = []

    def timed_prepare_next(*a, **k):
        t0 = time.perf_counter()
        prepare_next(*a, **k)
        ahead.append(time.perf_counter() - t0)

    pipe.prepare_next = timed_prepare_next
    times = {name: ([], []) for name in takers}
    names = list(takers)
    try:
        for i, data in enumerate(samples):
            name = names[(i // 250) % 2]
            node._wanted = takers[name]
            t0 = time.perf_counter()
            node._on_elevation(data)
            elapsed = time.perf_counter() - t0
            if i >= 0.3 * len(samples):
                times[name][0].append(elapsed)
                times[name][1].append(ahead[-1])
            if args.paced:
                time.sleep(max(0.0, args.time_step - elapsed))
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"time step {args.time_step} s, {args.samples} samples, {'paced' if args.paced else 'back to back'}, "
          f"pid {os.getpid()}")
    print(f"{'takers':14s} {'callback p50 / p99 / max [us]':>32s} {'prepare_next p50 / p99 [us]':>30s}")
    for name, (cb, pn) in times.items():
        cb_us, pn_us = np.array(cb) * 1e6, np.array(pn) * 1e6
        print(f"{name:14s} {np.median(cb_us):10.0f} / {np.quantile(cb_us, 0.99):6.0f} / {cb_us.max():6.0f}"
              f" {np.median(pn_us):16.0f} / {np.quantile(pn_us, 0.99):6.0f}")


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        main()
    record_results("Sample callback, " + ("paced" if "--paced" in sys.argv else "back to back"),
                   printed.getvalue(), command_line())
