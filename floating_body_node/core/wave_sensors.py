"""
Wave sensors at their positions: linear dispersion, and the samples of the sensors besides the reference.

A sensor measures the elevation at a fixed point ``(x, y)`` of the earth frame
(:mod:`.conventions`: x forward, y to port, at the vessel's mean position).  In
a long-crested sea of heading ``beta`` the elevation there is that at the
origin shifted along the waves by ``s = x cos(beta) + y sin(beta)``:

``eta_s(omega) = eta_0(omega) exp(i k(omega) s)``,

with ``k`` the wavenumber of linear dispersion at the water depth ``h``,
``omega^2 = g k tanh(k h)``.  The excitation per metre of elevation *at the
sensor* is therefore ``F(omega) exp(-i k s)`` (:func:`.excitation.excitation_filter`
with ``shift_m = s``): for a sensor upwave (``s < 0``) the force follows the
sensor's elevation with the group delay ``|s| / c_g(omega)`` (150 m upwave of
a beam sea, 9 s at omega = 0.3 rad/s, 46 s at 1.5 rad/s in deep water), so the
force now, and some seconds ahead, is known from the sensor's past.

The node runs its simulator on one sensor, the *reference* (the one nearest the
origin), and uses every other sensor's past as regressors of the wave forecast
(:class:`.forecast.DirectForecaster`): the forecast then takes from each buoy
what it tells about the reference's future, whatever the sea's spreading.  An
:class:`AuxiliarySensor` keeps one such sensor's recent samples, checked by its
own stamp rules, and gives its elevation at the reference's grid times, a
fixed ``delay_s`` behind them so that its samples have arrived (its clock and
rate are its own).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .elevation_stream import ElevationStream
from .errors import FloatingBodyError
from .input_checks import Rejection

__all__ = ["wavenumber", "along_waves_m", "SensorPosition", "AuxiliarySensor", "WaveSensorSet"]


def wavenumber(omega: np.ndarray, depth_m: float, g: float = 9.81) -> np.ndarray:
    """
    Wavenumber [rad/m] of linear waves of frequency ``omega`` [rad/s] at ``depth_m`` (inf: deep water).

    Solves ``omega^2 = g k tanh(k h)`` by Newton's method from the deep-water
    value ``omega^2 / g`` (to 1e-12 relative); ``k(0) = 0``.
    """
    omega = np.asarray(omega, dtype=float)
    k_deep = omega * omega / g
    if not math.isfinite(depth_m):
        return k_deep
    if not depth_m > 0:
        raise FloatingBodyError(f"water depth must be positive [m], found {depth_m}")
    h = float(depth_m)
    # start from the shallow-water value where it is smaller (Newton converges from either side here)
    k = np.where(k_deep * h < 1.0, omega / np.sqrt(g * h), k_deep)
    for _ in range(50):
        th = np.tanh(k * h)
        f = g * k * th - omega * omega
        df = g * th + g * k * h * (1.0 - th * th)
        step = np.divide(f, df, out=np.zeros_like(k), where=df > 0)
        k = k - step
        if np.all(np.abs(step) <= 1e-12 * np.maximum(k, 1e-300)):
            break
    return np.where(omega > 0, k, 0.0)


def along_waves_m(x_m: float, y_m: float, heading_deg: float) -> float:
    """Distance [m] of the point ``(x, y)`` along the waves of ``heading_deg`` (negative: upwave)."""
    beta = math.radians(heading_deg)
    return float(x_m * math.cos(beta) + y_m * math.sin(beta))


@dataclass(frozen=True)
class SensorPosition:
    """Where a sensor measures: ``x_m``, ``y_m`` in the earth frame [m]."""

    x_m: float = 0.0
    y_m: float = 0.0

    def distance_to(self, other: "SensorPosition") -> float:
        """Horizontal distance [m]."""
        return math.hypot(self.x_m - other.x_m, self.y_m - other.y_m)

    @property
    def range_m(self) -> float:
        """Distance from the origin [m]."""
        return math.hypot(self.x_m, self.y_m)


class AuxiliarySensor:
    """
    One sensor besides the reference: its checked samples, and its elevation at given times.

    Parameters
    ----------
    name
        The sensor's name (its messages' ``header.frame_id``).
    position
        Where it measures; it is kept while the sensor stays within
        ``position_tolerance_m`` of it, and a sample farther away starts the
        sensor anew there (a drifting buoy: its past is of another point).
    stream
        Its stamp and value rules (an :class:`.elevation_stream.ElevationStream`
        of its own: each sensor has its own clock).
    delay_s
        How far behind a reference grid time its elevation is read [s].
    keep_s
        How much of its past is kept [s].

    """

    def __init__(self, name: str, position: SensorPosition, stream: ElevationStream, *, delay_s: float = 1.0,
                 position_tolerance_m: float = 2.0, keep_s: float = 30.0) -> None:
        self.name = name
        self.position = position
        self.stream = stream
        self.delay_ns = int(round(delay_s * 1e9))
        self.position_tolerance_m = float(position_tolerance_m)
        self._keep_ns = int(round(max(keep_s, 2 * delay_s + 1.0) * 1e9))
        self._times: deque[int] = deque()
        self._values: deque[float] = deque()
        self._start_ns: int | None = None       # the first sample of the current run (after a gap or a move)
        self.moves = 0
        self.accepted = 0
        self.runs = 0               # its samples cleared (a move, a restart): :meth:`WaveSensorSet.aux_state`

    def add(self, t_ns: int, z: float, position: SensorPosition, arrival_ns: int | None = None) -> str:
        """Take one sample; "" if accepted, else why not (its counters are the stream's)."""
        if position.distance_to(self.position) > self.position_tolerance_m:
            self.moves += 1
            self.position = position
            self._clear()
        update = self.stream.add(t_ns, z, self.name, arrival_ns)
        if update.rejected is not None:
            return update.rejected.value
        if update.restarted:
            self._clear()
        if self._start_ns is None:
            self._start_ns = t_ns
        self._times.append(t_ns)
        self._values.append(float(z))
        self.accepted += 1
        while self._times and self._times[0] < t_ns - self._keep_ns:
            self._times.popleft()
            self._values.popleft()
        return ""

    def _clear(self) -> None:
        self._times.clear()
        self._values.clear()
        self._start_ns = None
        self.runs += 1

    @property
    def last_time_ns(self) -> int | None:
        """Stamp of its latest accepted sample."""
        return self._times[-1] if self._times else None

    def at(self, grid_ns) -> np.ndarray:
        """
        Return its elevation [m] ``delay_s`` before each reference grid time.

        NaN where its samples do not bracket that time: before its run started, beyond its latest sample,
        across a gap.
        """
        grid_ns = np.asarray(grid_ns, dtype=np.int64)
        t = grid_ns - self.delay_ns
        out = np.full(t.shape, np.nan)
        if len(self._times) < 2:
            return out
        if t.size <= _FEW:
            for i, g in enumerate(grid_ns.flat):
                out.flat[i] = self.value_at(int(g))
            return out
        times = np.fromiter(self._times, dtype=np.int64, count=len(self._times))
        values = np.fromiter(self._values, dtype=float, count=len(self._values))
        ok = (t >= times[0]) & (t <= times[-1])
        if ok.any():
            out[ok] = np.interp((t[ok] - times[0]).astype(float), (times - times[0]).astype(float), values)
        return out

    def value_at(self, grid_ns: int) -> float:
        """Return its elevation [m] ``delay_s`` before one reference grid time (NaN as :meth:`at`)."""
        return self._interpolated(int(grid_ns) - self.delay_ns) if len(self._times) >= 2 else math.nan

    def _interpolated(self, t_ns: int) -> float:
        """Return its elevation [m] at ``t_ns`` as :func:`numpy.interp` gives it from its samples (NaN outside)."""
        times, values = self._times, self._values
        if t_ns < times[0] or t_ns > times[-1]:
            return math.nan
        j = bisect.bisect_right(times, t_ns) - 1
        if j == len(times) - 1:
            return values[j]
        # numpy.interp's arithmetic on the same offsets from the first sample: the same double
        x0, x1 = float(times[j] - times[0]), float(times[j + 1] - times[0])
        slope = (values[j + 1] - values[j]) / (x1 - x0)
        return slope * (float(t_ns - times[0]) - x0) + values[j]


#: Up to this many times, :meth:`AuxiliarySensor.at` searches its samples for each (the node's
#: one per sample) instead of copying them all out.
_FEW = 8

#: A sensor nearer the origin than the reference that is first heard within this time of the
#: reference's first sample takes its place (the sensors of one stream start at about the same time).
REFERENCE_CHOICE_S = 5.0
#: How much nearer the origin [m] it must be.
REFERENCE_MARGIN_M = 1.0
#: Farthest plausible sensor from the origin [m]; a position beyond is refused (a corrupted message).
MAX_RANGE_M = 20_000.0


class _Moving:
    """A sensor's position, and the run of samples that would move it (:meth:`check`)."""

    def __init__(self, position: SensorPosition, tolerance_m: float, confirm: int) -> None:
        self.position = position
        self.tolerance_m = tolerance_m
        self.confirm = confirm
        self._run: list[SensorPosition] = []

    def check(self, position: SensorPosition) -> str:
        """
        Return "same", "moved" or "jump" for a sample's ``position``.

        "moved": ``confirm`` consecutive samples at a new position (it is taken); "jump": refused (one
        corrupted sample must not move a sensor).
        """
        if position.distance_to(self.position) <= self.tolerance_m:
            self._run.clear()
            return "same"
        if self._run and position.distance_to(self._run[-1]) > self.tolerance_m:
            self._run.clear()
        self._run.append(position)
        if len(self._run) >= self.confirm:
            self.position = position
            self._run.clear()
            return "moved"
        return "jump"


class WaveSensorSet:
    """
    Which sensor drives the vessel (the reference), and the others (:class:`AuxiliarySensor`).

    The reference is ``reference_name`` if given; otherwise the first sensor
    heard, replaced by one nearer the origin heard within
    :data:`REFERENCE_CHOICE_S` of it, or by another when it falls silent for
    longer than ``gap_bridge_s``.  A new sensor name counts once
    ``confirm`` samples of it came in stamp order at one position (a message
    whose frame id was corrupted is not a sensor), and a sensor moves once
    ``confirm`` samples agree on its new position.  :meth:`route` says what one
    sample is:

    - ``"reference"``: a sample of the reference, at its position;
    - ``"moved"``: of the reference, at a new position (the vessel's filter must
      be made there);
    - ``"switch"``: of a sensor that becomes the reference (:meth:`switch_to`);
    - ``"aux"``: of another sensor (taken by :meth:`take_aux`);
    - ``"held"``: of a sensor not confirmed yet (kept; refused if it is never);
    - a :class:`.input_checks.Rejection`: refused (an implausible or jumping position).

    Parameters
    ----------
    make_stream
        A new :class:`.elevation_stream.ElevationStream` for a sensor, given its name.
    reference_name
        The reference sensor's name ("" : chosen as above).
    delay_s, position_tolerance_m
        As in :class:`AuxiliarySensor`.
    confirm
        Samples that confirm a new sensor or a move (the input's ``reacquire_samples``).
    gap_bridge_s
        A reference silent for longer is replaced; a sensor not confirmed within it is dropped.

    """

    def __init__(self, make_stream, *, reference_name: str = "", delay_s: float = 1.0,
                 position_tolerance_m: float = 2.0, confirm: int = 5, gap_bridge_s: float = 2.0) -> None:
        self.make_stream = make_stream
        self.reference_name = reference_name
        self.delay_s = float(delay_s)
        self.position_tolerance_m = float(position_tolerance_m)
        self.confirm = int(confirm)
        self.gap_bridge_s = float(gap_bridge_s)
        self.reference: str | None = None
        self.reference_moves = 0
        self.switches = 0
        self._reference: _Moving | None = None
        self._reference_start_ns: int | None = None
        self._moving: dict[str, _Moving] = {}
        self.aux: dict[str, AuxiliarySensor] = {}
        self._pending: dict[str, list[tuple[int, SensorPosition]]] = {}
        self.unconfirmed = 0          # samples of names never confirmed as sensors

    @property
    def reference_position(self) -> SensorPosition:
        """Where the reference measures."""
        return SensorPosition() if self._reference is None else self._reference.position

    def _adopt_reference(self, name: str, position: SensorPosition, t_ns: int) -> None:
        self.reference, self._reference_start_ns = name, t_ns
        self._reference = _Moving(position, self.position_tolerance_m, self.confirm)

    def route(self, name: str, position: SensorPosition, t_ns: int, reference_last_ns: int | None = None):
        """
        Return what the sample of sensor ``name`` at ``position`` stamped ``t_ns`` is (see the class).

        ``reference_last_ns``: the reference's latest accepted stamp.
        """
        if not (position.range_m <= MAX_RANGE_M):
            return Rejection.OUT_OF_RANGE
        if self.reference is None:
            self._adopt_reference(name, position, t_ns)
            return "reference"
        if name == self.reference:
            moved = self._reference.check(position)
            if moved == "jump":
                return Rejection.POSITION_JUMP
            if moved == "moved":
                self.reference_moves += 1
            return "reference" if moved == "same" else "moved"
        silent = reference_last_ns is not None and t_ns - reference_last_ns > self.gap_bridge_s * 1e9
        if name in self.aux:
            moved = self._moving[name].check(position)
            if moved == "jump":
                return Rejection.POSITION_JUMP
            if silent or (self.reference_name and name == self.reference_name):
                return "switch"
            return "aux"
        held = self._pending.setdefault(name, [])
        if held and (t_ns <= held[-1][0] or position.distance_to(held[-1][1]) > self.position_tolerance_m):
            self.unconfirmed += len(held)
            held.clear()
        held.append((t_ns, position))
        if len(held) < self.confirm:
            return "held"
        del self._pending[name]
        self._moving[name] = _Moving(position, self.position_tolerance_m, self.confirm)
        if self._takes_over(name, position, t_ns) or silent:
            return "switch"
        return "aux"

    def expire(self, t_ns: int) -> int:
        """Drop the names not confirmed within ``gap_bridge_s`` of ``t_ns``; how many samples they had."""
        dropped = 0
        for name in [n for n, held in self._pending.items() if t_ns - held[-1][0] > self.gap_bridge_s * 1e9]:
            dropped += len(self._pending.pop(name))
        self.unconfirmed += dropped
        return dropped

    def _takes_over(self, name: str, position: SensorPosition, t_ns: int) -> bool:
        if self.reference_name:
            return name == self.reference_name
        return (abs(t_ns - self._reference_start_ns) <= REFERENCE_CHOICE_S * 1e9
                and position.range_m < self.reference_position.range_m - REFERENCE_MARGIN_M)

    def switch_to(self, name: str, position: SensorPosition, t_ns: int, reference_stream: ElevationStream
                  ) -> ElevationStream:
        """
        Make ``name`` the reference; the previous reference becomes an auxiliary sensor.

        That sensor has the stream ``reference_stream`` (its stamp rules and counts go with it).  Returns
        the new reference's stream (its own if it was an auxiliary sensor).
        """
        old, old_position = self.reference, self.reference_position
        former = self.aux.pop(name, None)
        self._moving.pop(name, None)
        self._adopt_reference(name, position, t_ns)
        self.switches += 1
        self.aux[old] = AuxiliarySensor(old, old_position, reference_stream, delay_s=self.delay_s,
                                        position_tolerance_m=self.position_tolerance_m)
        self._moving[old] = _Moving(old_position, self.position_tolerance_m, self.confirm)
        return self.make_stream(name) if former is None else former.stream

    def take_aux(self, name: str, position: SensorPosition, t_ns: int, z: float, arrival_ns: int | None
                 ) -> tuple[bool, str]:
        """Take a sample of an auxiliary sensor: (whether it is new, "" or why it was refused)."""
        sensor = self.aux.get(name)
        new = sensor is None
        if new:
            sensor = self.aux[name] = AuxiliarySensor(name, position, self.make_stream(name), delay_s=self.delay_s,
                                                      position_tolerance_m=self.position_tolerance_m)
        return new, sensor.add(t_ns, z, position, arrival_ns)

    def is_silent(self, aux: AuxiliarySensor, last_ns: int, gap_bridge_s: float | None = None) -> bool:
        """
        Whether ``aux`` has been silent (or refused) for longer than its delay and a bridged gap before ``last_ns``.

        ``gap_bridge_s``: that gap (default the set's :attr:`gap_bridge_s`).
        """
        gap = self.gap_bridge_s if gap_bridge_s is None else gap_bridge_s
        return aux.last_time_ns is None or last_ns - aux.last_time_ns > (self.delay_s + gap) * 1e9

    def aux_state(self, names) -> tuple:
        """
        Per sensor of ``names``, the sensor and its counts of samples taken and of runs (None: not one now).

        Equal at two times: no sample was taken or cleared between them, so :meth:`aux_at` gives the same.
        """
        return tuple(None if (aux := self.aux.get(name)) is None else (aux, aux.accepted, aux.runs) for name in names)

    def aux_at(self, names: list[str], grid_ns) -> np.ndarray:
        """
        Return the elevations (len(grid_ns), len(names)) of the auxiliary sensors ``names``.

        They are at the reference's grid times (see :meth:`AuxiliarySensor.at`).
        """
        if isinstance(grid_ns, (list, tuple)) and len(grid_ns) == 1:      # the node's one step: a row
            t_ns = int(grid_ns[0])
            return np.array([[self.aux[name].value_at(t_ns) if name in self.aux else math.nan for name in names]])
        grid_ns = np.atleast_1d(np.asarray(grid_ns, dtype=np.int64))
        out = np.full((len(grid_ns), len(names)), np.nan)
        for j, name in enumerate(names):
            sensor = self.aux.get(name)
            if sensor is not None:
                out[:, j] = sensor.at(grid_ns)
        return out
