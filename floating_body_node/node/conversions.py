"""
Messages in and out: ROS message objects <-> the simulator's numbers.

Only message classes are used here (no rclpy node or context), so the replay
builds exactly the messages the live node publishes.  Units are SI; angles in
radians; stamps integer nanoseconds.  The topics and the layout of each
message are listed in the README ("The node").
"""

from __future__ import annotations

import array
import functools
import struct
from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PointStamped, PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from ..bag.cdr import _pad as _cdr_pad
from ..bag.cdr import _write_string as _cdr_string
from ..core.scene import SceneMarker, quaternion_from_euler, rigid_displacement

FORECAST_JOINT = "wave_elevation"
PAYLOAD_OUTPUTS = ("payload_x", "payload_y", "payload_z", "wire_angle_x", "wire_angle_y")
LOAD_OUTPUTS = ("wire_tension", "tip_force_x", "tip_force_y", "tip_force_z")


def to_time(t_ns: int) -> Time:
    """``builtin_interfaces/Time`` of a stamp in nanoseconds."""
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def from_time(stamp: Time) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def to_duration(dt_ns: int) -> Duration:
    """``builtin_interfaces/Duration`` of an interval in nanoseconds (>= 0)."""
    sec, nanosec = divmod(int(dt_ns), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


def header(t_ns: int, frame_id: str) -> Header:
    """Return a header with a stamp [ns] and a frame."""
    return Header(stamp=to_time(t_ns), frame_id=frame_id)


# -- in ---------------------------------------------------------------------------------------------
def elevation_of(msg: PointStamped) -> tuple[int, float, str]:
    """(stamp [ns], elevation [m], frame id) of a ``wave_elevation`` sample: ``point.z``."""
    return from_time(msg.header.stamp), float(msg.point.z), msg.header.frame_id


def point_stamped_of_cdr(data: bytes) -> tuple[int, str, float, float, float]:
    """
    (stamp [ns], frame id, x, y, z) of a ``wave_elevation`` message's CDR bytes (as received).

    Raises :class:`..bag.errors.BagError` (a ValueError) on bytes that are not a
    PointStamped, and its :class:`..bag.errors.StampError` on a stamp no sensor sends.
    """
    from ..bag.cdr_read import read_point_stamped

    return read_point_stamped(data)


def elevation_of_cdr(data: bytes) -> tuple[int, float, str]:
    """
    (stamp [ns], elevation [m], frame id) of a ``wave_elevation`` sample's CDR bytes (as received).

    Raises as :func:`point_stamped_of_cdr`.
    """
    t_ns, frame, _, _, z = point_stamped_of_cdr(data)
    return t_ns, z, frame


def elevation_message(t_ns: int, elevation_m: float, frame_id: str = "", x_m: float = 0.0, y_m: float = 0.0
                      ) -> PointStamped:
    """
    Return a ``wave_elevation`` sample of the sensor ``frame_id`` at ``(x_m, y_m)``.

    The sample is as the ``waves`` command and the tests write them.
    """
    msg = PointStamped(header=header(t_ns, frame_id))
    msg.point.x = float(x_m)
    msg.point.y = float(y_m)
    msg.point.z = float(elevation_m)
    return msg


def forecast_of(msg: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (times [ns], elevations [m]) of a ``wave_forecast``: the joint ``wave_elevation`` of every point.

    Raises ValueError with what is wrong (no such joint, too few positions,
    times not increasing); the values are checked by the input's rules.
    """
    try:
        j = list(msg.joint_names).index(FORECAST_JOINT)
    except ValueError:
        raise ValueError(f"wave_forecast has no joint '{FORECAST_JOINT}' (joint_names: "
                         f"{list(msg.joint_names)})") from None
    t0 = from_time(msg.header.stamp)
    times, values = [], []
    for i, point in enumerate(msg.points):
        if len(point.positions) <= j:
            raise ValueError(f"wave_forecast point {i} has {len(point.positions)} positions, needs {j + 1}")
        z = float(point.positions[j])
        times.append(t0 + from_time(point.time_from_start))
        values.append(z)
    times_a = np.array(times, dtype=np.int64)
    if len(times_a) > 1 and np.any(np.diff(times_a) <= 0):
        raise ValueError("wave_forecast point times must increase")
    return times_a, np.array(values)


def forecast_message(t0_ns: int, offsets_ns: Sequence[int], elevations: Sequence[float],
                     frame_id: str = "") -> JointTrajectory:
    """Return a ``wave_forecast`` message (for tests and tools)."""
    msg = JointTrajectory(header=header(t0_ns, frame_id), joint_names=[FORECAST_JOINT])
    msg.points = [JointTrajectoryPoint(positions=[float(z)], time_from_start=to_duration(int(dt)))
                  for dt, z in zip(offsets_ns, elevations)]
    return msg


# -- out --------------------------------------------------------------------------------------------
def doubles(values) -> array.array:
    """Return a ``float64[]`` field value: ``array.array('d')`` is the fast path of rclpy's message setters."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def joint_state(t_ns: int, frame_id: str, names: Sequence[str], position=None, velocity=None,
                effort=None) -> JointState:
    """Return a ``sensor_msgs/JointState``."""
    msg = JointState(header=header(t_ns, frame_id), name=list(names))
    if position is not None:
        msg.position = doubles(position)
    if velocity is not None:
        msg.velocity = doubles(velocity)
    if effort is not None:
        msg.effort = doubles(effort)
    return msg


def wrench(t_ns: int, frame_id: str, force) -> WrenchStamped:
    """Return a ``geometry_msgs/WrenchStamped`` of a force [N] (no moment: it acts at the frame's origin)."""
    msg = WrenchStamped(header=header(t_ns, frame_id))
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(v) for v in force)
    return msg


