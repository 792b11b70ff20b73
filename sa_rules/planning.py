"""Planned detours: the shortest way around the obstacles that block a route, with clearance.

When an obstacle box blocks a robot's remaining route and the scenario draws no recovery path,
:func:`plan_detour` finds one: the shortest path from the robot to the end of the route's last
blocked segment (where the route is clear again, and the detour rejoins it) through the free
space, that is, inside the walls and outside every obstacle box inflated by
:func:`clearance_m`. The shortest path bends only at corners of the inflated boxes, so it is a
shortest path in the visibility graph over those corners (Dijkstra, edges checked by shapely
when first needed). Pure geometry over the :class:`~sa_rules.state.Site`: the simulator and a
link to real robots plan the same detour from the same pose.

Clearance. The safety filter refuses any command whose rollout over the horizon enters a box
inflated by the footprint radius r, so a path at r from a box would be refused wherever the
robot strays toward it. A plan keeps r plus the larger of two margins from every box: the gap
d_min leaves between two robots' footprints (d_min − 2r: the same free gap to a box as to a
robot at d_min, 0.1 m for the paper's robots) and the caller's ``margin_m``, how far the
robot's tracking strays toward a box as the filter sees it (``sim.controller.
Controller.tracking_margin_m``: 0.18 m for the paper's controller, which binds). Where the robot or the
point where the detour rejoins the route is itself nearer a box than that, that box is
inflated only to just short of it.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

from sa_rules.geometry import (
    Rect,
    TouchMemo,
    distance_to_rect,
    inside,
    polyline_hits_rect,
    polyline_length,
    segment_hits_rect,
)
from sa_rules.state import Site

Point = tuple[float, float]

_BOXES = TouchMemo()
"""Which boxes each route touches (``polyline_hits_rect``, remembered per waypoints)."""
MAX_CORNERS = 400
"""A layout with more box corners than this (100 boxes) gets no plan rather than a slow one."""
_SHORT_OF_M = 1e-3


@dataclass(frozen=True)
class Plan:
    """A detour, or the reason there is none (``path`` None)."""

    origin: Point
    """Where the robot was when it was planned."""
    path: tuple[Point, ...] | None
    """The waypoints from the origin (excluded) to the goal: around the obstacles, then the
    rest of the route."""
    obstacles: tuple[int, ...]
    """The obstacle boxes (inflated by the footprint) on the route it avoids."""
    clearance_m: float
    why: str
    """One line: what was planned, or why nothing could be."""

    @property
    def ok(self) -> bool:
        return self.path is not None


def clearance_m(site: Site, margin_m: float) -> float:
    """How far a plan keeps the robot's centre from every obstacle box: the footprint plus the
    larger of the gap d_min leaves between two robots' footprints and ``margin_m``, what the
    robot's tracking needs (see the module)."""
    r = site.footprint_radius_m
    return r + max(site.d_min_m - 2 * r, margin_m)


def blocking(site: Site, route: list[Point]) -> tuple[int, ...]:
    """The obstacle boxes (inflated by the footprint) that the polyline ``route`` touches:
    perception's ``route.blocked`` test."""
    if len(route) < 2:
        return tuple(
            i for i, box in enumerate(site.inflated_obstacles) if polyline_hits_rect(route, box)
        )
    return tuple(_BOXES.route(site.inflated_obstacles, route[0], route[1:]))


