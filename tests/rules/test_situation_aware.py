"""The shipped `situation_aware` rule set: each rule's firing, its failure reason, and the hold."""

from __future__ import annotations

from pathlib import Path

import pytest

from sa_rules.common import Action, ArmState
from sa_rules.comprehension import decide
from sa_rules.facts import default_facts
from sa_rules.rules import load_rules

WAIT = "wait-for-priority-robot"


@pytest.fixture(scope="module")
def ruleset():
    return load_rules(Path(__file__).parents[2] / "rules" / "situation_aware.yaml")


def result(results, rule_id):
    return next(r for r in results if r.id == rule_id)


def test_rule_order(ruleset):
    """The rules are checked in the shipped order, with yield as the default action."""
    assert ruleset.ids == [
        "hold-while-sensing",
        "recover-blocked-route",
        WAIT,
        "yield-predicted-collision",
        "proceed",
    ]
    assert ruleset.default_action is Action.YIELD


# --------------------------------------------------------------------------- hold-while-sensing


def test_hold_while_sensing_fires(ruleset):
    """An arm in the sensing posture keeps the base still."""
    decision, _ = decide(ruleset, default_facts({"self.arm": "sensing"}), explain=True)
    assert (decision.action, decision.rule) == (Action.YIELD, "hold-while-sensing")


def test_hold_while_sensing_wins_over_blocked_route(ruleset):
    """Sensing is checked before recovery: a blocked route does not move a sensing robot."""
    facts = default_facts(
        {"self.arm": "sensing", "self.route.blocked": True, "self.route.has_recovery": True}
    )
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.YIELD, "hold-while-sensing")


def test_hold_while_sensing_does_not_fire_with_arm_stowed(ruleset):
    """With the arm stowed the rule fails on the arm clause, reading the arm state."""
    _, results = decide(ruleset, default_facts({}), explain=True)
    r = result(results, "hold-while-sensing")
    assert r.fired is False
    assert r.why_not.clause == "self.arm == 'sensing'"
    assert r.why_not.values == {"self.arm": ArmState.SAFE_LOCOMOTION}


def test_hold_while_sensing_does_not_fire_at_goal(ruleset):
    """Sensing at the goal fails on `not self.at_goal`."""
    _, results = decide(
        ruleset, default_facts({"self.arm": "sensing", "self.at_goal": True}), explain=True
    )
    r = result(results, "hold-while-sensing")
    assert r.fired is False
    assert r.why_not.clause == "not self.at_goal"
    assert r.why_not.values == {"self.at_goal": True}


# --------------------------------------------------------------------------- recover-blocked-route


def test_recover_blocked_route_fires(ruleset):
    """A blocked route with a recovery path available switches to recovery."""
    facts = default_facts({"self.route.blocked": True, "self.route.has_recovery": True})
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.RECOVER, "recover-blocked-route")


def test_recover_blocked_route_does_not_fire_when_already_recovering(ruleset):
    """A robot already on its recovery path fails on `not self.route.on_recovery`."""
    facts = default_facts(
        {
            "self.route.blocked": True,
            "self.route.has_recovery": True,
            "self.route.on_recovery": True,
        }
    )
    _, results = decide(ruleset, facts, explain=True)
    r = result(results, "recover-blocked-route")
    assert r.fired is False
    assert r.why_not.clause == "not self.route.on_recovery"
    assert r.why_not.values == {"self.route.on_recovery": True}


def test_recover_blocked_route_does_not_fire_without_recovery_path(ruleset):
    """A blocked route with no recovery path fails on `self.route.has_recovery`."""
    _, results = decide(ruleset, default_facts({"self.route.blocked": True}), explain=True)
    r = result(results, "recover-blocked-route")
    assert r.fired is False
    assert r.why_not.clause == "self.route.has_recovery"
    assert r.why_not.values == {"self.route.has_recovery": False}


def test_recover_blocked_route_does_not_fire_on_clear_route(ruleset):
    """A clear route fails on the first clause, `self.route.blocked`."""
    _, results = decide(ruleset, default_facts({"self.route.has_recovery": True}), explain=True)
    r = result(results, "recover-blocked-route")
    assert r.why_not.clause == "self.route.blocked"
    assert r.why_not.values == {"self.route.blocked": False}


# --------------------------------------------------------------------------- wait-for-priority-robot


def test_wait_for_priority_robot_fires_when_other_inside(ruleset):
    """Approaching without priority while the other robot is inside the zone waits."""
    facts = default_facts({"self.zone.approaching": True, "other.zone.inside": True})
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (Action.WAIT, WAIT, False)


def test_wait_for_priority_robot_fires_when_other_approaching(ruleset):
    """Approaching without priority while the other robot also approaches waits."""
    facts = default_facts({"self.zone.approaching": True, "other.zone.approaching": True})
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.WAIT, WAIT)


