"""
The case grid of an operability study, the scatter diagram, and the seeds of each case.

A case is one sea state (``hs_m``, ``tp_s``: JONSWAP), one wave heading
(``heading_deg``, the convention of :mod:`..core.conventions`: 0 toward +x,
90 toward +y) and one crane configuration (``wire_length_m``,
``payload_mass_kg``).  The grid is the outer product of the value lists, in
the order hs, tp, heading, wire length, payload mass (the last one fastest);
the table is sorted the same way.

Seeds: the ``k``-th record of a case is drawn with :func:`record_seed`, a
hash of (``seed_base``, hs, tp, k).  It depends on nothing else (not on the
position in the grid, the number of workers or the order tasks finish in), so
a table is the same however it is computed; and the headings and cranes of
one sea state see the same records (common random numbers: their differences
are not sampling noise).
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..core.errors import FloatingBodyError

#: The key columns of a case, in the table's order.
KEY_COLUMNS = ("hs_m", "tp_s", "heading_deg", "wire_length_m", "payload_mass_kg")


class OperabilityError(FloatingBodyError):
    """A bad operability input (grid, scatter file, table to resume); the message says what to fix."""


@dataclass(frozen=True, order=True)
class Case:
    """One case: sea state [m, s], heading [deg], crane wire length [m] and payload mass [kg]."""

    hs_m: float
    tp_s: float
    heading_deg: float
    wire_length_m: float
    payload_mass_kg: float

    @property
    def key(self) -> tuple[float, ...]:
        """The key columns' values, in :data:`KEY_COLUMNS` order."""
        return (self.hs_m, self.tp_s, self.heading_deg, self.wire_length_m, self.payload_mass_kg)

    @property
    def label(self) -> str:
        """A short name for messages and task keys."""
        return (f"hs{self.hs_m:g}-tp{self.tp_s:g}-h{self.heading_deg:g}-l{self.wire_length_m:g}"
                f"-m{self.payload_mass_kg:g}")


def case_grid(hs_m: Sequence[float], tp_s: Sequence[float], headings_deg: Sequence[float],
              wire_lengths_m: Sequence[float], payload_masses_kg: Sequence[float]) -> list[Case]:
    """Return the outer product of the value lists, in the table's order (payload mass fastest)."""
    lists = {"--hs": hs_m, "--tp": tp_s, "--headings": headings_deg, "--wire-lengths": wire_lengths_m,
             "--payload-masses": payload_masses_kg}
    for option, values in lists.items():
        if not len(values):
            raise OperabilityError(f"{option}: no values")
        bad = [v for v in values if not math.isfinite(float(v))]
        if bad:
            raise OperabilityError(f"{option}: {bad[0]!r} is not a finite number")
        if len(set(float(v) for v in values)) != len(values):
            raise OperabilityError(f"{option}: a value is given twice ({', '.join(f'{v:g}' for v in values)})")
    return [Case(*(float(v) for v in values)) for values in itertools.product(*lists.values())]


def record_seed(seed_base: int, hs_m: float, tp_s: float, k: int) -> int:
    """Return the seed (an integer in [0, 2**63)) of the ``k``-th record of the sea state (hs, tp)."""
    text = f"{int(seed_base)}:{float(hs_m)!r}:{float(tp_s)!r}:{int(k)}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little") >> 1


@dataclass(frozen=True)
class Scatter:
    """A scatter diagram: occurrence (n_hs, n_tp) of the sea states (``hs_m[i]``, ``tp_s[j]``), any scale."""

    hs_m: np.ndarray
    tp_s: np.ndarray
    occurrence: np.ndarray


def read_scatter(path: str | Path) -> Scatter:
    """
    Read a scatter diagram CSV: a header ``hs_m, tp1, tp2, ...``, then one row ``hs, occurrences...`` per Hs.

    The header's first cell is free text (e.g. ``hs_m/tp_s``); the others are the
    peak periods [s].  Occurrences are >= 0 in any unit (counts, per cent, parts
    per thousand): they are normalised by their sum.
    """
    try:
        with open(path, newline="") as stream:
            rows = [row for row in csv.reader(stream) if row and any(cell.strip() for cell in row)]
    except OSError as exc:
        raise OperabilityError(f"cannot read the scatter diagram {path}: {exc.strerror}") from None
    if len(rows) < 2:
        raise OperabilityError(f"{path}: expected a header 'hs_m, Tp1, Tp2, ...' and one row per Hs")
    try:
        tp = np.array([float(v) for v in rows[0][1:]])
    except ValueError:
        raise OperabilityError(f"{path}: the header after its first cell must be the peak periods [s], found "
                               f"{rows[0][1:]}") from None
    hs, occ = [], []
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != len(tp) + 1:
            raise OperabilityError(f"{path} line {n}: {len(row)} cells, expected {len(tp) + 1} (Hs, then one per Tp)")
        try:
            values = [float(v) for v in row]
        except ValueError:
            raise OperabilityError(f"{path} line {n}: not numbers: {row}") from None
        hs.append(values[0])
        occ.append(values[1:])
    occurrence = np.array(occ)
    if not np.all(np.isfinite(occurrence)) or np.any(occurrence < 0) or occurrence.sum() <= 0:
        raise OperabilityError(f"{path}: occurrences must be finite, >= 0 and not all zero")
    if np.any(np.array(hs) <= 0) or np.any(tp <= 0):
        raise OperabilityError(f"{path}: Hs and Tp must be > 0")
    return Scatter(np.array(hs), tp, occurrence)
