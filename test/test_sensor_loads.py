"""
The loads of a short-crested sea from the wave sensors: one sensor's expected force, several sensors jointly.

The references here are independent of the filters' code: the Wiener weights summed over
directions on a finer quadrature, and the exact linear response of each wave component in the
frequency domain (the database's force at the component's own direction, summed in time and
run through the vessel).
"""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.database import load_database
from floating_body_node.core.excitation import excitation_filter
from floating_body_node.core.predictor import Predictor
from floating_body_node.core.radiation import fit_database
from floating_body_node.core.excitation import ExcitationFilter
from floating_body_node.core.sensor_loads import SensorLoads, joint_filters, residual_spectrum
from floating_body_node.core.simulator import Simulator
from floating_body_node.core.wave_sensors import wavenumber
from floating_body_node.core.waves import jonswap_components, sample

DT = 0.05
SPREAD = 10.0
BUOYS = [("b1", -100.0, -150.0), ("b2", 0.0, -150.0), ("b3", 100.0, -150.0)]
NS = 1_000_000_000


@pytest.fixture(scope="module")
def db():
    return load_database("config/crane_barge.npz")


@pytest.fixture(scope="module")
def radiation(db):
    return fit_database(db)


def _wiener(db, omega, positions, noise, step_deg=0.5):
    """W (n_omega, N, n_s) on a quadrature of ``step_deg`` about the beam heading (not the filters' 2 deg)."""
    theta = np.radians(np.arange(-180.0, 180.0, step_deg))
    d = np.cos(0.5 * theta) ** (2 * SPREAD)
    d /= d.sum()
    heading = np.radians(90.0) + theta
    k = wavenumber(omega, np.inf)
    force = np.array([[np.interp(w, db.omega, f.real) + 1j * np.interp(w, db.omega, f.imag)
                       for f in db.excitation_at_heading(np.degrees(h)).T] for h in heading for w in omega])
    force = force.reshape(len(heading), len(omega), -1)                    # (n_dir, n_omega, N)
    s = np.array([[x * np.cos(h) + y * np.sin(h) for h in heading] for x, y in positions])   # (n_s, n_dir)
    e = np.exp(1j * k[:, None, None] * s[None])                              # (n_omega, n_s, n_dir)
    g = np.einsum("d,wjd,wld->wjl", d, e, e.conj()) + noise * np.eye(len(positions))
    c = np.einsum("d,dwm,wjd->wmj", d, force, e.conj())
    return np.einsum("wmj,wjl->wml", c, np.linalg.inv(g))


def test_one_sensor_filter_of_a_short_crested_sea_is_the_force_averaged_over_directions(db):
    """At the origin: the FIR's response is the cos-2s mean of the database's force (to 1 % of each force's scale)."""
    filt = excitation_filter(db, 90.0, DT, spreading_s=SPREAD)
    omega = np.array([0.4, 0.6, 0.8, 1.0, 1.3])
    expected = _wiener(db, omega, [(0.0, 0.0)], 0.0)[:, :, 0]
    scale = np.max(np.abs(db.excitation), axis=(0, 1))
    scale = np.where(scale > 0, scale, 1.0)                 # the payload's modes take no wave force
    err = np.abs(filt.frequency_response(omega) - expected) / scale
    assert err.max() < 0.01
    # a narrower spread comes nearer the long-crested sea (the roll moment at s = 10 is a quarter off)
    long_crested = excitation_filter(db, 90.0, DT).frequency_response(omega)
    roll = db.index("roll")
    off = [np.max(np.abs(excitation_filter(db, 90.0, DT, spreading_s=s).frequency_response(omega)
                         - long_crested)[:, roll]) / scale[roll] for s in (10.0, 100.0, 1000.0)]
    assert off[0] > 0.2 and off[0] > off[1] > off[2] and off[2] < 0.03, off


