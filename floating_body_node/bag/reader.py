"""
Read rosbag2-layout MCAP bags (a directory, or a single ``.mcap`` file), also unfinished ones.

A file with a summary is read through its chunk indexes, in log-time order:
each chunk that holds a wanted channel is read and decompressed once, its
Message records are parsed here (``struct``, no record objects), and the
chunks' messages are merged lazily on (log time, chunk offset, position in the
chunk) -- the order of ``mcap``'s ``iter_messages(log_time_order=True)``, at a
tenth of its cost (its queue compares Python wrappers per message).  A file
without one (the last file of a bag whose recorder was SIGKILLed, or
cut back after a full disk) is read with the ``mcap`` library's streaming
reader, record by record, up to the first incomplete record; what was
recovered is in :attr:`BagReader.recovery`.  Messages of all files are merged
in log-time order.  Times are integer nanoseconds.
"""

from __future__ import annotations

import heapq
import functools
import importlib
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

import yaml

from floating_body_node.bag.errors import BagError
from floating_body_node.bag.mcap_layout import CHUNK_HEAD, MESSAGE_HEAD, OP_CHUNK, OP_MESSAGE, RECORD_HEAD, U64
from floating_body_node.bag.schema import split_type_name

__all__ = ["BagReader", "FileRecovery"]

Message = tuple[str, str, bytes, int]


@dataclass
class FileRecovery:
    """
    What was read from a file that has no summary (an unfinished recording).

    Attributes
    ----------
    path
        The ``.mcap`` file.
    message_count
        Complete messages recovered.
    truncated
        True if the file ended inside a record (the bytes after the last
        complete record are ignored).
    error
        The reader's message at the point it stopped, if it did.

    """

    path: Path
    message_count: int = 0
    truncated: bool = False
    error: str = ""


@dataclass
class _McapFile:
    path: Path
    has_summary: bool
    channels: dict[int, tuple[str, str]] = field(default_factory=dict)  # id -> (topic, type)
    chunk_indexes: list = field(default_factory=list)                   # mcap ChunkIndex records
    counts: dict[int, int] | None = None                                # channel id -> messages (statistics)


