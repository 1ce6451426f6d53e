"""
A rosbag2-layout MCAP bag writer that survives a SIGKILL and a full disk.

On disk, as ``ros2 bag record -s mcap`` in Jazzy lays a bag out::

    <directory>/
        metadata.yaml              rosbag2_bagfile_information, version 9
        <dirname>_0.mcap           profile ros2; schemas ros2msg; channels cdr
        <dirname>_1.mcap ...       after a size or duration rollover

Sources the formats were matched against (ros2/rosbag2, jazzy):

* ``rosbag2_storage/include/rosbag2_storage/yaml.hpp`` and ``bag_metadata.hpp``:
  the keys of ``metadata.yaml`` (``version``, ``storage_identifier``,
  ``duration.nanoseconds``, ``starting_time.nanoseconds_since_epoch``,
  ``message_count``, ``topics_with_message_count[].topic_metadata`` with
  ``name``/``type``/``serialization_format``/``offered_qos_profiles``/
  ``type_description_hash``, ``compression_format``, ``compression_mode``,
  ``relative_file_paths``, ``files[]``, ``custom_data``, ``ros_distro``);
* ``rosbag2_storage/src/rosbag2_storage/qos.cpp``: version 9 writes
  ``offered_qos_profiles`` as a YAML list with policy *names* (``keep_last``,
  ``reliable``, ``volatile``, ``automatic``) and ``{sec, nsec}`` durations;
  the MCAP channel metadata holds the same list dumped as a YAML string;
* ``rosbag2_storage_mcap/src/mcap_storage.cpp``: profile ``ros2``, one schema
  per type (encoding ``ros2msg``, see :mod:`.schema`), one channel per topic
  (encoding ``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``),
  ``log_time`` = ``publish_time`` = the receive time, and a ``rosbag2``
  metadata record ``{ROS_DISTRO: jazzy}`` at the end of each file.

MCAP's chunk zstd is a storage option in rosbag2, not rosbag2 compression, so
``compression_format`` and ``compression_mode`` stay empty, as there.

Crash safety: the open chunk is closed, written and ``fsync``-ed at least every
``flush_interval_s`` (also by a background thread when no message arrives) and
whenever it reaches ``chunk_size`` bytes, and ``metadata.yaml`` is rewritten
atomically (temporary file, ``fsync``, ``rename``) then, at open and at each
rollover.  After a SIGKILL the last file has no summary or footer, but every
chunk up to the last flush is complete; :class:`.reader.BagReader` reads it.
On a write error (e.g. ``ENOSPC``) the file is cut back to the end of the last
complete chunk, so what was already flushed stays readable, and
:class:`~.errors.BagError` says what to do.

Times are integer nanoseconds (``log_time_ns``), in any order (MCAP allows it).

Records: every MCAP record is encoded here, with the layouts of :mod:`.mcap_layout`
(https://mcap.dev/spec), in the order ``mcap.writer.Writer`` writes them: magic and
Header; Schema and Channel records inside the chunk that holds their first
messages; each Chunk followed by its MessageIndex records; the rosbag2 Metadata
record; DataEnd; the summary (Schemas, Channels, Statistics, ChunkIndexes, an
empty AttachmentIndex group, MetadataIndexes, then a SummaryOffset per group);
Footer and magic.  The file is byte for byte what that Writer writes for the
same messages and chunk boundaries (``test/test_bag_fast_path.py``).

Speed: :meth:`BagWriter.write` encodes the Message record itself (one
``struct.pack`` into the open chunk's ``bytearray``) and keeps each channel's
message index as a flat list; a closed chunk is compressed, ``crc32``-ed and
written with its MessageIndex records, and its ChunkIndex and counts are kept
for the summary: ~1 us a message of Python instead of ~6 us through
``Writer.add_message``.
"""

from __future__ import annotations

import errno
import io
import os
import struct
import threading
import time
import zlib
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from floating_body_node import __version__
from floating_body_node.bag.errors import BagError
from floating_body_node.bag import mcap_layout as rec
from floating_body_node.bag.mcap_layout import (CHUNK_HEAD, INDEX_HEAD, MESSAGE_FIXED, MESSAGE_HEAD,
                                                OP_CHUNK, OP_MESSAGE, OP_MESSAGE_INDEX, U64)
