"""
RAO tables: the columns of ``floating-body rao --csv``.

Columns: ``omega_rad_s, heading_deg``, then for each mode in the database's
order ``<name>_amp`` (m/m or rad/m) and ``<name>_phase_deg`` (relative to the
wave elevation at the origin, positive = lag; see :mod:`..core.conventions`),
then, for a vessel with a crane payload, its loads and motions (dynamic part,
per metre of wave amplitude, :mod:`..core.model`): ``payload_x/y/z`` (m/m),
``wire_angle_x/y`` (rad/m), ``wire_tension`` and ``tip_force_x/y/z`` (N/m).

For a database with flexible modes and sectional hydrodynamics, the sectional
loads of :mod:`..core.sectional` at the sections ``x_sections`` (default
midship): ``<load>@x=<x>_amp`` (N/m or N m/m) and ``_phase_deg`` by force
summation, and ``<load>_modal@x=<x>_amp``, ``_phase_deg`` from the beam's modal
curvature (``EI w''`` ...).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import IO, Mapping, Sequence

import numpy as np

from ..core.conventions import RIGID_DOF_NAMES
from ..core.database import HydroDatabase
from ..core.frequency_domain import amplitude_phase_deg, rao
from ..core.model import load_raos


def has_sections(db: HydroDatabase) -> bool:
    """Whether the database has flexible modes and the sectional hydrodynamics of the precompute."""
    return "section_x" in db.metadata and "case_structure_mass_per_length" in db.metadata


def section_label(x: float) -> str:
    """``x`` as written in the column names (``0``, ``-25``, ``12.5``)."""
    return f"{float(x):g}"


def rao_table(db: HydroDatabase, omega: np.ndarray, heading_deg: float,
              extra_damping: Mapping[str, float] | None = None, fixed_payload: bool = False,
              x_sections: Sequence[float] | None = None,
              station_keeping: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
    """
    Column name -> values of the RAO table at ``omega`` for ``heading_deg``.

    ``extra_damping`` and ``station_keeping`` are ``{mode: value}`` (the node's
    ``extra_damping`` [N s/m, N m s/rad] and ``station_keeping_stiffness``
    [N/m, N m/rad]); with ``fixed_payload`` only the rigid modes' values are kept.
    """
    if fixed_payload:
        db = db.subset(list(RIGID_DOF_NAMES))
        extra_damping = {k: v for k, v in (extra_damping or {}).items() if k in RIGID_DOF_NAMES}
        station_keeping = {k: v for k, v in (station_keeping or {}).items() if k in RIGID_DOF_NAMES}
    xi = rao(db, omega, heading_deg, extra_damping, station_keeping)
    amp, phase = amplitude_phase_deg(xi)
    table: dict[str, np.ndarray] = {"omega_rad_s": np.asarray(omega, float),
                                    "heading_deg": np.full(len(omega), float(heading_deg))}
    for k, name in enumerate(db.dof_names):
        table[f"{name}_amp"] = amp[:, k]
        table[f"{name}_phase_deg"] = phase[:, k]
    if not fixed_payload:
        names, loads = load_raos(db, xi, omega)
        load_amp, load_phase = amplitude_phase_deg(loads)
        for k, name in enumerate(names):
            table[f"{name}_amp"] = load_amp[:, k]
            table[f"{name}_phase_deg"] = load_phase[:, k]
    if x_sections is None and has_sections(db):
        x_sections = [0.0]
    if x_sections:
        from ..core.sectional import LOAD_NAMES, sectional_loads
        loads = sectional_loads(db, omega, heading_deg, xi, x_sections)
        for s, x in enumerate(x_sections):
            for q, name in enumerate(LOAD_NAMES):
                for suffix, values in (("", loads.total), ("_modal", loads.modal)):
                    amp_s, phase_s = amplitude_phase_deg(values[:, s, q])
                    table[f"{name}{suffix}@x={section_label(x)}_amp"] = amp_s
                    table[f"{name}{suffix}@x={section_label(x)}_phase_deg"] = phase_s
    return table


def write_rao_csv(table: Mapping[str, np.ndarray], out: str | Path | IO[str]) -> None:
    """Write ``table`` as CSV to a path or an open text stream."""
    names = list(table)
    rows = np.column_stack([table[n] for n in names])

    def write(stream: IO[str]) -> None:
        writer = csv.writer(stream, lineterminator="\n")
        writer.writerow(names)
        for row in rows:
            writer.writerow([f"{v:.10g}" for v in row])

    if isinstance(out, (str, Path)):
        with open(out, "w", newline="") as stream:
            write(stream)
    else:
        write(out)


def read_rao_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a table written by :func:`write_rao_csv`."""
    with open(path, newline="") as stream:
        reader = csv.reader(stream)
        names = next(reader)
        rows = np.array([[float(v) for v in row] for row in reader])
    return {n: rows[:, k] for k, n in enumerate(names)}
