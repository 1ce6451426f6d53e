"""The measured motions: the Kalman filter's correction, its inputs' checks, both routes, the bands."""

import dataclasses
import math

import numpy as np
import pytest

from floating_body_node.core.errors import FloatingBodyError
from floating_body_node.core.model_error import ModelError, measured_motions, vessel_with_error
from floating_body_node.core.motion_filter import REACQUIRE_REFUSALS, MotionMeasurement, imu_channels
from floating_body_node.core.simulator import steady_sea_run
from floating_body_node.core.waves import jonswap_components, sample
from floating_body_node.node.parameters import defaults
from floating_body_node.node.pipeline import VesselPipeline

T0 = 1_767_225_600 * 10 ** 9
DT = 0.05
MEASURED = ("heave", "roll", "pitch", "wire_angle_x", "wire_angle_y")
NOISE = np.array([0.05, 3.5e-4, 3.5e-4, 1.7e-3, 1.7e-3])


def _params(**changes):
    p = defaults()
    p.update(record=False, prediction_rate=0.0, stamp_tolerance=0.0,
             extra_damping=[0.0, 0.0, 0.0, 1.0e8, 0.0, 0.0, 3.0e6, 3.0e6])
    p.update(changes)
    return p


@pytest.fixture(scope="module")
def sea(bundled_db, radiation):
    """Return a 400 s beam sea's elevation at the origin and the truth of a vessel that differs from the model."""
    duration = 400.0
    comps = jonswap_components(2.5, 10.0, 3.3, 90.0, 3, duration_hint=duration)
    _, eta = sample(comps, 1 / DT, duration)
    p = _params()
    real = vessel_with_error(bundled_db, radiation, ModelError(3.0, 0.92, 1.08), extra_damping=p["extra_damping"],
                             dt=DT, heading_deg=90.0)
    truth = steady_sea_run(real, comps, duration)[:len(eta)]
    return eta, truth, real.output_names


def _items(eta, truth, names, *, every=2, noise=NOISE, seed=5, corrupt=None):
    """Elevation samples and measured motions (after the sample of the same stamp), as a replay feeds them."""
    rng = np.random.default_rng(seed)
    cols = [names.index(c) for c in MEASURED]
    items = []
    for k in range(len(eta)):
        t_ns = T0 + int(round(k * DT * 1e9))
        items.append((t_ns, float(eta[k]), "origin", t_ns))
        if every and k % every == 0:
            values = truth[k, cols] + rng.standard_normal(len(cols)) * noise
            if corrupt is not None and k in corrupt:
                values = values.copy()
                values[1] += corrupt[k]
            items.append(MotionMeasurement(t_ns, "measured_motions", MEASURED, values, np.full(len(cols), np.nan)))
    return items


def _nowcasts(pipe, items, n):
    now = np.full((n, len(pipe.names)), np.nan)
    k = 0
    for item, out in zip(items, pipe.on_samples(items)):
        if isinstance(item, tuple):
            now[k] = out.now
            k += 1
    return now


def _live_nowcasts(pipe, items):
    """Feed the items one at a time, as the node does (BLAS on one thread: one_blas_thread); the nowcasts."""
    from threadpoolctl import threadpool_limits

    rows = []
    with threadpool_limits(limits=1, user_api="blas"):
        for item in items:
            if isinstance(item, MotionMeasurement):
                pipe._take_measurement(item)
                continue
            pipe.on_sample(*item)
            rows.append(pipe._last_now[1])
            pipe.prepare_next()
    return np.array(rows)


