"""The vocabulary of rule conditions: every field a rule can read, its type and meaning.

A rule reads the situation from the deciding robot's point of view: ``self.*`` (the robot),
``other.*`` (the nearest other robot), ``zone.*`` (the shared zone) and ``projection.*`` (what
the projection of this robot's requested motion found). The pydantic models below are the
declaration — the condition checker, ``sa-rules schema`` and the docs read types and
descriptions from them — while at run time the facts are a flat ``{"self.zone.inside": ...}``
mapping built by :func:`build_facts`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import Enum
from functools import lru_cache
from operator import attrgetter
from typing import Any, NamedTuple

from pydantic import BaseModel, Field

from sa_rules.common import Action, ArmState
from sa_rules.errors import did_you_mean
from sa_rules.geometry import polyline_length
from sa_rules.perception import route_of
from sa_rules.state import SituationState


class RobotZoneFacts(BaseModel):
    inside: bool = Field(description="The robot is inside the shared zone (rectangle test).")
    approaching: bool = Field(
        description="Outside the zone, within its approach distance, and the remaining route enters it."
    )
    on_route: bool = Field(description="The remaining route enters (or starts in) the zone.")
    distance_m: float = Field(description="D_i: distance to the zone, 0 inside.")


class RouteFacts(BaseModel):
    blocked: bool = Field(
        description="An obstacle box (inflated by the footprint) lies on the remaining route."
    )
    obstacles: int = Field(description="How many obstacle boxes lie on the remaining route.")
    has_recovery: bool = Field(description="The scenario gives this robot a recovery path.")
    on_recovery: bool = Field(description="The robot is following its recovery path.")
    remaining_m: float = Field(description="Length of the remaining route.")
    waypoints_left: int = Field(description="Waypoints left in the active sequence.")


class RobotFacts(BaseModel):
    index: int = Field(description="1-based order in the scenario: robot 1, robot 2, ...")
    x_m: float
    y_m: float
    heading_rad: float
    v_mps: float = Field(description="Linear velocity executed last tick.")
    omega_radps: float = Field(description="Angular velocity executed last tick.")
    distance_m: float = Field(description="Distance between self and other (0 for self).")
    loaded: bool = Field(description="L_i = 1.")
    load: int = Field(description="L_i: 1 if loaded, else 0.")
    arm: ArmState = Field(description="A_i: manipulator state.")
    urgency: float = Field(description="Q_i: task urgency.")
    at_goal: bool
    action: Action = Field(description="The action executed last tick.")
    score: float = Field(description="Priority score P_i = αL + βQ − γD − δC.")
    has_priority: bool = Field(
        description="P_i is the highest score (within the tie margin, the lower index wins)."
    )
    zone: RobotZoneFacts
    route: RouteFacts


class ProjectionFacts(BaseModel):
    robot_conflict: bool = Field(description="Predicted distance to a robot below d_min, closing.")
    obstacle_conflict: bool = Field(description="Predicted entry into an inflated obstacle box.")
    zone_conflict: bool = Field(description="Predicted simultaneous occupancy of the shared zone.")
    min_distance_m: float = Field(description="Smallest predicted distance to another robot.")
    cost: float = Field(description="C_i: number of predicted conflicts (0–3).")


class SharedZoneFacts(BaseModel):
    occupied: bool = Field(description="At least one robot is inside the zone.")
    occupants: int = Field(description="How many robots are inside the zone.")


NAMESPACES: dict[str, type[BaseModel]] = {
    "self": RobotFacts,
    "other": RobotFacts,
    "zone": SharedZoneFacts,
    "projection": ProjectionFacts,
}


def _flatten(model: type[BaseModel], prefix: str) -> dict[str, tuple[type, str]]:
    out: dict[str, tuple[type, str]] = {}
    for name, info in model.model_fields.items():
        t: Any = info.annotation
        if isinstance(t, type) and issubclass(t, BaseModel):
            out.update(_flatten(t, f"{prefix}{name}."))
        else:
            out[prefix + name] = (t, info.description or "")
    return out


FIELDS: dict[str, tuple[type, str]] = {
    path: spec
    for ns, model in NAMESPACES.items()
    for path, spec in _flatten(model, ns + ".").items()
}
"""Every readable path → (type, description)."""
FIELD_TYPES: dict[str, type] = {path: t for path, (t, _) in FIELDS.items()}

_ROBOT_KEYS = [p[len("self.") :] for p in FIELDS if p.startswith("self.")]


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
    return Score(a, b, g, d, a + b - g - d)


def priority_holders(
    state: SituationState, scores: dict[str, Score], tie_margin: float
) -> set[str]:
    """The robot(s) with priority: highest score; within ``tie_margin``, the lower index wins."""
    robots = state.robots
    holders = set()
    for i in robots:
        pi = scores[i].total
        for j in robots:
            if j == i:
                continue
            pj = scores[j].total
            beats = robots[i].index < robots[j].index if abs(pi - pj) <= tie_margin else pi > pj
            if not beats:
                break
        else:
            holders.add(i)
    return holders


def nearest_other(state: SituationState, rid: str) -> str:
    """The robot ``other.*`` refers to: the nearest one (ties: the lower index)."""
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


def _route_m(state: SituationState, rid: str) -> float:
    return polyline_length(route_of(state.robots[rid]))


RobotGetter = Callable[[SituationState, str, Score, bool], Any]
ROBOT_FACTS: dict[str, RobotGetter] = {
    "index": lambda st, rid, s, hp: st.robots[rid].index,
    "x_m": lambda st, rid, s, hp: st.robots[rid].pose.x,
    "y_m": lambda st, rid, s, hp: st.robots[rid].pose.y,
    "heading_rad": lambda st, rid, s, hp: st.robots[rid].pose.theta,
    "v_mps": lambda st, rid, s, hp: st.robots[rid].velocity.v,
    "omega_radps": lambda st, rid, s, hp: st.robots[rid].velocity.omega,
    "distance_m": lambda st, rid, s, hp: 0.0,  # for other.*, build_facts measures it
    "loaded": lambda st, rid, s, hp: st.robots[rid].load == 1,
    "load": lambda st, rid, s, hp: st.robots[rid].load,
    "arm": lambda st, rid, s, hp: st.robots[rid].arm,
    "urgency": lambda st, rid, s, hp: st.robots[rid].urgency,
    "at_goal": lambda st, rid, s, hp: st.robots[rid].at_goal,
    "action": lambda st, rid, s, hp: st.robots[rid].action,
    "score": lambda st, rid, s, hp: s.total,
    "has_priority": lambda st, rid, s, hp: hp,
    "zone.inside": lambda st, rid, s, hp: rid in st.zone.inside,
    "zone.approaching": lambda st, rid, s, hp: rid in st.zone.approaching,
    "zone.on_route": lambda st, rid, s, hp: rid in st.zone.on_route,
    "zone.distance_m": lambda st, rid, s, hp: st.zone.distance_m[rid],
    "route.blocked": lambda st, rid, s, hp: bool(st.obstacles.on_route[rid]),
    "route.obstacles": lambda st, rid, s, hp: len(st.obstacles.on_route[rid]),
    "route.has_recovery": lambda st, rid, s, hp: st.robots[rid].has_recovery,
    "route.on_recovery": lambda st, rid, s, hp: st.robots[rid].on_recovery,
    "route.remaining_m": lambda st, rid, s, hp: _route_m(st, rid),
    "route.waypoints_left": lambda st, rid, s, hp: len(st.robots[rid].waypoints),
}
"""How each ``self.*`` / ``other.*`` fact is read off S_t, for one robot."""
SHARED_FACTS: dict[str, Callable[[Any], Any]] = {
    "occupied": lambda zone: zone.occupied,
    "occupants": lambda zone: len(zone.inside),
}
assert list(ROBOT_FACTS) == _ROBOT_KEYS, "ROBOT_FACTS must list every RobotFacts field in order"

_SELF, _OTHER, _SHARED, _PROJECTION = range(4)


@lru_cache(maxsize=64)
def _reader(paths: tuple[str, ...]) -> tuple[tuple[str, int, Any], ...]:
    """For each path (in FIELDS order): its namespace and how to read it."""
    out = []
    for path in (p for p in FIELDS if p in set(paths)):
        ns, _, name = path.partition(".")
        if ns in ("self", "other"):
            out.append((path, _SELF if ns == "self" else _OTHER, ROBOT_FACTS[name]))
        elif ns == "zone":
            out.append((path, _SHARED, SHARED_FACTS[name]))
        else:
            out.append((path, _PROJECTION, attrgetter(name)))
    return tuple(out)


def build_facts(
    state: SituationState,
    scores: dict[str, Score],
    holders: set[str],
    paths: tuple[str, ...] | None = None,
) -> dict[str, dict[str, Any]]:
    """The fact mapping each robot's rules read this tick: ``paths`` only (default: all).

    A rule set reads a handful of the facts; building only those (``RuleSet.reads``) is most
    of what this stage costs.
    """
    assert state.conflicts is not None, "project() must run before the facts are built"
    reader = _reader(tuple(FIELDS) if paths is None else paths)
    robots, zone = state.robots, state.zone
    out = {}
    for rid, r in robots.items():
        oid = nearest_other(state, rid)
        projection = state.conflicts.robots[rid]
        facts: dict[str, Any] = {}
        for path, ns, read in reader:
            if ns == _SELF:
                facts[path] = read(state, rid, scores[rid], rid in holders)
            elif ns == _OTHER:
                if path == "other.distance_m":
                    o = robots[oid].pose
                    facts[path] = math.hypot(o.x - r.pose.x, o.y - r.pose.y)
                else:
                    facts[path] = read(state, oid, scores[oid], oid in holders)
            elif ns == _SHARED:
                facts[path] = read(zone)
            else:
                facts[path] = read(projection)
        out[rid] = facts
    return out


def default_facts(overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """A neutral fact mapping (robots far from the zone, nothing predicted) with ``overrides``.

    Rule unit tests give only the facts that matter: ``default_facts({"self.loaded": True})``.
    """
    base: dict[str, Any] = {}
    for path, (t, _) in FIELDS.items():
        if t is bool:
            base[path] = False
        elif isinstance(t, type) and issubclass(t, Enum):
            base[path] = {ArmState: ArmState.SAFE_LOCOMOTION, Action: Action.PROCEED}[t]
        else:
            base[path] = t(0)
    base.update(
        {
            "self.index": 1,
            "other.index": 2,
            "self.zone.distance_m": 2.0,
            "other.zone.distance_m": 2.0,
        }
    )
    base.update({"other.distance_m": 2.0, "projection.min_distance_m": 2.0})
    for path, value in (overrides or {}).items():
        if path not in FIELDS:
            raise KeyError(f"unknown fact '{path}'{did_you_mean(path, list(FIELDS))}")
        t = FIELDS[path][0]
        base[path] = t(value) if isinstance(t, type) and issubclass(t, Enum) else value
    return base