class BagReader:
    """
    A rosbag2 bag (directory with ``metadata.yaml``, or one ``.mcap`` file).

    Parameters
    ----------
    path
        The bag directory or an ``.mcap`` file.

    Raises
    ------
    BagError
        If the path holds no ``.mcap`` file, or a file is not MCAP at all.

    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.metadata: dict[str, Any] | None = None
        if self.path.is_dir():
            meta = self.path / "metadata.yaml"
            if meta.is_file():
                with open(meta, encoding="utf-8") as fh:
                    self.metadata = (yaml.safe_load(fh) or {}).get("rosbag2_bagfile_information")
            names = (self.metadata or {}).get("relative_file_paths") or sorted(
                p.name for p in self.path.glob("*.mcap"))
            paths = [self.path / n for n in names]
            # Files a crashed writer created after its last metadata.yaml.
            extra = sorted(set(self.path.glob("*.mcap")) - set(paths), key=_file_index)
            paths = [p for p in paths if p.is_file()] + extra
        elif self.path.is_file():
            paths = [self.path]
        else:
            raise BagError(f"bag {self.path} does not exist")
        if not paths:
            raise BagError(f"bag {self.path} holds no .mcap file")
        self.recovery: list[FileRecovery] = []
        self._files = [self._scan(p) for p in paths]

    # ------------------------------------------------------------------ public API

    def topics(self) -> dict[str, str]:
        """Topics and their types, ``{name: 'pkg/msg/Type'}``, over all files."""
        out: dict[str, str] = {}
        for f in self._files:
            for topic, type_name in f.channels.values():
                out.setdefault(topic, type_name)
        return out

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[Message]:
        """
        Iterate ``(topic, type_name, data, log_time_ns)`` in log-time order across files.

        Parameters
        ----------
        topics
            Only these topics (default: all).

        Yields
        ------
        tuple
            Topic name, ``pkg/msg/Type``, CDR bytes, log time [ns].

        """
        wanted = None if topics is None else set(topics)
        streams = [self._iter_file(i, f, wanted) for i, f in enumerate(self._files)]
        if len(streams) == 1:
            for _, _, item in streams[0]:
                yield item
            return
        for _, _, item in heapq.merge(*streams, key=lambda x: (x[0], x[1])):
            yield item

    def message_count(self, topics: Iterable[str] | None = None) -> int:
        """
        How many messages :meth:`messages` yields for ``topics`` (default: all).

        From the files' statistics where they have a summary; a file without
        one (an unfinished recording) is read through.
        """
        wanted = None if topics is None else set(topics)
        count = 0
        for i, f in enumerate(self._files):
            if f.counts is not None:
                count += sum(n for cid, n in f.counts.items()
                             if wanted is None or f.channels.get(cid, ("",))[0] in wanted)
            else:
                count += sum(1 for _ in self._iter_file(i, f, wanted))
        return count

    @staticmethod
    def deserialize(type_name: str, data: bytes) -> Any:
        """
        Turn CDR bytes into an rclpy message with ``rclpy.serialization``.

        Parameters
        ----------
        type_name
            ``pkg/msg/Type``.
        data
            CDR bytes with the encapsulation header.

        Returns
        -------
        object
            An instance of the rclpy message class.

        """
        from rclpy.serialization import deserialize_message
        return deserialize_message(data, message_class(type_name))

    # ------------------------------------------------------------------ internals

    def _scan(self, path: Path) -> _McapFile:
        from mcap.exceptions import McapError
        from mcap.reader import SeekingReader

        with open(path, "rb") as fh:
            try:
                summary = SeekingReader(fh).get_summary()
            except (McapError, struct.error, ValueError, EOFError, OSError):
                summary = None
            if summary is not None:
                mf = _McapFile(path, True, chunk_indexes=list(summary.chunk_indexes))
                for cid, ch in summary.channels.items():
                    schema = summary.schemas.get(ch.schema_id)
                    mf.channels[cid] = (ch.topic, schema.name if schema else "")
                if summary.statistics is not None:
                    mf.counts = dict(summary.statistics.channel_message_counts)
                return mf
        mf = _McapFile(path, False)
        rec = FileRecovery(path)
        for _ in self._stream(mf, rec, None, collect_channels=True):
            rec.message_count += 1
        self.recovery.append(rec)
        return mf

    def _stream(self, mf: _McapFile, rec: FileRecovery | None, wanted: set[str] | None,
                collect_channels: bool = False) -> Iterator[tuple[int, Message]]:
        from mcap.exceptions import McapError
        from mcap.records import Channel, Footer, Message as McapMessage, Schema
        from mcap.stream_reader import StreamReader

        schemas: dict[int, str] = {}
        size = mf.path.stat().st_size
        with open(mf.path, "rb") as fh:
            reader = StreamReader(fh, skip_magic=False)
            complete = 0  # end of the last complete top-level record
            try:
                for record in reader.records:
                    complete = fh.tell()
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        entry = (record.topic, schemas.get(record.schema_id, ""))
                        if collect_channels:
                            mf.channels.setdefault(record.id, entry)
                    elif isinstance(record, McapMessage):
                        topic, type_name = mf.channels.get(record.channel_id, ("", ""))
                        if wanted is None or topic in wanted:
                            yield record.log_time, (topic, type_name, bytes(record.data),
                                                    record.log_time)
                    elif isinstance(record, Footer):
                        break
            except (McapError, struct.error, ValueError, EOFError) as exc:
                # The streaming reader stops at the end of an unfinished file.
                self._note_stop(rec, exc, complete, size)
            except Exception as exc:  # zstd/lz4 errors on a cut chunk have their own types
                self._note_stop(rec, exc, complete, size)

    @staticmethod
    def _note_stop(rec: FileRecovery | None, exc: Exception, complete: int, size: int) -> None:
        if rec is None:
            return
        # Ending exactly after a complete record is a clean (if footerless) end.
        rec.truncated = complete < size
        rec.error = f"{type(exc).__name__}: {exc}".rstrip(": ")

    def _iter_file(self, index: int, mf: _McapFile, wanted: set[str] | None
                   ) -> Iterator[tuple[int, int, Message]]:
        if mf.has_summary and mf.chunk_indexes:
            for log_time, msg in self._iter_indexed(mf, wanted):
                yield log_time, index, msg
        elif mf.has_summary:
            # A summary without chunk indexes (unchunked messages): mcap reads it linearly.
            from mcap.reader import make_reader
            with open(mf.path, "rb") as fh:
                reader = make_reader(fh)
                for schema, channel, message in reader.iter_messages(
                        topics=None if wanted is None else list(wanted), log_time_order=True):
                    yield message.log_time, index, (
                        channel.topic, schema.name if schema else "", bytes(message.data),
                        message.log_time)
        else:
            # An unfinished file has no index to order by: sort what was recovered.
            items = sorted(self._stream(mf, None, wanted), key=lambda x: x[0])
            for log_time, msg in items:
                yield log_time, index, msg

    def _iter_indexed(self, mf: _McapFile, wanted: set[str] | None) -> Iterator[tuple[int, Message]]:
        """
        Yield the messages of a file with chunk indexes, in (log time, chunk offset, position) order.

        A chunk is read when the next message could come from it (its start time
        is not after the earliest message waiting), so memory holds the chunks
        that overlap in time, not the file.
        """
        ids = {cid for cid, (topic, _) in mf.channels.items() if wanted is None or topic in wanted}
        # a chunk without message indexes may hold any channel (mcap's rule)
        chunks = sorted((c for c in mf.chunk_indexes
                         if not c.message_index_offsets or not ids.isdisjoint(c.message_index_offsets)),
                        key=lambda c: (c.message_start_time, c.chunk_start_offset))
        channels = mf.channels
        runs: list = []     # heap of [log time, chunk offset, position, messages]: one per open chunk
        with open(mf.path, "rb") as fh:
            i = 0
            while i < len(chunks) or runs:
                while i < len(chunks) and (not runs or chunks[i].message_start_time <= runs[0][0]):
                    chunk = chunks[i]
                    i += 1
                    messages = self._chunk_messages(fh, mf.path, chunk, ids)
                    if messages:
                        heapq.heappush(runs, [messages[0][0], chunk.chunk_start_offset, 0, messages])
                run = runs[0]
                log_time, _, position, messages = run
                channel_id, data = messages[position][1], messages[position][2]
                topic, type_name = channels[channel_id]
                yield log_time, (topic, type_name, data, log_time)
                position += 1
                if position < len(messages):
                    run[0], run[2] = messages[position][0], position
                    heapq.heapreplace(runs, run)
                else:
                    heapq.heappop(runs)

    @staticmethod
    def _chunk_messages(fh, path: Path, chunk, ids: set[int]) -> list[tuple[int, int, bytes]]:
        """(log time, channel id, data) of the chunk's messages on ``ids``, in log-time order (stable)."""
        fh.seek(chunk.chunk_start_offset)
        record = fh.read(chunk.chunk_length)
        try:
            opcode, _, _, _, size, _, name_length = CHUNK_HEAD.unpack_from(record, 0)
            pos = CHUNK_HEAD.size
            compression = record[pos:pos + name_length].decode()
            pos += name_length
            (length,) = U64.unpack_from(record, pos)
            data = record[pos + 8:pos + 8 + length]
            if opcode != OP_CHUNK or len(data) != length:
                raise ValueError("not a complete Chunk record")
            if compression == "zstd":
                import zstandard
                records = zstandard.decompress(data, max_output_size=size)
            elif compression == "lz4":
                import lz4.frame
                records = lz4.frame.decompress(data)
            elif compression == "":
                records = data
            else:
                raise BagError(f"{path}: chunk compression {compression!r} is not supported (zstd, lz4, none)")
            if len(records) != size:
                raise ValueError(f"chunk holds {len(records)} bytes, its header says {size}")
            out = []
            pos, end = 0, len(records)
            head, message = RECORD_HEAD.unpack_from, MESSAGE_HEAD.unpack_from
            while pos < end:
                opcode, length = head(records, pos)
                start, pos = pos, pos + RECORD_HEAD.size + length
                if opcode == OP_MESSAGE:
                    _, _, channel_id, _, log_time, _ = message(records, start)
                    if channel_id in ids:
                        out.append((log_time, channel_id, records[start + MESSAGE_HEAD.size:pos]))
            if pos != end:
                raise ValueError("the last record runs past the end of the chunk")
        except BagError:
            raise
        except Exception as exc:  # struct.error, ValueError, zstd/lz4 errors
            raise BagError(f"{path}: the chunk at offset {chunk.chunk_start_offset} cannot be read "
                           f"({type(exc).__name__}: {exc}); the file is damaged") from None
        if any(out[k][0] > out[k + 1][0] for k in range(len(out) - 1)):
            out.sort(key=lambda m: m[0])       # stable: equal log times keep their order in the chunk
        return out


def _file_index(path: Path) -> tuple[int, str]:
    stem = path.stem
    tail = stem.rsplit("_", 1)[-1]
    return (int(tail) if tail.isdigit() else 1 << 30, path.name)


@functools.lru_cache(maxsize=None)
def message_class(type_name: str) -> type:
    """
    Return the rclpy message class of ``pkg/msg/Type`` (looked up once per type).

    Uses ``rosidl_runtime_py.utilities.get_message`` when installed, otherwise
    imports ``pkg.msg`` directly (the same thing it does).

    Raises
    ------
    BagError
        If the package's Python messages are not importable.

    """
    try:
        from rosidl_runtime_py.utilities import get_message
    except ImportError:
        get_message = None
    if get_message is not None:
        try:
            return get_message(type_name)
        except (ValueError, ModuleNotFoundError, AttributeError) as exc:
            raise BagError(f"cannot load message type {type_name}: {exc}") from None
    package, namespace, name = split_type_name(type_name)
    try:
        return getattr(importlib.import_module(f"{package}.{namespace}"), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(f"cannot import {package}.{namespace}.{name} ({exc}); install or "
                       "source the package that defines it") from None
