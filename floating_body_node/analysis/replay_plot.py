"""
Figures and the summary table of a replay: predictions against the exact response.

ROS-free: it takes arrays (:mod:`.prediction_skill`), the bag is read by
:mod:`..tools.plot`.  Three figures, one quantity per panel, in the units an
engineer reads (m, deg, kN):

- ``time_series.png``: over a window, the truth (the exact response at its own
  time), the predictions made 5 s and 10 s earlier with their ±2 sigma bands
  (or, when the bag keeps only one prediction every few seconds, each of them
  whole from the time it was made), and the nowcast;
- ``spectra.png``: Welch spectra of the wave elevation and of the motions and
  the tension (the truth), per rad/s;
- ``skill.png``: skill ``1 - RMSE / std(truth)`` and ±2 sigma coverage against
  the horizon, 0 to 20 s.

With station keeping off (``station_keeping_stiffness`` not set or zero in
sway), sway has no restoring and drifts slowly: its ``std`` (and so its skill)
holds the drift, which is easy to predict; the spectra are detrended and drawn
over the wave band, where its wave-frequency part shows.  With station keeping
the drift is held and sway swings slowly about its station instead.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence, TextIO

import numpy as np

from ..core.waves import measured_spectrum
from .prediction_skill import HorizonSkill, PredictionSet, Series, at_horizon

__all__ = ["Quantity", "QUANTITIES", "TIME_SERIES", "SECTION_TIME_SERIES", "section_quantity", "SUMMARY_HORIZONS",
           "summary_rows", "write_summary_csv",
           "format_summary", "time_series_figure", "spectra_figure", "skill_figure", "welch_spectrum"]

NS = 1_000_000_000


@dataclass(frozen=True)
class Quantity:
    """One plotted quantity: its output name, where it lives (``motions``, ``loads``, ``payload``), display."""

    name: str
    kind: str
    label: str
    unit: str
    scale: float             # SI value * scale = displayed value
    symbol: str = ""         # short axis name (default: the label)

    @property
    def axis_label(self) -> str:
        return f"{self.symbol or self.label} [{self.unit}]"


DEG = math.degrees(1.0)
QUANTITIES: tuple[Quantity, ...] = (
    Quantity("sway", "motions", "sway", "m", 1.0),
    Quantity("heave", "motions", "heave", "m", 1.0),
    Quantity("roll", "motions", "roll", "deg", DEG),
    Quantity("pitch", "motions", "pitch", "deg", DEG),
    Quantity("pendulum_alpha", "motions", "payload swing α (fore-aft, relative to the hull)", "deg", DEG, "α"),
    Quantity("pendulum_gamma", "motions", "payload swing γ (athwartships, relative to the hull)", "deg", DEG, "γ"),
    Quantity("wire_tension", "loads", "wire tension", "kN", 1e-3, "tension"),
    Quantity("wire_angle_x", "payload", "wire angle from the vertical, about x", "deg", DEG, "angle x"),
    Quantity("wire_angle_y", "payload", "wire angle from the vertical, about y", "deg", DEG, "angle y"),
)
BY_NAME = {q.name: q for q in QUANTITIES}
_SECTION_LOADS = {"horizontal_shear": ("horizontal shear", "kN", 1e-3),
                  "vertical_shear": ("vertical shear", "kN", 1e-3),
                  "torsional_moment": ("torsional moment", "MN m", 1e-6),
                  "vertical_bending_moment": ("vertical bending moment", "MN m", 1e-6),
                  "horizontal_bending_moment": ("horizontal bending moment", "MN m", 1e-6)}
#: The sectional loads drawn in the time series and spectra (of the section nearest midship).
SECTION_TIME_SERIES = ("torsional_moment", "vertical_bending_moment", "horizontal_bending_moment")


def section_quantity(name: str) -> Quantity | None:
    """Return the quantity of a sectional-load output ``<load>@x=<x>`` (:mod:`..core.sectional_model`), or None."""
    load, sep, x = name.partition("@x=")
    if not sep or load not in _SECTION_LOADS:
        return None
    label, unit, scale = _SECTION_LOADS[load]
    short = "".join(w[0].upper() for w in load.split("_")[:-1]) + ("M" if load.endswith("moment") else "S")
    return Quantity(name, "sections", f"{label} at x = {x} m", unit, scale, f"{short} x={x}")


#: The quantities of the time-series and spectra figures (the ones a lift is planned on).
TIME_SERIES = ("sway", "roll", "pendulum_alpha", "pendulum_gamma", "wire_tension")
#: Horizons [s] of the summary table.
SUMMARY_HORIZONS = (0.0, 5.0, 10.0, 20.0)
_STYLE = {"font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11, "legend.fontsize": 10,
          "figure.titlesize": 14, "axes.grid": True, "grid.alpha": 0.3}
_PRED_COLOURS = {5.0: "tab:blue", 10.0: "tab:orange"}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


# -------------------------------------------------------------------------------------- table
def summary_rows(quantities: Sequence[Quantity], truth: dict[str, Series], skills: dict[str, HorizonSkill],
                 t_min_ns: int | None = None) -> list[dict[str, object]]:
    """
    One row per quantity: mean, std, min, max of the truth (after ``t_min_ns``), skill and coverage.

    Values are in the displayed units (the ``unit`` column); coverage in percent.
    """
    rows = []
    for q in quantities:
        s = truth[q.name]
        v = s.values if t_min_ns is None or not np.any(s.t_ns >= t_min_ns) else s.values[s.t_ns >= t_min_ns]
        v = v * q.scale
        row: dict[str, object] = {"quantity": q.name, "unit": q.unit,
                                  "mean": float(np.mean(v)) if v.size else math.nan,
                                  "std": float(np.std(v)) if v.size else math.nan,
                                  "min": float(np.min(v)) if v.size else math.nan,
                                  "max": float(np.max(v)) if v.size else math.nan}
        sk = skills.get(q.name)
        for h in SUMMARY_HORIZONS:
            skill, cov = sk.at(h) if sk is not None else (math.nan, math.nan)
            row[f"skill_{h:g}s"] = skill
            row[f"coverage_{h:g}s_pct"] = 100.0 * cov
        rows.append(row)
    return rows


def write_summary_csv(rows: list[dict[str, object]], out: str | Path | TextIO) -> None:
    """Write the summary table as CSV (numbers with 6 significant digits)."""
    own = isinstance(out, (str, Path))
    fh = open(out, "w", newline="") if own else out
    try:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["quantity"])
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    finally:
        if own:
            fh.close()


def format_summary(rows: list[dict[str, object]]) -> str:
    """Format the summary table as aligned text for the terminal."""
    head = ["quantity", "unit", "std", "min", "max"] + [f"skill {h:g}s" for h in SUMMARY_HORIZONS] + \
        [f"cov {h:g}s" for h in SUMMARY_HORIZONS]
    lines = []
    for row in rows:
        cells = [str(row["quantity"]), str(row["unit"])] + [f"{row[k]:.4g}" for k in ("std", "min", "max")]
        cells += [f"{row[f'skill_{h:g}s']:.3f}" for h in SUMMARY_HORIZONS]
        cells += [f"{row[f'coverage_{h:g}s_pct']:.1f}%" for h in SUMMARY_HORIZONS]
        lines.append(cells)
    widths = [max(len(h), *(len(c[i]) for c in lines)) if lines else len(h) for i, h in enumerate(head)]
    buf = io.StringIO()

    def fmt(cells):
        return "  ".join(c.rjust(w) if i > 1 else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    buf.write(fmt(head) + "\n")
    buf.write("  ".join("-" * w for w in widths) + "\n")
    for cells in lines:
        buf.write(fmt(cells) + "\n")
    return buf.getvalue()


# -------------------------------------------------------------------------------------- figures
def _in_window(s: Series, start_ns: int, end_ns: int) -> np.ndarray:
    return (s.t_ns >= start_ns) & (s.t_ns <= end_ns)


def time_series_figure(quantities: Sequence[Quantity], truth: dict[str, Series], nowcast: dict[str, Series],
                       predictions: dict[str, PredictionSet], origin_ns: int, window_ns: tuple[int, int],
                       output: str | Path, title: str, horizons: Sequence[float] = (5.0, 10.0),
                       elevation: Series | None = None) -> None:
    """
    Truth, nowcast and the predictions made ``horizons`` s earlier (±2 sigma) over ``window_ns``.

    With ``elevation``, a first panel shows the measured wave elevation (the input).
    """
    plt = _plt()
    start, end = window_ns

    def to_x(t):
        return (t - origin_ns) / NS

    has_elevation = elevation is not None and np.any(_in_window(elevation, start, end))
    n_panels = len(quantities) + int(has_elevation)
    heights = ([0.6] if has_elevation else []) + [1.0] * len(quantities)
    with plt.rc_context(_STYLE):
        fig, axes = plt.subplots(n_panels, 1, figsize=(12, 2.2 * sum(heights) + 1.4), sharex=True,
                                 constrained_layout=True, squeeze=False, gridspec_kw={"height_ratios": heights})
        if has_elevation:
            ax = axes[0, 0]
            sel = _in_window(elevation, start, end)
            ax.plot(to_x(elevation.t_ns[sel]), elevation.values[sel], color="tab:blue", lw=1.0)
            ax.set_ylabel("η [m]")
            ax.set_title("measured wave elevation at the vessel (the input)", loc="left")
        for ax, q in zip(axes[int(has_elevation):, 0], quantities):
            pred = predictions.get(q.name)
            sparse = pred is not None and len(pred.stamps_ns) > 1 and np.median(np.diff(pred.stamps_ns)) > 2 * NS
            if sparse:
                # the bag keeps one prediction every few seconds: draw each one whole, as it was made
                _prediction_fans(ax, pred, q, start, end, to_x)
            for h in () if sparse else horizons:
                if pred is None:
                    continue
                mean, std = at_horizon(pred, h)
                sel = _in_window(mean, start, end)
                x, m, s = to_x(mean.t_ns[sel]), mean.values[sel] * q.scale, std.values[sel] * q.scale
                colour = _PRED_COLOURS.get(h)
                ax.fill_between(x, m - 2 * s, m + 2 * s, color=colour, alpha=0.18, lw=0,
                                label=f"±2σ band, {h:g} s ahead")
                ax.plot(x, m, color=colour, lw=1.4, label=f"predicted {h:g} s ahead")
            s = truth[q.name]
            sel = _in_window(s, start, end)
            ax.plot(to_x(s.t_ns[sel]), s.values[sel] * q.scale, color="black", lw=1.8,
                    label="exact response (the truth, /*/confirmed)")
            if q.name in nowcast:
                s = nowcast[q.name]
                sel = _in_window(s, start, end)
                ax.plot(to_x(s.t_ns[sel]), s.values[sel] * q.scale, color="tab:green", lw=1.0, ls="--",
                        label="nowcast (published now)")
            ax.set_ylabel(q.axis_label)
            ax.set_title(q.label, loc="left")
        axes[-1, 0].set_xlabel("time from the start of the record [s]")
        axes[-1, 0].set_xlim((start - origin_ns) / NS, (end - origin_ns) / NS)
        handles, labels = axes[int(has_elevation), 0].get_legend_handles_labels()
        order = sorted(range(len(labels)), key=lambda i: ("band" in labels[i], "ahead" in labels[i], i))
        fig.legend([handles[i] for i in order], [labels[i] for i in order], loc="outside lower center", ncol=3,
                   frameon=False)
        fig.suptitle(title)
        fig.savefig(output, dpi=110)
        plt.close(fig)


def _prediction_fans(ax, pred: PredictionSet, q: Quantity, start: int, end: int, to_x) -> None:
    """Every prediction made in the window: its mean over the horizon and its ±2 sigma band."""
    colours = ("tab:blue", "tab:orange")
    made = np.nonzero((pred.stamps_ns >= start) & (pred.stamps_ns <= end))[0]
    for j, i in enumerate(made):
        t = pred.stamps_ns[i] + np.round(pred.offsets_s * NS).astype(np.int64)
        keep = t <= end
        x = to_x(t[keep])
        m = pred.mean[i, keep] * q.scale
        sd = pred.std[i, keep] * q.scale
        colour = colours[j % 2]
        first = j < 2
        if np.all(np.isfinite(sd)):
            ax.fill_between(x, m - 2 * sd, m + 2 * sd, color=colour, alpha=0.16, lw=0,
                            label="±2σ band of the prediction" if j == 0 else None)
        ax.plot(x, m, color=colour, lw=1.4, label="prediction, 0-20 s ahead of the dot" if first and j == 0 else None)
        ax.plot(x[:1], m[:1], "o", color=colour, ms=4)


def welch_spectrum(s: Series, segment_s: float = 300.0) -> tuple[np.ndarray, np.ndarray]:
    """
    One-sided spectrum per rad/s of a regularly sampled series: (omega [rad/s], S [unit^2 s/rad]).

    Each segment is detrended linearly first (without station keeping sway has no restoring and drifts).
    """
    return measured_spectrum(s.values, float(np.median(np.diff(s.t_ns))) / NS, segment_s, detrend="linear")


def spectra_figure(quantities: Sequence[Quantity], truth: dict[str, Series], elevation: Series,
                   t_min_ns: int, output: str | Path, title: str, omega_min: float = 0.2,
                   omega_max: float = 1.6) -> None:
    """
    Welch spectra of the elevation and of ``quantities`` (the truth after ``t_min_ns``).

    Drawn over the wave band ``[omega_min, omega_max]`` rad/s, and each panel gives the
    significant value ``4 sqrt(m0)`` of that band (for the elevation: Hs).
    """
    plt = _plt()
    panels = [("elevation", None)] + [(q.name, q) for q in quantities]
    ncol = 2
    nrow = math.ceil(len(panels) / ncol)
    with plt.rc_context(_STYLE):
        fig, axes = plt.subplots(nrow, ncol, figsize=(12, 2.9 * nrow + 0.8), sharex=True, constrained_layout=True,
                                 squeeze=False)
        for ax, (name, q) in zip(axes.flat, panels):
            s = elevation if q is None else truth[name]
            keep = s.t_ns >= t_min_ns
            s = Series(s.t_ns[keep], s.values[keep] * (1.0 if q is None else q.scale))
            if len(s.t_ns) < 32:
                ax.set_visible(False)
                continue
            w, S = welch_spectrum(s)
            sel = (w >= omega_min) & (w <= omega_max)
            colour = "tab:blue" if q is None else "black"
            ax.plot(w[sel], S[sel], color=colour, lw=1.5)
            unit = "m" if q is None else q.unit
            label = "wave elevation (measured)" if q is None else q.label
            sig = 4 * math.sqrt(max(float(np.trapezoid(S[sel], w[sel])), 0.0))
            k = int(np.argmax(S[sel]))
            peak = w[sel][k]
            note = (f"Hs = 4√m0 = {sig:.2f} m" if q is None else f"4√m0 = {sig:.3g} {unit}")
            note += f"\npeak {peak:.3f} rad/s ({2 * np.pi / peak:.1f} s)" if peak > 0 else ""
            ax.text(0.98, 0.95, note, transform=ax.transAxes, ha="right", va="top",
                    bbox=dict(boxstyle="round", fc="white", ec="0.8"))
            ax.set_title(label, loc="left")
            ax.set_ylabel(f"S [{unit}² s/rad]")
            ax.set_xlim(omega_min, omega_max)
            ax.set_ylim(bottom=0)
        for ax in axes[-1]:
            ax.set_xlabel("frequency ω [rad/s]")
        fig.supxlabel(f"One-sided spectra per rad/s over {omega_min:g}–{omega_max:g} rad/s; 4√m0 is the "
                      "significant value of that band (the exact response after the warm-up).", fontsize=9,
                      color="0.3")
        for ax in list(axes.flat)[len(panels):]:
            ax.set_visible(False)
        fig.suptitle(title)
        fig.savefig(output, dpi=110)
        plt.close(fig)


def skill_figure(quantities: Sequence[Quantity], skills: dict[str, HorizonSkill], output: str | Path,
                 title: str) -> None:
    """Skill and ±2 sigma band coverage against the prediction horizon, one line per quantity."""
    plt = _plt()
    with plt.rc_context(_STYLE):
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
        for i, q in enumerate(quantities):
            sk = skills.get(q.name)
            if sk is None:
                continue
            style = dict(color=f"C{i}", lw=1.8, ls="-" if q.kind == "motions" else "--", label=q.label)
            # only the horizons where the truth is known (the bag keeps it at some steps)
            known = np.isfinite(sk.skill)
            a1.plot(sk.offsets_s[known], sk.skill[known], **style)
            banded = np.isfinite(sk.coverage)
            a2.plot(sk.offsets_s[banded], 100 * sk.coverage[banded], **style)
        a1.axhline(0.0, color="0.3", lw=0.8)
        lowest = [float(np.nanmin(s.skill)) for s in skills.values() if np.isfinite(s.skill).any()]
        a1.set_ylim(max(-1.0, min([-0.1] + lowest)), 1.02)
        a1.set_xlabel("prediction horizon [s]")
        a1.set_ylabel("skill  1 − RMSE / std(truth)  [-]")
        a1.set_title("prediction skill (1 = perfect, 0 = no better than the mean)", loc="left")
        a2.axhline(95.4, color="0.3", lw=1.0, ls=":", label="nominal 95.4 % (Gaussian ±2σ)")
        a2.set_xlabel("prediction horizon [s]")
        a2.set_ylabel("truth inside the ±2σ band [%]")
        a2.set_title("band coverage", loc="left")
        covs = [float(np.nanmin(s.coverage)) for s in skills.values() if np.isfinite(s.coverage).any()]
        a2.set_ylim(max(0.0, 10 * math.floor(10 * min(covs + [0.9])) - 10), 101)
        for ax in (a1, a2):
            ax.set_xlim(0, max(float(s.offsets_s[-1]) for s in skills.values()) if skills else 20)
        handles, labels = a1.get_legend_handles_labels()
        h2, l2 = a2.get_legend_handles_labels()
        fig.legend(handles + h2[-1:], labels + l2[-1:], loc="outside lower center", ncol=4, frameon=False)
        fig.suptitle(title)
        fig.savefig(output, dpi=110)
        plt.close(fig)
