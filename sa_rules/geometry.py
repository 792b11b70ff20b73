"""Closed-form planar geometry for the hot path: axis-aligned boxes, segments, angles.

Shapely is the reference these functions are property-tested against; here plain float
arithmetic does the same work without allocating geometry objects every tick.
"""

from __future__ import annotations

import math
from operator import sub
from typing import NamedTuple


class Rect(NamedTuple):
    """An axis-aligned rectangle ``[xmin, xmax] × [ymin, ymax]`` in metres."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @classmethod
    def centered(cls, x: float, y: float, length: float, width: float) -> Rect:
        """The paper's zone parametrisation: centre, length along x, width along y."""
        return cls(x - length / 2, y - width / 2, x + length / 2, y + width / 2)

    def inflated(self, margin: float) -> Rect:
        return Rect(self.xmin - margin, self.ymin - margin, self.xmax + margin, self.ymax + margin)


def wrap_angle(a: float) -> float:
    """``a`` wrapped to [-π, π)."""
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    return -math.pi if w >= math.pi else w  # the modulo can round up to exactly 2π


def inside(x: float, y: float, r: Rect) -> bool:
    """The paper's rectangle test (eq. 2): |x − x_z| ≤ l_z/2 and |y − y_z| ≤ w_z/2."""
    return r.xmin <= x <= r.xmax and r.ymin <= y <= r.ymax


def distance_to_rect(x: float, y: float, r: Rect) -> float:
    """Euclidean distance from a point to the rectangle (0 on or inside it)."""
    dx = max(r.xmin - x, 0.0, x - r.xmax)
    dy = max(r.ymin - y, 0.0, y - r.ymax)
    return math.hypot(dx, dy)


def signed_distance(x: float, y: float, r: Rect) -> float:
    """Distance to the rectangle's boundary: positive outside, negative (−depth) inside."""
    dx = max(r.xmin - x, x - r.xmax)
    dy = max(r.ymin - y, y - r.ymax)
    if dx <= 0.0 and dy <= 0.0:
        return max(dx, dy)
    return math.hypot(max(dx, 0.0), max(dy, 0.0))


def segment_hits_rect(x0: float, y0: float, x1: float, y1: float, r: Rect) -> bool:
    """Whether the closed segment (x0, y0)–(x1, y1) touches the closed rectangle (Liang–Barsky)."""
    t0, t1 = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    for p, q in ((-dx, x0 - r.xmin), (dx, r.xmax - x0), (-dy, y0 - r.ymin), (dy, r.ymax - y0)):
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            t = q / p
            if p < 0.0:
                if t > t1:
                    return False
                t0 = max(t0, t)
            else:
                if t < t0:
                    return False
                t1 = min(t1, t)
    return t0 <= t1


def polyline_hits_rect(points: list[tuple[float, float]], r: Rect) -> bool:
    """Whether a polyline (a single point counts) touches the rectangle."""
    if len(points) == 1:
        return inside(points[0][0], points[0][1], r)
    return any(
        segment_hits_rect(a[0], a[1], b[0], b[1], r)
        for a, b in zip(points, points[1:], strict=False)
    )


def polyline_length(points: list[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))


def distances(
    xs: tuple[float, ...], ys: tuple[float, ...], oxs: tuple[float, ...], oys: tuple[float, ...]
) -> list[float]:
    """Sample-by-sample distances between two tracks of equal length."""
    return list(map(math.hypot, map(sub, xs, oxs), map(sub, ys, oys)))
