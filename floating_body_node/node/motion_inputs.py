"""
The measured-motion inputs of the node: ``measured_motions`` and ``imu``, checked, into the motion filter.

- ``measured_motions`` (``sensor_msgs/msg/JointState``): ``name`` any of the
  node's outputs (modes such as ``heave``, ``roll``, ``pendulum_gamma``; payload
  outputs such as ``wire_angle_x``, ``wire_tension``), ``position`` in the
  node's units (m, rad, N) at ``header.stamp``, ``velocity`` optional (taken
  for the names whose ``<name>_velocity`` is an output).  Names that are not
  outputs are ignored and counted.
- ``imu`` (``sensor_msgs/msg/Imu``), an MRU at ``imu_position``: roll and pitch
  of its orientation, its angular velocity and linear acceleration
  (:func:`..core.motion_filter.imu_channels`), each with the message's
  covariance where it gives one (a first element -1: that field is not given),
  else the ``imu_*_noise`` parameters.

Each input has the stamp rules of :mod:`..core.input_checks` (its own order,
the clock tolerance).  A measurement is taken at the simulator step nearest its
stamp: at once if that step is taken (late ones too, within 10 s), else when it
is (:class:`..core.motion_filter.MotionFilter`).  An input silent for longer
than ``motion_sensor_timeout`` of input time is reported silent; the filter then
goes on without it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.case import Case
from ..core.errors import FloatingBodyError
from ..core.input_checks import NS_PER_S, Rejection, StampRules, valid_stamp
from ..core.model_identification import ModelIdentification, VesselEstimate
from ..core.motion_filter import (Channel, MotionFilter, MotionMeasurement, imu_channels,
                                  output_channel)
from ..core.simulator import Simulator

__all__ = ["MOTION_TOPICS", "MotionInputs"]

MOTION_TOPICS = {
    "measured_motions": "sensor_msgs/msg/JointState",
    "imu": "sensor_msgs/msg/Imu",
}
#: Steps kept for late measurements: 10 s at the default time step.
LATE_WINDOW_S = 10.0
_ROTATIONS = ("roll", "pitch", "yaw")
_WIRE = ("pendulum_alpha", "pendulum_gamma", "wire_angle_x", "wire_angle_y")
_FORCES = ("wire_tension", "tip_force_x", "tip_force_y", "tip_force_z")


def _noise(name: str, params: dict[str, Any]) -> float:
    """Return the default std of the output ``name`` measured (the ``motion_*_noise`` parameters)."""
    base = name
    for suffix in ("_velocity", "_acceleration"):        # per second, per second squared: the same number
        if name.endswith(suffix):
            base = name[:-len(suffix)]
    if base in _WIRE:
        value = params["wire_angle_noise"]
    elif base in _ROTATIONS or base.startswith("torsion"):
        value = params["motion_rotation_noise"]
    elif base in _FORCES or "@x=" in base:
        value = params["motion_force_noise"]
    else:
        value = params["motion_translation_noise"]
    return float(value)


def channels_of(sim: Simulator, case: Case, params: dict[str, Any]) -> list[Channel]:
    """Return every channel the node can take: its outputs, and an IMU's where the vessel has rigid modes."""
    names = sim.output_names
    out = [output_channel(names, name, _noise(name, params)) for name in names]
    try:
        out += imu_channels(names, params["imu_position"], case.centre_of_gravity, sim.db.g,
                            orientation_std=params["imu_orientation_noise"],
                            angular_velocity_std=params["imu_angular_velocity_noise"],
                            linear_acceleration_std=params["imu_linear_acceleration_noise"])
    except FloatingBodyError:
        pass                          # no rigid modes: no IMU
    return out


