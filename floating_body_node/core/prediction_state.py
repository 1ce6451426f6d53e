"""
What the predictor hands out and takes back: a prediction, the AR fit's products, the state at a step.

:class:`StatePoint` is the predictor standing at one step (:meth:`.predictor.Predictor.advance`);
:class:`PredictionInput` the few arrays a prediction from it needs elsewhere (the prediction
process); :class:`Prediction` the outputs over the horizon.  Arrays are (horizon point, output);
outputs as :mod:`.model`; times in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .forecast import ArFit
from .lift import LiftWindow
from .motion_filter import MotionCorrection

__all__ = ["Prediction", "ArProducts", "StatePoint", "PredictionInput", "PreparedMatrices", "NextNowcast"]


@dataclass(frozen=True)
class Prediction:
    """
    Predicted outputs: ``mean`` and ``std`` (n_points, n_outputs) at ``time_offsets`` [s] from now.

    A prediction asked for its lift window only (``trajectories=False`` in
    :meth:`Predictor.predictions`) has ``mean`` and ``std`` None.
    """

    time_offsets: np.ndarray
    mean: np.ndarray | None
    std: np.ndarray | None
    output_names: tuple[str, ...]
    lift_window: LiftWindow | None


@dataclass(frozen=True)
class ArProducts:
    """What one AR fit gives the predictor; replaced, never changed, at each refit (snapshots share it)."""

    fit: ArFit
    weights: np.ndarray          # (m_total, p): the coarse state -> the fine samples ahead
    g_ar: np.ndarray             # (ny, p): the coarse state -> the nowcast
    g_mean: np.ndarray           # (ny,): the fitted mean -> the nowcast
    std_table: np.ndarray        # (m_total, ny): std of each output m steps after the confirmed state
    std_cache: dict = field(default_factory=dict, compare=False, repr=False)
    fallback_fit: object = None    # the fit's most cautious candidate, for a state not trusted
    fallback_cache: dict = field(default_factory=dict, compare=False, repr=False)   # its products, once made
    #: per sensor the fit forecasts (``fit.aux``), (m_total - 1, p): the state -> its fine samples ahead
    aux_weights: tuple = field(default=(), compare=False, repr=False)
    columns_cache: dict = field(default_factory=dict, compare=False, repr=False)

    def columns(self, outputs: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Return ``g_ar`` transposed (p, n_o) and ``g_mean`` of the outputs ``outputs`` (None: all), made once."""
        key = None if outputs is None else np.asarray(outputs, dtype=np.intp).tobytes()
        if key not in self.columns_cache:
            rows = slice(None) if outputs is None else outputs
            self.columns_cache[key] = (np.ascontiguousarray(self.g_ar[rows].T), self.g_mean[rows])
        return self.columns_cache[key]


@dataclass(frozen=True)
class StatePoint:
    """
    The predictor at one step: samples so far, confirmed state ``xi_c`` and the AR model then.

    :meth:`Predictor.advance` returns them at the steps asked for; a nowcast or a
    prediction of a point is that of the predictor when it stood there (the
    history it needs is kept until the next :meth:`Predictor.advance`).
    """

    count: int
    xi: np.ndarray
    ar: ArProducts | None
    refits: int = 0              # AR refits so far
    motion: MotionCorrection | None = None   # the measured motions' correction then (:mod:`.motion_filter`)


@dataclass(frozen=True)
class PredictionInput:
    """
    What a prediction from one point needs besides the predictor's matrices: a few arrays, 15-72 kB.

    :meth:`Predictor.prediction_input` takes it; :meth:`Predictor.standing_at`
    of a predictor with the same matrices (in another process, say) predicts
    from it as the predictor it was taken from would.  ``window`` holds the
    last samples (oldest first) that the excitation and the AR state reach
    back to; ``fit`` is the AR model then.  ``products`` are that fit's
    products where they are at hand; a pickled input leaves them out (they
    are MB, and a few ms to remake from the fit).
    """

    count: int                   # samples so far
    xi: np.ndarray               # (nx,) the confirmed state xi_c
    window: np.ndarray           # (n_window,) the latest samples [m], oldest first
    fit: ArFit | None
    refits: int = 0
    products: ArProducts | None = field(default=None, compare=False, repr=False)
    aux_window: np.ndarray | None = None    # (n_sensors, n_window) the other sensors' at the same steps [m]
    motion: MotionCorrection | None = None  # the measured motions' correction (:mod:`.motion_filter`)

    def __reduce__(self):
        return PredictionInput, (self.count, self.xi, self.window, self.fit, self.refits, None, self.aux_window,
                                 self.motion)


@dataclass(frozen=True)
class PreparedMatrices:
    """
    A changed system's predictor matrices and the fit's products under them, made off the sample thread.

    Made by :meth:`.predictor.Predictor.prepare`, taken by :meth:`.predictor.Predictor.rebuild`;
    ``products`` are of ``fit`` (None: there was none to make them of).
    """

    ops: Any                     # .prediction_operators.PredictorOperators
    fit: Any
    products: ArProducts | None


@dataclass(frozen=True)
class NextNowcast:
    """
    The nowcast after the next step, summed before its samples come (:meth:`.predictor.Predictor.next_nowcast`).

    With the reference's new sample ``z`` [m] and the other sensors' ``aux`` [m] (by slot, NaN: not
    known) it is ``[1, z, aux] @ terms``, ``terms`` = ``[a; b; per_slot]`` (2 + n_slots, n_o): one
    vector-matrix product when the sample comes.  ``per_slot`` (n_slots, n_o), None without other
    sensors, holds each sensor's newest lag in the forecast's state (of the sensors ``ar_slots`` it
    reads: each of their samples must be known, else the step takes the forecast's fallback, not
    summed here) and its loads' newest row (a sample not known counts as zero there, as in the
    loads' sums).
    """

    terms: np.ndarray
    ar_slots: tuple[int, ...] = ()

    @property
    def a(self) -> np.ndarray:
        """The nowcast with the step's new samples all zero (n_o,)."""
        return self.terms[0]

    @property
    def b(self) -> np.ndarray:
        """The nowcast per metre of the reference's new sample (n_o,)."""
        return self.terms[1]

    @property
    def per_slot(self) -> np.ndarray | None:
        """The nowcast per metre of each other sensor's new sample (n_slots, n_o), None without them."""
        return self.terms[2:] if len(self.terms) > 2 else None

    def at(self, z: float, aux=None) -> np.ndarray | None:
        """
        Return the nowcast (n_o,) given the step's samples: ``z`` the reference's, ``aux`` the others' by slot.

        None if a sensor the forecast reads has no new sample (the step then takes the forecast's fallback,
        :meth:`.predictor.Predictor.push`).
        """
        n_slots = len(self.terms) - 2
        if not n_slots:
            return self.a + self.b * z
        given = [] if aux is None else [float(v) for v in aux][:n_slots]
        given += [math.nan] * (n_slots - len(given))
        if any(not math.isfinite(given[slot]) for slot in self.ar_slots):
            return None
        known = [v if math.isfinite(v) else 0.0 for v in given]      # the loads' sample not known: zero
        # (a matrix-vector product: the fewest numpy calls in a cold cache)
        return np.array([1.0, float(z), *known]) @ self.terms
