"""
Which wave sensor a ``wave_elevation`` sample is, and what becomes of it: the reference's, another's, refused.

The samples of every sensor come on one topic, told apart by their frame id
and position (:class:`..core.wave_sensors.WaveSensorSet`).  The reference
drives the vessel; the others' pasts are regressors of the forecast, each in
a slot of the predictor (:attr:`SensorRouting.slots`, in the order they were
given).  :meth:`SensorRouting.take` says what the pipeline is to do with a
sample (:class:`Routed`): step on it, give a sensor a slot, drive the vessel
from another position; the pipeline does it (:mod:`.pipeline`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.elevation_stream import ElevationStream
from ..core.input_checks import Rejection
from ..core.wave_sensors import SensorPosition, WaveSensorSet

__all__ = ["Routed", "SensorRouting"]


@dataclass(frozen=True)
class Routed:
    """
    What a sample routed is: the reference's (the vessel steps on it) or not, and what the pipeline does first.

    ``stream``: the reference's stream after it (a new one after a switch); ``new_slots``: the sensors to
    give a slot among the forecast's regressors (in :attr:`SensorRouting.slots` already); ``drive``:
    (position, cause) to drive the vessel from (a cause: the vessel restarts from rest for it; empty: it
    does not).
    """

    reference: bool
    stream: ElevationStream
    new_slots: tuple[str, ...] = ()
    drive: tuple[SensorPosition, str] | None = None


class SensorRouting:
    """
    The wave sensors' samples routed (the rules of :class:`..core.wave_sensors.WaveSensorSet`).

    Parameters
    ----------
    sensors
        The sensor set (the reference and the others).
    params
        The node's parameters: ``elevation_frame``, ``wave_reference_sensor``, ``wave_sensor_order``,
        ``wave_forecast_method`` (read-only while the node runs, read here once).

    """

    def __init__(self, sensors: WaveSensorSet, params: dict[str, Any]) -> None:
        self.sensors = sensors
        self.expected_frame = params["elevation_frame"]
        self.named_reference = bool(params["wave_reference_sensor"])
        # the forecast takes the other sensors as regressors
        self.takes_sensors = params["wave_sensor_order"] > 0 and params["wave_forecast_method"] == "direct"
        self.slots: list[str] = []          # the predictor's sensor slots, in order

    def route(self, frame: str, position: tuple[float, float], t_ns: int, stream: ElevationStream):
        """
        Return what a sample of sensor ``frame`` is (:meth:`..core.wave_sensors.WaveSensorSet.route`).

        A sample in a frame the parameters refuse goes to the reference's stream ``stream`` (which counts it
        refused), as do the sensors heard too few times to be one.
        """
        expected = self.expected_frame
        if expected and frame != expected:
            return "reference"
        dropped = self.sensors.expire(t_ns)
        for _ in range(dropped):
            stream.refuse(Rejection.UNCONFIRMED_SENSOR, "wave_elevation: a frame id heard fewer than "
                          f"reacquire_samples = {self.sensors.confirm} times in order (not a sensor)")
        return self.sensors.route(frame, SensorPosition(*position), t_ns, stream.last_time_ns)

    def take(self, route, frame: str, where: SensorPosition, t_ns: int, z: float, arrival_ns: int | None,
             stream: ElevationStream, sensor_xy_m: tuple[float, float]) -> Routed:
        """
        Take a sample routed ``route`` (:meth:`route`): return what the pipeline is to do with it.

        An auxiliary sensor's is kept for the forecast, a new reference (a switch, a move) made first; a refused
        one counted on its sensor's input.  ``stream``: the reference's stream; ``sensor_xy_m``: where the
        vessel's excitation is taken now.
        """
        sensors = self.sensors
        if isinstance(route, Rejection):
            aux = sensors.aux.get(frame)
            refusing = aux.stream if aux is not None else stream
            refusing.refuse(route, f"wave_elevation from '{frame}' at ({where.x_m:g}, {where.y_m:g}) m: "
                                   + ("a position no sensor has" if route is Rejection.OUT_OF_RANGE else
                                      f"moved without {sensors.confirm} samples there"), arrival_ns)
            return Routed(False, stream)
        if route == "held":
            return Routed(False, stream)
        if route == "aux":
            new, _ = sensors.take_aux(frame, where, t_ns, z, arrival_ns)
            return Routed(False, stream, self._slot(frame) if new else ())
        if route == "switch":
            old = sensors.reference
            silent = stream.last_time_ns is not None and t_ns - stream.last_time_ns > stream.gap_bridge_s * 1e9
            stream = sensors.switch_to(frame, where, t_ns, stream)
            slots = self._slot(old)
            why = (f"'{old}' silent" if silent else "the one named by wave_reference_sensor"
                   if self.named_reference else "nearer the origin than the first one heard")
            cause = f"wave sensor '{frame}' at ({where.x_m:g}, {where.y_m:g}) m drives the vessel ({why})"
            return Routed(True, stream, slots, (where, cause))
        if route == "moved":
            cause = (f"wave sensor '{frame}' moved to ({where.x_m:g}, {where.y_m:g}) m (beyond "
                     f"wave_sensor_position_tolerance = {sensors.position_tolerance_m:g} m)")
            return Routed(True, stream, (), (where, cause))
        if (where.x_m, where.y_m) != sensor_xy_m and not stream.started:
            return Routed(True, stream, (), (where, ""))          # the first sample: its sensor's filter
        return Routed(True, stream)

    def _slot(self, name: str) -> tuple[str, ...]:
        """Give the sensor ``name`` a slot among the forecast's regressors if it takes them: ``(name,)``, else ()."""
        if name not in self.slots and self.takes_sensors:
            self.slots.append(name)
            return (name,)
        return ()

    def aux_at(self, times_ns) -> np.ndarray | None:
        """Return the other sensors' elevations at the reference's grid times (n, n_slots), None if there are none."""
        if not self.slots or not len(times_ns):
            return None
        return self.sensors.aux_at(self.slots, times_ns)

    def aux_state(self) -> tuple:
        """Return what the other sensors' elevations at any time depend on: per slot its sensor and samples taken."""
        return self.sensors.aux_state(self.slots)
