"""Traces: a trial recorded tick by tick and robot by robot, as plain JSON-ready data.

A trace entry holds everything a person needs to see why a robot did what it did: the slice of
the situation its rules read, its priority score term by term, every rule in order (with the
first failing clause and its values for the ones that did not fire), the decision, and what
happened to the command (requested, the safety filter's verdict, executed, the resulting pose).
Tracing only observes: a traced trial ends exactly as an untraced one.
"""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path
from typing import Any

from sa_rules.comprehension import RuleResult
from sa_rules.conditions import WhyNot
from sa_rules.planning import Plan
from sa_rules.rules import Rule, RuleSet
from sim.faults import Faults
from sim.scenario import Scenario
from sim.shift import Shift
from sim.trial import Tick, run_trial


def _r(x: float) -> float:
    return round(x, 4)


def _jsonable(v: Any) -> Any:
    if isinstance(v, Enum):
        return v.value
    if isinstance(v, float):
        return _r(v)
    return v


def _why_not(w: WhyNot | None) -> dict[str, Any] | None:
    if w is None:
        return None
    return {"clause": w.clause, "values": {k: _jsonable(v) for k, v in w.values.items()}}


def _undefined(rule: Rule, result: RuleResult, facts: dict[str, Any]) -> list[dict[str, Any]]:
    """Divisions by 0 and non-finite numbers the rule's conditions met on ``facts`` (the
    release condition too when the rule was held); values as text, so the JSON stays JSON."""
    held = result.carried or result.released
    conditions = [rule.when] + ([rule.hold_until] if held and rule.hold_until else [])
    return [
        {"expr": u.expr, "value": _number(u.value), "by_zero": u.by_zero}
        for c in conditions
        for u in c.undefined(facts)
    ]


def _number(x: float) -> float | str:
    return _r(x) if math.isfinite(x) else str(x)


def tick_entries(t: Tick, rules: RuleSet | None = None) -> list[dict[str, Any]]:
    """One entry per robot for tick ``t``.

    Given the ``rules`` that decided, a rule whose conditions divided by 0 or met a
    non-finite number on this tick's facts also lists those values (``undefined``).
    """
    out = []
    conflicts = t.state.conflicts
    assert conflicts is not None
    for rid, obs in t.state.robots.items():
        e = t.evaluations[rid]
        f = e.facts
        p = conflicts.robots[rid]
        v = t.verdicts[rid]
        s = e.score
        out.append(
            {
                "type": "tick",
                "tick": t.tick,
                "t_s": _r(t.state.t_s),
                "robot": rid,
                "situation": {
                    "pose": [_r(obs.pose.x), _r(obs.pose.y), _r(obs.pose.theta)],
                    "v_mps": _r(obs.velocity.v),
                    "load": obs.load,
                    "arm": obs.arm.value,
                    "at_goal": obs.at_goal,
                    "zone": {
                        "inside": f["self.zone.inside"],
                        "approaching": f["self.zone.approaching"],
                        "distance_m": _r(f["self.zone.distance_m"]),
                        "occupied": f["zone.occupied"],
                        "admitted": f["self.zone.admitted"],
                        "queue_position": f["self.queue_position"],
                        "lets_pass": list(e.lets_pass),
                        **_site_zone(t.state, rid, f),
                    },
                    "route": {
                        "blocked": f["self.route.blocked"],
                        "obstacles": t.state.obstacles.on_route[rid],
                        "on_recovery": f["self.route.on_recovery"],
                        "has_recovery": obs.has_recovery,
                        "detour": _detour(t.detours.get(rid)),
                    },
                    "other": {
                        "robot": e.other,
                        "distance_m": _r(f["other.distance_m"]),
                    },
                    "projection": {
                        "min_distance_m": _r(p.min_distance_m),
                        "robot_conflict": p.robot_conflict,
                        "zone_conflict": p.zone_conflict,
                        "obstacle_conflict": p.obstacle_conflict,
                    },
                },
                "score": {
                    "load": _r(s.load),
                    "urgency": _r(s.urgency),
                    "distance": _r(s.distance),
                    "conflict": _r(s.conflict),
                    "total": _r(s.total),
                    "has_priority": e.has_priority,
                    "rank": e.rank,
                },
                "waits_for": [
                    {"robot": w.holder, "because": w.cause} for w in t.waits if w.waiter == rid
                ],
                "deadlock": _deadlock(t, rid),
                "rules": [_rule(r, i, rules, f) for i, r in enumerate(e.rules or ())],
                "decision": {
                    "action": e.decision.action.value,
                    "rule": e.decision.rule,
                    "carried": e.decision.carried,
                },
                "command": {
                    "nominal": [_r(c) for c in t.nominal[rid]],
                    "requested": [_r(c) for c in t.requested[rid]],
                    "executed": [_r(c) for c in v.command],
                },
                "safety": {
                    "intervened": v.intervened,
                    "reason": v.reason,
                    "against": v.against,
                    "predicted_m": None if v.predicted_m is None else _r(v.predicted_m),
                    "in_s": None if v.in_s is None else _r(v.in_s),
                    "verdict": v.render(),
                },
                "pose_after": [_r(c) for c in t.poses[rid]],
            }
        )
    return out


