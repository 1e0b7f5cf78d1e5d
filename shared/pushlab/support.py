"""Support polygons of the soles and the ZMP regions of the paper's Fig. 1.

Regions (``pushlab.vocabulary.Region``) of a measured ZMP (the paper's dark grey, light grey and green line):
- ``SINGLE_SUPPORT_SAFE``: one foot in contact and the ZMP inside its sole shrunk by the margin;
- ``COG_PATH``: both feet in contact and the ZMP within ``COG_PATH_BAND_M`` of the segment joining
  the sole centres (the green line the COG should travel along between the feet);
- ``DOUBLE_SUPPORT_SAFE``: both feet in contact and the ZMP elsewhere inside the shrunk hull;
- ``OUTSIDE``: no contact, or the ZMP outside the shrunk support polygon.

Polygons are tuples of (x, y) points, counter-clockwise. This runs every control tick on at most
eight points, so it is plain Python: a library call (qhull) costs more in overhead than the work
(hot path: ``convex_polygon`` and ``signed_distance``, with their cross products inlined).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pushlab.config import COG_PATH_BAND_M
from pushlab.vocabulary import Region

Point = tuple[float, float]
Sole = tuple[Sequence[float], float]  # (centre x, y[, z]), yaw


def sole_corners(center: Sequence[float], yaw: float, half_length: float, half_width: float) -> list[Point]:
    """The four ground corners of a sole rectangle, counter-clockwise."""
    c, s = math.cos(yaw), math.sin(yaw)
    cx, cy = float(center[0]), float(center[1])
    # (cx + c x - s y, cy + s x + c y) at (x, y) = (hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw), written
    # out (a + (-b) is a - b exactly)
    chl, shl, chw, shw = c * half_length, s * half_length, c * half_width, s * half_width
    return [(cx + chl - shw, cy + shl + chw), (cx - chl - shw, cy - shl + chw),
            (cx - chl + shw, cy - shl - chw), (cx + chl + shw, cy + shl - chw)]


def convex_polygon(points: Sequence[Point]) -> list[Point]:
    """Counter-clockwise convex hull (Andrew's monotone chain)."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return pts
    return _chain(pts)[:-1] + _chain(pts[::-1])[:-1]


def _chain(pts: list[Point]) -> list[Point]:
    """One half of the monotone chain: drop each point that does not turn left (o->a x o->p inlined)."""
    out: list[Point] = []
    n = 0
    for p in pts:
        px, py = p
        while n >= 2:
            (ox, oy), (ax, ay) = out[n - 2], out[n - 1]
            if not ((ax - ox) * (py - oy) - (ay - oy) * (px - ox) <= 0.0):  # a left turn (NaN keeps the point)
                break
            out.pop()
            n -= 1
        out.append(p)
        n += 1
    return out


def _segment_distance(p: Sequence[float], a: Point, b: Point) -> float:
    ex, ey = b[0] - a[0], b[1] - a[1]
    den = ex * ex + ey * ey
    t = 0.0 if den <= 1e-18 else min(1.0, max(0.0, ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / den))
    return math.hypot(a[0] + t * ex - p[0], a[1] + t * ey - p[1])


def signed_distance(polygon: Sequence[Point], p: Sequence[float]) -> float:
    """Distance of ``p`` inside a counter-clockwise convex polygon (negative outside)."""
    n = len(polygon)
    inside = math.inf
    px, py = p[0], p[1]
    for i in range(n):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % n]
        d = ((bx - ax) * (py - ay) - (by - ay) * (px - ax)) / math.hypot(bx - ax, by - ay)  # (ab x ap) / |ab|
        if d < inside:
            inside = d
    if inside >= 0.0:
        return inside
    return -min(_segment_distance(p, polygon[i], polygon[(i + 1) % n]) for i in range(n))


def ray_exit_distance(polygon: Sequence[Point], p: Sequence[float], direction: Sequence[float]) -> float:
    """Distance from ``p`` (inside) along the unit ``direction`` to the polygon's boundary; 0 outside."""
    best = math.inf
    n = len(polygon)
    for i in range(n):
        a, b = polygon[i], polygon[(i + 1) % n]
        ex, ey = b[0] - a[0], b[1] - a[1]
        den = direction[0] * ey - direction[1] * ex
        if abs(den) < 1e-12:
            continue
        wx, wy = a[0] - p[0], a[1] - p[1]
        s = (wx * ey - wy * ex) / den  # along the ray
        u = (wx * direction[1] - wy * direction[0]) / den  # along the edge
        if s >= 0.0 and -1e-9 <= u <= 1.0 + 1e-9:
            best = min(best, s)
    return 0.0 if best == math.inf or signed_distance(polygon, p) < 0.0 else best


def support_polygon(soles: Sequence[Sole], half_length: float, half_width: float, margin: float = 0.0):
    """Polygon of the soles in contact, each shrunk by ``margin``; None without contact."""
    if not soles:
        return None
    corners = [sole_corners(c, yaw, half_length - margin, half_width - margin) for c, yaw in soles]
    if len(corners) == 1:
        return corners[0]
    return convex_polygon([p for cs in corners for p in cs])


def classify_region(
    zmp: Sequence[float] | None,
    soles: Sequence[Sole],
    safe_polygon: Sequence[Point] | None,
    band: float = COG_PATH_BAND_M,
    safe_margin: float | None = None,
) -> Region:
    """The Fig. 1 region of a measured ZMP (see the module docstring); ``safe_margin``, the ZMP's
    distance inside ``safe_polygon``, is computed when not given."""
    if zmp is None or safe_polygon is None:
        return Region.OUTSIDE
    if safe_margin is None:
        safe_margin = signed_distance(safe_polygon, zmp)
    if safe_margin < 0.0:
        return Region.OUTSIDE
    if len(soles) == 1:
        return Region.SINGLE_SUPPORT_SAFE
    a = (float(soles[0][0][0]), float(soles[0][0][1]))
    b = (float(soles[1][0][0]), float(soles[1][0][1]))
    if _segment_distance(zmp, a, b) <= band:
        return Region.COG_PATH
    return Region.DOUBLE_SUPPORT_SAFE


__all__ = [
    "Point",
    "Sole",
    "classify_region",
    "convex_polygon",
    "ray_exit_distance",
    "signed_distance",
    "sole_corners",
    "support_polygon",
]
