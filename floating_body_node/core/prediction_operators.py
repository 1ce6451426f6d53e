"""
Linear operators the predictor builds from the discrete model, once per system and excitation filter.

The outputs' basis, the Markov parameters and free responses over the horizon and their spectra
(:class:`PredictorOperators`), a frequency response applied to force spectra, and the lift rows
of a batch of predictions as one matrix.

Arrays as :mod:`.predictor`: force spectra (..., frequency, force column), responses (point, output);
outputs as :mod:`.model`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.fft as sfft
from scipy.fft import next_fast_len

from .lift import lift_rows
from .prediction_state import ArProducts
from .simulator import Simulator

__all__ = ["PredictorOperators", "build_operators", "ar_products", "model_error_variance", "output_basis",
           "apply_response",
           "lift_route_map", "LIFT_MAP_MIN_BATCH", "LIFT_MAP_MAX_BYTES"]

#: Batches of predictions this large or larger take the lift window's rows through :func:`lift_route_map`.
LIFT_MAP_MIN_BATCH = 8
#: ... if that matrix and the unit responses it is built from take no more than this [bytes].
LIFT_MAP_MAX_BYTES = 128 * 2 ** 20


def output_basis(sim: Simulator) -> tuple[np.ndarray, np.ndarray]:
    """
    Rows ``base`` of the outputs and ``w`` (n_outputs, n_base) with ``[c d] = w [c d][base]``.

    The payload outputs are ``on_q q + on_acc q''`` (:func:`.model.payload_maps`, made once per
    payload: :attr:`.simulator.Simulator.vessel`): combinations of
    the modes' positions and accelerations, taken with those exact coefficients (a least-squares
    fit of them loses digits to the near-dependence of the mode rows).  Without a crane, or if the
    relation does not hold, every output is its own base row.
    """
    sysd = sim.system
    ny = sysd.c.shape[0]
    n = sim.db.n_dof
    names = sim.output_names
    identity = (np.arange(ny), np.eye(ny))
    maps = sim.vessel.payload
    if maps is None or ny <= 3 * n:
        return identity
    if tuple(names[3 * n:]) != tuple(maps.names):
        return identity
    w = np.zeros((ny, 3 * n))
    w[:3 * n] = np.eye(3 * n)
    w[3 * n:, :n] = maps.on_q
    w[3 * n:, 2 * n:] = maps.on_acc
    cd = np.hstack([sysd.c, sysd.d])
    misfit = np.abs(w[3 * n:] @ cd[:3 * n] - cd[3 * n:]).max(axis=1)
    if np.any(misfit > 1e-9 * np.maximum(np.abs(cd[3 * n:]).max(axis=1), 1e-300)):
        return identity
    return np.arange(3 * n), w


def apply_response(h_spec: np.ndarray, u_spec: np.ndarray) -> np.ndarray:
    """
    ``sum_a h_spec[a, f, y] u_spec[..., f, a]``: the frequency response on the excited force columns.

    For one force spectrum (f, a) or many (n, f, a).
    """
    out = h_spec[0] * u_spec[..., 0, None]
    for a in range(1, len(h_spec)):
        out += h_spec[a] * u_spec[..., a, None]
    return out


def lift_route_map(taps: np.ndarray, n_known: int, n_f: int, n_lead: int, points: np.ndarray,
                   lead_map_t: np.ndarray, h_lift: np.ndarray, free_lift_t: np.ndarray,
                   phi_lead_t: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """
    ``[xi_now, lift rows] = eta_ext @ m_eta + xi_c @ m_xi``: the lift-window route as one matrix.

    The FFT route costs a few hundred microseconds per prediction on this
    2-core machine, most of it in transforms; the map (built once per
    system and filter from the taps and the Markov parameters, whose
    Toeplitz products it is) makes a batch one matrix product.  ``taps``
    (n_taps, n_active) are the excitation filter's on the excited force
    columns, ``points`` the published steps after the confirmed state,
    ``lead_map_t``, ``h_lift``, ``free_lift_t``, ``phi_lead_t`` the
    predictor's maps of the forces over the lead time to the state now, the
    lift rows' Markov parameters, the free response at the points and
    ``phi^n_lead`` (transposed).  None if it would take more than
    :data:`LIFT_MAP_MAX_BYTES` (a fine time step).
    """
    n_eta = n_known + n_f - 1
    nx = phi_lead_t.shape[0]
    n_a = taps.shape[1]
    width = nx + 3 * len(points)
    if 8 * (width * (n_eta + nx) + n_eta * n_f * n_a) > LIFT_MAP_MAX_BYTES:
        return None
    # A unit elevation at eta_ext[i] gives the forces U[c + j] = taps[n_known - 1 + j - i]: row i of
    # the Toeplitz matrix u_unit (n_eta, n_f, n_a), from a zero-padded copy of the taps.
    padded = np.zeros((n_known + 2 * n_f - 2, n_a))
    padded[n_f - 1:n_f - 1 + len(taps)] = taps
    u_unit = np.lib.stride_tricks.sliding_window_view(padded, n_f, axis=0)[::-1]   # (n_eta, n_a, n_f)
    u_unit = u_unit.transpose(0, 2, 1)
    xi_now = u_unit[:, :n_lead].reshape(n_eta, -1) @ lead_map_t
    # the forced lift rows: y[p] = sum_{j <= p'} h_lift[p' - j] U[now + j], p' = the point's offset
    offsets = points - n_lead
    lag = offsets[None, :] - np.arange(n_f - n_lead)[:, None]              # (j, point)
    h_at = np.where((lag >= 0)[:, :, None, None], h_lift[np.maximum(lag, 0)], 0.0)   # (j, pt, a, r)
    h_mat = h_at.transpose(0, 2, 1, 3).reshape((n_f - n_lead) * n_a, -1)
    m_eta = np.empty((n_eta, width))
    m_eta[:, :nx] = xi_now
    m_eta[:, nx:] = xi_now @ free_lift_t + u_unit[:, n_lead:].reshape(n_eta, -1) @ h_mat
    m_xi = np.hstack([phi_lead_t, phi_lead_t @ free_lift_t])
    return m_eta, m_xi


@dataclass(frozen=True)
class PredictorOperators:
    """
    The predictor's matrices of one discrete system and excitation filter (none depends on the AR model).

    ``points`` the published steps after the confirmed state; ``active`` the excited force columns
    and ``taps_rev`` their taps reversed; ``w_out`` (ny, n_base) the outputs from the base rows
    (:func:`output_basis`); ``free_points`` (n_points, n_base, nx) the free response ``c phi^i`` at
    the points; ``phi_lead_t``, ``lead_map_t`` the state now from the confirmed state and the
    forces over the lead time; the ``h_spec_*`` spectra of the Markov parameters ``h[i] = c
    phi^(i-1) gamma`` for the horizon (``ahead``) and the lift rows, ``e_spec_err`` that of the
    elevation's impulse response (the forecast errors');
    ``g_now_*`` the nowcast from the known and the forecast samples; ``load_maps`` the other
    sensors' share of the nowcast in a short-crested sea (None: none).  ``m_total`` steps from the confirmed state,
    ``n_lead`` of them to now.  Transposed copies (``_t``) are laid out for the products that use them.
    """

    m_total: Any
    n_lead: Any
    active: Any
    taps_rev: Any
    n_inputs: Any
    w_out_t: Any
    points: Any
    phi_lead_t: Any
    lead_map_t: Any
    free_points_t: Any
    free_points: Any
    w_out: Any
    n_fft_u: Any
    n_fft_h: Any
    n_fft_e: Any
    taps_spec: Any
    h_spec_ahead: Any
    e_spec_err: Any
    lift_rows: Any
    h_spec_lift: Any
    h_lift: Any
    free_lift_t: Any
    n_known: Any
    free_now_t: Any
    g_now_known_t: Any
    g_now_future: Any
    load_maps: Any = None
    model_error: Any = None
    model_error_omega: Any = None


def _error_responses(ops: PredictorOperators, error: np.ndarray) -> np.ndarray:
    """
    Return the base rows' responses (n_pattern, m_total, n_base) to elevation error patterns (n_pattern, m_total).

    One convolution with the elevation's impulse response on the base rows, ``ops.e_spec_err``
    (scipy's transforms: they let the sample callbacks run while a background thread makes them).
    """
    n_f, n_fft = error.shape[1], ops.n_fft_e
    return sfft.irfft(sfft.rfft(error, n_fft, axis=1)[:, :, None] * ops.e_spec_err[None], n_fft, axis=1)[:, :n_f]


def model_error_variance(ops: PredictorOperators, fit) -> np.ndarray:
    """
    Each output's variance (ny,) from the loads the sensors leave unexplained, in the sea of the fit's window.

    ``ops.model_error`` (per unit elevation spectrum) times the spectrum the fit measured
    (:attr:`.forecast.DirectFit.spectrum`); zero in a long-crested sea or without a spectrum.
    """
    spectrum = getattr(fit, "spectrum", None)
    if ops.model_error is None or spectrum is None:
        return np.zeros(ops.w_out_t.shape[1])
    density = np.interp(ops.model_error_omega, spectrum[0], spectrum[1], left=0.0, right=0.0)
    return density @ ops.model_error


def band_std(ar: ArProducts | None, m: np.ndarray, n_forecast: int, ny: int) -> np.ndarray:
    """
    Return the std (len(m), ny) of the outputs ``m`` steps after the confirmed state, from the fit's table.

    ``y[c + m]`` needs the elevation up to ``n + m``: it is uncertain once ``m`` passes the known samples and
    the ``n_forecast`` samples of a forecast given; NaN without a fit.
    """
    if ar is None:
        return np.full((len(m), ny), np.nan)
    shifted = m - n_forecast
    out = np.zeros((len(m), ny))
    ok = shifted >= 1
    out[ok] = ar.std_table[np.minimum(shifted[ok], len(ar.std_table) - 1)]
    return out


def lift_forced(ops: PredictorOperators, xi_now: np.ndarray, u_spec: np.ndarray, n_lead: int) -> np.ndarray:
    """Return the lift rows (n, n_points, 3) at the points, without ``y0``: from the states now and force spectra."""
    pts, n2 = ops.points, ops.n_fft_h
    workers = 2 if len(xi_now) >= 16 else 1
    y_lift = sfft.irfft(apply_response(ops.h_spec_lift, u_spec), n2, axis=1, workers=workers)
    return (xi_now @ ops.free_lift_t).reshape(len(xi_now), len(pts), -1) + y_lift[:, pts - n_lead]


def ar_products(ops: PredictorOperators, fit, forecaster) -> ArProducts:
    """
    Return a forecast fit's weights, nowcast terms and band table under the operators ``ops``.

    ``forecaster`` holds the fit.  The variance of an output is the sum of the squared responses
    to the fit's independent error components (its forecaster's error patterns), plus the loads'
    error that the sensors leave in a short-crested sea.
    """
    n_f = ops.m_total
    weights = forecaster.forecast_weights(n_f)                    # (n_f, p)
    patterns = forecaster.error_patterns(n_f - 1)                 # (n_f - 1, n_pat)
    error = np.zeros((patterns.shape[1], n_f))
    error[:, 1:] = patterns.T                                     # e[0] = 0: eta[n] is known
    variance = np.sum((_error_responses(ops, error) @ ops.w_out_t) ** 2, axis=0)     # (n_f, ny)
    model = model_error_variance(ops, fit)
    variance[0] = 0.0         # y[c] sees the elevation up to n only: known, but for the model's error
    std_table = np.sqrt(variance + model[None, :])
    aux_weights = forecaster.aux_forecast_weights(n_f - 1) if getattr(fit, "sensors", None) is not None else ()
    return ArProducts(fit, weights, ops.g_now_future @ weights[:ops.n_lead],
                      ops.g_now_future.sum(axis=1), std_table, fallback_fit=getattr(fit, "fallback", None),
                      aux_weights=aux_weights)


def build_operators(sim: Simulator, m_total: int, stride: int) -> PredictorOperators:
    """
    Build the predictor's matrices for ``m_total`` steps from the confirmed state, points every ``stride``.

    A pure function of the simulator's system and excitation filter: it may run in any thread while
    the simulator steps on (:meth:`.simulator.Simulator.prepared` gives one to build from).
    """
    ops: dict[str, Any] = {"m_total": int(m_total)}
    exc = sim.excitation
    n_lead, n_taps = exc.n_lead, exc.n_taps
    ops["n_lead"] = n_lead
    sysd = sim.system
    nx = sysd.c.shape[1]
    # F[c] = last(n_taps) @ taps_rev, on the modes this heading excites only
    ops["active"] = np.nonzero(np.any(exc.taps != 0.0, axis=0))[0]
    ops["taps_rev"] = exc.taps[::-1][:, ops["active"]].copy()
    ops["n_inputs"] = exc.taps.shape[1]
    m = m_total
    act = ops["active"]
    # Some outputs are fixed combinations of others (the payload, wire angles, tension and
    # tip force of the modes' positions and accelerations): [c d] = w_out [c d][base].
    # The horizon is computed on the base rows only, then mapped to all outputs.
    base, w_out = output_basis(sim)
    ops["w_out_t"] = w_out.T.copy()                                # (n_base, ny)
    c_b = sysd.c[base]
    gamma_a = sysd.gamma[:, act]
    n_b, n_a = len(base), len(act)
    # Markov parameters h[0] = d, h[i] = c phi^(i-1) gamma, and free responses c phi^i (base
    # rows, excited columns); lead_map takes the forces U[c .. n - 1] to the state at now:
    # xi_n = phi^n_lead xi_c + sum_j phi^(n_lead - 1 - j) gamma U[c + j].
    # The row sequence c phi^i and the column sequence phi^i gamma are stepped on their own
    # (n_b or n_a columns per product, not the n_x of phi^i itself), and only the free
    # responses at the published points are kept.
    ops["points"] = np.unique(np.concatenate([
        np.arange(n_lead, m, stride), [n_lead, m - 1]]))
    keep = {int(p) - n_lead: k for k, p in enumerate(ops["points"])}
    h = np.empty((m, n_b, n_a))
    free_points = np.empty((len(ops["points"]), n_b, nx))
    lead_map = np.empty((nx, n_lead, n_a))
    h[0] = sysd.d[np.ix_(base, act)]
    rows = c_b.copy()                     # c phi^i
    for i in range(m):
        if i in keep:
            free_points[keep[i]] = rows
        if i + 1 < m:
            h[i + 1] = rows @ gamma_a
            rows = rows @ sysd.phi
    cols = gamma_a.copy()                 # phi^i gamma
    for i in range(n_lead):
        lead_map[:, n_lead - 1 - i] = cols
        cols = sysd.phi @ cols
    ops["phi_lead_t"] = np.linalg.matrix_power(sysd.phi, n_lead).T.copy()
    ops["lead_map_t"] = lead_map.reshape(nx, -1).T.copy()
    ops["free_points_t"] = free_points.reshape(-1, nx).T.copy()    # from the state at now
    ops["free_points"] = free_points                               # (n_points, n_b, nx)
    ops["w_out"] = w_out                                           # (ny, n_b)
    # FFT lengths: a circular convolution equals the linear one on the samples kept
    n_ahead = m - n_lead                                     # steps now .. now + horizon
    ops["n_fft_u"] = next_fast_len(n_taps + m - 1, real=True)    # eta_ext (n_taps + m - 1) * taps
    ops["n_fft_h"] = next_fast_len(2 * n_ahead - 1, real=True)       # the horizon from now
    ops["n_fft_e"] = next_fast_len(2 * m - 1, real=True)             # error response from c (refit)
    ops["taps_spec"] = np.fft.rfft(exc.taps[:, act], ops["n_fft_u"], axis=0)    # (nf, n_a)
    ops["h_spec_ahead"] = np.ascontiguousarray(
        np.fft.rfft(h[:n_ahead], ops["n_fft_h"], axis=0).transpose(2, 0, 1))   # (n_a, nf, n_b)
    # The base rows' response to the elevation error: an error at n + s enters the forces U[c + j]
    # through taps[j - s], and they the outputs through h, so the error sees e[k] = sum_j h[k - j] taps[j]
    # (k < m: both causal, the lengths exact on the samples kept).
    e_full = np.fft.irfft(np.einsum("fa,fba->fb", np.fft.rfft(exc.taps[:m, act], ops["n_fft_e"], axis=0),
                                    np.fft.rfft(h, ops["n_fft_e"], axis=0)), ops["n_fft_e"], axis=0)
    ops["e_spec_err"] = np.fft.rfft(e_full[:m], ops["n_fft_e"], axis=0)          # (nf, n_b)
    # The lift window needs three outputs only (the wire angles and tension): their rows of
    # the horizon, kept apart, give it without the rest (a replay keeps the lift window of
    # every prediction but the trajectories of few), the same way whatever else is asked.
    ops["lift_rows"] = lift_rows(sim)
    if ops["lift_rows"] is not None:
        w_lift = ops["w_out_t"][:, ops["lift_rows"]]                # (n_b, 3)
        ops["h_spec_lift"] = np.ascontiguousarray(ops["h_spec_ahead"] @ w_lift)
        ops["h_lift"] = np.einsum("mba,bl->mal", h[:n_ahead], w_lift)    # (n_ahead, n_a, 3)
        ops["free_lift_t"] = np.einsum("pbx,bl->xpl", free_points, w_lift).reshape(nx, -1).copy()
    # nowcast y[n] = y[c + n_lead] = c phi^n_lead xi_c + sum_j h[n_lead - j] U[c + j], where
    # U[c + j] = sum_k taps[k] eta[n + j - k]: linear in the last n_taps samples and the next n_lead.
    n_known = n_taps
    ops["n_known"] = n_known
    g_now = np.zeros((n_b, n_known + n_lead))
    taps_t = exc.taps[:, act].T
    for j in range(n_lead + 1):
        idx = n_known - 1 + j - np.arange(n_taps)            # into [known..., future...]
        g_now[:, idx] += h[n_lead - j] @ taps_t
    g_now = w_out @ g_now
    ops["free_now_t"] = (sysd.c @ ops["phi_lead_t"].T).T.copy()      # (nx, ny)
    ops["g_now_known_t"] = g_now[:, :n_known].T.copy()              # (n_known, ny)
    ops["g_now_future"] = g_now[:, n_known:]
    # the other sensors' loads' share of the nowcast (:meth:`.sensor_loads.SensorLoads.nowcast_maps`)
    ops["load_maps"] = None if sim.loads is None else sim.loads.nowcast_maps(sim.system)
    if sim.load_residual is not None:
        # each output's variance per unit elevation spectrum from the loads the sensors leave unexplained:
        # diag(H R H^H) d omega on the database's frequencies (trapezoid weights)
        omega = sim.db.omega
        response = sysd.frequency_response(omega)                          # (n_omega, ny, N)
        per_omega = np.einsum("wym,wmn,wyn->wy", response, sim.load_residual, response.conj()).real
        d_omega = np.gradient(omega)
        ops["model_error"] = np.maximum(per_omega, 0.0) * d_omega[:, None]
        ops["model_error_omega"] = omega
    ops.setdefault("h_spec_lift", None)
    ops.setdefault("h_lift", None)
    ops.setdefault("free_lift_t", None)
    return PredictorOperators(**ops)