def test_wait_for_priority_robot_does_not_fire_with_priority(ruleset):
    """The priority holder fails on `not self.has_priority` and proceeds."""
    facts = default_facts(
        {"self.zone.approaching": True, "self.has_priority": True, "other.zone.inside": True}
    )
    decision, results = decide(ruleset, facts, explain=True)
    r = result(results, WAIT)
    assert r.fired is False
    assert r.why_not.clause == "not self.has_priority"
    assert r.why_not.values == {"self.has_priority": True}
    assert decision.rule == "proceed"


def test_wait_for_priority_robot_does_not_fire_when_other_clear(ruleset):
    """With the other robot neither in nor approaching the zone the parenthesised clause fails."""
    _, results = decide(ruleset, default_facts({"self.zone.approaching": True}), explain=True)
    r = result(results, WAIT)
    assert r.fired is False
    assert r.why_not.clause == "(other.zone.inside or other.zone.approaching)"
    assert r.why_not.values == {"other.zone.inside": False, "other.zone.approaching": False}


# --------------------------------------------------------------------------- yield-predicted-collision


def test_yield_predicted_collision_fires(ruleset):
    """A predicted robot conflict without priority yields."""
    decision, _ = decide(ruleset, default_facts({"projection.robot_conflict": True}), explain=True)
    assert (decision.action, decision.rule) == (Action.YIELD, "yield-predicted-collision")


def test_yield_predicted_collision_does_not_fire_with_priority(ruleset):
    """The priority holder fails on `not self.has_priority` and proceeds."""
    facts = default_facts({"projection.robot_conflict": True, "self.has_priority": True})
    decision, results = decide(ruleset, facts, explain=True)
    r = result(results, "yield-predicted-collision")
    assert r.fired is False
    assert r.why_not.clause == "not self.has_priority"
    assert r.why_not.values == {"self.has_priority": True}
    assert decision.rule == "proceed"


def test_yield_predicted_collision_does_not_fire_without_conflict(ruleset):
    """With no conflict predicted the rule fails on `projection.robot_conflict`."""
    _, results = decide(ruleset, default_facts({"projection.zone_conflict": True}), explain=True)
    r = result(results, "yield-predicted-collision")
    assert r.why_not.clause == "projection.robot_conflict"
    assert r.why_not.values == {"projection.robot_conflict": False}


# --------------------------------------------------------------------------- proceed


def test_proceed_fires(ruleset):
    """Nothing in the way and not at the goal: proceed."""
    decision, results = decide(ruleset, default_facts({}), explain=True)
    assert (decision.action, decision.rule) == (Action.PROCEED, "proceed")
    assert [r.id for r in results] == ruleset.ids
    assert [r.fired for r in results] == [False, False, False, False, True]


def test_proceed_does_not_fire_at_goal(ruleset):
    """At the goal the rule fails on `not self.at_goal`."""
    _, results = decide(ruleset, default_facts({"self.at_goal": True}), explain=True)
    r = result(results, "proceed")
    assert r.fired is False
    assert r.why_not.clause == "not self.at_goal"
    assert r.why_not.values == {"self.at_goal": True}


def test_default_action_at_goal(ruleset):
    """At the goal no rule fires and the default action (yield) decides with no rule id."""
    decision, _ = decide(ruleset, default_facts({"self.at_goal": True}), explain=True)
    assert decision.action is Action.YIELD
    assert decision.rule is None
    assert not decision.carried


# --------------------------------------------------------------------------- hold / latch


def test_hold_carries_wait_after_gaining_priority(ruleset):
    """Latched and release false: wait is carried although `when` is false (priority flipped)."""
    facts = default_facts(
        {"self.zone.approaching": True, "self.has_priority": True, "other.zone.inside": True}
    )
    assert not next(r for r in ruleset.rules if r.id == WAIT).when(facts)
    decision, results = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (Action.WAIT, WAIT, True)
    assert result(results, WAIT).carried is True


def test_hold_carries_wait_while_other_approaching(ruleset):
    """Latched: the other robot still approaching keeps the hold (release needs both clear)."""
    facts = default_facts({"other.zone.approaching": True})
    decision, _ = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (Action.WAIT, WAIT, True)


def test_hold_released_falls_through_to_proceed(ruleset):
    """Latched and release true: not carried, and the later proceed rule decides."""
    decision, results = decide(
        ruleset, default_facts({"self.zone.approaching": True}), latched=WAIT, explain=True
    )
    assert (decision.action, decision.rule, decision.carried) == (Action.PROCEED, "proceed", False)
    r = result(results, WAIT)
    assert (r.fired, r.released) == (False, True)


def test_hold_released_then_predicted_collision_yields(ruleset):
    """Released while a robot conflict is predicted: the yield rule after it decides."""
    facts = default_facts({"projection.robot_conflict": True})
    decision, _ = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (
        Action.YIELD,
        "yield-predicted-collision",
        False,
    )


def test_hold_does_not_block_earlier_rule(ruleset):
    """An earlier rule (sensing) still takes over from a latched wait."""
    facts = default_facts({"self.arm": "sensing", "other.zone.inside": True})
    decision, _ = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (
        Action.YIELD,
        "hold-while-sensing",
        False,
    )
