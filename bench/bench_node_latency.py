"""
Latency of the floating_body node over real DDS, beside a trivial echo node measured in the same run.

    .venv/bin/python bench/bench_node_latency.py [--duration 60] [--segment 5] [--rates 20 100]
                                                 [--dropouts 1,5,60 [--after 5] [--before 5]]
                                                 [--jitter 0.2 [--seed 0]]
                                                 [--set executor:=single_threaded] [--no-scene]
                                                 [--heading-changes 6]
                                                 [--buoys 3 [--buoy-rate 5] --set wave_spreading:=10.0]

For each input rate, the echo node (subscribes to ``wave_elevation`` with
the node's QoS, publishes each sample as a JointState: the floor that rclpy
and DDS set on this machine) and the floating_body node run side by side, each
in its own process on its own DDS domain; this process publishes
``wave_elevation`` to one and then the other, ``--segment`` seconds at a time
(so that what else the machine does falls on both alike), and subscribes to
their ``motions``; a third process subscribes to the node's ``prediction``
and ``scene`` (an operator's viewer; ``--no-scene``: prediction only), so that
taking them does not load the process that times the motions.
Printed per run: round trip from publishing a sample to receiving its
motions (p50, p99, max), samples without motions (dropped), the node's own
callback time (from its /diagnostics: the whole sample callback, receive to
return, p50/p99/max), the rate of ``prediction`` messages received, and the
node's prediction times (made, in its prediction process; published), and
the rate of ``scene`` messages received.  At 100 Hz the node runs with a 0.01 s time step
so that every sample closes a simulator step (at 0.05 s, 4 samples in 5 only
refine the interpolation and have no motions of their own).  At the end of
each rate: the counters of the node's input (the "floating_body: input" status
of its last /diagnostics: accepted, rejected_<reason>, gaps_reinitialised,
holes_bridged, longest_gap_s), and the first of the node's warnings and errors.

The stamps are a sensor's: from the wall clock at the start of the run
(``time.time_ns()``), on each target's own nominal grid (a target's clock runs
while it is sent samples and through its dropouts, not while the other target
is: so the alternation shows no gap to either).  Each target's stamps thus fall
behind the wall clock by the time spent on the other target (printed: the
largest lag), up to the whole run; the node is started with a
``stamp_tolerance`` above the run's length so that it refuses none of them for
that (``--set stamp_tolerance:=...`` to choose another).

``--heading-changes 6``: during the node's input, the bench asks the node for
that many new wave headings (60 and 90 deg in turn, evenly spread; each a new
excitation filter and predictor, 0.3-0.6 s of work that the node makes off
its sample callback); printed: the changes accepted, and the figures as above
with them in the run.

``--dropouts 1,5,60``: the input pauses for each of these durations [s] in
turn, at evenly spaced moments of each target's input, the same for the echo
and the node (a pause inside the target's segment: nothing is published
meanwhile); the sensor's stamps run on through the pause (the stamp after it
is the previous one plus the pause plus the interval).  The input per target
is at least ``(dropouts + 1) x (--before + --after)`` seconds (``--before``
seconds of samples before each dropout and ``--after`` after it; the pauses
come on top); the expected length of the run is printed at the start.
Printed per rate and dropout: over the samples of the first ``--after``
seconds after it, round trip p50/p99/max of the echo and of the node, their
p99 ratio with PASS/FAIL against the target (node p99 <= 1.2 x the echo's,
over the samples with motions), and the samples without motions.

``--jitter 0.2``: each sample's stamp is the grid's plus a uniform random
offset within +-jitter x interval (a sensor's clock jitter; the same offsets
for both targets; the publishing stays on the grid).  Printed per rate: the
fraction of samples answered by one ``motions`` message with their stamp
(PASS: 100 %, none answered twice), and the motions with a stamp that was
not sent.

``--buoys 3``: besides the reference samples (at the origin), that many wave
buoys 150 m upwave (y = -150 m, x spread over -100..100 m, frames ``buoy1``
...) publish on the same topic at ``--buoy-rate`` Hz, each on its own clock,
to both targets alike (the echo takes them and answers the reference's only).
With ``--set wave_spreading:=10.0`` the node then estimates the loads from all
the sensors jointly (its /diagnostics ``load_sensors``, printed, names those it
uses).  The round trips are the reference samples'.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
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
        if msg.header.frame_id.startswith("buoy"):      # --buoys: the reference's samples are answered
            return
        out = JointState(header=msg.header, name=["wave_elevation"], position=[msg.point.z], velocity=[0.0])
        pub.publish(out)
    node.create_subscription(PointStamped, "wave_elevation", on_sample,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                                        history=HistoryPolicy.KEEP_LAST))
    print("echo ready", flush=True)
""") + SPIN_UNTIL_SIGINT


