"""Frequency-domain RAOs of the bundled crane barge against the limits a seakeeping engineer checks."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import numpy as np
import pytest

from floating_body_node.analysis.rao_plot import two_body_database
from floating_body_node.core.conventions import RIGID_DOF_NAMES
from floating_body_node.core.frequency_domain import natural_modes, rao

from conftest import ROOT


def idx(db, name):
    return db.index(name)


@pytest.mark.parametrize("heading, translation, rotation", [(90.0, "sway", "roll"), (0.0, "surge", "pitch")])
def test_long_wave_limits(bundled_db, heading, translation, rotation):
    """
    Check that the barge follows the surface in long waves.

    Long waves: the barge follows the surface (heave 1, the horizontal motion along the waves 1,
    the rotation about the crests = the wave slope).
    """
    omega = np.array([0.02, 0.04])
    x = np.abs(rao(bundled_db, omega, heading))
    k = omega ** 2 / bundled_db.g
    np.testing.assert_allclose(x[:, idx(bundled_db, "heave")], 1.0, rtol=2e-3)
    np.testing.assert_allclose(x[:, idx(bundled_db, translation)], 1.0, rtol=2e-3)
    np.testing.assert_allclose(x[:, idx(bundled_db, rotation)] / k, 1.0, rtol=5e-3)


def test_long_wave_phases(bundled_db):
    """Positive phase = lag: heave in phase with the crest, sway a quarter period behind it (beam seas)."""
    x = rao(bundled_db, np.array([0.04]), 90.0)[0]
    assert np.degrees(np.angle(x[idx(bundled_db, "heave")])) == pytest.approx(0.0, abs=0.5)
    assert np.degrees(np.angle(x[idx(bundled_db, "sway")])) == pytest.approx(90.0, abs=0.5)
    assert np.degrees(np.angle(x[idx(bundled_db, "roll")])) == pytest.approx(90.0, abs=0.5)


def test_haskind_relation(bundled_db):
    """
    Radiation damping from the excitation over all headings (Haskind, deep water) agrees with B.

    The heading integral uses the database's 15 deg steps, which resolve the
    excitation's directional lobes (about 2 pi / (k L) wide) only in long waves.
    """
    db = bundled_db
    for w in (0.3, 0.4, 0.6, 0.8):
        k = int(np.argmin(np.abs(db.omega - w)))
        omega = db.omega[k]
        wavenumber = omega ** 2 / db.g
        f2 = np.abs(db.excitation[k, :, :6]) ** 2
        integral = f2.sum(axis=0) * np.radians(db.heading_deg[1] - db.heading_deg[0])
        b_haskind = wavenumber * omega / (4 * np.pi * db.rho * db.g ** 2) * integral
        for name in ("surge", "sway", "heave", "roll", "pitch", "yaw"):
            i = idx(db, name)
            assert b_haskind[i] == pytest.approx(db.radiation_damping[k, i, i], rel=0.02), (omega, name)


def test_no_irregular_frequency_spike_in_damping(bundled_db):
    """With the lid, B(omega) is smooth and non-negative: no isolated spike anywhere up to 3 rad/s."""
    b = np.diagonal(bundled_db.radiation_damping[:, :6, :6], axis1=1, axis2=2)
    assert np.all(b >= -1e-3 * b.max(axis=0))
    second = np.abs(b[2:] - 2 * b[1:-1] + b[:-2])
    assert np.all(second.max(axis=0) < 0.05 * b.max(axis=0)), second.max(axis=0) / b.max(axis=0)


def test_damping_matrix_is_positive_semidefinite(bundled_db):
    """
    Radiated power is never negative: B(omega) >= 0 as a matrix, at every frequency.

    Above 2 rad/s (fewer than 9 panels per wavelength) the smallest scaled
    eigenvalue dips to -0.4 %, a mesh effect; below it the matrix is PSD.
    """
    b = bundled_db.radiation_damping[:, :6, :6]
    scale = np.sqrt(np.einsum("kii->ki", b).max(axis=0))
    for k in range(len(bundled_db.omega)):
        sym = 0.5 * (b[k] + b[k].T) / np.outer(scale, scale)
        limit = -1e-4 if bundled_db.omega[k] < 2.0 else -5e-3
        assert np.linalg.eigvalsh(sym).min() > limit, bundled_db.omega[k]


def test_old_and_new_routes_give_the_same_raos(bundled_db):
    omega = np.linspace(0.2, 1.5, 66)
    new = rao(bundled_db, omega, 90.0)
    old = rao(two_body_database(bundled_db), omega, 90.0)
    np.testing.assert_allclose(old, new, rtol=1e-8, atol=1e-10 * np.abs(new).max())


def test_fixed_payload_is_symmetric_in_head_seas(bundled_db):
    """Payload fixed, head seas: no sway, roll or yaw of the symmetric barge (the hanging payload breaks it)."""
    omega = np.linspace(0.3, 1.4, 12)
    rigid = bundled_db.subset(list(RIGID_DOF_NAMES))
    x = np.abs(rao(rigid, omega, 0.0))
    assert np.all(x[:, [1, 3, 5]] < 1e-6 * x[:, [0, 2, 4]].max())
    free = np.abs(rao(bundled_db, omega, 0.0))
    assert free[:, idx(bundled_db, "pendulum_gamma")].max() > 1e-4


def test_natural_periods(bundled_db):
    """Undamped natural periods with added mass at resonance: heave, roll, pitch and the two pendulum modes."""
    modes = {m.label: m for m in natural_modes(bundled_db)}
    assert set(modes) == {"heave", "roll", "pitch", "pendulum_alpha", "pendulum_gamma"}
    db = bundled_db
    m = db.mass[2, 2]
    # heave: a one-mode check, omega^2 = C33 / (m + A33(omega)) at that omega
    w = modes["heave"].omega
    a33 = np.interp(w, db.omega, db.added_mass[:, 2, 2])
    assert w == pytest.approx(np.sqrt(db.stiffness[2, 2] / (m + a33)), rel=1e-6)
    # the pendulum alone would swing at sqrt(g / l); the vessel's motions shift it
    for name in ("pendulum_alpha", "pendulum_gamma"):
        assert modes[name].omega == pytest.approx(np.sqrt(9.81 / 25.0), rel=0.2)
    for mode in modes.values():
        assert 5.0 < mode.period < 15.0


def test_the_rao_peaks_at_the_natural_frequency(bundled_db):
    rigid = bundled_db.subset(list(RIGID_DOF_NAMES))
    roll = {m.label: m for m in natural_modes(rigid)}["roll"].omega
    omega = np.arange(0.5, 0.9, 0.001)
    x = np.abs(rao(rigid, omega, 90.0))[:, 3]
    assert omega[np.argmax(x)] == pytest.approx(roll, abs=0.01)


def test_extra_roll_damping_lowers_the_peaks(bundled_db):
    omega = np.linspace(0.4, 1.0, 61)
    bare = np.abs(rao(bundled_db, omega, 90.0))[:, idx(bundled_db, "roll")].max()
    damped = np.abs(rao(bundled_db, omega, 90.0, {"roll": 2e8}))[:, idx(bundled_db, "roll")].max()
    assert damped < 0.7 * bare


def test_rao_command_writes_the_documented_columns(tmp_path):
    out = tmp_path / "rao.csv"
    png = tmp_path / "rao.png"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "floating_body_node.cli", "rao", "--database",
                           str(ROOT / "config" / "crane_barge.npz"), "--heading", "90", "--omega-min", "0.2",
                           "--omega-max", "1.5", "--omega-step", "0.02", "--csv", str(out), "--plot", str(png),
                           "--extra-damping", "roll=1e8"],
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    with open(out) as stream:
        rows = list(csv.reader(stream))
    header = rows[0]
    assert header[:2] == ["omega_rad_s", "heading_deg"]
    names = ["surge", "sway", "heave", "roll", "pitch", "yaw", "pendulum_alpha", "pendulum_gamma"]
    loads = ["payload_x", "payload_y", "payload_z", "wire_angle_x", "wire_angle_y", "wire_tension",
             "tip_force_x", "tip_force_y", "tip_force_z"]
    assert header[2:] == [f"{n}_{s}" for n in names + loads for s in ("amp", "phase_deg")]
    # in long waves the payload moves with the barge: its vertical motion is the heave, its tension static
    first = dict(zip(header, map(float, rows[1])))
    assert first["payload_z_amp"] == pytest.approx(first["heave_amp"], rel=0.1)
    assert len(rows) == 1 + 66
    assert png.stat().st_size > 10000 and png.read_bytes()[:4] == b"\x89PNG"


def test_rao_command_fixed_payload_and_bad_damping(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    base = [sys.executable, "-m", "floating_body_node.cli", "rao", "--omega-min", "0.5", "--omega-max", "0.6"]
    proc = subprocess.run(base + ["--fixed-payload"], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "pendulum" not in proc.stdout.splitlines()[0]
    proc = subprocess.run(base + ["--extra-damping", "rol=1e8"], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and "no mode named 'rol'" in proc.stderr
    proc = subprocess.run(base + ["--extra-damping", "roll=big"], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and "not a number" in proc.stderr


def test_rao_command_takes_the_damping_of_the_parameter_file(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    base = [sys.executable, "-m", "floating_body_node.cli", "rao", "--omega-min", "0.5", "--omega-max", "0.52",
            "--omega-step", "0.02"]
    plain = subprocess.run(base, env=env, capture_output=True, text=True, timeout=120)
    tuned = subprocess.run(base + ["--params", str(ROOT / "config" / "params.yaml")], env=env,
                           capture_output=True, text=True, timeout=120)
    same = subprocess.run(base + ["--extra-damping", "surge=3.26e5,sway=4.33e5,roll=1e8,yaw=3.38e8,"
                                  "pendulum_alpha=3e6,pendulum_gamma=3e6",
                                  "--station-keeping", "surge=5.69e4,sway=7.56e4,yaw=5.9e7"], env=env,
                          capture_output=True, text=True, timeout=120)
    assert tuned.returncode == 0 and tuned.stdout == same.stdout != plain.stdout
    bad = tmp_path / "params.yaml"
    bad.write_text("floating_body:\n  ros__parameters:\n    extra_damping: [1.0, 2.0]\n")
    proc = subprocess.run(base + ["--params", str(bad)], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "extra_damping has 2 values" in proc.stderr
