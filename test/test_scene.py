"""
The operator's scene (``scene``, a MarkerArray) and the Foxglove and RViz configurations that show it.

The geometry is checked against positions worked out by hand from the case file, the predicted path
against the prediction's own payload trajectory, the bytes against the exact serializer and rclpy.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from visualization_msgs.msg import Marker, MarkerArray

from conftest import ROOT
from floating_body_node.core.scene import (BAND_POINTS, FREEBOARD_OF_DRAFT, PayloadPath, SceneGeometry,
                                           rigid_points, scene_markers)
from floating_body_node.node import conversions as cv
from floating_body_node.node.parameters import load_parameter_file
from floating_body_node.node.pipeline import OUTPUT_TOPICS, SECTIONAL_TOPICS, VesselPipeline

NS = 1_000_000_000
PARAMS = ROOT / "config" / "params.yaml"
#: The crane barge's modes (the mode order of core/conventions.py)
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw", "pendulum_alpha", "pendulum_gamma")
LAYOUT = ROOT / "config" / "foxglove_layout.json"
RVIZ = ROOT / "config" / "floating_body.rviz"


@pytest.fixture(scope="module")
def params():
    # the default rate (parameters.py), said here so that the tests do not depend on the file
    return dict(load_parameter_file(PARAMS), scene_rate=5.0)


def pipeline(params, bundled_db, radiation, **overrides) -> VesselPipeline:
    return VesselPipeline(dict(params, **overrides), database=bundled_db, radiation=radiation)


def feed(pipe, t_ns, z, wanted=None) -> list[tuple[str, object]]:
    """Every sample through the live route (on_sample, prediction, prepare_next), as the node does."""
    out = []
    for t, zk in zip(t_ns, z):
        out += pipe.on_sample(int(t), float(zk), wanted=wanted)
        out += pipe.take_prediction()
        pipe.prepare_next(wanted)
    return out


def sea(n: int, rate_hz: float = 10.0, t0_s: float = 100.0):
    t = (t0_s * NS + np.arange(n) * int(NS / rate_hz)).astype(np.int64)
    ts = t / NS
    z = 0.8 * np.cos(0.6 * ts) + 0.5 * np.cos(0.9 * ts + 1.0) + 0.2 * np.cos(1.3 * ts + 2.0)
    return t, z


def scenes(out) -> list[tuple[int, MarkerArray]]:
    found = []
    for topic, data in out:
        if topic == "scene":
            msg = deserialize_message(data, MarkerArray)
            stamp = msg.markers[0].header.stamp
            found.append((stamp.sec * NS + stamp.nanosec, msg))
    return found


def by_name(msg: MarkerArray) -> dict[tuple[str, int], Marker]:
    return {(m.ns, m.id): m for m in msg.markers}


def xyz(points) -> np.ndarray:
    return np.array([[p.x, p.y, p.z] for p in points])


def test_the_scene_at_rest_hangs_the_payload_a_wire_length_below_the_tip(params, bundled_db, radiation, case):
    """A calm sea: the hull, crane, wire and payload where the case file puts them (by hand)."""
    pipe = pipeline(params, bundled_db, radiation)
    t = (100 * NS + np.arange(5) * NS // 10).astype(np.int64)
    (stamp, msg), *_ = scenes(feed(pipe, t, np.zeros(len(t))))
    tip = np.array(case.payload.crane_tip)                       # (30, 12, 45) in config/crane_barge.yaml
    length = case.payload.wire_length                            # 25 m
    markers = by_name(msg)
    hull = markers[("hull", 0)]
    draft = case.hull.draft
    freeboard = FREEBOARD_OF_DRAFT * draft
    assert (hull.type, hull.action) == (Marker.CUBE, Marker.ADD)
    assert [hull.scale.x, hull.scale.y, hull.scale.z] == [case.hull.length, case.hull.beam, draft + freeboard]
    assert [hull.pose.position.x, hull.pose.position.y] == [0.0, 0.0]
    assert hull.pose.position.z == pytest.approx((freeboard - draft) / 2, abs=1e-12)
    assert hull.pose.orientation.w == pytest.approx(1.0)
    np.testing.assert_allclose(xyz(markers[("crane", 0)].points), [[tip[0], 0.0, freeboard], tip], atol=1e-9)
    wire = xyz(markers[("wire", 0)].points)
    np.testing.assert_allclose(wire, [tip, tip - [0.0, 0.0, length]], atol=1e-9)
    payload = markers[("payload", 0)].pose.position
    np.testing.assert_allclose([payload.x, payload.y, payload.z], [30.0, 12.0, 20.0], atol=1e-9)
    assert all(m.header.frame_id == params["earth_frame"] and m.header.stamp.sec == stamp // NS
               for m in msg.markers)
    assert all(m.lifetime.sec == 0 and m.lifetime.nanosec == 0 for m in msg.markers)


def test_rigid_points_move_as_worked_out_by_hand():
    """A roll r about G = (0, 0, 1) and a heave h move the tip (30, 12, 45) by (0, -44 r, 12 r + h)."""
    r, h = 0.01, 0.3
    moved = rigid_points([30.0, 12.0, 45.0], [0.0, 0.0, h, r, 0.0, 0.0], (0.0, 0.0, 1.0))
    np.testing.assert_allclose(moved, [30.0, 12.0 - 44.0 * r, 45.0 + 12.0 * r + h], rtol=0, atol=1e-12)
    # a pitch p about G: (x, y, z) - G = (30, 12, 44) moves by p j x d = (44 p, 0, -30 p)
    p = 0.02
    moved = rigid_points([30.0, 12.0, 45.0], [0.0, 0.0, 0.0, 0.0, p, 0.0], (0.0, 0.0, 1.0))
    np.testing.assert_allclose(moved, [30.0 + 44.0 * p, 12.0, 45.0 - 30.0 * p], rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def live(params, bundled_db, radiation):
    """Three minutes of sea through the live route: every message (bands from 125 s: a short forecast fit)."""
    pipe = pipeline(params, bundled_db, radiation, ar_window=240.0, ar_order=40, ar_refit_interval=30.0,
                    lift_max_wire_angle_deg=3.0, lift_max_dynamic_tension=1.0e6)
    t, z = sea(1800)
    return pipe, feed(pipe, t, z)


def test_the_predicted_path_is_the_prediction_of_the_payload(live, params):
    pipe, out = live
    predictions = {}
    for topic, data in out:
        if topic in ("prediction/loads", "prediction/loads_std", "lift_window"):
            msg = cv_message(topic, data)
            stamp = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
            predictions.setdefault(stamp, {})[topic] = msg
    stamps = sorted(predictions)
    assert len(stamps) >= 100                    # 2 Hz over 2 minutes
    checked = 0
    for stamp, msg in scenes(out):
        before = [s for s in stamps if s < stamp]
        markers = by_name(msg)
        if not before:
            assert ("payload_path", 0) not in markers      # none before the first prediction
            continue
        made = predictions[before[-1]]
        loads, std = made["prediction/loads"], made["prediction/loads_std"]
        cols = [list(loads.joint_names).index(n) for n in ("payload_x", "payload_y", "payload_z")]
        expected = np.array([[p.positions[c] for c in cols] for p in loads.points])
        np.testing.assert_array_equal(xyz(markers[("payload_path", 0)].points), expected)
        sigma = np.array([[p.positions[c] for c in cols] for p in std.points])
        band = [markers[("payload_band", k)] for k in range(BAND_POINTS)]
        index = np.round(np.linspace(0, len(expected) - 1, BAND_POINTS)).astype(int)
        np.testing.assert_array_equal([[b.pose.position.x, b.pose.position.y, b.pose.position.z] for b in band],
                                      expected[index])
        if np.all(np.isfinite(sigma)):
            np.testing.assert_allclose([[b.scale.x, b.scale.y, b.scale.z] for b in band],
                                       np.maximum(4.0 * sigma[index], 0.05), rtol=1e-6)
        # green inside the lift window the same prediction gave, with its confidence
        values = {kv.key: kv.value for kv in made["lift_window"].status[0].values}
        if values["found"] == "True":
            offsets = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in loads.points])
            inside = (offsets >= float(values["start_s"]) - 1e-6) & (offsets <= float(values["end_s"]) + 1e-6)
            colors = np.array([[c.r, c.g, c.b] for c in markers[("payload_path", 0)].colors])
            assert inside.any() and np.all(colors[inside, 1] > 0.5) and np.all(colors[inside, 0] < 0.5)
            checked += 1
    assert checked > 0, "no lift window found to check the colours against"


def cv_message(topic, data):
    from floating_body_node.bag.reader import message_class
    return deserialize_message(data, message_class(OUTPUT_TOPICS[topic]))


def test_scenes_come_at_the_scene_rate_with_stable_ids(live, params):
    pipe, out = live
    found = scenes(out)
    stamps = np.array([s for s, _ in found])
    np.testing.assert_array_equal(np.diff(stamps), int(NS / params["scene_rate"]))
    ids = [tuple((m.ns, m.id) for m in msg.markers) for _, msg in found]
    full = ids[-1]
    assert len(set(full)) == len(full) == 5 + BAND_POINTS
    assert all(i == full for i in ids if len(i) == len(full))        # once the path exists, always the same
    assert all(i == full[:4] for i in ids if len(i) != len(full))     # before: the vessel and payload only
    assert {m.action for _, msg in found for m in msg.markers} == {Marker.ADD}


def test_a_scene_is_built_for_its_takers_only_and_at_rate_zero_not_at_all(params, bundled_db, radiation):
    t, z = sea(60)
    untaken = feed(pipeline(params, bundled_db, radiation), t, z, wanted=lambda topic, stamp: topic != "scene")
    assert not scenes(untaken) and any(topic == "motions" for topic, _ in untaken)
    assert not scenes(feed(pipeline(params, bundled_db, radiation, scene_rate=0.0), t, z))
    # taken only: the sum made ahead for the motions and the scene
    only = feed(pipeline(params, bundled_db, radiation), t, z,
                wanted=lambda topic, stamp: topic in ("motions", "scene"))
    every = feed(pipeline(params, bundled_db, radiation), t, z)
    a, b = scenes(only), scenes(every)
    assert [s for s, _ in a] == [s for s, _ in b] and len(a) == 30
    for (_, x), (_, y) in zip(a, b):
        np.testing.assert_allclose(xyz([m.pose.position for m in x.markers]),
                                   xyz([m.pose.position for m in y.markers]), rtol=0, atol=1e-9)


def test_the_block_route_of_a_replay_gives_the_same_scenes(params, bundled_db, radiation):
    t, z = sea(600)
    one = scenes(feed(pipeline(params, bundled_db, radiation), t, z))
    pipe = pipeline(params, bundled_db, radiation)
    block = [m for output in pipe.on_samples([(int(a), float(b), "", None) for a, b in zip(t, z)])
             for m in output.messages]
    many = scenes(block)
    assert [s for s, _ in one] == [s for s, _ in many]
    for (_, x), (_, y) in zip(one, many):
        assert [(m.ns, m.id) for m in x.markers] == [(m.ns, m.id) for m in y.markers]
        for mx, my in zip(x.markers, y.markers):
            np.testing.assert_allclose(xyz(mx.points) if mx.points else 0.0, xyz(my.points) if my.points else 0.0,
                                       rtol=0, atol=1e-9)


def test_marker_array_cdr_is_the_serialized_message_and_rclpy_reads_it():
    from floating_body_node.bag.cdr import serialize

    rng = np.random.default_rng(3)
    n = 101
    path = PayloadPath(0, np.linspace(0.0, 20.0, n), rng.normal(size=(n, 3)), rng.uniform(size=(n, 3)),
                       rng.uniform(size=n) > 0.5)
    path.std[0] = np.nan                          # bands not known yet there: transparent
    geometry = SceneGeometry(100.0, 30.0, 6.0, 3.0, (0.0, 0.0, 1.0), (30.0, 12.0, 45.0))
    markers = scene_markers(geometry, rng.normal(scale=0.01, size=6), (30.0, 12.0, 20.0), path)
    data = cv.marker_array_cdr(1_234_567_890_123, "wörld", markers)
    assert data == serialize(cv.marker_array(1_234_567_890_123, "wörld", markers))
    msg = deserialize_message(data, MarkerArray)
    assert [m.ns for m in msg.markers][:5] == ["hull", "crane", "wire", "payload", "payload_path"]
    np.testing.assert_array_equal(xyz(msg.markers[4].points), path.mean)
    assert msg.markers[5].color.a == 0.0 and msg.markers[6].color.a == pytest.approx(0.25)
    assert scene_markers(geometry, np.zeros(6))[0].ns == "hull" and len(scene_markers(geometry, np.zeros(6))) == 1


def test_the_scene_is_recorded_by_the_replay(tmp_path, params, bundled_db, radiation):
    from rosbags.highlevel import AnyReader

    from floating_body_node.tools.replay import replay
    from floating_body_node.tools.waves import jonswap_record, write_wave_bag

    record = jonswap_record(2.0, 9.0, 3.3, 1, 90.0, 10.0, 120.0)
    write_wave_bag(tmp_path / "waves", record, heading_deg=90.0)
    replay(str(tmp_path / "waves"), str(tmp_path / "out"), params, pipeline=pipeline(params, bundled_db, radiation))
    with AnyReader([tmp_path / "out"]) as reader:
        connections = [c for c in reader.connections if c.topic == "/scene"]
        assert [c.msgtype for c in connections] == ["visualization_msgs/msg/MarkerArray"]
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections)]
    # one per record_scene_period (2 s) of stamp, of the scenes made at 5 Hz
    assert params["record_scene_period"] * params["scene_rate"] > 1
    assert len(msgs) == pytest.approx(120.0 / params["record_scene_period"], abs=2)
    assert any(len(m.markers) == 5 + BAND_POINTS for m in msgs)


# -- the viewers' configurations ---------------------------------------------------------------------
def _fields(type_name: str) -> dict[str, str]:
    from floating_body_node.bag.reader import message_class
    return message_class(type_name).get_fields_and_field_types()


def _path_ok(type_name: str, path: str) -> bool:
    """Whether a Foxglove message path (``.a.b[0]``, ``.name[:]``, filters ``{k=="v"}``) exists in the type."""
    fields_type = type_name
    for part in re.findall(r"\.([A-Za-z_][A-Za-z0-9_]*)", re.sub(r"\{[^}]*\}", "", path)):
        if fields_type is None:
            return False
        fields = _fields(fields_type)
        if part not in fields:
            return False
        kind = fields[part]
        inner = re.sub(r"^sequence<(.*?)(, \d+)?>$", r"\1", kind)
        inner = re.sub(r"\[\d+\]$", "", inner)
        fields_type = (inner.replace("/", "/msg/", 1) if "/" in inner else None)
    return True


def _topic_paths(layout: dict) -> list[tuple[str, str]]:
    """Every (topic, message path) a layout refers to: the plots' paths, the indicators', the 3D panel's topics."""
    found = []

    def walk(obj) -> None:
        if isinstance(obj, dict):
            for key, value in obj.items():
                if key in ("value", "path", "topicPath", "topicToRender") and isinstance(value, str) \
                        and value.startswith("/"):
                    topic, _, rest = value.partition(".")
                    found.append((re.sub(r"\{.*$", "", topic), "." + rest if rest else "", obj.get("label", "")))
                elif key == "topics" and isinstance(value, dict):
                    found.extend((t, "", "") for t in value)
                else:
                    walk(value)
        elif isinstance(obj, list):
            for item in obj:
                walk(item)

    walk(layout)
    return found


