"""sa_rules.facts and the decision hot path: the facts a rule reads, and the first-match rule.

The engine builds only the facts a rule set reads, with one generated function, and decides
with the rules' generated functions; a trace builds every fact and evaluates every rule. These
tests hold the fast forms to the slow ones and to a plain reading of S_t.
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sa_rules.common import Action
from sa_rules.comprehension import decide, evaluate
from sa_rules.facts import FIELDS, build_facts, context, default_facts
from sa_rules.geometry import polyline_length
from sa_rules.rules import load_rules, parse_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS
from sim.scenario import load_scenario
from sim.trial import run_trial

ROOT = Path(__file__).resolve().parent.parent


@cache
def ruleset(name: str):
    return load_rules(ROOT / "rules" / f"{name}.yaml")


@cache
def ticks(scenario: str, method: str):
    """Every tick of trial (0, 1) of a shipped cell, as the observer sees it."""
    out: list = []
    sc = load_scenario(ROOT / "scenarios" / f"{scenario}.yaml")
    run_trial(sc, ruleset(method), 0, 1, observer=out.append)
    return out


def plainly(state, rid: str, ctx) -> dict:
    """The facts of robot ``rid``, read off S_t and the tick's context the long way."""
    oid = ctx.other[rid]
    live = {}
    lv = state.liveness
    if lv is not None:
        for e in lv.edges:
            live.setdefault(("by", e.waiter), []).append(e.holder)
            live[("blocking", e.holder)] = live.get(("blocking", e.holder), 0) + 1
    out = {}
    for role, who in (("self", rid), ("other", oid)):
        r = state.robots[who]
        blocking = state.obstacles.on_route[who]
        values = {
            "index": r.index,
            "x_m": r.pose.x,
            "y_m": r.pose.y,
            "heading_rad": r.pose.theta,
            "v_mps": r.velocity.v,
            "omega_radps": r.velocity.omega,
            "distance_m": 0.0
            if role == "self"
            else math.dist(
                (r.pose.x, r.pose.y), (state.robots[rid].pose.x, state.robots[rid].pose.y)
            ),
            "loaded": r.load == 1,
            "load": r.load,
            "arm": r.arm,
            "urgency": r.urgency,
            "at_goal": r.at_goal,
            "action": r.action,
            "score": ctx.scores[who].total,
            "has_priority": ctx.rank[who] == 1,
            "rank": ctx.rank[who],
            "queue_position": ctx.queue.get(who, 0),
            "in_deadlock": lv is not None and any(who in d.members for d in lv.deadlocks),
            "blocked_by": min(
                (state.robots[h].index for h in live.get(("by", who), ())),
                key=lambda i: ctx.rank[next(r for r, o in state.robots.items() if o.index == i)],
                default=0,
            ),
            "blocking": live.get(("blocking", who), 0),
            "held_s": lv.held_s.get(who, 0.0) if lv is not None else 0.0,
            "zone.inside": who in state.zone.inside,
            "zone.approaching": who in state.zone.approaching,
            "zone.on_route": who in state.zone.on_route,
            "zone.distance_m": state.zone.distance_m[who],
            "zone.admitted": who in ctx.admitted,
            "zone.exit_clear": True,  # one zone: nothing chained after it
            "route.blocked": len(blocking) > 0,
            "route.obstacles": len(blocking),
            "route.has_recovery": r.has_recovery,
            "route.on_recovery": r.on_recovery,
            "route.goal_in_way": len(ctx.defers.get(who, [])),
            "route.remaining_m": polyline_length([(r.pose.x, r.pose.y), *r.waypoints]),
            "route.waypoints_left": len(r.waypoints),
            "task.phase": r.task.phase,
            "task.time_in_phase_s": r.task.time_in_phase_s,
            "task.tasks_done": r.task.tasks_done,
            "task.station": r.task.station,
        }
        out.update({f"{role}.{k}": v for k, v in values.items()})
    me = state.robots[rid]
    others = [o for o in state.robots.values() if o is not me]
    out["others.count"] = len(others)
    out["others.any_inside"] = any(o.id in state.zone.inside for o in others)
    out["others.approaching"] = sum(o.id in state.zone.approaching for o in others)
    out["others.nearest_m"] = min(
        math.dist((o.pose.x, o.pose.y), (me.pose.x, me.pose.y)) for o in others
    )
    out["zone.occupied"] = bool(state.zone.inside)
    out["zone.occupants"] = len(state.zone.inside)
    out["zone.capacity"] = state.zone.capacity
    p = state.conflicts.robots[rid]
    out["projection.robot_conflict"] = p.robot_conflict
    out["projection.conflicts"] = len(p.conflicts_with)
    out["projection.standing_conflict"] = p.standing_conflict
    for name in ("obstacle_conflict", "zone_conflict", "min_distance_m", "cost"):
        out[f"projection.{name}"] = getattr(p, name)
    mine = [d for d in (lv.deadlocks if lv is not None else ()) if rid in d.members]
    out["deadlock.members"] = len(mine[0].members) if mine else 0
    if mine:
        waiting = [m for m in mine[0].members if m not in ctx.admitted] or list(mine[0].members)
        out["deadlock.lowest_rank"] = max(ctx.rank[m] for m in waiting)
    else:
        out["deadlock.lowest_rank"] = 0
    return out


CELLS = [(s, m) for s in PAPER_SCENARIOS for m in PAPER_METHODS]


