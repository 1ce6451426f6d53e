"""
The node's parameters: one table serves the ROS node (declarations with descriptors) and the replay.

Each parameter has a default, a description with its unit, a range where one
applies, and whether it can change while the node runs (``read_only`` ones
need a restart: they size the simulator's matrices or the recording).  The
replay reads the same ``ros__parameters`` block of a YAML file and checks it
with the same :func:`check_value`, so a value the node would refuse is refused
there too, with the same message.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..core.errors import FloatingBodyError

NODE_NAME = "floating_body"


class ParameterError(FloatingBodyError):
    """A parameter value that the node cannot use."""


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: ``default`` fixes its type (float, int, str, bool or a list of floats)."""

    name: str
    default: Any
    description: str
    minimum: float | None = None
    maximum: float | None = None
    read_only: bool = False
    length: int | None = None        # for lists of fixed length
    kind_if_unset: str = ""          # the type of a parameter whose default is None (not set)
    choices: tuple[str, ...] = ()    # for strings: the values allowed (empty: any)

    @property
    def kind(self) -> str:
        """'float', 'int', 'str', 'bool' or 'float_list'."""
        if self.default is None:
            return self.kind_if_unset
        if isinstance(self.default, bool):
            return "bool"
        if isinstance(self.default, (list, tuple)):
            return "float_list"
        return type(self.default).__name__


