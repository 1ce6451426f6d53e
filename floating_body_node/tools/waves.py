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

__all__ = ["TOPIC", "TYPE_NAME", "DEFAULT_START", "WaveRecord", "SensorRecord", "Probe", "parse_probe",
           "parse_start_time", "ramp_in", "regular_record", "jonswap_record", "csv_record", "write_wave_bag"]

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
    return WaveRecord(first.t_s, first.elevation_m, settings, first.stamps_ns, sensors)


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
    return WaveRecord(record.t_s, faded(record.t_s, record.elevation_m), settings, record.stamps_ns, sensors)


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
    return _with_probes(WaveRecord(t, eta, settings, _grid_ns(len(t), rate_hz)), components, probes, rate_hz,
                        duration_s, depth_m)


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
    return _with_probes(WaveRecord(t, eta, settings, _grid_ns(len(t), rate_hz)), components, probes, rate_hz,
                        duration_s, depth_m)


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
                   extra_settings: dict[str, str] | None = None) -> int:
    """
    Write ``record`` to the bag directory ``output`` (zstd chunks); returns the number of messages.

    The first sample is stamped ``start_ns`` (default :data:`DEFAULT_START`) and sample ``j``
    ``start_ns + offset_j``; ``log_time`` = the stamp.
    """
    from ..bag.cdr import serialize
    from ..bag.writer import BagWriter
    from ..node.conversions import elevation_message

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
    with BagWriter(output, compression="zstd", flush_interval_s=0.0, custom_data=custom) as bag:
        bag.add_topic(TOPIC, TYPE_NAME)
        for j in order.tolist():
            s_ = sensors[which[j]]
            t_ns = start + int(stamps[j])
            z = float(s_.elevation_m[index[j]])
            bag.write(TOPIC, serialize(elevation_message(t_ns, z, s_.name, s_.x_m, s_.y_m)), t_ns)
    return len(order)