def published_types() -> dict[str, str]:
    """Absolute topic -> type of what the node publishes (a rigid vessel's and a flexible one's), and its inputs."""
    from floating_body_node.node.pipeline import DIAGNOSTICS_TOPIC

    topics = {"/" + t: ty for t, ty in {**OUTPUT_TOPICS, **SECTIONAL_TOPICS}.items()}
    topics[DIAGNOSTICS_TOPIC] = "diagnostic_msgs/msg/DiagnosticArray"
    return topics


#: Topics a layout may show that this node does not publish (yet): a motion sensor's measured motions.
EXTERNAL_TOPICS = {"/measured_motions": "sensor_msgs/msg/JointState"}


def test_the_foxglove_layout_refers_to_published_topics_and_fields():
    layout = json.loads(LAYOUT.read_text())
    assert "configById" in layout and "layout" in layout
    refs = _topic_paths(layout["configById"])
    assert refs, "the layout refers to no topic"
    topics = {**published_types(), **EXTERNAL_TOPICS}
    names = {"/payload": cv.PAYLOAD_OUTPUTS, "/loads": cv.LOAD_OUTPUTS, "/motions": DOF_NAMES,
             "/measured_motions": DOF_NAMES, "/prediction/loads": cv.LOAD_OUTPUTS + cv.PAYLOAD_OUTPUTS,
             "/prediction/loads_std": cv.LOAD_OUTPUTS + cv.PAYLOAD_OUTPUTS}
    for topic, path, label in refs:
        assert topic in topics, f"{topic} is not a topic the node publishes"
        assert _path_ok(topics[topic], path), f"{topic}{path}: no such field in {topics[topic]}"
        index = re.search(r"(position|effort|positions)\[(\d+)\]$", path)
        if index and topic in names:             # a value picked by its place: the label names it
            assert label.split()[0] == names[topic][int(index.group(2))], f"{topic}{path} is not {label!r}"
    shown = {t for t, _, _ in refs}
    assert {"/scene", "/vessel_pose", "/lift_window", "/payload", "/loads", "/prediction/loads"} <= shown
    panels = {key.split("!")[0] for key in layout["configById"]}
    assert {"3D", "Plot", "Indicator", "DiagnosticSummary"} <= panels
    # the 3D panel draws in the earth frame the node publishes in
    three_d = next(v for k, v in layout["configById"].items() if k.startswith("3D"))
    assert three_d["followTf"] == load_parameter_file(PARAMS)["earth_frame"]


