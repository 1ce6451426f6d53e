"""
``floating-body waves``: a rosbag2-layout MCAP bag of wave elevation at the vessel's origin or at wave buoys.

One topic, ``/wave_elevation`` (``geometry_msgs/msg/PointStamped``: ``header.stamp`` = the
sample time, ``point.z`` = the elevation [m], ``point.x``, ``point.y`` where it was measured,
``header.frame_id`` the sensor's name), the node's input.  Without probes the bag holds one
sensor at the origin (named by ``--frame``); ``--probe NAME,X,Y[,RATE]`` (repeatable) gives
the sensors instead, each at its own rate, their samples in stamp order, the elevation there
by linear dispersion (``--depth``), and ``--spreading S`` makes the sea short-crested.  The
samples come from :mod:`..core.waves` (a regular wave or a JONSWAP sea) or from a CSV
file of time [s] and elevation [m], which is how measured records arrive.  The wave
heading (which does not change the elevation at the origin) and the sea-state settings
are stored in the bag's ``metadata.yaml`` ``custom_data``.

The bag is deterministic: the stamps start at a fixed epoch unless told otherwise,
``log_time`` = ``publish_time`` = the stamp, and chunks are closed by size only (never by
the wall clock), so the same arguments give the same bytes.
"""

from __future__ import annotations

import csv
import datetime as _dt
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.errors import FloatingBodyError

__all__ = ["TOPIC", "TYPE_NAME", "DEFAULT_START", "WaveRecord", "SensorRecord", "MotionRecord", "Probe",
           "parse_probe", "parse_start_time", "ramp_in", "regular_record", "jonswap_record", "csv_record",
           "truth_motions", "TRUTH_MEASURED", "write_wave_bag"]

TOPIC = "/wave_elevation"
TYPE_NAME = "geometry_msgs/msg/PointStamped"
#: Stamp of the first sample unless ``--start-time`` says otherwise (fixed, so bags are reproducible).
DEFAULT_START = "2026-01-01T00:00:00Z"
NS = 1_000_000_000


class WaveBagError(FloatingBodyError):
    """A wave bag cannot be made from these settings or this CSV file (the message says why)."""


@dataclass
class SensorRecord:
    """One wave sensor's samples: its name and position [m], times [s], elevations [m], offsets [ns]."""

    name: str
    x_m: float
    y_m: float
    t_s: np.ndarray
    elevation_m: np.ndarray
    stamps_ns: np.ndarray


@dataclass
class WaveRecord:
    """
    Samples to write: times [s] from the start, elevations [m], and what made them.

    ``sensors`` (with probes): every sensor's samples; ``t_s`` and
    ``elevation_m`` are then the first one's.
    """

    t_s: np.ndarray
    elevation_m: np.ndarray
    settings: dict[str, str] = field(default_factory=dict)
    stamps_ns: np.ndarray | None = None   # exact offsets [ns] from the start, if known
    sensors: list[SensorRecord] | None = None
    components: object = None             # the sea (:class:`..core.waves.WaveComponents`) if generated


@dataclass
class MotionRecord:
    """Joint states to write on ``topic`` (``sensor_msgs/msg/JointState``): offsets [ns], names, positions."""

    topic: str
    frame_id: str
    names: tuple[str, ...]
    stamps_ns: np.ndarray
    positions: np.ndarray                 # (n, len(names))


@dataclass(frozen=True)
class Probe:
    """A wave sensor to write: name, position in the earth frame [m], rate [Hz] (None: the record's)."""

    name: str
    x_m: float
    y_m: float
    rate_hz: float | None = None


