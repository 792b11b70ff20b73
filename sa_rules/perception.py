"""Perception: robot observations + the site map → the situation state S_t (without C)."""

from __future__ import annotations

from sa_rules.geometry import distance_to_polyline, distance_to_rect, inside, polyline_hits_rect
from sa_rules.state import (
    LivenessState,
    ObstacleState,
    RobotObservation,
    Site,
    SituationState,
    ZoneState,
)


def route_of(obs: RobotObservation) -> list[tuple[float, float]]:
    """The remaining route: the robot's position, then its remaining waypoints."""
    return [obs.pose[:2], *obs.waypoints]


PARKING_MARGIN_M = 0.1
"""Beyond d_min: how close to a route a parked robot is in the way (the tracker cuts corners)."""


def perceive(
    t_s: float,
    robots: list[RobotObservation],
    site: Site,
    *,
    relations: bool = True,
    liveness: LivenessState | None = None,
) -> SituationState:
    """Build S_t: shared-zone occupancy and approach, obstacles on each remaining route and,
    with ``relations``, whose way each robot approaching the zone would be in, parked at its
    goal (the zone's queue reads it; a rule set that does not read the queue goes without)."""
    zone = site.zone
    inside_ids, approaching, on_route, dist = [], [], [], {}
    blocked: dict[str, list[int]] = {}
    routes, by_id = {}, {}
    driving = []  # the ids of the robots not at their goals
    boxes = site.inflated_obstacles
    for r in robots:
        rid, pose, at_goal = r.id, r.pose, r.at_goal  # (a model's attribute costs a lookup)
        by_id[rid] = r
        if not at_goal:
            driving.append(rid)
        x, y = pose.x, pose.y
        route = routes[rid] = route_of(r)
        d = distance_to_rect(x, y, zone)
        dist[rid] = d
        is_in = inside(x, y, zone)
        enters = not at_goal and polyline_hits_rect(route, zone)
        if is_in:
            inside_ids.append(rid)
        if enters:
            on_route.append(rid)
            if not is_in and d <= site.approach_m:
                approaching.append(rid)
        blocked[rid] = (
            []
            if at_goal or not boxes
            else [i for i, box in enumerate(boxes) if polyline_hits_rect(route, box)]
        )
    parked: dict[str, list[str]] = {}
    if relations and approaching and len(robots) > 1:
        # who would be in whose way parked at its goal: asked only of the robots approaching
        # the zone, the ones the queue can hold back for it
        reach = site.d_min_m + PARKING_MARGIN_M
        for rid in approaching:  # (each one driving, in the robots' order)
            gx, gy = by_id[rid].goal
            goal_in_zone = inside(gx, gy, zone)
            way = [
                o
                for o in driving
                if o != rid
                and (
                    (goal_in_zone and o in on_route)
                    or distance_to_polyline(gx, gy, routes[o]) < reach
                )
            ]
            if way:
                parked[rid] = way
    return SituationState.build(
        {
            "t_s": t_s,
            "robots": by_id,
            "zone": ZoneState.build(
                {
                    "occupied": bool(inside_ids),
                    "inside": inside_ids,
                    "approaching": approaching,
                    "on_route": on_route,
                    "distance_m": dist,
                    "capacity": site.zone_capacity,
                }
            ),
            "obstacles": ObstacleState.build({"on_route": blocked, "parked_in_way": parked}),
            "conflicts": None,
            "liveness": liveness,
        }
    )
