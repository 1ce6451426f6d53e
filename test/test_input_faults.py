"""
What real sensors do to the input: jitter, dropouts, corrupted stamps, clock resets, malformed bytes.

The rules are :mod:`floating_body_node.core.input_checks` (one set for every input), applied by
:class:`floating_body_node.node.pipeline.VesselPipeline` in its one-sample route (the node) and its
block route (the replay).
"""

from __future__ import annotations

import struct

import numpy as np
import pytest

from floating_body_node.bag.cdr import serialize
from floating_body_node.bag.reader import BagReader
from floating_body_node.core.input_checks import Rejection, StampRules
from floating_body_node.core.predictor import Predictor
from floating_body_node.core.simulator import Simulator
from floating_body_node.node import conversions as cv
from floating_body_node.node.parameters import load_parameter_file
from floating_body_node.node.pipeline import VesselPipeline
from pipeline_feed import feed as feed_message

from conftest import ROOT

NS = 1_000_000_000


@pytest.fixture(scope="module")
def params():
    return load_parameter_file(ROOT / "config" / "params.yaml")


def make(params, bundled_db, radiation, **overrides):
    return VesselPipeline(dict(params, **overrides), database=bundled_db, radiation=radiation)


def sea(t_ns: np.ndarray, seed: int = 0) -> np.ndarray:
    """Return a sum of four wave components [m] at the times ``t_ns``."""
    rng = np.random.default_rng(seed)
    w = np.array([0.55, 0.62, 0.8, 1.1])
    a = np.array([0.5, 0.4, 0.3, 0.1])
    ph = rng.uniform(0, 2 * np.pi, 4)
    return (a * np.cos(np.outer(t_ns / NS, w) + ph)).sum(axis=1)


def motions_of(outputs) -> list:
    return [BagReader.deserialize("sensor_msgs/msg/JointState", m) if isinstance(m, bytes) else m
            for topic, m in outputs if topic == "motions"]


def feed(pipe, t_ns, z, arrival_ns=None):
    """Each sample through the node's route; (the sample's stamp, its motions messages) per sample."""
    answers = []
    for i, (ti, zi) in enumerate(zip(t_ns, z)):
        arrival = None if arrival_ns is None else int(arrival_ns[i])
        out = pipe.on_sample(int(ti), float(zi), "", arrival)
        out += pipe.take_prediction()
        answers.append((int(ti), motions_of(out)))
    return answers


def stamp_of(msg) -> int:
    return cv.from_time(msg.header.stamp)


