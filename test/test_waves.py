"""
Wave spectra and elevation records (:mod:`floating_body_node.core.waves`).

References used here are independent of the module's own arithmetic: adaptive quadrature of
the whole spectrum, the closed-form Pierson-Moskowitz spectrum and its moments (Gamma
functions), DNV-RP-C205's normalization fit, a numerical peak search, scipy.signal.welch of
a synthetic record and the definition ``a cos(omega t - phase)`` written out in the tests.
"""

from __future__ import annotations

import math
import tracemalloc
import warnings

import numpy as np
import pytest
from scipy import integrate, optimize, signal

from floating_body_node.core import waves
from floating_body_node.core.errors import FloatingBodyError
from floating_body_node.core.waves import (
    WaveComponents,
    WaveError,
    WaveWarning,
    jonswap_components,
    jonswap_spectrum,
    pierson_moskowitz,
    regular_wave,
    sample,
    spectral_moments,
)

SEA_STATES = [(2.5, 9.0, 3.3), (1.0, 5.0, 1.0), (4.0, 12.0, 2.0), (0.5, 7.0, 7.0)]


# --------------------------------------------------------------------------- spectrum

@pytest.mark.parametrize("hs, tp, gamma", SEA_STATES)
def test_spectrum_integrates_to_hs_squared_over_16(hs, tp, gamma):
    wp = 2 * math.pi / tp

    def s(w):
        return float(jonswap_spectrum(w, hs, tp, gamma))

    # The kink of sigma at omega_p is a breakpoint; the upper tail (~omega^-5) goes to infinity.
    total = (integrate.quad(s, 0.0, wp, epsabs=0, epsrel=1e-12, limit=400)[0]
             + integrate.quad(s, wp, np.inf, epsabs=0, epsrel=1e-12, limit=400)[0])
    assert total == pytest.approx(hs**2 / 16, rel=1e-9)


def test_spectrum_integral_on_a_dense_grid():
    w = np.linspace(0.0, 60.0, 600_001)
    m0 = np.trapezoid(jonswap_spectrum(w, 3.0, 8.0, 3.3), w)
    assert m0 == pytest.approx(3.0**2 / 16, rel=1e-6)


@pytest.mark.parametrize("hs, tp, gamma", SEA_STATES)
def test_spectrum_peak_is_at_two_pi_over_tp(hs, tp, gamma):
    wp = 2 * math.pi / tp
    res = optimize.minimize_scalar(lambda w: -float(jonswap_spectrum(w, hs, tp, gamma)),
                                   bounds=(0.5 * wp, 2.0 * wp), method="bounded",
                                   options={"xatol": 1e-10})
    assert res.x == pytest.approx(wp, rel=1e-6)


def test_pierson_moskowitz_closed_form():
    hs, tp = 3.0, 10.0
    wp = 2 * math.pi / tp
    w = np.linspace(0.05, 4.0, 400)
    expected = 5 / 16 * hs**2 * wp**4 * w**-5 * np.exp(-1.25 * (wp / w) ** 4)
    # rtol covers the rounding of exp() at arguments of several hundred (values ~1e-200).
    np.testing.assert_allclose(pierson_moskowitz(w, hs, tp), expected, rtol=1e-11)
    np.testing.assert_allclose(jonswap_spectrum(w, hs, tp, 1.0), expected, rtol=1e-11)


def test_jonswap_peak_widths_and_normalization_match_dnv():
    hs, tp, gamma = 2.0, 9.0, 3.3
    wp = 2 * math.pi / tp

    def ratio(w):
        return float(jonswap_spectrum(w, hs, tp, gamma) / pierson_moskowitz(w, hs, tp))

    # One sigma either side of the peak (0.07 below, 0.09 above), the enhancement is
    # gamma**exp(-1/2): a swapped or single sigma breaks this.
    expected = gamma ** (math.exp(-0.5) - 1.0)
    assert ratio(wp * (1 - 0.07)) / ratio(wp) == pytest.approx(expected, rel=1e-12)
    assert ratio(wp * (1 + 0.09)) / ratio(wp) == pytest.approx(expected, rel=1e-12)
    # At the peak the ratio is gamma * A_gamma; DNV-RP-C205 fits A_gamma = 1 - 0.287 ln(gamma).
    for g in (1.5, 3.3, 5.0):
        a_gamma = float(jonswap_spectrum(wp, hs, tp, g) / pierson_moskowitz(wp, hs, tp)) / g
        assert a_gamma == pytest.approx(1 - 0.287 * math.log(g), rel=0.01)


