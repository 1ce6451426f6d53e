"""Station keeping (moorings or DP) as a linear stiffness in surge, sway and yaw: frequency and time domain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floating_body_node import cli
from floating_body_node.analysis.rao_table import read_rao_csv
from floating_body_node.core.errors import FloatingBodyError
from floating_body_node.core.frequency_domain import (dp_station_keeping, extra_damping_vector, natural_modes, rao,
                                                      station_keeping_vector)
from floating_body_node.core.simulator import Simulator
from floating_body_node.node.parameters import load_parameter_file

from conftest import ROOT

PARAMS = ROOT / "config" / "params.yaml"
#: a parameter file with roll damping only
ROLL_DAMPING_ONLY = ("floating_body:\n  ros__parameters:\n"
                     "    extra_damping: [0.0, 0.0, 0.0, 1.0e+8, 0.0, 0.0, 0.0, 0.0]\n")
HELD = ("surge", "sway", "yaw")
#: a sway stiffness of the order of the default (a 120 s sway period)
K_SWAY = 7.56e4


def _significant(x: float, digits: int = 3) -> float:
    return 0.0 if x == 0 else round(x, digits - 1 - int(math.floor(math.log10(abs(x)))))


def test_parameter_file_holds_the_dp_tuning_to_three_digits(bundled_db):
    """The defaults of config/params.yaml are dp_station_keeping(db) (120 s, 0.15 of critical), rounded."""
    params = load_parameter_file(PARAMS)
    stiffness, damping = dp_station_keeping(bundled_db)
    np.testing.assert_array_equal(params["station_keeping_stiffness"], [_significant(v) for v in stiffness])
    extra = np.asarray(params["extra_damping"])
    for name in HELD:
        k = bundled_db.index(name)
        assert extra[k] == _significant(damping[k]), name
        assert stiffness[k] > 0 and damping[k] > 0, name
    others = [k for k, name in enumerate(bundled_db.dof_names) if name not in HELD]
    assert not np.any(stiffness[others]) and not np.any(damping[others])
    # the other modes keep their damping: roll 2 % and the pendulum 1 % of critical
    assert extra[bundled_db.index("roll")] == 1.0e8
    assert extra[bundled_db.index("pendulum_alpha")] == extra[bundled_db.index("pendulum_gamma")] == 3.0e6


def test_dp_tuning_is_a_one_degree_of_freedom_oscillator_per_mode(bundled_db):
    stiffness, damping = dp_station_keeping(bundled_db, period_s=100.0, damping_ratio=0.5)
    w = 2 * np.pi / 100.0
    for name in HELD:
        k = bundled_db.index(name)
        inertia = bundled_db.mass[k, k] + bundled_db.added_mass[0, k, k]
        assert stiffness[k] == pytest.approx(inertia * w ** 2, rel=1e-12)
        assert damping[k] == pytest.approx(2 * 0.5 * math.sqrt(stiffness[k] * inertia), rel=1e-12)
    with pytest.raises(FloatingBodyError, match="period"):
        dp_station_keeping(bundled_db, period_s=0.0)


def test_natural_periods_with_the_default_station_keeping_are_120_s(bundled_db):
    """
    Check the natural modes with the default station keeping.

    Surge, sway and yaw get undamped natural periods of about 120 s (their mode shapes mix, the three periods
    being nearly equal), the other modes are unchanged, and the modal damping ratio of the extra damping in those
    slow modes is about 0.15 (the default of dp_station_keeping).
    """
    params = load_parameter_file(PARAMS)
    free = {m.label: m for m in natural_modes(bundled_db)}
    held = natural_modes(bundled_db, station_keeping=params["station_keeping_stiffness"])
    by_label = {m.label: m for m in held}
    assert not set(HELD) & set(free)                  # without station keeping: left out
    assert len(held) == len(free) + 3
    slow = [m for m in held if m.period > 60.0]
    assert len(slow) == 3
    extra = np.diag(params["extra_damping"])
    for mode in slow:
        assert mode.period == pytest.approx(120.0, rel=0.1), mode.label
        inertia = bundled_db.mass + bundled_db.added_mass[0]
        v = mode.shape
        ratio = (v @ extra @ v) / (2 * mode.omega * (v @ inertia @ v))
        assert ratio == pytest.approx(0.15, rel=0.1), mode.label
    for label, mode in free.items():
        assert by_label[label].period == pytest.approx(mode.period, rel=2e-3), label


def test_station_keeping_in_one_mode_leaves_the_others_out(bundled_db):
    modes = natural_modes(bundled_db, station_keeping={"sway": K_SWAY})
    labels = [m.label for m in modes]
    assert "sway" in labels and "surge" not in labels and "yaw" not in labels
    sway = modes[labels.index("sway")]
    k = bundled_db.index("sway")
    inertia = bundled_db.mass[k, k] + np.interp(sway.omega, bundled_db.omega, bundled_db.added_mass[:, k, k])
    assert sway.period == pytest.approx(2 * np.pi * math.sqrt(inertia / K_SWAY), rel=0.01)


def test_low_frequency_sway_rao_is_held_and_solves_the_equation(bundled_db):
    """At the database's lowest frequency the free barge follows the surface; a sway spring holds it."""
    db = bundled_db
    w = db.omega[:1]
    k = db.index("sway")
    free = rao(db, w, 90.0)[0]
    held = rao(db, w, 90.0, station_keeping={"sway": K_SWAY})[0]
    assert abs(free[k]) == pytest.approx(1.0, rel=0.01)
    assert abs(held[k]) < 0.3 * abs(free[k])
    # the equation of motion, written out here on the database's grid (no interpolation)
    restoring = db.stiffness.copy()
    restoring[k, k] += K_SWAY
    matrix = -w[0] ** 2 * (db.mass + db.added_mass[0]) - 1j * w[0] * db.radiation_damping[0] + restoring
    np.testing.assert_allclose(held, np.linalg.solve(matrix, db.excitation_at_heading(90.0)[0]), rtol=1e-10)
    # the sway row alone: the spring against the sway force and the whole inertia; roll and the payload are
    # coupled in by a few per cent
    one_dof = db.excitation_at_heading(90.0)[0, k] / (K_SWAY - w[0] ** 2 * (db.mass[k, k] + db.added_mass[0, k, k]))
    assert abs(held[k]) == pytest.approx(abs(one_dof), rel=0.05)


