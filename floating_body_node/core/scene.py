"""
The operator's 3D scene, without ROS: the vessel, its crane and payload now, and the payload's predicted path.

Everything is in the earth frame of :mod:`.conventions` (origin at the calm
waterline, midship, centreline; x forward, y to port, z up), in metres.  The
scene is a list of :class:`SceneMarker` (plain arrays: where, how large, what
colour); :func:`..node.conversions.marker_array_cdr` turns it into a
``visualization_msgs/msg/MarkerArray``.  Each marker has a namespace and an id
that stay the same from one scene to the next, so that a viewer replaces it.

==================== == ============ ===============================================================
namespace            id type         what
==================== == ============ ===============================================================
``hull``             0  cube         the hull's box, ``length x beam x (draft + freeboard)``, posed by
                                     the rigid modes
``crane``            0  line strip   from the deck on the centreline abreast of the tip, to the tip
``wire``             0  line strip   from the tip to the payload now
``payload``          0  sphere       the payload now
``payload_path``     0  line strip   the payload's predicted positions over the horizon (the latest
                                     prediction's), each vertex green where the lift limits hold
                                     with the lift confidence, red where they do not
``payload_band``     0.. sphere      ellipsoids of the +-2 sigma band (axes 4 sigma of x, y, z) at
                     K-1             :data:`BAND_POINTS` points spread over the path, coloured alike
==================== == ============ ===============================================================

The database knows the hull's length, beam and draft and the crane tip, not the
freeboard nor the crane's foot: the deck is drawn :data:`FREEBOARD_OF_DRAFT`
times the draft above the waterline, and the crane from the deck below the tip
on the centreline.  Points of the vessel move as its rigid modes move them, to
first order (``x + t + theta x (x - G)``, as the model's outputs); the hull
box turns by the three angles (:func:`quaternion_from_euler`).  The payload
comes from the model's ``payload_x/y/z`` (linearized, earth frame).  Before a
first prediction the path and its band are absent; where the band is not known
yet (the forecast's first fit) its ellipsoids are transparent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["CUBE", "SPHERE", "LINE_STRIP", "BAND_POINTS", "FREEBOARD_OF_DRAFT", "SceneMarker", "SceneGeometry",
           "PayloadPath", "scene_geometry", "quaternion_from_euler", "rigid_displacement",
           "rigid_points", "band_indices",
           "scene_markers"]

#: ``visualization_msgs/Marker`` type codes of the markers used (the message's constants).
CUBE, SPHERE, LINE_STRIP = 1, 2, 4
#: Ellipsoids of the band along the path.
BAND_POINTS = 11
#: The deck's height above the calm waterline, in drafts (the database has no freeboard).
FREEBOARD_OF_DRAFT = 0.5
#: Smallest drawn size [m] (a viewer refuses a zero scale).
MIN_SIZE_M = 0.05

HULL_RGBA = (0.55, 0.57, 0.60, 1.0)
CRANE_RGBA = (1.0, 0.78, 0.0, 1.0)
WIRE_RGBA = (0.1, 0.1, 0.1, 1.0)
PAYLOAD_RGBA = (1.0, 0.45, 0.0, 1.0)
HOLDS_RGBA = (0.1, 0.75, 0.2, 1.0)
FAILS_RGBA = (0.9, 0.1, 0.1, 1.0)
BAND_ALPHA = 0.25
CRANE_WIDTH_M, WIRE_WIDTH_M, PATH_WIDTH_M, PAYLOAD_DIAMETER_M = 0.8, 0.2, 0.3, 3.0

_NO_POINTS = np.zeros((0, 3))
_NO_COLORS = np.zeros((0, 4), dtype=np.float32)
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class SceneMarker:
    """
    One marker: namespace, id, type code, pose, scale [m], colour (r, g, b, a in 0..1), points, per-point colours.

    ``position`` (3,) and ``orientation`` (x, y, z, w) place a cube or a sphere; a line strip has the identity
    pose and its ``points`` (k, 3) in the earth frame, ``colors`` (k, 4) or none; ``scale`` of a line strip is
    its width in x.
    """

    ns: str
    id: int
    kind: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    color: tuple[float, float, float, float]
    points: np.ndarray = field(default_factory=lambda: _NO_POINTS)
    colors: np.ndarray = field(default_factory=lambda: _NO_COLORS)


@dataclass(frozen=True)
class SceneGeometry:
    """The vessel as drawn: the hull's box [m], G [m], the crane tip in the body frame [m] (None: no crane)."""

    hull_length: float
    hull_beam: float
    hull_draft: float
    freeboard: float
    centre_of_gravity: tuple[float, float, float]
    crane_tip: tuple[float, float, float] | None


@dataclass(frozen=True)
class PayloadPath:
    """
    A prediction's payload path: its stamp [ns], offsets from it [s] (n,), positions and std (n, 3) [m].

    ``holds`` (n,): whether every lift limit holds there with the lift confidence
    (:func:`.lift.lift_probability`).
    """

    stamp_ns: int
    offsets_s: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    holds: np.ndarray


