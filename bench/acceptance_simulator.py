"""
Acceptance figures of the time-domain simulator against the frequency domain (prints a report).

    .venv/bin/python bench/acceptance_simulator.py [--quick]

1. Regular waves at 90 and 135 deg, omega 0.3..1.4 rad/s: steady-state amplitude and phase of
   every mode and of the wire tension from a time-domain run, against ``floating-body rao``
   (the database's A, B, F), with the default tuning of config/params.yaml and with none.
2. Free decay of heave, roll, pitch and both pendulum modes: the same impulse along each natural
   mode shape in the time domain and synthesized from the frequency domain, fitted alike; and the
   complex roots of the frequency domain against the time-domain model's eigenvalues.
3. JONSWAP Hs 2 m, Tp 9 s, beam seas, 3 hours: std of sway, roll, both pendulum angles and
   the tension against the spectral values, several seeds.
4. Prediction skill 1 - RMSE / std(truth) at 5, 10, 20 s for roll, both pendulum angles and
   the tension, Tp 7 s and 10 s, measured elevation only; +-2 sigma band coverage.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from floating_body_node.core.database import load_database  # noqa: E402
from floating_body_node.core.frequency_domain import natural_modes, rao  # noqa: E402
from floating_body_node.core.model import load_raos  # noqa: E402
from floating_body_node.analysis.prediction_skill import prediction_errors  # noqa: E402
from floating_body_node.core.predictor import Predictor  # noqa: E402
from floating_body_node.core.radiation import fit_database  # noqa: E402
from floating_body_node.core.simulator import Simulator, steady_sea_run  # noqa: E402
from floating_body_node.core.waves import jonswap_components, jonswap_spectrum, regular_wave, sample  # noqa: E402


def default_tuning(db) -> dict[str, float]:
    params = yaml.safe_load((ROOT / "config" / "params.yaml").read_text())["floating_body"]["ros__parameters"]
    return {name: float(v) for name, v in zip(db.dof_names, params["extra_damping"]) if v}


def tension_rao(db, x, omega, crane):
    """Return the dynamic wire tension per metre of wave amplitude from the mode RAOs (:func:`load_raos`)."""
    names, loads = load_raos(db, x, omega, crane)
    return loads[:, names.index("wire_tension")]


def regular_waves(db, radiation, tuning, heading, omega, periods=8):
    sim = Simulator(db, radiation, heading_deg=heading, extra_damping=tuning)
    x_fd = rao(db, omega, heading, tuning)
    t_fd = tension_rao(db, x_fd, omega, sim.crane)
    names = list(db.dof_names) + ["wire_tension"]
    amp_err = np.zeros((len(omega), len(names)))
    ph_err = np.zeros_like(amp_err)
    td = np.zeros((len(omega), len(names)), dtype=complex)
    for k, w in enumerate(omega):
        n = int(round(periods * 2 * np.pi / w / sim.dt))
        pad = sim.excitation.n_taps
        comp = regular_wave(1.0, w, heading)
        eta = comp.elevation(np.arange(-pad, n + pad) * sim.dt)
        force = sim.excitation.force(eta)[pad:pad + n]
        f_amp = sim.excitation.frequency_response([w])[0]
        y = sim.simulate_forces(force, sim.steady_state(w, f_amp))
        t = np.arange(n) * sim.dt
        basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones(n)])
        for j, name in enumerate(names):
            c = np.linalg.lstsq(basis, y[:, sim.output_names.index(name)], rcond=None)[0]
            td[k, j] = complex(c[0], c[1])
    fd = np.column_stack([x_fd, t_fd])
    amp = np.abs(fd)
    mask = amp > 0.1 * amp.max(axis=0)
    amp_err = np.where(mask, np.abs(np.abs(td) / np.where(amp > 0, amp, 1) - 1), 0)
    ph_err = np.where(mask, np.abs(np.degrees(np.angle(td / np.where(amp > 0, fd, 1)))), 0)
    return names, amp_err.max(axis=0), ph_err.max(axis=0)


def _damped_cosine_period(t, sig, omega0):
    """Period [s] and damping ratio of a damped cosine (plus offset) fitted to ``sig``."""
    from scipy.optimize import curve_fit

    model = lambda t, a, z, w, ph, c: a * np.exp(-z * w * t) * np.cos(w * t + ph) + c  # noqa: E731
    a0 = np.abs(sig).max()
    (a, zeta, w_d, ph, c), _ = curve_fit(model, t, sig, p0=(a0, 0.05, omega0, -np.pi / 2, 0.0), maxfev=20000)
    return 2 * np.pi / abs(w_d), abs(zeta)


def fd_impulse_response(db, impulse, t, dense_around=()):
    """
    Impulse response ``(2/pi) int_0^inf Re[H(w) J] cos(w t) dw`` (n_t, N) from the database's A, B directly.

    ``H = [-w^2 (M + A) - i w B + C]^-1``, A and B interpolated linearly on a fine grid (refined near
    the lightly damped roots ``dense_around``) to 3 rad/s, and above it the tail ``Re H J ~ -(M + A_top)^-1
    J / w^2``, integrated exactly.
    """
    from scipy.special import sici

    from floating_body_node.core.frequency_domain import interpolate_coefficients

    top = db.omega[-1]
    grid = [np.arange(5e-4, top, 5e-4), [top]]
    for w in dense_around:
        grid.append(np.arange(max(w - 0.03, 5e-4), min(w + 0.03, top), 2e-5))
    omega = np.unique(np.concatenate(grid))
    a, b, _ = interpolate_coefficients(db, np.clip(omega, db.omega[0], top), 90.0)   # held below 0.02 rad/s
    z = -omega[:, None, None] ** 2 * (db.mass + a) - 1j * omega[:, None, None] * b + db.stiffness
    x = np.linalg.solve(z, np.broadcast_to(impulse, (len(omega), len(impulse)))[..., None])[..., 0].real
    weights = np.zeros(len(omega))                                   # trapezoid on the non-uniform grid
    h = np.diff(omega)
    weights[:-1] += 0.5 * h
    weights[1:] += 0.5 * h
    out = np.cos(np.outer(t, omega)) @ (weights[:, None] * x)
    tail = np.linalg.solve(db.mass + a[-1], impulse)
    si = sici(top * t)[0]
    out -= (np.cos(top * t) / top - t * (0.5 * np.pi - si))[:, None] * tail
    return 2.0 / np.pi * out


def complex_roots_fd(db, modes, tol=1e-12, max_iter=200):
    """
    Roots ``lambda = -i w`` of det(-w^2 (M + A) - i w B + C) = 0, one per natural mode.

    A and B are taken at Re w (the database knows them on the real axis only; exact for small damping).
    The branch starts at the root within 10 % of the undamped frequency whose kinetic energy the mode's
    label holds most of, and is followed by continuity; roll (0.831 rad/s) and pitch (0.833 rad/s) are
    too close for a choice by frequency.
    """
    from floating_body_node.core.frequency_domain import interpolate_coefficients

    n = db.n_dof

    def roots(w):
        a, b, _ = interpolate_coefficients(db, np.array([w]), 90.0)
        inertia = db.mass + a[0]
        lin = np.block([[np.zeros((n, n)), np.eye(n)],
                        [-np.linalg.solve(inertia, db.stiffness), -np.linalg.solve(inertia, b[0])]])
        return np.linalg.eig(lin)

    out = []
    for mode in modes:
        lam, vec = roots(mode.omega)
        up = lam.imag > 0
        lam, vec = lam[up], vec[:n, up]
        # the root whose kinetic energy the mode's label holds most of, among those near the mode
        energy = np.abs(vec) ** 2 * np.diag(db.mass + db.added_mass_inf)[:, None]
        share = energy[db.index(mode.label)] / energy.sum(axis=0)
        near = np.abs(lam.imag / mode.omega - 1) < 0.1
        lam = lam[int(np.argmax(np.where(near, share, -1)))]
        for _ in range(max_iter):
            lam_new = roots(lam.imag)[0]
            lam_new = lam_new[np.argmin(np.abs(lam_new - lam))]
            done = abs(lam_new - lam) < tol * abs(lam)
            lam = lam_new
            if done:
                break
        out.append(lam)
    return np.array(out)


def free_decay(db, radiation):
    """
    Free decay of each natural mode, three references.

    (a) the complex root of the frequency domain (database A, B at the real part of the root) against
    the nearest eigenvalue of the full time-domain model (radiation states included); (b) the same
    free decay, an impulse ``J = (M + A(w_n)) v`` along the mode shape ``v``, simulated in the time
    domain and synthesized from the frequency domain (:func:`fd_impulse_response`), each fitted with the
    same damped cosine over three periods of the mode's own signal: the fitting method's bias (other
    modes the kick excites, the radiation transient) is then the same on both sides.
    """
    sim = Simulator(db, radiation)
    modes = natural_modes(db)
    roots = complex_roots_fd(db, modes)
    eig = np.linalg.eigvals(sim.model.a)
    out = []
    for mode, lam_fd in zip(modes, roots):
        lam_td = eig[np.argmin(np.abs(eig - lam_fd))]
        i_om = int(np.argmin(np.abs(db.omega - mode.omega)))
        impulse = (db.mass + db.added_mass[i_om]) @ mode.shape.real
        impulse = impulse / np.abs(impulse).max()
        n = int(round(3 * mode.period / sim.dt))
        t = np.arange(n) * sim.dt
        x0 = np.zeros(sim.model.n_states)
        x0[db.n_dof:2 * db.n_dof] = sim.model.b[db.n_dof:2 * db.n_dof] @ impulse     # (M + A_inf)^-1 J
        i = db.index(mode.label)
        y_td = sim.simulate_forces(np.zeros((n, db.n_dof)), x0)[:, i]
        y_fd = fd_impulse_response(db, impulse, t, [r.imag for r in roots])[:, i]
        p_td, z_td = _damped_cosine_period(t, y_td, mode.omega)
        p_fd, z_fd = _damped_cosine_period(t, y_fd, mode.omega)
        mismatch = np.abs(y_td - y_fd).max() / np.abs(y_fd).max()
        out.append(dict(label=mode.label, undamped=mode.period, root_fd=lam_fd, eig_td=lam_td, decay_td=p_td,
                        decay_fd=p_fd, zeta_td=z_td, zeta_fd=z_fd, mismatch=mismatch))
    return out


def jonswap_stats(db, radiation, tuning, seeds):
    sim = Simulator(db, radiation, extra_damping=tuning)
    omega = np.linspace(0.2, 2.5, 4601)
    x = rao(db, omega, 90.0, tuning)
    s = jonswap_spectrum(omega, 2.0, 9.0, 3.3)
    signals = {"sway": x[:, 1], "roll": x[:, 3], "pendulum_alpha": x[:, 6], "pendulum_gamma": x[:, 7],
               "wire_tension": tension_rao(db, x, omega, sim.crane)}
    spectral = {k: np.sqrt(np.trapezoid(np.abs(v) ** 2 * s, omega)) for k, v in signals.items()}
    ratios = {k: [] for k in signals}
    for seed in seeds:
        comp = jonswap_components(2.0, 9.0, 3.3, 90.0, seed=seed, duration_hint=3 * 3600.0)
        y = steady_sea_run(sim, comp, 3 * 3600.0)
        for k in signals:
            ratios[k].append(np.std(y[:, sim.output_names.index(k)]) / spectral[k])
    return spectral, ratios


def prediction_skill(db, radiation, tuning, tp, duration, seed=21):
    t, eta = sample(jonswap_components(2.0, tp, 3.3, 90.0, seed=seed), 20.0, duration)
    truth = Simulator(db, radiation, extra_damping=tuning).simulate_elevation(eta)
    sim = Simulator(db, radiation, extra_damping=tuning)
    pred = Predictor(sim)
    names = ("roll", "pendulum_alpha", "pendulum_gamma", "wire_tension")
    horizons = (0.0, 5.0, 10.0, 20.0)
    start = int(700 / sim.dt)
    err, hit = prediction_errors(pred, eta, truth, names, horizons, start=start)
    # a perfect elevation forecast gives the hindcast: checked on a second predictor, every 2000 samples
    check = Predictor(Simulator(db, radiation, extra_damping=tuning))
    worst_perfect = 0.0
    scale = np.abs(truth - sim.system.y0).max(axis=0)
    for n in range(len(eta)):
        check.push(eta[n])
        if n >= start and n % 2000 == 0 and n + check.m_total < len(eta):
            pf = check.predict(forecast=eta[n + 1:n + check.m_total])
            idx = n + np.round(pf.time_offsets / sim.dt).astype(int)
            worst_perfect = max(worst_perfect, float(np.max(np.abs(pf.mean - truth[idx]) / scale)))
    std = {name: np.std(truth[start:, sim.output_names.index(name)]) for name in names}
    skill = {key: 1 - np.sqrt(np.mean(np.square(v))) / std[key[0]] for key, v in err.items()}
    coverage = {key: float(np.mean(v)) for key, v in hit.items()}
    return skill, coverage, worst_perfect


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer frequencies, seeds and a shorter record")
    args = parser.parse_args(argv)
    db = load_database(ROOT / "config" / "crane_barge.npz")
    t0 = time.perf_counter()
    radiation = fit_database(db)
    print(f"radiation fit: {radiation.n_states} states in {time.perf_counter() - t0:.1f} s")
    tuning = default_tuning(db)
    omega = np.arange(0.30, 1.4001, 0.1 if args.quick else 0.02)
    print("\n1. regular waves, worst |TD/FD - 1| [%] and phase [deg] where |FD| > 10 % of the mode's max")
    for label, damp in (("default tuning", tuning), ("no extra damping", {})):
        for heading in (90.0, 135.0):
            names, amp, ph = regular_waves(db, radiation, damp, heading, omega)
            print(f"  {label:16s} {heading:5.0f} deg: " + ", ".join(
                f"{n} {100 * a:.2f}%/{p:.2f}deg" for n, a, p in zip(names, amp, ph)))
    print("\n2. free decay (no extra damping). (a) complex root: FD det(-w^2 (M+A) - i w B + C) = 0 (A, B at Re w)"
          " vs the nearest eigenvalue of the time-domain model; (b) the same impulse along the mode shape,"
          " time domain vs synthesized from the FD, each fitted with a damped cosine over three periods")
    for r in free_decay(db, radiation):
        p_fd, p_td = 2 * np.pi / r["root_fd"].imag, 2 * np.pi / r["eig_td"].imag
        z_fd, z_td = -r["root_fd"].real / abs(r["root_fd"]), -r["eig_td"].real / abs(r["eig_td"])
        print(f"  {r['label']:15s} undamped FD {r['undamped']:7.3f} s | (a) root FD {p_fd:7.3f} s (zeta {z_fd:.4f}), "
              f"TD eig {p_td:7.3f} s (zeta {z_td:.4f}): {100 * (p_td / p_fd - 1):+.2f}% | (b) decay FD "
              f"{r['decay_fd']:7.3f} s (zeta {r['zeta_fd']:.4f}), TD {r['decay_td']:7.3f} s (zeta {r['zeta_td']:.4f}): "
              f"{100 * (r['decay_td'] / r['decay_fd'] - 1):+.2f}%, max |TD - FD| {100 * r['mismatch']:.2f}% of peak")
    seeds = (11, 12) if args.quick else (11, 12, 13, 14, 15)
    spectral, ratios = jonswap_stats(db, radiation, tuning, seeds)
    print(f"\n3. JONSWAP Hs 2 m Tp 9 s beam, 3 h, default tuning: std / spectral value, seeds {seeds}")
    for k, r in ratios.items():
        print(f"  {k:15s} spectral {spectral[k]:.4g}  ratios " + " ".join(f"{v:.3f}" for v in r)
              + f"  mean {np.mean(r):.3f}")
    duration = 1800.0 if args.quick else 3 * 3600.0
    print(f"\n4. prediction skill 1 - RMSE/std and +-2 sigma coverage, measured elevation only, {duration:.0f} s")
    for tp in (7.0, 10.0):
        skill, coverage, perfect = prediction_skill(db, radiation, tuning, tp, duration)
        print(f"  Tp {tp:4.1f} s (perfect-forecast max relative error {perfect:.1e})")
        for name in ("roll", "pendulum_alpha", "pendulum_gamma", "wire_tension"):
            print(f"    {name:15s} " + "  ".join(
                f"{h:4.0f}s: skill {skill[(name, h)]:+.2f} cover {100 * coverage[(name, h)]:.0f}%"
                for h in (0.0, 5.0, 10.0, 20.0)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
