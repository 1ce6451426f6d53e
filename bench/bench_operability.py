"""
Throughput of ``floating-body operability`` with 1 and 2 local Dask workers, and the BEM precompute on Dask.

    .venv/bin/python bench/bench_operability.py [--duration 600] [--workers 1 2] [--precompute]

Prints cases per second on a LocalCluster of each size (the cluster's start
and the radiation fit apart: they are paid once per run), whether the tables
are identical, and with ``--precompute`` the wall time of the BEM precompute
of the crane barge on a coarse mesh serial against a LocalCluster of 2.
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

from floating_body_node.core.database import load_database
from floating_body_node.node.parameters import load_parameter_file
from floating_body_node.operability.cases import case_grid
from floating_body_node.operability.engine import dask_client
from floating_body_node.operability.study import Model, Study, run_study
from floating_body_node.operability.table import TABLE_NAME

ROOT = Path(__file__).resolve().parent.parent


def bench_cases(args) -> None:
    """Print cases per second for each number of workers."""
    db_path = ROOT / "config" / "crane_barge.npz"
    t0 = time.perf_counter()
    model = Model.fit(load_database(db_path), db_path)
    print(f"radiation fit (once per run, on the client): {time.perf_counter() - t0:.1f} s")
    params = load_parameter_file(ROOT / "config" / "params.yaml")
    study = Study(params, duration_s=args.duration, seeds=args.seeds, warmup_s=min(300.0, args.duration / 3))
    cases = case_grid(args.hs, args.tp, args.headings, [25.0], [400000.0])
    print(f"{len(cases)} cases, {args.seeds} record(s) of {args.duration:g} s each, config/params.yaml")
    tables = {}
    for n in args.workers:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            with dask_client(workers=n) as client:
                start = time.perf_counter() - t0
                summary = run_study(cases, study, model, tmp, client=client)
            tables[n] = (Path(tmp) / TABLE_NAME).read_bytes()
        print(f"{n} worker(s): {summary.computed} cases in {summary.wall_s:.1f} s = {summary.cases_per_second:.3f} "
              f"cases/s ({summary.wall_s / summary.computed:.2f} s per case; cluster start {start:.1f} s apart)")
    same = len(set(tables.values())) == 1
    print(f"tables identical for {', '.join(map(str, tables))} workers: {same}")


def bench_precompute(args) -> None:
    """Print the BEM precompute's wall time serial and on a LocalCluster of 2, and their difference."""
    from floating_body_node.precompute.parallel import precompute_on_dask
    from floating_body_node.precompute.run import precompute

    # 2.5 m panels resolve the waves up to about 2 rad/s (Capytaine warns above)
    options = dict(panel_size=args.panel_size, omega_min=0.1, omega_max=2.0, omega_step=0.1, heading_step_deg=45.0,
                   quiet=True)
    case = ROOT / "config" / "crane_barge.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        serial = load_database(precompute(case, Path(tmp) / "serial.npz", **options))
        t_serial = time.perf_counter() - t0
        t0 = time.perf_counter()
        dask = load_database(precompute_on_dask([case], Path(tmp) / "dask.npz", workers=2, **options)[0])
        t_dask = time.perf_counter() - t0
    diff = max(np.max(np.abs(getattr(serial, k) - getattr(dask, k))) / np.max(np.abs(getattr(serial, k)))
               for k in ("added_mass", "radiation_damping", "excitation", "added_mass_inf"))
    print(f"BEM precompute, {args.panel_size:g} m panels ({int(serial.metadata['bem_n_hull_panels'])} hull + "
          f"{int(serial.metadata['bem_n_lid_panels'])} lid), {len(serial.omega)} frequencies x "
          f"{len(serial.heading_deg)} headings: serial {t_serial:.1f} s, 2 workers {t_dask:.1f} s (cluster start "
          f"included), speed-up {t_serial / t_dask:.2f}; largest difference {diff:.1e} of each array's peak")


def main() -> None:
    """Run the benchmarks."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].strip())
    parser.add_argument("--duration", type=float, default=600.0, help="record length per case [s] (default 600)")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--hs", type=float, nargs="+", default=[1.0, 2.0])
    parser.add_argument("--tp", type=float, nargs="+", default=[7.0, 10.0])
    parser.add_argument("--headings", type=float, nargs="+", default=[90.0, 135.0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--precompute", action="store_true", help="also the BEM precompute, serial vs 2 workers")
    parser.add_argument("--panel-size", type=float, default=2.5, help="panel size of --precompute [m] (default 2.5)")
    args = parser.parse_args()
    logging.getLogger("capytaine").setLevel(logging.ERROR)
    bench_cases(args)
    if args.precompute:
        bench_precompute(args)


if __name__ == "__main__":
    main()
