"""Perception: robot observations + the site map → the situation state S_t (without C)."""

from __future__ import annotations

from sa_rules.geometry import distance_to_rect, inside, polyline_hits_rect
from sa_rules.state import ObstacleState, RobotObservation, Site, SituationState, ZoneState


def route_of(obs: RobotObservation) -> list[tuple[float, float]]:
    """The remaining route: the robot's position, then its remaining waypoints."""
    return [(obs.pose.x, obs.pose.y), *obs.waypoints]


def perceive(t_s: float, robots: list[RobotObservation], site: Site) -> SituationState:
    """Build S_t: shared-zone occupancy and approach, and obstacles on each remaining route."""
    zone = site.zone
    inside_ids, approaching, on_route, dist = [], [], [], {}
    blocked: dict[str, list[int]] = {}
    for r in robots:
        x, y = r.pose.x, r.pose.y
        route = route_of(r)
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
            "obstacles": ObstacleState.build({"on_route": blocked}),
            "conflicts": None,
            "liveness": None,
        }
    )
