"""Latency of the floating_body node over real DDS, beside a trivial echo node measured in the same run.

    .venv/bin/python bench/bench_node_latency.py [--duration 60] [--rates 20 100]

For each input rate, first the echo node (subscribes to ``wave_elevation`` with
the node's QoS, publishes each sample as a JointState: the floor that rclpy
and DDS set on this machine), then the floating_body node, each in its own
process; this process publishes ``wave_elevation`` at the rate (stamps = the
send time) and subscribes to ``motions``.  Printed per run: round trip from
publishing a sample to receiving its motions (p50, p99, max), samples without
motions (dropped), the node's own callback time (from its /diagnostics:
receive -> motions published, p50/p99/max), and the rate of ``prediction``
messages received alongside.  At 100 Hz the node runs with a 0.01 s time step
so that every sample closes a simulator step (at 0.05 s, 4 samples in 5 only
refine the interpolation and have no motions of their own).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))
from ros_processes import NodeProcess, ros_env  # noqa: E402

ECHO = textwrap.dedent("""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = Node("echo")
    pub = node.create_publisher(JointState, "motions", QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    def on_sample(msg):
        out = JointState(header=msg.header, name=["wave_elevation"], position=[msg.point.z], velocity=[0.0])
        pub.publish(out)
    node.create_subscription(PointStamped, "wave_elevation", on_sample,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                                        history=HistoryPolicy.KEEP_LAST))
    print("echo ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
""")


def measure(env: dict[str, str], rate_hz: float, duration_s: float, expect_predictions: bool) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        os.environ[key] = env[key]
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("latency_bench", context=ctx)
    sent: dict[int, float] = {}
    received: dict[int, float] = {}
    predictions = []
    diagnostics = []
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(JointState, "motions", lambda m: received.setdefault(
        m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, time.perf_counter()), reliable)
    node.create_subscription(JointTrajectory, "prediction", lambda m: predictions.append(time.perf_counter()),
                             reliable)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diagnostics.append(m), reliable)
    pub = node.create_publisher(PointStamped, "wave_elevation", reliable)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [executor.spin_once(0.01) for _ in iter(stop.is_set, True)],
                               daemon=True)
    spinner.start()
    t_end = time.monotonic() + 30
    while (pub.get_subscription_count() == 0 or node.count_publishers("motions") == 0) and time.monotonic() < t_end:
        time.sleep(0.05)
    time.sleep(1.0)
    period = 1.0 / rate_hz
    n = int(duration_s * rate_hz)
    t0 = time.perf_counter()
    stamp0 = 1_000_000_000_000
    for i in range(n):
        target = t0 + i * period
        while True:
            delay = target - time.perf_counter()
            if delay <= 0:
                break
            time.sleep(min(delay, 0.002))
        stamp = stamp0 + int(round(i * period * 1e9))
        msg = PointStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        msg.point.z = 0.5 * np.sin(0.6 * i * period)
        sent[stamp] = time.perf_counter()
        pub.publish(msg)
    time.sleep(2.0)
    stop.set()
    spinner.join(5)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    lat = np.array([received[s] - sent[s] for s in sent if s in received]) * 1e3
    out = {"sent": len(sent), "with_motions": len(lat), "dropped": len(sent) - len(lat),
           "rt_p50_ms": np.median(lat) if len(lat) else np.nan,
           "rt_p99_ms": np.quantile(lat, 0.99) if len(lat) else np.nan, "rt_max_ms": lat.max() if len(lat) else np.nan}
    if expect_predictions:
        span = duration_s
        out["prediction_hz"] = sum(1 for t in predictions if t0 <= t <= t0 + span) / span
        for msg in reversed(diagnostics):
            values = {kv.key: kv.value for st in msg.status for kv in st.values}
            if "callback_p99_us" in values:
                out.update({k: float(values[k]) / 1e3 for k in ("callback_p50_us", "callback_p99_us",
                                                                "callback_max_us")})
                out["accepted"] = int(values.get("accepted", -1))
                out["predictions_skipped"] = int(values.get("predictions_skipped", -1))
                break
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=60.0, help="seconds per run")
    parser.add_argument("--rates", type=float, nargs="+", default=[20.0, 100.0], help="input rates [Hz]")
    parser.add_argument("--no-record", action="store_true", help="run the node without recording")
    args = parser.parse_args()
    rows = []
    for k, rate in enumerate(args.rates):
        for target in ("echo", "floating_body"):
            env = ros_env(180 + 2 * k + (target == "floating_body"))
            if target == "echo":
                proc = subprocess.Popen([sys.executable, "-c", ECHO], env=env, stdout=subprocess.PIPE, text=True)
                assert "echo ready" in proc.stdout.readline()
                result = measure(env, rate, args.duration, False)
                proc.send_signal(signal.SIGINT)
                proc.wait(30)
            else:
                dt = "0.01" if rate > 20 else "0.05"
                node = NodeProcess(env, "-p", f"record:={'false' if args.no_record else 'true'}", "-p", f"record_path:=/tmp/latency_bag_{os.getpid()}_{k}",
                                   "-p", f"time_step:={dt}", "-p", "ar_window:=120.0")
                node.wait_for("floating_body: 8 modes")
                result = measure(env, rate, args.duration, True)
                node.stop()
            result.update(target=target, rate_hz=rate)
            rows.append(result)
            print({k: (round(v, 3) if isinstance(v, float) else v) for k, v in result.items()}, flush=True)
    print("\nrate  target         sent  dropped  rt_p50  rt_p99  rt_max [ms]   callback p50/p99/max [ms]  "
          "prediction [Hz]")
    for r in rows:
        cb = (f"{r['callback_p50_us']:.3f}/{r['callback_p99_us']:.3f}/{r['callback_max_us']:.3f}"
              if "callback_p99_us" in r else "-")
        print(f"{r['rate_hz']:4.0f}  {r['target']:13s} {r['sent']:5d}  {r['dropped']:7d}  {r['rt_p50_ms']:6.2f}  "
              f"{r['rt_p99_ms']:6.2f}  {r['rt_max_ms']:6.2f}        {cb:24s}  {r.get('prediction_hz', float('nan')):.2f}")


if __name__ == "__main__":
    main()
