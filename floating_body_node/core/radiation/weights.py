"""
The weighting of the misfit of the radiation fit by its effect on the motions.

Weighting
---------
The fit is meant to reproduce the motions.  A misfit ``dK`` changes the
dynamic stiffness by ``dZ = -i omega conj(dK)`` (time convention of the
database), hence the motions by ``-H dZ xi`` with ``H = Z^-1``, ``Z = -omega^2
(M + A) - i omega B + C``.  With ``mass`` and ``stiffness`` given, the misfit of
``K_ij`` is weighted by ``omega sqrt(|H_ii| |H_jj|)`` (the relative change of
the motions, to first order; ``H`` of the coupled system, so that a lightly
damped coupled mode, e.g. the payload pendulum coupled to roll, is seen), plus
``RadiationFitOptions.sensitivity_floor`` times the relative misfit ``|dK| /
sqrt(|K_ii| |K_jj|)`` so that the kernel stays close to the data where the
motions do not care.  For a group of coupled modes the passivity enforcement
minimises the sum over the group of ``|omega Shat^-1 H D Shat|^2`` (``D`` the
misfit matrix, ``Shat = diag(sqrt(|H_ii|))``, :func:`group_cost`): the misfits
of ``K_22``, ``K_24``, ``K_44`` may cancel in the motions.  Without ``mass`` and
``stiffness`` the weight is the relative misfit, 1 in ``motion_band`` (default
0.3 - 1.4 rad/s) and ``RadiationFitOptions.out_of_band_weight`` elsewhere.

A passive causal kernel satisfies the Kramers-Kronig relation ``A(omega) -
A_inf = (2/pi) PV int B(nu) / (nu^2 - omega^2) dnu``.  Where the database's
``A_inf`` does not (on the crane-barge database the added masses at finite
frequency imply ``A_inf`` lower by 0.8 % in heave, 0.5 % in pitch, 0.1 % in
roll), no passive fit reproduces ``A(omega)`` exactly: the response weighting
puts the unavoidable misfit where the motions do not feel it (the heave
motions then keep an error of about 0.55 %, against 1.6 % for a fit exact in
``B`` and consistent in ``A``).
"""

from __future__ import annotations

import numpy as np

from ..errors import RadiationFitError
from .options import RadiationFitOptions
from .pole_fit import UnitFit

__all__ = ["inverse_impedance", "fit_weights", "sensitivity_floor", "group_cost"]


def inverse_impedance(omega: np.ndarray, added_mass: np.ndarray, damping: np.ndarray, mass: np.ndarray,
                      stiffness: np.ndarray) -> np.ndarray:
    """
    (n_omega, N, N): ``H = Z^-1``, ``Z = -omega^2 (M + A) - i omega B + C``.

    A misfit ``dK_ii`` changes the motion of mode ``i`` by the relative amount
    ``omega |H_ii| |dK_ii|`` to first order (``dZ = -i omega conj(dK)`` in the
    database's time convention); ``H`` holds the coupled modes (e.g. a lightly
    damped pendulum mode), which the diagonal impedance alone would miss.
    """
    w = omega[:, None, None]
    z = -w ** 2 * (mass[None] + added_mass) - 1j * w * damping + stiffness[None]
    try:
        h = np.linalg.inv(z)
    except np.linalg.LinAlgError:
        raise RadiationFitError("fit_radiation: the impedance -omega^2 (M + A) - i omega B + C is singular at "
                                "some frequency; check mass and stiffness") from None
    return h


def _relative_weights(omega: np.ndarray, k_own: np.ndarray, outputs: list[tuple[int, int]],
                      band: tuple[float, float], out_of_band: float, floor: float) -> np.ndarray:
    """
    (n_out, n_omega): the weights of the relative misfit of each output.

    ``w / max(ref, floor max(ref))``, ``ref = sqrt(|K_ii| |K_jj|)``, ``w = 1`` in ``band`` and
    ``out_of_band`` elsewhere.
    """
    in_band = (omega >= band[0]) & (omega <= band[1])
    weight = np.where(in_band, 1.0, out_of_band)
    out = []
    for i, j in outputs:
        ref = np.sqrt(np.abs(k_own[:, i, i]) * np.abs(k_own[:, j, j]))
        out.append(weight / np.maximum(ref, floor * ref.max()))
    return np.array(out)


