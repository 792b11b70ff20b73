"""The paper's waypoint tracker (eqs. 9–12) and the path bookkeeping around it."""

from __future__ import annotations

import math

from sa_rules.geometry import clip, wrap_angle
from sa_rules.motion import Command, Pose, new_tuple
from sim.scenario import Controller


def track(pose: Pose, target: tuple[float, float], gains: Controller) -> Command:
    """v = clip(k_v e_d, 0, v_max), ω = clip(k_ω e_θ, ±ω_max), slowed while |e_θ| is large."""
    dx, dy = target[0] - pose.x, target[1] - pose.y
    e_d = math.hypot(dx, dy)
    e_theta = wrap_angle(math.atan2(dy, dx) - pose.theta)
    v = clip(gains.k_v * e_d, 0.0, gains.v_max_mps)
    if abs(e_theta) > gains.heading_slowdown_rad:
        v *= gains.slowdown_factor
    w_max = gains.omega_max_radps
    w = clip(gains.k_omega * e_theta, -w_max, w_max)
    return new_tuple(Command, (v, w))


def advance(pose: Pose, path: list[tuple[float, float]], index: int, gains: Controller) -> int:
    """The active waypoint index after skipping every reached intermediate waypoint."""
    while (
        index < len(path) - 1
        and math.hypot(pose.x - path[index][0], pose.y - path[index][1])
        <= gains.waypoint_tolerance_m
    ):
        index += 1
    return index
