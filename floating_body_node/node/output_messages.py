"""
The node's outgoing messages (CDR bytes), built from rows of the simulator's outputs and from predictions.

:class:`OutputMessages` knows one vessel's layout: which outputs (the order of
:mod:`..core.model`) each topic of :mod:`.topics` reads, and the frames the
messages carry.  The pipeline (:mod:`.pipeline`) decides what is due and
which row or prediction it is; this module only builds the messages, so the
node and the replay send the same bytes.

Rows are indexed by output (a row of ``n_outputs``); a prediction's ``mean``
and ``std`` are (time offset, output).  Stamps are integer nanoseconds.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, Sequence

import numpy as np

from ..core.model import Crane
from ..core.lift import LiftThresholds, lift_probability
from ..core.scene import PayloadPath, scene_geometry, scene_markers
from . import conversions as cv
from .topics import Outgoing

__all__ = ["OutputMessages", "every_topic"]


def every_topic(topic: str, stamp_ns: int) -> bool:
    """Return True, the default ``wanted``: every message has a taker."""
    return True


class OutputMessages:
    """
    The messages of one vessel: per step (now and confirmed), per prediction, and the scene.

    Parameters
    ----------
    dof_names
        The modes, in the database's order.
    output_names
        The simulator's outputs (:attr:`..core.simulator.Simulator.output_names`).
    section_names
        The sectional-load outputs (empty without sections).
    case
        The vessel's case (its centre of gravity, its hull for the scene).
    params
        The node's parameters; the frames (``body_frame``, ``earth_frame``, ``crane_tip_frame``) and
        ``horizon`` are read here, once (they are read-only while the node runs).
    g
        The database's gravity [m/s^2] (a payload's weight, for the lift limits).

    """

    def __init__(self, dof_names: Sequence[str], output_names: Sequence[str], section_names: Sequence[str],
                 case, params: dict[str, Any], g: float) -> None:
        self.dof_names = tuple(dof_names)
        self.n_outputs = len(output_names)
        self.section_names = tuple(section_names)
        self.case = case
        self.g = g
        self.body_frame = params["body_frame"]
        self.earth_frame = params["earth_frame"]
        self.crane_tip_frame = params["crane_tip_frame"]
        self.horizon_s = params["horizon"]
        idx = {n: i for i, n in enumerate(output_names)}
        n = len(self.dof_names)
        self._q = np.arange(n)
        self._qd = np.arange(n, 2 * n)
        self._qdd = np.arange(2 * n, 3 * n)
        self.has_crane = all(name in idx for name in cv.LOAD_OUTPUTS + cv.PAYLOAD_OUTPUTS)
        self._loads = np.array([idx[k] for k in cv.LOAD_OUTPUTS]) if self.has_crane else np.zeros(0, int)
        self._payload = np.array([idx[k] for k in cv.PAYLOAD_OUTPUTS]) if self.has_crane else np.zeros(0, int)
        self.has_sections = bool(self.section_names)
        self._sectional = np.array([idx[k] for k in self.section_names], dtype=int)
        # the outputs each per-sample topic reads (now_messages): a nowcast summed ahead for some topics
        # sums those outputs only
        # (the motions read the accelerations too: a sample between two steps is answered from them)
        self.topic_outputs = {"motions": np.concatenate([self._q, self._qd, self._qdd]), "loads": self._loads,
                              "payload": self._payload, "crane_tip_wrench": self._loads, "vessel_pose": self._q,
                              "sectional_loads": self._sectional,
                              "scene": np.concatenate([self._q[:6], self._payload])}
        # the lift rows of a prediction (wire angles, tension), for the scene's colours
        self._lift_cols = (np.array([idx[k] for k in ("wire_angle_x", "wire_angle_y", "wire_tension")])
                           if self.has_crane else np.zeros(0, int))

    @functools.cached_property
    def now_topics(self) -> tuple[str, ...]:
        """The topics of :meth:`now_messages` (what a hindcast writes), in its order."""
        return tuple(topic for topic, _ in self.now_messages(0, np.zeros(self.n_outputs)))

    # -- per step --------------------------------------------------------------------------------
    def now_messages(self, t_ns: int, outputs: np.ndarray, early: Callable[[str, Any], None] | None = None,
                     wanted: Callable[[str, int], bool] | None = None,
                     sample_ns: int | None = None) -> list[Outgoing]:
        """
        Return the per-step messages (CDR bytes) of one row of outputs (:mod:`..core.model` order) at ``t_ns``.

        ``early(topic, msg)`` is given ``motions`` as soon as it is built.
        ``wanted(topic, stamp_ns)`` False: that topic's message has no taker
        (no subscriber, and the bag would not keep it), so it is not built;
        None: all are.  ``sample_ns``: the stamp of the sample that closed the
        step (at or after ``t_ns``, before the next step); ``motions`` is
        stamped with it and carried there from the step (:meth:`_motions_at`),
        the others stay at the step.
        """
        body, earth = self.body_frame, self.earth_frame
        wanted = wanted or every_topic
        out: list[Outgoing] = []
        t_motions = t_ns if sample_ns is None else sample_ns
        if wanted("motions", t_motions):
            if t_motions == t_ns:
                q, qd = outputs[self._q], outputs[self._qd]
            else:
                q, qd = self._motions_at(outputs, (t_motions - t_ns) * 1e-9)
            motions = cv.joint_state_cdr(t_motions, body, self.dof_names, q, qd)
            if early is not None:
                early("motions", motions)
            out.append(("motions", motions))
        if self.has_crane:
            loads = outputs[self._loads]
            if wanted("loads", t_ns):
                out.append(("loads", cv.joint_state_cdr(t_ns, body, cv.LOAD_OUTPUTS, effort=loads)))
            if wanted("payload", t_ns):
                out.append(("payload", cv.joint_state_cdr(t_ns, earth, cv.PAYLOAD_OUTPUTS,
                                                          position=outputs[self._payload])))
            if wanted("crane_tip_wrench", t_ns):
                out.append(("crane_tip_wrench", cv.wrench_cdr(t_ns, self.crane_tip_frame, loads[1:4])))
        if wanted("vessel_pose", t_ns):
            out.append(("vessel_pose", cv.vessel_pose_cdr(t_ns, earth, outputs[self._q][:6],
                                                          self.case.centre_of_gravity)))
        if self.has_sections and wanted("sectional_loads", t_ns):
            out.append(("sectional_loads", cv.joint_state_cdr(t_ns, body, self.section_names,
                                                              effort=outputs[self._sectional])))
        return out

    def _motions_at(self, outputs: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
        """
        Positions and velocities ``tau_s`` after the step of ``outputs``, from its velocities and accelerations.

        A second-order Taylor step: under 1e-4 of the amplitude at 0.05 s for 6 s waves.
        """
        q, qd, qdd = outputs[self._q], outputs[self._qd], outputs[self._qdd]
        return q + tau_s * qd + (0.5 * tau_s * tau_s) * qdd, qd + tau_s * qdd

    def confirmed_messages(self, t_c: int, confirmed: np.ndarray,
                           wanted: Callable[[str, int], bool] | None = None) -> list[Outgoing]:
        """
        Return the ``/confirmed`` messages of the confirmed step, stamped ``t_c`` (none before one).

        ``confirmed``: its row of outputs (NaN before the first confirmed step).
        ``wanted(topic, stamp_ns)``: as in :meth:`now_messages`.
        """
        if not np.all(np.isfinite(confirmed)):
            return []
        body = self.body_frame
        wanted = wanted or every_topic
        out: list[Outgoing] = []
        if wanted("motions/confirmed", t_c):
            out.append(("motions/confirmed", cv.joint_state_cdr(t_c, body, self.dof_names, confirmed[self._q],
                                                                confirmed[self._qd])))
        if self.has_crane:
            if wanted("loads/confirmed", t_c):
                out.append(("loads/confirmed", cv.joint_state_cdr(t_c, body, cv.LOAD_OUTPUTS,
                                                                  effort=confirmed[self._loads])))
            if wanted("payload/confirmed", t_c):
                out.append(("payload/confirmed", cv.joint_state_cdr(t_c, self.earth_frame,
                                                                    cv.PAYLOAD_OUTPUTS,
                                                                    position=confirmed[self._payload])))
        if self.has_sections and wanted("sectional_loads/confirmed", t_c):
            out.append(("sectional_loads/confirmed", cv.joint_state_cdr(t_c, body, self.section_names,
                                                                        effort=confirmed[self._sectional])))
        return out

    # -- per prediction --------------------------------------------------------------------------
    def trajectory_messages(self, t_ns: int, prediction) -> list[Outgoing]:
        """Return the trajectories of a prediction (modes, payload and loads, sections) as CDR bytes, built directly."""
        mean, std, offsets = prediction.mean, prediction.std, prediction.time_offsets
        body = self.body_frame
        q, qd, qdd = self._q, self._qd, self._qdd
        out: list[Outgoing] = [
            ("prediction", cv.trajectory_cdr(t_ns, body, self.dof_names, offsets, mean[:, q], mean[:, qd],
                                             mean[:, qdd])),
            ("prediction/std", cv.trajectory_cdr(t_ns, body, self.dof_names, offsets, std[:, q], std[:, qd],
                                                 std[:, qdd])),
        ]
        if self.has_crane:
            cols = np.concatenate([self._loads, self._payload])
            names = cv.LOAD_OUTPUTS + cv.PAYLOAD_OUTPUTS
            out.append(("prediction/loads", cv.trajectory_cdr(t_ns, body, names, offsets, mean[:, cols])))
            out.append(("prediction/loads_std", cv.trajectory_cdr(t_ns, body, names, offsets, std[:, cols])))
        if self.has_sections:
            cols, names = self._sectional, self.section_names
            out.append(("prediction/sectional_loads", cv.trajectory_cdr(t_ns, body, names, offsets, mean[:, cols])))
            out.append(("prediction/sectional_loads_std", cv.trajectory_cdr(t_ns, body, names, offsets,
                                                                            std[:, cols])))
        return out

    def lift_window_cdr(self, t_ns: int, window, bands_ready: bool) -> bytes:
        """Return the ``lift_window`` DiagnosticArray (CDR bytes) of a prediction's lift window."""
        values = {"found": window.found, "start_s": window.start, "end_s": window.end,
                  "confidence": window.confidence, "open_ended": window.open_ended,
                  "bands_ready": bands_ready}
        if window.found:
            level, message = 0, (f"lift window in {window.start:.1f} s for "
                                 f"{window.end - window.start:.1f} s{'+' if window.open_ended else ''}")
        else:
            level, message = 1, f"no lift window within {self.horizon_s:.0f} s"
        return cv.diagnostic_array_cdr(t_ns, [("floating_body: lift window", level, message, values)])

    def payload_path(self, t_ns: int, prediction, lift: LiftThresholds | None, crane: Crane | None) -> PayloadPath:
        """
        Return a prediction's payload path for the scene: positions, their std, where the lift limits hold.

        ``lift``: the predictor's lift limits (None: none hold); ``crane``: the simulator's (its payload's mass).
        """
        xyz = self._payload[:3]
        holds = np.zeros(len(prediction.time_offsets), dtype=bool)
        if lift is not None:
            cols = self._lift_cols
            probability = lift_probability(prediction.mean[:, cols], prediction.std[:, cols], lift,
                                           crane.payload_mass * self.g)
            holds = probability >= lift.confidence
        return PayloadPath(t_ns, np.asarray(prediction.time_offsets), prediction.mean[:, xyz],
                           prediction.std[:, xyz], holds)

    # -- the scene -------------------------------------------------------------------------------
    def scene_cdr(self, t_ns: int, outputs: np.ndarray, crane: Crane | None, path: PayloadPath | None) -> bytes:
        """
        Return the ``scene`` MarkerArray (CDR bytes) at ``t_ns`` from a row of outputs now and a payload path.

        The row needs the rigid modes and the payload's position (the outputs
        ``topic_outputs['scene']``); ``crane`` is the simulator's (its tip),
        ``path`` that of the latest prediction taken before (None: none).
        """
        geometry = scene_geometry(self.case, None if crane is None or not self.has_crane else crane.crane_tip)
        payload = outputs[self._payload[:3]] if self.has_crane else None
        markers = scene_markers(geometry, outputs[self._q[:6]], payload, path)
        return cv.marker_array_cdr(t_ns, self.earth_frame, markers)
