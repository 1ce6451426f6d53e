"""
The operator's figure of a replay: one prediction's lift outlook against what followed.

ROS-free (numpy, matplotlib); :mod:`..tools.plot` reads the bag.  A prediction
issued at ``t_p`` gives, over its horizon (``time_from_start`` 0 to 20 s), the
mean and standard deviation of the three outputs the lift limits apply to, in
the order of :func:`..core.lift.lift_probability`: ``wire_angle_x`` and
``wire_angle_y`` [rad] (the wire's angle from the vertical about each earth
axis) and ``wire_tension`` [N] (the total tension; the limit applies to its
dynamic part ``T - m g``).  From them:

- the probability that every limit holds, at each point of the horizon
  (:func:`..core.lift.lift_probability`, the node's own);
- the intervals where it reaches the required confidence, and the lift window:
  the node's, as recorded on ``/lift_window`` for that prediction, else the
  first of those intervals that lasts ``min_duration`` (the node's rule,
  :func:`..core.lift.lift_windows`);
- what followed: the exact response (``/payload/confirmed``, ``/loads/confirmed``)
  at the stamps the bag keeps inside the horizon (every 0.5 s by default), and
  whether the limits held at each of them.  Between those stamps the response is
  not known and is not drawn.

Arrays are indexed (point of the horizon, output); times are integer ns since the
epoch, offsets seconds from the prediction; the figure draws degrees and kN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Mapping

import numpy as np

from ..core.lift import LIFT_OUTPUTS, LiftThresholds, lift_probability, lift_windows
from .prediction_skill import PredictionSet, Series

__all__ = ["LIFT_OUTPUTS", "LiftWindowRecord", "LiftOutlook", "lift_outlook", "holding_intervals",
           "first_lift_window", "window_text", "operator_figure"]

NS = 1_000_000_000
DEG = math.degrees(1.0)


@dataclass(frozen=True)
class LiftWindowRecord:
    """
    A lift window as the node states it (``/lift_window``): [s] from the prediction.

    ``end_s`` is the last point of the horizon in the window (its end, if
    ``open_ended``); ``confidence`` the least probability over it that every limit holds.
    """

    found: bool
    start_s: float = math.nan
    end_s: float = math.nan
    confidence: float = 0.0
    open_ended: bool = False

    @property
    def duration_s(self) -> float:
        """Return the window's length [s] (NaN if there is none)."""
        return self.end_s - self.start_s if self.found else math.nan


@dataclass(frozen=True)
class LiftOutlook:
    """
    One prediction's lift outlook and what followed it (what :func:`operator_figure` draws).

    ``mean``, ``std`` (n_points, 3) in the order of :data:`LIFT_OUTPUTS`, SI (rad, rad, N of total
    tension); ``probability`` and ``holds`` (n_points,); ``truth`` the confirmed points inside the
    horizon, per output; ``truth_holds`` whether every limit held, at the stamps ``truth_holds_t_ns``
    where all three outputs are known.  ``window`` is the one shaded: the recorded one
    (``window_source`` ``"/lift_window"``) if the bag has it, else ``computed_window``.
    """

    asked_ns: int
    stamp_ns: int
    offsets_s: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    lift: LiftThresholds
    static_tension: float
    probability: np.ndarray
    holds: np.ndarray
    intervals_s: tuple[tuple[float, float], ...]
    computed_window: LiftWindowRecord
    window: LiftWindowRecord
    window_source: str
    truth: dict[str, Series] = field(default_factory=dict)
    truth_holds_t_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    truth_holds: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    @property
    def horizon_s(self) -> float:
        """Return the last offset of the horizon [s]."""
        return float(self.offsets_s[-1])

    @property
    def bands_ready(self) -> bool:
        """Return whether the prediction has its bands (the wave forecast runs), so a window can be given."""
        return bool(np.all(np.isfinite(self.std)))


def _runs(holds: np.ndarray) -> list[tuple[int, int]]:
    """Return the runs of True in ``holds`` as (first, last) indices."""
    edges = np.diff(np.r_[0, np.asarray(holds, dtype=np.int8), 0])
    return list(zip(np.nonzero(edges == 1)[0].tolist(), (np.nonzero(edges == -1)[0] - 1).tolist()))


def holding_intervals(offsets_s: np.ndarray, holds: np.ndarray) -> tuple[tuple[float, float], ...]:
    """Return the runs of points where ``holds``, as (first, last) offsets [s]."""
    return tuple((float(offsets_s[a]), float(offsets_s[b])) for a, b in _runs(holds))


def first_lift_window(offsets_s: np.ndarray, probability: np.ndarray, lift: LiftThresholds) -> LiftWindowRecord:
    """Return the node's lift window (:func:`..core.lift.lift_windows`) of one prediction's ``probability``."""
    w = lift_windows(np.asarray(offsets_s), np.asarray(probability)[None, :], lift)[0]
    return LiftWindowRecord(True, w.start, w.end, w.confidence, w.open_ended) if w.found else LiftWindowRecord(False)


