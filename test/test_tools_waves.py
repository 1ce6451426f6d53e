"""``floating-body waves``: the bag read back with the independent ``rosbags`` reader."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from floating_body_node.cli import main
from floating_body_node.core.waves import jonswap_components, sample
from floating_body_node.tools.waves import DEFAULT_START, parse_start_time

NS = 1_000_000_000


def read_rosbags(path: Path):
    """(stamps [ns], log times [ns], z [m], frame ids) through rosbags' AnyReader (not our reader)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    stamps, logs, z, frames = [], [], [], set()
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == "/wave_elevation"]
        assert len(conns) == 1 and conns[0].msgtype == "geometry_msgs/msg/PointStamped"
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamps.append(msg.header.stamp.sec * NS + msg.header.stamp.nanosec)
            logs.append(log_ns)
            z.append(msg.point.z)
            frames.add(msg.header.frame_id)
    return np.array(stamps), np.array(logs), np.array(z), frames


def custom_data(path: Path) -> dict:
    return yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]


def waves(*args) -> int:
    return main(["waves", *map(str, args)])


def test_regular_wave_samples_amplitude_and_frequency(tmp_path):
    out = tmp_path / "reg"
    assert waves("--output", out, "--regular", "--amplitude", 1.25, "--omega", 0.6, "--rate", 10,
                 "--duration", 300, "--heading", 135, "--frame", "wave_buoy") == 0
    stamps, logs, z, frames = read_rosbags(out)
    start = parse_start_time(DEFAULT_START)
    assert start == 1767225600 * NS                                  # 2026-01-01T00:00:00Z
    assert len(z) == 3000 and frames == {"wave_buoy"}
    assert np.array_equal(stamps, start + np.arange(3000) * (NS // 10))
    assert np.array_equal(logs, stamps)
    t = (stamps - start) / NS
    assert np.max(np.abs(z - 1.25 * np.cos(0.6 * t))) < 1e-9
    # amplitude and frequency back from the samples alone: the peak of a zero-padded FFT
    spec = np.abs(np.fft.rfft(z * np.hanning(len(z)), 64 * len(z)))
    omega = 2 * np.pi * np.fft.rfftfreq(64 * len(z), 0.1)
    assert omega[np.argmax(spec)] == pytest.approx(0.6, abs=2e-4)
    assert math.sqrt(2) * np.std(z) == pytest.approx(1.25, rel=2e-3)
    meta = custom_data(out)
    assert float(meta["wave_heading_deg"]) == 135.0
    assert meta["wave_kind"] == "regular" and float(meta["omega_rad_s"]) == 0.6
    assert float(meta["amplitude_m"]) == 1.25 and float(meta["rate_hz"]) == 10.0


def test_jonswap_hs_and_reproducibility(tmp_path):
    a, b, c = tmp_path / "a" / "sea", tmp_path / "b" / "sea", tmp_path / "c" / "sea"
    for path, seed in ((a, 7), (b, 7), (c, 8)):
        assert waves("--output", path, "--jonswap", "--hs", 2.0, "--tp", 9.0, "--gamma", 3.3,
                     "--seed", seed, "--heading", 90) == 0
    _, _, z, _ = read_rosbags(a)
    assert len(z) == 12000                                            # 20 min at 10 Hz (the defaults)
    assert 4 * np.std(z) == pytest.approx(2.0, rel=0.05)
    # exactly the samples of the core's own record
    t_ref, z_ref = sample(jonswap_components(2.0, 9.0, 3.3, 90.0, 7, duration_hint=1200.0), 10.0, 1200.0)
    assert np.array_equal(z, z_ref)
    # same arguments, same bytes (every file of the bag directory); another seed, other samples
    files = sorted(p.name for p in a.iterdir())
    assert files == sorted(p.name for p in b.iterdir()) and "metadata.yaml" in files
    for name in files:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    _, _, z_other, _ = read_rosbags(c)
    assert len(z_other) == len(z) and not np.allclose(z_other, z)
    meta = custom_data(a)
    assert meta["wave_kind"] == "jonswap" and meta["seed"] == "7" and float(meta["hs_m"]) == 2.0


def test_csv_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.05, 0.15, 200))                      # irregular times, as measured
    z = rng.normal(0.0, 0.7, 200)
    src = tmp_path / "buoy.csv"
    src.write_text("time_s,elevation_m\n" + "".join(f"{ti!r},{zi!r}\n" for ti, zi in zip(t.tolist(), z.tolist())))
    out = tmp_path / "csv_bag"
    assert waves("--output", out, "--csv", src, "--start-time", "2025-06-01T12:00:00Z", "--heading", 45) == 0
    stamps, _, z_back, _ = read_rosbags(out)
    start = parse_start_time("2025-06-01T12:00:00Z")
    assert np.array_equal(z_back, z)
    assert np.array_equal(stamps, start + np.round((t - t[0]) * NS).astype(np.int64))
    meta = custom_data(out)
    assert meta["wave_kind"] == "csv" and meta["source_csv"] == "buoy.csv" and float(meta["wave_heading_deg"]) == 45