def vessel_pose(t_ns: int, frame_id: str, q_rigid: Sequence[float], centre_of_gravity: Sequence[float]
                ) -> PoseStamped:
    """
    Pose of the body frame in the earth frame from the rigid modes (translations of G, rotations about G).

    The body-frame origin O sits at ``-G`` from G, so it moves by
    ``t + theta x (O - G)`` (first order, as the model); the orientation is
    the rotation of the three angles.
    """
    position, quaternion = _pose(q_rigid, centre_of_gravity)
    msg = PoseStamped(header=header(t_ns, frame_id))
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = quaternion
    return msg


def _pose(q_rigid: Sequence[float], centre_of_gravity: Sequence[float]):
    # the body frame's origin O moves by t + theta x (O - G) (first order, as the model)
    origin = rigid_displacement(np.zeros(3), q_rigid, centre_of_gravity)
    return tuple(float(v) for v in origin), quaternion_from_euler(*(float(v) for v in q_rigid[3:6]))


def trajectory(t_ns: int, frame_id: str, names: Sequence[str], offsets_s: np.ndarray, positions: np.ndarray,
               velocities: np.ndarray | None = None, accelerations: np.ndarray | None = None
               ) -> JointTrajectory:
    """Return a ``JointTrajectory`` from now (``header.stamp``) at ``offsets_s``; arrays are (point, name)."""
    msg = JointTrajectory(header=header(t_ns, frame_id), joint_names=list(names))
    points = []
    offsets_ns = np.round(np.asarray(offsets_s) * 1e9).astype(np.int64)
    for i, offset_ns in enumerate(offsets_ns):
        p = JointTrajectoryPoint(time_from_start=to_duration(int(offset_ns)))
        p.positions = doubles(positions[i])
        if velocities is not None:
            p.velocities = doubles(velocities[i])
        if accelerations is not None:
            p.accelerations = doubles(accelerations[i])
        points.append(p)
    msg.points = points
    return msg


_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_CDR_HEADER = b"\x00\x01\x00\x00"
_NS = 1_000_000_000
_F6 = struct.Struct("<6d")
_F7 = struct.Struct("<7d")

# alignment and strings as the exact serializer writes them (one implementation)
_pad = _cdr_pad
_string = _cdr_string

# The messages below are built from cached templates: the bytes that depend only on the frame, the
# names and the lengths of the arrays (strings, counts, padding) are laid out once, by the same
# _pad/_string as the exact serializer, and each message joins them with its stamp and its numbers.


def _header(buf: bytearray, t_ns: int, frame_id: str) -> None:
    buf += _TIME.pack(*divmod(int(t_ns), _NS))
    _string(buf, frame_id)


def _f8(values) -> np.ndarray:
    return np.ascontiguousarray(() if values is None else values, dtype="<f8")


