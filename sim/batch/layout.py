"""What the compiled loop reads and writes, laid out in flat arrays, and the trial record made
from them (no numba here: :func:`supports` and the records need none).

The loop keeps per-robot facts in two tables, one row per robot: ``R`` (the ``self.*`` /
``other.*`` facts of :data:`sa_rules.facts.ROBOT_FACTS`, one column each) and ``S`` (the facts
shared by the robot's point of view: ``others.*``, ``zone.*``, ``projection.*``,
``deadlock.*`` and ``other.distance_m``). A rule set's facts are one slot per path it reads,
each a (table, column) pair (:func:`fact_slots`).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Any

import numpy as np

from sa_rules.common import Action, ArmState
from sa_rules.facts import DEADLOCK_FACTS, FIELDS, HELD_FACTS, LIVENESS_FACTS, ROBOT_FACTS
from sa_rules.liveness import MAX_LOGGED
from sa_rules.perception import PARKING_MARGIN_M
from sa_rules.planning import plan_detour
from sa_rules.rules import RuleSet
from sim.controller import advance
from sim.scenario import Scenario
from sim.trial import trial_rng
from sim.world import start_poses

ACTIONS, ARMS = list(Action), list(ArmState)
A_PROCEED, A_YIELD, A_WAIT, A_RECOVER, A_BACK_OFF = (ACTIONS.index(a) for a in Action)
ARM_WAITING = ARMS.index(ArmState.WAITING)
OK, NEED_PLAN, BAIL_PLAN, BAIL_BACK_OFF, BAIL_EVENTS = range(5)
"""The loop's status: the record is complete; a robot needs a detour not planned yet (see
:class:`Plans`); or the trial needs the scalar engine because it plans more detours than a
trial keeps, a robot backs off from more robots than there are, or it has more stop events
than the loop keeps."""
BAILS = {BAIL_PLAN: "detour planning", BAIL_BACK_OFF: "back-off", BAIL_EVENTS: "stop events"}
MAX_PLANS = 32
"""Detours planned per trial at most; a trial that needs more is left to the scalar engine."""
EP_CYCLE, EP_NO_PROGRESS = 0, 1
HOW_PROGRESS, HOW_MEMBERS, HOW_GRAPH_CHANGED = 0, 1, 2
SAFETY_CAUSE = -2
"""A wait-for edge's cause when the safety filter made it (else the rule's index)."""
MAX_EVENTS = 256
"""Safety-stop events kept per robot; a trial with more is left to the scalar engine."""
STOP_ROBOT, STOP_OBSTACLE, STOP_WALL = 0, 1, 2
"""Why the safety filter stopped a robot (safety.Verdict.reason)."""

# R and S are written out so that a type checker (and a reader) sees their members; the
# asserts below keep them in step with the facts they are the columns of.


class R(IntEnum):
    """Columns of the robot table: ROBOT_FACTS in order, then COUNT."""

    INDEX = 0
    X_M = 1
    Y_M = 2
    HEADING_RAD = 3
    V_MPS = 4
    OMEGA_RADPS = 5
    DISTANCE_M = 6
    LOADED = 7
    LOAD = 8
    ARM = 9
    URGENCY = 10
    AT_GOAL = 11
    ACTION = 12
    SCORE = 13
    HAS_PRIORITY = 14
    RANK = 15
    QUEUE_POSITION = 16
    IN_DEADLOCK = 17
    BLOCKED_BY = 18
    BLOCKING = 19
    HELD_S = 20
    ZONE_INSIDE = 21
    ZONE_APPROACHING = 22
    ZONE_ON_ROUTE = 23
    ZONE_DISTANCE_M = 24
    ZONE_ADMITTED = 25
    ZONE_EXIT_CLEAR = 26
    ROUTE_BLOCKED = 27
    ROUTE_OBSTACLES = 28
    ROUTE_HAS_RECOVERY = 29
    ROUTE_ON_RECOVERY = 30
    ROUTE_GOAL_IN_WAY = 31
    ROUTE_REMAINING_M = 32
    ROUTE_WAYPOINTS_LEFT = 33
    TASK_PHASE = 34
    TASK_TIME_IN_PHASE_S = 35
    TASK_TASKS_DONE = 36
    TASK_STATION = 37
    COUNT = 38


class S(IntEnum):
    """Columns of the shared table: the shared facts in FIELDS order, then other.distance_m and
    COUNT."""

    OTHERS_COUNT = 0
    OTHERS_ANY_INSIDE = 1
    OTHERS_APPROACHING = 2
    OTHERS_NEAREST_M = 3
    ZONE_OCCUPIED = 4
    ZONE_OCCUPANTS = 5
    ZONE_CAPACITY = 6
    PROJECTION_ROBOT_CONFLICT = 7
    PROJECTION_CONFLICTS = 8
    PROJECTION_STANDING_CONFLICT = 9
    PROJECTION_OBSTACLE_CONFLICT = 10
    PROJECTION_ZONE_CONFLICT = 11
    PROJECTION_MIN_DISTANCE_M = 12
    PROJECTION_COST = 13
    DEADLOCK_MEMBERS = 14
    DEADLOCK_LOWEST_RANK = 15
    OTHER_DISTANCE_M = 16
    COUNT = 17


def _column(path: str) -> str:
    return path.upper().replace(".", "_")


_SHARED = [p for p in FIELDS if p.split(".")[0] in ("others", "zone", "projection", "deadlock")]
assert [c.name for c in R] == [_column(p) for p in ROBOT_FACTS] + ["COUNT"], (
    "R must list ROBOT_FACTS in order"
)
assert [c.name for c in S] == [_column(p) for p in _SHARED] + ["OTHER_DISTANCE_M", "COUNT"], (
    "S must list the shared facts of FIELDS in order"
)


T = IntEnum(
    "T",
    "X Y THETA NOMINAL_V NOMINAL_OMEGA V OMEGA ACTION INTERVENED REASON AGAINST PREDICTED_M "
    "IN_STEPS X_AFTER Y_AFTER THETA_AFTER COUNT",
    start=0,
)
"""Columns of a traced tick, per robot (``Cell.outputs(trace=True)``): the pose before the
tick, the nominal and the requested command, the action, the filter's verdict (intervened,
reason, against, predicted, in steps of dt) and the pose after the tick."""


class SP(IntEnum):
    """Columns of the robots' static spec array."""

    LOAD = 0
    URGENCY = 1
    ARM = 2
    GOAL_X = 3
    GOAL_Y = 4
    HAS_WAITING = 5
    WAITING_X = 6
    WAITING_Y = 7
    DRAWN_RECOVERY = 8
    MAY_PLAN = 9
    PARKS_IN_WAY = 10
    COUNT = 11