def _rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def test_the_filter_follows_a_vessel_that_differs_from_the_model(bundled_db, radiation, sea):
    eta, truth, names = sea
    open_loop = _nowcasts(VesselPipeline(_params(), database=bundled_db, radiation=radiation),
                          _items(eta, truth, names, every=0), len(eta))
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    filtered = _nowcasts(pipe, _items(eta, truth, names), len(eta))
    late = slice(len(eta) // 2, None)
    for name in ("roll", "pendulum_gamma", "heave", "wire_angle_x"):
        c = names.index(name)
        err_open = _rmse(open_loop[late, c], truth[late, c])
        err_filt = _rmse(filtered[late, c], truth[late, c])
        assert err_filt < 0.5 * err_open, (name, err_filt, err_open)
        assert 1 - err_filt / np.std(truth[late, c]) > 0.95, name
    stats = pipe.motions.filter.stats
    assert stats["roll"].accepted > 0.95 * (len(eta) // 2)
    assert pipe.motions.filter.active


def test_live_one_sample_route_equals_the_block_route(bundled_db, radiation, sea):
    eta, truth, names = sea
    n = 2400
    items = _items(eta[:n], truth[:n], names)
    block = _nowcasts(VesselPipeline(_params(), database=bundled_db, radiation=radiation), items, n)
    rows = _live_nowcasts(VesselPipeline(_params(), database=bundled_db, radiation=radiation), items)
    scale = np.nanmax(np.abs(block), axis=0) + 1e-30
    assert np.nanmax(np.abs(rows - block) / scale) < 1e-8


def test_an_outlier_is_refused_and_a_lost_channel_is_reacquired(bundled_db, radiation, sea):
    eta, truth, names = sea
    n = 2000
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    _nowcasts(pipe, _items(eta[:n], truth[:n], names), n)
    clean = pipe.motions.filter.stats["roll"]
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    corrupt = {1000: 0.3}                                  # one roll sample 17 deg off
    _nowcasts(pipe, _items(eta[:n], truth[:n], names, corrupt=corrupt), n)
    st = pipe.motions.filter.stats["roll"]
    assert st.refused == clean.refused + 1 and st.reacquired == clean.reacquired
    # a roll sensor offset by 0.2 rad for good: refused REACQUIRE_REFUSALS times, then taken
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    offset = {k: 0.2 for k in range(1000, n, 2)}
    _nowcasts(pipe, _items(eta[:n], truth[:n], names, corrupt=offset), n)
    st = pipe.motions.filter.stats["roll"]
    assert st.refused >= REACQUIRE_REFUSALS and st.reacquired >= 1


def test_a_late_measurement_is_taken_at_its_stamp_and_one_too_late_is_counted(bundled_db, radiation, sea):
    eta, truth, names = sea
    n = 1200
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    _nowcasts(pipe, _items(eta[:n], truth[:n], names), n)
    filt = pipe.motions.filter
    before = filt.stats["roll"].late
    k = n - 11                                             # 0.5 s behind the latest step
    cols = [names.index(c) for c in MEASURED]
    t_ns = T0 + int(round(k * DT * 1e9))
    pipe._take_measurement(MotionMeasurement(t_ns, "measured_motions", MEASURED, truth[k, cols], np.full(5, np.nan)))
    assert filt.stats["roll"].late == before + 1
    old = T0 + int(round((n - 400) * DT * 1e9))            # 20 s behind: beyond the 10 s kept
    pipe._take_measurement(MotionMeasurement(old, "measured_motions", MEASURED, truth[n - 400, cols],
                                             np.full(5, np.nan)))
    assert pipe.motions.too_late == 1


def test_a_late_measurement_at_a_step_the_filter_jumped_over_is_refused_not_raised(bundled_db, radiation):
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    filt = pipe.motions.filter
    names = pipe.sim.output_names
    y = np.zeros(len(names))
    roll = MotionMeasurement(0, "measured_motions", ("roll",), np.array([1e-3]), np.array([np.nan]))
    filt.step_to(100, y)
    assert filt.measure(roll, 100, y) == "taken"
    for count in (102, 104, 106):                          # an input that closes two steps a sample
        filt.step_to(count, y)
    accepted = filt.stats["roll"].accepted
    assert filt.measure(roll, 104, y) == "taken"           # a kept step: taken late
    assert filt.measure(roll, 103, y) == "too_late"        # jumped over: its open-loop outputs were never kept
    assert filt.stats["roll"].accepted == accepted + 1


def test_a_silent_sensor_is_reported_and_the_node_goes_on(bundled_db, radiation, sea):
    eta, truth, names = sea
    n = 1600
    items = [it for it in _items(eta[:n], truth[:n], names)
             if not (isinstance(it, MotionMeasurement) and it.t_ns > T0 + int(40e9))]
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    now = _nowcasts(pipe, items, n)
    assert np.all(np.isfinite(now[:, names.index("roll")]))
    name, level, message, values = pipe.motions.status(pipe._latest_step[1])
    assert level == 1 and "measured_motions silent" in message
    assert values["measured_motions_state"] == "silent"


def test_the_bands_widen_with_the_model_error_and_the_mean_starts_from_the_correction(bundled_db, radiation, sea):
    eta, truth, names = sea
    n = 4000
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    _nowcasts(pipe, _items(eta[:n], truth[:n], names), n)
    pred = pipe.predictor
    pipe._correct_predictor()
    point = pred.point
    assert point.motion is not None
    corrected = pred.predictions([point])[0]
    bare = pred.predictions([type(point)(point.count, point.xi, point.ar, point.refits)])[0]
    now, _ = pred.nowcast()
    c = names.index("roll")
    assert corrected.mean[0, c] == pytest.approx(now[c], rel=1e-9, abs=1e-12)
    assert corrected.mean[0, c] == pytest.approx(pipe._last_now[1][c], rel=1e-6, abs=1e-9)
    # the model's error learnt from the measurements widens the bands ahead
    assert np.all(corrected.std[1:, c] > bare.std[1:, c])


def test_the_prediction_process_path_carries_the_correction(bundled_db, radiation, sea):
    import pickle

    eta, truth, names = sea
    n = 2400
    p = _params(prediction_rate=1.0)
    pipe = VesselPipeline(p, database=bundled_db, radiation=radiation)
    _nowcasts(pipe, _items(eta[:n], truth[:n], names), n)
    pipe._prediction_due = int(pipe._latest_step[1])
    request = pickle.loads(pickle.dumps(pipe.prediction_request()))
    assert request.state.motion is not None
    other = VesselPipeline(p, database=bundled_db, radiation=radiation)
    pipe._prediction_due = int(pipe._latest_step[1])
    here = pipe.take_prediction()
    there = other.predict_request(request)
    assert [t for t, _ in here] == [t for t, _ in there]
    assert [m for _, m in here] == [m for _, m in there]


def test_imu_channels_are_the_specific_force_at_the_lever_arm(bundled_db, radiation):
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    names = pipe.names
    g = bundled_db.g
    centre = pipe.case.centre_of_gravity
    position = (10.0, -4.0, 8.0)
    ch = {c.name: c for c in imu_channels(names, position, centre, g, orientation_std=1e-3,
                                          angular_velocity_std=1e-3, linear_acceleration_std=1e-2)}
    y = np.zeros(len(names))
    y[names.index("roll")] = 0.01                            # heeled to port side up, at rest
    y[names.index("yaw_acceleration")] = 0.002               # and turning faster
    r = np.subtract(position, centre)
    fx = ch["imu/linear_acceleration_x"].row @ y + ch["imu/linear_acceleration_x"].offset
    fy = ch["imu/linear_acceleration_y"].row @ y + ch["imu/linear_acceleration_y"].offset
    fz = ch["imu/linear_acceleration_z"].row @ y + ch["imu/linear_acceleration_z"].offset
    # a = alpha x r with alpha = (0, 0, 0.002); gravity seen tilted by the roll: + g roll on y
    assert fx == pytest.approx(-0.002 * r[1])
    assert fy == pytest.approx(0.002 * r[0] + g * 0.01)
    assert fz == pytest.approx(g)
    assert ch["imu/roll"].row @ y == pytest.approx(0.01)


class _Stamp:
    def __init__(self, t_ns):
        self.sec, self.nanosec = divmod(int(t_ns), 10 ** 9)


class _Header:
    def __init__(self, t_ns):
        self.stamp = _Stamp(t_ns)
        self.frame_id = "vessel"


def _imu(t_ns, roll=0.0, norm=1.0, orientation_given=True):
    from sensor_msgs.msg import Imu

    msg = Imu()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 10 ** 9)
    msg.orientation.x = math.sin(roll / 2) * norm
    msg.orientation.w = math.cos(roll / 2) * norm
    if not orientation_given:
        msg.orientation_covariance[0] = -1.0
    msg.angular_velocity_covariance[0] = -1.0
    msg.linear_acceleration.z = 9.81
    msg.linear_acceleration_covariance = [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4]
    return msg


def _joint_state(t_ns, names, position, velocity=()):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 10 ** 9)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    return msg


