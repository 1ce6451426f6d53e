"""
``floating-body plot``: read a replay (or recorded node) bag into arrays, draw the figures, print the table.

The bag holds the node's topics (:data:`..node.topics.OUTPUT_TOPICS`, prefixed
with ``/``) and the input ``/wave_elevation``.  What is read, per quantity of
:data:`..analysis.replay_plot.QUANTITIES`:

- the truth: ``/motions/confirmed`` (positions), ``/loads/confirmed`` (efforts),
  ``/payload/confirmed`` (positions), ``/sectional_loads/confirmed`` (efforts, a
  flexible hull's), each at its own stamp;
- the nowcast: ``/motions``, ``/loads``, ``/payload``, ``/sectional_loads``;
- the predictions: ``/prediction`` and ``/prediction/std`` (modes),
  ``/prediction/loads`` and ``/prediction/loads_std`` (loads and payload),
  ``/prediction/sectional_loads`` and ``_std``;
- for the operator's figure: the node's lift window of each prediction
  (``/lift_window``) and the payload mass it ran with (``/diagnostics``, the
  simulator's status).

Sectional loads become quantities of their own (:func:`..analysis.replay_plot.section_quantity`);
the figures show the moments of the section nearest midship.

Messages are decoded with :mod:`..bag.cdr_read` (fast, numpy); SI units
throughout; the figures convert to degrees and kN.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis.operator_plot import LIFT_OUTPUTS, LiftOutlook, LiftWindowRecord, lift_outlook
from ..analysis.prediction_skill import PredictionSet, Series
from ..analysis.replay_plot import QUANTITIES, Quantity, section_quantity
from ..bag.cdr_read import read_diagnostic_array, read_joint_state, read_joint_trajectory, read_point_stamped
from ..bag.errors import BagError
from ..bag.reader import BagReader
from ..core.lift import LiftThresholds

__all__ = ["ReplayData", "PlotResult", "load_replay_bag", "make_plots", "parse_window", "default_window",
           "default_at", "operator_outlook"]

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
    #: the node's lift window of each prediction (``/lift_window``), by stamp [ns], and its raw key-values
    lift_windows: dict[int, LiftWindowRecord] = field(default_factory=dict)
    lift_window_values: dict[int, dict[str, str]] = field(default_factory=dict)
    #: the simulator's status values (``/diagnostics``) over the bag, in stamp order: (stamp [ns], values)
    simulator_status: list[tuple[int, dict[str, str]]] = field(default_factory=list)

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


_STATUS_TOPICS = {"/lift_window", "/diagnostics"}


def _read_status(data: ReplayData, lift_windows: list, diagnostics: list) -> None:
    """Keep the node's lift window of each prediction and the simulator's status values."""
    for msg in lift_windows:
        for st in msg.status:
            if st.name.endswith("lift window"):
                v = st.values
                found = v.get("found") == "True"
                data.lift_windows[msg.stamp_ns] = LiftWindowRecord(
                    found, float(v.get("start_s", "nan")) if found else np.nan,
                    float(v.get("end_s", "nan")) if found else np.nan, float(v.get("confidence", "0")),
                    v.get("open_ended") == "True")
                data.lift_window_values[msg.stamp_ns] = dict(v)
    for msg in sorted(diagnostics, key=lambda m: m.stamp_ns):
        data.simulator_status += [(msg.stamp_ns, dict(st.values)) for st in msg.status
                                  if st.name.endswith("simulator")]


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
    wanted |= {t for pair in _PREDICTION_TOPICS.values() for t in pair} | {"/wave_elevation"} | _STATUS_TOPICS
    states: dict[str, list] = {t: [] for t in wanted}
    for topic, _type, data, _log in reader.messages(sorted(wanted & set(topics))):
        if topic == "/wave_elevation":
            states[topic].append(read_point_stamped(data))
        elif topic in _STATUS_TOPICS:
            states[topic].append(read_diagnostic_array(data))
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
    _read_status(data, states["/lift_window"], states["/diagnostics"])
    starts = [s.t_ns[0] for s in (data.elevation, *data.truth.values()) if len(s.t_ns)]
    ends = [s.t_ns[-1] for s in (data.elevation, *data.truth.values(), *data.nowcast.values()) if len(s.t_ns)]
    data.start_ns, data.end_ns = (int(min(starts)), int(max(ends))) if starts else (0, 0)
    return data


#: Length of the default time-series window [s], and how far after the first band it starts [s].
DEFAULT_WINDOW_S = 120.0
WARM_UP_MARGIN_S = 60.0


@dataclass
class PlotResult:
    """What :func:`make_plots` wrote, the table it printed, the operator's outlook and what it noted."""

    figures: list[Path]
    csv: Path
    rows: list[dict]
    window_s: tuple[float, float]
    table: str
    outlook: LiftOutlook | None = None
    at_s: float | None = None
    notes: list[str] = field(default_factory=list)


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


