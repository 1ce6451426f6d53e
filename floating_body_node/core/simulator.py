"""
Discrete-time simulator of the vessel: one-step and whole-record entry points on the same matrices.

The continuous model of :mod:`.model` is discretized once, exactly, with a
first-order hold on the excitation force (the force is linear between samples).
A zero-order hold would lag the response by ``omega dt / 2`` (2 deg at 1.4
rad/s for dt = 0.05 s); the first-order hold has no such lag.  With ``Phi =
exp(a dt)``, ``G1 = int_0^dt exp(a s) ds b`` and ``G2 = int_0^dt exp(a s)
(dt - s)/dt ds b`` (one matrix exponential of an augmented matrix), the exact
update ``x[n+1] = Phi x[n] + (G1 - G2) u[n] + G2 u[n+1]`` is written with
``xi = x - G2 u`` as the causal

``xi[n+1] = Phi xi[n] + gamma u[n]``, ``y[n] = c xi[n] + d_d u[n] + y0``,
``gamma = Phi G2 + G1 - G2``, ``d_d = c G2 + d``.

Arrays are indexed (time, signal); times in seconds, the time step ``dt``.
"""

from __future__ import annotations

import copy
import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .database import HydroDatabase
from .errors import FloatingBodyError
from .excitation import ExcitationFilter, excitation_filter
from .frequency_domain import extra_damping_vector, station_keeping_vector
from .model import ContinuousModel, Crane, build_continuous_model
from .sensor_loads import FILTER_NOISE_FLOOR, SensorLoads, joint_filters, residual_spectrum
from .vessel import Vessel

__all__ = ["DiscreteSystem", "discretize", "Simulator", "steady_sea_run"]


@dataclass(frozen=True)
class DiscreteSystem:
    """``xi[n+1] = phi xi + gamma u``, ``y = c xi + d u + y0``; ``g2`` maps ``xi`` back to the state."""

    dt: float
    phi: np.ndarray
    gamma: np.ndarray
    c: np.ndarray
    d: np.ndarray
    y0: np.ndarray
    g2: np.ndarray

    @property
    def fused(self) -> np.ndarray:
        """``[[phi, gamma], [c, d]]``: one product per step gives the next state and the outputs."""
        return np.block([[self.phi, self.gamma], [self.c, self.d]])

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """Steady-state output per unit complex force (time dependence exp(-i omega t)), (n_omega, ny, nu)."""
        out = []
        nx = self.phi.shape[0]
        for w in np.atleast_1d(omega):
            z = np.exp(-1j * w * self.dt)
            out.append(self.c @ np.linalg.solve(z * np.eye(nx) - self.phi, self.gamma) + self.d)
        return np.array(out)


def discretize(model: ContinuousModel, dt: float) -> DiscreteSystem:
    """Exact first-order-hold discretization of ``model`` at the time step ``dt`` [s]."""
    nx, nu = model.b.shape
    aug = np.zeros((nx + 2 * nu, nx + 2 * nu))
    aug[:nx, :nx] = model.a * dt
    aug[:nx, nx:nx + nu] = model.b * dt
    aug[nx:nx + nu, nx + nu:] = np.eye(nu)
    e = expm(aug)
    phi = e[:nx, :nx]
    g1 = e[:nx, nx:nx + nu]
    g2 = e[:nx, nx + nu:]            # int_0^dt exp(a (dt - s)) b s/dt ds
    gamma = phi @ g2 + g1 - g2
    return DiscreteSystem(float(dt), phi, gamma, model.c.copy(), model.c @ g2 + model.d, model.y0.copy(), g2)


MODAL_BASIS_MAX_COND = 1e8      # above it the whole-record run is done step by step (8 digits kept)