def plan_detour(site: Site, route: list[Point], margin_m: float) -> Plan:
    """Plan around what blocks ``route`` (the robot's position, then its remaining waypoints),
    keeping :func:`clearance_m` from the obstacles."""
    origin = route[0]
    blocked = blocking(site, route)
    c = clearance_m(site, margin_m)

    def none(why: str) -> Plan:
        return Plan(origin, None, blocked, c, f"no plan: {why}")

    if not blocked:
        return none("the route is not blocked")
    legs = list(_legs(route))
    boxes_r = site.inflated_obstacles
    last = max(k for k, (a, b) in enumerate(legs) if any(_hits(a, b, boxes_r[i]) for i in blocked))
    target, rest = route[last + 1], route[last + 2 :]
    r = site.footprint_radius_m
    boxes = []
    for i, o in enumerate(site.obstacles):
        end = min(distance_to_rect(*origin, o), distance_to_rect(*target, o))
        if end - _SHORT_OF_M <= r:
            who = "the robot" if distance_to_rect(*origin, o) <= r + _SHORT_OF_M else "the route"
            return none(f"{who} is within the footprint of obstacles[{i}]")
        boxes.append(o.inflated(c if end > c else end - _SHORT_OF_M))
    if 4 * len(boxes) > MAX_CORNERS:
        return none(f"{len(boxes)} obstacles are more than a plan may search ({MAX_CORNERS // 4})")
    path = _shortest(origin, target, boxes, site.workspace, c, r)
    if path is None:
        walls = " inside the walls" if site.workspace is not None else ""
        return none(
            f"no path keeps {c:.2f} m from the obstacles to ({target[0]:.2f}, {target[1]:.2f})"
            f"{walls}"
        )
    waypoints = (*path[1:], *rest)
    length = polyline_length([origin, *waypoints])
    return Plan(
        origin,
        waypoints,
        blocked,
        c,
        f"planned around obstacles {_ids(blocked)}: {len(waypoints)} waypoints, {length:.2f} m, "
        f"clearance {c:.2f} m",
    )


def _ids(ids: tuple[int, ...]) -> str:
    """``[0, 2]``; a long list abridged: ``[0, 1, 2, 3, 4, 5, … 94 more]``."""
    shown = ", ".join(map(str, ids[:6]))
    return f"[{shown}, … {len(ids) - 6} more]" if len(ids) > 8 else f"[{', '.join(map(str, ids))}]"


def _legs(route: list[Point]):
    return zip(route, route[1:], strict=False)


def _hits(a: Point, b: Point, box: Rect) -> bool:
    return segment_hits_rect(a[0], a[1], b[0], b[1], box)


def _shortest(
    start: Point, target: Point, boxes: list[Rect], workspace: Rect | None, c: float, r: float
) -> list[Point] | None:
    """The shortest polyline from ``start`` to ``target`` that enters no box's interior and
    whose corners keep ``c`` from the walls (its ends keep ``r``, and the walls are convex)."""
    from shapely import LineString, Point, box, prepare, unary_union  # only when a plan is made

    blocked = unary_union([box(*b) for b in boxes])
    if workspace is None:  # no walls: a frame well beyond everything stands in for them
        x0, y0, x1, y1 = blocked.union(LineString([start, target])).bounds
        workspace = Rect(x0, y0, x1, y1).inflated(1.0 + 2 * c)
    walls = workspace.inflated(-c)
    corners = sorted(
        {
            (x, y)
            for b in boxes
            for x, y in ((b.xmin, b.ymin), (b.xmax, b.ymin), (b.xmax, b.ymax), (b.xmin, b.ymax))
            if inside(x, y, walls) and not blocked.contains(Point(x, y))
        }
    )
    free = box(*workspace.inflated(-r)).difference(blocked)
    prepare(free)
    nodes = [start, target, *corners]
    dist: dict[int, float] = {0: 0.0}
    prev: dict[int, int] = {}
    done: set[int] = set()
    heap = [(0.0, 0)]
    while heap:
        d, i = heapq.heappop(heap)
        if i in done:
            continue
        if i == 1:
            out = [nodes[1]]
            while i in prev:
                i = prev[i]
                out.append(nodes[i])
            return out[::-1]
        done.add(i)
        for j in range(1, len(nodes)):
            nd = d + math.dist(nodes[i], nodes[j])
            if (
                j not in done
                and nd < dist.get(j, math.inf)
                and free.covers(LineString([nodes[i], nodes[j]]))
            ):
                dist[j], prev[j] = nd, i
                heapq.heappush(heap, (nd, j))
    return None
