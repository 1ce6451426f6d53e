"""
The continuous linear model of the vessel: the Cummins equation in state-space form.

``(M + A_inf) q'' + mu + B_extra q' + (C + K_sk) q = F_exc(t)``, with the
radiation memory ``mu`` given by the fitted state-space of :mod:`.radiation`
(``x_r' = Ar x_r + Br q'``, ``mu = Cr x_r``), ``B_extra`` the diagonal extra
damping and ``K_sk`` the diagonal station-keeping stiffness (moorings or DP;
zero: surge, sway and yaw have no restoring).  State ``x = [q, q', x_r]``
(``2 N + n_r``), input ``u = F_exc`` (``N`` generalized forces), outputs
``y = c x + d u + y0`` named by :attr:`ContinuousModel.output_names`.  With
sectional loads (:mod:`.sectional_model`) the state ends with their memory
states ``x_s`` and the input with the sections' wave loads ``F^s``.

==================================== ===========================================
output                               meaning [unit]
==================================== ===========================================
``<mode>``                           modal amplitude (m or rad)
``<mode>_velocity``                  its rate (m/s or rad/s)
``<mode>_acceleration``              its second derivative (m/s^2 or rad/s^2)
``payload_x``, ``_y``, ``_z``        payload position, earth frame, linearized [m]
``wire_angle_x``, ``wire_angle_y``   absolute wire angles from the vertical,
                                     about x (roll + gamma) and y (pitch + alpha)
``wire_tension``                     ``m_p (g + a_Pz)``: static plus dynamic [N]
``tip_force_x``, ``_y``, ``_z``      force of the wire on the crane tip, body
                                     frame: ``(-m_p g alpha, m_p g gamma, -T)`` [N]
``<load>@x=<x>``                     sectional load (shear [N], moment [N m]),
                                     :mod:`.sectional_model`
==================================== ===========================================

The payload outputs exist when the database has the two pendulum modes.  Mode
order and signs: :mod:`.conventions`.  The payload mass, wire length and crane
tip can change while running (:func:`crane_matrices`): the total mass, G and
inertia of the vessel stay those of the database (the payload is taken from, or
returned to, the deck), and only the generalized matrices are rebuilt.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .case import BoxHull, Case, Payload
from .conventions import PENDULUM_DOF_NAMES, RIGID_DOF_NAMES
from .database import HydroDatabase
from .errors import FloatingBodyError
from .generalized import case_matrices
from .modes import PAYLOAD, case_modes

__all__ = ["Crane", "case_from_database", "crane_of", "crane_matrices", "PayloadMaps", "payload_maps", "load_raos",
           "ContinuousModel", "build_continuous_model"]


@dataclass(frozen=True)
class Crane:
    """The hanging payload: point mass [kg], wire length [m] and crane tip in the body frame [m]."""

    payload_mass: float
    wire_length: float
    crane_tip: tuple[float, float, float]

    def check(self) -> None:
        """Raise :class:`FloatingBodyError` on values no crane can have."""
        if not (np.isfinite(self.payload_mass) and self.payload_mass > 0):
            raise FloatingBodyError(f"payload mass must be positive [kg], found {self.payload_mass}")
        if not (np.isfinite(self.wire_length) and self.wire_length > 0):
            raise FloatingBodyError(f"wire length must be positive [m], found {self.wire_length}")
        tip = np.asarray(self.crane_tip, dtype=float)
        if tip.shape != (3,) or not np.all(np.isfinite(tip)):
            raise FloatingBodyError(f"crane tip must be 3 finite coordinates [m], found {self.crane_tip}")


def case_from_database(db: HydroDatabase) -> Case:
    """Return the case parameters stored in the database's metadata (hull, mass, payload)."""
    meta = db.metadata
    try:
        payload = None
        if "case_payload_mass" in meta:
            payload = Payload(float(meta["case_payload_mass"]), float(meta["case_wire_length"]),
                              tuple(float(v) for v in meta["case_crane_tip"]))
        return Case(str(meta.get("case_name", "vessel")),
                    BoxHull(float(meta["case_hull_length"]), float(meta["case_hull_beam"]),
                            float(meta["case_hull_draft"])),
                    float(meta["case_total_mass"]), tuple(float(v) for v in meta["case_centre_of_gravity"]),
                    tuple(float(v) for v in meta["case_radii_of_gyration"]), payload,
                    db.rho, db.g, db.water_depth, source=db.source)
    except KeyError as exc:
        raise FloatingBodyError(f"{db.source}: metadata key {exc} missing; re-create the database with "
                                "'floating-body precompute'") from None


def crane_of(db: HydroDatabase) -> Crane | None:
    """Return the crane of the database's case (None without pendulum modes)."""
    case = case_from_database(db)
    if case.payload is None or not set(PENDULUM_DOF_NAMES) <= set(db.dof_names):
        return None
    return Crane(case.payload.mass, case.payload.wire_length, tuple(case.payload.crane_tip))


