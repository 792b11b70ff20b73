"""Loading rule set files: every mistake is a one-line SaRulesError naming file, line and field."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest

from sa_rules.common import Action
from sa_rules.errors import SaRulesError
from sa_rules.rules import load_rules, parse_rules

RULE = """\
name: t
rules:
  - id: a
    description: d
    when: self.loaded
    action: proceed
"""
SECOND = """\
  - id: b
    description: e
    when: other.loaded
    action: wait
"""


def load_error(tmp_path: Path, text: str) -> tuple[str, SaRulesError]:
    """Write ``text`` to a rule file, load it, and return the file name and the error."""
    path = tmp_path / "rules.yaml"
    path.write_text(text)
    with pytest.raises(SaRulesError) as info:
        load_rules(path)
    assert "\n" not in str(info.value)
    return str(path), info.value


def test_valid_file_loads(tmp_path):
    """The minimal valid file loads with the rule's id, action and condition."""
    path = tmp_path / "rules.yaml"
    path.write_text(RULE + SECOND)
    rs = load_rules(path)
    assert rs.name == "t"
    assert rs.ids == ["a", "b"]
    assert [r.action for r in rs.rules] == [Action.PROCEED, Action.WAIT]
    assert rs.rules[1].when.text == "other.loaded"
    assert rs.default_action is Action.PROCEED
    assert rs.source == str(path)


def test_rule_line_is_recorded(tmp_path):
    """Each compiled rule remembers the line of its list item."""
    rs = parse_rules(RULE + SECOND)
    assert [r.line for r in rs.rules] == [3, 7]


def test_sha256_of_loaded_file_is_recorded(tmp_path):
    """The rule set records the sha256 of the file's bytes."""
    path = tmp_path / "rules.yaml"
    path.write_text(RULE)
    assert load_rules(path).sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


def test_sha256_changes_with_content():
    """Files differing only in a comment have different hashes."""
    assert parse_rules(RULE).sha256 != parse_rules(RULE + "# comment\n").sha256
    assert parse_rules(RULE).sha256 == hashlib.sha256(RULE.encode()).hexdigest()


def test_shipped_rule_set_hash_matches_file():
    """A shipped rule set's hash is that of its file on disk."""
    path = Path(__file__).parents[1] / "rules" / "situation_aware.yaml"
    assert load_rules(path).sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize(("literal", "value"), [("true", True), ("false", False)])
def test_yaml_boolean_when_is_accepted(literal, value):
    """A bare `when: true` (a YAML boolean) compiles to the constant condition."""
    rs = parse_rules(RULE.replace("self.loaded", literal))
    assert rs.rules[0].when.text == literal
    assert rs.rules[0].when.constant is value


def test_yaml_boolean_hold_until_is_accepted():
    """A bare `hold_until: false` compiles too."""
    rs = parse_rules(RULE + "    hold_until: false\n")
    assert rs.rules[0].hold_until.constant is False


# --------------------------------------------------------------------------- unknown keys and values


def test_unknown_top_level_key_suggests_close_key(tmp_path):
    """A misspelt `rules` key is reported as unknown with a suggestion, on its line."""
    file, exc = load_error(tmp_path, RULE.replace("rules:", "rulez:"))
    assert str(exc) == f"{file}:2: rulez: unknown key 'rulez' (did you mean 'rules'?)"
    assert (exc.file, exc.line, exc.field) == (file, 2, "rulez")


def test_unknown_top_level_key_without_close_match_lists_keys(tmp_path):
    """An unknown key with no close match lists the keys allowed there."""
    file, exc = load_error(tmp_path, RULE + "zzzzzz: 1\n")
    assert str(exc) == (
        f"{file}:7: zzzzzz: unknown key 'zzzzzz'; expected one of: name, description, priority, rules, default_action, deadlock_s, max_robots, properties"
    )


