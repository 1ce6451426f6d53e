"""A live stream of wave-elevation samples onto the simulator's time grid: checks, resampling, gaps.

Samples arrive with their own stamps and rate (a wave probe at 10 Hz, a radar
at 2 Hz, a replayed bag); the simulator steps on a fixed grid
``t_k = t_0 + k dt``.  Each accepted sample closes the grid points between the
previous sample and itself, with the elevation interpolated linearly between
the two (the sea has nothing above ~0.5 Hz that a 10 Hz probe could alias).

What is refused, and why (each counted, none changes the state):

- a value that is not finite (NaN, inf);
- a value beyond ``max_elevation_m`` from calm water (no physical sea: a
  sensor fault, a wrong unit);
- a stamp at or before the previous accepted one (repeated or out of order:
  the past is already simulated);
- a frame other than the expected one (when one is set).

A gap (no accepted sample for longer than ``gap_bridge_s``) cannot be
bridged honestly: the stream reports it and restarts its grid at the new
sample; the caller re-initialises the simulator (the motions then start from
rest and are a transient for a while).  Shorter gaps are bridged by the
linear interpolation, and counted.

Times are integer nanoseconds (as ROS stamps), elevations metres.
"""

from __future__ import annotations

import enum
import math
from collections import Counter, deque
from dataclasses import dataclass, field

from .errors import FloatingBodyError


class Rejection(str, enum.Enum):
    """Why a sample was refused."""

    NOT_FINITE = "not_finite"
    OUT_OF_RANGE = "out_of_range"
    NOT_AFTER_PREVIOUS = "stamp_not_after_previous"
    WRONG_FRAME = "wrong_frame"


@dataclass(frozen=True)
class StreamUpdate:
    """What one sample did: new grid points (times [ns], elevations [m]), or why it was refused."""

    times_ns: tuple[int, ...] = ()
    elevations: tuple[float, ...] = ()
    rejected: Rejection | None = None
    restarted: bool = False         # the grid (re)started at this sample (first sample or after a gap)
    gap_s: float = 0.0              # the interval before this sample if it was a gap or a bridged hole


@dataclass
class StreamStatistics:
    """Counters for diagnostics."""

    accepted: int = 0
    grid_steps: int = 0
    rejected: Counter = field(default_factory=Counter)
    last_rejection: str = ""        # the reason of the latest refusal (a key of ``rejected``)
    gaps: int = 0                   # restarts after a gap
    bridged: int = 0                # holes longer than 1.5 typical intervals, bridged
    longest_gap_s: float = 0.0


