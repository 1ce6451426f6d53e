"""Latency of the floating_body node over real DDS, beside a trivial echo node measured in the same run.

    .venv/bin/python bench/bench_node_latency.py [--duration 60] [--segment 5] [--rates 20 100]
                                                 [--set executor:=single_threaded]

For each input rate, the echo node (subscribes to ``wave_elevation`` with
the node's QoS, publishes each sample as a JointState: the floor that rclpy
and DDS set on this machine) and the floating_body node run side by side, each
in its own process on its own DDS domain; this process publishes
``wave_elevation`` to one and then the other, ``--segment`` seconds at a time
(so that what else the machine does falls on both alike), and subscribes to
their ``motions``; a third process subscribes to the node's ``prediction``
(so that taking them does not load the process that times the motions).
Printed per run: round trip from publishing a sample to receiving its
motions (p50, p99, max), samples without motions (dropped), the node's own
callback time (from its /diagnostics: the whole sample callback, receive to
return, p50/p99/max), the rate of ``prediction`` messages received, and the
node's prediction times (made, in its prediction process; published).  At 100 Hz the node runs with a 0.01 s time step
so that every sample closes a simulator step (at 0.05 s, 4 samples in 5 only
refine the interpolation and have no motions of their own).
"""

from __future__ import annotations

import argparse
import json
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

# the end of the bench's embedded ROS scripts: spin ``node`` until SIGINT, then shut down
SPIN_UNTIL_SIGINT = textwrap.dedent("""
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
""")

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
""") + SPIN_UNTIL_SIGINT


COUNTER = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory
    rclpy.init()
    node = rclpy.create_node("prediction_counter")
    arrivals = []
    node.create_subscription(JointTrajectory, "prediction", lambda m: arrivals.append(time.perf_counter()),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    print("counter ready", flush=True)
""") + SPIN_UNTIL_SIGINT + "print(json.dumps(arrivals), flush=True)\n"   # what it took, once it is down