def crane_matrices(db: HydroDatabase, crane: Crane) -> tuple[np.ndarray, np.ndarray]:
    """Generalized mass and restoring of the database's vessel with another payload, wire or tip."""
    crane.check()
    case = case_from_database(db)
    if case.payload is None:
        raise FloatingBodyError(f"{db.source}: this vessel has no crane payload to change")
    if crane.payload_mass >= case.total_mass:
        raise FloatingBodyError(f"payload mass {crane.payload_mass} kg must be less than the vessel's total "
                                f"mass {case.total_mass} kg")
    case = dataclasses.replace(case, payload=Payload(crane.payload_mass, crane.wire_length,
                                                     tuple(float(v) for v in crane.crane_tip)))
    names, mass, stiffness = case_matrices(case, str(db.metadata.get("restoring_formulation", "new")))
    if names != db.dof_names:
        raise FloatingBodyError(f"{db.source}: mode names {db.dof_names} do not match the case's {names}")
    return mass, stiffness


@dataclass(frozen=True)
class PayloadMaps:
    """Payload outputs as ``on_q q + on_acc q'' + static`` (first order), one row per name."""

    names: tuple[str, ...]
    on_q: np.ndarray        # (n_out, N)
    on_acc: np.ndarray      # (n_out, N)
    static: np.ndarray      # (n_out,)


def payload_maps(db: HydroDatabase, crane: Crane) -> PayloadMaps:
    """Return the payload outputs of the module docstring (position, wire angles, tension, tip force)."""
    case = case_from_database(db)
    case = dataclasses.replace(case, payload=Payload(crane.payload_mass, crane.wire_length,
                                                     tuple(crane.crane_tip)))
    n = db.n_dof
    p_rest = case.payload.position
    h_p = np.stack([m.displacement(p_rest[None], PAYLOAD)[0] for m in case_modes(case)], axis=1)   # (3, N)
    i_roll, i_pitch = db.index(RIGID_DOF_NAMES[3]), db.index(RIGID_DOF_NAMES[4])
    i_alpha, i_gamma = db.index(PENDULUM_DOF_NAMES[0]), db.index(PENDULUM_DOF_NAMES[1])
    m_p, g = crane.payload_mass, db.g
    on_q = np.zeros((9, n))
    on_acc = np.zeros((9, n))
    on_q[0:3] = h_p                                   # payload position, earth frame
    on_q[3, [i_roll, i_gamma]] = 1.0                  # wire angle about x
    on_q[4, [i_pitch, i_alpha]] = 1.0                 # wire angle about y
    on_acc[5] = m_p * h_p[2]                          # tension m_p (g + a_Pz)
    on_q[6, i_alpha] = -m_p * g                       # tip force, body frame
    on_q[7, i_gamma] = m_p * g
    on_acc[8] = -m_p * h_p[2]
    static = np.concatenate([p_rest, [0.0, 0.0, m_p * g, 0.0, 0.0, -m_p * g]])
    return PayloadMaps(("payload_x", "payload_y", "payload_z", "wire_angle_x", "wire_angle_y", "wire_tension",
                        "tip_force_x", "tip_force_y", "tip_force_z"), on_q, on_acc, static)


def load_raos(db: HydroDatabase, xi: np.ndarray, omega: np.ndarray, crane: Crane | None = None
              ) -> tuple[tuple[str, ...], np.ndarray]:
    """
    Dynamic payload outputs per metre of wave amplitude (n_omega, 9) from mode RAOs ``xi`` (n_omega, N).

    Returns the names and the complex amplitudes (the static parts, such as
    ``m_p g``, left out); empty when the database has no crane.
    """
    crane = crane_of(db) if crane is None else crane
    if crane is None:
        return (), np.zeros((len(xi), 0), dtype=complex)
    maps = payload_maps(db, crane)
    omega = np.asarray(omega, dtype=float)
    return maps.names, xi @ maps.on_q.T + (-omega[:, None] ** 2 * xi) @ maps.on_acc.T


@dataclass(frozen=True)
class ContinuousModel:
    """``x' = a x + b u``, ``y = c x + d u + y0``; see the module docstring for states and outputs."""

    dof_names: tuple[str, ...]
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    y0: np.ndarray
    output_names: tuple[str, ...]
    n_radiation: int

    @property
    def n_dof(self) -> int:
        """Return the number of modes N."""
        return len(self.dof_names)

    @property
    def n_states(self) -> int:
        """Return the number of states ``2 N + n_r`` (+ the section memory states)."""
        return self.a.shape[0]

    @property
    def n_inputs(self) -> int:
        """Return the number of inputs: the ``N`` generalized forces (+ the sections' wave loads)."""
        return self.b.shape[1]

    def output_index(self, name: str) -> int:
        """Row of the output called ``name``."""
        try:
            return self.output_names.index(name)
        except ValueError:
            raise FloatingBodyError(f"no output named {name!r}; outputs are {', '.join(self.output_names)}") \
                from None


