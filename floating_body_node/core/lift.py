"""
Lift limits of the crane's payload: the probability that every limit holds, and the lift window ahead.

A lift is safe while the wire's angle from the vertical about each earth axis
(``wire_angle_x``, ``wire_angle_y`` [rad]) and the dynamic tension
(``wire_tension - m g`` [N]) stay within their limits.  From a prediction's
mean and std of those three outputs (:mod:`.predictor`), taken as Gaussian and
independent: the probability that all hold at each point, and the *lift
window*, the first run of ``min_duration`` in which they hold with the
required confidence, as long as it lasts.  Outputs as :mod:`.model`; SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from .simulator import Simulator

__all__ = ["LiftThresholds", "LiftWindow", "LIFT_OUTPUTS", "lift_probability", "lift_windows", "lift_rows"]

#: The outputs the limits apply to, in the order of :func:`lift_probability`'s last axis.
LIFT_OUTPUTS = ("wire_angle_x", "wire_angle_y", "wire_tension")


@dataclass(frozen=True)
class LiftThresholds:
    """Limits of a safe lift: wire angle [rad] from the vertical (each axis) and dynamic tension [N]."""

    wire_angle: float = np.radians(1.0)
    dynamic_tension: float = 0.05 * 9.81 * 400000.0
    min_duration: float = 5.0
    confidence: float = 0.9


@dataclass(frozen=True)
class LiftWindow:
    """The next interval in which every limit holds with at least the required confidence."""

    found: bool
    start: float          # [s] from now (nan if not found)
    end: float            # [s] from now; the horizon end if the window is still open there
    confidence: float     # the least probability over the window that all limits hold
    open_ended: bool      # the window reaches the end of the horizon


def lift_probability(mean: np.ndarray, std: np.ndarray, lift: LiftThresholds, static_tension: float) -> np.ndarray:
    """
    Return the probability that every lift limit holds, from the predicted wire angles and tension.

    ``mean`` and ``std`` are (..., 3): ``wire_angle_x``, ``wire_angle_y`` [rad] and ``wire_tension`` [N],
    each taken as Gaussian and independent; ``static_tension`` is ``m g`` [N].  Gives (...): the
    product over the three of the probability of lying within its limit (a NaN std gives NaN).
    """
    centre = np.array([0.0, 0.0, static_tension])
    limit = np.array([lift.wire_angle, lift.wire_angle, lift.dynamic_tension])
    mu, sd = mean - centre, np.maximum(std, 1e-12 * np.maximum(limit, 1e-300))
    each = np.clip(ndtr((limit - mu) / sd) - ndtr((-limit - mu) / sd), 0.0, 1.0)
    return each[..., 0] * each[..., 1] * each[..., 2]


def lift_windows(offsets: np.ndarray, probability: np.ndarray, lift: LiftThresholds,
                 dt: float | None = None) -> list[LiftWindow]:
    """
    Return the lift window of each prediction from the probability that every limit holds at its points.

    ``probability`` (n_predictions, n_points) at ``offsets`` [s] (:func:`lift_probability`).  A window
    is the first run of ``lift.min_duration`` in which all limits hold with ``lift.confidence``, as long
    as it lasts.  ``dt``: the points' spacing when there is one point only.
    """
    good = np.asarray(probability) >= lift.confidence
    n = good.shape[1]
    step = offsets[1] - offsets[0] if len(offsets) > 1 else (dt or np.inf)
    need = max(1, int(np.ceil(lift.min_duration / step)))
    # the first run of `need` good points: where the run length (points since the last bad one) reaches it
    idx = np.arange(n)
    run = idx - np.maximum.accumulate(np.where(good, -1, idx), axis=1)
    reached = run >= need
    found = reached.any(axis=1)
    start = np.argmax(reached, axis=1) - need + 1
    bad_after = ~good & (idx >= start[:, None])
    end = np.where(bad_after.any(axis=1), np.argmax(bad_after, axis=1) - 1, n - 1)
    inside = (idx >= start[:, None]) & (idx <= end[:, None])
    confidence = np.where(inside, probability, np.inf).min(axis=1)
    return [LiftWindow(True, float(offsets[start[i]]), float(offsets[end[i]]), float(confidence[i]),
                       bool(end[i] == n - 1)) if found[i] else LiftWindow(False, float("nan"), float("nan"),
                                                                          0.0, False)
            for i in range(len(good))]


def lift_rows(sim: Simulator) -> np.ndarray | None:
    """Rows of the wire angles and the tension among the outputs, in that order (None without a crane)."""
    names = sim.output_names
    if sim.crane is None or not all(n in names for n in LIFT_OUTPUTS):
        return None
    return np.array([names.index(n) for n in LIFT_OUTPUTS])