def default_at(data: ReplayData, window_s: tuple[float, float]) -> float:
    """
    Return the instant of the operator's figure [s from the bag start]: the middle of ``window_s``.

    Not before the first prediction with bands (the wave forecast is ready), nor the first prediction.
    """
    at = 0.5 * (window_s[0] + window_s[1])
    ready = data.first_band_ns()
    firsts = [ready] if ready is not None else []
    if LIFT_OUTPUTS[0] in data.predictions:
        firsts.append(int(data.predictions[LIFT_OUTPUTS[0]].stamps_ns[0]))
    return max([at] + [(t - data.start_ns) / NS for t in firsts])


#: The node's lift parameters (:mod:`..node.parameters`), as a bag may record them (custom_data, /lift_window).
_LIFT_PARAMETERS = ("lift_max_wire_angle_deg", "lift_max_dynamic_tension", "lift_min_duration", "lift_confidence")
#: g [m/s^2] when the database the bag names cannot be read (that of the bundled databases).
FALLBACK_G = 9.81


def _lift_thresholds(data: ReplayData, stamp_ns: int, params: dict, params_from: str) -> tuple[LiftThresholds, str]:
    """Return the lift limits of a prediction: those the bag records, else those of ``params``; and whence."""
    recorded = {**data.custom_data, **data.lift_window_values.get(stamp_ns, {})}
    values, sources = {}, []
    for name in _LIFT_PARAMETERS:
        try:
            values[name] = float(recorded[name]) if name in recorded else float(params[name])
        except ValueError:
            raise BagError(f"{data.path}: {name} = {recorded[name]!r} in the bag is not a number") from None
        where = "the bag" if name in recorded else params_from
        if where not in sources:
            sources.append(where)
    return (LiftThresholds(np.radians(values["lift_max_wire_angle_deg"]), values["lift_max_dynamic_tension"],
                           values["lift_min_duration"], values["lift_confidence"]), " and ".join(sources))


def _gravity(paths: list[str]) -> float:
    """Return g of the first of ``paths`` that is a readable database, else :data:`FALLBACK_G`."""
    from ..core.database import load_database
    from ..core.errors import FloatingBodyError

    for path in paths:
        if not path or not Path(path).is_file():
            continue
        try:
            return float(load_database(path).g)
        except FloatingBodyError:
            continue
    return FALLBACK_G


def _static_tension(data: ReplayData, stamp_ns: int, params: dict, params_from: str) -> tuple[float, str]:
    """Return ``m g`` [N] of a prediction, and whence: the bag's payload mass, ``params``', or the mean tension."""
    from ..resources import bundled_database

    status = [v for t, v in data.simulator_status if t <= stamp_ns and "payload_mass_kg" in v]
    database = [status[-1].get("database", "") if status else "", params.get("database") or str(bundled_database())]
    if status:
        mass, source = float(status[-1]["payload_mass_kg"]), "the payload mass in the bag's /diagnostics"
    elif params.get("payload_mass") is not None:
        mass, source = float(params["payload_mass"]), f"payload_mass of {params_from}"
    elif "wire_tension" in data.truth:
        return float(np.mean(data.truth["wire_tension"].values)), "the mean recorded wire tension (no payload mass)"
    else:
        raise BagError(f"{data.path}: no payload mass in the bag (/diagnostics) nor a recorded tension; give "
                       "--params with payload_mass")
    return mass * _gravity(database), source


