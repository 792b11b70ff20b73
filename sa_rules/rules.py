"""Rule sets: the YAML file format, its validation, and the compiled form the engine runs.

A rule set declares the priority weights of P_i = αL_i + βQ_i − γD_i − δC_i and an ordered
list of rules. Each rule has a condition over the facts of :mod:`sa_rules.facts` and an
action; the first rule whose condition holds decides. A rule with ``hold_until`` latches:
once it has decided, it keeps deciding (its condition is taken as true) until the release
condition holds, though earlier rules can still take over.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, field_validator

from sa_rules.common import Action
from sa_rules.conditions import Condition, ConditionError, first_match
from sa_rules.errors import SaRulesError
from sa_rules.facts import FIELD_RANGES, FIELD_TYPES, LIVENESS_FACTS, QUEUE_FACTS, QUEUE_PATHS
from sa_rules.loading import Located, expect_kind, parse_yaml, read_yaml, validate_all
from sa_rules.text import Description, RuleId, RuleSetName


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Weights(_Strict):
    """Weights of the priority score P_i = αL_i + βQ_i − γD_i − δC_i."""

    alpha: float = Field(1.0, description="α: weight of the load state L_i (0/1).")
    beta: float = Field(1.0, description="β: weight of the task urgency Q_i.")
    gamma: float = Field(1.0, description="γ: weight of the distance D_i to the shared zone (m).")
    delta: float = Field(1.0, description="δ: weight of the predicted conflict cost C_i.")


class Priority(_Strict):
    weights: Weights = Field(default_factory=Weights)
    tie_margin: float = Field(
        0.25,
        ge=0.0,
        description="Scores closer than this are a tie; the robot with the lower index wins it.",
    )


class RuleSpec(_Strict):
    id: RuleId = Field(
        description="Unique id: at most 64 lower-case letters, digits, '-' and '_', starting "
        "with a letter or digit."
    )
    description: Description = Field(
        description="What the rule does and why, at most 2000 characters."
    )
    when: str = Field(description="Condition over the facts (see `sa-rules schema rules`).")
    action: Action
    hold_until: str | None = Field(
        None, description="Release condition: once fired, the rule keeps deciding until this holds."
    )

    @field_validator("when", "hold_until", mode="before")
    @classmethod
    def _bool_literal(cls, v: object) -> object:
        # YAML reads a bare `when: true` as a boolean; the language spells it the same.
        return ("true" if v else "false") if isinstance(v, bool) else v


PROPERTY_KINDS = ("never", "always", "never_both", "exactly_one")
"""The verdict keys of a property, exactly one per property (the last two: pair only)."""


class PropertySpec(_Strict):
    """A property ``sa-rules verify`` proves of the rule set (docs/verify.md): where ``when``
    holds, the decision is ``never`` one of some actions, or ``always`` one of them."""

    id: RuleId = Field(
        description="Unique id among the file's properties (same form as a rule id)."
    )
    description: Description = Field(
        "", description="What the property says, at most 2000 characters."
    )
    when: str = Field(
        "true",
        description="Condition over the facts (the rules' language) where the property applies; "
        "in a pair property, read from robot A's view (self: A, other: B).",
    )
    when_other: str | None = Field(
        None,
        description="Pair only: a condition read from robot B's view (self: B, other: A) that "
        "must also hold.",
    )
    pair: bool = Field(
        False,
        description="A two-robot property: both robots' decisions in one two-robot situation, "
        "each the other's other (sa_rules.facts.PAIR_RELATIONS link the two views).",
    )
    never: list[Action] | None = Field(
        None, min_length=1, description="The decision is none of these (pair: neither robot's)."
    )
    always: list[Action] | None = Field(
        None, min_length=1, description="The decision is one of these (pair: both robots')."
    )
    never_both: list[Action] | None = Field(
        None, min_length=1, description="Pair only: not both robots' decisions are among these."
    )
    exactly_one: list[Action] | str | None = Field(
        None,
        description="Pair only: exactly one robot's decision is among these actions, or (a "
        "string) exactly one robot's own view satisfies this condition.",
    )

    @field_validator("when", "when_other", "exactly_one", mode="before")
    @classmethod
    def _bool_literal(cls, v: object) -> object:
        return ("true" if v else "false") if isinstance(v, bool) else v


class PropertiesFile(_Strict):
    """A properties-only file (``rules/properties/*.yaml``): properties to prove of any rule set
    (``sa-rules verify RULES --properties FILE``)."""

    description: Description = Field("", description="Free text, at most 2000 characters.")
    properties: list[PropertySpec] = Field(min_length=1)


class RuleSetFile(_Strict):
    """A rule set file (``rules/*.yaml``)."""

    name: RuleSetName = Field(
        description="The rule set's name: at most 64 letters, digits, '_', '-' and '.', starting "
        "with a letter or digit (shown in every table and trace)."
    )
    description: Description = Field("", description="Free text, at most 2000 characters.")
    priority: Priority = Field(default_factory=Priority)
    rules: list[RuleSpec] = Field(min_length=1)
    default_action: Action = Field(Action.PROCEED, description="The action when no rule fires.")
    deadlock_s: PositiveFloat | None = Field(
        None,
        description="No progress toward any goal for this long (while not every robot has "
        "arrived) is a deadlock the rules see (self.in_deadlock); default: the scenario's "
        "deadlock_s.",
    )
    max_robots: int | None = Field(
        None,
        ge=2,
        description="The most robots the rules tell apart (a rule set written for two, say, "
        "whose 'other' is the one other robot); a scenario with more is refused.",
    )
    properties: list[PropertySpec] = Field(
        default_factory=list,
        description="What `sa-rules verify` proves of the rule set (docs/verify.md); the engine "
        "never reads them.",
    )


@dataclass(frozen=True, slots=True)
class Decision:
    action: Action
    rule: str | None
    """The id of the rule that decided, or ``None`` for the rule set's default action."""
    carried: bool = False
    """True when a held rule decided because its release condition did not hold yet."""


@dataclass(frozen=True)
class Rule:
    id: str
    description: str
    action: Action
    when: Condition
    hold_until: Condition | None
    line: int | None

    @cached_property
    def blames(self) -> tuple[bool, bool]:
        """Whom a robot this rule holds (wait, yield) is held by, for the wait-for graph:
        (``other``, the robots ahead of it in the zone queue), from the facts the rule reads:
        a rule that reads ``other.*`` is held by that robot, one that reads the zone's
        admission (``self.zone.admitted``, ``self.queue_position``, ``others.*``, ``zone.*``)
        by the robots ahead of it in the queue."""
        paths = set(self.when.paths) | set(self.hold_until.paths if self.hold_until else ())
        return (
            any(p.startswith("other.") for p in paths),
            any(p in QUEUE_PATHS or p.startswith(("others.", "zone.")) for p in paths),
        )


@dataclass(frozen=True)
class Property:
    """A checked property (:class:`PropertySpec`): ``kind`` one of :data:`PROPERTY_KINDS`,
    ``actions`` its actions (empty when ``each``, an ``exactly_one`` condition, is given)."""

    id: str
    description: str
    when: Condition
    kind: str
    actions: frozenset[Action]
    pair: bool = False
    when_other: Condition | None = None
    each: Condition | None = None
    source: str = ""
    line: int | None = None

    @property
    def verdict(self) -> str:
        """The verdict as YAML writes it, e.g. ``never: [proceed, recover]``."""
        if self.each is not None:
            return f"exactly_one: '{self.each.text}'"
        return f"{self.kind}: [{', '.join(sorted(a.value for a in self.actions))}]"


@dataclass(frozen=True)
class RuleSet:
    """A validated, compiled rule set."""

    name: str
    description: str
    weights: Weights
    tie_margin: float
    rules: tuple[Rule, ...]
    default_action: Action
    source: str
    sha256: str
    deadlock_s: float | None = None
    """The rule set's no-progress time (None: the scenario's)."""
    max_robots: int | None = None
    """The most robots the rule set tells apart (None: any number)."""
    properties: tuple[Property, ...] = ()
    """What ``sa-rules verify`` proves of it (the engine never reads them)."""

    @property
    def ids(self) -> list[str]:
        return [r.id for r in self.rules]

    @cached_property
    def first_match(self) -> Callable[[Mapping[str, Any], str | None], Decision]:
        """The hot path: ``first_match(facts, latched)`` is the decision, from one generated
        function for the whole rule set (see :func:`sa_rules.conditions.first_match`)."""
        cases = [
            (
                r.when,
                r.hold_until,
                r.id,
                Decision(r.action, r.id),
                Decision(r.action, r.id, carried=True),
            )
            for r in self.rules
        ]
        default = Decision(self.default_action, None)
        return first_match(cases, default)

    @cached_property
    def uses_projection(self) -> bool:
        """Whether a decision can depend on the projection: a rule reads ``projection.*``, or
        the conflict cost C_i weighs in the score (δ ≠ 0). If not, a trial need not project."""
        return self.weights.delta != 0.0 or any(p.startswith("projection.") for p in self.reads)

    @cached_property
    def latching(self) -> frozenset[str]:
        """The ids of the rules with ``hold_until``."""
        return frozenset(r.id for r in self.rules if r.hold_until is not None)

    @cached_property
    def reads_queue(self) -> bool:
        """Whether a decision can depend on the zone's queue (admission, queue position, who
        lets whom pass): a rule reads one of those facts, or holds robots by the queue."""
        return bool(self.reads & QUEUE_FACTS) or any(q for _, q in self.blames.values())

    @cached_property
    def reads_liveness(self) -> bool:
        """Whether a decision can depend on the wait-for graph (deadlocks, who holds whom)."""
        return bool(self.reads & LIVENESS_FACTS)

    @cached_property
    def blames(self) -> dict[str, tuple[bool, bool]]:
        """Per rule id: whom it holds a robot back for (:attr:`Rule.blames`)."""
        return {r.id: r.blames for r in self.rules}

    @cached_property
    def reads(self) -> frozenset[str]:
        """Every fact path a condition of the rule set reads."""
        conditions = [c for r in self.rules for c in (r.when, r.hold_until) if c is not None]
        return frozenset(p for c in conditions for p in c.paths)


def load_rules(path: str | Path) -> RuleSet:
    """Load, validate and compile a rule set file; problems raise a located SaRulesError."""
    return compile_rules(read_yaml(path))


def parse_rules(text: str, file: str = "<string>") -> RuleSet:
    return compile_rules(parse_yaml(text, file))


def compile_rules(doc: Located) -> RuleSet:
    """Compile a parsed rule set file; the first problem is raised."""
    expect_kind(doc, "rule set")
    ruleset, problems = compile_all(doc)
    if problems:
        raise problems[0]
    assert ruleset is not None
    return ruleset


def _note_id(
    doc: Located,
    key: str,
    noun: str,
    i: int,
    ident: Any,
    seen: dict[str, int],
    problems: list[SaRulesError],
) -> None:
    """Record ``key[i]``'s id in ``seen``, or, if an earlier entry has it, the problem."""
    if not isinstance(ident, str):
        return
    if ident in seen:
        problems.append(
            doc.error(
                (key, i, "id"),
                f"duplicate {noun} id '{ident}' (first used by {key}[{seen[ident]}])",
            )
        )
    seen.setdefault(ident, i)


def compile_all(doc: Located) -> tuple[RuleSet | None, list[SaRulesError]]:
    """Compile a parsed rule set file: every problem found, and the rule set when the file's
    structure and conditions are sound (so that it can still be linted)."""
    spec, problems = validate_all(RuleSetFile, doc)
    raw = doc.data.get("rules") if isinstance(doc.data, dict) else None
    raw_rules = raw if isinstance(raw, list) else []
    seen: dict[str, int] = {}
    rules = []
    for i, r in enumerate(raw_rules):
        if not isinstance(r, dict):
            continue
        rid = r.get("id")
        _note_id(doc, "rules", "rule", i, rid, seen, problems)
        conditions = []
        for key in ("when", "hold_until"):
            text = r.get(key)
            if isinstance(text, bool):  # YAML reads a bare `true` as a boolean
                text = "true" if text else "false"
            try:
                conditions.append(
                    Condition(text, FIELD_TYPES, FIELD_RANGES) if isinstance(text, str) else None
                )
            except ConditionError as exc:
                conditions.append(None)
                column = f" (column {exc.column})" if exc.column else ""
                problems.append(
                    doc.error(("rules", i, key), f"rule '{rid}': {exc.message}{column}")
                )
        if spec is not None and conditions[0] is not None:
            s = spec.rules[i]
            rules.append(
                Rule(
                    s.id,
                    s.description,
                    s.action,
                    conditions[0],
                    conditions[1],
                    doc.line(("rules", i)),
                )
            )
    properties = compile_properties(doc, spec.properties if spec is not None else None, problems)
    if spec is None or len(rules) != len(spec.rules) or properties is None:
        return None, problems
    return RuleSet(
        name=spec.name,
        description=spec.description,
        weights=spec.priority.weights,
        tie_margin=spec.priority.tie_margin,
        rules=tuple(rules),
        default_action=spec.default_action,
        deadlock_s=spec.deadlock_s,
        max_robots=spec.max_robots,
        properties=properties,
        source=doc.file,
        sha256=doc.sha256,
    ), problems


def _condition(doc: Located, where: tuple, what: str, text: object) -> Condition:
    if isinstance(text, bool):
        text = "true" if text else "false"
    try:
        return Condition(str(text), FIELD_TYPES, FIELD_RANGES)
    except ConditionError as exc:
        column = f" (column {exc.column})" if exc.column else ""
        raise doc.error(where, f"{what}: {exc.message}{column}") from None


def compile_properties(
    doc: Located, specs: list[PropertySpec] | None, problems: list[SaRulesError]
) -> tuple[Property, ...] | None:
    """The checked properties of a file's ``properties:`` (``specs``: the validated ones, None
    when the file did not validate); each problem is appended, located, to ``problems`` and
    the result is then None."""
    raw = doc.data.get("properties") if isinstance(doc.data, dict) else None
    raw_props = raw if isinstance(raw, list) else []
    seen: dict[str, int] = {}
    out: list[Property] = []
    before = len(problems)
    for i, r in enumerate(raw_props):
        if not isinstance(r, dict):
            continue
        pid = r.get("id")
        what = f"property '{pid}'"
        _note_id(doc, "properties", "property", i, pid, seen, problems)
        kinds = [k for k in PROPERTY_KINDS if r.get(k) is not None]
        if len(kinds) != 1:
            problems.append(
                doc.error(
                    ("properties", i),
                    f"{what}: give exactly one of never, always, never_both, exactly_one"
                    + (f" (got {', '.join(kinds)})" if kinds else ""),
                )
            )
        for key in ("when_other", "never_both", "exactly_one"):
            if r.get(key) is not None and r.get("pair") is not True:
                problems.append(
                    doc.error(("properties", i, key), f"{what}: {key} needs pair: true")
                )
        conditions: dict[str, Condition | None] = {}
        for key in ("when", "when_other", "exactly_one"):
            text = r.get(key, "true" if key == "when" else None)
            if text is None or (key == "exactly_one" and not isinstance(text, (str, bool))):
                conditions[key] = None
                continue
            try:
                conditions[key] = _condition(doc, ("properties", i, key), what, text)
            except SaRulesError as exc:
                problems.append(exc)
        if specs is None or len(problems) > before:
            continue
        s = specs[i]
        kind = kinds[0]
        acts = getattr(s, kind)
        when = conditions["when"]
        assert when is not None
        out.append(
            Property(
                id=s.id,
                description=s.description,
                when=when,
                kind=kind,
                actions=frozenset(acts) if isinstance(acts, list) else frozenset(),
                pair=s.pair,
                when_other=conditions["when_other"],
                each=conditions["exactly_one"],
                source=doc.file,
                line=doc.line(("properties", i)),
            )
        )
    if specs is None or len(problems) > before:
        return None
    return tuple(out)


def load_properties(path: str | Path) -> tuple[Property, ...]:
    """Load a properties-only file (:class:`PropertiesFile`); problems raise a located
    SaRulesError (the first one)."""
    doc = read_yaml(path)
    if isinstance(doc.data, dict) and "rules" in doc.data:
        raise SaRulesError(
            "is a rule set file, not a properties file (its own properties are verified "
            "with it: name it as RULES)",
            file=doc.file,
            line=1,
        )
    spec, problems = validate_all(PropertiesFile, doc)
    props = compile_properties(doc, spec.properties if spec is not None else None, problems)
    if problems:
        raise problems[0]
    assert props is not None
    return props


def lint_rules(ruleset: RuleSet, doc: Located) -> list[SaRulesError]:
    """Problems in a rule set that loads: constant conditions, rules that can never fire, and
    divisors that can be 0.

    A rule can never fire when an earlier rule's condition holds whenever its own does: the
    earlier condition is always true, or every clause of the earlier ``and`` chain is also a
    clause of the later one. A divisor can be 0 when a field it reads can be (its declared
    range, :data:`~sa_rules.facts.FIELD_RANGES`, includes 0) and no earlier clause of the
    condition rules that out; the quotient is then ±inf (or 0 for 0 / 0), which no comparison
    means.
    """
    problems = []
    for i, rule in enumerate(ruleset.rules):
        for key, cond in (("when", rule.when), ("hold_until", rule.hold_until)):
            for d in cond.divisors if cond is not None else ():
                problems.append(
                    doc.error(
                        ("rules", i, key),
                        f"rule '{rule.id}': divisor '{d.text}' can be 0"
                        + ("" if d.paths == (d.text,) else f" (it reads {', '.join(d.paths)})")
                        + f", which makes '{d.quotient}' infinite; guard it, e.g. "
                        f"'{(d.paths or (d.text,))[0]} > 0 and ...' (column {d.column})",
                    )
                )
            if cond is not None and cond.constant is not None:
                problems.append(
                    doc.error(
                        ("rules", i, key),
                        f"rule '{rule.id}': condition is always {'true' if cond.constant else 'false'}"
                        + (" (it reads no field)" if key == "when" else ""),
                    )
                )
        for j, earlier in enumerate(ruleset.rules[:i]):
            if earlier.when.constant is True or clauses(earlier.when) <= clauses(rule.when):
                problems.append(
                    doc.error(
                        ("rules", i, "when"),
                        f"rule '{rule.id}' can never fire: rules[{j}] ('{earlier.id}') comes "
                        f"first and holds whenever it does",
                    )
                )
                break
    return problems


def clauses(cond: Condition) -> frozenset[str]:
    """The top-level ``and`` clauses of a condition, as normalised source text."""
    return frozenset(" ".join(c.split()) for c in cond.conjuncts)
