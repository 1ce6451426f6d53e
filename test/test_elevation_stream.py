"""The elevation stream: resampling onto the simulator grid, refused samples, holes and gaps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floating_body_node.core.elevation_stream import ElevationStream, Rejection
from floating_body_node.core.errors import FloatingBodyError

NS = 1_000_000_000


def feed(stream, times_ns, values, frames=None):
    out_t, out_z, updates = [], [], []
    for i, (t, z) in enumerate(zip(times_ns, values)):
        u = stream.add(int(t), z, "" if frames is None else frames[i])
        updates.append(u)
        out_t.extend(u.times_ns)
        out_z.extend(u.elevations)
    return np.array(out_t), np.array(out_z), updates


def test_resampling_10_hz_onto_a_20_hz_grid_interpolates_linearly():
    stream = ElevationStream(0.05)
    t = np.arange(50) * NS // 10 + 7 * NS          # 10 Hz from t = 7 s
    z = np.sin(0.7 * t / NS)
    gt, gz, _ = feed(stream, t, z)
    assert np.array_equal(gt, t[0] + np.arange(len(gt)) * NS // 20)
    assert gt[-1] == t[-1]
    assert np.allclose(gz[::2], z)                                      # the samples themselves
    assert np.allclose(gz[1::2], 0.5 * (z[:-1] + z[1:]))                 # midpoints
    assert stream.stats.accepted == 50 and stream.grid_steps == 99


def test_incommensurate_rates_hit_every_grid_point_once():
    stream = ElevationStream(0.05)
    t = (np.arange(300) * 0.0731 * NS).astype(np.int64)
    z = 0.3 * t / NS                                                   # a ramp: linear interpolation is exact
    gt, gz, _ = feed(stream, t, z)
    assert np.array_equal(np.diff(gt), np.full(len(gt) - 1, NS // 20))
    assert np.allclose(gz, 0.3 * gt / NS, atol=1e-12)


@pytest.mark.parametrize("bad, reason", [
    ((math.nan, 0), Rejection.NOT_FINITE), ((math.inf, 0), Rejection.NOT_FINITE),
    ((-math.inf, 0), Rejection.NOT_FINITE), ((55.0, 0), Rejection.OUT_OF_RANGE),
    ((0.1, -NS // 10), Rejection.NOT_AFTER_PREVIOUS), ((0.1, -NS // 5), Rejection.NOT_AFTER_PREVIOUS),
])
def test_refused_samples_leave_the_stream_as_if_they_never_came(bad, reason):
    t = np.arange(40) * NS // 10
    z = np.cos(0.5 * t / NS)
    clean = ElevationStream(0.05)
    ct, cz, _ = feed(clean, t, z)
    dirty = ElevationStream(0.05)
    out_t, out_z = [], []
    for i, (ti, zi) in enumerate(zip(t, z)):
        if i == 20:
            value, shift = bad
            # a repeated stamp (shift -0.1 s lands on the previous sample) or an older one
            u = dirty.add(int(ti + shift) if shift else int(ti) - NS // 20, value)
            assert u.rejected == reason and not u.times_ns
        u = dirty.add(int(ti), zi)
        out_t.extend(u.times_ns)
        out_z.extend(u.elevations)
    assert np.array_equal(ct, out_t) and np.array_equal(cz, out_z)
    assert dirty.stats.rejected[reason.value] == 1


def test_repeated_stamp_is_refused():
    s = ElevationStream(0.05)
    assert s.add(NS, 0.1).times_ns == (NS,)
    assert s.add(NS, 0.2).rejected == Rejection.NOT_AFTER_PREVIOUS


def test_wrong_frame_refused_only_when_a_frame_is_expected():
    s = ElevationStream(0.05, expected_frame="world")
    assert s.add(0, 0.0, "world").rejected is None
    assert s.add(NS // 10, 0.0, "").rejected is None
    assert s.add(NS // 5, 0.0, "base_link").rejected == Rejection.WRONG_FRAME
    any_frame = ElevationStream(0.05)
    assert any_frame.add(0, 0.0, "base_link").rejected is None


def test_a_hole_is_bridged_and_a_gap_restarts_the_grid():
    s = ElevationStream(0.05, gap_bridge_s=2.0)
    t = list(np.arange(20) * NS // 10)
    feed(s, t, np.zeros(20))
    u = s.add(t[-1] + int(1.5 * NS), 1.0)                 # 1.5 s hole: bridged
    assert u.rejected is None and not u.restarted and len(u.times_ns) == 30
    assert np.allclose(u.elevations, np.arange(1, 31) / 30)
    assert s.stats.bridged == 1 and s.stats.gaps == 0
    t_gap = u.times_ns[-1] + 10 * NS                       # 10 s gap: restart there
    u = s.add(t_gap, 0.5)
    assert u.restarted and u.times_ns == (t_gap,) and u.gap_s == pytest.approx(10.0)
    assert s.stats.gaps == 1 and s.stats.longest_gap_s == pytest.approx(10.0)
    u = s.add(t_gap + NS // 10, 0.5)                        # the grid goes on from the new start
    assert u.times_ns == (t_gap + NS // 20, t_gap + NS // 10)


def test_a_burst_far_above_the_rate_costs_no_steps_and_keeps_the_grid():
    s = ElevationStream(0.05)
    s.add(0, 0.0)
    u_total = 0
    for i in range(1, 1001):                               # 1000 samples in 10 ms
        u = s.add(i * 10_000, 0.0)
        u_total += len(u.times_ns)
    assert u_total == 0
    u = s.add(NS // 20, 0.0)
    assert u.times_ns == (NS // 20,)


def test_bad_settings_are_refused():
    with pytest.raises(FloatingBodyError, match="time step"):
        ElevationStream(0.0)
    with pytest.raises(FloatingBodyError, match="gap bridge"):
        ElevationStream(0.05, gap_bridge_s=-1).check_settings()