@functools.lru_cache(maxsize=256)
def _named_prefix(frame_id: str, names: tuple[str, ...]) -> bytes:
    """Return the encapsulation, a zero stamp, the frame and the names: the fixed start of a stamped, named message."""
    buf = bytearray(_CDR_HEADER)
    _header(buf, 0, frame_id)
    _pad(buf, 4)
    buf += _U32.pack(len(names))
    for name in names:
        _string(buf, name)
    return bytes(buf)


def _with_names(t_ns: int, frame_id: str, names: Sequence[str]) -> bytearray:
    buf = bytearray(_named_prefix(frame_id, tuple(names)))
    _TIME.pack_into(buf, 4, *divmod(int(t_ns), _NS))
    return buf


@functools.lru_cache(maxsize=256)
def _joint_state_template(frame_id: str, names: tuple[str, ...], counts: tuple[int, int, int]
                          ) -> tuple[bytes, bytes, bytes, bytes]:
    """Return the constant bytes of a JointState around its stamp and its three arrays of ``counts`` values."""
    buf = bytearray(_named_prefix(frame_id, names))
    pieces, mark = [], 12                       # the stamp is bytes 4..12
    for n in counts:
        _pad(buf, 4)
        buf += _U32.pack(n)
        if n:
            _pad(buf, 8)
        pieces.append(bytes(buf[mark:]))
        buf += bytes(8 * n)                     # where the values go
        mark = len(buf)
    return pieces[0], pieces[1], pieces[2], bytes(buf[mark:])


def joint_state_cdr(t_ns: int, frame_id: str, names: Sequence[str], position=(), velocity=(), effort=()
                    ) -> bytes:
    """Return the CDR bytes of :func:`joint_state`'s message, built directly (equal bytes: tested)."""
    p, v, e = _f8(position), _f8(velocity), _f8(effort)
    head, between_pv, between_ve, tail = _joint_state_template(frame_id, tuple(names), (len(p), len(v), len(e)))
    return b"".join((_CDR_HEADER, _TIME.pack(*divmod(int(t_ns), _NS)), head, p.tobytes(), between_pv,
                     v.tobytes(), between_ve, e.tobytes(), tail))


@functools.lru_cache(maxsize=64)
def _frame_template(frame_id: str) -> bytes:
    """Return the frame id of a header and the padding to the 8-aligned body of a Stamped message."""
    buf = bytearray(_CDR_HEADER)
    _header(buf, 0, frame_id)
    _pad(buf, 8)
    return bytes(buf[12:])


def wrench_cdr(t_ns: int, frame_id: str, force) -> bytes:
    """Return the CDR bytes of :func:`wrench`'s message."""
    fx, fy, fz = (float(v) for v in force)
    return b"".join((_CDR_HEADER, _TIME.pack(*divmod(int(t_ns), _NS)), _frame_template(frame_id),
                     _F6.pack(fx, fy, fz, 0.0, 0.0, 0.0)))


def vessel_pose_cdr(t_ns: int, frame_id: str, q_rigid: Sequence[float], centre_of_gravity: Sequence[float]
                    ) -> bytes:
    """Return the CDR bytes of :func:`vessel_pose`'s message."""
    position, quaternion = _pose(q_rigid, centre_of_gravity)
    return b"".join((_CDR_HEADER, _TIME.pack(*divmod(int(t_ns), _NS)), _frame_template(frame_id),
                     _F7.pack(*position, *quaternion)))


def _append_point(buf: bytearray, columns: list, i: int, offset_ns: int) -> tuple[list[int], int]:
    """
    One JointTrajectoryPoint (positions, velocities, accelerations, effort, time_from_start).

    Returns where its arrays' values and its time went in ``buf``.
    """
    starts = []
    for column in columns:
        _pad(buf, 4)
        if column is None or not column.shape[1]:
            buf += _U32.pack(0)               # an empty sequence is its count alone
            starts.append(-1)
            continue
        buf += _U32.pack(column.shape[1])
        _pad(buf, 8)
        starts.append(len(buf))
        buf += column[i].tobytes()
    _pad(buf, 4)
    time_at = len(buf)
    buf += _TIME.pack(*divmod(int(offset_ns), _NS))
    return starts, time_at


