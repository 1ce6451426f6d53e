"""
``floating-body plot``: the skill computation on known answers, the decoders, the command on a small bag.

The operator's figure is checked against the bags read with the independent ``rosbags`` reader.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from floating_body_node.analysis.prediction_skill import PredictionSet, Series, at_horizon, skill_by_horizon
from floating_body_node.bag.cdr_read import (read_diagnostic_array, read_joint_state, read_joint_trajectory,
                                             read_point_stamped)
from floating_body_node.bag.writer import BagWriter
from floating_body_node.cli import main
from floating_body_node.node import conversions as cv
from floating_body_node.node.pipeline import INPUT_TOPICS, OUTPUT_TOPICS, SECTIONAL_TOPICS

ROOT = Path(__file__).resolve().parent.parent
NS = 1_000_000_000
MODES = ("surge", "sway", "heave", "roll", "pitch", "yaw", "pendulum_alpha", "pendulum_gamma")
LOADS = cv.LOAD_OUTPUTS + cv.PAYLOAD_OUTPUTS
OFFSETS = np.round(np.arange(201) * 0.1, 10)                 # 0 to 20 s every 0.1 s
PERIOD = 8.0


def signal(t_s, j):
    """Zero-mean test signals, one per output j: whole periods of 8 s on any 0.5 s grid of 80 s."""
    return (0.01 + 0.002 * j) * np.cos(2 * np.pi * t_s / PERIOD + 0.3 * j)


def truth_series(n_s=100.0, dt=0.05):
    t_ns = np.arange(int(round(n_s / dt)) + 1, dtype=np.int64) * int(dt * NS)
    return t_ns, t_ns / NS


# ---------------------------------------------------------------------------------- skill on known answers
def make_prediction(mean_of, std_value, n_pred=160):
    stamps = np.arange(n_pred, dtype=np.int64) * (NS // 2)   # 0 .. 79.5 s: 10 whole periods
    target = stamps[:, None] / NS + OFFSETS[None, :]
    return PredictionSet(stamps, OFFSETS.copy(), mean_of(target), np.full(target.shape, std_value))


def test_perfect_prediction_has_skill_1_and_full_coverage():
    t_ns, t_s = truth_series()
    truth = Series(t_ns, signal(t_s, 0))
    sk = skill_by_horizon(make_prediction(lambda t: signal(t, 0), 1e-6), truth)
    assert np.all(sk.count == 160)
    assert np.max(np.abs(sk.skill - 1.0)) < 1e-9
    assert np.all(sk.coverage == 1.0)


def test_the_truth_is_taken_only_at_its_own_stamps():
    """
    Check that horizons between the truth's stamps have no pairs.

    A truth kept every 0.5 s (a bag's confirmed response): horizons whose targets fall between its stamps
    have no pairs, not pairs with a line drawn between two samples of the response.
    """
    t_ns, t_s = truth_series(dt=0.5)
    truth = Series(t_ns, signal(t_s, 0))
    sk = skill_by_horizon(make_prediction(lambda t: signal(t, 0), 1e-6), truth)
    on_grid = np.abs(OFFSETS * 2 - np.round(OFFSETS * 2)) < 1e-9
    assert np.all(sk.count[on_grid] == 160) and np.all(sk.count[~on_grid] == 0)
    assert np.max(np.abs(sk.skill[on_grid] - 1.0)) < 1e-9 and np.all(np.isnan(sk.skill[~on_grid]))
    assert np.all(sk.coverage[on_grid] == 1.0)


def test_zero_prediction_has_skill_0():
    t_ns, t_s = truth_series()
    truth = Series(t_ns, signal(t_s, 0))
    sk = skill_by_horizon(make_prediction(np.zeros_like, 1e-4), truth)
    assert np.max(np.abs(sk.skill)) < 1e-9                # RMSE of 0 = std of a zero-mean truth
    assert np.all(sk.coverage < 0.2)                      # a 0.2 mm band around 0 misses a 1 cm motion


def test_biased_prediction_skill_and_coverage_follow_the_band():
    t_ns, t_s = truth_series()
    x = signal(t_s, 0)
    truth = Series(t_ns, x)
    bias = 0.002
    std_truth = 0.01 / math.sqrt(2)
    wide = skill_by_horizon(make_prediction(lambda t: signal(t, 0) + bias, 0.6 * bias), truth)
    narrow = skill_by_horizon(make_prediction(lambda t: signal(t, 0) + bias, 0.4 * bias), truth)
    assert wide.skill == pytest.approx(np.full(201, 1 - bias / std_truth), rel=1e-6)
    assert np.all(wide.coverage == 1.0) and np.all(narrow.coverage == 0.0)
    # predictions without bands count for the skill, not for the coverage; a window leaves the rest out
    p = make_prediction(lambda t: signal(t, 0) + bias, 0.6 * bias)
    p.std[:80] = np.nan
    half = skill_by_horizon(p, truth)
    assert np.all(half.count == 160) and np.all(half.coverage == 1.0)
    late = skill_by_horizon(p, truth, t_min_ns=40 * NS)
    assert np.all(late.count == 80)


def test_predictions_put_at_their_target_time():
    p = make_prediction(lambda t: t, 0.0)                 # the "prediction" is its own target time
    mean, _ = at_horizon(p, 5.0)
    assert np.array_equal(mean.t_ns, p.stamps_ns + 5 * NS)
    assert np.allclose(mean.values, mean.t_ns / NS)


# ---------------------------------------------------------------------------------- the fast decoders
def test_decoders_agree_with_rclpy():
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from floating_body_node.bag.cdr import serialize

    rng = np.random.default_rng(1)
    pos, vel, acc = rng.normal(size=(3, 201, 8))
    data = cv.trajectory_cdr(123 * NS + 5, "vessel", MODES, OFFSETS, pos, vel, acc)
    ours = read_joint_trajectory(data)
    ref = deserialize_message(data, JointTrajectory)
    assert ours.stamp_ns == 123 * NS + 5 and ours.frame_id == ref.header.frame_id
    assert ours.joint_names == tuple(ref.joint_names)
    assert np.array_equal(ours.positions, np.array([p.positions for p in ref.points]))
    assert np.array_equal(ours.accelerations, np.array([p.accelerations for p in ref.points]))
    assert np.array_equal(ours.time_from_start_ns,
                          [p.time_from_start.sec * NS + p.time_from_start.nanosec for p in ref.points])
    only_pos = read_joint_trajectory(cv.trajectory_cdr(0, "b", LOADS, OFFSETS, pos[:, :1].repeat(9, 1)))
    assert only_pos.positions.shape == (201, 9) and only_pos.velocities.shape == (201, 0)
    msg = cv.joint_state(7 * NS, "vessel", cv.LOAD_OUTPUTS, effort=np.array([1.0, 2.0, 3.0, 4.0]))
    js = read_joint_state(serialize(msg))
    ref_js = deserialize_message(serialize(msg), JointState)
    assert js.name == tuple(ref_js.name) and np.array_equal(js.effort, ref_js.effort) and js.position.size == 0
    stamp, frame, _, _, z = read_point_stamped(serialize(cv.elevation_message(9 * NS + 1, -0.25, "world")))
    assert (stamp, frame, z) == (9 * NS + 1, "world", -0.25)
    from diagnostic_msgs.msg import DiagnosticArray
    statuses = [("floating_body: lift window", 0, "lift window in 3.8 s for 6.2 s",
                 {"found": True, "start_s": 3.8, "end_s": 10.0, "open_ended": False}),
                ("floating_body: simulator", 1, "", {}), ("é", 2, "ünïcode", {"payload_mass_kg": 400000.0})]
    data = cv.diagnostic_array_cdr(11 * NS + 3, statuses)
    ours = read_diagnostic_array(data)
    ref = deserialize_message(data, DiagnosticArray)
    assert ours.stamp_ns == 11 * NS + 3 and ours.frame_id == ref.header.frame_id
    assert [(st.level, st.name, st.message, st.hardware_id, st.values) for st in ours.status] == \
        [(st.level[0], st.name, st.message, st.hardware_id, {kv.key: kv.value for kv in st.values})
         for st in ref.status]
    assert ours.status[0].values == {"found": "True", "start_s": "3.8", "end_s": "10", "open_ended": "False"}


# ---------------------------------------------------------------------------------- the command
SECTIONS = ("vertical_bending_moment@x=0", "horizontal_bending_moment@x=0", "torsional_moment@x=0",
            "vertical_bending_moment@x=25")


def write_synthetic_bag(path, perfect=True, sections=False, payload=True, predictions_from_s=0.0):
    """
    Write a small node-layout bag.

    A small node-layout bag: truth = zero-mean cosines, predictions perfect (or zero), bands 1e-6;
    ``sections``: with the sectional-load topics of a flexible hull (moments of 1e7 N m); ``payload``
    False: no payload outputs (``/payload``, and ``/prediction/loads`` without the wire angles); the
    predictions from ``predictions_from_s`` [s] on.
    """
    names = LOADS if payload else cv.LOAD_OUTPUTS
    t_ns, t_s = truth_series()
    topics = {"/wave_elevation": INPUT_TOPICS["wave_elevation"], **{"/" + k: v for k, v in OUTPUT_TOPICS.items()}}
    if sections:
        topics.update({"/" + k: v for k, v in SECTIONAL_TOPICS.items()})
    with BagWriter(path, flush_interval_s=0.0) as bag:
        for name, type_name in topics.items():
            bag.add_topic(name, type_name)
        for k, (tn, ts) in enumerate(zip(t_ns, t_s)):
            if k % 2 == 0:
                bag.write_message("/wave_elevation",
                                  cv.elevation_message(int(tn), 0.5 * math.cos(2 * np.pi * ts / PERIOD)), tn)
            modes = np.array([signal(ts, j) for j in range(8)])
            loads = np.array([signal(ts, 8 + j) for j in range(9)]) + np.r_[3.9e6, 0, 0, 0, 0, 0, 0, 0, 0]
            for topic in ("/motions", "/motions/confirmed"):
                bag.write_message(topic, cv.joint_state(int(tn), "vessel", MODES, modes, 0 * modes), tn)
            for topic in ("/loads", "/loads/confirmed"):
                bag.write_message(topic, cv.joint_state(int(tn), "vessel", cv.LOAD_OUTPUTS, effort=loads[:4]), tn)
            for topic in ("/payload", "/payload/confirmed") if payload else ():
                bag.write_message(topic, cv.joint_state(int(tn), "world", cv.PAYLOAD_OUTPUTS, position=loads[4:]), tn)
            if sections:
                sec = 1e9 * np.array([signal(ts, j) for j in range(4)])
                for topic in ("/sectional_loads", "/sectional_loads/confirmed"):
                    bag.write_message(topic, cv.joint_state(int(tn), "vessel", SECTIONS, effort=sec), tn)
            if k % 10 == 0 and predictions_from_s <= ts < 80.0:
                target = ts + OFFSETS
                m = np.array([signal(target, j) for j in range(8)]).T
                lo = np.array([signal(target, 8 + j) for j in range(9)]).T + np.r_[3.9e6, np.zeros(8)]
                if not perfect:
                    m, lo = 0 * m, 0 * lo
                lo = lo[:, :len(names)]
                bag.write("/prediction", cv.trajectory_cdr(int(tn), "vessel", MODES, OFFSETS, m, m, m), tn)
                bag.write("/prediction/std", cv.trajectory_cdr(int(tn), "vessel", MODES, OFFSETS, 1e-6 + 0 * m), tn)
                bag.write("/prediction/loads", cv.trajectory_cdr(int(tn), "vessel", names, OFFSETS, lo), tn)
                bag.write("/prediction/loads_std", cv.trajectory_cdr(int(tn), "vessel", names, OFFSETS,
                                                                     1e-6 + 0 * lo), tn)
                if sections:
                    se = 1e9 * np.array([signal(target, j) for j in range(4)]).T
                    bag.write("/prediction/sectional_loads", cv.trajectory_cdr(int(tn), "vessel", SECTIONS,
                                                                               OFFSETS, se), tn)
                    bag.write("/prediction/sectional_loads_std", cv.trajectory_cdr(int(tn), "vessel", SECTIONS,
                                                                                   OFFSETS, 1e-6 + 0 * se), tn)


def read_summary(path):
    with open(path, newline="") as fh:
        return {row["quantity"]: row for row in csv.DictReader(fh)}


def test_plot_command_writes_figures_and_table(tmp_path, capsys):
    bag = tmp_path / "replay"
    write_synthetic_bag(bag)
    out = tmp_path / "figures"
    assert main(["plot", str(bag), "--output", str(out), "--window", "10,60"]) == 0
    printed = capsys.readouterr().out
    for name in ("time_series.png", "spectra.png", "skill.png", "operator.png", "summary.csv"):
        assert (out / name).stat().st_size > 1000 if name.endswith(".png") else (out / name).exists()
        assert str(out / name) in printed
    for name in ("time_series.png", "spectra.png", "skill.png", "operator.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = read_summary(out / "summary.csv")
    assert {"sway", "roll", "pendulum_alpha", "pendulum_gamma", "wire_tension"} <= set(rows)
    for q, row in rows.items():
        for h in ("0", "5", "10", "20"):
            assert float(row[f"skill_{h}s"]) == pytest.approx(1.0, abs=1e-6), (q, h)
            assert float(row[f"coverage_{h}s_pct"]) == 100.0, (q, h)
    # std and max of the truth, in the displayed units (roll output j = 3: 0.016 rad amplitude, in degrees)
    assert float(rows["roll"]["std"]) == pytest.approx(math.degrees(0.016) / math.sqrt(2), rel=1e-3)
    assert float(rows["roll"]["max"]) == pytest.approx(math.degrees(0.016), rel=1e-3)
    assert rows["wire_tension"]["unit"] == "kN" and float(rows["wire_tension"]["mean"]) == pytest.approx(3900, rel=1e-6)
    assert "skill 10s" in printed and "wire_tension" in printed


def test_plot_shows_and_tabulates_the_sectional_loads_of_a_flexible_hull(tmp_path):
    bag = tmp_path / "elastic"
    write_synthetic_bag(bag, sections=True)
    out = tmp_path / "figures"
    assert main(["plot", str(bag), "--output", str(out), "--window", "10,60"]) == 0
    rows = read_summary(out / "summary.csv")
    assert set(SECTIONS) <= set(rows)
    row = rows["vertical_bending_moment@x=0"]
    assert row["unit"] == "MN m" and float(row["max"]) == pytest.approx(10.0, rel=1e-3)
    assert float(row["skill_10s"]) == pytest.approx(1.0, abs=1e-6)
    from floating_body_node.tools.plot import load_replay_bag
    data = load_replay_bag(bag)
    shown = [q.name for q in data.midship_section_quantities(("torsional_moment", "vertical_bending_moment",
                                                              "horizontal_bending_moment"))]
    assert shown == ["vertical_bending_moment@x=0", "horizontal_bending_moment@x=0", "torsional_moment@x=0"]


def test_plot_of_a_zero_prediction_reports_no_skill(tmp_path):
    bag = tmp_path / "zero"
    write_synthetic_bag(bag, perfect=False)
    assert main(["plot", str(bag), "--output", str(tmp_path / "f")]) == 0
    rows = read_summary(tmp_path / "f" / "summary.csv")
    assert float(rows["roll"]["skill_5s"]) == pytest.approx(0.0, abs=1e-6)
    assert float(rows["roll"]["coverage_5s_pct"]) < 20.0


def test_plot_errors_are_one_line(tmp_path, capsys):
    assert main(["waves", "--output", str(tmp_path / "w"), "--regular", "--amplitude", "1", "--omega", "1",
                 "--duration", "10"]) == 0
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "w"), "--output", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("floating-body plot: error:") and "/motions/confirmed" in err and err.count("\n") == 1
    assert main(["plot", str(tmp_path / "w"), "--output", str(tmp_path / "f"), "--window", "5"]) == 2
    assert "START,END" in capsys.readouterr().err


# ---------------------------------------------------------------------------------- the operator's figure
BEAM = ROOT / "bags" / "replay" / "jonswap_beam"
LIFT_LIMIT_DEG = 2.0      # a calm sea (Hs 0.3 m) and a 2 deg wire-angle limit: the window opens and closes


def read_rosbags(path, topics):
    """Return topic -> [message], deserialized by the independent ``rosbags`` reader."""
    from rosbags.highlevel import AnyReader

    out = {t: [] for t in topics}
    with AnyReader([Path(path)]) as reader:
        connections = [c for c in reader.connections if c.topic in topics]
        for c, _, raw in reader.messages(connections=connections):
            out[c.topic].append(reader.deserialize(raw, c.msgtype))
    return out


def stamp_of(msg):
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


def recorded_windows(path):
    """Return stamp [ns] -> the /lift_window key-values, read with rosbags."""
    return {stamp_of(m): {kv.key: kv.value for kv in m.status[0].values}
            for m in read_rosbags(path, ["/lift_window"])["/lift_window"]}


@pytest.fixture(scope="module")
def beam():
    """Return the bundled jonswap_beam replay, read by the plot's loader."""
    from floating_body_node.tools.plot import load_replay_bag
    return load_replay_bag(BEAM)


@pytest.fixture(scope="module")
def lift_replay(tmp_path_factory):
    """
    Replay 200 s of a calm sea with a 2 deg wire-angle limit, keeping every 5th second's prediction.

    The replay runs with the bundled parameters and ``--set`` the limit; the file returned holds the limit only
    (what ``plot --params`` needs: the bag does not record it).
    """
    root = tmp_path_factory.mktemp("lift")
    assert main(["waves", "--output", str(root / "waves"), "--jonswap", "--hs", "0.3", "--tp", "9", "--seed", "3",
                 "--duration", "200"]) == 0
    params = root / "lift.yaml"
    params.write_text(f"floating_body:\n  ros__parameters:\n    lift_max_wire_angle_deg: {LIFT_LIMIT_DEG}\n")
    assert main(["replay", str(root / "waves"), "--output", str(root / "replay"), "--no-progress",
                 "--set", f"lift_max_wire_angle_deg={LIFT_LIMIT_DEG}", "--set", "record_prediction_period=5",
                 "--set", "prediction_process=false"]) == 0
    return root / "replay", params


def test_operator_figure_of_a_bundled_replay_takes_the_prediction_at_or_before_the_instant(beam, tmp_path):
    from floating_body_node.tools.plot import default_at, default_window, make_plots, operator_outlook

    result = make_plots(BEAM, tmp_path, at_s=250.0)
    png = tmp_path / "operator.png"
    assert png in result.figures and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 50_000
    o = result.outlook
    # the bag keeps one prediction per 60 s: the one at or before 250 s is that of 240 s
    assert (o.stamp_ns - beam.start_ns, o.asked_ns - beam.start_ns) == (240 * NS, 250 * NS)
    assert operator_outlook(beam, 300.0)[0].stamp_ns - beam.start_ns == 300 * NS          # "at" included
    assert operator_outlook(beam, 299.9)[0].stamp_ns - beam.start_ns == 240 * NS
    # by default: the middle of the default window (the first band at 120 s, then 60 s on: 180 to 300 s)
    assert default_window(beam) == (180.0, 300.0) and default_at(beam, (180.0, 300.0)) == 240.0
    # the lift limits are the package defaults (the bag does not record them); m g from the bag's payload mass
    assert o.lift.wire_angle == pytest.approx(math.radians(1.0)) and o.lift.dynamic_tension == 200e3
    assert o.static_tension == pytest.approx(400e3 * 9.81)
    assert any("package defaults" in n for n in result.notes)


def test_operator_truth_points_are_the_bags_confirmed_stamps_inside_the_horizon(beam):
    from floating_body_node.tools.plot import operator_outlook

    o, _ = operator_outlook(beam, 250.0)
    msgs = read_rosbags(BEAM, ["/payload/confirmed", "/loads/confirmed"])
    end = o.stamp_ns + 20 * NS
    for name, topic, values in (("wire_angle_x", "/payload/confirmed", "position"),
                                ("wire_angle_y", "/payload/confirmed", "position"),
                                ("wire_tension", "/loads/confirmed", "effort")):
        inside = [m for m in msgs[topic] if o.stamp_ns <= stamp_of(m) <= end]
        expected_t = np.array([stamp_of(m) for m in inside])
        expected_v = np.array([getattr(m, values)[list(m.name).index(name)] for m in inside])
        assert np.array_equal(o.truth[name].t_ns, expected_t), name
        assert np.array_equal(o.truth[name].values, expected_v), name
    # kept every 0.5 s: 41 points over the 20 s, none on the prediction's 0.2 s grid between them
    t = o.truth["wire_angle_x"].t_ns - o.stamp_ns
    assert len(t) == 41 and np.all(t % (NS // 2) == 0)
    assert np.array_equal(o.truth_holds_t_ns, o.truth["wire_angle_x"].t_ns)
    # whether the limits held: checked here by hand from the values
    x, y, tension = (o.truth[n].values for n in ("wire_angle_x", "wire_angle_y", "wire_tension"))
    by_hand = (np.abs(x) <= o.lift.wire_angle) & (np.abs(y) <= o.lift.wire_angle) & \
        (np.abs(tension - o.static_tension) <= o.lift.dynamic_tension)
    assert np.array_equal(o.truth_holds, by_hand) and 0 < by_hand.sum() < len(by_hand)


def test_operator_window_is_the_nodes_recorded_lift_window(lift_replay):
    from floating_body_node.node.parameters import load_parameter_file
    from floating_body_node.tools.plot import load_replay_bag, operator_outlook

    bag, params_file = lift_replay
    data = load_replay_bag(bag)
    params = load_parameter_file(params_file)
    recorded = recorded_windows(bag)
    stamps = data.predictions["wire_angle_x"].stamps_ns
    found = 0
    compared = 0
    for stamp in stamps:
        o, notes = operator_outlook(data, (stamp - data.start_ns) / NS, params, str(params_file))
        node = recorded[stamp]
        assert o.stamp_ns == stamp and o.window_source == "/lift_window"
        assert o.lift.wire_angle == pytest.approx(math.radians(LIFT_LIMIT_DEG))
        assert o.window.found == (node["found"] == "True")
        if not o.bands_ready:
            continue
        compared += 1
        # the window the limits give (lift_probability, the node's min-duration rule) is the node's, to a step
        assert o.computed_window.found == o.window.found, stamp
        if o.window.found:
            found += 1
            for key, ours in (("start_s", o.computed_window.start_s), ("end_s", o.computed_window.end_s)):
                assert abs(ours - float(node[key])) <= 0.2 + 1e-9, (stamp, key)
            assert o.window.duration_s == pytest.approx(float(node["end_s"]) - float(node["start_s"]))
            # inside the shaded window every point holds with the required confidence
            inside = (o.offsets_s >= o.window.start_s - 1e-9) & (o.offsets_s <= o.window.end_s + 1e-9)
            assert np.all(o.holds[inside])
        assert not any("differs" in n for n in notes), notes
    assert compared >= 15 and 3 <= found <= compared - 3       # windows that open and predictions without one


def test_plot_command_draws_the_operator_figure_with_the_lift_window(lift_replay, tmp_path, capsys):
    bag, params_file = lift_replay
    recorded = recorded_windows(bag)
    from floating_body_node.tools.plot import load_replay_bag
    data = load_replay_bag(bag)
    stamps = [s for s in data.predictions["wire_angle_x"].stamps_ns if recorded[s]["found"] == "True"
              and float(recorded[s]["start_s"]) > 0]
    stamp = stamps[0]
    at = (stamp - data.start_ns) / NS + 2.0         # 2 s after it, before the next prediction (5 s on)
    out = tmp_path / "f"
    assert main(["plot", str(bag), "--output", str(out), "--at", f"{at:g}", "--params", str(params_file)]) == 0
    printed = capsys.readouterr().out
    node = recorded[stamp]
    start, end = float(node["start_s"]), float(node["end_s"])
    assert (f"operator.png: the prediction issued at {(stamp - data.start_ns) / NS:g} s (--at {at:g}): "
            f"lift window opens in {start:.1f} s, for {end - start:.1f} s") in printed
    assert f"lift limits from {params_file}" in printed and "m g = 3924.0 kN" in printed
    assert str(out / "operator.png") in printed and (out / "operator.png").stat().st_size > 50_000


def test_operator_instant_outside_the_predictions_is_one_error_line(tmp_path, capsys):
    bag = tmp_path / "late"
    write_synthetic_bag(bag, predictions_from_s=10.0)      # the truth from 0 s, the predictions from 10 s
    for at, where in (("5", "before the first prediction"), ("-1", "outside the bag"),
                      ("100.5", "outside the bag"), ("nan", "outside the bag")):
        assert main(["plot", str(bag), "--output", str(tmp_path / "f"), "--at", at]) == 2
        err = capsys.readouterr().err
        assert err.startswith("floating-body plot: error: --at") and err.count("\n") == 1, err
        assert where in err and "give 10 to 100.0 s from the start of the bag" in err, err
    from floating_body_node.tools.plot import load_replay_bag, operator_outlook
    data = load_replay_bag(bag)
    for at, made in ((10.0, 10.0), (100.0, 79.5)):            # the bounds are valid: the first, the last instant
        assert operator_outlook(data, at)[0].stamp_ns - data.start_ns == made * NS


def test_a_bag_without_payload_skips_the_operator_figure_only(tmp_path, capsys):
    bag = tmp_path / "no_crane"
    write_synthetic_bag(bag, payload=False)
    out = tmp_path / "f"
    assert main(["plot", str(bag), "--output", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "operator.png skipped" in printed and "wire_angle_x" in printed
    assert not (out / "operator.png").exists()
    for name in ("time_series.png", "spectra.png", "skill.png", "summary.csv"):
        assert (out / name).exists() and str(out / name) in printed
