"""The discrete simulator against the frequency domain, analytic cases, and its own two entry points."""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.errors import FloatingBodyError
from floating_body_node.core.frequency_domain import rao
from floating_body_node.core.model import ContinuousModel, Crane, load_raos
from floating_body_node.core.simulator import Simulator, discretize, steady_sea_run
from floating_body_node.core.waves import jonswap_components, regular_wave, sample


@pytest.fixture(scope="module")
def sim(bundled_db, radiation):
    return Simulator(bundled_db, radiation, dt=0.05, heading_deg=90.0, extra_damping=None)


def scalar_model(a: float, b: float) -> ContinuousModel:
    return ContinuousModel(("x",), np.array([[a]]), np.array([[b]]), np.eye(1), np.zeros((1, 1)),
                           np.zeros(1), ("x",), 0)


def test_first_order_hold_is_exact_for_a_ramp():
    """Solve x' = -0.7 x + 2 u with u = t: x(t) = (2 / 0.7) (t - (1 - exp(-0.7 t)) / 0.7)."""
    system = discretize(scalar_model(-0.7, 2.0), 0.1)
    t = np.arange(0, 5, 0.1)
    xi, out = np.zeros(1), []
    for u in t:
        out.append((system.c @ xi + system.d @ [u])[0])
        xi = system.phi @ xi + system.gamma @ [u]
    exact = 2 / 0.7 * (t - (1 - np.exp(-0.7 * t)) / 0.7)
    np.testing.assert_allclose(out, exact, atol=1e-12)


def test_first_order_hold_has_no_phase_lag():
    """An undamped oscillator x'' + w0^2 x = u driven at w: the discrete steady state has the continuous phase."""
    w0, w, dt = 1.0, 1.4, 0.05
    model = ContinuousModel(("x",), np.array([[0, 1], [-w0 ** 2, -0.02]]), np.array([[0.0], [1.0]]),
                            np.array([[1.0, 0.0]]), np.zeros((1, 1)), np.zeros(1), ("x",), 0)
    system = discretize(model, dt)
    discrete = system.frequency_response([w])[0, 0, 0]
    continuous = 1.0 / (w0 ** 2 - w ** 2 - 1j * w * 0.02)
    assert abs(discrete / continuous) == pytest.approx(1.0, abs=1e-3)
    assert np.degrees(np.angle(discrete / continuous)) == pytest.approx(0.0, abs=0.05)


def test_one_step_and_whole_record_are_the_same_matrices(sim):
    rng = np.random.default_rng(1)
    forces = rng.normal(size=(400, sim.model.n_dof)) * 1e6
    sim.reset()
    stepped = np.array([sim.step(f) for f in forces])
    whole = sim.simulate_forces(forces)
    assert np.array_equal(stepped, whole)
    fast = sim.simulate_forces_fast(forces)
    scale = np.abs(whole - sim.system.y0).max(axis=0)
    assert np.max(np.abs(fast - whole) / np.where(scale > 0, scale, 1.0)) < 1e-8
    sim.reset()


@pytest.mark.parametrize("n_t", [1, 7, 403, 20011])
def test_block_modal_path_equals_the_step_path(sim, n_t):
    """
    Check blocks of steps against the step-by-step result.

    Blocks of 8 steps and chunks, a record that ends inside a block, a start away from rest, and force
    columns that are all zero (skipped by the fast path): still the step-by-step result to round-off.
    """
    rng = np.random.default_rng(n_t)
    forces = rng.normal(size=(n_t, sim.model.n_dof)) * 1e6
    forces[:, [0, 4, 5]] = 0.0
    xi0 = rng.normal(size=sim.model.n_states) * 1e-2
    whole = sim.simulate_forces(forces, xi0)
    fast = sim.simulate_forces_fast(forces, xi0, chunk=4000)
    scale = np.abs(whole - sim.system.y0).max(axis=0)
    rolling = [sim.output_names.index(n) for n in ("heave", "roll", "pendulum_gamma", "wire_tension")]
    assert np.max(np.abs(fast - whole)[:, rolling] / scale[rolling]) < 1e-8


def test_time_domain_steady_state_equals_the_frequency_domain(sim, fitted_db):
    """Same A(omega), B(omega) (the fit's): only the discretization and the FIR differ, by < 0.3 %."""
    omega = np.arange(0.3, 1.41, 0.05)
    expected = rao(fitted_db, omega, 90.0)
    for k, w in enumerate(omega):
        response = sim.system.frequency_response([w])[0] @ sim.excitation.frequency_response([w])[0]
        x = response[:sim.model.n_dof]
        big = np.abs(expected[k]) > 0.1 * np.abs(expected).max(axis=0)
        ratio = x[big] / expected[k][big]
        assert np.all(np.abs(np.abs(ratio) - 1) < 3e-3), (w, np.abs(ratio))
        assert np.all(np.abs(np.degrees(np.angle(ratio))) < 0.3), (w, np.degrees(np.angle(ratio)))


