"""
A vessel that differs from its model: the "real" vessel of a test, with measured motions made from it.

The node's model is never the real vessel: roll damping is uncertain by a
factor of two or three, the metacentric height moves with the loading, the BEM
wave loads carry a few per cent of error.  :class:`ModelError` says by how
much a real vessel differs, and :func:`vessel_with_error` makes its simulator:

- roll damping: the total linear roll damping at the roll natural frequency,
  radiation plus ``extra_damping``, times ``roll_damping_factor`` (the extra
  roll damping is set so);
- metacentric height: the roll restoring ``C[roll, roll] = rho g V GM`` times
  ``gm_factor``;
- wave loads: every excitation force times ``wave_load_factor``.

:func:`measured_motions` samples its outputs at a rate with noise: the
``measured_motions`` a motion reference unit and a wire-angle sensor would send.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .database import HydroDatabase
from .errors import FloatingBodyError
from .frequency_domain import extra_damping_vector, roll_natural_frequency, roll_radiation_damping_at_resonance
from .simulator import Simulator

__all__ = ["ModelError", "roll_natural_frequency", "vessel_with_error", "measured_motions"]


@dataclass(frozen=True)
class ModelError:
    """How the real vessel differs from the model (factors; 1: as the model)."""

    roll_damping_factor: float = 1.0
    gm_factor: float = 1.0
    wave_load_factor: float = 1.0

    def check(self) -> None:
        """Raise :class:`FloatingBodyError` on factors no vessel has."""
        for name in ("roll_damping_factor", "gm_factor", "wave_load_factor"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise FloatingBodyError(f"{name} must be a positive number, found {value}")


def vessel_with_error(db: HydroDatabase, radiation, error: ModelError, *, extra_damping=None,
                      station_keeping=None, **simulator_options) -> Simulator:
    """
    Return the simulator of the vessel that differs from the model of ``db`` by ``error``.

    ``extra_damping`` and ``station_keeping`` are the model's (the node's parameters); the other
    options go to :class:`.simulator.Simulator` (``dt``, ``heading_deg``).  The crane is the database's.
    """
    error.check()
    extra = extra_damping_vector(db, extra_damping)
    roll = db.index("roll")
    stiffness = db.stiffness.copy()
    stiffness[roll, roll] *= error.gm_factor
    real = dataclasses.replace(db, stiffness=stiffness, excitation=db.excitation * error.wave_load_factor)
    if error.roll_damping_factor != 1.0:
        radiation_roll = roll_radiation_damping_at_resonance(db, station_keeping)
        total = radiation_roll + extra[roll]
        extra[roll] = error.roll_damping_factor * total - radiation_roll
        if extra[roll] < 0:
            raise FloatingBodyError(f"roll_damping_factor {error.roll_damping_factor}: the roll damping would "
                                    f"be below the radiation damping alone ({radiation_roll:.3g} N m s/rad)")
    options = dict(simulator_options)
    if station_keeping is not None:
        options["station_keeping"] = station_keeping
    return Simulator(real, radiation, extra_damping=extra, **options)


def measured_motions(times_s: np.ndarray, outputs: np.ndarray, output_names, channels, rate_hz: float,
                     noise_std, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """
    Sample ``channels`` of ``outputs`` (n_t, n_outputs) at ``rate_hz`` with white noise of ``noise_std``.

    ``times_s`` are the outputs' times, on a grid finer than ``1 / rate_hz``
    (a sample is the output at the nearest grid time).  Returns the sample
    times [s] and the values (n_samples, n_channels).
    """
    names = tuple(output_names)
    missing = [c for c in channels if c not in names]
    if missing:
        raise FloatingBodyError(f"no output named {', '.join(missing)}; outputs are {', '.join(names)}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise FloatingBodyError(f"measurement rate must be positive [Hz], found {rate_hz}")
    times_s = np.asarray(times_s, dtype=float)
    dt = times_s[1] - times_s[0]
    step = max(1, int(round(1.0 / (rate_hz * dt))))
    rows = np.arange(0, len(times_s), step)
    cols = [names.index(c) for c in channels]
    noise = np.broadcast_to(np.asarray(noise_std, dtype=float), (len(cols),))
    rng = np.random.default_rng(seed)
    values = outputs[np.ix_(rows, cols)] + rng.standard_normal((len(rows), len(cols))) * noise
    return times_s[rows], values
