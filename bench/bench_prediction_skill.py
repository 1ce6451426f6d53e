"""
Prediction skill of the node against the best linear predictor from the same elevation, side by side.

    .venv/bin/python bench/bench_prediction_skill.py [--case HS,TP,HEADING,SEED ...] [--hours H]
        [--step-change HS,TP] [--figure skill.png] [--params config/params.yaml]
        [--probe NAME,X,Y ...] [--spreading S] [--compare-origin]

Per case: a long-crested JONSWAP record (gamma 3.3) at the origin, the node's
predictor fed with it as a replay feeds it (blocks, predictions every second
after 30 minutes), and the exact linear response (the whole-record run) as the
truth.  Skill = 1 - RMSE / std(truth) per output and horizon, and the +-2 sigma
coverage at every point of the horizon.

The reference ("best linear predictor") is a least-squares FIR from the last
300 s of elevation on a 1 s grid (and a constant) to each output h seconds
ahead, refitted every 5 minutes on the 20 minutes of exact response before the
refit that the node knows then (its confirmed state is ``lead_time`` behind),
evaluated on the same prediction times.

``--step-change HS,TP``: the second half of each record is that sea instead
(the first half's heading and seed + 1), cross-faded over 60 s; the skill is
then also given for the predictions made 10 to 20 minutes after the change.

``--probe NAME,X,Y`` (repeatable): the node sees these wave sensors instead of
the elevation at the origin, as the node would take them (the one nearest the
origin drives the vessel, the others are read ``wave_sensor_delay`` behind); the
truth is still the response to the sea itself.  The best linear predictor is
then the FIR from every sensor jointly (120 s each, refitted on 30 minutes).
``--spreading S``: a short-crested sea (cos-2s about the heading), whose truth
sums the database's excitation at the components' own directions.
``--compare-origin``: also the node fed with the origin's elevation alone.
``--node-spreading S``: the node's ``wave_spreading`` (default: the sea's, as
an operator who knows the sea sets it; 0 runs the long-crested model).
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from floating_body_node.core.excitation import excitation_filter  # noqa: E402
from floating_body_node.core.waves import jonswap_components, sample  # noqa: E402
from floating_body_node.node.parameters import defaults, load_parameter_file, merge  # noqa: E402
from floating_body_node.node.pipeline import VesselPipeline  # noqa: E402

OUTPUTS = ("sway", "heave", "roll", "pitch", "yaw", "pendulum_alpha", "pendulum_gamma", "wire_angle_x",
           "wire_angle_y", "wire_tension")
HORIZONS = (5.0, 10.0, 20.0)
WARM_S = 1800.0
REF_TAPS, REF_WINDOW_S, REF_REFIT_S = 300, 1200, 300
#: the best linear predictor from several sensors: taps per sensor and fit window [s]
REF_TAPS_MULTI, REF_WINDOW_MULTI_S = 120, 1800


def record(hs, tp, heading, seed, duration, dt, step_change=None, spreading=0.0, points=((0.0, 0.0),)):
    """Return the sea's components (the first sea's) and its elevation at each of ``points`` (n_points, n_t)."""
    comps = jonswap_components(hs, tp, 3.3, heading, seed, duration_hint=duration, spreading_s=spreading)
    etas = np.array([sample(comps, 1 / dt, duration, x_m=x, y_m=y)[1] for x, y in points])
    if step_change is None:
        return comps, etas
    hs2, tp2 = step_change
    comps2 = jonswap_components(hs2, tp2, 3.3, heading, seed + 1, duration_hint=duration, spreading_s=spreading)
    etas2 = np.array([sample(comps2, 1 / dt, duration, x_m=x, y_m=y)[1] for x, y in points])
    t = np.arange(etas.shape[1]) * dt
    w = np.clip((t - duration / 2) / 60.0 + 0.5, 0.0, 1.0)
    return comps, (1 - w) * etas + w * etas2


def directional_truth(sim, comps, n_t, dt):
    """
    Return the exact response (n_t, ny) to a short-crested sea: each component's force at its own direction.

    The force is linear in the complex amplitude between the database's headings (as the database is
    read), each heading's share through that heading's excitation filter.
    """
    db = sim.db
    heads = np.asarray(db.heading_deg, dtype=float)
    beta = np.mod(comps.directions_deg, 360.0)
    ext = np.concatenate([heads, [heads[0] + 360.0]])
    upper = np.clip(np.searchsorted(ext, beta, side="right"), 1, len(heads))
    w = (beta - ext[upper - 1]) / (ext[upper] - ext[upper - 1])
    forces = np.zeros((n_t, sim.excitation.taps.shape[1]))
    for i in range(len(heads)):
        share = np.where(upper - 1 == i, 1 - w, 0.0) + np.where(upper % len(heads) == i, w, 0.0)
        if not np.any(share > 0):
            continue
        part = dataclasses.replace(comps, amplitude=comps.amplitude * share, direction_deg=None)
        eta_i = sample(part, 1 / dt, n_t * dt)[1][:n_t]
        forces += excitation_filter(db, heads[i], dt).force(eta_i)
    return sim.simulate_forces(forces)


def node_predictions(pipe, eta, aux=None):
    """
    Predictions every second from WARM_S on: stamps (fine index), means and stds (n, points, outputs).

    ``aux`` (n_t, n_sensors): the other sensors' elevations as the predictor is given them.
    """
    pred, dt = pipe.predictor, pipe.sim.dt
    k = int(round(1 / dt))
    warm = int(WARM_S / dt)
    stamps, means, stds = [], [], []
    offsets = None
    for lo in range(0, len(eta), 2400):
        block = eta[lo:lo + 2400]
        marks = [i for i in range(len(block)) if lo + i >= warm and (lo + i) % k == 0
                 and lo + i + pred.m_total < len(eta)]
        _, points = pred.advance(block, marks, None if aux is None else aux[lo:lo + 2400])
        for i, p in zip(marks, pred.predictions(points) if points else []):
            stamps.append(lo + i)
            means.append(p.mean)
            stds.append(p.std)
            offsets = p.time_offsets
    return np.array(stamps), offsets, np.array(means), np.array(stds)


def reference(etas, truth, stamps, dt, lead_steps, horizon_s):
    """
    Return the least-squares FIR's predictions at ``stamps`` of every column of ``truth`` ``horizon_s`` ahead.

    The FIR works from the sensors' elevations ``etas`` (n_sensors, n_t) jointly.
    """
    k = int(round(1 / dt))
    h = int(round(horizon_s / dt))
    etas = np.atleast_2d(etas)
    taps, window = (REF_TAPS, REF_WINDOW_S) if len(etas) == 1 else (REF_TAPS_MULTI, REF_WINDOW_MULTI_S)
    nc = len(etas[0][::k])
    x = np.ones((nc, len(etas) * taps + 1))
    for s_, eta in enumerate(etas):
        coarse = eta[::k]
        for j in range(taps):
            x[:, s_ * taps + j] = 0.0
            x[j:, s_ * taps + j] = coarse[:nc - j]
    out = np.full((len(stamps), truth.shape[1]), np.nan)
    ci = stamps // k
    for fit_at in range(int(WARM_S), nc, REF_REFIT_S):
        known = fit_at * k - lead_steps                      # the latest exact response the node knows
        hi = (known - h) // k
        rows = np.arange(max(taps, hi - window), hi + 1)
        w = np.linalg.lstsq(x[rows], truth[rows * k + h], rcond=None)[0]
        sel = (ci >= fit_at) & (ci < fit_at + REF_REFIT_S)
        out[sel] = x[ci[sel]] @ w
    return out


def skill(pred, true):
    return 1.0 - np.sqrt(np.mean((pred - true) ** 2)) / np.std(true)


def fed(pipe, probes, etas):
    """
    Return the reference sensor's record and the others' as the node's pipeline gives them to its predictor.

    The others' are ``wave_sensor_delay`` behind; the pipeline's predictor is set up for them.
    """
    ranges = [np.hypot(x, y) for _, x, y in probes]
    ref = int(np.argmin(ranges))
    _, x, y = probes[ref]
    if (x, y) != (0.0, 0.0):
        pipe.sim.set_sensor_position(x, y)
        pipe.predictor.rebuild()
    others = [i for i in range(len(probes)) if i != ref]
    if not others or pipe.params["wave_sensor_order"] == 0:
        return etas[ref], None
    delay = int(round(pipe.params["wave_sensor_delay"] / pipe.sim.dt))
    aux = np.full((etas.shape[1], len(others)), np.nan)
    for j, i in enumerate(others):
        pipe.predictor.add_sensor(probes[i][0])
        aux[delay:, j] = etas[i, :etas.shape[1] - delay]
    if pipe.sim.spreading_s > 0:
        # a short-crested sea: the loads from every sensor jointly, as the node makes them once it hears them
        pipe.sim.set_load_sensors([probes[i] for i in others])
        pipe.predictor.rebuild()
    return etas[ref], aux


def run_case(params, db, radiation, hs, tp, heading, seed, hours, step_change, probes=None, spreading=0.0,
             compare_origin=False, node_spreading=None):
    p = dict(params, heading_deg=float(heading),
             wave_spreading=float(spreading if node_spreading is None else node_spreading))
    pipe = VesselPipeline(p, database=db, radiation=radiation)
    sim, dt = pipe.sim, pipe.sim.dt
    duration = hours * 3600.0
    probes = probes or [("origin", 0.0, 0.0)]
    points = [(0.0, 0.0)] + [(x, y) for _, x, y in probes]
    comps, etas = record(hs, tp, heading, seed, duration, dt, step_change, spreading, points)
    eta_origin, etas = etas[0], etas[1:]
    eta_ref, aux = fed(pipe, probes, etas)
    if spreading > 0:
        if step_change is not None:
            raise SystemExit("--spreading with --step-change is not supported")
        truth_all = directional_truth(sim, comps, len(eta_origin), dt)
    else:
        # the node's own exact response: the whole-record run from its reference sensor (from the origin's
        # record it differs only by what the records' starts leave in the lightly damped modes), stepped
        # as the node steps (the block route's round-off, some 1e-10 of the largest output, would stand
        # above the bands of what a near-exact forecast leaves in the outputs a beam sea hardly moves)
        truth_all = sim.simulate_elevation(eta_ref)
    t0 = time.perf_counter()
    stamps, offsets, mean, std = node_predictions(pipe, eta_ref, aux)
    node_s = time.perf_counter() - t0
    origin_mean = None
    if compare_origin:
        alone = VesselPipeline(p, database=db, radiation=radiation)
        stamps_o, _, origin_mean, _ = node_predictions(alone, eta_origin)
        # its filters' lead may differ from the sensors' (the last predictions reach the record's end
        # sooner): compared at the prediction times both have
        at = {int(s_): i for i, s_ in enumerate(stamps_o)}
        origin_mean = np.array([origin_mean[at[int(s_)]] if int(s_) in at else np.full(origin_mean.shape[1:], np.nan)
                                for s_ in stamps])
    cols = [sim.output_names.index(n) for n in OUTPUTS if n in sim.output_names]
    names = [sim.output_names[c] for c in cols]
    truth = truth_all[:, cols]
    steps = np.round(offsets / dt).astype(int)
    result = {"names": names, "offsets": offsets, "node_s": node_s, "duration": duration,
              "sensors": " + ".join(f"{n} ({x:g}, {y:g}) m" for n, x, y in probes),
              "spreading": spreading, "node_spreading": p["wave_spreading"]}
    # the exact response the best linear predictor trains on: as far behind as the node's confirmed state
    # is when it reads the elevation at the origin
    lead_steps = excitation_filter(db, float(heading), dt).n_lead
    # skill against horizon, both predictors, at every whole second; coverage at every point
    whole = [j for j, o in enumerate(offsets) if o > 0 and abs(o - round(o)) < 1e-9]
    windows = {"all": np.ones(len(stamps), bool)}
    if step_change is not None:
        t = stamps * dt
        windows["10-20 min after the change"] = (t >= duration / 2 + 600) & (t < duration / 2 + 1200)
        windows["before the change"] = (t >= duration / 2 - 1800) & (t < duration / 2 - 60)
    for label, sel in windows.items():
        node_sk = np.full((len(whole), len(cols)), np.nan)
        ref_sk = np.full((len(whole), len(cols)), np.nan)
        for a, j in enumerate(whole):
            target = stamps[sel] + steps[j]
            true = truth[target]
            node_sk[a] = [skill(mean[sel, j, c], true[:, i]) for i, c in enumerate(cols)]
            ref = reference(etas, truth, stamps, dt, lead_steps, offsets[j])[sel]
            ref_sk[a] = [skill(ref[:, i], true[:, i]) for i in range(len(cols))]
        result[label] = (offsets[whole], node_sk, ref_sk)
        if origin_mean is not None and label == "all":
            both = sel & np.isfinite(origin_mean[:, 0, 0])
            result["origin alone"] = np.array([[skill(origin_mean[both, j, c], truth[stamps[both] + steps[j], i])
                                                for i, c in enumerate(cols)] for j in whole])
    cover = np.empty((len(offsets) - 1, len(cols)))
    for j in range(1, len(offsets)):
        err = mean[:, j, cols] - truth[stamps + steps[j]]
        cover[j - 1] = np.mean(np.abs(err) <= 2 * std[:, j, cols], axis=0)
    result["coverage"] = cover
    return result


def report(case, res):
    hs, tp, heading, seed = case
    sea = f", spreading s = {res['spreading']:g}" if res["spreading"] else ", long-crested"
    sea += f" (the node's wave_spreading {res['node_spreading']:g})"
    print(f"\nHs {hs:g} m, Tp {tp:g} s, heading {heading:g} deg, seed {seed}{sea}: {res['duration'] / 3600:g} h, "
          f"sensors {res['sensors']}, node predictions {res['node_s']:.0f} s")
    alone = res.get("origin alone")
    for label in [k for k in res if isinstance(res[k], tuple)]:
        h, node_sk, ref_sk = res[label]
        extra = " (node from the origin alone)" if alone is not None and label == "all" else ""
        print(f"  skill ({label}): node / best linear at " + ", ".join(f"{x:g}" for x in HORIZONS) + f" s{extra}")
        rows = [int(np.argmin(np.abs(h - x))) for x in HORIZONS]
        worst, loss = np.inf, -np.inf
        for i, name in enumerate(res["names"]):
            cells = "  ".join(f"{node_sk[r, i]:6.3f} / {ref_sk[r, i]:6.3f}"
                              + (f" ({alone[r, i]:6.3f})" if extra else "") for r in rows)
            worst = min(worst, min(node_sk[r, i] - ref_sk[r, i] for r in rows))
            if extra:
                loss = max(loss, max(alone[r, i] - node_sk[r, i] for r in rows))
            print(f"    {name:16s} {cells}")
        print(f"    least (node - best linear): {worst:+.3f}"
              + (f"; most (origin alone - node): {loss:+.3f}" if extra else ""))
    cov = res["coverage"]
    print(f"  +-2 sigma coverage over every point of the horizon: {100 * cov.min():.1f} to "
          f"{100 * cov.max():.1f} % (each output: "
          + ", ".join(f"{n} {100 * cov[:, i].min():.0f}-{100 * cov[:, i].max():.0f}"
                      for i, n in enumerate(res["names"])) + ")")


def figure(path, cases, results):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = results[0]["names"]
    fig, axes = plt.subplots(2, (len(names) + 1) // 2, figsize=(18, 7), sharex=True, sharey=True)
    for ax, (i, name) in zip(axes.flat, enumerate(names)):
        for case, res in zip(cases, results):
            h, node_sk, ref_sk = res["all"]
            line, = ax.plot(h, node_sk[:, i], label=f"node {case[1]:g} s {case[2]:g} deg")
            ax.plot(h, ref_sk[:, i], "--", color=line.get_color(), label="best linear")
        ax.set_title(name)
        ax.set_ylim(-0.1, 1.02)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("horizon [s]")
    axes[0, 0].set_ylabel("skill")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Prediction skill against horizon: the node (solid) and the best linear predictor (dashed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"\nfigure: {path}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--case", action="append", help="HS,TP,HEADING,SEED (repeatable)")
    ap.add_argument("--hours", type=float, default=2.0)
    ap.add_argument("--step-change", help="HS,TP of the second half of each record")
    ap.add_argument("--params", default=str(ROOT / "config" / "params.yaml"))
    ap.add_argument("--figure")
    ap.add_argument("--probe", action="append", default=[], metavar="NAME,X,Y",
                    help="a wave sensor the node sees (repeatable; default: the origin alone)")
    ap.add_argument("--spreading", type=float, default=0.0, help="cos-2s spreading exponent (0: long-crested)")
    ap.add_argument("--compare-origin", action="store_true", help="also the node from the origin's elevation alone")
    ap.add_argument("--node-spreading", type=float, help="the node's wave_spreading (default: the sea's)")
    args = ap.parse_args(argv)
    probes = []
    for text in args.probe:
        name, x, y = text.split(",")
        probes.append((name, float(x), float(y)))
    cases = [tuple(float(v) for v in c.split(",")) for c in (args.case or ["2.5,8,90,1"])]
    cases = [(hs, tp, hd, int(sd)) for hs, tp, hd, sd in cases]
    step = None if not args.step_change else tuple(float(v) for v in args.step_change.split(","))
    params = merge(defaults(), load_parameter_file(args.params))
    first = VesselPipeline(params)
    print(f"machine: {platform.node()}, {platform.processor() or platform.machine()}, python "
          f"{platform.python_version()}; parameters {args.params}; forecast {params['wave_forecast_method']}, "
          f"order {params['ar_order']}, window {params['ar_window']:g} s, refit {params['ar_refit_interval']:g} s")
    results = []
    for case in cases:
        res = run_case(params, first.db, first.radiation, *case, args.hours, step, probes, args.spreading,
                       args.compare_origin, args.node_spreading)
        report(case, res)
        results.append(res)
    if args.figure:
        figure(args.figure, cases, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
