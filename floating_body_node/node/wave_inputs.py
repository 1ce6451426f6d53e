"""
The wave inputs checked: ``wave_elevation`` samples decoded, ``wave_forecast`` trajectories kept for the steps.

A ``wave_elevation`` message (``geometry_msgs/msg/PointStamped``: the stamp,
the sensor's frame id, its position x, y in the earth frame [m], the elevation
z [m]) is decoded here, its bytes or its object, and refused where it cannot be
a sample (counted on the reference's stream, by reason: the rules of
:mod:`..core.input_checks`); the stream then checks the sample itself
(:class:`..core.elevation_stream.ElevationStream`).  The node and the replay
decode with these functions, so both count alike.

A ``wave_forecast`` (``trajectory_msgs/msg/JointTrajectory``: the elevation at
times ahead of its stamp) is checked by its own stamp rules and kept
(:class:`ForecastInput`); the steps read it on the simulator's grid.

A sample after a gap longer than ``input_gap_bridge``, or one that re-acquires
the stream (a sensor's clock reset), restarts the vessel from rest
(:func:`restarts`, :func:`restart_cause`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..bag.errors import StampError
from ..core.elevation_stream import ElevationStream, StreamUpdate
from ..core.input_checks import Rejection, StampRules, valid_stamp
from . import conversions as cv

__all__ = ["ForecastInput", "decode_elevation", "restart_cause", "restarts"]

#: A decoded sample: (stamp [ns], elevation [m], frame id, x [m], y [m]).
Sample = tuple[int, float, str, float, float]


def decode_elevation(data: bytes, stream: ElevationStream, arrival_ns: int | None = None) -> Sample | None:
    """
    Decode a ``wave_elevation`` message's CDR bytes: (stamp [ns], elevation [m], frame id, x [m], y [m]), or None.

    None: the bytes are refused (counted on ``stream`` by reason: not a
    PointStamped, a stamp no sensor sends, a non-finite position).
    """
    try:
        t_ns, frame, x, y, z = cv.point_stamped_of_cdr(data)
    except StampError as exc:
        stream.refuse(Rejection.INVALID_STAMP, f"wave_elevation: {exc}", arrival_ns)
        return None
    except ValueError as exc:
        stream.refuse(Rejection.UNDECODABLE, f"wave_elevation: {exc}", arrival_ns)
        return None
    if not (math.isfinite(x) and math.isfinite(y)):
        stream.refuse(Rejection.NOT_FINITE, f"wave_elevation point x = {x}, y = {y}", arrival_ns)
        return None
    return t_ns, z, frame, x, y


def restarts(update: StreamUpdate) -> bool:
    """Whether an accepted sample restarts the vessel (after a gap, or a re-acquired stream)."""
    return update.restarted and (update.gap_s > 0 or update.reacquired)


def restart_cause(update: StreamUpdate, stream: ElevationStream) -> str:
    """Return why a sample of ``stream`` restarts the vessel (:func:`restarts`), for the log and /diagnostics."""
    if update.reacquired:
        return (f"re-acquired wave_elevation at stamp {update.sample_ns * 1e-9:.3f} s after "
                f"{stream.rules.reacquire_samples} consistent samples behind the stream (a sensor "
                "clock reset)")
    return (f"re-initialised after a {update.gap_s:.3g} s gap in wave_elevation (longer than "
            f"input_gap_bridge = {stream.gap_bridge_s} s)")


class ForecastInput:
    """
    The latest accepted ``wave_forecast``, its stamp rules and counters.

    Parameters
    ----------
    params
        The node's parameters (the stamp rules: ``stamp_tolerance``, ``input_gap_bridge``,
        ``reacquire_samples``; :meth:`..core.input_checks.StampRules.configure` for a change).

    """

    def __init__(self, params: dict[str, Any]) -> None:
        # the same rules as the samples' for the forecasts' stamps (each forecast after the previous one)
        self.rules = StampRules("wave_forecast", stamp_tolerance_s=params["stamp_tolerance"],
                                gap_bridge_s=params["input_gap_bridge"],
                                reacquire_samples=params["reacquire_samples"])
        self.received = 0
        self.latest: tuple[np.ndarray, np.ndarray] | None = None     # (times [ns], elevations [m])

    @property
    def rejected(self) -> int:
        """Forecasts refused so far, whatever the reason."""
        return sum(self.rules.stats.rejected.values())

    def take(self, msg, arrival_ns: int | None, max_elevation_m: float) -> None:
        """
        Keep a ``wave_forecast`` for the next steps (the rules of :mod:`..core.input_checks`).

        ``msg``: the message, or None if its bytes did not decode; ``max_elevation_m``: the samples'
        limit, the forecast's too.  Raises ValueError saying what is wrong with a refused one (counted
        by reason).
        """
        self.received += 1
        rules = self.rules

        def refused(reason: Rejection, detail: str) -> ValueError:
            rules.refuse(reason, f"wave_forecast: {detail}")
            return ValueError(rules.stats.last_detail)

        if msg is None:
            raise refused(Rejection.UNDECODABLE, "bytes that are not a JointTrajectory")
        stamp = msg.header.stamp
        if not valid_stamp(stamp.sec, stamp.nanosec):
            raise refused(Rejection.INVALID_STAMP, f"header.stamp sec = {stamp.sec}, nanosec = {stamp.nanosec}")
        try:
            times, values = cv.forecast_of(msg)
        except ValueError as exc:
            raise refused(Rejection.MALFORMED, str(exc)) from None
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            raise refused(Rejection.NOT_FINITE, f"point {bad[0]}: elevation is {values[bad[0]]}")
        if np.any(np.abs(values) > max_elevation_m):
            raise refused(Rejection.OUT_OF_RANGE, f"elevation beyond max_elevation = {max_elevation_m} m")
        issued_ns = cv.from_time(stamp)              # when the forecast was made (its points lie ahead)
        reason, _ = rules.check(issued_ns, arrival_ns)
        if reason is not None:
            raise ValueError(rules.stats.last_detail)
        rules.accept(issued_ns, arrival_ns)
        self.latest = (times, values) if len(times) else None

    def after(self, t_ns: int, stream: ElevationStream, max_steps: int) -> np.ndarray | None:
        """
        Forecast elevation at ``t + j dt`` (j = 1, 2, ..., at most ``max_steps``) while the forecast covers it.

        The forecast's points after the last measured sample (of ``stream``,
        the reference's) are joined to that sample and interpolated linearly
        onto the grid, as the measured samples are; a forecast that starts
        more than ``input_gap_bridge`` after the last sample, or ends before
        the next step, is not used (None).
        """
        if self.latest is None or stream.last_time_ns is None:
            return None
        times, values = self.latest
        t_last, z_last = stream.last_time_ns, stream.last_elevation
        ahead = times > t_last
        if not np.any(ahead):
            return None
        times, values = times[ahead], values[ahead]
        dt = stream.dt_ns
        if times[0] - t_last > stream.gap_bridge_s * 1e9 or times[-1] < t_ns + dt:
            return None
        n = min(int((times[-1] - t_ns) // dt), max_steps)
        grid = t_ns + dt * np.arange(1, n + 1, dtype=np.int64)
        knots_t = np.concatenate([[t_last], times]).astype(float)
        return np.interp(grid.astype(float), knots_t, np.concatenate([[z_last], values]))
