"""``floating-body play``: a subprocess publishes a bag; an in-test subscriber gets every message, in order."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from floating_body_node.bag.reader import BagReader
from floating_body_node.cli import main

ROOT = Path(__file__).resolve().parent.parent
NS = 1_000_000_000


def domain_id(offset: int) -> int:
    """Return a domain per test (and per pytest process) so parallel runs do not hear each other."""
    return 40 + (os.getpid() * 7 + offset) % 150


def start_play(bag, domain, *args):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    return subprocess.Popen([sys.executable, "-m", "floating_body_node.cli", "play", str(bag), *map(str, args)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


class Listener:
    """An rclpy context of its own with raw subscriptions recording (bytes, receive time)."""

    def __init__(self, domain, topics):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("play_test_listener", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received = {t: [] for t in topics}
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        for topic, cls in topics.items():
            self.node.create_subscription(cls, topic, lambda data, t=topic: self.received[t].append(
                (bytes(data), time.monotonic())), qos, raw=True)

    def spin_until(self, done, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not done():
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


@pytest.fixture()
def wave_bag(tmp_path):
    bag = tmp_path / "waves"
    assert main(["waves", "--output", str(bag), "--regular", "--amplitude", "1", "--omega", "0.6",
                 "--duration", "4"]) == 0
    return bag


def recorded(bag, topic):
    return [(data, log) for t, _, data, log in BagReader(bag).messages([topic])]


def test_play_publishes_every_message_in_order_with_scaled_timing(wave_bag, monkeypatch):
    from geometry_msgs.msg import PointStamped
    from rosgraph_msgs.msg import Clock

    expected = recorded(wave_bag, "/wave_elevation")
    assert len(expected) == 40
    domain = domain_id(1)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    listener = Listener(domain, {"/wave_elevation": PointStamped, "/clock": Clock})
    try:
        proc = start_play(wave_bag, domain, "--rate", 2.0, "--clock", "--wait-for-subscribers", 15)
        got = listener.received["/wave_elevation"]
        listener.spin_until(lambda: len(got) >= len(expected) and proc.poll() is not None, 30)
        out, err = proc.communicate(timeout=10)
        listener.spin_until(lambda: False, 0.2)
    finally:
        listener.close()
    assert proc.returncode == 0, err
    assert "played: 40 messages" in out
    assert [d for d, _ in got] == [d for d, _ in expected]             # all, in order, the bag's bytes
    # recorded spacing 0.1 s at rate 2: 0.05 s apart, 1.95 s from first to last
    arrival = np.array([t for _, t in got])
    span = arrival[-1] - arrival[0]
    assert span == pytest.approx(3.9 / 2.0, abs=0.25)
    assert np.median(np.diff(arrival)) == pytest.approx(0.05, abs=0.015)
    # /clock: bag time, increasing, inside the record, ~100 per wall second
    from rclpy.serialization import deserialize_message
    clocks = [deserialize_message(d, Clock).clock for d, _ in listener.received["/clock"]]
    clock_ns = np.array([c.sec * NS + c.nanosec for c in clocks])
    assert np.all(np.diff(clock_ns) >= 0)
    assert clock_ns[0] >= expected[0][1] and clock_ns[-1] == expected[-1][1]
    assert 0.6 * 100 * span < len(clocks) < 1.5 * 100 * span + 20


def test_play_topic_filter_and_bad_topic(wave_bag, tmp_path):
    missing_bag = tmp_path / "none"
    proc = start_play(wave_bag, domain_id(2), "--topics", "/no_such_topic")
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert err.startswith("floating-body play: error:") and "/no_such_topic" in err and err.count("\n") == 1
    proc = start_play(missing_bag, domain_id(2))
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2 and "does not exist" in err


def test_ctrl_c_stops_cleanly(wave_bag):
    import signal
    proc = start_play(wave_bag, domain_id(3), "--rate", 0.1, "--wait-for-subscribers", 0)   # 39 s long
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=15)
    assert proc.returncode == 0, err
    assert out.startswith("stopped:") and "Traceback" not in err


def test_recorded_qos_is_offered():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    from floating_body_node.node.recorder import best_effort_profiles
    from floating_body_node.tools.play import qos_from_metadata

    q = qos_from_metadata(best_effort_profiles(depth=100))
    assert q.reliability == ReliabilityPolicy.BEST_EFFORT and q.depth == 100
    assert q.history == HistoryPolicy.KEEP_LAST and q.durability == DurabilityPolicy.VOLATILE
    q = qos_from_metadata([{"history": "keep_last", "depth": 1, "reliability": "reliable",
                            "durability": "transient_local"}])
    assert q.reliability == ReliabilityPolicy.RELIABLE and q.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos_from_metadata([]).reliability == ReliabilityPolicy.RELIABLE