def _deadlock(t: Tick, rid: str) -> dict[str, Any] | None:
    """The deadlock ``rid`` is in after this tick: its kind, members and, for a cycle, each
    edge with the rule (or the safety filter) behind it."""
    d = next((d for d in t.deadlocks if rid in d.members), None)
    if d is None:
        return None
    edges = [
        {"from": w.waiter, "to": w.holder, "because": w.cause}
        for w in t.waits
        if w.waiter in d.members and w.holder in d.members
    ]
    return {"kind": d.kind, "members": list(d.members), "since_s": _r(d.since_s), "edges": edges}


def _detour(plan: Plan | None) -> dict[str, Any] | None:
    """A planned detour (or why there is none), for a robot whose default route is blocked
    and that has no drawn recovery path."""
    if plan is None:
        return None
    return {
        "planned": plan.ok,
        "why": plan.why,
        "origin": [_r(c) for c in plan.origin],
        "path": None if plan.path is None else [[_r(x), _r(y)] for x, y in plan.path],
    }


def _rule(r: RuleResult, i: int, rules: RuleSet | None, facts: dict[str, Any]) -> dict[str, Any]:
    out = {
        "id": r.id,
        "fired": r.fired,
        "decided": r.decided,
        "carried": r.carried,
        "released": r.released,
        "why_not": _why_not(r.why_not),
    }
    undefined = _undefined(rules.rules[i], r, facts) if rules is not None else []
    if undefined:  # rare: the key appears only when there is something to show
        out["undefined"] = undefined
    return out


def header(scenario: Scenario, rules: RuleSet, seed: int, trial: int) -> dict[str, Any]:
    return {
        "type": "header",
        "scenario": scenario.name,
        "scenario_file": Path(scenario.source).name,
        "scenario_sha256": scenario.sha256,
        "rules": rules.name,
        "rules_file": Path(rules.source).name,
        "rules_sha256": rules.sha256,
        "seed": seed,
        "trial": trial,
        "dt_s": scenario.spec.dt_s,
        "robots": [r.id for r in scenario.spec.robots],
        **_site_header(scenario),
    }


def _site_header(scenario: Any) -> dict[str, Any]:
    """Of a site (``zones:``): its zones and where each robot waits for each (computed once)."""
    if scenario.spec.zones is None:
        return {}
    return {
        "zones": [z.id for z in scenario.site.shared_zones],
        "waiting_points": {
            rid: {z: [_r(p[0]), _r(p[1])] for z, p in points.items()}
            for rid, points in scenario.waiting.items()
        },
    }


def trace_trial(
    scenario: Scenario, rules: RuleSet, seed: int = 0, trial: int = 0
) -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, Any]]:
    """Run a trial with tracing: (header, tick entries in order, the trial record)."""
    entries: list[dict[str, Any]] = []
    record = run_trial(
        scenario, rules, seed, trial, observer=lambda t: entries.extend(tick_entries(t, rules))
    )
    return header(scenario, rules, seed, trial), entries, record


