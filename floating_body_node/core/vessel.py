"""
The vessel of a database with its crane payload as set: what the time-domain model is assembled from.

A database holds one case (hull, masses, payload on its wire).  The node and the
tools run it with the payload mass, wire length or crane tip the operator sets,
and everything that follows from that choice is derived here once, for each
choice: the case, the crane, the generalized mass and restoring with that
payload (the paper's eq. (6) and its pendulum block, eqs. (17)-(18)), and the
payload outputs' maps (:func:`.model.payload_maps`).  The simulator builds its
model from a :class:`Vessel` (:mod:`.simulator`), the predictor reads the
payload maps from it, and a new payload is :meth:`Vessel.with_crane`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .case import Case
from .database import HydroDatabase
from .model import Crane, PayloadMaps, case_from_database, crane_matrices, crane_of, payload_maps

__all__ = ["Vessel"]


@dataclass(frozen=True)
class Vessel:
    """
    A database's vessel with a crane payload: ``case`` (the database's), ``crane`` (None: no payload modes).

    ``mass``, ``stiffness``: the generalized ``M`` and ``C`` (N, N) with that payload [kg, kg m,
    kg m^2; N/m, N, N m/rad]; ``payload``: its outputs' maps (None without a crane).
    """

    db: HydroDatabase
    case: Case
    crane: Crane | None
    mass: np.ndarray
    stiffness: np.ndarray
    payload: PayloadMaps | None

    @classmethod
    def of(cls, db: HydroDatabase, crane: Crane | None = None) -> "Vessel":
        """
        Return the vessel of ``db`` with ``crane`` (default: the database's own payload, M and C as stored).

        Raises :class:`.errors.FloatingBodyError` with the reason if that crane cannot be.
        """
        case = case_from_database(db)
        if crane is None:
            base = crane_of(db)
            return cls(db, case, base, db.mass, db.stiffness, None if base is None else payload_maps(db, base))
        mass, stiffness = crane_matrices(db, crane)
        return cls(db, case, crane, mass, stiffness, payload_maps(db, crane))

    def with_crane(self, crane: Crane) -> "Vessel":
        """Return this vessel with another payload mass, wire length or crane tip (hoisting, lift-off)."""
        return Vessel.of(self.db, crane)
