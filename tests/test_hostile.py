"""Hostile rule and scenario files: each is refused at load with one clear line, in bounded time."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from sa_rules.errors import SaRulesError
from sa_rules.rules import load_rules, parse_rules
from sim.scenario import parse_scenario

RULE = """name: hostile
rules:
  - id: r
    description: x
    when: {when}
    action: proceed
"""

CONDITIONS = [
    ("self.__class__", "unknown field 'self.__class__'"),
    ("self.zone.__dict__", "unknown field 'self.zone.__dict__'"),
    ("__import__('os')", "unknown function '__import__'"),
    ("eval('1')", "unknown function 'eval'"),
    ("open('/etc/passwd')", "unknown function 'open'"),
    ("getattr(self, 'x')", "unknown function 'getattr'"),
    ("(lambda: true)()", "unexpected character ':'"),
    ("[x for x in self]", "expected a value, a field or '(' but found '['"),
    ("'%s' % self.arm", "unexpected character '%'"),
    ("'{}'.format(1)", "unexpected character '.'"),
    ("f'{self.arm}'", "unexpected \"'{self.arm}'\" (column 2)"),
    ("2 ** 99999999", "expected a value, a field or '(' but found '*'"),
    ("self.x_m < 1e999", "number 1e999 is out of range"),
    ("self.x_m < 123456789012345", "is out of range"),
    ("(" * 60 + "true" + ")" * 60, "nested more than 40 levels deep"),
    ("not " * 60 + "true", "nested more than 40 levels deep"),
    ("1" + " + 1" * 150 + " > 0", "more than 100 operators in one chain"),
    ("self.loaded and " * 400 + "true", "characters long, at most 2000"),
]


@pytest.mark.parametrize(("when", "message"), CONDITIONS, ids=[c[1][:30] for c in CONDITIONS])
def test_hostile_condition_is_refused(when, message):
    """No condition reaches Python: attributes, calls, dunders, lambdas, formatting, huge values."""
    text = RULE.format(when=repr(when) if "'" not in when else '"' + when + '"')
    start = time.perf_counter()
    with pytest.raises(SaRulesError, match="hostile.yaml:5: rules\\[0\\].when: rule 'r': ") as exc:
        parse_rules(text, "hostile.yaml")
    assert message in str(exc.value) and "\n" not in str(exc.value)
    assert time.perf_counter() - start < 5  # bounded cost (generous: only catches runaways)


YAML_BOMBS = [
    ("python tag", "x: !!python/object/apply:os.system ['true']\n", "unsupported YAML tag"),
    ("python name", "x: !!python/name:os.system\n", "unsupported YAML tag"),
    ("self-referencing alias", "a: &a [*a]\n", "nested more than 50 levels deep"),
    ("deep nesting", "a: " + "[" * 3000 + "]" * 3000 + "\n", "nested more than 50 levels deep"),
    (
        "billion laughs",
        "a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n"
        + "".join(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]\n" for i in range(1, 9)),
        "alias bomb",
    ),
]


@pytest.mark.parametrize(
    ("text", "message"), [b[1:] for b in YAML_BOMBS], ids=[b[0] for b in YAML_BOMBS]
)
def test_hostile_yaml_is_refused(text, message):
    """YAML is loaded safely: no Python objects, no unbounded expansion or nesting (refused
    with the reason, not by running out of time or memory: speed is benchmarks' business)."""
    for parse in (parse_rules, parse_scenario):
        with pytest.raises(SaRulesError, match=message):
            parse(text, "bomb.yaml")


def test_very_long_file_is_refused_before_parsing(tmp_path: Path):
    """A file over the size limit is refused without being parsed."""
    big = tmp_path / "big.yaml"
    big.write_text("name: x\n" + "# padding\n" * 300_000)
    with pytest.raises(SaRulesError, match="larger than the 2000000 allowed"):
        load_rules(big)
