"""
``floating-body play``: publish a bag's messages on their topics with their recorded timing.

For testing the live node where ``ros2 bag play`` is not installed (rclpy from
PyPI wheels has no rosbag2).  An rclpy node ``floating_body_player``:

- one publisher per topic, with the offered QoS recorded in the bag's
  ``metadata.yaml`` (history, depth, reliability, durability of the first
  profile; rclpy's defaults when none is recorded);
- the recorded CDR bytes are published as they are (``Publisher.publish(bytes)``),
  so the subscribers receive exactly what was recorded;
- message ``k`` goes out at ``t_wall_0 + (log_time_k - log_time_0) / rate``;
- with ``clock=True``, ``/clock`` (``rosgraph_msgs/msg/Clock``) every 10 ms of
  wall time, carrying the bag time of that instant (never past the next message),
  so a node with ``use_sim_time`` runs on bag time;
- before starting, up to ``wait_s`` seconds for every topic to have a subscriber.

Ctrl-C (or SIGTERM) stops it between two messages; the node is destroyed and
the context shut down.
"""

from __future__ import annotations

import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

from ..bag.errors import BagError
from ..bag.reader import BagReader, message_class

__all__ = ["PlayStats", "qos_from_metadata", "play"]

NODE_NAME = "floating_body_player"
CLOCK_TOPIC = "/clock"
CLOCK_PERIOD_S = 0.01            # 100 Hz


@dataclass
class PlayStats:
    """What was played: messages published, loops completed, whether it was interrupted."""

    messages: int = 0
    loops: int = 0
    clock_messages: int = 0
    interrupted: bool = False


def _profiles(entry: Any) -> list[dict]:
    """Return the offered QoS profiles of one topic's metadata (a list, or a YAML string in older bags)."""
    import yaml

    if isinstance(entry, str):
        try:
            entry = yaml.safe_load(entry) if entry.strip() else []
        except yaml.YAMLError:
            return []
    return [p for p in (entry or []) if isinstance(p, dict)]


