"""
Sectional loads as outputs of the time-domain model.

Sectional loads as outputs of the time-domain model (:mod:`floating_body_node.core.sectional_model`):
the vector fit against a known rational function, the assembled model against its own frequency-domain
rows, the free ends, and whole-record runs in regular waves against the frequency domain of the database.
"""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.frequency_domain import rao
from floating_body_node.core.sectional import LOAD_NAMES, sectional_loads
from floating_body_node.core.sectional_model import (output_name, pole_realization, sectional_outputs,
                                                     vector_fit)
from floating_body_node.core.simulator import Simulator, steady_sea_run
from floating_body_node.core.waves import WaveComponents


def test_vector_fit_recovers_a_known_rational_function():
    """
    Check the vector fit against a known rational function.

    Two lightly damped pairs and a real pole, three responses sharing them, plus ``s e``: the fit
    (from its own starting poles) must find the poles and reproduce the data to round-off.
    """
    omega = np.linspace(0.05, 2.4, 120)
    s = 1j * omega
    poles = [complex(-0.08, 0.9), complex(-0.3, 1.7), complex(-0.6, 0.0)]
    residues = np.array([[1.0 + 0.5j, -0.3 + 0.2j, 0.4], [0.2 - 1.0j, 0.7 + 0.1j, -0.2], [-0.5 + 0.3j, 0.1j, 1.0]])
    e = np.array([0.7, -0.2, 0.05])
    data = np.zeros((len(omega), 3), dtype=complex)
    for m in range(3):
        for p, r in zip(poles, residues[m]):
            data[:, m] += r / (s - p) + (np.conj(r) / (s - np.conj(p)) if p.imag else 0.0)
        data[:, m] += s * e[m]
    got_poles, res, got_e = vector_fit(omega, data, order=6)
    a, b = pole_realization(got_poles)
    fit = np.array([res @ np.linalg.solve(w * np.eye(len(b)) - a, b) for w in s]) + s[:, None] * got_e
    assert np.max(np.abs(fit - data)) <= 1e-8 * np.max(np.abs(data))
    assert np.allclose(got_e, e, rtol=1e-6, atol=1e-9)
    for p in poles:        # every true pole is found (the sixth state is spare)
        assert min(abs(q - p) for q in got_poles) < 1e-6


def continuous_response(model, omega, u):
    """Steady state ``y`` of the continuous model for inputs ``u`` (n_in,) at ``omega`` (exp(-i omega t))."""
    x = np.linalg.solve(-1j * omega * np.eye(model.n_states) - model.a, model.b @ u)
    return model.c @ x + model.d @ u


@pytest.mark.parametrize("heading", [120.0, 180.0])
def test_the_model_rows_are_the_frequency_domain_rows_of_its_own_fits(elastic_db, elastic_radiation,
                                                                      midship_sections, heading):
    """
    Check the model's sectional outputs against the frequency domain.

    The continuous model's sectional outputs equal, to round-off, the frequency-domain force summation
    written with the model's own pieces: the motion model's A_inf and kernel on the rigid share W, the
    remainder's fitted A, B, and the database's exact M^s, C^s; motions from the same model.
    """
    db, sec = elastic_db, midship_sections
    sim = Simulator(db, elastic_radiation, dt=0.05, heading_deg=heading, sections=sec)
    model = sim.model
    n = db.n_dof
    k_glob = elastic_radiation
    for i in (20, 45, 70, 100):
        w = float(db.omega[i])
        u = np.concatenate([db.excitation_at_heading(heading)[i], sec.excitation(heading)[i]])
        y = continuous_response(model, w, u)
        xi = y[:n]
        assert np.allclose(y[2 * n:3 * n], -w ** 2 * xi, rtol=1e-9, atol=1e-12 * np.abs(xi).max())
        a_glob, b_glob = k_glob.coefficients(np.array([w]))
        a_rem, b_rem = sec.coefficients(np.array([w]))
        glob = (-w ** 2 * a_glob[0] - 1j * w * b_glob[0]) @ xi - u[:n]                 # radiation - F
        rem = (-w ** 2 * (sec.mass + a_rem[0]) - 1j * w * b_rem[0] + sec.stiffness) @ xi - u[n:]
        expected = sec.rigid_share @ glob + rem
        got = y[[model.output_names.index(name) for name in sec.names]]
        parts = np.abs(sec.rigid_share @ glob) + np.abs(sec.stiffness @ xi) + np.abs(w ** 2 * sec.mass @ xi)
        assert np.all(np.abs(got - expected) <= 1e-9 * np.maximum(parts, parts.max() * 1e-6))


