"""
Wave sensors at their positions.

Dispersion, the excitation filter from a buoy, the sensors' bookkeeping, the forecast from several
sensors, and the pipeline with several sensors on one topic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from floating_body_node.core.database import load_database
from floating_body_node.core.elevation_stream import ElevationStream
from floating_body_node.core.excitation import excitation_filter
from floating_body_node.core.forecast import CUTOFFS, DirectForecaster
from floating_body_node.core.input_checks import Rejection
from floating_body_node.core.wave_sensors import (AuxiliarySensor, SensorPosition, WaveSensorSet, along_waves_m,
                                                  wavenumber)
from floating_body_node.core.waves import jonswap_components, sample

NS = 1_000_000_000
G = 9.81


def test_wavenumber_satisfies_the_dispersion_relation():
    omega = np.linspace(0.05, 3.0, 60)
    assert np.allclose(wavenumber(omega, math.inf, G), omega ** 2 / G, rtol=0, atol=0)
    for depth in (5.0, 30.0, 200.0):
        k = wavenumber(omega, depth, G)
        assert np.allclose(G * k * np.tanh(k * depth), omega ** 2, rtol=1e-10)
    # shallow water: the long waves travel at sqrt(g h)
    k = wavenumber(np.array([0.01]), 10.0, G)
    assert k[0] == pytest.approx(0.01 / math.sqrt(G * 10.0), rel=1e-4)
    with pytest.raises(Exception, match="depth"):
        wavenumber(omega, -1.0, G)


def test_distance_along_the_waves():
    assert along_waves_m(0.0, -150.0, 90.0) == pytest.approx(-150.0)       # beam sea from starboard: upwave
    assert along_waves_m(100.0, 0.0, 180.0) == pytest.approx(-100.0)       # head sea: the bow is upwave
    assert along_waves_m(100.0, 0.0, 90.0) == pytest.approx(0.0, abs=1e-12)


@pytest.fixture(scope="module")
def db():
    return load_database("config/crane_barge.npz")


def test_excitation_filter_from_a_buoy_is_the_force_per_metre_there(db):
    """F(omega) exp(-i k s): written here from the database and deep-water dispersion."""
    dt = 0.05
    filt = excitation_filter(db, 90.0, dt, sensor_x_m=0.0, sensor_y_m=-150.0)
    assert filt.shift_m == pytest.approx(-150.0)
    band = db.omega <= 0.7 * db.omega[-1]
    w = db.omega[band]
    expected = db.excitation_at_heading(90.0)[band] * np.exp(-1j * (w ** 2 / G) * (-150.0))[:, None]
    got = filt.frequency_response(w)
    scale = np.max(np.abs(db.excitation), axis=(0, 1))
    active = np.max(np.abs(expected), axis=0) > 1e-3 * scale
    err = np.max(np.abs(got - expected), axis=0)[active] / scale[active]
    assert err.max() < 3e-3
    # the force follows the buoy's elevation: the filter's weight lies seconds after it (a delay), where the
    # origin's lies about the present
    at_origin = excitation_filter(db, 90.0, dt)
    for f, lo, hi in ((filt, 10.0, 60.0), (at_origin, -3.0, 3.0)):
        lags = (np.arange(f.n_taps) - f.n_lead) * dt
        for mode in (1, 2, 3):                                 # sway, heave, roll
            weight = np.abs(f.taps[:, mode])
            assert lo < np.sum(lags * weight) / np.sum(weight) < hi


def test_a_vessel_driven_from_an_upwave_buoy_is_forced_as_from_the_origin(db):
    """
    The wave forces and the well-damped motions from the buoy's record equal those from the origin's, the same sea.

    That holds away from the records' ends: the waves before a record's start are not in it.
    """
    from floating_body_node.core.radiation import fit_database
    from floating_body_node.core.simulator import Simulator

    rad = fit_database(db)
    dt = 0.05
    comps = jonswap_components(2.0, 9.0, 3.3, 90.0, 11, duration_hint=1200.0)
    _, eta0 = sample(comps, 1 / dt, 1200.0)
    _, eta_b = sample(comps, 1 / dt, 1200.0, x_m=0.0, y_m=-150.0)
    at_origin = Simulator(db, rad, dt=dt, heading_deg=90.0)
    from_buoy = Simulator(db, rad, dt=dt, heading_deg=90.0, sensor_xy_m=(0.0, -150.0))
    inner = slice(int(300 / dt), int(1000 / dt))
    f0, fb = at_origin.excitation.force(eta0)[inner], from_buoy.excitation.force(eta_b)[inner]
    for mode in (1, 2, 3):                                     # sway, heave, roll
        assert np.sqrt(np.mean((f0[:, mode] - fb[:, mode]) ** 2)) < 0.01 * np.std(f0[:, mode])
    y0 = at_origin.simulate_elevation(eta0, fast=True)[inner]
    yb = from_buoy.simulate_elevation(eta_b, fast=True)[inner]
    j = at_origin.output_names.index("heave")
    assert np.sqrt(np.mean((y0[:, j] - yb[:, j]) ** 2)) < 0.01 * np.std(y0[:, j])


def test_short_crested_directions_follow_cos_2s():
    comps = jonswap_components(2.0, 10.0, 3.3, 90.0, 5, n_components=4000, spreading_s=10.0)
    spread = np.radians(comps.direction_deg - 90.0)
    assert abs(np.mean(spread)) < 0.03
    assert np.std(spread) == pytest.approx(math.sqrt(2.0 / 11.0), rel=0.08)     # cos-2s: sigma^2 = 2 / (s + 1)
    long = jonswap_components(2.0, 10.0, 3.3, 90.0, 5, n_components=4000)
    assert np.array_equal(long.phase, comps.phase) and long.direction_deg is None
    # two points across the waves see the same elevation in a long-crested sea, not in a short-crested one
    _, a = sample(long, 5.0, 600.0, x_m=-50.0, y_m=0.0)
    _, b = sample(long, 5.0, 600.0, x_m=50.0, y_m=0.0)
    assert np.allclose(a, b, atol=1e-9)
    _, a = sample(comps, 5.0, 600.0, x_m=-50.0, y_m=0.0)
    _, b = sample(comps, 5.0, 600.0, x_m=50.0, y_m=0.0)
    assert np.corrcoef(a, b)[0, 1] < 0.9


def _stream():
    return ElevationStream(0.05, gap_bridge_s=2.0, stamp_tolerance_s=0.0)


def test_auxiliary_sensor_reads_behind_and_restarts_where_it_moved():
    aux = AuxiliarySensor("buoy", SensorPosition(0.0, -150.0), _stream(), delay_s=1.0, position_tolerance_m=2.0)
    for j in range(50):                                        # 5 Hz, z = t
        assert aux.add(j * NS // 5, j / 5, SensorPosition(0.3, -150.2)) == ""
    t_last = 49 * NS // 5
    got = aux.at([t_last, t_last + NS // 2, t_last + 2 * NS, 5 * NS // 10])
    assert got[0] == pytest.approx(9.8 - 1.0)                  # read 1 s behind, interpolated
    assert got[1] == pytest.approx(9.8 - 0.5)
    assert np.isnan(got[2])                                    # beyond its latest sample: not known
    assert np.isnan(got[3])                                    # before its first sample
    assert aux.add(t_last + NS // 5, 1.0, SensorPosition(0.0, -100.0)) == ""     # a buoy that drifted 50 m
    assert aux.moves == 1 and aux.position == SensorPosition(0.0, -100.0)
    assert np.isnan(aux.at([t_last + NS // 5])[0])             # its past is of another point
    assert aux.add(t_last + 2 * NS // 5, float("nan"), SensorPosition(0.0, -100.0)) != ""
    assert sum(aux.stream.stats.rejected.values()) == 1


def test_the_sensor_nearest_the_origin_drives_the_vessel():
    sensors = WaveSensorSet(lambda name: _stream(), confirm=3, gap_bridge_s=2.0)
    origin, buoy = SensorPosition(0.0, 0.0), SensorPosition(0.0, -150.0)
    assert sensors.route("buoy", buoy, 0) == "reference"
    # a new name counts once 3 samples came in order at one position; the nearer one then drives
    assert [sensors.route("origin", origin, k * NS // 10, 0) for k in (1, 2, 3)] == ["held", "held", "switch"]
    sensors.switch_to("origin", origin, 3 * NS // 10, _stream())
    assert sensors.reference == "origin" and "buoy" in sensors.aux
    assert sensors.route("buoy", buoy, NS // 2, 3 * NS // 10) == "aux"
    # one sample elsewhere is refused; three that agree move the sensor
    assert sensors.route("origin", SensorPosition(0.0, 5.0), NS, NS // 2) == Rejection.POSITION_JUMP
    assert sensors.route("origin", origin, NS + NS // 10, NS // 2) == "reference"
    moved = [sensors.route("origin", SensorPosition(0.0, 5.0), NS + k * NS // 10, NS // 2) for k in (2, 3, 4)]
    assert moved == [Rejection.POSITION_JUMP, Rejection.POSITION_JUMP, "moved"]
    assert sensors.reference_moves == 1 and sensors.reference_position == SensorPosition(0.0, 5.0)
    assert sensors.route("origin", SensorPosition(1e9, 0.0), 2 * NS, NS // 2) == Rejection.OUT_OF_RANGE
    # a corrupted frame id heard once is no sensor: dropped after gap_bridge_s, its sample counted
    assert sensors.route("origjn", origin, 2 * NS, NS // 2) == "held"
    assert sensors.expire(5 * NS) == 1 and sensors.unconfirmed == 1
    # a sensor nearer the origin heard long after the start does not take over, unless the reference is silent
    late = [sensors.route("late", origin, 60 * NS + k, 60 * NS) for k in (1, 2, 3)]
    assert late[-1] == "aux"
    assert sensors.route("buoy", buoy, 70 * NS, 60 * NS) == "switch"
    named = WaveSensorSet(lambda name: _stream(), reference_name="buoy", confirm=1)
    assert named.route("origin", SensorPosition(), 0) == "reference"
    assert named.route("buoy", buoy, 600 * NS, 0) == "switch"


def test_a_sensor_read_at_one_time_gives_the_same_double_as_at_many():
    # the node reads each sensor at one time per sample, a replay at a block's times: the same numbers
    rng = np.random.default_rng(2)
    aux = AuxiliarySensor("buoy", SensorPosition(0.0, -150.0), _stream(), delay_s=1.0, keep_s=30.0)
    stamps = np.cumsum(rng.integers(150_000_000, 250_000_000, 200))         # a jittered 5 Hz clock
    for t_ns in stamps:
        assert aux.add(int(t_ns), float(rng.normal()), SensorPosition(0.0, -150.0)) == ""
    grid = np.concatenate([rng.integers(stamps[0], stamps[-1] + 3 * NS, 300), stamps[-150:] + NS,
                           [stamps[-1] + NS, stamps[-1] + NS + 1]])
    many = aux.at(grid)
    one = np.array([aux.at([t])[0] for t in grid])
    assert np.isfinite(many).sum() > 300 and np.isnan(many).sum() > 10
    assert np.array_equal(many, one, equal_nan=True)


def _sea(n, seed, dt):
    comps = jonswap_components(2.0, 9.0, 3.3, 90.0, seed, duration_hint=n * dt)
    return comps


def test_a_sensor_that_sees_the_future_makes_the_forecast_and_one_that_sees_nothing_costs_nothing():
    dt = 0.25
    n = int(2400 / dt)
    comps = _sea(n, 3, dt)
    _, ref = sample(comps, 1 / dt, n * dt)
    _, upwave = sample(comps, 1 / dt, n * dt, x_m=0.0, y_m=-150.0)      # 12 to 45 s ahead of the origin
    noise = np.random.default_rng(0).normal(0.0, 0.6, n)
    lead = int(8 / dt)
    errors = {}
    for label, aux in (("alone", None), ("upwave", upwave), ("noise", noise)):
        fc = DirectForecaster(dt, order=60, step_s=1.0, window_s=1200.0, n_fine_max=lead + 1, aux_order=60)
        for end in range(int(1200 / dt), n - lead - 1, int(60 / dt)):
            a = None if aux is None else aux[None, :end]
            fc.fit(ref[:end], end, a)
        err = []
        fit = fc.fit_result
        for end in range(n - int(400 / dt), n - lead - 1, 7):
            a = None if aux is None else aux[None, :end]
            err.append(fc.forecast(ref[:end], lead, a)[-1] - ref[end + lead - 1])
        errors[label] = (np.sqrt(np.mean(np.square(err))) / np.std(ref), fit)
    assert errors["upwave"][1].aux == (0,)                     # the buoy's past is used
    assert errors["upwave"][0] < 0.2 * errors["alone"][0]
    assert errors["noise"][0] < errors["alone"][0] * 1.05     # the choice keeps what the noise would lose
    assert errors["alone"][1].cutoff in CUTOFFS


def test_with_other_sensors_every_sensor_is_read_as_far_back_from_origins_of_their_own():
    # the reference's own order (120 s) is longer than the other sensors' (60 s): the joint fit reads
    # the reference 60 s back too, and from the origins that 60 s allow (more than the 120 s leave)
    dt = 0.25
    n = int(2000 / dt)
    comps = _sea(n, 4, dt)
    _, ref = sample(comps, 1 / dt, n * dt)
    _, upwave = sample(comps, 1 / dt, n * dt, x_m=0.0, y_m=-150.0)
    lead = int(8 / dt)
    fc = DirectForecaster(dt, order=120, step_s=1.0, window_s=1200.0, n_fine_max=lead + 1, aux_order=60,
                          forecast_aux=True)
    for end in range(int(1200 / dt), n, int(60 / dt)):
        fit = fc.fit(ref[:end], end, upwave[None, :end])
    assert fit.aux == (0,) and fit.aux_order == 60 and fit.order_used == 60
    assert fit.weights.shape[1] == 120 + 60
    assert np.all(fit.weights[:, 60:120] == 0.0) and np.any(fit.weights[:, :60] != 0.0)
    reference_only = fit.fallback
    assert reference_only.aux == () and reference_only.order_used == 120
    # origins every 0.5 s over the window less the lags read and the targets
    for f, lag_s in ((fit, 59.0), (reference_only, 119.0)):
        assert abs(f.n_samples - (1200.0 - lag_s - (fc.n_ahead_fine + 1) * dt) / 0.5) <= 2
    own = fit.sensors.weights[0]
    assert np.all(own[:, 60:120] == 0.0)
    # the buoy upwave tells the origin's next 8 s: the joint forecast is close
    end = n - lead - 1
    err = fc.forecast(ref[:end], lead, upwave[None, :end]) - ref[end:end + lead]
    assert np.sqrt(np.mean(err ** 2)) < 0.1 * np.std(ref)


def test_pipeline_with_an_origin_sensor_and_a_buoy(db):
    """Outputs at the reference's samples only; the buoy feeds the forecast; a buoy that stops is shown."""
    from floating_body_node.core.radiation import fit_database
    from floating_body_node.node.parameters import defaults, load_parameter_file, merge
    from floating_body_node.node.pipeline import VesselPipeline

    params = merge(defaults(), load_parameter_file("config/params.yaml"))
    params.update(ar_window=240.0, ar_order=40, ar_refit_interval=30.0, stamp_tolerance=0.0, prediction_rate=0.0)
    pipe = VesselPipeline(params, database=db, radiation=fit_database(db))
    comps = jonswap_components(2.0, 9.0, 3.3, 90.0, 2, duration_hint=600.0)
    _, origin = sample(comps, 10.0, 400.0)
    _, buoy = sample(comps, 5.0, 400.0, x_m=0.0, y_m=-150.0)
    samples = []
    for j, z in enumerate(origin):
        samples.append((j * NS // 10, float(z), "origin", None, 0.0, 0.0))
        if j % 2 == 0 and j * NS // 10 < 300 * NS:                # the buoy stops at 300 s
            samples.append((j * NS // 10, float(buoy[j // 2]), "buoy", None, 0.0, -150.0))
    answered = [out for out in pipe.on_samples(samples)]
    assert len(answered) == len(samples)
    motions = [out for out, s in zip(answered, samples) if any(t == "motions" for t, _ in out.messages)]
    assert len(motions) == len(origin)                         # every origin sample answered, no buoy sample
    # (the buoy's first reacquire_samples - 1 samples confirm it is a sensor: held, not used)
    assert pipe.predictor.aux_names == ["buoy"]
    assert pipe.predictor.point.ar is not None
    name, level, message, values = pipe._input_status(400 * NS)
    assert (values["reference_sensor"] == "origin"
            and values["sensor_buoy_accepted"] == 1500 - (params["reacquire_samples"] - 1))
    assert values["sensor_buoy_state"] == "silent" and level == 1 and "buoy" in message
    # the forecast went on without the buoy: the last fits do not use it
    assert pipe.predictor.point.ar.fit.aux == ()
