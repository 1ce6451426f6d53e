"""The node's pipeline (shared by the live node and the replay): outputs, bad input, run-time parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floating_body_node.core.simulator import Simulator
from floating_body_node.node import conversions as cv
from floating_body_node.node.parameters import (ParameterError, check_value, defaults,
                                                load_parameter_file)
from floating_body_node.node.pipeline import OUTPUT_TOPICS, VesselPipeline
from pipeline_feed import feed

NS = 1_000_000_000
ROOT_PARAMS = "config/params.yaml"


@pytest.fixture(scope="module")
def params():
    from pathlib import Path
    return load_parameter_file(Path(__file__).resolve().parent.parent / ROOT_PARAMS)


def make(params, bundled_db, radiation, **overrides):
    return VesselPipeline(dict(params, **overrides), database=bundled_db, radiation=radiation)


def wave(n, rate_hz=10.0, t0_s=100.0, seed=0):
    rng = np.random.default_rng(seed)
    t = (t0_s * NS + np.arange(n) * int(NS / rate_hz)).astype(np.int64)
    w = np.array([0.55, 0.62, 0.8, 1.1])
    a = np.array([0.5, 0.4, 0.3, 0.1])
    ph = rng.uniform(0, 2 * np.pi, 4)
    z = (a * np.cos(np.outer(t / NS, w) + ph)).sum(axis=1)
    return t, z


def as_message(topic, msg):
    """Most outputs come as CDR bytes: read them back as rclpy does."""
    if isinstance(msg, bytes):
        from rclpy.serialization import deserialize_message

        from floating_body_node.bag.reader import message_class
        return deserialize_message(msg, message_class(OUTPUT_TOPICS[topic]))
    return msg


def run(pipe, t, z, frames=None):
    by_topic: dict[str, list] = {}
    for i, (ti, zi) in enumerate(zip(t, z)):
        for topic, msg in feed(pipe, cv.elevation_message(int(ti), float(zi), "" if frames is None else frames[i])):
            by_topic.setdefault(topic, []).append(as_message(topic, msg))
    return by_topic


def positions(msgs):
    return np.array([list(m.position) for m in msgs])


def test_confirmed_motions_equal_the_whole_record_run(params, bundled_db, radiation):
    t, z = wave(1200)                                                # 2 min at 10 Hz
    pipe = make(params, bundled_db, radiation)
    out = run(pipe, t, z)
    # the same record on the 20 Hz grid (linear interpolation) through the whole-record API
    grid = t[0] + np.arange(2 * len(t) - 1) * (NS // 20)
    eta = np.interp(grid, t, z)
    sim = Simulator(bundled_db, radiation, dt=0.05, heading_deg=90.0, extra_damping=params["extra_damping"],
                    crane=pipe.sim.crane, station_keeping=params["station_keeping_stiffness"])
    whole = sim.simulate_elevation(eta)
    confirmed = out["motions/confirmed"]
    stamps = np.array([cv.from_time(m.header.stamp) for m in confirmed])
    k = (stamps - grid[0]) // (NS // 20)
    assert np.array_equal(stamps, grid[k])
    n = len(bundled_db.dof_names)
    ref = whole[k, :n]
    got = positions(confirmed)
    assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref), axis=0).max()
    assert [m.name for m in confirmed[:1]][0] == list(bundled_db.dof_names)
    # now-time outputs: one per sample, stamped with it
    assert [cv.from_time(m.header.stamp) for m in out["motions"]] == t.tolist()
    for topic in ("loads", "payload", "crane_tip_wrench", "vessel_pose"):
        assert len(out[topic]) == len(t)
    assert set(out) <= set(OUTPUT_TOPICS)


def test_perfect_forecast_makes_the_motions_now_exact(params, bundled_db, radiation):
    t, z = wave(1200, t0_s=0.0)
    ahead = int(round(40 * 10))                                        # 40 s of true future at 10 Hz
    t_full, z_full = wave(1200 + ahead, t0_s=0.0)
    pipe = make(params, bundled_db, radiation, prediction_rate=0.0)
    motions = []
    for i in range(len(t)):
        # the forecast at each sample: the true elevation over the next 40 s
        pipe.on_forecast(cv.forecast_message(int(t_full[i]), (t_full[i + 1:i + 1 + ahead] - t_full[i]).tolist(),
                                             z_full[i + 1:i + 1 + ahead]))
        out = feed(pipe, cv.elevation_message(int(t[i]), float(z[i])))
        motions.extend(as_message(topic, m) for topic, m in out if topic == "motions")
    grid = np.arange(2 * len(t) + 2 * ahead - 1) * (NS // 20)
    eta = np.interp(grid, t_full, z_full)
    sim = Simulator(bundled_db, radiation, dt=0.05, heading_deg=90.0, extra_damping=params["extra_damping"],
                    crane=pipe.sim.crane, station_keeping=params["station_keeping_stiffness"])
    whole = sim.simulate_elevation(eta)[:2 * len(t) - 1:2, :8]          # at the sample times
    got = positions(motions)
    late = slice(len(got) // 2, None)      # after the warm-up at the start of the record
    err = np.max(np.abs(got[late] - whole[late]))
    assert err <= 1e-8 * np.max(np.abs(whole[late]))


def test_bad_samples_change_nothing(params, bundled_db, radiation):
    t, z = wave(400)
    clean = run(make(params, bundled_db, radiation), t, z)
    pipe = make(params, bundled_db, radiation)
    out: dict[str, list] = {}
    bad = [(math.nan, 0), (math.inf, 0), (-math.inf, 0), (80.0, 0), (0.3, -NS // 10), (0.3, -3 * NS)]
    for i, (ti, zi) in enumerate(zip(t, z)):
        if i % 37 == 5:
            value, shift = bad[(i // 37) % len(bad)]
            assert feed(pipe, cv.elevation_message(int(ti) + shift - (NS // 10 if shift == 0 else 0), value)) == []
        for topic, msg in feed(pipe, cv.elevation_message(int(ti), float(zi))):
            out.setdefault(topic, []).append(as_message(topic, msg))
    assert pipe.stream.stats.rejected.total() >= 10
    assert np.array_equal(positions(clean["motions"]), positions(out["motions"]))


def test_wrong_frame_is_refused_when_a_frame_is_set(params, bundled_db, radiation):
    pipe = make(params, bundled_db, radiation, elevation_frame="world")
    assert feed(pipe, cv.elevation_message(0, 0.1, "world"))
    assert feed(pipe, cv.elevation_message(NS // 10, 0.1, "base_link")) == []
    assert pipe.stream.stats.rejected["wrong_frame"] == 1


def test_a_gap_reinitialises_and_the_node_goes_on(params, bundled_db, radiation):
    t, z = wave(300)
    pipe = make(params, bundled_db, radiation)
    run(pipe, t, z)
    t2 = t + (t[-1] - t[0]) + 60 * NS                                 # a minute of silence
    out = run(pipe, t2, z)
    assert pipe.reinitialisations == 1 and pipe.stream.stats.gaps == 1
    assert len(out["motions"]) == len(t2)
    fresh = run(make(params, bundled_db, radiation), t2, z)
    assert np.allclose(positions(fresh["motions"]), positions(out["motions"]), rtol=0, atol=1e-12)
    status = pipe.statuses(0)[0]
    assert status.level == b"\x01" and "1 gaps" in status.message


def test_predictions_come_at_the_prediction_rate_of_input_time(params, bundled_db, radiation):
    t, z = wave(1500)                                                  # 150 s; AR fitted after 60 s
    out = run(make(params, bundled_db, radiation, ar_window=120.0), t, z)
    preds = out["prediction"]
    stamps = np.array([cv.from_time(m.header.stamp) for m in preds])
    assert np.all(np.diff(stamps) == NS // 2)
    last = preds[-1]
    assert len(last.points) == 101 and cv.from_time(last.points[-1].time_from_start) == 20 * NS   # every 0.2 s
    assert len(last.points[0].accelerations) == 8
    std = out["prediction/std"][-1]
    s = np.array([list(p.positions) for p in std.points])
    # four sinusoids are forecast almost exactly: the bands hold little more than the error of the
    # stencil between the forecast's targets (under a micrometre of heave, at every horizon)
    assert np.all(np.isfinite(s)) and np.all(s >= 0) and 0 < s.max() < 1e-5
    assert list(out["prediction/loads"][-1].joint_names)[0] == "wire_tension"
    window = out["lift_window"][-1].status[0]
    keys = {kv.key for kv in window.values}
    assert {"found", "start_s", "end_s", "confidence"} <= keys


def test_run_time_parameters(params, bundled_db, radiation):
    t, z = wave(600)
    pipe = make(params, bundled_db, radiation)
    run(pipe, t[:300], z[:300])
    pipe.set_parameters({"heading_deg": 135.0})
    assert pipe.sim.heading_deg == 135.0 and pipe.sim.excitation.heading_deg == 135.0
    pipe.set_parameters({"wire_length": 30.0, "payload_mass": 200000.0})
    assert pipe.sim.crane.wire_length == 30.0 and pipe.sim.crane.payload_mass == 200000.0
    damping = list(params["extra_damping"])
    damping[3] = 2e8
    pipe.set_parameters({"extra_damping": damping})
    assert pipe.sim.extra_damping[3] == 2e8
    with pytest.raises(ParameterError, match="one per mode"):
        pipe.set_parameters({"extra_damping": [1.0, 2.0]})
    with pytest.raises(ParameterError, match="read-only"):
        pipe.set_parameters({"time_step": 0.1})
    with pytest.raises(ParameterError, match="less than the vessel"):
        pipe.set_parameters({"payload_mass": 1e9})
    with pytest.raises(ParameterError, match="minimum"):
        pipe.set_parameters({"wire_length": -3.0})
    # a refused set changes nothing, not even its valid parts
    with pytest.raises(ParameterError):
        pipe.set_parameters({"heading_deg": 45.0, "wire_length": -3.0})
    assert pipe.sim.heading_deg == 135.0 and pipe.sim.crane.wire_length == 30.0
    out = run(pipe, t[300:], z[300:])
    assert np.all(np.isfinite(positions(out["motions"])))


def test_parameter_file_errors_say_what_to_fix(tmp_path):
    good = load_parameter_file("config/params.yaml")
    assert good["extra_damping"][3] == 1e8 and good["heading_deg"] == 90.0
    bad = tmp_path / "p.yaml"
    bad.write_text("floating_body:\n  ros__parameters:\n    time_step: fast\n")
    with pytest.raises(ParameterError, match="time_step.*number"):
        load_parameter_file(bad)
    bad.write_text("floating_body:\n  ros__parameters:\n    horizon: 1000.0\n")
    with pytest.raises(ParameterError, match="above its maximum"):
        load_parameter_file(bad)
    bad.write_text("floating_body:\n  ros__parameters:\n    heading: 90.0\n")
    with pytest.raises(ParameterError, match="unknown parameter 'heading'"):
        load_parameter_file(bad)
    bad.write_text("floating_body: [\n")
    with pytest.raises(ParameterError, match="not valid YAML"):
        load_parameter_file(bad)
    bad.write_text("other_node:\n  ros__parameters: {}\n")
    with pytest.raises(ParameterError, match="no 'floating_body"):
        load_parameter_file(bad)
    assert check_value("crane_tip", [1, 2, 3]) == [1.0, 2.0, 3.0]
    with pytest.raises(ParameterError, match="3 values"):
        check_value("crane_tip", [1.0, 2.0])
    assert defaults()["payload_mass"] is None


def test_trajectory_bytes_equal_the_serialized_message():
    from floating_body_node.bag.cdr import serialize
    rng = np.random.default_rng(3)
    # the first point's alignment varies with the frame's and the names' lengths; later points are one block
    for n_points, frame in ((201, "vessel"), (0, "vessel"), (1, "ab"), (2, "abc"), (7, "")):
        offsets = np.arange(n_points) * 0.1
        for cols, with_rates in ((8, True), (9, False), (0, False), (1, True)):
            pos = rng.normal(size=(n_points, cols))
            rates = (pos * 2, pos * 3) if with_rates else (None, None)
            names = [f"joint_{i}" * (i % 3 + 1) for i in range(cols)]
            msg = cv.trajectory(1_797_000_000_123_456_789, frame, names, offsets, pos, *rates)
            assert cv.trajectory_cdr(1_797_000_000_123_456_789, frame, names, offsets, pos, *rates) == serialize(msg)


def test_per_step_bytes_equal_the_serialized_messages():
    from floating_body_node.bag.cdr import serialize
    rng = np.random.default_rng(5)
    names = ["surge", "sway", "heave", "roll", "pitch", "yaw", "pendulum_alpha", "pendulum_gamma"]
    for frame in ("", "vessel", "a_longer_frame_name"):
        t = int(rng.integers(0, 2 ** 31 * 10 ** 9))
        q, qd = rng.normal(size=8), rng.normal(size=8)
        assert cv.joint_state_cdr(t, frame, names, q, qd) == serialize(cv.joint_state(t, frame, names, q, qd))
        assert (cv.joint_state_cdr(t, frame, cv.LOAD_OUTPUTS, effort=q[:4])
                == serialize(cv.joint_state(t, frame, cv.LOAD_OUTPUTS, effort=q[:4])))
        assert cv.wrench_cdr(t, frame, q[:3]) == serialize(cv.wrench(t, frame, q[:3]))
        g = rng.normal(size=3)
        assert cv.vessel_pose_cdr(t, frame, q[:6], g) == serialize(cv.vessel_pose(t, frame, q[:6], g))


def test_diagnostic_bytes_equal_the_serialized_message():
    from floating_body_node.bag.cdr import serialize
    statuses = [("floating_body: lift window", 0, "lift window in 3.2 s for 5.0 s+",
                 {"found": True, "start_s": 3.2, "end_s": float("nan"), "confidence": 0.912345678}),
                ("a", 2, "", {}), ("floating_body: input", 1, "ünïcode ok", {"k" * n: n for n in range(7)})]
    for t, some in ((0, statuses), (1_797_000_000_123_456_789, statuses[::-1]), (5, [])):
        assert cv.diagnostic_array_cdr(t, some) == serialize(cv.diagnostic_array(t, [cv.status(*s) for s in some]))


def test_vessel_pose_moves_the_body_origin_about_g():
    from floating_body_node.bag.reader import BagReader
    g = (2.0, -1.0, 3.0)
    msg = cv.vessel_pose(0, "world", [0.1, 0.2, 0.3, 0.01, -0.02, 0.03], g)
    theta = np.array([0.01, -0.02, 0.03])
    expected = np.array([0.1, 0.2, 0.3]) + np.cross(theta, -np.array(g))
    p = msg.pose.position
    assert np.allclose([p.x, p.y, p.z], expected, rtol=0, atol=1e-15)
    o = msg.pose.orientation
    assert np.isclose(o.x ** 2 + o.y ** 2 + o.z ** 2 + o.w ** 2, 1.0)
    assert np.allclose([o.x, o.y, o.z], theta / 2, rtol=0, atol=3e-4)   # small angles: q ~ (theta/2, 1)
    assert BagReader.deserialize("geometry_msgs/msg/PoseStamped",
                                 cv.vessel_pose_cdr(0, "world", [0.1, 0.2, 0.3, 0.01, -0.02, 0.03], g)) == msg


def test_raw_samples_decode_as_the_messages_and_garbage_is_refused(params, bundled_db, radiation):
    from floating_body_node.bag.cdr import serialize
    t, z = wave(50)
    b = make(params, bundled_db, radiation)
    for ti, zi in zip(t, z):
        msg = cv.elevation_message(int(ti), float(zi), "world")
        msg.point.x, msg.point.y = 0.5, -2.0
        assert b.decode_elevation(serialize(msg)) == (int(ti), float(zi), "world", 0.5, -2.0)
    # bytes that are not a PointStamped are refused and counted, the state untouched
    before = b.stream.stats.accepted
    assert feed(b, b"\x00\x01\x00\x00\x07", predictions=False) == []
    assert b.stream.stats.rejected["undecodable"] == 1 and b.stream.stats.accepted == before
    assert "PointStamped" in b.stream.stats.last_detail
    # the decode reads rclpy's bytes for every frame_id length (the point's alignment after it), and
    # refuses any cut short of the point
    from rclpy.serialization import serialize_message
    for frame in ("", "w", "wor", "world", "sea_sensor_7", "vågbøye"):
        msg = cv.elevation_message(123 * NS + 456, -1.25, frame)
        msg.point.x, msg.point.y = 0.5, 2.0
        data = serialize_message(msg)
        assert cv.elevation_of_cdr(data) == (123 * NS + 456, -1.25, frame)
        for cut in (3, 12, 16, len(data) - 1):
            with pytest.raises(ValueError, match="PointStamped"):
                cv.elevation_of_cdr(data[:cut])
    with pytest.raises(ValueError, match="little-endian"):
        cv.elevation_of_cdr(b"\x01\x00\x00\x00" + serialize_message(cv.elevation_message(0, 1.0))[4:])


def test_a_recorded_parameter_event_gives_back_the_changes_of_this_node_only():
    from rclpy.serialization import deserialize_message

    from floating_body_node.bag import cdr
    from floating_body_node.bag.reader import message_class
    from floating_body_node.node.pipeline import PARAMETER_EVENT_TYPE, parameter_changes, parameter_event

    changes = {"wire_length": 30.0, "extra_damping": [0.0] * 3 + [1e8] + [0.0] * 4, "heading_deg": 120.0}
    event = parameter_event(changes, 5 * NS, "/vessel_a/floating_body")
    back = deserialize_message(cdr.serialize(event), message_class(PARAMETER_EVENT_TYPE))   # as a bag holds it
    assert parameter_changes(back, "floating_body") == changes
    assert parameter_changes(parameter_event(changes, 0, "/other_node"), "floating_body") == {}


def _flat(value) -> list:
    """List a message's fields, depth first: numbers as floats, text that reads as a number as its float."""
    if hasattr(value, "get_fields_and_field_types"):
        return [x for name in value.get_fields_and_field_types() for x in _flat(getattr(value, name))]
    if isinstance(value, str):
        try:
            return [float(value)]
        except ValueError:
            return [value]
    if isinstance(value, (bytes, bytearray)):
        return [bytes(value)]
    if isinstance(value, (int, float, np.floating, np.integer)):
        return [float(value)]
    return [x for item in value for x in _flat(item)]