def test_the_rviz_configuration_shows_the_scene_and_the_pose_in_the_earth_frame():
    import yaml

    config = yaml.safe_load(RVIZ.read_text())
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == load_parameter_file(PARAMS)["earth_frame"]
    displays = {d["Class"]: d for d in manager["Displays"]}
    assert displays["rviz_default_plugins/MarkerArray"]["Topic"]["Value"] == "/scene"
    assert displays["rviz_default_plugins/Pose"]["Topic"]["Value"] == "/vessel_pose"
    types = published_types()
    assert types["/scene"] == "visualization_msgs/msg/MarkerArray"
    assert types["/vessel_pose"] == "geometry_msgs/msg/PoseStamped"


def test_the_configurations_are_installed_with_the_package():
    text = (ROOT / "setup.py").read_text()
    assert 'glob("config/*.json")' in text and 'glob("config/*.rviz")' in text
    assert math.isfinite(load_parameter_file(PARAMS)["scene_rate"])


def test_a_deferred_scene_builds_the_same_bytes_after_the_callback(params, bundled_db, radiation):
    """The node builds the scene after the sample's callback (defer_scene): the same scene as built in it."""
    t, z = sea(600)
    built, deferred = pipeline(params, bundled_db, radiation), pipeline(params, bundled_db, radiation)
    n_scenes = 0
    for tk, zk in zip(t, z):
        a = built.on_sample(int(tk), float(zk))
        b = deferred.on_sample(int(tk), float(zk), defer_scene=True)
        assert [topic for topic, _ in a] == [topic for topic, _ in b]
        for (topic, msg_a), (_, msg_b) in zip(a, b):
            if topic == "scene":
                assert callable(msg_b) and not callable(msg_a)
                # what it shows was taken at the sample: a newer path meanwhile does not change it
                path, deferred.last_payload_path = deferred.last_payload_path, None
                assert msg_b() == msg_a
                deferred.last_payload_path = path
                n_scenes += 1
            else:
                assert not callable(msg_b)
        for pipe in (built, deferred):
            pipe.take_prediction()
            pipe.prepare_next()
    assert n_scenes >= 100