def _modal_scan(lam: np.ndarray, n_real: int, s0: np.ndarray, g: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """
    All states of the diagonal recursion ``z[b+1] = lam z[b] + w[b]`` from ``z[0]``, vectorized over the modes.

    The state is in the real coordinates of :meth:`Simulator.simulate_forces_fast`:
    ``n_real`` real modes, then ``(p, q)`` per complex pair with ``z = p - i q``;
    ``g`` (n_b, n_s) is the forcing in the same coordinates.  The record is cut
    into about ``sqrt(n_b)`` segments: each is scanned from a zero state, all
    segments at once, then the segment starts are chained and their free
    responses ``lam^j z_start`` added.  Returns the states (n_b, n_s) and the one
    after the last.
    """
    n_b, n_s = g.shape
    n_pair = (n_s - n_real) // 2
    w = np.empty((n_b, n_real + n_pair), dtype=complex)
    w[:, :n_real] = g[:, :n_real]
    w[:, n_real:] = g[:, n_real::2] - 1j * g[:, n_real + 1::2]
    z0 = np.empty(n_real + n_pair, dtype=complex)
    z0[:n_real] = s0[:n_real]
    z0[n_real:] = s0[n_real::2] - 1j * s0[n_real + 1::2]
    seg = max(1, int(np.ceil(np.sqrt(n_b))))
    n_seg = -(-n_b // seg)
    padded = np.zeros((n_seg * seg, len(lam)), dtype=complex)
    padded[:n_b] = w
    padded = padded.reshape(n_seg, seg, len(lam))
    local = np.empty((n_seg, seg + 1, len(lam)), dtype=complex)     # local[:, j]: state j of a segment from 0
    local[:, 0] = 0.0
    for j in range(seg):
        np.multiply(local[:, j], lam, out=local[:, j + 1])
        local[:, j + 1] += padded[:, j]
    starts = np.empty((n_seg + 1, len(lam)), dtype=complex)
    starts[0] = z0
    lam_seg = lam ** seg
    for i in range(n_seg):
        starts[i + 1] = lam_seg * starts[i] + local[i, seg]
    powers = lam[None, :] ** np.arange(seg + 1)[:, None]              # (seg + 1, n_m)
    z = local[:, :seg] + starts[:n_seg, None, :] * powers[None, :seg]
    z = z.reshape(n_seg * seg, len(lam))
    z_all = np.concatenate([z[:n_b], (lam * z[n_b - 1] + w[n_b - 1])[None]])
    out = np.empty((n_b + 1, n_s))
    out[:, :n_real] = z_all[:, :n_real].real
    out[:, n_real::2] = z_all[:, n_real:].real
    out[:, n_real + 1::2] = -z_all[:, n_real:].imag
    return out[:n_b], out[n_b]


#: What :meth:`Simulator.prepared` makes anew and :meth:`Simulator.adopt` takes: the model, not the state.
_MODEL_FIELDS = ("heading_deg", "spreading_s", "sensor_xy_m", "extra_damping", "station_keeping",
                 "roll_restoring_factor",
                 "wave_load_factor", "vessel", "model", "system", "_fused", "_nx",
                 "excitation", "load_sensors", "loads", "load_residual", "rebuild_time_s", "config_token")


def _load_sensors(sensors) -> tuple[tuple[str, float, float], ...]:
    """Return the other sensors as ``((name, x_m, y_m), ...)``, checked."""
    out = []
    for item in sensors:
        name, x, y = item
        if not (np.isfinite(x) and np.isfinite(y)):
            raise FloatingBodyError(f"wave sensor {name!r}: position must be finite [m], found ({x}, {y})")
        out.append((str(name), float(x), float(y)))
    return tuple(out)


class Simulator:
    """
    The vessel in the time domain: model, discrete system, excitation filter, state.

    Parameters
    ----------
    db
        Hydrodynamic database.
    radiation
        The fitted radiation state-space (:func:`.radiation.fit_radiation`), shared
        between simulators of the same database.
    dt
        Time step [s] (default 0.05).
    heading_deg
        Wave heading [deg], :mod:`.conventions`.
    extra_damping
        Linear damping per mode, mapping or sequence [N s/m, N m s/rad].
    station_keeping
        Station-keeping stiffness per mode (moorings or dynamic positioning),
        mapping or sequence [N/m, N m/rad], added to the diagonal of the
        restoring; None or zero: the mode is free (:attr:`station_keeping`).
    crane
        Payload mass, wire length and crane tip (default: the database's).
    vessel
        The vessel with its crane already derived (:class:`.vessel.Vessel`; instead of ``crane``).
    sections
        Sectional loads to output (:func:`.sectional_model.sectional_outputs`), or None.
    sensor_xy_m
        Where the elevation that drives the vessel is measured, (x, y) in the
        earth frame [m] (default the origin; :mod:`.wave_sensors`).
    spreading_s
        Cos-2s spreading exponent of the sea about ``heading_deg`` (0, default:
        long-crested); the excitation filter is then the expected force given
        the measured elevation (:func:`.excitation.excitation_filter`).
    load_sensors
        The other wave sensors, ``(name, x_m, y_m)`` each, whose elevations
        the loads are estimated from jointly with the one that drives the
        vessel in a short-crested sea (:mod:`.sensor_loads`: :attr:`loads`;
        ignored when long-crested).  Their samples come ``sensor_delay_steps``
        behind; ``sensor_noise`` is their noise variance over the elevation's (the filters are made
        for at least :data:`.sensor_loads.FILTER_NOISE_FLOOR`; the bands take it as it is).

    """

    def __init__(self, db: HydroDatabase, radiation, *, dt: float = 0.05, heading_deg: float = 90.0,
                 extra_damping=None, crane: Crane | None = None, sections=None,
                 sensor_xy_m: tuple[float, float] = (0.0, 0.0), station_keeping=None,
                 vessel: Vessel | None = None, spreading_s: float = 0.0, load_sensors=(),
                 sensor_delay_steps: int = 0, sensor_noise: float = 0.001) -> None:
        self.db = db
        self.radiation = radiation
        self.dt = float(dt)
        self.heading_deg = float(heading_deg)
        self.spreading_s = float(spreading_s)
        self.load_sensors = _load_sensors(load_sensors)
        self.sensor_delay_steps = int(sensor_delay_steps)
        self.sensor_noise = float(sensor_noise)
        self.sensor_xy_m = (float(sensor_xy_m[0]), float(sensor_xy_m[1]))
        self.extra_damping = extra_damping_vector(db, extra_damping)
        #: station-keeping stiffness per mode (N,) [N/m or N m/rad]
        self.station_keeping = station_keeping_vector(db, station_keeping)
        self.roll_restoring_factor = 1.0       # estimated corrections of the model (:meth:`set_corrections`)
        self.wave_load_factor = 1.0
        #: the vessel with its crane payload as set (:mod:`.vessel`)
        self.vessel = Vessel.of(db, crane) if vessel is None else vessel
        self.sections = sections
        self.rebuild_time_s = 0.0
        self._build()
        self.excitation: ExcitationFilter
        self.loads: SensorLoads | None          # the other sensors' share of the loads (None: the reference's alone)
        self.excitation, self.loads = self._excitation_filters(self.heading_deg)
        #: the loads the sensors leave unexplained in a short-crested sea (:func:`.sensor_loads.residual_spectrum`)
        self.load_residual: np.ndarray | None = self._residual(self.heading_deg)
        self.xi = np.zeros(self.model.n_states)
        self._pending_g2: np.ndarray | None = None
        #: replaced at every change of the model: a change prepared on another one is refused (:meth:`adopt`)
        self.config_token = object()
        self._base_token = None

    # -- construction ---------------------------------------------------------------------------
    def _build(self) -> None:
        t0 = time.perf_counter()
        vessel = self.vessel
        stiffness = vessel.stiffness
        if self.roll_restoring_factor != 1.0 and "roll" in self.db.dof_names:
            stiffness = stiffness.copy()
            roll = self.db.index("roll")
            stiffness[roll, roll] *= self.roll_restoring_factor
        self.model = build_continuous_model(self.db, self.radiation, self.extra_damping, vessel.mass,
                                            stiffness, vessel.crane, self.sections,
                                            station_keeping=self.station_keeping, payload=vessel.payload)
        self.system = discretize(self.model, self.dt)
        self._fused = self.system.fused
        self._nx = self.model.n_states
        self.rebuild_time_s = time.perf_counter() - t0

    # -- changes of the model: prepared on a copy (any thread), adopted at a step --------------------
    @property
    def crane(self) -> Crane | None:
        """The crane payload as set (None: the vessel has none)."""
        return self.vessel.crane

    def prepared(self, *, crane: Crane | None = None, vessel: Vessel | None = None, extra_damping=None,
                 station_keeping=None, heading_deg: float | None = None,
                 corrections: tuple[float, float] | None = None,
                 sensor_xy_m: tuple[float, float] | None = None, spreading_s: float | None = None,
                 load_sensors=None) -> "Simulator":
        """
        Return a copy of this simulator's model with the changes given (None: as it is), built anew.

        The copy has the new system and excitation filter; this simulator is not touched, so the
        copy may be made in a worker thread (0.1-0.5 s) while this one steps on, and taken at a
        step by :meth:`adopt`.  ``corrections``: (roll restoring factor, wave load factor), as
        :meth:`set_corrections`; ``vessel``: a new crane already derived (instead of ``crane``);
        ``load_sensors``: the other sensors the loads are estimated from (as the constructor's).
        """
        new = self.snapshot()
        new._base_token, new.config_token = new.config_token, object()
        rebuild = False
        if crane is not None or vessel is not None:
            new.vessel = self.vessel.with_crane(crane) if vessel is None else vessel
            rebuild = True
        if extra_damping is not None:
            new.extra_damping = extra_damping_vector(self.db, extra_damping)
            rebuild = True
        if station_keeping is not None:
            new.station_keeping = station_keeping_vector(self.db, station_keeping)
            rebuild = True
        refilter = heading_deg is not None or sensor_xy_m is not None or spreading_s is not None
        if load_sensors is not None:
            new.load_sensors = _load_sensors(load_sensors)
            refilter |= new.spreading_s > 0 or spreading_s is not None
        if heading_deg is not None:
            new.heading_deg = float(heading_deg)
        if spreading_s is not None:
            new.spreading_s = float(spreading_s)
        if sensor_xy_m is not None:
            new.sensor_xy_m = (float(sensor_xy_m[0]), float(sensor_xy_m[1]))
        if corrections is not None:
            for name, value in zip(("roll_restoring_factor", "wave_load_factor"), corrections):
                if not (np.isfinite(value) and value > 0):
                    raise FloatingBodyError(f"{name} must be a positive number, found {value}")
            restoring, loads = float(corrections[0]), float(corrections[1])
            rebuild |= restoring != self.roll_restoring_factor
            refilter |= loads != self.wave_load_factor
            new.roll_restoring_factor, new.wave_load_factor = restoring, loads
        if rebuild:
            new._build()
        if refilter:
            new.excitation, new.loads = new._excitation_filters(new.heading_deg)
            new.load_residual = new._residual(new.heading_deg)
        return new

    def snapshot(self) -> "Simulator":
        """
        Return a shallow copy of this simulator as it is: one consistent model to prepare changes on in another thread.

        The copy is taken at once (its fields are replaced, never changed in place, by :meth:`adopt`);
        a copy taken while :meth:`adopt` ran carries the old token and is refused later.
        """
        return copy.copy(self)

    def adopt(self, prepared: "Simulator") -> None:
        """
        Run from now on with a model made by :meth:`prepared`; the motion state is kept.

        The physical state is continuous across the change (the discrete state is carried into the
        new system at the next step: :meth:`align`).  Raises :class:`.errors.FloatingBodyError` if
        the model changed since the copy was made (prepare it again from this one).
        """
        if not self.is_current(prepared):
            raise FloatingBodyError("this change was prepared on a model that has changed since: prepare it again")
        old_g2 = self.system.g2
        for name in _MODEL_FIELDS:
            setattr(self, name, getattr(prepared, name))
        if self.system.g2 is not old_g2:
            # xi = x - g2 u: the physical state x is continuous across the change; the
            # correction needs the next force, so it is applied at the next step.
            self._pending_g2 = old_g2 if self._pending_g2 is None else self._pending_g2

    def is_current(self, prepared: "Simulator") -> bool:
        """Whether a model made by :meth:`prepared` can still be adopted (this one has not changed since)."""
        return prepared._base_token is self.config_token

    @property
    def change_pending(self) -> bool:
        """Whether a rebuild's correction of the state waits for the next step's force."""
        return self._pending_g2 is not None

    def set_extra_damping(self, extra_damping) -> None:
        """Set a new per-mode linear damping; the motion state is kept."""
        self.adopt(self.prepared(extra_damping=extra_damping))

    def set_station_keeping(self, station_keeping) -> None:
        """Set a new per-mode station-keeping stiffness [N/m, N m/rad]; the motion state is kept."""
        self.adopt(self.prepared(station_keeping=station_keeping))

    def set_crane(self, crane: Crane) -> None:
        """Set a new payload mass, wire length or crane tip (hoisting, lift-off); the motion state is kept."""
        self.adopt(self.prepared(crane=crane))

    def _excitation_filters(self, heading_deg: float) -> tuple[ExcitationFilter, SensorLoads | None]:
        """Return the filter of the elevation that drives the vessel, and the other sensors' loads (None: none)."""
        sec = self.sections
        x, y = self.sensor_xy_m
        spread = self.spreading_s
        extra_at = None if sec is None or spread == 0 else sec.excitation
        loads = None
        if spread > 0 and self.load_sensors:
            filters = joint_filters(self.db, heading_deg, spread,
                                    [(x, y)] + [(sx, sy) for _, sx, sy in self.load_sensors], self.dt,
                                    noise=self._filter_noise, delay_steps=self.sensor_delay_steps, extra_at=extra_at,
                                    extra_scale=None if sec is None else sec.wave_scale)
            filters, fills = filters
            filters = [self._scaled(f) for f in filters]
            loads = SensorLoads(tuple(n for n, _, _ in self.load_sensors),
                                tuple((sx, sy) for _, sx, sy in self.load_sensors), tuple(filters[1:]),
                                self.sensor_delay_steps, filters[0].n_lead, tuple(fills))
            return filters[0], loads
        if sec is None:
            filt = excitation_filter(self.db, heading_deg, self.dt, sensor_x_m=x, sensor_y_m=y, spreading_s=spread)
        else:
            filt = excitation_filter(self.db, heading_deg, self.dt, extra=sec.excitation(heading_deg),
                                     extra_scale=sec.wave_scale, sensor_x_m=x, sensor_y_m=y, spreading_s=spread,
                                     extra_at=extra_at)
        return self._scaled(filt), loads

    @property
    def _filter_noise(self) -> float:
        """The noise the joint filters are made for: the sensors', at least :data:`.sensor_loads.FILTER_NOISE_FLOOR`."""
        return max(FILTER_NOISE_FLOOR, self.sensor_noise)

    def _residual(self, heading_deg: float) -> np.ndarray | None:
        """Return the cross spectrum of the loads the sensors leave unexplained (None: long-crested, none)."""
        if self.spreading_s <= 0:
            return None
        sec = self.sections
        joint = self.loads is not None
        positions = [self.sensor_xy_m] + ([(sx, sy) for _, sx, sy in self.load_sensors] if joint else [])
        residual = residual_spectrum(self.db, heading_deg, self.spreading_s, positions,
                                     noise=self._filter_noise if joint else 0.0,
                                     sensor_noise=self.sensor_noise if joint else 0.0,
                                     extra_at=None if sec is None else sec.excitation,
                                     extra_scale=None if sec is None else sec.wave_scale)
        return residual * self.wave_load_factor ** 2

    def _scaled(self, filt: ExcitationFilter) -> ExcitationFilter:
        """Return the filter times the estimated wave load factor (:meth:`set_corrections`)."""
        if self.wave_load_factor != 1.0:
            return dataclasses.replace(filt, taps=filt.taps * self.wave_load_factor)
        return filt

    def set_corrections(self, roll_restoring_factor: float = 1.0, wave_load_factor: float = 1.0) -> None:
        """
        Correct the model as estimated from measured motions (:mod:`.model_identification`); the state is kept.

        The roll restoring ``C[roll, roll]`` (``rho g V GM``) is taken times ``roll_restoring_factor``
        and every wave load times ``wave_load_factor`` (1, 1: the database's).
        """
        self.adopt(self.prepared(corrections=(roll_restoring_factor, wave_load_factor)))

    def set_sensor_position(self, x_m: float, y_m: float) -> None:
        """Take the elevation as measured at ``(x_m, y_m)`` from now on: a new excitation filter (state untouched)."""
        self.adopt(self.prepared(sensor_xy_m=(x_m, y_m)))

    def set_load_sensors(self, load_sensors) -> None:
        """Estimate the loads jointly from these other sensors too, ``(name, x_m, y_m)`` each (state untouched)."""
        self.adopt(self.prepared(load_sensors=load_sensors))

    def set_heading(self, heading_deg: float) -> None:
        """Set a new wave heading: a new excitation filter (the motion state is untouched)."""
        self.adopt(self.prepared(heading_deg=heading_deg))

    # -- state ----------------------------------------------------------------------------------
    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the outputs, :mod:`.model`."""
        return self.model.output_names

    def physical_state(self, force: np.ndarray | None = None) -> np.ndarray:
        """Return the state ``x = [q, q', x_r]`` at the current step, given the force at that step."""
        u = np.zeros(self.model.n_inputs) if force is None else force
        return self.xi + self.system.g2 @ u

    def reset(self, xi: np.ndarray | None = None) -> None:
        """Back to rest, or to the given discrete state ``xi``."""
        self.xi = np.zeros(self._nx) if xi is None else np.array(xi, dtype=float)
        self._pending_g2 = None

    # -- stepping -------------------------------------------------------------------------------
    def align(self, force: np.ndarray) -> None:
        """After a rebuild, carry the state into the new system's ``xi`` with the force of this step."""
        if self._pending_g2 is not None:
            self.xi = self.xi + (self._pending_g2 - self.system.g2) @ force
            self._pending_g2 = None

    def step(self, force: np.ndarray) -> np.ndarray:
        """One step with the excitation ``force`` (n_inputs,) at the current time; returns the outputs then."""
        self.align(force)
        z = self._fused @ np.concatenate((self.xi, force))
        self.xi = z[:self._nx]
        return z[self._nx:] + self.system.y0

    def advance(self, forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Step with the forces (K, n_inputs) from the current state: return ``xi`` before each step and the outputs.

        The live route by blocks (:meth:`.predictor.Predictor.advance`): only
        the state recursion runs step by step; the outputs of all steps are one
        matrix product.  Equal to :meth:`step` on each force in turn to round-off.
        """
        forces = np.asarray(forces, dtype=float)
        n_t = len(forces)
        xi_before = np.empty((n_t, self._nx))
        if n_t == 0:
            return xi_before, np.empty((0, len(self.system.y0)))
        self.align(forces[0])
        sysd = self.system
        drive = forces @ sysd.gamma.T
        phi, xi = sysd.phi, self.xi
        for k in range(n_t):
            xi_before[k] = xi
            xi = phi @ xi + drive[k]
        self.xi = xi
        return xi_before, xi_before @ sysd.c.T + forces @ sysd.d.T + sysd.y0

    def simulate_forces(self, forces: np.ndarray, xi0: np.ndarray | None = None) -> np.ndarray:
        """
        Whole-record run from ``xi0`` (default rest) with forces (n_t, N); outputs (n_t, ny).

        The same fused matrix as :meth:`step`, step by step: the outputs equal
        those of :meth:`step` called on each force in turn, to the last bit.
        The simulator's own state is left unchanged.
        """
        forces = np.asarray(forces, dtype=float)
        n_t = len(forces)
        xi = np.zeros(self._nx) if xi0 is None else np.array(xi0, dtype=float)
        out = np.empty((n_t, len(self.system.y0)))
        fused, nx = self._fused, self._nx
        buf = np.empty(nx + forces.shape[1])
        for k in range(n_t):
            buf[:nx] = xi
            buf[nx:] = forces[k]
            z = fused @ buf
            xi = z[:nx]
            out[k] = z[nx:]
        return out + self.system.y0

    def simulate_forces_fast(self, forces: np.ndarray, xi0: np.ndarray | None = None,
                             chunk: int = 20000) -> np.ndarray:
        """
        Whole-record run by blocks in modal coordinates: the result of :meth:`simulate_forces` to round-off.

        The record is cut into blocks of ``L`` steps.  Within a block the
        outputs are linear in the state at the block start and the block's
        forces: ``Y_b = [xi_b, u_b] @ W`` (the free responses ``c phi^i`` and
        the Markov parameters, one matrix product for all blocks), and the state
        steps from block to block by ``phi^L``.  That block recursion runs in
        modal coordinates (:func:`_modal_scan`), once per real eigenvalue or
        complex-conjugate pair (the pair's partner is its conjugate, so the
        real coordinates ``2 Re``, ``-2 Im`` of one of them carry both).  The
        positions of modes without restoring (surge, sway, yaw of a free vessel,
        those of them without station keeping) feed back into nothing: they are
        pure integrators, whose Jordan blocks would make a modal basis singular,
        so they are summed (``cumsum``) from block to block; with station
        keeping a position feeds back and joins the modal basis.  Only the force columns that are not all zero enter
        (a beam sea excites three of the eight); ``chunk`` steps are done at a
        time so that the memory stays bounded.

        A modal basis is only as good as its conditioning: when the eigenvectors
        are nearly dependent (repeated or nearly defective eigenvalues, as the
        section memory states of :mod:`.sectional_model` can bring), the result
        would lose ``log10(cond)`` digits, so the record is run step by step
        (:meth:`simulate_forces`) instead.
        """
        forces = np.asarray(forces, dtype=float)
        n_t = len(forces)
        ny = len(self.system.y0)
        out = np.empty((n_t, ny))
        if n_t == 0:
            return out
        xi0 = np.zeros(self._nx) if xi0 is None else np.asarray(xi0, dtype=float)
        cols = tuple(np.nonzero(np.any(forces != 0.0, axis=0))[0])
        blk = self._block_matrices(cols)
        if blk["cond"] > MODAL_BASIS_MAX_COND:
            return self.simulate_forces(forces, xi0)
        n_blk, lam, n_real = blk["L"], blk["lam"], blk["n_real"]
        chunk = max(n_blk, -(-chunk // n_blk) * n_blk)
        s = blk["tinv"] @ xi0[blk["rest"]]                   # modal state, real coordinates
        q_free = xi0[blk["free"]].copy()
        nu = len(cols)
        for lo in range(0, n_t, chunk):
            f = forces[lo:lo + chunk, cols] if nu else np.zeros((min(chunk, n_t - lo), 0))
            m = len(f)
            nb = -(-m // n_blk)
            u = np.zeros((nb * n_blk, nu))
            u[:m] = f
            u = u.reshape(nb, n_blk * nu)
            g = u @ blk["drive"]                             # (nb, n_s): the block's forcing of the modal state
            states, s_next = _modal_scan(lam, n_real, s, g)   # the modal state at each block start
            x = np.empty((nb, blk["out"].shape[0]))           # [modal state, free states, forces, 1]
            n_s = len(s)
            x[:, :n_s] = states
            x[:, n_s + len(q_free):-1] = u
            x[:, -1] = 1.0
            if len(q_free):
                incr = states @ blk["free_from_modal"] + u @ blk["free_drive"]  # q_free[b+1] - q_free[b]
                qf = x[:, n_s:n_s + len(q_free)]
                qf[0] = q_free
                np.cumsum(incr[:-1], axis=0, out=qf[1:])
                qf[1:] += q_free
                q_free = qf[-1] + incr[-1]
            if m == nb * n_blk:
                np.matmul(x, blk["out"], out=out[lo:lo + m].reshape(nb, n_blk * ny))
            else:
                out[lo:lo + m] = (x @ blk["out"]).reshape(nb * n_blk, ny)[:m]
            s = s_next
        return out

    def _block_matrices(self, cols: tuple[int, ...], n_blk: int = 8) -> dict:
        """Return the block maps of :meth:`simulate_forces_fast` for the force columns ``cols`` (cached per system)."""
        cache = getattr(self, "_block_cache", None)
        if cache is not None and cache[0] is self.system and cache[1] == cols:
            return cache[2]
        sysd = self.system
        phi, gam, c, d = sysd.phi, sysd.gamma[:, list(cols)], sysd.c, sysd.d[:, list(cols)]
        nx, ny, nu = self._nx, c.shape[0], len(cols)
        a = self.model.a
        free = np.nonzero(~np.any(a != 0.0, axis=0))[0]              # states nothing depends on
        rest = np.setdiff1d(np.arange(nx), free)
        # one step after another: obs[i] = c phi^i, markov[i] = c phi^(i-1) gamma, reach[i] = phi^i gamma
        obs = np.empty((n_blk, ny, nx))
        reach = np.empty((n_blk, nx, nu))
        power = np.eye(nx)
        for i in range(n_blk):
            obs[i] = c @ power
            reach[i] = power @ gam
            power = phi @ power
        phi_l = power                                                 # phi^L
        w_state = obs.transpose(2, 0, 1).reshape(nx, n_blk * ny)      # xi_b -> Y_b
        w_force = np.zeros((n_blk, nu, n_blk, ny))                     # u_b -> Y_b
        for i in range(n_blk):
            w_force[i, :, i] = d.T
            for j in range(i):
                w_force[j, :, i] = (c @ reach[i - 1 - j]).T
        w_force = w_force.reshape(n_blk * nu, n_blk * ny)
        drive_full = np.concatenate([reach[n_blk - 1 - j] for j in range(n_blk)], axis=1)  # u_b -> xi_{b+1}
        # modal basis of the non-integrating states, real coordinates: a real eigenvector, or the real
        # and imaginary parts of one eigenvector of each complex pair
        lam1, vec = np.linalg.eig(phi[np.ix_(rest, rest)])
        real = np.abs(lam1.imag) <= 1e-12 * np.abs(lam1)
        upper = (lam1.imag > 0) & ~real
        order = np.concatenate([np.nonzero(real)[0], np.nonzero(upper)[0]])
        if np.count_nonzero(real) + 2 * np.count_nonzero(upper) != len(rest):
            raise FloatingBodyError("the discrete system's eigenvalues do not come in conjugate pairs")
        n_real = int(np.count_nonzero(real))
        basis = [vec[:, k].real for k in np.nonzero(real)[0]]
        for k in np.nonzero(upper)[0]:
            basis += [vec[:, k].real, vec[:, k].imag]
        t = np.column_stack(basis)                                    # xi_rest = t s
        lam = lam1[order] ** n_blk
        tinv = np.linalg.inv(t)
        out_rows = [t.T @ w_state[rest]]
        blk = dict(L=n_blk, lam=lam, n_real=n_real, free=free, rest=rest, tinv=tinv,
                   drive=(tinv @ drive_full[rest]).T, cond=float(np.linalg.cond(t)))
        if len(free):
            blk["free_from_modal"] = (phi_l[np.ix_(free, rest)] @ t).T
            blk["free_drive"] = drive_full[free].T
            out_rows.append(w_state[free])
        out_rows += [w_force, np.tile(sysd.y0, n_blk)[None]]
        blk["out"] = np.vstack(out_rows)
        self._block_cache = (self.system, cols, blk)
        return blk

    # -- waves ----------------------------------------------------------------------------------
    def simulate_elevation(self, eta: np.ndarray, xi0: np.ndarray | None = None, fast: bool = False
                           ) -> np.ndarray:
        """Hindcast: the exact linear response (n_t, ny) to the whole elevation record ``eta`` at ``dt``."""
        eta = np.asarray(eta, dtype=float)
        if eta.ndim != 1 or not np.all(np.isfinite(eta)):
            raise FloatingBodyError("elevation record must be a 1-D array of finite values [m]")
        forces = self.excitation.force(eta)
        return (self.simulate_forces_fast if fast else self.simulate_forces)(forces, xi0)

    def steady_state(self, omega, force_amplitude, t0: float = 0.0) -> np.ndarray:
        """
        Return the discrete state ``xi`` at time ``t0`` of the periodic response to ``sum Re[F_k exp(-i w_k t)]``.

        ``omega`` is a frequency or an array (n,) [rad/s], ``force_amplitude`` the
        complex force (N,) or (n, N) at each.  Starting there, a wave run has no
        transient: lightly damped modes (the gamma-roll mode has a damping ratio
        near 0.001) would otherwise need thousands of seconds to settle.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        force = np.asarray(force_amplitude, dtype=complex).reshape(len(omega), -1)
        nx = self._nx
        z = np.exp(-1j * omega * self.dt)
        out = np.zeros(nx, dtype=complex)
        eye = np.eye(nx)
        rhs = self.system.gamma @ force.T                                   # (nx, n)
        for k in range(len(omega)):
            out += np.linalg.solve(z[k] * eye - self.system.phi, rhs[:, k]) * np.exp(-1j * omega[k] * t0)
        return out.real


def steady_sea_run(sim: Simulator, components, duration_s: float) -> np.ndarray:
    """
    Return ``duration_s`` of the sea ``components`` (:class:`.waves.WaveComponents`), no transient: outputs (n_t, ny).

    The record is sampled one FIR length beyond both ends (the excitation sees
    the elevation before and after the window), the run starts on the periodic
    solution (:meth:`Simulator.steady_state`) and uses the fast whole-record path.
    """
    dt, n = sim.dt, int(round(duration_s / sim.dt))
    pad = sim.excitation.n_taps
    eta = components.elevation(np.arange(-pad, n + pad) * dt)
    force = sim.excitation.force(eta)[pad:pad + n]
    f_amp = sim.excitation.frequency_response(components.omega) * components.complex_amplitudes[:, None]
    return sim.simulate_forces_fast(force, sim.steady_state(components.omega, f_amp, t0=0.0))
