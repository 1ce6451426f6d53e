"""
Malformed and implausible wave_elevation messages over DDS: refused by reason, recorded, the node answering.

A publisher in another process sends valid samples stamped by the wall clock (the node's clock, the
default ``stamp_tolerance``), then bytes that are not a sensor's sample (random, truncated, flipped,
absurd frame lengths, no such time, stamps decades ahead), then valid samples again.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from ros_processes import NodeProcess, new_domain_id, ros_env

rclpy = pytest.importorskip("rclpy")

from test_node_ros import Listener, stamps  # noqa: E402

PUBLISHER = textwrap.dedent("""
    import struct, sys, time
    import numpy as np
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from geometry_msgs.msg import PointStamped
    from builtin_interfaces.msg import Time
    rclpy.init()
    node = Node("faulty_sensor")
    pub = node.create_publisher(PointStamped, "wave_elevation",
                                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    t_end = time.monotonic() + 30
    while pub.get_subscription_count() == 0 and time.monotonic() < t_end:
        time.sleep(0.05)
    time.sleep(1.0)
    rng = np.random.default_rng(5)
    def sample(t_ns, z):
        msg = PointStamped()
        msg.header.stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
        msg.header.frame_id = "world"
        msg.point.z = z
        return msg
    sent, bad = [], 0
    def valid(n):
        for _ in range(n):
            t = time.time_ns()
            pub.publish(sample(t, 0.3 * np.sin(t * 1e-9)))
            sent.append(t)
            time.sleep(0.05)
    valid(60)
    # stamped at the first sample: its flips are stamps behind the stream, ahead of their arrival or
    # far from the clock (a flip that kept a plausible, later stamp would be a sample a sensor could send)
    template = serialize_message(sample(sent[0], 0.1))
    garbage = [rng.bytes(int(n)) for n in rng.integers(0, 64, 100)]
    garbage += [template[:int(c)] for c in rng.integers(0, len(template), 100)]
    for _ in range(100):
        b = bytearray(template)
        b[int(rng.integers(4, len(b)))] ^= int(rng.integers(1, 256))
        garbage.append(bytes(b))
    for n in (2 ** 31, 2 ** 32 - 1, 10 ** 6):
        garbage.append(template[:12] + struct.pack("<I", n) + template[16:])
    for sec, nanosec in ((5, 1_000_000_000), (-3, 0)):
        garbage.append(template[:4] + struct.pack("<iI", sec, nanosec) + template[12:])
    for ahead_s in (2.0, 3.0, 8.0):            # within the tolerance, but later than their arrival allows
        garbage.append(serialize_message(sample(time.time_ns() + int(ahead_s * 1e9), 0.1)))
    for years in (10, 30, 60):
        garbage.append(serialize_message(sample(time.time_ns() + years * 365 * 86400 * 10 ** 9, 0.1)))
    for g in garbage:
        pub.publish(g)
        time.sleep(0.002)
    valid(100)
    time.sleep(2.0)
    print("sent", len(sent), len(garbage), " ".join(map(str, sent)), flush=True)
    node.destroy_node()
    rclpy.shutdown()
""")


def test_malformed_and_implausible_samples_over_dds_are_refused_and_the_node_answers(tmp_path):
    env = ros_env(new_domain_id())
    bag = tmp_path / "bag"
    node = NodeProcess(env, "-p", "stamp_tolerance:=10.0", "-p", f"record_path:={bag}", "-p", "record_process:=false")
    listener = Listener(env)
    try:
        node.wait_for("floating_body: 8 modes")
        pub = subprocess.run([sys.executable, "-c", PUBLISHER], env=env, capture_output=True, text=True, timeout=240)
        assert pub.returncode == 0, pub.stdout + pub.stderr
        words = pub.stdout.split("sent", 1)[1].split()
        n_valid, n_garbage = int(words[0]), int(words[1])
        sent = np.array([int(w) for w in words[2:]], dtype=np.int64)
        assert len(sent) == n_valid == 160
        listener.wait(lambda: len(listener.messages["motions"]) >= n_valid, timeout=30, what="every valid sample")
        listener.wait(lambda: int(listener.diagnostic("floating_body: input", "accepted") or 0) == n_valid,
                      timeout=10, what="the input's counts on /diagnostics: " + " ".join(
                          f"{kv.key}={kv.value}" for kv in (listener.messages["/diagnostics"][-1].status[0].values
                                                            if listener.messages["/diagnostics"] else [])))
        got = stamps(listener.messages["motions"])
        # every valid sample answered once, at its stamp (none of the garbage made it into the stream)
        assert np.array_equal(np.sort(got), sent)
        rejected = int(listener.diagnostic("floating_body: input", "rejected"))
        # DDS may drop a few of the garbage messages (a best-effort input; empty payloads): what arrived counts
        assert 0.95 * n_garbage <= rejected <= n_garbage
        for reason in ("undecodable", "invalid_stamp", "stamp_far_from_clock", "stamp_ahead_of_arrival"):
            assert int(listener.diagnostic("floating_body: input", f"rejected_{reason}") or 0) > 0, reason
        assert listener.diagnostic("floating_body: input", "gaps_reinitialised") == "0"
    finally:
        code = node.stop(signal.SIGINT)
        listener.close()
    assert code == 0, node.output
    # what arrived is recorded whole, the garbage too (the bag is read by its raw records)
    from floating_body_node.bag.reader import BagReader
    reader = BagReader(bag)
    assert reader.message_count(["/wave_elevation"]) == n_valid + rejected
