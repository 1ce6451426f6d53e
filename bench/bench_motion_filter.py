"""
The node following the real vessel from its measured motions: model right, model wrong, model wrong + measurements.

    .venv/bin/python bench/bench_motion_filter.py [--hours 1.5] [--case HS,TP,HEADING,SEED]
        [--roll-damping 3] [--gm 0.92] [--wave-loads 1.08] [--rate 10] [--params config/params.yaml]

The "real" vessel differs from the node's model (:mod:`floating_body_node.core.model_error`):
``--roll-damping`` times its roll damping, ``--gm`` times its metacentric
height, ``--wave-loads`` times its wave loads.  Its exact response to a
long-crested JONSWAP sea (gamma 3.3) is the truth; heave, roll, pitch and the
absolute wire angles are measured from it at ``--rate`` Hz with the node's
default noise (``motion_*_noise``, ``wire_angle_noise``).  Three runs of the
node's pipeline (:meth:`VesselPipeline.on_samples`, as a replay feeds it) on
the same elevation at the origin:

1. the model right (the real vessel is the model), elevation only;
2. the model wrong, elevation only;
3. the model wrong, with the measured motions;
4. the model right, with the measured motions (what the filter and the estimates cost when there is
   nothing to correct).

Printed per run: the nowcast skill (1 - RMSE / std of the truth) after the
first 30 minutes, the skill of the predictions at 5 and 10 s (one per second),
and the least share, over the horizon's points, of the truth inside the
+-2 sigma band (and the median share).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from floating_body_node.core.database import load_database  # noqa: E402
from floating_body_node.core.model_error import ModelError, vessel_with_error  # noqa: E402
from floating_body_node.core.motion_filter import MotionMeasurement  # noqa: E402
from floating_body_node.core.radiation.cache import fitted_radiation  # noqa: E402
from floating_body_node.core.simulator import steady_sea_run  # noqa: E402
from floating_body_node.core.waves import jonswap_components, sample  # noqa: E402
from floating_body_node.node.motion_inputs import channels_of  # noqa: E402
from floating_body_node.node.parameters import load_parameter_file  # noqa: E402
from floating_body_node.node.pipeline import VesselPipeline, resolve_database  # noqa: E402

OUTPUTS = ("heave", "roll", "pitch", "pendulum_gamma", "wire_angle_x", "wire_angle_y", "sway")
MEASURED = ("heave", "roll", "pitch", "wire_angle_x", "wire_angle_y")
HORIZONS = (5.0, 10.0)
WARM_S = 1800.0
BLOCK = 2400
T0_NS = 1_767_225_600 * 10 ** 9          # 2026-01-01T00:00:00Z


def run(params, db, radiation, eta, truth, dt, measured=None):
    """Feed the pipeline; return the nowcasts (n_t, ny) and the predictions after WARM_S (t index, mean, std)."""
    p = dict(params, prediction_rate=1.0)
    pipe = VesselPipeline(p, database=db, radiation=radiation)
    names = pipe.sim.output_names
    cols = [names.index(c) for c in MEASURED]
    noise = np.array([ch.noise_std for ch in channels_of(pipe.sim, pipe.case, pipe.params) if ch.name in MEASURED])
    rng = np.random.default_rng(11)
    step = None if measured is None else max(1, int(round(1.0 / (measured * dt))))
    now = np.full((len(eta), len(names)), np.nan)
    stamps, means, stds = [], [], []
    offsets = None
    warm = int(WARM_S / dt)

    def trajectories(stamp_ns: int) -> bool:
        return (stamp_ns - T0_NS) * 1e-9 >= WARM_S - 1e-6

    for lo in range(0, len(eta), BLOCK):
        items, index = [], []
        for k in range(lo, min(lo + BLOCK, len(eta))):
            t_ns = T0_NS + int(round(k * dt * 1e9))
            items.append((t_ns, float(eta[k]), "origin", t_ns))
            index.append(k)
            if step is not None and k % step == 0:
                values = truth[k, cols] + rng.standard_normal(len(cols)) * noise
                items.append(MotionMeasurement(t_ns, "measured_motions", MEASURED, values,
                                               np.full(len(cols), np.nan)))
                index.append(None)
        for k, out in zip(index, pipe.on_samples(items, keep=lambda topic, stamp: False,
                                                 trajectories=trajectories)):
            if k is None or out.now is None:
                continue
            now[k] = out.now
            pr = out.prediction
            if pr is not None and pr.mean is not None and k >= warm:
                stamps.append(k)
                means.append(pr.mean)
                stds.append(pr.std)
                offsets = pr.time_offsets
    return pipe, now, np.array(stamps), offsets, np.array(means), np.array(stds)


def skill(pred, true):
    """Return 1 - RMSE / std(true)."""
    return 1.0 - np.sqrt(np.mean((pred - true) ** 2)) / np.std(true)


def figures(names, now, stamps, offsets, mean, std, truth, dt):
    """Nowcast skill, skill at HORIZONS, band coverage (least and median over the points) per output."""
    warm = int(WARM_S / dt)
    steps = np.round(offsets / dt).astype(int)
    valid = stamps + steps[-1] < len(truth)
    stamps, mean, std = stamps[valid], mean[valid], std[valid]
    out = {}
    for name in OUTPUTS:
        c = names.index(name)
        row = {"nowcast": skill(now[warm:, c], truth[warm:, c])}
        for h in HORIZONS:
            j = int(np.argmin(np.abs(offsets - h)))
            row[f"{h:g} s"] = skill(mean[:, j, c], truth[stamps + steps[j], c])
        inside = [np.mean(np.abs(mean[:, j, c] - truth[stamps + steps[j], c]) <= 2 * std[:, j, c])
                  for j in range(1, len(offsets))]
        row["band min"], row["band median"] = float(np.min(inside)), float(np.median(inside))
        out[name] = row
    return out


def report(label, res, extra=""):
    print(f"\n{label}{extra}")
    print(f"  {'output':16s} {'nowcast':>8s} " + " ".join(f"{f'{h:g} s':>7s}" for h in HORIZONS)
          + f" {'band min':>9s} {'band med':>9s}")
    for name, row in res.items():
        print(f"  {name:16s} {row['nowcast']:8.3f} " + " ".join(f"{row[f'{h:g} s']:7.3f}" for h in HORIZONS)
              + f" {row['band min']:9.3f} {row['band median']:9.3f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hours", type=float, default=1.5)
    ap.add_argument("--case", default="2.5,10,90,7", help="HS,TP,HEADING,SEED")
    ap.add_argument("--roll-damping", type=float, default=3.0)
    ap.add_argument("--gm", type=float, default=0.92)
    ap.add_argument("--wave-loads", type=float, default=1.08)
    ap.add_argument("--rate", type=float, default=10.0, help="measured motions [Hz]")
    ap.add_argument("--params", default=str(ROOT / "config" / "params.yaml"))
    ap.add_argument("--runs", default="1,2,3,4", help="which of the runs (comma-separated numbers)")
    args = ap.parse_args(argv)
    hs, tp, heading, seed = (float(v) for v in args.case.split(","))
    params = dict(load_parameter_file(args.params), heading_deg=heading)
    db = load_database(resolve_database(params["database"]))
    radiation = fitted_radiation(db)
    dt = params["time_step"]
    duration = args.hours * 3600.0
    comps = jonswap_components(hs, tp, 3.3, heading, int(seed), duration_hint=duration)
    _, eta = sample(comps, 1 / dt, duration)
    error = ModelError(args.roll_damping, args.gm, args.wave_loads)
    print(f"# bench_motion_filter: {platform.node()}, {args.hours:g} h JONSWAP Hs {hs:g} m Tp {tp:g} s heading "
          f"{heading:g} deg seed {int(seed)}; real vessel: roll damping x{error.roll_damping_factor:g}, GM "
          f"x{error.gm_factor:g}, wave loads x{error.wave_load_factor:g}; measured {', '.join(MEASURED)} at "
          f"{args.rate:g} Hz")
    options = dict(extra_damping=params["extra_damping"], dt=dt, heading_deg=heading)
    if params.get("station_keeping_stiffness") is not None:
        options["station_keeping"] = params["station_keeping_stiffness"]
    runs = [("1. model right, elevation only", ModelError(), None),
            ("2. model wrong, elevation only", error, None),
            ("3. model wrong, with measured motions", error, args.rate),
            ("4. model right, with measured motions", ModelError(), args.rate)]
    wanted = {int(v) for v in args.runs.split(",")}
    runs = [r for i, r in enumerate(runs, start=1) if i in wanted]
    for label, err, rate in runs:
        real = vessel_with_error(db, radiation, err, **options)
        truth = steady_sea_run(real, comps, duration)[:len(eta)]
        t0 = time.perf_counter()
        pipe, now, stamps, offsets, mean, std = run(params, db, radiation, eta, truth, dt, rate)
        wall = time.perf_counter() - t0
        res = figures(pipe.sim.output_names, now, stamps, offsets, mean, std, truth, dt)
        filt = pipe.motions.filter
        extra = f" ({wall:.0f} s wall)"
        if rate is not None:
            refused = sum(st.refused for st in filt.stats.values())
            extra += (f"; model error level {np.sqrt(filt.eps2):.3g}, normalized innovation {filt.nis_mean:.3g}, "
                      f"{refused} refused as outliers")
            est = pipe.motions.applied
            if est is not None:
                extra += (f"; model run with roll damping x{est.roll_damping_factor:.3f} +- {est.std[0]:.3f}, roll "
                          f"restoring x{est.roll_restoring_factor:.3f} +- {est.std[1]:.3f}, wave loads "
                          f"x{est.wave_load_factor:.3f} +- {est.std[2]:.3f} ({pipe.motions.model_version} estimates "
                          f"applied of {pipe.motions.identification.fits} made)")
        report(label, res, extra)
    return 0


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        code = main()
    record_results("Measured motions", printed.getvalue(), command_line())
    sys.exit(code)
