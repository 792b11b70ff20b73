"""sa-rules as a controller for robots it does not simulate: observations in, commands out.

A :class:`Link` keeps what the robots' logs and odometry do not carry — each robot's progress
along its route, whether it switched to the recovery path, whether it has arrived, the latched
rules, last tick's decision — and runs perception → projection → rules → safety filter on the
poses it is given. It decides exactly what a simulated trial decides when it is fed the
simulated poses (the replay tests check all nine paper cells), and every command it returns has
passed the safety filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sa_rules.common import Action, ArmState
from sa_rules.geometry import wrap_angle
from sa_rules.liveness import Coordinator, remaining_routes
from sa_rules.motion import STOP, Command, Pose, step
from sa_rules.rules import Decision, RuleSet
from sa_rules.state import RobotObservation
from sim.controller import advance
from sim.scenario import Scenario
from sim.trial import Tick, control
from sim.world import Body


@dataclass(frozen=True)
class Observation:
    """What a robot reports: its pose in the site's map frame and, when known, the rest."""

    pose: Pose
    """(x_m, y_m, heading_rad) in the site's map frame."""
    velocity: Command = STOP
    """The command it executed last (odometry's twist)."""
    load: int | None = None
    """None: the site file's load for this robot."""
    arm: ArmState | None = None
    """None: the site file's arm state (``waiting`` while the link holds the robot back)."""


@dataclass(frozen=True)
class Step:
    """One control step: the command and decision of every robot, and what led to them."""

    commands: dict[str, Command]
    """What to send to each robot: always a command the safety filter passed."""
    decisions: dict[str, Decision]
    tick: Tick
    """Everything the step computed (``sim.explain.tick_entries`` renders it)."""


class Link:
    """Decide for the robots of ``scenario`` (its site, routes and task facts) under ``rules``.

    ``explain``: evaluate every rule every step (what the explain views show); else only the
    deciding one (faster, same decisions).
    """

    def __init__(self, scenario: Scenario, rules: RuleSet, *, explain: bool = False) -> None:
        self.scenario, self.rules, self.explain = scenario, rules, explain
        spec = scenario.spec
        self.ids = [r.id for r in spec.robots]
        self.bodies = {
            r.id: Body(
                r, i + 1, Pose(r.start.x_m, r.start.y_m, 0.0), spec.controller,
                path=r.default_path, site=scenario.site,
            )
            for i, r in enumerate(spec.robots)
        }  # fmt: skip
        self.coordinator = Coordinator(rules, scenario.site, self.ids, spec.deadlock_s)
        self.ticks = 0

    def step(self, observations: dict[str, Observation], t_s: float | None = None) -> Step:
        """Take every robot's latest observation; return each one's safe command and decision.

        ``t_s``: the time of the observations (default: ticks so far × Δt).
        """
        missing = [rid for rid in self.ids if rid not in observations]
        if missing:
            raise ValueError(f"no observation of {', '.join(missing)}")
        spec = self.scenario.spec
        dt = spec.dt_s
        t = self.ticks * dt if t_s is None else t_s
        bodies = [self.bodies[rid] for rid in self.ids]
        observed = []
        for b in bodies:
            o = observations[b.id]
            x, y, th = o.pose
            # Headings inside [-π, π) as given (bit for bit, as the simulator's), others wrapped.
            b.pose = o.pose if -math.pi <= th < math.pi else Pose(x, y, wrap_angle(th))
            b.command = Command(*o.velocity)
            b.note_position()
            b.wp = advance(b.pose, b.path, b.wp, b.gains)
            # As the simulator does: arrival is judged on every pose after the first.
            if (
                self.ticks
                and b.arrived_s is None
                and b.wp == len(b.path) - 1
                and math.dist((b.pose.x, b.pose.y), b.spec.goal) <= spec.controller.goal_tolerance_m
            ):
                b.arrived_s = t
            if b.at_goal:
                b.command = STOP
            obs = b.observe()
            if o.load is not None or o.arm is not None:
                values = dict(obs.__dict__)
                if o.load is not None:
                    values["load"] = o.load
                if o.arm is not None:
                    values["arm"] = o.arm
                obs = RobotObservation.build(values)
            observed.append(obs)
        self.coordinator.progress(self.ticks, remaining_routes(observed))
        state, nominal, evals, requested, verdicts = control(
            self.coordinator, bodies, t, observed, explain=self.explain
        )
        poses = {}
        for b in bodies:
            b.action = evals[b.id].decision.action
            x, y, th = step(b.pose, verdicts[b.id].command, dt)
            poses[b.id] = Pose(x, y, wrap_angle(th))  # where the command takes it, predicted
        detours = {b.id: b.detour for b in bodies if b.detour is not None}
        live = self.coordinator.liveness_state()
        tick = Tick(
            self.ticks, state, nominal, evals, requested, verdicts, poses, detours,
            tuple(live.edges), tuple(live.deadlocks),
        )  # fmt: skip
        self.ticks += 1
        return Step(
            {rid: v.command for rid, v in verdicts.items()},
            {rid: e.decision for rid, e in evals.items()},
            tick,
        )

    @property
    def arrived(self) -> bool:
        return all(b.at_goal for b in self.bodies.values())


__all__ = ["Action", "Link", "Observation", "Step"]
