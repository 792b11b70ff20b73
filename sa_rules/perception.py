"""Perception: robot observations + the site map → the situation state S_t (without C)."""

from __future__ import annotations

from sa_rules.geometry import (
    Rect,
    TouchMemo,
    distance_to_polyline,
    distance_to_rect,
    inside,
    polyline_hits_rect,
    span_along,
)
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


BOXES = TouchMemo()
"""Which obstacle boxes each route touches (``polyline_hits_rect``, remembered per waypoints)."""
ZONES = TouchMemo(clip=True)
"""Which zones each route touches (as ``span_along`` finds them, remembered per waypoints)."""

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
    if site.multi_zone:
        return _perceive_site(t_s, robots, site, relations, liveness)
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
        blocked[rid] = [] if at_goal or not boxes else BOXES.route(boxes, route[0], r.waypoints)
    parked: dict[str, list[str]] = {}
    if relations and approaching and len(robots) > 1:
        # who would be in whose way parked at its goal: asked only of the robots approaching
        # the zone, the ones the queue can hold back for it
        reach = site.d_min_m + PARKING_MARGIN_M
        for rid in approaching:  # (each one driving, in the robots' order)
            way = _in_way(rid, by_id[rid].goal, zone, on_route, driving, routes, reach)
            if way:
                parked[rid] = way
    return SituationState.build(
        {
            "t_s": t_s,
            "robots": by_id,
            "zone": ZoneState.build(
                {
                    "id": site.shared_zones[0].id,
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
            "zones": None,
            "robot_zone": None,
            "chains": None,
        }
    )


def _in_way(
    rid: str,
    goal: tuple[float, float],
    zone: Rect,
    on_route: list[str],
    driving: list[str],
    routes: dict[str, list[tuple[float, float]]],
    reach: float,
) -> list[str]:
    """The robots still driving that ``rid``, parked at ``goal``, would be in the way of: its
    goal inside the zone their route enters, or within ``reach`` of their route."""
    gx, gy = goal
    goal_in_zone = inside(gx, gy, zone)
    return [
        o
        for o in driving
        if o != rid
        and ((goal_in_zone and o in on_route) or distance_to_polyline(gx, gy, routes[o]) < reach)
    ]


def _perceive_site(
    t_s: float,
    robots: list[RobotObservation],
    site: Site,
    relations: bool,
    liveness: LivenessState | None,
) -> SituationState:
    """:func:`perceive` on a site of several shared zones: each zone's state, each robot's
    zone (the one it is in; else the first its remaining route enters; else the nearest, the
    first on a tie) and its chain (the zones after that one its route enters, each less than
    ``site.link_m`` after leaving the one before). A robot approaches only its own zone."""
    zones = site.shared_zones
    ids = [z.id for z in zones]
    inside_of: dict[str, list[str]] = {z: [] for z in ids}
    approaching: dict[str, list[str]] = {z: [] for z in ids}
    on_route: dict[str, list[str]] = {z: [] for z in ids}
    dist: dict[str, dict[str, float]] = {z: {} for z in ids}
    mine: dict[str, str] = {}
    chains: dict[str, tuple[str, ...]] = {}
    blocked: dict[str, list[int]] = {}
    routes, by_id, driving = {}, {}, []
    boxes = site.inflated_obstacles
    link = site.link_m
    for r in robots:
        rid, at_goal = r.id, r.at_goal
        by_id[rid] = r
        if not at_goal:
            driving.append(rid)
        x, y = r.pose.x, r.pose.y
        route = routes[rid] = route_of(r)
        k_in = site.zone_at(x, y)
        spans = []
        touched = () if at_goal else ZONES.route(site.zone_rects, route[0], r.waypoints)
        for k, z in enumerate(zones):
            d = distance_to_rect(x, y, z.rect)
            dist[z.id][rid] = d
            if k == k_in:
                inside_of[z.id].append(rid)
            span = span_along(route, z.rect) if k in touched else None
            if span is not None:
                on_route[z.id].append(rid)
                spans.append((span[0], k, span[1]))
        spans.sort()
        if k_in >= 0:
            own = k_in
            ahead = [s for s in spans if s[1] != k_in]
            last_exit = next((s[2] for s in spans if s[1] == k_in), 0.0)
        elif spans:
            own = spans[0][1]
            ahead, last_exit = spans[1:], spans[0][2]
        else:
            own = min(range(len(zones)), key=lambda k: (dist[ids[k]][rid], k))
            ahead, last_exit = [], 0.0
        chain = []
        for enter, k, leave in ahead:
            if enter - last_exit >= link:
                break
            chain.append(ids[k])
            last_exit = leave
        mine[rid] = ids[own]
        chains[rid] = tuple(chain)
        z = zones[own]
        if k_in < 0 and spans and dist[z.id][rid] <= z.approach_m:
            approaching[z.id].append(rid)
        blocked[rid] = [] if at_goal or not boxes else BOXES.route(boxes, route[0], r.waypoints)
    parked: dict[str, list[str]] = {}
    if relations and len(robots) > 1:
        reach = site.d_min_m + PARKING_MARGIN_M
        rects = {z.id: z.rect for z in zones}
        for zid, queue in approaching.items():
            for rid in queue:
                goal = by_id[rid].goal
                way = _in_way(rid, goal, rects[zid], on_route[zid], driving, routes, reach)
                if way:
                    parked[rid] = way
        parked = {rid: parked[rid] for rid in by_id if rid in parked}  # in the robots' order
    states = {
        z.id: ZoneState.build(
            {
                "id": z.id,
                "occupied": bool(inside_of[z.id]),
                "inside": inside_of[z.id],
                "approaching": approaching[z.id],
                "on_route": on_route[z.id],
                "distance_m": dist[z.id],
                "capacity": z.capacity,
            }
        )
        for z in zones
    }
    return SituationState.build(
        {
            "t_s": t_s,
            "robots": by_id,
            "zone": states[ids[0]],
            "obstacles": ObstacleState.build({"on_route": blocked, "parked_in_way": parked}),
            "conflicts": None,
            "liveness": liveness,
            "zones": states,
            "robot_zone": {rid: states[mine[rid]] for rid in by_id},
            "chains": chains,
        }
    )
