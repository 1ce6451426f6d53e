"""
``floating-body operability`` from the command line: the table, the scatter's operability, figures, exit codes.

Frequency domain only (``--seeds 0``, no Dask: ``--workers 0``), so that it
takes seconds; the time domain and the engines are tested in
``test_operability_engine.py``.
"""

from __future__ import annotations

import csv
import math
import os
import socket
import subprocess
import sys

from conftest import ROOT

SCATTER = "hs_m/tp_s,7,10\n1,30,10\n2,20,40\n"


def run_cli(*args):
    """Run ``floating-body`` in a subprocess and return it (no check)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "floating_body_node.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_command_writes_the_table_the_scatter_operability_and_the_figures(tmp_path):
    (tmp_path / "scatter.csv").write_text(SCATTER)
    out = tmp_path / "out"
    proc = run_cli("operability", "--scatter", str(tmp_path / "scatter.csv"), "--headings", "90,180", "--seeds", "0",
                   "--workers", "0", "--set", "lift_max_wire_angle_deg=10", "--output", str(out))
    assert proc.returncode == 0, proc.stderr
    with open(out / "operability.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 8 and all(not r["error"] and r["lift_window_fraction"] == "" for r in rows)
    assert [(r["hs_m"], r["tp_s"], r["heading_deg"]) for r in rows][:3] == [("1", "7", "90"), ("1", "7", "180"),
                                                                            ("1", "10", "90")]
    # the operability per heading: the scatter's occurrence of the operable sea states, computed here
    weight = {("1", "7"): 30, ("1", "10"): 10, ("2", "7"): 20, ("2", "10"): 40}
    with open(out / "operability_by_heading.csv", newline="") as stream:
        by_heading = {r["heading_deg"]: float(r["operability_pct"]) for r in csv.DictReader(stream)}
    for heading in ("90", "180"):
        expected = sum(weight[(r["hs_m"], r["tp_s"])] for r in rows if r["heading_deg"] == heading
                       and r["operable"] == "1")
        assert math.isclose(by_heading[heading], expected, abs_tol=1e-9)
    # head seas swing the payload less than beam seas
    assert by_heading["180"] >= by_heading["90"]
    for name in ("operability_map_l25_m400000.png", "operability_polar.png"):
        assert (out / name).stat().st_size > 10_000


def test_a_scheduler_that_is_not_there_is_one_error_line_and_exit_code_2(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = run_cli("operability", "--hs", "1", "--tp", "8", "--seeds", "0", "--scheduler", f"tcp://127.0.0.1:{port}",
                   "--output", str(tmp_path))
    assert proc.returncode == 2
    assert "cannot reach the Dask scheduler" in proc.stderr and "dask scheduler" in proc.stderr
    bad = run_cli("operability", "--hs", "1", "--tp", "8", "--seeds", "0", "--wire-lengths", "25,25", "--output",
                  str(tmp_path))
    assert bad.returncode == 2 and "--wire-lengths: a value is given twice" in bad.stderr