class ElevationStream:
    """Checks elevation samples and resamples them onto the grid ``t_0 + k dt``.

    Parameters
    ----------
    dt
        Simulator time step [s].
    gap_bridge_s
        Longest interval between samples that is bridged by interpolation [s];
        a longer one restarts the grid.
    max_elevation_m
        Largest plausible |elevation| [m].
    expected_frame
        The frame id a sample must carry ("" accepts any; an empty frame id is always accepted).
    """

    def __init__(self, dt: float, *, gap_bridge_s: float = 2.0, max_elevation_m: float = 20.0,
                 expected_frame: str = "") -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise FloatingBodyError(f"time step must be positive [s], found {dt}")
        self.dt_ns = int(round(dt * 1e9))
        if abs(self.dt_ns - dt * 1e9) > 1e-3:
            raise FloatingBodyError(f"time step {dt} s is not a whole number of nanoseconds")
        self.gap_bridge_s = float(gap_bridge_s)
        self.max_elevation_m = float(max_elevation_m)
        self.expected_frame = expected_frame
        self.stats = StreamStatistics()
        self._t0_ns: int | None = None
        self._k_next = 0                  # next grid index to produce
        self._last_t_ns: int | None = None
        self._last_z = 0.0
        self._intervals: deque[int] = deque(maxlen=64)
        self._arrivals: deque[int] = deque(maxlen=256)

    def check_settings(self) -> None:
        """Raise :class:`FloatingBodyError` on settings no stream can use."""
        if not (math.isfinite(self.gap_bridge_s) and self.gap_bridge_s > 0):
            raise FloatingBodyError(f"gap bridge must be positive [s], found {self.gap_bridge_s}")
        if not (math.isfinite(self.max_elevation_m) and self.max_elevation_m > 0):
            raise FloatingBodyError(f"max elevation must be positive [m], found {self.max_elevation_m}")

    @property
    def started(self) -> bool:
        """True once a sample was accepted."""
        return self._t0_ns is not None

    @property
    def last_time_ns(self) -> int | None:
        """Stamp of the last accepted sample."""
        return self._last_t_ns

    @property
    def last_elevation(self) -> float:
        """Elevation of the last accepted sample [m]."""
        return self._last_z

    @property
    def latest_grid_time_ns(self) -> int | None:
        """Time of the latest grid point produced (the simulator's "now")."""
        if self._t0_ns is None or self._k_next == 0:
            return None
        return self._t0_ns + (self._k_next - 1) * self.dt_ns

    def typical_interval_s(self) -> float:
        """Median interval between the recent accepted samples [s] (nan before two samples)."""
        if not self._intervals:
            return float("nan")
        ordered = sorted(self._intervals)
        return ordered[len(ordered) // 2] * 1e-9

    def arrival_rate_hz(self, now_ns: int, window_s: float = 5.0) -> float:
        """Samples received (accepted or not) per second over the last ``window_s`` of ``now_ns``."""
        lo = now_ns - int(window_s * 1e9)
        return sum(1 for t in self._arrivals if t >= lo) / window_s

    def add(self, t_ns: int, elevation_m: float, frame_id: str = "", arrival_ns: int | None = None
            ) -> StreamUpdate:
        """Take one sample; return the grid points it closes, or why it was refused."""
        if arrival_ns is not None:
            self._arrivals.append(arrival_ns)
        z = float(elevation_m)
        reason = None
        if self.expected_frame and frame_id and frame_id != self.expected_frame:
            reason = Rejection.WRONG_FRAME
        elif not math.isfinite(z):
            reason = Rejection.NOT_FINITE
        elif abs(z) > self.max_elevation_m:
            reason = Rejection.OUT_OF_RANGE
        elif self._last_t_ns is not None and t_ns <= self._last_t_ns:
            reason = Rejection.NOT_AFTER_PREVIOUS
        if reason is not None:
            self.stats.rejected[reason.value] += 1
            self.stats.last_rejection = reason.value
            return StreamUpdate(rejected=reason)
        self.stats.accepted += 1
        if self._last_t_ns is None:
            return self._restart(t_ns, z, 0.0)
        interval = t_ns - self._last_t_ns
        gap_s = interval * 1e-9
        if gap_s > self.gap_bridge_s:
            self.stats.gaps += 1
            self.stats.longest_gap_s = max(self.stats.longest_gap_s, gap_s)
            self._intervals.clear()
            return self._restart(t_ns, z, gap_s)
        typical = self.typical_interval_s()
        bridged = math.isfinite(typical) and gap_s > 1.5 * typical
        if bridged:
            self.stats.bridged += 1
            self.stats.longest_gap_s = max(self.stats.longest_gap_s, gap_s)
        else:
            self._intervals.append(interval)
        # grid points t_k with last < t_k <= t
        t0, dt = self._t0_ns, self.dt_ns
        k_last = (t_ns - t0) // dt
        times, values = [], []
        t_prev, z_prev = self._last_t_ns, self._last_z
        for k in range(self._k_next, k_last + 1):
            tk = t0 + k * dt
            frac = (tk - t_prev) / interval
            times.append(tk)
            values.append(z_prev + frac * (z - z_prev))
        self._k_next = max(self._k_next, k_last + 1)
        self._last_t_ns, self._last_z = t_ns, z
        self.stats.grid_steps += len(times)
        return StreamUpdate(tuple(times), tuple(values), gap_s=gap_s if bridged else 0.0)

    def _restart(self, t_ns: int, z: float, gap_s: float) -> StreamUpdate:
        self._t0_ns = t_ns
        self._k_next = 1
        self._last_t_ns, self._last_z = t_ns, z
        self.stats.grid_steps += 1
        return StreamUpdate((t_ns,), (z,), restarted=True, gap_s=gap_s)