@pytest.mark.parametrize("body, message", [
    ("time_s,elevation_m\n0,0.1\n0.1,abc\n", "line 3"),
    ("time_s,elevation_m\n0,0.1\n0.1,nan\n", "NaN"),
    ("time_s,elevation_m\n0,0.1\n0.1\n", "expected 2 columns"),
    ("time_s,elevation_m\n0,0.1\n0.2,0.3\n0.2,0.1\n", "increase strictly"),
    ("time_s,elevation_m\n0,0.1\n0.2,0.3\n0.1,0.1\n", "line 4"),
    ("0,0.1\n0.1,0.2\n", "header line"),
    ("time_s,elevation_m\n", "no data rows"),
    ("", "empty"),
])
def test_bad_csv_is_one_line_and_exit_2(tmp_path, capsys, body, message):
    src = tmp_path / "bad.csv"
    src.write_text(body)
    assert waves("--output", tmp_path / "out", "--csv", src) == 2
    err = capsys.readouterr().err
    assert err.startswith("floating-body waves: error:") and err.count("\n") == 1
    assert message in err
    assert not (tmp_path / "out").exists()                            # nothing half-written


def test_bad_settings_exit_2(tmp_path, capsys):
    assert waves("--output", tmp_path / "x", "--regular", "--amplitude", 1.0) == 2
    assert "--omega" in capsys.readouterr().err
    assert waves("--output", tmp_path / "y", "--jonswap", "--hs", 2, "--tp", 9, "--rate", 0.05) == 2
    assert "alias" in capsys.readouterr().err
    assert waves("--output", tmp_path / "z", "--regular", "--amplitude", 1, "--omega", 1,
                 "--start-time", "yesterday") == 2
    assert "ISO 8601" in capsys.readouterr().err


def read_sensors(path: Path) -> dict:
    """Per frame id: (stamps [ns], x, y, z) through rosbags' AnyReader, in the bag's order."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict = {}
    order = []
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == "/wave_elevation"]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            t = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
            order.append(t)
            out.setdefault(msg.header.frame_id, []).append((t, msg.point.x, msg.point.y, msg.point.z))
    assert order == sorted(order)                               # every sensor's samples in stamp order
    return {k: tuple(np.array(col) for col in zip(*v)) for k, v in out.items()}


def test_probes_at_their_positions_and_rates(tmp_path):
    out = tmp_path / "probes"
    assert waves("--output", out, "--jonswap", "--hs", 2, "--tp", 9, "--seed", 3, "--duration", 60, "--rate", 10,
                 "--probe", "radar,0,0", "--probe", "buoy,0,-150,4", "--spreading", 0) == 0
    sensors = read_sensors(out)
    assert set(sensors) == {"radar", "buoy"}
    t_r, x_r, y_r, z_r = sensors["radar"]
    t_b, x_b, y_b, z_b = sensors["buoy"]
    assert len(t_r) == 600 and len(t_b) == 240                 # each at its own rate
    assert np.all(x_r == 0) and np.all(y_r == 0) and np.all(x_b == 0) and np.all(y_b == -150)
    comps = jonswap_components(2.0, 9.0, 3.3, 90.0, 3, duration_hint=60.0)
    assert np.allclose(z_r, sample(comps, 10.0, 60.0)[1], atol=1e-12)
    # the buoy's elevation: the same components shifted by exp(i k y sin(beta)), deep water, written here
    k = comps.omega ** 2 / 9.81
    x = comps.complex_amplitudes * np.exp(1j * k * (-150.0))
    t = np.arange(240) / 4.0
    expected = (np.exp(-1j * np.outer(t, comps.omega)) @ x).real
    assert np.allclose(z_b, expected, atol=1e-9)
    assert custom_data(out)["probes"] == "radar:0:0:10 buoy:0:-150:4"


def test_short_crested_probes_decorrelate_across_the_waves(tmp_path):
    out = tmp_path / "short"
    assert waves("--output", out, "--jonswap", "--hs", 2, "--tp", 9, "--duration", 600, "--rate", 2,
                 "--probe", "a,-60,0", "--probe", "b,60,0", "--spreading", 4) == 0
    sensors = read_sensors(out)
    assert np.corrcoef(sensors["a"][3], sensors["b"][3])[0, 1] < 0.9
    assert waves("--output", tmp_path / "bad", "--jonswap", "--hs", 2, "--tp", 9, "--probe", "a,1") == 2
    assert waves("--output", tmp_path / "bad2", "--regular", "--amplitude", 1, "--omega", 1,
                 "--spreading", 2) == 2


def _joint_states(path: Path, topic: str):
    """Stamps [ns], names and positions of a JointState topic through rosbags' AnyReader."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    stamps, names, positions = [], None, []
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        assert len(conns) == 1 and conns[0].msgtype == "sensor_msgs/msg/JointState"
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamps.append(msg.header.stamp.sec * NS + msg.header.stamp.nanosec)
            names = tuple(msg.name)
            positions.append(np.array(msg.position))
    return np.array(stamps), names, np.array(positions)


