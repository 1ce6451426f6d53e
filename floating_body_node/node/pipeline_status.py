"""
The pipeline's statuses on ``/diagnostics``: its input (with the wave sensors) and its simulator.

Each status is a plain tuple (name, level, message, values): level 0 ok, 1
warning; ``values`` an ordered dict of key values (its order is the order on
the topic).  The node turns them into ``diagnostic_msgs/msg/DiagnosticStatus``
(:func:`.conversions.status`), the replay into CDR bytes; the measured motions
report their own (:meth:`.motion_inputs.MotionInputs.status`).  :class:`Timing`
keeps the recent processing times the live node reports there.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..core.elevation_stream import ElevationStream
from ..core.input_checks import StampRules
from ..core.wave_sensors import WaveSensorSet

__all__ = ["Status", "Timing", "input_status", "sensor_values", "simulator_status"]

Status = tuple[str, int, str, dict]          # (name, level, message, values)


@dataclass
class Timing:
    """Recent processing times [s] of one kind of work."""

    name: str
    recent: deque

    @classmethod
    def new(cls, name: str, length: int = 2000) -> "Timing":
        return cls(name, deque(maxlen=length))

    def add(self, seconds: float) -> None:
        self.recent.append(seconds)

    def summary(self, scale: float, unit: str) -> dict[str, float]:
        if not self.recent:
            return {}
        a = np.fromiter(self.recent, float) * scale
        return {f"{self.name}_p50_{unit}": float(np.median(a)), f"{self.name}_p99_{unit}": float(np.quantile(a, 0.99)),
                f"{self.name}_max_{unit}": float(a.max())}


def input_status(stream: ElevationStream, forecast_rules: StampRules, sensors: WaveSensorSet,
                 sensor_slots: Sequence[str], now_ns: int, *, settling_time_s: float, forecasts_received: int,
                 transient_until_ns: int | None) -> Status:
    """
    Return the input's status (name, level, message, values) now.

    ``stream``: the reference sensor's; ``forecast_rules``: the forecasts' stamp rules and counters;
    ``sensor_slots``: the sensors the forecast takes (:func:`sensor_values`); ``transient_until_ns``:
    the stamp until which the motions are a transient after a restart (None: none yet).
    """
    st = stream.stats
    rejected = sum(st.rejected.values())
    values: dict[str, Any] = {"accepted": st.accepted, "rejected": rejected}
    values.update({f"rejected_{k}": v for k, v in sorted(st.rejected.items())})
    last = stream.last_time_ns
    fst = forecast_rules.stats
    values.update({"gaps_reinitialised": st.gaps, "holes_bridged": st.bridged, "reacquired": st.reacquired,
                   "longest_gap_s": st.longest_gap_s, "last_gap_s": st.last_gap_s,
                   "input_rate_hz": stream.arrival_rate_hz(now_ns),
                   "typical_interval_s": stream.typical_interval_s(),
                   "last_stamp_s": float("nan") if last is None else last * 1e-9,
                   "stamp_tolerance_s": stream.rules.stamp_tolerance_s,
                   "settling_time_s": settling_time_s,
                   "forecasts_received": forecasts_received, "forecasts_rejected": sum(fst.rejected.values())})
    values.update({f"forecasts_rejected_{k}": v for k, v in sorted(fst.rejected.items())})
    if st.last_rejection:
        values["last_rejection"] = st.last_rejection
        values["last_rejection_detail"] = st.last_detail
    quiet = sensor_values(values, sensors, sensor_slots, stream.gap_bridge_s, last)
    transient = transient_until_ns is not None and last is not None and last < transient_until_ns
    if transient:
        values["transient_until_s"] = transient_until_ns * 1e-9
        values["transient_remaining_s"] = (transient_until_ns - last) * 1e-9
    if not stream.started:
        message = "waiting for wave_elevation"
        if rejected:
            message += f": {rejected} messages refused, the last {st.last_rejection} ({st.last_detail})"
        return "floating_body: input", 1, message, values
    if transient:
        return ("floating_body: input", 1,
                f"motions a transient after a restart for {(transient_until_ns - last) * 1e-9:.0f} s more "
                f"({st.gaps} gaps, {st.reacquired} re-acquisitions, {rejected} samples refused)", values)
    if quiet:
        return ("floating_body: input", 1,
                f"wave sensor{'s' if len(quiet) > 1 else ''} {', '.join(repr(q) for q in quiet)} silent or "
                "refused: the forecast goes on without", values)
    if rejected or st.gaps or st.reacquired:
        return ("floating_body: input", 1,
                f"{rejected} samples refused, {st.gaps} gaps, {st.reacquired} re-acquisitions, "
                f"{st.bridged} holes bridged", values)
    return "floating_body: input", 0, "ok", values


def sensor_values(values: dict, sensors: WaveSensorSet, sensor_slots: Sequence[str], gap_bridge_s: float,
                  last_ns: int | None) -> list[str]:
    """
    Put the wave sensors' diagnostic values into ``values``; return the names of the silent ones.

    Those are the sensors besides the reference that have been silent (or refused) for longer than
    their delay and a bridged gap (``gap_bridge_s``) before the reference's latest sample
    (``last_ns``).  ``sensor_slots``: the sensors the forecast takes (``_used``).
    """
    if sensors.reference is None:
        return []
    ref = sensors.reference_position
    values.update({"reference_sensor": sensors.reference, "reference_position_m": f"{ref.x_m:g} {ref.y_m:g}",
                   "reference_moves": sensors.reference_moves, "sensors": 1 + len(sensors.aux)})
    quiet = []
    for name, aux in sensors.aux.items():
        key = f"sensor_{name or 'unnamed'}"
        st = aux.stream.stats
        silent = last_ns is not None and sensors.is_silent(aux, last_ns, gap_bridge_s)
        if silent:
            quiet.append(name)
        values.update({f"{key}_position_m": f"{aux.position.x_m:g} {aux.position.y_m:g}",
                       f"{key}_accepted": st.accepted, f"{key}_rejected": sum(st.rejected.values()),
                       f"{key}_moves": aux.moves, f"{key}_used": name in sensor_slots,
                       f"{key}_state": "silent" if silent else "ok"})
        if st.last_rejection:
            values[f"{key}_last_rejection"] = st.last_rejection
    return quiet


def simulator_status(sim, predictor, point, *, params: dict[str, Any], dof_names: Sequence[str], sections,
                     sensor_slots: Sequence[str], reinitialisations: int, source: str, last_event: str,
                     timings: Sequence[tuple[Timing, float, str]] = ()) -> Status:
    """
    Return the simulator's status, as it stood at ``point`` (a :class:`..core.predictor.StatePoint`).

    ``sim`` and ``predictor``: the pipeline's (:class:`..core.simulator.Simulator`,
    :class:`..core.predictor.Predictor`); ``sections``: its sectional outputs (None: none);
    ``sensor_slots``: the forecast's sensor slots, in order; ``source``: the database's;
    ``timings``: (timing, scale, unit) of each processing time to report (none: no timings).
    """
    ready = point.ar is not None
    values = {"modes": " ".join(dof_names), "states": sim.model.n_states, "time_step_s": sim.dt,
              "sections_m": " ".join(f"{x:g}" for x in ([] if sections is None else sections.x)),
              "lead_time_s": predictor.n_lead * sim.dt, "heading_deg": sim.heading_deg,
              "horizon_s": params["horizon"], "ar_ready": ready,
              "ar_refits": point.refits, "forecast_method": params["wave_forecast_method"],
              "forecast_order": 0 if point.ar is None else point.ar.fit.order_used,
              "forecast_sensors": " ".join(sensor_slots[slot] or "unnamed"
                                           for slot in getattr(getattr(point.ar, "fit", None), "aux", ())),
              "reinitialisations": reinitialisations,
              "wave_spreading": sim.spreading_s,
              "load_sensors": " ".join(name for name, _, _ in sim.load_sensors) if sim.loads is not None else "",
              "database": source}
    for timing, scale, unit in timings:
        values.update(timing.summary(scale, unit))
    if last_event:
        values["last_event"] = last_event
    if sim.crane is not None:
        c = sim.crane
        values.update({"payload_mass_kg": c.payload_mass, "wire_length_m": c.wire_length,
                       "crane_tip_m": " ".join(f"{v:g}" for v in c.crane_tip)})
    if not ready:
        return "floating_body: simulator", 1, "wave forecast warming up: bands not available yet", values
    return "floating_body: simulator", 0, "running", values
