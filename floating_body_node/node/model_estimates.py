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

from typing import Any, Callable, Sequence

from ..core.background import Background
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
    prepare
        ``prepare(estimate, base)`` makes the matrices of the model with an estimate on ``base`` (a
        snapshot of the model when the fit started): run after a fit in the background, in a thread,
        so that taking the estimate costs the sample callback microseconds.
    snapshot
        Returns that snapshot (called when the fit starts).

    """

    def __init__(self, motions: MotionInputs, time_step: float,
                 prepare: Callable[[VesselEstimate, Any], Any] | None = None,
                 snapshot: Callable[[], Any] | None = None) -> None:
        self._motions = motions
        self._prepare = prepare
        self._snapshot = snapshot
        self._job = None    # a fit running: (its job, the step it is taken after, its owner, the model's matrices)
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
            fit = ident.start_fit(count, background)
            matrices = None
            if self._prepare is not None and background:
                # (at once, the taker makes them: where it does, within the block route's one-thread section)
                base, prepare = self._snapshot(), self._prepare

                def after_fit():
                    estimate, _ = fit.result()
                    return None if estimate is None else prepare(estimate, base)

                matrices = Background(after_fit, True, "model-estimate-matrices")
            self._job = (fit, count + self.take_steps, ident, matrices)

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

    def take(self, count: int) -> tuple[VesselEstimate, Any] | None:
        """
        Take the fit if it is due after the step ``count``: (its estimate, the matrices made or None).

        None if it is not due or not worth applying; a fit of an identification renewed meanwhile (a
        new heading, damping, crane) is dropped.  Matrices whose making failed are None (made again
        by the taker).
        """
        job = self._job
        if job is None or count < job[1]:
            return None
        self._job = None
        fit_job, _, ident, matrices = job
        if ident is not self._motions.identification:
            return None                          # started anew meanwhile (a new heading, damping, crane)
        estimate = ident.take(fit_job)
        if estimate is None or not self._motions.worth_applying(estimate):
            return None
        try:
            prepared = None if matrices is None else matrices.result()
        except Exception:  # noqa: BLE001 - made again, where a failure says why, by the taker
            prepared = None
        return estimate, prepared

    def clear(self) -> None:
        """Drop the fit running, if any (the vessel restarted from rest)."""
        self._job = None
