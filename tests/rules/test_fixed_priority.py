"""The shipped `fixed_priority` rule set: each rule's firing, its failure reason, and the hold."""

from __future__ import annotations

from pathlib import Path

import pytest

from sa_rules.common import Action
from sa_rules.comprehension import decide
from sa_rules.facts import default_facts
from sa_rules.rules import load_rules

WAIT = "wait-outside-zone"


@pytest.fixture(scope="module")
def ruleset():
    return load_rules(Path(__file__).parents[2] / "rules" / "fixed_priority.yaml")


def result(results, rule_id):
    return next(r for r in results if r.id == rule_id)


def robot2(**overrides):
    """Facts of robot 2 (the robot without fixed priority) with ``overrides``."""
    return default_facts({"self.index": 2, "other.index": 1, **overrides})


def test_rule_order(ruleset):
    """The rules are checked in the shipped order, with yield as the default action."""
    assert ruleset.ids == [
        "robot1-has-priority",
        WAIT,
        "yield-predicted-conflict",
        "follow-default-path",
    ]
    assert ruleset.default_action is Action.YIELD


# --------------------------------------------------------------------------- robot1-has-priority


def test_robot1_has_priority_fires(ruleset):
    """Robot 1 proceeds even with a predicted conflict and the other robot in the zone."""
    facts = default_facts(
        {
            "self.zone.approaching": True,
            "other.zone.inside": True,
            "projection.robot_conflict": True,
        }
    )
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.PROCEED, "robot1-has-priority")


def test_robot1_has_priority_does_not_fire_for_robot2(ruleset):
    """For robot 2 the rule fails on `self.index == 1` with the index read."""
    _, results = decide(ruleset, robot2(), explain=True)
    r = result(results, "robot1-has-priority")
    assert r.fired is False
    assert r.why_not.clause == "self.index == 1"
    assert r.why_not.values == {"self.index": 2}


# --------------------------------------------------------------------------- wait-outside-zone


def test_wait_outside_zone_fires_when_other_inside(ruleset):
    """Robot 2 approaching the zone while robot 1 is inside it waits."""
    facts = robot2(**{"self.zone.approaching": True, "other.zone.inside": True})
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.WAIT, WAIT)
    assert not decision.carried


def test_wait_outside_zone_fires_when_other_approaching(ruleset):
    """Robot 2 approaching the zone while robot 1 also approaches it waits."""
    facts = robot2(**{"self.zone.approaching": True, "other.zone.approaching": True})
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.WAIT, WAIT)


def test_wait_outside_zone_does_not_fire_when_not_approaching(ruleset):
    """A robot not approaching the zone fails on `self.zone.approaching`."""
    _, results = decide(ruleset, robot2(**{"other.zone.inside": True}), explain=True)
    r = result(results, WAIT)
    assert r.fired is False
    assert r.why_not.clause == "self.zone.approaching"
    assert r.why_not.values == {"self.zone.approaching": False}


def test_wait_outside_zone_does_not_fire_when_other_clear(ruleset):
    """With robot 1 neither in nor approaching the zone the parenthesised clause fails."""
    _, results = decide(ruleset, robot2(**{"self.zone.approaching": True}), explain=True)
    r = result(results, WAIT)
    assert r.fired is False
    assert r.why_not.clause == "(other.zone.inside or other.zone.approaching)"
    assert r.why_not.values == {"other.zone.inside": False, "other.zone.approaching": False}


# --------------------------------------------------------------------------- yield-predicted-conflict


def test_yield_predicted_conflict_fires_on_robot_conflict(ruleset):
    """A predicted robot conflict makes robot 2 yield."""
    decision, _ = decide(ruleset, robot2(**{"projection.robot_conflict": True}), explain=True)
    assert (decision.action, decision.rule) == (Action.YIELD, "yield-predicted-conflict")