# Mask-valued and memory indices the loop shares with its helpers.
M_PROGRESS_TICK, M_STALLED, M_STALL_MEMBERS, M_OPEN, M_DETECTED, M_RESOLVED, M_FIRST = range(7)
M_COUNT = 7


def supports(scenario: Scenario, rules: RuleSet) -> str | None:
    """None if the compiled loop computes every trial of the cell the scalar engine's way (a
    trial it cannot finish falls back by itself); else why not, in one line."""
    n = len(scenario.spec.robots)
    if n > 63:
        return f"the batch engine tells at most 63 robots apart (this cell has {n})"
    boxes = len(scenario.site.obstacles)
    if boxes > 63 and any(r.recovery is None for r in scenario.spec.robots):
        return f"the batch engine plans detours around at most 63 obstacles (this cell has {boxes})"
    return None


def fact_slots(rules: RuleSet) -> tuple[list[str], np.ndarray]:
    """The fact paths the rule set reads, in FIELDS order, and each one's (table, column):
    table 0 the deciding robot's row of R, 1 its ``other``'s row, 2 its row of S."""
    paths = [p for p in FIELDS if p in rules.reads]
    slots = np.zeros((len(paths), 2), np.int64)
    for k, p in enumerate(paths):
        ns, _, name = p.partition(".")
        if p == "other.distance_m":
            slots[k] = 2, S.OTHER_DISTANCE_M
        elif ns in ("self", "other"):
            slots[k] = (0 if ns == "self" else 1), R[_column(name)]
        else:
            slots[k] = 2, S[_column(p)]
    return paths, slots