class MotionInputs:
    """
    The two motion inputs, their checks and counters, and the filter they feed.

    Parameters
    ----------
    sim
        The live simulator (the filter follows its system; :meth:`rebuild` after a change).
    case
        The vessel's case (its centre of gravity, about which the IMU's lever arm is taken).
    params
        The node's checked parameters.

    """

    def __init__(self, sim: Simulator, case: Case, params: dict[str, Any]) -> None:
        self._sim = sim
        self._case = case
        self.filter = MotionFilter(sim, channels_of(sim, case, params),
                                   innovation_limit=params["motion_innovation_limit"],
                                   buffer_steps=max(1, int(round(LATE_WINDOW_S / sim.dt))))
        self.rules = {source: StampRules(source, stamp_tolerance_s=params["stamp_tolerance"],
                                         gap_bridge_s=params["input_gap_bridge"],
                                         reacquire_samples=params["reacquire_samples"])
                      for source in MOTION_TOPICS}
        self.timeout_s = float(params["motion_sensor_timeout"])
        self.estimating = bool(params["model_estimate"])
        self.identification = self._identification(params)
        self.applied: VesselEstimate | None = None     # the estimate the model runs with (None: the database's)
        self.model_version = 0                          # counts the estimates applied
        self.unknown_names = 0
        self.too_late = 0
        self.before_elevation = 0
        self.last_stamp_ns: dict[str, int | None] = {source: None for source in MOTION_TOPICS}

    # -- configuration ---------------------------------------------------------------------------
    def _identification(self, params: dict[str, Any]) -> ModelIdentification:
        sim = self._sim
        return ModelIdentification(sim.db, sim.crane, sim.heading_deg, params["extra_damping"], sim.station_keeping,
                                   sim.dt, {name: ch.row for name, ch in self.filter.channels.items()},
                                   sim.output_names, window_s=params["model_estimate_window"],
                                   refit_s=params["model_estimate_interval"])

    def prepare(self, sim: Simulator, params: dict[str, Any]) -> dict[str, Any]:
        """
        Return the filter's matrices for a model (``sim``, maybe a changed copy) and parameters, for :meth:`configure`.

        Reads nothing that changes: it may run in a worker thread.
        """
        return self.filter.prepare(sim, {c.name: c for c in channels_of(sim, self._case, params)})

    def configure(self, params: dict[str, Any], prepared: dict[str, Any] | None = None) -> None:
        """
        Apply changed noise levels, innovation limit, timeout and stamp rules; the estimate is kept.

        ``prepared``: the filter's matrices from :meth:`prepare` for the model as it now is (default: made here).
        """
        self.filter.innovation_limit = float(params["motion_innovation_limit"])
        self.filter.rebuild(self.prepare(self._sim, params) if prepared is None else prepared)
        self.timeout_s = float(params["motion_sensor_timeout"])
        self.estimating = bool(params["model_estimate"])
        for rules in self.rules.values():
            rules.configure(stamp_tolerance_s=params["stamp_tolerance"], gap_bridge_s=params["input_gap_bridge"],
                            reacquire_samples=params["reacquire_samples"])

    def renew_identification(self, params: dict[str, Any]) -> None:
        """Start the estimates anew on the model as it now is (a new heading, crane, damping, station keeping)."""
        self.identification = self._identification(params)

    def run_with(self, estimate: VesselEstimate | None, version: int | None = None) -> None:
        """
        Say that the model now runs with ``estimate`` (None: the database's again): a new model version.

        ``version``: the version the model has elsewhere (a prediction request's), default the next.
        """
        self.applied = estimate
        self.model_version = self.model_version + 1 if version is None else int(version)

    def rebuild(self, prepared: dict[str, Any] | None = None) -> None:
        """Follow the simulator's new system (an estimate taken); ``prepared``: as :meth:`configure`."""
        self.filter.rebuild(prepared)

    def reset(self) -> None:
        """Start the correction again at the next measurement (the vessel restarted from rest)."""
        self.filter.reset()

    # -- decoding --------------------------------------------------------------------------------
    def decode(self, source: str, msg, arrival_ns: int | None) -> MotionMeasurement | None:
        """
        Return the measurement a ``measured_motions`` or ``imu`` message carries, or None (refused, counted).

        ``msg`` is the message, or None if its bytes did not decode.
        """
        rules = self.rules[source]
        if msg is None:
            rules.refuse(Rejection.UNDECODABLE, f"{source}: bytes that are not a {MOTION_TOPICS[source]}")
            return None
        stamp = msg.header.stamp
        if not valid_stamp(stamp.sec, stamp.nanosec):
            rules.refuse(Rejection.INVALID_STAMP, f"{source} header.stamp sec = {stamp.sec}, "
                         f"nanosec = {stamp.nanosec}")
            return None
        t_ns = int(stamp.sec) * NS_PER_S + int(stamp.nanosec)
        try:
            channels, values, noise = (self._joint_state(msg) if source == "measured_motions"
                                       else self._imu(msg))
        except ValueError as exc:
            rules.refuse(Rejection.MALFORMED, f"{source}: {exc}")
            return None
        finite = np.isfinite(values)
        if not finite.any():
            rules.refuse(Rejection.NOT_FINITE, f"{source}: no finite value ({', '.join(channels)})")
            return None
        reason, reacquired = rules.check(t_ns, arrival_ns)
        if reason is not None:
            return None
        rules.accept(t_ns, arrival_ns)
        if not finite.all():
            rules.stats.rejected[Rejection.NOT_FINITE.value] += int((~finite).sum())
            rules.stats.last_rejection = Rejection.NOT_FINITE.value
            rules.stats.last_detail = (f"{source}: values of "
                                       f"{', '.join(c for c, ok in zip(channels, finite) if not ok)} not finite")
        keep = np.flatnonzero(finite)
        return MotionMeasurement(t_ns, source, tuple(channels[i] for i in keep), values[keep], noise[keep])

    def _joint_state(self, msg) -> tuple[list[str], np.ndarray, np.ndarray]:
        names = list(msg.name)
        position = np.asarray(msg.position, dtype=float)
        velocity = np.asarray(msg.velocity, dtype=float)
        if len(position) != len(names):
            raise ValueError(f"{len(names)} names but {len(position)} positions")
        if len(velocity) not in (0, len(names)):
            raise ValueError(f"{len(names)} names but {len(velocity)} velocities (give none or one per name)")
        known = self.filter.channels
        channels, values = [], []
        for i, name in enumerate(names):
            if name not in known or name.startswith("imu/"):
                self.unknown_names += 1
                continue
            channels.append(name)
            values.append(position[i])
            if len(velocity) and f"{name}_velocity" in known:
                channels.append(f"{name}_velocity")
                values.append(velocity[i])
        if not channels:
            outputs = [n for n in known if not n.startswith("imu/")]
            raise ValueError(f"no name is one of the node's outputs ({', '.join(names) or 'none given'}); "
                             f"measurable: {', '.join(outputs)}")
        return channels, np.asarray(values, dtype=float), np.full(len(values), np.nan)

    def _imu(self, msg) -> tuple[list[str], np.ndarray, np.ndarray]:
        if not any(n.startswith("imu/") for n in self.filter.channels):
            raise ValueError("this vessel has no rigid modes to take an IMU's measurements")
        channels: list[str] = []
        values: list[float] = []
        noise: list[float] = []

        def given(cov) -> bool:
            return len(cov) == 9 and cov[0] != -1.0

        def std(cov, k: int) -> float:
            v = float(cov[4 * k])
            return math.sqrt(v) if v > 0 and math.isfinite(v) else float("nan")

        o = msg.orientation
        if given(msg.orientation_covariance):
            x, y, z, w = float(o.x), float(o.y), float(o.z), float(o.w)
            norm = math.sqrt(x * x + y * y + z * z + w * w)
            if not (math.isfinite(norm) and abs(norm - 1.0) < 1e-3):
                raise ValueError(f"orientation is not a unit quaternion (norm {norm:.6g}); set "
                                 "orientation_covariance[0] = -1 if the IMU gives none")
            roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
            pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
            channels += ["imu/roll", "imu/pitch"]
            values += [roll, pitch]
            noise += [std(msg.orientation_covariance, 0), std(msg.orientation_covariance, 1)]
        for field, name, cov in ((msg.angular_velocity, "imu/angular_velocity", msg.angular_velocity_covariance),
                                 (msg.linear_acceleration, "imu/linear_acceleration",
                                  msg.linear_acceleration_covariance)):
            if not given(cov):
                continue
            for k, axis in enumerate("xyz"):
                channels.append(f"{name}_{axis}")
                values.append(float(getattr(field, axis)))
                noise.append(std(cov, k))
        if not channels:
            raise ValueError("every field is marked not given (covariance[0] = -1)")
        return channels, np.asarray(values, dtype=float), np.asarray(noise, dtype=float)

    # -- into the filter -------------------------------------------------------------------------
    def measure(self, measurement: MotionMeasurement, latest: tuple[int, int] | None, dt_ns: int,
                y_open_now: np.ndarray | None) -> None:
        """
        Give the filter a measurement; ``latest`` is (count, grid time [ns]) of the latest step, None before any.

        The measurement is taken at the step nearest its stamp.
        """
        source = measurement.source
        if self.last_stamp_ns.get(source) is None or measurement.t_ns > self.last_stamp_ns[source]:
            self.last_stamp_ns[source] = measurement.t_ns
        if latest is None:
            self.before_elevation += 1
            return
        count, t_ns = latest
        at = count + int(round((measurement.t_ns - t_ns) / dt_ns))
        if self.filter.measure(measurement, at, y_open_now) == "too_late":
            self.too_late += 1
            return
        if self.estimating:
            self.identification.start(count)
            self.identification.add_measurement(at, measurement.channels, measurement.values)

    def worth_applying(self, estimate: VesselEstimate) -> bool:
        """
        Whether the model should take ``estimate``: a fit that explains the data, sure of its factors, moving one.

        Sure: each factor's std under a fifth of it; explains: a relative residual under 0.7; moves: a
        factor off the one in use by more than twice its std and 2 %.
        """
        factors, std = estimate.factors, np.asarray(estimate.std)
        if not (estimate.residual < 0.7 and np.all(std < 0.2 * factors)):
            return False
        current = self.applied.factors if self.applied is not None else np.ones(3)
        return bool(np.any(np.abs(factors - current) > np.maximum(2 * std, 0.02 * current)))

    # -- diagnostics -----------------------------------------------------------------------------
    def silent(self, now_ns: int | None) -> list[str]:
        """Return the inputs heard once and silent for longer than the timeout at input time ``now_ns``."""
        if now_ns is None:
            return []
        limit = self.timeout_s * NS_PER_S
        return [s for s, t in self.last_stamp_ns.items() if t is not None and now_ns - t > limit]

    def status(self, now_ns: int | None) -> tuple[str, int, str, dict] | None:
        """Return the diagnostic status of the measured motions (None while no motion input was heard)."""
        heard = [s for s, t in self.last_stamp_ns.items() if t is not None]
        refused = {s: sum(r.stats.rejected.values()) for s, r in self.rules.items()}
        if not heard and not any(refused.values()):
            return None
        filt = self.filter
        silent = self.silent(now_ns)
        values: dict[str, Any] = {"filter": "on" if filt.active else "idle",
                                  "model_error_level": f"{math.sqrt(filt.eps2):.3g}",
                                  "normalized_innovation": f"{filt.nis_mean:.3g}",
                                  "band_calibration": ", ".join(f"{name} {factor:.3g}" for name, factor
                                                                in filt.band_calibration().items()) or "none yet",
                                  "too_late": self.too_late, "unknown_names": self.unknown_names,
                                  "before_elevation": self.before_elevation}
        ident = self.identification
        if self.estimating:
            values["model_estimates"] = ident.fits
            est = ident.estimate
            if est is not None:
                values.update({"roll_damping_factor": f"{est.roll_damping_factor:.3g} +- {est.std[0]:.2g}",
                               "roll_restoring_factor": f"{est.roll_restoring_factor:.3g} +- {est.std[1]:.2g}",
                               "wave_load_factor": f"{est.wave_load_factor:.3g} +- {est.std[2]:.2g}",
                               "model_estimate_residual": f"{est.residual:.3g}",
                               "model_estimate_applied": "yes" if est is self.applied else "no"})
            applied = self.applied
            values["model_runs_with"] = ("the database's factors" if applied is None else
                                         f"roll damping x{applied.roll_damping_factor:.3g}, roll restoring "
                                         f"x{applied.roll_restoring_factor:.3g}, wave loads "
                                         f"x{applied.wave_load_factor:.3g}")
            if ident.last_failure:
                values["model_estimate_failure"] = ident.last_failure
        for source, rules in self.rules.items():
            values[f"{source}_accepted"] = rules.stats.accepted
            values[f"{source}_refused"] = refused[source]
            if rules.stats.last_rejection:
                values[f"{source}_last_refusal"] = rules.stats.last_detail
            values[f"{source}_state"] = ("silent" if source in silent else
                                         "ok" if self.last_stamp_ns[source] is not None else "not heard")
        for name, st in filt.stats.items():
            if st.accepted or st.refused:
                values[f"{name}_accepted"] = st.accepted
                values[f"{name}_outliers"] = st.refused
                if st.reacquired:
                    values[f"{name}_reacquired"] = st.reacquired
        level, message = 0, "following the measured motions"
        if silent:
            level, message = 1, f"{', '.join(silent)} silent: the node goes on without"
        elif not filt.active:
            message = "no measurement taken yet"
        return "floating_body: measured motions", level, message, values
