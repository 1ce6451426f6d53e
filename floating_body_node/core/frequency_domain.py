"""
Frequency-domain response: RAOs and natural periods of the 6 + N modes.

The motion amplitudes per metre of wave amplitude solve, at each frequency,

``[-omega^2 (M + A(omega)) - i omega (B(omega) + B_extra) + C + K_sk] xi = F(omega, beta)``

with the time dependence ``Re[xi exp(-i omega t)]`` of :mod:`.conventions`.
``B_extra`` is the node's ``extra_damping`` and ``K_sk`` the diagonal
``station_keeping_stiffness`` (moorings or dynamic positioning as a linear
spring per mode: without it surge, sway and yaw have no restoring).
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

__all__ = ["extra_damping_vector", "station_keeping_vector", "dp_station_keeping", "interpolate_coefficients",
           "rao", "amplitude_phase_deg", "NaturalMode", "natural_modes", "roll_natural_frequency",
           "roll_radiation_damping_at_resonance"]

#: The modes a mooring or a DP system holds (:func:`dp_station_keeping`).
STATION_KEPT_MODES = ("surge", "sway", "yaw")


def _per_mode_vector(db: HydroDatabase, values: Mapping[str, float] | Sequence[float] | None, parameter: str,
                     units: str) -> np.ndarray:
    """
    Return per-mode ``values`` as a vector in the database's mode order, checked: finite and >= 0.

    ``values`` is None (all zero), a mapping ``{mode name: value}`` (the modes
    not named are zero) or a sequence of one value per mode.  Errors name
    ``parameter`` and say what to fix; ``units`` is what the values are in.
    """
    out = np.zeros(db.n_dof)
    if values is None:
        return out
    if isinstance(values, Mapping):
        for name, value in values.items():
            try:
                k = db.index(name)
            except FloatingBodyError as exc:
                raise type(exc)(f"{parameter}: {exc}") from None
            try:
                out[k] = float(value)
            except (TypeError, ValueError):
                raise FloatingBodyError(f"{parameter}: the value of {name!r} must be a number [{units}], "
                                        f"found {value!r}") from None
    else:
        try:
            array = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise FloatingBodyError(f"{parameter}: expected numbers [{units}], one per mode "
                                    f"({', '.join(db.dof_names)}), found {values!r}") from None
        if array.shape != (db.n_dof,):
            raise FloatingBodyError(f"{parameter}: expected {db.n_dof} values, one per mode "
                                    f"({', '.join(db.dof_names)}), found {array.size}")
        out[:] = array
    bad = [name for name, v in zip(db.dof_names, out) if not (np.isfinite(v) and v >= 0)]
    if bad:
        raise FloatingBodyError(f"{parameter}: values must be finite and >= 0 [{units}] (0: none), found "
                                f"{out.tolist()}; fix the value of {', '.join(bad)}")
    return out


def extra_damping_vector(db: HydroDatabase, extra_damping: Mapping[str, float] | Sequence[float] | None
                         ) -> np.ndarray:
    """
    Per-mode linear damping [N s/m or N m s/rad] as a vector in the database's mode order.

    ``extra_damping`` is a mapping ``{mode name: value}`` or a sequence of one
    value per mode (the node parameter ``extra_damping``).
    """
    return _per_mode_vector(db, extra_damping, "extra_damping", "N s/m for translations, N m s/rad for rotations")


def station_keeping_vector(db: HydroDatabase, values: Mapping[str, float] | Sequence[float] | None
                           ) -> np.ndarray:
    """
    Per-mode station-keeping stiffness [N/m or N m/rad] as a vector in the database's mode order.

    ``values`` is a mapping ``{mode name: value}`` or a sequence of one value
    per mode (the node parameter ``station_keeping_stiffness``): moorings or a
    dynamic-positioning system as a linear spring on each mode, added to the
    diagonal of the restoring ``C``.  Zero (or None) leaves a mode free.
    """
    return _per_mode_vector(db, values, "station_keeping_stiffness",
                            "N/m for translations, N m/rad for rotations")


def dp_station_keeping(db: HydroDatabase, period_s: float = 120.0, damping_ratio: float = 0.15
                       ) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the stiffness and damping vectors of a DP system holding surge, sway and yaw.

    Each of surge, sway and yaw becomes a one-degree-of-freedom oscillator of
    natural period ``period_s`` (``omega_n = 2 pi / period_s``) and critical
    damping ratio ``damping_ratio``, with the inertia ``m = M_ii + A_ii`` of
    the database's mass and its added mass at its lowest frequency (the
    nearest it has to ``omega_n``):

    ``k = m omega_n^2`` [N/m or N m/rad], ``b = 2 zeta m omega_n`` [N s/m or N m s/rad].

    The period is a DP controller's usual bandwidth (Fossen, Handbook of Marine
    Craft Hydrodynamics and Motion Control, the DP chapter): 100-150 s, far below
    the waves.  A controller is tuned to about 0.7 of critical, but it acts on
    the low-frequency motion only (its wave filter); a constant linear damping
    acts on the waves too (``2 zeta w_n / w`` of the inertia term), so the
    default is 0.15: the slow modes decay e-fold in two minutes, and the
    wave-frequency peaks move by 0-4 % (docs/method.md).  Modes
    other than surge, sway and yaw get zeros; the vectors are in the
    database's mode order, for ``station_keeping_stiffness`` and
    ``extra_damping``.
    """
    if not (np.isfinite(period_s) and period_s > 0):
        raise FloatingBodyError(f"DP period must be > 0 s, found {period_s}")
    if not (np.isfinite(damping_ratio) and damping_ratio >= 0):
        raise FloatingBodyError(f"DP damping ratio must be >= 0, found {damping_ratio}")
    omega_n = 2.0 * np.pi / period_s
    stiffness, damping = np.zeros(db.n_dof), np.zeros(db.n_dof)
    for name in STATION_KEPT_MODES:
        if name not in db.dof_names:
            continue
        k = db.index(name)
        inertia = db.mass[k, k] + db.added_mass[0, k, k]
        stiffness[k] = inertia * omega_n ** 2
        damping[k] = 2.0 * damping_ratio * inertia * omega_n
    return stiffness, damping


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
                    extra: np.ndarray, station_keeping: np.ndarray | None = None) -> np.ndarray:
    """
    Return the dynamic stiffness at one frequency.

    ``-omega^2 (M + A) - i omega (B + diag(extra)) + C + diag(station_keeping)``;
    ``extra`` and ``station_keeping`` are per-mode vectors
    (:func:`extra_damping_vector`, :func:`station_keeping_vector`; None: none).
    """
    restoring = db.stiffness if station_keeping is None else db.stiffness + np.diag(station_keeping)
    return (-omega ** 2 * (db.mass + added_mass) - 1j * omega * (damping + np.diag(extra))
            + restoring)


