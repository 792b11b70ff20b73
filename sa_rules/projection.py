"""Projection: roll each robot's requested motion forward and look for conflicts.

The prediction is the paper's unicycle (eqs. 5–7) applied step by step over the horizon with
the same :func:`sa_rules.motion.step` the simulator integrates with. A robot–robot conflict is
a predicted distance below d_min that is also closer than now (closing motion only, so robots
already too close but separating are not flagged).
"""

from __future__ import annotations

import math
from operator import and_

from sa_rules.geometry import distances, enters_box, signed_distance
from sa_rules.motion import Command, rollout
from sa_rules.state import ConflictState, RobotProjection, Site, SituationState


def project(state: SituationState, requested: dict[str, Command], site: Site) -> SituationState:
    """Return ``state`` with C filled in from the robots' requested commands."""
    n, dt, d_min, zone = site.horizon_steps, site.dt_s, site.d_min_m, site.zone
    robots = state.robots
    ids = list(robots)
    paths = {rid: rollout(robots[rid].pose, requested[rid], dt, n) for rid in ids}
    reach = {rid: abs(requested[rid].v) * n * dt for rid in ids}
    zone_near = {rid: state.zone.distance_m[rid] <= reach[rid] for rid in ids}
    in_zone: dict[str, list[bool]] = {}  # per robot, when needed: which samples are in the zone

    def samples_in_zone(rid: str) -> list[bool]:
        if rid not in in_zone:
            xmin, ymin, xmax, ymax = zone
            in_zone[rid] = [
                xmin <= x <= xmax and ymin <= y <= ymax  # geometry.inside, inlined
                for x, y in zip(paths[rid].xs, paths[rid].ys, strict=True)
            ]
        return in_zone[rid]

    robot_conflict = dict.fromkeys(ids, False)
    zone_conflict = dict.fromkeys(ids, False)
    min_d = dict.fromkeys(ids, math.inf)
    for a, i in enumerate(ids):
        for j in ids[a + 1 :]:
            pi, pj = robots[i].pose, robots[j].pose
            d0 = math.hypot(pi.x - pj.x, pi.y - pj.y)
            ti, tj = paths[i], paths[j]
            d = min(distances(ti.xs, ti.ys, tj.xs, tj.ys))
            # some predicted distance below d_min and below the current one (closing only)
            if d < d_min and d < d0:
                robot_conflict[i] = robot_conflict[j] = True
            if d < min_d[i]:
                min_d[i] = d
            if d < min_d[j]:
                min_d[j] = d
            # both must be able to reach the zone within the horizon
            if (
                zone_near[i]
                and zone_near[j]
                and any(map(and_, samples_in_zone(i), samples_in_zone(j)))
            ):
                zone_conflict[i] = zone_conflict[j] = True
    out: dict[str, RobotProjection] = {}
    for rid in ids:
        pose = robots[rid].pose
        obstacle_conflict = False
        for box in site.inflated_obstacles:
            s0 = signed_distance(pose.x, pose.y, box)
            if s0 > reach[rid]:  # the box is farther than the horizon's travel
                continue
            obstacle_conflict = enters_box(paths[rid], box, s0) is not None
            if obstacle_conflict:
                break
        out[rid] = RobotProjection.build(
            {
                "robot_conflict": robot_conflict[rid],
                "min_distance_m": min_d[rid],
                "obstacle_conflict": obstacle_conflict,
                "zone_conflict": zone_conflict[rid],
                "cost": float(robot_conflict[rid] + zone_conflict[rid] + obstacle_conflict),
            }
        )
    return SituationState.build(
        {
            "t_s": state.t_s,
            "robots": robots,
            "zone": state.zone,
            "obstacles": state.obstacles,
            "conflicts": ConflictState.build({"horizon_s": site.horizon_s, "robots": out}),
        }
    )
