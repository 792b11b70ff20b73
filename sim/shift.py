"""A shift: robots driving task after task between stations for hours, on the scalar engine.

The tick is the trial's (:func:`sim.trial.control`, then the world's step); around it a task
executive (:class:`Executive`) hands out tasks, turns each leg of a task into a route, and
runs each robot's arm:

* A robot with a task drives to its next station. There its arm works for the station's dwell:
  the arm state is ``sensing`` while it works (whatever the station's phase: the arm is out),
  and the robot already has its next leg — to the task's next station, or home — so whether
  the base holds is the rule set's decision, not the engine's. Work goes on only while the
  base stands still; a tick in which the base moves while the arm works is an *arm violation*
  and spoils the work: the robot drives back to the station and starts it again.
* After a ``pick`` the robot carries its load (load 1, arm ``loaded_transport``) until its
  ``place``; otherwise its arm is stowed (``safe_locomotion``).
* A station is held from the leg that goes to it until its robot, done there, is ``RELEASE_M``
  away: a task is handed out only when its first station is free, and a robot done at a
  station whose next one is held waits where it is until it is free.
* A robot with no task drives to its depot and rests there; it may be given a task on the way.

Metrics are streamed (:class:`ShiftMetrics`): counters and one fixed-size heat map, nothing per
tick, so a shift's memory is flat over hours.
"""

from __future__ import annotations

import copy
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sa_rules.common import Action, ArmState, StationKind, TaskPhase
from sa_rules.errors import SaRulesError
from sa_rules.geometry import Rect, inside, polyline_hits_rect, segment_hits_rect
from sa_rules.liveness import Coordinator
from sa_rules.motion import STOP, Command
from sa_rules.planning import plan_detour
from sa_rules.rules import RuleSet
from sa_rules.safety import Verdict
from sa_rules.state import Site, SituationState, TaskState
from sim.controller import advance
from sim.faults import Faults, View, broken, filter_site, latency_ticks
from sim.scenario import Scenario, _from_entry, _hold_before, obstacle_rects
from sim.stations import Station, Uniform, depot_id, ends, lane_graph
from sim.trial import Tick, control
from sim.world import Body, World, start_poses

Point = tuple[float, float]
_WAIT, _YIELD = Action.WAIT, Action.YIELD
_TIME_IN_PHASE = frozenset({"self.task.time_in_phase_s", "other.task.time_in_phase_s"})
RELEASE_M = 1.0
"""A station a robot is done with is free again once the robot is this far from it."""
HEAT_CELL_M = 0.25
"""The waiting heat map's cell size."""


def shift_rng(seed: int) -> np.random.Generator:
    """The shift's own generator (task arrivals, task draws, dwell times)."""
    return np.random.default_rng([seed, 2022])


# -- routes -------------------------------------------------------------------------------