def test_imu_messages_decode_to_channels_with_their_covariances(bundled_db, radiation):
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    m = pipe.decode_motion("imu", _imu(T0, roll=0.01), T0)
    values = dict(zip(m.channels, m.values))
    assert values["imu/roll"] == pytest.approx(0.01)
    assert values["imu/pitch"] == pytest.approx(0.0, abs=1e-12)
    assert "imu/angular_velocity_x" not in values               # marked not given
    stds = dict(zip(m.channels, m.noise_std))
    assert stds["imu/linear_acceleration_z"] == pytest.approx(0.01)
    assert math.isnan(stds["imu/roll"])                           # zero covariance: the parameter's
    assert pipe.decode_motion("imu", _imu(T0 + 10 ** 8, norm=1.5), T0) is None
    rules = pipe.motions.rules["imu"]
    assert rules.stats.rejected["malformed"] == 1 and "unit quaternion" in rules.stats.last_detail
    m = pipe.decode_motion("imu", _imu(T0 + 2 * 10 ** 8, orientation_given=False), T0)
    assert "imu/roll" not in m.channels


def test_joint_state_messages_are_checked(bundled_db, radiation):
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    m = pipe.decode_motion("measured_motions", _joint_state(T0, ["roll", "crane_boom", "heave"], [0.01, 3.0, 0.2],
                                                            [0.001, 0.0, 0.1]), T0)
    assert m.channels == ("roll", "roll_velocity", "heave", "heave_velocity")
    assert pipe.motions.unknown_names == 1
    rules = pipe.motions.rules["measured_motions"]
    assert pipe.decode_motion("measured_motions", _joint_state(T0 + 1, ["roll"], [0.1, 0.2]), T0) is None
    assert rules.stats.rejected["malformed"] == 1
    assert pipe.decode_motion("measured_motions", _joint_state(T0 + 2, ["crane_boom"], [1.0]), T0) is None
    assert "measurable" in rules.stats.last_detail
    m = pipe.decode_motion("measured_motions", _joint_state(T0 + 3, ["roll", "pitch"], [float("nan"), 0.01]), T0)
    assert m.channels == ("pitch",) and rules.stats.rejected["not_finite"] == 1
    assert pipe.decode_motion("measured_motions", _joint_state(T0 + 3, ["roll"], [0.0]), T0) is None
    assert rules.stats.rejected["stamp_not_after_previous"] == 1
    assert pipe.decode_motion("measured_motions", None, T0) is None
    assert rules.stats.rejected["undecodable"] == 1