SPECS: tuple[ParameterSpec, ...] = (
    ParameterSpec("database", "", "hydrodynamic database (.npz from 'floating-body precompute'); empty: the "
                  "bundled crane barge from the package share", read_only=True),
    ParameterSpec("heading_deg", 90.0, "wave heading [deg], Capytaine convention: 0 toward +x (head seas "
                  "from astern), 90 toward +y (beam seas)", -360.0, 360.0),
    ParameterSpec("wave_spreading", 0.0, "directional spreading of the sea about heading_deg: the exponent s of "
                  "cos(theta / 2)^(2 s) (about 1 for a wind sea, 10-25 a swelling sea, 75 a swell); 0: long-crested. "
                  "The wave loads are then those expected from the elevations measured", 0.0, 1000.0),
    ParameterSpec("time_step", 0.05, "simulator time step [s]; the input is resampled to it", 0.005, 0.5,
                  read_only=True),
    ParameterSpec("horizon", 20.0, "prediction horizon after now [s]", 1.0, 120.0, read_only=True),
    ParameterSpec("prediction_rate", 2.0, "predictions published per second of input time [Hz]; 0: none",
                  0.0, 20.0),
    ParameterSpec("scene_rate", 5.0, "3D scenes (topic scene: hull, crane, wire, payload now and its predicted "
                  "path with its band) published per second of input time [Hz], each built only when the scene has "
                  "a taker; 0: none", 0.0, 50.0),
    ParameterSpec("prediction_process", True, "make the predictions in a process of their own at low CPU "
                  "priority (node/prediction_process.py), so that on a small machine they do not hold up the "
                  "sample callbacks; false: in a thread of the node", read_only=True),
    ParameterSpec("prediction_stride", 4, "simulator steps between published prediction points", 1, 100,
                  read_only=True),
    ParameterSpec("extra_damping", None, "linear damping added per mode, in the database's mode order "
                  "[N s/m for translations, N m s/rad for rotations]; one value per mode; not set: none",
                  0.0, None, kind_if_unset="float_list"),
    ParameterSpec("station_keeping_stiffness", None, "station keeping (moorings or dynamic positioning) as a "
                  "linear spring per mode, added to the restoring, in the database's mode order [N/m for "
                  "translations, N m/rad for rotations]; one value per mode, 0: the mode is free (surge, sway and "
                  "yaw have no other restoring and drift); give those modes damping in extra_damping too (there is "
                  "next to no radiation damping at such slow periods); not set: none", 0.0, None,
                  kind_if_unset="float_list"),
    ParameterSpec("payload_mass", None, "crane payload mass [kg]; not set: the database's", 1.0, None,
                  kind_if_unset="float"),
    ParameterSpec("wire_length", None, "crane wire length from the tip to the payload [m]; not set: the "
                  "database's", 0.1, 500.0, kind_if_unset="float"),
    ParameterSpec("sections", None, "abscissae x [m] of the hull sections whose loads the node outputs "
                  "(topics sectional_loads...), among those of the database (precompute --sections); not set: "
                  "all the database's sections between the ends (none for a rigid vessel)", -1e4, 1e4,
                  read_only=True, kind_if_unset="float_list"),
    ParameterSpec("crane_tip", None, "crane tip in the body frame [m] (x forward, y to port, z up from the "
                  "calm waterline); not set: the database's", length=3, kind_if_unset="float_list"),
    ParameterSpec("wave_forecast_method", "direct", "the elevation forecast ahead of the latest sample: "
                  "'direct' (one least-squares predictor per time ahead from the last ar_order coarse samples: "
                  "the best linear forecast the record allows) or 'ar' (an autoregressive model iterated ahead)",
                  read_only=True, choices=("direct", "ar")),
    ParameterSpec("ar_order", 300, "wave forecast: coarse samples it reads back from the latest (its order)",
                  1, 2000, read_only=True),
    ParameterSpec("ar_step", 1.0, "wave forecast: the time step of those samples [s]", 0.05, 10.0,
                  read_only=True),
    ParameterSpec("ar_window", 1800.0, "wave forecast: fit window [s]; the order it fits is at most a fifth "
                  "of the window's coarse steps (grown while running if a sensor's lead needs more)", 30.0,
                  7200.0, read_only=True),
    ParameterSpec("ar_refit_interval", 60.0, "wave forecast: refit interval [s] (a fit runs in the background "
                  "and is taken 5 s after it starts)", 0.5, 3600.0, read_only=True),
    ParameterSpec("lift_max_wire_angle_deg", 1.0, "lift window: largest wire angle from the vertical, each "
                  "axis [deg]", 0.0, 90.0),
    ParameterSpec("lift_max_dynamic_tension", 200000.0, "lift window: largest |tension - m g| [N]", 0.0, None),
    ParameterSpec("lift_min_duration", 5.0, "lift window: shortest useful window [s]", 0.0, 120.0),
    ParameterSpec("lift_confidence", 0.9, "lift window: least probability that every limit holds", 0.0, 1.0),
    ParameterSpec("input_gap_bridge", 2.0, "longest hole in the elevation input bridged by interpolation [s]; "
                  "a longer gap re-initialises the simulator", 0.01, 60.0),
    ParameterSpec("max_elevation", 20.0, "largest plausible |wave elevation| [m]; larger samples are refused",
                  0.1, 100.0),
    ParameterSpec("stamp_tolerance", 10.0, "largest |stamp - node clock| of an input message [s] (the wall "
                  "clock, or /clock with use_sim_time; a replay: the log time); farther ones are refused. "
                  "0: not checked (a sensor clock not synchronised, a bag played without --clock)", 0.0, 1.0e9),
    ParameterSpec("reacquire_samples", 5, "consistent samples stamped behind the stream after which it is "
                  "re-acquired (a sensor whose clock jumped back): the simulator re-initialises there", 1, 1000),
    ParameterSpec("elevation_frame", "", "frame id the elevation samples must carry (empty: any); samples "
                  "in another frame are refused", read_only=True),
    ParameterSpec("wave_reference_sensor", "", "the wave sensor (frame id of its wave_elevation samples) that "
                  "drives the vessel; empty: the one nearest the origin among those first heard; the others' "
                  "pasts feed the wave forecast", read_only=True),
    ParameterSpec("wave_sensor_order", 120, "wave forecast with other sensors: coarse samples read back from "
                  "each sensor, the reference's included (0: the other sensors are not used)", 0, 2000,
                  read_only=True),
    ParameterSpec("wave_sensor_noise", 0.001, "the wave sensors' noise variance over the elevation's (a buoy of "
                  "2 cm rms in a sea of Hs 2 m: 0.0016), in the joint estimate of the loads from several sensors of "
                  "a short-crested sea (wave_spreading > 0): its bands take it, its filters are made for at least "
                  "0.01", 0.0, 1.0, read_only=True),
    ParameterSpec("wave_sensor_delay", 1.0, "a sensor besides the reference is read this long behind the "
                  "reference's latest sample [s] (its samples must have arrived by then)", 0.0, 30.0,
                  read_only=True),
    ParameterSpec("wave_sensor_position_tolerance", 2.0, "a wave sensor that moves farther than this from "
                  "where it was [m] starts anew there (a drifting buoy); the reference re-initialises the "
                  "simulator", 0.01, 1000.0, read_only=True),
    ParameterSpec("imu_position", [0.0, 0.0, 0.0], "where the IMU (motion reference unit) of topic imu sits, "
                  "body frame [m]; its axes are the body's", None, None, read_only=True, length=3),
    ParameterSpec("imu_orientation_noise", 3.5e-4, "std of the IMU's roll and pitch when its message gives "
                  "no covariance [rad] (a survey-grade MRU: 0.02 deg)", 1e-7, 1.0),
    ParameterSpec("imu_angular_velocity_noise", 1.0e-3, "std of the IMU's angular velocity when its message "
                  "gives no covariance [rad/s]", 1e-7, 10.0),
    ParameterSpec("imu_linear_acceleration_noise", 0.01, "std of the IMU's linear acceleration when its "
                  "message gives no covariance [m/s^2]", 1e-6, 100.0),
    ParameterSpec("motion_translation_noise", 0.05, "std of a measured_motions position in metres (heave, "
                  "payload_z, ...) [m]; velocities: the same per second", 1e-6, 100.0),
    ParameterSpec("motion_rotation_noise", 3.5e-4, "std of a measured_motions angle of the vessel (roll, "
                  "pitch, yaw) [rad]; angular velocities: the same per second", 1e-8, 1.0),
    ParameterSpec("wire_angle_noise", 1.7e-3, "std of a measured wire or pendulum angle (wire_angle_x, "
                  "pendulum_gamma, ...) [rad] (a crane's wire-angle sensor: 0.1 deg)", 1e-8, 1.0),
    ParameterSpec("motion_force_noise", 2.0e4, "std of a measured force (wire_tension, tip_force_*, loads) [N]",
                  1e-3, 1e9),
    ParameterSpec("motion_innovation_limit", 5.0, "a measured motion farther than this many standard "
                  "deviations from the filter's prediction of it is refused as an outlier", 1.0, 100.0),
    ParameterSpec("motion_sensor_timeout", 1.0, "a motion input (measured_motions, imu) silent this long "
                  "[s of input time] is reported silent on /diagnostics; the node goes on without it", 0.05,
                  600.0),
    ParameterSpec("model_estimate", True, "estimate the model's roll damping, metacentric height (roll "
                  "restoring) and wave-load level from the measured motions and the elevation, and run the model "
                  "with them once sure (core/model_identification.py); false: the database's model always",
                  read_only=True),
    ParameterSpec("model_estimate_window", 1800.0, "span of input the estimates are fitted on [s]; fits are tried "
                  "from half of it after the first measurement on, once the part measured holds two 512 s "
                  "segments", 600.0, 14400.0, read_only=True),
    ParameterSpec("model_estimate_interval", 300.0, "time between fits of the estimates [s of input time]", 30.0,
                  3600.0, read_only=True),
    ParameterSpec("earth_frame", "world", "earth-fixed frame of the pose and the payload position",
                  read_only=True),
    ParameterSpec("body_frame", "vessel", "body frame of the vessel (the motions)", read_only=True),
    ParameterSpec("crane_tip_frame", "crane_tip", "frame of the crane-tip wrench (body axes at the tip)",
                  read_only=True),
    ParameterSpec("record", True, "record inputs and outputs to an MCAP bag", read_only=True),
    ParameterSpec("record_process", True, "write the bag in a process of its own (the callbacks only pass "
                  "bytes through a pipe; a node killed with SIGKILL still leaves a finalized bag); false: in a "
                  "thread of the node", read_only=True),
    ParameterSpec("record_path", "", "bag directory to create; empty: floating_body_<UTC date-time> in the "
                  "working directory", read_only=True),
    ParameterSpec("record_compression", "zstd", "chunk compression: zstd or none", read_only=True,
                  choices=("zstd", "none")),
    ParameterSpec("record_max_file_size", 0, "start a new .mcap file after this many bytes; 0: never",
                  0, None, read_only=True),
    ParameterSpec("record_max_duration", 0.0, "start a new .mcap file after this many seconds; 0: never",
                  0.0, None, read_only=True),
    ParameterSpec("record_prediction_period", 60.0, "keep one prediction (all its topics) per this many "
                  "seconds of its stamp in the bag; 0: every one published (at 2 Hz they would be 95 % of "
                  "a bag)", 0.0, 3600.0, read_only=True),
    ParameterSpec("record_output_period", 0.5, "keep the outputs published with every sample (motions, loads, "
                  "payload, their /confirmed, crane_tip_wrench, vessel_pose) once per this many seconds of "
                  "their stamp in the bag; 0: every sample's. The inputs are kept whole, so a replay of the "
                  "bag gives them all back", 0.0, 3600.0, read_only=True),
    ParameterSpec("record_scene_period", 2.0, "keep one 3D scene (topic scene) per this many seconds of its "
                  "stamp in the bag; 0: every one published. A scene is about 8 kB, the largest per-sample "
                  "message, so at the 5 Hz scene_rate it would double the bag", 0.0, 3600.0, read_only=True),
    ParameterSpec("record_flush_interval", 1.0, "longest time between flushes of the bag to disk [s]",
                  0.05, 10.0, read_only=True),
    ParameterSpec("diagnostics_period", 1.0, "period of the /diagnostics messages [s]", 0.1, 60.0,
                  read_only=True),
    ParameterSpec("executor", "events", "how the node waits for its callbacks: events (rclpy's C++ "
                  "EventsExecutor: the sample reaches the callback sooner) or single_threaded (rclpy's "
                  "Python SingleThreadedExecutor)", read_only=True, choices=("events", "single_threaded")),
)

