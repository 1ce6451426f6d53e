"""The precompute pipeline end to end on a coarse mesh (CI's small version of the full run)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from floating_body_node.core.database import load_database
from floating_body_node.core.generalized import case_matrices

from conftest import CASE_FILE, ROOT

pytest.importorskip("capytaine")

COARSE = ["--panel-size", "5", "--omega-min", "0.4", "--omega-max", "1.2", "--omega-step", "0.4",
          "--heading-step", "90", "--quiet"]


def run_cli(*args, check=True):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "floating_body_node.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="module")
def coarse_db_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("precompute") / "coarse.npz"
    run_cli("precompute", str(CASE_FILE), "--output", str(path), *COARSE)
    return path


def test_coarse_precompute_writes_a_valid_database(coarse_db_path, case):
    db = load_database(coarse_db_path)
    assert db.dof_names == ["surge", "sway", "heave", "roll", "pitch", "yaw", "pendulum_alpha", "pendulum_gamma"]
    np.testing.assert_allclose(db.omega, [0.4, 0.8, 1.2])
    np.testing.assert_allclose(db.heading_deg, [0, 90, 180, 270])
    _, mass, stiffness = case_matrices(case)
    np.testing.assert_array_equal(db.mass, mass)
    np.testing.assert_array_equal(db.stiffness, stiffness)
    assert np.all(db.added_mass[:, 6:, :] == 0) and np.all(db.radiation_damping[:, :, 6:] == 0)
    assert np.all(db.excitation[..., 6:] == 0)
    assert str(db.metadata["capytaine_version"]) == "3.0.0"
    assert int(db.metadata["bem_n_hull_panels"]) > 0 and int(db.metadata["bem_n_lid_panels"]) > 0
    # physical sanity of the BEM numbers: positive diagonal damping, heave force ~ rho g Awp in long waves
    assert np.all(np.diagonal(db.radiation_damping[:, :6, :6], axis1=1, axis2=2) > 0)
    heave_force = np.abs(db.excitation[0, 1, 2]) / db.stiffness[2, 2]
    assert 0.5 < heave_force < 1.0
    # beam seas do not excite surge or pitch of the symmetric hull; head seas no sway, roll or yaw
    f = np.abs(db.excitation)
    assert np.all(f[:, 1, [0, 4]] < 1e-6 * f[:, 1, 2:3])
    assert np.all(f[:, 0, [1, 3, 5]] < 1e-6 * f[:, 0, 2:3])


def test_hydro_from_reuses_the_bem_for_a_new_payload(coarse_db_path, tmp_path):
    data = yaml.safe_load(CASE_FILE.read_text())
    data["payload"]["mass"] = 200000.0
    data["payload"]["wire_length"] = 10.0
    case_file = tmp_path / "lighter.yaml"
    case_file.write_text(yaml.safe_dump(data))
    out = tmp_path / "lighter.npz"
    run_cli("precompute", str(case_file), "--output", str(out), "--hydro-from", str(coarse_db_path), "--quiet")
    new, old = load_database(out), load_database(coarse_db_path)
    np.testing.assert_array_equal(new.added_mass, old.added_mass)
    np.testing.assert_array_equal(new.excitation, old.excitation)
    assert new.mass[6, 6] == pytest.approx(200000.0 * 10.0 ** 2)


def test_hydro_from_refuses_another_hull(coarse_db_path, tmp_path):
    data = yaml.safe_load(CASE_FILE.read_text())
    data["hull"]["draft"] = 5.0
    data["mass"]["total_mass"] = 1025.0 * 100 * 30 * 5
    case_file = tmp_path / "other.yaml"
    case_file.write_text(yaml.safe_dump(data))
    proc = run_cli("precompute", str(case_file), "--output", str(tmp_path / "x.npz"),
                   "--hydro-from", str(coarse_db_path), check=False)
    assert proc.returncode == 2
    assert "case_hull_draft differs" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["hull"].pop("beam"), "hull: missing field 'beam'"),
    (lambda d: d["mass"].__setitem__("total_mass", "heavy"), "mass.total_mass: expected a number"),
    (lambda d: d["payload"].__setitem__("crane_tip", [1, 2]), "payload.crane_tip: expected a list of 3"),
    (lambda d: d["mass"].__setitem__("total_mass", 2.0e7), "not in equilibrium"),
])
def test_bad_case_file_gives_one_clear_line(tmp_path, edit, message):
    data = yaml.safe_load(CASE_FILE.read_text())
    edit(data)
    case_file = tmp_path / "bad.yaml"
    case_file.write_text(yaml.safe_dump(data))
    proc = run_cli("precompute", str(case_file), "--output", str(tmp_path / "x.npz"), check=False)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "x.npz").exists()


@pytest.mark.slow
def test_full_precompute_reproduces_the_bundled_database(tmp_path):
    """The full reference precompute (about 14 minutes on 2 cores): run with ``pytest -m slow``."""
    out = tmp_path / "crane_barge.npz"
    run_cli("precompute", str(CASE_FILE), "--output", str(out), "--quiet")
    new, bundled = load_database(out), load_database(ROOT / "config" / "crane_barge.npz")
    for key in ("mass", "stiffness", "added_mass", "radiation_damping", "added_mass_inf", "excitation"):
        ref = getattr(bundled, key)
        np.testing.assert_allclose(getattr(new, key), ref, rtol=1e-6, atol=1e-9 * np.abs(ref).max())
