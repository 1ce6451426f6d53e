"""The autoregressive elevation forecast: its fine-grid interpolation against an analytic sinusoid."""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.forecast import ArFit, ArForecaster


@pytest.mark.parametrize("omega", [0.9, 0.63])
def test_a_perfect_coarse_model_forecasts_the_fine_grid_of_a_sinusoid(omega):
    """
    Check that a sinusoid is forecast to its interpolation error.

    cos(omega t + phase) obeys x[i] = 2 cos(omega h) x[i-1] - x[i-2] on the 1 s grid exactly, so the
    forecast's only error is the interpolation to the fine grid: below 0.4 % of the amplitude at Tp 7 s
    (linear interpolation loses (omega h)^2 / 8, 10 %).
    """
    dt, h = 0.05, 1.0
    fc = ArForecaster(dt, order=4, step_s=h, window_s=600.0)
    fc.fit_result = ArFit(np.array([2 * np.cos(omega * h), -1.0, 0.0, 0.0]), 0.1, 0.0, 600)
    t = np.arange(-200, 1) * dt
    history = np.cos(omega * t + 0.4)
    ahead = np.arange(1, 801) * dt
    forecast = fc.forecast(history, len(ahead))
    np.testing.assert_allclose(forecast[fc.k - 1::fc.k], np.cos(omega * ahead[fc.k - 1::fc.k] + 0.4),
                               atol=1e-9)
    assert np.max(np.abs(forecast - np.cos(omega * ahead + 0.4))) < 4e-3


def test_the_error_pattern_is_the_forecast_change_of_a_unit_innovation():
    """
    Check that a forecast error changes the next forecast by the error pattern.

    If the coarse sample one step ahead turns out 1 m above its forecast, the next forecast changes
    by the error pattern (the psi weights carried through the same fine-grid interpolation).
    """
    rng = np.random.default_rng(3)
    fc = ArForecaster(0.05, order=6, step_s=1.0, window_s=600.0)
    x = np.zeros(12000)
    for i in range(2, len(x)):
        x[i] = 1.6 * x[i - 1] - 0.8 * x[i - 2] + rng.normal()
    assert fc.fit(x) is not None
    k, n = fc.k, 400
    base = x[:6000]
    before = fc.forecast(base, n + k)                     # fine offsets 1 .. n + k after the end of base
    surprised = np.concatenate([base, np.zeros(k - 1), [before[k - 1] + 1.0]])
    after = fc.forecast(surprised, n)                    # offsets k + 1 .. k + n
    np.testing.assert_allclose(after - before[k:], fc.error_pattern(n + k)[k:], rtol=0, atol=1e-9)
    assert fc.error_pattern(k)[-1] == pytest.approx(1.0)


def test_the_direct_forecast_of_an_ar1_process_is_the_analytic_one():
    """
    Check the forecast and its bands of an AR(1) record.

    x[t] = a x[t-1] + e: the best h-step forecast is a^h x[t], its error variance s^2 (1 - a^2h) / (1 - a^2).
    The direct forecaster finds both from a record (to its sampling error), and its bands, measured on
    origins each fit had not seen, hold the next record's errors.
    """
    from floating_body_node.core.forecast import DirectForecaster

    rng = np.random.default_rng(3)
    a, s, n = 0.9, 0.5, 40000
    x = np.zeros(n)
    e = rng.normal(0.0, s, n)
    for t in range(1, n):
        x[t] = a * x[t - 1] + e[t]
    fc = DirectForecaster(1.0, order=4, step_s=1.0, window_s=20000.0, n_fine_max=10, row_step_s=1.0,
                          target_step_s=1.0)
    ahead = (fc.target_offsets > 0) & (fc.target_offsets <= 10)
    for end in range(20000, 30001, 2000):                 # refits: the later ones rest on unseen origins
        assert fc.fit(x[:end], end) is not None
    fit = fc.fit_result
    h = fc.target_offsets[ahead]
    np.testing.assert_allclose(fit.weights[ahead, 0], a ** h, atol=0.03)
    assert np.max(np.abs(fit.weights[ahead, 1:])) < 0.03
    var = np.sum(fit.factor ** 2, axis=1)[ahead]
    # (measured over the last 600 s of origins: errors h steps ahead are correlated over h steps, so the
    # variance 10 steps ahead rests on some 60 independent values, a sampling error of about 18 %)
    np.testing.assert_allclose(var, s ** 2 * (1 - a ** (2 * h)) / (1 - a ** 2), rtol=0.2)
    # the forecasts of the next record and their errors
    errors = []
    for t in range(30000, n - 20, 7):
        errors.append(x[t + h] - fc.forecast(x[:t + 1], 10)[h - 1])
    errors = np.array(errors)
    np.testing.assert_allclose(np.var(errors, axis=0), var, rtol=0.2)
    assert fc.forecast_weights(10).shape == (10, 4)