def test_wave_frequency_raos_barely_change_with_the_stiffness_alone(bundled_db):
    """Above 0.5 rad/s the 120 s spring is under 1 % of the inertia: the RAOs move by about that."""
    params = load_parameter_file(PARAMS)
    omega = np.linspace(0.5, 1.5, 101)
    free = np.abs(rao(bundled_db, omega, 135.0, params["extra_damping"]))
    held = np.abs(rao(bundled_db, omega, 135.0, params["extra_damping"], params["station_keeping_stiffness"]))
    assert np.max(np.abs(held - free) / free.max(axis=0)) < 0.02


@pytest.mark.parametrize("values, message", [
    ([1.0] * 7 + [-1.0], "finite and >= 0"),
    ([1.0, 2.0], "expected 8 values"),
    ([0.0, float("nan")] + [0.0] * 6, "finite and >= 0"),
    ({"sway": float("inf")}, "fix the value of sway"),
    ({"swy": 1.0}, "no mode named 'swy'"),
    ({"sway": "stiff"}, "must be a number"),
])
def test_bad_station_keeping_values_name_the_parameter(bundled_db, radiation, values, message):
    with pytest.raises(FloatingBodyError, match=message) as info:
        station_keeping_vector(bundled_db, values)
    assert "station_keeping_stiffness" in str(info.value)
    with pytest.raises(FloatingBodyError, match="station_keeping_stiffness"):
        rao(bundled_db, bundled_db.omega[:2], 90.0, station_keeping=values)
    with pytest.raises(FloatingBodyError, match="station_keeping_stiffness"):
        natural_modes(bundled_db, station_keeping=values)
    with pytest.raises(FloatingBodyError, match="station_keeping_stiffness"):
        Simulator(bundled_db, radiation, station_keeping=values)


