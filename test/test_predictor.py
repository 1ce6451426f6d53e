"""Live prediction: the confirmed state equals the hindcast, a perfect forecast gives the truth, bands cover."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from scipy.special import ndtr

from floating_body_node.core.errors import FloatingBodyError
from floating_body_node.analysis.prediction_skill import prediction_errors
from floating_body_node.core.predictor import LiftThresholds, Predictor
from floating_body_node.core.simulator import Simulator
from floating_body_node.core.waves import jonswap_components, sample

TUNED = {"roll": 1.0e8, "pendulum_alpha": 3.0e6, "pendulum_gamma": 3.0e6}


@pytest.fixture(scope="module")
def sea():
    t, eta = sample(jonswap_components(2.0, 9.0, 3.3, 90.0, seed=5), 20.0, 1500.0)
    return eta


@pytest.fixture(scope="module")
def truth(bundled_db, radiation, sea):
    return Simulator(bundled_db, radiation, extra_damping=TUNED).simulate_elevation(sea)


def test_live_run_equals_the_hindcast_and_perfect_forecast_equals_truth(bundled_db, radiation, sea, truth):
    sim = Simulator(bundled_db, radiation, extra_damping=TUNED)
    pred = Predictor(sim, horizon_s=20.0)
    checked = 0
    for n, eta in enumerate(sea):
        y = pred.push(eta)
        c = n - pred.n_lead
        if c >= 0 and n % 997 == 0:
            np.testing.assert_allclose(y, truth[c], rtol=1e-12, atol=1e-9 * np.abs(truth[c]).max())
        if n in (14000, 21000) and pred.ready:
            future = sea[n + 1:n + pred.m_total]
            p = pred.predict(forecast=future)
            idx = n + np.round(p.time_offsets / sim.dt).astype(int)
            scale = np.abs(truth - sim.system.y0).max(axis=0)
            assert np.max(np.abs(p.mean - truth[idx]) / scale) < 1e-9
            assert np.all(p.std == 0.0)                     # nothing left unknown
            mean, std = pred.nowcast(forecast=future)
            assert np.max(np.abs(mean - truth[n]) / scale) < 1e-9
            checked += 1
    assert checked == 2
    assert pred.n_lead > 0 and p.time_offsets[0] == 0.0 and p.time_offsets[-1] == pytest.approx(20.0)


def test_nowcast_fast_path_equals_the_full_prediction(bundled_db, radiation, sea):
    sim = Simulator(bundled_db, radiation, extra_damping=TUNED)
    pred = Predictor(sim)
    for eta in sea[:14000]:
        pred.push(eta)
    assert pred.ready
    mean, std = pred.nowcast()
    p = pred.predict()
    np.testing.assert_allclose(mean, p.mean[0], rtol=1e-9, atol=1e-9 * np.abs(p.mean[0]).max())
    np.testing.assert_allclose(std, p.std[0], rtol=1e-12)
    roll = sim.output_names.index("roll")
    at = [p.std[np.argmin(np.abs(p.time_offsets - h)), roll] for h in (1.0, 5.0, 20.0)]
    assert 0 < at[0] < at[1] < at[2]                         # the bands widen ahead
    # an AR model's innovations enter one AR step apart: its bands widen at every step
    ar = Predictor(Simulator(bundled_db, radiation, extra_damping=TUNED), forecast_method="ar")
    for eta in sea[:14000]:
        ar.push(eta)
    mean, std = ar.nowcast()
    p = ar.predict()
    np.testing.assert_allclose(std, p.std[0], rtol=1e-12)
    per_ar_step = int(round(ar.forecaster.k * sim.dt / (p.time_offsets[1] - p.time_offsets[0])))
    assert np.all(np.diff(p.std[::per_ar_step, roll]) >= 0)


def test_bands_cover_the_truth(bundled_db, radiation, sea, truth):
    """
    Check the +-2 sigma bands over 25 minutes of irregular sea.

    Over 25 minutes of irregular sea (a short version of the acceptance run), the +-2 sigma band holds
    the truth 90 to 98 % of the time at each of 0, 5, 10 and 20 s for roll and the tension (with the
    fine grid interpolated linearly between the 1 s AR points the nowcast of the tension held 88 %).
    """
    pred = Predictor(Simulator(bundled_db, radiation, extra_damping=TUNED))
    _, inside = prediction_errors(pred, sea, truth, ("roll", "wire_tension"), (0.0, 5.0, 10.0, 20.0),
                                  start=12000)
    for key, hits in inside.items():
        assert 0.90 <= np.mean(hits) <= 0.98, (key, np.mean(hits))


def test_lift_window_on_a_calm_and_a_rough_sea(bundled_db, radiation):
    sim = Simulator(bundled_db, radiation, extra_damping=TUNED)
    pred = Predictor(sim, lift=LiftThresholds(wire_angle=np.radians(1.0), dynamic_tension=2e5,
                                              min_duration=5.0, confidence=0.9))
    t, calm = sample(jonswap_components(0.05, 9.0, 3.3, 90.0, seed=1), 20.0, 700.0)
    for eta in calm:
        pred.push(eta)
    window = pred.predict().lift_window
    assert window.found and window.start == 0.0 and window.open_ended and window.confidence > 0.9
    sim2 = Simulator(bundled_db, radiation, extra_damping=TUNED)
    pred2 = Predictor(sim2, lift=LiftThresholds(wire_angle=np.radians(0.05), dynamic_tension=1e3))
    t, rough = sample(jonswap_components(3.0, 9.0, 3.3, 90.0, seed=1), 20.0, 700.0)
    for eta in rough:
        pred2.push(eta)
    assert not pred2.predict().lift_window.found


def test_bad_samples_are_refused_without_touching_the_state(bundled_db, radiation):
    sim = Simulator(bundled_db, radiation)
    pred = Predictor(sim)
    for eta in np.sin(np.arange(1000) * 0.05):
        pred.push(eta)
    xi = sim.xi.copy()
    count = pred.history.count
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(FloatingBodyError, match="finite"):
            pred.push(bad)
    assert np.array_equal(sim.xi, xi) and pred.history.count == count


def _stepped_reference(pred, forecast=None):
    """Compute the prediction's mean by stepping the simulator from the confirmed state, the force by direct sums."""
    n_f = pred.m_total
    eta_ext = np.concatenate([pred.history.last(pred.n_taps), pred._futures([pred.point], n_f - 1, [forecast])[0]])
    taps = pred.sim.excitation.taps
    forces = np.array([eta_ext[j:j + pred.n_taps][::-1] @ taps for j in range(n_f)])
    sim = copy.copy(pred.sim)
    return sim.simulate_forces(forces, pred.point.xi)


