"""
Replay speed: real-time factor of replaying a 20-minute wave bag end to end (read, node pipeline, write).

    .venv/bin/python bench/bench_replay.py [--bag bags/jonswap_beam] [--repeats 3] [--set NAME=VALUE ...]

Prints, for the live replay (the node's pipeline: nowcast every sample, a 20 s prediction
with bands at 2 Hz) and for the hindcast (the whole record known), the wall time of
`floating_body_node.tools.replay.replay` including opening and reading the input bag,
fitting nothing (the pipeline's radiation fit is done once beforehand and reported apart),
and writing and closing the output bag; the median of the repeats and the real-time factor.
``--set`` overrides a parameter as the replay command does (e.g. what the bag records).
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from floating_body_node.cli import _overrides  # noqa: E402
from floating_body_node.core.database import load_database  # noqa: E402
from floating_body_node.core.radiation import fit_database  # noqa: E402
from floating_body_node.node.parameters import load_parameter_file, merge  # noqa: E402
from floating_body_node.node.pipeline import VesselPipeline, resolve_database  # noqa: E402
from floating_body_node.resources import ensure_ament_prefix  # noqa: E402
from floating_body_node.tools.replay import replay  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bag", default=str(ROOT / "bags" / "jonswap_beam"))
    parser.add_argument("--params", default=str(ROOT / "config" / "params.yaml"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter of the file, as `floating-body replay --set`")
    args = parser.parse_args()
    ensure_ament_prefix()
    params = merge(load_parameter_file(args.params), _overrides(args.set))
    t0 = time.perf_counter()
    db = load_database(resolve_database(params["database"]))
    radiation = fit_database(db)
    print(f"start-up (load the database, fit the radiation model): {time.perf_counter() - t0:.2f} s")
    for hindcast in (False, True):
        walls, rtf = [], []
        for _ in range(args.repeats):
            out = Path(tempfile.mkdtemp()) / "out"
            pipe = VesselPipeline(params, database=db, radiation=radiation)
            t0 = time.perf_counter()
            summary = replay(args.bag, str(out), params, hindcast=hindcast, pipeline=pipe,
                             log=lambda level, message: None)
            wall = time.perf_counter() - t0
            walls.append(wall)
            rtf.append(summary.record_s / wall)
            size = sum(f.stat().st_size for f in out.iterdir())
            shutil.rmtree(out.parent)
        name = "hindcast" if hindcast else "live (nowcast + 2 Hz predictions)"
        print(f"{name:36s} {summary.samples} samples, {summary.record_s:.0f} s of record: wall "
              f"{statistics.median(walls):.2f} s (runs {', '.join(f'{w:.2f}' for w in walls)}), real-time factor "
              f"{statistics.median(rtf):.0f}; output {size / 1e6:.1f} MB, {summary.messages_written} messages")


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        main()
    record_results("Replay speed", printed.getvalue(), command_line())
