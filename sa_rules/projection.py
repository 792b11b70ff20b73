"""Projection: roll each robot's requested motion forward and look for conflicts.

The prediction is the paper's unicycle (eqs. 5–7) applied step by step over the horizon with
the same :func:`sa_rules.motion.step` the simulator integrates with, each robot's own motion
with the command it would request by proceeding, the others' with their intentions (the
command their last decision implies: a waiting or yielding robot stands). A robot–robot conflict is
a predicted distance below d_min that is also closer than now (closing motion only, so robots
already too close but separating are not flagged).
"""

from __future__ import annotations

import math
from itertools import repeat
from operator import and_

from sa_rules.geometry import enters_box, min_distance, signed_distance
from sa_rules.motion import STOP, Command, Pose, Track, rollout
from sa_rules.state import ConflictState, RobotProjection, Site, SituationState


def project(
    state: SituationState,
    requested: dict[str, Command],
    site: Site,
    intended: dict[str, Command] | None = None,
) -> SituationState:
    """Return ``state`` with C filled in.

    Each robot's own motion is its ``requested`` command (what proceeding would do); every
    other robot moves as it ``intended`` (the command its last decision implies: a robot that
    waits or yields where it stands stands still; default: its requested command too).
    """
    n, dt, d_min, zone = site.horizon_steps, site.dt_s, site.d_min_m, site.zone
    robots = state.robots
    ids = list(robots)
    intended = requested if intended is None else intended
    multi = state.zones is not None
    if state.zones is not None:  # of several zones: the nearest
        zone_d = {rid: min(z.distance_m[rid] for z in state.zones.values()) for rid in ids}
    else:
        zone_d = state.zone.distance_m
    # per robot: its track as requested and as intended (one track when the two commands are
    # the same), its reach as requested, whether it can reach the zone within the horizon
    # moving as requested / as intended, and whether it intends to stand
    moves: dict[str, tuple[Track, Track, float, bool, bool, bool]] = {}
    poses: dict[str, Pose] = {}
    for rid in ids:
        pose, cmd, intent = robots[rid].pose, requested[rid], intended[rid]
        poses[rid] = pose
        path = rollout(pose, cmd, dt, n)
        r = abs(cmd.v) * n * dt
        near = zone_d[rid] <= r
        if intent == cmd:
            moves[rid] = (path, path, r, near, near, intent == STOP)
        else:
            inear = zone_d[rid] <= abs(intent.v) * n * dt
            moves[rid] = (path, rollout(pose, intent, dt, n), r, near, inear, intent == STOP)
    # per track (by identity), when needed: which samples are in the zone
    in_zone: dict[int, list[bool]] = {}

    def samples_in_zone(track: Track) -> list[bool]:
        got = in_zone.get(id(track))
        if got is None:
            xmin, ymin, xmax, ymax = zone
            xs, ys = track.xs, track.ys
            if xs.count(xs[0]) == n and ys.count(ys[0]) == n:  # standing (or turning) in place
                x, y = xs[0], ys[0]
                got = [xmin <= x <= xmax and ymin <= y <= ymax] * n
            else:
                got = [
                    xmin <= x <= xmax and ymin <= y <= ymax  # geometry.inside, inlined
                    for x, y in zip(xs, ys, strict=True)
                ]
            in_zone[id(track)] = got
        return got

    labels: dict[int, list[int]] = {}

    def samples_zones(track: Track) -> list[int]:
        """Of several zones: which each sample is in (-1: none)."""
        got = labels.get(id(track))
        if got is None:
            got = labels[id(track)] = [
                site.zone_at(x, y) for x, y in zip(track.xs, track.ys, strict=True)
            ]
        return got

    def zone_clash(mover: Track, other: Track) -> bool:
        """One robot's track as requested and another's as intended are in the zone (of
        several: the same zone) at once."""
        if multi:
            mine_k = samples_zones(mover)
            return any(a >= 0 and a == b for a, b in zip(mine_k, samples_zones(other), strict=True))
        mine = samples_in_zone(mover)
        return True in mine and any(map(and_, mine, samples_in_zone(other)))

    conflicts_with: dict[str, list[str]] = {rid: [] for rid in ids}
    in_way: dict[str, list[str]] = {}  # only the robots some robot stands in the way of
    zone_conflict = dict.fromkeys(ids, False)
    min_d = dict.fromkeys(ids, math.inf)
    for a, i in enumerate(ids):
        ti, ui, ri, near_i, inear_i, stands_i = moves[i]
        pi = poses[i]
        for j in ids[a + 1 :]:
            tj, uj, rj, near_j, inear_j, stands_j = moves[j]
            pj = poses[j]
            d0 = math.hypot(pi.x - pj.x, pi.y - pj.y)
            both_as_intended = ti is ui and tj is uj
            # i moving as requested against j as intended, and the other way round
            d_i = min_distance(ti.xs, ti.ys, uj.xs, uj.ys)
            d_j = d_i if both_as_intended else min_distance(ui.xs, ui.ys, tj.xs, tj.ys)
            # some predicted distance below d_min and below the current one (closing only)
            closing_i = d_i < d_min and d_i < d0
            closing_j = d_j < d_min and d_j < d0
            if closing_i:
                conflicts_with[i].append(j)
            if closing_j:
                conflicts_with[j].append(i)
            # and against where the other stands now (the safety filter's other outcome; the
            # check above when the other intends to stand)
            if closing_i if stands_j else d0 - ri < d_min and _closes(ti, pj, d_min, d0):
                in_way.setdefault(i, []).append(j)
            if closing_j if stands_i else d0 - rj < d_min and _closes(tj, pi, d_min, d0):
                in_way.setdefault(j, []).append(i)
            if d_i < min_d[i]:
                min_d[i] = d_i
            if d_j < min_d[j]:
                min_d[j] = d_j
            # both must be able to reach the zone within the horizon; moving as intended, the
            # two checks are one (the same tracks, and_ commutes)
            clash_i = near_i and inear_j and zone_clash(ti, uj)
            clash_j = clash_i if both_as_intended else near_j and inear_i and zone_clash(tj, ui)
            if clash_i:
                zone_conflict[i] = True
            if clash_j:
                zone_conflict[j] = True
    out: dict[str, RobotProjection] = {}
    for rid in ids:
        pose = poses[rid]
        obstacle_conflict = False
        path, _, reach = moves[rid][:3]
        for box in site.inflated_obstacles:
            s0 = signed_distance(pose.x, pose.y, box)
            if s0 > reach:  # the box is farther than the horizon's travel
                continue
            obstacle_conflict = enters_box(path, box, s0) is not None
            if obstacle_conflict:
                break
        mine, way = conflicts_with[rid], in_way.get(rid)
        robot_conflict = bool(mine)
        if way:
            mine = sorted(set(mine + way), key=ids.index)
        out[rid] = RobotProjection.build(
            {
                "robot_conflict": robot_conflict,
                "conflicts_with": mine,
                "standing_conflict": bool(way),
                "min_distance_m": min_d[rid],
                "obstacle_conflict": obstacle_conflict,
                "zone_conflict": zone_conflict[rid],
                "cost": float(robot_conflict + zone_conflict[rid] + obstacle_conflict),
            }
        )
    values = dict(state.__dict__)
    values["conflicts"] = ConflictState.build({"horizon_s": site.horizon_s, "robots": out})
    return SituationState.build(values)


def _closes(track: Track, other: Pose, d_min: float, d0: float) -> bool:
    """``track`` comes within ``d_min`` of a robot standing at ``other``, closer than now."""
    d = min_distance(track.xs, track.ys, repeat(other.x), repeat(other.y))
    return d < d_min and d < d0