def test_extra_damping_shares_the_checks(bundled_db):
    with pytest.raises(FloatingBodyError, match="extra_damping: values must be finite and >= 0"):
        extra_damping_vector(bundled_db, {"roll": -1.0})
    np.testing.assert_array_equal(station_keeping_vector(bundled_db, None), np.zeros(bundled_db.n_dof))
    np.testing.assert_array_equal(station_keeping_vector(bundled_db, {"yaw": 2.0}),
                                  np.eye(bundled_db.n_dof)[bundled_db.index("yaw")] * 2.0)


def _crossing_times(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    i = np.nonzero(np.sign(x[:-1]) != np.sign(x[1:]))[0]
    return t[i] + (t[i + 1] - t[i]) * x[i] / (x[i] - x[i + 1])


def test_free_sway_oscillation_has_the_natural_period(bundled_db, radiation):
    """
    Release the barge 1 m off its station in sway, no waves, a sway spring only: it swings at its natural period.

    The expected period is that of the sway row alone, ``2 pi sqrt(m / k)``, with the model's own inertia
    ``m = M + A_inf`` plus the radiation memory's added mass at that frequency (the fit's ``A(omega) - A_inf``:
    near 120 s the barge carries three times its high-frequency added mass), and that of natural_modes on the
    database (120.1 s); the coupling with roll and the payload moves it by under 0.1 %.
    """
    sim = Simulator(bundled_db, radiation, dt=0.05, station_keeping={"sway": K_SWAY})
    k = bundled_db.index("sway")
    xi = np.zeros(sim.model.n_states)
    xi[k] = 1.0                                     # at rest, no force: xi = x
    sim.reset(xi)
    n = int(round(480.0 / sim.dt))
    _, y = sim.advance(np.zeros((n, sim.model.n_inputs)))
    t = np.arange(n) * sim.dt
    sway = y[:, sim.output_names.index("sway")]
    assert sway[0] == pytest.approx(1.0, abs=1e-9)
    crossings = _crossing_times(t, sway)
    assert 6 <= len(crossings) <= 9                 # no ripple crossings: one per half period
    period = 2.0 * np.mean(np.diff(crossings))
    m_model = (bundled_db.mass + radiation.added_mass_inf)[k, k]    # the model's inertia M + A_inf
    w = 2 * np.pi / period
    a_fit, _ = radiation.coefficients(np.array([w]))
    expected = 2 * np.pi * math.sqrt((m_model + a_fit[0, k, k] - radiation.added_mass_inf[k, k]) / K_SWAY)
    assert period == pytest.approx(expected, rel=2e-3)
    mode = next(m for m in natural_modes(bundled_db, station_keeping={"sway": K_SWAY}) if m.label == "sway")
    assert period == pytest.approx(mode.period, rel=2e-3)
    # without the memory's low-frequency added mass the period would be 12 % shorter
    assert 2 * np.pi * math.sqrt(m_model / K_SWAY) < 0.92 * period


def test_a_steady_sway_force_holds_the_barge_at_force_over_stiffness(bundled_db, radiation):
    """A constant sway force (a steady drift force): the offset settles at F / k, the statics of the spring."""
    params = load_parameter_file(PARAMS)
    sim = Simulator(bundled_db, radiation, extra_damping=params["extra_damping"],
                    station_keeping=params["station_keeping_stiffness"])
    k = bundled_db.index("sway")
    force = np.zeros((int(round(1200.0 / sim.dt)), sim.model.n_inputs))
    force[:, k] = 1.0e5                             # [N]
    y = sim.simulate_forces_fast(force)
    offset = force[0, k] / params["station_keeping_stiffness"][k]
    assert y[-1, sim.output_names.index("sway")] == pytest.approx(offset, rel=1e-3)
    free = Simulator(bundled_db, radiation, extra_damping=params["extra_damping"]).simulate_forces_fast(force)
    assert free[-1, sim.output_names.index("sway")] > 10 * offset       # the free barge drifts on


def test_set_station_keeping_rebuilds_and_keeps_the_state(bundled_db, radiation):
    sim = Simulator(bundled_db, radiation)
    np.testing.assert_array_equal(sim.station_keeping, np.zeros(bundled_db.n_dof))
    rng = np.random.default_rng(3)
    forces = rng.normal(size=(120, sim.model.n_inputs)) * 1e6
    for f in forces[:100]:
        sim.step(f)
    before = sim.physical_state(forces[100])
    sim.set_station_keeping({"surge": 5.69e4, "sway": K_SWAY})
    assert sim.station_keeping[bundled_db.index("sway")] == K_SWAY
    sim.align(forces[100])
    np.testing.assert_allclose(sim.physical_state(forces[100]), before, rtol=1e-12,
                               atol=1e-12 * np.abs(before).max())
    n = bundled_db.n_dof
    k = bundled_db.index("sway")
    assert sim.model.a[n + k, k] < 0                 # the spring is in the state matrix
    same = Simulator(bundled_db, radiation, station_keeping={"surge": 5.69e4, "sway": K_SWAY})
    np.testing.assert_array_equal(sim.model.a, same.model.a)
    with pytest.raises(FloatingBodyError, match="station_keeping_stiffness"):
        sim.set_station_keeping([1.0, 2.0])


@pytest.mark.parametrize("n_t", [7, 403, 20011])
def test_fast_path_equals_the_step_path_with_station_keeping(bundled_db, radiation, n_t):
    """
    Check simulate_forces_fast against simulate_forces with the default station keeping and DP damping.

    With station keeping no position is a free integrator: every state is in the modal basis.
    """
    params = load_parameter_file(PARAMS)
    sim = Simulator(bundled_db, radiation, extra_damping=params["extra_damping"],
                    station_keeping=params["station_keeping_stiffness"])
    rng = np.random.default_rng(n_t)
    forces = rng.normal(size=(n_t, sim.model.n_inputs)) * 1e-2 * np.diag(bundled_db.mass + radiation.added_mass_inf)
    xi0 = np.zeros(sim.model.n_states)
    xi0[:bundled_db.n_dof] = rng.normal(size=bundled_db.n_dof) * np.array([5, 5, 0.5, 0.05, 0.05, 0.05, 0.05, 0.05])
    whole = sim.simulate_forces(forces, xi0)
    fast = sim.simulate_forces_fast(forces, xi0, chunk=4000)
    assert len(sim._block_matrices(tuple(range(sim.model.n_inputs)))["free"]) == 0
    scale = np.abs(whole - sim.system.y0).max(axis=0)
    assert np.max(np.abs(fast - whole) / np.where(scale > 0, scale, 1.0)) < 1e-8


def test_fast_path_equals_the_step_path_in_an_oblique_sea(bundled_db, radiation):
    from floating_body_node.core.waves import jonswap_components

    params = load_parameter_file(PARAMS)
    sim = Simulator(bundled_db, radiation, heading_deg=135.0, extra_damping=params["extra_damping"],
                    station_keeping=params["station_keeping_stiffness"])
    comp = jonswap_components(2.0, 9.0, 3.3, 135.0, seed=3, duration_hint=1200.0)
    eta = comp.elevation(np.arange(int(round(1200.0 / sim.dt))) * sim.dt)
    whole = sim.simulate_elevation(eta)
    fast = sim.simulate_elevation(eta, fast=True)
    scale = np.abs(whole - sim.system.y0).max(axis=0)
    assert np.max(np.abs(fast - whole) / np.where(scale > 0, scale, 1.0)) < 1e-8


def _rao_csv(tmp_path, name, *args):
    out = tmp_path / f"{name}.csv"
    assert cli.main(["rao", "--heading", "90", "--omega-min", "0.02", "--omega-max", "0.06", "--omega-step", "0.02",
                     "--csv", str(out), *args]) == 0
    return read_rao_csv(out)


def test_rao_command_takes_the_station_keeping_of_the_parameter_file(tmp_path, capsys):
    tuned = _rao_csv(tmp_path, "tuned", "--params", str(PARAMS))
    damping_only = _rao_csv(tmp_path, "damping", "--extra-damping",
                            "surge=3.26e5,sway=4.33e5,roll=1e8,yaw=3.38e8,pendulum_alpha=3e6,pendulum_gamma=3e6")
    by_option = _rao_csv(tmp_path, "option", "--extra-damping",
                         "surge=3.26e5,sway=4.33e5,roll=1e8,yaw=3.38e8,pendulum_alpha=3e6,pendulum_gamma=3e6",
                         "--station-keeping", "surge=5.69e4,sway=7.56e4,yaw=5.9e7")
    plain = _rao_csv(tmp_path, "plain")
    assert tuned["omega_rad_s"][0] == pytest.approx(0.02)
    # at 0.02 rad/s the free barge follows the surface; the DP damping alone holds it to a quarter of that,
    # the spring to a seventh
    assert plain["sway_amp"][0] == pytest.approx(1.0, rel=0.01)
    assert tuned["sway_amp"][0] < 0.2 and tuned["sway_amp"][0] < 0.7 * damping_only["sway_amp"][0]
    for name in tuned:
        np.testing.assert_array_equal(tuned[name], by_option[name], err_msg=name)
    fixed = _rao_csv(tmp_path, "fixed", "--params", str(PARAMS), "--fixed-payload")
    assert "pendulum_gamma_amp" not in fixed and fixed["sway_amp"][0] < 0.2
    capsys.readouterr()


@pytest.mark.parametrize("value, message", [
    ("[1.0, 2.0]", "station_keeping_stiffness has 2 values"),
    ("[0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "station_keeping_stiffness"),
    ("[0.0, .nan, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "station_keeping_stiffness"),
    ("stiff", "station_keeping_stiffness must be a list"),
])
def test_rao_command_refuses_a_bad_station_keeping_list(tmp_path, capsys, value, message):
    bad = tmp_path / "params.yaml"
    bad.write_text(ROLL_DAMPING_ONLY + f"    station_keeping_stiffness: {value}\n")
    assert cli.main(["rao", "--omega-min", "0.5", "--omega-max", "0.5", "--params", str(bad)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_rao_command_without_station_keeping_in_the_file_has_none(tmp_path, capsys):
    plain = tmp_path / "params.yaml"
    plain.write_text(ROLL_DAMPING_ONLY)
    from_file = _rao_csv(tmp_path, "file", "--params", str(plain))
    by_option = _rao_csv(tmp_path, "option", "--extra-damping", "roll=1e8")
    np.testing.assert_array_equal(from_file["sway_amp"], by_option["sway_amp"])
    assert cli.main(["rao", "--omega-min", "0.5", "--omega-max", "0.5", "--station-keeping", "sway=-1"]) == 2
    assert "station_keeping_stiffness" in capsys.readouterr().err


def test_operability_statistics_take_the_station_keeping(bundled_db):
    from floating_body_node.core.model import crane_of
    from floating_body_node.operability.frequency import response_statistics

    params = load_parameter_file(PARAMS)
    crane = crane_of(bundled_db)
    free = response_statistics(bundled_db, crane, 90.0, 2.0, 9.0, params["extra_damping"]).as_dict()
    held = response_statistics(bundled_db, crane, 90.0, 2.0, 9.0, params["extra_damping"],
                               station_keeping=params["station_keeping_stiffness"]).as_dict()
    assert held["sway_std"] != free["sway_std"]
    assert held["sway_std"] == pytest.approx(free["sway_std"], rel=0.05)   # the waves' sway, barely changed
