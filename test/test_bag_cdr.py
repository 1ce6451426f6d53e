"""floating_body_node.bag.cdr and .schema against rclpy, the rosbags typestore and real DDS bytes."""

from __future__ import annotations

import os
import time

os.environ.setdefault("AMENT_PREFIX_PATH", "/work/venv")

import pytest  # noqa: E402

rclpy = pytest.importorskip("rclpy")
rosbags_typesys = pytest.importorskip("rosbags.typesys")

from builtin_interfaces.msg import Duration, Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Empty, Float64MultiArray, MultiArrayDimension  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from floating_body_node.bag.cdr import serialize  # noqa: E402
from floating_body_node.bag.errors import BagError  # noqa: E402
from floating_body_node.bag.schema import message_definition, type_description_hash  # noqa: E402

TYPESTORE = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)


def _type_name(msg) -> str:
    cls = type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


def _stamp(sec: int, nanosec: int) -> Time:
    return Time(sec=sec, nanosec=nanosec)


def _samples() -> list:
    point = PointStamped()
    point.header.stamp = _stamp(1_700_000_000, 123_456_789)
    point.header.frame_id = "vessel"
    point.point.x, point.point.y, point.point.z = 1.5, -2.25, 1e-3

    pose = PoseStamped()
    pose.header.frame_id = "map"  # 3 chars + NUL: the doubles after it need 0 padding
    pose.pose.position.x = 3.0
    pose.pose.orientation.w = 0.7071
    pose.pose.orientation.z = -0.7071

    wrench = WrenchStamped()
    wrench.header.frame_id = "crane_tip_frame"
    wrench.wrench.force.z = -9.81e5
    wrench.wrench.torque.x = 12.5

    joints = JointState()
    joints.header.frame_id = "j"
    joints.name = [f"mode_{i}" for i in range(8)]
    joints.position = [0.1 * i for i in range(8)]
    joints.velocity = []  # empty sequence: the count only, no padding
    joints.effort = [-1.0 * i for i in range(8)]

    traj = JointTrajectory()
    traj.header.stamp = _stamp(5, 6)
    traj.header.frame_id = "odd"
    traj.joint_names = ["a", "bb", "ccc"]
    for k in range(4):
        p = JointTrajectoryPoint()
        p.positions = [k + 0.1, k + 0.2, k + 0.3]
        p.velocities = [0.5 * k] * 3
        p.accelerations = [-0.25 * k] * 3 if k % 2 else []
        p.effort = []
        p.time_from_start = Duration(sec=k, nanosec=250_000_000 * k)
        traj.points.append(p)

    diag = DiagnosticArray()
    diag.header.frame_id = "diag"
    for level in (b"\x00", b"\x02"):
        st = DiagnosticStatus(level=level, name="bag_recorder", message="ok",
                              hardware_id="hw1")
        st.values = [KeyValue(key="rate_hz", value="50"), KeyValue(key="k", value="")]
        diag.status.append(st)

    clock = Clock(clock=_stamp(42, 999_999_999))

    arr = Float64MultiArray()
    arr.layout.dim = [MultiArrayDimension(label="time", size=3, stride=6),
                      MultiArrayDimension(label="dof", size=2, stride=2)]
    arr.layout.data_offset = 1
    arr.data = [float(i) for i in range(6)]
    return [point, pose, wrench, joints, traj, diag, clock, arr, Empty()]


SAMPLES = _samples()
IDS = [_type_name(m) for m in SAMPLES]


@pytest.mark.parametrize("msg", SAMPLES, ids=IDS)
def test_rclpy_round_trip(msg):
    """Read our bytes back with rclpy's own deserializer: an equal message."""
    from rclpy.serialization import deserialize_message
    data = serialize(msg)
    assert data[:4] == b"\x00\x01\x00\x00"
    assert deserialize_message(data, type(msg)) == msg


