"""
Sectional loads of the elastic barge in the time domain against the frequency domain (issue 6).

    .venv/bin/python bench/acceptance_sectional.py [--headings 0,120,150] [--sections 0] [--step 0.04] [--speed]

For each heading and regular-wave frequency (0.3 to 2.2 rad/s by ``--step``, on the database
grid), a
whole-record time-domain run of the simulator (``steady_sea_run``: no transient,
120 s) with the sectional outputs; the complex amplitude of each load by a
least-squares fit of ``cos`` and ``sin`` at the wave frequency, against the
frequency domain (``rao`` motions of the database, then the force summation of
``core.sectional``).  Prints per load the largest difference over the band,
relative to the frequency-domain peak, and at the peak; then the bow-section
residual (which vanishes in the frequency domain) relative to the midship peak.
The time-domain model carries two fits the frequency domain does not: the
radiation kernel of the motions (``core.radiation``) and the section memory
(``core.sectional_model``); The bench ``bench/acceptance_simulator.py`` isolates
the fits for the motions; here the sections' own fit is checked by the tests
(``test/test_sectional_time_domain.py``: the model rows equal the fits' frequency domain).
``--speed`` also times the live model of the node with the database's sections (predictor
build, one step, one prediction) and its traced peak memory.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from floating_body_node.core.database import load_database  # noqa: E402
from floating_body_node.core.frequency_domain import rao  # noqa: E402
from floating_body_node.core.radiation import fit_database  # noqa: E402
from floating_body_node.core.sectional import LOAD_NAMES, sectional_loads  # noqa: E402
from floating_body_node.core.sectional_model import output_name, sectional_outputs  # noqa: E402
from floating_body_node.core.simulator import Simulator, steady_sea_run  # noqa: E402
from floating_body_node.core.waves import WaveComponents  # noqa: E402


def regular_amplitudes(sim: Simulator, omega: float, heading_deg: float, rows: list[int],
                       duration_s: float = 120.0) -> np.ndarray:
    """Complex amplitudes (exp(-i omega t), per metre of wave) of the outputs ``rows`` in a regular wave."""
    comps = WaveComponents(np.array([omega]), np.array([1.0]), np.array([0.0]), heading_deg)
    y = steady_sea_run(sim, comps, duration_s)[:, rows]
    t = np.arange(len(y)) * sim.dt
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t)])
    coef = np.linalg.lstsq(basis, y - y.mean(axis=0), rcond=None)[0]
    return coef[0] + 1j * coef[1]


def frequency_domain_loads(db, omega: np.ndarray, heading_deg: float, sections: list[float]):
    """``rao`` motions and the force-summation loads (n_omega, n_section, 5) of the database."""
    xi = rao(db, omega, heading_deg)
    return sectional_loads(db, omega, heading_deg, xi, sections).total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--database", default=str(ROOT / "config" / "elastic_barge.npz"))
    parser.add_argument("--headings", default="0,120,150")
    parser.add_argument("--sections", default="0")
    parser.add_argument("--step", type=float, default=0.04, help="on the 0.02 rad/s database grid, where the "
                        "frequency domain is exact (between its points it interpolates linearly)")
    parser.add_argument("--speed", action="store_true")
    args = parser.parse_args()
    db = load_database(args.database)
    t0 = time.perf_counter()
    radiation = fit_database(db)
    t1 = time.perf_counter()
    xs = [float(v) for v in args.sections.split(",")]
    half = 0.5 * float(db.metadata["case_hull_length"])
    sec = sectional_outputs(db, xs + [half])
    t2 = time.perf_counter()
    print(f"radiation fit {t1 - t0:.1f} s ({radiation.n_states} states); section memory fit {t2 - t1:.1f} s "
          f"({sec.n_states} states, orders {sec.orders.tolist()}, largest misfit per column "
          f"{np.round(100 * sec.fit_error, 2).tolist()} %)")
    omega = np.round(np.arange(0.3, 2.2 + 1e-9, args.step), 6)
    for heading in [float(v) for v in args.headings.split(",")]:
        sim = Simulator(db, radiation, dt=0.05, heading_deg=heading, sections=sec)
        names = sim.output_names
        fd = frequency_domain_loads(db, omega, heading, xs + [half])
        rows = [names.index(output_name(load, x)) for x in xs + [half] for load in LOAD_NAMES]
        td = np.array([regular_amplitudes(sim, w, heading, rows) for w in omega]).reshape(len(omega), -1, 5)
        print(f"\nheading {heading:g} deg (lead time {sim.excitation.lead_time:.1f} s), {len(omega)} frequencies")
        for k, x in enumerate(xs):
            for i_load, load in enumerate(LOAD_NAMES):
                f, t = fd[:, k, i_load], td[:, k, i_load]
                peak = np.max(np.abs(f))
                if peak < 1e-6 * np.max(np.abs(fd[:, k])):
                    print(f"  {output_name(load, x):32s} zero by symmetry (FD peak {peak:.1e}, TD largest "
                          f"{np.max(np.abs(t)):.1e})")
                    continue
                j = int(np.argmax(np.abs(f)))
                diff = np.abs(t - f) / peak
                amp = np.abs(np.abs(t) - np.abs(f)) / peak
                print(f"  {output_name(load, x):32s} FD peak {peak:9.3e} at {omega[j]:.2f} rad/s: TD - FD "
                      f"largest {100 * diff.max():5.2f} % of peak (amplitude {100 * amp.max():5.2f} %, at "
                      f"{omega[int(np.argmax(amp))]:.2f}), at the peak {100 * diff[j]:5.2f} %")
        bow = td[:, -1]
        ref = np.max(np.abs(fd[:, 0]), axis=0)
        print("  bow residual / midship peak: " + ", ".join(
            f"{load} {100 * np.max(np.abs(bow[:, i])) / ref[i]:.1e} %" for i, load in enumerate(LOAD_NAMES)
            if ref[i] > 1e-6 * ref.max()))
    if args.speed:
        speed(db, radiation)


def speed(db, radiation) -> None:
    """Return the node's live model with all the database's inner sections, heading 150 deg."""
    import tracemalloc

    from floating_body_node.core.predictor import Predictor
    sec = sectional_outputs(db)
    sim = Simulator(db, radiation, dt=0.05, heading_deg=150.0, sections=sec)
    tracemalloc.start()
    t0 = time.perf_counter()
    pred = Predictor(sim, horizon_s=20.0, stride=4, lift=None)
    build = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    eta = np.sin(0.8 * np.arange(4000) * 0.05)
    t0 = time.perf_counter()
    for z in eta:
        pred.push(float(z))
    step = (time.perf_counter() - t0) / len(eta)
    t0 = time.perf_counter()
    for _ in range(10):
        pred.predict()
    predict = (time.perf_counter() - t0) / 10
    print(f"\nlive model, sections {sec.x.tolist()} m: {sim.model.n_states} states, {sim.model.n_inputs} inputs, "
          f"lead {sim.excitation.lead_time:.1f} s; predictor build {build:.1f} s (peak traced {peak / 1e6:.0f} MB), "
          f"step {1e6 * step:.0f} us (AR refits included), 20 s prediction {1e3 * predict:.1f} ms")


if __name__ == "__main__":
    main()
