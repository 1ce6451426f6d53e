"""
Time-domain runs of one case through the node's own pipeline: were its lift windows safe, how long the wait.

A record is a JONSWAP elevation at the origin (:func:`..core.waves.jonswap_components`,
seeded by :func:`.cases.record_seed`), sampled at the node's ``time_step`` and
fed, as a replay feeds it, to a fresh :class:`..node.pipeline.VesselPipeline`
built with the case's heading, wire length and payload mass (the node's
checks, simulator, predictor and lift windows, ``prediction_rate`` a second
of record).  The truth is the exact linear response to the same record from
rest (:meth:`..node.pipeline.VesselPipeline.hindcast`, what ``/confirmed``
publishes), so the live predictions are judged against what really happened.

At each prediction time ``t`` after ``warmup_s`` (and while the truth is known
over the horizon: up to the record's end less the excitation's lead time and
the horizon), the operator sees the lift window of the latest prediction:

- *open now*: a window was found and starts at ``t`` (offset 0);
- it *held* if the exact wire angles (both axes) and dynamic tension
  ``|T - m_p g|`` stayed within the parameters' limits
  (``lift_max_wire_angle_deg``, ``lift_max_dynamic_tension``) at every step of
  the predicted window ``[t + start, t + end]``.

Over the evaluated prediction times (each standing for ``1 / prediction_rate``
seconds), pooled over the records:

- ``lift_window_fraction``: the share of the time in which a window was open now and held (a safe lift
  could start);
- ``false_window_fraction``: the share in which a window was open now and did not hold (predicted safe,
  was not); ``lift_window_fraction / (lift_window_fraction + false_window_fraction)`` is the share of the
  time inside predicted windows that held;
- ``mean_wait_s``: the mean time from an evaluated instant to the next one at which a window is open
  and holds (the wait for a safe lift); after the last such instant of a record, the time to the end
  of its evaluated span (a lower bound); ``inf`` when no record has one;
- ``evaluated_s``: the time evaluated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.database import HydroDatabase
from ..core.waves import jonswap_components, sample
from ..node.pipeline import VesselPipeline

#: Stamp of a record's first sample [ns] (any valid stamp: the pipeline runs on the stamps, not the clock).
T0_NS = 1_000_000_000_000
#: Samples whose numerics the pipeline does together (as the replay's blocks).
BLOCK_SAMPLES = 1200


@dataclass(frozen=True)
class RecordWindows:
    """One record's evaluated prediction times (sample indices), and per time: window open now, held."""

    steps: np.ndarray        # (n_eval,) int
    open_now: np.ndarray     # (n_eval,) bool
    held: np.ndarray         # (n_eval,) bool
    period_s: float          # the time each evaluated prediction stands for [s]


@dataclass(frozen=True)
class LiftStatistics:
    """The lift-window columns of a case (module docstring)."""

    lift_window_fraction: float
    false_window_fraction: float
    mean_wait_s: float
    evaluated_s: float

    def as_dict(self) -> dict[str, float]:
        """Return the table's columns."""
        return {"lift_window_fraction": self.lift_window_fraction,
                "false_window_fraction": self.false_window_fraction,
                "mean_wait_s": self.mean_wait_s, "evaluated_s": self.evaluated_s}


