"""
The rules every input's messages pass: malformed data, implausible stamps, order, gaps, re-acquisition.

One set of rules for ``wave_elevation``, ``wave_forecast`` and any input that
carries a stamp.  An input keeps one :class:`StampRules`; each message is

1. decoded by the caller; bytes that are not the topic's type are refused as
   :attr:`Rejection.UNDECODABLE` (:meth:`StampRules.refuse`), and values no
   sensor sends (a stamp whose nanoseconds are 1e9 or more or whose seconds are
   negative, a non-finite or out-of-range value) by their own reasons;
2. checked against the node's clock at arrival: a stamp more than
   ``stamp_tolerance_s`` from it (ahead or behind) is refused as
   :attr:`Rejection.STAMP_FAR_FROM_CLOCK`.  The clock is the node's (the wall
   clock, or /clock under ``use_sim_time``; a replay uses each message's log
   time); a clock that reads 0 (sim time before the first /clock) or a
   tolerance of 0 skips this check;
3. checked against its arrival: a sample cannot be stamped later than it is
   sent, so its offset ``stamp - arrival`` cannot exceed the stream's recent
   offsets (the least transport delay) by more than their own spread (at
   least :data:`AHEAD_SLACK_S`): one that does carries a corrupted stamp a
   little ahead (within the tolerance), which would otherwise block the valid
   samples after it; it is refused as :attr:`Rejection.AHEAD_OF_ARRIVAL`
   (with a clock check only; a consistent run of them re-acquires the stream,
   as a sensor clock stepped forward);
4. checked against the previous accepted stamp: a stamp at or before it is
   refused as :attr:`Rejection.NOT_AFTER_PREVIOUS` (the past is already
   simulated), unless it is the ``reacquire_samples``-th of a consistent run
   of such stamps (each after the one before it, by at most ``gap_bridge_s``):
   then the sensor's clock was reset, and the stream is re-acquired at it
   (counted as ``reacquired``; the caller restarts as after a gap).  A single
   corrupted stamp ahead of the stream, accepted when no clock check applies,
   is undone the same way by the samples that follow it.

Nothing that is refused changes the input's state.  Every refusal is counted
by reason (:attr:`InputStatistics.rejected`), with the last reason and what was
wrong (:attr:`InputStatistics.last_detail`), for /diagnostics.

Times are integer nanoseconds (ROS stamps).
"""

from __future__ import annotations

import enum
import math
from collections import Counter, deque
from dataclasses import dataclass, field

from .errors import FloatingBodyError

__all__ = ["Rejection", "InputStatistics", "StampRules", "NS_PER_S"]

NS_PER_S = 1_000_000_000
#: Least slack [s] of a stamp ahead of the stream's recent offsets to its arrival (rule 3).
AHEAD_SLACK_S = 0.25
_OFFSETS_KEPT = 32               # recent accepted offsets (stamp - arrival) the rule compares with
_OFFSETS_NEEDED = 8


class Rejection(str, enum.Enum):
    """Why an input message was refused (the keys of :attr:`InputStatistics.rejected`)."""

    UNDECODABLE = "undecodable"                          # not the topic's type (CDR that does not decode)
    INVALID_STAMP = "invalid_stamp"                      # nanosec >= 1e9, negative seconds
    STAMP_FAR_FROM_CLOCK = "stamp_far_from_clock"        # beyond stamp_tolerance of the node's clock
    NOT_AFTER_PREVIOUS = "stamp_not_after_previous"      # repeated or out of order
    AHEAD_OF_ARRIVAL = "stamp_ahead_of_arrival"          # later than its arrival allows, against the stream
    NOT_FINITE = "not_finite"                            # NaN or inf in a value
    OUT_OF_RANGE = "out_of_range"                        # a value no sensor of this kind sends
    WRONG_FRAME = "wrong_frame"                          # a frame id other than the expected one
    MALFORMED = "malformed"                              # decodes, but its content is inconsistent
    POSITION_JUMP = "position_jump"                      # a sensor's position moved, not (yet) confirmed
    UNCONFIRMED_SENSOR = "unconfirmed_sensor"            # a sensor name heard too few times to be one


