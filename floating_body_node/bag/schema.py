"""
``ros2msg`` schema text and type hash of a message type, as rosbag2 Jazzy stores them.

The format is the one of rosbag2's ``LocalMessageDefinitionSource::get_full_text``
(``rosbag2_cpp/src/rosbag2_cpp/message_definitions/local_message_definition_source.cpp``,
described in ``rosbag2/docs/message_definition_encoding.md``):

* the root type's ``.msg`` file, verbatim (comments included);
* then, depth first, for each dependency not yet written, in the sorted order
  of the names *as spelled in the parent file* (``std_msgs/Header``, or
  ``pkg/Type`` for a bare ``Type`` of the parent's package): a newline, a line
  of 80 ``=``, a line ``MSG: <name as spelled>``, and that type's text.

Dependencies are found with rosbag2's own regular expression on the raw text,
so the output is byte-identical to what ``ros2 bag record -s mcap`` writes.
The ``.msg`` files are read from the package share directories found by
``ament_index_python`` (set ``AMENT_PREFIX_PATH``).  Results are cached.
"""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path

from floating_body_node.bag.errors import BagError

__all__ = ["message_definition", "type_description_hash", "split_type_name"]

_DELIMITER = "=" * 80 + "\n"
# rosbag2's MSG_FIELD_TYPE_REGEX: "foo_msgs/Bar" in "foo_msgs/Bar[] bar".
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8",
    "int16", "uint16", "int32", "uint32", "int64", "uint64", "string"})
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
_MAX_DEPTH = 50


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """
    Split ``pkg/msg/Type`` (or ``pkg/Type``) into package, namespace and name.

    Parameters
    ----------
    type_name
        A ROS interface name such as ``geometry_msgs/msg/PointStamped``.

    Returns
    -------
    tuple of str
        ``(package, namespace, name)``; the namespace defaults to ``msg``.

    Raises
    ------
    BagError
        If the name is not of either form.

    """
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise BagError(f"message type {type_name!r} is not of the form pkg/msg/Type "
                       "(e.g. geometry_msgs/msg/PointStamped)")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


@functools.lru_cache(maxsize=None)
def _interface_file(type_name: str, suffix: str) -> Path:
    from ament_index_python.packages import (PackageNotFoundError,
                                             get_package_share_directory)
    package, namespace, name = split_type_name(type_name)
    try:
        share = Path(get_package_share_directory(package))
    except (PackageNotFoundError, LookupError, ValueError) as exc:
        raise BagError(f"package {package!r} of message type {type_name!r} is not in the "
                       f"ament index ({exc}); source its install or set AMENT_PREFIX_PATH"
                       ) from None
    path = share / namespace / (name + suffix)
    if not path.is_file():
        raise BagError(f"no {suffix} file for {type_name!r} at {path}; is the type name right?")
    return path


@functools.lru_cache(maxsize=None)
def _msg_text(type_name: str) -> str:
    # newline="" keeps the file's bytes exactly, as rosbag2's istreambuf_iterator does.
    with open(_interface_file(type_name, ".msg"), encoding="utf-8", newline="") as fh:
        return fh.read()


def _dependencies(text: str, package: str) -> list[str]:
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVE_TYPES:
            continue
        found.add(name if "/" in name else f"{package}/{name}")
    # std::set<std::string> order: plain byte-wise sort.
    return sorted(found)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """
    Return the complete ``ros2msg`` definition of a type, as rosbag2 Jazzy writes it.

    Parameters
    ----------
    type_name
        ``pkg/msg/Type``, e.g. ``sensor_msgs/msg/JointState``.

    Returns
    -------
    str
        The root ``.msg`` text followed by every dependency, each behind the
        two-line delimiter (80 ``=``, then ``MSG: pkg/Type``).

    Raises
    ------
    BagError
        If a package or ``.msg`` file cannot be found.

    """
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"reached the maximum depth resolving the definition of {type_name}")
        text = _msg_text(name)
        result = text
        for dep in _dependencies(text, split_type_name(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + _DELIMITER + "MSG: " + dep + "\n" + append(dep, depth - 1)
        return result

    return append(type_name, _MAX_DEPTH)


@functools.lru_cache(maxsize=None)
def type_description_hash(type_name: str) -> str:
    """
    Return the REP-2011 type hash (``RIHS01_<sha256>``) of a type, from its installed ``.json``.

    Parameters
    ----------
    type_name
        ``pkg/msg/Type``.

    Returns
    -------
    str
        The hash string rosbag2 stores as ``type_description_hash``, or ``""``
        if the package ships no type description (as rosbag2 does then).

    """
    try:
        path = _interface_file(type_name, ".json")
    except BagError:
        return ""
    package, namespace, name = split_type_name(type_name)
    full = f"{package}/{namespace}/{name}"
    with open(path, encoding="utf-8") as fh:
        hashes = json.load(fh).get("type_hashes", [])
    for item in hashes:
        if item.get("type_name") == full:
            return str(item.get("hash_string", ""))
    return ""
