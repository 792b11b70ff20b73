"""Rule tests as data: YAML cases that pin what a rule set decides in a given situation.

A test file names a rule set and lists cases. A case gives only the facts that matter (the
rest are neutral defaults, see :func:`sa_rules.facts.default_facts`), optionally the rule
held from earlier ticks, and the expected action and deciding rule::

    rules: ../situation_aware.yaml
    cases:
      - name: the loaded robot takes the aisle
        given: {self.loaded: true, self.has_priority: true, self.zone.approaching: true}
        expect: {action: proceed, rule: proceed}
    tables:
      - name: recovery
        given: {self.route.has_recovery: true}        # shared by every row
        columns: [self.route.blocked, self.route.on_recovery, action, rule]
        rows:
          - [true, false, recover, recover-blocked-route]
          - [false, false, proceed, proceed]

``rule: null`` expects the rule set's default action; ``carried: true`` expects the decision
to come from a held rule. A case may instead expect only the action to be among some
(``expect: {action_in: [wait, yield]}``) or none of some (``expect: {not_action: [proceed]}``),
whichever rule decides: what a property's counterexample (``sa-rules verify --emit-tests``)
expects.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from sa_rules.common import Action
from sa_rules.comprehension import decide
from sa_rules.errors import SaRulesError, did_you_mean
from sa_rules.facts import FIELDS, default_facts
from sa_rules.loading import Located, expect_kind, kind_of, read_yaml, validate
from sa_rules.rules import RuleSet, load_rules
from sa_rules.text import Title

EXPECT_KEYS = ("action", "rule", "carried")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Expect(_Strict):
    action: Action | None = Field(None, description="The action decided (give `rule` too).")
    rule: str | None = Field(
        None, description="The deciding rule; null for the default action (required with action)."
    )
    carried: bool | None = Field(None, description="Whether the decision came from a held rule.")
    action_in: list[Action] | None = Field(
        None, min_length=1, description="Instead of action: the action is one of these."
    )
    not_action: list[Action] | None = Field(
        None, min_length=1, description="Instead of action: the action is none of these."
    )

    @model_validator(mode="after")
    def _one_expectation(self) -> Expect:
        given = [k for k in ("action", "action_in", "not_action") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of action, action_in, not_action")
        if self.action is not None and "rule" not in self.model_fields_set:
            raise ValueError("rule is required with action (null: the default action)")
        if self.action is None and "rule" in self.model_fields_set:
            raise ValueError(f"rule goes with action, not with {given[0]}")
        return self

    def met(self, decision: Any) -> bool:
        if self.action_in is not None:
            ok = decision.action in self.action_in
        elif self.not_action is not None:
            ok = decision.action not in self.not_action
        else:
            ok = decision.action == self.action and decision.rule == self.rule
        return ok and (self.carried is None or decision.carried == self.carried)


class Case(_Strict):
    name: Title = Field(description="One line of at most 120 characters (shown as PASS/FAIL).")
    given: dict[str, Any] = Field(
        default_factory=dict, description="Facts that differ from the defaults."
    )
    held: str | None = Field(None, description="The rule held (latched) from earlier ticks.")
    expect: Expect


class Table(_Strict):
    name: Title = Field(description="One line of at most 120 characters (shown as PASS/FAIL).")
    given: dict[str, Any] = Field(default_factory=dict, description="Facts shared by every row.")
    held: str | None = None
    columns: list[str] = Field(min_length=1, description="Fact paths, then action, rule, carried.")
    rows: list[list[Any]] = Field(min_length=1)


class RuleTestFile(_Strict):
    """A rule test file (``rules/tests/*.yaml``)."""

    rules: str = Field(description="The rule set file, relative to this test file.")
    cases: list[Case] = []
    tables: list[Table] = []


@dataclass(frozen=True)
class CaseResult:
    file: str
    line: int | None
    name: str
    passed: bool
    decided: str | None
    """The rule that decided (None: the default action)."""
    message: str
    """For a failure: what was expected, what happened, and why."""


def _value(path: str, value: Any) -> Any:
    """Check a given fact value against its declared type."""
    t = FIELDS[path][0]
    if isinstance(t, type) and issubclass(t, Enum):
        choices = [m.value for m in t]
        if value not in choices:
            raise ValueError(
                f"must be one of {choices} (got {value!r}){did_you_mean(str(value), choices)}"
            )
        return t(value)
    if t is bool and not isinstance(value, bool):
        raise ValueError(f"must be true or false (got {value!r})")
    if t in (int, float) and (isinstance(value, bool) or not isinstance(value, int | float)):
        raise ValueError(f"must be a number (got {value!r})")
    return value


def _facts(doc: Located, where: tuple, given: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for path, value in given.items():
        if path not in FIELDS:
            raise doc.error(
                (*where, path), f"unknown fact '{path}'{did_you_mean(path, list(FIELDS))}"
            )
        try:
            out[path] = _value(path, value)
        except ValueError as exc:
            raise doc.error((*where, path), str(exc)) from None
    return default_facts(out)


def _resolve_rules(doc: Located, name: str) -> RuleSet:
    p = Path(name)
    if not p.is_absolute():
        p = Path(doc.file).parent / p
    if not p.is_file():
        raise doc.error(
            ("rules",), f"rule set file '{name}' not found (relative to {Path(doc.file).parent})"
        )
    return load_rules(p)


def _check_rule_id(doc: Located, where: tuple, ruleset: RuleSet, rid: str | None) -> None:
    if rid is not None and rid not in ruleset.ids:
        raise doc.error(where, f"no rule '{rid}' in {ruleset.name}{did_you_mean(rid, ruleset.ids)}")


def run_file(path: str | Path) -> tuple[RuleSet, list[CaseResult]]:
    """Run every case of one rule test file."""
    doc = read_yaml(path)
    expect_kind(doc, "rule test")
    spec = validate(RuleTestFile, doc)
    ruleset = _resolve_rules(doc, spec.rules)
    results = []
    items: list[tuple[tuple, str, dict[str, Any], str | None, Expect]] = []
    for i, c in enumerate(spec.cases):
        items.append((("cases", i), c.name, c.given, c.held, c.expect))
    for i, t in enumerate(spec.tables):
        facts_cols = [c for c in t.columns if c not in EXPECT_KEYS]
        repeated = sorted({c for c in t.columns if t.columns.count(c) > 1})
        if repeated:
            raise doc.error(("tables", i, "columns"), f"repeated column {', '.join(repeated)}")
        if "action" not in t.columns or "rule" not in t.columns:
            raise doc.error(("tables", i, "columns"), "columns must include 'action' and 'rule'")
        for r, row in enumerate(t.rows):
            if len(row) != len(t.columns):
                raise doc.error(
                    ("tables", i, "rows", r),
                    f"row has {len(row)} values for {len(t.columns)} columns",
                )
            values = dict(zip(t.columns, row, strict=True))
            given = {**t.given, **{k: values[k] for k in facts_cols}}
            try:
                expect = Expect.model_validate({k: values[k] for k in EXPECT_KEYS if k in values})
            except ValidationError as exc:
                err = exc.errors(include_url=False)[0]
                raise doc.error(
                    ("tables", i, "rows", r),
                    f"{err['loc'][0]}: {err['msg'][0].lower()}{err['msg'][1:]} (got {err.get('input')!r})",
                ) from None
            label = ", ".join(f"{k}={_yaml(values[k])}" for k in facts_cols)
            items.append((("tables", i, "rows", r), f"{t.name} [{label}]", given, t.held, expect))
    for where, name, given, held, expect in items:
        facts = _facts(doc, (*where, "given") if where[0] == "cases" else where, given)
        _check_rule_id(doc, (*where, "held") if where[0] == "cases" else where, ruleset, held)
        _check_rule_id(
            doc,
            (*where, "expect", "rule") if where[0] == "cases" else where,
            ruleset,
            expect.rule,
        )
        decision, trace = decide(ruleset, facts, held, explain=True)
        ok = expect.met(decision)
        message = "" if ok else _why(expect, decision, trace)
        results.append(CaseResult(doc.file, doc.line(where), name, ok, decision.rule, message))
    return ruleset, results


def _yaml(v: Any) -> str:
    return ("true" if v else "false") if isinstance(v, bool) else str(v)


def coverage(ruleset: RuleSet, results: list[CaseResult]) -> dict[str, int]:
    """Per rule, how many cases it decided (0: no case makes it fire)."""
    counts = dict.fromkeys(ruleset.ids, 0)
    for r in results:
        if r.decided in counts:
            counts[r.decided] += 1
    return counts


def _why(expect: Expect, decision: Any, trace: Any) -> str:
    got = f"{decision.action.value} by {decision.rule or 'the default action'}"
    if decision.carried:
        got += " (held)"
    if expect.action_in is not None:
        want = "one of " + ", ".join(a.value for a in expect.action_in)
    elif expect.not_action is not None:
        want = "none of " + ", ".join(a.value for a in expect.not_action)
    else:
        assert expect.action is not None
        want = f"{expect.action.value} by {expect.rule or 'the default action'}"
    if expect.carried is not None:
        want += " (held)" if expect.carried else " (not held)"
    msg = f"expected {want}, got {got}"
    if expect.action is not None and expect.rule is not None:
        mine = next(r for r in trace if r.id == expect.rule)
        if not mine.fired and mine.why_not is not None:
            msg += f"; '{mine.id}' did not fire: {mine.why_not.render()}"
        elif mine.fired and decision.rule != mine.id:
            msg += f"; '{mine.id}' fired, but '{decision.rule}' comes first"
    return msg


def discover(paths: list[Path]) -> list[Path]:
    """Test files under ``paths`` (directories are searched for ``*.yaml``)."""
    out: list[Path] = []
    for p in paths:
        if (
            p.is_dir()
        ):  # the rule test files in it (rule sets and scenarios beside them are skipped)
            out += [f for f in sorted(p.glob("*.yaml")) if _is_rule_test(f)]
        else:
            out.append(p)
    if not out:
        raise SaRulesError(f"no rule test files found in {', '.join(map(str, paths))}")
    return out


def _is_rule_test(path: Path) -> bool:
    try:
        return kind_of(read_yaml(path).data) == "rule test"
    except SaRulesError:
        return True  # let run_file report what is wrong with it
