"""
What the measured motions cost the live node's sample callback: without, and with the filter running.

    .venv/bin/python bench/bench_motion_cost.py [--seconds 300] [--rate 10] [--repeats 3]

The node's one-sample route (:meth:`VesselPipeline.on_sample`, then ``prepare_next``, as the node
calls them; BLAS on one thread, as the node runs it) over a JONSWAP record at 20 Hz, interleaved
run by run: A without measured motions, B with heave, roll, pitch and both wire angles measured at
``--rate`` Hz (each taken by :meth:`VesselPipeline.on_motion`, a ``sensor_msgs/JointState``). Printed
per run: the sample callback's p50 / p99 and the measurement's p50 / p99 [ms] over the second half
(the filter running), and B's p99 over A's.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from floating_body_node.core.database import load_database  # noqa: E402
from floating_body_node.core.radiation.cache import fitted_radiation  # noqa: E402
from floating_body_node.core.waves import jonswap_components, sample  # noqa: E402
from floating_body_node.node.parameters import load_parameter_file  # noqa: E402
from floating_body_node.node.pipeline import VesselPipeline, resolve_database  # noqa: E402

MEASURED = ["heave", "roll", "pitch", "wire_angle_x", "wire_angle_y"]
T0_NS = 1_767_225_600 * 10 ** 9


def run(params, db, radiation, eta, dt, rate):
    """Return the sample callbacks' and the measurements' times [s] over the second half of the record."""
    from sensor_msgs.msg import JointState

    pipe = VesselPipeline(dict(params, prediction_rate=0.0), database=db, radiation=radiation)
    every = None if rate is None else max(1, int(round(1 / (rate * dt))))
    names = pipe.names
    samples, measures = [], []
    half = len(eta) // 2
    rng = np.random.default_rng(0)
    for k, z in enumerate(eta):
        t_ns = T0_NS + int(round(k * dt * 1e9))
        t0 = time.perf_counter()
        pipe.on_sample(t_ns, float(z), "origin", t_ns)
        pipe.prepare_next()
        t1 = time.perf_counter()
        if k >= half:
            samples.append(t1 - t0)
        if every is not None and k % every == 0:
            now = pipe._last_now[1]
            msg = JointState(name=MEASURED, position=[float(now[names.index(c)] + 1e-3 * rng.standard_normal())
                                                      for c in MEASURED])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10 ** 9)
            t2 = time.perf_counter()
            pipe.on_motion("measured_motions", msg, t_ns)
            if k >= half:
                measures.append(time.perf_counter() - t2)
    return np.array(samples), np.array(measures)


def main(argv=None) -> int:
    from threadpoolctl import threadpool_limits

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=300.0)
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    params = load_parameter_file(ROOT / "config" / "params.yaml")
    db = load_database(resolve_database(params["database"]))
    radiation = fitted_radiation(db)
    dt = params["time_step"]
    comps = jonswap_components(2.5, 10.0, 3.3, 90.0, 7, duration_hint=args.seconds)
    _, eta = sample(comps, 1 / dt, args.seconds)
    print(f"# bench_motion_cost: {args.seconds:g} s at {1 / dt:g} Hz, measured motions at {args.rate:g} Hz "
          f"({len(MEASURED)} channels), second half; times in ms")
    ratios = []
    with threadpool_limits(limits=1, user_api="blas"):
        for r in range(args.repeats):
            a, _ = run(params, db, radiation, eta, dt, None)
            b, m = run(params, db, radiation, eta, dt, args.rate)
            pa, pb = np.percentile(a, 99), np.percentile(b, 99)
            ratios.append(pb / pa)
            print(f"run {r + 1}: sample p50/p99 without {1e3 * np.median(a):.3f}/{1e3 * pa:.3f}, with "
                  f"{1e3 * np.median(b):.3f}/{1e3 * pb:.3f} (p99 ratio {pb / pa:.2f}); measurement p50/p99 "
                  f"{1e3 * np.median(m):.3f}/{1e3 * np.percentile(m, 99):.3f}")
    print(f"p99 ratio with / without: {min(ratios):.2f} to {max(ratios):.2f}")
    return 0


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        code = main()
    record_results("Measured motions: the callback's cost", printed.getvalue(), command_line())
    sys.exit(code)