def test_joint_filters_are_the_wiener_weights_of_the_sensors(db):
    positions = [(0.0, 0.0)] + [(x, y) for _, x, y in BUOYS]
    filters, fills = joint_filters(db, 90.0, SPREAD, positions, DT, noise=0.01, delay_steps=20)
    omega = np.array([0.45, 0.63, 0.9, 1.2])
    expected = _wiener(db, omega, positions, 0.01)
    scale = np.max(np.abs(db.excitation), axis=(0, 1))
    scale = np.where(scale > 0, scale, 1.0)                 # the payload's modes take no wave force
    for name in ("sway", "heave", "roll", "pendulum_gamma"):
        m = db.index(name)
        for j, filt in enumerate(filters):
            err = np.abs(filt.frequency_response(omega)[:, m] - expected[:, m, j]) / scale[m]
            assert err.max() < 0.02, (name, j, err)
    # the sensors' leads are within what their samples, 20 steps behind the reference's, allow
    assert all(f.n_lead <= filters[0].n_lead - 20 for f in filters[1:])
    # the elevation expected at a buoy from the origin's: |G_j0| / (1 + noise) <= 1, exp(i k s) if long-crested
    for fill in fills:
        assert np.all(np.abs(fill.frequency_response(omega)) <= 1.0)


def test_a_long_crested_sea_keeps_the_reference_filter_alone(db, radiation):
    plain = Simulator(db, radiation, dt=DT)
    given = Simulator(db, radiation, dt=DT, load_sensors=BUOYS)
    assert given.loads is None and given.load_residual is None
    assert np.array_equal(plain.excitation.taps, given.excitation.taps)


def test_what_the_sensors_leave_unexplained_shrinks_with_more_sensors(db):
    one = residual_spectrum(db, 90.0, SPREAD, [(0.0, 0.0)], noise=0.01)     # the same sensors' noise
    four = residual_spectrum(db, 90.0, SPREAD, [(0.0, 0.0)] + [(x, y) for _, x, y in BUOYS], noise=0.01)
    for r in (one, four):
        assert np.min(np.linalg.eigvalsh(r)) > -1e-9 * np.max(np.abs(r))     # a covariance
    tr1, tr4 = np.einsum("wmm->w", one).real, np.einsum("wmm->w", four).real
    assert np.all(tr4 <= tr1 * (1 + 1e-9))
    band = (db.omega > 0.4) & (db.omega < 1.2)
    roll = db.index("roll")
    assert np.mean(four[band, roll, roll].real) < 0.7 * np.mean(one[band, roll, roll].real)


def test_the_unexplained_loads_are_those_of_the_filters_made_for_noisier_sensors(db):
    """
    Check the loads' error of filters made for one noise on sensors of another, against a Monte Carlo sea.

    At three frequencies, 40,000 seas of independent complex amplitudes per direction (a 1 deg
    quadrature of the cos-2s spreading) and exact or noisy sensors; the estimate is ``W eta`` with
    ``W`` the Wiener weights for sensors of noise 0.01.  Its error's covariance is what
    :func:`residual_spectrum` gives with ``sensor_noise`` the sensors' own, and (for exact sensors)
    not what it gives for sensors as noisy as the filters assume.
    """
    from floating_body_node.core.wave_sensors import along_waves_m
    from floating_body_node.core.waves import cos_2s_directions

    positions = [(0.0, 0.0)] + [(x, y) for _, x, y in BUOYS]
    directions, weights = cos_2s_directions(90.0, SPREAD, step_deg=1.0)
    rng = np.random.default_rng(5)
    n_seas, made_for = 40000, 0.01
    heave = db.index("heave")
    for i in np.searchsorted(db.omega, [0.5, 0.7, 0.9]):
        force = np.stack([db.excitation_at_heading(d)[i] for d in directions], axis=1)       # (N, n_dir)
        k = wavenumber(db.omega[i:i + 1], db.water_depth, db.g)[0]
        phase = np.exp(1j * k * np.array([[along_waves_m(x, y, d) for d in directions] for x, y in positions]))
        amplitude = (rng.standard_normal((len(directions), n_seas))
                     + 1j * rng.standard_normal((len(directions), n_seas))) * np.sqrt(weights / 2)[:, None]
        coherence = (phase * weights) @ phase.conj().T
        w = np.linalg.solve((coherence + made_for * np.eye(len(positions))).T, ((force * weights) @ phase.conj().T).T).T
        for sensor_noise in (0.0, 0.002):
            noise = (rng.standard_normal((len(positions), n_seas))
                     + 1j * rng.standard_normal((len(positions), n_seas))) * np.sqrt(sensor_noise / 2)
            error = force @ amplitude - w @ (phase @ amplitude + noise)
            measured = np.mean(np.abs(error[heave]) ** 2)
            given = residual_spectrum(db, 90.0, SPREAD, positions, noise=made_for,
                                      sensor_noise=sensor_noise)[i, heave, heave].real
            assert given == pytest.approx(measured, rel=0.03), (db.omega[i], sensor_noise)
        as_assumed = residual_spectrum(db, 90.0, SPREAD, positions, noise=made_for)[i, heave, heave].real
        exact = residual_spectrum(db, 90.0, SPREAD, positions, noise=made_for, sensor_noise=0.0)[i, heave, heave].real
        assert as_assumed > (2.0 if db.omega[i] < 0.8 else 1.05) * exact


