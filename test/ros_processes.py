"""Helpers for the tests that run the node and publishers as separate processes over real DDS (loopback)."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "config" / "params.yaml"
NS = 1_000_000_000


def ros_env(domain_id: int) -> dict[str, str]:
    """Environment for a process on its own DDS domain, discovery on loopback only."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               AMENT_PREFIX_PATH=env.get("AMENT_PREFIX_PATH", sys.prefix),
               PYTHONPATH=f"{ROOT}{os.pathsep}{env.get('PYTHONPATH', '')}", PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def new_domain_id() -> int:
    """Return a domain id for one test (tests on one machine must not hear each other)."""
    return random.Random(os.getpid() * 1000 + time.monotonic_ns()).randrange(20, 200)


class NodeProcess:
    """The floating_body node in a subprocess; its stdout/stderr are collected."""

    def __init__(self, env: dict[str, str], *ros_args: str, cwd: Path | None = None, params: Path = PARAMS) -> None:
        if not any(a.startswith("stamp_tolerance:=") for a in ros_args):
            # the tests' records are stamped from a small time (not the wall clock the node runs on)
            ros_args = ("-p", "stamp_tolerance:=0.0", *ros_args)
        cmd = [sys.executable, "-m", "floating_body_node.node.ros_node", "--ros-args",
               "--params-file", str(params), *ros_args]
        self.proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for(self, text: str, timeout: float = 90.0) -> None:
        """Wait until the node printed ``text`` (it fits the radiation model at start: a few seconds)."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if any(text in line for line in self.lines):
                return
            if self.proc.poll() is not None:
                raise AssertionError(f"node exited ({self.proc.returncode}) before '{text}':\n{self.output}")
            time.sleep(0.1)
        raise AssertionError(f"node did not print '{text}' in {timeout} s:\n{self.output}")

    def stop(self, sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
        """Send ``sig`` and wait for the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        finally:
            self._reader.join(5)


PUBLISHER = textwrap.dedent("""
    import sys, time
    import numpy as np
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PointStamped
    from builtin_interfaces.msg import Time
    from rclpy.qos import qos_profile_sensor_data
    data = np.load(sys.argv[1])
    rate = float(sys.argv[2])
    rclpy.init()
    node = Node("wave_publisher")
    qos = (qos_profile_sensor_data if sys.argv[3] == "sensor_data"
           else QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    pub = node.create_publisher(PointStamped, "wave_elevation", qos)
    measured = None
    if data.shape[1] > 2:                     # a third column: the roll measured at the same stamps [rad]
        from sensor_msgs.msg import JointState
        measured = node.create_publisher(JointState, "measured_motions", qos)
    t_end = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < t_end:
        time.sleep(0.05)
    time.sleep(0.5)
    t0 = time.monotonic()
    for i, (t_ns, *z) in enumerate(data):
        msg = PointStamped()
        msg.header.stamp = Time(sec=int(t_ns) // 1_000_000_000, nanosec=int(t_ns) % 1_000_000_000)
        msg.header.frame_id = "world"
        msg.point.z = float(z[0] if np.ndim(z) else z)
        pub.publish(msg)
        if measured is not None:
            state = JointState(name=["roll"], position=[float(data[i, 2])])
            state.header.stamp = msg.header.stamp
            measured.publish(state)
        delay = t0 + (i + 1) / rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    print("published", len(data))
""")


def publish_record(env: dict[str, str], times_ns: np.ndarray, elevations: np.ndarray, rate_hz: float,
                   tmp_path: Path, name: str = "record", qos: str = "reliable", rolls: np.ndarray | None = None
                   ) -> subprocess.CompletedProcess:
    """
    Publish ``(times, elevations)`` on ``wave_elevation`` from another process at ``rate_hz`` (wall).

    ``qos``: "reliable" (keep last 1000) or "sensor_data" (best effort, as a sensor driver publishes).
    ``rolls``: a roll [rad] at each stamp, published on ``measured_motions`` after the sample.
    """
    data = tmp_path / f"{name}.npy"
    columns = [times_ns.astype(np.float64), elevations] + ([] if rolls is None else [rolls])
    np.save(data, np.column_stack(columns))
    # float64 holds ns stamps exactly below 2**53 ns (104 days): the tests use small stamps
    assert np.all(times_ns < 2 ** 53)
    return subprocess.run([sys.executable, "-c", PUBLISHER, str(data), str(rate_hz), qos], env=env,
                          capture_output=True, text=True, timeout=300)
