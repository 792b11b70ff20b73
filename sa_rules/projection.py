"""Projection: roll each robot's requested motion forward and look for conflicts.

The prediction is the paper's unicycle (eqs. 5–7) applied step by step over the horizon with
the same :func:`sa_rules.motion.step` the simulator integrates with. A robot–robot conflict is
a predicted distance below d_min that is also closer than now (closing motion only, so robots
already too close but separating are not flagged).
"""

from __future__ import annotations

import math

from sa_rules.geometry import inside, signed_distance
from sa_rules.motion import Command, rollout
from sa_rules.state import ConflictState, RobotProjection, SituationState, Site


def project(state: SituationState, requested: dict[str, Command], site: Site) -> SituationState:
    """Return ``state`` with C filled in from the robots' requested commands."""
    n, dt, d_min, zone = site.horizon_steps, site.dt_s, site.d_min_m, site.zone
    boxes = site.inflated_obstacles
    robots = state.robots
    paths = {rid: rollout(r.pose, requested[rid], dt, n) for rid, r in robots.items()}
    in_zone = {rid: [inside(p.x, p.y, zone) for p in path] for rid, path in paths.items()}
    out: dict[str, RobotProjection] = {}
    for rid, r in robots.items():
        mine = paths[rid]
        robot_conflict, zone_conflict, min_d = False, False, math.inf
        for oid, o in robots.items():
            if oid == rid:
                continue
            theirs = paths[oid]
            d0 = math.hypot(r.pose.x - o.pose.x, r.pose.y - o.pose.y)
            for a, b in zip(mine, theirs, strict=True):
                d = math.hypot(a.x - b.x, a.y - b.y)
                if d < min_d:
                    min_d = d
                if d < d_min and d < d0:
                    robot_conflict = True
            if any(p and q for p, q in zip(in_zone[rid], in_zone[oid], strict=True)):
                zone_conflict = True
        obstacle_conflict = False
        reach = abs(requested[rid].v) * n * dt
        for box in boxes:
            s0 = signed_distance(r.pose.x, r.pose.y, box)
            if s0 > reach:  # the box is farther than the horizon's travel
                continue
            if any((s := signed_distance(p.x, p.y, box)) < 0.0 and s < s0 for p in mine):
                obstacle_conflict = True
                break
        out[rid] = RobotProjection.build(
            robot_conflict=robot_conflict,
            min_distance_m=min_d,
            obstacle_conflict=obstacle_conflict,
            zone_conflict=zone_conflict,
            cost=float(robot_conflict + zone_conflict + obstacle_conflict),
        )
    return SituationState.build(
        t_s=state.t_s,
        robots=state.robots,
        zone=state.zone,
        obstacles=state.obstacles,
        conflicts=ConflictState.build(horizon_s=site.horizon_s, robots=out),
    )
