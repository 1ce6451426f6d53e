"""
Speed and memory of the simulator and predictor on the reference case (prints medians).

    .venv/bin/python bench/bench_simulator.py [--repeats 5] [--naive-seconds 300] [--naive-repeats 3]
        [--naive-accuracy] [--blas-threads 1]

- one whole step (excitation FIR from the last elevation samples, state update, all outputs),
  as the live node calls it (Predictor.push), and the nowcast;
- real-time factor of a 3-hour whole-record run (hindcast: FIR by FFT, then the modal
  whole-record path; and the step-by-step path);
- one 20 s prediction with its bands and the lift window;
- the naive baseline: the Cummins equation with the convolution integral evaluated directly
  (the retardation kernel on a grid), time-stepped with scipy's solve_ivp, on a shorter record
  (its cost is linear in the record length once the kernel window is full), at equal accuracy
  against the frequency domain (checked in regular waves);
- peak memory of a 24-hour whole-record run.
"""

from __future__ import annotations

import os
import sys

# Small matrix-vector products run best on one BLAS thread (a second thread only adds
# synchronisation, and on this 2-core machine it fights the other work): the node runs this way.
# Pass --blas-threads N to measure otherwise.
if "--blas-threads" in sys.argv:
    os.environ["OPENBLAS_NUM_THREADS"] = os.environ["OMP_NUM_THREADS"] = sys.argv[sys.argv.index("--blas-threads") + 1]
else:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import resource
import statistics
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from floating_body_node.core.database import load_database  # noqa: E402
from floating_body_node.core.predictor import Predictor  # noqa: E402
from floating_body_node.core.radiation import fit_database, retardation_kernel  # noqa: E402
from floating_body_node.core.simulator import Simulator  # noqa: E402
from floating_body_node.core.waves import jonswap_components, sample  # noqa: E402

TUNED = {"roll": 1.0e8, "pendulum_alpha": 3.0e6, "pendulum_gamma": 3.0e6}


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def naive_run(db, eta, dt, heading, added_mass_inf, kernel_time=40.0, rtol=1e-6, substeps=1,
              memory="interpolated", kernel_tail=True, stats=None):
    """
    Cummins with mu(t) = int_0^t K(t - s) q'(s) ds evaluated directly, time-stepped with solve_ivp.

    The velocity history is stored every ``h = dt / substeps``; ``solve_ivp`` (RK45, ``rtol``,
    ``atol = 1e-12``) integrates each interval ``h`` with the force linear across it.  The
    memory integral over ``[0, kernel_time]`` of the stored history is a trapezoidal sum; the
    kernel is :func:`retardation_kernel` of the database's ``B`` (tapered at the top frequency,
    or with ``kernel_tail`` continued as ``omega^-2``).
    ``memory="interpolated"`` evaluates it at every right-hand-side call: the past part with
    the kernel interpolated linearly in time between the two grid-aligned sums, plus the
    trapezoid over the open interval from the last stored velocity to the current one
    (second order in h); ``memory="frozen"`` takes it once per interval, at its start, and holds
    it (first order: the memory force lags by h / 2).  Returns the positions (n, N).
    """
    from scipy.integrate import solve_ivp

    from floating_body_node.core.excitation import excitation_filter

    n = db.n_dof
    h = dt / substeps
    force = excitation_filter(db, heading, dt).force(eta)
    tk = np.arange(0.0, kernel_time + 1.5 * h, h)
    kernel = retardation_kernel(db.omega, db.radiation_damping, tk, taper=not kernel_tail,
                                tail=kernel_tail)                            # (n_t, N, N)
    nk = len(tk) - 1
    k0, k1 = kernel[0], kernel[1]
    inertia_inv = np.linalg.inv(db.mass + added_mass_inf)     # the model's (Kramers-Kronig consistent) A_inf
    extra = np.zeros(n)
    for name, v in TUNED.items():
        extra[db.index(name)] = v
    n_fine = len(eta) * substeps
    history = np.zeros((n_fine + 1, n))
    state = np.zeros(2 * n)
    out = np.empty((len(eta), n))
    nfev = 0
    for k in range(n_fine):
        history[k] = state[n:]
        lo = max(0, k - nk + 1)
        past = history[lo:k + 1][::-1]                                       # q'(t_k - j h)
        w = np.full(len(past), h)
        w[0] = w[-1] = 0.5 * h
        if len(past) == 1:
            w[0] = 0.0          # t = 0: nothing to integrate yet
        mu0 = np.einsum("j,jab,jb->a", w, kernel[:len(past)], past)
        if memory == "interpolated":
            mu1 = np.einsum("j,jab,jb->a", w, kernel[1:len(past) + 1], past)
        v_k = state[n:]
        i_out, r = divmod(k, substeps)
        f_a = force[i_out] + (force[min(i_out + 1, len(eta) - 1)] - force[i_out]) * r / substeps
        f_b = force[i_out] + (force[min(i_out + 1, len(eta) - 1)] - force[i_out]) * (r + 1) / substeps

        def rhs(t, x):
            q, v = x[:n], x[n:]
            f = f_a + (f_b - f_a) * t / h
            if memory == "interpolated":
                th = t / h
                mu = (1 - th) * mu0 + th * mu1 + 0.5 * t * (((1 - th) * k0 + th * k1) @ v_k + k0 @ v)
            else:
                mu = mu0
            return np.concatenate([v, inertia_inv @ (f - mu - extra * v - db.stiffness @ q)])

        if r == 0:
            out[i_out] = state[:n]
        sol = solve_ivp(rhs, (0.0, h), state, rtol=rtol, atol=1e-12)
        nfev += sol.nfev
        state = sol.y[:, -1]
    if stats is not None:
        stats["nfev_per_step"] = nfev / n_fine
    return out


