"""
The vessel as the node's parameters configure it, and the check of a run-time change before it is applied.

Pure functions of a database and checked parameters (:mod:`.parameters`): the
crane payload, the per-mode vectors (``extra_damping``,
``station_keeping_stiffness``), the lift limits, the predictor and the input
streams they make, and how long a restart from rest stays a transient.

A run-time change is checked whole first (:func:`check_changes`, as ros2's
on-set callback validates), its matrices made (:func:`prepare_change`, in a
worker thread in the live node) and then taken at a sample (:func:`adopt_change`
to the model, its predictor and its motion filter; the rest by
:meth:`.pipeline.VesselPipeline.adopt_change`): a change refused leaves
everything as it was.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..core.database import HydroDatabase
from ..core.elevation_stream import ElevationStream
from ..core.errors import FloatingBodyError
from ..core.model import Crane, crane_of
from ..core.lift import LiftThresholds
from ..core.prediction_state import PreparedMatrices
from ..core.predictor import Predictor
from ..core.simulator import Simulator
from ..core.vessel import Vessel
from .motion_inputs import MotionInputs
from .parameters import SPEC_BY_NAME, ParameterError, check_value

__all__ = ["ParameterChange", "PreparedChange", "adopt_change", "prepare_change", "check_changes",
           "vessel_from", "lift_thresholds", "new_predictor", "per_mode", "sensor_stream", "settling_time"]

#: The parameters of the crane payload.
CRANE_KEYS = frozenset({"payload_mass", "wire_length", "crane_tip"})
#: The parameters of the lift limits.
LIFT_KEYS = frozenset({"lift_max_wire_angle_deg", "lift_max_dynamic_tension", "lift_min_duration", "lift_confidence"})


def sensor_stream(params: dict[str, Any], expected_frame: str) -> ElevationStream:
    """Return a new elevation stream with the input rules of the parameters (one per wave sensor)."""
    p = params
    return ElevationStream(p["time_step"], gap_bridge_s=p["input_gap_bridge"], max_elevation_m=p["max_elevation"],
                           expected_frame=expected_frame, stamp_tolerance_s=p["stamp_tolerance"],
                           reacquire_samples=p["reacquire_samples"])


def vessel_from(db: HydroDatabase, params: dict[str, Any]) -> Vessel:
    """
    Return the database's vessel with the crane payload of the parameters where they are set.

    Built once (its case, M and C with that payload, the payload maps: :class:`..core.vessel.Vessel`)
    and handed down to the simulator.  Raises :class:`..core.errors.FloatingBodyError` with the
    reason if this crane cannot be.
    """
    base = crane_of(db)
    if base is None:
        return Vessel.of(db)
    crane = Crane(base.payload_mass if params["payload_mass"] is None else params["payload_mass"],
                  base.wire_length if params["wire_length"] is None else params["wire_length"],
                  tuple(base.crane_tip if params["crane_tip"] is None else params["crane_tip"]))
    return Vessel.of(db, crane)         # raises with the reason if this crane cannot be


def per_mode(dof_names: Sequence[str], params: dict[str, Any], name: str) -> np.ndarray:
    """Return a per-mode list parameter (``extra_damping``, ``station_keeping_stiffness``) as a vector."""
    values = params[name]
    if values is None:
        return np.zeros(len(dof_names))
    if len(values) != len(dof_names):
        raise ParameterError(f"parameter {name!r} has {len(values)} values; the database has "
                             f"{len(dof_names)} modes ({', '.join(dof_names)}): give one per mode")
    return np.asarray(values, dtype=float)


def lift_thresholds(vessel: Vessel, params: dict[str, Any]) -> LiftThresholds | None:
    """Return the lift limits of the parameters (None: the vessel has no crane payload)."""
    p = params
    if vessel.crane is None:
        return None
    return LiftThresholds(np.radians(p["lift_max_wire_angle_deg"]), p["lift_max_dynamic_tension"],
                          p["lift_min_duration"], p["lift_confidence"])


def new_predictor(sim: Simulator, params: dict[str, Any], lift: LiftThresholds | None) -> Predictor:
    """Return the predictor of the parameters on the simulator ``sim``, with the lift limits ``lift``."""
    p = params
    return Predictor(sim, horizon_s=p["horizon"], ar_order=p["ar_order"], ar_step_s=p["ar_step"],
                     ar_window_s=p["ar_window"], refit_interval_s=p["ar_refit_interval"],
                     stride=p["prediction_stride"], lift=lift,
                     forecast_method=p["wave_forecast_method"], aux_order=p["wave_sensor_order"])


def settling_time(sim: Simulator) -> float:
    """
    Time [s] for the slowest decaying free motion of the discrete system to fall to 1 %.

    That is how long the motions after a restart from rest are a transient.

    Modes without restoring (surge, sway, yaw of a free vessel: poles at 1,
    decay rates under 1e-6 1/s) drift rather than decay: an offset, not a
    transient, and not counted.
    """
    radii = np.abs(np.linalg.eigvals(sim.system.phi))
    rates = -np.log(np.clip(radii, 1e-300, None)) / sim.dt     # decay rates [1/s]
    decaying = rates[rates > 1e-6]
    return float(np.log(100.0) / decaying.min()) if len(decaying) else 0.0


@dataclass(frozen=True)
class ParameterChange:
    """
    A run-time change, checked: the parameters after it, the values changed, what the simulator takes anew.

    ``vessel`` (a new crane payload), ``extra_damping``, ``station_keeping``: None where the change
    leaves them as they are.
    """

    params: dict[str, Any]
    checked: dict[str, Any]
    vessel: Vessel | None
    extra_damping: np.ndarray | None
    station_keeping: np.ndarray | None

    @property
    def remodels(self) -> bool:
        """Whether the simulator's system changes (a crane, damping or station keeping)."""
        return self.vessel is not None or self.extra_damping is not None or self.station_keeping is not None


