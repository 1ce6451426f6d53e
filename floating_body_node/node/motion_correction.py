"""
The measured motions' correction of the outputs, step by step, in the order the samples and measurements came.

The motion filter (:class:`..core.motion_filter.MotionFilter`, fed by
:mod:`.motion_inputs`) follows the simulator's steps: each step's open-loop
outputs (a row in :mod:`..core.model` order) go in and the corrected ones come
out, and a measured motion is taken at the step of its stamp.
:class:`MotionCorrector` keeps the latest step (its count, grid time [ns] and
open-loop outputs) for both, in the pipeline's two routes: one step at a time
(:meth:`MotionCorrector.filtered`, the node) or the steps and measurements of
a block in their order (:meth:`MotionCorrector.filter_block`, the replay).  A
fit of the model is started at the latest step when one is due
(:mod:`.model_estimates`).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from ..core.motion_filter import MotionMeasurement
from ..core.predictor import Predictor
from .model_estimates import EstimateSchedule
from .motion_inputs import MotionInputs

__all__ = ["MotionCorrector"]


class MotionCorrector:
    """
    The motion filter along the steps: the latest step, its open-loop outputs, the measurements taken there.

    Parameters
    ----------
    motions
        The pipeline's motion inputs (their filter).
    estimates
        When the model is estimated (started here, at the latest step).

    """

    def __init__(self, motions: MotionInputs, estimates: EstimateSchedule) -> None:
        self.motions = motions
        self.estimates = estimates
        self.latest_step: tuple[int, int] | None = None     # (count, grid time [ns]) of the latest step
        self.last_open: np.ndarray | None = None            # its open-loop outputs (before the motion filter)

    def filtered(self, count: int, t_ns: int, open_now: np.ndarray) -> np.ndarray:
        """Return the outputs of step ``count`` at ``t_ns`` corrected by the motion filter (open loop in)."""
        self.latest_step = (count, t_ns)
        self.last_open = np.array(open_now, dtype=float)
        filt = self.motions.filter
        if not filt.active:
            filt.step_to(count, self.last_open)
            out = open_now
        else:
            out = open_now + filt.step_to(count, self.last_open)
        return out

    def measure(self, measurement: MotionMeasurement, dt_ns: int) -> bool:
        """Give a measured motion to the filter at the step of its stamp (``dt_ns``: the step); True if it woke it."""
        filt = self.motions.filter
        was_active = filt.active
        self.motions.measure(measurement, self.latest_step, dt_ns, self.last_open)
        return filt.active and not was_active

    def start_estimate(self, background: bool) -> None:
        """Start the fit of the model's uncertain parameters if due at the latest step (:mod:`.model_estimates`)."""
        self.estimates.start(None if self.latest_step is None else self.latest_step[0], background)

    def correct(self, predictor: Predictor) -> None:
        """Give the predictor's latest step the motion filter's correction (before a prediction from it)."""
        if self.motions.filter.active:
            predictor.correct(self.motions.filter.correction())

    def filter_block(self, order: Sequence, points: list, now: np.ndarray | None, due: set, dt_ns: int,
                     predictor: Predictor) -> bool:
        """
        Run the motion filter over a block in the order its steps and measurements came; True if it woke.

        ``order``: the block's steps (each its grid time [ns]) and measured motions
        (:class:`..core.motion_filter.MotionMeasurement`), in order.  The nowcasts ``now`` (a row per step:
        open loop in, corrected out) and the points (:class:`..core.predictor.StatePoint`) of the
        predictions due (``due``: their step indices) and of the latest step take the filter's correction;
        so does the predictor's latest step (:meth:`correct`).
        """
        steps = [t_ns for t_ns in order if not isinstance(t_ns, MotionMeasurement)]
        measured = len(steps) < len(order)
        if not steps and not measured:
            return False
        filt = self.motions.filter
        fitting = self.motions.estimating and self.motions.identification.next_fit is not None
        if not filt.active and not fitting and not measured:
            self.latest_step = (points[-1].count, steps[-1])
            self.last_open = now[-1].copy()
            filt.step_to(points[-1].count, now[-1])
            return False
        woke = False
        j = 0
        with threadpool_limits(limits=1, user_api="blas"):    # small products, beside a fit's thread
            for entry in order:
                if isinstance(entry, MotionMeasurement):
                    woke = self.measure(entry, dt_ns) or woke
                else:
                    now[j] = self.filtered(points[j].count, entry, now[j])
                    self.start_estimate(background=False)
                    if filt.active and (j in due or j == len(steps) - 1):
                        points[j] = dataclasses.replace(points[j], motion=filt.correction())
                    j += 1
        self.correct(predictor)
        return woke

    def clear(self) -> None:
        """Forget the latest step (the vessel restarted from rest)."""
        self.latest_step = None
        self.last_open = None