def _ramp(n_t):
    """Return a ramp that starts the sea smoothly over 200 s: no transient in the lightly damped gamma-roll mode."""
    t = np.arange(n_t) * DT
    return np.where(t < 200.0, 0.5 * (1 - np.cos(np.pi * t / 200.0)), 1.0)


def _exact_forces(db, comps, n_t):
    """Each component's force at its own direction (the database's, linear between frequencies): (n_t, N)."""
    t = np.arange(n_t) * DT
    out = np.zeros((n_t, db.n_dof))
    amp = comps.complex_amplitudes
    for lo in range(0, len(comps.omega), 100):
        w = comps.omega[lo:lo + 100]
        force = np.array([[np.interp(wk, db.omega, f.real) + 1j * np.interp(wk, db.omega, f.imag)
                           for f in db.excitation_at_heading(d).T]
                          for wk, d in zip(w, comps.directions_deg[lo:lo + 100])]) * amp[lo:lo + 100, None]
        for t0 in range(0, n_t, 4000):
            out[t0:t0 + 4000] += (np.exp(-1j * np.outer(t[t0:t0 + 4000], w)) @ force).real
    return out


def _hindcast(db, radiation, eta, aux=None, **kw):
    """Return the confirmed outputs of a predictor fed the whole record (a replay's blocks), on the truth's steps."""
    sim = Simulator(db, radiation, dt=DT, **kw)
    pred = Predictor(sim, horizon_s=10.0, background_fits=False)
    for name, _, _ in kw.get("load_sensors", ()):
        pred.add_sensor(name)
    out = np.vstack([pred.advance(eta[lo:lo + 4000], None, None if aux is None else aux[lo:lo + 4000])[0]
                     for lo in range(0, len(eta), 4000)])
    return sim, out[sim.excitation.n_lead:]


