"""
The predictor's two routes for one sample side by side, on the same record, interleaved sample by sample.

The one-sample route (``push`` then ``nowcast``) against a block of one (``advance`` then
``nowcasts``).

    .venv/bin/python bench/bench_one_route.py [--time-step 0.05] [--samples 4000]

Two predictors of the node's parameters (``config/params.yaml``) take the same JONSWAP record
(Hs 2.5 m, Tp 9 s, beam); after 200 s (a forecast fit in place) each sample goes to both, one
timed after the other, the order alternating.  Printed: p50 / p99 / max [us] of each route and
the largest difference of their nowcasts (they are the same equations).
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from floating_body_node.core.predictor import Predictor  # noqa: E402
from floating_body_node.core.waves import jonswap_components, sample  # noqa: E402
from floating_body_node.node.parameters import defaults, load_parameter_file, merge  # noqa: E402
from floating_body_node.node.pipeline import VesselPipeline  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--time-step", type=float, default=0.05)
    ap.add_argument("--samples", type=int, default=4000)
    args = ap.parse_args(argv)
    params = merge(defaults(), load_parameter_file(str(ROOT / "config" / "params.yaml")))
    params["time_step"] = args.time_step
    dt = args.time_step
    warm = int(round(200.0 / dt))
    comps = jonswap_components(2.5, 9.0, 3.3, 90.0, 3, duration_hint=3600.0)
    _, eta = sample(comps, 1 / dt, (warm + args.samples + 10) * dt)
    routes = []
    for _ in range(2):
        pipe = VesselPipeline(params)
        p = pipe.predictor
        pred = Predictor(pipe.sim, horizon_s=params["horizon"], ar_order=params["ar_order"],
                         ar_step_s=params["ar_step"], ar_window_s=params["ar_window"],
                         refit_interval_s=params["ar_refit_interval"], stride=params["prediction_stride"],
                         lift=p.lift, background_fits=False)
        pred.advance(eta[:warm])
        routes.append(pred)
    one, block = routes
    t_one, t_block, diff = [], [], 0.0
    gc.disable()
    for i in range(warm, warm + args.samples):
        z = float(eta[i])
        order = (0, 1) if i % 2 else (1, 0)
        got = [None, None]
        for r in order:
            t0 = time.perf_counter()
            if r == 0:
                one.push(z)
                got[0] = one.nowcast(with_std=False)[0]
                t_one.append(time.perf_counter() - t0)
            else:
                _, points = block.advance(np.array([z]), [0])
                got[1] = block.nowcasts(points)[0][0]
                t_block.append(time.perf_counter() - t0)
        diff = max(diff, float(np.max(np.abs(got[0] - got[1]) / np.maximum(np.abs(got[0]), 1e-9))))
    gc.enable()
    print(f"time step {dt:g} s, {args.samples} samples after {warm * dt:.0f} s, forecast order "
          f"{one.point.ar.fit.order_used if one.point.ar else 0}")
    for label, t in (("push + nowcast", t_one), ("advance + nowcasts (a block of one)", t_block)):
        us = np.array(t) * 1e6
        print(f"  {label:38s} p50 {np.percentile(us, 50):7.0f}  p99 {np.percentile(us, 99):7.0f}  "
              f"max {us.max():7.0f} us")
    ratio = np.array(t_block) / np.array(t_one)
    print(f"  ratio block / one-sample, pair by pair: p50 {np.percentile(ratio, 50):.2f}, "
          f"p10-p90 {np.percentile(ratio, 10):.2f}-{np.percentile(ratio, 90):.2f}")
    print(f"  largest relative difference of the nowcasts: {diff:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