def test_spectrum_shape_and_zero_frequency():
    assert float(jonswap_spectrum(0.0, 2.0, 8.0)) == 0.0
    out = jonswap_spectrum(np.array([[0.0, 0.5], [0.8, 1.2]]), 2.0, 8.0)
    assert out.shape == (2, 2) and out[0, 0] == 0.0 and np.all(out.flat[1:] > 0)


def test_spectral_moments_of_pierson_moskowitz_match_gamma_functions():
    # m_n = m0 omega_p^n 1.25^(n/4) Gamma(1 - n/4) for Pierson-Moskowitz.
    hs, tp = 2.0, 9.0
    wp = 2 * math.pi / tp
    w = np.linspace(0.0, 80.0, 400_001)
    mom = spectral_moments(w, pierson_moskowitz(w, hs, tp))
    m0 = hs**2 / 16
    assert mom.m0 == pytest.approx(m0, rel=1e-6)
    assert mom.hs == pytest.approx(hs, rel=1e-6)
    assert mom.m1 == pytest.approx(m0 * wp * 1.25**0.25 * math.gamma(0.75), rel=1e-5)
    assert mom.m2 == pytest.approx(m0 * wp**2 * math.sqrt(1.25 * math.pi), rel=1e-3)
    assert mom.tz == pytest.approx(tp / (1.25 * math.pi) ** 0.25, rel=1e-3)   # ~0.71 tp
    assert mom.tp == pytest.approx(tp, rel=1e-3)


# --------------------------------------------------------------------------- components