def test_the_loads_from_every_sensor_beat_one_sensor_in_a_short_crested_sea(db, radiation):
    """Skill of the confirmed response against the exact one: all four sensors jointly far above one sensor's."""
    duration = 2400.0
    comps = jonswap_components(2.0, 10.0, 3.3, 90.0, 7, duration_hint=duration, spreading_s=SPREAD)
    eta = sample(comps, 1 / DT, duration)[1]
    ramp = _ramp(len(eta))
    eta = eta * ramp
    delay = 20
    aux = np.full((len(eta), len(BUOYS)), np.nan)
    for j, (_, x, y) in enumerate(BUOYS):
        aux[delay:, j] = (sample(comps, 1 / DT, duration, x_m=x, y_m=y)[1] * ramp)[:len(eta) - delay]
    names = ("heave", "roll", "yaw", "pendulum_gamma")
    sim_lc, lc = _hindcast(db, radiation, eta)
    _, one = _hindcast(db, radiation, eta, spreading_s=SPREAD)
    sim_j, joint = _hindcast(db, radiation, eta, aux, spreading_s=SPREAD, load_sensors=BUOYS,
                             sensor_delay_steps=delay)
    assert sim_j.loads is not None and sim_j.loads.names == ("b1", "b2", "b3")
    cols = [sim_lc.output_names.index(n) for n in names]
    truth = sim_lc.simulate_forces_fast(_exact_forces(db, comps, len(eta)) * ramp[:, None])[:, cols]
    keep = slice(int(1200 / DT), None)                         # after the start's transient

    def skill(y):
        n = min(len(y), len(truth))
        tr = truth[:n][keep]
        return 1 - np.sqrt(np.mean((y[:n][keep][:, cols] - tr) ** 2, axis=0)) / np.std(tr, axis=0)

    s_lc, s_one, s_joint = skill(lc), skill(one), skill(joint)
    # measured: long-crested 0.78 / 0.81 / 0.36 / 0.83, one sensor 0.84 / 0.80 / 0.36 / 0.82, joint 0.93 / 0.91 /
    # 0.62 / 0.92 (heave, roll, yaw, gamma): the mean over the directions gains in heave; the buoys tell the rest
    assert s_one[0] > s_lc[0] + 0.03, (s_lc, s_one)
    assert np.all(s_joint > np.maximum(s_lc, s_one) + 0.05), (s_lc, s_one, s_joint)
    yaw = names.index("yaw")
    assert s_joint[yaw] > 0.5 > max(s_lc[yaw], s_one[yaw]), (s_lc, s_one, s_joint)