@dataclass
class InputStatistics:
    """Counters of one input, for /diagnostics."""

    accepted: int = 0
    rejected: Counter = field(default_factory=Counter)
    last_rejection: str = ""        # the reason of the latest refusal (a key of ``rejected``)
    last_detail: str = ""           # what was wrong with it, in words
    gaps: int = 0                   # restarts after a gap (no accepted message for longer than gap_bridge_s)
    bridged: int = 0                # holes longer than 1.5 typical intervals, bridged
    longest_gap_s: float = 0.0
    last_gap_s: float = 0.0         # the latest gap that restarted the input
    reacquired: int = 0             # restarts on a sensor clock that jumped back


def check_settings(stamp_tolerance_s: float, gap_bridge_s: float, reacquire_samples: int) -> None:
    """Raise :class:`FloatingBodyError` on settings no input can use."""
    if not (math.isfinite(stamp_tolerance_s) and stamp_tolerance_s >= 0):
        raise FloatingBodyError(f"stamp tolerance must be >= 0 [s] (0: no check), found {stamp_tolerance_s}")
    if not (math.isfinite(gap_bridge_s) and gap_bridge_s > 0):
        raise FloatingBodyError(f"gap bridge must be positive [s], found {gap_bridge_s}")
    if int(reacquire_samples) < 1:
        raise FloatingBodyError(f"re-acquisition needs at least 1 sample, found {reacquire_samples}")