def operator_outlook(data: ReplayData, at_s: float, params: dict | None = None,
                     params_from: str = "the package defaults") -> tuple[LiftOutlook, list[str]]:
    """
    Return the lift outlook of the prediction issued at or just before ``at_s`` [s from the bag start], and notes.

    The lift limits and the payload mass are the bag's if it records them, else those of
    ``params`` (the node's parameters; default :func:`..node.parameters.defaults`).

    Raises
    ------
    BagError
        If ``at_s`` is outside the bag or before its first prediction (the message gives the valid range),
        or the bag has no payload predictions (``wire_angle_x``, ``wire_angle_y``, ``wire_tension``).

    """
    from ..node.parameters import defaults

    params = defaults() if params is None else params
    missing = [name for name in LIFT_OUTPUTS if name not in data.predictions]
    if missing:
        raise BagError(f"{data.path}: /prediction/loads has no {', '.join(missing)} (no crane payload)")
    stamps = data.predictions[LIFT_OUTPUTS[0]].stamps_ns
    span = (data.end_ns - data.start_ns) / NS
    first, last = ((stamps[0] - data.start_ns) / NS, (stamps[-1] - data.start_ns) / NS)
    if not (np.isfinite(at_s) and first <= at_s <= span):
        where = "before the first prediction" if 0 <= at_s < first else "outside the bag"
        raise BagError(f"--at {at_s:g}: {where}; give {first:g} to {span:.1f} s from the start of the bag "
                       f"(predictions issued from {first:g} to {last:g} s)")
    asked = data.start_ns + int(round(at_s * NS))
    stamp = int(stamps[np.searchsorted(stamps, asked, side="right") - 1])
    lift, lift_from = _lift_thresholds(data, stamp, params, params_from)
    static, static_from = _static_tension(data, stamp, params, params_from)
    outlook = lift_outlook(data.predictions, data.truth, asked, lift, static, data.lift_windows)
    notes = [f"operator.png: lift limits from {lift_from}; m g = {static / 1e3:.1f} kN from {static_from}"]
    if outlook.window_source != "/lift_window":
        notes.append("operator.png: the bag has no /lift_window of that prediction; the window shaded is the one "
                     "its limits give")
    elif outlook.bands_ready and not _same_window(outlook.window, outlook.computed_window, outlook.offsets_s):
        notes.append(f"operator.png: the recorded /lift_window ({_window_span(outlook.window)}) differs from the one "
                     f"the limits give ({_window_span(outlook.computed_window)}): the node ran with other lift limits "
                     "or payload than those used here (--params)")
    return outlook, notes


def _same_window(a: LiftWindowRecord, b: LiftWindowRecord, offsets_s: np.ndarray) -> bool:
    """Return whether two lift windows agree to a step of the horizon (both absent, or start and end)."""
    step = float(offsets_s[1] - offsets_s[0]) if len(offsets_s) > 1 else 0.0
    if a.found != b.found:
        return False
    return not a.found or (abs(a.start_s - b.start_s) <= step + 1e-9 and abs(a.end_s - b.end_s) <= step + 1e-9)


def _window_span(w: LiftWindowRecord) -> str:
    return f"{w.start_s:g} to {w.end_s:g} s" if w.found else "none"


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


def make_plots(bag: str | Path, output: str | Path, window_s: tuple[float, float] | None = None,
               at_s: float | None = None, params_file: str | Path | None = None) -> PlotResult:
    """
    Read ``bag``, write ``time_series.png``, ``spectra.png``, ``skill.png``, ``operator.png`` and ``summary.csv``.

    Parameters
    ----------
    bag
        A replay's bag or a node's recording.
    output
        The directory to write into (made if needed).
    window_s
        The time-series window [s from the bag start] (default :func:`default_window`).
    at_s
        The instant of ``operator.png`` [s from the bag start]: the prediction issued at or just before it
        (default :func:`default_at`).
    params_file
        The node's parameter file, for the lift limits and payload mass a bag does not record (default: the
        package defaults).

    Returns
    -------
    PlotResult
        The files written, the table, the operator's outlook (None if the bag has no payload) and notes.

    Raises
    ------
    BagError
        On a bag the plots cannot use, a window or instant outside it.

    """
    from ..analysis import replay_plot as rp
    from ..analysis.operator_plot import operator_figure
    from ..analysis.prediction_skill import skill_by_horizon
    from ..node.parameters import load_parameter_file

    data = load_replay_bag(bag)
    params = None if params_file is None else load_parameter_file(params_file)
    out = Path(output)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BagError(f"cannot create the output directory {out}: {exc.strerror or exc}") from None
    window = default_window(data) if window_s is None else window_s
    span = (data.end_ns - data.start_ns) / NS
    if window[0] >= span:
        raise BagError(f"--window {window[0]:g},{window[1]:g} starts after the end of the bag ({span:.1f} s long)")
    # the operator's outlook first: a bad --at fails before any figure is drawn
    outlook, notes = None, []
    at = default_at(data, window) if at_s is None else at_s
    if all(name in data.predictions for name in LIFT_OUTPUTS):
        outlook, notes = operator_outlook(data, at, params, str(params_file) if params_file else
                                          "the package defaults")
    else:
        notes.append(f"operator.png skipped: {data.path} has no payload predictions (/prediction/loads without "
                     f"{', '.join(LIFT_OUTPUTS)})")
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
    if outlook is not None:
        figures.append(out / "operator.png")
        operator_figure(outlook, data.start_ns, figures[-1], title)
    csv_path = out / "summary.csv"
    rp.write_summary_csv(rows, csv_path)
    return PlotResult(figures, csv_path, rows, window, rp.format_summary(rows), outlook, at, notes)