def _direct_std(pred):
    """Compute the band table by a direct convolution of the AR error pattern and a step-by-step run from rest."""
    fc = pred.forecaster
    n_f = pred.m_total
    taps = pred.sim.excitation.taps
    var = 0.0
    for pattern in fc.error_patterns(n_f - 1).T:
        error = np.concatenate([[0.0], pattern])
        du = np.array([np.convolve(error, taps[:, a])[:n_f] for a in range(taps.shape[1])]).T
        sim = copy.copy(pred.sim)
        var = var + (sim.simulate_forces(du, np.zeros_like(sim.xi)) - sim.system.y0) ** 2
    std = np.sqrt(var)
    std[0] = 0.0
    return std


def _loop_lift_window(pred, p):
    """Compute the lift window by the plain loop over the points."""
    lim = pred.lift
    names = pred.sim.output_names
    static = pred.sim.crane.payload_mass * pred.sim.db.g
    prob = np.ones(len(p.time_offsets))
    for name, centre, limit in (("wire_angle_x", 0.0, lim.wire_angle), ("wire_angle_y", 0.0, lim.wire_angle),
                                ("wire_tension", static, lim.dynamic_tension)):
        i = names.index(name)
        mu, sd = p.mean[:, i] - centre, np.maximum(p.std[:, i], 1e-12 * limit)
        prob *= np.clip(ndtr((limit - mu) / sd) - ndtr((-limit - mu) / sd), 0.0, 1.0)
    need = max(1, int(np.ceil(lim.min_duration / (p.time_offsets[1] - p.time_offsets[0]))))
    run = 0
    for i, ok in enumerate(prob >= lim.confidence):
        run = run + 1 if ok else 0
        if run >= need:
            start, end = i - run + 1, i
            while end + 1 < len(prob) and prob[end + 1] >= lim.confidence:
                end += 1
            return start, end
    return None