class StampRules:
    """
    The stamp rules of one input (module docstring): clock tolerance, order, re-acquisition.

    Parameters
    ----------
    name
        The input's name, for the messages (``wave_elevation``).
    stamp_tolerance_s
        Largest |stamp - node clock| accepted [s]; 0: not checked.
    gap_bridge_s
        Longest step between the stamps of a consistent run (re-acquisition) [s].
    reacquire_samples
        Consistent stamps behind the stream after which it is re-acquired.

    """

    def __init__(self, name: str, *, stamp_tolerance_s: float = 10.0, gap_bridge_s: float = 2.0,
                 reacquire_samples: int = 5) -> None:
        check_settings(stamp_tolerance_s, gap_bridge_s, reacquire_samples)
        self.name = name
        self.stamp_tolerance_s = float(stamp_tolerance_s)
        self.gap_bridge_s = float(gap_bridge_s)
        self.reacquire_samples = int(reacquire_samples)
        self.stats = InputStatistics()
        self.last_ns: int | None = None
        self._run: list[int] = []        # the latest consistent stamps refused as not after the stream
        self._offsets: deque[int] = deque(maxlen=_OFFSETS_KEPT)    # stamp - arrival [ns] of recent accepted
        self._ahead_run: list[int] = []  # offsets of the latest consistent stamps refused as ahead

    def configure(self, *, stamp_tolerance_s: float, gap_bridge_s: float, reacquire_samples: int) -> None:
        """Apply new settings (checked), keeping the state."""
        check_settings(stamp_tolerance_s, gap_bridge_s, reacquire_samples)
        self.stamp_tolerance_s = float(stamp_tolerance_s)
        self.gap_bridge_s = float(gap_bridge_s)
        self.reacquire_samples = int(reacquire_samples)

    def refuse(self, reason: Rejection, detail: str = "") -> Rejection:
        """Count a refusal of ``reason`` (``detail``: what was wrong, in words); returns ``reason``."""
        self.stats.rejected[reason.value] += 1
        self.stats.last_rejection = reason.value
        self.stats.last_detail = detail or reason.value
        return reason

    def check(self, t_ns: int, arrival_ns: int | None) -> tuple[Rejection | None, bool]:
        """
        ``(refusal or None, reacquired)`` for a message stamped ``t_ns`` that arrived at ``arrival_ns``.

        A refusal is counted here.  ``reacquired`` True: the stamps jumped back
        and went on consistently: the caller restarts the input at this message.
        Nothing is changed by an accepted one until :meth:`accept`.
        """
        tol = self.stamp_tolerance_s
        clocked = tol > 0 and arrival_ns is not None and arrival_ns > 0
        if clocked:
            offset_s = (t_ns - arrival_ns) / NS_PER_S
            if abs(offset_s) > tol:
                side = "ahead of" if offset_s > 0 else "behind"
                return self.refuse(Rejection.STAMP_FAR_FROM_CLOCK,
                                   f"{self.name} stamp {t_ns / NS_PER_S:.3f} s is {abs(offset_s):.4g} s {side} the "
                                   f"node clock (stamp_tolerance = {tol:g} s): a sensor clock not synchronised, or "
                                   "a bag played without --clock and use_sim_time?"), False
        if clocked and len(self._offsets) >= _OFFSETS_NEEDED:
            offset = t_ns - arrival_ns
            latest, earliest = max(self._offsets), min(self._offsets)
            slack = max(AHEAD_SLACK_S * NS_PER_S, 2 * (latest - earliest))
            if offset - latest > slack:
                run = self._ahead_run
                if self._reacquires(run, offset, bool(run) and abs(offset - run[-1]) <= slack):
                    return None, True
                return self.refuse(Rejection.AHEAD_OF_ARRIVAL,
                                   f"{self.name} stamp {t_ns / NS_PER_S:.3f} s is {(offset - latest) / NS_PER_S:.3g} s "
                                   "later than its arrival allows (against the stream's recent samples): a "
                                   "corrupted stamp"), False
        last = self.last_ns
        if last is not None and t_ns <= last:
            run = self._run
            if self._reacquires(run, t_ns, bool(run) and 0 < t_ns - run[-1] <= self.gap_bridge_s * NS_PER_S):
                return None, True
            return self.refuse(Rejection.NOT_AFTER_PREVIOUS,
                               f"{self.name} stamp {t_ns / NS_PER_S:.3f} s is not after the previous one "
                               f"({last / NS_PER_S:.3f} s)"), False
        return None, False

    def _reacquires(self, run: list[int], value: int, consistent: bool) -> bool:
        """
        Add ``value`` to a run of refused stamps (a new run unless ``consistent`` with its last).

        Return True, the run cleared, once it holds ``reacquire_samples``: the stream is re-acquired at
        this message.
        """
        if not consistent:
            run.clear()
        run.append(value)
        if len(run) < self.reacquire_samples:
            return False
        self._run.clear()
        self._ahead_run.clear()
        self._offsets.clear()           # the sensor's clock is a new one: its offsets to the node's too
        self.stats.reacquired += 1
        return True

    def accept(self, t_ns: int, arrival_ns: int | None = None) -> None:
        """Take ``t_ns`` (arrived at ``arrival_ns``) as the latest accepted stamp."""
        self.last_ns = t_ns
        self._run.clear()
        self._ahead_run.clear()
        if arrival_ns is not None and arrival_ns > 0:
            self._offsets.append(t_ns - arrival_ns)
        self.stats.accepted += 1

    def gap(self, gap_s: float) -> None:
        """Count a gap of ``gap_s`` [s] that restarted the input."""
        self.stats.gaps += 1
        self.stats.last_gap_s = gap_s
        self.stats.longest_gap_s = max(self.stats.longest_gap_s, gap_s)

    def bridged(self, gap_s: float) -> None:
        """Count a hole of ``gap_s`` [s] bridged by interpolation."""
        self.stats.bridged += 1
        self.stats.longest_gap_s = max(self.stats.longest_gap_s, gap_s)


def valid_stamp(sec: int, nanosec: int) -> bool:
    """Whether a ``builtin_interfaces/Time`` is one a sensor sends: seconds >= 0, nanoseconds below 1e9."""
    return sec >= 0 and 0 <= nanosec < NS_PER_S