def naive_accuracy(db, radiation, sim, omega, duration=600.0, ramp=150.0, **naive_kw):
    """
    Run a regular wave through both methods.

    Regular wave (1 m, beam), ramped in over ``ramp`` s, both methods from rest on the same record:
    amplitude and phase of sway, roll, pendulum gamma and heave over the last 8 periods against ``rao``.
    """
    from floating_body_node.core.frequency_domain import rao
    from floating_body_node.core.waves import regular_wave

    dt, pad = sim.dt, sim.excitation.n_taps
    n = int(round(duration / dt))
    t = np.arange(-pad, n + pad) * dt
    env = 0.5 - 0.5 * np.cos(np.pi * np.clip(t / ramp, 0.0, 1.0))
    eta = regular_wave(1.0, omega, 90.0).elevation(t) * env
    y_ss = sim.simulate_elevation(eta)[pad:pad + n]
    y_nv = naive_run(db, eta, dt, 90.0, radiation.added_mass_inf, **naive_kw)[pad:pad + n]
    x_fd = rao(db, [omega], 90.0, TUNED)[0]
    m = int(round(8 * 2 * np.pi / omega / dt))
    tt = np.arange(n)[-m:] * dt
    basis = np.column_stack([np.cos(omega * tt), np.sin(omega * tt), np.ones(m)])
    lines = []
    for name in ("sway", "roll", "pendulum_gamma", "heave"):
        i = db.index(name)
        parts = []
        for label, y in (("state-space", y_ss), ("naive", y_nv)):
            c = np.linalg.lstsq(basis, y[-m:, i], rcond=None)[0]
            ratio = complex(c[0], c[1]) / x_fd[i]
            parts.append(f"{label} {abs(ratio) - 1:+.2%} {np.degrees(np.angle(ratio)):+.2f} deg")
        lines.append(f"  omega {omega}: {name:15s} " + ", ".join(parts))
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--naive-seconds", type=float, default=300.0)
    parser.add_argument("--naive-repeats", type=int, default=3)
    parser.add_argument("--naive-accuracy", action="store_true",
                        help="also check both methods against rao in regular waves (0.6, 1.0 rad/s; ~1 min)")
    parser.add_argument("--blas-threads", type=int, default=1, help="BLAS threads (default 1)")
    args = parser.parse_args(argv)
    db = load_database(ROOT / "config" / "crane_barge.npz")
    radiation = fit_database(db)
    sim = Simulator(db, radiation, extra_damping=TUNED)
    print(f"reference case: {sim.model.n_states} states ({radiation.n_states} radiation), "
          f"{len(sim.output_names)} outputs, dt {sim.dt} s, excitation FIR {sim.excitation.n_taps} taps "
          f"(lead {sim.excitation.lead_time:.2f} s)")
    _, eta = sample(jonswap_components(2.0, 9.0, 3.3, 90.0, seed=3), 1 / sim.dt, 3 * 3600.0)

    pred = Predictor(sim, stride=4)      # config/params.yaml: horizon 20 s, stride 4, AR(24) 1 s 600 s
    for e in eta[:14000]:
        pred.push(e)
    block = eta[14000:16000]
    step_us, each_us = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        for e in block:
            t1 = time.perf_counter()
            pred.push(e)
            each_us.append((time.perf_counter() - t1) * 1e6)
        step_us.append((time.perf_counter() - t0) / len(block) * 1e6)
    each = np.array(each_us)
    refit = each[each > 20 * np.median(each)]
    print(f"one live step (FIR + state + all outputs, Predictor.push): median {np.median(each):.2f} us, "
          f"p99 {np.quantile(each, 0.99):.2f} us; with the AR refit every {pred.refit_steps} steps "
          f"({np.median(refit) / 1e3 if len(refit) else float('nan'):.2f} ms each) the mean is "
          f"{statistics.median(step_us):.2f} us")
    forces = sim.excitation.force(block)
    raw = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        for f in forces:
            sim.step(f)
        raw.append((time.perf_counter() - t0) / len(forces) * 1e6)
    print(f"one simulator step given the force (Simulator.step): median {statistics.median(raw):.2f} us")
    t_now = median_time(lambda: [pred.nowcast() for _ in range(100)], args.repeats) / 100
    print(f"nowcast (motions now, with std): median {t_now * 1e6:.1f} us")
    t_pred = median_time(lambda: [pred.predict() for _ in range(20)], args.repeats) / 20
    print(f"one {pred.horizon_steps * sim.dt:.0f} s prediction with bands and lift window: "
          f"median {t_pred * 1e3:.2f} ms")

    from floating_body_node.core.model import Crane
    lengths = iter(np.linspace(20.0, 30.0, 1000))
    t_sim = median_time(lambda: sim.set_crane(Crane(400000.0, float(next(lengths)), (30.0, 12.0, 45.0))),
                        args.repeats)
    t_pred_rebuild = median_time(pred.rebuild, args.repeats)
    print(f"hoisting (new wire length): M, C and the discrete system rebuilt in {t_sim * 1e3:.1f} ms; "
          f"the predictor's horizon matrices in {t_pred_rebuild * 1e3:.0f} ms (median)")

    sim_h = Simulator(db, radiation, extra_damping=TUNED)
    t_fast = median_time(lambda: sim_h.simulate_elevation(eta, fast=True), max(3, args.repeats // 2))
    print(f"3-hour whole record, modal path: median {t_fast:.2f} s, real-time factor {3 * 3600 / t_fast:,.0f}")
    t_direct = median_time(lambda: sim_h.simulate_elevation(eta), 1)
    print(f"3-hour whole record, step-by-step path: {t_direct:.2f} s, real-time factor {3 * 3600 / t_direct:,.0f}")

    if args.naive_accuracy:
        print("regular waves, amplitude error and phase against rao (both from rest, ramped in 150 s, 600 s):")
        for w in (0.6, 1.0):
            print("\n".join(naive_accuracy(db, radiation, sim_h, w)))
    # naive baseline on the same irregular record: the same equation, the convolution done directly
    n_naive = int(round(args.naive_seconds / sim.dt))
    naive_times = []
    for _ in range(max(1, args.naive_repeats)):
        stats = {}
        t0 = time.perf_counter()
        y_naive = naive_run(db, eta[:n_naive], sim.dt, 90.0, radiation.added_mass_inf, stats=stats)
        naive_times.append(time.perf_counter() - t0)
    t_naive = statistics.median(naive_times)
    y_ss = sim_h.simulate_elevation(eta[:n_naive])
    diffs = []
    for name in ("sway", "roll", "pendulum_gamma"):
        i = db.index(name)
        diffs.append(f"{name} {np.abs(y_naive[:, i] - y_ss[:, i]).max() / np.abs(y_ss[:, i]).max():.2%}")
    print(f"naive solve_ivp + direct convolution, {args.naive_seconds:.0f} s record: {t_naive:.1f} s, "
          f"real-time factor {args.naive_seconds / t_naive:.1f} (median of {len(naive_times)}, "
          f"{stats['nfev_per_step']:.1f} right-hand sides per step); largest difference to the state-space run "
          f"(relative to the signal's max): {', '.join(diffs)}")
    print(f"speed-up of the modal whole-record path over the naive one: "
          f"{(t_naive / args.naive_seconds) / (t_fast / (3 * 3600)):,.0f}x; of the step-by-step path: "
          f"{(t_naive / args.naive_seconds) / (t_direct / (3 * 3600)):,.0f}x")

    _, eta24 = sample(jonswap_components(2.0, 9.0, 3.3, 90.0, seed=3), 1 / sim.dt, 24 * 3600.0)
    tracemalloc.start()
    y24 = sim_h.simulate_elevation(eta24, fast=True)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"24-hour whole record ({len(eta24)} steps x {y24.shape[1]} outputs): peak traced memory "
          f"{peak / 2 ** 20:.0f} MB (the output alone {y24.nbytes / 2 ** 20:.0f} MB); process max RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    return 0


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        code = main()
    naive = ", naive baseline accuracy" if "--naive-accuracy" in sys.argv else ""
    record_results("Simulator and predictor speed" + naive, printed.getvalue(), command_line())
    sys.exit(code)
