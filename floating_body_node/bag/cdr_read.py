"""
Fast decoding of the few message types the plots read in bulk (ROS-free, numpy only).

``rclpy.serialization.deserialize_message`` builds a Python object per point:
about 5 ms for a 201-point ``trajectory_msgs/JointTrajectory``, so a 20-minute
replay (2,400 predictions on each of four topics) would take nearly a minute to
read.  These readers walk the CDR bytes (little-endian XCDR1, alignment relative
to the payload after the 4-byte encapsulation header, as :mod:`.cdr` writes
them) and return numpy arrays; a test checks them against rclpy.  Stamps are
integer nanoseconds.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from ..core.input_checks import valid_stamp
from .errors import BagError, StampError

__all__ = ["Trajectory", "JointStateArrays", "DiagnosticStatusFields", "DiagnosticArrayFields",
           "read_joint_trajectory", "read_joint_state", "read_diagnostic_array", "read_point_stamped", "read_stamp"]

_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")


class Trajectory(NamedTuple):
    """A ``JointTrajectory``: arrays indexed [point, joint] (empty (n_points, 0) when a field is empty)."""

    stamp_ns: int
    frame_id: str
    joint_names: tuple[str, ...]
    time_from_start_ns: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


class JointStateArrays(NamedTuple):
    """A ``JointState``: arrays indexed [joint] (empty when the field is empty)."""

    stamp_ns: int
    frame_id: str
    name: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


class DiagnosticStatusFields(NamedTuple):
    """A ``DiagnosticStatus``: level (0 OK, 1 WARN, 2 ERROR, 3 STALE), texts, and its key-values in order."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: dict[str, str]


class DiagnosticArrayFields(NamedTuple):
    """A ``DiagnosticArray``: its header and statuses."""

    stamp_ns: int
    frame_id: str
    status: tuple[DiagnosticStatusFields, ...]


