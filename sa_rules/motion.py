"""The pure unicycle model shared by the simulator and by projection (the paper's eqs. 5–7)."""

from __future__ import annotations

import math
from functools import lru_cache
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

new_tuple = tuple.__new__
"""``new_tuple(Cls, (a, b, ...))`` is ``Cls(a, b, ...)`` for a named tuple ``Cls``, every field
given, without the Python-level ``__new__`` a class call runs (a frame per call): for the
named tuples the hot path makes several of per robot and tick."""


def step(pose: Pose, cmd: Command, dt: float) -> Pose:
    """One explicit-Euler unicycle step: x += v cos θ Δt, y += v sin θ Δt, θ += ω Δt."""
    x, y, th = pose
    v, w = cmd
    return new_tuple(Pose, (x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, th + w * dt))


class Track(NamedTuple):
    """Where a constant command takes a robot: sample k is the pose after k + 1 steps."""

    xs: tuple[float, ...]
    ys: tuple[float, ...]
    thetas: tuple[float, ...]

    @property
    def poses(self) -> tuple[Pose, ...]:
        return tuple(Pose(*p) for p in zip(self.xs, self.ys, self.thetas, strict=True))


@lru_cache(maxsize=512)
def rollout(pose: Pose, cmd: Command, dt: float, n: int) -> Track:
    """``n`` future poses under a constant command: :func:`step` applied ``n`` times.

    Projection and the safety filter ask for the same rollouts within a tick (a robot's
    requested command is usually its nominal one), so results are cached; they are tuples and
    cannot be changed by a caller.
    """
    x, y, th = pose
    v, w = cmd
    if v == 0.0 and w == 0.0:
        return new_tuple(Track, ((float(x),) * n, (float(y),) * n, (float(th),) * n))
    # step() inlined, with the very same arithmetic (a test checks bit-equality).
    cos, sin = math.cos, math.sin
    xs, ys, ths = [0.0] * n, [0.0] * n, [0.0] * n
    w_dt = w * dt
    for k in range(n):
        x, y, th = x + v * cos(th) * dt, y + v * sin(th) * dt, th + w_dt
        xs[k], ys[k], ths[k] = x, y, th
    return new_tuple(Track, (tuple(xs), tuple(ys), tuple(ths)))