class Router:
    """Routes between a site's stations and depots: on its lanes, or planned around its
    obstacles (straight where nothing is in the way); each with the waiting point before every
    zone it enters (as the scenario's, from the route alone)."""

    def __init__(self, scenario: Scenario) -> None:
        spec = scenario.spec
        self.site = scenario.site
        self.spec = spec
        self.points = ends(spec.stations, spec.depots)
        self.graph = None if spec.lanes is None else lane_graph(spec.lanes, self.points)
        self._boxes = [
            o.inflated(spec.footprint_radius_m) for o in obstacle_rects(spec, scenario.map)
        ]
        self._rects = [z.rect for _, z in spec.zone_list]
        self._routes: dict[tuple[str, str], tuple[list[Point], list[str]] | None] = {}
        self._waits: dict[tuple[Point, ...], dict[str, Point]] = {}
        self._through: (
            dict[str, list[tuple[list[Point], frozenset[tuple[Point, Point]]]]] | None
        ) = None

    def route(self, a: str, b: str) -> tuple[list[Point], list[str]] | None:
        """The waypoints from node ``a`` (excluded) to node ``b``, with the node each is (a
        planned corner: ''), or None when there is no way."""
        key = (a, b)
        if key not in self._routes:
            self._routes[key] = self._route(a, b)
        return self._routes[key]

    def _route(self, a: str, b: str) -> tuple[list[Point], list[str]] | None:
        if self.graph is not None:
            nodes = self.graph.nodes_between(a, b)
            if nodes is None:
                return None
            return [self.graph.points[n] for n in nodes], nodes
        start, goal = self.points[a], self.points[b]
        plan = plan_detour(self.site, [start, goal], self.spec.controller.tracking_margin_m)
        if plan.path is not None:
            pts = [(float(p[0]), float(p[1])) for p in plan.path]
            return pts, [""] * (len(pts) - 1) + [b]
        if plan.obstacles:
            return None
        return [goal], [b]

    def through(self, zid: str) -> list[tuple[list[Point], frozenset[tuple[Point, Point]]]]:
        """Every route between two stations or depots that crosses zone ``zid``, from where it
        enters it on (what a robot waiting for it must keep d_min from), with its segments
        that come within approach + d_min of the zone: a waiting point is within the approach
        distance, so no other segment can be within d_min of it."""
        if self._through is None:
            self._through = {z: [] for z, _ in self.spec.zone_list}
            seen: set[tuple[Point, ...]] = set()
            for a in self.points:
                for b in self.points:
                    r = self.route(a, b) if a != b else None
                    if r is None:
                        continue
                    route = [self.points[a], *r[0]]
                    for z, zone in self.spec.zone_list:
                        if polyline_hits_rect(route, zone.rect):
                            part = _from_entry(route, zone.rect)
                            if tuple(part) not in seen:
                                seen.add(tuple(part))
                                reach = zone.approach_m + self.spec.d_min_m
                                self._through[z].append((part, _near(part, zone.rect, reach)))
        return self._through[zid]

    def waits(self, start: Point, path: list[Point]) -> dict[str, Point]:
        """Per zone the route enters: where to wait for it (none found: where it decides)."""
        key = (start, *path)
        if key not in self._waits:
            route = [start, *path]
            out = {}
            for zid, z in self.spec.zone_list:
                if polyline_hits_rect(route, z.rect) and not inside(*start, z.rect):
                    mine = _from_entry(route, z.rect)
                    segments: set[tuple[Point, Point]] = set()
                    for part, near in self.through(zid):
                        if part != mine:
                            segments |= near
                    others = [list(seg) for seg in sorted(segments)]
                    p = _hold_before(
                        route, z.rect, others, self._rects, self._boxes, self.spec.d_min_m,
                        z.approach_m,
                    )  # fmt: skip
                    if p is not None:
                        out[zid] = p
            self._waits[key] = out
        return self._waits[key]


def _near(part: list[Point], rect: Rect, reach: float) -> frozenset[tuple[Point, Point]]:
    """The segments of ``part`` that come within ``reach`` of ``rect`` (a point: itself)."""
    if len(part) == 1:
        return frozenset({(part[0], part[0])})
    box = rect.inflated(reach)
    return frozenset(
        (a, b)
        for a, b in zip(part, part[1:], strict=False)
        if segment_hits_rect(a[0], a[1], b[0], b[1], box)
    )


# -- the robots ---------------------------------------------------------------------------


@dataclass
class Work:
    """What a robot's task has it do: the stations still to visit (the first: where it is
    going or working), whether it works now, and for how many more ticks."""

    visits: list[str]
    task: int
    """The task's number (0-based, in order of arrival)."""
    working: bool = False
    left: int = 0
    """Ticks of work left at ``visits[0]`` (while working)."""
    going: bool = False
    """It drives to ``visits[0]`` (False: it waits where it is for that station)."""
    onward: bool = False
    """While working: it has its leg to the next visit already."""


class ShiftBody(Body):
    """A robot on a shift: its goal, load and arm follow its task."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self.work: Work | None = None
        self.node: str = depot_id(self.index - 1)
        """The node it last left or stands at."""
        self.nodes: list[str] = [self.node]
        """The node of each waypoint of ``path`` ('' for a planned corner)."""
        self.tasks_done = 0
        self.held: list[str] = []
        """The stations its task holds (see :class:`Executive`)."""
        self.phase = TaskPhase.NONE
        self.phase_since = 0
        """The tick its task phase became what it is."""
        self.tick = 0
        """This tick (the executive sets it), for the time in phase."""
        self.station = StationKind.NONE
        """What its task's next station is for (the executive notes it with the phase)."""

    def task_phase(self) -> TaskPhase:
        """Where it is in its task, from its work."""
        w = self.work
        if w is None:
            return TaskPhase.NONE
        if w.working:
            return TaskPhase.WORKING
        return TaskPhase.DRIVING if w.going else TaskPhase.WAITING

    def note_phase(self, tick: int, station: StationKind) -> None:
        """After the executive has moved it on: its task's next ``station``; the phase's clock
        starts when the phase changes."""
        self.station = station
        phase = self.task_phase()
        if phase is not self.phase:
            self.phase, self.phase_since = phase, tick

    def _observed(self) -> dict:
        values = super()._observed()
        values["task"] = TaskState.build(
            {
                "phase": self.phase,
                "time_in_phase_s": (self.tick - self.phase_since) * self.site.dt_s  # type: ignore[union-attr]
                if self.phase is not TaskPhase.NONE
                else 0.0,
                "tasks_done": self.tasks_done,
                "station": self.station,
            }
        )
        return values

    @property
    def arm(self) -> ArmState:
        if self.working:
            return ArmState.SENSING
        if self.action is _WAIT:
            return ArmState.WAITING
        return ArmState.LOADED_TRANSPORT if self._load else ArmState.SAFE_LOCOMOTION

    @property
    def working(self) -> bool:
        return self.work is not None and self.work.working

    def drive(self, path: list[Point], nodes: list[str], waits: dict[str, Point]) -> None:
        """Start a leg along ``path`` (its waypoints' ``nodes``)."""
        self.path, self.nodes = path, nodes
        self.wp = advance(self.pose, path, 0, self.gains)
        self._goal = path[-1]
        self.arrived_s = None
        self.on_recovery = False
        self.detour = self._blockage = None
        self.hold = None
        self.waits = waits