SPEC_BY_NAME = {spec.name: spec for spec in SPECS}
RUNTIME_NAMES = tuple(spec.name for spec in SPECS if not spec.read_only)


def check_value(name: str, value: Any) -> Any:
    """Return the value converted to the parameter's type, or raise :class:`ParameterError` saying what is wrong."""
    spec = SPEC_BY_NAME.get(name)
    if spec is None:
        raise ParameterError(f"unknown parameter {name!r}; known: {', '.join(SPEC_BY_NAME)}")
    kind = spec.kind
    where = f"parameter {name!r}"
    if value is None and spec.default is None:
        return None
    if kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(f"{where} must be true or false, found {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ParameterError(f"{where} must be a string, found {value!r}")
        if spec.choices and value not in spec.choices:
            raise ParameterError(f"{where} must be one of {', '.join(spec.choices)}, found {value!r}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{where} must be an integer, found {value!r}")
        _check_range(spec, value, where)
        return int(value)
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{where} must be a number ({spec.description}), found {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"{where} must be finite, found {value}")
        _check_range(spec, value, where)
        return value
    # float list
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ParameterError(f"{where} must be a list of numbers, found {value!r}")
    out = []
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(float(item)):
            raise ParameterError(f"{where}[{i}] must be a finite number, found {item!r}")
        _check_range(spec, float(item), f"{where}[{i}]")
        out.append(float(item))
    if spec.length is not None and len(out) != spec.length:
        raise ParameterError(f"{where} must have {spec.length} values, found {len(out)}")
    return out


def _check_range(spec: ParameterSpec, value: float, where: str) -> None:
    if spec.minimum is not None and value < spec.minimum:
        raise ParameterError(f"{where} = {value} is below its minimum {spec.minimum} ({spec.description})")
    if spec.maximum is not None and value > spec.maximum:
        raise ParameterError(f"{where} = {value} is above its maximum {spec.maximum} ({spec.description})")


def defaults() -> dict[str, Any]:
    """Every parameter at its default."""
    return {spec.name: (list(spec.default) if isinstance(spec.default, (list, tuple)) else spec.default)
            for spec in SPECS}


def _yaml_loader():
    """
    Return a safe YAML loader that reads ``1e8`` and ``1.0e8`` as numbers, as ROS 2's parameter parser does.

    (PyYAML follows YAML 1.1, where a float needs a dot and a signed exponent.)
    """
    import re

    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*)?(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)$|^[-+]?[0-9][0-9_]*\.[0-9_]*$|"
                   r"^[-+]?\.[0-9_]+$|^[-+]?\.(?:inf|Inf|INF)$|^\.(?:nan|NaN|NAN)$"),
        list("-+0123456789."))
    return Loader