def test_the_direct_forecast_of_a_band_limited_record_is_almost_exact():
    """
    Check the forecast of two sinusoids 30 s ahead.

    Two sinusoids on a 0.05 s grid: the forecast 30 s ahead, interpolated from its 0.25 s targets, is
    right to 1e-4 of the amplitude and its band says so.
    """
    from floating_body_node.core.forecast import DirectForecaster

    dt = 0.05
    t = np.arange(int(1200 / dt)) * dt
    x = np.cos(0.7 * t + 0.3) + 0.5 * np.cos(1.1 * t)
    fc = DirectForecaster(dt, order=20, step_s=1.0, window_s=900.0, n_fine_max=600)
    end = int(1000 / dt)
    assert fc.fit(x[:end], end) is not None
    got = fc.forecast(x[:end], 600)
    assert np.max(np.abs(got - x[end:end + 600])) < 1e-4
    assert np.max(np.sqrt(np.sum(fc.error_patterns(600) ** 2, axis=1))) < 1e-4


def test_a_state_the_sharp_fit_would_amplify_falls_back_to_the_cautious_one():
    """
    Check that a state outside the record's range is not trusted.

    Fitted on a band-limited record, plain least squares forecasts through directions the record does not
    fill; a state that fills them (the sea changed, noise) would be amplified far beyond any sea: that state
    is not trusted, and the cautious candidate forecasts it within the record's range.
    """
    from floating_body_node.core.forecast import CUTOFFS, DirectForecaster

    from floating_body_node.core.waves import jonswap_components, sample

    dt = 0.05
    _, x = sample(jonswap_components(2.0, 8.0, 3.3, 90.0, seed=4, duration_hint=2000.0), 1 / dt, 2000.0)
    fc = DirectForecaster(dt, order=300, step_s=1.0, window_s=1800.0, n_fine_max=400)
    fit = fc.fit(x, len(x))
    assert fit.cutoff == CUTOFFS[0] and fit.fallback is not None and fit.fallback.cutoff == CUTOFFS[-1]
    own = np.array([fc.coarse_state(x[:n]) for n in range(int(1600 / dt), len(x), 97)])
    assert fit.trusted(own).all()
    noisy = own + np.random.default_rng(1).normal(0.0, 0.01, own.shape)        # 1 cm of noise
    sharp = np.abs(noisy @ fit.weights.T).max(axis=1)
    cautious = np.abs(noisy @ fit.fallback.weights.T).max(axis=1)
    assert np.all(sharp[~fit.trusted(noisy)] > fit.limit) and not fit.trusted(noisy).any()
    assert cautious.max() < fit.limit


def test_the_interpolation_error_between_targets_is_the_one_measured_on_the_sea():
    """
    Check the error components of the stencil between the targets against a JONSWAP record's own.

    Even targets known exactly leave the fine samples between them in error by the stencil's miss.
    That error is coherent with the sea: what a vessel makes of it (here smooth weightings over the
    horizon in the wave band) is what :meth:`DirectForecaster.interpolation_patterns` says, measured on
    1,100 origins of an hour's record, and not what independent errors of the same variance at every
    sample would give (95 times the measured at 0.5 rad/s).
    """
    from floating_body_node.core.fine_grid import lagrange_stencil
    from floating_body_node.core.forecast import DirectForecaster
    from floating_body_node.core.waves import jonswap_components, sample

    dt, n = 0.05, 600
    x = sample(jonswap_components(2.0, 9.0, 3.3, 90.0, 4, duration_hint=3600.0), 1 / dt, 3600.0)[1]
    fc = DirectForecaster(dt, order=20, step_s=1.0, window_s=900.0, n_fine_max=n)
    end = int(1000 / dt)
    assert fc.fit(x[:end], end) is not None
    patterns = fc.interpolation_patterns(n)
    index, weights = lagrange_stencil(n, fc.q, 2)
    origins = np.arange(100, len(x) - n - 20, 61)
    grid = x[origins[:, None] + (np.arange(index.max() + 1) - 2)[None, :] * fc.q]
    error = np.einsum("so,nso->ns", weights, grid[:, index]) - x[origins[:, None] + np.arange(1, n + 1)[None, :]]
    measured = np.mean(error ** 2, axis=0)
    between = np.arange(1, n + 1) % fc.q != 0
    assert np.all(np.sum(patterns ** 2, axis=1)[~between] == 0.0)       # the targets themselves: no miss
    assert 0.85 < np.sum(patterns[between] ** 2) / measured[between].sum() < 1.2
    t = np.arange(1, n + 1) * dt
    for omega in (0.5, 0.7, 1.0, 1.5):
        weighting = np.exp(-((t - 15.0) / 5.0) ** 2) * np.cos(omega * t)
        ratio = np.sum((weighting @ patterns) ** 2) / np.mean((error @ weighting) ** 2)
        assert 0.75 < ratio < 1.35, (omega, ratio)
    weighting = np.exp(-((t - 15.0) / 5.0) ** 2) * np.cos(0.5 * t)
    assert measured.mean() * np.sum(weighting ** 2) > 20 * np.mean((error @ weighting) ** 2)