def test_jittered_samples_are_each_answered_once_at_their_own_stamp(params, bundled_db, radiation):
    """+-20 % jitter at 20 Hz on the 0.05 s step: some samples close no step, some two; all are answered."""
    rng = np.random.default_rng(3)
    nominal = 100 * NS + np.arange(1200) * (NS // 20)
    t = np.sort(nominal + rng.uniform(-0.2, 0.2, len(nominal)) * (NS // 20)).astype(np.int64)
    z = sea(t)
    pipe = make(params, bundled_db, radiation)
    answers = feed(pipe, t, z)
    between = 0
    for stamp, msgs in answers:
        assert len(msgs) == 1 and stamp_of(msgs[0]) == stamp
        between += (stamp - t[0]) % (NS // 20) != 0
    assert between > 1000                         # nearly every stamp is off the grid
    # the replay's block route answers the same samples with the same messages
    block = make(params, bundled_db, radiation)
    samples = [(int(ti), float(zi), "", None) for ti, zi in zip(t, z)]
    for (stamp, msgs), output in zip(answers, block.on_samples(samples)):
        got = motions_of(output.messages)
        assert len(got) == 1 and stamp_of(got[0]) == stamp
        np.testing.assert_allclose(got[0].position, msgs[0].position, rtol=0, atol=1e-12)


def test_a_sample_between_two_steps_is_the_motion_there_not_the_step_before(params, bundled_db, radiation):
    """
    40 Hz samples on the 0.05 s step: every other one falls midway between two steps.

    With the elevation ahead known (a wave_forecast of the record itself) the nowcast at a step is
    the exact response there (a whole-record run); between two steps the motions must be the exact
    curve at the sample's stamp (a cubic spline through the run's steps: the Taylor step's error
    (omega dt)^3 / 48 is ~1e-5 of the amplitude), not the step before (off by omega dt / 2 ~ 2 %).
    """
    from scipy.interpolate import CubicSpline

    t = (100 * NS + np.arange(4800) * (NS // 40)).astype(np.int64)
    z = sea(t)
    pipe = make(params, bundled_db, radiation)
    lead_s = pipe.predictor.n_lead * pipe.sim.dt
    pipe.on_forecast(cv.forecast_message(int(t[0]), [int(x) for x in t[1:] - t[0]], z[1:]))
    answers = feed(pipe, t, z)
    grid, eta = t[::2], z[::2]
    exact = make(params, bundled_db, radiation).hindcast(grid, eta)
    n = len(pipe.dof_names)
    # off the grid, once the confirmed step is past the first sample, while the forecast covers the lead
    mid = slice(int(lead_s * 40) + 41, len(t) - int(lead_s * 40) - 41, 2)
    t_mid = t[mid]
    q = np.array([list(msgs[0].position) for _, msgs in answers])[mid]
    qd = np.array([list(msgs[0].velocity) for _, msgs in answers])[mid]
    q_true = CubicSpline(grid, exact[:, :n])(t_mid)
    qd_true = CubicSpline(grid, exact[:, n:2 * n])(t_mid)
    before = exact[(t_mid - t[0]) // (NS // 20), :n]     # the step before each sample
    scale = np.abs(exact[600:, :n]).max(axis=0)
    active = scale > 1e-6 * scale.max()
    err = (np.abs(q - q_true) / scale)[:, active]
    held = (np.abs(before - q_true) / scale)[:, active]
    assert err.max() < 1e-4 and held.max() > 5e-3
    v_scale = np.abs(exact[600:, n:2 * n]).max(axis=0)
    assert (np.abs(qd - qd_true) / v_scale)[:, active].max() < 1e-3


def test_a_dropout_restarts_at_the_first_sample_after_it_without_rebuilding(params, bundled_db, radiation,
                                                                            monkeypatch):
    t = (100 * NS + np.arange(400) * (NS // 20)).astype(np.int64)
    pipe = make(params, bundled_db, radiation)
    feed(pipe, t, sea(t))
    builds = []
    for cls in (Predictor, Simulator):
        original = cls._build
        monkeypatch.setattr(cls, "_build", lambda self, _o=original, _c=cls: (builds.append(_c.__name__), _o(self))[1])
    for pause_s in (1.0, 5.0, 60.0, 3600.0):
        after = (t[-1] + int(pause_s * NS) + np.arange(1, 201) * (NS // 20)).astype(np.int64)
        answers = feed(pipe, after, sea(after))
        assert all(len(msgs) == 1 and stamp_of(msgs[0]) == stamp for stamp, msgs in answers)
        t = after
    assert builds == []
    st = pipe.stream.stats
    # 1 s is bridged (input_gap_bridge 2 s); 5 s, 60 s and an hour restart the vessel
    assert st.gaps == 3 and st.bridged == 1 and pipe.reinitialisations == 3
    values = {kv.key: kv.value for kv in pipe.statuses(int(t[-1]))[0].values}
    assert float(values["last_gap_s"]) == pytest.approx(3600.05, abs=1e-6)
    # the motions restart from rest: a transient as long as the slowest free decay of the model
    assert 60.0 < pipe.settling_time_s < 3600.0
    assert float(values["transient_until_s"]) == pytest.approx((t[0] + pipe.settling_time_s * NS) * 1e-9, abs=0.01)
    assert "transient" in pipe.statuses(int(t[-1]))[0].message


def test_a_reset_predictor_is_a_new_one(params, bundled_db, radiation):
    t = (100 * NS + np.arange(3000) * (NS // 20)).astype(np.int64)
    z = sea(t)
    used = make(params, bundled_db, radiation, ar_window=120.0)
    feed(used, t, z)
    assert used.predictor.ready
    used.predictor.reset()
    fresh = make(params, bundled_db, radiation, ar_window=120.0)
    for zk in z[:2500]:
        np.testing.assert_array_equal(used.predictor.push(zk), fresh.predictor.push(zk))
    assert used.predictor.ready and fresh.predictor.ready
    a, b = used.predictor.predict(), fresh.predictor.predict()
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.std, b.std)


def test_a_stamp_far_from_the_clock_is_refused_and_the_stream_goes_on(params, bundled_db, radiation):
    clock0 = 1_765_000_000 * NS                                    # a wall clock in 2025
    t = (clock0 + np.arange(400) * (NS // 20)).astype(np.int64)
    arrival = t + 3_000_000                                        # 3 ms of transport
    pipe = make(params, bundled_db, radiation)                     # stamp_tolerance 10 s
    answers = feed(pipe, t[:200], sea(t[:200]), arrival[:200])
    # decades ahead, an hour behind, 11 s ahead: refused, counted, nothing changed
    for bad in (t[199] + 25 * 365 * 86400 * NS, t[199] - 3600 * NS, t[199] + 11 * NS):
        assert pipe.on_sample(int(bad), 0.1, "", int(arrival[199] + NS // 40)) == []
    answers += feed(pipe, t[200:], sea(t[200:]), arrival[200:])
    assert all(len(msgs) == 1 for _, msgs in answers)
    assert pipe.stream.stats.rejected[Rejection.STAMP_FAR_FROM_CLOCK.value] == 3
    assert pipe.reinitialisations == 0
    assert "node clock" in pipe.stream.stats.last_detail
    # the same motions as a pipeline that never saw them
    clean = feed(make(params, bundled_db, radiation), t, sea(t), arrival)
    for (_, a), (_, b) in zip(answers, clean):
        assert a[0].position == b[0].position
    # under use_sim_time before the first /clock the node clock reads 0: no check then
    cold = make(params, bundled_db, radiation)
    assert len(cold.on_sample(int(t[0]), 0.1, "", 0)) > 0


def test_a_sensor_clock_reset_is_reacquired_after_a_few_consistent_samples(params, bundled_db, radiation):
    t = (5000 * NS + np.arange(300) * (NS // 20)).astype(np.int64)
    pipe = make(params, bundled_db, radiation)
    feed(pipe, t, sea(t))
    reset = (1 * NS + np.arange(300) * (NS // 20)).astype(np.int64)      # the sensor restarts its clock at 1 s
    answers = feed(pipe, reset, sea(reset))
    n = params["reacquire_samples"]
    assert [len(m) for _, m in answers[:n - 1]] == [0] * (n - 1)
    assert all(len(m) == 1 and stamp_of(m[0]) == s for s, m in answers[n - 1:])
    st = pipe.stream.stats
    assert st.reacquired == 1 and pipe.reinitialisations == 1
    assert st.rejected[Rejection.NOT_AFTER_PREVIOUS.value] == n - 1
    # out-of-order samples of a running stream are refused, and do not re-acquire it
    for k in range(20):
        pipe.on_sample(int(reset[-1] + (k + 1) * NS // 20), 0.0)
        pipe.on_sample(int(reset[-1] + k * NS // 20 + NS // 40), 0.0)     # a late one, behind
    assert pipe.stream.stats.reacquired == 1


def test_one_corrupted_stamp_ahead_without_a_clock_does_not_block_the_input(params, bundled_db, radiation):
    """
    Check that a stamp far ahead, unchecked, is a gap the stream recovers from.

    With no clock check (stamp_tolerance 0), a stamp decades ahead is taken as a gap, and the valid
    samples after it re-acquire the stream instead of being refused for ever.
    """
    t = (100 * NS + np.arange(400) * (NS // 20)).astype(np.int64)
    pipe = make(params, bundled_db, radiation, stamp_tolerance=0.0)
    feed(pipe, t[:200], sea(t[:200]))
    pipe.on_sample(int(t[199] + 30 * 365 * 86400 * NS), 0.0)
    answers = feed(pipe, t[200:], sea(t[200:]))
    n = params["reacquire_samples"]
    assert sum(len(m) == 0 for _, m in answers) == n - 1 and pipe.stream.stats.reacquired == 1


def _malformed(valid: bytes, rng) -> list[bytes]:
    """Bytes that are not a wave_elevation sample a sensor sends."""
    out = [rng.bytes(int(n)) for n in rng.integers(0, 64, 40)]                  # random
    out += [valid[:int(c)] for c in rng.integers(0, len(valid), 40)]             # truncated
    for _ in range(60):                                                          # byte-flipped
        b = bytearray(valid)
        b[int(rng.integers(4, len(b)))] ^= int(rng.integers(1, 256))
        out.append(bytes(b))
    for n in (2 ** 31, 2 ** 32 - 1, 10 ** 6, len(valid)):                        # absurd frame_id lengths
        out.append(valid[:12] + struct.pack("<I", n) + valid[16:])
    for sec, nanosec in ((5, 1_000_000_000), (5, 2 ** 32 - 1), (-3, 0)):         # no such time
        out.append(valid[:4] + struct.pack("<iI", sec, nanosec) + valid[12:])
    msg = cv.elevation_message(0, 0.0)
    msg.point.x = float("nan")
    out.append(serialize(msg))
    return out


def test_malformed_messages_are_refused_by_reason_and_leave_the_state_untouched(params, bundled_db, radiation):
    clock0 = 1_765_000_000 * NS
    t = (clock0 + np.arange(300) * (NS // 20)).astype(np.int64)
    z = sea(t)
    rng = np.random.default_rng(11)
    dirty, clean = make(params, bundled_db, radiation), make(params, bundled_db, radiation)
    garbage = _malformed(serialize(cv.elevation_message(int(t[0]), 0.3, "world")), rng)
    out_dirty, out_clean = [], []
    accepted_garbage = 0
    for i, (ti, zi) in enumerate(zip(t, z)):
        data = serialize(cv.elevation_message(int(ti), float(zi), "world"))
        out_dirty.append(feed_message(dirty, data, int(ti) + 1000, predictions=False))
        out_clean.append(feed_message(clean, data, int(ti) + 1000, predictions=False))
        if 100 <= i < 100 + len(garbage):
            before = dirty.stream.stats.accepted
            feed_message(dirty, garbage[i - 100], int(ti) + 2000, predictions=False)
            accepted_garbage += dirty.stream.stats.accepted - before
    st = dirty.stream.stats
    # the template is stamped at the first sample: a flip that leaves it decodable is still refused (its
    # stamp is behind the stream, or far from the clock); each refusal is counted by its reason
    assert accepted_garbage == 0 and sum(st.rejected.values()) == len(garbage)
    for reason in ("undecodable", "invalid_stamp", "stamp_far_from_clock", "not_finite", "stamp_not_after_previous"):
        assert st.rejected[reason] > 0, reason
    assert out_dirty == out_clean
    # valid samples after the garbage are all answered
    assert all(len(motions_of(o)) == 1 for o in out_dirty[100 + len(garbage):])


def test_forecasts_pass_the_same_rules(params, bundled_db, radiation):
    clock0 = 1_765_000_000 * NS
    pipe = make(params, bundled_db, radiation)
    offsets = [k * NS // 10 for k in range(1, 50)]
    good = cv.forecast_message(clock0, offsets, [0.1] * len(offsets))
    pipe.on_forecast(good, clock0 + 1000)
    with pytest.raises(ValueError, match="node clock"):
        pipe.on_forecast(cv.forecast_message(clock0 + 3600 * NS, offsets, [0.1] * len(offsets)), clock0)
    with pytest.raises(ValueError, match="not after"):
        pipe.on_forecast(cv.forecast_message(clock0 - NS, offsets, [0.1] * len(offsets)), clock0)
    with pytest.raises(ValueError):
        pipe.on_forecast(None, clock0)
    with pytest.raises(ValueError):
        pipe.on_forecast(cv.forecast_message(clock0 + NS, offsets, [float("nan")] * len(offsets)), clock0 + NS)
    st = pipe.forecast_rules.stats
    assert dict(st.rejected) == {"stamp_far_from_clock": 1, "stamp_not_after_previous": 1, "undecodable": 1,
                                 "not_finite": 1}
    assert st.accepted == 1 and pipe.forecasts_rejected == 4
    values = {kv.key: kv.value for kv in pipe.statuses(clock0)[0].values}
    assert values["forecasts_rejected_undecodable"] == "1"


def test_stamp_rules_settings_are_checked():
    with pytest.raises(ValueError, match="tolerance"):
        StampRules("x", stamp_tolerance_s=-1.0)
    with pytest.raises(ValueError, match="re-acquisition"):
        StampRules("x", reacquire_samples=0)
