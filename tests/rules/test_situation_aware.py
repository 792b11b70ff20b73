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
        "back-off-from-deadlock",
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


# --------------------------------------------------------------------------- back-off-from-deadlock

BACK_OFF = "back-off-from-deadlock"


def test_back_off_fires_for_the_member_that_gives_way(ruleset):
    """In a deadlock, the member whose rank is the one chosen to give way backs off."""
    facts = default_facts(
        {"self.in_deadlock": True, "self.rank": 2, "deadlock.lowest_rank": 2, "deadlock.members": 2}
    )
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.BACK_OFF, BACK_OFF)


def test_back_off_does_not_fire_for_the_other_members(ruleset):
    """The member that does not give way fails on the rank clause."""
    facts = default_facts(
        {"self.in_deadlock": True, "self.rank": 1, "deadlock.lowest_rank": 2, "deadlock.members": 2}
    )
    _, results = decide(ruleset, facts, explain=True)
    r = result(results, BACK_OFF)
    assert r.fired is False
    assert r.why_not.clause == "self.rank == deadlock.lowest_rank"
    assert r.why_not.values == {"self.rank": 1, "deadlock.lowest_rank": 2}


def test_back_off_does_not_fire_outside_a_deadlock(ruleset):
    """No deadlock: the rule fails on its first clause."""
    _, results = decide(ruleset, default_facts({"self.rank": 2}), explain=True)
    r = result(results, BACK_OFF)
    assert r.why_not.clause == "self.in_deadlock"
    assert r.why_not.values == {"self.in_deadlock": False}


def test_back_off_goes_on_while_a_robot_is_held_by_it(ruleset):
    """Latched: the deadlock is broken (the cycle is gone) but a robot is still held by this
    one, so it goes on backing off."""
    facts = default_facts({"self.blocking": 1})
    decision, _ = decide(ruleset, facts, latched=BACK_OFF, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (Action.BACK_OFF, BACK_OFF, True)


def test_back_off_ends_when_no_robot_is_held_by_it(ruleset):
    """Latched and nobody held by it: released, and the robot waits for the zone again."""
    facts = default_facts({"self.zone.approaching": True, "self.blocking": 0})
    decision, results = decide(ruleset, facts, latched=BACK_OFF, explain=True)
    assert (decision.action, decision.rule) == (Action.WAIT, WAIT)
    assert result(results, BACK_OFF).released is True


# --------------------------------------------------------------------------- wait-for-priority-robot


def test_wait_fires_until_admitted(ruleset):
    """Approaching and not admitted to the zone (it is held, or another is first in the queue):
    wait."""
    facts = default_facts({"self.zone.approaching": True, "self.queue_position": 1})
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (Action.WAIT, WAIT, False)


def test_wait_does_not_fire_when_admitted(ruleset):
    """Admitted to the zone, the robot fails on `not self.zone.admitted` and proceeds."""
    facts = default_facts({"self.zone.approaching": True, "self.zone.admitted": True})
    decision, results = decide(ruleset, facts, explain=True)
    r = result(results, WAIT)
    assert r.fired is False
    assert r.why_not.clause == "not self.zone.admitted"
    assert r.why_not.values == {"self.zone.admitted": True}
    assert decision.rule == "proceed"


def test_wait_does_not_fire_far_from_the_zone(ruleset):
    """Not approaching the zone: the first clause fails."""
    _, results = decide(ruleset, default_facts({}), explain=True)
    r = result(results, WAIT)
    assert r.why_not.clause == "self.zone.approaching"
    assert r.why_not.values == {"self.zone.approaching": False}


# --------------------------------------------------------------------------- yield-predicted-collision


def test_yield_predicted_collision_fires_for_a_higher_ranked_robot(ruleset):
    """A predicted robot conflict with a higher-ranked robot yields."""
    facts = default_facts({"projection.robot_conflict": True, "self.rank": 2, "other.rank": 1})
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.YIELD, "yield-predicted-collision")


def test_yield_predicted_collision_fires_for_a_robot_standing_in_the_way(ruleset):
    """Where another robot stands is in the way: yield, whatever the ranks."""
    facts = default_facts({"projection.standing_conflict": True, "self.rank": 1, "other.rank": 2})
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.YIELD, "yield-predicted-collision")


def test_yield_predicted_collision_does_not_fire_for_a_lower_ranked_robot(ruleset):
    """The higher-ranked robot of a conflict between moving robots proceeds: both clauses fail,
    the why-not names the first alternative's failing clause."""
    facts = default_facts({"projection.robot_conflict": True, "self.rank": 1, "other.rank": 2})
    decision, results = decide(ruleset, facts, explain=True)
    r = result(results, "yield-predicted-collision")
    assert r.fired is False
    assert decision.rule == "proceed"


def test_yield_predicted_collision_does_not_fire_without_conflict(ruleset):
    """With no conflict predicted the rule does not fire."""
    _, results = decide(ruleset, default_facts({"projection.zone_conflict": True}), explain=True)
    assert result(results, "yield-predicted-collision").fired is False


# --------------------------------------------------------------------------- proceed


def test_proceed_fires(ruleset):
    """Nothing in the way and not at the goal: proceed."""
    decision, results = decide(ruleset, default_facts({}), explain=True)
    assert (decision.action, decision.rule) == (Action.PROCEED, "proceed")
    assert [r.id for r in results] == ruleset.ids
    assert [r.fired for r in results] == [False, False, False, False, False, True]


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


def test_hold_carries_wait_until_admitted(ruleset):
    """Latched and not admitted: wait is carried although `when` is false (it left the
    approach distance, say, on its way to the waiting point)."""
    facts = default_facts({"self.zone.approaching": False})
    decision, results = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (Action.WAIT, WAIT, True)
    assert result(results, WAIT).carried is True


def test_hold_released_falls_through_to_proceed(ruleset):
    """Latched and admitted: not carried, and the later proceed rule decides."""
    decision, results = decide(
        ruleset,
        default_facts({"self.zone.approaching": True, "self.zone.admitted": True}),
        latched=WAIT,
        explain=True,
    )
    assert (decision.action, decision.rule, decision.carried) == (Action.PROCEED, "proceed", False)
    r = result(results, WAIT)
    assert (r.fired, r.released) == (False, True)


def test_hold_released_then_predicted_collision_yields(ruleset):
    """Released while a conflict with a higher-ranked robot is predicted: the yield rule
    after it decides."""
    facts = default_facts(
        {"self.zone.admitted": True, "projection.robot_conflict": True, "self.rank": 2,
         "other.rank": 1}
    )  # fmt: skip
    decision, _ = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (
        Action.YIELD,
        "yield-predicted-collision",
        False,
    )


def test_hold_does_not_block_earlier_rule(ruleset):
    """An earlier rule (sensing) still takes over from a latched wait."""
    facts = default_facts({"self.arm": "sensing"})
    decision, _ = decide(ruleset, facts, latched=WAIT, explain=True)
    assert (decision.action, decision.rule, decision.carried) == (
        Action.YIELD,
        "hold-while-sensing",
        False,
    )