def elevation_record(hs_m: float, tp_s: float, gamma: float, heading_deg: float, seed: int, duration_s: float,
                     time_step_s: float, band: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Stamps [ns] and elevations [m] of a JONSWAP record sampled at the simulator's step."""
    components = jonswap_components(hs_m, tp_s, gamma, heading_deg, seed, omega_min=band[0], omega_max=band[1],
                                    duration_hint=duration_s)
    t, eta = sample(components, 1.0 / time_step_s, duration_s)
    return T0_NS + np.round(t * 1e9).astype(np.int64), eta


def run_record(params: dict[str, Any], database: HydroDatabase, radiation, stamps_ns: np.ndarray,
               eta: np.ndarray) -> tuple[VesselPipeline, list[tuple[int, Any]], np.ndarray]:
    """Feed a record to a fresh pipeline: (the pipeline, [(sample index, its lift window)], the exact response)."""
    pipe = VesselPipeline(params, database=database, radiation=radiation)
    samples = [(int(s), float(z), "", int(s)) for s, z in zip(stamps_ns, eta)]
    windows: list[tuple[int, Any]] = []
    for first in range(0, len(samples), BLOCK_SAMPLES):
        outputs = pipe.on_samples(samples[first:first + BLOCK_SAMPLES], keep=lambda topic, stamp_ns: False,
                                  trajectories=lambda stamp_ns: False)
        for k, output in enumerate(outputs, start=first):
            if any(topic == "lift_window" for topic, _ in output.messages):
                windows.append((k, pipe.last_lift_window))
    if pipe.stream.stats.accepted != len(samples):
        raise RuntimeError(f"the pipeline refused {len(samples) - pipe.stream.stats.accepted} of the record's "
                           f"samples ({pipe.stream.stats.last_detail})")
    return pipe, windows, pipe.hindcast(stamps_ns, eta)


def record_windows(pipe: VesselPipeline, windows: list[tuple[int, Any]], truth: np.ndarray,
                   warmup_s: float) -> RecordWindows:
    """Judge a record's lift windows against its exact response (module docstring)."""
    p = pipe.params
    dt = pipe.sim.dt
    names = pipe.names
    static = pipe.sim.crane.payload_mass * pipe.db.g
    angle = np.radians(p["lift_max_wire_angle_deg"])
    safe = ((np.abs(truth[:, names.index("wire_angle_x")]) <= angle)
            & (np.abs(truth[:, names.index("wire_angle_y")]) <= angle)
            & (np.abs(truth[:, names.index("wire_tension")] - static) <= p["lift_max_dynamic_tension"]))
    # the truth is exact up to the lead time before the end (the excitation reads the elevation ahead)
    last_known = len(truth) - 1 - pipe.predictor.n_lead
    n_horizon = int(round(p["horizon"] / dt))
    # unsafe[j]: steps before j that broke a limit, so a window [a, b] held iff unsafe[b + 1] == unsafe[a]
    unsafe = np.concatenate([[0], np.cumsum(~safe)])
    steps, open_now, held = [], [], []
    for k, window in windows:
        if k * dt < warmup_s or k + n_horizon > last_known:
            continue
        is_open = bool(window.found and window.start < 0.5 * dt)
        ok = False
        if is_open:
            a, b = k + int(round(window.start / dt)), k + int(round(window.end / dt))
            ok = bool(unsafe[b + 1] == unsafe[a])
        steps.append(k)
        open_now.append(is_open)
        held.append(ok)
    return RecordWindows(np.array(steps, dtype=int), np.array(open_now, dtype=bool), np.array(held, dtype=bool),
                         1.0 / p["prediction_rate"])


def lift_statistics(records: list[RecordWindows]) -> LiftStatistics:
    """Pool the records' windows into the table's columns (module docstring)."""
    n = sum(len(r.steps) for r in records)
    if n == 0:
        nan = float("nan")
        return LiftStatistics(nan, nan, nan, 0.0)
    good_total = sum(int(np.count_nonzero(r.open_now & r.held)) for r in records)
    false_total = sum(int(np.count_nonzero(r.open_now & ~r.held)) for r in records)
    waits = []
    for r in records:
        if not len(r.steps):
            continue
        t = np.arange(len(r.steps)) * r.period_s            # the evaluated instants, every period
        good = r.open_now & r.held
        end = len(r.steps) * r.period_s
        # the next good instant at or after each one (end of the span where none is left)
        nxt = np.full(len(t), end)
        idx = np.flatnonzero(good)
        if len(idx):
            pos = np.searchsorted(idx, np.arange(len(t)))
            inside = pos < len(idx)
            nxt[inside] = t[idx[pos[inside]]]
        waits.append(nxt - t)
    mean_wait = float(np.mean(np.concatenate(waits))) if good_total else float("inf")
    evaluated = sum(len(r.steps) * r.period_s for r in records)
    return LiftStatistics(good_total / n, false_total / n, mean_wait, evaluated)
