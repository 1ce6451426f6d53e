"""
The operability table on Dask: the same table with no Dask, a LocalCluster of 2 and a real scheduler and worker.

A small grid (2 Hs x 1 Tp x 2 headings x 2 wire lengths, 300 s records) in
which the 600 m wire is out of the node's range (at most 500 m): those cases
must be rows with their error, the others full rows; ``--resume`` must run
only the cases missing or failed and give the same bytes.
"""

from __future__ import annotations

import os
import random
import shutil
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from floating_body_node.node.parameters import load_parameter_file, merge
from floating_body_node.operability.cases import OperabilityError, case_grid, record_seed
from floating_body_node.operability.study import Model, Study, run_study
from floating_body_node.operability.table import TABLE_NAME, read_table

from conftest import BUNDLED_DB, ROOT

pytest.importorskip("distributed")

CASES = case_grid([0.5, 1.5], [6.0], [0.0, 90.0], [25.0, 600.0], [400000.0])


@pytest.fixture(scope="module")
def model(bundled_db):
    """Return the bundled database with its radiation fit (once for the module: ~10 s)."""
    return Model.fit(bundled_db, BUNDLED_DB)


@pytest.fixture(scope="module")
def study():
    """Return a short study: 300 s records, a small forecast model, 3 deg wire-angle limit (windows do occur)."""
    params = merge(load_parameter_file(ROOT / "config" / "params.yaml"),
                   {"ar_order": 24, "ar_window": 600.0, "lift_max_wire_angle_deg": 3.0})
    return Study(params, duration_s=300.0, seeds=1, warmup_s=120.0)


@pytest.fixture(scope="module")
def serial_table(model, study, tmp_path_factory):
    """Return the directory of the table made with no Dask (in this process)."""
    out = tmp_path_factory.mktemp("serial")
    summary = run_study(CASES, study, model, out, workers=0)
    assert (summary.computed, summary.resumed, summary.failed) == (8, 0, 4)
    return out


def test_failed_cases_are_rows_with_their_error_and_the_others_full_rows(serial_table):
    rows = read_table(serial_table / TABLE_NAME)
    assert [(float(r["hs_m"]), float(r["heading_deg"]), float(r["wire_length_m"])) for r in rows] == sorted(
        (c.hs_m, c.heading_deg, c.wire_length_m) for c in CASES)
    for row in rows:
        if float(row["wire_length_m"]) == 600.0:
            assert "wire_length" in row["error"] and "500" in row["error"], row["error"]
            assert row["roll_std"] == row["lift_window_fraction"] == row["operable"] == ""
        else:
            assert row["error"] == ""
            assert float(row["wire_tension_std"]) > 0 and row["operable"] in ("0", "1")
            lift, false = float(row["lift_window_fraction"]), float(row["false_window_fraction"])
            assert 0.0 <= lift + false <= 1.0 and float(row["evaluated_s"]) > 100.0
    calm = next(r for r in rows if r["hs_m"] == "0.5" and r["heading_deg"] == "0" and not r["error"])
    rough = next(r for r in rows if r["hs_m"] == "1.5" and r["heading_deg"] == "90" and not r["error"])
    # a calm head sea leaves the payload still most of the time; a rougher beam sea much less so
    assert float(calm["lift_window_fraction"]) > 0.9 > float(rough["lift_window_fraction"])
    assert float(calm["mean_wait_s"]) < float(rough["mean_wait_s"])


def test_a_local_cluster_of_two_gives_the_same_table_for_shuffled_cases(serial_table, model, study, tmp_path):
    cases = list(CASES)
    random.Random(3).shuffle(cases)
    summary = run_study(cases, study, model, tmp_path, workers=2)
    assert summary.computed == 8
    assert (tmp_path / TABLE_NAME).read_bytes() == (serial_table / TABLE_NAME).read_bytes()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_real_scheduler_and_worker_on_the_loopback_give_the_same_table(serial_table, model, study, tmp_path):
    from distributed import Client

    dask = shutil.which("dask", path=os.path.dirname(sys.executable)) or shutil.which("dask")
    assert dask, "the dask command (distributed) is not installed"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                                 env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        worker = subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "1", "--host",
                                   "127.0.0.1", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while True:
            try:
                client = Client(address, timeout="5s")
                break
            except OSError:
                assert time.monotonic() < deadline, "the scheduler did not start"
                time.sleep(0.5)
        try:
            client.wait_for_workers(1, timeout=60)
            summary = run_study(list(reversed(CASES)), study, model, tmp_path, client=client)
        finally:
            client.close()
        assert summary.computed == 8
        assert (tmp_path / TABLE_NAME).read_bytes() == (serial_table / TABLE_NAME).read_bytes()
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
        for proc in (worker, scheduler):
            if proc is not None:
                proc.wait(timeout=30)


def test_resume_runs_only_the_missing_and_failed_cases(serial_table, model, study, tmp_path):
    shutil.copytree(serial_table, tmp_path, dirs_exist_ok=True)
    lines = (tmp_path / TABLE_NAME).read_text().splitlines(keepends=True)
    good = [k for k, line in enumerate(lines[1:], start=1) if line.rstrip("\n").endswith(",")]
    # drop two good rows and cut a third short, as a stop in mid-write would
    kept = [line for k, line in enumerate(lines) if k not in good[:2]]
    cut = kept.index(lines[good[2]])
    kept[cut] = kept[cut][:40] + "\n"
    (tmp_path / TABLE_NAME).write_text("".join(kept))
    summary = run_study(CASES, study, model, tmp_path, workers=0, resume=True)
    assert (summary.computed, summary.resumed, summary.failed) == (3 + 4, 1, 4)
    assert (tmp_path / TABLE_NAME).read_bytes() == (serial_table / TABLE_NAME).read_bytes()
    other = Study(study.params, duration_s=400.0, seeds=1, warmup_s=120.0)
    with pytest.raises(OperabilityError, match="duration_s"):
        run_study(CASES, other, model, tmp_path, workers=0, resume=True)


def test_record_seeds_depend_on_the_sea_state_and_index_only():
    seeds = {record_seed(0, hs, tp, k) for hs in (1.0, 2.0) for tp in (7.0, 9.0) for k in range(3)}
    assert len(seeds) == 12
    assert record_seed(0, 1.0, 7.0, 0) == record_seed(0, 1.0, 7.0, 0) != record_seed(1, 1.0, 7.0, 0)
    assert all(0 <= s < 2 ** 63 for s in seeds) and np.int64(max(seeds)) > 0
