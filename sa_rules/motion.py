"""The pure unicycle model shared by the simulator and by projection (the paper's eqs. 5–7)."""

from __future__ import annotations

import math
from typing import NamedTuple


class Pose(NamedTuple):
    x: float
    y: float
    theta: float


class Command(NamedTuple):
    """A velocity command: linear ``v`` (m/s) and angular ``omega`` (rad/s)."""

    v: float
    omega: float


STOP = Command(0.0, 0.0)


def step(pose: Pose, cmd: Command, dt: float) -> Pose:
    """One explicit-Euler unicycle step: x += v cos θ Δt, y += v sin θ Δt, θ += ω Δt."""
    x, y, th = pose
    return Pose(x + cmd.v * math.cos(th) * dt, y + cmd.v * math.sin(th) * dt, th + cmd.omega * dt)


def rollout(pose: Pose, cmd: Command, dt: float, n: int) -> list[Pose]:
    """``n`` future poses under a constant command, by repeated :func:`step` (pose 0 excluded)."""
    out = []
    for _ in range(n):
        pose = step(pose, cmd, dt)
        out.append(pose)
    return out
