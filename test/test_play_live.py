"""The live route and the offline route agree: `play --clock` into the running node (use_sim_time) = `replay`."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ros_processes import NodeProcess, new_domain_id, ros_env

pytest.importorskip("rclpy")


def recorded_samples(bag: Path) -> int:
    """/wave_elevation messages the node's bag lists so far (metadata.yaml is rewritten at each flush)."""
    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, TypeError, KeyError, yaml.YAMLError):
        return 0
    return {t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"]}.get("/wave_elevation", 0)


def motions(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(log times, stamps, positions) of /motions, read with rosbags."""
    from rosbags.highlevel import AnyReader

    logs, stamps, rows = [], [], []
    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if c.topic == "/motions"]
        for c, log_time, raw in reader.messages(connections=connections):
            m = reader.deserialize(raw, c.msgtype)
            logs.append(log_time)
            stamps.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            rows.append(np.array(m.position))
    return np.array(logs), np.array(stamps), np.array(rows)


def test_play_into_the_live_node_equals_replay(tmp_path, bundled_db, radiation):
    from floating_body_node import cli
    from floating_body_node.node.parameters import load_parameter_file
    from floating_body_node.node.pipeline import VesselPipeline
    from floating_body_node.tools.replay import replay

    waves = tmp_path / "waves"
    assert cli.main(["waves", "--output", str(waves), "--jonswap", "--hs", "2", "--tp", "9", "--seed", "4",
                     "--duration", "100", "--heading", "90"]) == 0
    env = ros_env(new_domain_id())
    live = tmp_path / "live"
    # the default stamp tolerance: under use_sim_time the node's clock is the bag's, so no sample is refused
    node = NodeProcess(env, "-p", "use_sim_time:=true", "-p", f"record_path:={live}", "-p", "ar_window:=120.0",
                       "-p", "stamp_tolerance:=10.0")
    try:
        node.wait_for("floating_body: 8 modes")
        play = subprocess.run([sys.executable, "-m", "floating_body_node.cli", "play", str(waves), "--clock",
                               "--rate", "4", "--wait-for-subscribers", "20"], env=env, capture_output=True,
                              text=True, timeout=300)
        assert play.returncode == 0, play.stdout + play.stderr
        # the last samples may still be in the node's queue when play exits: wait for the bag to list them
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and recorded_samples(live) < 1000:
            time.sleep(0.2)
    finally:
        code = node.stop(signal.SIGINT)
    assert code == 0, node.output
    # the offline route on exactly what the node received (its own recording of the input)
    params = dict(load_parameter_file(Path(__file__).resolve().parent.parent / "config" / "params.yaml"),
                  ar_window=120.0)
    offline = tmp_path / "offline"
    replay(str(live), str(offline), params, topic="/wave_elevation",
           pipeline=VesselPipeline(params, database=bundled_db, radiation=radiation))
    meta = yaml.safe_load((live / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    received = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    # the node's input is best effort (it must take sensor-data publishers): DDS may drop a sample
    # on a loaded machine; the comparison below is on exactly what the node received
    assert received["/wave_elevation"] >= 990, f"the node received {received['/wave_elevation']} of 1000"
    log_live, stamp_live, q_live = motions(live)
    log_off, stamp_off, q_off = motions(offline)
    assert np.array_equal(stamp_live, stamp_off)
    assert np.max(np.abs(q_live - q_off)) <= 1e-12 * np.max(np.abs(q_off))
    # use_sim_time: the node stamped its recording with the bag's clock, not the wall clock
    first_sample = 1_767_225_600 * 1_000_000_000           # waves' default start, 2026-01-01T00:00:00Z
    assert first_sample <= log_live.min() and log_live.max() <= first_sample + 101 * 1_000_000_000