def test_yield_predicted_conflict_fires_on_zone_conflict(ruleset):
    """A predicted shared-zone conflict alone also makes robot 2 yield."""
    decision, _ = decide(ruleset, robot2(**{"projection.zone_conflict": True}), explain=True)
    assert (decision.action, decision.rule) == (Action.YIELD, "yield-predicted-conflict")


def test_yield_predicted_conflict_does_not_fire_without_conflict(ruleset):
    """With nothing predicted the whole `or` clause fails with both values read."""
    _, results = decide(ruleset, robot2(), explain=True)
    r = result(results, "yield-predicted-conflict")
    assert r.fired is False
    assert r.why_not.clause == "projection.robot_conflict or projection.zone_conflict"
    assert r.why_not.values == {
        "projection.robot_conflict": False,
        "projection.zone_conflict": False,
    }


# --------------------------------------------------------------------------- follow-default-path


def test_follow_default_path_fires(ruleset):
    """Robot 2 with no conflict and not at its goal proceeds."""
    decision, _ = decide(ruleset, robot2(), explain=True)
    assert (decision.action, decision.rule) == (Action.PROCEED, "follow-default-path")


def test_follow_default_path_does_not_fire_at_goal(ruleset):
    """At the goal the rule fails on `not self.at_goal`."""
    _, results = decide(ruleset, robot2(**{"self.at_goal": True}), explain=True)
    r = result(results, "follow-default-path")
    assert r.fired is False
    assert r.why_not.clause == "not self.at_goal"
    assert r.why_not.values == {"self.at_goal": True}


def test_default_action_at_goal(ruleset):
    """Robot 2 at its goal gets the default action (yield) and no rule id."""
    decision, results = decide(ruleset, robot2(**{"self.at_goal": True}), explain=True)
    assert decision.action is Action.YIELD
    assert decision.rule is None
    assert [r.fired for r in results] == [False, False, False, False]


# --------------------------------------------------------------------------- hold / latch


def test_hold_carries_wait_while_other_still_inside(ruleset):
    """Latched and release false: wait is carried although `when` is false now."""
    facts = robot2(**{"self.zone.approaching": False, "other.zone.inside": True})
    assert not next(r for r in ruleset.rules if r.id == WAIT).when(facts)
    decision, results = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (Action.WAIT, WAIT, True)
    assert result(results, WAIT).fired is True
    assert result(results, WAIT).carried is True


def test_hold_not_carried_when_condition_still_true(ruleset):
    """Latched, release false and `when` true: the rule decides but is not marked carried."""
    facts = robot2(**{"self.zone.approaching": True, "other.zone.inside": True})
    decision, _ = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (Action.WAIT, WAIT, False)


def test_hold_released_falls_through_to_later_rules(ruleset):
    """Latched and release true: not carried, and the later default-path rule decides."""
    decision, results = decide(ruleset, robot2(), latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (
        Action.PROCEED,
        "follow-default-path",
        False,
    )
    r = result(results, WAIT)
    assert (r.fired, r.released) == (False, True)


def test_hold_released_then_predicted_conflict_yields(ruleset):
    """Released while a conflict is still predicted: the yield rule after it decides."""
    decision, _ = decide(
        ruleset, robot2(**{"projection.robot_conflict": True}), latched=WAIT, explain=True
    )
    assert (decision.action, decision.rule, decision.carried) == (
        Action.YIELD,
        "yield-predicted-conflict",
        False,
    )


def test_hold_does_not_block_earlier_rule(ruleset):
    """An earlier rule (robot 1's priority) still takes over from a latched wait."""
    facts = default_facts({"other.zone.inside": True})
    decision, _ = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (
        Action.PROCEED,
        "robot1-has-priority",
        False,
    )


def test_latch_on_rule_without_hold_is_ignored(ruleset):
    """A latch naming a rule with no `hold_until` carries nothing."""
    decision, _ = decide(ruleset, robot2(), latched="yield-predicted-conflict", explain=True)
    assert (decision.action, decision.rule, decision.carried) == (
        Action.PROCEED,
        "follow-default-path",
        False,
    )