COUNTER = textwrap.dedent("""
    import json, os, sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray
    rclpy.init()
    node = rclpy.create_node("prediction_counter")
    arrivals = {"prediction": [], "scene": []}
    node.create_subscription(JointTrajectory, "prediction",
                             lambda m: arrivals["prediction"].append(time.perf_counter()),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    if "--scene" in sys.argv:          # an operator's viewer: the node builds its scenes for it
        node.create_subscription(MarkerArray, "scene", lambda m: arrivals["scene"].append(time.perf_counter()),
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    out = sys.argv[1]

    def dump():                      # what it took so far, for the bench to read even if rclpy hangs at exit
        with open(out + ".tmp", "w") as f:
            json.dump(arrivals, f)
        os.replace(out + ".tmp", out)
    node.create_timer(0.5, dump)
    print("counter ready", flush=True)
""") + SPIN_UNTIL_SIGINT + "dump()\n"


# the node's input counters printed at the end of each rate (and every rejected_<reason>)
INPUT_KEYS = ("accepted", "rejected", "gaps_reinitialised", "holes_bridged", "longest_gap_s", "reacquired")
SETTLE_S = 1.0          # after the targets matched, before the first sample
TAIL_S = 2.0            # after the last segment, before the predictions are counted
REPLY_WAIT_S = 0.2      # after each segment: its last replies
P99_RATIO_TARGET = 1.2  # node p99 / echo p99 over the samples after a dropout


@dataclass
class Plan:
    """
    One rate's input, the same for each target: its samples, the dropouts among them, its stamps' jitter.

    Attributes
    ----------
    rate_hz, n_samples, per_segment
        Input rate, samples per target, samples per turn of a target.
    pause_at
        Sample index -> (dropout number, pause [s]): the pause comes before that sample.
    after_samples
        Samples in the ``--after`` seconds after a dropout (those its figures are over).
    jitter_s
        Offset of each sample's stamp from its grid time [s] (zeros without ``--jitter``).
    buoys_m, buoy_every
        The buoys' positions (x, y) [m]; each publishes after every ``buoy_every``-th reference sample.

    """

    rate_hz: float
    n_samples: int
    per_segment: int
    pause_at: dict[int, tuple[int, float]] = field(default_factory=dict)
    after_samples: int = 0
    jitter_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    buoys_m: tuple[tuple[float, float], ...] = ()
    buoy_every: int = 1

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def input_s(self) -> float:
        """Seconds of samples per target (pauses not counted)."""
        return self.n_samples * self.period_s

    @property
    def pauses_s(self) -> float:
        return sum(pause for _, pause in self.pause_at.values())

    @property
    def segments(self) -> int:
        """Return the turns of each target."""
        return math.ceil(self.n_samples / self.per_segment)

    @property
    def wall_s(self) -> float:
        """Return the expected length of :func:`measure` [s] (both targets, pauses, waits; not the start-up)."""
        return SETTLE_S + 2 * (self.input_s + self.pauses_s + self.segments * REPLY_WAIT_S) + TAIL_S


