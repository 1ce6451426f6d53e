"""Speed and memory of the simulator and predictor on the reference case (prints medians).

    .venv/bin/python bench/bench_simulator.py [--repeats 5] [--naive-seconds 300] [--blas-threads 1]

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


def naive_run(db, eta, dt, heading, added_mass_inf, kernel_time=40.0):
    """Cummins with mu(t) = int_0^t K(t - s) q'(s) ds by the trapezoidal rule on the stored velocity history."""
    from scipy.integrate import solve_ivp

    from floating_body_node.core.excitation import excitation_filter

    n = db.n_dof
    force = excitation_filter(db, heading, dt).force(eta)
    tk = np.arange(0.0, kernel_time, dt)
    kernel = retardation_kernel(db.omega, db.radiation_damping, tk)          # (n_t, N, N)
    inertia_inv = np.linalg.inv(db.mass + added_mass_inf)     # the model's (Kramers-Kronig consistent) A_inf
    extra = np.zeros(n)
    for name, v in TUNED.items():
        extra[db.index(name)] = v
    history = np.zeros((len(eta) + 1, n))
    state = np.zeros(2 * n)
    out = np.empty((len(eta), n))
    nk = len(tk)
    for k in range(len(eta)):
        history[k] = state[n:]
        lo = max(0, k - nk + 1)
        past = history[lo:k + 1][::-1]                                       # q'(t_k - j dt)
        w = np.full(len(past), dt)
        w[0] = w[-1] = 0.5 * dt
        mu = np.einsum("j,jab,jb->a", w, kernel[:len(past)], past)
        f0, f1 = force[k], force[min(k + 1, len(eta) - 1)]

        def rhs(t, x):
            q, v = x[:n], x[n:]
            f = f0 + (f1 - f0) * t / dt
            return np.concatenate([v, inertia_inv @ (f - mu - extra * v - db.stiffness @ q)])

        out[k] = state[:n]
        state = solve_ivp(rhs, (0.0, dt), state, rtol=1e-8, atol=1e-12).y[:, -1]
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--naive-seconds", type=float, default=300.0)
    parser.add_argument("--blas-threads", type=int, default=1, help="BLAS threads (default 1)")
    args = parser.parse_args(argv)
    db = load_database(ROOT / "config" / "crane_barge.npz")
    radiation = fit_database(db)
    sim = Simulator(db, radiation, extra_damping=TUNED)
    print(f"reference case: {sim.model.n_states} states ({radiation.n_states} radiation), "
          f"{len(sim.output_names)} outputs, dt {sim.dt} s, excitation FIR {sim.excitation.n_taps} taps "
          f"(lead {sim.excitation.lead_time:.2f} s)")
    _, eta = sample(jonswap_components(2.0, 9.0, 3.3, 90.0, seed=3), 1 / sim.dt, 3 * 3600.0)

    pred = Predictor(sim)
    for e in eta[:14000]:
        pred.push(e)
    block = eta[14000:16000]
    step_us = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        for e in block:
            pred.push(e)
        step_us.append((time.perf_counter() - t0) / len(block) * 1e6)
    print(f"one live step (FIR + state + all outputs, Predictor.push): median {statistics.median(step_us):.2f} us")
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
    print(f"one {pred.horizon_steps * sim.dt:.0f} s prediction with bands and lift window: median {t_pred * 1e3:.2f} ms")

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

    # naive baseline on the same irregular record: the same equation, the convolution done directly
    n_naive = int(round(args.naive_seconds / sim.dt))
    t0 = time.perf_counter()
    y_naive = naive_run(db, eta[:n_naive], sim.dt, 90.0, radiation.added_mass_inf)
    t_naive = time.perf_counter() - t0
    y_ss = sim_h.simulate_elevation(eta[:n_naive])
    diffs = []
    for name in ("sway", "roll", "pendulum_gamma"):
        i = db.index(name)
        diffs.append(f"{name} {np.abs(y_naive[:, i] - y_ss[:, i]).max() / np.abs(y_ss[:, i]).max():.2%}")
    print(f"naive solve_ivp + direct convolution, {args.naive_seconds:.0f} s record: {t_naive:.1f} s, "
          f"real-time factor {args.naive_seconds / t_naive:.1f}; largest difference to the state-space run "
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
    sys.exit(main())