from floating_body_node.bag.schema import message_definition, type_description_hash

__all__ = ["BagWriter", "default_qos_profiles", "METADATA_VERSION"]

#: The ``metadata.yaml`` version rosbag2 Jazzy writes.
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
# RMW_DURATION_INFINITE as a Fast DDS endpoint reports it in Jazzy.
_INFINITE = {"sec": 9223372036, "nsec": 854775807}
_COMPRESSIONS = ("zstd", "lz4", "none")
# metadata.yaml is rewritten at every chunk; libyaml's emitter writes the same text as
# PyYAML's pure-Python one (checked in test_bag_fast_path) about 5x faster.
_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

# MCAP records written here rather than through mcap.writer.Writer.add_message, whose
# per-message Python path (a Message dataclass, a RecordBuilder, a MessageIndex object)
# cost ~15 us a message, and which has no public way to append a chunk built elsewhere;
# their layouts are in .mcap_layout.


def default_qos_profiles() -> list[dict[str, Any]]:
    """
    Return the offered QoS recorded when none is given: rclpy's default publisher profile.

    Returns
    -------
    list of dict
        One profile (keep_last 10, reliable, volatile, automatic liveliness,
        infinite deadline/lifespan/lease) in rosbag2's version 9 form.

    """
    return [{
        "history": "keep_last",
        "depth": 10,
        "reliability": "reliable",
        "durability": "volatile",
        "deadline": dict(_INFINITE),
        "lifespan": dict(_INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(_INFINITE),
        "avoid_ros_namespace_conventions": False,
    }]


def _qos_to_dict(profile: Any) -> dict[str, Any]:
    """One QoS profile (a dict in rosbag2 v9 form or an rclpy ``QoSProfile``) as a dict."""
    if isinstance(profile, Mapping):
        return dict(profile)

    def duration(value: Any) -> dict[str, int]:
        ns = int(value.nanoseconds)
        if ns == 0:
            return {"sec": 0, "nsec": 0}
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    def name(policy: Any) -> str:
        return str(policy.name).lower()

    try:
        return {
            "history": name(profile.history),
            "depth": int(profile.depth),
            "reliability": name(profile.reliability),
            "durability": name(profile.durability),
            "deadline": duration(profile.deadline),
            "lifespan": duration(profile.lifespan),
            "liveliness": name(profile.liveliness),
            "liveliness_lease_duration": duration(profile.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
        }
    except AttributeError:
        raise BagError(f"offered QoS profile {profile!r} is neither a dict in rosbag2 form "
                       "nor an rclpy.qos.QoSProfile") from None


class _File:
    """An unbuffered output file that knows its size and its last durable offset."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.raw = _open_raw(path)
        self.position = 0
        self.durable = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = self.raw.write(view)
            if n is None or n <= 0:
                raise OSError(errno.EIO, "short write", str(self.path))
            self.position += n
            view = view[n:]
        return len(data)

    def tell(self) -> int:
        return self.position

    def sync(self) -> None:
        self.raw.flush()
        os.fsync(self.raw.fileno())
        self.durable = self.position

    def rollback(self) -> None:
        """Cut the file back to the end of the last durable record."""
        try:
            os.ftruncate(self.raw.fileno(), self.durable)
            os.lseek(self.raw.fileno(), self.durable, os.SEEK_SET)
            os.fsync(self.raw.fileno())
        except OSError:
            pass
        self.position = self.durable

    def close(self) -> None:
        self.raw.close()


def _open_raw(path: Path) -> io.RawIOBase:
    # A seam for tests that need a file which fails like a full disk.
    return open(path, "xb", buffering=0)


class _Topic:
    def __init__(self, name: str, type_name: str, qos: list[dict[str, Any]]) -> None:
        self.name = name
        self.type_name = type_name
        self.qos = qos
        self.qos_yaml = yaml.safe_dump(qos, sort_keys=False, default_flow_style=False)
        self.type_hash = type_description_hash(type_name)
        self.count = 0          # messages in complete, flushed chunks (all files)
        self.channel_id = 0     # in the current file
        # The open chunk's message index of this channel, flat: log_time, offset, ...
        self.index: list[int] = []

    @property
    def pending(self) -> int:
        """Messages in the open chunk."""
        return len(self.index) // 2


class _FileStats:
    def __init__(self, path: str) -> None:
        self.path = path
        self.count = 0          # messages in complete, flushed chunks of this file
        self.start = None
        self.end = None

    def commit(self, count: int, start: int, end: int) -> None:
        if count:
            self.count += count
            self.start = start if self.start is None else min(self.start, start)
            self.end = end if self.end is None else max(self.end, end)


class _Chunk:
    """The open chunk: its records (uncompressed) and what its Chunk record and indexes need."""

    __slots__ = ("buffer", "count", "start", "end", "channels")

    def __init__(self) -> None:
        self.buffer = bytearray()   # Schema, Channel and Message records
        self.count = 0              # Message records in it
        self.start = 0              # least / greatest log time (valid if count)
        self.end = 0
        self.channels: list[_Topic] = []  # topics with messages, in order of first message

    def reset(self) -> None:
        self.buffer = bytearray()
        self.count = 0
        self.start = self.end = 0
        for topic in self.channels:
            topic.index = []
        self.channels = []


class BagWriter:
    """
    Write a rosbag2 (Jazzy, MCAP storage) bag directory from serialized CDR messages.

    Parameters
    ----------
    directory
        The bag directory to create; it must not exist or be empty.
    storage_id
        Only ``'mcap'``.
    compression
        Chunk compression: ``'zstd'`` (default), ``'lz4'`` or ``'none'``.
    max_file_size_bytes
        Start a new ``.mcap`` file once the current one holds at least this
        many bytes (0: never).  Checked after each complete chunk, so files
        overshoot by up to one compressed chunk, as with rosbag2.
    max_duration_s
        Start a new file once a message's log time is this far past the first
        log time of the current file (0: never).
    flush_interval_s
        Close the open chunk, write and ``fsync`` it and rewrite
        ``metadata.yaml`` at least this often (0: only at ``chunk_size`` and
        at :meth:`close`).  A SIGKILL loses at most about this much data.
    chunk_size
        Uncompressed size at which a chunk is closed early [bytes].
    custom_data
        String pairs for ``metadata.yaml``'s ``custom_data`` (e.g. the wave heading of a wave bag).

    Raises
    ------
    BagError
        If the directory exists and is not empty, cannot be created or
        written, or an option is out of range.

    Examples
    --------
    >>> with BagWriter("run_01") as bag:                     # doctest: +SKIP
    ...     bag.add_topic("/vessel/point", "geometry_msgs/msg/PointStamped")
    ...     bag.write_message("/vessel/point", msg, log_time_ns=t_ns)

    """

    def __init__(self, directory: str | os.PathLike, *, storage_id: str = "mcap",
                 compression: str = "zstd", max_file_size_bytes: int = 0,
                 max_duration_s: float = 0.0, flush_interval_s: float = 1.0,
                 chunk_size: int = 1024 * 1024, custom_data: Mapping[str, str] | None = None) -> None:
        if storage_id != "mcap":
            raise BagError(f"storage_id {storage_id!r} is not supported; use 'mcap'")
        if compression not in _COMPRESSIONS:
            raise BagError(f"compression {compression!r} is not one of {_COMPRESSIONS}")
        if max_file_size_bytes < 0 or max_duration_s < 0 or flush_interval_s < 0:
            raise BagError("max_file_size_bytes, max_duration_s and flush_interval_s must be "
                           ">= 0 (0 disables)")
        if chunk_size <= 0:
            raise BagError(f"chunk_size must be positive, got {chunk_size}")
        self.directory = Path(directory)
        self.compression = compression
        self.max_file_size_bytes = int(max_file_size_bytes)
        self.max_duration_ns = int(round(max_duration_s * 1e9))
        self.flush_interval_s = float(flush_interval_s)
        self.chunk_size = int(chunk_size)
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()} or None
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._files: list[_FileStats] = []
        self._lock = threading.RLock()
        self._failed: BagError | None = None
        self._closed = False
        self._last_flush = time.monotonic()
        self._prepare_directory()
        self._file: _File | None = None
        self._summary = rec.Summary()
        self._open_file()
        self._write_metadata()
        self._stop = threading.Event()
        self._flusher = None
        if self.flush_interval_s > 0:
            self._flusher = threading.Thread(target=self._flush_loop, daemon=True,
                                             name=f"bag-flush:{self.directory.name}")
            self._flusher.start()

    # ------------------------------------------------------------------ public API

    def add_topic(self, name: str, type_name: str,
                  offered_qos_profiles: Sequence[Any] | None = None) -> None:
        """
        Register a topic (a channel, and its type's schema if new).

        Parameters
        ----------
        name
            Topic name, e.g. ``/vessel/joint_states``.
        type_name
            ``pkg/msg/Type``, e.g. ``sensor_msgs/msg/JointState``.
        offered_qos_profiles
            The publishers' QoS: dicts in rosbag2 version 9 form or rclpy
            ``QoSProfile`` objects; default :func:`default_qos_profiles`.

        Raises
        ------
        BagError
            If the topic exists with another type, or the type's ``.msg``
            files cannot be found.

        """
        with self._lock:
            self._check_open()
            if name in self._topics:
                if self._topics[name].type_name != type_name:
                    raise BagError(f"topic {name!r} was added as {self._topics[name].type_name}, "
                                   f"not {type_name}; use another topic name")
                return
            qos = ([_qos_to_dict(p) for p in offered_qos_profiles]
                   if offered_qos_profiles is not None else default_qos_profiles())
            message_definition(type_name)  # fail here, not at the next rollover
            topic = _Topic(name, type_name, qos)
            self._guarded(lambda: self._register(topic))
            self._topics[name] = topic
            self._write_metadata()

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """
        Write one serialized (CDR, with encapsulation header) message.

        Parameters
        ----------
        topic
            A topic registered with :meth:`add_topic`.
        data
            The message bytes, e.g. from :func:`.cdr.serialize` or a ``raw=True``
            subscription.
        log_time_ns
            Receive time [ns since the epoch]; any order is allowed.
        publish_time_ns
            Publish time [ns]; defaults to ``log_time_ns`` (as rosbag2 writes).

        Raises
        ------
        BagError
            For an unknown topic, a negative time, a write error (disk full),
            or a writer that is closed or failed earlier.

        """
        # The hot path: one struct.pack and two bytearray appends; the Message record
        # is encoded here and its index entry kept in the topic (see _write_chunk).
        with self._lock:
            if self._failed is not None or self._closed:
                self._check_open()
            info = self._topics.get(topic)
            if info is None:
                raise BagError(f"topic {topic!r} was not added; call add_topic({topic!r}, "
                               "'pkg/msg/Type') before writing to it")
            log_time_ns = int(log_time_ns)
            publish_time_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
            if log_time_ns < 0 or publish_time_ns < 0:
                raise BagError(f"times must be >= 0 ns, got log {log_time_ns}, "
                               f"publish {publish_time_ns}")
            if type(data) is not bytes:
                data = bytes(data)
            chunk = self._chunk
            if self.max_duration_ns and (chunk.count or self._files[-1].count) and (
                    log_time_ns - self._file_start() >= self.max_duration_ns):
                self._guarded(self._rollover)
                chunk = self._chunk
            buffer = chunk.buffer
            index = info.index
            if not index:
                chunk.channels.append(info)
            index.append(log_time_ns)
            index.append(len(buffer))
            buffer += MESSAGE_HEAD.pack(OP_MESSAGE, MESSAGE_FIXED + len(data),
                                        info.channel_id, 0, log_time_ns, publish_time_ns)
            buffer += data
            if chunk.count:
                if log_time_ns < chunk.start:
                    chunk.start = log_time_ns
                elif log_time_ns > chunk.end:
                    chunk.end = log_time_ns
            else:
                chunk.start = chunk.end = log_time_ns
            chunk.count += 1
            if len(buffer) >= self.chunk_size or (
                    self.flush_interval_s > 0 and
                    time.monotonic() - self._last_flush >= self.flush_interval_s):
                self._guarded(self._commit_chunk)

    def write_message(self, topic: str, msg: Any, log_time_ns: int) -> None:
        """
        Serialize an rclpy message with :func:`.cdr.serialize` and write it.

        Parameters
        ----------
        topic
            A registered topic.
        msg
            An rclpy message of the topic's type.
        log_time_ns
            Receive time [ns].

        """
        from floating_body_node.bag.cdr import serialize
        self.write(topic, serialize(msg), log_time_ns)

    def flush(self) -> None:
        """Close the open chunk, ``fsync`` it and rewrite ``metadata.yaml`` now."""
        with self._lock:
            self._check_open()
            self._guarded(self._commit_chunk)

    def close(self) -> None:
        """
        Finish the current file (summary, footer), write ``metadata.yaml``, stop.

        After a failure the last file is left as it was cut back (no footer,
        every flushed chunk intact) and only ``metadata.yaml`` is rewritten.
        """
        if self._flusher is not None:
            self._stop.set()
            self._flusher.join()
            self._flusher = None
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                if self._failed is None:
                    self._guarded(self._finish_file)
            finally:
                if self._file is not None:
                    self._file.close()
                    self._file = None
                self._write_metadata()
            if self._failed is not None:
                raise self._failed

    @property
    def message_count(self) -> int:
        """Messages written so far (flushed or in the open chunk)."""
        with self._lock:
            return sum(t.count + t.pending for t in self._topics.values())

    @property
    def relative_file_paths(self) -> list[str]:
        """List the ``.mcap`` files of the bag so far, relative to its directory."""
        return [f.path for f in self._files]

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            self.close()
        except BagError:
            if exc_type is None:
                raise

    # ------------------------------------------------------------------ internals

    def _check_open(self) -> None:
        if self._failed is not None:
            raise BagError(f"the bag writer of {self.directory} failed earlier and writes no "
                           f"more ({self._failed}); data flushed before that is intact")
        if self._closed:
            raise BagError(f"the bag {self.directory} is closed; open a new BagWriter")

    def _guarded(self, action) -> Any:
        try:
            return action()
        except OSError as exc:
            if self._file is not None:
                self._file.rollback()
            self._discard_pending()
            if exc.errno in (errno.ENOSPC, errno.EDQUOT):
                what = (f"the disk holding {self.directory} is full ({exc.strerror}); free "
                        "space or record to another disk, and/or set max_file_size_bytes")
            else:
                what = f"writing {self.directory} failed: {exc}"
            self._failed = BagError(
                f"{what}. The bag was cut back to its last complete chunk; "
                f"{sum(t.count for t in self._topics.values())} messages flushed before "
                "the error stay readable")
            try:
                self._write_metadata()
            except BagError:
                pass
            raise self._failed from exc

    def _discard_pending(self) -> None:
        self._chunk.reset()

    def _prepare_directory(self) -> None:
        path = self.directory
        if path.exists():
            if not path.is_dir():
                raise BagError(f"bag output {path} exists and is a file; choose a directory "
                               "path that does not exist")
            if any(path.iterdir()):
                raise BagError(f"bag output directory {path} exists and is not empty; choose "
                               "a new directory (rosbag2 refuses to overwrite too) or remove it")
        try:
            path.mkdir(parents=True, exist_ok=True)
            probe = path / ".write_test"
            with open(probe, "wb") as fh:
                fh.write(b"\0")
            probe.unlink()
        except OSError as exc:
            raise BagError(f"cannot create or write the bag directory {path} ({exc}); choose "
                           "a writable location or fix its permissions") from None

    def _file_start(self) -> int:
        stats, chunk = self._files[-1], self._chunk
        starts = [stats.start] if stats.start is not None else []
        if chunk.count:
            starts.append(chunk.start)
        return min(starts)

    def _open_file(self) -> None:
        name = f"{self.directory.name}_{len(self._files)}.mcap"
        if self.compression == "zstd":
            try:
                import zstandard
            except ImportError:
                raise BagError("compression 'zstd' needs the zstandard package; install it "
                               "(pip install zstandard) or use compression='none'") from None
            # What mcap's Writer does per chunk (zstandard.compress, level 3).
            self._compress = zstandard.ZstdCompressor(level=3).compress
        elif self.compression == "lz4":
            try:
                import lz4.frame
            except ImportError:
                raise BagError("compression 'lz4' needs the lz4 package; install it "
                               "(pip install lz4) or use compression='zstd'") from None
            self._compress = lz4.frame.compress
        try:
            self._file = _File(self.directory / name)
        except OSError as exc:
            raise BagError(f"cannot create {self.directory / name} ({exc}); check the "
                           "directory and free space") from None
        self._chunk = _Chunk()
        self._summary = rec.Summary()
        self._files.append(_FileStats(name))
        self._schema_ids = {}
        self._file.write(rec.MAGIC + rec.header("ros2", f"floating_body_node {__version__}"))
        for topic in self._topics.values():
            self._register(topic)
        self._file.sync()

    def _register(self, topic: _Topic) -> None:
        """
        Give the topic a channel (and its type a schema) in the current file.

        The Schema/Channel records go into the open chunk, ahead of their messages, and
        into the summary.
        """
        summary = self._summary
        schema_id = self._schema_ids.get(topic.type_name)
        if schema_id is None:
            schema_id = len(summary.schemas) + 1
            record = rec.schema(schema_id, topic.type_name, "ros2msg",
                                message_definition(topic.type_name).encode("utf-8"))
            summary.schemas.append(record)
            self._chunk.buffer += record
            self._schema_ids[topic.type_name] = schema_id
        topic.channel_id = len(summary.channels) + 1
        record = rec.channel(topic.channel_id, schema_id, topic.name, "cdr",
                             {"offered_qos_profiles": topic.qos_yaml,
                              "topic_type_hash": topic.type_hash})
        summary.channels.append(record)
        self._chunk.buffer += record

    def _write_chunk(self) -> None:
        """
        Write the open chunk (if it holds a message) and its message indexes.

        The same records, in the same order, as ``mcap.writer.Writer`` writes: the
        Chunk (compressed records, crc32 of the uncompressed ones), one MessageIndex
        per channel in the order of its first message in the chunk; then the chunk's
        ChunkIndex and counts go into the summary.
        """
        chunk = self._chunk
        if not chunk.count:
            return
        records = bytes(chunk.buffer)
        if self.compression == "zstd":
            name, data = b"zstd", self._compress(records)
        elif self.compression == "lz4":
            name, data = b"lz4", self._compress(records)
        else:
            name, data = b"", records
        head = CHUNK_HEAD.pack(OP_CHUNK, 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(data),
                               chunk.start, chunk.end, len(records), zlib.crc32(records),
                               len(name))
        head += name + U64.pack(len(data))
        chunk_start = self._file.tell()
        chunk_length = len(head) + len(data)
        indexes = bytearray()
        offsets = []
        for topic in chunk.channels:
            entries = topic.index
            offsets.append((topic.channel_id, chunk_start + chunk_length + len(indexes)))
            indexes += INDEX_HEAD.pack(OP_MESSAGE_INDEX, 2 + 4 + 8 * len(entries),
                                       topic.channel_id, 8 * len(entries))
            indexes += struct.pack(f"<{len(entries)}Q", *entries)
        self._file.write(head)
        self._file.write(data)
        self._file.write(indexes)
        # Only a chunk that is on disk goes into the summary.
        summary = self._summary
        summary.add_chunk(rec.chunk_index(chunk.start, chunk.end, chunk_start, chunk_length, offsets,
                                          len(indexes), name.decode(), len(data), len(records)),
                          chunk.count, chunk.start, chunk.end)
        counts = summary.channel_message_counts
        for topic in chunk.channels:
            counts[topic.channel_id] = counts.get(topic.channel_id, 0) + topic.pending

    def _commit_open_chunk(self) -> None:
        """
        Write the open chunk, fsync, and count its messages as flushed.

        A chunk without messages is not written and keeps its Schema/Channel
        records for the next one (as mcap's Writer does).
        """
        self._write_chunk()
        self._file.sync()
        chunk = self._chunk
        if chunk.count:
            for topic in chunk.channels:
                topic.count += topic.pending
            self._files[-1].commit(chunk.count, chunk.start, chunk.end)
            chunk.reset()

    def _commit_chunk(self) -> None:
        """Write the open chunk, fsync, count it, rewrite metadata.yaml; maybe roll over."""
        self._last_flush = time.monotonic()
        self._commit_open_chunk()
        if self.max_file_size_bytes and self._file.position >= self.max_file_size_bytes:
            self._rollover()
        else:
            self._write_metadata()

    def _finish_file(self) -> None:
        """
        Close the file's data section (the rosbag2 Metadata record), write its summary and footer.

        The summary crc covers the summary section and the footer up to the crc; the data
        section's crc is not computed (DataEnd 0), as mcap's Writer leaves it by default.
        """
        self._commit_open_chunk()
        summary, file = self._summary, self._file
        record = rec.metadata("rosbag2", {"ROS_DISTRO": ROS_DISTRO})
        summary.metadata_indexes.append(rec.metadata_index(file.tell(), len(record), "rosbag2"))
        summary.metadata_count += 1
        file.write(record + rec.data_end())
        summary_start = file.tell()
        section, offset_start = summary.encode(summary_start)
        head = rec.FOOTER_HEAD.pack(rec.OP_FOOTER, 8 + 8 + 4, summary_start, offset_start)
        crc = zlib.crc32(head, zlib.crc32(section))
        file.write(section + rec.footer(summary_start, offset_start, crc) + rec.MAGIC)
        file.sync()

    def _rollover(self) -> None:
        self._finish_file()
        self._file.close()
        self._file = None
        self._open_file()
        self._write_metadata()

    def _flush_loop(self) -> None:
        while not self._stop.wait(self.flush_interval_s / 4):
            with self._lock:
                if self._closed or self._failed is not None:
                    return
                due = time.monotonic() - self._last_flush >= self.flush_interval_s
                if due and self._chunk.count:
                    try:
                        self._guarded(self._commit_chunk)
                    except BagError:
                        return

    def _metadata(self) -> dict[str, Any]:
        files = []
        for f in self._files:
            start = f.start if f.start is not None else 0
            end = f.end if f.end is not None else start
            files.append({"path": f.path,
                          "starting_time": {"nanoseconds_since_epoch": start},
                          "duration": {"nanoseconds": end - start},
                          "message_count": f.count})
        starts = [f.start for f in self._files if f.start is not None]
        ends = [f.end for f in self._files if f.end is not None]
        start = min(starts) if starts else 0
        end = max(ends) if ends else start
        return {"rosbag2_bagfile_information": {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(t.count for t in self._topics.values()),
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type_name,
                                    "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos,
                                    "type_description_hash": t.type_hash},
                 "message_count": t.count}
                for t in self._topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path for f in self._files],
            "files": files,
            "custom_data": self.custom_data,
            "ros_distro": ROS_DISTRO,
        }}

    def _write_metadata(self) -> None:
        """Atomically replace metadata.yaml (temporary file, fsync, rename, fsync dir)."""
        text = yaml.dump(self._metadata(), Dumper=_YAML_DUMPER, sort_keys=False,
                         default_flow_style=False)
        final = self.directory / "metadata.yaml"
        tmp = self.directory / ".metadata.yaml.tmp"
        try:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, final)
            fd = os.open(self.directory, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            try:
                tmp.unlink()
            except OSError:
                pass
            raise BagError(f"cannot write {final} ({exc}); free space on that disk — the "
                           "previous metadata.yaml is left in place") from exc