def plan(rate_hz: float, duration_s: float, segment_s: float, dropouts_s: list[float], before_s: float,
         after_s: float, jitter: float, seed: int, buoys: int = 0, buoy_rate_hz: float = 5.0) -> Plan:
    """
    Plan the input of one rate: ``duration_s`` of samples per target, more if the dropouts need it.

    Each dropout has ``before_s`` of samples before it (after the previous one's ``after_s``) and
    ``after_s`` after it: ``(len(dropouts_s) + 1) * (before_s + after_s)`` seconds of input at least;
    the dropouts come at evenly spaced moments of it.
    """
    n_drop = len(dropouts_s)
    input_s = max(duration_s, (n_drop + 1) * (before_s + after_s)) if n_drop else duration_s
    n_samples = int(input_s * rate_hz)
    spacing = n_samples / (n_drop + 1)
    pause_at = {int(round((k + 1) * spacing)): (k, float(pause)) for k, pause in enumerate(dropouts_s)}
    offsets = (np.random.default_rng(seed).uniform(-jitter, jitter, n_samples) / rate_hz if jitter > 0
               else np.zeros(n_samples))
    buoys_m = tuple((float(x), -150.0) for x in (np.linspace(-100.0, 100.0, buoys) if buoys > 1 else [0.0] * buoys))
    return Plan(rate_hz, n_samples, max(1, int(round(segment_s * rate_hz))), pause_at,
                int(round(after_s * rate_hz)), offsets, buoys_m, max(1, int(round(rate_hz / buoy_rate_hz))))


