"""Comprehension: score every robot, then let the rule set decide each robot's action.

``evaluate`` is the stage's entry point. It is pure: the latches (which held rule each robot
is in) come in and go out explicitly, so the caller owns all state across ticks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from sa_rules.common import Action
from sa_rules.conditions import WhyNot
from sa_rules.facts import Context, Score, build_facts, context, score
from sa_rules.motion import new_tuple
from sa_rules.rules import Decision, RuleSet
from sa_rules.state import Site, SituationState


@dataclass(frozen=True, slots=True)
class RuleResult:
    id: str
    fired: bool
    carried: bool = False
    why_not: WhyNot | None = None
    """For a rule that did not fire: the first failing clause and its values."""
    released: bool = False
    """The rule was held and its release condition held this tick."""
    decided: bool = False
    """This rule chose the action (the first that fired)."""


class Evaluation(NamedTuple):
    """Everything comprehension concluded for one robot this tick (a named tuple: cheap to make)."""

    score: Score
    has_priority: bool
    decision: Decision
    latch: str | None
    """The held rule carried into the next tick, if any."""
    facts: dict[str, Any]
    """The facts the rules read (every fact when explaining)."""
    rules: tuple[RuleResult, ...] | None = None
    """Every rule's result, in order (only when explaining)."""
    rank: int = 1
    other: str | None = None
    """The robot ``other.*`` meant."""
    held_by: tuple[str, ...] = ()
    """The robots the deciding rule holds this one back for (a wait or yield), for the
    wait-for graph: ``other`` for a rule that reads ``other.*``, the robots ahead in the zone's
    queue for one that reads the admission (see :attr:`Rule.blames`)."""
    lets_pass: tuple[str, ...] = ()
    """The robots it lets pass first, parked at its goal it would be in their way."""


def evaluate(
    ruleset: RuleSet,
    state: SituationState,
    latches: dict[str, str | None],
    *,
    explain: bool = False,
    site: Site | None = None,
) -> dict[str, Evaluation]:
    """Score the robots and decide an action for each, from the projected state ``state``.

    ``state`` needs C (:func:`~sa_rules.projection.project`) when the rule set uses it (see
    :attr:`RuleSet.uses_projection`) or when explaining; else C_i counts as 0, which is what
    its zero weight makes of it anyway. ``site`` (the map) orders the zone's queue: who
    stands in whose way, who would park in whose.
    """
    projected = state.conflicts
    assert projected is not None or not (explain or ruleset.uses_projection), (
        "project() must run before evaluate()"
    )
    w = ruleset.weights
    conflicts = projected.robots if projected is not None else None
    zs = state.robot_zone  # of several zones, D_i is the distance to the robot's own
    zone_d = state.zone.distance_m
    scores = {
        rid: score(
            w,
            r.load,
            r.urgency,
            zone_d[rid] if zs is None else zs[rid].distance_m[rid],
            0.0 if conflicts is None else conflicts[rid].cost,
        )
        for rid, r in state.robots.items()
    }
    ctx = context(state, scores, ruleset.tie_margin, explain or ruleset.reads_queue, site)
    all_facts = build_facts(state, ctx, None if explain else ruleset.reads)
    blames, latching, defers = ruleset.blames, ruleset.latching, ctx.defers
    ranks, others = ctx.rank, ctx.other
    first_match = None if explain else ruleset.first_match  # decide()'s hot path, one call less
    out = {}
    for rid, facts in all_facts.items():
        if first_match is not None:
            decision, results = first_match(facts, latches.get(rid)), None
        else:
            decision, results = decide(ruleset, facts, latches.get(rid), explain=True)
        latch = decision.rule if decision.rule in latching else None
        rank = ranks[rid]
        rule = decision.rule  # None: the default action, which no rule blames anyone for
        held_by = (
            _held_by(ctx, rid, None if rule is None else blames.get(rule))
            if decision.action in HOLDING
            else ()
        )
        out[rid] = new_tuple(Evaluation, (
            scores[rid], rank == 1, decision, latch, facts, results, rank, others[rid],
            held_by, tuple(defers[rid]) if rid in defers else (),
        ))  # fmt: skip
    return out


HOLDING = (Action.WAIT, Action.YIELD)
"""The decisions that hold a robot back (with a safety stop, what the wait-for graph counts)."""


def _held_by(ctx: Context, rid: str, blame: tuple[bool, bool] | None) -> tuple[str, ...]:
    if blame is None:
        return ()
    by_other, by_queue = blame
    out: tuple[str, ...] = (ctx.other[rid],) if by_other else ()
    if by_queue:
        claimants = ctx.claims[rid] if ctx.claims else ctx.claimants
        if rid in claimants:
            ahead = claimants[: claimants.index(rid)]
        else:  # out of the queue while it lets others pass first
            ahead = ctx.defers.get(rid, ())
        out += tuple(o for o in ahead if o not in out)
    return out


def decide(
    ruleset: RuleSet, facts: dict[str, Any], latched: str | None = None, *, explain: bool = False
) -> tuple[Decision, tuple[RuleResult, ...] | None]:
    """Run the ordered rules on one robot's facts; the first that fires decides.

    With ``explain``, every rule is evaluated and reported (the rules after the deciding one
    too, so a trace shows what else would have fired), each false one with its why-not.
    """
    if not explain:  # the hot path: one generated function, stops at the first rule that fires
        return ruleset.first_match(facts, latched), None
    decision: Decision | None = None
    results: list[RuleResult] = []
    for rule in ruleset.rules:
        hold_until = rule.hold_until if rule.id == latched else None
        held = hold_until is not None
        released = hold_until is not None and hold_until(facts)
        now = rule.when(facts)
        fired = now or (held and not released)
        if fired and decision is None:
            decision = Decision(rule.action, rule.id, carried=not now)
        results.append(
            RuleResult(
                rule.id,
                fired,
                carried=fired and not now,
                why_not=None if fired else rule.when.why_not(facts),
                released=released,
                decided=decision is not None and decision.rule == rule.id,
            )
        )
    if decision is None:
        decision = Decision(ruleset.default_action, None)
    return decision, tuple(results)
