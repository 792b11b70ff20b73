"""The vocabulary of rule conditions: every field a rule can read, its type and meaning.

A rule reads the situation from the deciding robot's point of view: ``self.*`` (the robot),
``other.*`` (the other robot that matters most to it, see :func:`important_others`),
``others.*`` (aggregates over every other robot), ``zone.*`` (the shared zone),
``projection.*`` (what the projection of this robot's requested motion found) and
``deadlock.*`` (the deadlock it is part of, if any). The pydantic models below are the
declaration — the condition checker, ``sa-rules schema`` and the docs read types and
descriptions from them — while at run time the facts are a flat ``{"self.zone.inside": ...}``
mapping built by :func:`build_facts`, with one generated function for the paths a rule set
reads (see :func:`fact_builder`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Container, Mapping, Sequence
from enum import Enum
from functools import lru_cache
from itertools import count
from types import MappingProxyType
from typing import Any, NamedTuple

from pydantic import BaseModel, Field

from sa_rules.common import Action, ArmState, StationKind, TaskPhase
from sa_rules.errors import did_you_mean
from sa_rules.geometry import distance_to_polyline, polyline_length
from sa_rules.motion import new_tuple
from sa_rules.perception import route_of
from sa_rules.state import LivenessState, Site, SituationState


class RobotZoneFacts(BaseModel):
    """The robot and *the zone*: this robot's zone (for ``other.zone.*`` too: the other robot
    and the deciding robot's zone). A robot's zone is the one it is in; else the first its
    remaining route enters; else the nearest. A scenario of one zone has just that one."""

    inside: bool = Field(description="The robot is inside the shared zone (rectangle test).")
    approaching: bool = Field(
        description="Outside the zone, within its approach distance, and the remaining route enters it."
    )
    on_route: bool = Field(description="The remaining route enters (or starts in) the zone.")
    distance_m: float = Field(ge=0, description="D_i: distance to the zone, 0 inside.")
    admitted: bool = Field(
        description="The zone admits the robot: it is inside, or it claims the zone (approaching, "
        "not backing off, letting no robot pass first) and is among the first `capacity` "
        "claimants of the queue (robots inside first, then the approaching ones by rank). Of "
        "several zones: and every zone of its chain (see exit_clear) has room for it too.",
    )
    exit_clear: bool = Field(
        description="Every zone its route enters right after this one (less than two footprint "
        "radii after leaving the one before: it cannot wait between them) can admit it, at its "
        "turn in the queue: the 'don't block the box' fact. True with no such zone (always, "
        "with one zone).",
    )


class RouteFacts(BaseModel):
    blocked: bool = Field(
        description="An obstacle box (inflated by the footprint) lies on the remaining route."
    )
    obstacles: int = Field(ge=0, description="How many obstacle boxes lie on the remaining route.")
    has_recovery: bool = Field(
        description="The robot has a recovery path: the scenario's, or else a detour planned "
        "around the obstacles on its remaining route (sa_rules.planning)."
    )
    on_recovery: bool = Field(
        description="The robot is following its recovery path (drawn or planned)."
    )
    goal_in_way: int = Field(
        ge=0,
        description="How many robots still driving this one lets pass first because, parked at "
        "its goal, it would be in their way (its goal inside the zone their route enters, or "
        "beside their route); of two robots each in the other's way so, the higher-ranked goes "
        "first. While it lets any pass it does not claim the zone.",
    )
    remaining_m: float = Field(ge=0, description="Length of the remaining route.")
    waypoints_left: int = Field(ge=0, description="Waypoints left in the active sequence.")


class TaskFacts(BaseModel):
    """The robot's task: a shift's (sim.shift); in a trial, phase ``none`` and zeros."""

    phase: TaskPhase = Field(
        description="none (no task), driving (to its next station), working (its arm works "
        "at a station: arm sensing) or waiting (done at a station, its next one not free)."
    )
    time_in_phase_s: float = Field(ge=0, description="How long it has been in that phase.")
    tasks_done: int = Field(ge=0, description="Tasks it has completed in the shift so far.")
    station: StationKind = Field(
        description="What its task's next station is for (the one it drives to, works at or "
        "waits for): sensing, pick or place; none without a task."
    )


class RobotFacts(BaseModel):
    index: int = Field(ge=1, description="1-based order in the scenario: robot 1, robot 2, ...")
    x_m: float
    y_m: float
    heading_rad: float
    v_mps: float = Field(description="Linear velocity executed last tick.")
    omega_radps: float = Field(description="Angular velocity executed last tick.")
    distance_m: float = Field(ge=0, description="Distance between self and other (0 for self).")
    loaded: bool = Field(description="L_i = 1.")
    load: int = Field(ge=0, le=1, description="L_i: 1 if loaded, else 0.")
    arm: ArmState = Field(description="A_i: manipulator state.")
    urgency: float = Field(ge=0, le=1, description="Q_i: task urgency.")
    at_goal: bool
    action: Action = Field(description="The action executed last tick.")
    score: float = Field(description="Priority score P_i = αL + βQ − γD − δC.")
    has_priority: bool = Field(description="The robot ranks first (rank 1).")
    rank: int = Field(
        ge=1,
        description="Place in the priority order over all robots, 1 first: a robot beats another "
        "with a higher P_i, or within the tie margin with a lower index; robots are ordered by "
        "how many others they beat, then by index.",
    )
    queue_position: int = Field(
        ge=0,
        description="0 when admitted to the zone or not claiming it; else how many places from "
        "admission it is in the zone's queue (1: next).",
    )
    in_deadlock: bool = Field(
        description="Member of a deadlock detected last tick: a cycle in the wait-for graph "
        "(every member held by the next), or no progress by any robot for the deadlock time."
    )
    blocked_by: int = Field(
        ge=0,
        description="Index of the highest-ranked robot this one was held by last tick (0: none).",
    )
    blocking: int = Field(ge=0, description="How many robots were held by this one last tick.")
    held_s: float = Field(
        ge=0,
        description="How long the robot has been held without a break: waiting, yielding, or "
        "stopped by the safety filter.",
    )
    zone: RobotZoneFacts
    route: RouteFacts
    task: TaskFacts


class ProjectionFacts(BaseModel):
    robot_conflict: bool = Field(description="Predicted distance to a robot below d_min, closing.")
    conflicts: int = Field(
        ge=0, description="How many robots robot_conflict or standing_conflict is with."
    )
    standing_conflict: bool = Field(
        description="The requested motion closes within d_min of where another robot stands "
        "now: were that robot to stop, the safety filter would stop this one."
    )
    obstacle_conflict: bool = Field(description="Predicted entry into an inflated obstacle box.")
    zone_conflict: bool = Field(description="Predicted simultaneous occupancy of the shared zone.")
    min_distance_m: float = Field(ge=0, description="Smallest predicted distance to another robot.")
    cost: float = Field(ge=0, le=3, description="C_i: number of predicted conflicts (0–3).")


class SharedZoneFacts(BaseModel):
    occupied: bool = Field(description="At least one robot is inside the zone.")
    occupants: int = Field(ge=0, description="How many robots are inside the zone.")
    capacity: int = Field(ge=1, description="How many robots the zone admits at once.")


class OthersFacts(BaseModel):
    count: int = Field(ge=1, description="How many other robots there are.")
    any_inside: bool = Field(description="Another robot is inside the zone.")
    approaching: int = Field(ge=0, description="How many other robots approach the zone.")
    nearest_m: float = Field(ge=0, description="Distance to the nearest other robot.")


class DeadlockFacts(BaseModel):
    members: int = Field(
        ge=0, description="How many robots the deadlock this robot is in has (0: none)."
    )
    lowest_rank: int = Field(
        ge=0,
        description="The rank of the member that gives way: the lowest-priority member not "
        "admitted to the zone (a robot admitted to the zone inherits the priority of those "
        "waiting for it), or the lowest of all when every member is admitted; 0: no deadlock.",
    )


NAMESPACES: dict[str, type[BaseModel]] = {
    "self": RobotFacts,
    "other": RobotFacts,
    "others": OthersFacts,
    "zone": SharedZoneFacts,
    "projection": ProjectionFacts,
    "deadlock": DeadlockFacts,
}


def _flatten(model: type[BaseModel], prefix: str) -> dict[str, tuple[type[Any], str]]:
    out: dict[str, tuple[type[Any], str]] = {}
    for name, info in model.model_fields.items():
        t: Any = info.annotation
        if isinstance(t, type) and issubclass(t, BaseModel):
            out.update(_flatten(t, f"{prefix}{name}."))
        else:
            out[prefix + name] = (t, info.description or "")
    return out


FIELDS: dict[str, tuple[type[Any], str]] = {
    path: spec
    for ns, model in NAMESPACES.items()
    for path, spec in _flatten(model, ns + ".").items()
}
"""Every readable path → (type, description)."""
FIELD_TYPES: dict[str, type] = {path: t for path, (t, _) in FIELDS.items()}


def _bounds(model: type[BaseModel], prefix: str) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for name, info in model.model_fields.items():
        t: Any = info.annotation
        if isinstance(t, type) and issubclass(t, BaseModel):
            out.update(_bounds(t, f"{prefix}{name}."))
            continue
        lo, hi = -math.inf, math.inf
        for m in info.metadata:
            if getattr(m, "ge", None) is not None:
                lo = float(m.ge)
            if getattr(m, "le", None) is not None:
                hi = float(m.le)
        if (lo, hi) != (-math.inf, math.inf):
            out[prefix + name] = (lo, hi)
    return out


FIELD_RANGES: dict[str, tuple[float, float]] = {
    path: bounds
    for ns, model in NAMESPACES.items()
    for path, bounds in _bounds(model, ns + ".").items()
}
"""The declared range [lo, hi] of the number fields that have one (``check`` reads it to
tell a divisor that can be 0 from one that cannot)."""

_ROBOT_KEYS = [p[len("self.") :] for p in FIELDS if p.startswith("self.")]
_BACK_OFF = Action.BACK_OFF


class Score(NamedTuple):
    """P_i and its terms: ``total = load + urgency - distance - conflict``."""

    load: float
    urgency: float
    distance: float
    conflict: float
    total: float


def score(weights: Any, load: float, urgency: float, distance: float, cost: float) -> Score:
    a, b, g, d = (
        weights.alpha * load,
        weights.beta * urgency,
        weights.gamma * distance,
        weights.delta * cost,
    )
    return new_tuple(Score, (a, b, g, d, a + b - g - d))


class Context(NamedTuple):
    """What comprehension worked out for every robot this tick, before the rules run."""

    scores: dict[str, Score]
    rank: dict[str, int]
    claimants: Sequence[str]
    """The zone's queue: robots inside first, then those approaching it (not backing off, not
    letting another pass first), each by rank (of several zones: empty, see ``claims``)."""
    admitted: frozenset[str]
    queue: Mapping[str, int]
    """Queue position of each claimant not admitted (1: next)."""
    other: dict[str, str]
    """The robot ``other.*`` means, for each robot."""
    defers: Mapping[str, list[str]]
    """The robots each robot lets pass first (see RouteFacts.goal_in_way)."""
    blocked_by: Mapping[str, int]
    """Per robot held last tick: the index of the highest-ranked robot holding it."""
    lowest: Mapping[str, int]
    """Per robot in a deadlock: deadlock.lowest_rank."""
    claims: Mapping[str, Sequence[str]]
    """Of several zones: per robot, the queue of its zone (robots inside first, then those
    inside a zone chained to it, then the claimants by rank); empty with one zone."""
    exit_clear: Container[str]
    """The robots whose chained zones have room for them (with one zone: every robot)."""


_NOBODY: frozenset[str] = frozenset()
_EMPTY: Mapping[str, Any] = MappingProxyType({})
"""What a context leaves empty, shared (read-only) rather than made afresh each tick."""


class _Everyone:
    """A container that holds every robot: exit_clear with one zone."""

    def __contains__(self, rid: object) -> bool:
        return True


EVERYONE: Container[str] = _Everyone()

_NO_LIVENESS = LivenessState.build(
    {"edges": [], "held_s": {}, "deadlocks": [], "holders": {}, "blocking": {}, "membership": {}}
)


def beats(
    state: SituationState, scores: dict[str, Score], tie_margin: float, i: str, j: str
) -> bool:
    """Robot ``i`` beats ``j``: a higher score, or within ``tie_margin`` a lower index."""
    pi, pj = scores[i].total, scores[j].total
    if abs(pi - pj) <= tie_margin:
        return state.robots[i].index < state.robots[j].index
    return pi > pj


def ranks(state: SituationState, scores: dict[str, Score], tie_margin: float) -> dict[str, int]:
    """The priority order over all robots, 1 first: by how many others each beats (see
    :func:`beats`), then by index. A total order even where the pairwise rule is not
    transitive; with two robots, the winner of the pair ranks first."""
    return _ranks(state, list(state.robots), scores, tie_margin)


def _ranks(
    state: SituationState, ids: list[str], scores: dict[str, Score], tie_margin: float
) -> dict[str, int]:
    if len(ids) == 2:
        a, b = ids
        return {a: 1, b: 2} if beats(state, scores, tie_margin, a, b) else {a: 2, b: 1}
    wins = {i: sum(beats(state, scores, tie_margin, i, j) for j in ids if j != i) for i in ids}
    order = sorted(ids, key=lambda i: (-wins[i], state.robots[i].index))
    return {rid: k + 1 for k, rid in enumerate(order)}


def nearest_other(state: SituationState, rid: str) -> str:
    """The nearest other robot (ties: the lower index)."""
    others = [o for o in state.robots if o != rid]
    if len(others) == 1:
        return others[0]
    me = state.robots[rid].pose
    return min(
        others,
        key=lambda o: (
            math.hypot(state.robots[o].pose.x - me.x, state.robots[o].pose.y - me.y),
            state.robots[o].index,
        ),
    )


def context(
    state: SituationState,
    scores: dict[str, Score],
    tie_margin: float,
    queue: bool = True,
    site: Site | None = None,
) -> Context:
    """Ranks, the zone's queue, whom ``other.*`` means and the liveness facts, for every robot.

    Without ``queue`` (a two-robot tick whose rules read nothing of the queue) the queue is
    left empty: with two robots ``other`` needs none of it. ``site`` orders the queue: how
    close to a route a standing robot is in the way (d_min), who would park in whose way
    (without it: nobody is in anybody's).
    """
    robots, z = state.robots, state.zone
    ids = list(robots)
    rank = _ranks(state, ids, scores, tie_margin)
    two = len(ids) == 2
    lv = state.liveness
    if two and not queue and lv is None:  # what the rest makes of such a tick
        a, b = ids
        return new_tuple(
            Context,
            (scores, rank, (), _NOBODY, _EMPTY, {a: b, b: a}, _EMPTY, _EMPTY, _EMPTY, _EMPTY,
             EVERYONE),
        )  # fmt: skip
    claimants: Sequence[str] = ()
    admitted: frozenset[str] = _NOBODY
    queue_at: Mapping[str, int] = _EMPTY
    defers: dict[str, list[str]] = {}
    claims: Mapping[str, Sequence[str]] = _EMPTY
    exit_clear: Container[str] = EVERYONE
    if state.zones is not None:
        defers = _defers(state, rank)
        admitted, queue_at, claims, exit_clear = site_queue(state, rank, defers, site)
    elif queue or not two:
        # (loops, not comprehensions: a comprehension is a call, and these are of a robot or two)
        by_rank = rank.__getitem__
        defers = _defers(state, rank)
        inside = z.inside
        inside = sorted(inside, key=by_rank) if len(inside) > 1 else list(inside)
        waiting = []
        for r in z.approaching:
            if robots[r].action is not _BACK_OFF and r not in defers:
                waiting.append(r)
        if len(waiting) > 1:
            waiting.sort(key=by_rank)
        if len(waiting) > 1 and site is not None:
            # First those robots no other one, waiting where it is, is in the way of; when each
            # is in another's way, first one whose goal is not beside the others' routes.
            clear = [r for r in waiting if not _stands_in_way(state, r, waiting, site.d_min_m)]
            if not clear:
                parks = site.parks_in_way
                clear = [r for r in waiting if not set(parks.get(r, ())) & set(waiting)][:1]
            waiting = clear + [r for r in waiting if r not in clear]
        claimants = inside + waiting
        places = z.capacity
        if places < len(inside):
            places = len(inside)
        admitted = frozenset(claimants[:places])
        if len(claimants) > places:
            queue_at = dict(zip(claimants[places:], count(1)))
    if two:
        a, b = ids
        other = {a: b, b: a}
    else:
        other = important_others(state, rank, claimants, claims)
    blocked_by: Mapping[str, int] = _EMPTY
    lowest: Mapping[str, int] = _EMPTY
    if lv is not None and lv.holders:
        blocked_by = {}
        for rid, hs in lv.holders.items():
            blocked_by[rid] = robots[hs[0] if len(hs) == 1 else min(hs, key=rank.__getitem__)].index
    if lv is not None and lv.membership:
        lowest = {}
        for rid, d in lv.membership.items():
            gives_way = [m for m in d.members if m not in admitted] or d.members
            lowest[rid] = max(rank[m] for m in gives_way)
    return new_tuple(
        Context,
        (scores, rank, claimants, admitted, queue_at, other, defers, blocked_by, lowest, claims,
         exit_clear),
    )  # fmt: skip


def _defers(state: SituationState, rank: dict[str, int]) -> dict[str, list[str]]:
    """Per robot: the robots it lets pass first (see RouteFacts.goal_in_way)."""
    parked = state.obstacles.parked_in_way
    defers = {}
    for r, way in parked.items():  # (loops, not comprehensions: each is a call)
        lets_pass = []
        for o in way:
            if not (r in parked.get(o, ()) and rank[r] < rank[o]):
                lets_pass.append(o)
        if lets_pass:
            defers[r] = lets_pass
    return defers


def site_queue(
    state: SituationState,
    rank: dict[str, int],
    defers: Mapping[str, list[str]],
    site: Site | None,
) -> tuple[frozenset[str], dict[str, int], dict[str, list[str]], frozenset[str]]:
    """The queues of a site of several zones: (admitted, queue positions, each robot's queue,
    exit_clear).

    A robot is admitted to its zone only together with every zone chained after it (see
    ``SituationState.chains``): the claims are granted in one order — first the robots inside
    a zone, for the zones chained after theirs, then the robots approaching their zone (not
    backing off, not letting another pass first; within a zone, those no other waiting robot
    stands in the way of first), each group by rank — each claim granted when every zone it
    names has room left, a robot inside a zone taking its place there before any claim. So a
    robot never enters a zone it could not leave, and two robots never each hold a zone the
    other needs next (with zones that admit one robot at a time)."""
    zones, chains, robots = state.zones, state.chains, state.robots
    assert zones is not None and chains is not None and state.robot_zone is not None
    own = {rid: z.id for rid, z in state.robot_zone.items()}
    room = {zid: z.capacity for zid, z in zones.items()}
    queues: dict[str, list[str]] = {zid: [] for zid in zones}
    inside_any: list[str] = []
    for zid, z in zones.items():
        ins = sorted(z.inside, key=rank.__getitem__)
        queues[zid].extend(ins)
        room[zid] -= len(ins)
        inside_any.extend(ins)
    inside_any.sort(key=rank.__getitem__)
    committed = [(rid, chains[rid]) for rid in inside_any if chains[rid]]
    approaching: list[tuple[int, int, str, tuple[str, ...]]] = []
    for zid, z in zones.items():
        waiting = [
            r for r in z.approaching if robots[r].action is not _BACK_OFF and r not in defers
        ]
        waiting.sort(key=rank.__getitem__)
        if len(waiting) > 1 and site is not None:
            clear = [r for r in waiting if not _stands_in_way(state, r, waiting, site.d_min_m)]
            waiting = clear + [r for r in waiting if r not in clear]
        approaching.extend((k, rank[r], r, (zid, *chains[r])) for k, r in enumerate(waiting))
    approaching.sort()
    granted: set[str] = set(inside_any)
    exit_clear = {rid for rid in robots if not chains[rid]}
    needs: dict[str, tuple[str, ...]] = {}
    for rid, need in [*committed, *((r, need) for _, _, r, need in approaching)]:
        needs[rid] = need
        for zid in need:
            queues[zid].append(rid)
        if all(room[k] > 0 for k in (need if rid in granted else need[1:])):
            exit_clear.add(rid)  # (a robot inside needs only its chain)
        if all(room[k] > 0 for k in need):
            for k in need:
                room[k] -= 1
            granted.add(rid)
    queue_at: dict[str, int] = {}
    claims: dict[str, list[str]] = {}
    for rid in robots:
        queue = queues[own[rid]]
        if rid not in needs:
            claims[rid] = queue
            continue
        ahead: list[str] = []
        for zid in dict.fromkeys((own[rid], *needs[rid])):
            q = queues[zid]
            if rid in q:
                ahead.extend(o for o in q[: q.index(rid)] if o not in ahead)
        after = queue[queue.index(rid) + 1 :] if rid in queue else []
        claims[rid] = [*ahead, rid, *(o for o in after if o not in ahead)]
        if rid not in granted:
            queue_at[rid] = 1 + sum(1 for o in ahead if o not in granted)
    return frozenset(granted), queue_at, claims, frozenset(exit_clear)


def _stands_in_way(state: SituationState, rid: str, waiting: list[str], d_min: float) -> bool:
    """Another of the ``waiting`` robots, where it stands now, is within ``d_min`` of the
    remaining route of ``rid`` ahead of it (closer to the route than to ``rid`` now)."""
    me = state.robots[rid]
    route = route_of(me)
    x, y = me.pose.x, me.pose.y
    for o in waiting:
        if o == rid:
            continue
        p = state.robots[o].pose
        d = distance_to_polyline(p.x, p.y, route)
        if d < d_min and d < math.hypot(p.x - x, p.y - y) - 1e-9:
            return True
    return False


def important_others(
    state: SituationState,
    rank: dict[str, int],
    claimants: Sequence[str],
    claims: Mapping[str, Sequence[str]] = _EMPTY,
) -> dict[str, str]:
    """The robot that matters most to each robot: the highest-ranked one it is predicted to
    collide with; else, when it is in the zone's queue, the robot at the head of the queue
    (at the head itself: the next in line); else the nearest."""
    conflicts = state.conflicts.robots if state.conflicts is not None else None
    out = {}
    for rid in state.robots:
        with_ = conflicts[rid].conflicts_with if conflicts is not None else ()
        if claims:
            claimants = claims[rid]
        if with_:
            out[rid] = min(with_, key=rank.__getitem__)
        elif rid in claimants and len(claimants) > 1:
            out[rid] = claimants[1] if claimants[0] == rid else claimants[0]
        else:
            out[rid] = nearest_other(state, rid)
    return out


ROBOT_FACTS: dict[str, str] = {
    "index": "{R}.index",
    "x_m": "{R}.pose.x",
    "y_m": "{R}.pose.y",
    "heading_rad": "{R}.pose.theta",
    "v_mps": "{R}.velocity.v",
    "omega_radps": "{R}.velocity.omega",
    "distance_m": "{DISTANCE}",
    "loaded": "{R}.load == 1",
    "load": "{R}.load",
    "arm": "{R}.arm",
    "urgency": "{R}.urgency",
    "at_goal": "{R}.at_goal",
    "action": "{R}.action",
    "score": "c.scores[{ID}].total",
    "has_priority": "c.rank[{ID}] == 1",
    "rank": "c.rank[{ID}]",
    "queue_position": "c.queue.get({ID}, 0)",
    "in_deadlock": "{ID} in lv.membership",
    "blocked_by": "c.blocked_by.get({ID}, 0)",
    "blocking": "lv.blocking.get({ID}, 0)",
    "held_s": "lv.held_s.get({ID}, 0.0)",
    "zone.inside": "{ID} in z.inside",
    "zone.approaching": "{ID} in z.approaching",
    "zone.on_route": "{ID} in z.on_route",
    "zone.distance_m": "z.distance_m[{ID}]",
    "zone.admitted": "{ID} in c.admitted{SAME_ZONE}",
    "zone.exit_clear": "{ID} in c.exit_clear",
    "route.blocked": "bool(st.obstacles.on_route[{ID}])",
    "route.obstacles": "len(st.obstacles.on_route[{ID}])",
    "route.has_recovery": "{R}.has_recovery",
    "route.on_recovery": "{R}.on_recovery",
    "route.goal_in_way": "len(c.defers.get({ID}, ()))",
    "route.remaining_m": "polyline_length(route_of({R}))",
    "route.waypoints_left": "len({R}.waypoints)",
    "task.phase": "{R}.task.phase",
    "task.time_in_phase_s": "{R}.task.time_in_phase_s",
    "task.tasks_done": "{R}.task.tasks_done",
    "task.station": "{R}.task.station",
}
"""How each ``self.*`` / ``other.*`` fact is read off S_t: an expression over the robot's
observation ``R`` and its id ``ID``, the tick's :class:`Context` ``c``, the zone state ``z``
and the state ``st`` (its robots: ``robots``)."""
assert list(ROBOT_FACTS) == _ROBOT_KEYS, "ROBOT_FACTS must list every RobotFacts field in order"
_ROLES = {
    "self": {"R": "me", "ID": "rid", "DISTANCE": "0.0", "SAME_ZONE": ""},
    "other": {
        "R": "it",
        "ID": "oid",
        "DISTANCE": "hypot(it.pose.x - me.pose.x, it.pose.y - me.pose.y)",
        "SAME_ZONE": " and (zs is None or zs[oid] is z)",
    },
}
SHARED_FACTS = {
    "zone": {"occupied": "z.occupied", "occupants": "len(z.inside)", "capacity": "z.capacity"},
    "others": {
        "count": "len(robots) - 1",
        "any_inside": "len(z.inside) > (rid in z.inside)",
        "approaching": "len(z.approaching) - (rid in z.approaching)",
        "nearest_m": "min(hypot(o.pose.x - me.pose.x, o.pose.y - me.pose.y) "
        "for o in robots.values() if o is not me)",
    },
    "deadlock": {
        "members": "len(lv.membership[rid].members) if rid in lv.membership else 0",
        "lowest_rank": "c.lowest.get(rid, 0)",
    },
    "projection": {
        name: "len(p.conflicts_with)" if name == "conflicts" else f"p.{name}"
        for name in ProjectionFacts.model_fields
    },
}
PROJECTION_PATHS = frozenset(f"projection.{name}" for name in SHARED_FACTS["projection"])
QUEUE_PATHS = frozenset({"self.zone.admitted", "self.queue_position"})
"""The facts that say a robot is held by the zone's queue (see Rule.blames)."""
QUEUE_FACTS = frozenset(
    f"{role}.{name}"
    for role in ("self", "other")
    for name in ("zone.admitted", "queue_position", "route.goal_in_way")
)
"""The facts that need the zone's queue worked out."""
DEADLOCK_FACTS = frozenset(
    {"self.in_deadlock", "other.in_deadlock", "deadlock.members", "deadlock.lowest_rank"}
)
"""The facts that read the deadlocks (a stall is one too, detected only after a while)."""
HELD_FACTS = frozenset({"self.held_s", "other.held_s"})
"""The facts that change while everything stands still."""
LIVENESS_FACTS = (
    DEADLOCK_FACTS
    | HELD_FACTS
    | {f"{role}.{name}" for role in ("self", "other") for name in ("blocked_by", "blocking")}
)
"""The facts that read the wait-for graph."""


def _expression(path: str) -> str:
    ns, _, name = path.partition(".")
    if ns in _ROLES:
        return ROBOT_FACTS[name].format(**_ROLES[ns])
    return SHARED_FACTS[ns][name]


@lru_cache(maxsize=64)
def fact_builder(paths: frozenset[str] | None = None) -> Callable[..., dict[str, Any]]:
    """One generated function that builds the facts ``paths`` (default: all) of one robot.

    Its source is the expressions above (ours, not a rule file's: a path only selects one)
    for the selected paths, in :data:`FIELDS` order, so that a rule set that reads ten facts
    pays for ten attribute reads and no more.
    """
    selected = [p for p in FIELDS if paths is None or p in paths]
    entries = ", ".join(f"{p!r}: {_expression(p)}" for p in selected)
    source = (
        "def build(st, rid, oid, c):\n"
        "    robots = st.robots\n"
        "    me, it, zs = robots[rid], robots[oid], st.robot_zone\n"
        "    z = st.zone if zs is None else zs[rid]\n"
        + ("    p = st.conflicts.robots[rid]\n" if PROJECTION_PATHS.intersection(selected) else "")
        + ("    lv = st.liveness or NONE\n" if LIVENESS_FACTS.intersection(selected) else "")
        + f"    return {{{entries}}}\n"
    )
    namespace: dict[str, Any] = {
        "__builtins__": {"len": len, "bool": bool, "min": min},
        "hypot": math.hypot,
        "polyline_length": polyline_length,
        "route_of": route_of,
        "NONE": _NO_LIVENESS,
    }
    exec(compile(source, "<sa_rules.facts builder>", "exec"), namespace)  # noqa: S102 - our source
    return namespace["build"]


def build_facts(
    state: SituationState, ctx: Context, paths: frozenset[str] | None = None
) -> dict[str, dict[str, Any]]:
    """The fact mapping each robot's rules read this tick: ``paths`` only (default: all).

    A rule set reads a handful of the facts; building only those (``RuleSet.reads``) is most
    of what this stage costs.
    """
    assert state.conflicts is not None or (paths is not None and not paths & PROJECTION_PATHS), (
        "project() must run before projection facts are built"
    )
    build = fact_builder(paths)
    other = ctx.other
    return {rid: build(state, rid, other[rid], ctx) for rid in state.robots}


def default_facts(overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """A neutral fact mapping (robots far from the zone, nothing predicted) with ``overrides``.

    Rule unit tests give only the facts that matter: ``default_facts({"self.loaded": True})``.
    """
    base: dict[str, Any] = {}
    enums: dict[type[Enum], Enum] = {
        ArmState: ArmState.SAFE_LOCOMOTION,
        Action: Action.PROCEED,
        TaskPhase: TaskPhase.NONE,
        StationKind: StationKind.NONE,
    }
    for path, (t, _) in FIELDS.items():
        if t is bool:
            base[path] = False
        elif isinstance(t, type) and issubclass(t, Enum):
            base[path] = enums[t]
        else:
            base[path] = t(0)
    base.update(
        {
            "self.index": 1,
            "other.index": 2,
            "self.rank": 1,
            "other.rank": 2,
            "self.zone.distance_m": 2.0,
            "other.zone.distance_m": 2.0,
            "zone.capacity": 1,
            "others.count": 1,
            "others.nearest_m": 2.0,
        }
    )
    base.update({"other.distance_m": 2.0, "projection.min_distance_m": 2.0})
    for path, value in (overrides or {}).items():
        if path not in FIELDS:
            raise KeyError(f"unknown fact '{path}'{did_you_mean(path, list(FIELDS))}")
        t = FIELDS[path][0]
        base[path] = t(value) if isinstance(t, type) and issubclass(t, Enum) else value
    return base


class Relation(NamedTuple):
    """One relation the engine keeps between two robots' views of one two-robot situation
    (robot A's facts ``a``, robot B's ``b``; each robot is the other's ``other``)."""

    kind: str
    """view: ``left`` is a condition (the rules' language) that holds in each view;
    mirror: ``a[left] == b[right]`` and ``b[left] == a[right]``;
    same: ``a[left] == b[left]``; distinct: ``a[left] != b[left]``;
    count: ``a[left]`` is how many of the two robots have their own ``right[0]`` true;
    at_most: how many have their own ``left`` true is at most the largest of ``a[right...]``."""
    left: str
    right: tuple[str, ...] = ()
    note: str = ""


PAIR_RELATIONS: tuple[Relation, ...] = (
    Relation("view", "others.count == 1", note="a two-robot situation: each is the other's other"),
    *(
        Relation(
            "mirror",
            f"other.{name}",
            (f"self.{name}",),
            "this robot's other.* is that one's self.*",
        )
        for name in _ROBOT_KEYS
        if name != "distance_m"
    ),
    Relation("view", "self.distance_m == 0", note="distance_m is 0 for self"),
    Relation("same", "other.distance_m", note="the distance between them, both ways (hypot)"),
    Relation("view", "others.nearest_m == other.distance_m", note="the one other is the nearest"),
    Relation("view", "others.any_inside == other.zone.inside"),
    Relation(
        "view", "others.approaching <= 1 and (others.approaching == 1) == other.zone.approaching"
    ),
    Relation("distinct", "self.index", note="indices are distinct"),
    Relation("distinct", "self.rank", note="ranks are a total order"),
    Relation(
        "view", "self.rank <= 2 and self.index <= 2", note="two robots: ranks and indices 1, 2"
    ),
    Relation("view", "self.has_priority == (self.rank == 1)"),
    Relation("view", "self.loaded == (self.load == 1)"),
    Relation("same", "zone.capacity"),
    Relation("same", "zone.occupants"),
    Relation("same", "zone.occupied"),
    Relation("view", "zone.occupied == (zone.occupants > 0)"),
    Relation("count", "zone.occupants", ("self.zone.inside",), "the robots inside"),
    Relation(
        "view", "not self.zone.inside or self.zone.admitted", note="a robot inside is admitted"
    ),
    Relation(
        "at_most",
        "self.zone.admitted",
        ("zone.capacity", "zone.occupants"),
        "the zone admits its capacity, or the robots inside if more are",
    ),
)
"""The consistency between two robots' facts in one two-robot situation, declared once: the
pair properties of ``sa-rules verify`` assume exactly these (sa_rules.verify.pair_constraints),
and :func:`sa_rules.verify.pair_violations` checks them on a pair of fact mappings (for the
fuzzer). Not related: ``projection.*`` (each robot's projection of its own requested motion
against the other's intended one, not symmetric), ``deadlock.*``, ``self.queue_position``."""
