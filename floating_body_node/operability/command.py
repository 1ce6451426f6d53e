"""``floating-body operability``: the arguments and the run (the parser block of :mod:`..cli` calls these)."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any

from ..cli import comma_floats
from .cases import OperabilityError, case_grid, read_scatter


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the options of ``floating-body operability`` to ``p``."""
    p.add_argument("--database", default=None, help="database .npz (default: the bundled crane barge)")
    p.add_argument("--params", help="node parameter file: damping, crane tip, lift limits, predictor "
                                    "(default: the bundled config/params.yaml)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a parameter of the file, e.g. --set lift_max_wire_angle_deg=3")
    p.add_argument("--hs", metavar="H1,H2,...", help="significant wave heights [m] (default: the scatter's)")
    p.add_argument("--tp", metavar="T1,T2,...", help="peak periods [s] (default: the scatter's)")
    p.add_argument("--headings", default=None, metavar="DEG,...",
                   help="wave headings [deg], 0 toward +x, 90 toward +y (default: the parameters' heading_deg)")
    p.add_argument("--wire-lengths", metavar="L1,...", help="wire lengths [m] (default: the parameters')")
    p.add_argument("--payload-masses", metavar="M1,...", help="payload masses [kg] (default: the parameters')")
    p.add_argument("--scatter", metavar="CSV",
                   help="scatter diagram: header 'hs_m, Tp1, Tp2, ...', one row 'Hs, occurrences...' per Hs; "
                        "adds the operability per heading weighted by occurrence")
    p.add_argument("--duration", type=float, default=1200.0, help="length of each time-domain record [s] "
                                                                  "(default 1200)")
    p.add_argument("--seeds", type=int, default=1, help="time-domain records per case (default 1; 0: frequency "
                                                        "domain only)")
    p.add_argument("--warmup", type=float, default=300.0,
                   help="start of each record left out of the lift-window statistics [s] (default 300)")
    p.add_argument("--seed-base", type=int, default=0, help="changes every record's seed (default 0)")
    p.add_argument("--output", "-o", required=True, help="directory for operability.csv and the figures")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None,
                       help="local Dask worker processes (default: the machine's cores; 0: no Dask, in this process)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="an existing Dask cluster's scheduler")
    p.add_argument("--resume", action="store_true", help="keep the rows of OUTPUT/operability.csv made with the "
                                                         "same settings; run the missing and the failed cases")
    p.add_argument("--no-figures", action="store_true", help="the table only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_command(args: argparse.Namespace, overrides: dict[str, Any]) -> int:
    """Run ``floating-body operability`` with parsed ``args`` and ``--set`` ``overrides``."""
    from ..core.database import load_database
    from ..core.model import crane_of
    from ..node.parameters import load_parameter_file, merge
    from ..resources import resolve_database, share_directory
    from .study import Model, Study, operability_by_heading, run_study
    from .table import read_table

    params = load_parameter_file(args.params or str(share_directory() / "config" / "params.yaml"))
    params = merge(params, overrides)
    path = resolve_database(args.database or params["database"])
    db = load_database(path)
    base = crane_of(db)
    if base is None:
        raise OperabilityError(f"{path} has no crane payload: the operability limits are the payload's")
    scatter = read_scatter(args.scatter) if args.scatter else None
    hs = comma_floats(args.hs, "--hs", OperabilityError) or (list(scatter.hs_m) if scatter is not None else None)
    tp = comma_floats(args.tp, "--tp", OperabilityError) or (list(scatter.tp_s) if scatter is not None else None)
    if hs is None or tp is None:
        raise OperabilityError("give --hs and --tp, or a --scatter diagram to take them from")
    headings = comma_floats(args.headings, "--headings", OperabilityError) or [params["heading_deg"]]
    wires = comma_floats(args.wire_lengths, "--wire-lengths", OperabilityError) or [
        base.wire_length if params["wire_length"] is None else params["wire_length"]]
    masses = comma_floats(args.payload_masses, "--payload-masses", OperabilityError) or [
        base.payload_mass if params["payload_mass"] is None else params["payload_mass"]]
    cases = case_grid(hs, tp, headings, wires, masses)
    study = Study(params, duration_s=args.duration, seeds=args.seeds, warmup_s=args.warmup, seed_base=args.seed_base)
    study.check()
    print(f"{len(cases)} cases ({len(hs)} Hs x {len(tp)} Tp x {len(headings)} headings x {len(wires)} wire lengths "
          f"x {len(masses)} payload masses), {args.seeds} record(s) of {args.duration:g} s each; database {path}",
          file=sys.stderr)
    model = Model.fit(db, path, radiation=args.seeds > 0)
    summary = run_study(cases, study, model, args.output, workers=args.workers, scheduler=args.scheduler,
                        resume=args.resume, progress=not args.no_progress and sys.stderr.isatty())
    where = args.scheduler or f"{'no Dask' if args.workers == 0 else 'a LocalCluster'}"
    print(f"{summary.computed} cases computed ({summary.resumed} kept from the table resumed, {summary.failed} "
          f"failed) in {summary.wall_s:.1f} s on {where}: {summary.cases_per_second:.3g} cases/s; "
          f"wrote {summary.table}")
    rows = read_table(summary.table)
    for row in rows:
        if row["error"]:
            print(f"  failed: hs {row['hs_m']} tp {row['tp_s']} heading {row['heading_deg']} wire "
                  f"{row['wire_length_m']} payload {row['payload_mass_kg']}: {row['error']}")
    by_heading = None
    if scatter is not None:
        by_heading = operability_by_heading(rows, scatter)
        out = Path(args.output) / "operability_by_heading.csv"
        with open(out, "w", newline="") as stream:
            writer = csv.DictWriter(stream, fieldnames=list(by_heading[0]), lineterminator="\n")
            writer.writeheader()
            writer.writerows(by_heading)
        for entry in by_heading:
            missing = entry["missing_pct"]
            note = f" ({missing:.1f} % of the scatter not computed or failed)" if missing else ""
            print(f"  heading {entry['heading_deg']} deg, wire {entry['wire_length_m']} m, payload "
                  f"{entry['payload_mass_kg']} kg: operable {entry['operability_pct']:.1f} % of the time{note}")
        print(f"wrote {out}")
    if not args.no_figures:
        from .figures import heat_maps, polar_operability
        for figure in heat_maps(rows, params, Path(args.output)):
            print(f"wrote {figure}")
        print(f"wrote {polar_operability(rows, by_heading, Path(args.output) / 'operability_polar.png')}")
    return 0
