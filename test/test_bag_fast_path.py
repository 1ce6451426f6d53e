"""
BagWriter's own Message/Chunk/MessageIndex encoding, checked with the mcap library itself.

BagWriter.write encodes Message records into its own chunk buffer and writes the Chunk and
MessageIndex records itself (mcap's Writer still writes the header, the Schema/Channel
records, the summary and the footer).  These tests read what it wrote with the mcap
library's readers, CRCs validated, and compare it byte for byte with what mcap's Writer
writes for the same messages and the same chunk boundaries.
"""

from __future__ import annotations

import io
import os
import random
import struct
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", "/work/venv")

import pytest  # noqa: E402

pytest.importorskip("mcap")

from floating_body_node.bag.writer import BagWriter  # noqa: E402

T0 = 1_700_000_000_000_000_000
TOPICS = {"/vessel/point": "geometry_msgs/msg/PointStamped",
          "/vessel/joint_states": "sensor_msgs/msg/JointState",
          "/crane/trajectory": "trajectory_msgs/msg/JointTrajectory",
          "/late/topic": "std_msgs/msg/String"}


def _messages(n: int, seed: int = 1) -> list[tuple[str, int, int, bytes]]:
    """(topic, log_time, publish_time, data): several channels, out-of-order times, any sizes."""
    rng = random.Random(seed)
    names = list(TOPICS)[:3]
    out = []
    for i in range(n):
        topic = names[rng.randrange(3)] if i < n // 2 else list(TOPICS)[rng.randrange(4)]
        log_time = T0 + i * 1_000_000 + rng.randrange(-5_000_000, 5_000_000)
        publish_time = log_time - rng.randrange(0, 1000)
        data = b"\x00\x01\x00\x00" + rng.randbytes(rng.choice((0, 1, 7, 40, 300, 3000)))
        out.append((topic, log_time, publish_time, data))
    return out


