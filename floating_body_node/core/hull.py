"""The wetted surface of the hull as quadrature points, for the surface integrals of eq. (17).

Normals point out of the hull, into the water.  Each flat rectangular panel
carries a 2 x 2 Gauss rule, exact for integrands up to cubic in each panel
direction (the rigid-mode integrands of eq. (17) are quadratic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .case import BoxHull

_GAUSS_2 = np.array([-1.0, 1.0]) / np.sqrt(3.0)


@dataclass(frozen=True)
class SurfaceQuadrature:
    """Quadrature points ``points`` (n, 3), outward ``normals`` (n, 3) and ``weights`` (n,) [m^2]."""

    points: np.ndarray
    normals: np.ndarray
    weights: np.ndarray

    def integrate(self, values: np.ndarray) -> np.ndarray:
        """Integral over the surface of ``values`` sampled at the points (first axis)."""
        return np.tensordot(self.weights, values, axes=(0, 0))


def _rectangle(origin, edge_u, edge_v, n_u: int, n_v: int, normal):
    """Gauss points of a rectangle ``origin + s edge_u + t edge_v``, s, t in [0, 1], split in panels."""
    origin, edge_u, edge_v = (np.asarray(a, dtype=float) for a in (origin, edge_u, edge_v))
    su = (np.arange(n_u)[:, None] + 0.5 + 0.5 * _GAUSS_2[None, :]).ravel() / n_u
    sv = (np.arange(n_v)[:, None] + 0.5 + 0.5 * _GAUSS_2[None, :]).ravel() / n_v
    s, t = np.meshgrid(su, sv, indexing="ij")
    points = origin + s.reshape(-1, 1) * edge_u + t.reshape(-1, 1) * edge_v
    area = np.linalg.norm(np.cross(edge_u, edge_v))
    weights = np.full(len(points), area / (4.0 * n_u * n_v))
    normals = np.broadcast_to(np.asarray(normal, dtype=float), points.shape)
    return points, normals, weights


def box_wetted_surface(hull: BoxHull, panel_size: float = 5.0) -> SurfaceQuadrature:
    """Quadrature of the wetted surface of a box hull at rest (bottom and four walls, no lid)."""
    length, beam, draft = hull.length, hull.beam, hull.draft
    nx = max(1, int(np.ceil(length / panel_size)))
    ny = max(1, int(np.ceil(beam / panel_size)))
    nz = max(1, int(np.ceil(draft / panel_size)))
    x0, y0 = -length / 2.0, -beam / 2.0
    faces = [
        _rectangle((x0, y0, -draft), (length, 0, 0), (0, beam, 0), nx, ny, (0, 0, -1)),      # bottom
        _rectangle((x0, y0, -draft), (0, beam, 0), (0, 0, draft), ny, nz, (-1, 0, 0)),       # stern
        _rectangle((-x0, y0, -draft), (0, beam, 0), (0, 0, draft), ny, nz, (1, 0, 0)),       # bow
        _rectangle((x0, y0, -draft), (length, 0, 0), (0, 0, draft), nx, nz, (0, -1, 0)),     # starboard
        _rectangle((x0, -y0, -draft), (length, 0, 0), (0, 0, draft), nx, nz, (0, 1, 0)),     # port
    ]
    return SurfaceQuadrature(np.concatenate([f[0] for f in faces]),
                             np.concatenate([f[1] for f in faces]),
                             np.concatenate([f[2] for f in faces]))