def scene_geometry(case, crane_tip=None) -> SceneGeometry:
    """Return the geometry of a :class:`..core.case.Case` (hull box, G) with a crane tip in the body frame [m]."""
    hull = case.hull
    return SceneGeometry(float(hull.length), float(hull.beam), float(hull.draft),
                         FREEBOARD_OF_DRAFT * float(hull.draft), tuple(float(v) for v in case.centre_of_gravity),
                         None if crane_tip is None else tuple(float(v) for v in crane_tip))


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation R = Rz(yaw) Ry(pitch) Rx(roll) [rad]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def rigid_displacement(points, q_rigid, centre_of_gravity) -> np.ndarray:
    """
    Return how far points of the vessel (..., 3) [m] move under the rigid modes ``q_rigid`` (6,), to first order.

    ``t + theta x (x - G)``: ``t`` the translation of G, ``theta`` the
    rotations about G (roll, pitch, yaw), as the model moves them.
    """
    tx, ty, tz = (float(v) for v in q_rigid[:3])
    rx, ry, rz = (float(v) for v in q_rigid[3:6])
    d = np.asarray(points, dtype=float) - np.asarray(centre_of_gravity, dtype=float)
    return np.stack([tx + ry * d[..., 2] - rz * d[..., 1], ty + rz * d[..., 0] - rx * d[..., 2],
                     tz + rx * d[..., 1] - ry * d[..., 0]], axis=-1)


def rigid_points(points, q_rigid, centre_of_gravity) -> np.ndarray:
    """Return where points of the vessel (..., 3) [m] are after the rigid modes: ``x`` + :func:`rigid_displacement`."""
    return np.asarray(points, dtype=float) + rigid_displacement(points, q_rigid, centre_of_gravity)


def band_indices(n_points: int, count: int = BAND_POINTS) -> np.ndarray:
    """Return the indices of the path's points that carry a band ellipsoid: ``count`` spread from first to last."""
    if n_points <= 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.round(np.linspace(0, n_points - 1, min(count, n_points))).astype(int))


def _path_colors(holds: np.ndarray, alpha: float) -> np.ndarray:
    colors = np.where(np.asarray(holds, dtype=bool)[:, None], np.array(HOLDS_RGBA), np.array(FAILS_RGBA))
    colors[:, 3] = alpha
    return colors.astype(np.float32)


def _line(ns: str, points: np.ndarray, width: float, rgba, colors: np.ndarray = _NO_COLORS) -> SceneMarker:
    return SceneMarker(ns, 0, LINE_STRIP, (0.0, 0.0, 0.0), _IDENTITY, (width, 0.0, 0.0), rgba,
                       np.ascontiguousarray(points, dtype=float), colors)


def _sphere(ns: str, marker_id: int, centre, size, rgba) -> SceneMarker:
    return SceneMarker(ns, marker_id, SPHERE, tuple(float(v) for v in centre), _IDENTITY,
                       tuple(float(v) for v in size), tuple(float(v) for v in rgba))


def scene_markers(geometry: SceneGeometry, q_rigid, payload_now=None, path: PayloadPath | None = None
                  ) -> list[SceneMarker]:
    """
    Return the markers of the scene (the table of the module docstring), in that order.

    Parameters
    ----------
    geometry
        The vessel as drawn.
    q_rigid
        The rigid modes now (surge, sway, heave [m] of G, roll, pitch, yaw [rad] about G).
    payload_now
        The payload's position now (3,) [m], earth frame; None (no crane): hull only.
    path
        The latest prediction's payload path, or None (none yet).

    """
    g = geometry
    q = np.asarray(q_rigid, dtype=float)
    centre = rigid_points([0.0, 0.0, 0.5 * (g.freeboard - g.hull_draft)], q, g.centre_of_gravity)
    markers = [SceneMarker("hull", 0, CUBE, tuple(float(v) for v in centre),
                           quaternion_from_euler(float(q[3]), float(q[4]), float(q[5])),
                           (g.hull_length, g.hull_beam, g.hull_draft + g.freeboard), HULL_RGBA)]
    if g.crane_tip is None or payload_now is None:
        return markers
    tip_x, tip_y, tip_z = g.crane_tip
    foot, tip = rigid_points([[tip_x, 0.0, g.freeboard], [tip_x, tip_y, tip_z]], q, g.centre_of_gravity)
    payload = np.asarray(payload_now, dtype=float)
    markers += [_line("crane", np.array([foot, tip]), CRANE_WIDTH_M, CRANE_RGBA),
                _line("wire", np.array([tip, payload]), WIRE_WIDTH_M, WIRE_RGBA),
                _sphere("payload", 0, payload, (PAYLOAD_DIAMETER_M,) * 3, PAYLOAD_RGBA)]
    if path is None or len(path.offsets_s) == 0:
        return markers
    markers.append(_line("payload_path", path.mean, PATH_WIDTH_M, HOLDS_RGBA, _path_colors(path.holds, 1.0)))
    band_colors = _path_colors(path.holds, BAND_ALPHA)
    for marker_id, i in enumerate(band_indices(len(path.offsets_s))):
        size = 4.0 * path.std[i]                      # +-2 sigma along each axis
        rgba = band_colors[i].astype(float)
        if not np.all(np.isfinite(size)):
            size, rgba = np.full(3, MIN_SIZE_M), np.concatenate([rgba[:3], [0.0]])    # not known yet
        markers.append(_sphere("payload_band", marker_id, path.mean[i], np.maximum(size, MIN_SIZE_M), rgba))
    return markers
