"""The faults a real shift has: breakdowns, a late and lossy view of the world, noisy poses.

A ``faults:`` section of a shift site, or a file of one (``sa-rules shift --faults FILE``):

* ``breakdowns``: robot ``rK`` breaks down at ``at_s`` for ``for_s`` seconds: its motors
  stop (whatever it was commanded, it stands where it is, in whatever zone it is in), and it
  is repaired after. The rules are not told: to them it is a robot that stands.
* ``latency_s``: the coordinator (perception, the rules, the safety filter) sees each robot's
  pose and command this much late (rounded to ticks); the commands it decides drive the true
  robots. ``dropout``: each robot's report of a tick is lost with this probability; the
  coordinator keeps the last it received, which grows older.
* ``pose_noise_m``: the poses it sees are off by a normal error of this deviation (each axis,
  each tick); ``heading_noise_rad`` likewise for the heading.

What the safety filter needs then is margin: it keeps d_min plus ``margin_per_s`` × the age of
the oldest report it reasons from (two robots closing at full speed for that long) plus
``noise_margin`` × ``pose_noise_m`` (both robots' errors, three deviations each). Defaults:
``margin_per_s`` = 2 v_max, ``noise_margin`` = 6.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, NonNegativeFloat, PositiveFloat

from sa_rules.motion import Command, Pose
from sa_rules.state import Site
from sa_rules.text import RobotId


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Breakdown(_Strict):
    robot: RobotId = Field(description="The robot that breaks down (r1, r2, ...).")
    at_s: NonNegativeFloat = Field(description="When, in seconds from the shift's start.")
    for_s: PositiveFloat = Field(description="For how long, in seconds.")


class Faults(_Strict):
    """A shift's faults (see the module's doc)."""

    name: str = Field("faults", description="A short name for the summary.")
    breakdowns: list[Breakdown] = []
    latency_s: NonNegativeFloat = Field(0.0, description="How late the coordinator sees.")
    dropout: float = Field(
        0.0, ge=0.0, lt=1.0, description="Probability a robot's report of a tick is lost."
    )
    pose_noise_m: NonNegativeFloat = Field(0.0, description="Deviation of the seen x and y.")
    heading_noise_rad: NonNegativeFloat = Field(0.0, description="Deviation of the seen heading.")
    margin_per_s: NonNegativeFloat | None = Field(
        None,
        description="The filter's extra margin per second of age of what it knows (default: "
        "2 v_max, two robots closing at full speed).",
    )
    noise_margin: NonNegativeFloat = Field(
        6.0, description="The filter's extra margin, in pose_noise_m (default: 3 deviations each)."
    )

    @property
    def key(self) -> str:
        """The name and a digest of the whole section: a campaign's log tells faults apart."""
        digest = hashlib.sha256(self.model_dump_json().encode()).hexdigest()[:8]
        return f"{self.name}-{digest}"

    @property
    def sees_late(self) -> bool:
        return bool(self.latency_s or self.dropout or self.pose_noise_m or self.heading_noise_rad)


class FaultsFile(_Strict):
    """A ``--faults`` file: one ``faults:`` section."""

    faults: Faults


@dataclass
class View:
    """What the coordinator knows of each robot: the reports that reached it (a tick's pose
    and command, sent at ``tick``), in flight for ``latency`` ticks, some lost."""

    faults: Faults
    latency: int
    rng: np.random.Generator
    seen: dict[str, tuple[int, Pose, Command]] = field(default_factory=dict)
    flight: deque = field(default_factory=deque)

    def update(self, tick: int, truth: list[tuple[str, Pose, Command]]) -> None:
        """The reports of ``tick`` are sent; those due arrive."""
        f = self.faults
        for rid, pose, cmd in truth:
            self.seen.setdefault(rid, (tick, pose, cmd))  # where the shift starts: known
            lost = f.dropout > 0.0 and tick > 0 and float(self.rng.random()) < f.dropout
            if not lost:
                self.flight.append((tick + self.latency, rid, tick, pose, cmd))
        while self.flight and self.flight[0][0] <= tick:
            _, rid, sent, pose, cmd = self.flight.popleft()
            self.seen[rid] = (sent, pose, cmd)

    def pose(self, rid: str) -> tuple[Pose, Command]:
        """The pose (with its noise) and command last received of ``rid``."""
        _, pose, cmd = self.seen[rid]
        f = self.faults
        if f.pose_noise_m or f.heading_noise_rad:
            dx, dy, dth = self.rng.normal(0.0, 1.0, size=3)
            pose = Pose(
                pose.x + float(dx) * f.pose_noise_m,
                pose.y + float(dy) * f.pose_noise_m,
                pose.theta + float(dth) * f.heading_noise_rad,
            )
        return pose, cmd

    def age(self, tick: int) -> int:
        """Ticks since the oldest report the coordinator holds was sent."""
        return max(tick - sent for sent, _, _ in self.seen.values())


def filter_site(site: Site, faults: Faults, age_s: float, v_max: float, cache: dict) -> Site:
    """The site the safety filter reasons on: d_min grown by the margin for ``age_s``."""
    per_s = 2.0 * v_max if faults.margin_per_s is None else faults.margin_per_s
    margin = per_s * age_s + faults.noise_margin * faults.pose_noise_m
    key = round(margin, 9)
    if key not in cache:
        cache[key] = dataclasses.replace(site, d_min_m=site.d_min_m + margin)
    return cache[key]


def broken(faults: Faults | None, rid: str, t_s: float) -> bool:
    """Whether ``rid`` stands broken down at ``t_s``."""
    if faults is None:
        return False
    return any(b.robot == rid and b.at_s <= t_s < b.at_s + b.for_s for b in faults.breakdowns)


def latency_ticks(faults: Faults, dt: float) -> int:
    return max(0, math.floor(faults.latency_s / dt + 0.5))
