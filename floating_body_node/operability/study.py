"""
An operability study: one case's task (frequency and time domain) and the whole grid on the engine.

:func:`evaluate_case` is the task a worker runs: it never raises; a case that
fails (a wire length the node refuses, a crane that cannot be) is a row with
its error.  :func:`run_study` sends the cases that the table does not hold yet
to the engine (:mod:`.engine`), writes each row as it comes (:mod:`.table`),
and gives the table sorted by the key columns (hs, tp, heading, wire length,
payload mass), whatever the order of the cases or of their tasks.  The database and its fitted
radiation model go to each worker once.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..core.database import HydroDatabase
from ..core.model import Crane, crane_of
from ..node.parameters import merge
from .cases import KEY_COLUMNS, Case, OperabilityError, Scatter, record_seed
from .engine import ProgressBar, one_thread, run_tasks
from .frequency import GAMMA, OMEGA_STEP, frequency_grid, response_statistics
from .table import TableWriter, table_columns
from .time_domain import elevation_record, lift_statistics, record_windows, run_record

#: The lowest frequency of the records' components [rad/s] (the database's band is used above it).
RECORD_OMEGA_MIN = 0.1


@dataclass(frozen=True)
class Study:
    """
    The settings every case of a study shares.

    ``params``: the node's checked parameters (their damping, crane tip, lift
    limits and predictor); ``duration_s`` and ``seeds``: the time-domain
    records per case (``seeds = 0``: frequency domain only); ``warmup_s``: the
    start of each record left out of the lift-window statistics (the response
    builds up from rest and the forecast's first fit comes after about 110 s).
    """

    params: dict[str, Any]
    duration_s: float = 1200.0
    seeds: int = 1
    warmup_s: float = 300.0
    seed_base: int = 0
    omega_step: float = OMEGA_STEP
    gamma: float = GAMMA

    def check(self) -> None:
        """Raise :class:`OperabilityError` on settings no study can run with."""
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise OperabilityError(f"--duration must be > 0 s, found {self.duration_s}")
        if self.seeds < 0:
            raise OperabilityError(f"--seeds must be >= 0, found {self.seeds}")
        if self.seeds and self.warmup_s + self.params["horizon"] + 60.0 >= self.duration_s:
            raise OperabilityError(f"--duration {self.duration_s:g} s leaves no lift windows to judge after the "
                                   f"warm-up ({self.warmup_s:g} s), the horizon ({self.params['horizon']:g} s) and "
                                   "the excitation's lead time: make it longer")
        if not self.omega_step > 0:
            raise OperabilityError(f"omega step must be > 0, found {self.omega_step}")


@dataclass(frozen=True)
class Model:
    """The vessel every case runs: the database, its fitted radiation model, and the database's digest."""

    database: HydroDatabase
    radiation: Any
    digest: str = field(default="")

    @classmethod
    def fit(cls, database: HydroDatabase, path: str | Path | None = None, radiation: bool = True) -> "Model":
        """
        Fit the radiation model of ``database`` (:func:`..core.radiation.fit_database`: seconds).

        ``radiation`` False: no fit (a study without time-domain runs needs none).
        """
        from ..core.radiation import fit_database

        digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16] if path else ""
        return cls(database, fit_database(database) if radiation else None, digest)

    @property
    def output_names(self) -> tuple[str, ...]:
        """The modes, then the payload outputs (:func:`..core.model.load_raos`)."""
        from ..core.model import payload_maps

        crane = crane_of(self.database)
        if crane is None:
            raise OperabilityError(f"{self.database.source} has no crane payload: the operability table is "
                                   "against the lift limits of the payload's wire angles and tension")
        return tuple(self.database.dof_names) + payload_maps(self.database, crane).names


def case_parameters(case: Case, params: dict[str, Any]) -> dict[str, Any]:
    """Return the node parameters of a case (checked as the node checks them: a refused value raises)."""
    return merge(params, {"heading_deg": case.heading_deg, "wire_length": case.wire_length_m,
                          "payload_mass": case.payload_mass_kg, "prediction_process": False, "record": False})


def evaluate_case(case: Case, study: Study, model: Model) -> dict[str, Any]:
    """Compute the table row of one case (never raises: a failure is the row's ``error``)."""
    row: dict[str, Any] = dict(zip(KEY_COLUMNS, case.key))
    try:
        with one_thread():
            row.update(_evaluate(case, study, model))
        row["error"] = ""
    except Exception as exc:  # noqa: BLE001 - a case that fails is a row with its reason, not a lost run
        row = {**dict(zip(KEY_COLUMNS, case.key)), "error": f"{type(exc).__name__}: {exc}"}
    return row


