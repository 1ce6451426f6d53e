"""
Exact XCDR1 little-endian serialization of rclpy message objects.

Layout (plain CDR, as rmw_fastrtps puts it on the wire in Jazzy):

* a 4-byte encapsulation header ``00 01 00 00`` (CDR_LE, no options);
* every primitive aligned to its own size (1, 2, 4 or 8 bytes), counted from
  the first byte *after* the header, with zero padding;
* a string is a uint32 length that includes the terminating NUL, the UTF-8
  bytes, then the NUL;
* a sequence (bounded or not) is a uint32 element count, then the elements;
  an empty sequence is the count alone (no padding for the element type);
* a fixed array is its elements, with no count;
* a nested message is its fields in order, with no alignment of its own;
* a message with no fields is one zero byte (the ``uint8
  structure_needs_at_least_one_member`` that rosidl adds to an empty struct);
* nothing after the last field (no trailing padding).

Why not :func:`rclpy.serialization.serialize_message`: in Jazzy it returns
the padding bytes uninitialised (non-zero, not deterministic) and, for
messages with sequences, extra trailing bytes, which strict readers such as
``rosbags`` reject.  The bytes a ``raw=True`` subscription receives are
exact, and :func:`serialize` reproduces them (``test/test_bag_cdr.py``).

The message is walked generically through its class introspection
(``get_fields_and_field_types()`` and ``SLOT_TYPES``, whose items are
:mod:`rosidl_parser.definition` types), so any generated message works.
Nothing here needs rclpy to be initialised.  ``wstring`` fields are not
supported (no Jazzy interface this package records uses them).
"""

from __future__ import annotations

import array
import struct
import sys
from typing import Any, Callable

from floating_body_node.bag.errors import BagError

__all__ = ["serialize", "CDR_LE_HEADER"]

#: The XCDR1 little-endian encapsulation header.
CDR_LE_HEADER = b"\x00\x01\x00\x00"

# rosidl BasicType.typename -> (struct code, size)
_PRIMITIVES: dict[str, tuple[str, int]] = {
    "boolean": ("?", 1),
    "octet": ("B", 1),
    "char": ("B", 1),
    "uint8": ("B", 1),
    "int8": ("b", 1),
    "uint16": ("H", 2),
    "int16": ("h", 2),
    "uint32": ("I", 4),
    "int32": ("i", 4),
    "uint64": ("Q", 8),
    "int64": ("q", 8),
    "float": ("f", 4),
    "double": ("d", 8),
}
_STRUCTS = {code: struct.Struct("<" + code) for code, _ in _PRIMITIVES.values()}
_U32 = struct.Struct("<I")
_LITTLE = sys.byteorder == "little"
_ZEROS = bytes(8)

_Writer = Callable[[bytearray, Any], None]
_PLANS: dict[type, list[tuple[str, _Writer]]] = {}


def serialize(msg: Any) -> bytes:
    """
    Serialize an rclpy message to exact XCDR1 little-endian bytes.

    Parameters
    ----------
    msg
        An instance of a generated rclpy message class (e.g.
        ``geometry_msgs.msg.PointStamped()``).

    Returns
    -------
    bytes
        The encapsulation header followed by the CDR payload, byte for byte
        what rmw_fastrtps sends on the wire.

    Raises
    ------
    BagError
        If ``msg`` is not a generated message, or has a field type this
        serializer does not support (``wstring``, ``long double``).

    """
    buf = bytearray(CDR_LE_HEADER)
    _write_message(buf, msg)
    return bytes(buf)


def _pad(buf: bytearray, size: int) -> None:
    # Alignment is relative to the payload, which starts after the 4-byte header.
    rem = (len(buf) - 4) % size
    if rem:
        buf += _ZEROS[: size - rem]


def _write_message(buf: bytearray, msg: Any) -> None:
    cls = type(msg)
    plan = _PLANS.get(cls)
    if plan is None:
        plan = _PLANS[cls] = _make_plan(cls)
    if not plan:
        buf.append(0)
        return
    for name, write in plan:
        write(buf, getattr(msg, name))