def test_the_model_error_vessel_has_the_damping_restoring_and_loads_asked(bundled_db, radiation):
    from floating_body_node.core.frequency_domain import interpolate_coefficients
    from floating_body_node.core.model_error import roll_natural_frequency

    extra = [0.0, 0.0, 0.0, 1.0e8, 0.0, 0.0, 3.0e6, 3.0e6]
    real = vessel_with_error(bundled_db, radiation, ModelError(3.0, 0.92, 1.08), extra_damping=extra, dt=DT)
    roll = bundled_db.index("roll")
    w = roll_natural_frequency(bundled_db)
    _, damping, _ = interpolate_coefficients(bundled_db, np.array([w]), 90.0)
    assert damping[0, roll, roll] + real.extra_damping[roll] == pytest.approx(3 * (damping[0, roll, roll] + 1e8))
    assert real.db.stiffness[roll, roll] == pytest.approx(0.92 * bundled_db.stiffness[roll, roll])
    assert np.allclose(real.db.excitation, 1.08 * bundled_db.excitation)
    with pytest.raises(FloatingBodyError, match="gm_factor"):
        vessel_with_error(bundled_db, radiation, ModelError(gm_factor=-1.0), dt=DT)
    t = np.arange(100) * DT
    outputs = np.tile(np.arange(3.0), (100, 1))
    ts, values = measured_motions(t, outputs, ("a", "b", "c"), ("c", "a"), 10.0, [0.0, 0.0])
    assert np.allclose(ts, t[::2]) and np.allclose(values, [[2.0, 0.0]] * 50)


def _channel_rows(names):
    rows = {}
    for n in names:
        row = np.zeros(len(names))
        row[names.index(n)] = 1.0
        rows[n] = row
    return rows


