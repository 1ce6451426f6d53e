"""
Bag writer throughput: 20 minutes of vessel-motion topics into a zstd MCAP bag.

Topics (log times on a synthetic clock, written as fast as the writer goes):

* ``/vessel/point``       geometry_msgs/msg/PointStamped, 10 Hz
* ``/vessel/joint_states`` sensor_msgs/msg/JointState, 8 joints, 20 Hz
* ``/crane/trajectory``   trajectory_msgs/msg/JointTrajectory, 201 points x 8 joints
  (positions, velocities, accelerations), 2 Hz

Prints messages/s and MB/s (of CDR payload) for serialize + write, for write
alone (pre-serialized bytes), and the bag's size on disk.

    AMENT_PREFIX_PATH=/work/venv /work/venv/bin/python bench/bench_bag.py [--minutes 20]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", "/work/venv")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from geometry_msgs.msg import PointStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from floating_body_node.bag.cdr import serialize  # noqa: E402
from floating_body_node.bag.writer import BagWriter  # noqa: E402

T0 = 1_700_000_000_000_000_000
JOINTS = [f"mode_{k}" for k in range(8)]


def schedule(minutes: float):
    """(log_time_ns, topic) of every message, in time order."""
    end = int(minutes * 60e9)
    events = []
    for topic, period in (("/vessel/point", 100_000_000), ("/vessel/joint_states", 50_000_000),
                          ("/crane/trajectory", 500_000_000)):
        events += [(t, topic) for t in range(0, end, period)]
    events.sort()
    return events


def make(topic: str, t_ns: int):
    t = t_ns * 1e-9
    stamp_sec, stamp_ns = divmod(T0 + t_ns, 10**9)
    if topic == "/vessel/point":
        m = PointStamped()
        m.header.frame_id = "vessel"
        m.header.stamp.sec, m.header.stamp.nanosec = stamp_sec, stamp_ns
        m.point.x, m.point.y, m.point.z = math.sin(t), math.cos(t), 0.1 * math.sin(0.3 * t)
        return m
    if topic == "/vessel/joint_states":
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = stamp_sec, stamp_ns
        m.name = JOINTS
        m.position = [math.sin(t + k) for k in range(8)]
        m.velocity = [math.cos(t + k) for k in range(8)]
        m.effort = [1e5 * math.sin(0.5 * t + k) for k in range(8)]
        return m
    m = JointTrajectory()
    m.header.stamp.sec, m.header.stamp.nanosec = stamp_sec, stamp_ns
    m.joint_names = JOINTS
    for j in range(201):
        tau = t + 0.1 * j
        p = JointTrajectoryPoint()
        p.positions = [math.sin(tau + k) for k in range(8)]
        p.velocities = [math.cos(tau + k) for k in range(8)]
        p.accelerations = [-math.sin(tau + k) for k in range(8)]
        p.time_from_start.sec, p.time_from_start.nanosec = divmod(j * 100_000_000, 10**9)
        m.points.append(p)
    return m


def run(directory: Path, events, payloads=None) -> tuple[float, int, int]:
    """Write the bag; return (seconds, payload bytes, bag bytes)."""
    n_bytes = 0
    start = time.perf_counter()
    with BagWriter(directory, compression="zstd") as bag:
        bag.add_topic("/vessel/point", "geometry_msgs/msg/PointStamped")
        bag.add_topic("/vessel/joint_states", "sensor_msgs/msg/JointState")
        bag.add_topic("/crane/trajectory", "trajectory_msgs/msg/JointTrajectory")
        for i, (t_ns, topic) in enumerate(events):
            data = payloads[i] if payloads is not None else serialize(make(topic, t_ns))
            n_bytes += len(data)
            bag.write(topic, data, T0 + t_ns)
    elapsed = time.perf_counter() - start
    size = sum(p.stat().st_size for p in directory.iterdir())
    return elapsed, n_bytes, size


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--minutes", type=float, default=20.0)
    args = parser.parse_args(argv)
    events = schedule(args.minutes)
    with tempfile.TemporaryDirectory() as tmp:
        t_all, n_bytes, size = run(Path(tmp) / "all", events)
        print(f"{len(events)} messages, {args.minutes:g} min of data, "
              f"{n_bytes / 1e6:.1f} MB of CDR")
        print(f"build+serialize+write: {t_all:.2f} s, {len(events) / t_all:,.0f} msg/s, "
              f"{n_bytes / 1e6 / t_all:.1f} MB/s")
        t0 = time.perf_counter()
        payloads = [serialize(make(topic, t_ns)) for t_ns, topic in events]
        t_ser = time.perf_counter() - t0
        print(f"build+serialize only:  {t_ser:.2f} s, {len(events) / t_ser:,.0f} msg/s")
        t_w, n_bytes, size = run(Path(tmp) / "bytes", events, payloads)
        print(f"write bytes (zstd, fsync'd chunks): {t_w:.2f} s, {len(events) / t_w:,.0f} msg/s, "
              f"{n_bytes / 1e6 / t_w:.1f} MB/s")
        print(f"bag on disk: {size / 1e6:.2f} MB ({100 * size / n_bytes:.1f} % of the CDR), "
              f"real-time factor of the write {args.minutes * 60 / t_w:,.0f}x")


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        main()
    record_results("Bag writer throughput", printed.getvalue(), command_line())
