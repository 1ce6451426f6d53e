"""
State estimation from measured motions: a Kalman filter on the discrete model, as a correction of its state.

The live simulator is driven by the measured elevation only (open loop); the
real vessel differs from its model (roll damping, metacentric height, wave
loads).  With motions measured on board (an MRU, a wire-angle sensor), the
estimate of the state at the latest step ``n`` is

``xi_hat[n] = xi_open[n] + delta[n]``

where ``xi_open`` is the predictor's open-loop state at ``n`` (the confirmed
state carried over the lead time with the known and forecast elevation,
:mod:`.predictor`) and ``delta`` the filter's correction.  The model is linear,
so the Kalman filter on ``xi_hat`` is one on ``delta`` alone, with no input:

``delta[n+1] = phi delta[n] + w[n]``, ``P[n+1] = phi P[n] phi' + Q``,

and a measurement ``z = h_y y + z0 + v`` (``h_y`` a combination of the model's
outputs :mod:`.model`, ``z0`` a constant such as ``g`` for an accelerometer's
vertical axis, noise ``v`` of std ``r``) has the innovation
``e = z - h_y y_open - z0 - h delta`` with ``h = h_y c``.  Channels are taken one
at a time (scalar updates, Joseph-free ``P - K S K'`` with ``S = h P h' + r^2``).

Process noise: the model's error is a force error (a damping, restoring or
excitation error is a force proportional to a motion or to the wave), so
``w`` is a white force on each mode through the discrete input matrix,
``Q = gamma diag(s) gamma'``, ``s_m = eps^2 ((M + A_inf)_mm a_m)^2`` with ``a_m``
the running r.m.s. acceleration of mode ``m`` (the inertial force it moves with)
and one relative level ``eps`` learnt from the innovations: it is raised while
their normalized squares ``e^2 / S`` average above 1 and lowered while below
(covariance matching), so that ``P`` and the bands that come from it
(:meth:`MotionFilter.band_variance`) have the size of the model's real error.

Band calibration: the white-force model leaves out that the real error is
coloured (a damping or restoring error forces at the vessel's own periods),
and at the sensors' noise the innovations barely tell ``P``.  Each accepted
measurement is therefore also compared with the filter's prediction of it
:data:`CALIBRATION_LAG_S` before, made without the measurements since:
``e_L = z - h_y y_open - z0 - h phi^L delta[n-L]``, of expected variance
``h (phi^L P phi^L' + Q_L) h' + r^2`` by the filter's own account.  The ratio
of the mean of ``e_L^2 - r^2`` to the mean of the model part, per channel, is
the factor by which the filter's share of the bands is widened
(:attr:`MotionCorrection.variance_scale`, never below 1, and only where the
excess stands out of the sensor's noise); an output measured directly takes
its channel's, the others the median over the channels.

Outliers: a channel whose ``e^2 / S`` exceeds ``innovation_limit^2`` is
refused and counted; after :data:`REACQUIRE_REFUSALS` refusals in a row on one
channel the filter has lost the vessel there, and the next measurement is taken
with ``P`` widened to it (counted as ``reacquired``).

A measurement stamped before the latest step (late) is taken at its own step
from the outputs and corrections kept for the last ``buffer_steps`` steps, its
correction carried to now by ``phi^j``; one stamped after it waits for its step.

Steps are counted as the predictor counts samples; outputs as :mod:`.model`;
SI units.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import FloatingBodyError
from .simulator import Simulator

__all__ = ["Channel", "MotionMeasurement", "MotionCorrection", "MotionFilter", "imu_channels",
           "output_channel", "force_noise_table", "REACQUIRE_REFUSALS"]

#: Refusals in a row on one channel after which the next measurement re-acquires it.
REACQUIRE_REFUSALS = 10
#: Initial relative level of the model's force error, before the innovations tell.
EPS_START = 0.3
EPS_RANGE = (1e-4, 10.0)
#: Time constant [s] of the running mode accelerations that scale the process noise.
ACCELERATION_TIME_S = 60.0
#: Longest jump of the covariance at once [steps] (longer ones are made of these).
JUMP_STEPS = 8
#: Scalar updates over which the normalized innovations are averaged, and the adaptation gain per update.
NIS_MEMORY = 200
ADAPT_GAIN = 0.01
#: How far ahead [s] the filter's predictions of the measurements are checked for the bands' calibration,
#: over how many accepted measurements per channel (exponential memory), and after how many it is used.
CALIBRATION_LAG_S = 1.0
CALIBRATION_MEMORY = 6000
CALIBRATION_MIN = 300
CALIBRATION_RANGE = (1.0, 25.0)


@dataclass(frozen=True)
class Channel:
    """One measured quantity: ``value = row @ outputs + offset`` (+ noise of std ``noise_std``)."""

    name: str
    row: np.ndarray          # (n_outputs,)
    offset: float
    noise_std: float


@dataclass(frozen=True)
class MotionMeasurement:
    """
    Values of some channels at one stamp: what one ``measured_motions`` or ``imu`` message says.

    ``noise_std`` per value (NaN: the channel's default).
    """

    t_ns: int
    source: str                       # the input: "measured_motions" or "imu"
    channels: tuple[str, ...]
    values: np.ndarray
    noise_std: np.ndarray


@dataclass(frozen=True)
class MotionCorrection:
    """
    The filter at one step: correction ``delta`` (nx,), its covariance (nx, nx), the force-noise levels (N,).

    ``variance_scale`` (n_outputs,): the factor on the filter's share of each output's band variance,
    from the measured residuals (module docstring, band calibration).
    """

    count: int
    delta: np.ndarray
    cov: np.ndarray
    force_var: np.ndarray
    variance_scale: np.ndarray

    def variance_now(self, c: np.ndarray) -> np.ndarray:
        """Variance (ny,) the correction adds to the nowcast of the outputs ``c xi``: ``c P c'``, calibrated."""
        return np.sum((c @ self.cov) * c, axis=1) * self.variance_scale

    def variance_ahead(self, free_points: np.ndarray, w_out: np.ndarray, force_noise: np.ndarray) -> np.ndarray:
        """
        Variance (n_points, ny) the correction adds at points ahead, calibrated.

        The covariance of the state now carried by the free response (``free_points`` (n_pts, n_b, nx),
        outputs ``w_out`` (ny, n_b)), ``c phi^o P phi^o' c'``, and the model's force error from now to
        each point, ``sum_m s_m sum_{l < o} (c phi^l gamma_m)^2`` (``force_noise``,
        :func:`force_noise_table`).
        """
        cov = (free_points @ self.cov) @ free_points.transpose(0, 2, 1)          # (n_pts, n_b, n_b)
        var = np.einsum("pbc,kb,kc->pk", cov, w_out, w_out)
        return (np.maximum(var, 0.0) + force_noise @ self.force_var) * self.variance_scale


def output_channel(names, name: str, noise_std: float) -> Channel:
    """Return the channel of the model output ``name`` measured directly."""
    names = tuple(names)
    if name not in names:
        raise FloatingBodyError(f"no output named {name!r} to measure; outputs are {', '.join(names)}")
    row = np.zeros(len(names))
    row[names.index(name)] = 1.0
    return Channel(name, row, 0.0, float(noise_std))


def imu_channels(names, position_m, centre_of_gravity_m, g: float, *, orientation_std: float,
                 angular_velocity_std: float, linear_acceleration_std: float) -> list[Channel]:
    """
    Return the channels of an MRU at ``position_m`` (body frame [m]), its axes those of the body.

    To first order in the motions, with the rotations ``theta = (roll, pitch,
    yaw)`` about G (:mod:`.conventions`) and ``r = position - G``:

    - ``imu/roll``, ``imu/pitch``: the orientation (yaw is a compass heading whose mean the model does
      not know: not used);
    - ``imu/angular_velocity_x, _y, _z``: ``theta'``;
    - ``imu/linear_acceleration_x, _y, _z``: the specific force an accelerometer reads,
      ``a_P - g_vec`` in the body frame, ``a_P = q_t'' + theta'' x r``:
      ``(a_x - g pitch, a_y + g roll, g + a_z)``.
    """
    names = tuple(names)
    idx = {n: i for i, n in enumerate(names)}
    need = ["surge", "sway", "heave", "roll", "pitch", "yaw"]
    missing = [n for n in need + [f"{m}_acceleration" for m in need] if n not in idx]
    if missing:
        raise FloatingBodyError(f"an IMU needs the rigid modes; outputs {', '.join(missing)} missing")
    r = np.asarray(position_m, dtype=float) - np.asarray(centre_of_gravity_m, dtype=float)

    def row(terms: dict[str, float]) -> np.ndarray:
        out = np.zeros(len(names))
        for n, v in terms.items():
            out[idx[n]] += v
        return out

    ax, ay, az = "roll_acceleration", "pitch_acceleration", "yaw_acceleration"
    return [
        Channel("imu/roll", row({"roll": 1.0}), 0.0, orientation_std),
        Channel("imu/pitch", row({"pitch": 1.0}), 0.0, orientation_std),
        Channel("imu/angular_velocity_x", row({"roll_velocity": 1.0}), 0.0, angular_velocity_std),
        Channel("imu/angular_velocity_y", row({"pitch_velocity": 1.0}), 0.0, angular_velocity_std),
        Channel("imu/angular_velocity_z", row({"yaw_velocity": 1.0}), 0.0, angular_velocity_std),
        # theta'' x r = (ay r_z - az r_y, az r_x - ax r_z, ax r_y - ay r_x)
        Channel("imu/linear_acceleration_x", row({"surge_acceleration": 1.0, ay: r[2], az: -r[1], "pitch": -g}),
                0.0, linear_acceleration_std),
        Channel("imu/linear_acceleration_y", row({"sway_acceleration": 1.0, az: r[0], ax: -r[2], "roll": g}),
                0.0, linear_acceleration_std),
        Channel("imu/linear_acceleration_z", row({"heave_acceleration": 1.0, ax: r[1], ay: -r[0]}),
                float(g), linear_acceleration_std),
    ]


@dataclass
class ChannelStats:
    """Counters of one channel, for /diagnostics."""

    accepted: int = 0
    refused: int = 0                 # innovation test
    reacquired: int = 0
    late: int = 0                    # taken at a step before the latest
    refused_in_row: int = 0


@dataclass
class _Calibration:
    """
    Running means of one channel's lagged residuals: ``e_L^2 - r^2``, the filter's account of it, their spread.

    Residuals closer than the lag apart share the model's error over their windows, not the sensor's
    noise: for Gaussian residuals of variance ``sigma^2`` of which ``m`` is shared, the squares of
    two of them correlate by ``(m / sigma^2)^2``, so ``n`` of them, ``L / interval`` to a window, weigh
    as ``n / (1 + 2 (L / interval) (m / sigma^2)^2)`` independent ones.
    """

    excess: float = 0.0
    model: float = 0.0
    square: float = 0.0              # mean of (e_L^2 - r^2)^2, for the excess's standard error
    count: int = 0
    interval_steps: float = 1.0      # between the channel's residuals
    last_step: int | None = None

    def add(self, step: int, excess: float, model: float) -> None:
        a = max(1.0 / CALIBRATION_MEMORY, 1.0 / (self.count + 1))
        if self.last_step is not None and step > self.last_step:
            self.interval_steps += a * (step - self.last_step - self.interval_steps)
        self.last_step = step
        self.excess += a * (excess - self.excess)
        self.model += a * (model - self.model)
        self.square += a * (excess * excess - self.square)
        self.count += 1

    def ratio(self, lag_steps: int) -> float | None:
        """
        Return ``mean(e_L^2 - r^2) / mean(model)`` if the residuals show it, else None.

        None: fewer than :data:`CALIBRATION_MIN` residuals, or an excess over the filter's account
        within two standard errors of the mean (the sensor's noise hides it).
        """
        if self.count < CALIBRATION_MIN or not self.model > 0:
            return None
        spread = max(self.square - self.excess ** 2, 0.0)           # variance of e_L^2 - r^2, ~ 2 sigma^4
        sigma2 = np.sqrt(spread / 2.0)
        shared = min(1.0, max(self.excess, 0.0) / sigma2) if sigma2 > 0 else 1.0
        per_window = max(1.0, lag_steps / max(self.interval_steps, 1.0))
        independent = min(self.count, CALIBRATION_MEMORY) / (1.0 + 2.0 * per_window * shared ** 2)
        if self.excess - self.model <= 2.0 * np.sqrt(spread / max(independent, 1.0)):
            return None
        return self.excess / self.model


@dataclass
class _Step:
    count: int
    y_open: np.ndarray
    delta: np.ndarray


def _jump_of(phi: np.ndarray, gamma_modes: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """``phi^j`` and ``sum_{i < j} phi^i g_m g_m' phi^i'`` per mode (N, nx, nx), for ``j = steps``."""
    power = np.eye(len(phi))
    acc = np.zeros((gamma_modes.shape[1], len(phi), len(phi)))
    for _ in range(steps):
        col = power @ gamma_modes                                      # phi^i g (nx, N)
        acc += col.T[:, :, None] * col.T[:, None, :]
        power = phi @ power
    return power, acc


@dataclass
class _Pending:
    count: int
    measurement: MotionMeasurement


class MotionFilter:
    """
    Kalman filter of the model's state from measured motions, as a correction of the open-loop state.

    Parameters
    ----------
    simulator
        The vessel (its discrete system, mode inertias and output names); after a rebuild
        call :meth:`rebuild`.
    channels
        The channels that can be measured, by name.
    innovation_limit
        A channel whose innovation exceeds this many of its standard deviations is refused.
    buffer_steps
        Steps kept for measurements that arrive late.

    """

    def __init__(self, simulator: Simulator, channels: list[Channel], *, innovation_limit: float = 5.0,
                 buffer_steps: int = 200) -> None:
        if not (np.isfinite(innovation_limit) and innovation_limit > 0):
            raise FloatingBodyError(f"innovation limit must be positive, found {innovation_limit}")
        self.channels = {c.name: c for c in channels}
        self.innovation_limit = float(innovation_limit)
        self.buffer_steps = int(buffer_steps)
        self.stats = {name: ChannelStats() for name in self.channels}
        self.eps2 = EPS_START ** 2
        self.nis_mean = 1.0
        self._sim = simulator
        self.rebuild()
        self.reset()

    # -- matrices -------------------------------------------------------------------------------
    def prepare(self, simulator: Simulator, channels: dict[str, Channel] | None = None) -> dict[str, Any]:
        """
        Return the filter's matrices for a system (a changed simulator) and channels (default: ours).

        For :meth:`rebuild`.

        A pure function of its arguments: it may run in a worker thread (about 10 ms) while the filter runs on.
        """
        sim = simulator
        channels = self.channels if channels is None else channels
        sysd = sim.system
        n = sim.db.n_dof
        made: dict[str, Any] = {"channels": channels, "_phi": sysd.phi, "_c": sysd.c, "_dt": sim.dt, "_n_dof": n,
                                "_gamma": sysd.gamma[:, :n]}
        # (M + A_inf)_mm from the model: q'' = a[n:2n] x + b[n:2n] u, b[n:2n] = (M + A_inf)^-1
        made["_inertia"] = 1.0 / np.diag(sim.model.b[n:2 * n, :n])
        names = sim.output_names
        made["_acc_rows"] = np.array([names.index(f"{m}_acceleration") for m in sim.db.dof_names])
        h_rows = made["_h"] = {name: ch.row @ sysd.c for name, ch in channels.items()}
        # the modes each channel sees: its row over the states reads their position or velocity
        made["_sees"] = {}
        for name, h in h_rows.items():
            scale = np.abs(h).max()
            made["_sees"][name] = (np.abs(h[:n]) > 1e-9 * scale) | (np.abs(h[n:2 * n]) > 1e-9 * scale)
        # the lagged predictions of the band calibration: h phi^L and h Q_L,m h' per channel
        lag = made["_lag_steps"] = max(1, int(round(CALIBRATION_LAG_S / sim.dt)))
        power, acc = _jump_of(sysd.phi, made["_gamma"], lag)
        made["_jumps"] = {lag: (power, acc)}                      # _jump's
        made["_h_lag"] = {name: h @ power for name, h in h_rows.items()}
        made["_q_lag"] = {name: np.einsum("i,mij,j->m", h, acc, h) for name, h in h_rows.items()}
        # the output each channel measures alone (its calibration is that output's)
        made["_direct"] = {}
        for name, ch in channels.items():
            nonzero = np.flatnonzero(ch.row)
            if len(nonzero) == 1 and ch.offset == 0.0:
                made["_direct"][name] = int(nonzero[0])
        return made

    def rebuild(self, prepared: dict[str, Any] | None = None) -> None:
        """
        Take the simulator's current system (damping, crane, station keeping changed); the estimate is kept.

        ``prepared``: its matrices from :meth:`prepare` (default: made here).
        """
        made = self.prepare(self._sim) if prepared is None else prepared
        for name, value in made.items():
            setattr(self, name, value)

    def reset(self) -> None:
        """Forget the estimate (a restart of the vessel): no correction, the filter idle until a measurement."""
        nx = self._phi.shape[0]
        self.active = False
        self.count: int | None = None
        self.delta = np.zeros(nx)
        self.cov = np.zeros((nx, nx))
        self._cov_count: int | None = None         # the step self.cov is of (carried on when needed)
        self._acc_ms = np.zeros(self._n_dof)       # running mean square of the mode accelerations
        self._seen = np.zeros(self._n_dof, dtype=bool)   # the modes a measured channel has seen
        self._steps: collections.deque[_Step] = collections.deque(maxlen=self.buffer_steps)
        self._pending: list[_Pending] = []      # in the order they came
        self.calibration = {name: _Calibration() for name in self.channels}

    @property
    def force_var(self) -> np.ndarray:
        """
        Variance of the white force on each mode per step, ``s_m`` of the module docstring [N^2].

        Zero on the modes no measured channel sees (their force error cannot be told from the
        measurements: the model is left to them, and a correction of them comes through the coupling only).
        """
        return self.eps2 * (self._inertia ** 2) * np.maximum(self._acc_ms, 1e-12) * self._seen

    def _jump(self, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """``phi^j`` and ``sum_{i < j} phi^i g_m g_m' phi^i'`` per mode (N, nx, nx), for ``j = steps`` (cached)."""
        made = self._jumps.get(steps)
        if made is None:
            made = self._jumps[steps] = _jump_of(self._phi, self._gamma, steps)
        return made

    def _carried_cov(self) -> np.ndarray:
        """Return the covariance carried to the latest step, ``phi^j P phi^j' + Q_j`` (the force noise as it is now)."""
        cov = self.cov
        left = self.count - self._cov_count
        while left > 0:
            j = min(left, JUMP_STEPS)
            power, acc = self._jump(j)
            cov = power @ cov @ power.T + np.tensordot(self.force_var, acc, axes=1)
            cov = 0.5 * (cov + cov.T)
            left -= j
        return cov

    def _bring_cov(self) -> None:
        """Carry the covariance to the latest step (at a measurement: the filter's own steps only)."""
        self.cov = self._carried_cov()
        self._cov_count = self.count

    # -- stepping -------------------------------------------------------------------------------
    def _propagate(self, steps: int) -> None:
        phi = self._phi
        for _ in range(max(steps, 0)):
            self.delta = phi @ self.delta

    def step_to(self, count: int, y_open: np.ndarray) -> np.ndarray:
        """
        Bring the filter to step ``count`` whose open-loop outputs are ``y_open``; return the output correction.

        Measurements waiting for this step (or an earlier one) are taken; the
        corrected outputs are ``y_open + returned``.  Zero while no measurement came.
        """
        if not self.active:
            self.count = count
            return np.zeros(len(y_open))
        if count == self.count and self._steps and self._steps[-1].count == count:
            return self._c @ self.delta           # this step's, asked again
        self._propagate(count - self.count)
        self.count = count
        self._steps.append(_Step(count, np.array(y_open, dtype=float), self.delta.copy()))
        due = [p for p in self._pending if p.count <= count]
        if due:
            self._pending = [p for p in self._pending if p.count > count]
            for p in sorted(due, key=lambda p: p.count):          # stable: in the order they came
                self._update(p.measurement, count, y_open)
            self._steps[-1].delta = self.delta.copy()
        corr = self._c @ self.delta
        acc = y_open[self._acc_rows] + corr[self._acc_rows]
        alpha = min(1.0, self._dt / ACCELERATION_TIME_S)
        self._acc_ms += alpha * (np.where(np.isfinite(acc), acc, 0.0) ** 2 - self._acc_ms)
        return corr

    def _see(self, channels) -> None:
        for name in channels:
            self._seen |= self._sees[name]

    def measure(self, measurement: MotionMeasurement, count: int, y_open_now: np.ndarray | None = None) -> str:
        """
        Take a measurement whose stamp falls on step ``count``; return what was done with it.

        ``"pending"``: after the latest step, kept until :meth:`step_to` reaches it;
        ``"taken"``: at the latest step or within the buffer (late);
        ``"too_late"``: before the steps kept, or at a step not kept (refused).  ``y_open_now``: the latest
        step's open-loop outputs (default those kept for it).
        """
        unknown = [c for c in measurement.channels if c not in self.channels]
        if unknown:
            raise FloatingBodyError(f"{measurement.source}: no channel {', '.join(map(repr, unknown))}; "
                                    f"channels are {', '.join(self.channels)}")
        self._see(measurement.channels)
        if not self.active:
            self._activate(count, y_open_now)
        if self.count is None or count > self.count:
            self._pending.append(_Pending(count, measurement))
            return "pending"
        oldest = self._steps[0].count if self._steps else self.count
        if count < oldest:
            return "too_late"
        if count < self.count and not any(s.count == count for s in self._steps):
            # a step the filter was not brought to (the input jumped over it): no open-loop outputs kept
            return "too_late"
        y_now = self._steps[-1].y_open if y_open_now is None and self._steps else y_open_now
        self._update(measurement, count, y_now)
        if self._steps:
            self._steps[-1].delta = self.delta.copy()
        return "taken"

    def _activate(self, count: int, y_open_now: np.ndarray | None) -> None:
        """
        Start filtering: the correction from zero, its covariance that of 20 s of force noise at the full level.

        The open-loop state may be off by the whole motion (a restart from rest while the vessel moves):
        the start-up covariance is the response to a force error as large as the inertial forces.
        """
        self.active = True
        if y_open_now is not None:
            acc = np.asarray(y_open_now, dtype=float)[self._acc_rows]
            self._acc_ms = np.where(np.isfinite(acc), acc, 0.0) ** 2
        self._acc_ms = np.maximum(self._acc_ms, 1e-6)
        if self.count is None:
            self.count = count
        self.cov = np.zeros_like(self.cov)
        self._cov_count = self.count - int(round(20.0 / self._dt))
        eps2, self.eps2 = self.eps2, 1.0
        self._bring_cov()
        self.eps2 = eps2
        if y_open_now is not None and not self._steps:
            self._steps.append(_Step(self.count, np.array(y_open_now, dtype=float), self.delta.copy()))

    def _update(self, m: MotionMeasurement, count: int, y_now: np.ndarray) -> None:
        """Scalar updates with the channels of ``m`` at step ``count`` (the latest or a kept one)."""
        self._bring_cov()
        lag = self.count - count
        if lag > 0:
            step = next(s for s in self._steps if s.count == count)
            y_open, delta_then = step.y_open, step.delta
            carry = np.linalg.matrix_power(self._phi, lag)
        else:
            y_open, delta_then, carry = y_now, self.delta, None
        limit2 = self.innovation_limit ** 2
        for name, value, std in zip(m.channels, m.values, m.noise_std):
            ch = self.channels[name]
            st = self.stats[name]
            if not np.isfinite(value):
                st.refused += 1
                continue
            r = ch.noise_std if not np.isfinite(std) or std <= 0 else float(std)
            h = self._h[name]
            predicted = ch.row @ y_open + ch.offset + h @ delta_then
            if not np.isfinite(predicted):
                continue
            e = float(value - predicted)
            # a late measurement is weighed with the latest P (the filter's is nearly steady from step to
            # step) and its correction carried to now by phi^lag
            ph = self.cov @ h
            s = float(h @ ph) + r * r
            z2 = e * e / s
            if z2 > limit2:
                if st.refused_in_row < REACQUIRE_REFUSALS:
                    st.refused += 1
                    st.refused_in_row += 1
                    continue
                # lost there: widen P to the innovation seen, then take it
                self.cov = self.cov * z2
                ph = ph * z2
                s = float(h @ ph) + r * r
                z2 = e * e / s
                st.reacquired += 1
            st.refused_in_row = 0
            st.accepted += 1
            st.late += lag > 0
            if lag == 0:
                self._calibrate(name, value, ch.row @ y_open + ch.offset, r)
            gain = ph / s
            if carry is None:
                self.delta = self.delta + gain * e
                delta_then = self.delta
                self.cov = self.cov - np.outer(gain, ph)
            else:
                delta_then = delta_then + gain * e
                moved = carry @ gain
                self.delta = self.delta + moved * e
                self.cov = self.cov - s * np.outer(moved, moved)
            self._adapt(z2)
        self.cov = 0.5 * (self.cov + self.cov.T)

    def _calibrate(self, name: str, value: float, open_loop: float, noise_std: float) -> None:
        """Compare a measurement at the latest step with the filter's prediction of it ``L`` steps before."""
        lag = self._lag_steps
        if len(self._steps) <= lag:
            return
        then = self._steps[-1 - lag]
        if self._steps[-1].count != self.count or then.count != self.count - lag:    # steps jumped
            return
        e = value - open_loop - self._h_lag[name] @ then.delta
        h = self._h_lag[name]
        model = float(h @ self.cov @ h + self._q_lag[name] @ self.force_var)
        if np.isfinite(e) and np.isfinite(model):
            self.calibration.setdefault(name, _Calibration()).add(self.count, e * e - noise_std * noise_std, model)

    def band_calibration(self) -> dict[str, float]:
        """Return each channel's factor on the filter's share of the band variance (the channels with residuals)."""
        lo, hi = CALIBRATION_RANGE
        out = {}
        for name, cal in self.calibration.items():
            if cal.count:
                ratio = cal.ratio(self._lag_steps)
                out[name] = lo if ratio is None else float(np.clip(ratio, lo, hi))
        return out

    def variance_scale(self, n_outputs: int) -> np.ndarray:
        """
        Return the factor on the filter's share of each output's band variance (n_outputs,).

        Per channel, the mean of ``e_L^2 - r^2`` over that of the filter's account of it where the
        residuals show an excess (:meth:`_Calibration.ratio`; 1 elsewhere), clipped to
        :data:`CALIBRATION_RANGE`.  An output a channel measures alone takes that channel's (the largest
        if several do); the others the median over the measuring channels.
        """
        lo = CALIBRATION_RANGE[0]
        ratios = self.band_calibration()
        scale = np.full(n_outputs, float(np.median(list(ratios.values()))) if ratios else lo)
        direct: dict[int, float] = {}
        for name, j in self._direct.items():
            if name in ratios:
                direct[j] = max(direct.get(j, lo), ratios[name])
        for j, ratio in direct.items():
            scale[j] = ratio
        return scale

    def _adapt(self, z2: float) -> None:
        """Covariance matching: move ``eps`` so that the normalized innovations average 1."""
        self.nis_mean += (min(z2, 100.0) - self.nis_mean) / NIS_MEMORY
        self.eps2 = float(np.clip(self.eps2 * np.exp(ADAPT_GAIN * (self.nis_mean - 1.0)),
                                  EPS_RANGE[0] ** 2, EPS_RANGE[1] ** 2))

    # -- results --------------------------------------------------------------------------------
    def correction(self) -> MotionCorrection | None:
        """Return the filter at the latest step, for predictions from it (None while idle)."""
        if not self.active or self.count is None:
            return None
        # the covariance carried to now without changing the filter's own (its jumps fall at its
        # measurements whoever asks in between); delta is replaced, never changed in place: shared
        return MotionCorrection(self.count, self.delta, self._carried_cov(), self.force_var,
                                self.variance_scale(len(self._c)))

    def channels_of(self, source: str) -> tuple[str, ...]:
        """Return the channel names a source can carry (by their prefix: ``imu/`` for the IMU)."""
        if source == "imu":
            return tuple(n for n in self.channels if n.startswith("imu/"))
        return tuple(n for n in self.channels if not n.startswith("imu/"))


def force_noise_table(system, n_dof: int, offsets: np.ndarray) -> np.ndarray:
    """
    Return ``sum_{l < o} (c phi^l gamma_m)^2`` at each of ``offsets`` ``o`` [steps from now] (n_offsets, ny, N).

    The variance each output gathers from now to ``o`` steps ahead from a white force of unit
    variance per step on mode ``m`` (the filter's process noise, :attr:`MotionFilter.force_var`);
    ``offsets`` ascending.  ``system``: the discrete system (``phi``, ``gamma``, ``c``).
    """
    offsets = np.asarray(offsets)
    cols = system.gamma[:, :n_dof].copy()                              # phi^l gamma
    acc = np.zeros((len(system.y0), n_dof))
    table = np.empty((len(offsets), len(system.y0), n_dof))
    k = 0
    for o in range(int(offsets.max()) + 1):
        while k < len(offsets) and offsets[k] == o:
            table[k] = acc
            k += 1
        acc = acc + (system.c @ cols) ** 2
        cols = system.phi @ cols
    return table