def lift_outlook(predictions: Mapping[str, PredictionSet], truth: Mapping[str, Series], asked_ns: int,
                 lift: LiftThresholds, static_tension: float,
                 recorded: Mapping[int, LiftWindowRecord] | None = None) -> LiftOutlook:
    """
    Return the outlook of the prediction issued at or just before ``asked_ns``.

    Parameters
    ----------
    predictions
        The predictions of (at least) :data:`LIFT_OUTPUTS`, made at the same stamps.
    truth
        The confirmed response of those outputs, at its own stamps (missing outputs: no truth drawn).
    asked_ns
        The instant [ns since the epoch]; the prediction made at or before it is taken.
    lift
        The lift limits (wire angle [rad], dynamic tension [N], minimum duration [s], confidence).
    static_tension
        ``m g`` [N], about which the dynamic tension is taken.
    recorded
        The node's lift windows by prediction stamp [ns] (``/lift_window``), if the bag has them.

    Raises
    ------
    ValueError
        If no prediction was made at or before ``asked_ns``.

    """
    sets = [predictions[name] for name in LIFT_OUTPUTS]
    stamps = sets[0].stamps_ns
    i = int(np.searchsorted(stamps, asked_ns, side="right")) - 1
    if i < 0:
        raise ValueError(f"no prediction at or before {asked_ns} ns (the first is at {int(stamps[0])} ns)")
    stamp = int(stamps[i])
    offsets = sets[0].offsets_s
    mean = np.stack([p.mean[i] for p in sets], axis=1)
    std = np.stack([p.std[i] for p in sets], axis=1)
    probability = lift_probability(mean, std, lift, static_tension)
    probability = np.where(np.isfinite(probability), probability, 0.0)    # no band yet: nothing can be promised
    holds = probability >= lift.confidence
    computed = first_lift_window(offsets, probability, lift)
    node = (recorded or {}).get(stamp)
    end_ns = stamp + int(round(offsets[-1] * NS))
    inside = {}
    for name in LIFT_OUTPUTS:
        if name in truth:
            s = truth[name]
            sel = (s.t_ns >= stamp) & (s.t_ns <= end_ns)
            inside[name] = Series(s.t_ns[sel], s.values[sel])
    t_all = np.zeros(0, np.int64)
    held = np.zeros(0, bool)
    if len(inside) == len(LIFT_OUTPUTS):
        t_all = inside[LIFT_OUTPUTS[0]].t_ns
        for name in LIFT_OUTPUTS[1:]:
            t_all = np.intersect1d(t_all, inside[name].t_ns)
        values = np.stack([inside[name].values[np.searchsorted(inside[name].t_ns, t_all)] for name in LIFT_OUTPUTS],
                          axis=1)
        # the exact response has no spread: the same test with a zero std is "within every limit"
        held = lift_probability(values, np.zeros_like(values), lift, static_tension) >= lift.confidence
    return LiftOutlook(asked_ns, stamp, offsets, mean, std, lift, static_tension, probability, holds,
                       holding_intervals(offsets, holds), computed, node if node is not None else computed,
                       "/lift_window" if node is not None else "the limits", inside, t_all, held)


def window_text(outlook: LiftOutlook) -> str:
    """Return the lift window in words, as the operator reads it ("lift window opens in 3.8 s, for 6.2 s")."""
    w = outlook.window
    confidence = f"{100 * outlook.lift.confidence:g} %"
    if not outlook.bands_ready:
        return "no lift window can be given yet: the wave forecast is warming up (no ±2σ bands)"
    if not w.found:
        return (f"no lift window in the next {outlook.horizon_s:g} s (the limits do not hold with {confidence} "
                f"confidence for {outlook.lift.min_duration:g} s)")
    when = "open now" if w.start_s <= 0.0 else f"opens in {w.start_s:.1f} s"
    length = (f"for {w.duration_s:.1f} s or more (to the end of the horizon)" if w.open_ended
              else f"for {w.duration_s:.1f} s")
    return f"lift window {when}, {length}, at ≥ {confidence} confidence"


