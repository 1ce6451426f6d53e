"""The node's recorder guard: a failing disk stops the recording, says why, and never raises into the node."""

from __future__ import annotations

import errno

import pytest

from floating_body_node.bag.errors import BagError
from floating_body_node.bag.reader import BagReader
from floating_body_node.node import conversions as cv
from floating_body_node.node.recorder import Recorder


@pytest.mark.parametrize("threaded", [False, True])
def test_a_full_disk_stops_the_recording_not_the_caller(tmp_path, monkeypatch, threaded):
    from floating_body_node.bag import writer as bag_writer

    logged = []
    rec = Recorder(str(tmp_path / "bag"), {"/wave_elevation": "geometry_msgs/msg/PointStamped"},
                   log=lambda level, message: logged.append((level, message)), threaded=threaded,
                   flush_interval_s=0.0)
    for i in range(20):
        rec.write("/wave_elevation", cv.elevation_message(i * 100_000_000, 0.1 * i), i * 100_000_000)
    import time
    while rec._queue is not None and (not rec._queue.empty() or rec.messages < 20):
        time.sleep(0.01)                                      # the writer thread has taken them all
    rec._writer.flush()                                       # these 20 are on disk
    original = bag_writer.BagWriter.write

    def full(self, *args, **kwargs):
        raise BagError(f"disk full ({errno.errorcode[errno.ENOSPC]}): free space or record to another disk")

    monkeypatch.setattr(bag_writer.BagWriter, "write", full)
    for i in range(20, 40):                                   # none of these may raise
        rec.write("/wave_elevation", cv.elevation_message(i * 100_000_000, 0.1 * i), i * 100_000_000)
    rec.close()                                               # drains the queue (threaded) into the full disk
    monkeypatch.setattr(bag_writer.BagWriter, "write", original)
    assert rec.state.startswith("stopped") and "disk full" in rec.state
    status = rec.status()
    assert status.level == b"\x02" and "disk full" in status.message
    assert logged and logged[0][0] == "error" and "goes on without recording" in logged[0][1]
    # what was written before the failure is still there
    kept = list(BagReader(tmp_path / "bag").messages())
    assert len(kept) == 20


def test_decimation_keeps_one_per_period(tmp_path):
    rec = Recorder(str(tmp_path / "bag"), {"/prediction": "trajectory_msgs/msg/JointTrajectory"},
                   decimate={"/prediction": 10.0}, flush_interval_s=0.0)
    for i in range(100):                                      # 2 Hz for 50 s
        t = i * 500_000_000
        msg = cv.forecast_message(t, [100_000_000], [0.5])
        assert rec.would_keep("/prediction", t) == (i % 20 == 0)
        rec.write("/prediction", msg, t)
    rec.close()
    times = [t for _, _, _, t in BagReader(tmp_path / "bag").messages()]
    assert times == [0, 10_000_000_000, 20_000_000_000, 30_000_000_000, 40_000_000_000]
    assert BagReader(tmp_path / "bag").metadata["custom_data"]["decimation"] == "one per 10 s of stamp: /prediction"


def test_decimation_goes_by_the_stamp_on_a_grid_not_by_arrival(tmp_path):
    """Jittered arrivals, the lagged exact response: the first stamp of each 0.5 s cell is kept, whenever it arrives."""
    topics = {"/motions": "sensor_msgs/msg/JointState", "/motions/confirmed": "sensor_msgs/msg/JointState"}
    rec = Recorder(str(tmp_path / "bag"), topics, decimate={t: 0.5 for t in topics}, flush_interval_s=0.0)
    lead = 29_400_000_000
    expected = {t: [] for t in topics}
    for k in range(400):                                      # 10 Hz stamps, arrivals 0-80 ms late
        stamp = 1_767_225_600_000_000_000 + 100_000_000 * k
        arrival = stamp + (37_000_000 * k) % 80_000_000
        for topic, t in (("/motions", stamp), ("/motions/confirmed", stamp - lead)):
            first_in_cell = not expected[topic] or expected[topic][-1] // 500_000_000 != t // 500_000_000
            assert rec.would_keep(topic, t) == first_in_cell
            rec.write(topic, cv.joint_state_cdr(t, "vessel", ["heave"], [0.1 * k]), arrival)
            if first_in_cell:
                expected[topic].append(t)
    rec.close()
    from floating_body_node.bag.cdr_read import read_joint_state
    reader = BagReader(tmp_path / "bag")
    stamps = {topic: [read_joint_state(d).stamp_ns for _, _, d, _ in reader.messages([topic])] for topic in topics}
    assert stamps == expected
    assert len(stamps["/motions"]) == 80 and all(t % 500_000_000 == 0 for t in stamps["/motions"])
    # after its first (mid-cell) one, the exact response is kept on the same 0.5 s grid of stamps as the nowcast
    assert all(t % 500_000_000 == 0 for t in stamps["/motions/confirmed"][1:])