def load_parameter_file(path: str | Path, node_name: str = NODE_NAME) -> dict[str, Any]:
    """
    Return the checked parameters of ``node_name`` in a ROS 2 parameter file, over the defaults.

    Accepts ``node_name:``, ``/node_name:`` and ``/**:`` blocks, as ``--params-file`` does.
    """
    import yaml

    try:
        data = yaml.load(Path(path).read_text(), Loader=_yaml_loader())  # noqa: S506 - a SafeLoader
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ParameterError(f"{path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ParameterError(f"{path}: expected '{node_name}: ros__parameters: ...'")
    values = defaults()
    found = False
    for key in ("/**", node_name, "/" + node_name):
        block = data.get(key)
        if block is None:
            continue
        params = block.get("ros__parameters") if isinstance(block, dict) else None
        if not isinstance(params, dict):
            raise ParameterError(f"{path}: '{key}' must hold a 'ros__parameters' mapping")
        found = True
        for name, value in params.items():
            if name in ("use_sim_time",):
                continue
            try:
                values[name] = check_value(name, value)
            except ParameterError as exc:
                raise ParameterError(f"{path}: {exc}") from None
    if not found:
        raise ParameterError(f"{path}: no '{node_name}: ros__parameters:' block")
    return values


def merge(values: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` with checked ``overrides``."""
    out = dict(values)
    for name, value in overrides.items():
        out[name] = check_value(name, value)
    return out