def test_the_loads_vanish_at_the_free_ends_in_the_time_domain(elastic_db, elastic_radiation):
    """
    Check that a run leaves loads of round-off at the bow.

    At the bow the sectional rows are the rigid rows of the motion model's own equation, so a time-domain
    run in an oblique sea leaves loads of round-off there (the stern has nothing aft).
    """
    db = elastic_db
    sec = sectional_outputs(db, [-50.0, 0.0, 50.0])
    sim = Simulator(db, elastic_radiation, dt=0.05, heading_deg=150.0, sections=sec)
    comps = WaveComponents(np.array([0.6, 0.9, 1.3]), np.array([1.0, 0.7, 0.4]), np.array([0.0, 1.0, 2.0]), 150.0)
    y = steady_sea_run(sim, comps, 60.0)
    names = sim.output_names
    for load in LOAD_NAMES:
        mid = np.max(np.abs(y[:, names.index(output_name(load, 0.0))]))
        for end in (-50.0, 50.0):
            assert np.max(np.abs(y[:, names.index(output_name(load, end))])) <= 1e-9 * mid, (load, end)


def regular_amplitude(sim, omega, heading, rows, duration=120.0):
    comps = WaveComponents(np.array([omega]), np.array([1.0]), np.array([0.0]), heading)
    y = steady_sea_run(sim, comps, duration)[:, rows]
    t = np.arange(len(y)) * sim.dt
    coef = np.linalg.lstsq(np.column_stack([np.cos(omega * t), np.sin(omega * t)]), y - y.mean(axis=0),
                           rcond=None)[0]
    return coef[0] + 1j * coef[1]


@pytest.mark.parametrize("heading", [120.0, 150.0])
def test_time_domain_bending_moments_in_regular_waves_match_the_frequency_domain(elastic_db, elastic_radiation,
                                                                                 midship_sections, heading):
    """
    Check the midship moments in regular oblique waves (the issue's check).

    The issue's check: whole-record time-domain runs in regular oblique waves, the midship moments'
    amplitudes by least squares, against ``rao`` + force summation on the database (not on the fits).
    At each moment's peak they agree to 1 %; over 0.4-2.0 rad/s to 2 % of the peak (the motion model's
    radiation fit misses the database by up to 2 % near the 2-node horizontal mode at 2 rad/s).
    """
    db = elastic_db
    sim = Simulator(db, elastic_radiation, dt=0.05, heading_deg=heading, sections=midship_sections)
    loads = ("torsional_moment", "vertical_bending_moment", "horizontal_bending_moment")
    rows = [sim.output_names.index(output_name(load, 0.0)) for load in loads]
    omega = np.array([0.4, 0.7, 1.0, 1.16, 1.36, 1.6, 2.0])
    td = np.array([regular_amplitude(sim, w, heading, rows) for w in omega])
    dense = np.round(np.arange(0.3, 2.2001, 0.02), 6)
    fd_dense = sectional_loads(db, dense, heading, rao(db, dense, heading), [0.0]).total[:, 0]
    fd = sectional_loads(db, omega, heading, rao(db, omega, heading), [0.0]).total[:, 0]
    for c, load in enumerate(loads):
        i_load = LOAD_NAMES.index(load)
        peak_at = dense[int(np.argmax(np.abs(fd_dense[:, i_load])))]
        peak = np.max(np.abs(fd_dense[:, i_load]))
        assert np.max(np.abs(td[:, c] - fd[:, i_load])) <= 0.02 * peak, load
        td_peak = regular_amplitude(sim, peak_at, heading, [rows[c]])[0]
        fd_peak = sectional_loads(db, np.array([peak_at]), heading, rao(db, np.array([peak_at]), heading),
                                  [0.0]).total[0, 0, i_load]
        assert abs(td_peak - fd_peak) <= 0.01 * peak, (load, peak_at)


def test_a_rigid_database_has_no_sections_and_asking_for_them_says_why(bundled_db):
    from floating_body_node.core.errors import FloatingBodyError
    assert sectional_outputs(bundled_db) is None
    with pytest.raises(FloatingBodyError, match="sectional hydrodynamics"):
        sectional_outputs(bundled_db, [0.0])


def test_a_section_the_database_lacks_is_refused_with_the_ones_it_has(elastic_db):
    from floating_body_node.core.errors import FloatingBodyError
    with pytest.raises(FloatingBodyError, match=r"x = 12.5 m.*-50, -25, 0, 25, 50"):
        sectional_outputs(elastic_db, [12.5])
