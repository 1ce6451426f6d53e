"""BagWriter / BagReader against the independent readers (rosbags, mcap), a SIGKILL and a full disk."""

from __future__ import annotations

import errno
import io
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", "/work/venv")

import pytest  # noqa: E402
import yaml  # noqa: E402

pytest.importorskip("rclpy")
pytest.importorskip("mcap")
rosbags_typesys = pytest.importorskip("rosbags.typesys")

from geometry_msgs.msg import PointStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from floating_body_node.bag import writer as writer_module  # noqa: E402
from floating_body_node.bag.cdr import serialize  # noqa: E402
from floating_body_node.bag.errors import BagError  # noqa: E402
from floating_body_node.bag.reader import BagReader  # noqa: E402
from floating_body_node.bag.writer import BagWriter  # noqa: E402
from floating_body_node.core.errors import FloatingBodyError  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TYPESTORE = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS2_JAZZY)
T0 = 1_700_000_000_000_000_000
TOPICS = {"/vessel/point": "geometry_msgs/msg/PointStamped",
          "/vessel/joint_states": "sensor_msgs/msg/JointState",
          "/crane/trajectory": "trajectory_msgs/msg/JointTrajectory"}


def _point(i: int) -> PointStamped:
    m = PointStamped()
    m.header.frame_id = "vessel"
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(T0 + i * 100_000_000, 10**9)
    m.point.x, m.point.y, m.point.z = float(i), -0.5 * i, 1e-3 * i
    return m


def _joints(i: int) -> JointState:
    m = JointState()
    m.name = [f"mode_{k}" for k in range(8)]
    m.position = [0.01 * i + k for k in range(8)]
    m.velocity = [-0.02 * i] * 8
    return m


def _trajectory(i: int, n_points: int = 5) -> JointTrajectory:
    m = JointTrajectory()
    m.joint_names = [f"mode_{k}" for k in range(8)]
    for j in range(n_points):
        p = JointTrajectoryPoint()
        p.positions = [i + 0.001 * j + k for k in range(8)]
        p.velocities = [0.1 * j] * 8
        p.accelerations = [-0.1 * j] * 8
        p.time_from_start.sec, p.time_from_start.nanosec = divmod(j * 100_000_000, 10**9)
        m.points.append(p)
    return m


def _write_sample_bag(path: Path, n: int = 60, **kwargs) -> list[tuple[str, int, object]]:
    """Write interleaved messages on three topics; return (topic, log_time_ns, msg) written."""
    written = []
    with BagWriter(path, **kwargs) as bag:
        for topic, type_name in TOPICS.items():
            bag.add_topic(topic, type_name)
        for i in range(n):
            t = T0 + i * 50_000_000
            items = [("/vessel/joint_states", t, _joints(i))]
            if i % 2 == 0:
                items.append(("/vessel/point", t + 1, _point(i)))
            if i % 10 == 0:
                items.append(("/crane/trajectory", t + 2, _trajectory(i)))
            for topic, log_time, msg in items:
                bag.write_message(topic, msg, log_time)
                written.append((topic, log_time, msg))
    return written


def _counts(written) -> dict[str, int]:
    out: dict[str, int] = {}
    for topic, _, _ in written:
        out[topic] = out.get(topic, 0) + 1
    return out


def _metadata(path: Path) -> dict:
    with open(path / "metadata.yaml", encoding="utf-8") as fh:
        return yaml.safe_load(fh)["rosbag2_bagfile_information"]


