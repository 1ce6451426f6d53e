"""The autoregressive elevation forecast: its fine-grid interpolation against an analytic sinusoid."""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.forecast import ArFit, ArForecaster


@pytest.mark.parametrize("omega", [0.9, 0.63])
def test_a_perfect_coarse_model_forecasts_the_fine_grid_of_a_sinusoid(omega):
    """cos(omega t + phase) obeys x[i] = 2 cos(omega h) x[i-1] - x[i-2] on the 1 s grid exactly, so the
    forecast's only error is the interpolation to the fine grid: below 0.4 % of the amplitude at Tp 7 s
    (linear interpolation loses (omega h)^2 / 8, 10 %)."""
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
    """If the coarse sample one step ahead turns out 1 m above its forecast, the next forecast changes
    by the error pattern (the psi weights carried through the same fine-grid interpolation)."""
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