def _records(data: bytes, start: int, end: int):
    """(opcode, record) of the records in data[start:end], read with mcap's record classes."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, MessageIndex

    out = []
    pos = start
    while pos < end:
        opcode, length = struct.unpack_from("<BQ", data, pos)
        stream = ReadDataStream(io.BytesIO(data[pos + 9:pos + 9 + length]))
        record = {0x06: Chunk.read, 0x07: MessageIndex.read}[opcode](stream)
        assert stream.count == length
        out.append(record)
        pos += 9 + length
    assert pos == end
    return out


def _write(path: Path, messages, **kwargs) -> None:
    """Write the first three topics at open, /late/topic (a Channel mid-file) halfway through."""
    with BagWriter(path, flush_interval_s=0, **kwargs) as bag:
        for topic in list(TOPICS)[:3]:
            bag.add_topic(topic, TOPICS[topic])
        for i, (topic, log_time, publish_time, data) in enumerate(messages):
            if i == len(messages) // 2:
                bag.add_topic("/late/topic", TOPICS["/late/topic"])
            bag.write(topic, data, log_time, publish_time)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_mcap_reader_reads_every_message_statistics_and_chunk_indexes(tmp_path, compression):
    if compression == "lz4":
        pytest.importorskip("lz4.frame")
    from mcap.reader import NonSeekingReader, SeekingReader, make_reader
    from mcap.records import Chunk, Message, MessageIndex
    from mcap.stream_reader import breakup_chunk

    messages = _messages(3000)
    bag = tmp_path / "fast"
    _write(bag, messages, compression=compression, chunk_size=64 * 1024)
    path = bag / "fast_0.mcap"
    expected = [(t, lt, pt, d) for t, lt, pt, d in messages]

    # Every message, in file order, with the summary (seeking) and without it (streaming).
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        assert isinstance(reader, SeekingReader)
        got = [(c.topic, m.log_time, m.publish_time, m.data)
               for _, c, m in reader.iter_messages(log_time_order=False)]
        assert got == expected
        in_time_order = [(c.topic, m.log_time, m.publish_time, m.data)
                         for _, c, m in reader.iter_messages(log_time_order=True)]
        assert in_time_order == sorted(expected, key=lambda e: e[1])
        summary = reader.get_summary()
    with open(path, "rb") as fh:
        got = [(c.topic, m.log_time, m.publish_time, m.data) for _, c, m in
               NonSeekingReader(fh, validate_crcs=True).iter_messages(log_time_order=False)]
        assert got == expected

    # Statistics: counts per channel, start and end, chunk count.
    topic_of = {cid: ch.topic for cid, ch in summary.channels.items()}
    assert set(topic_of.values()) == set(TOPICS)
    stats = summary.statistics
    counts = {topic_of[cid]: n for cid, n in stats.channel_message_counts.items()}
    assert counts == {t: sum(1 for m in messages if m[0] == t) for t in TOPICS}
    assert stats.message_count == len(messages)
    assert stats.message_start_time == min(m[1] for m in messages)
    assert stats.message_end_time == max(m[1] for m in messages)
    assert stats.channel_count == 4 and stats.schema_count == 4
    assert stats.chunk_count == len(summary.chunk_indexes) > 10

    # Each ChunkIndex points at its Chunk and at one MessageIndex per channel in it.
    data = path.read_bytes()
    seen = []
    for ci in summary.chunk_indexes:
        assert data[ci.chunk_start_offset] == 0x06
        (length,) = struct.unpack_from("<Q", data, ci.chunk_start_offset + 1)
        assert ci.chunk_length == 9 + length
        records = _records(data, ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length)
        assert len(records) == 1 and isinstance(records[0], Chunk)
        chunk = records[0]
        assert chunk.compression == ci.compression == {"none": ""}.get(compression, compression)
        assert len(chunk.data) == ci.compressed_size
        assert chunk.uncompressed_size == ci.uncompressed_size
        inner = [r for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, Message)]
        assert (chunk.message_start_time, chunk.message_end_time) == (
            ci.message_start_time, ci.message_end_time) == (
            min(m.log_time for m in inner), max(m.log_time for m in inner))
        seen += inner
        index_start = ci.chunk_start_offset + ci.chunk_length
        index_records = _records(data, index_start, index_start + ci.message_index_length)
        assert all(isinstance(r, MessageIndex) for r in index_records)
        assert [r.channel_id for r in index_records] == list(ci.message_index_offsets)
        assert set(ci.message_index_offsets) == {m.channel_id for m in inner}
        for r in index_records:
            offset = ci.message_index_offsets[r.channel_id]
            assert data[offset] == 0x07
            assert [t for t, _ in r.records] == [m.log_time for m in inner
                                                 if m.channel_id == r.channel_id]
    assert [(topic_of[m.channel_id], m.log_time, m.publish_time, m.data) for m in seen] == expected


def test_message_index_offsets_point_at_the_messages(tmp_path):
    """A MessageIndex entry's offset is where its Message record starts in the chunk."""
    from mcap.reader import make_reader
    from mcap.records import Chunk, MessageIndex
    from mcap.stream_reader import get_chunk_data_stream

    messages = _messages(500, seed=7)
    bag = tmp_path / "idx"
    _write(bag, messages, chunk_size=16 * 1024)
    path = bag / "idx_0.mcap"
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    data = path.read_bytes()
    n = 0
    for ci in summary.chunk_indexes:
        (chunk,) = _records(data, ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length)
        assert isinstance(chunk, Chunk)
        stream, _ = get_chunk_data_stream(chunk, validate_crc=True)
        records = stream.read(chunk.uncompressed_size)
        for offset in ci.message_index_offsets.values():
            (length,) = struct.unpack_from("<Q", data, offset + 1)
            (index,) = _records(data, offset, offset + 9 + length)
            assert isinstance(index, MessageIndex)
            for log_time, position in index.records:
                opcode, _, channel_id, _, t = struct.unpack_from("<BQHIQ", records, position)
                assert (opcode, channel_id, t) == (0x05, index.channel_id, log_time)
                n += 1
    assert n == len(messages)


def test_crc_validation_catches_a_flipped_byte(tmp_path):
    """The chunk CRC is real: one flipped payload byte fails mcap's validate_crcs."""
    from mcap.reader import make_reader
    from mcap.stream_reader import CRCValidationError

    messages = _messages(50, seed=3)
    bag = tmp_path / "crc"
    _write(bag, messages, compression="none")
    path = bag / "crc_0.mcap"
    data = bytearray(path.read_bytes())
    needle = next(m[3][4:] for m in messages[10:] if len(m[3]) > 40)
    pos = bytes(data).index(needle)
    data[pos] ^= 0xFF
    path.write_bytes(bytes(data))
    with open(path, "rb") as fh:
        with pytest.raises(CRCValidationError):
            list(make_reader(fh, validate_crcs=True).iter_messages())


