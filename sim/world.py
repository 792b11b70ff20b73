"""The kinematic world: robot bodies, their task state, and unicycle integration."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sa_rules.common import Action, ArmState
from sa_rules.geometry import wrap_angle
from sa_rules.motion import STOP, Command, Pose, step
from sa_rules.state import RobotObservation
from sim.controller import advance, track
from sim.scenario import Controller, RobotSpec, Scenario

# Enum members looked up once (a class attribute lookup on an Enum is slow in the hot path).
_WAIT, _YIELD, _RECOVER, _ARM_WAITING = Action.WAIT, Action.YIELD, Action.RECOVER, ArmState.WAITING


@dataclass
class Body:
    """One robot as the simulator sees it: pose, executed command and task progress."""

    spec: RobotSpec
    index: int
    pose: Pose
    gains: Controller
    command: Command = STOP
    path: list[tuple[float, float]] = field(default_factory=list)
    wp: int = 0
    on_recovery: bool = False
    action: Action = Action.PROCEED
    arrived_s: float | None = None

    def __post_init__(self) -> None:
        self.id: str = self.spec.id

    @property
    def at_goal(self) -> bool:
        return self.arrived_s is not None

    @property
    def arm(self) -> ArmState:
        """The arm signals a coordinated wait; otherwise it shows the task posture."""
        return _ARM_WAITING if self.action is _WAIT else self.spec.arm

    def observe(self) -> RobotObservation:
        return RobotObservation.build(
            {
                "id": self.spec.id,
                "index": self.index,
                "pose": self.pose,
                "velocity": self.command,
                "load": self.spec.load,
                "arm": self.arm,
                "urgency": self.spec.urgency,
                "goal": self.spec.goal,
                "waypoints": self.path[self.wp :],
                "on_recovery": self.on_recovery,
                "has_recovery": self.spec.recovery is not None,
                "at_goal": self.at_goal,
                "action": self.action,
            }
        )

    def remaining_m(self) -> float:
        """Length of the route still to drive: to the active waypoint, then along the path."""
        x, y = self.pose.x, self.pose.y
        total = 0.0
        for px, py in self.path[self.wp :]:
            total += math.hypot(px - x, py - y)
            x, y = px, py
        return total

    def nominal(self) -> Command:
        """The command that proceeding along the active path would request."""
        if self.at_goal:
            return STOP
        return track(self.pose, self.path[self.wp], self.gains)

    def command_for(self, action: Action, nominal: Command | None = None) -> Command:
        """Turn a decision into a requested command (``nominal``: this tick's :meth:`nominal`,
        when the caller has it already)."""
        if self.at_goal:
            return STOP
        if action is _YIELD:
            return STOP
        if action is _WAIT:
            target = self.spec.waiting_point
            if (
                target is None
                or math.dist((self.pose.x, self.pose.y), target) <= self.gains.waypoint_tolerance_m
            ):
                return STOP
            return track(self.pose, target, self.gains)
        if action is _RECOVER and not self.on_recovery and self.spec.recovery is not None:
            self.path, self.wp, self.on_recovery = self.spec.recovery, 0, True
            return self.nominal()  # the new path's
        return self.nominal() if nominal is None else nominal


class World:
    """All bodies of a trial, created from a scenario and a per-trial random generator."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        spec = scenario.spec
        self.scenario = scenario
        self.dt = spec.dt_s
        p = spec.perturbation
        self.bodies: list[Body] = []
        for i, r in enumerate(spec.robots):
            dx, dy, dth = rng.uniform(-1.0, 1.0, size=3)
            pose = Pose(
                r.start.x_m + float(dx) * p.position_m,
                r.start.y_m + float(dy) * p.position_m,
                wrap_angle(math.radians(r.start.heading_deg) + float(dth) * p.heading_rad),
            )
            path = r.default_path
            wp = advance(pose, path, 0, spec.controller)
            self.bodies.append(Body(r, i + 1, pose, spec.controller, path=path, wp=wp))

    @property
    def arrived(self) -> bool:
        """Every robot is at its goal."""
        return all(b.at_goal for b in self.bodies)

    def step(self, commands: dict[str, Command], actions: dict[str, Action], t_next: float) -> None:
        goal_tol = self.scenario.spec.controller.goal_tolerance_m
        for b in self.bodies:
            cmd = commands[b.id]
            x, y, th = step(b.pose, cmd, self.dt)
            b.pose = Pose(x, y, wrap_angle(th))
            b.command = cmd
            b.action = actions[b.id]
            b.wp = advance(b.pose, b.path, b.wp, b.gains)
            if (
                b.arrived_s is None
                and b.wp == len(b.path) - 1
                and math.hypot(x - b.spec.goal[0], y - b.spec.goal[1]) <= goal_tol
            ):
                b.arrived_s = t_next
                b.command = STOP