@functools.lru_cache(maxsize=64)
def _point_template(alignment: int, widths: tuple[int, ...]) -> tuple[bytes, tuple[int, ...], int]:
    """
    Return a point starting ``alignment`` bytes past an 8-byte boundary.

    That is its bytes with zero values, where each array's values start (-1: empty) and where its time
    goes, relative to the point's start.
    """
    buf = bytearray(4 + alignment)              # the encapsulation header, then the alignment
    columns = [np.zeros((1, w)) if w else None for w in widths]
    starts, time_at = _append_point(buf, columns, 0, 0)
    base = 4 + alignment
    return bytes(buf[base:]), tuple(s - base if s >= 0 else -1 for s in starts), time_at - base


def trajectory_cdr(t_ns: int, frame_id: str, names: Sequence[str], offsets_s: np.ndarray, positions: np.ndarray,
                   velocities: np.ndarray | None = None, accelerations: np.ndarray | None = None) -> bytes:
    """
    Return the CDR bytes of :func:`trajectory`'s message, built directly.

    ~30 us for 101 points of 8 modes with rates, where the message object
    through :func:`..bag.cdr.serialize` takes ~1 ms.

    Byte for byte what :func:`..bag.cdr.serialize` gives for the message (a
    test checks it); rclpy publishes and the recorder writes these bytes as
    they are.  The first point is laid out one value at a time; every later
    one starts at the alignment the first one ends at (after a non-empty
    array the offset is 8-aligned, so where a point ends does not depend on
    where it starts; with only empty arrays a point is a multiple of 8 bytes),
    so the rest are one numpy block of identical rows.
    """
    buf = _with_names(t_ns, frame_id, names)
    offsets_ns = np.round(np.asarray(offsets_s) * 1e9).astype(np.int64)
    n = len(offsets_ns)
    _pad(buf, 4)
    buf += _U32.pack(n)
    columns = [None if a is None else np.ascontiguousarray(a, dtype="<f8")
               for a in (positions, velocities, accelerations)] + [None]      # effort: empty
    if n == 0:
        return bytes(buf)
    _append_point(buf, columns, 0, offsets_ns[0])
    if n == 1:
        return bytes(buf)
    widths = tuple(0 if c is None else c.shape[1] for c in columns)
    row, starts, time_at = _point_template((len(buf) - 4) % 8, widths)
    if len(row) % 8:                            # cannot happen (see above); the general way, then
        for i in range(1, n):
            _append_point(buf, columns, i, offsets_ns[i])
        return bytes(buf)
    block = np.empty((n - 1, len(row)), dtype=np.uint8)
    block[:] = np.frombuffer(row, dtype=np.uint8)
    for column, start, width in zip(columns, starts, widths):
        if width:
            block[:, start:start + 8 * width] = column[1:].view(np.uint8).reshape(n - 1, 8 * width)
    sec, nanosec = np.divmod(offsets_ns[1:], _NS)
    block[:, time_at:time_at + 4] = sec.astype("<i4").view(np.uint8).reshape(n - 1, 4)
    block[:, time_at + 4:time_at + 8] = nanosec.astype("<u4").view(np.uint8).reshape(n - 1, 4)
    buf += block.tobytes()
    return bytes(buf)


def _value_text(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def key_values(values: dict) -> list[KeyValue]:
    """``KeyValue`` pairs, floats with 6 significant digits."""
    return [KeyValue(key=str(k), value=_value_text(v)) for k, v in values.items()]


def status(name: str, level: int, message: str, values: dict, hardware_id: str = "") -> DiagnosticStatus:
    """Return a ``DiagnosticStatus`` (level OK=0, WARN=1, ERROR=2, STALE=3)."""
    return DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=hardware_id,
                            values=key_values(values))


