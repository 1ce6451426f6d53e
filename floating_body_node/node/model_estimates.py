"""
When the model is estimated from the measured motions: a fit started at one step, taken at a later one.

A fit of the model's uncertain parameters (:mod:`..core.model_identification`:
roll damping and restoring, the wave loads) is started at the latest step
``n`` once due, on the samples up to ``n``, and taken after the step
``n + ESTIMATE_TAKE_S / dt``; the model runs with it from the next step on if
it is worth applying (:meth:`.motion_inputs.MotionInputs.worth_applying`).  The
steps say when, not the clock: the node (the fit in a thread) and the replay
(at once) change the model at the same step, whatever the thread's speed.
"""

from __future__ import annotations

from typing import Sequence

from ..core.model_identification import VesselEstimate
from .motion_inputs import MotionInputs

__all__ = ["ESTIMATE_TAKE_S", "EstimateSchedule"]

#: An estimate of the model from the measured motions is fitted in a thread and taken this long after [s].
ESTIMATE_TAKE_S = 10.0


class EstimateSchedule:
    """
    The fit of the model running, if any, and the step it is taken after.

    Parameters
    ----------
    motions
        The pipeline's motion inputs (their :attr:`~.motion_inputs.MotionInputs.identification`, which is
        renewed when the model given changes: a fit of the one before is then dropped).
    time_step
        The simulator's time step [s].

    """

    def __init__(self, motions: MotionInputs, time_step: float) -> None:
        self._motions = motions
        self._job = None        # a fit of the model running: (job, the step it is taken after, its owner)
        self.take_steps = max(1, int(round(ESTIMATE_TAKE_S / time_step)))

    def start(self, count: int | None, background: bool) -> None:
        """
        Start the fit if one is due at the latest step ``count`` (None: no step yet), its elevation kept.

        ``background``: in a thread (the live route; the node's BLAS runs on one thread:
        :func:`.prediction_process.one_blas_thread`), else at once (the block route, within its one-thread
        section): the same numbers either way, and a replay does not depend on when a thread ran.
        """
        motions = self._motions
        ident = motions.identification
        if not motions.estimating or self._job is not None or count is None:
            return
        if ident.due(count):
            self._job = (ident.start_fit(count, background), count + self.take_steps, ident)

    def change_step(self) -> int | None:
        """Return the step after which the model may next change (an estimate taken), None if none is coming."""
        if self._job is not None:
            return self._job[1]
        next_fit = self._motions.identification.next_fit
        return None if next_fit is None or not self._motions.estimating else next_fit + self.take_steps

    def keep_elevations(self, count0: int, etas: Sequence[float]) -> None:
        """Give the model's estimates the elevations of the steps after ``count0``."""
        if self._motions.estimating:
            add = self._motions.identification.add_elevation
            for i, z in enumerate(etas):
                add(count0 + 1 + i, z)

    def take(self, count: int) -> VesselEstimate | None:
        """
        Take the fit if it is due after the step ``count``: its estimate if worth applying, else None.

        A fit of an identification renewed meanwhile (a new heading, damping, crane) is dropped.
        """
        job = self._job
        if job is None or count < job[1]:
            return None
        self._job = None
        fit_job, _, ident = job
        if ident is not self._motions.identification:
            return None                          # started anew meanwhile (a new heading, damping, crane)
        estimate = ident.take(fit_job)
        if estimate is None or not self._motions.worth_applying(estimate):
            return None
        return estimate

    def clear(self) -> None:
        """Drop the fit running, if any (the vessel restarted from rest)."""
        self._job = None
