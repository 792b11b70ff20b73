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
from enum import Enum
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
_SELF_KEYS = ["self." + k for k in _ROBOT_KEYS]
_OTHER_KEYS = ["other." + k for k in _ROBOT_KEYS]
_PROJ_KEYS = [p for p in FIELDS if p.startswith("projection.")]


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

    def beats(i: str, j: str) -> bool:
        pi, pj = scores[i].total, scores[j].total
        if abs(pi - pj) <= tie_margin:
            return robots[i].index < robots[j].index
        return pi > pj

    return {i for i in robots if all(beats(i, j) for j in robots if j != i)}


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


_VALUE_ORDER = (
    "index", "x_m", "y_m", "heading_rad", "v_mps", "omega_radps", "distance_m", "loaded", "load",
    "arm", "urgency", "at_goal", "action", "score", "has_priority", "zone.inside",
    "zone.approaching", "zone.on_route", "zone.distance_m", "route.blocked", "route.obstacles",
    "route.has_recovery", "route.on_recovery", "route.remaining_m", "route.waypoints_left",
)  # fmt: skip
assert _VALUE_ORDER == tuple(_ROBOT_KEYS), (
    "robot_values() must list every RobotFacts field in order"
)
_DISTANCE = _VALUE_ORDER.index("distance_m")


def robot_values(state: SituationState, rid: str, s: Score, has_priority: bool) -> list[Any]:
    """The values of one robot's facts, in the order of :data:`_VALUE_ORDER`.

    ``distance_m`` (to the other robot) is 0 here; :func:`build_facts` fills it in for ``other``.
    """
    r = state.robots[rid]
    z = state.zone
    pose, vel = r.pose, r.velocity
    blocking = state.obstacles.on_route[rid]
    return [
        r.index, pose.x, pose.y, pose.theta, vel.v, vel.omega, 0.0, r.load == 1, r.load,
        r.arm, r.urgency, r.at_goal, r.action, s.total, has_priority, rid in z.inside,
        rid in z.approaching, rid in z.on_route, z.distance_m[rid], bool(blocking), len(blocking),
        r.has_recovery, r.on_recovery, polyline_length(route_of(r)), len(r.waypoints),
    ]  # fmt: skip


def build_facts(
    state: SituationState, scores: dict[str, Score], holders: set[str]
) -> dict[str, dict[str, Any]]:
    """The flat fact mapping each robot's rules read this tick."""
    assert state.conflicts is not None, "project() must run before the facts are built"
    robots = state.robots
    own = {rid: robot_values(state, rid, scores[rid], rid in holders) for rid in robots}
    shared = {"zone.occupied": state.zone.occupied, "zone.occupants": len(state.zone.inside)}
    out = {}
    for rid, r in robots.items():
        oid = nearest_other(state, rid)
        o = robots[oid].pose
        theirs = own[oid].copy()
        theirs[_DISTANCE] = math.hypot(o.x - r.pose.x, o.y - r.pose.y)
        facts = dict(zip(_SELF_KEYS, own[rid], strict=True))
        facts.update(zip(_OTHER_KEYS, theirs, strict=True))
        facts.update(shared)
        p = state.conflicts.robots[rid]
        facts["projection.robot_conflict"] = p.robot_conflict
        facts["projection.obstacle_conflict"] = p.obstacle_conflict
        facts["projection.zone_conflict"] = p.zone_conflict
        facts["projection.min_distance_m"] = p.min_distance_m
        facts["projection.cost"] = p.cost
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