@pytest.mark.parametrize("heading", [90.0, 135.0])
def test_prediction_equals_a_step_by_step_run_from_the_confirmed_state(bundled_db, radiation, sea, heading):
    """
    Check the FFT horizon against stepping the simulator.

    The FFT horizon (excited force columns, base output rows, the state carried to now) gives what
    stepping the simulator gives, to round-off: the mean with the AR forecast and with some forecast
    samples, the bands against a direct convolution, after a hoist too; and the lift window.
    """
    from floating_body_node.core.model import Crane

    sim = Simulator(bundled_db, radiation, heading_deg=heading, extra_damping=TUNED)
    pred = Predictor(sim, stride=4, lift=LiftThresholds(wire_angle=np.radians(1.0), dynamic_tension=2e5))
    for eta in sea[:13000]:
        pred.push(eta)
    assert pred.ready
    for stage in ("as built", "hoisted"):
        if stage == "hoisted":
            sim.set_crane(Crane(400000.0, 31.0, (30.0, 12.0, 45.0)))
            pred.rebuild()
            for eta in sea[13000:13050]:
                pred.push(eta)
        n = pred.history.count - 1
        for forecast in (None, sea[n + 1:n + 101]):
            p = pred.predict(forecast)
            ref = _stepped_reference(pred, forecast)
            pts = pred.n_lead + np.round(p.time_offsets / sim.dt).astype(int)
            scale = np.abs(ref - sim.system.y0).max(axis=0)
            assert np.max(np.abs(p.mean - ref[pts]) / scale) < 1e-11, stage
        fit = pred.forecaster.fit_result       # three of its error components: a direct run of each
        pred.forecaster.fit_result = dataclasses.replace(fit, factor=fit.factor[:, -3:])
        pred.rebuild()
        std = _direct_std(pred)
        p = pred.predict()
        np.testing.assert_allclose(p.std, std[pts], rtol=1e-10, atol=1e-12 * std.max())
        loop = _loop_lift_window(pred, p)
        w = p.lift_window
        assert w.found == (loop is not None)
        if loop is not None:
            assert (w.start, w.end) == (p.time_offsets[loop[0]], p.time_offsets[loop[1]])


