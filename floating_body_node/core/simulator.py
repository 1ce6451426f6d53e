"""Discrete-time simulator of the vessel: one-step and whole-record entry points on the same matrices.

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

import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from .database import HydroDatabase
from .errors import FloatingBodyError
from .excitation import ExcitationFilter, excitation_filter
from .frequency_domain import extra_damping_vector
from .model import ContinuousModel, Crane, build_continuous_model, crane_matrices, crane_of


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


class Simulator:
    """The vessel in the time domain: model, discrete system, excitation filter, state.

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
    crane
        Payload mass, wire length and crane tip (default: the database's).
    """

    def __init__(self, db: HydroDatabase, radiation, *, dt: float = 0.05, heading_deg: float = 90.0,
                 extra_damping=None, crane: Crane | None = None) -> None:
        self.db = db
        self.radiation = radiation
        self.dt = float(dt)
        self.heading_deg = float(heading_deg)
        self.extra_damping = extra_damping_vector(db, extra_damping)
        self.crane = crane_of(db) if crane is None else crane
        self._mass, self._stiffness = (db.mass, db.stiffness) if crane is None else crane_matrices(db, crane)
        self.rebuild_time_s = 0.0
        self._build()
        self.excitation: ExcitationFilter = excitation_filter(db, self.heading_deg, self.dt)
        self.xi = np.zeros(self.model.n_states)
        self._pending_g2: np.ndarray | None = None

    # -- construction ---------------------------------------------------------------------------
    def _build(self) -> None:
        t0 = time.perf_counter()
        self.model = build_continuous_model(self.db, self.radiation, self.extra_damping, self._mass,
                                            self._stiffness, self.crane)
        self.system = discretize(self.model, self.dt)
        self._fused = self.system.fused
        self._nx = self.model.n_states
        self.rebuild_time_s = time.perf_counter() - t0

    def _rebuild_keeping_state(self) -> None:
        old_g2 = self.system.g2
        self._build()
        # xi = x - g2 u: the physical state x is continuous across the change; the
        # correction needs the next force, so it is applied at the next step.
        self._pending_g2 = old_g2 if self._pending_g2 is None else self._pending_g2

    def set_extra_damping(self, extra_damping) -> None:
        """New per-mode linear damping; the motion state is kept."""
        self.extra_damping = extra_damping_vector(self.db, extra_damping)
        self._rebuild_keeping_state()

    def set_crane(self, crane: Crane) -> None:
        """New payload mass, wire length or crane tip (hoisting, lift-off); the motion state is kept."""
        self._mass, self._stiffness = crane_matrices(self.db, crane)
        self.crane = crane
        self._rebuild_keeping_state()

    def set_heading(self, heading_deg: float) -> None:
        """New wave heading: a new excitation filter (the motion state is untouched)."""
        self.excitation = excitation_filter(self.db, heading_deg, self.dt)
        self.heading_deg = float(heading_deg)

    # -- state ----------------------------------------------------------------------------------
    @property
    def output_names(self) -> tuple[str, ...]:
        """Names of the outputs, :mod:`.model`."""
        return self.model.output_names

    def physical_state(self, force: np.ndarray | None = None) -> np.ndarray:
        """The state ``x = [q, q', x_r]`` at the current step, given the force at that step."""
        u = np.zeros(self.model.n_dof) if force is None else force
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
        """One step with the excitation ``force`` (N,) at the current time; returns the outputs then."""
        self.align(force)
        z = self._fused @ np.concatenate((self.xi, force))
        self.xi = z[:self._nx]
        return z[self._nx:] + self.system.y0

    def simulate_forces(self, forces: np.ndarray, xi0: np.ndarray | None = None) -> np.ndarray:
        """Whole-record run from ``xi0`` (default rest) with forces (n_t, N); outputs (n_t, ny).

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
        """Whole-record run in modal coordinates: the result of :meth:`simulate_forces` to round-off.

        The positions of modes without restoring (surge, sway, yaw of a free
        vessel) feed back into nothing: they are pure integrators, whose
        Jordan blocks would make a modal basis singular, so they are summed
        (``cumsum``) from the other states.  The others are diagonalized; the
        recursion of each discrete mode ``z[n+1] = lambda z[n] + w[n]`` runs in
        ``scipy.signal.lfilter``, and inputs and outputs are matrix products,
        ``chunk`` steps at a time so that the memory stays bounded.
        """
        from scipy.signal import lfilter

        forces = np.asarray(forces, dtype=float)
        n_t = len(forces)
        xi0 = np.zeros(self._nx) if xi0 is None else np.asarray(xi0, dtype=float)
        free, rest, lam, vec, vinv_gamma, c_vec = self._modal()
        phi, gamma = self.system.phi, self.system.gamma
        c_free = self.system.c[:, free]
        free_from_modal = phi[np.ix_(free, rest)] @ vec                  # (n_free, n_rest)
        out = np.empty((n_t, len(self.system.y0)))
        z = np.linalg.solve(vec, xi0[rest]).astype(complex)              # modal state at the chunk start
        q_free = xi0[free].copy()
        for lo in range(0, n_t, chunk):
            f = forces[lo:lo + chunk]
            m = len(f)
            w = f @ vinv_gamma.T                                         # (m, n_rest) modal forcing
            zz = np.empty((m, len(lam)), dtype=complex)
            zz[0] = z
            if m > 1:
                for k in range(len(lam)):
                    # z[n+1] = lambda z[n] + w[n]: lfilter's y[n] = lambda y[n-1] + w[n], y[-1] = z[0]
                    zz[1:, k] = lfilter([1.0], [1.0, -lam[k]], w[:-1, k], zi=np.array([lam[k] * z[k]]))[0]
            z = lam * zz[-1] + w[-1]
            y = (zz @ c_vec.T).real + f @ self.system.d.T
            if len(free):
                incr = (zz @ free_from_modal.T).real + f @ gamma[free].T  # xi_free[n+1] - xi_free[n]
                qf = np.empty((m, len(free)))
                qf[0] = q_free
                qf[1:] = q_free + np.cumsum(incr[:-1], axis=0)
                q_free = qf[-1] + incr[-1]
                y += qf @ c_free.T
            out[lo:lo + m] = y + self.system.y0
        return out

    def _modal(self):
        cache = getattr(self, "_modal_cache", None)
        if cache is not None and cache[0] is self.system:
            return cache[1]
        a = self.model.a
        free = np.nonzero(~np.any(a != 0.0, axis=0))[0]             # states nothing depends on
        rest = np.setdiff1d(np.arange(self._nx), free)
        lam, vec = np.linalg.eig(self.system.phi[np.ix_(rest, rest)])
        vinv_gamma = np.linalg.solve(vec, self.system.gamma[rest])
        c_vec = self.system.c[:, rest] @ vec
        out = (free, rest, lam, vec, vinv_gamma, c_vec)
        self._modal_cache = (self.system, out)
        return out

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
        """The discrete state ``xi`` at time ``t0`` of the periodic response to ``sum Re[F_k exp(-i w_k t)]``.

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