class _Target:
    """The bench's publisher and listener on one target's DDS domain (a context of its own)."""

    def __init__(self, env: dict[str, str], name: str) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.name = name
        self.ctx = rclpy.Context()
        rclpy.init(args=[], context=self.ctx, domain_id=int(env["ROS_DOMAIN_ID"]))   # not the bench's argv
        self.node = rclpy.create_node(f"latency_bench_{name}", context=self.ctx)
        self.sent: dict[int, float] = {}
        self.received: dict[int, float] = {}
        self.predictions: list[float] = []
        self.diagnostics: list = []
        self.active_s = 0.0
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointState, "motions", lambda m: self.received.setdefault(
            m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, time.perf_counter()), reliable)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, reliable)
        self.pub = self.node.create_publisher(PointStamped, "wave_elevation", reliable)
        self.message = PointStamped
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.spinner = threading.Thread(
            target=lambda: [self.executor.spin_once(0.01) for _ in iter(self.stop.is_set, True)], daemon=True)
        self.spinner.start()

    def matched(self) -> bool:
        return self.pub.get_subscription_count() > 0 and self.node.count_publishers("motions") > 0

    def close(self) -> None:
        import rclpy
        self.stop.set()
        self.spinner.join(5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def result(self, expect_predictions: bool, windows: list[tuple[float, float]], rate_hz: float) -> dict:
        lat = np.array([self.received[s] - self.sent[s] for s in self.sent if s in self.received]) * 1e3
        out = {"sent": len(self.sent), "with_motions": len(lat), "dropped": len(self.sent) - len(lat),
               "rt_p50_ms": np.median(lat) if len(lat) else np.nan,
               "rt_p99_ms": np.quantile(lat, 0.99) if len(lat) else np.nan,
               "rt_max_ms": lat.max() if len(lat) else np.nan}
        if expect_predictions:
            # per second of input (the node's stamps run on only while it is sent samples)
            inside = sum(1 for t in self.predictions if any(lo <= t <= hi for lo, hi in windows))
            out["prediction_hz"] = inside / (len(self.sent) / rate_hz)
            for msg in reversed(self.diagnostics):
                values = {kv.key: kv.value for st in msg.status for kv in st.values}
                if "callback_p99_us" in values:
                    out.update({k: float(values[k]) / 1e3 for k in ("callback_p50_us", "callback_p99_us",
                                                                    "callback_max_us")})
                    out["accepted"] = int(values.get("accepted", -1))
                    out["predictions_skipped"] = int(values.get("predictions_skipped", -1))
                    out.update({k: float(values[k]) for k in ("prediction_p50_ms", "prediction_p99_ms",
                                                              "prediction_publish_p50_ms",
                                                              "prediction_publish_p99_ms") if k in values})
                    break
        return out


def measure(envs: dict[str, dict[str, str]], rate_hz: float, duration_s: float, segment_s: float,
            counter: subprocess.Popen) -> dict:
    """Publish at ``rate_hz`` to the echo node and to the floating_body node in turn, ``segment_s`` at a
    time, ``duration_s`` each: whatever else the machine does then falls on both alike."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    targets = {name: _Target(env, name) for name, env in envs.items()}
    t_end = time.monotonic() + 30
    while not all(t.matched() for t in targets.values()) and time.monotonic() < t_end:
        time.sleep(0.05)
    time.sleep(1.0)
    period = 1.0 / rate_hz
    per_segment = max(1, int(round(segment_s * rate_hz)))
    n_total = int(duration_s * rate_hz)
    stamp0 = 1_000_000_000_000
    count = {name: 0 for name in targets}
    windows: dict[str, list] = {name: [] for name in targets}
    order = list(targets)
    k = 0
    while any(count[name] < n_total for name in order):
        target = targets[order[k % len(order)]]
        k += 1
        n = min(per_segment, n_total - count[target.name])
        if n <= 0:
            continue
        t0 = time.perf_counter()
        for i in range(n):
            while True:
                delay = t0 + i * period - time.perf_counter()
                if delay <= 0:
                    break
                time.sleep(min(delay, 0.002))
            j = count[target.name] + i                   # each target's stamps run on without gaps
            stamp = stamp0 + int(round(j * period * 1e9))
            msg = target.message()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            msg.point.z = 0.5 * np.sin(0.6 * j * period)
            target.sent[stamp] = time.perf_counter()
            target.pub.publish(msg)
        count[target.name] += n
        time.sleep(0.2)                                   # the segment's last replies
        windows[target.name].append((t0, time.perf_counter()))
    time.sleep(2.0)
    counter.send_signal(signal.SIGINT)
    targets["floating_body"].predictions = json.loads(counter.communicate(timeout=30)[0].strip().splitlines()[-1])
    out = {name: t.result(name == "floating_body", windows[name], rate_hz) for name, t in targets.items()}
    for t in targets.values():
        t.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of input per target and rate")
    parser.add_argument("--segment", type=float, default=5.0, help="seconds per turn of each target")
    parser.add_argument("--rates", type=float, nargs="+", default=[20.0, 100.0], help="input rates [Hz]")
    parser.add_argument("--no-record", action="store_true", help="run the node without recording")
    parser.add_argument("--set", action="append", default=[], metavar="NAME:=VALUE",
                        help="another parameter of the node (e.g. executor:=single_threaded)")
    args = parser.parse_args()
    rows = []
    for k, rate in enumerate(args.rates):
        envs = {"echo": ros_env(180 + 2 * k), "floating_body": ros_env(181 + 2 * k)}
        echo = subprocess.Popen([sys.executable, "-c", ECHO], env=envs["echo"], stdout=subprocess.PIPE, text=True)
        assert "echo ready" in echo.stdout.readline()
        dt = "0.01" if rate > 20 else "0.05"
        extra = [a for item in args.set for a in ("-p", item)]
        node = NodeProcess(envs["floating_body"], "-p", f"record:={'false' if args.no_record else 'true'}",
                           "-p", f"record_path:=/tmp/latency_bag_{os.getpid()}_{k}",
                           "-p", f"time_step:={dt}", "-p", "ar_window:=120.0", *extra)
        node.wait_for("floating_body: 8 modes")
        # the predictions are counted by a process of their own: in this one, taking ~300 kB trajectories
        # at 2 Hz (at dt 0.01) would load the interpreter that times the motions, in the node's turns only
        counter = subprocess.Popen([sys.executable, "-c", COUNTER], env=envs["floating_body"],
                                   stdout=subprocess.PIPE, text=True)
        assert "counter ready" in counter.stdout.readline()
        results = measure(envs, rate, args.duration, args.segment, counter)
        node.stop()
        echo.send_signal(signal.SIGINT)
        echo.wait(30)
        for target in ("echo", "floating_body"):
            result = dict(results[target], target=target, rate_hz=rate)
            rows.append(result)
            print({key: (round(v, 3) if isinstance(v, float) else v) for key, v in result.items()}, flush=True)
    print("\nrate  target         sent  dropped  rt_p50  rt_p99  rt_max [ms]   callback p50/p99/max [ms]  "
          "prediction [Hz]")
    for r in rows:
        cb = (f"{r['callback_p50_us']:.3f}/{r['callback_p99_us']:.3f}/{r['callback_max_us']:.3f}"
              if "callback_p99_us" in r else "-")
        print(f"{r['rate_hz']:4.0f}  {r['target']:13s} {r['sent']:5d}  {r['dropped']:7d}  {r['rt_p50_ms']:6.2f}  "
              f"{r['rt_p99_ms']:6.2f}  {r['rt_max_ms']:6.2f}        {cb:24s}  {r.get('prediction_hz', float('nan')):.2f}")
    for rate in args.rates:
        e, n = (next(r for r in rows if r["rate_hz"] == rate and r["target"] == t) for t in ("echo", "floating_body"))
        print(f"{rate:4.0f} Hz: round trip p99 node / echo = {n['rt_p99_ms'] / e['rt_p99_ms']:.2f}, "
              f"p50 {n['rt_p50_ms'] / e['rt_p50_ms']:.2f}")


if __name__ == "__main__":
    main()
