"""
Frequency-domain statistics of one case: standard deviations and 3-hour most probable maxima.

The response spectrum of an output with the RAO ``H(omega)`` (per metre of wave
amplitude, :func:`..core.frequency_domain.rao` for the modes and
:func:`..core.model.load_raos` for the payload's loads and motions) in the
JONSWAP sea ``S(omega)`` of :func:`..core.waves.jonswap_spectrum` (gamma 3.3,
sigma 0.07 / 0.09, ``int_0^inf S = Hs^2 / 16``) is ``S_r = |H|^2 S``; its
moments come from :func:`..core.waves.spectral_moments`, and

- ``std = sqrt(m0)``,
- ``mpm_3h = std sqrt(2 ln(T / Tz))``, ``Tz = 2 pi sqrt(m0 / m2)``, ``T = 3 h``: the mode of the
  largest of ``T / Tz`` Rayleigh-distributed maxima (a narrow-banded Gaussian response; DNV-RP-C205
  sec. 3.3.5, DNV-ST-N001 sec. 4.3).

Units are those of the outputs (:mod:`..core.model`): m, rad, N; the payload's
values are the dynamic part (the tension's static ``m_p g`` is left out).
The integration runs over the database's frequency band on a grid of
``omega_step`` (the spectrum beyond the band, under 1 % of its variance for
Tp >= 6 s with the crane barge's 3 rad/s, is left out, as the RAOs are not
known there).  The damping is the database's radiation damping plus the
node's ``extra_damping``, and the restoring the database's plus the node's
``station_keeping_stiffness`` (moorings or DP as a linear spring per mode), as
in the node; without station keeping surge, sway and yaw are free (no restoring).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..core.database import HydroDatabase
from ..core.frequency_domain import rao
from ..core.model import Crane, crane_matrices, load_raos
from ..core.waves import jonswap_spectrum, spectral_moments

#: The reference duration of the most probable maximum [s] (a 3-hour sea state).
MPM_DURATION_S = 3 * 3600.0
#: Default frequency step of the integration [rad/s]: the lightly damped pendulum modes of the crane barge
#: (1 % of critical at 0.5-0.6 rad/s) are 0.01 rad/s wide at half power.
OMEGA_STEP = 0.001
#: JONSWAP peak enhancement of the operability tables.
GAMMA = 3.3


@dataclass(frozen=True)
class ResponseStatistics:
    """Per output, in the order of ``names``: standard deviation, zero-up-crossing period [s], 3-hour MPM."""

    names: tuple[str, ...]
    std: np.ndarray
    tz_s: np.ndarray
    mpm_3h: np.ndarray

    def as_dict(self) -> dict[str, float]:
        """``{<name>_std: ..., <name>_mpm_3h: ...}`` in the table's order."""
        out: dict[str, float] = {}
        for k, name in enumerate(self.names):
            out[f"{name}_std"] = float(self.std[k])
            out[f"{name}_mpm_3h"] = float(self.mpm_3h[k])
        return out


def frequency_grid(db: HydroDatabase, omega_step: float = OMEGA_STEP) -> np.ndarray:
    """Return the integration frequencies [rad/s]: the database's band by ``omega_step``."""
    n = int(math.floor((db.omega[-1] - db.omega[0]) / omega_step + 1e-9))
    return db.omega[0] + omega_step * np.arange(n + 1)


def crane_database(db: HydroDatabase, crane: Crane | None) -> HydroDatabase:
    """Return the database with the generalized mass and restoring of ``crane`` (None: the database's own)."""
    if crane is None:
        return db
    mass, stiffness = crane_matrices(db, crane)
    return dataclasses.replace(db, mass=mass, stiffness=stiffness)


def most_probable_maximum(std: np.ndarray, tz_s: np.ndarray, duration_s: float = MPM_DURATION_S) -> np.ndarray:
    """``std sqrt(2 ln(duration / Tz))``, the most probable largest of ``duration / Tz`` Rayleigh maxima."""
    n = np.maximum(duration_s / np.asarray(tz_s, dtype=float), 1.0)
    return np.asarray(std, dtype=float) * np.sqrt(2.0 * np.log(n))


def response_statistics(db: HydroDatabase, crane: Crane | None, heading_deg: float, hs_m: float, tp_s: float,
                        extra_damping=None, omega: np.ndarray | None = None, gamma: float = GAMMA,
                        station_keeping=None) -> ResponseStatistics:
    """
    Compute the standard deviations and 3-hour MPMs of every mode and payload output in a JONSWAP sea.

    Parameters
    ----------
    db
        The database (its own crane's matrices are replaced by ``crane``'s).
    crane
        Payload mass, wire length and crane tip; None: the database's (or no crane).
    heading_deg
        Wave heading [deg] (:mod:`..core.conventions`).
    hs_m, tp_s
        Significant wave height [m] and peak period [s].
    extra_damping
        Linear damping per mode (the node parameter ``extra_damping``), or None.
    omega
        Integration frequencies [rad/s], increasing; default :func:`frequency_grid`.
    gamma
        JONSWAP peak enhancement [-].
    station_keeping
        Station-keeping stiffness per mode (the node parameter ``station_keeping_stiffness``)
        [N/m, N m/rad], or None.

    """
    omega = frequency_grid(db) if omega is None else np.asarray(omega, dtype=float)
    vessel = crane_database(db, crane)
    xi = rao(vessel, omega, heading_deg, extra_damping, station_keeping)      # (n_omega, N)
    load_names, loads = load_raos(vessel, xi, omega, crane)
    names = tuple(vessel.dof_names) + tuple(load_names)
    transfer = np.hstack([xi, loads])
    spectrum = jonswap_spectrum(omega, hs_m, tp_s, gamma)
    moments = [spectral_moments(omega, np.abs(transfer[:, k]) ** 2 * spectrum) for k in range(len(names))]
    std = np.sqrt([m.m0 for m in moments])
    tz = np.array([m.tz for m in moments])
    return ResponseStatistics(names, std, tz, most_probable_maximum(std, tz))