def test_regular_wave_run_from_the_steady_state_stays_periodic(sim, fitted_db):
    """Start on the periodic solution, step 200 s of a regular wave: amplitude and phase hold (roll, gamma)."""
    w, a = 0.6, 1.0
    dt = sim.dt
    n = int(round(200 / dt))
    t = np.arange(n) * dt
    comp = regular_wave(a, w, 90.0)
    # the FIR reaches lead_time ahead and its lag behind: sample the wave over a longer span
    pad = sim.excitation.n_taps
    eta_long = comp.elevation(np.arange(-pad, n + pad) * dt)
    force = sim.excitation.force(eta_long)[pad:pad + n]
    f_amp = sim.excitation.frequency_response([w])[0] * a
    xi0 = sim.steady_state(w, f_amp, t0=0.0)
    y = sim.simulate_forces(force, xi0)
    expected = rao(fitted_db, [w], 90.0)[0]
    for name in ("roll", "pendulum_gamma", "sway"):
        i = sim.output_names.index(name)
        fit = np.linalg.lstsq(np.column_stack([np.cos(w * t), np.sin(w * t)]), y[:, i], rcond=None)[0]
        measured = complex(fit[0], fit[1])      # x = Re[X e^{-iwt}] = Xr cos + Xi sin
        assert abs(measured) == pytest.approx(abs(expected[sim.model.dof_names.index(name)]), rel=3e-3)


def test_wire_force_is_consistent_with_the_payload_equation(sim):
    """Two first-order forms of the tip force agree on a run: -m a_P + m g theta x k = (-m g alpha, m g gamma)."""
    t, eta = sample(jonswap_components(2.0, 9.0, 3.3, 90.0, seed=4), 20.0, 300.0)
    y = sim.simulate_elevation(eta)
    names = sim.output_names
    m, g = sim.crane.payload_mass, sim.db.g
    get = lambda n: y[:, names.index(n)]  # noqa: E731
    # payload acceleration from the mode accelerations at the payload (earth frame)
    p = np.array([30.0, 12.0, 20.0]) - np.array([0, 0, 1.0])
    acc_y = get("sway_acceleration") + get("yaw_acceleration") * p[0] - get("roll_acceleration") * p[2] \
        + 25.0 * get("pendulum_gamma_acceleration")
    lhs = -m * acc_y - m * g * get("roll")
    np.testing.assert_allclose(lhs, get("tip_force_y"), rtol=0, atol=2e-3 * np.abs(get("tip_force_y")).max())
    assert get("wire_tension").mean() == pytest.approx(m * g, rel=1e-3)


TUNED = {"roll": 1.0e8, "pendulum_alpha": 3.0e6, "pendulum_gamma": 3.0e6}   # config/params.yaml's, without DP


def _jonswap_run(sim, seed):
    comp = jonswap_components(2.0, 9.0, 3.3, 90.0, seed=seed, duration_hint=3 * 3600.0)
    f_amp = sim.excitation.frequency_response(comp.omega) * comp.complex_amplitudes[:, None]
    return comp, f_amp, steady_sea_run(sim, comp, 3 * 3600.0)


def test_jonswap_run_is_the_exact_superposition(bundled_db, radiation):
    """3 hours of an irregular sea: the simulated series equals the sum of the steady responses, sample by sample."""
    sim = Simulator(bundled_db, radiation, dt=0.05, heading_deg=90.0, extra_damping=TUNED)
    comp, f_amp, y = _jonswap_run(sim, 11)
    h = np.einsum("kyu,ku->ky", sim.system.frequency_response(comp.omega), f_amp)    # (n_comp, ny)
    t = np.arange(len(y)) * sim.dt
    for name in ("roll", "pendulum_gamma", "wire_tension"):
        i = sim.output_names.index(name)
        picks = np.arange(0, len(t), 997)
        exact = (h[:, i][None, :] * np.exp(-1j * np.outer(t[picks], comp.omega))).sum(axis=1).real
        exact += sim.system.y0[i]
        scale = np.abs(exact - sim.system.y0[i]).max()
        assert np.abs(y[picks, i] - exact).max() < 1e-6 * scale, name


