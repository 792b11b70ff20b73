"""The shipped `independent` rule set: every rule fires and fails for the expected reason."""

from __future__ import annotations

from pathlib import Path

import pytest

from sa_rules.common import Action
from sa_rules.comprehension import decide
from sa_rules.facts import default_facts
from sa_rules.rules import load_rules


@pytest.fixture(scope="module")
def ruleset():
    return load_rules(Path(__file__).parents[2] / "rules" / "independent.yaml")


def result(results, rule_id):
    return next(r for r in results if r.id == rule_id)


def test_rule_order(ruleset):
    """The rule set holds exactly the one rule, with yield as its default action."""
    assert ruleset.ids == ["follow-default-path"]
    assert ruleset.default_action is Action.YIELD


def test_follow_default_path_fires(ruleset):
    """A robot not at its goal proceeds along its default path."""
    decision, _ = decide(ruleset, default_facts({}), explain=True)
    assert decision.action is Action.PROCEED
    assert decision.rule == "follow-default-path"
    assert not decision.carried


def test_follow_default_path_ignores_other_robot_and_conflicts(ruleset):
    """Shared-zone occupancy and predicted conflicts do not change the decision."""
    facts = default_facts(
        {
            "self.zone.approaching": True,
            "other.zone.inside": True,
            "zone.occupied": True,
            "projection.robot_conflict": True,
            "projection.zone_conflict": True,
            "self.arm": "sensing",
        }
    )
    decision, _ = decide(ruleset, facts, explain=True)
    assert (decision.action, decision.rule) == (Action.PROCEED, "follow-default-path")


def test_follow_default_path_does_not_fire_at_goal(ruleset):
    """At the goal the rule fails on `not self.at_goal`."""
    _, results = decide(ruleset, default_facts({"self.at_goal": True}), explain=True)
    r = result(results, "follow-default-path")
    assert r.fired is False
    assert r.why_not.clause == "not self.at_goal"
    assert r.why_not.values == {"self.at_goal": True}


def test_default_action_at_goal(ruleset):
    """With no rule firing the rule set's default action (yield) decides, with no rule id."""
    decision, _ = decide(ruleset, default_facts({"self.at_goal": True}), explain=True)
    assert decision.action is Action.YIELD
    assert decision.rule is None
    assert not decision.carried