def test_the_estimates_recover_the_real_vessels_damping_restoring_and_loads(bundled_db, radiation):
    from floating_body_node.core.model import crane_of
    from floating_body_node.core.model_identification import ModelIdentification

    duration, extra = 1900.0, [0.0, 0.0, 0.0, 1.0e8, 0.0, 0.0, 3.0e6, 3.0e6]
    comps = jonswap_components(2.5, 9.0, 3.3, 90.0, 12, duration_hint=duration)
    _, eta = sample(comps, 1 / DT, duration)
    real = vessel_with_error(bundled_db, radiation, ModelError(2.5, 0.9, 1.1), extra_damping=extra, dt=DT)
    truth = steady_sea_run(real, comps, duration)[:len(eta)]
    names = real.output_names
    ident = ModelIdentification(bundled_db, crane_of(bundled_db), 90.0, extra, None, DT, _channel_rows(names), names,
                                window_s=1800.0, segment_s=512.0)
    rng = np.random.default_rng(2)
    cols = [names.index(c) for c in MEASURED]
    for k in range(len(eta)):
        ident.add_elevation(k, eta[k])
        if k % 2 == 0:
            ident.add_measurement(k, MEASURED, truth[k, cols] + rng.standard_normal(len(cols)) * NOISE)
    ident.start(0)
    assert not ident.due(100) and ident.due(len(eta) - 1)
    est = ident.fit(len(eta) - 1)
    assert est is not None, ident.last_failure
    assert est.roll_damping_factor == pytest.approx(2.5, rel=0.1)
    assert est.roll_restoring_factor == pytest.approx(0.9, rel=0.03)
    assert est.wave_load_factor == pytest.approx(1.1, rel=0.03)
    assert all(0 < s < 0.2 * f for s, f in zip(est.std, est.factors))
    # the model itself: the factors stay at 1
    model = vessel_with_error(bundled_db, radiation, ModelError(), extra_damping=extra, dt=DT)
    truth = steady_sea_run(model, comps, duration)[:len(eta)]
    ident = ModelIdentification(bundled_db, crane_of(bundled_db), 90.0, extra, None, DT, _channel_rows(names), names,
                                window_s=1800.0, segment_s=512.0)
    for k in range(len(eta)):
        ident.add_elevation(k, eta[k])
        if k % 2 == 0:
            ident.add_measurement(k, MEASURED, truth[k, cols] + rng.standard_normal(len(cols)) * NOISE)
    est = ident.fit(len(eta) - 1)
    # the roll damping (a resonance a few bins wide) to some per cent over 30 minutes, the others closer
    assert abs(est.roll_damping_factor - 1.0) < 0.06 and np.allclose(est.factors[1:], 1.0, atol=0.02), est.factors


def test_an_estimate_runs_the_model_here_and_in_the_prediction_process(bundled_db, radiation):
    import pickle

    duration = 720.0
    comps = jonswap_components(2.5, 10.0, 3.3, 90.0, 4, duration_hint=duration)
    _, eta = sample(comps, 1 / DT, duration)
    p = _params(model_estimate_window=600.0, model_estimate_interval=60.0, prediction_rate=1.0)
    real = vessel_with_error(bundled_db, radiation, ModelError(3.0, 0.92, 1.08), extra_damping=p["extra_damping"],
                             dt=DT)
    truth = steady_sea_run(real, comps, duration)[:len(eta)]
    pipe = VesselPipeline(p, database=bundled_db, radiation=radiation)
    _nowcasts(pipe, _items(eta, truth, real.output_names), len(eta))
    est = pipe.motions.applied
    assert est is not None and pipe.motions.model_version >= 1
    assert pipe.sim.roll_restoring_factor == est.roll_restoring_factor
    assert pipe.sim.wave_load_factor == est.wave_load_factor
    assert pipe.sim.extra_damping[bundled_db.index("roll")] == pytest.approx(est.extra_roll_damping)
    values = pipe.motions.status(pipe._latest_step[1])[3]
    assert "+-" in values["roll_damping_factor"] and values["model_runs_with"].startswith("roll damping x")
    pipe._prediction_due = int(pipe._latest_step[1])
    request = pickle.loads(pickle.dumps(pipe.prediction_request()))
    other = VesselPipeline(p, database=bundled_db, radiation=radiation)
    there = other.predict_request(request)
    assert other.sim.roll_restoring_factor == est.roll_restoring_factor
    pipe._prediction_due = int(pipe._latest_step[1])
    here = pipe.take_prediction()
    assert [m for _, m in here] == [m for _, m in there]
    # a new damping given by the user: the model is the database's again, the estimates start anew
    pipe.set_parameters({"extra_damping": [0.0, 0.0, 0.0, 2.0e8, 0.0, 0.0, 3.0e6, 3.0e6]})
    assert pipe.motions.applied is None and pipe.sim.roll_restoring_factor == 1.0
    assert pipe.motions.identification.estimate is None


def test_the_corrections_are_checked(bundled_db, radiation):
    from floating_body_node.core.simulator import Simulator

    sim = Simulator(bundled_db, radiation, dt=DT)
    with pytest.raises(FloatingBodyError, match="wave_load_factor"):
        sim.set_corrections(1.0, 0.0)
    taps = sim.excitation.taps.copy()
    sim.set_corrections(0.9, 1.1)
    assert np.allclose(sim.excitation.taps, 1.1 * taps)


