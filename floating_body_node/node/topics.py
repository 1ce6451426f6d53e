"""
The node's topics and the values handed between its parts: what goes in, what comes out, and when.

Inputs (:data:`INPUT_TOPICS`): ``wave_elevation`` samples, ``wave_forecast``
trajectories, and the measured motions (``measured_motions``, ``imu``;
:mod:`.motion_inputs`).

Outputs (:data:`OUTPUT_TOPICS`, with a flexible hull's database
:data:`SECTIONAL_TOPICS` too), relative to the node's namespace.  Per accepted
sample, at the latest simulator step ``t_k`` it closes (the grid of
:mod:`..core.elevation_stream`; a 10 Hz probe with the 0.05 s step closes two
steps per sample, and the outputs go out once, at the sample's time):

- ``motions``: the modes now (the nowcast: prediction from the confirmed state
  over the excitation's lead time), position and velocity;
- ``motions/confirmed``, ``loads/confirmed``, ``payload/confirmed``: the exact
  response ``lead_time`` behind now, stamped with its own time (equal to a
  whole-record run on the same input);
- ``loads``, ``payload``, ``crane_tip_wrench``, ``vessel_pose``: the payload
  and the loads now, and the vessel's pose (for RViz, Foxglove);
- with a flexible hull's database, ``sectional_loads`` and
  ``sectional_loads/confirmed``: shears, torsional and bending moments at the
  sections (:mod:`..core.sectional_model`), now and ``lead_time`` behind.

Every ``1 / prediction_rate`` seconds of input time (:data:`PREDICTION_TOPICS`):
``prediction`` (modes over the horizon: positions, velocities, accelerations),
``prediction/std`` (their standard deviations, same layout),
``prediction/loads`` and ``prediction/loads_std`` (payload and loads),
``prediction/sectional_loads`` and ``prediction/sectional_loads_std`` (with
sections), and ``lift_window``.

Every ``1 / scene_rate`` seconds of input time: ``scene``, the operator's 3D
view (:mod:`..core.scene`): the vessel, crane, wire and payload now, and the
payload's path as the latest prediction made before now has it, coloured by
whether the lift limits hold.

A :class:`Cadence` says when the next of a rate's messages is due.  The
messages are built by :mod:`.output_messages`; the statuses on
:data:`DIAGNOSTICS_TOPIC` by :mod:`.pipeline_status`.  Run-time parameter
changes are recorded on :data:`PARAMETER_EVENTS_TOPIC` (:func:`parameter_event`)
and read back by a replay (:func:`parameter_changes`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.prediction_state import PredictionInput
from . import conversions as cv
from .motion_inputs import MOTION_TOPICS
from .parameters import SPEC_BY_NAME

__all__ = ["INPUT_TOPICS", "OUTPUT_TOPICS", "SECTIONAL_TOPICS", "PREDICTION_TOPICS", "DIAGNOSTICS_TOPIC",
           "PARAMETER_EVENTS_TOPIC", "PARAMETER_EVENT_TYPE", "Outgoing", "SampleOutput", "PredictionRequest",
           "Cadence", "parameter_event", "parameter_changes"]

INPUT_TOPICS = {
    "wave_elevation": "geometry_msgs/msg/PointStamped",
    "wave_forecast": "trajectory_msgs/msg/JointTrajectory",
    **MOTION_TOPICS,
}
#: Run-time parameter changes, recorded by the node (the standard topic and type) so that a replay
#: of its bag applies them where they happened: :func:`parameter_changes`.
PARAMETER_EVENTS_TOPIC = "/parameter_events"
PARAMETER_EVENT_TYPE = "rcl_interfaces/msg/ParameterEvent"
OUTPUT_TOPICS = {
    "motions": "sensor_msgs/msg/JointState",
    "motions/confirmed": "sensor_msgs/msg/JointState",
    "loads/confirmed": "sensor_msgs/msg/JointState",
    "payload/confirmed": "sensor_msgs/msg/JointState",
    "loads": "sensor_msgs/msg/JointState",
    "payload": "sensor_msgs/msg/JointState",
    "crane_tip_wrench": "geometry_msgs/msg/WrenchStamped",
    "vessel_pose": "geometry_msgs/msg/PoseStamped",
    "prediction": "trajectory_msgs/msg/JointTrajectory",
    "prediction/std": "trajectory_msgs/msg/JointTrajectory",
    "prediction/loads": "trajectory_msgs/msg/JointTrajectory",
    "prediction/loads_std": "trajectory_msgs/msg/JointTrajectory",
    "lift_window": "diagnostic_msgs/msg/DiagnosticArray",
    "scene": "visualization_msgs/msg/MarkerArray",
}
SECTIONAL_TOPICS = {
    "sectional_loads": "sensor_msgs/msg/JointState",
    "sectional_loads/confirmed": "sensor_msgs/msg/JointState",
    "prediction/sectional_loads": "trajectory_msgs/msg/JointTrajectory",
    "prediction/sectional_loads_std": "trajectory_msgs/msg/JointTrajectory",
}
PREDICTION_TOPICS = ("prediction", "prediction/std", "prediction/loads", "prediction/loads_std",
                     "prediction/sectional_loads", "prediction/sectional_loads_std")
DIAGNOSTICS_TOPIC = "/diagnostics"

Outgoing = tuple[str, Any]          # (relative topic, message object or its CDR bytes)


@dataclass(frozen=True)
class SampleOutput:
    """What one sample of :meth:`.pipeline.VesselPipeline.on_samples` gives: its messages, and statuses if asked."""

    messages: list[Outgoing]
    statuses: list[tuple[str, int, str, dict]] | None = None
    now: np.ndarray | None = None          # the outputs at the sample's grid time (a sample that closes one)
    prediction: Any = None                 # the prediction made there (:class:`..core.predictor.Prediction`)


@dataclass(frozen=True)
class PredictionRequest:
    """A prediction due after a sample: the sample's time [ns], the predictor's state then, the forecast ahead."""

    t_ns: int
    state: PredictionInput
    forecast: np.ndarray | None
    model: tuple | None = None       # (version, estimate) the model ran with (:mod:`.motion_inputs`), None: none
    drive: tuple | None = None       # the wave sensors the vessel was driven from (:func:`.load_sensors.drive_of`)


@dataclass
class Cadence:
    """Every ``1 / rate`` seconds of input time (``rate`` [Hz]; 0: never): the grid time [ns] the next is due at."""

    next_ns: int | None = None

    def due_at(self, t_ns: int, rate: float) -> bool:
        """Whether one is due at the grid time ``t_ns``, not counting it."""
        return rate > 0 and (self.next_ns is None or t_ns >= self.next_ns)

    def take(self, t_ns: int, rate: float) -> bool:
        """Whether one is due at the grid time ``t_ns``; if so, the next is ``1 / rate`` later."""
        if not self.due_at(t_ns, rate):
            return False
        self.next_ns = t_ns + int(round(1e9 / rate))
        return True

    def reset(self) -> None:
        """Make the next one due at once (the vessel restarted)."""
        self.next_ns = None


def parameter_event(changes: dict[str, Any], stamp_ns: int, node: str):
    """Return a ``rcl_interfaces/msg/ParameterEvent`` saying that ``node`` changed ``changes`` at ``stamp_ns``."""
    from rclpy.parameter import Parameter

    from rcl_interfaces.msg import ParameterEvent
    return ParameterEvent(stamp=cv.to_time(stamp_ns), node=node,
                          changed_parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in changes.items()])


def parameter_changes(event, node_name: str) -> dict[str, Any]:
    """Return the node's parameters an event sets (new or changed), by name; empty if it is another node's."""
    import array

    from rclpy.parameter import Parameter

    if event.node.rstrip("/").split("/")[-1] != node_name:
        return {}
    out = {}
    for p in list(event.new_parameters) + list(event.changed_parameters):
        value = Parameter.from_parameter_msg(p).value          # a double array comes as array.array
        out[p.name] = list(value) if isinstance(value, array.array) else value
    return {k: v for k, v in out.items() if k in SPEC_BY_NAME}