def _make_plan(cls: type) -> list[tuple[str, _Writer]]:
    try:
        names = list(cls.get_fields_and_field_types())
        slot_types = cls.SLOT_TYPES
    except AttributeError:
        raise BagError(
            f"{cls.__module__}.{cls.__qualname__} is not a generated ROS message class; "
            "pass an instance of e.g. geometry_msgs.msg.PointStamped") from None
    return [(name, _writer_for(slot, f"{cls.__name__}.{name}"))
            for name, slot in zip(names, slot_types)]


def _writer_for(slot: Any, where: str) -> _Writer:
    from rosidl_parser import definition as d

    if isinstance(slot, d.BasicType):
        return _scalar_writer(slot.typename, where)
    if isinstance(slot, (d.UnboundedString, d.BoundedString)):
        return _write_string
    if isinstance(slot, d.NamespacedType):
        return _write_message
    if isinstance(slot, d.AbstractNestedType):  # Array, BoundedSequence, UnboundedSequence
        counted = isinstance(slot, d.AbstractSequence)
        value_type = slot.value_type
        if isinstance(value_type, d.BasicType):
            elements = _array_writer(value_type.typename, where)
        elif isinstance(value_type, (d.UnboundedString, d.BoundedString)):
            elements = _each(_write_string)
        elif isinstance(value_type, d.NamespacedType):
            elements = _each(_write_message)
        else:
            raise BagError(f"field {where}: element type {value_type!r} is not supported "
                           "by floating_body_node.bag.cdr (wstring is not)")
        if not counted:
            return elements

        def write_sequence(buf: bytearray, value: Any) -> None:
            _pad(buf, 4)
            buf += _U32.pack(len(value))
            if len(value):
                elements(buf, value)
        return write_sequence
    raise BagError(f"field {where}: type {slot!r} is not supported by "
                   "floating_body_node.bag.cdr (wstring is not)")


def _scalar_writer(typename: str, where: str) -> _Writer:
    try:
        code, size = _PRIMITIVES[typename]
    except KeyError:
        raise BagError(f"field {where}: primitive type {typename!r} is not supported "
                       "by floating_body_node.bag.cdr") from None
    packer = _STRUCTS[code]
    if typename in ("octet", "char"):
        def write_byte(buf: bytearray, value: Any) -> None:
            buf += _as_byte(value)
        return write_byte

    def write_scalar(buf: bytearray, value: Any) -> None:
        if size > 1:
            _pad(buf, size)
        buf += packer.pack(value)
    return write_scalar


def _as_byte(value: Any) -> bytes:
    if isinstance(value, (bytes, bytearray)):
        return bytes(value[:1]) if len(value) == 1 else bytes([value[0]])
    if isinstance(value, str):
        return bytes([ord(value)])
    return bytes([int(value)])


def _array_writer(typename: str, where: str) -> _Writer:
    try:
        code, size = _PRIMITIVES[typename]
    except KeyError:
        raise BagError(f"field {where}: primitive type {typename!r} is not supported "
                       "by floating_body_node.bag.cdr") from None
    if typename in ("octet", "char"):
        def write_bytes(buf: bytearray, value: Any) -> None:
            if isinstance(value, (bytes, bytearray)):
                buf += value
            else:
                buf += b"".join(_as_byte(v) for v in value)
        return write_bytes
    dtype = "<" + {"?": "b1"}.get(code, code)
    kind = _kind(code)

    def write_array(buf: bytearray, value: Any) -> None:
        if size > 1:
            _pad(buf, size)
        if isinstance(value, (bytes, bytearray)) and size == 1:
            buf += value
        elif (_LITTLE and isinstance(value, array.array) and value.itemsize == size
              and _kind(value.typecode) == kind):
            buf += value.tobytes()
        elif type(value).__module__ == "numpy":
            buf += value.astype(dtype, copy=False).tobytes()
        else:
            buf += struct.pack(f"<{len(value)}{code}", *value)
    return write_array


def _kind(code: str) -> str:
    # Same kind and itemsize means the same bytes: float, signed or unsigned integer.
    if code in "fd":
        return "float"
    if code == "?":
        return "bool"
    return "signed" if code.islower() else "unsigned"


def _each(write: _Writer) -> _Writer:
    def write_all(buf: bytearray, value: Any) -> None:
        for item in value:
            write(buf, item)
    return write_all


def _write_string(buf: bytearray, value: str) -> None:
    data = value.encode("utf-8")
    _pad(buf, 4)
    buf += _U32.pack(len(data) + 1)
    buf += data
    buf.append(0)