def _clock(t_ns: int) -> str:
    return datetime.fromtimestamp(t_ns // NS, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")


_STYLE = {"font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11, "legend.fontsize": 10,
          "figure.titlesize": 13, "axes.grid": True, "grid.alpha": 0.3}


def operator_figure(outlook: LiftOutlook, origin_ns: int, output: str | Path, title: str) -> None:
    """
    Draw the lift outlook: payload swing, dynamic tension and the probability that the limits hold.

    Over the horizon of one prediction, against the time ahead of it [s] (and, on top, the
    time from ``origin_ns``, the start of the record): its mean and ±2σ band, what followed at
    the stamps the bag keeps, the limits, and the lift window shaded.  ``title``: the bag and the sea.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    o = outlook
    x = o.offsets_s
    lim = o.lift
    panels = (("wire_angle_x", "payload swing: wire angle from the vertical about x (athwartships)", "angle x [deg]",
               DEG, 0.0, lim.wire_angle),
              ("wire_angle_y", "payload swing: wire angle from the vertical about y (fore-aft)", "angle y [deg]",
               DEG, 0.0, lim.wire_angle),
              ("wire_tension", f"dynamic wire tension T − m g (m g = {o.static_tension / 1e3:.0f} kN)",
               "T − m g [kN]", 1e-3, o.static_tension, lim.dynamic_tension))
    window_label = ("lift window (the node's, /lift_window)" if o.window_source == "/lift_window"
                    else "lift window (from these limits)")
    with plt.rc_context(_STYLE):
        fig, axes = plt.subplots(4, 1, figsize=(11, 10.5), sharex=True, constrained_layout=True,
                                 gridspec_kw={"height_ratios": [1, 1, 1, 0.8]})
        for ax, (j, (name, label, axis, scale, centre, limit)) in zip(axes, enumerate(panels)):
            m = (o.mean[:, j] - centre) * scale
            s = o.std[:, j] * scale
            if np.all(np.isfinite(s)):
                ax.fill_between(x, m - 2 * s, m + 2 * s, color="tab:blue", alpha=0.2, lw=0,
                                label="±2σ band of the prediction")
            ax.plot(x, m, color="tab:blue", lw=1.8, label="predicted (mean)")
            if name in o.truth:
                t = o.truth[name]
                ax.plot((t.t_ns - o.stamp_ns) / NS, (t.values - centre) * scale, "o", color="black", ms=4,
                        label="what followed (exact response, at the stamps the bag keeps)")
            for sign in (1, -1):
                ax.axhline(sign * limit * scale, color="tab:red", ls="--", lw=1.3,
                           label="lift limit" if sign == 1 else None)
            ax.set_ylabel(axis)
            ax.set_title(label, loc="left")
        pa = axes[3]
        pa.plot(x, 100 * o.probability, color="tab:purple", lw=1.6, label="P(every limit holds), predicted")
        # the part of the curve above the required confidence (interpolated to the crossings: a lone point shows)
        pa.fill_between(x, 100 * lim.confidence, 100 * o.probability, where=o.holds, interpolate=True,
                        color="tab:purple", alpha=0.3, lw=0,
                        label=f"limits hold with ≥ {100 * lim.confidence:g} % confidence (any length)")
        pa.axhline(100 * lim.confidence, color="0.3", ls=":", lw=1.2,
                   label=f"required confidence {100 * lim.confidence:g} %")
        if o.truth_holds.size:
            tx = (o.truth_holds_t_ns - o.stamp_ns) / NS
            pa.plot(tx[o.truth_holds], np.full(int(o.truth_holds.sum()), 100.0), "^", color="tab:green", ms=6,
                    label="what followed: every limit held")
            pa.plot(tx[~o.truth_holds], np.zeros(int((~o.truth_holds).sum())), "x", color="tab:red", ms=6,
                    label="what followed: a limit exceeded")
        if not o.bands_ready:
            pa.text(0.5, 0.5, "no ±2σ bands yet (the wave forecast is warming up)", transform=pa.transAxes,
                    ha="center", va="center", color="0.3")
        pa.set_ylim(-8, 108)
        pa.set_ylabel("probability [%]")
        pa.set_title(f"probability that every lift limit holds (min. duration {lim.min_duration:g} s)", loc="left")
        for ax in axes:
            if o.window.found:
                ax.axvspan(o.window.start_s, o.window.end_s, color="tab:green", alpha=0.16, lw=0,
                           label=window_label)
        pa.set_xlabel(f"time ahead of the prediction [s] (issued at {(o.stamp_ns - origin_ns) / NS:.1f} s)")
        pa.set_xlim(0, o.horizon_s)
        top = axes[0].secondary_xaxis("top", functions=(lambda v: v + (o.stamp_ns - origin_ns) / NS,
                                                        lambda v: v - (o.stamp_ns - origin_ns) / NS))
        top.set_xlabel("time from the start of the record [s]")
        seen: dict[str, object] = {}
        for ax in (axes[0], axes[2], pa):
            for handle, text in zip(*ax.get_legend_handles_labels()):
                seen.setdefault(text, handle)
        fig.legend(list(seen.values()), list(seen), loc="outside lower center", ncol=2, frameon=False)
        asked = (f"; asked for {(o.asked_ns - origin_ns) / NS:g} s" if o.asked_ns != o.stamp_ns else "")
        fig.suptitle(f"Lift outlook issued at {(o.stamp_ns - origin_ns) / NS:.1f} s into the record "
                     f"({_clock(o.stamp_ns)}{asked})\n{title}\n{window_text(o)}")
        fig.savefig(output, dpi=110)
        plt.close(fig)
