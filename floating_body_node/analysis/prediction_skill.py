"""
Prediction skill and band coverage against the exact response (ROS-free, numpy only).

A prediction made at ``t_p`` gives, at ``time_from_start = h``, the mean
``m(t_p + h)`` and standard deviation ``s(t_p + h)`` of a quantity; the truth
``x`` is the exact (confirmed) response at its own stamps.  Per horizon ``h``,
over every prediction whose target time ``t_p + h`` is one of the truth's stamps (a bag
keeps the confirmed response at some steps only; between them it is not known):

- skill ``= 1 - RMSE / std(x)``, ``RMSE = sqrt(mean((m - x)^2))``, ``std`` of the
  same truth samples: 1 for a perfect prediction, 0 for predicting the mean
  (zero, for a motion about its rest position), negative for worse;
- coverage ``= fraction of |m - x| <= 2 s``: about 95 % for honest Gaussian
  bands.

Predictions whose ``std`` is not finite (the wave forecast is still warming up,
so no band exists) are left out of the coverage; the skill counts every
prediction with a finite mean.  :mod:`..tools.plot` passes only the predictions
made after the first band, so both describe the forecast once it runs.  Arrays are indexed (prediction,
point); times are integer nanoseconds, horizons seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Series", "PredictionSet", "HorizonSkill", "truth_at", "skill_by_horizon", "at_horizon",
           "prediction_errors"]

NS = 1_000_000_000


@dataclass
class Series:
    """A quantity at its own stamps: ``t_ns`` (n,) increasing, ``values`` (n,)."""

    t_ns: np.ndarray
    values: np.ndarray


@dataclass
class PredictionSet:
    """
    Predictions of one quantity: made at ``stamps_ns`` (n_pred,), points at ``offsets_s`` (n_pts,).

    ``mean`` and ``std`` are (n_pred, n_pts); ``std`` may be NaN (no band yet).
    """

    stamps_ns: np.ndarray
    offsets_s: np.ndarray
    mean: np.ndarray
    std: np.ndarray

    def index(self, horizon_s: float) -> int:
        """Return the point closest to ``horizon_s`` [s]."""
        return int(np.argmin(np.abs(self.offsets_s - horizon_s)))


@dataclass
class HorizonSkill:
    """Skill, coverage, RMSE and the number of pairs per horizon ``offsets_s`` (n_pts,)."""

    offsets_s: np.ndarray
    skill: np.ndarray
    coverage: np.ndarray
    rmse: np.ndarray
    truth_std: np.ndarray
    count: np.ndarray

    def at(self, horizon_s: float) -> tuple[float, float]:
        """(skill, coverage) at the horizon closest to ``horizon_s``."""
        k = int(np.argmin(np.abs(self.offsets_s - horizon_s)))
        return float(self.skill[k]), float(self.coverage[k])


#: A target this close to a stamp of the truth [ns] takes the truth there (the stamps are on one grid).
EXACT_NS = 1_000_000


def truth_at(truth: Series, t_ns: np.ndarray, exact: bool = False) -> np.ndarray:
    """
    Return the truth at ``t_ns``: NaN outside its span, and linear between its stamps unless ``exact``.

    With ``exact`` it is NaN between the stamps unless within :data:`EXACT_NS` of a stamp (a bag keeps the
    confirmed response at some steps only: a value between them is not known, and a line between them is
    not the response).
    """
    t = np.asarray(t_ns, dtype=np.int64)
    if len(truth.t_ns) == 0:
        return np.full(t.shape, np.nan)
    ref = truth.t_ns[0]
    x = (truth.t_ns - ref).astype(float)
    q = (t - ref).astype(float)
    if exact:
        after = np.clip(np.searchsorted(truth.t_ns, t), 0, len(truth.t_ns) - 1)
        before = np.maximum(after - 1, 0)
        nearest = np.where(np.abs(truth.t_ns[after] - t) <= np.abs(truth.t_ns[before] - t), after, before)
        out = truth.values[nearest].astype(float)
        out[np.abs(truth.t_ns[nearest] - t) > EXACT_NS] = np.nan
        return out
    out = np.interp(q, x, truth.values)
    out[(q < x[0]) | (q > x[-1])] = np.nan
    return out


def at_horizon(pred: PredictionSet, horizon_s: float) -> Series:
    """Return the predictions made ``horizon_s`` earlier, put at their target times: (mean, std) series."""
    k = pred.index(horizon_s)
    target = pred.stamps_ns + int(round(pred.offsets_s[k] * NS))
    return Series(target, pred.mean[:, k]), Series(target, pred.std[:, k])


def skill_by_horizon(pred: PredictionSet, truth: Series, t_min_ns: int | None = None,
                     t_max_ns: int | None = None) -> HorizonSkill:
    """
    Skill and ±2 sigma coverage per horizon, over predictions made in ``[t_min_ns, t_max_ns]``.

    Parameters
    ----------
    pred
        The predictions of the quantity.
    truth
        The exact response of the same quantity, in the same units.
    t_min_ns, t_max_ns
        Only predictions made in this interval (default: all).

    Returns
    -------
    HorizonSkill
        NaN where no pair exists (or the truth does not vary).

    """
    keep = np.all(np.isfinite(pred.mean), axis=1)
    if t_min_ns is not None:
        keep &= pred.stamps_ns >= t_min_ns
    if t_max_ns is not None:
        keep &= pred.stamps_ns <= t_max_ns
    stamps, mean, std = pred.stamps_ns[keep], pred.mean[keep], pred.std[keep]
    n_pts = len(pred.offsets_s)
    skill, coverage, rmse, tstd = (np.full(n_pts, np.nan) for _ in range(4))
    count = np.zeros(n_pts, dtype=int)
    for k, h in enumerate(pred.offsets_s):
        x = truth_at(truth, stamps + int(round(h * NS)), exact=True)
        ok = np.isfinite(x)
        count[k] = int(ok.sum())
        if count[k] == 0:
            continue
        err = mean[ok, k] - x[ok]
        rmse[k] = float(np.sqrt(np.mean(err**2)))
        tstd[k] = float(np.std(x[ok]))
        if tstd[k] > 0:
            skill[k] = 1.0 - rmse[k] / tstd[k]
        band = std[ok, k]
        banded = np.isfinite(band)
        if banded.any():
            coverage[k] = float(np.mean(np.abs(err[banded]) <= 2.0 * band[banded]))
    return HorizonSkill(np.asarray(pred.offsets_s, float), skill, coverage, rmse, tstd, count)


def prediction_errors(predictor, eta: np.ndarray, truth: np.ndarray, names, horizons, *,
                      start: int, every: int = 20) -> tuple[dict, dict]:
    """
    Feed ``eta`` to ``predictor`` and compare its predictions with ``truth`` (the hindcast, (n_t, ny)).

    From sample ``start`` on, every ``every`` samples (while the horizon stays
    inside the record), each output in ``names`` at each horizon [s] in
    ``horizons``: returns the errors ``truth - mean`` and whether each lay in
    the +-2 sigma band, as dicts keyed ``(name, horizon)`` of lists.
    """
    sim = predictor.sim
    err = {(n, h): [] for n in names for h in horizons}
    hit = {(n, h): [] for n in names for h in horizons}
    rows = {n: sim.output_names.index(n) for n in names}
    for n in range(len(eta)):
        predictor.push(eta[n])
        if n >= start and n % every == 0 and n + predictor.m_total < len(eta):
            p = predictor.predict()
            for h in horizons:
                j = int(np.argmin(np.abs(p.time_offsets - h)))
                k = n + int(round(p.time_offsets[j] / sim.dt))
                for name, i in rows.items():
                    e = truth[k, i] - p.mean[j, i]
                    err[(name, h)].append(e)
                    hit[(name, h)].append(abs(e) <= 2 * p.std[j, i])
    return err, hit
