"""
The cost of one ``scene`` message: its markers (core/scene.py) and their CDR (node/conversions.py).

    .venv/bin/python bench/bench_scene.py [--repeat 2000] [--record]

The node's pipeline (``config/params.yaml``, the bundled crane barge) takes 60 s of a JONSWAP sea
(Hs 2.5 m, Tp 9 s, beam), so that the scene has a payload path; then the scene of the latest step is
built ``--repeat`` times.  Printed: p50 / p99 / max [us] of the whole build (what the node adds per
scene), of the markers alone and of the CDR alone, the message's size, and the CPU share at the
default 5 Hz.  ``--record`` writes the figures into bench/RESULTS.md.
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

from floating_body_node.core.scene import scene_geometry, scene_markers  # noqa: E402
from floating_body_node.core.waves import jonswap_components, sample  # noqa: E402
from floating_body_node.node import conversions as cv  # noqa: E402
from floating_body_node.node.parameters import defaults, load_parameter_file, merge  # noqa: E402
from floating_body_node.node.pipeline import VesselPipeline  # noqa: E402
from floating_body_node.resources import ensure_ament_prefix  # noqa: E402


def _timed(fn, repeat: int) -> np.ndarray:
    times = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t0
    return times * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2000)
    ap.add_argument("--record", action="store_true", help="write the figures into bench/RESULTS.md")
    args = ap.parse_args(argv)
    ensure_ament_prefix()
    params = merge(defaults(), load_parameter_file(str(ROOT / "config" / "params.yaml")))
    pipe = VesselPipeline(params)
    dt = 0.1
    comps = jonswap_components(2.5, 9.0, 3.3, 90.0, 3, duration_hint=3600.0)
    _, eta = sample(comps, 1 / dt, 60.0)
    t0_ns = 1_000 * 10 ** 9
    for i, z in enumerate(eta):
        pipe.on_sample(t0_ns + i * 100_000_000, float(z))
        pipe.take_prediction()
    t_ns = pipe.stream.latest_grid_time_ns
    row, _ = pipe.predictor.nowcast(None, with_std=False)         # the outputs now, as the node's scene reads them
    crane = pipe.sim.crane
    geometry = scene_geometry(pipe.case, crane.crane_tip)
    q, payload = row[:6], row[pipe.names.index("payload_x"):pipe.names.index("payload_x") + 3]
    markers = scene_markers(geometry, q, payload, pipe.last_payload_path)
    gc.disable()
    whole = _timed(lambda: pipe.scene_cdr(t_ns, row), args.repeat)
    only_markers = _timed(lambda: scene_markers(geometry, q, payload, pipe.last_payload_path), args.repeat)
    only_cdr = _timed(lambda: cv.marker_array_cdr(t_ns, "world", markers), args.repeat)
    gc.enable()
    size = len(pipe.scene_cdr(t_ns, row))
    lines = [f"scene: {len(markers)} markers, {size} bytes, path of {len(pipe.last_payload_path.offsets_s)} points"]
    for name, t in (("whole build (scene_cdr)", whole), ("markers (core/scene.py)", only_markers),
                    ("CDR (marker_array_cdr)", only_cdr)):
        lines.append(f"{name:26s} p50 {np.median(t):7.1f} us  p99 {np.quantile(t, 0.99):7.1f} us  "
                     f"max {t.max():7.1f} us")
    lines.append(f"at 5 Hz: {5 * np.median(whole) * 1e-4:.3f} % of a core")
    text = "\n".join(lines)
    print(text)
    if args.record:
        from bench.results import record_results
        record_results("Scene build (bench_scene.py)", text, "python bench/bench_scene.py")
    return 0


if __name__ == "__main__":
    sys.exit(main())
