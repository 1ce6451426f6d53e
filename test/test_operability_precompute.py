"""
The BEM precompute on Dask (``floating-body precompute --workers N``) equals the serial one to round-off.

CI runs a coarse mesh (5 m panels, three frequencies, four headings) on a
LocalCluster of two workers, each block of frequencies in a process of its
own; the slow version runs a finer mesh and two loading conditions at once.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

from floating_body_node.core.database import load_database
from floating_body_node.precompute.parallel import frequency_blocks
from floating_body_node.precompute.run import precompute

from conftest import CASE_FILE, ROOT

pytest.importorskip("capytaine")
pytest.importorskip("distributed")

COARSE = dict(panel_size=5.0, omega_min=0.4, omega_max=1.2, omega_step=0.4, heading_step_deg=90.0)
KEYS = ("added_mass", "radiation_damping", "added_mass_inf", "excitation", "froude_krylov", "mass", "stiffness")


def cli_options(options: dict) -> list[str]:
    """Return the command-line options of ``precompute`` for keyword ``options``."""
    names = {"panel_size": "--panel-size", "omega_min": "--omega-min", "omega_max": "--omega-max",
             "omega_step": "--omega-step", "heading_step_deg": "--heading-step"}
    return [a for k, v in options.items() for a in (names[k], repr(v))]


def run_cli(*args):
    """Run ``floating-body`` in a subprocess; raise with its output if it fails."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "floating_body_node.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc


def assert_same_database(a, b):
    """Assert two databases hold the same numbers to round-off."""
    np.testing.assert_array_equal(a.omega, b.omega)
    np.testing.assert_array_equal(a.heading_deg, b.heading_deg)
    for key in KEYS:
        x, y = getattr(a, key), getattr(b, key)
        scale = np.max(np.abs(x))
        assert np.max(np.abs(x - y)) <= 1e-9 * scale, (key, np.max(np.abs(x - y)) / scale)


def test_frequency_blocks_cover_the_frequencies_in_order():
    omega = np.arange(1, 11) * 0.1
    blocks = frequency_blocks(omega, 4)
    assert [len(b) for b in blocks] == [3, 3, 2, 2]
    np.testing.assert_array_equal(np.concatenate(blocks), omega)
    assert len(frequency_blocks(omega[:2], 8)) == 2


def test_precompute_on_a_local_cluster_equals_the_serial_one(tmp_path):
    serial = precompute(CASE_FILE, tmp_path / "serial.npz", quiet=True, **COARSE)
    proc = run_cli("precompute", str(CASE_FILE), "--output", str(tmp_path / "dask.npz"), "--workers", "2",
                   *cli_options(COARSE))
    assert "3/3 frequencies" in proc.stderr
    a, b = load_database(serial), load_database(tmp_path / "dask.npz")
    assert_same_database(a, b)
    assert int(b.metadata["bem_n_hull_panels"]) == int(a.metadata["bem_n_hull_panels"])


@pytest.mark.slow
def test_two_loading_conditions_on_a_finer_mesh_equal_their_serial_runs(tmp_path):
    options = dict(panel_size=2.5, omega_min=0.2, omega_max=2.0, omega_step=0.2, heading_step_deg=45.0)
    light = yaml.safe_load(CASE_FILE.read_text())
    light["payload"]["mass"] = 200000.0
    (tmp_path / "heavy.yaml").write_text(CASE_FILE.read_text())
    (tmp_path / "light.yaml").write_text(yaml.safe_dump(light))
    run_cli("precompute", str(tmp_path / "heavy.yaml"), str(tmp_path / "light.yaml"), "--output",
            str(tmp_path / "dask"), "--workers", "2", "--quiet", *cli_options(options))
    for name in ("heavy", "light"):
        serial = precompute(tmp_path / f"{name}.yaml", tmp_path / f"{name}_serial.npz", quiet=True, **options)
        assert_same_database(load_database(serial), load_database(tmp_path / "dask" / f"{name}.npz"))
