"""
The wetted surface of the hull as quadrature points, for the surface integrals of eq. (17).

Normals point out of the hull, into the water.  Each flat rectangular panel
carries a 2 x 2 Gauss rule, exact for integrands up to cubic in each panel
direction (the rigid-mode integrands of eq. (17) are quadratic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .case import BoxHull

__all__ = ["SurfaceQuadrature", "box_wetted_surface"]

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


def box_wetted_surface(hull: BoxHull, panel_size: float = 5.0,
                       x_range: tuple[float, float] | None = None) -> SurfaceQuadrature:
    """
    Quadrature of the wetted surface of a box hull at rest (bottom and four walls, no lid).

    With ``x_range = (x0, x1)``, only the part of the surface with ``x0 <= x <= x1`` (the
    part of the hull aft of a section, for the sectional loads): the end walls are in it
    only where the range reaches them.
    """
    length, beam, draft = hull.length, hull.beam, hull.draft
    x0, x1 = (-length / 2.0, length / 2.0) if x_range is None else (
        max(float(x_range[0]), -length / 2.0), min(float(x_range[1]), length / 2.0))
    span = x1 - x0
    nx = max(1, int(np.ceil(span / panel_size - 1e-9)))
    ny = max(1, int(np.ceil(beam / panel_size)))
    nz = max(1, int(np.ceil(draft / panel_size)))
    y0 = -beam / 2.0
    if span <= 0.0:
        empty = np.zeros((0, 3))
        return SurfaceQuadrature(empty, empty, np.zeros(0))
    # the order of the full box (bottom, stern, bow, starboard, port) keeps its sums' round-off
    faces = [_rectangle((x0, y0, -draft), (span, 0, 0), (0, beam, 0), nx, ny, (0, 0, -1))]          # bottom
    if np.isclose(x0, -length / 2.0):
        faces.append(_rectangle((x0, y0, -draft), (0, beam, 0), (0, 0, draft), ny, nz, (-1, 0, 0)))  # stern
    if np.isclose(x1, length / 2.0):
        faces.append(_rectangle((x1, y0, -draft), (0, beam, 0), (0, 0, draft), ny, nz, (1, 0, 0)))   # bow
    faces += [_rectangle((x0, y0, -draft), (span, 0, 0), (0, 0, draft), nx, nz, (0, -1, 0)),        # starboard
              _rectangle((x0, -y0, -draft), (span, 0, 0), (0, 0, draft), nx, nz, (0, 1, 0))]        # port
    return SurfaceQuadrature(np.concatenate([f[0] for f in faces]),
                             np.concatenate([f[1] for f in faces]),
                             np.concatenate([f[2] for f in faces]))