def diagnostic_array(t_ns: int, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """Return a ``DiagnosticArray``."""
    return DiagnosticArray(header=header(t_ns, ""), status=list(statuses))


def diagnostic_array_cdr(t_ns: int, statuses: Sequence[tuple[str, int, str, dict]]) -> bytes:
    """
    Return the CDR bytes of :func:`diagnostic_array` of :func:`status` (name, level, message, values) each.

    Built directly (equal bytes: tested): the message objects and their
    serialization take ~0.15 ms for a lift window, which a replay makes 2,400 times.
    """
    buf = bytearray(_CDR_HEADER)
    _header(buf, t_ns, "")
    _pad(buf, 4)
    buf += _U32.pack(len(statuses))
    for name, level, message, values in statuses:
        buf.append(level)
        _strings(buf, (name, message, ""))           # hardware_id empty
        _pad(buf, 4)
        buf += _U32.pack(len(values))
        _strings(buf, [text for key, value in values.items() for text in (str(key), _value_text(value))])
    return bytes(buf)


@functools.lru_cache(maxsize=4096)
def _encoded(text: str) -> bytes:
    """Return a CDR string's bytes after its alignment: its length with the NUL, UTF-8, NUL."""
    data = text.encode("utf-8")
    return _U32.pack(len(data) + 1) + data + b"\x00"


def _strings(buf: bytearray, texts) -> None:
    """
    CDR strings one after another (each 4-aligned), as ``_string`` writes them.

    The diagnostics' keys and most of their values repeat from one message to the next, so their
    bytes are cached.
    """
    for text in texts:
        rem = (len(buf) - 4) & 3
        if rem:
            buf += _ZEROS4[rem]
        buf += _encoded(text)


_ZEROS4 = {1: b"\x00\x00\x00", 2: b"\x00\x00", 3: b"\x00"}


# -- the scene (visualization_msgs/MarkerArray) ------------------------------------------------------
_MARKER_CODES = struct.Struct("<iii")
_MARKER_POSE = struct.Struct("<10d")          # position, orientation (x, y, z, w), scale
_RGBA = struct.Struct("<4f")
#: A marker's fields after its colours that the scene leaves empty: texture_resource, texture (a
#: CompressedImage: stamp, frame_id, format, data), uv_coordinates, text, mesh_resource, mesh_file
#: (filename, data), mesh_use_embedded_materials.  Laid out at an offset that is 4-aligned.
_MARKER_TAIL = (b"\x01\x00\x00\x00\x00\x00\x00\x00" + bytes(8) + b"\x01\x00\x00\x00\x00\x00\x00\x00"
                + b"\x01\x00\x00\x00\x00\x00\x00\x00" + bytes(4) + bytes(4) + b"\x01\x00\x00\x00\x00\x00\x00\x00"
                + b"\x01\x00\x00\x00\x00\x00\x00\x00" + b"\x01\x00\x00\x00\x00\x00\x00\x00" + bytes(4) + b"\x00")
ADD = 0


def marker_array(t_ns: int, frame_id: str, markers: Sequence[SceneMarker]) -> MarkerArray:
    """Return the ``visualization_msgs/MarkerArray`` of a scene (:mod:`..core.scene`), every marker ADD, lifetime 0."""
    out = []
    for m in markers:
        msg = Marker(header=header(t_ns, frame_id), ns=m.ns, id=int(m.id), type=int(m.kind), action=Marker.ADD)
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in m.position)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in m.orientation)
        msg.scale.x, msg.scale.y, msg.scale.z = (float(v) for v in m.scale)
        msg.color.r, msg.color.g, msg.color.b, msg.color.a = (float(v) for v in m.color)
        msg.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in m.points]
        msg.colors = [ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3])) for c in m.colors]
        out.append(msg)
    return MarkerArray(markers=out)


def marker_array_cdr(t_ns: int, frame_id: str, markers: Sequence[SceneMarker]) -> bytes:
    """
    Return the CDR bytes of :func:`marker_array`'s message, built directly (equal bytes: tested).

    Each marker is its header, namespace, codes, pose, scale and colour, its
    points and their colours as numpy blocks, then the fields the scene leaves
    empty (texture, mesh, text) as one constant.
    """
    stamp = _TIME.pack(*divmod(int(t_ns), _NS))
    buf = bytearray(_CDR_HEADER)
    buf += _U32.pack(len(markers))
    for m in markers:
        _pad(buf, 4)
        buf += stamp
        _string(buf, frame_id)
        _string(buf, m.ns)
        _pad(buf, 4)
        buf += _MARKER_CODES.pack(int(m.id), int(m.kind), ADD)
        _pad(buf, 8)
        buf += _MARKER_POSE.pack(*m.position, *m.orientation, *m.scale)
        buf += _RGBA.pack(*m.color)
        buf += bytes(9)                               # lifetime 0 (forever), frame_locked false
        points, colors = m.points, m.colors
        _pad(buf, 4)
        buf += _U32.pack(len(points))
        if len(points):
            _pad(buf, 8)
            buf += np.ascontiguousarray(points, dtype="<f8").tobytes()
        _pad(buf, 4)
        buf += _U32.pack(len(colors))
        buf += np.ascontiguousarray(colors, dtype="<f4").tobytes()
        _pad(buf, 4)
        buf += _MARKER_TAIL
    return bytes(buf)