class Cell:
    """One (scenario, rule set)'s static arrays, built once for all its trials."""

    def __init__(self, scenario: Scenario, rules: RuleSet) -> None:
        spec, site = scenario.spec, scenario.site
        self.scenario, self.rules = scenario, rules
        self.ids = [r.id for r in spec.robots]
        n = len(self.ids)
        g = spec.controller
        self.gains = np.array(
            [
                g.k_v, g.k_omega, g.v_max_mps, g.omega_max_radps, g.heading_slowdown_rad,
                g.slowdown_factor, g.waypoint_tolerance_m, g.goal_tolerance_m,
            ]
        )  # fmt: skip
        longest = max(max(len(r.default_path), len(r.recovery or ())) for r in spec.robots)
        self.may_plan = bool(site.obstacles) and any(r.recovery is None for r in spec.robots)
        if self.may_plan:  # room for a detour: box corners, then the rest of the route
            longest += 4 * len(site.obstacles) + 1
        self.paths = np.zeros((n, 2, longest, 2))
        self.plen = np.zeros((n, 2), np.int64)
        self.spec = np.zeros((n, SP.COUNT))
        index = {rid: i for i, rid in enumerate(self.ids)}
        for i, r in enumerate(spec.robots):
            for k, path in enumerate((r.default_path, r.recovery or [])):
                self.plen[i, k] = len(path)
                if path:
                    self.paths[i, k, : len(path)] = path
            row = self.spec[i]
            row[SP.LOAD], row[SP.URGENCY], row[SP.ARM] = r.load, r.urgency, ARMS.index(r.arm)
            row[SP.GOAL_X], row[SP.GOAL_Y] = r.goal
            # Body.waits[Body.zone_id]: of one zone, that zone's (of several: the loop's, tick
            # by tick, from self.waits)
            wait = scenario.waiting[r.id].get(site.shared_zones[0].id)
            if wait is not None and not site.multi_zone:
                row[SP.HAS_WAITING] = 1.0
                row[SP.WAITING_X], row[SP.WAITING_Y] = wait
            row[SP.DRAWN_RECOVERY] = r.recovery is not None
            row[SP.MAY_PLAN] = bool(site.obstacles) and r.recovery is None
            row[SP.PARKS_IN_WAY] = sum(1 << index[o] for o in site.parks_in_way.get(r.id, ()))
        self.zone = np.array(site.zone, float)
        zones = site.shared_zones
        self.zones = np.array([z.rect for z in zones], float).reshape(-1, 4)
        self.zmeta = np.array([[z.approach_m, z.capacity] for z in zones], float)
        self.waits = np.zeros((n, len(zones), 3))  # per robot and zone: has one, x, y
        for i, r in enumerate(spec.robots):
            for k, z in enumerate(zones):
                point = scenario.waiting[r.id].get(z.id)
                if point is not None:
                    self.waits[i, k] = 1.0, point[0], point[1]
        self.zone_ids = [z.id for z in zones]
        self.boxes = np.array(site.inflated_obstacles, float).reshape(-1, 4)
        free = site.free_space
        s = rules.deadlock_s or spec.deadlock_s
        w = rules.weights
        self.site = np.array(
            [
                site.dt_s, site.horizon_steps, site.d_min_m,
                *(free if free is not None else (0.0, 0.0, 0.0, 0.0)), free is not None,
                site.approach_m, site.zone_capacity, site.d_min_m + PARKING_MARGIN_M,
                round(s / site.dt_s) if math.isfinite(s) else -1,
                rules.uses_projection, rules.reads_queue or n > 2,
                w.alpha, w.beta, w.gamma, w.delta, rules.tie_margin,
                ACTIONS.index(rules.default_action),
                bool(rules.reads & HELD_FACTS), bool(rules.reads & DEADLOCK_FACTS),
                site.link_m, bool(rules.reads & LIVENESS_FACTS),
            ],
            float,
        )  # fmt: skip
        # per rule: action, latching, held by other, held by the queue ahead
        self.table = np.array(
            [[ACTIONS.index(r.action), r.hold_until is not None, *r.blames] for r in rules.rules],
            np.int64,
        )
        self.fact_paths, self.slots = fact_slots(rules)
        self.n_ticks = round(spec.timeout_s / spec.dt_s)
        self.default_paths = [r.default_path for r in spec.robots]

    def start(self, seed: int, trial: int) -> tuple[np.ndarray, ...]:
        """The trial's initial poses and active waypoints: sim.world.World.__init__'s draw."""
        spec = self.scenario.spec
        n = len(spec.robots)
        x, y, th, wp = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n, np.int64)
        for i, pose in enumerate(start_poses(self.scenario, trial_rng(seed, trial))):
            x[i], y[i], th[i] = pose
            wp[i] = advance(pose, self.default_paths[i], 0, spec.controller)
        return x, y, th, wp

    def outputs(self, trace: bool = False) -> dict[str, np.ndarray]:
        """Fresh output arrays for one trial, as the loop fills them; with ``trace``, room
        for every tick's :data:`T` row per robot."""
        n, n_rules = len(self.ids), len(self.rules.rules)
        # per robot: arrival tick (-1: none), on recovery, last action, last rule (-1: the
        # default), stopped ticks, stop events
        robot = np.zeros((n, 6), np.int64)
        robot[:, 3] = -1
        # ticks, both-inside tick and mask, admitted tick and mask, deadlocks detected and
        # resolved, the first deadlock's tick (a tick -1: none), the zones of both-inside and
        # of admitted (of several zones)
        trial = np.array([-1, -1, 0, -1, 0, -1, -1, -1, 0, 0], np.int64)
        return {
            "o_robot": robot,
            "o_pose": np.zeros((n, 3)),
            "o_actions": np.zeros((n, len(ACTIONS)), np.int64),
            "o_rules": np.zeros((n, n_rules + 1), np.int64),
            # per event: tick, until tick (-1: to the end), reason, against, ticks, sample
            "o_events": np.zeros((n, MAX_EVENTS, 6), np.int64),
            "o_predicted": np.zeros((n, MAX_EVENTS)),
            "o_trial": trial,
            "o_min": np.zeros(1),
            # per episode: kind, members, tick, resolved tick, how, who, actions (n), rules (n)
            "o_episodes": np.full((MAX_LOGGED, 6 + 2 * n), -1, np.int64),
            "o_trace": np.zeros((self.n_ticks if trace else 0, n, T.COUNT)),
        }

    def record(
        self, seed: int, trial: int, start: tuple[np.ndarray, ...], out: dict[str, np.ndarray]
    ) -> dict[str, Any]:
        """sim.trial._record, from the loop's arrays."""
        spec, rules, ids = self.scenario.spec, self.rules, self.ids
        dt = spec.dt_s
        ro, tr = out["o_robot"], out["o_trial"]
        x0, y0, th0, _ = start
        arrived = [None if ro[i, 0] < 0 else int(ro[i, 0]) * dt for i in range(len(ids))]
        arrivals = [a for a in arrived if a is not None]
        success = len(arrivals) == len(arrived)
        time_s = max(arrivals) if success else spec.timeout_s
        rule_names = [*rules.ids, "(default)"]
        robots: dict[str, dict[str, Any]] = {}
        for i, rid in enumerate(ids):
            events: list[dict[str, Any]] = []
            issued = 0
            for e in out["o_events"][i, : ro[i, 5]]:
                tick, until, reason, against, ticks, k = (int(v) for v in e)
                events.append(
                    {
                        "t_s": round(tick * dt, 6),
                        "until_s": None if until < 0 else round(until * dt, 6),
                        "reason": _render(reason, against, out["o_predicted"][i, len(events)],
                                          (k + 1) * dt, ids),
                    }
                )  # fmt: skip
                issued += max(1, math.ceil(round(ticks * dt / spec.stop_hold_s, 9)))
            action_ticks = {
                ACTIONS[a].value: int(c) for a, c in enumerate(out["o_actions"][i]) if c
            }
            rule_ticks = {rule_names[k]: int(c) for k, c in enumerate(out["o_rules"][i]) if c}
            pose, arrival = out["o_pose"][i], arrived[i]
            robots[rid] = {
                "arrived": arrival is not None,
                "arrival_s": None if arrival is None else round(arrival, 6),
                "path": "recovery" if ro[i, 1] else "default",
                "final_pose": [round(float(v), 6) for v in pose],
                "initial_pose": [round(float(x0[i]), 6), round(float(y0[i]), 6),
                                 round(float(th0[i]), 6)],
                "last_action": ACTIONS[ro[i, 2]].value,
                "last_rule": None if ro[i, 3] < 0 else rules.ids[ro[i, 3]],
                "stopped_s": round(int(ro[i, 4]) * dt, 6),
                "stop_events": events,
                "stops": issued,
                "action_s": {a: round(c * dt, 6) for a, c in sorted(action_ticks.items())},
                "rule_ticks": dict(sorted(rule_ticks.items())),
            }  # fmt: skip
        both, admitted = _t(tr[1], dt), _t(tr[3], dt)
        conflict: str | None = None
        multi = self.scenario.site.multi_zone  # (Metrics._zone: of several, zone by zone)
        name_b, name_a = (
            (f"zone '{self.zone_ids[tr[8]]}'", f"zone '{self.zone_ids[tr[9]]}'")
            if multi
            else ("the zone", "the zone")
        )
        if both is not None and (admitted is None or (tr[1], tr[8]) <= (tr[3], tr[9])):
            conflict = f"both inside {name_b}: {', '.join(_names(tr[2], ids))}"
        elif admitted is not None:
            conflict = f"admitted to {name_a} without a yield: {', '.join(_names(tr[4], ids))}"
        conflict_at = min(t for t in (both, admitted) if t is not None) if conflict else None
        return {
            "scenario": self.scenario.name,
            "method": rules.name,
            "seed": seed,
            "trial": trial,
            "success": success,
            "time_s": round(time_s, 6),
            "min_distance_m": round(float(out["o_min"][0]), 6),
            "stop_events": sum(len(r["stop_events"]) for r in robots.values()),
            "stopped_s": round(sum(r["stopped_s"] for r in robots.values()), 6),
            "stops": sum(r["stops"] for r in robots.values()),
            "conflict": int(conflict_at is not None),
            "conflict_at_s": None if conflict_at is None else round(conflict_at, 6),
            "conflict_reason": conflict,
            "both_inside_at_s": None if both is None else round(both, 6),
            "admitted_at_s": None if admitted is None else round(admitted, 6),
            "deadlock_at_s": None if tr[7] < 0 else round(int(tr[7]) * dt, 6),
            "deadlocks_detected": int(tr[5]),
            "deadlocks_resolved": int(tr[6]),
            "deadlocks": [
                self._episode(ep, dt) for ep in out["o_episodes"][: min(int(tr[5]), MAX_LOGGED)]
            ],
            "ticks": int(tr[0]),
            "robots": robots,
        }

    def _episode(self, ep: np.ndarray, dt: float) -> dict[str, Any]:
        """sa_rules.liveness.Episode.record."""
        ids, n = self.ids, len(self.ids)
        kind, members, tick, until, how, who = (int(v) for v in ep[:6])
        if until < 0:
            resolved_by: list[str] = []
        elif how == HOW_PROGRESS:
            resolved_by = [f"{ids[who]}: progress"]
        elif how == HOW_MEMBERS:
            names = [*self.rules.ids]
            resolved_by = [
                f"{ids[m]}: {ACTIONS[ep[6 + m]].value} "
                f"({names[ep[6 + n + m]] if ep[6 + n + m] >= 0 else 'default'})"
                for m in range(n)
                if who >> m & 1
            ]
        else:
            resolved_by = ["graph changed"]
        return {
            "t_s": round(tick * dt, 6),
            "kind": "cycle" if kind == EP_CYCLE else "no progress",
            "members": _names(members, ids),
            "resolved_s": None if until < 0 else round(until * dt, 6),
            "resolved_by": resolved_by,
        }


