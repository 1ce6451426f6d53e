"""
BagReader's own chunk parsing and log-time merge, against the mcap library's ``iter_messages``.

The reader parses the Message records of each chunk itself and merges the chunks
on (log time, chunk offset, position in the chunk); mcap's seeking reader, with
``log_time_order=True``, is the reference: the same messages in the same order,
ties included, for chunks that overlap in time and messages out of order within
a chunk, for every compression and for subsets of topics.
"""

from __future__ import annotations

import os
import random
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", "/work/venv")

import pytest  # noqa: E402

pytest.importorskip("mcap")

from floating_body_node.bag.errors import BagError  # noqa: E402
from floating_body_node.bag.reader import BagReader  # noqa: E402
from floating_body_node.bag.writer import BagWriter  # noqa: E402

T0 = 1_700_000_000_000_000_000
TOPICS = {"/a": "geometry_msgs/msg/PointStamped", "/b": "sensor_msgs/msg/JointState",
          "/c": "std_msgs/msg/String"}


def _write(path: Path, n: int, seed: int, **kwargs) -> None:
    """Out-of-order log times with many ties, in small chunks that overlap in time."""
    rng = random.Random(seed)
    with BagWriter(path, flush_interval_s=0, chunk_size=2000, **kwargs) as bag:
        for topic, type_name in TOPICS.items():
            bag.add_topic(topic, type_name)
        for i in range(n):
            topic = rng.choice(list(TOPICS))
            log_time = T0 + 1000 * (i // 3) + 1000 * rng.choice((0, 0, 0, -40, 7, 300))
            bag.write(topic, b"\x00\x01\x00\x00" + rng.randbytes(rng.choice((0, 5, 60, 700))), log_time)


def _mcap_order(path: Path, topics=None) -> list[tuple[str, str, bytes, int]]:
    from mcap.reader import make_reader

    (file,) = sorted(path.glob("*.mcap"))
    with open(file, "rb") as fh:
        return [(channel.topic, schema.name, bytes(message.data), message.log_time)
                for schema, channel, message in make_reader(fh).iter_messages(topics=topics, log_time_order=True)]


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_same_messages_in_the_same_order_as_mcap(tmp_path, compression):
    if compression == "lz4":
        pytest.importorskip("lz4.frame")
    bag = tmp_path / "bag"
    _write(bag, 3000, seed=7, compression=compression)
    reader = BagReader(bag)
    summary_chunks = reader._files[0].chunk_indexes
    overlapping = sum(a.message_end_time > b.message_start_time for a, b in
                      zip(sorted(summary_chunks, key=lambda c: c.message_start_time),
                          sorted(summary_chunks, key=lambda c: c.message_start_time)[1:]))
    assert len(summary_chunks) > 20 and overlapping > 10          # the merge has work to do
    for topics in (None, ["/a"], ["/b", "/c"], ["/nothing"]):
        expected = _mcap_order(bag, topics)
        assert list(reader.messages(topics)) == expected, topics
        assert reader.message_count(topics) == len(expected), topics
    times = [t for *_, t in reader.messages()]
    assert times == sorted(times) and len(set(times)) < len(times)   # ordered, with ties


def test_a_damaged_chunk_is_reported(tmp_path):
    bag = tmp_path / "bag"
    _write(bag, 300, seed=3, compression="zstd")
    reader = BagReader(bag)
    chunk = reader._files[0].chunk_indexes[2]
    (file,) = sorted(bag.glob("*.mcap"))
    data = bytearray(file.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length - 20] ^= 0xFF     # inside the compressed records
    file.write_bytes(bytes(data))
    with pytest.raises(BagError, match="cannot be read"):
        list(BagReader(bag).messages())
