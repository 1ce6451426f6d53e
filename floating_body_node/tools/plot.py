"""
``floating-body plot``: read a replay (or recorded node) bag into arrays, draw the figures, print the table.

The bag holds the node's topics (:data:`..node.pipeline.OUTPUT_TOPICS`, prefixed
with ``/``) and the input ``/wave_elevation``.  What is read, per quantity of
:data:`..analysis.replay_plot.QUANTITIES`:

- the truth: ``/motions/confirmed`` (positions), ``/loads/confirmed`` (efforts),
  ``/payload/confirmed`` (positions), ``/sectional_loads/confirmed`` (efforts, a
  flexible hull's), each at its own stamp;
- the nowcast: ``/motions``, ``/loads``, ``/payload``, ``/sectional_loads``;
- the predictions: ``/prediction`` and ``/prediction/std`` (modes),
  ``/prediction/loads`` and ``/prediction/loads_std`` (loads and payload),
  ``/prediction/sectional_loads`` and ``_std``.

Sectional loads become quantities of their own (:func:`..analysis.replay_plot.section_quantity`);
the figures show the moments of the section nearest midship.

Messages are decoded with :mod:`..bag.cdr_read` (fast, numpy); SI units
throughout; the figures convert to degrees and kN.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis.prediction_skill import PredictionSet, Series
from ..analysis.replay_plot import QUANTITIES, Quantity, section_quantity
from ..bag.cdr_read import read_joint_state, read_joint_trajectory, read_point_stamped
from ..bag.errors import BagError
from ..bag.reader import BagReader

__all__ = ["ReplayData", "PlotResult", "load_replay_bag", "make_plots", "parse_window", "default_window"]

NS = 1_000_000_000

_STATE_TOPICS = {"truth": {"motions": "/motions/confirmed", "loads": "/loads/confirmed",
                           "payload": "/payload/confirmed", "sections": "/sectional_loads/confirmed"},
                 "nowcast": {"motions": "/motions", "loads": "/loads", "payload": "/payload",
                             "sections": "/sectional_loads"}}
_PREDICTION_TOPICS = {"motions": ("/prediction", "/prediction/std"),
                      "loads": ("/prediction/loads", "/prediction/loads_std"),
                      "payload": ("/prediction/loads", "/prediction/loads_std"),
                      "sections": ("/prediction/sectional_loads", "/prediction/sectional_loads_std")}


@dataclass
class ReplayData:
    """What the plots need from a bag; times in ns since the epoch, SI values."""

    path: Path
    start_ns: int
    end_ns: int
    elevation: Series
    truth: dict[str, Series] = field(default_factory=dict)
    nowcast: dict[str, Series] = field(default_factory=dict)
    predictions: dict[str, PredictionSet] = field(default_factory=dict)
    custom_data: dict[str, str] = field(default_factory=dict)
    section_quantities: list[Quantity] = field(default_factory=list)

    @property
    def quantities(self) -> list[Quantity]:
        """The quantities of :data:`QUANTITIES`, then the sectional loads, this bag has a truth for."""
        return [q for q in (*QUANTITIES, *self.section_quantities) if q.name in self.truth]

    def midship_section_quantities(self, loads) -> list[Quantity]:
        """Return the sectional ``loads`` of the section nearest x = 0 (empty without sections)."""
        if not self.section_quantities:
            return []
        xs = sorted({float(q.name.partition("@x=")[2]) for q in self.section_quantities}, key=abs)
        names = [f"{load}@x={xs[0]:g}" for load in loads]
        return [q for q in self.section_quantities if q.name in names and q.name in self.truth]

    def first_band_ns(self) -> int | None:
        """Return the first prediction with finite bands (the wave forecast is ready), or None."""
        firsts = []
        for p in self.predictions.values():
            ok = np.all(np.isfinite(p.std), axis=1)
            if ok.any():
                firsts.append(int(p.stamps_ns[np.argmax(ok)]))
        return min(firsts) if firsts else None


def _field(state, kind: str) -> np.ndarray:
    return state.effort if kind in ("loads", "sections") else state.position


def load_replay_bag(path: str | Path) -> ReplayData:
    """
    Read the topics the plots use from a bag (a replay's output or a live node's recording).

    Raises
    ------
    BagError
        If the bag has no ``/motions/confirmed`` or ``/prediction`` (not a replay or node bag).

    """
    reader = BagReader(path)
    topics = reader.topics()
    needed = ["/motions/confirmed", "/prediction", "/prediction/std"]
    missing = [t for t in needed if t not in topics]
    if missing:
        raise BagError(f"{path} has no {', '.join(missing)}: plot needs the bag a replay or the node "
                       f"records (it has {', '.join(sorted(topics)) or 'no topics'})")
    wanted = {t for group in _STATE_TOPICS.values() for t in group.values()}
    wanted |= {t for pair in _PREDICTION_TOPICS.values() for t in pair} | {"/wave_elevation"}
    states: dict[str, list] = {t: [] for t in wanted}
    for topic, _type, data, _log in reader.messages(sorted(wanted & set(topics))):
        if topic == "/wave_elevation":
            states[topic].append(read_point_stamped(data))
        elif topic.startswith("/prediction"):
            states[topic].append(read_joint_trajectory(data))
        else:
            states[topic].append(read_joint_state(data))
    meta = reader.metadata or {}
    data = ReplayData(Path(path), 0, 0, Series(np.zeros(0, np.int64), np.zeros(0)),
                      custom_data=dict(meta.get("custom_data") or {}))
    if states["/wave_elevation"]:
        # several wave sensors: the one nearest the origin (the vessel's reference, as the node takes it)
        nearest = min(states["/wave_elevation"], key=lambda e: np.hypot(e[2], e[3]))[1]
        elev = sorted(e for e in states["/wave_elevation"] if e[1] == nearest)
        data.elevation = Series(np.array([e[0] for e in elev], np.int64), np.array([e[4] for e in elev]))
    for role, group in _STATE_TOPICS.items():
        target = data.truth if role == "truth" else data.nowcast
        for kind, topic in group.items():
            msgs = sorted(states[topic], key=lambda m: m.stamp_ns)
            if not msgs:
                continue
            t = np.array([m.stamp_ns for m in msgs], np.int64)
            names = msgs[0].name
            values = np.array([_field(m, kind) for m in msgs])
            if kind == "sections" and role == "truth":
                data.section_quantities = [q for q in map(section_quantity, names) if q is not None]
            for q in (data.section_quantities if kind == "sections" else QUANTITIES):
                if q.kind == kind and q.name in names:
                    target[q.name] = Series(t, values[:, names.index(q.name)])
    for kind, (mean_topic, std_topic) in _PREDICTION_TOPICS.items():
        means = {m.stamp_ns: m for m in states[mean_topic]}
        stds = {m.stamp_ns: m for m in states[std_topic]}
        stamps = sorted(set(means) & set(stds))
        if not stamps:
            continue
        first = means[stamps[0]]
        offsets = first.time_from_start_ns / 1e9
        mean = np.array([means[s].positions for s in stamps])            # (n_pred, n_pts, n_joints)
        std = np.array([stds[s].positions for s in stamps])
        for q in (data.section_quantities if kind == "sections" else QUANTITIES):
            if q.kind == kind and q.name in first.joint_names:
                j = first.joint_names.index(q.name)
                data.predictions[q.name] = PredictionSet(np.array(stamps, np.int64), offsets,
                                                         mean[:, :, j], std[:, :, j])
    starts = [s.t_ns[0] for s in (data.elevation, *data.truth.values()) if len(s.t_ns)]
    ends = [s.t_ns[-1] for s in (data.elevation, *data.truth.values(), *data.nowcast.values()) if len(s.t_ns)]
    data.start_ns, data.end_ns = (int(min(starts)), int(max(ends))) if starts else (0, 0)
    return data


#: Length of the default time-series window [s], and how far after the first band it starts [s].
DEFAULT_WINDOW_S = 120.0
WARM_UP_MARGIN_S = 60.0


@dataclass
class PlotResult:
    """What :func:`make_plots` wrote, and the table it printed."""

    figures: list[Path]
    csv: Path
    rows: list[dict]
    window_s: tuple[float, float]
    table: str


def parse_window(text: str) -> tuple[float, float]:
    """``START,END`` [s from the start of the bag] -> (start, end)."""
    parts = text.split(",")
    try:
        start, end = (float(p) for p in parts)
    except ValueError:
        raise BagError(f"--window {text!r}: expected START,END in seconds from the start of the bag, "
                       "e.g. 600,720") from None
    if not (np.isfinite(start) and np.isfinite(end) and end > start):
        raise BagError(f"--window {text!r}: END must be after START (seconds from the start of the bag)")
    return start, end


def default_window(data: ReplayData) -> tuple[float, float]:
    """Return a 120 s stretch [s from the bag start] after the warm-up (the first band + 60 s), inside the truth."""
    span_end = max(s.t_ns[-1] for s in data.truth.values()) - data.start_ns
    ready = data.first_band_ns()
    start = (ready - data.start_ns if ready is not None else 0) / NS + WARM_UP_MARGIN_S
    start = max(0.0, min(start, span_end / NS - DEFAULT_WINDOW_S))
    return start, start + DEFAULT_WINDOW_S


def _title(data: ReplayData) -> str:
    c = data.custom_data
    bits = []
    if "hs_m" in c and "tp_s" in c:
        bits.append(f"JONSWAP Hs {float(c['hs_m']):g} m, Tp {float(c['tp_s']):g} s")
    elif "amplitude_m" in c and "omega_rad_s" in c:
        bits.append(f"regular wave {float(c['amplitude_m']):g} m, ω {float(c['omega_rad_s']):g} rad/s")
    if "wave_heading_deg" in c:
        bits.append(f"heading {float(c['wave_heading_deg']):g}°")
    return f"{data.path.name}" + (f" — {', '.join(bits)}" if bits else "")


def make_plots(bag: str | Path, output: str | Path, window_s: tuple[float, float] | None = None) -> PlotResult:
    """Read ``bag``, write ``time_series.png``, ``spectra.png``, ``skill.png`` and ``summary.csv`` into ``output``."""
    from ..analysis import replay_plot as rp
    from ..analysis.prediction_skill import skill_by_horizon

    data = load_replay_bag(bag)
    out = Path(output)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BagError(f"cannot create the output directory {out}: {exc.strerror or exc}") from None
    window = default_window(data) if window_s is None else window_s
    span = (data.end_ns - data.start_ns) / NS
    if window[0] >= span:
        raise BagError(f"--window {window[0]:g},{window[1]:g} starts after the end of the bag ({span:.1f} s long)")
    ready = data.first_band_ns()
    truth_end = max(int(s.t_ns[-1]) for s in data.truth.values())
    # the skill once the forecast runs (from the first band); a bag too short for bands: all of it
    t_min = ready if ready is not None and ready < truth_end - 20 * NS else data.start_ns
    quantities = data.quantities
    skills = {q.name: skill_by_horizon(data.predictions[q.name], data.truth[q.name], t_min_ns=t_min)
              for q in quantities if q.name in data.predictions}
    rows = rp.summary_rows(quantities, data.truth, skills, t_min_ns=t_min)
    title = _title(data)
    shown = [rp.BY_NAME[n] for n in rp.TIME_SERIES if n in data.truth]
    shown += data.midship_section_quantities(rp.SECTION_TIME_SERIES)
    w_ns = (data.start_ns + int(window[0] * NS), data.start_ns + int(window[1] * NS))
    figures = [out / "time_series.png", out / "spectra.png", out / "skill.png"]
    rp.time_series_figure(shown, data.truth, data.nowcast, data.predictions, data.start_ns, w_ns, figures[0],
                          f"Predictions against the exact response — {title}", elevation=data.elevation)
    rp.spectra_figure(shown, data.truth, data.elevation, t_min, figures[1],
                      f"Spectra of the wave elevation and the response (Welch) — {title}")
    rp.skill_figure(quantities, skills, figures[2], f"Prediction skill and ±2σ band coverage — {title}")
    csv_path = out / "summary.csv"
    rp.write_summary_csv(rows, csv_path)
    return PlotResult(figures, csv_path, rows, window, rp.format_summary(rows))
