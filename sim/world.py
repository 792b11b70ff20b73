"""The kinematic world: robot bodies, their task state, and unicycle integration."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from sa_rules.common import Action, ArmState
from sa_rules.geometry import clip, distance_to_polyline, inside, wrap_angle
from sa_rules.motion import STOP, Command, Pose, new_tuple, step
from sa_rules.planning import Plan, blocking, plan_detour
from sa_rules.state import RobotObservation, Site
from sim.controller import advance, track
from sim.scenario import Controller, RobotSpec, Scenario

# Enum members looked up once (a class attribute lookup on an Enum is slow in the hot path).
_WAIT, _YIELD, _RECOVER, _BACK_OFF = Action.WAIT, Action.YIELD, Action.RECOVER, Action.BACK_OFF
_ARM_WAITING = ArmState.WAITING
_BACK_OFF_TURNS = (0.0, math.pi / 6, -math.pi / 6, math.pi / 3, -math.pi / 3)
_BACK_OFF_ALIGNED = math.pi / 6
"""A backing-off robot drives when its heading is within this of the way it backs off."""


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
    site: Site | None = None
    """The map a detour is planned on when no recovery path is drawn (None: never planned)."""
    detour: Plan | None = None
    """The plan for the current blockage of the default route, or the one being followed."""
    hold: tuple[float, float] | None = None
    """Where the robot last backed off to: it waits there instead of at its waiting point,
    until it enters the zone."""
    away: tuple[tuple[float, float], ...] = ()
    """What it backs off from, as it last decided to: of each robot it holds up, the point of
    that robot's route nearest to it."""
    waits: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Where it waits for each zone (by id): the scenario's ``waiting``."""
    zone_id: str = "zone"
    """The zone it waits for: its zone this tick (perception's, set by the tick)."""
    back_turn: float | None = 0.0
    """How far from the way straight away it last backed off (see :meth:`_backing_off`; None:
    it found no free way and stood)."""

    def __post_init__(self) -> None:
        self.id: str = self.spec.id
        # the task's constants, read each tick (a model's attribute costs a lookup)
        self._load, self._urgency, self._goal = self.spec.load, self.spec.urgency, self.spec.goal
        self._drawn_recovery = bool(self.spec.recovery_path)
        self._blockage: tuple | None = None
        self._may_plan = bool(self.site and self.site.obstacles) and self.spec.recovery is None
        if self.site is not None:  # the zone it waits for, until the tick says (one: that one)
            self.zone_id = self.site.shared_zones[0].id
        if not self.waits and self.spec.waiting_point is not None:  # (a body made by hand)
            self.waits = {self.zone_id: self.spec.waiting_point}

    @property
    def at_goal(self) -> bool:
        return self.arrived_s is not None

    @property
    def arm(self) -> ArmState:
        """The arm signals a coordinated wait; otherwise it shows the task posture."""
        return _ARM_WAITING if self.action is _WAIT else self.spec.arm

    def observe(self) -> RobotObservation:
        return RobotObservation.build(self._observed())

    def _observed(self) -> dict:
        """The observation's values (a shift's body adds its task)."""
        return {
            "id": self.id,
            "index": self.index,
            "pose": self.pose,
            "velocity": self.command,
            "load": self._load,
            "arm": self.arm,
            "urgency": self._urgency,
            "goal": self._goal,
            "waypoints": self.path[self.wp :],
            "on_recovery": self.on_recovery,
            "has_recovery": self.has_recovery(),
            "at_goal": self.arrived_s is not None,  # at_goal, inlined (each tick)
            "action": self.action,
        }

    def has_recovery(self) -> bool:
        """A recovery path is drawn, or one is planned around what blocks the default route."""
        if self._drawn_recovery or self.on_recovery:  # drawn: spec.recovery, not built here
            return True
        if not self._may_plan:  # the hot path: no obstacle to plan around
            return False
        plan = self.plan()
        return plan is not None and plan.ok

    def plan(self) -> Plan | None:
        """The detour for the current blockage of the default route: planned once, from where
        the robot first finds its route blocked (a blockage: which boxes block the route from
        which waypoint on), and kept while it lasts. None while the route is clear, with a drawn
        recovery path, or without a site."""
        site = self.site
        if not self._may_plan or self.at_goal:
            return None
        if self.on_recovery:
            return self.detour
        assert site is not None
        route = [(self.pose.x, self.pose.y), *self.path[self.wp :]]
        boxes = blocking(site, route)
        if not boxes:
            self.detour = self._blockage = None
        elif self._blockage != (self.wp, boxes):
            self.detour, self._blockage = (
                plan_detour(site, route, self.gains.tracking_margin_m),
                (self.wp, boxes),
            )
        return self.detour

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
        if self.arrived_s is not None:  # at_goal
            return STOP
        return track(self.pose, self.path[self.wp], self.gains)

    def command_for(
        self,
        action: Action,
        nominal: Command | None = None,
        away: tuple[tuple[float, float], ...] = (),
        clear_of: Iterable[list[tuple[float, float]]] = (),
        free: Callable[[Pose, Command], bool] | None = None,
    ) -> Command:
        """Turn a decision into a requested command (``nominal``: this tick's :meth:`nominal`,
        when the caller has it already; ``away``: the points a back-off drives away from (see
        :attr:`away`); ``clear_of``: the remaining routes of the robots a waiting one waits
        for, which it stops short of: empty, or an iterable read only if it has to; ``free``:
        whether a move from a pose is clear of the other robots, which a back-off looks for a
        way by)."""
        if action is _YIELD or self.arrived_s is not None:  # at_goal
            return STOP
        if action is _WAIT:
            return self._waiting(clear_of)
        if action is _BACK_OFF:
            self.away = away
            return self._backing_off(free or _anywhere)
        if action is _RECOVER and not self.on_recovery:
            path = self.spec.recovery or self._planned_path()
            if path is not None:
                self.path, self.wp, self.on_recovery = path, 0, True
                return self.nominal()  # the new path's
        return self.nominal() if nominal is None else nominal

    def note_position(self) -> None:
        """After a move: a robot that backed off waits where it got to; one in the zone no
        longer needs to."""
        if self.action is _BACK_OFF:
            self.hold = (self.pose.x, self.pose.y)
        elif self.hold is not None and self.site is not None and self._in_zone(self.pose):
            self.hold = None

    def intent(self, nominal: Command) -> Command:
        """The command the robot's last decision implies, as the others' projection sees it:
        a yielding robot stands, a waiting one drives to (or stands at) where it waits, one
        proceeding follows its path (``nominal``), and one backing off goes on backing off."""
        a = self.action
        if a is _YIELD or self.arrived_s is not None:  # at_goal
            return STOP
        if a is _WAIT:
            return self._waiting()
        if a is _BACK_OFF:
            return self._backing_off()
        return nominal

    def _waiting(self, clear_of: Iterable[list[tuple[float, float]]] = ()) -> Command:
        """To the waiting point and stop there — short of it, if the point lies within d_min of
        the route of a robot it waits for, where the next step would come that close; after a
        back-off, stay where it ended."""
        cmd = self._toward_waiting()
        site = self.site
        target = self.hold or self.waits.get(self.zone_id)
        if clear_of and site is not None and cmd.v > 0.0 and target is not None:
            d_min = site.d_min_m
            x, y, _ = step(self.pose, cmd, site.dt_s)
            for route in clear_of:  # only a waiting point in their way is given up
                if distance_to_polyline(*target, route) >= d_min:
                    continue
                d = distance_to_polyline(x, y, route)
                if d < d_min and d < distance_to_polyline(self.pose.x, self.pose.y, route):
                    return STOP
        return cmd

    def _toward_waiting(self) -> Command:
        here = (self.pose.x, self.pose.y)
        if self.hold is not None:
            hx, hy = self.hold
            ahead = (hx - here[0]) * math.cos(self.pose.theta) + (hy - here[1]) * math.sin(
                self.pose.theta
            )
            if ahead <= 0.0 or math.dist(here, self.hold) <= self.gains.waypoint_tolerance_m:
                return STOP
            return self._outside_zone(track(self.pose, self.hold, self.gains))
        target = self.waits.get(self.zone_id)
        if target is None or math.dist(here, target) <= self.gains.waypoint_tolerance_m:
            return STOP
        return self._outside_zone(track(self.pose, target, self.gains))

    def _outside_zone(self, cmd: Command) -> Command:
        """``cmd``, or a stop if its next step would take the robot from outside into the zone
        (a robot waiting or backing off stays out of it)."""
        site = self.site
        if site is None or cmd.v <= 0.0 or self._in_zone(self.pose):
            return cmd
        x, y, _ = step(self.pose, cmd, site.dt_s)
        return STOP if self._in_zone(Pose(x, y, 0.0)) else cmd

    def _in_zone(self, pose: Pose) -> bool:
        """Inside the shared zone (of several: any)."""
        assert self.site is not None
        return self.site.zone_at(pose.x, pose.y) >= 0

    def _backing_off(self, free: Callable[[Pose, Command], bool] | None = None) -> Command:
        """Back or ahead at full speed, whichever leads away from ``self.away`` (the points of
        the held robots' routes nearest to this one; straight back when there is no one to
        leave), turning toward that way first if it lies more than 30° to the side; never from
        outside into the shared zone, never through a wall. When the way straight away is not
        free (``free``: the caller's check against the other robots), the first free one of the
        ways 30° and 60° to either side of it; none free: stop. Without ``free`` (the others'
        projection of this robot), what it did last: the way it took, or standing."""
        x, y, th = self.pose
        ux = uy = 0.0  # the way away: the mean of the unit vectors from each point to leave
        for ax, ay in self.away:
            d = math.hypot(x - ax, y - ay) or 1.0
            ux, uy = ux + (x - ax) / d, uy + (y - ay) / d
        away = math.atan2(uy, ux) if ux or uy else th + math.pi
        if free is None:
            turn = self.back_turn
            return STOP if turn is None else self._back_along(away + turn) or STOP
        self.back_turn = None
        for turn in _BACK_OFF_TURNS if self.away else (0.0,):
            cmd = self._back_along(away + turn, free)
            if cmd is not None:
                self.back_turn = turn
                return cmd
        return STOP

    def _back_along(
        self, way: float, free: Callable[[Pose, Command], bool] | None = None
    ) -> Command | None:
        """The command that backs off along heading ``way`` (driving ahead or in reverse,
        whichever needs the smaller turn), or None if a straight move that way would leave the
        free space, enter the zone from outside, or fail ``free``."""
        x, y, th = self.pose
        err = wrap_angle(way - th)
        v = self.gains.v_max_mps
        if abs(err) > math.pi / 2:  # reverse: the robot's back points that way
            err, v = wrap_angle(err + math.pi), -v
        probe, move = Pose(x, y, th + err), Command(v, 0.0)
        if not self._stays_out(probe, move) or (free is not None and not free(probe, move)):
            return None
        w_max = self.gains.omega_max_radps
        turn = Command(0.0, clip(self.gains.k_omega * err, -w_max, w_max))
        if abs(err) > _BACK_OFF_ALIGNED:
            return turn
        cmd = Command(v, turn.omega)  # steering onto that way as it goes
        return cmd if self._stays_out(self.pose, cmd) else turn

    def _stays_out(self, pose: Pose, cmd: Command) -> bool:
        """The next step of ``cmd`` from ``pose`` stays inside the walls and does not take the
        robot from outside into the shared zone."""
        site = self.site
        if site is None:
            return True
        nx, ny, _ = step(pose, cmd, site.dt_s)
        if site.free_space is not None and not inside(nx, ny, site.free_space):
            return False
        k = site.zone_at(nx, ny)  # (of several zones: no step into another than its own)
        return k < 0 or k == site.zone_at(pose.x, pose.y)

    def _planned_path(self) -> list[tuple[float, float]] | None:
        """The planned detour's waypoints, planned again from here if the robot has moved
        since the plan was made (the way from here to its first corner was never checked)."""
        plan = self.plan()
        if plan is None or not plan.ok:
            return None
        here = (self.pose.x, self.pose.y)
        if math.dist(here, plan.origin) > self.gains.waypoint_tolerance_m:
            assert self.site is not None and plan.path is not None
            plan = self.detour = plan_detour(
                self.site, [here, *self.path[self.wp :]], self.gains.tracking_margin_m
            )
        return list(plan.path) if plan.path is not None else None


