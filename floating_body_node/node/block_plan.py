"""
A block of samples planned, and its numerics done together: the route of :meth:`.pipeline.VesselPipeline.on_samples`.

A replay gives the pipeline many samples at once.  Those between two events
that change the vessel (a restart, a new reference sensor, an estimate of the
model taken) form a block: :class:`BlockPlan` keeps what each of its samples
is (:class:`Planned`: it closes grid steps; :class:`Between`: it closes none;
:class:`Measured`: a measured motion; None: refused) with the reference's
elevations of its steps (and the other sensors' there), and
:meth:`BlockPlan.run` does the block's numerics at once: the steps
(:meth:`..core.predictor.Predictor.advance`), the nowcasts, the motion filter
in the order the samples came (:mod:`.motion_correction`) and the predictions
due.  The pipeline then gives each sample's messages in turn, as the
one-sample route (:meth:`.pipeline.VesselPipeline.on_sample`) would have, to
round-off.

Arrays are indexed (step, output), the outputs in :mod:`..core.model` order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..core.elevation_stream import StreamUpdate
from ..core.motion_filter import MotionMeasurement
from ..core.predictor import Predictor
from .model_estimates import EstimateSchedule
from .motion_correction import MotionCorrector

__all__ = ["Planned", "Between", "Measured", "BlockResult", "BlockPlan"]


@dataclass
class Planned:
    """
    An accepted sample of a block: its (last) grid time, the index of that step, what is known ahead, its stamp.

    Its own stamp ``sample_ns`` is at or after ``t_ns``, before the next grid point.
    """

    t_ns: int
    step: int
    forecast: np.ndarray | None
    predict: bool = False
    sample_ns: int | None = None
    scene: bool = False


@dataclass
class Between:
    """An accepted sample of a block that closes no grid point (its stamp falls before the next one)."""

    sample_ns: int


@dataclass
class Measured:
    """A measured motion of a block, where it came among the samples."""

    measurement: MotionMeasurement


@dataclass(frozen=True)
class BlockResult:
    """
    The numerics of a block.

    ``confirmed`` (n_steps, n_outputs): the confirmed outputs of each step; ``points``: the predictor's
    state at each planned sample's step; ``now`` (n_planned, n_outputs): their nowcasts (None: no planned
    sample); ``predictions``: planned index -> the prediction made there; ``woke``: the motion filter
    woke in the block.
    """

    confirmed: np.ndarray
    points: list
    now: np.ndarray | None
    predictions: dict[int, Any]
    woke: bool


class BlockPlan:
    """The samples of one block, planned: each one's entry, the elevations of its steps, the statuses asked."""

    def __init__(self) -> None:
        self.etas: list[float] = []
        self.auxs: list[np.ndarray | None] = []
        self.entries: list[Planned | Between | Measured | None] = []
        self.inputs: dict[int, tuple] = {}          # entry index -> the input's status after that sample

    def __bool__(self) -> bool:
        """Whether the block has a sample (or a measurement)."""
        return bool(self.entries)

    @property
    def steps(self) -> int:
        """The grid steps of the block so far."""
        return len(self.etas)

    def planned(self, update: StreamUpdate, aux: np.ndarray | None, forecast: np.ndarray | None, predict: bool,
                scene: bool) -> Planned:
        """
        Plan the steps an accepted sample closes (``update``); return its entry (to :meth:`append`).

        ``aux`` (n_steps, n_slots): the other sensors' elevations at those grid times (None: none);
        ``forecast``: the forecast after its last step; ``predict``, ``scene``: due there.
        """
        self.etas.extend(update.elevations)
        self.auxs.extend(aux if aux is not None else [None] * len(update.times_ns))
        return Planned(update.times_ns[-1], len(self.etas) - 1, forecast, predict, update.sample_ns, scene)

    def append(self, entry: Planned | Between | Measured | None, status: tuple | None = None) -> None:
        """Add a sample's (or a measurement's) entry; ``status``: the input's status after it, if asked."""
        if status is not None:
            self.inputs[len(self.entries)] = status
        self.entries.append(entry)

    def run(self, predictor: Predictor, correction: MotionCorrector, estimates: EstimateSchedule, n_slots: int,
            n_outputs: int, dt_ns: int, trajectories: Callable[[int], bool] | None) -> BlockResult:
        """
        Run the numerics of the block: the steps, the nowcasts, the motion filter, the predictions due.

        ``n_slots``: the predictor's sensor slots (the other sensors' rows are padded to it with NaN);
        ``n_outputs``: the outputs; ``dt_ns``: the step; ``trajectories(stamp_ns)`` False: a prediction's
        lift window only (None: all trajectories).
        """
        live = [e for e in self.entries if isinstance(e, Planned)]
        pred = predictor
        etas = self.etas
        aux = None
        if etas and n_slots:
            width = n_slots
            aux = np.array([np.full(width, np.nan) if row is None else np.pad(row, (0, width - len(row)),
                                                                              constant_values=np.nan)
                            for row in self.auxs])
        count0 = pred.history.count
        confirmed, points = (pred.advance(np.asarray(etas, dtype=float), [e.step for e in live], aux) if etas
                             else (np.zeros((0, n_outputs)), []))
        estimates.keep_elevations(count0, etas)
        forecasts = [e.forecast for e in live]
        plain = all(f is None for f in forecasts)
        now, _ = pred.nowcasts(points, None if plain else forecasts) if live else (None, None)
        due = [j for j, e in enumerate(live) if e.predict]
        order = [e.measurement if isinstance(e, Measured) else e.t_ns for e in self.entries
                 if isinstance(e, (Planned, Measured))]
        woke = correction.filter_block(order, points, now, set(due), dt_ns, pred)
        predictions = {}
        if due:
            flags = [True if trajectories is None else bool(trajectories(live[j].t_ns)) for j in due]
            made = pred.predictions([points[j] for j in due], None if plain else [forecasts[j] for j in due],
                                    trajectories=flags)
            predictions = dict(zip(due, made))
        return BlockResult(confirmed, points, now, predictions, woke)