def parse_probe(text: str) -> Probe:
    """``NAME,X,Y[,RATE]`` (``--probe``): a sensor named NAME at (X, Y) [m], sampled at RATE [Hz]."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (3, 4) or not parts[0]:
        raise WaveBagError(f"--probe {text!r}: give NAME,X,Y or NAME,X,Y,RATE (x, y in metres in the earth "
                           "frame, x forward, y to port; the rate in Hz)")
    try:
        values = [float(v) for v in parts[1:]]
    except ValueError:
        raise WaveBagError(f"--probe {text!r}: X, Y and RATE must be numbers") from None
    if not all(math.isfinite(v) for v in values) or (len(values) == 3 and not values[2] > 0):
        raise WaveBagError(f"--probe {text!r}: X, Y must be finite and RATE positive")
    return Probe(parts[0], values[0], values[1], values[2] if len(values) == 3 else None)


def _probe_records(components, probes: list[Probe], rate_hz: float, duration_s: float, depth_m: float
                   ) -> list[SensorRecord]:
    from ..core.waves import sample

    names = [p.name for p in probes]
    if len(set(names)) != len(names):
        raise WaveBagError(f"--probe names must differ, found {names}")
    out = []
    for p in probes:
        rate = rate_hz if p.rate_hz is None else p.rate_hz
        t, eta = sample(components, rate, duration_s, x_m=p.x_m, y_m=p.y_m, depth_m=depth_m)
        out.append(SensorRecord(p.name, p.x_m, p.y_m, t, eta, _grid_ns(len(t), rate)))
    return out


def _with_probes(record: WaveRecord, components, probes, rate_hz, duration_s, depth_m) -> WaveRecord:
    if not probes:
        return record
    sensors = _probe_records(components, list(probes), rate_hz, duration_s, depth_m)
    settings = dict(record.settings, probes=" ".join(f"{p.name}:{p.x_m:g}:{p.y_m:g}:{p.rate_hz or rate_hz:g}"
                                                     for p in probes), water_depth_m=repr(float(depth_m)))
    first = sensors[0]
    return WaveRecord(first.t_s, first.elevation_m, settings, first.stamps_ns, sensors, record.components)


def ramp_in(record: WaveRecord, ramp_s: float) -> WaveRecord:
    """
    Return the record faded in over its first ``ramp_s`` seconds, ``(1 - cos(pi t / ramp_s)) / 2``.

    A wave that starts at full height sets the lightly damped modes ringing
    (the pendulum and gamma-roll modes decay over hundreds of seconds); a
    smooth start excites them far less, so a regular-wave run reaches its
    steady state sooner.
    """
    if not (math.isfinite(ramp_s) and ramp_s >= 0):
        raise WaveBagError(f"--ramp must be >= 0 [s], found {ramp_s}")
    if ramp_s == 0:
        return record

    def faded(t_s, values):
        t = t_s - record.t_s[0]
        return values * np.where(t < ramp_s, 0.5 * (1.0 - np.cos(np.pi * np.minimum(t, ramp_s) / ramp_s)), 1.0)

    settings = dict(record.settings, ramp_s=repr(float(ramp_s)))
    sensors = None if record.sensors is None else [
        SensorRecord(s.name, s.x_m, s.y_m, s.t_s, faded(s.t_s, s.elevation_m), s.stamps_ns) for s in record.sensors]
    return WaveRecord(record.t_s, faded(record.t_s, record.elevation_m), settings, record.stamps_ns, sensors,
                      record.components)


#: What ``--truth-measure`` measures unless told: what a crane vessel's MRU and wire-angle sensor give.
TRUTH_MEASURED = ("heave", "roll", "pitch", "wire_angle_x", "wire_angle_y")


def truth_motions(record: WaveRecord, params: dict, error, *, channels=TRUTH_MEASURED, rate_hz: float = 10.0,
                  noise_factor: float = 1.0, seed: int = 0) -> list[MotionRecord]:
    """
    Return the measured motions of a real vessel that differs from the model by ``error``, and its true motions.

    The real vessel (:func:`..core.model_error.vessel_with_error`, the model of ``params``: its
    database, damping, station keeping) answers the sea of ``record`` at the origin exactly: in its
    steady state, or from rest if the record is faded in.  ``channels`` of it are sampled at
    ``rate_hz`` with white noise of ``noise_factor`` times the node's noise for them
    (``motion_*_noise``, ``wire_angle_noise``), on ``/measured_motions``; the modes and the
    channels without noise go on ``/truth_motions``.
    """
    from ..core.database import load_database
    from ..core.model import case_from_database
    from ..core.model_error import measured_motions, vessel_with_error
    from ..core.radiation.cache import fitted_radiation
    from ..core.simulator import steady_sea_run
    from ..core.waves import sample
    from ..node.motion_inputs import channels_of
    from ..resources import resolve_database

    comps = record.components
    if comps is None:
        raise WaveBagError("--truth-* needs a generated sea (--regular or --jonswap): a CSV record has no sea to "
                           "answer from")
    if getattr(comps, "direction_deg", None) is not None:
        raise WaveBagError("--truth-* needs a long-crested sea (no --spreading)")
    if not (math.isfinite(noise_factor) and noise_factor >= 0):
        raise WaveBagError(f"--truth-noise must be >= 0, found {noise_factor}")
    db = load_database(resolve_database(params["database"]))
    radiation = fitted_radiation(db)
    dt = params["time_step"]
    options = dict(extra_damping=params["extra_damping"], dt=dt, heading_deg=float(comps.heading_deg))
    if params.get("station_keeping_stiffness") is not None:
        options["station_keeping"] = params["station_keeping_stiffness"]
    try:
        real = vessel_with_error(db, radiation, error, **options)
    except FloatingBodyError as exc:
        raise WaveBagError(f"--truth-*: {exc}") from None
    duration = float(record.t_s[-1] - record.t_s[0]) + dt
    n = int(round(duration / dt))
    ramp = float(record.settings.get("ramp_s", 0.0))
    if ramp > 0:
        pad = real.excitation.n_taps
        t, eta = sample(comps, 1 / dt, (n + pad) * dt)
        eta = eta * np.where(t < ramp, 0.5 * (1.0 - np.cos(np.pi * np.minimum(t, ramp) / ramp)), 1.0)
        outputs = real.simulate_elevation(eta, fast=True)[:n]
    else:
        outputs = steady_sea_run(real, comps, n * dt)
    names = real.output_names
    noise_of = {c.name: c.noise_std for c in channels_of(real, case_from_database(db), params)}
    missing = [c for c in channels if c not in names]
    if missing:
        raise WaveBagError(f"--truth-measure: no output {', '.join(missing)}; outputs are {', '.join(names)}")
    times = np.arange(n) * dt
    noise = [noise_factor * noise_of[c] for c in channels]
    t_meas, values = measured_motions(times, outputs, names, channels, rate_hz, noise, seed)
    stamps = np.round(t_meas * NS).astype(np.int64)
    true_names = tuple(dict.fromkeys(list(db.dof_names) + list(channels)))
    rows = np.round(t_meas / dt).astype(int)
    true_values = outputs[np.ix_(rows, [names.index(c) for c in true_names])]
    frame = params["body_frame"]
    return [MotionRecord("/measured_motions", frame, tuple(channels), stamps, values),
            MotionRecord("/truth_motions", frame, true_names, stamps, true_values)]


def parse_start_time(text: str) -> int:
    """
    Nanoseconds since the epoch of an ISO 8601 time (``2026-01-01T00:00:00Z``) or of seconds.

    A time without a zone is taken as UTC.
    """
    try:
        return int(round(float(text) * NS))
    except ValueError:
        pass
    try:
        when = _dt.datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
    except ValueError:
        raise WaveBagError(f"--start-time {text!r} is neither an ISO 8601 time "
                           f"(e.g. {DEFAULT_START}) nor seconds since the epoch") from None
    if when.tzinfo is None:
        when = when.replace(tzinfo=_dt.timezone.utc)
    delta = when - _dt.datetime(1970, 1, 1, tzinfo=_dt.timezone.utc)
    ns = (delta.days * 86400 + delta.seconds) * NS + delta.microseconds * 1000
    if ns < 0:
        raise WaveBagError(f"--start-time {text!r} is before 1970: bag times must be >= 0")
    return ns


def _grid_ns(n: int, rate_hz: float) -> np.ndarray:
    """Offsets [ns] of ``n`` samples at ``rate_hz``: ``round(j 1e9 / rate)``, exact integers."""
    return np.array([int(round(j * NS / rate_hz)) for j in range(n)], dtype=np.int64)


def regular_record(amplitude: float, omega: float, heading_deg: float, rate_hz: float,
                   duration_s: float, *, probes=(), depth_m: float = math.inf) -> WaveRecord:
    """
    ``eta(t) = amplitude cos(omega t)`` sampled at ``rate_hz`` for ``duration_s`` (:func:`..core.waves.sample`).

    It is sampled at each of ``probes`` (:class:`Probe`) if given.
    """
    from ..core.waves import regular_wave, sample

    components = regular_wave(amplitude, omega, heading_deg)
    t, eta = sample(components, rate_hz, duration_s)
    settings = {"wave_kind": "regular", "amplitude_m": repr(float(amplitude)),
                "omega_rad_s": repr(float(omega)), "period_s": repr(2 * math.pi / float(omega))}
    return _with_probes(WaveRecord(t, eta, settings, _grid_ns(len(t), rate_hz), components=components), components,
                        probes, rate_hz, duration_s, depth_m)


def jonswap_record(hs: float, tp: float, gamma: float, seed: int, heading_deg: float, rate_hz: float,
                   duration_s: float, *, probes=(), spreading_s: float = 0.0, depth_m: float = math.inf
                   ) -> WaveRecord:
    """
    Return a JONSWAP record (:func:`..core.waves.jonswap_components`, resolved for ``duration_s``).

    It is short-crested with ``spreading_s`` > 0 (cos-2s); at each of ``probes`` (:class:`Probe`) if given.
    """
    from ..core.waves import jonswap_components, sample

    components = jonswap_components(hs, tp, gamma, heading_deg, seed, duration_hint=duration_s,
                                    spreading_s=spreading_s)
    t, eta = sample(components, rate_hz, duration_s)
    settings = {"wave_kind": "jonswap", "hs_m": repr(float(hs)), "tp_s": repr(float(tp)),
                "gamma": repr(float(gamma)), "seed": str(int(seed)),
                "n_components": str(components.n_components),
                "omega_min_rad_s": repr(float(components.omega.min())),
                "omega_max_rad_s": repr(float(components.omega.max()))}
    if spreading_s:
        settings["spreading_s"] = repr(float(spreading_s))
    return _with_probes(WaveRecord(t, eta, settings, _grid_ns(len(t), rate_hz), components=components), components,
                        probes, rate_hz, duration_s, depth_m)


def _is_number_row(cells: list[str]) -> bool:
    try:
        [float(c) for c in cells[:2]]
    except ValueError:
        return False
    return bool(cells)


def csv_record(path: str | Path) -> WaveRecord:
    """
    Read the samples of a CSV file: a header line, then rows of time [s], elevation [m].

    Times are seconds from the bag's start time (a record that starts at 0 or at any other
    value); they must increase strictly.  Extra columns are ignored.

    Raises
    ------
    WaveBagError
        Naming the line of the first bad row (missing column, not a number, NaN or
        infinite value, time not after the previous one), or if the file has no data.

    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise WaveBagError(f"cannot read CSV file {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise WaveBagError(f"{path} is not a text (UTF-8) CSV file") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise WaveBagError(f"{path} is empty: expected a header line (e.g. 'time_s,elevation_m') "
                           "then rows of time [s], elevation [m]")
    header = [h.strip() for h in rows[0]]
    if _is_number_row(header):
        raise WaveBagError(f"{path} line 1 is numbers ({','.join(header)}): the file must start with a "
                           "header line, e.g. 'time_s,elevation_m'")
    times: list[float] = []
    values: list[float] = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) < 2:
            raise WaveBagError(f"{path} line {line_no}: expected 2 columns (time [s], elevation [m]), "
                               f"found {len(row)}: {','.join(row)!r}")
        try:
            t, z = float(row[0]), float(row[1])
        except ValueError:
            raise WaveBagError(f"{path} line {line_no}: {','.join(row[:2])!r} is not two numbers "
                               "(time [s], elevation [m])") from None
        if not (math.isfinite(t) and math.isfinite(z)):
            raise WaveBagError(f"{path} line {line_no}: time {row[0].strip()!r}, elevation {row[1].strip()!r}: "
                               "NaN or infinite values are not allowed (remove or fill the gap)")
        if times and t <= times[-1]:
            raise WaveBagError(f"{path} line {line_no}: time {t:g} s is not after the previous "
                               f"sample's {times[-1]:g} s: times must increase strictly")
        times.append(t)
        values.append(z)
    if not times:
        raise WaveBagError(f"{path} has a header but no data rows")
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    settings = {"wave_kind": "csv", "source_csv": path.name, "source_sha256": digest,
                "csv_columns": ",".join(header[:2])}
    t_arr = np.array(times)
    offsets = np.array([int(round((t - times[0]) * NS)) for t in times], dtype=np.int64)
    return WaveRecord(t_arr, np.array(values), settings, offsets)


