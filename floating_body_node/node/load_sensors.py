"""
The other wave sensors the loads are estimated from in a short-crested sea, renewed as sensors come, go or move.

With ``wave_spreading`` > 0 the vessel's loads are estimated from every sensor
jointly (:mod:`..core.sensor_loads`): the reference's filter and one per other
sensor, made for their positions.  When the set of other sensors changes (one
is heard for the first time, moves, falls silent or comes back, or the reference
changes) the filters are
made anew in a worker thread (2-3 s on this machine) from a copy of the
model, and taken :data:`LOADS_TAKE_S` of input later, at the first sample
after that step, by the node and by a replay alike (a replay makes them at
once and splits its block there), so that both give the same numbers.
"""

from __future__ import annotations

from typing import Callable

from ..core.background import Background
from ..core.errors import FloatingBodyError
from ..core.predictor import Predictor
from ..core.simulator import Simulator
from ..core.wave_sensors import WaveSensorSet

__all__ = ["LOADS_TAKE_S", "LoadSensorSchedule", "drive_of", "follow_drive"]

#: Input time from a change of the sensors to the loads made for them [s].
LOADS_TAKE_S = 5.0


class LoadSensorSchedule:
    """The load filters of the sensors heard: made for a new set of sensors, taken at a set step."""

    def __init__(self, dt: float, say: Callable[[str, str], None] | None = None) -> None:
        self.take_steps = max(1, int(round(LOADS_TAKE_S / dt)))
        self._job: tuple[int, Background, tuple] | None = None     # (take at count, the making, the sensors)
        self.renewals = 0
        self.say = say                  # (level, text): a set of sensors whose loads cannot be taken
        self.refused: tuple | None = None         # that set (not made again while it is the one wanted)

    @staticmethod
    def wanted(sensors: WaveSensorSet, slots, t_ns: int) -> tuple[tuple[str, float, float], ...]:
        """
        Return the other sensors with a slot, heard lately, where they now are: ``(name, x_m, y_m)`` each.

        A sensor silent (or refused) for longer than its delay and a bridged gap before ``t_ns`` (as
        /diagnostics says ``silent``) is left out, so that the loads are made without it.
        """
        out = []
        for name in slots:
            aux = sensors.aux.get(name)
            if name != sensors.reference and aux is not None and not sensors.is_silent(aux, t_ns):
                out.append((name, aux.position.x_m, aux.position.y_m))
        return tuple(out)

    def check(self, sim: Simulator, predictor: Predictor, sensors: WaveSensorSet, slots, background: bool,
              count: int, t_ns: int) -> None:
        """After a sample at ``t_ns`` routed (``count`` steps, the block's too): make the sensors' filters."""
        if sim.spreading_s <= 0:
            return
        wanted = self.wanted(sensors, slots, t_ns)
        current = self._job[2] if self._job is not None else sim.load_sensors
        if wanted == current or wanted == self.refused:
            return
        base = sim.snapshot()

        def make():
            new = base.prepared(load_sensors=wanted)
            return new, predictor.prepare(new)

        self._job = (count + self.take_steps, Background(make, background, "sensor-loads"), wanted)

    def change_step(self) -> int | None:
        """Return the sample count from which the filters being made are taken (None: none are)."""
        return None if self._job is None else self._job[0]

    def take_due(self, sim: Simulator, predictor: Predictor, count: int) -> bool:
        """Take the filters made if ``count`` samples reach their step (made again here if the model changed)."""
        if self._job is None or count < self._job[0]:
            return False
        _, job, wanted = self._job
        self._job = None
        try:
            new, matrices = job.result()
            if not sim.is_current(new):
                new, matrices = sim.prepared(load_sensors=wanted), None
        except FloatingBodyError as exc:     # filters that cannot be made for these sensors: the loads stay
            self.refused = wanted
            if self.say is not None:
                self.say("error", f"the loads from the sensors {' '.join(n for n, _, _ in wanted) or '(none)'} "
                                  f"are not taken: {exc}")
            return False
        sim.adopt(new)
        predictor.rebuild(matrices)
        self.renewals += 1
        return True


def drive_of(sim: Simulator, predictor: Predictor) -> tuple:
    """Return what a prediction made elsewhere needs of the sensors: (reference position, load sensors, slots)."""
    return sim.sensor_xy_m, sim.load_sensors, tuple(predictor.aux_names)


def follow_drive(sim: Simulator, predictor: Predictor, drive: tuple | None) -> None:
    """
    Drive ``sim`` from the sensors ``drive`` (:func:`drive_of` of the node a request came from), if it is not.

    The prediction process does so before a request's prediction: the reference's filter for its
    position, the other sensors' slots and their loads (a second or so, once per change).
    """
    if drive is None:
        return
    xy, load_sensors, names = drive
    for name in names:
        predictor.add_sensor(name)
    if (tuple(xy), tuple(load_sensors)) != (sim.sensor_xy_m, sim.load_sensors):
        sim.adopt(sim.prepared(sensor_xy_m=tuple(xy), load_sensors=load_sensors))
        predictor.rebuild()