def quantiles_ms(lat_ms: np.ndarray) -> dict[str, float]:
    """p50, p99 and max of round trips [ms] (nan if there are none)."""
    if not len(lat_ms):
        return {"rt_p50_ms": np.nan, "rt_p99_ms": np.nan, "rt_max_ms": np.nan}
    return {"rt_p50_ms": float(np.median(lat_ms)), "rt_p99_ms": float(np.quantile(lat_ms, 0.99)),
            "rt_max_ms": float(lat_ms.max())}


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
        self.replies: Counter = Counter()          # motions messages per stamp (sent or not)
        self.stamps: list[int] = []                # the stamp of each sample, in order
        self.paused_s = 0.0                        # this target's dropouts so far (its stamps ran on)
        self.predictions: list[float] = []
        self.scenes: list[float] = []
        self.diagnostics: list = []
        self.heading_futures: list = []            # --heading-changes: the answers of the node
        self.active_s = 0.0
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointState, "motions", self._on_motions, reliable)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, reliable)
        self.pub = self.node.create_publisher(PointStamped, "wave_elevation", reliable)
        self.message = PointStamped
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.stop = threading.Event()
        self.spinner = threading.Thread(
            target=lambda: [self.executor.spin_once(0.01) for _ in iter(self.stop.is_set, True)], daemon=True)
        self.spinner.start()

    def _on_motions(self, msg) -> None:
        now = time.perf_counter()
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.received.setdefault(stamp, now)
        self.replies[stamp] += 1

    def matched(self) -> bool:
        return self.pub.get_subscription_count() > 0 and self.node.count_publishers("motions") > 0

    def set_heading(self, heading_deg: float) -> None:
        """Ask the node for a new wave heading (its set_parameters service), without waiting for the answer."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        if not hasattr(self, "_parameters"):
            self._parameters = self.node.create_client(SetParameters, "/floating_body/set_parameters")
            self._parameters.wait_for_service(timeout_sec=10.0)
        request = SetParameters.Request(parameters=[Parameter("heading_deg", value=float(heading_deg))
                                                    .to_parameter_msg()])
        self.heading_futures.append(self._parameters.call_async(request))

    def close(self) -> None:
        import rclpy
        self.stop.set()
        self.spinner.join(5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def latencies_ms(self, stamps) -> np.ndarray:
        """Round trips [ms] of the samples ``stamps`` that got motions."""
        return np.array([self.received[s] - self.sent[s] for s in stamps if s in self.received]) * 1e3

    def result(self, expect_predictions: bool, windows: list[tuple[float, float]], p: Plan,
               clock: tuple[int, float]) -> dict:
        """
        Figures of the run: all samples, the samples after each dropout, the node's /diagnostics.

        ``clock``: (wall clock [ns], ``time.perf_counter()``) at the same moment, for the stamps' lag.
        """
        lat = self.latencies_ms(self.sent)
        out = {"sent": len(self.sent), "with_motions": len(lat), "dropped": len(self.sent) - len(lat),
               **quantiles_ms(lat)}
        out["answered_pct"] = 100.0 * len(lat) / max(1, len(self.sent))
        out["answered_twice"] = sum(1 for s in self.sent if self.replies[s] > 1)
        out["motions_not_sent"] = sum(c for s, c in self.replies.items() if s not in self.sent)
        wall_ns, perf = clock
        out["stamp_lag_max_s"] = max((wall_ns + (t - perf) * 1e9 - s) * 1e-9 for s, t in self.sent.items())
        out["dropouts"] = []
        for j, (k, pause_s) in sorted(p.pause_at.items()):
            after = self.stamps[j:j + p.after_samples]
            lat_after = self.latencies_ms(after)
            out["dropouts"].append({"dropout": k, "pause_s": pause_s, "samples": len(after),
                                    "dropped": len(after) - len(lat_after), **quantiles_ms(lat_after)})
        if expect_predictions:
            # per second of input (the node's stamps run on only while it is sent samples)
            for key, arrivals in (("prediction_hz", self.predictions), ("scene_hz", self.scenes)):
                inside = (math.nan if arrivals is None
                          else sum(1 for t in arrivals if any(lo <= t <= hi for lo, hi in windows)))
                out[key] = inside / (len(self.sent) / p.rate_hz)
            for msg in reversed(self.diagnostics):
                values = {kv.key: kv.value for st in msg.status for kv in st.values}
                if "callback_p99_us" in values:
                    out.update({k: float(values[k]) / 1e3 for k in ("callback_p50_us", "callback_p99_us",
                                                                    "callback_max_us", "motions_out_p50_us",
                                                                    "motions_out_p99_us") if k in values})
                    out["accepted"] = int(values.get("accepted", -1))
                    out["predictions_skipped"] = int(values.get("predictions_skipped", -1))
                    out.update({k: float(values[k]) for k in ("prediction_p50_ms", "prediction_p99_ms",
                                                              "prediction_publish_p50_ms",
                                                              "prediction_publish_p99_ms") if k in values})
                    break
            out["input"] = {}
            for msg in reversed(self.diagnostics):
                status = next((st for st in msg.status if st.name == "floating_body: input"), None)
                if status is not None:
                    values = {kv.key: kv.value for kv in status.values}
                    out["input"] = {k: v for k, v in values.items()
                                    if k in INPUT_KEYS or k.startswith("rejected_")}
                    out["input_message"] = status.message
                    break
            out["load_sensors"] = next(
                (kv.value for msg in reversed(self.diagnostics) for st in msg.status for kv in st.values
                 if kv.key == "load_sensors"), "no /diagnostics")
        return out


def measure(envs: dict[str, dict[str, str]], p: Plan, counter: subprocess.Popen, heading_changes: int = 0) -> dict:
    """
    Publish ``p`` to the echo node and to the floating_body node in turn.

    ``heading_changes``: ask the floating_body node for that many heading changes (60 and 90 deg in
    turn), evenly spread over its samples, while it is being sent them.

    Publish ``p`` to the echo node and to the floating_body node in turn, ``p.per_segment`` samples at a
    time, ``p.n_samples`` each: whatever else the machine does then falls on both alike.  Each target
    pauses before the samples of ``p.pause_at`` (inside its segment, the other waiting).
    """
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    targets = {name: _Target(env, name) for name, env in envs.items()}
    t_end = time.monotonic() + 30
    while not all(t.matched() for t in targets.values()) and time.monotonic() < t_end:
        time.sleep(0.05)
    time.sleep(SETTLE_S)
    period = p.period_s
    # a sensor's stamps: the wall clock at the start, then each target's own time (its samples, its pauses)
    stamp0 = time.time_ns()
    clock = (stamp0, time.perf_counter())
    count = {name: 0 for name in targets}
    windows: dict[str, list] = {name: [] for name in targets}
    order = list(targets)
    change_at = {int(j) for j in np.linspace(0, p.n_samples, heading_changes + 2)[1:-1]} if heading_changes else set()
    k = 0
    while any(count[name] < p.n_samples for name in order):
        target = targets[order[k % len(order)]]
        k += 1
        n = min(p.per_segment, p.n_samples - count[target.name])
        if n <= 0:
            continue
        t0 = time.perf_counter()
        shift_s = 0.0                                     # this segment's pauses so far
        lo = t0
        for i in range(n):
            j = count[target.name] + i
            if j in p.pause_at:                           # a dropout: nothing published for its length
                pause_s = p.pause_at[j][1]
                windows[target.name].append((lo, time.perf_counter()))
                shift_s += pause_s
                target.paused_s += pause_s
                lo = None
            while True:
                delay = t0 + i * period + shift_s - time.perf_counter()
                if delay <= 0:
                    break
                time.sleep(min(delay, 0.002) if delay < 0.1 else delay - 0.05)
            if lo is None:
                lo = time.perf_counter()
            # each target's stamps run on without gaps, but through its dropouts (+ the sensor's jitter)
            stamp = stamp0 + int(round((j * period + target.paused_s + p.jitter_s[j]) * 1e9))
            msg = target.message()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            msg.point.z = 0.5 * np.sin(0.6 * j * period)
            target.stamps.append(stamp)
            target.sent[stamp] = time.perf_counter()
            target.pub.publish(msg)
            if p.buoys_m and j % p.buoy_every == 0:
                publish_buoys(target, p, stamp0 + int(round((j * period + target.paused_s) * 1e9)), j * period)
            if target.name == "floating_body" and j in change_at:
                target.set_heading(60.0 if len(target.heading_futures) % 2 == 0 else 90.0)
        count[target.name] += n
        time.sleep(REPLY_WAIT_S)                          # the segment's last replies
        windows[target.name].append((lo, time.perf_counter()))
    time.sleep(TAIL_S)
    counter.send_signal(signal.SIGINT)
    try:
        counter.communicate(timeout=10)
    except subprocess.TimeoutExpired:                 # rclpy may hang at exit: what it wrote stands
        counter.kill()
        counter.communicate()
    try:
        taken = json.loads(Path(counter.args[3]).read_text())
        targets["floating_body"].predictions = taken["prediction"]
        targets["floating_body"].scenes = taken["scene"]
    except (OSError, KeyError, json.JSONDecodeError) as exc:
        print(f"prediction counter gave no count ({type(exc).__name__}): prediction and scene rates not measured",
              flush=True)
        targets["floating_body"].predictions = targets["floating_body"].scenes = None
    out = {name: t.result(name == "floating_body", windows[name], p, clock) for name, t in targets.items()}
    if heading_changes:
        answers = [f.result() for f in targets["floating_body"].heading_futures if f.done()]
        out["floating_body"]["heading_changes"] = sum(1 for a in answers if a.results[0].successful)
    for t in targets.values():
        t.close()
    return out


def publish_buoys(target: "_Target", p: Plan, grid_stamp_ns: int, t_s: float) -> None:
    """
    Publish one sample of each buoy of ``p`` to ``target``: a long-crested beam sea's sine seen upwave.

    Each buoy's clock is the grid's plus 0.5 ms per buoy (stamps of their own, never the reference's).
    """
    k = 0.6 ** 2 / 9.81                                   # the reference's 0.6 rad/s wave, deep water
    for i, (x, y) in enumerate(p.buoys_m):
        msg = target.message()
        msg.header.frame_id = f"buoy{i + 1}"
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(grid_stamp_ns + 500_000 * (i + 1), 1_000_000_000)
        msg.point.x, msg.point.y = x, y
        msg.point.z = 0.5 * np.sin(0.6 * t_s - k * y)
        target.pub.publish(msg)


def dropout_lines(rate_hz: float, echo: dict, node: dict) -> list[str]:
    """Tabulate the samples after each dropout, echo beside node, with the target's PASS/FAIL."""
    lines = []
    for e, n in zip(echo["dropouts"], node["dropouts"]):
        ratio = n["rt_p99_ms"] / e["rt_p99_ms"]
        verdict = "PASS" if ratio <= P99_RATIO_TARGET else "FAIL"      # nan (no motions at all): FAIL
        lines.append(f"{rate_hz:4.0f}  {e['pause_s']:7.3g}  {e['samples']:7d}   "
                     f"{e['rt_p50_ms']:6.2f} {e['rt_p99_ms']:6.2f} {e['rt_max_ms']:7.2f} {e['dropped']:5d}   "
                     f"{n['rt_p50_ms']:6.2f} {n['rt_p99_ms']:6.2f} {n['rt_max_ms']:7.2f} {n['dropped']:5d}   "
                     f"{ratio:5.2f}  {verdict} (<= {P99_RATIO_TARGET})")
    return lines


DROPOUT_HEADER = ("rate  dropout  samples   echo p50/p99/max [ms] dropped   node p50/p99/max [ms] dropped   "
                  "p99 node/echo")


def answered_line(rate_hz: float, r: dict) -> str:
    """Return the fraction of samples answered by one motions message with their stamp, with PASS/FAIL."""
    ok = r["with_motions"] == r["sent"] and r["answered_twice"] == 0
    return (f"{rate_hz:4.0f} Hz {r['target']:13s} answered {r['with_motions']}/{r['sent']} "
            f"({r['answered_pct']:.2f} %), {r['answered_twice']} twice, {r['motions_not_sent']} motions with a "
            f"stamp not sent: {'PASS' if ok else 'FAIL'} (100 %, once each)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip(), formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=60.0,
                        help="seconds of input per target and rate (at least; more if --dropouts needs it)")
    parser.add_argument("--segment", type=float, default=5.0, help="seconds per turn of each target")
    parser.add_argument("--rates", type=float, nargs="+", default=[20.0, 100.0], help="input rates [Hz]")
    parser.add_argument("--dropouts", type=lambda text: [float(x) for x in text.split(",") if x.strip()],
                        default=[], metavar="S,S,...", help="pauses of the input [s], in turn (e.g. 1,5,60)")
    parser.add_argument("--after", type=float, default=5.0,
                        help="seconds of samples after each dropout that its figures are over")
    parser.add_argument("--before", type=float, default=5.0, help="seconds of samples before each dropout")
    parser.add_argument("--jitter", type=float, default=0.0,
                        help="stamp jitter, a fraction of the interval (uniform within +-; below 0.5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the jitter")
    parser.add_argument("--no-record", action="store_true", help="run the node without recording")
    parser.add_argument("--no-scene", action="store_true",
                        help="no subscriber to the node's scene (the node then builds none)")
    parser.add_argument("--heading-changes", type=int, default=0, metavar="N",
                        help="ask the node for N heading changes (60 and 90 deg in turn) spread over its input")
    parser.add_argument("--buoys", type=int, default=0, metavar="N",
                        help="also N wave buoys 150 m upwave on the same topic (with --set wave_spreading:=S.0)")
    parser.add_argument("--buoy-rate", type=float, default=5.0, help="the buoys' rate [Hz]")
    parser.add_argument("--set", action="append", default=[], metavar="NAME:=VALUE",
                        help="another parameter of the node (e.g. executor:=single_threaded)")
    args = parser.parse_args()
    if not 0.0 <= args.jitter < 0.5:
        parser.error("--jitter must be in [0, 0.5): the stamps must stay in order and unique")
    if any(not (d > 0 and math.isfinite(d)) for d in args.dropouts):
        parser.error("--dropouts must be positive durations [s]")
    if args.dropouts and not (args.after > 0 and args.before >= 0):
        parser.error("--after must be positive and --before not negative")
    plans = [plan(rate, args.duration, args.segment, args.dropouts, args.before, args.after, args.jitter,
                  args.seed, args.buoys, args.buoy_rate) for rate in args.rates]
    for p in plans:
        drops = (f", dropouts {', '.join(f'{d:g}' for d in args.dropouts)} s at input "
                 f"{', '.join(f'{j * p.period_s:.1f}' for j in sorted(p.pause_at))} s" if args.dropouts else "")
        print(f"{p.rate_hz:g} Hz: {p.input_s:.1f} s of input per target in {p.segments} turns of "
              f"{p.per_segment * p.period_s:g} s{drops}: about {p.wall_s:.0f} s, plus the node's start-up",
              flush=True)
    print(f"all rates: about {sum(p.wall_s for p in plans) / 60:.1f} min, plus a start-up per rate", flush=True)
    rows = []
    for k, p in enumerate(plans):
        rate = p.rate_hz
        envs = {"echo": ros_env(180 + 2 * k), "floating_body": ros_env(181 + 2 * k)}
        echo = subprocess.Popen([sys.executable, "-c", ECHO], env=envs["echo"], stdout=subprocess.PIPE, text=True)
        assert "echo ready" in echo.stdout.readline()
        dt = "0.01" if rate > 20 else "0.05"
        extra = [a for item in args.set for a in ("-p", item)]
        # the stamps fall behind the node's clock by the time spent on the echo (up to the whole run):
        # a tolerance above that, unless one is set (a node without the parameter ignores it)
        if not any(item.startswith("stamp_tolerance:=") for item in args.set):
            extra = ["-p", f"stamp_tolerance:={math.ceil(p.wall_s + 60.0):.1f}", *extra]
        try:
            node = NodeProcess(envs["floating_body"], "-p", f"record:={'false' if args.no_record else 'true'}",
                               "-p", f"record_path:=/tmp/latency_bag_{os.getpid()}_{k}",
                               "-p", f"time_step:={dt}", "-p", "ar_window:=120.0", *extra)
            node.wait_for("floating_body: 8 modes")
        except BaseException:
            echo.kill()                   # a node that does not start (a bad --set) leaves no echo behind
            raise
        # the predictions are counted by a process of their own: in this one, taking ~300 kB trajectories
        # at 2 Hz (at dt 0.01) would load the interpreter that times the motions, in the node's turns only
        counts = f"/tmp/latency_counts_{os.getpid()}_{k}.json"
        counter = subprocess.Popen([sys.executable, "-c", COUNTER, counts, *([] if args.no_scene else ["--scene"])],
                                   env=envs["floating_body"], stdout=subprocess.PIPE, text=True)
        assert "counter ready" in counter.stdout.readline()
        t_start = time.monotonic()
        results = measure(envs, p, counter, args.heading_changes)
        elapsed_s = time.monotonic() - t_start
        node.stop()
        echo.send_signal(signal.SIGINT)
        try:
            echo.wait(30)
        except subprocess.TimeoutExpired:     # rclpy may hang at exit: its figures are in already
            echo.kill()
            echo.wait()
        for target in ("echo", "floating_body"):
            result = dict(results[target], target=target, rate_hz=rate)
            rows.append(result)
            print({key: (round(v, 3) if isinstance(v, float) else v) for key, v in result.items()
                   if key not in ("dropouts", "input", "input_message")}, flush=True)
        n = results["floating_body"]
        complaints = [line for line in node.lines if any(w in line for w in ("WARN", "ERROR", "Traceback", "Error"))]
        for line in complaints[:5] + (["..."] if len(complaints) > 6 else []) + complaints[5:][-1:]:
            print(f"{rate:g} Hz node: {line[:300]}", flush=True)
        print(f"{rate:g} Hz: measured in {elapsed_s:.0f} s; stamps behind the wall clock by up to "
              f"{n['stamp_lag_max_s']:.1f} s (node)", flush=True)
        if args.buoys:
            print(f"{rate:g} Hz node: load_sensors {n.get('load_sensors')!r}", flush=True)
        print(f"{rate:g} Hz node input ({n.get('input_message', 'no /diagnostics')}): "
              + ", ".join(f"{key} {value}" for key, value in n.get("input", {}).items()), flush=True)
        if args.dropouts:
            print(DROPOUT_HEADER, *dropout_lines(rate, results["echo"], n), sep="\n", flush=True)
        if args.jitter > 0:
            for target in ("echo", "floating_body"):
                print(answered_line(rate, dict(results[target], target=target)), flush=True)
    print("\nrate  target         sent  dropped  rt_p50  rt_p99  rt_max [ms]   callback p50/p99/max [ms]  "
          "prediction [Hz]  scene [Hz]")
    for r in rows:
        cb = (f"{r['callback_p50_us']:.3f}/{r['callback_p99_us']:.3f}/{r['callback_max_us']:.3f}"
              if "callback_p99_us" in r else "-")
        print(f"{r['rate_hz']:4.0f}  {r['target']:13s} {r['sent']:5d}  {r['dropped']:7d}  {r['rt_p50_ms']:6.2f}  "
              f"{r['rt_p99_ms']:6.2f}  {r['rt_max_ms']:6.2f}        {cb:24s}  "
              f"{r.get('prediction_hz', float('nan')):15.2f}  {r.get('scene_hz', float('nan')):10.2f}")
    for rate in args.rates:
        e, n = (next(r for r in rows if r["rate_hz"] == rate and r["target"] == t) for t in ("echo", "floating_body"))
        print(f"{rate:4.0f} Hz: round trip p99 node / echo = {n['rt_p99_ms'] / e['rt_p99_ms']:.2f}, "
              f"p50 {n['rt_p50_ms'] / e['rt_p50_ms']:.2f}"
              + (f"; in the node, from a sample's callback to its motions published p50 / p99 "
                 f"{n['motions_out_p50_us']:.3f} / {n['motions_out_p99_us']:.3f} ms"
                 if "motions_out_p50_us" in n else ""))
    if args.dropouts:
        print(f"\nafter each dropout (the first {args.after:g} s of samples)\n{DROPOUT_HEADER}")
        for rate in args.rates:
            e, n = (next(r for r in rows if r["rate_hz"] == rate and r["target"] == t)
                    for t in ("echo", "floating_body"))
            print(*dropout_lines(rate, e, n), sep="\n")
    if args.jitter > 0:
        print(f"\nstamps jittered by up to +-{args.jitter:g} x interval")
        for r in rows:
            print(answered_line(r["rate_hz"], r))


if __name__ == "__main__":
    from results import command_line, record_results, tee_stdout

    with tee_stdout() as printed:
        main()
    faults = any(a.startswith(("--dropouts", "--jitter")) for a in sys.argv[1:])
    changes = any(a.startswith("--heading-changes") for a in sys.argv[1:])
    buoys = any(a.startswith("--buoys") for a in sys.argv[1:])
    joint = buoys and any(a.startswith("wave_spreading:=") and float(a.split(":=")[1]) > 0 for a in sys.argv[1:])
    record_results("Node latency over DDS" + (", dropouts and jitter" if faults else "")
                   + (", heading changes" if changes else "") + (", wave buoys" if buoys else "")
                   + (", joint loads" if joint else ""), printed.getvalue(), command_line())
