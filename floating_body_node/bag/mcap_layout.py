"""The MCAP records the bag layer encodes and parses itself, laid out once (https://mcap.dev/spec).

A record is its opcode (u8), its length (u64) and its fields, little-endian.
:mod:`.writer` encodes Message, Chunk and MessageIndex records with these;
:mod:`.reader` parses the Chunk and Message records of an indexed file with them.
"""

from __future__ import annotations

import struct

OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX = 0x05, 0x06, 0x07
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