def test_unknown_rule_key_suggests_close_key(tmp_path):
    """A misspelt `action` key in a rule is reported with a suggestion."""
    file, exc = load_error(tmp_path, RULE.replace("action:", "acton:"))
    assert str(exc) == f"{file}:6: rules[0].acton: unknown key 'acton' (did you mean 'action'?)"


def test_unknown_weight_key_suggests_close_key(tmp_path):
    """A misspelt weight name is reported under priority.weights."""
    text = RULE.replace("rules:", "priority:\n  weights: {alpha: 1, gama: 2}\nrules:")
    file, exc = load_error(tmp_path, text)
    assert (
        str(exc) == f"{file}:3: priority.weights.gama: unknown key 'gama' (did you mean 'gamma'?)"
    )


def test_unknown_action_suggests_close_action(tmp_path):
    """A misspelt action value names the choices and the closest one."""
    file, exc = load_error(tmp_path, RULE.replace("action: proceed", "action: procede"))
    assert str(exc) == (
        f"{file}:6: rules[0].action: must be one of 'proceed', 'yield', 'wait', 'recover' "
        "or 'back_off' "
        "(got 'procede') (did you mean 'proceed'?)"
    )


def test_unknown_default_action(tmp_path):
    """An invalid default_action is reported on its line."""
    file, exc = load_error(tmp_path, RULE + "default_action: stop\n")
    assert (
        str(exc)
        == f"{file}:7: default_action: must be one of 'proceed', 'yield', 'wait', 'recover' or 'back_off' (got 'stop')"
    )


# --------------------------------------------------------------------------- conditions


def test_unknown_field_in_when_reports_rule_and_when_line(tmp_path):
    """A bad condition in the second rule points at that rule's `when` line and names the rule."""
    file, exc = load_error(tmp_path, RULE + SECOND.replace("other.loaded", "self.lodaed and true"))
    assert str(exc) == (
        f"{file}:9: rules[1].when: rule 'b': unknown field 'self.lodaed' (did you mean 'self.loaded'?) (column 1)"
    )
    assert (exc.line, exc.field) == (9, "rules[1].when")


def test_condition_error_column_is_reported(tmp_path):
    """The column inside the condition text is carried into the message."""
    file, exc = load_error(
        tmp_path, RULE.replace("self.loaded", "self.loaded and self.arm == 'sensng'")
    )
    assert str(exc).startswith(f"{file}:5: rules[0].when: rule 'a': 'self.arm' is one of [")
    assert str(exc).endswith("not 'sensng' (did you mean 'sensing'?) (column 29)")


def test_unknown_field_in_hold_until_reports_its_line(tmp_path):
    """A bad release condition points at the `hold_until` line."""
    file, exc = load_error(tmp_path, RULE + "    hold_until: other.zone.in\n")
    assert str(exc) == (
        f"{file}:7: rules[0].hold_until: rule 'a': unknown field 'other.zone.in' "
        "(did you mean 'other.zone.inside'?) (column 1)"
    )


def test_non_boolean_when(tmp_path):
    """A `when` that is a number expression is rejected without a column."""
    file, exc = load_error(tmp_path, RULE.replace("self.loaded", "self.urgency * 2"))
    assert str(exc) == (
        f"{file}:5: rules[0].when: rule 'a': a condition must be true or false, 'self.urgency * 2' is number"
    )


def test_yaml_number_when_is_rejected(tmp_path):
    """A bare number as `when` is not a string condition."""
    file, exc = load_error(tmp_path, RULE.replace("self.loaded", "1"))
    assert str(exc) == f"{file}:5: rules[0].when: input should be a valid string (got 1)"


# --------------------------------------------------------------------------- structure


def test_duplicate_rule_ids(tmp_path):
    """A repeated rule id points at the second one and names the first."""
    file, exc = load_error(tmp_path, RULE + SECOND.replace("id: b", "id: a"))
    assert str(exc) == f"{file}:7: rules[1].id: duplicate rule id 'a' (first used by rules[0])"