def test_metadata_yaml_is_rosbag2_jazzy_v9(tmp_path):
    bag = tmp_path / "run"
    written = _write_sample_bag(bag)
    meta = _metadata(bag)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy"
    assert meta["relative_file_paths"] == ["run_0.mcap"]
    assert [f["path"] for f in meta["files"]] == ["run_0.mcap"]
    assert meta["message_count"] == len(written) == meta["files"][0]["message_count"]
    times = [t for _, t, _ in written]
    assert meta["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert meta["duration"]["nanoseconds"] == max(times) - min(times)
    by_topic = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {k: v["message_count"] for k, v in by_topic.items()} == _counts(written)
    tm = by_topic["/vessel/point"]["topic_metadata"]
    assert tm["type"] == "geometry_msgs/msg/PointStamped"
    assert tm["serialization_format"] == "cdr"
    assert tm["type_description_hash"].startswith("RIHS01_")
    qos = tm["offered_qos_profiles"]
    assert isinstance(qos, list) and qos[0]["reliability"] == "reliable"
    assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert not list(bag.glob(".*tmp"))


def test_mcap_records_are_ros2_profile(tmp_path):
    from mcap.reader import make_reader

    bag = tmp_path / "prof"
    _write_sample_bag(bag, n=10)
    with open(bag / "prof_0.mcap", "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        channels = {c.topic: c for c in summary.channels.values()}
        assert set(channels) == set(TOPICS)
        for topic, ch in channels.items():
            assert ch.message_encoding == "cdr"
            assert summary.schemas[ch.schema_id].name == TOPICS[topic]
            assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]["depth"] == 10
        assert [m.metadata for m in reader.iter_metadata()] == [{"ROS_DISTRO": "jazzy"}]


def test_rosbags_reader_and_anyreader_read_every_message(tmp_path):
    """The strict, independent rosbags readers open the bag and decode every message."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "indep"
    written = _write_sample_bag(bag)
    expected = sorted(written, key=lambda w: w[1])
    with Reader(bag) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        assert {c.topic: c.msgcount for c in reader.connections} == _counts(written)
        got = [(c.topic, t, TYPESTORE.deserialize_cdr(raw, c.msgtype))
               for c, t, raw in reader.messages()]
    assert [(tp, t) for tp, t, _ in got] == [(tp, t) for tp, t, _ in expected]
    for (_, _, ours), (_, _, theirs) in zip(expected, got):
        if isinstance(ours, PointStamped):
            assert (theirs.point.x, theirs.point.y) == (ours.point.x, ours.point.y)
            assert theirs.header.stamp.sec == ours.header.stamp.sec
        elif isinstance(ours, JointState):
            assert list(theirs.name) == list(ours.name)
            assert list(theirs.position) == list(ours.position)
        else:
            assert [list(p.accelerations) for p in theirs.points] == [
                list(p.accelerations) for p in ours.points]
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        n = 0
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += 1
        assert n == len(written)


def test_our_reader_round_trip(tmp_path):
    bag = tmp_path / "ours"
    written = _write_sample_bag(bag)
    reader = BagReader(bag)
    assert reader.topics() == TOPICS
    assert reader.recovery == []
    got = list(reader.messages())
    assert [(t, lt) for t, _, _, lt in got] == [(t, lt) for t, lt, _ in
                                                sorted(written, key=lambda w: w[1])]
    lookup = {(t, lt): m for t, lt, m in written}
    for topic, type_name, data, log_time in got:
        assert data == serialize(lookup[(topic, log_time)])
        assert reader.deserialize(type_name, data) == lookup[(topic, log_time)]
    only = list(reader.messages(topics=["/crane/trajectory"]))
    assert len(only) == _counts(written)["/crane/trajectory"]
    single = BagReader(bag / "ours_0.mcap")
    assert sum(1 for _ in single.messages()) == len(written)


def test_mcap_ros2_decoder(tmp_path):
    """The mcap library's ROS 2 decoder (mcap_ros2), if installed, decodes every message."""
    decoder_mod = pytest.importorskip(
        "mcap_ros2.decoder", reason="mcap-ros2-support is not installed in this venv")
    from mcap.reader import make_reader

    bag = tmp_path / "dec"
    written = _write_sample_bag(bag, n=10)
    with open(bag / "dec_0.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[decoder_mod.DecoderFactory()])
        n = sum(1 for _ in reader.iter_decoded_messages())
    assert n == len(written)


def test_out_of_order_log_times_are_kept(tmp_path):
    bag = tmp_path / "ooo"
    with BagWriter(bag, compression="none") as w:
        w.add_topic("/p", "geometry_msgs/msg/PointStamped")
        for i, t in enumerate([30, 10, 20]):
            w.write_message("/p", _point(i), T0 + t)
    assert [lt - T0 for *_, lt in BagReader(bag).messages()] == [10, 20, 30]
    assert _metadata(bag)["duration"]["nanoseconds"] == 20


def test_rollover_by_size_gives_several_files_in_order(tmp_path):
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "roll"
    written = _write_sample_bag(bag, n=200, max_file_size_bytes=4096, chunk_size=2048,
                                compression="zstd")
    meta = _metadata(bag)
    files = sorted(p.name for p in bag.glob("*.mcap"))
    assert len(files) >= 3
    assert meta["relative_file_paths"] == [f"roll_{i}.mcap" for i in range(len(files))]
    assert sorted(meta["relative_file_paths"]) == files
    assert sum(f["message_count"] for f in meta["files"]) == len(written)
    starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in meta["files"]
              if f["message_count"]]
    assert starts == sorted(starts)
    times = [lt for *_, lt in BagReader(bag).messages()]
    assert times == sorted(t for _, t, _ in written)
    with Reader(bag) as reader:
        assert sum(1 for _ in reader.messages()) == len(written)
        assert {c.topic: c.msgcount for c in reader.connections} == _counts(written)


def test_rollover_by_duration(tmp_path):
    bag = tmp_path / "dur"
    with BagWriter(bag, max_duration_s=1.0, compression="none") as w:
        w.add_topic("/p", "geometry_msgs/msg/PointStamped")
        for i in range(35):  # 3.4 s at 10 Hz
            w.write_message("/p", _point(i), T0 + i * 100_000_000)
    meta = _metadata(bag)
    assert [f["message_count"] for f in meta["files"]] == [10, 10, 10, 5]
    assert len(list(BagReader(bag).messages())) == 35


def test_errors_say_what_to_fix(tmp_path):
    assert issubclass(BagError, FloatingBodyError)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(BagError, match="not empty"):
        BagWriter(tmp_path / "full")
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(BagError, match="cannot create or write"):
        BagWriter(blocker / "sub")  # a path below a regular file cannot be a directory
    with pytest.raises(BagError, match="storage_id"):
        BagWriter(tmp_path / "s", storage_id="sqlite3")
    with BagWriter(tmp_path / "ok") as w:
        with pytest.raises(BagError, match="add_topic"):
            w.write("/nope", b"\x00\x01\x00\x00", T0)
        with pytest.raises(BagError, match="no .msg file"):
            w.add_topic("/x", "geometry_msgs/msg/NoSuchType")
    with pytest.raises(BagError, match="closed"):
        w.write("/nope", b"", T0)


class _DiskFullFile(io.FileIO):
    """A real file that accepts ``budget`` bytes, writes part of the next write, then ENOSPC."""

    budget = 0

    def write(self, data):
        room = type(self).budget
        if len(data) <= room:
            type(self).budget -= len(data)
            return super().write(data)
        if room:
            super().write(bytes(data[:room]))  # a torn record on disk
            type(self).budget = 0
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_disk_full_keeps_flushed_chunks_readable(tmp_path, monkeypatch):
    from rosbags.rosbag2 import Reader

    monkeypatch.setattr(writer_module, "_open_raw", lambda p: _DiskFullFile(p, "xb"))
    _DiskFullFile.budget = 10**9
    bag = tmp_path / "enospc"
    w = BagWriter(bag, compression="none", flush_interval_s=0)
    w.add_topic("/p", "geometry_msgs/msg/PointStamped")
    for i in range(20):
        w.write_message("/p", _point(i), T0 + i)
    w.flush()  # 20 messages are durable
    size = (bag / "enospc_0.mcap").stat().st_size
    _DiskFullFile.budget = 40  # the next chunk is torn after 40 bytes
    for i in range(20, 30):
        w.write_message("/p", _point(i), T0 + i)
    with pytest.raises(BagError, match="disk .* is full.*free space") as info:
        w.flush()
    assert "20 messages flushed" in str(info.value)
    assert (bag / "enospc_0.mcap").stat().st_size == size  # the torn chunk was cut off
    with pytest.raises(BagError, match="failed earlier"):
        w.write_message("/p", _point(99), T0 + 99)
    with pytest.raises(BagError):
        w.close()
    assert _metadata(bag)["message_count"] == 20
    reader = BagReader(bag)
    xs = [reader.deserialize(t, d).point.x for _, t, d, _ in reader.messages()]
    assert xs == [float(i) for i in range(20)]
    assert reader.recovery and not reader.recovery[0].truncated
    # rosbags needs the summary section; a cut-back file has none.
    with pytest.raises(Exception):
        with Reader(bag) as r:
            list(r.messages())


CHILD = textwrap.dedent("""
    import os, sys, time
    sys.path.insert(0, {root!r})
    os.environ.setdefault("AMENT_PREFIX_PATH", "/work/venv")
    from floating_body_node.bag.writer import BagWriter
    from geometry_msgs.msg import PointStamped
    w = BagWriter({bag!r}, flush_interval_s=1.0)
    w.add_topic("/p", "geometry_msgs/msg/PointStamped")
    print("ready", flush=True)
    i = 0
    t_next = time.monotonic()
    while True:
        m = PointStamped()
        m.point.x = float(i)
        w.write_message("/p", m, time.time_ns())
        print(i, flush=True)
        i += 1
        t_next += 0.02
        time.sleep(max(0.0, t_next - time.monotonic()))
""")


def test_sigkill_loses_at_most_about_one_second(tmp_path):
    """A recorder SIGKILLed after ~3 s at 50 msg/s leaves a bag that still opens."""
    from mcap.stream_reader import StreamReader
    from mcap.records import Message

    bag = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", CHILD.format(root=str(ROOT), bag=str(bag))],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        t_start = time.monotonic()
        last = -1
        while time.monotonic() - t_start < 3.4:  # ~0.4 s after the third flush
            line = proc.stdout.readline()
            if not line:
                break
            last = int(line)
    finally:
        proc.send_signal(signal.SIGKILL)
        rest, _ = proc.communicate(timeout=10)
    for line in rest.split():
        last = max(last, int(line))
    written = last + 1
    assert written >= 100, f"the child wrote only {written} messages in 3 s"

    reader = BagReader(bag)
    assert reader.topics() == {"/p": "geometry_msgs/msg/PointStamped"}
    xs = [reader.deserialize(t, d).point.x for _, t, d, _ in reader.messages()]
    assert xs == [float(i) for i in range(len(xs))]  # a clean prefix, nothing garbled
    lost = written - len(xs)
    # flush every 1.0 s at 50 msg/s: at most ~50 messages (+ margin for the flusher's period)
    assert 0 <= lost <= 50 + 20, f"wrote {written}, recovered {len(xs)}"
    assert reader.recovery and reader.recovery[0].message_count == len(xs)
    meta = _metadata(bag)  # the last atomic metadata.yaml parses and is not ahead of the data
    assert 0 < meta["message_count"] <= len(xs)

    # rosbags reads the MCAP summary, which an unfinished file does not have yet.
    from rosbags.rosbag2 import Reader
    try:
        with Reader(bag) as r:
            rosbags_count = sum(1 for _ in r.messages())
    except Exception as exc:  # noqa: BLE001 - documenting what rosbags does
        rosbags_count = f"refused ({type(exc).__name__}: {exc})"
    else:
        assert rosbags_count == len(xs)  # if it reads the file at all, it reads it right

    with open(bag / "killed_0.mcap", "rb") as fh:  # mcap's own streaming reader, too
        n = 0
        try:
            for record in StreamReader(fh).records:
                n += isinstance(record, Message)
        except Exception:
            pass  # it stops at the end of the unfinished file
    assert n == len(xs)
    print(f"SIGKILL: wrote {written}, recovered {len(xs)}, lost {lost}; "
          f"metadata.yaml lists {meta['message_count']}; rosbags: {rosbags_count}")


def test_background_flush_makes_idle_data_durable(tmp_path):
    """With no further writes, the flusher thread still puts the open chunk on disk."""
    bag = tmp_path / "idle"
    w = BagWriter(bag, flush_interval_s=0.3)
    w.add_topic("/p", "geometry_msgs/msg/PointStamped")
    for i in range(5):
        w.write_message("/p", _point(i), T0 + i)
    deadline = time.monotonic() + 3.0
    n = 0
    while time.monotonic() < deadline and n < 5:
        time.sleep(0.1)
        n = sum(1 for _ in BagReader(bag).messages())  # the file is still open, no footer
    assert n == 5
    assert _metadata(bag)["message_count"] == 5
    w.close()
    assert BagReader(bag).recovery == []
