"""Closed-form planar geometry for the hot path: axis-aligned boxes, segments, angles.

Shapely is the reference these functions are property-tested against; here plain float
arithmetic does the same work without allocating geometry objects every tick.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from operator import sub
from typing import Any, NamedTuple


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


def clip(x: float, lo: float, hi: float) -> float:
    """``min(max(x, lo), hi)``, without the builtins' cost."""
    return lo if x < lo else (hi if x > hi else x)


def inside(x: float, y: float, r: Rect) -> bool:
    """The paper's rectangle test (eq. 2): |x − x_z| ≤ l_z/2 and |y − y_z| ≤ w_z/2."""
    xmin, ymin, xmax, ymax = r
    return xmin <= x <= xmax and ymin <= y <= ymax


def distance_to_rect(x: float, y: float, r: Rect) -> float:
    """Euclidean distance from a point to the rectangle (0 on or inside it)."""
    xmin, ymin, xmax, ymax = r
    dx = xmin - x if x < xmin else (x - xmax if x > xmax else 0.0)
    dy = ymin - y if y < ymin else (y - ymax if y > ymax else 0.0)
    return math.hypot(dx, dy)


def signed_distance(x: float, y: float, r: Rect) -> float:
    """Distance to the rectangle's boundary: positive outside, negative (−depth) inside."""
    xmin, ymin, xmax, ymax = r
    a, b = xmin - x, x - xmax
    dx = a if a > b else b
    a, b = ymin - y, y - ymax
    dy = a if a > b else b
    if dx <= 0.0 and dy <= 0.0:
        return dx if dx > dy else dy
    return math.hypot(dx if dx > 0.0 else 0.0, dy if dy > 0.0 else 0.0)


def segment_hits_rect(x0: float, y0: float, x1: float, y1: float, r: Rect) -> bool:
    """Whether the closed segment (x0, y0)–(x1, y1) touches the closed rectangle.

    Slab clipping (Liang–Barsky): the segment's parameter range [0, 1] is cut down to where it
    lies between x = xmin and x = xmax, then between y = ymin and y = ymax.
    """
    xmin, ymin, xmax, ymax = r
    if (x0 < xmin and x1 < xmin) or (x0 > xmax and x1 > xmax):
        return False  # both ends beyond the same side (this also settles a vertical segment)
    if (y0 < ymin and y1 < ymin) or (y0 > ymax and y1 > ymax):
        return False
    t0, t1 = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    if dx != 0.0:
        a, b = (xmin - x0) / dx, (xmax - x0) / dx
        if a > b:
            a, b = b, a
        t0, t1 = (a if a > t0 else t0), (b if b < t1 else t1)
    if dy != 0.0:
        a, b = (ymin - y0) / dy, (ymax - y0) / dy
        if a > b:
            a, b = b, a
        t0, t1 = (a if a > t0 else t0), (b if b < t1 else t1)
    return t0 <= t1


def polyline_hits_rect(points: list[tuple[float, float]], r: Rect) -> bool:
    """Whether a polyline (a single point counts) touches the rectangle."""
    if not points:
        return False
    x0, y0 = points[0]
    if len(points) == 1:
        return inside(x0, y0, r)
    for x1, y1 in points[1:]:
        if segment_hits_rect(x0, y0, x1, y1, r):
            return True
        x0, y0 = x1, y1
    return False


def _clip_segment(
    x0: float, y0: float, x1: float, y1: float, r: Rect
) -> tuple[float, float] | None:
    """Liang–Barsky: the parameters [t0, t1] ⊆ [0, 1] of the segment inside the closed
    rectangle, or None."""
    dx, dy = x1 - x0, y1 - y0
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, x0 - r.xmin), (dx, r.xmax - x0), (-dy, y0 - r.ymin), (dy, r.ymax - y0)):
        if p == 0.0:
            if q < 0.0:
                return None
            continue
        t = q / p
        if p < 0.0:
            if t > t1:
                return None
            t0 = max(t0, t)
        else:
            if t < t0:
                return None
            t1 = min(t1, t)
    return t0, t1


def span_along(points: list[tuple[float, float]], r: Rect) -> tuple[float, float] | None:
    """Where the polyline is first inside the rectangle, as arc lengths from its start: (where
    it enters, where it leaves that stretch); None if it never touches it."""
    if not points:
        return None
    if len(points) == 1:
        return (0.0, 0.0) if inside(*points[0], r) else None
    s = 0.0
    start: float | None = None
    end = 0.0
    for (ax, ay), (bx, by) in zip(points, points[1:], strict=False):
        length = math.hypot(bx - ax, by - ay)
        got = _clip_segment(ax, ay, bx, by, r)
        if got is not None:
            t0, t1 = got
            if start is None:
                start = s + t0 * length
            elif t0 > 1e-12:  # left the rectangle and came back: the first stretch ended
                break
            end = s + t1 * length
            if t1 < 1.0 - 1e-12:
                break
        elif start is not None:
            break
        s += length
    return None if start is None else (start, end)


def entry_along(points: list[tuple[float, float]], r: Rect) -> float | None:
    """The arc length along the polyline at which it first touches the rectangle."""
    span = span_along(points, r)
    return None if span is None else span[0]


def point_along(points: list[tuple[float, float]], s: float) -> tuple[float, float]:
    """The point at arc length ``s`` along the polyline (clamped to its ends)."""
    if s <= 0.0 or len(points) == 1:
        return points[0]
    for (ax, ay), (bx, by) in zip(points, points[1:], strict=False):
        length = math.hypot(bx - ax, by - ay)
        if s <= length and length > 0.0:
            t = s / length
            return (ax + t * (bx - ax), ay + t * (by - ay))
        s -= length
    return points[-1]


