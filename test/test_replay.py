"""
Replay: the bundled bags replay to their bundled outputs; a regular-wave bag matches the `rao` command.

Both read the bags back with the independent ``rosbags`` reader.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT

BAGS = ROOT / "bags"
BUNDLED = ("regular_beam", "jonswap_beam", "jonswap_quartering", "jonswap_beam_buoy")
PARAMS = ROOT / "config" / "params.yaml"


def read_all(path: Path) -> dict[str, list]:
    """Topic -> [(log time, raw CDR)] with rosbags."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([path]) as reader:
        for connection, log_time, raw in reader.messages():
            out.setdefault(connection.topic, []).append((log_time, bytes(raw)))
    return out


def decode(path: Path, topic: str) -> list:
    """Read the messages of one topic, deserialized by rosbags."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections)]


def numbers(msg) -> np.ndarray:
    """Every number in a (rosbags) message, flattened in field order."""
    values: list[float] = []

    def walk(obj) -> None:
        if isinstance(obj, (int, float, np.integer, np.floating)) and not isinstance(obj, bool):
            values.append(float(obj))
        elif isinstance(obj, np.ndarray):
            values.extend(np.asarray(obj, dtype=float).ravel().tolist())
        elif isinstance(obj, (list, tuple)):
            for item in obj:
                walk(item)
        elif isinstance(obj, str):
            pass
        elif hasattr(obj, "__dataclass_fields__"):
            for name in obj.__dataclass_fields__:
                if name != "__msgtype__":
                    walk(getattr(obj, name))
    walk(msg)
    return np.array(values)


@pytest.fixture(scope="module")
def replayed(tmp_path_factory, bundled_db, radiation):
    """Each bundled wave bag replayed again with the default parameters (the pipeline fitted once)."""
    from floating_body_node.node.parameters import load_parameter_file
    from floating_body_node.node.pipeline import VesselPipeline
    from floating_body_node.tools.replay import replay

    params = load_parameter_file(PARAMS)
    out = {}
    for name in BUNDLED:
        target = tmp_path_factory.mktemp("replay") / name
        pipe = VesselPipeline(params, database=bundled_db, radiation=radiation)
        replay(str(BAGS / name), str(target), params, pipeline=pipe)
        out[name] = target
    return out


@pytest.mark.parametrize("name", BUNDLED)
def test_replay_reproduces_the_bundled_output(replayed, name):
    reference = read_all(BAGS / "replay" / name)
    again = read_all(replayed[name])
    assert set(again) == set(reference)
    skip = {"/diagnostics"}                # the database path differs between checkouts
    for topic in sorted(set(reference) - skip):
        ref, new = reference[topic], again[topic]
        assert len(ref) == len(new), topic
        assert [r[0] for r in ref] == [n[0] for n in new], f"{topic}: log times differ"
        if all(r[1] == n[1] for r, n in zip(ref, new)):
            continue                                            # the same bytes
        for msg_r, msg_n in zip(decode(BAGS / "replay" / name, topic), decode(replayed[name], topic)):
            a, b = numbers(msg_r), numbers(msg_n)
            assert a.shape == b.shape, topic
            assert np.array_equal(np.isnan(a), np.isnan(b)), f"{topic}: bands missing in one only"
            a, b = a[~np.isnan(a)], b[~np.isnan(b)]
            scale = max(np.max(np.abs(a)), 1e-30)
            assert np.max(np.abs(a - b)) <= 1e-8 * scale, f"{topic}: values differ beyond round-off"


def test_regular_wave_bag_matches_the_rao_command(replayed, tmp_path):
    """Steady-state amplitudes of roll, sway and both pendulum angles vs `floating-body rao`, to 1 %."""
    from floating_body_node import cli
    from floating_body_node.analysis.rao_table import read_rao_csv

    meta_amp, omega = 0.5, 0.7                  # bags/regular_beam: waves --regular --amplitude 0.5 --omega 0.7
    msgs = decode(replayed["regular_beam"], "/motions/confirmed")
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])
    q = np.array([m.position for m in msgs])
    names = list(msgs[0].name)
    late = t > t[-1] - 400.0                     # the last 400 s: the ramp and the transients are over
    tt = t[late] - t[late][0]
    # least squares: mean, drift, the wave frequency, and the two slow natural modes as nuisance terms
    cols = [np.ones_like(tt), tt]
    for w in (omega, 0.514, 0.623):
        cols += [np.cos(w * tt), np.sin(w * tt)]
    basis = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(basis, q[late], rcond=None)
    amplitude = np.hypot(coef[2], coef[3]) / meta_amp
    csv = tmp_path / "rao.csv"
    assert cli.main(["rao", "--params", str(PARAMS), "--heading", "90", "--omega-min", str(omega),
                     "--omega-max", str(omega), "--csv", str(csv)]) == 0
    rao = read_rao_csv(csv)
    for mode in ("sway", "roll", "pendulum_alpha", "pendulum_gamma"):
        expected = rao[f"{mode}_amp"][0]
        got = amplitude[names.index(mode)]
        assert got == pytest.approx(expected, rel=0.01), f"{mode}: replay {got:.6g}, rao {expected:.6g}"


def test_replay_errors_are_one_line_and_exit_2(tmp_path, capsys):
    from floating_body_node import cli

    cases = [
        (["replay", str(tmp_path / "missing"), "--output", str(tmp_path / "o1")], "does not exist"),
        (["replay", str(BAGS / "regular_beam"), "--output", str(tmp_path / "o2"), "--set", "horizon=5000"],
         "above its maximum"),
        (["replay", str(BAGS / "regular_beam"), "--output", str(tmp_path / "o3"), "--set", "bogus=1"],
         "unknown parameter 'bogus'"),
        (["replay", str(BAGS / "regular_beam"), "--output", str(BAGS / "regular_beam")], "not empty"),
        (["replay", str(BAGS / "regular_beam"), "--output", str(tmp_path / "o4"), "--topic", "/nope"],
         "has no topic '/nope'"),
    ]
    for argv, message in cases:
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err


PER_SAMPLE = ("/motions", "/motions/confirmed", "/loads/confirmed", "/payload/confirmed", "/loads", "/payload",
              "/crane_tip_wrench", "/vessel_pose")
PREDICTIONS = ("/prediction", "/prediction/std", "/prediction/loads", "/prediction/loads_std")


@pytest.mark.parametrize("hindcast", [False, True])
def test_the_bag_holds_the_full_rate_messages_at_its_record_periods(tmp_path, bundled_db, radiation, hindcast):
    """The default bag = the full-rate bag's messages whose stamp opens a record period; the input whole."""
    import struct

    from floating_body_node.node.parameters import load_parameter_file, merge
    from floating_body_node.node.pipeline import VesselPipeline
    from floating_body_node.tools.replay import replay
    from floating_body_node.tools.waves import jonswap_record, write_wave_bag

    write_wave_bag(tmp_path / "waves", jonswap_record(2.0, 9.0, 3.3, 5, 90.0, 10.0, 150.0), rate_hz=10.0)
    params = load_parameter_file(PARAMS)
    full = merge(params, {"record_output_period": 0.0, "record_prediction_period": 0.0, "record_scene_period": 0.0})
    bags = {}
    for name, p in (("default", params), ("full", full)):
        bags[name] = tmp_path / name
        replay(str(tmp_path / "waves"), str(bags[name]), p, hindcast=hindcast,
               pipeline=VesselPipeline(p, database=bundled_db, radiation=radiation))
    got, every = read_all(bags["default"]), read_all(bags["full"])
    assert set(got) == set(every)
    periods = {t: params["record_output_period"] for t in PER_SAMPLE}
    periods.update({t: params["record_prediction_period"] for t in PREDICTIONS})
    if not hindcast:
        periods["/scene"] = params["record_scene_period"]           # stamped by its first marker
    assert params["record_output_period"] > 0 and params["record_prediction_period"] > 0
    assert params["record_scene_period"] > 0
    assert len(got["/wave_elevation"]) == 1500
    for topic, messages in every.items():
        period_ns = int(round(periods.get(topic, 0.0) * 1e9))
        if not period_ns:
            assert len(got[topic]) == len(messages), topic              # kept whole
            if topic != "/diagnostics":                               # (it names the bag's path)
                assert got[topic] == messages, topic
            continue
        expected, cell = [], None
        for log_time, raw in messages:
            sec, nanosec = struct.unpack_from("<iI", raw, 8 if topic == "/scene" else 4)   # header.stamp
            if (sec * 1_000_000_000 + nanosec) // period_ns != cell:
                cell = (sec * 1_000_000_000 + nanosec) // period_ns
                expected.append((log_time, raw))
        assert got[topic] == expected and 0 < len(expected) < len(messages), topic
    from floating_body_node.bag.reader import BagReader
    said = BagReader(bags["default"]).metadata["custom_data"]["decimation"]
    assert f"one per {params['record_output_period']:g} s of stamp: /crane_tip_wrench" in said
    assert hindcast or f"one per {params['record_prediction_period']:g} s of stamp: /prediction" in said