def check_changes(db: HydroDatabase, dof_names: Sequence[str], params: dict[str, Any],
                  changes: dict[str, Any]) -> ParameterChange | None:
    """
    Check run-time changes of ``params``, all or none: the change to apply, None if nothing changes.

    Raises :class:`.parameters.ParameterError` saying why one is refused (a read-only parameter with
    another value, a crane value on a vessel without one, a crane that cannot be, a wrong length).
    """
    checked = {}
    for name, value in changes.items():
        spec = SPEC_BY_NAME.get(name)
        if spec is not None and spec.read_only:
            if check_value(name, value) == params.get(name):
                continue
            raise ParameterError(f"parameter {name!r} is read-only while the node runs (it sizes the "
                                 "simulator or the recording): set it in the parameter file and restart")
        checked[name] = check_value(name, value)
    if not checked:
        return None
    new = dict(params, **checked)
    crane_keys = CRANE_KEYS & checked.keys()
    if crane_keys and crane_of(db) is None:
        raise ParameterError(f"this vessel ({db.source}) has no crane payload: "
                             f"{', '.join(sorted(crane_keys))} cannot be set")
    try:
        vessel = vessel_from(db, new) if crane_keys else None
    except FloatingBodyError as exc:
        raise ParameterError(str(exc)) from None
    extra = per_mode(dof_names, new, "extra_damping") if "extra_damping" in checked else None
    keeping = per_mode(dof_names, new, "station_keeping_stiffness") if "station_keeping_stiffness" in checked else None
    return ParameterChange(new, checked, vessel, extra, keeping)


@dataclass(frozen=True)
class PreparedChange:
    """
    A checked change with the matrices it needs made: what :func:`adopt_change` takes at a sample.

    ``sim`` the model with the change (None: the model stays), ``matrices`` the predictor's of it
    (None: they stay), ``filter`` the motion filter's for it and the new parameters;
    ``base_token`` the model it was made on (:attr:`..core.simulator.Simulator.config_token`),
    ``model`` the model after it (a change made after this one is made on it); ``prepare_s`` the
    time it took to make [s].
    """

    change: ParameterChange
    base_token: object
    sim: Simulator | None
    matrices: PreparedMatrices | None
    filter: dict[str, Any]
    model: Simulator
    prepare_s: float


def prepare_change(change: ParameterChange, base: Simulator, predictor: Predictor,
                   motions: MotionInputs) -> PreparedChange:
    """
    Make the matrices of a checked change on the model ``base`` (the live simulator or a copy of it).

    Changes nothing: it may run in a worker thread while the samples go on (0.3-0.6 s for a new
    heading, crane, damping or station keeping; about 10 ms for the rest, the motion filter's
    matrices).  A new damping drops an estimate the model runs with (its roll damping was relative
    to the damping given), so the corrections go back to the database's.
    """
    checked, new = change.checked, change.params
    changes: dict[str, Any] = {}
    if change.vessel is not None:
        changes["vessel"] = change.vessel
    if change.extra_damping is not None:
        changes["extra_damping"] = change.extra_damping
        changes["corrections"] = (1.0, 1.0)
    if change.station_keeping is not None:
        changes["station_keeping"] = change.station_keeping
    if "heading_deg" in checked:
        changes["heading_deg"] = new["heading_deg"]
    if "wave_spreading" in checked:
        changes["spreading_s"] = new["wave_spreading"]
    t0 = time.perf_counter()
    snap = base.snapshot()              # one consistent model, whatever the sample thread does meanwhile
    sim = snap.prepared(**changes) if changes else None
    matrices = predictor.prepare(sim) if sim is not None else None
    model = snap if sim is None else sim
    return PreparedChange(change, snap.config_token, sim, matrices, motions.prepare(model, new), model,
                          time.perf_counter() - t0)


def adopt_change(prepared: PreparedChange, db: HydroDatabase, sim: Simulator, predictor: Predictor,
                 motions: MotionInputs) -> None:
    """
    Run the model (``sim``), its predictor and the motion inputs with a prepared change: microseconds.

    A change made on a model that has changed since (an estimate taken meanwhile) is made again
    here first.  A new model (crane, damping, station keeping, heading) starts the estimates anew.
    """
    if prepared.base_token is not sim.config_token:
        prepared = prepare_change(prepared.change, sim, predictor, motions)
    change = prepared.change
    checked, new = change.checked, change.params
    if prepared.sim is not None:
        sim.adopt(prepared.sim)
    if change.extra_damping is not None and motions.applied is not None:
        motions.run_with(None)          # the model is the database's again
    if prepared.matrices is not None:
        predictor.rebuild(prepared.matrices)
    motions.configure(new, prepared.filter)            # the filter takes the new system there too
    if change.remodels or {"heading_deg", "wave_spreading"} & checked.keys():
        motions.renew_identification(new)
    if LIFT_KEYS & checked.keys():
        predictor.lift = lift_thresholds(sim.vessel, new)
