"""
Linear least squares with linear inequality constraints (LSI, Lawson & Hanson 1974, ch. 23).

Both the pole fit with passive residues (:mod:`.pole_fit`) and the passivity
enforcement (:mod:`.passivity`) solve ``min |lhs z - rhs|`` subject to ``g z >=
h``; the problem is turned into a least-distance problem and solved by
non-negative least squares.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

__all__ = ["lsi"]


def lsi(lhs: np.ndarray, rhs: np.ndarray, g: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    ``argmin |lhs z - rhs|`` subject to ``g z >= h``, and the indices of the active constraints.

    Lawson & Hanson (1974), ch. 23: the problem is turned into a least-distance
    problem and solved by non-negative least squares.  The constraints must be
    feasible (``z = 0`` is, for the passivity rows of the pole fit; if they are
    not, the unconstrained solution is returned); they are scaled to unit norm
    first.
    """
    u, sv, vt = np.linalg.svd(lhs, full_matrices=False)
    keep = sv > 1e-12 * sv[0]
    u, sv, vt = u[:, keep], sv[keep], vt[keep]
    z_of_y = vt.T / sv                        # z = z_of_y @ (y + u^T rhs)
    y0 = u.T @ rhs
    e = g @ z_of_y
    norm = np.linalg.norm(e, axis=1)
    rows = np.flatnonzero(norm > 1e-300)
    e = e[rows] / norm[rows, None]
    f = (h[rows] - g[rows] @ (z_of_y @ y0)) / norm[rows]
    if np.all(f <= 0.0):                      # the unconstrained solution is feasible
        return z_of_y @ y0, np.zeros(0, int)
    mat = np.vstack([e.T, f[None]])
    target = np.zeros(mat.shape[0])
    target[-1] = 1.0
    x, _ = optimize.nnls(mat, target, maxiter=20 * mat.shape[1])
    r = mat @ x - target
    if abs(r[-1]) < 1e-14:                    # numerically infeasible: keep the unconstrained solution
        return z_of_y @ y0, np.zeros(0, int)
    return z_of_y @ (y0 - r[:-1] / r[-1]), rows[x > 0.0]