def fit_weights(omega: np.ndarray, k_own: np.ndarray, outputs: list[tuple[int, int]],
                motion_band: tuple[float, float], sensitivity: np.ndarray | None,
                options: RadiationFitOptions) -> np.ndarray:
    """
    (n_out, n_omega) weights of the misfit ``|K_fit - K_data|`` of each output (module docstring).

    With ``sensitivity`` (n_omega, N), ``sqrt(s_i s_j)`` (the relative change of
    the motions, to first order) plus ``options.sensitivity_floor`` times the
    relative misfit (:func:`sensitivity_floor`); without, the relative misfit
    weighing 1 in ``motion_band`` and ``options.out_of_band_weight`` outside.
    """
    if sensitivity is None:
        return _relative_weights(omega, k_own, outputs, motion_band, options.out_of_band_weight,
                                 options.reference_floor)
    response = np.array([np.sqrt(sensitivity[:, i] * sensitivity[:, j]) for i, j in outputs])
    return np.hypot(response, sensitivity_floor(omega, k_own, outputs, options))


def sensitivity_floor(omega: np.ndarray, k_own: np.ndarray, outputs: list[tuple[int, int]],
                      options: RadiationFitOptions) -> np.ndarray:
    """(n_out, n_omega): the relative-misfit part of the response weighting (module docstring)."""
    return options.sensitivity_floor * _relative_weights(omega, k_own, outputs, options.sensitivity_band,
                                                         options.sensitivity_out_of_band,
                                                         options.sensitivity_reference_floor)


def group_cost(units: list[UnitFit], omega: np.ndarray, data: dict, floor: dict,
               response: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the response-weighted cost of a group of coupled modes, ``|lhs z - rhs|^2`` in the stacked ``z``.

    ``D(omega)``, the misfit matrix of the group's couplings, moves the motions
    by ``omega H D xi`` to first order, ``H`` (n_omega, n, n) being the group's
    block of the inverse impedance.  With the motions scaled as
    ``Shat = diag(sqrt(|H_ii|))`` (the scaling of the units' own weights), the
    cost sums ``|omega Shat^-1 H D Shat|^2`` and the relative misfits of
    :func:`sensitivity_floor` (``floor``), on the frequencies all the units
    used.  Unlike the sum of the units' own costs, it sees that the misfits of
    ``K_ii``, ``K_ij``, ``K_jj`` add up or cancel in the motions (e.g. along the
    non-radiating combination of sway and roll).
    """
    used = np.logical_and.reduce([u.used for u in units])
    w = omega[used]
    sizes = [u.z_fit.size for u in units]
    starts = np.cumsum([0] + sizes)
    dofs = sorted({u.i for u in units} | {u.j for u in units})
    pos = {d: k for k, d in enumerate(dofs)}
    maps, values, rel = {}, {}, {}
    for u, a, b in zip(units, starts[:-1], starts[1:]):
        basis = u.models[0].basis(w)
        n_coef = basis.shape[1]
        for k, key in enumerate(u.outputs):
            m = np.zeros((w.size, starts[-1]), dtype=complex)
            m[:, a:b] = basis @ u.null[k * n_coef:(k + 1) * n_coef]
            maps[key] = m
            values[key] = data[(u.i, u.j)][k, used]
            rel[key] = floor[(u.i, u.j)][k, used]
    blocks, targets = [], []
    size = np.abs(np.diagonal(response[used], axis1=1, axis2=2))      # (n_used, n): |H_dd|
    for (p, q) in maps:
        # omega (H D)_pq sqrt(|H_qq| / |H_pp|), (H D)_pq = sum_c H_pc D_cq over the fitted couplings (c, q)
        f = w * np.sqrt(size[:, pos[q]] / size[:, pos[p]])
        m = sum((f * response[used, pos[p], pos[c]])[:, None] * maps[(c, q2)] for (c, q2) in maps if q2 == q)
        y = sum(f * response[used, pos[p], pos[c]] * values[(c, q2)] for (c, q2) in maps if q2 == q)
        blocks += [m, rel[(p, q)][:, None] * maps[(p, q)]]
        targets += [y, rel[(p, q)] * values[(p, q)]]
    m = np.concatenate(blocks)
    y = np.concatenate(targets)
    return np.concatenate([m.real, m.imag]), np.concatenate([y.real, y.imag])
