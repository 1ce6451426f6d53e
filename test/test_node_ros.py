"""
The node over real DDS: three processes (publisher, node, this test), parameters at run time, signals, bad start.

Checks against an independent route: the node's confirmed motions equal the
simulator's whole-record run on the samples it received (read back from its
own bag with the strict ``rosbags`` reader), and its nowcasts equal an offline
pipeline fed the same samples with the same parameter change at the same point.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ros_processes import NS, PARAMS, ROOT, NodeProcess, new_domain_id, publish_record, ros_env
from pipeline_feed import feed

rclpy = pytest.importorskip("rclpy")


def wave_record(t0_s: float, seconds: float, rate_hz: float = 10.0):
    t = (t0_s * NS + np.arange(int(seconds * rate_hz)) * int(NS / rate_hz)).astype(np.int64)
    w = np.array([0.52, 0.63, 0.78, 0.95])
    z = (np.array([0.6, 0.5, 0.3, 0.2]) * np.cos(np.outer(t / NS, w) + np.array([0.1, 1.2, 2.3, 0.7]))).sum(1)
    return t, z


class Listener:
    """A subscriber in this process (its own rclpy context) to the node's outputs."""

    def __init__(self, env: dict[str, str]) -> None:
        import os

        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from trajectory_msgs.msg import JointTrajectory

        for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
            os.environ[key] = env[key]
        self.context = rclpy.Context()
        # the domain given, not one an earlier context of this process left to the middleware
        rclpy.init(context=self.context, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node("test_listener", context=self.context)
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
        self.messages: dict[str, list] = {"motions": [], "motions/confirmed": [], "/diagnostics": [],
                                          "sectional_loads": [], "prediction": []}
        for topic, kind in (("motions", JointState), ("motions/confirmed", JointState),
                            ("/diagnostics", DiagnosticArray), ("sectional_loads", JointState),
                            ("prediction", JointTrajectory)):
            self.node.create_subscription(kind, topic, lambda m, t=topic: self.messages[t].append(m), qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception:  # noqa: BLE001 - the context went down at close
            pass

    def diagnostic(self, name: str, key: str) -> str | None:
        for msg in reversed(self.messages["/diagnostics"]):
            for status in msg.status:
                if status.name == name:
                    for kv in status.values:
                        if kv.key == key:
                            return kv.value
        return None

    def matched(self, topic: str = "motions", timeout: float = 30.0) -> None:
        """Wait until this listener has discovered the node's publisher of ``topic`` (volatile: else lost)."""
        self.wait(lambda: self.node.count_publishers(topic) > 0, timeout, f"the node's {topic} publisher")

    def wait(self, predicate, timeout: float = 60.0, what: str = "") -> None:
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if predicate():
                return
            time.sleep(0.1)
        raise AssertionError(f"timed out waiting for {what}")

    def set_parameters(self, **values):
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        client = self.node.create_client(SetParameters, "/floating_body/set_parameters")
        assert client.wait_for_service(timeout_sec=30), "set_parameters service not found"
        request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                    for k, v in values.items()])
        future = client.call_async(request)
        t_end = time.monotonic() + 30
        while not future.done() and time.monotonic() < t_end:
            time.sleep(0.05)
        assert future.done(), "set_parameters did not answer"
        return future.result().results

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(5)


def stamps(msgs) -> np.ndarray:
    return np.array([m.header.stamp.sec * NS + m.header.stamp.nanosec for m in msgs], dtype=np.int64)