class _Cursor:
    __slots__ = ("data", "pos")

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[1] != 1:
            raise BagError("not little-endian plain CDR (encapsulation header 00 01 00 00)")
        self.data = memoryview(data)
        self.pos = 4

    def align(self, size: int) -> None:
        rem = (self.pos - 4) % size
        if rem:
            self.pos += size - rem

    def u8(self) -> int:
        value = self.data[self.pos]
        self.pos += 1
        return value

    def u32(self) -> int:
        self.align(4)
        (value,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return value

    def time_ns(self) -> int:
        self.align(4)
        sec, nanosec = _TIME.unpack_from(self.data, self.pos)
        self.pos += 8
        return sec * 1_000_000_000 + nanosec

    def string(self) -> str:
        n = self.u32()
        text = bytes(self.data[self.pos:self.pos + n - 1]).decode("utf-8")
        self.pos += n
        return text

    def doubles(self) -> np.ndarray:
        n = self.u32()
        if n == 0:
            return np.zeros(0)
        self.align(8)
        out = np.frombuffer(self.data, dtype="<f8", count=n, offset=self.pos)
        self.pos += 8 * n
        return out


def _header(c: _Cursor) -> tuple[int, str]:
    return c.time_ns(), c.string()


def read_joint_trajectory(data: bytes) -> Trajectory:
    """Decode ``trajectory_msgs/msg/JointTrajectory`` CDR bytes (points of equal length)."""
    try:
        c = _Cursor(data)
        stamp, frame = _header(c)
        names = tuple(c.string() for _ in range(c.u32()))
        n_points = c.u32()
        t = np.empty(n_points, dtype=np.int64)
        fields: list[list[np.ndarray]] = [[], [], []]
        for i in range(n_points):
            for f in fields:
                f.append(c.doubles())
            c.doubles()                                                   # effort
            t[i] = c.time_ns()
    except (struct.error, ValueError, IndexError) as exc:
        raise BagError(f"cannot decode a JointTrajectory ({exc})") from None
    arrays = [np.array(f) if f and len(f[0]) else np.zeros((n_points, 0)) for f in fields]
    return Trajectory(stamp, frame, names, t, *arrays)


def read_joint_state(data: bytes) -> JointStateArrays:
    """Decode ``sensor_msgs/msg/JointState`` CDR bytes."""
    try:
        c = _Cursor(data)
        stamp, frame = _header(c)
        names = tuple(c.string() for _ in range(c.u32()))
        position, velocity, effort = c.doubles(), c.doubles(), c.doubles()
    except (struct.error, ValueError, IndexError) as exc:
        raise BagError(f"cannot decode a JointState ({exc})") from None
    return JointStateArrays(stamp, frame, names, position.copy(), velocity.copy(), effort.copy())


def read_diagnostic_array(data: bytes) -> DiagnosticArrayFields:
    """Decode ``diagnostic_msgs/msg/DiagnosticArray`` CDR bytes (the node's ``/diagnostics`` and ``/lift_window``)."""
    try:
        c = _Cursor(data)
        stamp, frame = _header(c)
        statuses = []
        for _ in range(c.u32()):
            level = c.u8()
            name, message, hardware_id = c.string(), c.string(), c.string()
            values = {}
            for _ in range(c.u32()):
                key = c.string()
                values[key] = c.string()
            statuses.append(DiagnosticStatusFields(level, name, message, hardware_id, values))
    except (struct.error, ValueError, IndexError) as exc:
        raise BagError(f"cannot decode a DiagnosticArray ({exc})") from None
    return DiagnosticArrayFields(stamp, frame, tuple(statuses))


_STAMP_AND_LENGTH = struct.Struct("<iII")      # header.stamp (sec, nanosec), then the frame_id's length
_XYZ = struct.Struct("<3d")


def read_point_stamped(data: bytes) -> tuple[int, str, float, float, float]:
    """
    Decode ``geometry_msgs/msg/PointStamped`` CDR bytes: (stamp [ns], frame, x, y, z).

    The live node's per-sample decode: the fields at their offsets, without a cursor.
    Raises :class:`.errors.BagError` on bytes that are not a PointStamped (too short, a
    frame id that overruns the message or lacks its terminating NUL, not UTF-8), and
    :class:`.errors.StampError` on a stamp no sensor sends.
    """
    try:
        if len(data) < 4 or data[1] != 1:
            raise BagError("not little-endian plain CDR (encapsulation header 00 01 00 00)")
        sec, nanosec, n = _STAMP_AND_LENGTH.unpack_from(data, 4)
        if n > len(data) - 16:
            raise BagError(f"frame_id length {n} overruns the {len(data)}-byte message")
        if n and data[16 + n - 1] != 0:
            raise BagError("frame_id is not NUL-terminated")
        frame = bytes(data[16:16 + n - 1]).decode("utf-8") if n > 1 else ""
        pos = 16 + n
        pos += -(pos - 4) % 8                     # point: 8-aligned from the end of the encapsulation header
        x, y, z = _XYZ.unpack_from(data, pos)
    except (struct.error, ValueError, IndexError) as exc:     # BagError is a ValueError
        raise BagError(f"cannot decode a PointStamped ({exc})") from None
    if not valid_stamp(sec, nanosec):
        raise StampError(f"header.stamp sec = {sec}, nanosec = {nanosec}: not a time (nanosec must be below 1e9, "
                         "sec not negative)")
    return sec * 1_000_000_000 + nanosec, frame, x, y, z


def read_stamp(data: bytes, offset: int = 0) -> int:
    """
    ``header.stamp`` [ns] of the CDR bytes of a message whose first field is a ``std_msgs/Header``.

    The stamp is the payload's first 8 bytes (int32 sec, uint32 nanosec), read
    in place: the recorder reads it from every message it decimates.  ``offset``:
    the stamp is that many bytes into the payload (4 for the first marker of a
    ``visualization_msgs/MarkerArray``, after the count).
    """
    if len(data) < 12 + offset or data[1] != 1:
        raise BagError("cannot decode a header stamp: not enough bytes of little-endian plain CDR")
    sec, nanosec = _TIME.unpack_from(data, 4 + offset)
    return sec * 1_000_000_000 + nanosec
