"""
The next sample's nowcast summed ahead, so that the node sends a sample's motions before the step is taken.

After a sample's messages are out, the node sums what the next step's nowcast
needs of the past (:meth:`..core.predictor.Predictor.next_nowcast`): the
nowcast is then ``a + b z`` in that step's elevation ``z``, one product when
the sample comes.  Only the outputs of the topics wanted then are summed (most
samples: the motions, :attr:`.output_messages.OutputMessages.topic_outputs`);
the sum is used if nothing changed meanwhile (a parameter, a forecast, a gap, a
measured motion that woke the filter: the pipeline then clears it), else the
step is taken first, as in the replay's route.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..core.prediction_state import NextNowcast
from ..core.predictor import Predictor
from .output_messages import OutputMessages
from .sensor_routing import SensorRouting

__all__ = ["Ahead", "NowcastAhead"]


@dataclass
class Ahead:
    """
    The next sample's nowcast summed ahead (prepare_next): ``nowcast.at(z, aux)`` at ``t_ns``.

    It is for the topics ``topics`` (None: all), whose outputs are ``outputs`` (None: all), if the
    predictor is then still ``predictor`` after ``count`` samples.
    """

    predictor: Predictor
    count: int
    t_ns: int
    topics: tuple[str, ...] | None
    outputs: np.ndarray | None
    nowcast: NextNowcast
    now: np.ndarray | None = None        # the nowcast, once the sample came (:meth:`NowcastAhead.take`)
    #: the other sensors' samples as they were (:meth:`.sensor_routing.SensorRouting.aux_state`) when
    #: ``with_sensors``, the nowcast less ``b z``, was summed with their elevations at ``t_ns``
    #: (None: a sensor the forecast reads had none)
    sensors_state: tuple | None = None
    with_sensors: np.ndarray | None = None


class NowcastAhead:
    """The sum made for the next sample, if any (:class:`Ahead`), for the topics of ``messages``."""

    def __init__(self, messages: OutputMessages) -> None:
        self._messages = messages
        self.pending: Ahead | None = None
        self._outputs: dict[tuple[str, ...], np.ndarray] = {}      # the outputs of a set of topics

    def clear(self) -> None:
        """Drop the sum (the model, the state or the outputs it needs changed)."""
        self.pending = None

    def prepare(self, predictor: Predictor, t_next: int, wanted: Callable[[str, int], bool] | None,
                every_output: bool, scene_due: bool) -> None:
        """
        Sum ahead the nowcast of the next step, at ``t_next``.

        ``wanted(topic, stamp_ns)`` (None: every topic): the sum is of the outputs of the topics wanted
        then (and of the scene's, if ``scene_due`` and wanted); ``every_output``: of all outputs (the motion
        filter reads them all).
        """
        held = self.pending
        if held is not None and held.predictor is predictor and held.count == predictor.history.count \
                and held.t_ns == t_next:
            return          # an other sensor's sample came since: nothing the sum read changed
        self.pending = None
        topics = outputs = None
        if wanted is not None and not every_output:
            topics = tuple(t for t in self._messages.now_topics if wanted(t, t_next))
            if scene_due and wanted("scene", t_next):
                topics += ("scene",)
            outputs = self._outputs.get(topics)
            if outputs is None:
                outputs = self._outputs[topics] = np.unique(np.concatenate(
                    [self._messages.topic_outputs[t] for t in topics] + [np.zeros(0, int)]))
        ahead = predictor.next_nowcast(outputs)
        if ahead is not None:
            self.pending = Ahead(predictor, predictor.history.count, t_next, topics, outputs, ahead)

    def fix_sensors(self, routing: SensorRouting) -> None:
        """
        Add the other sensors' elevations at the next step to the sum, as their samples are now.

        Those samples usually come before the reference's (they are read ``wave_sensor_delay``
        behind it), so the sample's nowcast is then ``a + b z`` as without them; :meth:`take` uses
        it while no sensor has taken a sample since, else sums them again.
        """
        if self.pending is not None:
            _with_sensors(self.pending, routing)

    def take(self, predictor: Predictor, t_ns: int, elevations: Sequence[float], forecast: bool,
             routing: SensorRouting) -> Ahead | None:
        """
        Return the sum for a sample that closes the steps of ``elevations`` up to ``t_ns``, if it holds; clear it.

        It holds if made by ``predictor`` at its count now, for that one step, with no forecast
        (``forecast``: one is kept), and the step's samples of the sensors the forecast reads are known
        (``routing``: the other sensors').  Its :attr:`Ahead.now` is then the nowcast.
        """
        ahead, self.pending = self.pending, None
        if not (ahead is not None and ahead.predictor is predictor and ahead.count == predictor.history.count
                and ahead.t_ns == t_ns and len(elevations) == 1 and not forecast):
            return None
        z = elevations[0]
        if ahead.nowcast.per_slot is None:
            ahead.now = ahead.nowcast.at(z)
        else:
            _with_sensors(ahead, routing)
            ahead.now = None if ahead.with_sensors is None else ahead.with_sensors + ahead.nowcast.b * z
        return ahead if ahead.now is not None else None


def _with_sensors(ahead: Ahead, routing: SensorRouting) -> None:
    """Sum the other sensors' elevations at ``ahead.t_ns`` into ``ahead.with_sensors``, unless done as they are."""
    if ahead.nowcast.per_slot is None:
        return
    state = routing.aux_state()
    if ahead.sensors_state != state:
        aux = routing.aux_at((ahead.t_ns,))
        ahead.with_sensors = ahead.nowcast.at(0.0, None if aux is None else aux[0])
        ahead.sensors_state = state
