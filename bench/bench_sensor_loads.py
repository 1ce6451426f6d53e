"""
What the joint loads of a short-crested sea cost per sample and per prediction, beside the long-crested model.

    .venv/bin/python bench/bench_sensor_loads.py [--minutes 12] [--rate 20] [--paced]

Two pipelines on the same four sensors (the origin at ``--rate`` Hz, three buoys 150 m upwave
at 5 Hz, a cos-2s sea of s = 10): ``wave_spreading`` 0 (the long-crested model: the buoys
feed the forecast only) and 10 (the loads from all four sensors jointly).  They are fed the
same samples in turns of 250 reference samples each (the host's moods fall on both alike), one
sample at a time as the node's callback takes them (``on_sample``; a filter made in a worker
is taken 5 s of input later).  Printed after the first half (every fit and filter made):
``on_sample`` of the reference's samples p50 / p99 / max [us], a prediction over the
horizon p50 / p99 [ms], and the time to make the joint filters (a worker's) [s].  The samples
come faster than real time, so the forecast fits run at the sample that takes them (the
maximum), not in a thread as live (``bench_node_latency.py`` measures that sharing).
``--paced``: the timed half comes at the pace of its stamps (a sleep to the next sample's), as
live input does; the caches are then cold at each sample, as in the node.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from floating_body_node.core.waves import jonswap_components, sample  # noqa: E402
from floating_body_node.node.parameters import defaults, load_parameter_file, merge  # noqa: E402
from floating_body_node.node.pipeline import VesselPipeline  # noqa: E402

NS = 1_000_000_000
BUOYS = (("b1", -100.0, -150.0), ("b2", 0.0, -150.0), ("b3", 100.0, -150.0))


def samples(minutes: float, rate: float):
    """Return the sensors' samples in stamp order: (stamp [ns], z [m], frame, x, y)."""
    duration = 60.0 * minutes
    comps = jonswap_components(2.0, 10.0, 3.3, 90.0, 5, duration_hint=duration, spreading_s=10.0)
    out = [(int(round(t * NS)), float(z), "origin", 0.0, 0.0) for t, z in zip(*sample(comps, rate, duration))]
    for name, x, y in BUOYS:
        out += [(int(round(t * NS)), float(z), name, x, y) for t, z in zip(*sample(comps, 5.0, duration, x_m=x, y_m=y))]
    return sorted(out, key=lambda s: (s[0], s[2] != "origin"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--minutes", type=float, default=12.0)
    ap.add_argument("--rate", type=float, default=20.0, help="the reference's rate [Hz]")
    ap.add_argument("--paced", action="store_true", help="the timed half at the pace of its stamps (cold caches)")
    args = ap.parse_args()
    params = merge(defaults(), load_parameter_file(str(ROOT / "config" / "params.yaml")))
    params.update(time_step=1.0 / args.rate, ar_window=300.0, prediction_rate=0.0)
    first = VesselPipeline(params)
    pipes = {s: VesselPipeline(dict(params, wave_spreading=s), database=first.db, radiation=first.radiation)
             for s in (0.0, 10.0)}
    for pipe in pipes.values():
        # fed faster than real time, a fit in a thread would not be done by the sample that takes it (5 s of
        # input later, a tenth of a second here): the fits run at that sample instead, one in 1,200
        pipe.predictor.background_fits = False
    feed = samples(args.minutes, args.rate)
    t_half = feed[len(feed) // 2][0]
    times = {s: [] for s in pipes}
    predict = {s: [] for s in pipes}
    turn, done = 0, {s: 0 for s in pipes}
    order = list(pipes)
    index = {s: 0 for s in pipes}
    while any(index[s] < len(feed) for s in pipes):
        s = order[turn % 2]
        pipe = pipes[s]
        n_ref = 0
        while index[s] < len(feed) and n_ref < 250:
            t_ns, z, frame, x, y = feed[index[s]]
            index[s] += 1
            t0 = time.perf_counter()
            pipe.on_sample(t_ns, z, frame, None, position=(x, y))
            elapsed = time.perf_counter() - t0
            if args.paced and t_ns >= t_half and index[s] < len(feed):
                time.sleep(max(0.0, (feed[index[s]][0] - t_ns) / 1e9 - elapsed))
            if frame == "origin":
                n_ref += 1
                if t_ns >= t_half:
                    times[s].append(elapsed)
                    if n_ref % 50 == 0:
                        t1 = time.perf_counter()
                        pipe.predictor.predictions([pipe.predictor.point])
                        predict[s].append(time.perf_counter() - t1)
        done[s] += 1
        turn += 1
    print(f"reference at {args.rate:g} Hz, three buoys at 5 Hz, {args.minutes:g} min of a cos-2s sea (s = 10); "
          f"{len(times[0.0])} reference samples timed per pipeline, in turns of 250"
          f"{', paced' if args.paced else ', back to back'}")
    print(f"{'wave_spreading':16s} {'on_sample p50 / p99 / max [us]':>32s} {'prediction p50 / p99 [ms]':>28s}")
    for s in pipes:
        cb, pr = np.array(times[s]) * 1e6, np.array(predict[s]) * 1e3
        print(f"{s:<16g} {np.median(cb):12.0f} / {np.quantile(cb, 0.99):6.0f} / {cb.max():7.0f}"
              f" {np.median(pr):16.2f} / {np.quantile(pr, 0.99):6.2f}")
    joint = pipes[10.0]
    print(f"joint loads of {joint.sim.loads.names if joint.sim.loads else ()}, made "
          f"{joint.load_schedule.renewals} time(s); one making of them (in this process): ", end="")
    t0 = time.perf_counter()
    joint.sim.prepared(load_sensors=joint.sim.load_sensors, spreading_s=10.0)
    print(f"{time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        main()
    record_results("Joint loads of a short-crested sea" + (", paced" if "--paced" in sys.argv else ""),
                   printed.getvalue(), command_line())
