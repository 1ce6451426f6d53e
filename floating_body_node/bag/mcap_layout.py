"""
The MCAP records the bag layer encodes and parses itself, laid out once (https://mcap.dev/spec).

A record is its opcode (u8), its length (u64) and its fields, little-endian; a
string is its byte length (u32) and its UTF-8 bytes; a map is its byte length
(u32) and its key/value pairs.
:mod:`.writer` encodes every record of the files it writes with these (the hot
Message, Chunk and MessageIndex records with the ``struct`` layouts, the few
others with the functions below, a file's summary section with :class:`Summary`);
:mod:`.reader` parses the Chunk and Message records of an indexed file with them.
"""

from __future__ import annotations

import struct
from typing import Iterable, Mapping

#: The magic that opens and closes an MCAP file (format version 0).
MAGIC = b"\x89MCAP0\r\n"

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL = 0x01, 0x02, 0x03, 0x04
OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x05, 0x06, 0x07, 0x08
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x0A, 0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

#: Any record: opcode, length.
RECORD_HEAD = struct.Struct("<BQ")
#: Message up to its data: opcode, length, channel_id u16, sequence u32, log_time u64, publish_time u64.
MESSAGE_HEAD = struct.Struct("<BQHIQQ")
#: The Message fields before its data (its length is this plus the data's).
MESSAGE_FIXED = 2 + 4 + 8 + 8
#: Chunk up to its compression string: opcode, length, message_start_time,
#: message_end_time, uncompressed_size, uncompressed_crc u32, compression length u32.
CHUNK_HEAD = struct.Struct("<BQQQQII")
#: MessageIndex up to its records: opcode, length, channel_id u16, records length u32.
INDEX_HEAD = struct.Struct("<BQHI")
#: A u64 (the length of a Chunk's records).
U64 = struct.Struct("<Q")
#: The Footer up to its crc: opcode, length, summary_start u64, summary_offset_start u64
#: (the summary crc covers the summary section and these bytes).
FOOTER_HEAD = struct.Struct("<BQQQ")
_U16_U64 = struct.Struct("<HQ")


def _string(value: str) -> bytes:
    data = value.encode("utf-8")
    return struct.pack("<I", len(data)) + data


