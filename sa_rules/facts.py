"""The vocabulary of rule conditions: every field a rule can read, its type and meaning.

A rule reads the situation from the deciding robot's point of view: ``self.*`` (the robot),
``other.*`` (the nearest other robot), ``zone.*`` (the shared zone) and ``projection.*`` (what
the projection of this robot's requested motion found). The pydantic models below are the
declaration — the condition checker, ``sa-rules schema`` and the docs read types and
descriptions from them — while at run time the facts are a flat ``{"self.zone.inside": ...}``
mapping built by :func:`build_facts`, with one generated function for the paths a rule set
reads (see :func:`fact_builder`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from enum import Enum
from functools import lru_cache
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
    distance_m: float = Field(ge=0, description="D_i: distance to the zone, 0 inside.")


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
    remaining_m: float = Field(ge=0, description="Length of the remaining route.")
    waypoints_left: int = Field(ge=0, description="Waypoints left in the active sequence.")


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
    has_priority: bool = Field(
        description="P_i is the highest score (within the tie margin, the lower index wins)."
    )
    zone: RobotZoneFacts
    route: RouteFacts


class ProjectionFacts(BaseModel):
    robot_conflict: bool = Field(description="Predicted distance to a robot below d_min, closing.")
    obstacle_conflict: bool = Field(description="Predicted entry into an inflated obstacle box.")
    zone_conflict: bool = Field(description="Predicted simultaneous occupancy of the shared zone.")
    min_distance_m: float = Field(ge=0, description="Smallest predicted distance to another robot.")
    cost: float = Field(ge=0, le=3, description="C_i: number of predicted conflicts (0–3).")


class SharedZoneFacts(BaseModel):
    occupied: bool = Field(description="At least one robot is inside the zone.")
    occupants: int = Field(ge=0, description="How many robots are inside the zone.")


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
    "score": "{S}.total",
    "has_priority": "{HP}",
    "zone.inside": "{ID} in z.inside",
    "zone.approaching": "{ID} in z.approaching",
    "zone.on_route": "{ID} in z.on_route",
    "zone.distance_m": "z.distance_m[{ID}]",
    "route.blocked": "bool(st.obstacles.on_route[{ID}])",
    "route.obstacles": "len(st.obstacles.on_route[{ID}])",
    "route.has_recovery": "{R}.has_recovery",
    "route.on_recovery": "{R}.on_recovery",
    "route.remaining_m": "polyline_length(route_of({R}))",
    "route.waypoints_left": "len({R}.waypoints)",
}
"""How each ``self.*`` / ``other.*`` fact is read off S_t: an expression over the robot's
observation ``R``, its id ``ID``, its score ``S`` and priority ``HP``, the zone state ``z``
and the state ``st``."""
assert list(ROBOT_FACTS) == _ROBOT_KEYS, "ROBOT_FACTS must list every RobotFacts field in order"
_ROLES = {
    "self": {"R": "me", "ID": "rid", "S": "s_me", "HP": "hp_me", "DISTANCE": "0.0"},
    "other": {
        "R": "it",
        "ID": "oid",
        "S": "s_it",
        "HP": "hp_it",
        "DISTANCE": "hypot(it.pose.x - me.pose.x, it.pose.y - me.pose.y)",
    },
}
SHARED_FACTS = {"occupied": "z.occupied", "occupants": "len(z.inside)"}
PROJECTION_FACTS = {name: f"p.{name}" for name in ProjectionFacts.model_fields}
PROJECTION_PATHS = frozenset(f"projection.{name}" for name in PROJECTION_FACTS)


def _expression(path: str) -> str:
    ns, _, name = path.partition(".")
    if ns in _ROLES:
        return ROBOT_FACTS[name].format(**_ROLES[ns])
    return (SHARED_FACTS if ns == "zone" else PROJECTION_FACTS)[name]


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
        "def build(st, rid, oid, s_me, s_it, hp_me, hp_it):\n"
        "    me, it, z = st.robots[rid], st.robots[oid], st.zone\n"
        + ("    p = st.conflicts.robots[rid]\n" if PROJECTION_PATHS.intersection(selected) else "")
        + f"    return {{{entries}}}\n"
    )
    namespace = {
        "__builtins__": {"len": len, "bool": bool},
        "hypot": math.hypot,
        "polyline_length": polyline_length,
        "route_of": route_of,
    }
    exec(compile(source, "<sa_rules.facts builder>", "exec"), namespace)  # noqa: S102 - our source
    return namespace["build"]


def build_facts(
    state: SituationState,
    scores: dict[str, Score],
    holders: set[str],
    paths: frozenset[str] | None = None,
) -> dict[str, dict[str, Any]]:
    """The fact mapping each robot's rules read this tick: ``paths`` only (default: all).

    A rule set reads a handful of the facts; building only those (``RuleSet.reads``) is most
    of what this stage costs.
    """
    assert state.conflicts is not None or (paths is not None and not paths & PROJECTION_PATHS), (
        "project() must run before projection facts are built"
    )
    build = fact_builder(paths)
    out = {}
    for rid in state.robots:
        oid = nearest_other(state, rid)
        out[rid] = build(state, rid, oid, scores[rid], scores[oid], rid in holders, oid in holders)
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
