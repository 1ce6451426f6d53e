"""
The operability table: ``DIR/operability.csv``, one row per case, written as the cases finish.

Columns: the case (:data:`.cases.KEY_COLUMNS`), then ``<name>_std`` and
``<name>_mpm_3h`` for every mode and payload output (:mod:`.frequency`), then
the lift-window columns (:mod:`.time_domain`), ``operable`` (1 or 0) and
``error`` (empty, or why the case failed: its other cells are then empty).

Rows are appended (and flushed) as the cases finish, so a stopped run keeps
what it had; at the end the file is rewritten in the order of the cases
given (:func:`.study.run_study`: sorted by the key columns), whatever the
order they finished in.  The settings the table was made with go to
``DIR/operability.json``; ``resume`` keeps the rows of a table made with the
same settings (the failed cases are run again) and refuses another's.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any, Iterable, Sequence

from .cases import KEY_COLUMNS, Case, OperabilityError
from .time_domain import LiftStatistics

LIFT_COLUMNS = tuple(LiftStatistics.__dataclass_fields__)
TABLE_NAME = "operability.csv"
SETTINGS_NAME = "operability.json"


def table_columns(output_names: Sequence[str]) -> list[str]:
    """Every column of the table for outputs ``output_names`` (modes, then payload outputs)."""
    stats = [f"{name}_{stat}" for name in output_names for stat in ("std", "mpm_3h")]
    return [*KEY_COLUMNS, *stats, *LIFT_COLUMNS, "operable", "error"]


def format_value(value: Any) -> str:
    """Format a cell: numbers with 10 significant digits, booleans as 1 / 0, None as empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, (int, float)):
        return f"{float(value):.10g}"
    return str(value)


def case_key(case: Case) -> tuple[str, ...]:
    """Return the key cells of a case, as written."""
    return tuple(format_value(v) for v in case.key)


class TableWriter:
    """Writes the table row by row; :meth:`finish` rewrites it in the grid's order."""

    def __init__(self, directory: str | Path, columns: Sequence[str], settings: dict[str, Any],
                 resume: bool = False) -> None:
        self.directory = Path(directory)
        self.path = self.directory / TABLE_NAME
        self.columns = list(columns)
        self.rows: dict[tuple[str, ...], list[str]] = {}
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OperabilityError(f"cannot create {self.directory}: {exc.strerror}") from None
        settings_path = self.directory / SETTINGS_NAME
        canonical = json.loads(json.dumps(settings))
        if resume and self.path.exists():
            try:
                old = json.loads(settings_path.read_text())
            except (OSError, ValueError):
                old = None
            if old != canonical:
                changed = sorted(k for k in set(canonical) | set(old or {}) if (old or {}).get(k) != canonical.get(k))
                raise OperabilityError(f"--resume: {self.path} was made with other settings ({', '.join(changed)} "
                                       f"differ, see {settings_path}): run with the same ones, or without --resume "
                                       "into a new directory")
            self.rows = {key: row for key, row in _read_rows(self.path, self.columns).items() if not row[-1]}
        settings_path.write_text(json.dumps(canonical, indent=1, sort_keys=True) + "\n")
        self._stream = open(self.path, "w", newline="")
        self._writer = csv.writer(self._stream, lineterminator="\n")
        self._writer.writerow(self.columns)
        for row in self.rows.values():
            self._writer.writerow(row)
        self._stream.flush()

    def done(self, case: Case) -> bool:
        """Whether the table already holds a good row of ``case`` (from the run resumed)."""
        return case_key(case) in self.rows

    def add(self, row: dict[str, Any]) -> None:
        """Append a case's row (a dict by column; missing cells empty)."""
        cells = [format_value(row.get(c)) for c in self.columns]
        self.rows[tuple(cells[:len(KEY_COLUMNS)])] = cells
        self._writer.writerow(cells)
        self._stream.flush()

    def finish(self, cases: Iterable[Case]) -> Path:
        """Close, and rewrite the table in the order of ``cases`` (atomically)."""
        self._stream.close()
        tmp = self.path.with_suffix(".csv.tmp")
        with open(tmp, "w", newline="") as stream:
            writer = csv.writer(stream, lineterminator="\n")
            writer.writerow(self.columns)
            for case in cases:
                row = self.rows.get(case_key(case))
                if row is not None:
                    writer.writerow(row)
        os.replace(tmp, self.path)
        return self.path

    def close(self) -> None:
        """Close without reordering (a run that stopped)."""
        if not self._stream.closed:
            self._stream.close()


def _read_rows(path: Path, columns: list[str]) -> dict[tuple[str, ...], list[str]]:
    with open(path, newline="") as stream:
        reader = csv.reader(stream)
        header = next(reader, None)
        if header != columns:
            raise OperabilityError(f"--resume: {path} has other columns than this run's (another database?): "
                                   "run without --resume into a new directory")
        # a row cut short by a stop mid-write is dropped (its case runs again)
        return {tuple(row[:len(KEY_COLUMNS)]): row for row in reader if len(row) == len(columns)}


def read_table(path: str | Path) -> list[dict[str, str]]:
    """Read the rows of a table as dicts of cells (strings)."""
    try:
        with open(path, newline="") as stream:
            return list(csv.DictReader(stream))
    except OSError as exc:
        raise OperabilityError(f"cannot read {path}: {exc.strerror}") from None
