"""The safety filter: the last word on every command, for every method.

It knows nothing of rules: it reads poses, the other robots' requested commands and the site
map, and either accepts the requested command or replaces it with zero. Another robot's
command this tick will be either what it requested or zero (its own filter's only two
answers), so the check covers both. A command is unsafe when, over the horizon, for either
outcome of the other robot, it would bring the robot closer than d_min to it *and closer
than standing still would* (closing motion only, as Open-RMF counts conflicts, so two robots
already too close can still separate), or take it into an obstacle box inflated by the
footprint (or deeper into one it is already in), or carry the footprint through a workspace
wall within the next step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sa_rules.geometry import distance_to_rect, distances, enters_box, signed_distance
from sa_rules.motion import STOP, Command, Pose, new_tuple, rollout
from sa_rules.state import Site


class Verdict(NamedTuple):
    """The filter's answer for one robot and tick (a named tuple: several are made per tick)."""

    intervened: bool
    command: Command
    reason: str | None = None
    """'robot', 'obstacle' or 'wall' when intervened."""
    against: str | None = None
    """The other robot's id, or 'obstacle[i]'."""
    predicted_m: float | None = None
    """Predicted distance (robot) or signed clearance (obstacle) that violated the limit."""
    in_s: float | None = None
    """When, within the horizon, the violation was predicted."""

    def render(self) -> str:
        if not self.intervened:
            return "accepted"
        what = "distance" if self.reason == "robot" else "clearance"
        return (
            f"replaced by stop: {self.against} {what} {self.predicted_m:.2f} m in {self.in_s:.1f} s"
        )


def filter_command(
    pose: Pose,
    requested: Command,
    others: list[tuple[str, Pose, Command]],
    site: Site,
) -> Verdict:
    """Accept ``requested`` or replace it with a stop; see the module docstring.

    ``others`` holds each other robot's id, pose and requested command.
    """
    if requested.v == 0.0 and requested.omega == 0.0:
        return new_tuple(Verdict, (False, requested, None, None, None, None))
    n, dt, d_min = site.horizon_steps, site.dt_s, site.d_min_m
    mine = rollout(pose, requested, dt, n)
    reach = abs(requested.v) * n * dt
    for oid, opose, ocmd in others:
        gap = math.hypot(pose.x - opose.x, pose.y - opose.y)
        if gap - reach - abs(ocmd.v) * n * dt >= d_min:  # cannot come within d_min this horizon
            continue
        for outcome in (ocmd,) if ocmd == STOP else (ocmd, STOP):  # a stop has one outcome
            theirs = rollout(opose, outcome, dt, n)
            moving = distances(mine.xs, mine.ys, theirs.xs, theirs.ys)
            if min(moving) >= d_min:
                continue
            for k, d in enumerate(moving):
                if d >= d_min:
                    continue
                d_still = math.hypot(pose.x - theirs.xs[k], pose.y - theirs.ys[k])
                if d < d_still - 1e-12:  # closer than standing still would be
                    return new_tuple(Verdict, (True, STOP, "robot", oid, d, (k + 1) * dt))
    for i, box in enumerate(site.inflated_obstacles):
        s0 = signed_distance(pose.x, pose.y, box)
        if s0 > reach:  # the box is farther than the horizon's travel
            continue
        entry = enters_box(mine, box, s0, margin=1e-12)
        if entry is not None:
            s = signed_distance(mine.xs[entry], mine.ys[entry], box)
            return Verdict(True, STOP, "obstacle", f"obstacle[{i}]", s, (entry + 1) * dt)
    free = site.free_space
    if free is not None:  # walls are static and a kinematic robot stops at once: one step ahead
        out = distance_to_rect(mine.xs[0], mine.ys[0], free)
        if out > 0.0 and out > distance_to_rect(pose.x, pose.y, free) + 1e-12:
            return Verdict(True, STOP, "wall", "workspace wall", -out, dt)
    return new_tuple(Verdict, (False, requested, None, None, None, None))
