"""Support polygons of the soles and the ZMP regions of the paper's Fig. 1.

Regions of a measured ZMP (the paper's dark grey, light grey and green line):
- ``single_support_safe``: one foot in contact and the ZMP inside its sole shrunk by the margin;
- ``cog_path``: both feet in contact and the ZMP within ``COG_PATH_BAND_M`` of the segment joining
  the sole centres (the green line the COG should travel along between the feet);
- ``double_support_safe``: both feet in contact and the ZMP elsewhere inside the shrunk hull;
- ``outside``: no contact, or the ZMP outside the shrunk support polygon.
"""

from __future__ import annotations

import numpy as np
from pushlab.config import COG_PATH_BAND_M, SAFE_MARGIN_M
from scipy.spatial import ConvexHull

REGIONS: tuple[str, ...] = ("single_support_safe", "double_support_safe", "cog_path", "outside")


def sole_corners(center: np.ndarray, yaw: float, half_length: float, half_width: float) -> np.ndarray:
    """The four ground corners (4, 2) of a sole rectangle, counter-clockwise."""
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array(
        [
            [half_length, half_width],
            [-half_length, half_width],
            [-half_length, -half_width],
            [half_length, -half_width],
        ]
    )
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.asarray(center[:2])


def convex_polygon(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull of 2-D points (scipy / qhull)."""
    hull = ConvexHull(points)
    return points[hull.vertices]


def signed_distance(polygon: np.ndarray, p: np.ndarray) -> float:
    """Distance of ``p`` inside a counter-clockwise convex polygon (negative outside)."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    edge = b - a
    length = np.hypot(edge[:, 0], edge[:, 1])
    # left normal of a CCW edge points inward
    cross = (edge[:, 0] * (p[1] - a[:, 1]) - edge[:, 1] * (p[0] - a[:, 0])) / length
    inside = float(cross.min())
    if inside >= 0.0:
        return inside
    # outside: true Euclidean distance to the polygon boundary
    t = np.clip(((p - a) * edge).sum(axis=1) / (length**2), 0.0, 1.0)
    nearest = a + edge * t[:, None]
    return -float(np.min(np.hypot(*(nearest - p).T)))


def support_polygon(
    soles: list[tuple[np.ndarray, float]], half_length: float, half_width: float, margin: float = 0.0
) -> np.ndarray | None:
    """Polygon of the soles in contact, each shrunk by ``margin``; None without contact."""
    if not soles:
        return None
    corners = [sole_corners(c, yaw, half_length - margin, half_width - margin) for c, yaw in soles]
    if len(corners) == 1:
        return corners[0]
    return convex_polygon(np.vstack(corners))


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
    return float(np.hypot(*(a + t * ab - p)))


def classify_region(
    zmp: np.ndarray | None,
    soles: list[tuple[np.ndarray, float]],
    safe_polygon: np.ndarray | None,
    band: float = COG_PATH_BAND_M,
) -> str:
    """The Fig. 1 region of a measured ZMP (see the module docstring)."""
    if zmp is None or safe_polygon is None or signed_distance(safe_polygon, zmp) < 0.0:
        return "outside"
    if len(soles) == 1:
        return "single_support_safe"
    a, b = np.asarray(soles[0][0][:2]), np.asarray(soles[1][0][:2])
    if _segment_distance(zmp, a, b) <= band:
        return "cog_path"
    return "double_support_safe"


__all__ = [
    "REGIONS",
    "SAFE_MARGIN_M",
    "classify_region",
    "convex_polygon",
    "signed_distance",
    "sole_corners",
    "support_polygon",
]