def test_regular_wave_sample_is_a_cosine():
    a, w, phase, t0 = 1.5, 0.7, 0.4, 12.3
    t, eta = sample(regular_wave(a, w, 30.0, phase=phase), 10.0, 100.0, t0=t0)
    assert t.dtype == np.float64 and t.shape == (1000,)
    np.testing.assert_allclose(t, t0 + np.arange(1000) * 0.1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(eta, a * np.cos(w * t - phase), rtol=0, atol=1e-12)


def test_positive_phase_is_a_lag():
    # phase = pi/2: eta = a sin(omega t), zero at t = 0, crest a quarter period later.
    a, w = 2.0, 0.5
    wave = regular_wave(a, w, 0.0, phase=math.pi / 2)
    assert wave.complex_amplitudes[0] == pytest.approx(2.0j)
    assert wave.elevation(0.0) == pytest.approx(0.0, abs=1e-14)
    assert wave.elevation(math.pi / (2 * w)) == pytest.approx(a, abs=1e-14)


def test_complex_amplitudes_reproduce_the_elevation():
    comps = jonswap_components(2.0, 8.0, 3.3, 45.0, seed=3, n_components=80)
    t = np.linspace(-50.0, 400.0, 1501)
    x = comps.complex_amplitudes
    np.testing.assert_allclose(np.abs(x), comps.amplitude, rtol=1e-14)
    from_phasors = np.real(np.exp(-1j * np.outer(t, comps.omega)) @ x)
    direct = np.array([np.sum(comps.amplitude * np.cos(comps.omega * ti - comps.phase))
                       for ti in t])
    np.testing.assert_allclose(comps.elevation(t), direct, rtol=0, atol=1e-12)
    np.testing.assert_allclose(from_phasors, direct, rtol=0, atol=1e-12)


def test_sample_agrees_with_elevation_over_many_blocks():
    comps = jonswap_components(3.0, 10.0, 3.3, 0.0, seed=11, n_components=600)
    t, eta = sample(comps, 2.0, 3 * 3600.0, t0=-100.0)
    assert t.size * comps.n_components > 4 * waves._CHUNK_ELEMENTS      # several blocks
    np.testing.assert_allclose(eta, comps.elevation(t), rtol=0, atol=1e-9)


def test_elevation_chunks_give_the_unchunked_result(monkeypatch):
    comps = jonswap_components(1.0, 6.0, 2.0, 0.0, seed=5, n_components=50, omega_max=4.0)
    t = (np.arange(997) * 0.1).reshape(997, 1)
    reference = (np.cos(np.outer(t, comps.omega) - comps.phase) @ comps.amplitude).reshape(t.shape)
    monkeypatch.setattr(waves, "_CHUNK_ELEMENTS", 7 * 50 + 3)           # ragged chunks
    np.testing.assert_allclose(comps.elevation(t), reference, rtol=0, atol=1e-12)
    _, eta = sample(comps, 10.0, 99.7)
    np.testing.assert_allclose(eta, reference[:, 0], rtol=0, atol=1e-11)


def test_long_records_use_bounded_memory():
    comps = jonswap_components(2.0, 8.0, 3.3, 0.0, seed=0, n_components=1000)
    t = np.arange(10_000) * 0.01                       # a full (t x comp) matrix: 80 MB
    tracemalloc.start()
    try:
        comps.elevation(t)
        _, peak_elevation = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        sample(comps, 100.0, 2000.0)                   # full complex matrix: 3.2 GB
        _, peak_sample = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak_elevation < 40e6
    assert peak_sample < 100e6


# --------------------------------------------------------------------------- statistics

def test_long_jonswap_record_has_the_spectrum_statistics():
    hs, tp, gamma = 2.5, 9.0, 3.3
    wp = 2 * math.pi / tp
    comps = jonswap_components(hs, tp, gamma, 0.0, seed=2024)
    t, eta = sample(comps, 2.0, 3 * 3600.0)
    assert t.size == 21600
    ratio = float(np.std(eta)) / (hs / 4)
    assert abs(ratio - 1.0) < 0.02, f"std / (hs/4) = {ratio:.4f}"
    assert abs(float(np.mean(eta))) < 0.02 * hs

    f, psd_hz = signal.welch(eta, fs=2.0, nperseg=2048)
    w, s_est = 2 * math.pi * f, psd_hz / (2 * math.pi)       # m^2/Hz -> m^2 s/rad
    assert w[np.argmax(s_est)] == pytest.approx(wp, rel=0.05)
    # Units and level of S: near the peak the estimate follows the analytic density.
    band = (w > 0.8 * wp) & (w < 1.3 * wp)
    level = s_est[band].mean() / jonswap_spectrum(w[band], hs, tp, gamma).mean()
    assert level == pytest.approx(1.0, rel=0.1)


def test_component_amplitudes_carry_the_band_variance():
    hs, tp, gamma = 2.5, 9.0, 3.3
    comps = jonswap_components(hs, tp, gamma, 0.0, seed=1, omega_min=0.05, omega_max=8.0,
                               n_components=2000)
    assert comps.variance == pytest.approx(hs**2 / 16, rel=2e-3)


def test_frequencies_are_jittered_inside_equal_bins():
    w_lo, w_hi, n = 0.2, 2.5, 600
    comps = jonswap_components(2.0, 8.0, 3.3, 0.0, seed=9, omega_min=w_lo, omega_max=w_hi,
                               n_components=n)
    d_omega = (w_hi - w_lo) / n
    offset = (comps.omega - w_lo) / d_omega - np.arange(n)
    assert np.all((offset >= 0) & (offset < 1))
    assert offset.std() == pytest.approx(1 / math.sqrt(12), rel=0.15)   # uniform, not centred
    np.testing.assert_allclose(
        comps.amplitude, np.sqrt(2 * jonswap_spectrum(comps.omega, 2.0, 8.0, 3.3) * d_omega),
        rtol=1e-14)


def test_record_does_not_repeat_every_two_pi_over_d_omega():
    n, w_lo, w_hi = 300, 0.2, 2.5
    comps = jonswap_components(2.0, 8.0, 3.3, 0.0, seed=4, omega_min=w_lo, omega_max=w_hi,
                               n_components=n)
    d_omega = (w_hi - w_lo) / n
    centred = WaveComponents(w_lo + d_omega * (np.arange(n) + 0.5), comps.amplitude,
                             comps.phase, 0.0)
    period = 2 * math.pi / d_omega
    t = np.linspace(0.0, 600.0, 1201)

    def envelope_correlation(c):
        def envelope(tt):
            return np.abs(np.exp(-1j * np.outer(tt, c.omega)) @ c.complex_amplitudes)
        return np.corrcoef(envelope(t), envelope(t + period))[0, 1]

    assert envelope_correlation(centred) > 0.999      # the control: an equal grid repeats
    assert abs(envelope_correlation(comps)) < 0.5


def test_same_seed_same_record_bit_for_bit_and_other_seeds_differ():
    args = (2.0, 8.0, 3.3, 90.0)
    a = jonswap_components(*args, seed=42)
    b = jonswap_components(*args, seed=42)
    c = jonswap_components(*args, seed=43)
    for name in ("omega", "amplitude", "phase"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    _, eta_a = sample(a, 5.0, 600.0)
    _, eta_b = sample(b, 5.0, 600.0)
    _, eta_c = sample(c, 5.0, 600.0)
    assert np.array_equal(eta_a, eta_b)
    assert not np.any(a.phase == c.phase) and not np.any(a.omega == c.omega)
    assert np.max(np.abs(eta_a - eta_c)) > 0.5


def test_duration_hint_refines_the_frequency_grid():
    comps = jonswap_components(2.0, 8.0, 3.3, 0.0, seed=1, n_components=100,
                               duration_hint=3 * 3600.0)
    d_omega = (2.5 - 0.2) / comps.n_components
    assert comps.n_components == math.ceil(3 * 3600.0 * 2.3 / (2 * math.pi))
    assert 2 * math.pi / d_omega >= 3 * 3600.0
    assert jonswap_components(2.0, 8.0, 3.3, 0.0, seed=1, n_components=100,
                              duration_hint=60.0).n_components == 100


def test_components_are_read_only_copies():
    omega = np.array([0.5, 0.6])
    comps = WaveComponents(omega, np.array([1.0, 2.0]), np.array([0.0, 1.0]), 10.0)
    omega[0] = 99.0
    assert comps.omega[0] == 0.5
    with pytest.raises(ValueError):
        comps.amplitude[0] = 5.0


# --------------------------------------------------------------------------- validation

BAD_INPUTS = [
    (jonswap_spectrum, dict(omega=1.0, hs=0.0, tp=8.0), "hs"),
    (jonswap_spectrum, dict(omega=1.0, hs=-1.0, tp=8.0), "hs"),
    (jonswap_spectrum, dict(omega=1.0, hs=float("nan"), tp=8.0), "hs"),
    (jonswap_spectrum, dict(omega=1.0, hs=2.0, tp=0.0), "tp"),
    (jonswap_spectrum, dict(omega=1.0, hs=2.0, tp=float("inf")), "tp"),
    (jonswap_spectrum, dict(omega=1.0, hs=2.0, tp=8.0, gamma=0.5), "gamma"),
    (jonswap_spectrum, dict(omega=1.0, hs=2.0, tp=8.0, gamma=float("nan")), "gamma"),
    (jonswap_spectrum, dict(omega=[1.0, -0.1], hs=2.0, tp=8.0), "omega"),
    (jonswap_spectrum, dict(omega="x", hs=2.0, tp=8.0), None),
    (jonswap_spectrum, dict(omega=1.0, hs="two", tp=8.0), "hs"),
    (jonswap_components, dict(hs=-2.0, tp=8.0, gamma=3.3, heading_deg=0.0, seed=1), "hs"),
    (jonswap_components, dict(hs=2.0, tp=8.0, gamma=3.3, heading_deg=0.0, seed=1.5), "seed"),
    (jonswap_components, dict(hs=2.0, tp=8.0, gamma=3.3, heading_deg=0.0, seed=-1), "seed"),
    (jonswap_components, dict(hs=2.0, tp=8.0, gamma=3.3, heading_deg=float("nan"), seed=1),
     "heading_deg"),
    (jonswap_components, dict(hs=2.0, tp=8.0, gamma=3.3, heading_deg=0.0, seed=1,
                              omega_min=2.0, omega_max=1.0), "omega_max"),
    (jonswap_components, dict(hs=2.0, tp=8.0, gamma=3.3, heading_deg=0.0, seed=1,
                              omega_min=0.0), "omega_min"),
    (jonswap_components, dict(hs=2.0, tp=8.0, gamma=3.3, heading_deg=0.0, seed=1,
                              n_components=0), "n_components"),
    (jonswap_components, dict(hs=2.0, tp=8.0, gamma=3.3, heading_deg=0.0, seed=1,
                              duration_hint=-5.0), "duration_hint"),
    (regular_wave, dict(amplitude=-1.0, omega=1.0, heading_deg=0.0), "amplitude"),
    (regular_wave, dict(amplitude=1.0, omega=0.0, heading_deg=0.0), "omega"),
    (regular_wave, dict(amplitude=1.0, omega=1.0, heading_deg=0.0, phase=float("inf")),
     "phase"),
    (spectral_moments, dict(omega=[0.1, 0.2, 0.3], spectrum=[1.0, 2.0]), "omega"),
    (spectral_moments, dict(omega=[0.3, 0.2, 0.1], spectrum=[1.0, 2.0, 1.0]), "increasing"),
    (spectral_moments, dict(omega=[0.1, 0.2], spectrum=[1.0, -2.0]), "spectrum"),
]


@pytest.mark.parametrize("func, kwargs, name", BAD_INPUTS)
def test_bad_inputs_raise_wave_error_naming_the_parameter(func, kwargs, name):
    with pytest.raises(WaveError) as info:
        func(**kwargs)
    assert isinstance(info.value, FloatingBodyError) and isinstance(info.value, ValueError)
    if name is not None:
        assert name in str(info.value)


WAVE = regular_wave(1.0, 1.0, 0.0)


@pytest.mark.parametrize("kwargs, name, hint", [
    (dict(rate_hz=0.0, duration_s=10.0), "rate_hz", "> 0"),
    (dict(rate_hz=float("nan"), duration_s=10.0), "rate_hz", "finite"),
    (dict(rate_hz=10.0, duration_s=-1.0), "duration_s", "> 0"),
    (dict(rate_hz=10.0, duration_s=float("inf")), "duration_s", "finite"),
    (dict(rate_hz=10.0, duration_s=0.05), "duration_s", "1/rate_hz"),
    (dict(rate_hz=10.0, duration_s=1.0, t0=float("nan")), "t0", "finite"),
    (dict(rate_hz=0.3, duration_s=100.0), "rate_hz", "Nyquist"),      # pi * 0.3 < 1 rad/s
])
def test_bad_sampling_raises_wave_error(kwargs, name, hint):
    with pytest.raises(WaveError) as info:
        sample(WAVE, **kwargs)
    assert name in str(info.value) and hint in str(info.value)


def test_bad_components_raise_wave_error():
    with pytest.raises(WaveError, match="same length"):
        WaveComponents(np.ones(3), np.ones(2), np.zeros(3), 0.0)
    with pytest.raises(WaveError, match="omega"):
        WaveComponents(np.array([0.0]), np.ones(1), np.zeros(1), 0.0)
    with pytest.raises(WaveError, match="amplitude"):
        WaveComponents(np.ones(1), -np.ones(1), np.zeros(1), 0.0)
    with pytest.raises(WaveError, match="finite"):
        WaveComponents(np.ones(1), np.ones(1), np.array([np.nan]), 0.0)
    with pytest.raises(WaveError, match="components"):
        sample("not components", 10.0, 10.0)


def test_truncated_band_warns():
    with pytest.warns(WaveWarning, match="omega_max"):
        jonswap_components(2.0, 3.0, 3.3, 0.0, seed=1)          # omega_p = 2.09 rad/s
    with warnings.catch_warnings():
        warnings.simplefilter("error", WaveWarning)
        for seed in range(5):                                   # 1.2 % missing: no warning
            jonswap_components(2.0, 8.0, 3.3, 0.0, seed=seed, n_components=20)