def test_jonswap_statistics_match_the_spectral_values(bundled_db, radiation):
    """
    Check the motion statistics of 3 hours of beam seas.

    Hs 2 m, Tp 9 s beam seas, 3 hours, default tuning: std of sway, roll, gamma and the tension against the
    spectral value (the integral of |RAO|^2 S of the database's RAO) to 3 %.  The narrow-band alpha swing
    (excited in beam seas only through the payload's offset) has a sampling spread of about 5 % over one
    3-hour record, so it is held to 10 % here; bench/acceptance_simulator.py reports several seeds.
    """
    from floating_body_node.core.waves import jonswap_spectrum
    sim = Simulator(bundled_db, radiation, dt=0.05, heading_deg=90.0, extra_damping=TUNED)
    omega = np.linspace(0.2, 2.5, 4601)
    x = rao(bundled_db, omega, 90.0, TUNED)
    spectrum = jonswap_spectrum(omega, 2.0, 9.0, 3.3)
    load_names, loads = load_raos(bundled_db, x, omega)
    tension_rao = loads[:, load_names.index("wire_tension")]
    signals = {"sway": (x[:, 1], 0.03), "roll": (x[:, 3], 0.03), "pendulum_alpha": (x[:, 6], 0.10),
               "pendulum_gamma": (x[:, 7], 0.03), "wire_tension": (tension_rao, 0.03)}
    _, _, y = _jonswap_run(sim, 12)
    for name, (response, tol) in signals.items():
        spectral = np.sqrt(np.trapezoid(np.abs(response) ** 2 * spectrum, omega))
        assert np.std(y[:, sim.output_names.index(name)]) == pytest.approx(spectral, rel=tol), name


def test_changing_the_crane_keeps_the_state_continuous(bundled_db, radiation):
    sim = Simulator(bundled_db, radiation, dt=0.05, heading_deg=90.0)
    rng = np.random.default_rng(2)
    forces = rng.normal(size=(200, sim.model.n_dof)) * 1e6
    for f in forces[:100]:
        sim.step(f)
    before = sim.physical_state(forces[100])
    sim.set_crane(Crane(400000.0, 15.0, (30.0, 12.0, 45.0)))
    assert sim.rebuild_time_s < 1.0
    sim.align(forces[100])
    after = sim.physical_state(forces[100])
    np.testing.assert_allclose(after, before, rtol=1e-12, atol=1e-12 * np.abs(before).max())
    i = sim.model.dof_names.index("pendulum_gamma")
    assert sim.model.a[sim.model.n_dof + i, i] != 0


def test_bad_parameters_are_refused(bundled_db, radiation):
    with pytest.raises(FloatingBodyError, match="extra_damping"):
        Simulator(bundled_db, radiation, extra_damping=[1.0, 2.0])
    sim = Simulator(bundled_db, radiation)
    with pytest.raises(FloatingBodyError, match="wire length"):
        sim.set_crane(Crane(400000.0, -1.0, (30.0, 12.0, 45.0)))
    with pytest.raises(FloatingBodyError, match="finite"):
        sim.simulate_elevation(np.array([0.0, np.nan]))


def test_the_closed_model_is_stable_and_the_radiation_passive(sim, radiation):
    """The vessel with its fitted radiation memory has no growing mode (only the free drift at zero)."""
    from floating_body_node.core.radiation import check_passivity
    eig = np.linalg.eigvals(sim.model.a)
    assert np.max(eig.real) < 1e-9
    assert np.sum(np.abs(eig) < 1e-9) >= 3          # surge, sway, yaw drift: no restoring
    passive, min_eig, _ = check_passivity(radiation, np.linspace(0.0, 10.0, 2001))
    scale = np.abs(radiation.transfer(np.linspace(0.01, 3.0, 300))).max()
    assert passive or min_eig > -1e-9 * scale
    # the discrete system: every mode inside or on the unit circle
    assert np.max(np.abs(np.linalg.eigvals(sim.system.phi))) < 1 + 1e-9


def test_payload_loads_equal_the_frequency_domain_loads(sim, fitted_db):
    """Tension, tip force, payload motion and wire angles: the simulator's outputs vs load_raos of the FD RAOs."""
    omega = np.arange(0.3, 1.41, 0.1)
    names, expected = load_raos(fitted_db, rao(fitted_db, omega, 90.0), omega)
    for k, w in enumerate(omega):
        response = sim.system.frequency_response([w])[0] @ sim.excitation.frequency_response([w])[0]
        for j, name in enumerate(names):
            value = response[sim.output_names.index(name)]
            scale = np.abs(expected[:, j]).max()
            assert abs(value - expected[k, j]) < 4e-3 * scale, (w, name)
