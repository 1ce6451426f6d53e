"""
A live stream of wave-elevation samples onto the simulator's time grid: checks, resampling, gaps.

Samples arrive with their own stamps and rate (a wave probe at 10 Hz, a radar
at 2 Hz, a replayed bag); the simulator steps on a fixed grid
``t_k = t_0 + k dt``.  Each accepted sample closes the grid points between the
previous sample and itself, with the elevation interpolated linearly between
the two (the sea has nothing above ~0.5 Hz that a 10 Hz probe could alias).

What is refused, and why (each counted by reason, none changes the state): the
rules of :mod:`.input_checks` that every input shares (undecodable bytes and
invalid stamps, reported by the caller; a stamp far from the node's clock, or
later than its arrival allows; a stamp at or before the previous accepted one;
a consistent run of either re-acquires a sensor whose clock was reset), and
the elevation's own:

- a value that is not finite (NaN, inf);
- a value beyond ``max_elevation_m`` from calm water (no physical sea: a
  sensor fault, a wrong unit);
- a frame other than the expected one (when one is set).

A gap (no accepted sample for longer than ``gap_bridge_s``) cannot be
bridged honestly: the stream reports it and restarts its grid at the new
sample; the caller re-initialises the simulator (the motions then start from
rest and are a transient for a while).  A re-acquisition restarts the grid the
same way.  Shorter gaps are bridged by the linear interpolation, and counted.

Every accepted sample is reported with its own stamp (:attr:`StreamUpdate.sample_ns`),
whether or not it closes a grid point: with jittered stamps, or a sensor faster
than the step, some samples close none (the caller still answers them).

Times are integer nanoseconds (as ROS stamps), elevations metres.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from .errors import FloatingBodyError
from .input_checks import InputStatistics, Rejection, StampRules

__all__ = ["ElevationStream", "StreamUpdate", "Rejection", "InputStatistics"]


@dataclass(frozen=True)
class StreamUpdate:
    """
    What one sample did: new grid points (times [ns], elevations [m]), or why it was refused.

    ``sample_ns`` is the accepted sample's own stamp (None if refused); the
    grid points are those after the previous sample up to it (none if it fell
    between two grid points).
    """

    times_ns: tuple[int, ...] = ()
    elevations: tuple[float, ...] = ()
    rejected: Rejection | None = None
    restarted: bool = False         # the grid (re)started at this sample (first sample, gap, re-acquisition)
    gap_s: float = 0.0              # the interval before this sample if it was a gap or a bridged hole
    sample_ns: int | None = None
    reacquired: bool = False        # the restart re-acquired a sensor whose clock jumped back


class ElevationStream:
    """
    Checks elevation samples and resamples them onto the grid ``t_0 + k dt``.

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
    stamp_tolerance_s, reacquire_samples
        The stamp rules of :class:`.input_checks.StampRules`.

    """

    def __init__(self, dt: float, *, gap_bridge_s: float = 2.0, max_elevation_m: float = 20.0,
                 expected_frame: str = "", stamp_tolerance_s: float = 0.0, reacquire_samples: int = 5) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise FloatingBodyError(f"time step must be positive [s], found {dt}")
        self.dt_ns = int(round(dt * 1e9))
        if abs(self.dt_ns - dt * 1e9) > 1e-3:
            raise FloatingBodyError(f"time step {dt} s is not a whole number of nanoseconds")
        self.rules = StampRules("wave_elevation", stamp_tolerance_s=stamp_tolerance_s, gap_bridge_s=gap_bridge_s,
                                reacquire_samples=reacquire_samples)
        self.max_elevation_m = float(max_elevation_m)
        self.expected_frame = expected_frame
        self.grid_steps = 0
        self._t0_ns: int | None = None
        self._k_next = 0                  # next grid index to produce
        self._last_z = 0.0
        self._intervals: deque[int] = deque(maxlen=64)
        self._arrivals: deque[int] = deque(maxlen=256)

    @property
    def stats(self) -> InputStatistics:
        """The input's counters (:class:`.input_checks.InputStatistics`)."""
        return self.rules.stats

    @property
    def gap_bridge_s(self) -> float:
        """Longest interval bridged by interpolation [s]."""
        return self.rules.gap_bridge_s

    def configure(self, *, gap_bridge_s: float, max_elevation_m: float, stamp_tolerance_s: float,
                  reacquire_samples: int) -> None:
        """Apply new settings (a parameter change), keeping the stream's state."""
        self.rules.configure(stamp_tolerance_s=stamp_tolerance_s, gap_bridge_s=gap_bridge_s,
                             reacquire_samples=reacquire_samples)
        self.max_elevation_m = float(max_elevation_m)

    def check_settings(self) -> None:
        """Raise :class:`FloatingBodyError` on settings no stream can use."""
        if not (math.isfinite(self.max_elevation_m) and self.max_elevation_m > 0):
            raise FloatingBodyError(f"max elevation must be positive [m], found {self.max_elevation_m}")

    def refuse(self, reason: Rejection, detail: str = "", arrival_ns: int | None = None) -> StreamUpdate:
        """
        Count a refused message.

        ``arrival_ns`` is its arrival, if not counted yet; the caller's for one refused before it became a
        sample: undecodable, an invalid stamp.
        """
        if arrival_ns is not None:
            self._arrivals.append(arrival_ns)
        return StreamUpdate(rejected=self.rules.refuse(reason, detail))

    @property
    def started(self) -> bool:
        """True once a sample was accepted."""
        return self._t0_ns is not None

    @property
    def last_time_ns(self) -> int | None:
        """Stamp of the last accepted sample."""
        return self.rules.last_ns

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
        """Return the samples received (accepted or not) per second over the last ``window_s`` of ``now_ns``."""
        lo = now_ns - int(window_s * 1e9)
        return sum(1 for t in self._arrivals if t >= lo) / window_s

    def add(self, t_ns: int, elevation_m: float, frame_id: str = "", arrival_ns: int | None = None
            ) -> StreamUpdate:
        """Take one sample; return the grid points it closes, or why it was refused."""
        if arrival_ns is not None:
            self._arrivals.append(arrival_ns)
        z = float(elevation_m)
        rules = self.rules
        if self.expected_frame and frame_id and frame_id != self.expected_frame:
            return self.refuse(Rejection.WRONG_FRAME, f"wave_elevation frame '{frame_id}', expected "
                               f"'{self.expected_frame}'")
        if not math.isfinite(z):
            return self.refuse(Rejection.NOT_FINITE, f"wave_elevation z = {z}")
        if abs(z) > self.max_elevation_m:
            return self.refuse(Rejection.OUT_OF_RANGE, f"wave_elevation z = {z:g} m beyond max_elevation = "
                               f"{self.max_elevation_m:g} m")
        reason, reacquired = rules.check(t_ns, arrival_ns)
        if reason is not None:
            return StreamUpdate(rejected=reason)
        last = rules.last_ns
        rules.accept(t_ns, arrival_ns)
        if last is None or reacquired:
            self._intervals.clear()
            return self._restart(t_ns, z, 0.0, reacquired)
        interval = t_ns - last
        gap_s = interval * 1e-9
        if gap_s > rules.gap_bridge_s:
            rules.gap(gap_s)
            self._intervals.clear()
            return self._restart(t_ns, z, gap_s, False)
        typical = self.typical_interval_s()
        bridged = math.isfinite(typical) and gap_s > 1.5 * typical
        if bridged:
            rules.bridged(gap_s)
        else:
            self._intervals.append(interval)
        # grid points t_k with last < t_k <= t
        t0, dt = self._t0_ns, self.dt_ns
        k_last = (t_ns - t0) // dt
        times, values = [], []
        z_prev = self._last_z
        for k in range(self._k_next, k_last + 1):
            tk = t0 + k * dt
            frac = (tk - last) / interval
            times.append(tk)
            values.append(z_prev + frac * (z - z_prev))
        self._k_next = max(self._k_next, k_last + 1)
        self._last_z = z
        self.grid_steps += len(times)
        return StreamUpdate(tuple(times), tuple(values), gap_s=gap_s if bridged else 0.0, sample_ns=t_ns)

    def _restart(self, t_ns: int, z: float, gap_s: float, reacquired: bool) -> StreamUpdate:
        self._t0_ns = t_ns
        self._k_next = 1
        self._last_z = z
        self.grid_steps += 1
        return StreamUpdate((t_ns,), (z,), restarted=True, gap_s=gap_s, sample_ns=t_ns, reacquired=reacquired)