def test_same_bytes_as_the_mcap_writer(tmp_path):
    """Same messages, same chunk boundaries: the file is mcap's Writer's, byte for byte."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    from floating_body_node import __version__
    from floating_body_node.bag.schema import message_definition

    messages = _messages(2000, seed=11)
    chunk_size = 32 * 1024
    bag = tmp_path / "same"
    _write(bag, messages, chunk_size=chunk_size)
    ours = (bag / "same_0.mcap").read_bytes()
    with open(bag / "same_0.mcap", "rb") as fh:
        channels = make_reader(fh).get_summary().channels

    reference = io.BytesIO()
    # BagWriter closes a chunk once it holds >= chunk_size bytes; mcap's Writer once > its size.
    writer = Writer(reference, chunk_size=chunk_size - 1, compression=CompressionType.ZSTD)
    writer.start(profile="ros2", library=f"floating_body_node {__version__}")
    ids: dict[str, int] = {}

    def register(topic: str) -> None:
        schema = writer.register_schema(name=TOPICS[topic], encoding="ros2msg",
                                        data=message_definition(TOPICS[topic]).encode())
        meta = next(c.metadata for c in channels.values() if c.topic == topic)
        ids[topic] = writer.register_channel(topic=topic, message_encoding="cdr",
                                             schema_id=schema, metadata=meta)

    for topic in list(TOPICS)[:3]:
        register(topic)
    for i, (topic, log_time, publish_time, data) in enumerate(messages):
        if i == len(messages) // 2:
            register("/late/topic")
        writer.add_message(ids[topic], log_time, data, publish_time)
    writer.flush()  # BagWriter closes its last chunk before the rosbag2 Metadata record
    writer.add_metadata("rosbag2", {"ROS_DISTRO": "jazzy"})
    writer.finish()
    assert ours == reference.getvalue()


def test_flush_before_any_message_keeps_the_channel_records(tmp_path):
    """
    A flush with no message pending writes no chunk and loses no Schema/Channel record.

    A streaming reader (no summary, as after a SIGKILL) learns channels only from the
    Channel records ahead of the messages, so they must reach the next chunk.
    """
    from mcap.reader import NonSeekingReader

    bag = tmp_path / "early"
    with BagWriter(bag, flush_interval_s=0) as w:
        w.add_topic("/a", "geometry_msgs/msg/PointStamped")
        w.flush()
        w.write("/a", b"\x00\x01\x00\x00a", T0)
        w.flush()
        w.add_topic("/b", "std_msgs/msg/String")
        w.flush()
        w.flush()
        w.write("/b", b"\x00\x01\x00\x00b", T0 + 2)
        w.write("/a", b"\x00\x01\x00\x00c", T0 + 1)
    with open(bag / "early_0.mcap", "rb") as fh:
        got = [(c.topic, m.log_time, m.data) for _, c, m in
               NonSeekingReader(fh, validate_crcs=True).iter_messages(log_time_order=False)]
    assert got == [("/a", T0, b"\x00\x01\x00\x00a"), ("/b", T0 + 2, b"\x00\x01\x00\x00b"),
                   ("/a", T0 + 1, b"\x00\x01\x00\x00c")]


def test_metadata_yaml_text_is_what_pyyaml_safe_dump_writes(tmp_path):
    """metadata.yaml (written with libyaml's dumper when present) is PyYAML's safe_dump text."""
    import yaml

    bag = tmp_path / "meta"
    with BagWriter(bag, flush_interval_s=0, max_file_size_bytes=20_000, chunk_size=4096,
                   custom_data={"wave_heading_deg": "90.0", "note": "é, ü: 'x' # y"}) as w:
        for topic in TOPICS:
            w.add_topic(topic, TOPICS[topic])
        for topic, log_time, publish_time, data in _messages(400, seed=5):
            w.write(topic, data, log_time, publish_time)
        text = (bag / "metadata.yaml").read_text(encoding="utf-8")
        assert text == yaml.safe_dump(yaml.safe_load(text), sort_keys=False,
                                      default_flow_style=False)
    text = (bag / "metadata.yaml").read_text(encoding="utf-8")
    meta = yaml.safe_load(text)
    assert len(meta["rosbag2_bagfile_information"]["files"]) > 2
    assert meta["rosbag2_bagfile_information"]["message_count"] == 400
    assert text == yaml.safe_dump(meta, sort_keys=False, default_flow_style=False)


def test_each_files_summary_matches_what_a_streaming_reader_counts(tmp_path):
    """
    After rollovers, every file's summary describes that file alone, as its records show.

    The counts come from mcap's NonSeekingReader, which reads the data section and not
    the summary; the summary's groups are found through its SummaryOffset records, the
    rosbag2 Metadata record through its MetadataIndex, and the footer's crc is checked.
    """
    import zlib

    from mcap.data_stream import ReadDataStream
    from mcap.reader import NonSeekingReader, make_reader
    from mcap.records import (Channel, ChunkIndex, Footer, Metadata, MetadataIndex, Schema,
                              Statistics, SummaryOffset)

    read = {0x03: Schema.read, 0x04: Channel.read, 0x08: ChunkIndex.read, 0x0B: Statistics.read,
            0x0C: Metadata.read, 0x0D: MetadataIndex.read, 0x0E: SummaryOffset.read}

    def records_in(data, start, end):
        out, pos = [], start
        while pos < end:
            opcode, length = struct.unpack_from("<BQ", data, pos)
            out.append((opcode, read[opcode](ReadDataStream(io.BytesIO(data[pos + 9:pos + 9 + length])))))
            pos += 9 + length
        assert pos == end
        return out

    messages = _messages(2000, seed=13)
    bag = tmp_path / "roll"
    _write(bag, messages, chunk_size=8 * 1024, max_file_size_bytes=60_000)
    paths = sorted(bag.glob("roll_*.mcap"), key=lambda p: int(p.stem.split("_")[1]))
    assert len(paths) > 2
    total = 0
    for path in paths:
        data = path.read_bytes()
        with open(path, "rb") as fh:
            streamed = [(c.topic, m) for _, c, m in
                        NonSeekingReader(fh, validate_crcs=True).iter_messages(log_time_order=False)]
        with open(path, "rb") as fh:
            summary = make_reader(fh).get_summary()
        total += len(streamed)
        stats = summary.statistics
        topic_of = {cid: ch.topic for cid, ch in summary.channels.items()}
        counted: dict[str, int] = {}
        for topic, _ in streamed:
            counted[topic] = counted.get(topic, 0) + 1
        assert {topic_of[c]: n for c, n in stats.channel_message_counts.items()} == counted
        assert stats.message_count == len(streamed)
        assert stats.message_start_time == min(m.log_time for _, m in streamed)
        assert stats.message_end_time == max(m.log_time for _, m in streamed)
        # The data section, record by record up to DataEnd: its Chunks are the summary's.
        pos, chunk_starts = 8, []
        while data[pos] != 0x0F:
            (length,) = struct.unpack_from("<Q", data, pos + 1)
            if data[pos] == 0x06:
                chunk_starts.append(pos)
            pos += 9 + length
        assert stats.chunk_count == len(chunk_starts) > 1
        assert [ci.chunk_start_offset for ci in summary.chunk_indexes] == chunk_starts
        assert (stats.schema_count, stats.channel_count) == (len(summary.schemas), len(summary.channels))
        assert (stats.attachment_count, stats.metadata_count) == (0, 1)

        # Footer: where the summary and its offsets are, and a crc over both.
        assert data[-8:] == data[:8] == b"\x89MCAP0\r\n"
        footer_at = len(data) - 8 - (9 + 20)
        assert data[footer_at] == 0x02
        footer = Footer.read(ReadDataStream(io.BytesIO(data[footer_at + 9:footer_at + 29])))
        assert footer.summary_crc == zlib.crc32(data[footer.summary_start:footer_at + 9 + 16])
        offsets = records_in(data, footer.summary_offset_start, footer_at)
        assert all(op == 0x0E for op, _ in offsets)
        groups = {o.group_opcode: records_in(data, o.group_start, o.group_start + o.group_length)
                  for _, o in offsets}
        assert offsets[0][1].group_start == footer.summary_start
        for opcode, group in groups.items():
            assert all(op == opcode for op, _ in group)
        assert [r.id for _, r in groups[0x03]] == sorted(summary.schemas)
        assert [r.id for _, r in groups[0x04]] == sorted(summary.channels)
        assert len(groups[0x0B]) == 1 and groups[0x0B][0][1] == stats
        assert [r for _, r in groups[0x08]] == summary.chunk_indexes
        assert groups[0x0A] == []

        # The MetadataIndex points at the rosbag2 Metadata record, whose length it gives.
        ((_, index),) = groups[0x0D]
        ((_, metadata),) = records_in(data, index.offset, index.offset + index.length)
        assert (index.name, metadata.name, metadata.metadata) == ("rosbag2", "rosbag2",
                                                                  {"ROS_DISTRO": "jazzy"})
    assert total == len(messages)