def _string_map(values: Mapping[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in values.items())
    return struct.pack("<I", len(body)) + body


def _id_map(values: Iterable[tuple[int, int]]) -> bytes:
    """Encode a ``Map<uint16, uint64>`` (channel id to offset or count), in the order given."""
    body = b"".join(_U16_U64.pack(k, v) for k, v in values)
    return struct.pack("<I", len(body)) + body


def record(opcode: int, body: bytes) -> bytes:
    """
    Encode one record: its opcode, its length and its fields.

    Parameters
    ----------
    opcode
        The record's opcode (``OP_*``).
    body
        Its encoded fields.

    Returns
    -------
    bytes
        The record as it is written to the file.

    """
    return RECORD_HEAD.pack(opcode, len(body)) + body


def header(profile: str, library: str) -> bytes:
    """Encode a Header record (the first record after the magic)."""
    return record(OP_HEADER, _string(profile) + _string(library))


def schema(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    """Encode a Schema record."""
    return record(OP_SCHEMA, struct.pack("<H", schema_id) + _string(name) + _string(encoding)
                  + struct.pack("<I", len(data)) + data)


def channel(channel_id: int, schema_id: int, topic: str, message_encoding: str,
            metadata: Mapping[str, str]) -> bytes:
    """Encode a Channel record; ``metadata`` keeps its order."""
    return record(OP_CHANNEL, struct.pack("<HH", channel_id, schema_id) + _string(topic)
                  + _string(message_encoding) + _string_map(metadata))


def metadata(name: str, values: Mapping[str, str]) -> bytes:
    """Encode a Metadata record (string pairs under a name)."""
    return record(OP_METADATA, _string(name) + _string_map(values))


def metadata_index(offset: int, length: int, name: str) -> bytes:
    """Encode a MetadataIndex record: where a Metadata record starts and its whole length."""
    return record(OP_METADATA_INDEX, struct.pack("<QQ", offset, length) + _string(name))


def data_end(data_section_crc: int = 0) -> bytes:
    """Encode a DataEnd record (crc 0: the data section's crc is not computed)."""
    return record(OP_DATA_END, struct.pack("<I", data_section_crc))


def chunk_index(message_start_time: int, message_end_time: int, chunk_start_offset: int,
                chunk_length: int, message_index_offsets: Iterable[tuple[int, int]],
                message_index_length: int, compression: str, compressed_size: int,
                uncompressed_size: int) -> bytes:
    """
    Encode a ChunkIndex record.

    Parameters
    ----------
    message_start_time, message_end_time
        Least and greatest log time of the chunk's messages [ns].
    chunk_start_offset, chunk_length
        Where the Chunk record starts in the file and its whole length [bytes].
    message_index_offsets
        ``(channel_id, offset)`` of each MessageIndex record after the chunk.
    message_index_length
        Total length of those MessageIndex records [bytes].
    compression, compressed_size, uncompressed_size
        The Chunk's compression (``''`` for none) and the sizes of its records [bytes].

    Returns
    -------
    bytes
        The record.

    """
    return record(OP_CHUNK_INDEX,
                  struct.pack("<QQQQ", message_start_time, message_end_time, chunk_start_offset,
                              chunk_length)
                  + _id_map(message_index_offsets) + U64.pack(message_index_length)
                  + _string(compression) + struct.pack("<QQ", compressed_size, uncompressed_size))


def statistics(message_count: int, schema_count: int, channel_count: int, attachment_count: int,
               metadata_count: int, chunk_count: int, message_start_time: int, message_end_time: int,
               channel_message_counts: Iterable[tuple[int, int]]) -> bytes:
    """Encode a Statistics record; ``channel_message_counts`` is ``(channel_id, count)`` pairs."""
    return record(OP_STATISTICS,
                  struct.pack("<QHIIIIQQ", message_count, schema_count, channel_count,
                              attachment_count, metadata_count, chunk_count, message_start_time,
                              message_end_time)
                  + _id_map(channel_message_counts))


def summary_offset(group_opcode: int, group_start: int, group_length: int) -> bytes:
    """Encode a SummaryOffset record: where the summary's group of ``group_opcode`` records is."""
    return record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", group_opcode, group_start, group_length))


def footer(summary_start: int, summary_offset_start: int, summary_crc: int) -> bytes:
    """Encode the Footer record (the closing magic follows it)."""
    return FOOTER_HEAD.pack(OP_FOOTER, 8 + 8 + 4, summary_start, summary_offset_start) + struct.pack(
        "<I", summary_crc)


class Summary:
    """
    What one file's summary section needs, gathered as its records are written.

    Schema and Channel records are kept as encoded (the summary repeats them);
    ChunkIndex and MetadataIndex records are kept encoded once their records are on
    disk; the counts are those of the Statistics record.
    """

    def __init__(self) -> None:
        self.schemas: list[bytes] = []
        self.channels: list[bytes] = []
        self.chunk_indexes: list[bytes] = []
        self.metadata_indexes: list[bytes] = []
        self.metadata_count = 0
        self.message_count = 0
        self.message_start_time = 0
        self.message_end_time = 0
        # channel_id -> messages, in the order of each channel's first message in the file
        self.channel_message_counts: dict[int, int] = {}

    def add_chunk(self, index: bytes, count: int, start: int, end: int) -> None:
        """Count a chunk that is on disk: its ChunkIndex record, messages and log times."""
        self.chunk_indexes.append(index)
        self.message_start_time = start if self.message_count == 0 else min(
            self.message_start_time, start)
        self.message_end_time = max(self.message_end_time, end)
        self.message_count += count

    def encode(self, summary_start: int) -> tuple[bytes, int]:
        """
        Encode the summary section that starts at file offset ``summary_start``.

        Returns
        -------
        tuple of (bytes, int)
            The section (record groups, then one SummaryOffset per group) and the file
            offset of its first SummaryOffset record.

        """
        stats = statistics(
            self.message_count, len(self.schemas), len(self.channels), 0, self.metadata_count,
            len(self.chunk_indexes), self.message_start_time, self.message_end_time,
            self.channel_message_counts.items())
        groups = ((OP_SCHEMA, self.schemas), (OP_CHANNEL, self.channels),
                  (OP_STATISTICS, [stats]), (OP_CHUNK_INDEX, self.chunk_indexes),
                  (OP_ATTACHMENT_INDEX, []), (OP_METADATA_INDEX, self.metadata_indexes))
        section = bytearray()
        offsets = bytearray()
        for opcode, records in groups:
            start = len(section)
            section += b"".join(records)
            offsets += summary_offset(opcode, summary_start + start, len(section) - start)
        offset_start = summary_start + len(section)
        return bytes(section + offsets), offset_start