def _names(mask: int, ids: list[str]) -> list[str]:
    return [rid for i, rid in enumerate(ids) if int(mask) >> i & 1]


def _t(tick: int, dt: float) -> float | None:
    return None if tick < 0 else int(tick) * dt


def _render(reason: int, against: int, predicted: float, in_s: float, ids: list[str]) -> str:
    """safety.Verdict.render."""
    if reason == STOP_ROBOT:
        who = ids[against]
    else:
        who = f"obstacle[{against}]" if reason == STOP_OBSTACLE else "workspace wall"
    what = "distance" if reason == STOP_ROBOT else "clearance"
    return f"replaced by stop: {who} {what} {float(predicted):.2f} m in {in_s:.1f} s"


_NO_PLANS = (np.zeros((0, 4)), np.zeros((0, 1, 2)), np.zeros(0, np.int64))


class Plans:
    """The detours planned for one trial so far, as the loop reads them: per plan, its key
    (robot, x, y, active waypoint), its waypoints and their number (-1: no plan could be
    made). sim.world.Body.plan's ``plan_detour``, for the loop's requests."""

    def __init__(self, cell: Cell) -> None:
        self.cell, self.n = cell, 0
        if not cell.may_plan:
            self.key, self.path, self.len = _NO_PLANS
            return
        self.key = np.zeros((MAX_PLANS, 4))
        self.path = np.zeros((MAX_PLANS, cell.paths.shape[2], 2))
        self.len = np.zeros(MAX_PLANS, np.int64)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.key[: self.n], self.path[: self.n], self.len[: self.n]

    def add(self, request: np.ndarray) -> bool:
        """Plan the loop's request (robot, x, y, active waypoint); False when there is no
        room left for it."""
        if self.n == len(self.key):
            return False
        i, x, y, wp = int(request[0]), float(request[1]), float(request[2]), int(request[3])
        spec = self.cell.scenario.spec
        route = [(x, y), *spec.robots[i].default_path[wp:]]
        plan = plan_detour(self.cell.scenario.site, route, spec.controller.tracking_margin_m)
        k = self.n
        self.key[k] = i, x, y, wp
        if plan.path is None:
            self.len[k] = -1
        else:
            if len(plan.path) > self.path.shape[1]:
                return False
            self.path[k, : len(plan.path)] = plan.path
            self.len[k] = len(plan.path)
        self.n += 1
        return True