def distance_to_polyline(x: float, y: float, points: list[tuple[float, float]]) -> float:
    """Distance from (x, y) to the polyline through ``points`` (one point: to that point)."""
    best = math.hypot(x - points[0][0], y - points[0][1])
    for (ax, ay), (bx, by) in zip(points, points[1:], strict=False):
        dx, dy = bx - ax, by - ay
        seg = dx * dx + dy * dy
        t = 0.0 if seg == 0.0 else ((x - ax) * dx + (y - ay) * dy) / seg
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)  # clip(t, 0, 1), inlined: a hot loop
        d = math.hypot(x - ax - t * dx, y - ay - t * dy)
        if d < best:
            best = d
    return best


def nearest_on_polyline(
    x: float, y: float, points: list[tuple[float, float]]
) -> tuple[float, float]:
    """The point of the polyline through ``points`` nearest to (x, y) (the first, on a tie)."""
    best, near = math.hypot(x - points[0][0], y - points[0][1]), points[0]
    for (ax, ay), (bx, by) in zip(points, points[1:], strict=False):
        dx, dy = bx - ax, by - ay
        seg = dx * dx + dy * dy
        t = 0.0 if seg == 0.0 else clip(((x - ax) * dx + (y - ay) * dy) / seg, 0.0, 1.0)
        qx, qy = ax + t * dx, ay + t * dy
        d = math.hypot(x - qx, y - qy)
        if d < best:
            best, near = d, (qx, qy)
    return near


def polyline_length(points: list[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))


def distances(
    xs: tuple[float, ...], ys: tuple[float, ...], oxs: tuple[float, ...], oys: tuple[float, ...]
) -> list[float]:
    """Sample-by-sample distances between two tracks of equal length."""
    return list(map(math.hypot, map(sub, xs, oxs), map(sub, ys, oys)))


def min_distance(xs: Iterable[float], ys: Iterable[float], oxs: Any, oys: Any) -> float:
    """``min(distances(...))`` without making the list (``oxs``, ``oys``: any iterables)."""
    return min(map(math.hypot, map(sub, xs, oxs), map(sub, ys, oys)))


def enters_box(track: Any, box: Rect, s0: float, margin: float = 0.0) -> int | None:
    """The first sample of ``track`` (``.xs``, ``.ys``) inside ``box`` and deeper than where
    the track starts: signed distance below 0 and below ``s0 - margin``, ``s0`` being the
    start's. ``None`` if there is none.

    From outside (``s0 > margin``) that is any sample strictly inside the box, one comparison
    per sample; from inside, the signed distance of every sample.
    """
    xs, ys = track.xs, track.ys
    if s0 > margin:
        xmin, ymin, xmax, ymax = box
        for k, (x, y) in enumerate(zip(xs, ys, strict=True)):
            if xmin < x < xmax and ymin < y < ymax:
                return k
        return None
    for k, (x, y) in enumerate(zip(xs, ys, strict=True)):
        s = signed_distance(x, y, box)
        if s < 0.0 and s < s0 - margin:
            return k
    return None


class TouchMemo:
    """Which of a fixed tuple of rectangles each waypoint polyline's segments touch, remembered
    (a route is its robot's position, then waypoints that stay the same for many ticks: only
    the first segment is new each tick). ``test``: ``segment_hits_rect``, or a clip that is not
    None (``_clip_segment``), so that a caller gets exactly the test it would make itself."""

    LIMIT = 4096
    """Polylines remembered before the memo starts afresh."""

    def __init__(self, clip: bool = False) -> None:
        self.clip = clip
        self.rects: tuple[Rect, ...] | None = None
        self.memo: dict[tuple[tuple[float, float], ...], tuple[int, ...]] = {}

    def _touches(self, x0: float, y0: float, x1: float, y1: float, r: Rect) -> bool:
        if self.clip:
            return _clip_segment(x0, y0, x1, y1, r) is not None
        return segment_hits_rect(x0, y0, x1, y1, r)

    def route(
        self,
        rects: tuple[Rect, ...],
        here: tuple[float, float],
        waypoints: list[tuple[float, float]],
    ) -> list[int]:
        """The indices of ``rects`` that the route ``[here, *waypoints]`` touches, in order:
        exactly ``polyline_hits_rect`` (or, with ``clip``, a clip of some segment) of each."""
        if not waypoints:
            return [i for i, r in enumerate(rects) if inside(here[0], here[1], r)]
        if rects is not self.rects:
            self.rects, self.memo = rects, {}
        key = tuple(waypoints)
        rest = self.memo.get(key)
        if rest is None:
            if len(self.memo) >= self.LIMIT:
                self.memo = {}
            rest = self.memo[key] = tuple(
                i
                for i, r in enumerate(rects)
                if any(
                    self._touches(a[0], a[1], b[0], b[1], r)
                    for a, b in zip(key, key[1:], strict=False)
                )
            )
        (x0, y0), (x1, y1) = here, waypoints[0]
        if self.clip:
            first = [i for i, r in enumerate(rects) if self._touches(x0, y0, x1, y1, r)]
        else:  # segment_hits_rect, its first test (both ends beyond one side) inlined
            lo_x, hi_x = (x0, x1) if x0 < x1 else (x1, x0)
            lo_y, hi_y = (y0, y1) if y0 < y1 else (y1, y0)
            first = [
                i
                for i, r in enumerate(rects)
                if not (hi_x < r[0] or lo_x > r[2] or hi_y < r[1] or lo_y > r[3])
                and segment_hits_rect(x0, y0, x1, y1, r)
            ]
        if not first:
            return list(rest)
        return sorted(set(first).union(rest))