class ShiftWorld(World):
    """A fleet at its depots, with the shift's bodies."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        spec = scenario.spec
        self.scenario = scenario
        self.dt = spec.dt_s
        self.bodies = [
            ShiftBody(
                r, i + 1, pose, spec.controller, path=[r.goal], wp=0, site=scenario.site,
                arrived_s=0.0,
            )
            for i, (r, pose) in enumerate(zip(spec.robots, start_poses(scenario, rng), strict=True))
        ]  # fmt: skip


# -- the task executive -------------------------------------------------------------------


@dataclass
class Executive:
    """Hands out tasks and runs each robot's legs and arm work (see the module's doc)."""

    scenario: Scenario
    rng: np.random.Generator
    router: Router
    queue: list[tuple[int, list[str]]] = field(default_factory=list)
    """Tasks waiting for a robot: (number, station visits)."""
    arrived: int = 0
    """Tasks arrived so far (the next one's number)."""
    next_arrival: float = 0.0
    held: dict[str, str] = field(default_factory=dict)
    """Station id → the robot that holds it (see the module's doc)."""
    fixed_next: dict[str, int] = field(default_factory=dict)
    """Per robot with fixed tasks: the index of its next one."""
    violations: int = 0
    """Ticks in which a robot's base moved while its arm worked."""

    def __post_init__(self) -> None:
        spec = self.scenario.spec
        self.stations: dict[str, Station] = {s.id: s for s in spec.stations}
        self.kinds = {s.id: StationKind(s.phase) for s in spec.stations}
        self.dt = spec.dt_s
        g = spec.tasks.generator if spec.tasks is not None else None
        self.generator = g
        if g is not None:
            self.picks = g.picks or [s.id for s in spec.stations if s.phase == "pick"]
            self.places = g.places or [s.id for s in spec.stations if s.phase == "place"]
            for _ in range(g.backlog):
                self._arrive()
            self.next_arrival = self._gap()
        self.fixed = spec.tasks.fixed if spec.tasks is not None and spec.tasks.fixed else {}

    def _next_station(self, b: ShiftBody) -> StationKind:
        """What ``b``'s task's next station (the one it drives to, works at or waits for) is for."""
        w = b.work
        return StationKind.NONE if w is None or not w.visits else self.kinds[w.visits[0]]

    # -- the stream --

    def _gap(self) -> float:
        assert self.generator is not None
        return float(self.rng.exponential(3600.0 / self.generator.rate_per_h))

    def _arrive(self) -> None:
        assert self.generator is not None
        pick = self.picks[int(self.rng.integers(len(self.picks)))]
        places = [p for p in self.places if p != pick] or self.places
        place = places[int(self.rng.integers(len(places)))]
        self.queue.append((self.arrived, [*self.generator.via, pick, place]))
        self.arrived += 1

    # -- each tick --

    def before(
        self, t: float, bodies: list[ShiftBody], coordinator: Coordinator, tick: int
    ) -> None:
        """Arrivals up to ``t``; robots waiting for their next station sent on when it is free;
        tasks handed to idle robots."""
        self._hand_out(bodies, coordinator, tick)
        for b in bodies:
            b.tick = tick
            b.note_phase(tick, self._next_station(b))

    def _hand_out(self, bodies: list[ShiftBody], coordinator: Coordinator, tick: int) -> None:
        t = tick * self.dt
        self.arrivals(t)
        for b in bodies:
            w = b.work
            if w is not None and not w.working and not w.going and self._take(b, w.visits[0]):
                self._leg(b, w.visits[0], coordinator, tick)
                w.going = True
        idle = [b for b in bodies if b.work is None]
        if not idle:
            return
        if self.fixed:
            for b in idle:
                tasks = self.fixed.get(b.id)
                if tasks:
                    k = self.fixed_next.get(b.id, 0)
                    if self._free(tasks[k % len(tasks)][0]):
                        self.fixed_next[b.id] = k + 1
                        self._give(b, k, list(tasks[k % len(tasks)]), coordinator, tick)
            return
        assert self.generator is not None
        if self.generator.assign == "round_robin":
            n = len(bodies)
            for entry in list(self.queue):
                b = bodies[entry[0] % n]
                if b.work is None and self._free(entry[1][0]):
                    self.queue.remove(entry)
                    self._give(b, entry[0], list(entry[1]), coordinator, tick)
            return
        for entry in list(self.queue):
            if not idle:
                return
            if not self._free(entry[1][0]):
                continue
            x, y = self.stations[entry[1][0]].at
            b = min(idle, key=lambda b: (math.hypot(b.pose.x - x, b.pose.y - y), b.index))
            idle.remove(b)
            self.queue.remove(entry)
            self._give(b, entry[0], list(entry[1]), coordinator, tick)

    def arrivals(self, t: float) -> None:
        """The tasks that arrive up to time ``t`` join the queue."""
        if self.generator is not None:
            while self.next_arrival <= t:
                self._arrive()
                self.next_arrival += self._gap()

    def _free(self, station: str) -> bool:
        return station not in self.held

    def _take(self, b: ShiftBody, station: str) -> bool:
        """Hold ``station`` for ``b`` if it is free (or ``b``'s already)."""
        if self.held.get(station, b.id) != b.id:
            return False
        self.held[station] = b.id
        if station not in b.held:
            b.held.append(station)
        return True

    def _give(
        self, b: ShiftBody, number: int, visits: list[str], coordinator: Coordinator, tick: int
    ) -> None:
        b.work = Work(visits, number)
        self._take(b, visits[0])
        b.work.going = True
        self._leg(b, visits[0], coordinator, tick)

    def _leg(self, b: ShiftBody, target: str, coordinator: Coordinator, tick: int) -> None:
        """Send ``b`` to node ``target``: from the node it stands at, or on from the next node
        of the leg it is driving."""
        here = (b.pose.x, b.pose.y)
        if b.arrived_s is not None or b.wp >= len(b.nodes) or not b.nodes[b.wp]:
            start, head, prefix = b.node, [], []
        else:  # on the way: on to the next node first
            start, head, prefix = b.nodes[b.wp], [b.path[b.wp]], [b.nodes[b.wp]]
        route = self.router.route(start, target)
        if route is None:  # (on lanes, checked when the site was loaded)
            raise SaRulesError(
                f"no way from '{start}' to '{target}' around the obstacles: give the site lanes",
                file=self.scenario.source,
            )
        path, nodes = route
        b.drive(head + path, prefix + nodes, self.router.waits(here, head + path))
        coordinator.restart(b.id, tick)

    def after(
        self,
        bodies: list[ShiftBody],
        coordinator: Coordinator,
        tick: int,
        down: set[str] | frozenset[str] = frozenset(),
    ) -> None:
        """After the world's step: arrivals at stations, work done, stations released
        (``down``: the robots broken down, whose arm stops too)."""
        self._move_on(bodies, coordinator, tick, down)
        for b in bodies:
            b.note_phase(tick, self._next_station(b))

    def _move_on(
        self,
        bodies: list[ShiftBody],
        coordinator: Coordinator,
        tick: int,
        down: set[str] | frozenset[str],
    ) -> None:
        tol = self.scenario.spec.controller.goal_tolerance_m
        for b in bodies:
            if b.arrived_s is not None and b.nodes:
                b.node = b.nodes[-1]
            if b.held:
                self._release(b)
            w = b.work
            if w is None:
                continue
            if w.working and b.id in down:
                continue
            if w.working:
                x, y = self.stations[w.visits[0]].at
                if b.command != STOP or math.hypot(b.pose.x - x, b.pose.y - y) > tol:
                    self.violations += 1  # the base moved: the work is spoiled, start again
                    w.working, w.going = False, True
                    self._leg(b, w.visits[0], coordinator, tick)
                    continue
                w.left -= 1
                if w.left <= 0:
                    self._done(b, w, coordinator, tick)
            elif w.going and b.arrived_s is not None and b.node == w.visits[0]:
                w.working, w.going = True, False
                w.left = self._dwell(self.stations[w.visits[0]])
                self._onward(b, w, 1, coordinator, tick)  # the rules must hold it meanwhile

    def _onward(self, b: ShiftBody, w: Work, k: int, coordinator: Coordinator, tick: int) -> None:
        """Send ``b`` on to visit ``k`` of its task (past the last: home), if that station is
        free; else it stays where it is until it is."""
        if k >= len(w.visits):
            self._leg(b, depot_id(b.index - 1), coordinator, tick)
        elif self._take(b, w.visits[k]):
            self._leg(b, w.visits[k], coordinator, tick)
            w.onward = True

    def _dwell(self, s: Station) -> int:
        d = s.dwell_s
        secs = float(self.rng.uniform(*d.uniform)) if isinstance(d, Uniform) else float(d)
        return max(1, round(secs / self.dt))

    def _done(self, b: ShiftBody, w: Work, coordinator: Coordinator, tick: int) -> None:
        """The arm's work at the station is done: the robot drives on now, so its progress is
        counted from here (its leg was given when it arrived, before the work)."""
        phase = self.stations[w.visits.pop(0)].phase
        if phase == "pick":
            b._load = 1
        elif phase == "place":
            b._load = 0
        w.working = False
        w.going, w.onward = w.onward, False  # on its way to the next visit, if it had its leg
        if not w.visits:
            b.work = None
            b.tasks_done += 1
        coordinator.restart(b.id, tick)

    def _release(self, b: ShiftBody) -> None:
        keep = []
        for s in b.held:
            done = b.work is None or s not in b.work.visits
            x, y = self.stations[s].at
            if done and math.hypot(b.pose.x - x, b.pose.y - y) >= RELEASE_M:
                del self.held[s]
            else:
                keep.append(s)
        b.held = keep


# -- metrics ------------------------------------------------------------------------------


@dataclass
class ShiftMetrics:
    """A shift's counters, streamed tick by tick."""

    ids: list[str]
    zones: list[str]
    dt: float
    d_min: float
    collide_m: float
    heat_origin: Point
    heat_shape: tuple[int, int]
    ticks: int = 0
    min_distance: float = math.inf
    busy: Counter = field(default_factory=Counter)
    driving: Counter = field(default_factory=Counter)
    zone_busy: Counter = field(default_factory=Counter)
    waits: dict[str, Counter] = field(default_factory=dict)
    """Per zone: how many waiting spells lasted each number of ticks."""
    waiting_since: dict[str, tuple[str, int]] = field(default_factory=dict)
    conflicts: Counter = field(default_factory=Counter)
    in_conflict: set = field(default_factory=set)
    occupancy_conflicts: int = 0
    truly_over: set = field(default_factory=set)
    collisions: int = 0
    breaches: int = 0
    close: set = field(default_factory=set)
    touching: set = field(default_factory=set)
    stops: int = 0
    stopping: set = field(default_factory=set)
    rule_ticks: Counter = field(default_factory=Counter)
    load_decided: int = 0
    """Robot-ticks a robot was held for one whose priority beat its own by the load term alone."""
    heat: np.ndarray = field(default_factory=lambda: np.zeros((1, 1)))

    def __post_init__(self) -> None:
        self.heat = np.zeros(self.heat_shape, dtype=np.int64)
        self.waits = {z: Counter() for z in self.zones}

    def update(
        self,
        state: SituationState,
        evals: dict[str, Any],
        verdicts: dict[str, Verdict],
        bodies: list[ShiftBody],
        tick: int,
        ticks: int = 1,
        commands: dict[str, Command] | None = None,
    ) -> None:
        """Account for the tick ``tick``, or for ``ticks`` identical ones from it on
        (``commands``: what the robots executed, when not what the filter let through)."""
        self.ticks += ticks
        for b in bodies:
            rid = b.id
            d = evals[rid].decision
            self.rule_ticks[d.rule or "(default)"] += ticks
            if b.work is not None:
                self.busy[rid] += ticks
            v = verdicts[rid]
            if (v.command if commands is None else commands[rid]) != STOP:
                self.driving[rid] += ticks
            if v.intervened and rid not in self.stopping:
                self.stops += 1
                self.stopping.add(rid)
            elif not v.intervened:
                self.stopping.discard(rid)
            waiting = d.action is _WAIT
            if waiting or d.action is _YIELD:
                mine = evals[rid].score
                for h in evals[rid].held_by:  # held for a robot that beat it by its load alone
                    theirs = evals[h].score
                    gap = theirs.load - mine.load
                    if gap > 0.0 and mine.total < theirs.total <= mine.total + gap:
                        self.load_decided += ticks
                        break
            if waiting and rid not in self.waiting_since:
                self.waiting_since[rid] = (b.zone_id, tick)
            elif not waiting and rid in self.waiting_since:
                zid, since = self.waiting_since.pop(rid)
                self.waits.setdefault(zid, Counter())[tick - since] += 1
            if waiting or (d.action is _YIELD and not b.working and b.work is not None):
                i = int((b.pose.x - self.heat_origin[0]) / HEAT_CELL_M)
                j = int((b.pose.y - self.heat_origin[1]) / HEAT_CELL_M)
                if 0 <= j < self.heat.shape[0] and 0 <= i < self.heat.shape[1]:
                    self.heat[j, i] += ticks
        zones = (state.zone,) if state.zones is None else tuple(state.zones.values())
        for z in zones:
            if z.inside:
                self.zone_busy[z.id] += ticks
            over = len(z.inside) > z.capacity
            if not over and len(z.inside) + len(z.approaching) > z.capacity:
                admitted = [
                    r for r in (*z.inside, *z.approaching)
                    if evals[r].decision.action in (Action.PROCEED, Action.RECOVER)
                ]  # fmt: skip
                over = len(admitted) > z.capacity
            if over and z.id not in self.in_conflict:
                self.conflicts[z.id] += 1
                self.in_conflict.add(z.id)
            elif not over:
                self.in_conflict.discard(z.id)

    def occupancy(self, site: Site, bodies: list[ShiftBody]) -> None:
        """Count the spells in which more robots truly stand in a zone than it holds (with
        faults the coordinator decides on what it has been told, which is not where they are)."""
        zones = site.shared_zones
        inside = Counter(k for b in bodies if (k := site.zone_at(b.pose.x, b.pose.y)) >= 0)
        for k, z in enumerate(zones):
            if inside[k] > z.capacity:
                if z.id not in self.truly_over:
                    self.occupancy_conflicts += 1
                    self.truly_over.add(z.id)
            else:
                self.truly_over.discard(z.id)

    def distances(self, bodies: list[ShiftBody]) -> None:
        for i in range(len(bodies)):
            a = bodies[i].pose
            for j in range(i):
                b = bodies[j].pose
                d = math.hypot(a.x - b.x, a.y - b.y)
                if d < self.min_distance:
                    self.min_distance = d
                pair = (i, j)
                if d < self.d_min:
                    if pair not in self.close:
                        self.breaches += 1
                        self.close.add(pair)
                    if d < self.collide_m and pair not in self.touching:
                        self.collisions += 1
                        self.touching.add(pair)
                    elif d >= self.collide_m:
                        self.touching.discard(pair)
                elif pair in self.close:
                    self.close.discard(pair)
                    self.touching.discard(pair)

    def close_spells(self) -> dict[str, Counter]:
        """The waiting spells, those still going on counted as they stand."""
        out = {z: Counter(c) for z, c in self.waits.items()}
        for zid, since in self.waiting_since.values():
            out.setdefault(zid, Counter())[self.ticks - since] += 1
        return out


def spell_stats(spells: Counter, dt: float) -> dict[str, float | int]:
    """Mean, 95th percentile and longest of waiting spells (seconds), exact from counts."""
    n = sum(spells.values())
    if n == 0:
        return {"spells": 0, "mean_s": 0.0, "p95_s": 0.0, "max_s": 0.0}
    mean = sum(k * c for k, c in spells.items()) / n
    rank, seen, p95 = math.ceil(0.95 * n), 0, 0
    for k in sorted(spells):
        seen += spells[k]
        if seen >= rank:
            p95 = k
            break
    return {
        "spells": n,
        "mean_s": round(mean * dt, 3),
        "p95_s": round(p95 * dt, 3),
        "max_s": round(max(spells) * dt, 3),
    }


# -- one shift ----------------------------------------------------------------------------


class Shift:
    """One shift of one fleet under one rule set, tick by tick (resumable: it pickles)."""

    def __init__(
        self,
        scenario: Scenario,
        rules: RuleSet,
        hours: float,
        seed: int,
        faults: Faults | None = None,
    ) -> None:
        spec = scenario.spec
        self.scenario, self.rules, self.hours, self.seed = scenario, rules, hours, seed
        self.faults = faults
        self.view = (
            View(faults, latency_ticks(faults, spec.dt_s), np.random.default_rng([seed, 7]))
            if faults is not None and faults.sees_late
            else None
        )
        self._filter_sites: dict[float, Site] = {}
        self.world = ShiftWorld(scenario, np.random.default_rng([seed, 0]))
        self.bodies: list[ShiftBody] = self.world.bodies  # type: ignore[assignment]
        ids = [b.id for b in self.bodies]
        self.coordinator = Coordinator(rules, scenario.site, ids, spec.deadlock_s)
        self.executive = Executive(scenario, shift_rng(seed), Router(scenario))
        ws = spec.workspace.rect
        shape = (
            max(1, math.ceil((ws.ymax - ws.ymin) / HEAT_CELL_M)),
            max(1, math.ceil((ws.xmax - ws.xmin) / HEAT_CELL_M)),
        )
        self.metrics = ShiftMetrics(
            ids, [z for z, _ in spec.zone_list], spec.dt_s, spec.d_min_m,
            2 * spec.footprint_radius_m, (ws.xmin, ws.ymin), shape,
        )  # fmt: skip
        self.metrics.distances(self.bodies)
        self.tick = 0
        self.n_ticks = round(hours * 3600.0 / spec.dt_s)

    def __getstate__(self) -> dict[str, Any]:
        """The dynamic state only: the scenario and rule set are the files' (see
        :meth:`attach`), and the routes are worked out again as needed."""
        state = dict(self.__dict__)
        state["scenario"] = state["rules"] = None
        c = state["coordinator"] = copy.copy(self.coordinator)
        c.rules = None  # type: ignore[assignment]
        ex = state["executive"] = copy.copy(self.executive)
        ex.scenario = ex.router = None  # type: ignore[assignment]
        return state

    def attach(self, scenario: Scenario, rules: RuleSet) -> None:
        """Give an unpickled shift back its scenario and rule set."""
        self.scenario, self.rules = scenario, rules
        self.coordinator.rules = rules
        self.executive.scenario, self.executive.router = scenario, Router(scenario)

    @property
    def done(self) -> bool:
        return self.tick >= self.n_ticks

    @property
    def tasks_done(self) -> int:
        return sum(b.tasks_done for b in self.bodies)

    def run(
        self,
        ticks: int,
        fast_forward: bool = True,
        observer: Callable[[Tick, frozenset[str]], None] | None = None,
    ) -> None:
        """Run up to ``ticks`` more ticks (not past the shift's end).

        As a trial does (:func:`sim.trial.run_trial`), a tick in which no robot moves and that
        leaves the shift's dynamic state as it found it repeats until something outside the
        tick changes it: here, the next task's arrival while a robot is idle (without one, a
        task only joins the queue). With ``fast_forward`` those ticks are counted in one go;
        the record is the same either way (tested). An ``observer`` sees every tick (as
        :func:`sim.trial.run_trial`'s does), with the robots broken down in it."""
        dt = self.scenario.spec.dt_s
        bodies, coordinator, ex, m = self.bodies, self.coordinator, self.executive, self.metrics
        end = min(self.n_ticks, self.tick + ticks)
        before = None
        faults, view = self.faults, self.view
        fast_forward = fast_forward and faults is None and observer is None  # (faults: time)
        explain = observer is not None
        v_max = self.scenario.spec.controller.v_max_mps
        while self.tick < end:
            tick = self.tick
            t = tick * dt
            ex.before(t, bodies, coordinator, tick)
            fsite, truth = None, None
            if view is not None:  # the coordinator decides on what it has received
                truth = [(b.pose, b.command) for b in bodies]
                view.update(tick, [(b.id, b.pose, b.command) for b in bodies])
                for b in bodies:
                    b.pose, b.command = view.pose(b.id)
                assert faults is not None
                age_s = view.age(tick) * dt
                fsite = filter_site(self.scenario.site, faults, age_s, v_max, self._filter_sites)
            state, nominal, evals, requested, verdicts = control(
                coordinator, bodies, t, filter_site=fsite, explain=explain
            )
            live = coordinator.liveness_state() if explain else None
            if truth is not None:
                for b, (pose, cmd) in zip(bodies, truth, strict=True):
                    b.pose, b.command = pose, cmd
            if faults is not None:
                m.occupancy(self.scenario.site, bodies)
            down = {b.id for b in bodies if broken(faults, b.id, t)} if faults else set()
            commands, actions = {}, {}
            for b in bodies:
                commands[b.id] = STOP if b.id in down else verdicts[b.id].command
                actions[b.id] = evals[b.id].decision.action
            m.update(state, evals, verdicts, bodies, tick, commands=commands)
            self.world.step(commands, actions, (tick + 1) * dt)
            if observer is not None and live is not None:
                poses = {b.id: b.pose for b in bodies}
                detours = {b.id: b.detour for b in bodies if b.detour is not None}
                observer(
                    Tick(
                        tick, state, nominal, evals, requested, verdicts, poses, detours,
                        tuple(live.edges), tuple(live.deadlocks),
                    ),
                    frozenset(down),
                )  # fmt: skip
            ex.after(bodies, coordinator, tick + 1, down)
            m.distances(bodies)
            coordinator.progress(tick + 1, self._remaining())
            self.tick = tick = tick + 1
            if not fast_forward or set(commands.values()) != {STOP}:
                before = None
                continue
            after = self._dynamic(tick)
            if after == before:
                target = self._horizon(end)
                if target > tick:
                    m.update(
                        state, evals, verdicts, bodies, tick, ticks=target - tick, commands=commands
                    )
                    ex.arrivals((target - 1) * dt)  # (only queued meanwhile: none was idle)
                    self.tick = target
                    coordinator.progress(target, self._remaining())
            before = after

    def _remaining(self) -> dict[tuple[str, bool], float]:
        """The remaining route of each robot driving (not resting, not working)."""
        return {
            (b.id, b.on_recovery): b.remaining_m()
            for b in self.bodies
            if b.arrived_s is None and not b.working
        }

    def _dynamic(self, tick: int) -> tuple:
        """Everything a tick reads that can change from one tick to the next."""
        ex, m = self.executive, self.metrics
        return (
            [
                (
                    b.pose, b.command, b.action, b.wp, b.on_recovery, b.arrived_s is None,
                    b.hold, b.node, b._load, tuple(b.held), b.back_turn,
                    None if b.work is None else (
                        tuple(b.work.visits), b.work.working, b.work.left, b.work.going,
                        b.work.onward,
                    ),
                )
                for b in self.bodies
            ],
            self.coordinator.latches,
            self.coordinator.key(tick),
            tick if _TIME_IN_PHASE & self.rules.reads else None,  # (a fact that changes as time passes)
            sorted(ex.held.items()),
            sorted(m.stopping),
            sorted(m.in_conflict),
        )  # fmt: skip

    def _horizon(self, end: int) -> int:
        """The tick until which a fixed point lasts: the next arrival a robot is idle for."""
        ex = self.executive
        if ex.generator is None or all(b.work is not None for b in self.bodies):
            return end
        dt = self.scenario.spec.dt_s
        k = math.ceil(ex.next_arrival / dt)
        while k > 0 and (k - 1) * dt >= ex.next_arrival:  # the first tick that sees it
            k -= 1
        while k * dt < ex.next_arrival:
            k += 1
        return min(end, k)

    def summary(self) -> dict[str, Any]:
        """The shift's record."""
        spec = self.scenario.spec
        m, ex, c = self.metrics, self.executive, self.coordinator
        hours = self.tick * spec.dt_s / 3600.0
        ticks = max(1, m.ticks)
        spells = m.close_spells()
        unresolved = len(c.open) + (c.stalled is not None)
        done = self.tasks_done
        return {
            "site": self.scenario.name,
            "rules": self.rules.name,
            "faults": None if self.faults is None else self.faults.name,
            "faults_key": None if self.faults is None else self.faults.key,
            "rules_sha256": self.rules.sha256,
            "robots": len(self.bodies),
            "seed": self.seed,
            "hours": round(hours, 6),
            "tasks_completed": done,
            "tasks_per_hour": round(done / hours, 3) if hours else 0.0,
            "tasks_arrived": ex.arrived if ex.generator is not None else None,
            "tasks_waiting": len(ex.queue) if ex.generator is not None else None,
            "utilisation": {b.id: round(m.busy[b.id] / ticks, 4) for b in self.bodies},
            "driving": {b.id: round(m.driving[b.id] / ticks, 4) for b in self.bodies},
            "tasks_by_robot": {b.id: b.tasks_done for b in self.bodies},
            "zones": {
                z: {
                    "utilisation": round(m.zone_busy[z] / ticks, 4),
                    **spell_stats(spells.get(z, Counter()), spec.dt_s),
                }
                for z in m.zones
            },
            "conflicts": sum(m.conflicts.values()),
            "conflicts_by_zone": dict(sorted(m.conflicts.items())),
            **({"occupancy_conflicts": m.occupancy_conflicts} if self.faults is not None else {}),
            "collisions": m.collisions,
            "d_min_breaches": m.breaches,
            "min_distance_m": round(m.min_distance, 6),
            "safety_stops": m.stops,
            "safety_stops_per_hour": round(m.stops / hours, 3) if hours else 0.0,
            "deadlocks_detected": c.detected,
            "deadlocks_resolved": c.resolved,
            "deadlocks_unresolved": unresolved,
            "deadlocks_per_hour": round(c.detected / hours, 3) if hours else 0.0,
            "arm_violations": ex.violations,
            "rule_ticks": dict(sorted(m.rule_ticks.items())),
            "load_decided_ticks": m.load_decided,
            "ticks": self.tick,
            "heat_cell_m": HEAT_CELL_M,
            "heat_origin": list(m.heat_origin),
            "heat": [
                [int(j), int(i), int(m.heat[j, i])]
                for j, i in zip(*np.nonzero(m.heat), strict=True)
            ],
        }