@pytest.mark.parametrize("with_lift", [True, False])
def test_blocks_give_what_the_samples_one_at_a_time_give(bundled_db, radiation, sea, with_lift):
    """
    Check advance() by uneven blocks against push() / nowcast() / predict().

    advance() by uneven blocks (refits inside them, the first one while the AR warms up) gives the
    confirmed outputs, nowcasts, bands and predictions of push() / nowcast() / predict() sample by
    sample, to round-off, and the same refits; a prediction's trajectories do not depend on the
    others of its batch, nor its lift window on whether the trajectories were asked for.  Without a
    lift window, the predictions asked without trajectories are left out of the batch's state now.
    """
    lift = LiftThresholds(wire_angle=np.radians(4.0), dynamic_tension=5e5) if with_lift else None
    sea = 0.3 * sea
    one, blocks = (Predictor(Simulator(bundled_db, radiation, extra_damping=TUNED), stride=4, lift=lift,
                             ar_window_s=120.0) for _ in range(2))
    n = 3600
    first = one.forecaster.n_first + one.fit_delay_steps     # the first fit is taken there
    assert first < 2400
    marks = list(range(first - 10, n, 7))      # nowcasts from before the first fit
    due = set(marks[::9])                      # and predictions
    y_one, now_one, std_one, pred_one = np.empty((n, len(one.sim.system.y0))), {}, {}, {}
    for k in range(n):
        y_one[k] = one.push(sea[k])
        if k in marks:
            now_one[k], std_one[k] = one.nowcast()
        if k in due:
            pred_one[k] = one.predict()
    sizes = [1, 2, 597, 1, 1000, 1, 1998]
    assert sum(sizes) == n
    y_blk = []
    start = 0
    for size in sizes:
        inside = [k - start for k in marks if start <= k < start + size]
        y, pts = blocks.advance(sea[start:start + size], inside)
        y_blk.append(y)
        got = dict(zip([start + i for i in inside], pts))
        if got:
            ks = sorted(got)
            mean, std = blocks.nowcasts([got[k] for k in ks], with_std=True)
            for j, k in enumerate(ks):
                scale = np.maximum(np.abs(now_one[k]), 1.0)
                assert np.all(np.abs(mean[j] - now_one[k]) <= 1e-11 * scale), k
                np.testing.assert_array_equal(np.isnan(std[j]), np.isnan(std_one[k]))
                np.testing.assert_allclose(std[j], std_one[k], rtol=1e-12, atol=0.0)
            ks = [k for k in ks if k in due]
            full = [bool(j % 2) for j in range(len(ks))]
            made = blocks.predictions([got[k] for k in ks], trajectories=full)
            lift_only = blocks.predictions([got[k] for k in ks], trajectories=False)
            every = blocks.predictions([got[k] for k in ks], trajectories=True)
            for j, k in enumerate(ks):
                ref = pred_one[k]
                w, w_ref = made[j].lift_window, ref.lift_window
                if lift is None:
                    assert w is None and w_ref is None and lift_only[j].lift_window is None
                else:
                    np.testing.assert_equal(dataclasses.astuple(w), dataclasses.astuple(lift_only[j].lift_window))
                    np.testing.assert_equal((w.found, w.start, w.end, w.open_ended),
                                            (w_ref.found, w_ref.start, w_ref.end, w_ref.open_ended))
                    assert abs(w.confidence - w_ref.confidence) < 1e-9
                if full[j]:
                    scale = np.abs(ref.mean - blocks.sim.system.y0).max(axis=0) + 1e-300
                    assert np.max(np.abs(made[j].mean - ref.mean) / scale) < 1e-11
                    np.testing.assert_allclose(made[j].std, ref.std, rtol=1e-12, atol=0.0)
                    np.testing.assert_array_equal(every[j].mean, made[j].mean)
                else:
                    assert made[j].mean is None and made[j].std is None
        start += size
    y_blk = np.concatenate(y_blk)
    np.testing.assert_array_equal(np.isnan(y_blk), np.isnan(y_one))
    ok = ~np.isnan(y_one[:, 0])
    assert ok.sum() == n - one.n_lead
    scale = np.abs(y_one[ok] - one.sim.system.y0).max(axis=0) + 1e-300
    assert np.max(np.abs(y_blk[ok] - y_one[ok]) / scale) < 1e-11
    assert blocks.refit_count == one.refit_count >= 6          # one each refit interval after the first
    np.testing.assert_allclose(blocks.forecaster.fit_result.weights, one.forecaster.fit_result.weights,
                               rtol=1e-12)
    assert len(pred_one) >= 20
    if lift is not None:
        found = sum(p.lift_window.found for p in pred_one.values())
        assert 0 < found < len(pred_one)


