"""
The variable-projection fit of one unit: a diagonal coupling, or a pair ``(i, j)``, ``(j, i)``.

For fixed poles the scaled residues of :mod:`.basis` solve a linear least
squares problem with equality constraints (by a null-space basis) and,
optionally, inequality constraints (:mod:`.lsi`); the poles are found by bounded
nonlinear least squares on the projected residual (variable projection, Golub
& Pereyra 1973, with Kaufman's Jacobian) from four deterministic starting sets.

With passivity rows (:class:`PassivityRows`), the residues of a diagonal
coupling are constrained by ``Re K(i omega_g) >= 0`` on the coarse log grid of
:func:`.grids.fit_grid` and at both asymptotes while its poles are fitted: for
fixed poles this is a least-squares problem with linear inequalities, whose
active constraints enter Kaufman's Jacobian as equalities (step 1 of
:mod:`.passivity`).

Reciprocity
-----------
``A_ij = A_ji``, ``B_ij = B_ji`` hold for the exact potential flow solution; the
BEM matrices are only nearly symmetric (on the crane barge ``A_inf,24`` and
``A_inf,42`` differ by 20 %), and the time-domain model uses the database's
``A_inf``.  Symmetrizing the data would cost up to 0.5 deg of sway phase near
the pendulum-roll mode, so each ordered coupling is fitted to its own data
``K_ij = B_ij + i omega (A_ij - A_inf,ij)``; ``K_ij`` and ``K_ji`` share their
poles (each keeps its own block of states, as required for a realization
with one input and one output per block) and obey two more linear equalities:
equal ``lim s K(s) = K(t = 0+)`` and equal ``K'(0)``.  Their antisymmetric part,
which enters ``Herm K`` as ``i (Im K_ij - Im K_ji) / 2``, then vanishes like
``omega^3`` at 0 and ``1 / omega^3`` at infinity, faster than the diagonal
``omega^2`` and ``1 / omega^2``: without these two equalities no fit of both
from their own data can be passive at the ends of the frequency axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize

from .basis import (Rational, asymptote_derivative, asymptote_rows, moment_derivative, moment_rows,
                    rational_basis, rational_basis_derivative)
from .lsi import lsi
from .options import RadiationFitOptions

__all__ = ["PassivityRows", "UnitFit", "fit_unit"]


class PassivityRows:
    """
    Linear inequalities ``G(theta) coef >= 0`` that keep a diagonal unit passive while its poles are fitted.

    They are ``Re K(i omega_g) >= 0`` on ``grid`` and at both asymptotes.
    """

    def __init__(self, grid: np.ndarray) -> None:
        self.grid = grid

    def rows(self, omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = np.vstack([rational_basis(self.grid, omega_n, zeta, sigma).real, asymptote_rows(omega_n, zeta, sigma)])
        return g, np.zeros(g.shape[0])

    def derivative(self, omega_n: np.ndarray, zeta: np.ndarray, sigma: np.ndarray, coef: np.ndarray,
                   which: np.ndarray) -> np.ndarray:
        """(which.size, n_theta): derivatives of ``(G coef)[which]`` with respect to ``theta``."""
        full = np.vstack([rational_basis_derivative(self.grid, omega_n, zeta, sigma, coef).real,
                          asymptote_derivative(omega_n, zeta, sigma, coef)])
        return full[which]


@dataclass
class UnitFit:
    """
    A fitted unit, with what the passivity step needs.

    The unit is a diagonal coupling ``(i, i)``, or the pair ``(i, j)``, ``(j, i)`` (``i < j``) whose
    two models share their poles.
    """

    i: int
    j: int
    models: list[Rational]   # one per output: [(i, i)] or [(i, j), (j, i)]
    null: np.ndarray          # (n_out n_coef, n_z): stacked residues = null @ z
    lhs: np.ndarray           # (n_rows, n_z) weighted least-squares matrix
    rhs: np.ndarray           # (n_rows,)
    z_opt: np.ndarray         # unconstrained optimum for these poles
    z_fit: np.ndarray         # the residues of the fit (constrained on the coarse grid)
    used: np.ndarray          # (n_omega,) bool, the frequencies fitted
    theta: np.ndarray         # the pole parameters (warm start of a refit)
    repaired: bool = False

    @property
    def outputs(self) -> list[tuple[int, int]]:
        return [(self.i, self.j)] if self.i == self.j else [(self.i, self.j), (self.j, self.i)]

    def model(self, i: int, j: int) -> Rational:
        return self.models[self.outputs.index((i, j))]

    def set_z(self, z: np.ndarray) -> None:
        coef = self.null @ z
        n = self.models[0].coef.size
        for k, model in enumerate(self.models):
            model.coef = coef[k * n:(k + 1) * n]


class _CouplingProblem:
    """
    Variable-projection least squares for one unit (:class:`UnitFit`).

    ``k_data`` and ``weight`` are (n_out, n_rows): the complex data of each
    output and the weight of its misfit ``|K_fit - K_data|`` at each row.  The
    stacked residues of the outputs obey ``E(theta) coef = 0`` (``constraints``)
    and, if ``passivity`` is set, ``G(theta) coef >= 0``; for fixed poles they
    solve that (in)equality-constrained linear least-squares problem.
    """

    def __init__(self, omega: np.ndarray, k_data: np.ndarray, weight: np.ndarray, order: int,
                 band: tuple[float, float], zeta_min: float, max_nfev: int) -> None:
        self.omega = omega
        self.n_out = k_data.shape[0]
        self.m = order // 2
        self.odd = bool(order % 2)
        self.n_coef = order
        self.band = band
        self.zeta_min = zeta_min
        self.max_nfev = max_nfev
        self.weight = weight
        self.rhs = np.concatenate([np.concatenate([k.real * w, k.imag * w]) for k, w in zip(k_data, weight)])
        self.passivity: PassivityRows | None = None
        self._cache: tuple | None = None

    def unpack(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = self.m
        return np.exp(theta[:m]), theta[m:2 * m], np.exp(theta[2 * m:])

    def constraints(self, theta: np.ndarray) -> np.ndarray:
        """
        ``E`` (n_con, n_out n_coef) of the constraints.

        They are ``K(0) = 0`` for each output and, for a pair, equal ``lim s K(s)`` and equal ``K'(0)``
        (module docstring, "Reciprocity").
        """
        rows = moment_rows(*self.unpack(theta))
        if self.n_out == 1:
            return rows[:1]
        zero = np.zeros_like(rows[0])
        return np.array([np.r_[rows[0], zero], np.r_[zero, rows[0]], np.r_[rows[1], -rows[1]],
                         np.r_[rows[2], -rows[2]]])

    def _constraint_derivative(self, theta: np.ndarray, coef: np.ndarray) -> np.ndarray | None:
        """``d(E coef) / d theta`` (n_con, n_theta), or None where ``E`` does not depend on ``theta``."""
        if self.n_out == 1:
            return None
        poles = self.unpack(theta)
        d = [moment_derivative(*poles, coef[k * self.n_coef:(k + 1) * self.n_coef]) for k in range(2)]
        zero = np.zeros(theta.size)
        return np.array([zero, zero, d[0][1] - d[1][1], d[0][2] - d[1][2]])

    def _weighted(self, values: list[np.ndarray]) -> np.ndarray:
        """
        Weighted real rows of per-output complex values [(n_rows, p)] * n_out.

        The result is (2 n_out n_rows, n_out p), block diagonal.
        """
        n, p = self.omega.size, values[0].shape[1]
        out = np.zeros((2 * self.n_out * n, self.n_out * p))
        for k, (v, w) in enumerate(zip(values, self.weight)):
            out[2 * k * n:(2 * k + 1) * n, k * p:(k + 1) * p] = v.real * w[:, None]
            out[(2 * k + 1) * n:(2 * k + 2) * n, k * p:(k + 1) * p] = v.imag * w[:, None]
        return out

    def _solve(self, theta: np.ndarray) -> tuple:
        """
        Solve the least squares for the poles ``theta``.

        Return ``z``, the matrix in ``z``, the residual, the range basis ``U`` of the matrix restricted
        to the active constraints, the matrix in the stacked residues, the null basis, the stacked
        residues, and the active constraint matrix with its ``theta``-derivative.
        """
        key = theta.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        poles = self.unpack(theta)
        basis = rational_basis(self.omega, *poles)
        full = self._weighted([basis] * self.n_out)
        e = self.constraints(theta)
        null = linalg.null_space(e)
        lhs = full @ null
        if self.passivity is None:
            u, sv, vt = np.linalg.svd(lhs, full_matrices=False)
            keep = sv > 1e-12 * sv[0]
            z = vt[keep].T @ ((u[:, keep].T @ self.rhs) / sv[keep])
            active = np.zeros(0, int)
        else:
            g, h = self.passivity.rows(*poles)
            z, active = lsi(lhs, self.rhs, g @ null, h)
        coef = null @ z
        d_e = self._constraint_derivative(theta, coef)
        if active.size:
            e = np.vstack([e, g[active]])
            d_active = self.passivity.derivative(*poles, coef, active)
            d_e = np.vstack([np.zeros((e.shape[0] - active.size, theta.size)) if d_e is None else d_e, d_active])
            free = linalg.null_space(e)
            u = linalg.orth(full @ free) if free.shape[1] else np.zeros((lhs.shape[0], 0))
        else:
            u = linalg.orth(lhs)
        out = (z, lhs, lhs @ z - self.rhs, u, full, null, coef, e, d_e)
        self._cache = (key, out)
        return out

    def solve_linear(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z, lhs, _, _, _, null, *_ = self._solve(theta)
        return z, lhs, null

    def residual(self, theta: np.ndarray) -> np.ndarray:
        return self._solve(theta)[2]

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """
        Kaufman's variable-projection Jacobian ``P_perp (d Phi / d theta) z``, ``Phi = M null(E)``.

        ``E`` holds the equality constraints and, with passivity rows, the active
        inequalities.  Where ``E`` depends on the poles, the null basis moves as
        ``d null = -pinv(E) dE null`` (the projection of the current basis on the
        new null space), which adds ``-M pinv(E) (dE coef)`` to the derivative
        ``(dM) coef`` at fixed residues; the same holds for the particular
        solution of active inequalities with a non-zero bound.
        """
        _, _, _, u, full, _, coef, e, d_e = self._solve(theta)
        poles = self.unpack(theta)
        d = [rational_basis_derivative(self.omega, *poles, coef[k * self.n_coef:(k + 1) * self.n_coef])
             for k in range(self.n_out)]
        dm_z = self._weighted(d)
        dm_z = dm_z.reshape(dm_z.shape[0], self.n_out, theta.size).sum(axis=1)
        if d_e is not None:
            dm_z = dm_z - full @ (np.linalg.pinv(e) @ d_e)
        return dm_z - u @ (u.T @ dm_z)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo_w, hi_w = np.log(self.band[0]), np.log(self.band[1])
        m, n_real = self.m, int(self.odd)
        lower = np.concatenate([np.full(m, lo_w), np.full(m, self.zeta_min), np.full(n_real, lo_w)])
        upper = np.concatenate([np.full(m, hi_w), np.full(m, 1.0), np.full(n_real, hi_w)])
        return lower, upper

    def starts(self, magnitude: np.ndarray) -> list[np.ndarray]:
        """Deterministic starting poles: spread where ``magnitude`` (|K| at the rows) lives, and over the whole band."""
        weight = np.cumsum(magnitude)
        weight = weight / weight[-1]
        w_lo = float(np.interp(0.02, weight, self.omega))
        w_hi = float(np.interp(0.98, weight, self.omega))
        lo, hi = self.band
        spreads = [(w_lo, w_hi, 0.5), (w_lo, w_hi, 0.2), (0.5 * w_lo, 2.0 * w_hi, 0.35), (lo, hi, 0.5)]
        lower, upper = self.bounds()
        out = []
        n_poles = self.m + int(self.odd)
        for a, b, zeta in spreads:
            a, b = max(a, lo), min(b, hi)
            if not b > a:
                a, b = lo, hi
            w = np.geomspace(a, b, n_poles + 2)[1:-1] if n_poles > 1 else np.array([math.sqrt(a * b)])
            sec = w[:self.m] if not self.odd else np.delete(w, n_poles // 2)
            real = w[n_poles // 2:n_poles // 2 + 1] if self.odd else np.zeros(0)
            theta = np.concatenate([np.log(sec), np.full(self.m, max(zeta, self.zeta_min)), np.log(real)])
            eps = 1e-9 * (upper - lower)
            out.append(np.clip(theta, lower + eps, upper - eps))
        return out

    def fit(self, starts: list[np.ndarray]) -> tuple[np.ndarray, float]:
        """Return the best pole parameters, and their cost, from the starting sets ``starts``."""
        lower, upper = self.bounds()
        best = None
        for theta0 in starts:
            sol = optimize.least_squares(self.residual, np.clip(theta0, lower, upper), jac=self.jacobian,
                                         bounds=(lower, upper), method="trf", x_scale=1.0, ftol=1e-12,
                                         xtol=1e-12, gtol=1e-12, max_nfev=self.max_nfev)
            if best is None or sol.cost < best.cost:
                best = sol
        return best.x, float(best.cost)


def fit_unit(i: int, j: int, omega: np.ndarray, k_data: np.ndarray, weight: np.ndarray, used: np.ndarray,
             order: int, band: tuple[float, float], zeta_min: float, options: RadiationFitOptions,
             warm: UnitFit | None = None, passivity: PassivityRows | None = None) -> UnitFit:
    """
    Fit the outputs ``k_data`` (n_out, n_omega) with weights (n_out, n_omega) on the frequencies ``used``.

    Without ``warm``, from the deterministic starting sets; with it, from its
    poles (a refit after the screening dropped a few frequencies).  With
    ``passivity``, the residues are constrained by it and the starts are those
    of the unconstrained fit plus ``warm``'s poles.  ``options`` gives the optimiser's budget.
    """
    problem = _CouplingProblem(omega[used], k_data[:, used], weight[:, used], order, band, zeta_min,
                               options.fit_max_nfev)
    starts = problem.starts(np.abs(k_data[:, used]).sum(axis=0))
    if warm is not None and passivity is None:
        starts = [warm.theta]
    elif warm is not None:
        starts = starts + [warm.theta]
    problem.passivity = passivity
    theta, _ = problem.fit(starts)
    z_fit = problem.solve_linear(theta)[0].copy()
    problem.passivity = None
    z, lhs, null = problem.solve_linear(theta)
    wn, zeta, sigma = problem.unpack(theta)
    coef = null @ z_fit
    models = [Rational(wn, zeta, sigma, coef[k * order:(k + 1) * order]) for k in range(k_data.shape[0])]
    return UnitFit(i, j, models, null, lhs, problem.rhs, z.copy(), z_fit, used.copy(), theta)
