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
    return [(obs.pose.x, obs.pose.y), *obs.waypoints]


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
    routes = {}
    for r in robots:
        x, y = r.pose.x, r.pose.y
        route = routes[r.id] = route_of(r)
        d = distance_to_rect(x, y, zone)
        dist[r.id] = d
        is_in = inside(x, y, zone)
        enters = not r.at_goal and polyline_hits_rect(route, zone)
        if is_in:
            inside_ids.append(r.id)
        if enters:
            on_route.append(r.id)
            if not is_in and d <= site.approach_m:
                approaching.append(r.id)
        blocked[r.id] = (
            []
            if r.at_goal
            else [
                i for i, box in enumerate(site.inflated_obstacles) if polyline_hits_rect(route, box)
            ]
        )
    parked: dict[str, list[str]] = {}
    if relations and approaching and len(robots) > 1:
        # who would be in whose way parked at its goal: asked only of the robots approaching
        # the zone, the ones the queue can hold back for it
        reach = site.d_min_m + PARKING_MARGIN_M
        driving = [r for r in robots if not r.at_goal]
        for r in driving:
            if r.id not in approaching:
                continue
            gx, gy = r.goal
            goal_in_zone = inside(gx, gy, zone)
            way = [
                o.id
                for o in driving
                if o is not r
                and (
                    (goal_in_zone and o.id in on_route)
                    or distance_to_polyline(gx, gy, routes[o.id]) < reach
                )
            ]
            if way:
                parked[r.id] = way
    return SituationState.build(
        {
            "t_s": t_s,
            "robots": {r.id: r for r in robots},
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