def build_continuous_model(db: HydroDatabase, radiation, extra_damping: np.ndarray,
                           mass: np.ndarray | None = None, stiffness: np.ndarray | None = None,
                           crane: Crane | None = None, sections=None,
                           station_keeping: np.ndarray | None = None,
                           payload: PayloadMaps | None = None) -> ContinuousModel:
    """
    Assemble the continuous model from the database, the radiation fit and the tuning.

    Parameters
    ----------
    db
        The database (``M``, ``C`` unless given; ``A_inf`` unless the radiation carries its own).
    radiation
        A :class:`.radiation.RadiationStateSpace` (``a``, ``b``, ``c`` and the ``added_mass_inf``
        that goes with them), or None for no memory.
    extra_damping
        Linear damping per mode (N,) [N s/m or N m s/rad].
    mass, stiffness
        Generalized ``M`` and ``C`` if not the database's (another crane state).
    crane
        The crane whose payload outputs to build (default: the database's).
    sections
        A :class:`.sectional_model.SectionalOutputs` whose loads to add as outputs (None: none).
        Its memory states follow the radiation states, and its wave pressures ``F^s``
        are extra inputs after the ``N`` generalized forces.
    station_keeping
        Station-keeping stiffness per mode (N,) [N/m or N m/rad], added to the
        diagonal of ``C`` (None: none).  The sectional loads leave its forces out
        (where the lines or thrusters act is not modelled); they enter only
        through the motions.
    payload
        The crane's payload maps, already made (:class:`.vessel.Vessel`; default: made here).

    """
    n = db.n_dof
    mass = db.mass if mass is None else mass
    stiffness = db.stiffness if stiffness is None else stiffness
    if station_keeping is not None:
        stiffness = stiffness + np.diag(np.asarray(station_keeping, dtype=float))
    # the A_inf that goes with the fitted kernel (fitted with it, Kramers-Kronig consistent with
    # A(omega), B(omega)), else the database's
    added_mass_inf = getattr(radiation, "added_mass_inf", None)
    added_mass_inf = db.added_mass_inf if added_mass_inf is None else added_mass_inf
    inertia = mass + added_mass_inf
    inv = np.linalg.inv(inertia)
    if radiation is None:
        ar, br, cr = np.zeros((0, 0)), np.zeros((0, n)), np.zeros((n, 0))
    else:
        ar, br, cr = radiation.a, radiation.b, radiation.c
    nr = ar.shape[0]
    ns = 0 if sections is None else sections.n_states
    n_in = n + (0 if sections is None else sections.n_outputs)
    nx = 2 * n + nr + ns
    rad = slice(2 * n, 2 * n + nr)
    a = np.zeros((nx, nx))
    a[:n, n:2 * n] = np.eye(n)
    a[n:2 * n, :n] = -inv @ stiffness
    a[n:2 * n, n:2 * n] = -inv @ np.diag(extra_damping)
    a[n:2 * n, rad] = -inv @ cr
    a[rad, n:2 * n] = br
    a[rad, rad] = ar
    b = np.zeros((nx, n_in))
    b[n:2 * n, :n] = inv
    acc_d = b[n:2 * n]                                   # q'' = a[n:2n] x + acc_d u
    # outputs: positions, velocities, accelerations
    c_rows = [np.eye(nx)[:2 * n], a[n:2 * n]]
    d_rows = [np.zeros((2 * n, n_in)), acc_d]
    names = list(db.dof_names) + [f"{m}_velocity" for m in db.dof_names] + \
        [f"{m}_acceleration" for m in db.dof_names]
    y0 = [np.zeros(3 * n)]
    crane = crane_of(db) if crane is None else crane
    if crane is not None:
        maps = payload_maps(db, crane) if payload is None else payload
        # each payload output is on_q q + on_acc q'' + static, and q'' = a[n:2n] x + inv u
        on_state = np.zeros((len(maps.names), nx))
        on_state[:, :n] = maps.on_q
        c_rows.append(on_state + maps.on_acc @ a[n:2 * n])
        d_rows.append(maps.on_acc @ acc_d)
        y0.append(maps.static)
        names += list(maps.names)
    if sections is not None:
        # L = W [A_inf q'' + mu - F] + (M^s + A_inf,rem) q'' + mu_rem + C^s q - F^s_rem
        # (:mod:`.sectional_model`; mu = Cr x_r, mu_rem = c_s x_s)
        w = sections.rigid_share
        mem = slice(2 * n + nr, nx)
        a[mem, n:2 * n] = sections.b
        a[mem, mem] = sections.a
        on_state = np.zeros((sections.n_outputs, nx))
        on_state[:, :n] = sections.stiffness
        on_state[:, rad] = w @ cr
        on_state[:, mem] = sections.c
        on_acc = sections.inertia + w @ added_mass_inf
        c_rows.append(on_state + on_acc @ a[n:2 * n])
        on_input = on_acc @ acc_d
        on_input[:, :n] -= w
        on_input[:, n:] -= np.eye(sections.n_outputs)
        d_rows.append(on_input)
        y0.append(np.zeros(sections.n_outputs))
        names += list(sections.names)
    return ContinuousModel(tuple(db.dof_names), a, b, np.vstack(c_rows), np.vstack(d_rows),
                           np.concatenate([np.asarray(v, float) for v in y0]), tuple(names), nr)