def qos_from_metadata(profiles: Sequence[dict]):
    """Return an rclpy ``QoSProfile`` from recorded offered profiles (the first; rclpy's default if none)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if not profiles:
        return QoSProfile(depth=10)
    p = profiles[0]
    history = HistoryPolicy.KEEP_ALL if str(p.get("history", "")).lower() == "keep_all" else HistoryPolicy.KEEP_LAST
    reliability = (ReliabilityPolicy.BEST_EFFORT if str(p.get("reliability", "")).lower() == "best_effort"
                   else ReliabilityPolicy.RELIABLE)
    durability = (DurabilityPolicy.TRANSIENT_LOCAL if str(p.get("durability", "")).lower() == "transient_local"
                  else DurabilityPolicy.VOLATILE)
    depth = max(1, int(p.get("depth", 10) or 10))
    return QoSProfile(history=history, depth=depth, reliability=reliability, durability=durability)


def _topic_qos(reader: BagReader) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for item in (reader.metadata or {}).get("topics_with_message_count", []) or []:
        meta = item.get("topic_metadata", {})
        if "name" in meta:
            out[meta["name"]] = _profiles(meta.get("offered_qos_profiles"))
    return out


def play(bag: str | Path, *, rate: float = 1.0, clock: bool = False, topics: Iterable[str] | None = None,
         loop: bool = False, wait_s: float = 3.0, log=print) -> PlayStats:
    """
    Publish the messages of ``bag`` with their timing scaled by ``rate`` (see the module docstring).

    Raises
    ------
    BagError
        If the bag cannot be read, a requested topic is not in it, or a message type is not installed.

    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    if not rate > 0:
        raise BagError(f"--rate must be > 0 (1 = recorded speed), got {rate}")
    reader = BagReader(bag)
    available = reader.topics()
    wanted = list(available) if not topics else [t if t.startswith("/") else "/" + t for t in topics]
    unknown = [t for t in wanted if t not in available]
    if unknown:
        raise BagError(f"{bag} has no topic {', '.join(unknown)} (it has {', '.join(sorted(available))})")
    classes = {t: message_class(available[t]) for t in wanted}
    qos = _topic_qos(reader)
    stats = PlayStats()
    context = rclpy.Context()
    # Ctrl-C must reach us as KeyboardInterrupt, between two messages
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    previous_term = signal.signal(signal.SIGTERM, _raise_interrupt)
    # a process started in the background of a shell inherits SIGINT ignored: take it back
    previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    node = None
    try:
        node = rclpy.create_node(NODE_NAME, context=context)
        publishers = {t: node.create_publisher(classes[t], t, qos_from_metadata(qos.get(t, []))) for t in wanted}
        clock_pub = None
        if clock:
            from rosgraph_msgs.msg import Clock
            clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, 10)
        _wait_for_subscribers(publishers, wait_s, log)
        while True:
            _play_once(reader, wanted, publishers, clock_pub, rate, stats)
            stats.loops += 1
            if not loop:
                break
        # a reliable message still unacknowledged when its publisher goes away is lost: let the last ones land
        from rclpy.duration import Duration
        for publisher in publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=2.0))
    except KeyboardInterrupt:
        stats.interrupted = True
    finally:
        signal.signal(signal.SIGTERM, previous_term)
        signal.signal(signal.SIGINT, previous_int)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return stats


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _wait_for_subscribers(publishers: dict, wait_s: float, log) -> None:
    deadline = time.monotonic() + max(0.0, wait_s)
    while True:
        missing = [t for t, p in publishers.items() if p.get_subscription_count() == 0]
        if not missing:
            if wait_s > 0:
                # the publisher has seen the subscriber; give the subscriber's side of the match a moment
                # too, or a volatile first message can be lost
                time.sleep(min(0.5, wait_s))
            return
        if time.monotonic() >= deadline:
            if wait_s > 0:
                log(f"no subscriber after {wait_s:g} s on {', '.join(missing)}; playing anyway")
            return
        time.sleep(0.01)


def _play_once(reader: BagReader, topics: list[str], publishers: dict, clock_pub, rate: float,
               stats: PlayStats) -> None:
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    def publish_clock(bag_ns: int) -> None:
        sec, nanosec = divmod(int(bag_ns), 1_000_000_000)
        clock_pub.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
        stats.clock_messages += 1

    t0_bag = None
    t0_wall = 0.0
    next_clock = 0.0
    for topic, _type, data, log_ns in reader.messages(topics):
        if t0_bag is None:
            t0_bag, t0_wall = log_ns, time.monotonic()
            next_clock = t0_wall
        due = t0_wall + (log_ns - t0_bag) * 1e-9 / rate
        while True:
            now = time.monotonic()
            if clock_pub is not None and now >= next_clock:
                # the bag time now, never past the message about to go out
                publish_clock(min(log_ns, t0_bag + int((now - t0_wall) * rate * 1e9)))
                next_clock += CLOCK_PERIOD_S
                if next_clock < now:              # fell behind (a slow machine): skip, do not burst
                    next_clock = now + CLOCK_PERIOD_S
            if now >= due:
                break
            wake = due if clock_pub is None else min(due, next_clock)
            time.sleep(max(0.0, wake - now))
        publishers[topic].publish(data)
        stats.messages += 1
    if clock_pub is not None and t0_bag is not None:
        publish_clock(log_ns)


def main_play(args) -> int:
    """Run the ``play`` subcommand (called by :mod:`..cli`)."""
    stats = play(args.bag, rate=args.rate, clock=args.clock, topics=args.topics, loop=args.loop,
                 wait_s=args.wait_for_subscribers, log=lambda m: print(m, file=sys.stderr))
    what = "stopped" if stats.interrupted else "played"
    print(f"{what}: {stats.messages} messages" + (f", {stats.clock_messages} /clock" if args.clock else "")
          + (f", {stats.loops} loops" if args.loop else ""))
    return 0