def test_the_node_and_a_replay_take_the_loads_of_new_sensors_at_the_same_sample(db, radiation):
    """
    The filters of the sensors heard are made (in a thread live, at once in a block) and taken at one sample.

    The buoy is heard from 10 s to 60 s: its loads join, then leave once it is silent.  The node's route
    (each nowcast summed ahead after the sample before, :meth:`prepare_next`) gives the replay's nowcasts.
    """
    from floating_body_node.node.parameters import defaults, load_parameter_file, merge
    from floating_body_node.node.pipeline import VesselPipeline

    params = merge(defaults(), load_parameter_file("config/params.yaml"))
    params.update(ar_window=240.0, ar_order=40, ar_refit_interval=30.0, stamp_tolerance=0.0, prediction_rate=0.0,
                  wave_spreading=SPREAD)
    comps = jonswap_components(2.0, 9.0, 3.3, 90.0, 3, duration_hint=200.0, spreading_s=SPREAD)
    _, origin = sample(comps, 10.0, 90.0)
    _, buoy = sample(comps, 5.0, 90.0, x_m=50.0, y_m=-150.0)
    samples = []
    for j, z in enumerate(origin):
        samples.append((j * NS // 10, float(z), "origin", None, 0.0, 0.0))
        if j % 2 == 0 and 100 <= j < 600:                         # the buoy is heard from 10 s to 60 s
            samples.append((j * NS // 10, float(buoy[j // 2]), "buoy", None, 50.0, -150.0))
    live = VesselPipeline(params, database=db, radiation=radiation)
    rows_live = []
    summed_with_loads = 0                                          # origin samples answered by the sum made ahead
    for i, (t_ns, z, frame, arrival, x, y) in enumerate(samples):
        before = live._last_now
        ahead = live.ahead.pending is not None and frame == "origin" and live.sim.loads is not None
        live.on_sample(t_ns, z, frame, arrival, position=(x, y))
        if frame == "origin" or i % 3:
            # as the node, after each sample's messages; not always after the buoy's: the next origin
            # sample then finds the buoy's samples changed since the sum, and reads them itself
            live.prepare_next()
        if live._last_now is not before and frame == "origin":
            rows_live.append(live._last_now[1])
            summed_with_loads += ahead
    replay = VesselPipeline(params, database=db, radiation=radiation)
    rows_replay = [out.now for out in replay.on_samples(samples) if out.now is not None]
    for pipe in (live, replay):
        assert pipe.sim.loads is None and pipe.load_schedule.renewals == 2      # with it, then without
        values = pipe._simulator_status(False)[3]
        assert values["wave_spreading"] == SPREAD and values["load_sensors"] == ""
    assert len(rows_live) == len(rows_replay) == len(origin)
    assert np.allclose(np.array(rows_live), np.array(rows_replay), rtol=1e-9, atol=1e-12)
    assert summed_with_loads > 300, summed_with_loads          # the buoy's loads in the sum made ahead


def test_the_loads_over_the_horizon_are_each_sensors_convolution_with_its_samples_then_its_forecast():
    """Summed in one transform over the sensors: each sensor's plain convolution, the samples after as given."""
    rng = np.random.default_rng(4)
    filters = tuple(ExcitationFilter(DT, rng.normal(size=(k, 3)), lead, 90.0) for k, lead in ((40, 5), (25, -3)))
    loads = SensorLoads(("a", "b"), ((0.0, 0.0), (1.0, 1.0)), filters, delay_steps=2, n_lead=12)
    windows = [rng.normal(size=(2, loads.span(j))) for j in range(2)]
    windows[1][1, 3] = np.nan                                      # a sample not known counts as zero
    n_steps = 30
    own = rng.normal(size=(2, 2, 60))
    got = loads.over_horizon(windows, n_steps, reference=np.zeros((2, 50)), n_known=20, own=own)
    for p in range(2):
        expected = np.zeros((n_steps, 3))
        for j, f in enumerate(filters):
            k = f.n_taps
            after = own[p, j, :k + n_steps - 1 - loads.span(j)]
            w = np.concatenate([np.nan_to_num(windows[j][p]), after])
            for m in range(3):
                expected[:, m] += np.convolve(w, f.taps[:, m])[k - 1:k - 1 + n_steps]
        assert np.allclose(got[p], expected, atol=1e-10)
    # at the confirmed step: the first of them
    assert np.allclose(loads.confirmed([w[:1] for w in windows]), got[0, 0], atol=1e-10)


def test_the_strided_sums_of_the_loads_are_the_full_sums_of_a_buoy_at_5_hz(db, radiation):
    """
    Check the loads at a step, read from every m-th sample of each buoy, against the sum over all.

    The joint filters and the sea are band-limited well below the strided grid's Nyquist frequency,
    so the strided sums give the full ones (of a 5 Hz buoy interpolated onto the 0.05 s grid, whose
    images the strided grid folds in) to 1e-4 of each load's rms.
    """
    sim = Simulator(db, radiation, dt=DT, spreading_s=SPREAD, load_sensors=BUOYS, sensor_delay_steps=20)
    loads = sim.loads
    assert min(loads.strides) >= 4
    comps = jonswap_components(2.0, 10.0, 3.3, 90.0, 5, duration_hint=1200.0, spreading_s=SPREAD)
    t = np.arange(int(1200 / DT)) * DT
    ends = np.arange(len(t) - 4000, len(t), 13)
    for j, (_, x, y) in enumerate(BUOYS):
        eta = sample(comps, 1 / DT, 1200.0, x_m=x, y_m=y)[1]
        buoy = np.interp(t, t[::4], eta[::4])                      # 5 Hz, linear between samples
        windows = buoy[(ends - loads.span(j))[:, None] + np.arange(loads.span(j))[None, :]]
        only = [np.zeros((len(ends), loads.span(i))) if i != j else windows for i in range(len(BUOYS))]
        full = windows[:, :loads.filters[j].n_taps] @ loads.filters[j].taps[::-1]
        got = loads.confirmed(only)
        scale = np.sqrt(np.mean(full ** 2, axis=0))
        active = scale > 1e-6 * scale.max()
        assert np.all(np.abs(got - full)[:, active] <= 1e-4 * scale[active])


def test_a_sensor_far_downwave_neither_stops_the_node_nor_is_refused_for_a_short_forecast_window(db, radiation):
    """
    A buoy 300 m downwave, the reference once the origin falls silent, needs the elevation further ahead.

    Its loads lengthen the origin's lead, then as the reference it needs 120 s and more, which 120 s of
    fit window cannot forecast: the forecaster's window grows to what the lead needs (this once raised
    at every sample after it), and the motions go on, forecast again from a fit on the longer window.
    """
    from floating_body_node.node.parameters import defaults, load_parameter_file, merge
    from floating_body_node.node.pipeline import VesselPipeline

    params = merge(defaults(), load_parameter_file("config/params.yaml"))
    params.update(ar_window=120.0, stamp_tolerance=0.0, prediction_rate=0.0, wave_spreading=SPREAD)
    pipe = VesselPipeline(params, database=db, radiation=radiation)
    lead_origin_s = pipe.sim.excitation.lead_time
    comps = jonswap_components(2.0, 10.0, 3.3, 90.0, 5, duration_hint=700.0, spreading_s=SPREAD)
    _, origin = sample(comps, 20.0, 700.0)
    _, down = sample(comps, 5.0, 700.0, x_m=0.0, y_m=300.0)
    with_motions = {"origin": 0, "down": 0}
    joint_lead_s = None
    for j in range(len(origin)):
        t_ns = j * NS // 20
        if j < 20 * 150:                                          # the origin falls silent at 150 s
            with_motions["origin"] += bool(pipe.on_sample(t_ns, float(origin[j]), "origin", None, position=(0.0, 0.0)))
            if pipe.sim.loads is not None and joint_lead_s is None:
                joint_lead_s = pipe.sim.excitation.lead_time
        if j % 4 == 0:
            with_motions["down"] += bool(pipe.on_sample(t_ns + 1000, float(down[j // 4]), "down", None,
                                                        position=(0.0, 300.0)))
    assert joint_lead_s is not None and joint_lead_s > lead_origin_s
    assert pipe.sensors.reference == "down" and pipe.sim.excitation.lead_time > 120.0
    assert pipe.predictor.forecaster.window_s > 120.0 + 60.0
    assert with_motions["origin"] == 20 * 150 and with_motions["down"] > 0.9 * 5 * 550
    assert pipe.predictor.forecaster.ready                        # fitted again, on the window grown


def test_loads_that_cannot_be_made_are_refused_once_said_and_the_node_goes_on(db, radiation, monkeypatch):
    from floating_body_node.core.errors import FloatingBodyError
    from floating_body_node.node.parameters import defaults, load_parameter_file, merge
    from floating_body_node.node.pipeline import VesselPipeline

    params = merge(defaults(), load_parameter_file("config/params.yaml"))
    params.update(ar_window=240.0, ar_order=40, stamp_tolerance=0.0, prediction_rate=0.0, wave_spreading=SPREAD)
    pipe = VesselPipeline(params, database=db, radiation=radiation)
    made = []
    prepared = Simulator.prepared

    def failing(self, *args, **kwargs):
        if kwargs.get("load_sensors"):
            made.append(kwargs["load_sensors"])
            raise FloatingBodyError("no filters for these sensors (the test's)")
        return prepared(self, *args, **kwargs)

    monkeypatch.setattr(Simulator, "prepared", failing)
    comps = jonswap_components(2.0, 9.0, 3.3, 90.0, 3, duration_hint=100.0, spreading_s=SPREAD)
    _, origin = sample(comps, 10.0, 60.0)
    _, buoy = sample(comps, 5.0, 60.0, x_m=50.0, y_m=-150.0)
    answered = 0
    for j, z in enumerate(origin):
        answered += bool(pipe.on_sample(j * NS // 10, float(z), "origin", None, position=(0.0, 0.0)))
        if j % 2 == 0:
            pipe.on_sample(j * NS // 10, float(buoy[j // 2]), "buoy", None, position=(50.0, -150.0))
    assert answered == len(origin)                                 # every sample answered
    assert len(made) == 1 and made[0][0][0] == "buoy"              # made once, not again at every sample
    assert pipe.sim.loads is None and pipe.load_schedule.refused == made[0]
    assert "buoy are not taken: no filters for these sensors" in pipe.last_event


def test_the_nowcast_summed_ahead_with_buoys_is_the_step_and_the_nowcast(db, radiation):
    """
    Check next_nowcast() of a predictor with the joint loads and a forecast from the buoys against push then nowcast.

    Before each sample, next_nowcast() (made from the past only) given the step's samples of the reference
    and of the buoys equals push() then nowcast() to round-off: on steps whose forecast reads the buoys' pasts
    and on steps where a buoy's sample is missing (NaN), of all outputs and of some.  Where a buoy the forecast
    reads has no new sample, the step takes the forecast's fallback (the nowcast stays known: it was NaN there
    once) and the sum ahead declines.
    """
    duration = 1200.0
    comps = jonswap_components(2.0, 10.0, 3.3, 90.0, 7, duration_hint=duration, spreading_s=SPREAD)
    eta = sample(comps, 1 / DT, duration)[1] * _ramp(int(duration / DT))
    delay = 20
    aux = np.full((len(eta), len(BUOYS)), np.nan)
    for j, (_, x, y) in enumerate(BUOYS):
        aux[delay:, j] = sample(comps, 1 / DT, duration, x_m=x, y_m=y)[1][:len(eta) - delay]
    aux[int(900 / DT):int(910 / DT), 1] = np.nan                  # a buoy silent for 10 s
    aux[int(1000 / DT), 2] = np.nan                                # and one sample of another missing
    sim = Simulator(db, radiation, dt=DT, spreading_s=SPREAD, load_sensors=BUOYS, sensor_delay_steps=delay)
    pred = Predictor(sim, horizon_s=10.0, ar_window_s=900.0, ar_order=60, aux_order=30, refit_interval_s=30.0,
                     background_fits=False)
    for name, _, _ in BUOYS:
        pred.add_sensor(name)
    start = int(750 / DT)                       # the forecast reads the buoys from about 780 s on
    pred.advance(eta[:start], None, aux[:start])
    some = np.array([2, 3, 5, 7])
    checked = with_buoys = missing = fallbacks = 0
    for k in range(start, len(eta)):
        ahead, ahead_some = pred.next_nowcast(), pred.next_nowcast(some)
        pred.push(eta[k], aux[k])
        assert (ahead is None) == (ahead_some is None)
        if ahead is None:
            continue
        mean, _ = pred.nowcast(with_std=False)
        assert np.isfinite(mean).all(), k              # a buoy's missing sample: the forecast's fallback
        got, got_some = ahead.at(eta[k], aux[k]), ahead_some.at(eta[k], aux[k])
        assert (got is None) == (got_some is None)
        if got is None:                                 # the new sample of a buoy the forecast reads is missing
            assert np.isnan(aux[k]).any() and not pred.point.ar.fit.aux, k
            fallbacks += 1
            continue
        scale = np.maximum(np.abs(mean), 1.0)
        assert np.all(np.abs(got - mean) <= 1e-9 * scale), k
        assert np.all(np.abs(got_some - mean[some]) <= 1e-9 * scale[some]), k
        checked += 1
        with_buoys += bool(pred.point.ar.fit.aux)
        missing += bool(np.isnan(aux[k]).any())
    assert checked > 8500 and with_buoys > 6000 and missing > 150 and fallbacks >= 2, \
        (checked, with_buoys, missing, fallbacks)