def _anywhere(pose: Pose, cmd: Command) -> bool:
    return True


def start_poses(scenario: Scenario, rng: np.random.Generator) -> list[Pose]:
    """Every robot's start pose, perturbed by the trial's generator (three draws per robot,
    in scenario order)."""
    p = scenario.spec.perturbation
    poses = []
    for r in scenario.spec.robots:
        dx, dy, dth = rng.uniform(-1.0, 1.0, size=3)
        poses.append(
            Pose(
                r.start.x_m + float(dx) * p.position_m,
                r.start.y_m + float(dy) * p.position_m,
                wrap_angle(math.radians(r.start.heading_deg) + float(dth) * p.heading_rad),
            )
        )
    return poses


class World:
    """All bodies of a trial, created from a scenario and a per-trial random generator."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        spec = scenario.spec
        self.scenario = scenario
        self.dt = spec.dt_s
        self.bodies: list[Body] = []
        for i, (r, pose) in enumerate(zip(spec.robots, start_poses(scenario, rng), strict=True)):
            path = r.default_path
            wp = advance(pose, path, 0, spec.controller)
            self.bodies.append(
                Body(
                    r, i + 1, pose, spec.controller, path=path, wp=wp, site=scenario.site,
                    waits=scenario.waiting[r.id],
                )
            )  # fmt: skip

    @property
    def arrived(self) -> bool:
        """Every robot is at its goal."""
        return all(b.arrived_s is not None for b in self.bodies)  # at_goal, inlined

    def step(self, commands: dict[str, Command], actions: dict[str, Action], t_next: float) -> None:
        goal_tol = self.scenario.spec.controller.goal_tolerance_m
        for b in self.bodies:
            cmd = commands[b.id]
            x, y, th = step(b.pose, cmd, self.dt)
            b.pose = new_tuple(Pose, (x, y, wrap_angle(th)))
            b.command = cmd
            b.action = actions[b.id]
            if b.action is _BACK_OFF or b.hold is not None:  # the only ones with any to note
                b.note_position()
            b.wp = advance(b.pose, b.path, b.wp, b.gains)
            if (
                b.arrived_s is None
                and b.wp == len(b.path) - 1
                and math.hypot(x - b._goal[0], y - b._goal[1]) <= goal_tol
            ):
                b.arrived_s = t_next
                b.command = STOP


def start_detours(scenario: Scenario) -> dict[str, Plan]:
    """What each robot would plan from its start (no perturbation), for the robots whose
    default route is blocked there and that have no drawn recovery path."""
    out = {}
    for i, r in enumerate(scenario.spec.robots):
        pose = Pose(r.start.x_m, r.start.y_m, math.radians(r.start.heading_deg))
        body = Body(
            r, i + 1, pose, scenario.spec.controller, path=r.default_path, site=scenario.site
        )
        body.wp = advance(pose, body.path, 0, body.gains)
        plan = body.plan()
        if plan is not None:
            out[r.id] = plan
    return out