def test_truth_measured_motions_of_a_vessel_that_differs_from_the_model(tmp_path, capsys):
    out = tmp_path / "truth"
    assert waves("--output", out, "--jonswap", "--hs", 2.0, "--tp", 9.0, "--seed", 3, "--duration", 60,
                 "--truth-roll-damping", 3, "--truth-gm", 0.92, "--truth-wave-loads", 1.08) == 0
    stamps, names, measured = _joint_states(out, "/measured_motions")
    t_true, true_names, truth = _joint_states(out, "/truth_motions")
    start = parse_start_time(DEFAULT_START)
    assert names == ("heave", "roll", "pitch", "wire_angle_x", "wire_angle_y")
    assert len(stamps) == 600 and np.array_equal(stamps - start, np.arange(600) * NS // 10)
    assert np.array_equal(t_true, stamps) and true_names[:8][3] == "roll"
    # the noise is the node's defaults: heave 0.05 m, roll 3.5e-4 rad
    diff = measured - truth[:, [true_names.index(n) for n in names]]
    assert np.std(diff[:, 0]) == pytest.approx(0.05, rel=0.15)
    assert np.std(diff[:, 1]) == pytest.approx(3.5e-4, rel=0.15)
    settings = custom_data(out)
    assert settings["truth_roll_damping_factor"] == "3.0"
    # the elevation is as without the truth: the same bytes of /wave_elevation
    plain = tmp_path / "plain"
    assert waves("--output", plain, "--jonswap", "--hs", 2.0, "--tp", 9.0, "--seed", 3, "--duration", 60) == 0
    assert np.array_equal(read_rosbags(out)[2], read_rosbags(plain)[2])
    # replayed: the node's filter takes them, twice the same
    replays = []
    for name in ("r1", "r2"):
        assert main(["replay", str(out), "--params", str(Path(__file__).parents[1] / "config" / "params.yaml"),
                     "--output", str(tmp_path / name)]) == 0
        replays.append(_joint_states(tmp_path / name, "/motions"))
    assert len(_joint_states(tmp_path / "r1", "/measured_motions")[0]) == 600
    assert np.array_equal(replays[0][2], replays[1][2])
    capsys.readouterr()


def test_truth_options_refuse_what_they_cannot_make(tmp_path, capsys):
    csv = tmp_path / "eta.csv"
    csv.write_text("time_s,elevation_m\n0,0\n0.1,0.1\n")
    assert main(["waves", "--output", str(tmp_path / "a"), "--csv", str(csv), "--truth-gm", "0.9"]) == 2
    assert "generated sea" in capsys.readouterr().err
    assert waves("--output", tmp_path / "b", "--jonswap", "--hs", 2, "--tp", 9, "--duration", 30,
                 "--truth-measure", "heave,crane_boom") == 2
    assert "crane_boom" in capsys.readouterr().err
    assert waves("--output", tmp_path / "c", "--jonswap", "--hs", 2, "--tp", 9, "--duration", 30,
                 "--truth-gm", -1) == 2
    assert "gm_factor" in capsys.readouterr().err
