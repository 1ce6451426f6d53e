"""
Passivity enforcement of the radiation fit: the residues perturbed until ``Herm K`` is PSD.

Passivity
---------
The Hermitian part of ``K_fit(i omega)`` restricted to each group of coupled
modes must be positive semi-definite at all frequencies, including the two
asymptotes (``Re K ~ c_0 omega^2`` as omega -> 0 and ``~ c_inf / omega^2`` as
omega -> inf).  For a single mode this is ``B_fit,ii(omega) >= 0``.

1. The poles of each diagonal coupling are refitted with residues constrained
   by ``Re K(i omega_g) >= 0`` on a log grid of
   ``RadiationFitOptions.fit_passivity_points`` points (from ``omega_min / 10``
   to 20 times the top of the band) and at both asymptotes: for fixed poles
   this is a least-squares problem with linear inequalities (Lawson & Hanson
   1974, ch. 23, solved by NNLS); its active constraints enter Kaufman's
   Jacobian as equalities (:mod:`.pole_fit`).
2. Then, poles fixed, the residues are perturbed (in the spirit of Gustavsen &
   Semlyen 2001) on a logarithmic grid from ``omega_min / 100`` to ``20`` times
   the top of the band, fine enough for a pole of damping ``zeta_min``
   (:func:`.grids.passivity_grid`): ``v^H Herm K(i omega) v >= 0`` is linear in
   the residues for a fixed ``v``, so it is imposed by cutting planes (the
   eigenvector of the most negative eigenvalue at each local minimum, located
   on the grid and refined by a scalar search), solving each time the quadratic
   programme "least increase of the weighted fit cost" (a least-distance
   problem, by NNLS).  This is done for each diagonal coupling, then for each
   group with its off-diagonal couplings (:func:`enforce_passivity`).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import linalg, optimize

from .lsi import lsi
from .options import RadiationFitOptions
from .pole_fit import UnitFit

__all__ = ["enforce_passivity"]


def enforce_passivity(dofs: list[int], units: list[UnitFit], grid: np.ndarray, dof_scale: np.ndarray,
                      options: RadiationFitOptions, cost: tuple[np.ndarray, np.ndarray] | None = None,
                      max_iter: int = 40) -> None:
    """
    Perturb the residues of ``units`` (poles fixed) so that Herm K over ``dofs`` is PSD; in place.

    Cutting planes: at each local minimum of the smallest eigenvalue (located
    on ``grid``, then refined by a bounded scalar search) and at the two
    asymptotes, a violated ``v^H Herm K v >= margin`` is added, and the least
    increase of the fit cost under all cuts so far is solved for (a
    least-distance problem, by NNLS as in :func:`.lsi.lsi`), the first cuts being
    those of the residues of the fit.  The cost is ``|lhs z - rhs|^2`` in
    the stacked ``z`` of the units: ``cost`` if given (:func:`.weights.group_cost`),
    else the sum of the units' own costs.  For a pair ``(i, j)``, ``(j, i)``,
    ``Herm K_ij = (Re K_ij + Re K_ji) / 2 + i (Im K_ij - Im K_ji) / 2``; the
    imaginary part vanishes faster than the real parts at both asymptotes (the
    constraints of the pole fit, :mod:`.pole_fit`), so the asymptotic cuts hold the
    real parts only.  ``options`` gives the margin kept at the cuts and the
    tolerance of a violation.
    """
    pos = {d: k for k, d in enumerate(dofs)}
    n = len(dofs)
    scale = 1.0 / np.sqrt(dof_scale[dofs])
    sizes = [u.z_fit.size for u in units]
    starts = np.cumsum([0] + sizes)
    # whitening: the cost is |w - w*|^2 + const with w = S V^T z, per unit (block diagonal) or for the
    # group's cost
    blocks = [(u.lhs, u.rhs) for u in units] if cost is None else [cost]
    to_z, of_z, w_opt = [], [], []
    for lhs, rhs in blocks:
        u_, sv, vt = np.linalg.svd(lhs, full_matrices=False)
        keep = sv > 1e-12 * sv[0]
        w_opt.append(np.where(keep, u_.T @ rhs, 0.0))         # = S V^T z*, z* the least-squares optimum
        sv = np.maximum(sv, 1e-8 * sv[0])
        to_z.append(vt.T / sv)
        of_z.append(sv[:, None] * vt)
    to_z, of_z, w_opt = linalg.block_diag(*to_z), linalg.block_diag(*of_z), np.concatenate(w_opt)
    z_fit = np.concatenate([u.z_fit for u in units])
    to_coef = []                              # per unit, per output: (n_coef, n_w)
    for u, a, b in zip(units, starts[:-1], starts[1:]):
        full = u.null @ to_z[a:b]
        n_coef = u.models[0].coef.size
        to_coef.append([full[k * n_coef:(k + 1) * n_coef] for k in range(len(u.models))])

    def unit_rows(maps: list[np.ndarray], values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows (n_eval, n_w) of the real and of the imaginary part of the Hermitian entry of a unit."""
        if len(maps) == 1:
            return (values @ maps[0]).real, np.zeros((values.shape[0], maps[0].shape[1]))
        k_ij, k_ji = values @ maps[0], values @ maps[1]
        return 0.5 * (k_ij.real + k_ji.real), 0.5 * (k_ij.imag - k_ji.imag)

    def rows(omegas: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        return [unit_rows(maps, u.models[0].basis(omegas)) for u, maps in zip(units, to_coef)]

    def asymptote_rows(k: int) -> list[tuple[np.ndarray, np.ndarray]]:
        out = []
        for u, maps in zip(units, to_coef):
            re = sum(m.asymptote_rows()[k:k + 1] @ t for m, t in zip(u.models, maps)) / len(maps)
            out.append((re, np.zeros_like(re)))
        return out

    grid_rows = rows(grid)

    def hermitian(w: np.ndarray, u_rows: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        """Diagonally scaled Herm K (n_eval, n, n), complex."""
        h = np.zeros((u_rows[0][0].shape[0], n, n), dtype=complex)
        for u, (re, im) in zip(units, u_rows):
            val = re @ w + 1j * (im @ w)
            p, q = pos[u.i], pos[u.j]
            h[:, p, q] = val
            h[:, q, p] = np.conj(val)
        return h * scale[None, :, None] * scale[None, None, :]

    def smallest(w: np.ndarray, u_rows: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h = hermitian(w, u_rows)
        lam, vec = np.linalg.eigh(h)
        return lam[:, 0], vec[:, :, 0], h

    def cut(w: np.ndarray, u_rows: list) -> tuple[np.ndarray, float] | None:
        """Return the cut ``g @ w >= margin`` at one evaluation point, if it is violated."""
        lam, vec, h = smallest(w, u_rows)
        if lam[0] >= -options.passivity_tol:
            return None
        v = vec[0] * scale
        g = np.zeros(w.size)
        for u, (re, im) in zip(units, u_rows):
            p, q = pos[u.i], pos[u.j]
            if p == q:
                g += abs(v[p]) ** 2 * re[0]
            else:
                x = np.conj(v[p]) * v[q]
                g += 2.0 * (x.real * re[0] - x.imag * im[0])
        norm = float(np.linalg.norm(g))
        if norm == 0.0:
            return None
        margin = options.passivity_margin * float(np.sum(np.abs(vec[0]) ** 2 * np.abs(np.diagonal(h[0]).real)))
        return g / norm, margin / norm

    def new_cuts(w: np.ndarray) -> list[tuple[np.ndarray, float]]:
        lam = smallest(w, grid_rows)[0]
        peak = max(float(np.max(np.abs(lam))), 1e-300)
        local = np.flatnonzero((lam <= np.r_[np.inf, lam[:-1]]) & (lam <= np.r_[lam[1:], np.inf])
                               & (lam < 1e-3 * peak))
        found = []
        for e in local[np.argsort(lam[local])][:25]:
            lo, hi = np.log(grid[max(e - 1, 0)]), np.log(grid[min(e + 1, grid.size - 1)])
            res = optimize.minimize_scalar(
                lambda x: float(smallest(w, rows(np.array([np.exp(x)])))[0][0]),
                bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
            x = res.x if res.fun < lam[e] else np.log(grid[e])
            found.append(cut(w, rows(np.array([np.exp(x)]))))
        for k in range(2):
            found.append(cut(w, asymptote_rows(k)))
        return [c for c in found if c is not None]

    w = of_z @ z_fit
    cuts_g: list[np.ndarray] = []
    cuts_h: list[float] = []
    for _ in range(max_iter):
        cuts = new_cuts(w)
        if not cuts:
            break
        cuts_g += [g for g, _ in cuts]
        cuts_h += [h for _, h in cuts]
        # the nearest point to w* that satisfies all the cuts so far (a least-distance problem)
        w = lsi(np.eye(w.size), w_opt, np.array(cuts_g), np.array(cuts_h))[0]
    else:
        if new_cuts(w):
            warnings.warn(f"fit_radiation: passivity enforcement of modes {dofs} did not converge in "
                          f"{max_iter} iterations; check_passivity reports the residual violation",
                          RuntimeWarning, stacklevel=3)
    z = to_z @ w
    for u, a, b in zip(units, starts[:-1], starts[1:]):
        u.repaired = u.repaired or bool(cuts_g) or not np.allclose(u.z_fit, u.z_opt)
        u.set_z(z[a:b])
        u.z_fit = z[a:b]