@pytest.mark.parametrize(("scenario", "method"), CELLS)
def test_every_fact_equals_its_plain_reading_of_the_state(scenario, method):
    """On every tick of a real trial: each fact, value and type, in the order of FIELDS."""
    site = load_scenario(ROOT / "scenarios" / f"{scenario}.yaml").site
    for tick in ticks(scenario, method):
        scores = {r: x.score for r, x in tick.evaluations.items()}
        ctx = context(tick.state, scores, ruleset(method).tie_margin, site=site)
        for rid, e in tick.evaluations.items():
            expected = plainly(tick.state, rid, ctx)
            assert list(e.facts) == list(FIELDS)
            assert e.facts == expected
            assert [type(v) for v in e.facts.values()] == [type(v) for v in expected.values()]


@given(st.sets(st.sampled_from(list(FIELDS)), min_size=1), st.integers(0, 50))
def test_facts_of_some_paths_are_those_paths_of_all_facts(paths, k):
    """build_facts(..., paths) is the restriction of the complete facts to ``paths``."""
    tick = ticks("s3_blocked_path", "situation_aware")[k * 4]
    state = tick.state
    scores = {r: x.score for r, x in tick.evaluations.items()}
    ctx = context(state, scores, 0.25)
    every = build_facts(state, ctx)
    some = build_facts(state, ctx, frozenset(paths))
    for rid in state.robots:
        assert some[rid] == {p: every[rid][p] for p in FIELDS if p in paths}


@pytest.mark.parametrize(("scenario", "method"), CELLS)
def test_the_hot_path_reads_only_what_the_rules_read_and_decides_the_same(scenario, method):
    """evaluate() without explain: the facts the rule set reads, the decisions of the trace."""
    rs = ruleset(method)
    latches: dict = {}
    for tick in ticks(scenario, method):
        fast = evaluate(rs, tick.state, latches)
        for rid, e in tick.evaluations.items():
            assert set(fast[rid].facts) == rs.reads
            assert fast[rid].facts == {p: e.facts[p] for p in rs.reads}
            assert (fast[rid].decision, fast[rid].latch) == (e.decision, e.latch)
            assert (fast[rid].score, fast[rid].has_priority) == (e.score, e.has_priority)
        latches = {rid: e.latch for rid, e in tick.evaluations.items()}


_BOOL_FACTS = [p for p, (t, _) in FIELDS.items() if t is bool]


@pytest.mark.parametrize("method", PAPER_METHODS)
@given(
    st.dictionaries(st.sampled_from(_BOOL_FACTS), st.booleans()),
    st.sampled_from([1, 2]),
    st.sampled_from(list(Action)),
    st.integers(0, 5),
)
def test_first_match_equals_the_full_evaluation(method, flags, index, action, latch_k):
    """decide() stops at the first rule that fires; the explaining path evaluates them all:
    the same decision for any facts and any held rule."""
    rs = ruleset(method)
    facts = default_facts({**flags, "self.index": index, "self.action": action.value})
    latched = (rs.ids + [None] * 6)[latch_k]
    fast, none = decide(rs, facts, latched)
    slow, results = decide(rs, facts, latched, explain=True)
    assert none is None and fast == slow
    assert [r.id for r in results if r.decided] == ([] if slow.rule is None else [slow.rule])


def test_a_rule_set_too_deep_for_python_decides_by_the_loop():
    """A condition whose generated code CPython refuses still decides, through the loop."""
    deep = "1"
    for _ in range(39):
        deep = f"({deep} / 1 / 1 / 1 / 1 / 1 / 1)"
    text = (
        "name: deep\nrules:\n"
        f"  - {{id: deep, description: d, when: '{deep} == 2', action: yield}}\n"
        "  - {id: held, description: h, when: self.loaded, action: wait, hold_until: self.at_goal}\n"
        "default_action: proceed\n"
    )
    rs = parse_rules(text, "deep.yaml")
    assert rs.first_match.__name__ == "loop"
    facts = default_facts({"self.loaded": True})
    assert rs.first_match(facts, None) == decide(rs, facts, explain=True)[0]
    released = default_facts({"self.at_goal": True})
    assert rs.first_match(released, "held").action is Action.PROCEED
    assert rs.first_match(default_facts(), "held").carried


def test_only_a_rule_set_that_can_use_the_projection_gets_one(monkeypatch):
    """No rule reads projection.* and δ = 0 (independent): a campaign trial does not project;
    the record equals the traced one, which always projects."""
    import sa_rules.liveness

    assert not ruleset("independent").uses_projection
    assert ruleset("fixed_priority").uses_projection  # reads projection.robot_conflict
    assert ruleset("situation_aware").uses_projection  # δ = 1 weighs C_i into the score
    weighted = parse_rules(
        "name: w\npriority: {weights: {delta: 0.5}}\n"
        "rules: [{id: go, description: d, when: self.has_priority, action: proceed}]\n",
        "w.yaml",
    )
    assert weighted.uses_projection

    calls = []
    project = sa_rules.liveness.project
    monkeypatch.setattr(sa_rules.liveness, "project", lambda *a: calls.append(1) or project(*a))
    sc = load_scenario(ROOT / "scenarios" / "s1_loaded_priority.yaml")
    untraced = run_trial(sc, ruleset("independent"), 0, 1)
    assert calls == []
    assert untraced == run_trial(sc, ruleset("independent"), 0, 1, observer=lambda t: None)
    assert calls