def write_wave_bag(output: str | Path, record: WaveRecord, *, heading_deg: float = 90.0,
                   start_ns: int | None = None, frame_id: str = "world", rate_hz: float | None = None,
                   extra_settings: dict[str, str] | None = None, motions: list[MotionRecord] | None = None) -> int:
    """
    Write ``record`` to the bag directory ``output`` (zstd chunks); returns the number of messages.

    The first sample is stamped ``start_ns`` (default :data:`DEFAULT_START`) and sample ``j``
    ``start_ns + offset_j``; ``log_time`` = the stamp.  ``motions`` (:func:`truth_motions`) are
    written among the samples in stamp order, after the samples of the same stamp.
    """
    from ..bag.cdr import serialize
    from ..bag.writer import BagWriter
    from ..node.conversions import elevation_message, joint_state_cdr

    start = parse_start_time(DEFAULT_START) if start_ns is None else int(start_ns)
    offsets = record.stamps_ns
    if offsets is None:
        offsets = np.array([int(round((t - record.t_s[0]) * NS)) for t in record.t_s], dtype=np.int64)
    if not math.isfinite(heading_deg):
        raise WaveBagError(f"--heading {heading_deg!r} must be a finite number of degrees")
    custom = {"created_by": "floating-body waves", "wave_heading_deg": repr(float(heading_deg)),
              "frame_id": frame_id, "start_time_ns": str(start), "samples": str(len(offsets))}
    if rate_hz is not None:
        custom["rate_hz"] = repr(float(rate_hz))
    custom.update(record.settings)
    custom.update(extra_settings or {})
    # flush_interval_s=0: chunks close on size only, never on the wall clock (reproducible bytes)
    sensors = record.sensors or [SensorRecord(frame_id, 0.0, 0.0, record.t_s, record.elevation_m, offsets)]
    # every sensor's samples in stamp order (a tie: in the sensors' order)
    stamps = np.concatenate([s.stamps_ns for s in sensors])
    which = np.concatenate([np.full(len(s.stamps_ns), i) for i, s in enumerate(sensors)])
    index = np.concatenate([np.arange(len(s.stamps_ns)) for s in sensors])
    order = np.lexsort((which, stamps))
    custom["samples"] = str(len(order))
    if record.sensors:
        custom["frame_id"] = " ".join(s.name for s in sensors)
    motions = motions or []
    n_sensors = len(sensors)
    if motions:
        stamps = np.concatenate([stamps] + [m.stamps_ns for m in motions])
        which = np.concatenate([which] + [np.full(len(m.stamps_ns), n_sensors + i) for i, m in enumerate(motions)])
        index = np.concatenate([index] + [np.arange(len(m.stamps_ns)) for m in motions])
        order = np.lexsort((which, stamps))
    with BagWriter(output, compression="zstd", flush_interval_s=0.0, custom_data=custom) as bag:
        bag.add_topic(TOPIC, TYPE_NAME)
        for m in motions:
            bag.add_topic(m.topic, "sensor_msgs/msg/JointState")
        for j in order.tolist():
            t_ns = start + int(stamps[j])
            if which[j] >= n_sensors:
                m = motions[which[j] - n_sensors]
                bag.write(m.topic, joint_state_cdr(t_ns, m.frame_id, m.names, m.positions[index[j]]), t_ns)
                continue
            s_ = sensors[which[j]]
            z = float(s_.elevation_m[index[j]])
            bag.write(TOPIC, serialize(elevation_message(t_ns, z, s_.name, s_.x_m, s_.y_m)), t_ns)
    return len(order)