def read_bag(path: Path):
    """Topic -> list of (log time, message) with the independent rosbags reader."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([path]) as reader:
        for connection, log_time, raw in reader.messages():
            out.setdefault(connection.topic, []).append((log_time, reader.deserialize(raw, connection.msgtype)))
    return out


@pytest.fixture()
def domain():
    return ros_env(new_domain_id())


def test_two_processes_whole_record_parameters_and_sigint(domain, tmp_path, bundled_db, radiation):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from floating_body_node.core.simulator import Simulator
    from floating_body_node.node import conversions as cv
    from floating_body_node.node.parameters import load_parameter_file
    from floating_body_node.node.pipeline import VesselPipeline

    bag = tmp_path / "bag"
    node = NodeProcess(domain, "-p", f"record_path:={bag}", "-p", "ar_window:=120.0")
    listener = Listener(domain)
    try:
        node.wait_for("floating_body: 8 modes")
        listener.matched()
        t1, z1 = wave_record(1000.0, 80.0)
        t2, z2 = wave_record(1080.0, 40.0)
        done = publish_record(domain, t1, z1, 50.0, tmp_path, "phase1")
        assert done.returncode == 0, done.stderr
        listener.wait(lambda: len(listener.messages["motions"]) >= len(t1) - 5, what="the motions of phase 1")
        time.sleep(1.0)
        results = listener.set_parameters(wire_length=30.0)
        assert results[0].successful, results[0].reason
        refused = listener.set_parameters(payload_mass=1.0e9)
        assert not refused[0].successful and "less than the vessel" in refused[0].reason
        read_only = listener.set_parameters(time_step=0.1)
        assert not read_only[0].successful and "read-only" in read_only[0].reason.lower()
        done = publish_record(domain, t2, z2, 50.0, tmp_path, "phase2")
        assert done.returncode == 0, done.stderr
        listener.wait(lambda: len(listener.messages["motions"]) >= len(t1) + len(t2) - 10,
                      what="the motions of phase 2")
        listener.wait(lambda: listener.diagnostic("floating_body: simulator", "wire_length_m") == "30",
                      what="the new wire length on /diagnostics")
        time.sleep(1.0)
        process_state = listener.diagnostic("floating_body: simulator", "prediction_process")
    finally:
        code = node.stop(signal.SIGINT)
        listener.close()
    assert code == 0, node.output
    assert process_state == "running"
    assert "Traceback" not in node.output, node.output

    # the bag is finalized: the strict reader opens it; what the node received is in it
    recorded = read_bag(bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert all(counts[topic] == len(msgs) for topic, msgs in recorded.items())
    received = [m for _, m in recorded["/wave_elevation"]]
    t_in = stamps(received)
    z_in = np.array([m.point.z for m in received])
    n_phase1 = int(np.sum(t_in < t2[0]))
    assert len(t_in) >= 0.97 * (len(t1) + len(t2)), f"the node received {len(t_in)} of {len(t1) + len(t2)}"

    # confirmed motions (phase 1, before the change) = the whole-record run on the received samples
    params = load_parameter_file(PARAMS)
    grid = t_in[0] + np.arange((t_in[-1] - t_in[0]) // (NS // 20) + 1) * (NS // 20)
    eta = np.interp(grid.astype(float), t_in.astype(float), z_in)
    sim = Simulator(bundled_db, radiation, dt=0.05, heading_deg=params["heading_deg"],
                    extra_damping=params["extra_damping"], station_keeping=params["station_keeping_stiffness"])
    whole = sim.simulate_elevation(eta)
    confirmed = listener.messages["motions/confirmed"]
    c_stamps = stamps(confirmed)
    before = c_stamps < t_in[n_phase1 - 1] - int(30.0 * NS)          # more than the 28.5 s lead time
    assert before.sum() > 300
    k = (c_stamps[before] - grid[0]) // (NS // 20)
    got = np.array([list(m.position) for m in np.array(confirmed, dtype=object)[before]])
    ref = whole[k, :8]
    assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))

    # every nowcast = an offline pipeline, the same samples, the change after the same sample
    pipe = VesselPipeline(dict(params, ar_window=120.0), database=bundled_db, radiation=radiation)
    offline, offline_predictions = [], {}
    for i, (t, z) in enumerate(zip(t_in, z_in)):
        if i == n_phase1:
            pipe.set_parameters({"wire_length": 30.0})
        for topic, m in feed(pipe, cv.elevation_message(int(t), float(z), "world")):
            if topic == "motions":
                offline.append(deserialize_message(m, JointState))
            elif topic == "prediction":
                msg = deserialize_message(m, JointTrajectory)
                offline_predictions[int(stamps([msg])[0])] = msg
    live = listener.messages["motions"]
    assert len(live) == len(offline)
    assert np.array_equal(stamps(live), stamps(offline))
    # the bag holds the published motions whose stamp opens a record_output_period, the input whole
    period = int(round(params["record_output_period"] * NS))
    cells = stamps(live) // period
    opening = stamps(live)[np.concatenate([[True], cells[1:] != cells[:-1]])]
    assert period > 0 and np.array_equal(stamps([m for _, m in recorded["/motions"]]), opening)
    # the node builds a sample's other messages for their takers only: loads has no subscriber here and is
    # in the bag at the same stamps; motions/confirmed has one (this listener) and came at every step
    assert np.array_equal(stamps([m for _, m in recorded["/loads"]]), opening)
    assert np.array_equal(stamps([m for _, m in recorded["/loads/confirmed"]]),
                          stamps([m for _, m in recorded["/motions/confirmed"]]))
    lead = int(round(28.5 * NS))
    assert len(c_stamps) > 800 and np.array_equal(c_stamps + lead, t_in[t_in - t_in[0] >= lead])
    a = np.array([list(m.position) for m in live])
    b = np.array([list(m.position) for m in offline])
    assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))
    # the predictions (made in the node's prediction process) = the offline pipeline's at the same sample,
    # before and after the change (one may be skipped while the one before is still being made)
    live_predictions = listener.messages["prediction"]
    assert len(live_predictions) >= 0.9 * len(offline_predictions) and len(offline_predictions) > 200
    after_change = 0
    for msg in live_predictions:
        ref = offline_predictions[int(stamps([msg])[0])]
        got_p = np.array([list(pt.positions) for pt in msg.points])
        ref_p = np.array([list(pt.positions) for pt in ref.points])
        assert got_p.shape == ref_p.shape and np.max(np.abs(got_p - ref_p)) <= 1e-12 * np.max(np.abs(ref_p))
        after_change += int(stamps([msg])[0]) >= t_in[n_phase1]
    assert after_change > 50
    # the bag holds the accepted change (not the refused ones), and a replay of the bag applies it where it
    # happened among the samples: the replay's motions are the live ones
    from floating_body_node.tools.replay import replay
    events = recorded["/parameter_events"]
    assert len(events) == 1 and [p.name for p in events[0][1].changed_parameters] == ["wire_length"]
    # with the node's parameters (NodeProcess runs it with stamp_tolerance 0: the record is stamped from 100 s
    # and the bag's log times are the wall clock's)
    replay(str(bag), str(tmp_path / "replayed"), dict(params, ar_window=120.0, stamp_tolerance=0.0))
    replayed = [m for _, m in read_bag(tmp_path / "replayed")["/motions"]]
    live_at = dict(zip(stamps(live).tolist(), live))
    assert len(replayed) > 100 and all(s in live_at for s in stamps(replayed).tolist())
    r = np.array([list(m.position) for m in replayed])
    l_ = np.array([list(live_at[s].position) for s in stamps(replayed).tolist()])
    assert np.max(np.abs(r - l_)) <= 1e-12 * np.max(np.abs(l_))
    # and the change mattered: the pendulum after it differs from a run without it
    pipe_same = VesselPipeline(dict(params, ar_window=120.0), database=bundled_db, radiation=radiation)
    same = [deserialize_message(m, JointState) for t, z in zip(t_in, z_in)
            for topic, m in feed(pipe_same, cv.elevation_message(int(t), float(z), "world")) if topic == "motions"]
    c = np.array([list(m.position) for m in same])
    assert np.max(np.abs(a[n_phase1 + 50:, 6:] - c[n_phase1 + 50:, 6:])) > 1e-3 * np.max(np.abs(c[:, 6:]))


@pytest.mark.parametrize("record_process", [True, False])
def test_sigkill_leaves_a_readable_bag(domain, tmp_path, record_process):
    """
    Check what a bag holds after the node is killed.

    What a bag holds after the node is killed: with the writer process, everything the node had
    passed on, finalized; with the writer thread, every chunk up to the last flush (no footer).
    """
    from floating_body_node.bag.reader import BagReader

    bag = tmp_path / "bag"
    # every sample's outputs recorded (record_output_period 0), so that what survived can be counted per sample
    node = NodeProcess(domain, "-p", f"record_path:={bag}", "-p", f"record_process:={str(record_process).lower()}",
                       "-p", "record_output_period:=0.0")
    try:
        node.wait_for("floating_body: 8 modes")
        t, z = wave_record(500.0, 30.0)
        result = {}
        pub = threading.Thread(target=lambda: result.update(done=publish_record(domain, t, z, 20.0, tmp_path)))
        pub.start()
        time.sleep(12.0)                          # the publisher waits for matching, then 20 samples/s
    finally:
        node.stop(signal.SIGKILL)
    pub.join(60)
    if record_process:
        # the writer process sees the pipe close and finalizes the bag: the strict reader opens it
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end:
            try:
                recorded = read_bag(bag)
                break
            except Exception:  # noqa: BLE001 - not finalized yet
                time.sleep(0.5)
        else:
            raise AssertionError("the writer process did not finalize the bag after the node was killed")
        samples = recorded["/wave_elevation"]
        assert len(samples) >= 60, f"only {len(samples)} samples survived"
        assert len(recorded["/motions"]) >= len(samples) - 5
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        listed = {x["topic_metadata"]["name"]: x["message_count"] for x in meta["topics_with_message_count"]}
        assert listed["/wave_elevation"] == len(samples)
        return
    reader = BagReader(bag)
    samples = [d for topic, _, d, _ in reader.messages(["/wave_elevation"])]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {x["topic_metadata"]["name"]: x["message_count"] for x in meta["topics_with_message_count"]}
    # what it holds: every sample up to the last flush (at most ~1 s before the kill), metadata.yaml as of then
    assert len(samples) >= 60, f"only {len(samples)} samples survived"
    assert listed["/wave_elevation"] <= len(samples) <= listed["/wave_elevation"] + 40
    assert reader.recovery and reader.recovery[0].message_count > 0
    motions = list(reader.messages(["/motions"]))
    assert len(motions) >= len(samples) - 40


@pytest.mark.parametrize("args, message", [
    (["-p", "database:=/nonexistent/vessel.npz"], "vessel.npz"),
    (["-p", "time_step:=fast"], "time_step"),
    (["-p", "horizon:=5000.0"], "horizon"),
    (["-p", "extra_damping:=[1.0, 2.0]"], "one per mode"),
])
def test_bad_start_is_one_clear_line_and_exit_2(domain, tmp_path, args, message):
    proc = subprocess.run([sys.executable, "-m", "floating_body_node.node.ros_node", "--ros-args",
                           "--params-file", str(PARAMS), "-p", "record:=false", *args], env=domain,
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and message in proc.stderr, proc.stderr


def test_truncated_database_and_malformed_parameter_file(domain, tmp_path):
    db = tmp_path / "cut.npz"
    db.write_bytes((ROOT / "config" / "crane_barge.npz").read_bytes()[:50000])
    bad_yaml = tmp_path / "bad.yaml"
    bad_yaml.write_text("floating_body:\n  ros__parameters:\n    heading_deg: [1, 2\n")
    for args in (["-p", f"database:={db}"], ["--params-file", str(bad_yaml)]):
        proc = subprocess.run([sys.executable, "-m", "floating_body_node.node.ros_node", "--ros-args",
                               "-p", "record:=false", *args], env=domain, capture_output=True, text=True,
                              timeout=120, cwd=tmp_path)
        assert proc.returncode == 2, proc.stdout + proc.stderr
        assert "Traceback" not in proc.stderr and "error" in proc.stderr, proc.stderr


def test_unwritable_record_path_stops_recording_not_the_node(domain, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    node = NodeProcess(domain, "-p", f"record_path:={blocker / 'bag'}")
    listener = Listener(domain)
    try:
        node.wait_for("floating_body: 8 modes")
        listener.matched()
        t, z = wave_record(100.0, 10.0)
        # a sensor-data (best-effort) publisher this time: the input QoS takes both kinds
        assert publish_record(domain, t, z, 50.0, tmp_path, qos="sensor_data").returncode == 0
        listener.wait(lambda: len(listener.messages["motions"]) >= len(t) - 5, what="motions without recording")
        listener.wait(lambda: (listener.diagnostic("floating_body: recorder", "state") or "").startswith("stopped"),
                      what="the recorder's state on /diagnostics")
    finally:
        code = node.stop(signal.SIGINT)
        listener.close()
    assert code == 0, node.output
    assert "recording to" in node.output and "stopped" in node.output


def test_the_elastic_barge_runs_from_its_database_and_publishes_sectional_loads(domain, tmp_path, elastic_db,
                                                                                elastic_radiation):
    """
    Check the node on the elastic barge's database (issue 6).

    Issue 6: the node runs the elastic barge's database with its own parameter file, no code change;
    its sectional loads come over DDS, equal to the offline pipeline on the samples the node recorded.
    """
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from floating_body_node.node import conversions as cv
    from floating_body_node.node.parameters import load_parameter_file
    from floating_body_node.node.pipeline import VesselPipeline

    params_file = ROOT / "config" / "elastic_params.yaml"
    bag = tmp_path / "bag"
    node = NodeProcess(domain, "-p", f"record_path:={bag}", "-p", "sections:=[0.0]", params=params_file)
    listener = Listener(domain)
    try:
        node.wait_for("floating_body: 11 modes", timeout=150.0)
        t1, z1 = wave_record(500.0, 60.0)             # longer than the 36 s lead time at 150 deg
        done = publish_record(domain, t1, z1, 50.0, tmp_path, "elastic")
        assert done.returncode == 0, done.stderr
        listener.wait(lambda: len(listener.messages["sectional_loads"]) >= len(t1) - 5, what="the sectional loads")
        time.sleep(0.5)
    finally:
        code = node.stop(signal.SIGINT)
        listener.close()
    assert code == 0, node.output
    recorded = read_bag(bag)
    assert "/sectional_loads/confirmed" in recorded and "/prediction/sectional_loads" in recorded
    received = [m for _, m in recorded["/wave_elevation"]]
    params = dict(load_parameter_file(params_file), sections=[0.0])
    pipe = VesselPipeline(params, database=elastic_db, radiation=elastic_radiation)
    offline = [deserialize_message(m, JointState) for msg in received
               for topic, m in feed(pipe, cv.elevation_message(int(cv.from_time(msg.header.stamp)),
                                                               float(msg.point.z), "world"))
               if topic == "sectional_loads"]
    live = listener.messages["sectional_loads"]
    assert len(live) == len(offline) and list(live[0].name) == list(offline[0].name)
    a = np.array([list(m.effort) for m in live])
    b = np.array([list(m.effort) for m in offline])
    assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)) and np.max(np.abs(b)) > 0.0


def test_a_killed_prediction_process_leaves_the_node_predicting(domain, tmp_path):
    """
    Check that the node goes on when the prediction process dies.

    The prediction process dies (SIGKILL): the node says so on /diagnostics and in its log, and goes
    on publishing motions and predictions (made in its worker thread from then on).
    """
    import os

    node = NodeProcess(domain, "-p", "record:=false")
    listener = Listener(domain)
    try:
        node.wait_for("floating_body: 8 modes")
        listener.matched()
        t, z = wave_record(2000.0, 20.0)
        assert publish_record(domain, t, z, 50.0, tmp_path, "before").returncode == 0
        listener.wait(lambda: listener.diagnostic("floating_body: simulator", "prediction_process") == "running"
                      and len(listener.messages["prediction"]) >= 5, what="predictions from the process")
        pid = int(listener.diagnostic("floating_body: simulator", "prediction_process_pid"))
        assert pid != node.proc.pid
        os.kill(pid, signal.SIGKILL)
        listener.wait(lambda: (listener.diagnostic("floating_body: simulator", "prediction_process") or "")
                      .startswith("stopped"), what="the stopped prediction process on /diagnostics")
        n_motions, n_predictions = len(listener.messages["motions"]), len(listener.messages["prediction"])
        t2, z2 = wave_record(2020.0, 20.0)
        assert publish_record(domain, t2, z2, 50.0, tmp_path, "after").returncode == 0
        listener.wait(lambda: len(listener.messages["motions"]) >= n_motions + len(t2) - 5,
                      what="the motions after the kill")
        listener.wait(lambda: len(listener.messages["prediction"]) >= n_predictions + 20,
                      what="predictions after the kill (20 s of input at 2 Hz: 40)")
        after = stamps(listener.messages["prediction"][n_predictions:])
        assert after.min() >= t2[0] - int(1e9) and len(np.unique(after)) == len(after)
    finally:
        code = node.stop(signal.SIGINT)
        listener.close()
    assert code == 0, node.output
    assert "the predictions go on in a thread of the node" in node.output
    assert "Traceback" not in node.output, node.output


def test_measured_motions_over_dds_are_taken_counted_and_recorded(domain, tmp_path):
    """A roll measured on measured_motions from another process: the filter takes it, /diagnostics says so."""
    bag = tmp_path / "bag"
    node = NodeProcess(domain, "-p", f"record_path:={bag}", "-p", "prediction_rate:=0.0")
    listener = Listener(domain)
    try:
        node.wait_for("floating_body: 8 modes")
        listener.matched()
        t, z = wave_record(100.0, 30.0)
        rolls = 0.01 * np.sin(0.6 * (t - t[0]) / NS)
        rolls[len(rolls) // 2] = 1.0                      # one corrupted reading: an outlier
        assert publish_record(domain, t, z, 50.0, tmp_path, rolls=rolls).returncode == 0
        listener.wait(lambda: len(listener.messages["motions"]) >= len(t) - 5, what="motions")
        status = "floating_body: measured motions"
        listener.wait(lambda: listener.diagnostic(status, "filter") == "on", what="the filter on /diagnostics")
        listener.wait(lambda: int(listener.diagnostic(status, "roll_accepted") or 0) >= 0.8 * len(t),
                      what="the measured rolls taken")
        assert int(listener.diagnostic(status, "roll_outliers")) >= 1
    finally:
        code = node.stop(signal.SIGINT)
        listener.close()
    assert code == 0, node.output
    recorded = read_bag(bag)
    assert len(recorded["/measured_motions"]) == len(t)
    # a replay of the node's bag takes the measured motions where they came: the live motions again
    from floating_body_node.node.parameters import load_parameter_file
    from floating_body_node.tools.replay import replay
    params = dict(load_parameter_file(PARAMS), prediction_rate=0.0, stamp_tolerance=0.0)
    replay(str(bag), str(tmp_path / "replayed"), params, log=lambda level, message: None)
    replayed = [m for _, m in read_bag(tmp_path / "replayed")["/motions"]]
    live_at = dict(zip(stamps(listener.messages["motions"]).tolist(), listener.messages["motions"]))
    assert len(replayed) > 30 and all(s in live_at for s in stamps(replayed).tolist())
    r = np.array([list(m.position) for m in replayed])
    live = np.array([list(live_at[s].position) for s in stamps(replayed).tolist()])
    assert np.max(np.abs(r - live)) <= 1e-9 * np.max(np.abs(live))
