"""
The ``floating-body`` umbrella command: ``precompute``, ``rao``, ``waves``, ``replay``, ``play``, ``plot``.

Every subcommand turns a bad input into one clear error line and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from .core.errors import FloatingBodyError


def _default_database() -> str:
    from .resources import bundled_database
    return str(bundled_database())


def _key_values(items: Sequence[str], what: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        for pair in item.split(","):
            name, sep, value = pair.partition("=")
            if not sep:
                raise FloatingBodyError(f"{what}: expected MODE=VALUE, found {pair!r}")
            try:
                out[name.strip()] = float(value)
            except ValueError:
                raise FloatingBodyError(f"{what}: {value!r} is not a number (in {pair!r})") from None
    return out


def _params_tuning(path: str, dof_names: Sequence[str]) -> tuple[dict[str, float], dict[str, float]]:
    """
    Read ``extra_damping`` and ``station_keeping_stiffness`` of a node parameter file, each as {mode: value}.

    Both are lists of one number per mode in the database's order; zeros are
    left out.  ``extra_damping`` must be there; without
    ``station_keeping_stiffness`` (or with it null) there is no station keeping.
    """
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text())
        params = data["floating_body"]["ros__parameters"]
        damping = [float(v) for v in params["extra_damping"]]
    except OSError as exc:
        raise FloatingBodyError(f"cannot read parameter file {path}: {exc.strerror}") from None
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise FloatingBodyError(f"{path}: expected floating_body: ros__parameters: extra_damping: [one number per "
                                f"mode] ({type(exc).__name__}: {exc})") from None
    keeping = params.get("station_keeping_stiffness")
    try:
        keeping = None if keeping is None else [float(v) for v in keeping]
    except (TypeError, ValueError) as exc:
        raise FloatingBodyError(f"{path}: station_keeping_stiffness must be a list of one number per mode "
                                f"[N/m, N m/rad] ({type(exc).__name__}: {exc})") from None
    out = []
    for name, values in (("extra_damping", damping), ("station_keeping_stiffness", keeping)):
        if values is not None and len(values) != len(dof_names):
            raise FloatingBodyError(f"{path}: {name} has {len(values)} values, the database has "
                                    f"{len(dof_names)} modes ({', '.join(dof_names)}): give one per mode")
        out.append({mode: v for mode, v in zip(dof_names, values or []) if v})
    return out[0], out[1]


def _cmd_precompute(args: argparse.Namespace) -> int:
    from .precompute.run import precompute
    options = dict(panel_size=args.panel_size, omega_min=args.omega_min, omega_max=args.omega_max,
                   omega_step=args.omega_step, heading_step_deg=args.heading_step, hydro_from=args.hydro_from,
                   formulation=args.formulation, sections=comma_floats(args.sections, "--sections"), quiet=args.quiet)
    if args.workers is None and args.scheduler is None and len(args.case) == 1:
        precompute(args.case[0], args.output, **options)
    else:
        from .precompute.parallel import precompute_on_dask
        precompute_on_dask(args.case, args.output, workers=args.workers, scheduler=args.scheduler, **options)
    return 0


def comma_floats(text: str | None, option: str, error: type[FloatingBodyError] = FloatingBodyError
                 ) -> list[float] | None:
    """Return ``"x1,x2,..."`` as floats (None if not given); raise ``error`` naming ``option`` if not numbers."""
    if text is None:
        return None
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise error(f"{option}: expected comma-separated numbers, found {text!r}") from None


def _cmd_rao(args: argparse.Namespace) -> int:
    import numpy as np

    from .analysis.rao_table import rao_table, write_rao_csv
    from .core.database import load_database

    db = load_database(args.database)
    if args.omega_step <= 0 or args.omega_max < args.omega_min:
        raise FloatingBodyError("--omega-step must be > 0 and --omega-max >= --omega-min")
    omega = np.arange(args.omega_min, args.omega_max + 0.5 * args.omega_step, args.omega_step)
    extra, keeping = _params_tuning(args.params, db.dof_names) if args.params else ({}, {})
    extra.update(_key_values(args.extra_damping, "--extra-damping"))
    keeping.update(_key_values(args.station_keeping, "--station-keeping"))
    table = rao_table(db, omega, args.heading, extra, fixed_payload=args.fixed_payload,
                      x_sections=comma_floats(args.sections, "--sections"), station_keeping=keeping)
    if args.csv:
        write_rao_csv(table, args.csv)
        print(f"wrote {args.csv}")
    else:
        write_rao_csv(table, sys.stdout)
    if args.plot:
        from .analysis.rao_plot import pendulum_rao_figure
        pendulum_rao_figure(db, omega, args.heading, extra, args.plot, station_keeping=keeping)
        print(f"wrote {args.plot}")
    if args.plot_bending:
        from .analysis.sectional_plot import horizontal_bending_figure
        headings = comma_floats(args.plot_headings, "--plot-headings")
        horizontal_bending_figure(db, omega, headings, args.plot_bending, extra, station_keeping=keeping)
        print(f"wrote {args.plot_bending}")
    return 0


def _overrides(items: Sequence[str]) -> dict:
    """``NAME=VALUE`` pairs, the values read as YAML the way a parameter file reads them."""
    import yaml

    from .node.parameters import _yaml_loader

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep:
            raise FloatingBodyError(f"--set: expected NAME=VALUE, found {item!r}")
        try:
            out[name.strip()] = yaml.load(value, Loader=_yaml_loader())  # noqa: S506 - a SafeLoader
        except yaml.YAMLError as exc:
            raise FloatingBodyError(f"--set {item!r}: not a YAML value ({exc})") from None
    return out


def _cmd_replay(args: argparse.Namespace) -> int:
    from .node.parameters import load_parameter_file, merge
    from .resources import share_directory
    from .tools.replay import replay

    params_file = args.params or str(share_directory() / "config" / "params.yaml")
    params = load_parameter_file(params_file)
    params = merge(params, _overrides(args.set))
    summary = replay(args.input, args.output, params, hindcast=args.hindcast, heading_deg=args.heading,
                     topic=args.topic, progress=not args.no_progress and sys.stderr.isatty())
    rejected = sum(summary.rejected.values())
    print(f"replayed {summary.samples} samples ({summary.record_s:.0f} s of record) in {summary.wall_s:.1f} s: "
          f"{summary.setup_s:.1f} s to load the database and build the model, then x"
          f"{summary.replay_real_time_factor:.0f} real time; heading {summary.heading_deg:g} deg from "
          f"{summary.heading_source}; {rejected} samples refused; wrote {summary.messages_written} messages "
          f"to {summary.output}")
    return 0


def _truth_given(args: argparse.Namespace) -> bool:
    names = ("truth_roll_damping", "truth_gm", "truth_wave_loads", "truth_measure", "truth_rate", "truth_noise")
    return any(getattr(args, name) is not None for name in names)


def _truth_settings(args: argparse.Namespace) -> dict[str, str]:
    if not _truth_given(args):
        return {}
    return {"truth_roll_damping_factor": repr(args.truth_roll_damping or 1.0),
            "truth_gm_factor": repr(args.truth_gm or 1.0),
            "truth_wave_load_factor": repr(args.truth_wave_loads or 1.0)}


def _truth_motions(args: argparse.Namespace, record, wv):
    """Return the ``--truth-*`` measured motions of a real vessel that differs from the model (None: not asked)."""
    if not _truth_given(args):
        return None
    from .core.model_error import ModelError
    from .node.parameters import load_parameter_file

    params = load_parameter_file(args.truth_params or _bundled_params())
    error = ModelError(args.truth_roll_damping or 1.0, args.truth_gm or 1.0, args.truth_wave_loads or 1.0)
    channels = wv.TRUTH_MEASURED
    if args.truth_measure is not None:
        channels = tuple(c.strip() for c in args.truth_measure.split(",") if c.strip())
    try:
        error.check()
    except FloatingBodyError as exc:
        raise FloatingBodyError(f"--truth-*: {exc}") from None
    rate = 10.0 if args.truth_rate is None else args.truth_rate
    if not rate > 0:
        raise FloatingBodyError(f"--truth-rate must be positive [Hz], found {rate}")
    return wv.truth_motions(record, params, error, channels=channels, rate_hz=rate,
                            noise_factor=1.0 if args.truth_noise is None else args.truth_noise, seed=args.seed)


def _bundled_params() -> str:
    from .resources import share_directory

    try:
        return str(share_directory() / "config" / "params.yaml")
    except FileNotFoundError:
        raise FloatingBodyError("--truth-*: give the model's parameter file with --truth-params") from None


def _cmd_waves(args: argparse.Namespace) -> int:
    from .tools import waves as wv

    kinds = [k for k in ("regular", "jonswap", "csv") if getattr(args, k)]
    if len(kinds) != 1:
        raise FloatingBodyError("choose one of --regular, --jonswap or --csv FILE")
    kind = kinds[0]
    probes = [wv.parse_probe(text) for text in args.probe]
    if args.spreading and kind != "jonswap":
        raise FloatingBodyError("--spreading applies to --jonswap only")
    if kind == "csv":
        if args.rate is not None or args.duration is not None:
            raise FloatingBodyError("--rate and --duration do not apply to --csv: the file's own times are used")
        if probes:
            raise FloatingBodyError("--probe does not apply to --csv: a measured record is where it was measured")
        record = wv.csv_record(args.csv)
    else:
        rate = 10.0 if args.rate is None else args.rate
        duration = 1200.0 if args.duration is None else args.duration
        if kind == "regular":
            missing = [o for o, v in (("--amplitude", args.amplitude), ("--omega", args.omega)) if v is None]
            if missing:
                raise FloatingBodyError(f"--regular needs {' and '.join(missing)}")
            record = wv.regular_record(args.amplitude, args.omega, args.heading, rate, duration, probes=probes,
                                       depth_m=args.depth)
        else:
            missing = [o for o, v in (("--hs", args.hs), ("--tp", args.tp)) if v is None]
            if missing:
                raise FloatingBodyError(f"--jonswap needs {' and '.join(missing)}")
            record = wv.jonswap_record(args.hs, args.tp, args.gamma, args.seed, args.heading, rate, duration,
                                       probes=probes, spreading_s=args.spreading, depth_m=args.depth)
        record.settings.update({"rate_hz": repr(float(rate)), "duration_s": repr(float(duration))})
    if args.ramp:
        record = wv.ramp_in(record, args.ramp)
    start_ns = wv.parse_start_time(args.start_time)
    motions = _truth_motions(args, record, wv)
    n = wv.write_wave_bag(args.output, record, heading_deg=args.heading, start_ns=start_ns, frame_id=args.frame,
                          extra_settings={"start_time": args.start_time, **_truth_settings(args)}, motions=motions)
    span = (record.stamps_ns[-1] if len(record.stamps_ns) else 0) * 1e-9
    print(f"wrote {args.output}: {n} samples of {wv.TOPIC} over {span:.1f} s ({kind}, heading {args.heading:g} deg)")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from .tools.plot import make_plots, parse_window

    from .analysis.operator_plot import window_text

    window = parse_window(args.window) if args.window else None
    result = make_plots(args.bag, args.output, window, at_s=args.at, params_file=args.params)
    print(f"skill and coverage from predictions with bands, after the warm-up; "
          f"time series {result.window_s[0]:g} to {result.window_s[1]:g} s")
    print(result.table, end="")
    if result.outlook is not None:
        o = result.outlook
        print(f"operator.png: the prediction issued at {(o.stamp_ns - o.asked_ns) / 1e9 + result.at_s:g} s "
              f"(--at {result.at_s:g}): {window_text(o)}")
    for note in result.notes:
        print(note)
    for path in [*result.figures, result.csv]:
        print(f"wrote {path}")
    return 0


def _cmd_play(args: argparse.Namespace) -> int:
    from .tools.play import main_play
    return main_play(args)


def _cmd_operability(args: argparse.Namespace) -> int:
    from .operability.command import run_command
    return run_command(args, _overrides(args.set))


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser of ``floating-body``."""
    parser = argparse.ArgumentParser(
        prog="floating-body",
        description="Floating body: precompute a vessel database, RAOs, wave bags, bag replay through the node's "
                    "code, bag playback, and figures.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("precompute", help="case YAML -> hydrodynamic database (.npz), runs Capytaine")
    p.add_argument("case", nargs="+", help="case file, e.g. config/crane_barge.yaml (several: loading conditions, "
                                           "on Dask, each database OUTPUT/<case name>.npz)")
    p.add_argument("--output", "-o", required=True, help="database file to write (.npz); a directory for several cases")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="solve the frequencies as tasks on a Dask LocalCluster of N "
                                                   "workers (default: serial, in this process)")
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="... on an existing Dask cluster")
    p.add_argument("--panel-size", type=float, help="override bem.panel_size [m]")
    p.add_argument("--omega-min", type=float, help="override bem.omega_min [rad/s]")
    p.add_argument("--omega-max", type=float, help="override bem.omega_max [rad/s]")
    p.add_argument("--omega-step", type=float, help="override bem.omega_step [rad/s]")
    p.add_argument("--heading-step", type=float, help="headings 0..360 by this step [deg]")
    p.add_argument("--hydro-from", help="re-use the BEM data of this database (same hull and G)")
    p.add_argument("--formulation", choices=("new", "old", "divergence"), default="new",
                   help="hydrostatic restoring: the paper's (new), without its second terms (old), or "
                        "Newman's divergence formula for the flexible modes (divergence)")
    p.add_argument("--sections", default=None, metavar="X1,X2,...",
                   help="abscissae [m] of the sectional loads, on panel edges (a case with a structure; "
                        "default: stern, quarters, midship, bow)")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(func=_cmd_precompute)

    p = sub.add_parser("rao", help="frequency-domain response amplitude operators")
    p.add_argument("--database", default=None, help="database .npz (default: the bundled crane barge)")
    p.add_argument("--heading", type=float, default=90.0, help="wave heading [deg] (90: toward +y)")
    p.add_argument("--omega-min", type=float, default=0.2)
    p.add_argument("--omega-max", type=float, default=1.5)
    p.add_argument("--omega-step", type=float, default=0.02)
    p.add_argument("--csv", help="CSV file to write (default: standard output)")
    p.add_argument("--plot", help="PNG of sway and roll with and without the pendulum, both routes")
    p.add_argument("--fixed-payload", action="store_true", help="the 6-mode vessel, payload fixed")
    p.add_argument("--sections", default=None, metavar="X1,X2,...",
                   help="sectional-load columns at these x [m] (a database with flexible modes; default 0)")
    p.add_argument("--plot-bending", metavar="PNG",
                   help="the paper's Figure 2: horizontal bending moment at midship, rigid / elastic old / "
                        "elastic new (a database with flexible modes)")
    p.add_argument("--plot-headings", default="120,150", metavar="DEG,...",
                   help="headings of --plot-bending [deg] (default 120,150)")
    p.add_argument("--params", help="take the extra damping and the station-keeping stiffness of a node "
                   "parameter file (config/params.yaml)")
    p.add_argument("--extra-damping", action="append", default=[], metavar="MODE=VALUE[,...]",
                   help="linear damping per mode [N s/m or N m s/rad], e.g. roll=1e8 (after --params)")
    p.add_argument("--station-keeping", action="append", default=[], metavar="MODE=VALUE[,...]",
                   help="station-keeping stiffness per mode [N/m or N m/rad], e.g. sway=7.56e4 (after --params; "
                        "0: free)")
    p.set_defaults(func=_cmd_rao)

    p = sub.add_parser("replay", help="run the node's code path over a wave bag, write the bag it publishes")
    p.add_argument("input", help="bag directory (or .mcap file) with wave_elevation (geometry_msgs/PointStamped)")
    p.add_argument("--output", "-o", required=True, help="bag directory to create")
    p.add_argument("--params", help="node parameter file (default: the bundled config/params.yaml)")
    p.add_argument("--hindcast", action="store_true",
                   help="the whole record is known: exact linear response, no predictions")
    p.add_argument("--heading", type=float, help="wave heading [deg] (default: the bag's, else the parameters')")
    p.add_argument("--topic", help="the elevation topic, when the bag has several")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a parameter of the file, e.g. --set record_prediction_period=0 (keep every "
                        "prediction) or --set 'extra_damping=[0,0,0,2e8,0,0,3e6,3e6]'")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_replay)
    p = sub.add_parser("waves", help="a bag of wave elevation (regular, JONSWAP or from a CSV record)",
                       description="Write a rosbag2-layout MCAP bag of /wave_elevation "
                                   "(geometry_msgs/msg/PointStamped, point.z = elevation [m]).")
    p.add_argument("--output", "-o", required=True, help="bag directory to create")
    kind = p.add_mutually_exclusive_group(required=True)
    kind.add_argument("--regular", action="store_true", help="a regular wave: --amplitude, --omega")
    kind.add_argument("--jonswap", action="store_true", help="a JONSWAP sea: --hs, --tp, --gamma, --seed")
    kind.add_argument("--csv", metavar="FILE", help="a measured record: header line, then time [s], elevation [m]")
    p.add_argument("--amplitude", type=float, help="regular wave amplitude [m]")
    p.add_argument("--omega", type=float, help="regular wave frequency [rad/s]")
    p.add_argument("--hs", type=float, help="significant wave height [m]")
    p.add_argument("--tp", type=float, help="peak period [s]")
    p.add_argument("--gamma", type=float, default=3.3, help="JONSWAP peak enhancement (default 3.3)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the phases (default 0)")
    p.add_argument("--heading", type=float, default=90.0,
                   help="wave heading [deg], 0 toward +x, 90 toward +y (default 90, beam); stored in the metadata")
    p.add_argument("--rate", type=float, help="sampling rate [Hz] (default 10)")
    p.add_argument("--duration", type=float, help="record length [s] (default 1200)")
    p.add_argument("--start-time", default="2026-01-01T00:00:00Z",
                   help="stamp of the first sample, ISO 8601 or seconds since the epoch "
                        "(default 2026-01-01T00:00:00Z, so that the same arguments give the same bag)")
    p.add_argument("--ramp", type=float, default=0.0, metavar="SECONDS",
                   help="fade the record in over its first SECONDS (a smooth start rings the lightly damped "
                        "modes far less; default 0)")
    p.add_argument("--frame", default="world", help="header.frame_id of the samples (default world)")
    p.add_argument("--probe", action="append", default=[], metavar="NAME,X,Y[,RATE]",
                   help="a wave sensor named NAME at (X, Y) [m] in the earth frame (x forward, y to port), sampled "
                        "at RATE [Hz] (default --rate); repeatable; given, the bag holds these sensors only")
    p.add_argument("--spreading", type=float, default=0.0, metavar="S",
                   help="short-crested sea: cos-2s directional spreading exponent about --heading (default 0: "
                        "long-crested)")
    p.add_argument("--depth", type=float, default=float("inf"),
                   help="water depth [m] for the dispersion to the probes (default inf: deep water, as the "
                        "bundled database)")
    truth = p.add_argument_group(
        "measured motions of a real vessel that differs from the model (any of these writes /measured_motions "
        "and the noise-free /truth_motions)")
    truth.add_argument("--truth-roll-damping", type=float, metavar="F",
                       help="its roll damping (radiation + extra, at the roll natural frequency) is F times the "
                            "model's (default 1)")
    truth.add_argument("--truth-gm", type=float, metavar="F", help="its metacentric height is F times the model's")
    truth.add_argument("--truth-wave-loads", type=float, metavar="F", help="its wave loads are F times the model's")
    truth.add_argument("--truth-measure", metavar="NAMES",
                       help="comma-separated outputs measured (default heave,roll,pitch,wire_angle_x,wire_angle_y)")
    truth.add_argument("--truth-rate", type=float, metavar="HZ", help="measurement rate [Hz] (default 10)")
    truth.add_argument("--truth-noise", type=float, metavar="F",
                       help="noise of F times the node's defaults for those channels (default 1; 0: none)")
    truth.add_argument("--truth-params", metavar="FILE",
                       help="the model's parameter file (database, damping, station keeping, noise; default the "
                            "bundled config/params.yaml)")
    p.set_defaults(func=_cmd_waves)

    p = sub.add_parser("play", help="publish a bag's messages with their recorded timing (and /clock)",
                       description="Publish the recorded CDR messages of a bag on their topics (node "
                                   "floating_body_player, recorded QoS), timing scaled by --rate.")
    p.add_argument("bag", help="bag directory or .mcap file")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1: recorded speed)")
    p.add_argument("--clock", action="store_true", help="publish /clock (bag time, 100 Hz) for use_sim_time")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics (default: all)")
    p.add_argument("--loop", action="store_true", help="start again at the end, until Ctrl-C")
    p.add_argument("--wait-for-subscribers", type=float, default=3.0, metavar="SECONDS",
                   help="wait up to this long for every topic to have a subscriber before starting (default 3)")
    p.set_defaults(func=_cmd_play)

    p = sub.add_parser("plot", help="figures and a summary table of a replay (or node) bag",
                       description="PNG figures of the predictions against the exact response, the spectra, "
                                   "the prediction skill and the lift outlook of one prediction (operator.png), "
                                   "and a summary table (printed and summary.csv).")
    p.add_argument("bag", help="bag written by replay or recorded by the node")
    p.add_argument("--output", "-o", required=True, help="directory for the PNG figures and summary.csv")
    p.add_argument("--window", metavar="START,END",
                   help="time-series window [s from the start of the bag] (default: 120 s after the warm-up)")
    p.add_argument("--at", type=float, metavar="SECONDS",
                   help="operator.png: the prediction issued at or just before this instant [s from the start of "
                        "the bag] (default: the middle of the window, after the first band)")
    p.add_argument("--params", metavar="YAML",
                   help="the node parameter file the bag was made with: the lift limits and payload mass a bag "
                        "does not record (default: the package defaults)")
    p.set_defaults(func=_cmd_plot)

    from .operability.command import add_arguments as operability_arguments
    p = sub.add_parser("operability", help="operability table over sea states, headings and cranes, on Dask",
                       description="Frequency-domain statistics and time-domain lift windows of every case of an "
                                   "Hs x Tp x heading x crane grid (docs/operability.md).")
    operability_arguments(p)
    p.set_defaults(func=_cmd_operability)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``floating-body``."""
    from .resources import ensure_ament_prefix

    ensure_ament_prefix()
    args = build_parser().parse_args(argv)
    if getattr(args, "database", "") is None:
        args.database = _default_database()
    try:
        return int(args.func(args) or 0)
    except FloatingBodyError as exc:
        print(f"floating-body {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"floating-body {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
