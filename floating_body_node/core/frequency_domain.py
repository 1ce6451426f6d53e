"""
Frequency-domain response: RAOs and natural periods of the 6 + N modes.

The motion amplitudes per metre of wave amplitude solve, at each frequency,

``[-omega^2 (M + A(omega)) - i omega (B(omega) + B_extra) + C] xi = F(omega, beta)``

with the time dependence ``Re[xi exp(-i omega t)]`` of :mod:`.conventions`.
Database coefficients are interpolated linearly in ``omega`` between the BEM
frequencies (exact on the database grid).  Arrays are indexed
``[frequency, mode]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from .database import HydroDatabase
from .errors import FloatingBodyError

__all__ = ["extra_damping_vector", "interpolate_coefficients", "rao", "amplitude_phase_deg", "NaturalMode",
           "natural_modes"]


def extra_damping_vector(db: HydroDatabase, extra_damping: Mapping[str, float] | Sequence[float] | None
                         ) -> np.ndarray:
    """
    Per-mode linear damping [N s/m or N m s/rad] as a vector in the database's mode order.

    ``extra_damping`` is a mapping ``{mode name: value}`` or a sequence of one
    value per mode (the node parameter ``extra_damping``).
    """
    out = np.zeros(db.n_dof)
    if extra_damping is None:
        return out
    if isinstance(extra_damping, Mapping):
        for name, value in extra_damping.items():
            out[db.index(name)] = float(value)
    else:
        values = np.asarray(extra_damping, dtype=float)
        if values.shape != (db.n_dof,):
            raise FloatingBodyError(f"extra_damping: expected {db.n_dof} values, one per mode "
                                    f"({', '.join(db.dof_names)}), found {values.size}")
        out[:] = values
    if not np.all(np.isfinite(out)) or np.any(out < 0):
        raise FloatingBodyError(f"extra_damping: values must be finite and >= 0, found {out.tolist()}")
    return out


def interpolate_coefficients(db: HydroDatabase, omega: np.ndarray, heading_deg: float):
    """
    ``A(omega)``, ``B(omega)`` (n, N, N) and ``F(omega)`` (n, N) at ``heading_deg``, linear in omega.

    Outside the database range ``A`` takes its end values, ``B`` and ``F`` go to
    zero past the top (short waves) and are clamped at the bottom.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if np.any(omega < db.omega[0] * (1 - 1e-12)) or np.any(omega > db.omega[-1] * (1 + 1e-12)):
        raise FloatingBodyError(f"omega outside the database range [{db.omega[0]:.4g}, {db.omega[-1]:.4g}] "
                                "rad/s; re-run the precompute with a wider range")
    n = db.n_dof

    def interp(values: np.ndarray) -> np.ndarray:
        flat = values.reshape(len(db.omega), -1)
        out = np.empty((len(omega), flat.shape[1]), dtype=flat.dtype)
        for k in range(flat.shape[1]):
            if np.iscomplexobj(flat):
                out[:, k] = (np.interp(omega, db.omega, flat[:, k].real)
                             + 1j * np.interp(omega, db.omega, flat[:, k].imag))
            else:
                out[:, k] = np.interp(omega, db.omega, flat[:, k])
        return out

    added_mass = interp(db.added_mass).reshape(len(omega), n, n)
    damping = interp(db.radiation_damping).reshape(len(omega), n, n)
    force = interp(db.excitation_at_heading(heading_deg))
    return added_mass, damping, force


def response_matrix(db: HydroDatabase, omega: float, added_mass: np.ndarray, damping: np.ndarray,
                    extra: np.ndarray) -> np.ndarray:
    """Return the dynamic stiffness ``-omega^2 (M + A) - i omega (B + B_extra) + C`` at one frequency."""
    return (-omega ** 2 * (db.mass + added_mass) - 1j * omega * (damping + np.diag(extra))
            + db.stiffness)


def rao(db: HydroDatabase, omega: np.ndarray, heading_deg: float,
        extra_damping: Mapping[str, float] | Sequence[float] | None = None) -> np.ndarray:
    """Complex response amplitude operators ``xi(omega)`` (n_omega, N) per metre of wave amplitude."""
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    extra = extra_damping_vector(db, extra_damping)
    added_mass, damping, force = interpolate_coefficients(db, omega, heading_deg)
    out = np.empty((len(omega), db.n_dof), dtype=complex)
    for k, w in enumerate(omega):
        out[k] = np.linalg.solve(response_matrix(db, w, added_mass[k], damping[k], extra), force[k])
    return out


def amplitude_phase_deg(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Amplitude and phase [deg] of complex amplitudes, a positive phase being a lag.

    With ``x(t) = Re[X exp(-i omega t)] = |X| cos(omega t - arg X)``, the lag
    behind the wave crest at the origin is ``arg X``.
    """
    return np.abs(x), np.degrees(np.angle(x))


@dataclass(frozen=True)
class NaturalMode:
    """An undamped natural mode with the added mass at its own frequency."""

    label: str              # the mode that dominates its kinetic energy
    omega: float            # [rad/s]
    shape: np.ndarray       # (N,) normalized to 1 on the dominant mode

    @property
    def period(self) -> float:
        """Natural period [s]."""
        return 2.0 * np.pi / self.omega


def natural_modes(db: HydroDatabase, tol: float = 1e-10, max_iter: int = 200) -> list[NaturalMode]:
    """
    Undamped natural modes of ``C v = omega^2 (M + A(omega)) v``, each at its own omega.

    Every non-zero branch of the generalized eigenproblem is followed by a
    fixed-point iteration ``omega <- sqrt(eig(C, M + A(omega)))``, the branch
    being tracked by the modal assurance criterion.  Modes of zero stiffness
    (surge, sway, yaw of a free-floating body) are left out.
    """
    from scipy.linalg import eig

    def eigs(w: float):
        a, _, _ = interpolate_coefficients(db, np.array([min(max(w, db.omega[0]), db.omega[-1])]), 0.0)
        lam, vec = eig(db.stiffness, db.mass + a[0])
        return lam.real, vec.real, db.mass + a[0]

    lam0, vec0, _ = eigs(db.omega[len(db.omega) // 3])
    scale = np.max(np.abs(lam0))
    out = []
    for k in np.argsort(lam0):
        if lam0[k] <= 1e-9 * scale:
            continue
        w, v = np.sqrt(lam0[k]), vec0[:, k]
        for _ in range(max_iter):
            lam, vec, _ = eigs(w)
            mac = np.abs(vec.T @ v) ** 2 / (np.sum(vec ** 2, axis=0) * (v @ v))
            j = int(np.argmax(mac))
            w_new, v = np.sqrt(max(lam[j], 0.0)), vec[:, j]
            if abs(w_new - w) <= tol * w:
                w = w_new
                break
            w = w_new
        _, _, mass = eigs(w)
        energy = v * (mass @ v)
        dominant = int(np.argmax(np.abs(energy)))
        out.append(NaturalMode(db.dof_names[dominant], float(w), v / v[dominant]))
    return out