@pytest.mark.parametrize("msg", SAMPLES, ids=IDS)
def test_rosbags_reads_and_reserializes_identically(msg):
    """The strict rosbags CDR reader accepts the bytes and its serializer gives the same bytes."""
    data = serialize(msg)
    name = _type_name(msg)
    decoded = TYPESTORE.deserialize_cdr(data, name)
    assert bytes(TYPESTORE.serialize_cdr(decoded, name)) == data
    if name == "sensor_msgs/msg/JointState":
        assert list(decoded.name) == list(msg.name)
        assert list(decoded.position) == list(msg.position)
        assert len(decoded.velocity) == 0
    if name == "trajectory_msgs/msg/JointTrajectory":
        assert [p.time_from_start.nanosec for p in decoded.points] == [
            p.time_from_start.nanosec for p in msg.points]
        assert list(decoded.points[3].accelerations) == list(msg.points[3].accelerations)
    if name == "diagnostic_msgs/msg/DiagnosticArray":
        assert decoded.status[1].level == 2
        assert decoded.status[0].values[0].value == "50"


def test_padding_is_zero_and_output_deterministic():
    """Padding bytes are zero: serializing twice gives the same bytes, and a known layout."""
    msg = SAMPLES[0]
    assert serialize(msg) == serialize(msg)
    # Clock: header + int32 sec + uint32 nanosec, nothing else.
    assert serialize(Clock(clock=_stamp(1, 2))) == b"\x00\x01\x00\x00" + \
        (1).to_bytes(4, "little") + (2).to_bytes(4, "little")
    # "ab" -> len 3, 'ab\0', then 1 zero pad byte before the 8-aligned float64 x.
    p = PointStamped()
    p.header.frame_id = "ab"
    p.point.x = 1.0
    data = serialize(p)
    assert data[4 + 8:4 + 8 + 4] == (3).to_bytes(4, "little")
    assert data[4 + 12:4 + 16] == b"ab\x00\x00"
    assert len(data) == 4 + 16 + 24


def test_not_a_message_raises():
    with pytest.raises(BagError, match="not a generated ROS message"):
        serialize(object())


def test_dds_raw_bytes_equal_ours():
    """Bytes received over real DDS by a raw subscription are exactly ours."""
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("bag_cdr_test", context=ctx)
        received: dict[str, bytes] = {}
        pubs = []
        for i, msg in enumerate(SAMPLES):
            topic = f"/cdr_test_{i}"
            pubs.append((node.create_publisher(type(msg), topic, 10), msg, topic))
            node.create_subscription(type(msg), topic,
                                     lambda data, t=topic: received.setdefault(t, data),
                                     10, raw=True)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        deadline = time.monotonic() + 8.0
        while len(received) < len(pubs) and time.monotonic() < deadline:
            for pub, msg, topic in pubs:
                if topic not in received:
                    pub.publish(msg)
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    missing = [t for _, _, t in pubs if t not in received]
    assert not missing, f"no DDS match within 8 s for {missing}"
    for _, msg, topic in pubs:
        assert received[topic] == serialize(msg), _type_name(msg)


def test_schema_text_matches_rosbag2_layout_and_rosbags_types():
    """
    The ros2msg text: root .msg first, then '='*80 + 'MSG: pkg/Type' sections.

    Each section, parsed by rosbags' independent .msg parser, gives the same
    fields as rosbags' own Jazzy type store.
    """
    from rosbags.typesys import get_types_from_msg

    text = message_definition("trajectory_msgs/msg/JointTrajectory")
    sections = text.split("\n" + "=" * 80 + "\n")
    assert sections[0].startswith("# The header is used")  # verbatim .msg, comments kept
    names = [s.split("\n", 1)[0] for s in sections[1:]]
    assert names == ["MSG: std_msgs/Header", "MSG: builtin_interfaces/Time",
                     "MSG: trajectory_msgs/JointTrajectoryPoint",
                     "MSG: builtin_interfaces/Duration"]
    bodies = {"trajectory_msgs/msg/JointTrajectory": sections[0]}
    for s in sections[1:]:
        head, body = s.split("\n", 1)
        pkg, name = head[len("MSG: "):].split("/")
        bodies[f"{pkg}/msg/{name}"] = body
    for full, body in bodies.items():
        parsed = get_types_from_msg(body, full)[full]
        reference = TYPESTORE.fielddefs[full]
        assert [f[0] for f in parsed[1]] == [f[0] for f in reference[1]], full


def test_type_hash_is_rihs01():
    h = type_description_hash("sensor_msgs/msg/JointState")
    assert h.startswith("RIHS01_") and len(h) == 7 + 64
    with pytest.raises(BagError, match="pkg/msg/Type"):
        message_definition("not a type")
    with pytest.raises(BagError):
        message_definition("geometry_msgs/msg/NoSuchType")
