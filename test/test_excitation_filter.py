"""The excitation FIR filter: frequency response, non-causal lead, and the whole-record convolution."""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.errors import FloatingBodyError
from floating_body_node.core.excitation import excitation_filter, impulse_response
from floating_body_node.core.frequency_domain import interpolate_coefficients


@pytest.fixture(scope="module")
def beam_filter(bundled_db):
    return excitation_filter(bundled_db, 90.0, 0.05)


def test_frequency_response_matches_the_database(bundled_db, beam_filter):
    omega = np.arange(0.2, 2.0, 0.02)
    _, _, force = interpolate_coefficients(bundled_db, omega, 90.0)
    response = beam_filter.frequency_response(omega)
    for name in ("sway", "heave", "roll"):
        i = bundled_db.index(name)
        err = np.abs(response[:, i] - force[:, i]).max() / np.abs(force[:, i]).max()
        assert err < 2.5e-3, (name, err)


def test_force_leads_the_elevation_in_beam_seas(bundled_db, beam_filter):
    """The crest meets the hull before the origin: the sway and roll responses peak 1.5-2.4 s early."""
    lags = (np.arange(beam_filter.n_taps) - beam_filter.n_lead) * beam_filter.dt
    for name in ("sway", "roll"):
        i = bundled_db.index(name)
        peak = lags[np.argmax(np.abs(beam_filter.taps[:, i]))]
        assert -2.6 <= peak <= -1.3, (name, peak)
    assert beam_filter.lead_time > 4.0


def test_impulse_response_of_a_pure_delay():
    """F(omega) = exp(i omega tau0) is a delay: its (tapered) impulse response peaks at tau0 with unit area."""
    omega = np.arange(0.02, 3.0001, 0.02)
    tau0 = -3.0
    force = np.exp(1j * omega * tau0)[:, None]
    tau = np.arange(-20, 20, 0.05)
    h = impulse_response(omega, force, tau)[:, 0]
    assert tau[np.argmax(h)] == pytest.approx(tau0, abs=0.05)
    assert h.sum() * 0.05 == pytest.approx(1.0, rel=2e-3)


def test_whole_record_force_is_the_direct_convolution(bundled_db, beam_filter):
    rng = np.random.default_rng(0)
    eta = rng.normal(size=3000)
    force = beam_filter.force(eta)
    taps, n_lead = beam_filter.taps, beam_filter.n_lead
    for n in (0, 10, 1500, 2999):
        direct = sum(taps[k] * eta[n + n_lead - k] for k in range(beam_filter.n_taps)
                     if 0 <= n + n_lead - k < len(eta))
        np.testing.assert_allclose(force[n], direct, rtol=1e-9, atol=1e-9 * np.abs(force).max())


def test_heading_interpolation_and_symmetry(bundled_db):
    """Head seas excite no sway or roll; 90 and 270 deg mirror each other in sway."""
    head = excitation_filter(bundled_db, 0.0, 0.05)
    i_sway, i_heave = bundled_db.index("sway"), bundled_db.index("heave")
    assert np.abs(head.taps[:, i_sway]).max() == 0.0
    f90 = excitation_filter(bundled_db, 90.0, 0.05).frequency_response([0.6])[0]
    f270 = excitation_filter(bundled_db, 270.0, 0.05).frequency_response([0.6])[0]
    assert abs(f270[i_sway]) == pytest.approx(abs(f90[i_sway]), rel=1e-3)
    assert abs(f270[i_heave]) == pytest.approx(abs(f90[i_heave]), rel=1e-3)


def test_too_coarse_a_time_step_is_refused(bundled_db):
    with pytest.raises(FloatingBodyError, match="too coarse"):
        excitation_filter(bundled_db, 90.0, 2.0)