def test_the_nowcast_summed_ahead_equals_the_step_and_the_nowcast(bundled_db, radiation, sea):
    """
    Check next_nowcast() against push(z) then nowcast().

    next_nowcast() before a sample z, at(z), is push(z) then nowcast(), to round-off, and so is its sum of
    some outputs only; None where the next push is not a plain step (before the lead time is filled, a
    refit due, a rebuild pending).
    """
    from floating_body_node.core.model import Crane

    pred = Predictor(Simulator(bundled_db, radiation, extra_damping=TUNED), ar_window_s=120.0)
    checked = skipped = 0
    some = np.array([0, 3, 7, 8, 11, 24, 25, 30])         # next_nowcast(outputs): of those outputs only
    for k, eta in enumerate(sea[:3000]):
        if k == 2500:
            pred.sim.set_crane(Crane(400000.0, 31.0, (30.0, 12.0, 45.0)))
            pred.rebuild()
        ahead = pred.next_nowcast()
        ahead_some = pred.next_nowcast(some)
        taken = pred.refit_count
        pred.push(eta)
        assert (ahead is None) == (ahead_some is None)
        if ahead is None:
            skipped += 1
            assert k < pred.n_lead or pred.refit_count != taken or k == 2500
            continue
        mean, _ = pred.nowcast()
        scale = np.maximum(np.abs(mean), 1.0)
        assert np.all(np.abs(ahead.at(eta) - mean) <= 1e-11 * scale), k
        assert ahead_some.at(eta).shape == (len(some),)
        assert np.all(np.abs(ahead_some.at(eta) - mean[some]) <= 1e-11 * scale[some]), k
        checked += 1
    # skipped: the lead time, the steps that take a fit, the rebuild
    assert checked > 1500 and pred.n_lead < skipped < pred.n_lead + 800


def test_a_predictor_standing_at_a_pickled_input_predicts_what_the_original_does(bundled_db, radiation, sea):
    """
    Check a prediction made from a pickled prediction_input().

    prediction_input() -> pickle -> standing_at() of a second predictor of the same vessel and settings
    (the node's prediction process) gives the original's prediction and bands, with a radar forecast too;
    the AR products are remade from the fit once per fit.
    """
    import pickle

    lift = LiftThresholds(wire_angle=np.radians(1.0), dynamic_tension=2e5)
    original, other = (Predictor(Simulator(bundled_db, radiation, extra_damping=TUNED), ar_window_s=120.0,
                                 lift=lift) for _ in range(2))
    checked = 0
    for k, eta in enumerate(sea[:3000]):
        original.push(eta)
        if k % 250 != 249:
            continue
        state = pickle.loads(pickle.dumps(original.prediction_input()))
        assert state.products is None and (state.fit is None) == (not original.ready)
        fit_bytes = 0 if state.fit is None else 8 * (state.fit.weights.size + state.fit.factor.size)
        assert len(pickle.dumps(state)) < fit_bytes + 100_000
        for forecast in (None, sea[k + 1:k + 41]):
            want = original.predict(forecast)
            got = other.standing_at(state).predict(forecast)
            assert np.array_equal(got.mean, want.mean) and np.array_equal(got.std, want.std, equal_nan=True)
            assert repr(got.lift_window) == repr(want.lift_window)      # NaN start, end when none is found
        checked += 1
    assert checked == 12 and original.ready and original.refit_count >= 3
    # one remade products per fit seen, not per prediction
    kept = other._products_kept
    assert kept is not None and kept is other.standing_at(state)._ar


def test_a_fit_in_the_background_is_taken_at_the_step_a_fit_in_line_is(bundled_db, radiation, sea):
    """
    Check that threaded and in-line forecast fits give the same predictions.

    The forecast fits run in a thread (the live node's) or in line (no threads): taken at the same steps,
    they give the same predictions bit for bit.
    """
    threaded, inline = (Predictor(Simulator(bundled_db, radiation, extra_damping=TUNED), ar_window_s=300.0,
                                  background_fits=flag) for flag in (True, False))
    taken = []
    for k, eta in enumerate(sea[:9000]):
        threaded.push(eta)
        inline.push(eta)
        assert threaded.refit_count == inline.refit_count
        if k and threaded.refit_count != taken[-1][1]:
            taken.append((k, threaded.refit_count))
        elif not k:
            taken.append((k, threaded.refit_count))
    assert len(taken) >= 5
    a, b = threaded.predict(), inline.predict()
    assert np.array_equal(a.mean, b.mean) and np.array_equal(a.std, b.std)
    # each fit taken fit_delay_steps after it started, every refit interval after the first
    steps = np.diff([k for k, _ in taken[1:]])
    assert np.all(steps == threaded.refit_steps)