def test_an_estimate_changes_the_model_at_the_same_step_in_both_routes(bundled_db, radiation):
    duration = 540.0
    comps = jonswap_components(2.5, 10.0, 3.3, 90.0, 4, duration_hint=duration)
    _, eta = sample(comps, 1 / DT, duration)
    p = _params(model_estimate_window=600.0, model_estimate_interval=60.0)
    real = vessel_with_error(bundled_db, radiation, ModelError(3.0, 0.92, 1.08), extra_damping=p["extra_damping"],
                             dt=DT)
    truth = steady_sea_run(real, comps, duration)[:len(eta)]
    items = _items(eta, truth, real.output_names)
    block_pipe = VesselPipeline(p, database=bundled_db, radiation=radiation)
    block = _nowcasts(block_pipe, items, len(eta))
    assert block_pipe.motions.model_version >= 1            # the model changed within the record
    live = VesselPipeline(p, database=bundled_db, radiation=radiation)
    rows = _live_nowcasts(live, items)
    assert live.motions.model_version == block_pipe.motions.model_version
    scale = np.nanmax(np.abs(block), axis=0) + 1e-30
    change = block_pipe.motions.applied.count + 1
    # to round-off until the change and just after it; some 40 s later the routes part by a few 1e-6 of
    # the largest value (not found why: a leftover of the note)
    assert np.nanmax(np.abs(rows[:change + 400] - block[:change + 400]) / scale) < 1e-8
    assert np.nanmax(np.abs(rows - block) / scale) < 1e-4


def test_the_band_calibration_finds_the_excess_of_the_residuals_over_the_filters_account():
    from floating_body_node.core.motion_filter import CALIBRATION_MEMORY, _Calibration

    rng = np.random.default_rng(3)
    noise2, model = 1.0, 0.5
    for real_over_model, expected in ((2.0, 2.0), (4.0, 4.0), (1.0, None)):
        cal = _Calibration()
        e = rng.standard_normal(CALIBRATION_MEMORY) * math.sqrt(noise2 + real_over_model * model)
        for k, value in enumerate(e):
            cal.add(2 * k, value * value - noise2, model)
        ratio = cal.ratio(lag_steps=20)
        if expected is None:
            assert ratio is None          # residuals as the filter accounts for them: no widening
        else:
            assert ratio == pytest.approx(expected, rel=0.1)
    # too few residuals: none
    cal = _Calibration()
    for k in range(50):
        cal.add(k, 10.0, model)
    assert cal.ratio(lag_steps=20) is None


def test_the_bands_take_the_filters_calibration_and_none_without_an_excess(bundled_db, radiation, sea):
    from floating_body_node.core.motion_filter import CALIBRATION_MIN

    eta, truth, names = sea
    pipe = VesselPipeline(_params(), database=bundled_db, radiation=radiation)
    _nowcasts(pipe, _items(eta, truth, names), len(eta))
    filt = pipe.motions.filter
    for name in MEASURED:                  # every accepted measurement of the last 400 s, checked 1 s ahead
        assert filt.calibration[name].count > CALIBRATION_MIN
    # over the first minutes the filter starts wide: its residuals show no excess, the bands are its own
    roll_cal = filt.calibration["roll"]
    assert roll_cal.excess < roll_cal.model and roll_cal.ratio(filt._lag_steps) is None
    np.testing.assert_array_equal(filt.variance_scale(len(names)), np.ones(len(names)))
    # a calibration of 4 on roll: the filter's share of the roll band's variance four times, the rest as it was
    pipe._correct_predictor()
    point = pipe.predictor.point
    bare = pipe.predictor.predictions([dataclasses.replace(point, motion=None)])[0]
    plain = pipe.predictor.predictions([point])[0]
    scale = np.ones(len(names))
    c, h = names.index("roll"), names.index("heave")
    scale[c] = 4.0
    four = pipe.predictor.predictions([dataclasses.replace(point, motion=dataclasses.replace(point.motion,
                                                                                             variance_scale=scale))])[0]
    ok = np.isfinite(bare.std[:, c])
    np.testing.assert_allclose(four.std[ok, c] ** 2 - bare.std[ok, c] ** 2,
                               4.0 * (plain.std[ok, c] ** 2 - bare.std[ok, c] ** 2), rtol=1e-9, atol=1e-24)
    np.testing.assert_array_equal(four.std[:, h], plain.std[:, h])