def test_missing_required_field(tmp_path):
    """A rule without a description is reported at the rule's line."""
    file, exc = load_error(tmp_path, RULE.replace("    description: d\n", ""))
    assert str(exc) == f"{file}:3: rules[0].description: required field is missing"


def test_missing_name(tmp_path):
    """A file without a name is reported at line 1."""
    file, exc = load_error(tmp_path, RULE.replace("name: t\n", ""))
    assert str(exc) == f"{file}:1: name: required field is missing"


def test_weight_of_wrong_type(tmp_path):
    """A weight that is not a number is reported with the value given."""
    text = RULE.replace("rules:", "priority:\n  weights:\n    alpha: heavy\nrules:")
    file, exc = load_error(tmp_path, text)
    assert str(exc) == (
        f"{file}:4: priority.weights.alpha: input should be a valid number, "
        "unable to parse string as a number (got 'heavy')"
    )


def test_infinite_weight(tmp_path):
    """A YAML `.inf` weight is rejected as not finite."""
    file, exc = load_error(
        tmp_path, RULE.replace("rules:", "priority:\n  weights: {beta: .inf}\nrules:")
    )
    assert str(exc) == f"{file}:3: priority.weights.beta: must be a finite number (got inf)"


def test_negative_tie_margin(tmp_path):
    """tie_margin must not be negative."""
    file, exc = load_error(tmp_path, RULE.replace("rules:", "priority:\n  tie_margin: -1\nrules:"))
    assert (
        str(exc)
        == f"{file}:3: priority.tie_margin: input should be greater than or equal to 0 (got -1)"
    )


def test_bad_rule_id(tmp_path):
    """A rule id outside the allowed pattern is rejected."""
    file, exc = load_error(tmp_path, RULE.replace("id: a", "id: A b"))
    assert (
        str(exc)
        == f"{file}:3: rules[0].id: string should match pattern '^[a-z0-9][a-z0-9_-]*$' (got 'A b')"
    )


def test_empty_rules_list(tmp_path):
    """A rule set needs at least one rule."""
    file, exc = load_error(tmp_path, "name: t\nrules: []\n")
    assert str(exc) == f"{file}:2: rules: list should have at least 1 item after validation, not 0"


def test_duplicate_yaml_key(tmp_path):
    """A key given twice is reported at the second occurrence."""
    file, exc = load_error(tmp_path, RULE + "name: u\n")
    assert str(exc) == f"{file}:7: duplicate key 'name'"


# --------------------------------------------------------------------------- file-level errors


def test_yaml_syntax_error_has_line(tmp_path):
    """A YAML syntax error names the line of the problem."""
    file, exc = load_error(tmp_path, "name: t\n  bad: indent\nrules: x\n")
    assert str(exc) == f"{file}:2: YAML syntax error: mapping values are not allowed here"
    assert exc.line == 2


@pytest.mark.parametrize("text", ["", "# only a comment\n"])
def test_empty_file(tmp_path, text):
    """A file with no document is reported as empty, with no line."""
    file, exc = load_error(tmp_path, text)
    assert str(exc) == f"{file}: file is empty, expected a YAML mapping"
    assert exc.line is None


def test_top_level_list(tmp_path):
    """A document that is not a mapping is rejected at line 1."""
    file, exc = load_error(tmp_path, "- a\n- b\n")
    assert str(exc) == f"{file}:1: expected a YAML mapping at the top level (got list)"


def test_missing_file(tmp_path):
    """A path that does not exist is a located error, not FileNotFoundError."""
    path = tmp_path / "nope.yaml"
    with pytest.raises(SaRulesError, match="^" + re.escape(f"{path}: file not found") + "$"):
        load_rules(path)


def test_parse_rules_default_file_name():
    """parse_rules names the source `<string>` unless told otherwise."""
    with pytest.raises(
        SaRulesError, match="^" + re.escape("<string>:2: rulez: unknown key 'rulez'")
    ):
        parse_rules(RULE.replace("rules:", "rulez:"))