def _same(a: list, b: list) -> bool:
    """
    Check equality to round-off of the direct forecast.

    Equal to round-off: the direct forecast's weights are large (it predicts through the record's directions
    of small variance), so a block's matrix products round its forecasts apart by up to ~1e-10.
    """
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if isinstance(x, float) and isinstance(y, float):
            if not (x == y or (math.isnan(x) and math.isnan(y)) or abs(x - y) <= 1e-9 * max(abs(x), abs(y), 1e-3)):
                return False
        elif x != y:
            return False
    return True


def test_a_block_of_samples_gives_what_the_samples_one_at_a_time_give(params, bundled_db, radiation):
    """
    Check that on_samples equals on_sample and take_prediction per sample.

    on_samples (the replay's route) = on_sample + take_prediction per sample (the node's), to round-off:
    the messages of each sample, with refused samples, a bridged hole and a gap that re-initialises on
    the way and a wave radar's forecast at the end; the statuses asked for are those after that sample;
    a keep() that refuses leaves a
    sample's messages out, a trajectories() that refuses leaves the lift window alone.
    """
    t, z = wave(2300)
    t = t.copy()
    t[1100:] += 60 * NS                                                  # a gap: re-initialise
    t[400:] += NS // 2                                                   # a hole of 0.6 s: bridged
    z = z.copy()
    z[[100, 700, 1300]] = [math.nan, 50.0, math.inf]                     # refused
    samples = [(int(ti), float(zi), "", int(ti) + 3_000_000) for ti, zi in zip(t, z)]
    one = make(params, bundled_db, radiation, ar_window=120.0)
    blk = make(params, bundled_db, radiation, ar_window=120.0)
    ask = set(range(5, 2300, 37)) | {100, 1099, 1100}
    expected, statuses = [], {}
    # a wave radar's forecast, 30 s ahead of sample 2150 (after the re-initialised AR is fitted again)
    radar = cv.forecast_message(int(t[2150]), [k * NS // 10 for k in range(1, 301)],
                                [float(v) for v in 0.8 * np.sin(0.6 * np.arange(1, 301) / 10)])
    for i, s in enumerate(samples):
        if i == 2150:
            one.on_forecast(radar)
        expected.append(one.on_sample(*s) + one.take_prediction())
        if i % 3:
            one.prepare_next()                     # as the node: the next nowcast summed ahead (mostly)
        if i in ask:
            statuses[i] = [(st.name, st.level[0], st.message, {kv.key: kv.value for kv in st.values})
                           for st in one.statuses(s[3], timings=False)]
    asked = iter(sorted(ask))
    pending = {"next": next(asked)}
    arrivals = {s[3]: i for i, s in enumerate(samples)}

    def due(arrival):
        i = arrivals[arrival]
        if i == pending["next"]:
            pending["next"] = next(asked, None)
            return True
        return False

    got = []
    for lo, hi in ((0, 1), (1, 333), (333, 1050), (1050, 2150), (2150, 2300)):
        if lo == 2150:
            blk.on_forecast(radar)                 # a replay cuts its block where a forecast comes
        got += list(blk.on_samples(samples[lo:hi], statuses_due=due))
    assert len(got) == len(expected)
    n_predictions = n_refused = 0
    for i, (out, ref) in enumerate(zip(got, expected)):
        assert [topic for topic, _ in out.messages] == [topic for topic, _ in ref], i
        n_refused += not ref
        for (topic, a), (_, b) in zip(out.messages, ref):
            assert _same(_flat(as_message(topic, a)), _flat(as_message(topic, b))), (i, topic)
            n_predictions += topic == "prediction"
        if i in ask:
            mine = [(name, level, message, {k: cv._value_text(v) for k, v in values.items()})
                    for name, level, message, values in out.statuses]
            assert mine == statuses[i], i
        else:
            assert out.statuses is None
    assert blk.reinitialisations == one.reinitialisations == 1
    assert n_refused >= 3 and n_predictions > 50 and blk.predictor.ready and blk.forecasts_received == 1
    assert blk.stream.stats.bridged == one.stream.stats.bridged >= 1
    # what the caller will not keep is not built
    again = make(params, bundled_db, radiation, ar_window=120.0)
    out = list(again.on_samples(samples[:1100], keep=lambda topic, stamp: topic in ("motions/confirmed", "payload"),
                                trajectories=lambda stamp: False))
    topics = {topic for o in out for topic, _ in o.messages}
    assert topics == {"motions/confirmed", "payload", "lift_window"}


def test_a_sample_builds_only_the_messages_that_have_a_taker(params, bundled_db, radiation):
    """
    Check the messages of ``on_sample(wanted=...)``.

    ``on_sample(wanted=...)`` (the node asks its subscribers and its bag): the messages wanted, as without
    it (the same bytes, or to round-off where ``prepare_next(wanted)`` summed fewer outputs ahead).
    """
    from floating_body_node.node.recorder import STAMP_OFFSETS, message_stamp_ns

    t, z = wave(1200, rate_hz=20.0)                 # a sample per step: the nowcast can be summed ahead
    # (the scene on, at a viewer's 5 Hz: it is asked about too)
    full = make(params, bundled_db, radiation, ar_window=120.0, ar_order=1, horizon=10.0, scene_rate=5.0)
    gated = make(params, bundled_db, radiation, ar_window=120.0, ar_order=1, horizon=10.0, scene_rate=5.0)
    asked: list[tuple[str, int]] = []

    def wanted(topic, stamp_ns):
        asked.append((topic, stamp_ns))
        # subscribers to motions, payload and payload/confirmed, and a bag that keeps one sample in 20 of all
        return topic in subscribed or (stamp_ns // (NS // 10)) % 20 == 0

    subscribed = ("motions", "payload", "payload/confirmed")
    fallbacks = []                                   # the nowcasts not summed ahead
    nowcast = gated.predictor.nowcast
    gated.predictor.nowcast = lambda *a, **k: fallbacks.append(1) or nowcast(*a, **k)

    n_confirmed = n_cells = 0
    none_after: list[bool] = []
    for i, (ti, zi) in enumerate(zip(t, z)):
        if i == 811:
            subscribed += ("loads",)                 # a subscriber comes after the sum ahead was made
        early: list[str] = []
        ref = full.on_sample(int(ti), float(zi), "")
        got = gated.on_sample(int(ti), float(zi), "", early=lambda topic, msg: early.append(topic), wanted=wanted)
        if i % 2:
            full.prepare_next()                     # the route with the nowcast summed ahead, some of the time
        gated.prepare_next(wanted)                  # here of the outputs of the next step's topics only
        none_after.append(gated.ahead.pending is None)  # the predictor could not sum the next one ahead
        keep = [(topic, m) for topic, m in ref
                if topic in subscribed
                or (message_stamp_ns(m, -1, STAMP_OFFSETS.get(OUTPUT_TOPICS[topic], 0)) // (NS // 10)) % 20 == 0]
        assert [topic for topic, _ in got] == [topic for topic, _ in keep], i
        for (topic, a), (_, b) in zip(got, keep):
            if a != b:                              # the sum ahead of fewer outputs: equal to round-off
                fa, fb = _flat(as_message(topic, a)), _flat(as_message(topic, b))
                assert [type(v) for v in fa] == [type(v) for v in fb], (i, topic)
                assert all(x == y if not isinstance(x, float) else abs(x - y) <= 1e-12 * max(1.0, abs(y))
                           for x, y in zip(fa, fb)), (i, topic)
        assert early == ["motions"], i
        n_confirmed += any(topic == "payload/confirmed" for topic, _ in got)
        n_cells += any(topic == "crane_tip_wrench" for topic, _ in got)
    # every topic was asked about, and each kind of sample came: a cell, a confirmed step, neither
    assert {topic for topic, _ in asked} == set(gated.now_topics) | {"motions/confirmed", "loads/confirmed",
                                                                     "payload/confirmed", "scene"}
    assert n_cells == np.sum((t // (NS // 10)) % 20 == 0) > 50 and n_confirmed > 500
    # every sample took the sum made ahead (of the outputs of the topics wanted at its stamp: motions and
    # payload, all of them at the bag's cells) where the predictor could make one: not at the first, nor
    # where a refit was due or the confirmed step was still before the first sample; with the AR model
    # and before it
    # and sample 811, for loads: summed ahead without it, its nowcast came after the motions were out
    assert not none_after[810] and any(topic == "loads" for topic, _ in got)
    assert len(fallbacks) == 2 + sum(none_after[:-1]) < len(t) - 500 and gated.predictor.refit_count >= 1