def trace_shift(
    scenario: Scenario,
    rules: RuleSet,
    seed: int,
    window: tuple[int, int],
    faults: Faults | None = None,
) -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, Any]]:
    """Run a shift of ``scenario``'s fleet to the end of ``window`` (ticks, inclusive),
    tracing the ticks in it: (header, tick entries, the shift's record at the window's end).
    Each entry also holds the robot's task (phase, time in phase, tasks done) and whether it
    stood broken down. The ticks before the window run untraced, as in a shift."""
    lo, hi = window
    shift = Shift(scenario, rules, (hi + 1) * scenario.spec.dt_s / 3600.0, seed, faults)
    shift.run(lo)
    entries: list[dict[str, Any]] = []

    def observe(t: Tick, down: frozenset[str]) -> None:
        for e in tick_entries(t, rules):
            task = t.state.robots[e["robot"]].task
            e["situation"]["task"] = {
                "phase": task.phase.value,
                "time_in_phase_s": _r(task.time_in_phase_s),
                "tasks_done": task.tasks_done,
            }
            e["broken"] = e["robot"] in down
            if e["broken"]:  # its motors stand, whatever the filter let through
                e["command"]["executed"] = [0.0, 0.0]
            entries.append(e)

    shift.run(hi + 1 - lo, observer=observe)
    h = header(scenario, rules, seed, 0)
    del h["trial"]
    h.pop("waiting_points", None)  # (a shift's are per leg)
    h["shift"] = {"faults": None if faults is None else faults.name, "ticks": [lo, hi]}
    record = shift.summary()
    del record["heat"]
    return h, entries, record


def select(
    entries: list[dict[str, Any]],
    *,
    robot: str | None = None,
    ticks: tuple[int | None, int | None] | None = None,
    time: tuple[float | None, float | None] | None = None,
    changes: bool = False,
    rule: str | None = None,
) -> list[dict[str, Any]]:
    """The entries a person asked to see (all filters combine)."""
    out = []
    last: dict[str, tuple] = {}
    for e in entries:
        d = e["decision"]
        detour = e["situation"]["route"]["detour"]
        key = (
            d["action"],
            d["rule"],
            d["carried"],
            e["safety"]["intervened"],
            detour and (detour["why"], detour["origin"]),
            e.get("broken"),  # (a shift's robot breaking down, or repaired)
        )
        changed = last.get(e["robot"]) != key
        last[e["robot"]] = key
        if robot is not None and e["robot"] != robot:
            continue
        if ticks is not None and not _within(e["tick"], ticks):
            continue
        if time is not None and not _within(e["t_s"], time):
            continue
        if changes and not changed:
            continue
        if rule is not None and not any(r["id"] == rule and r["fired"] for r in e["rules"]):
            continue
        out.append(e)
    return out


def _within(x: float, window: tuple[float | None, float | None]) -> bool:
    lo, hi = window
    return (lo is None or x >= lo) and (hi is None or x <= hi)


def first_divergence(
    a: list[dict[str, Any]], b: list[dict[str, Any]], robot: str | None = None
) -> int | None:
    """The first tick at which a robot's action differs between two traces, if any.

    A robot at its goal, or in a trial that has already ended, takes no decision that matters,
    so those count as equal; ``robot`` restricts the comparison to one robot.
    """
    done = "(done)"

    def actions(entries: list[dict[str, Any]]) -> dict[int, dict[str, str]]:
        out: dict[int, dict[str, str]] = {}
        for e in entries:
            if robot is None or e["robot"] == robot:
                finished = e["situation"]["at_goal"]
                out.setdefault(e["tick"], {})[e["robot"]] = (
                    done if finished else e["decision"]["action"]
                )
        return out

    in_a, in_b = actions(a), actions(b)
    robots = {r for ticks in (in_a, in_b) for acts in ticks.values() for r in acts}
    for tick in sorted(set(in_a) | set(in_b)):
        ta, tb = in_a.get(tick, {}), in_b.get(tick, {})
        if any(ta.get(r, done) != tb.get(r, done) for r in robots):
            return tick
    return None


def _site_zone(state: Any, rid: str, f: dict[str, Any]) -> dict[str, Any]:
    """Of several zones: which one the robot's zone facts are about, and its exit_clear."""
    if state.robot_zone is None:
        return {}
    return {"id": state.robot_zone[rid].id, "exit_clear": f["self.zone.exit_clear"]}