def rao(db: HydroDatabase, omega: np.ndarray, heading_deg: float,
        extra_damping: Mapping[str, float] | Sequence[float] | None = None,
        station_keeping: Mapping[str, float] | Sequence[float] | None = None) -> np.ndarray:
    """
    Complex response amplitude operators ``xi(omega)`` (n_omega, N) per metre of wave amplitude.

    ``extra_damping`` and ``station_keeping`` (the node parameters
    ``extra_damping`` and ``station_keeping_stiffness``) are mappings
    ``{mode: value}`` or one value per mode; None: none.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    extra = extra_damping_vector(db, extra_damping)
    keeping = station_keeping_vector(db, station_keeping)
    added_mass, damping, force = interpolate_coefficients(db, omega, heading_deg)
    out = np.empty((len(omega), db.n_dof), dtype=complex)
    for k, w in enumerate(omega):
        out[k] = np.linalg.solve(response_matrix(db, w, added_mass[k], damping[k], extra, keeping), force[k])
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


def natural_modes(db: HydroDatabase, tol: float = 1e-10, max_iter: int = 200,
                  station_keeping: Mapping[str, float] | Sequence[float] | None = None) -> list[NaturalMode]:
    """
    Undamped natural modes of ``(C + K_sk) v = omega^2 (M + A(omega)) v``, each at its own omega.

    ``K_sk`` is the diagonal station-keeping stiffness (:func:`station_keeping_vector`;
    None: none).  Every non-zero branch of the generalized eigenproblem is
    followed by a fixed-point iteration ``omega <- sqrt(eig(C + K_sk, M + A(omega)))``,
    the branch being tracked by the modal assurance criterion; ``A`` takes its
    end values outside the database's frequencies.  Modes of zero stiffness
    (surge, sway, yaw of a free-floating body, those of them without station
    keeping) are left out; with station keeping their slow modes are in.
    """
    from scipy.linalg import eig

    restoring = db.stiffness + np.diag(station_keeping_vector(db, station_keeping))

    def eigs(w: float):
        a, _, _ = interpolate_coefficients(db, np.array([min(max(w, db.omega[0]), db.omega[-1])]), 0.0)
        lam, vec = eig(restoring, db.mass + a[0])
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


def roll_natural_frequency(db: HydroDatabase, station_keeping=None) -> float:
    """Return the natural frequency [rad/s] of the mode dominated by roll (:func:`natural_modes`)."""
    modes = [m for m in natural_modes(db, station_keeping=station_keeping) if m.label == "roll"]
    if not modes:
        raise FloatingBodyError(f"{db.source}: no natural mode dominated by roll")
    return modes[0].omega


def roll_radiation_damping_at_resonance(db: HydroDatabase, station_keeping=None) -> float:
    """
    Return the radiation roll damping ``B[roll, roll]`` [N m s/rad] at the roll natural frequency.

    The frequency is held within the database's range.  A roll damping "k times the model's" is
    ``k (B_rad + b_extra) - B_rad`` of extra damping at that frequency (:mod:`.model_error`,
    :mod:`.model_identification`).
    """
    roll = db.index("roll")
    omega_n = float(np.clip(roll_natural_frequency(db, station_keeping), db.omega[0], db.omega[-1]))
    _, damping, _ = interpolate_coefficients(db, np.array([omega_n]), 0.0)
    return float(damping[0, roll, roll])