def _evaluate(case: Case, study: Study, model: Model) -> dict[str, Any]:
    db = model.database
    params = case_parameters(case, study.params)
    base = crane_of(db)
    crane = Crane(params["payload_mass"], params["wire_length"],
                  tuple(base.crane_tip if params["crane_tip"] is None else params["crane_tip"]))
    fd = response_statistics(db, crane, case.heading_deg, case.hs_m, case.tp_s, params["extra_damping"],
                             frequency_grid(db, study.omega_step), study.gamma,
                             station_keeping=params.get("station_keeping_stiffness"))
    out: dict[str, Any] = fd.as_dict()
    records = []
    band = (max(RECORD_OMEGA_MIN, float(db.omega[0])), float(db.omega[-1]))
    for k in range(study.seeds):
        seed = record_seed(study.seed_base, case.hs_m, case.tp_s, k)
        stamps, eta = elevation_record(case.hs_m, case.tp_s, study.gamma, case.heading_deg, seed, study.duration_s,
                                       params["time_step"], band)
        pipe, windows, truth = run_record(params, db, model.radiation, stamps, eta)
        records.append(record_windows(pipe, windows, truth, study.warmup_s))
    if study.seeds:
        out.update(lift_statistics(records).as_dict())
    angle = np.radians(params["lift_max_wire_angle_deg"])
    out["operable"] = bool(out["wire_angle_x_mpm_3h"] <= angle and out["wire_angle_y_mpm_3h"] <= angle
                           and out["wire_tension_mpm_3h"] <= params["lift_max_dynamic_tension"])
    return out


@dataclass(frozen=True)
class StudySummary:
    """What a run did: the table, cases computed now, kept from the run resumed, failed; wall time [s]."""

    table: Path
    computed: int
    resumed: int
    failed: int
    wall_s: float

    @property
    def cases_per_second(self) -> float:
        """Cases computed per second of wall time (set-up and cluster start included)."""
        return self.computed / self.wall_s if self.wall_s > 0 else float("inf")


def study_settings(study: Study, model: Model) -> dict[str, Any]:
    """Return what the table depends on besides the grid (written beside it; ``--resume`` compares it)."""
    settings = asdict(study)
    settings["database_sha256"] = model.digest
    settings["database"] = str(model.database.source)
    return settings


def run_study(cases: Sequence[Case], study: Study, model: Model, output_dir: str | Path, *,
              workers: int | None = None, scheduler: str | None = None, client=None, resume: bool = False,
              progress: bool = False) -> StudySummary:
    """Compute the table of ``cases`` into ``output_dir/operability.csv``; see the module docstring."""
    t0 = time.perf_counter()
    study.check()
    writer = TableWriter(output_dir, table_columns(model.output_names), study_settings(study, model), resume)
    todo = [c for c in cases if not writer.done(c)]
    resumed = len(cases) - len(todo)
    failed = 0

    def on_result(index: int, row: dict[str, Any] | None, error: BaseException | None) -> None:
        nonlocal failed
        if error is not None:           # the worker died, or the task could not be run
            row = {**dict(zip(KEY_COLUMNS, todo[index].key)), "error": f"{type(error).__name__}: {error}"}
        failed += bool(row["error"])
        writer.add(row)

    bar = ProgressBar(len(todo), "operability", progress)
    try:
        if todo:
            run_tasks(evaluate_case, todo, (study, model), workers=workers, scheduler=scheduler, client=client,
                      on_result=on_result, names=[f"case-{c.label}" for c in todo], progress=bar)
    finally:
        bar.close()
        writer.close()
    path = writer.finish(sorted(cases))
    return StudySummary(path, len(todo), resumed, failed, time.perf_counter() - t0)


def operability_by_heading(rows: Sequence[dict[str, str]], scatter: Scatter) -> list[dict[str, Any]]:
    """
    Per heading and crane: the scatter's occurrence of the operable sea states [%].

    A sea state of the scatter that the table does not hold, or whose case
    failed, counts as not operable (``missing_pct`` says how much of the
    diagram that is).
    """
    groups: dict[tuple[str, str, str], dict[tuple[float, float], str]] = {}
    for row in rows:
        key = (row["heading_deg"], row["wire_length_m"], row["payload_mass_kg"])
        groups.setdefault(key, {})[(float(row["hs_m"]), float(row["tp_s"]))] = "" if row["error"] else row["operable"]
    out = []
    for (heading, wire, mass), cells in groups.items():
        operable = missing = 0.0
        for i, hs in enumerate(scatter.hs_m):
            for j, tp in enumerate(scatter.tp_s):
                w = float(scatter.occurrence[i, j] / scatter.occurrence.sum())
                state = next((v for (h, t), v in cells.items() if np.isclose(h, hs) and np.isclose(t, tp)), "")
                operable += w * (state == "1")
                missing += w * (state == "")
        out.append({"heading_deg": heading, "wire_length_m": wire, "payload_mass_kg": mass,
                    "operability_pct": 100.0 * operable, "missing_pct": 100.0 * missing})
    return out
