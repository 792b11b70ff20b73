"""Proofs about a rule set with an SMT solver (z3): what ``sa-rules verify`` finds.

A rule set's checked condition trees are compiled to z3 terms node by node (no text is ever
evaluated): every fact path a typed variable (:class:`FactVars`), every tree a formula over
them (:meth:`FactVars.term`), and the first-match order with its latches a formula per rule
(:class:`Encoding`: ``decides(k)`` holds exactly where rule k decides, ``default_decides()``
where the default action does). Within the facts' declared domains (:data:`DOMAINS`, from the
pydantic models of :mod:`sa_rules.facts`) the solver then finds, with no property needed:

* ``unsatisfiable``: a ``when`` or ``hold_until`` that no valuation satisfies;
* ``dead``: a rule that can never decide, the earlier rules that together cover it named;
* ``constant``: a sub-condition that is always true or always false where it is evaluated;
* ``gap``: valuations where no rule decides (only the default action does), described as
  conditions in the fact language;
* ``unknown``: a query the solver gave up on (never reported as proven).

The encoding's assumptions (docs/verify.md):

* facts are finite: a float fact is a real within its declared bounds, an int fact an integer
  within its bounds, an enumeration an integer index into its members; facts are otherwise
  independent of each other (the relations the engine keeps between facts, such as
  ``self.loaded`` ⇔ ``self.load == 1``, are not encoded yet), so a proof that something cannot
  happen holds for every valuation the engine makes, while a witness may be one it never makes;
* arithmetic is exact (real numbers, not doubles): every witness is replayed through the real
  engine and dropped if the engine disagrees;
* ``a / b`` is ``a / b`` where ``b != 0``, ``0`` where both are 0 (as the engine) and a fresh
  unconstrained number where only ``b`` is 0 (the engine's ±inf is no real): a finding about a
  condition with a divisor that can be 0 (``check`` reports it) is marked ``may``;
* ``latched`` is an extra input: -1 (no rule held) or a rule with ``hold_until`` whose ``when``
  can decide at all (a rule is held only after it decided).

z3 is imported lazily: the rest of sa_rules never needs it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from fractions import Fraction
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from sa_rules.common import Action
from sa_rules.conditions import (
    Binary,
    BoolChain,
    Call,
    Condition,
    ListLiteral,
    Literal,
    Node,
    PathRef,
    Unary,
)
from sa_rules.facts import (
    FIELD_RANGES,
    FIELD_TYPES,
    NAMESPACES,
    PAIR_RELATIONS,
    Relation,
    default_facts,
)
from sa_rules.rules import Property, RuleSet

TIMEOUT_MS = 10_000
"""The solver's time limit per query; a query that runs out is reported as ``unknown``."""

BUDGET_S = 9.5
"""The time budget of one rule set's ``verify`` (findings, then properties): a query is given at
most what is left of it, and once it is spent what is left is reported ``unknown`` (one finding
for the findings, each property not proven yet), never as proven. The shipped sets take ~0.3 s."""

INCREMENTAL_FROM = 64
"""From this many rules on, the findings are solved incrementally (docs/verify.md): one solver
holds every rule's "not reached past it" once, behind a literal, and each query assumes the
literals of the rules before it, instead of asserting a fresh conjunction of them (quadratic in
the rules). Same findings; only the witness z3 picks for a gap may differ, so smaller sets (the
shipped ones) keep the fresh queries and their output byte for byte."""

# --------------------------------------------------------------------------- the fact domains


@dataclass(frozen=True)
class Domain:
    """What values one fact can take: its type and its declared bounds (pydantic ``Field``
    ``ge``/``gt``/``le``/``lt``); a float fact is also finite."""

    path: str
    type: type
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False

    @property
    def members(self) -> list[Enum]:
        assert issubclass(self.type, Enum)
        return list(self.type)

    def contains(self, value: Any) -> bool:
        """Whether ``value`` is a value of this fact (the fuzzer's run-time domain check)."""
        t = self.type
        if t is bool:
            return isinstance(value, bool)
        if issubclass(t, Enum):
            return isinstance(value, t)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        if t is int and not (isinstance(value, int) or float(value).is_integer()):
            return False
        if not math.isfinite(value):
            return False
        above = value > self.lo if self.lo_open else value >= self.lo
        below = value < self.hi if self.hi_open else value <= self.hi
        return above and below

    def describe(self) -> str:
        t = self.type
        if t is bool:
            return "boolean"
        if issubclass(t, Enum):
            return "one of " + ", ".join(repr(m.value) for m in t)
        name = "integer" if t is int else "finite number"
        lo = "" if self.lo == -math.inf else f"{_num(self.lo)} {'<' if self.lo_open else '≤'} "
        hi = "" if self.hi == math.inf else f" {'<' if self.hi_open else '≤'} {_num(self.hi)}"
        return f"{name} {lo}x{hi}" if lo or hi else name


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else repr(v)


def _domains(model: type[BaseModel], prefix: str) -> dict[str, Domain]:
    out: dict[str, Domain] = {}
    for name, info in model.model_fields.items():
        t: Any = info.annotation
        if isinstance(t, type) and issubclass(t, BaseModel):
            out.update(_domains(t, f"{prefix}{name}."))
            continue
        bounds: dict[str, Any] = {}
        for m in info.metadata:
            for key in ("ge", "gt", "le", "lt"):
                if getattr(m, key, None) is not None:
                    bounds[key] = float(getattr(m, key))
        lo, lo_open = (
            (bounds["gt"], True) if "gt" in bounds else (bounds.get("ge", -math.inf), False)
        )
        hi, hi_open = (
            (bounds["lt"], True) if "lt" in bounds else (bounds.get("le", math.inf), False)
        )
        out[prefix + name] = Domain(prefix + name, t, lo, hi, lo_open, hi_open)
    return out


DOMAINS: dict[str, Domain] = {
    path: d for ns, model in NAMESPACES.items() for path, d in _domains(model, ns + ".").items()
}
"""Every fact path → its :class:`Domain`, from the models of :mod:`sa_rules.facts` (built once;
the solver assumes them, so the fuzzer can check them on every tick: :func:`domain_violations`)."""


def domain_violations(facts: Mapping[str, Any]) -> list[str]:
    """The facts of a fact mapping outside their declared domains, one line each."""
    return [
        f"{path} = {facts[path]!r} is not {d.describe()}"
        for path, d in DOMAINS.items()
        if path in facts and not d.contains(facts[path])
    ]


# --------------------------------------------------------------------------- the encoding


def z3_module() -> Any:
    """The z3 module; ImportError when the ``verify`` extra is not installed."""
    import z3

    return z3


def _real(z3: Any, value: float) -> Any:
    f = Fraction(value)  # the double exactly, as the engine compares it
    return z3.RealVal(f"{f.numerator}/{f.denominator}")


class FactVars:
    """One robot's facts as z3 variables, made as the trees read them (``prefix`` tells two
    robots' apart), and the z3 term of a checked condition tree over them."""

    def __init__(self, prefix: str = "") -> None:
        self.z3 = z3_module()
        self.prefix = prefix
        self.vars: dict[str, Any] = {}
        self._fresh = 0
        self.ctx = self.z3.main_ctx()

    def var(self, path: str) -> Any:
        """The variable of fact ``path`` (Bool, Int for ints and enumerations, Real)."""
        if path not in self.vars:
            z3, t = self.z3, DOMAINS[path].type
            name = self.prefix + path
            self.vars[path] = (
                z3.Bool(name)
                if t is bool
                else z3.Int(name)
                if t is int or issubclass(t, Enum)
                else z3.Real(name)
            )
        return self.vars[path]

    def domain(self) -> Any:
        """The conjunction of the domains of every variable made so far."""
        z3, out = self.z3, []
        for path, v in self.vars.items():
            d = DOMAINS[path]
            if d.type is bool:
                continue
            if issubclass(d.type, Enum):
                out += [v >= 0, v < len(d.members)]
                continue
            if d.lo != -math.inf:
                lo = _real(z3, d.lo) if d.type is float else int(math.ceil(d.lo))
                out.append(v > lo if d.lo_open else v >= lo)
            if d.hi != math.inf:
                hi = _real(z3, d.hi) if d.type is float else int(math.floor(d.hi))
                out.append(v < hi if d.hi_open else v <= hi)
        return z3.And(out) if out else z3.BoolVal(True)

    def term(self, node: Node) -> Any:  # noqa: C901 - one case per node kind
        """The z3 term of a checked tree: Bool for a condition, Real for a number, Int (the
        member's index) for an enumeration."""
        z3 = self.z3
        if not node.paths() and not isinstance(node, ListLiteral):
            # constants only: the engine's own value (finite: load checks); a list's items
            # are not checked nodes (no fn): their literal value
            value = node.value if isinstance(node, Literal) else node.fn({})
            if isinstance(value, bool):
                return z3.BoolVal(value)
            if isinstance(value, str):
                raise ValueError("a string is a term only against an enumeration")
            return _real(z3, float(value))
        if isinstance(node, PathRef):
            v = self.var(node.path)
            return z3.ToReal(v) if DOMAINS[node.path].type is int else v
        if isinstance(node, Unary):
            inner = self.term(node.operand)
            return z3.Not(inner) if node.op == "not" else -inner
        if isinstance(node, BoolChain):
            items = [self.term(i) for i in node.items]
            return z3.And(items) if node.op == "and" else z3.Or(items)
        if isinstance(node, Call):
            args = [self.term(a) for a in node.args]
            if node.name == "abs":
                return z3.If(args[0] >= 0, args[0], -args[0])
            out = args[0]
            for a in args[1:]:
                out = z3.If(a < out, a, out) if node.name == "min" else z3.If(a > out, a, out)
            return out
        assert isinstance(node, Binary)
        if node.op == "in":
            assert isinstance(node.right, ListLiteral)
            return z3.Or([self._equal(node.left, item) for item in node.right.items])
        if node.op in ("==", "!="):
            eq = self._equal(node.left, node.right)
            return eq if node.op == "==" else z3.Not(eq)
        a, b = self.term(node.left), self.term(node.right)
        if node.op == "/":
            self._fresh += 1
            at_zero = z3.Real(f"{self.prefix}/0#{self._fresh}")  # the engine's ±inf: no real
            return z3.If(b != 0, a / b, z3.If(a == 0, _real(z3, 0.0), at_zero))
        return {
            "+": lambda: a + b,
            "-": lambda: a - b,
            "*": lambda: a * b,
            "<": lambda: a < b,
            "<=": lambda: a <= b,
            ">": lambda: a > b,
            ">=": lambda: a >= b,
        }[node.op]()

    def _equal(self, left: Node, right: Node) -> Any:
        """``left == right``, a string literal against an enumeration as the member's index."""
        for enum_side, lit in ((left, right), (right, left)):
            if isinstance(lit, Literal) and isinstance(lit.value, str) and enum_side.paths():
                members = [m.value for m in enum_side.type]
                return self.term(enum_side) == members.index(lit.value)
        return self.term(left) == self.term(right)

    def value(self, model: Any, path: str) -> Any:
        """The engine's value of fact ``path`` in a z3 model."""
        z3, d = self.z3, DOMAINS[path]
        v = model.eval(self.vars[path], model_completion=True)
        if d.type is bool:
            return z3.is_true(v)
        if issubclass(d.type, Enum):
            return d.members[v.as_long()]
        if d.type is int:
            return v.as_long()
        if z3.is_algebraic_value(v):
            v = v.approx(20)
        return float(Fraction(v.numerator_as_long(), v.denominator_as_long()))

    def facts(self, model: Any) -> dict[str, Any]:
        """A full fact mapping: the model's values of the facts read, defaults elsewhere."""
        return default_facts({p: self.value(model, p) for p in self.vars})

    def witness(self, model: Any) -> dict[str, Any]:
        """The model's values of the facts read, JSON-friendly (enumerations as their names)."""
        out = {}
        for p in sorted(self.vars):
            v = self.value(model, p)
            out[p] = v.value if isinstance(v, Enum) else v
        return out


class Encoding:
    """A rule set's first-match decision over one robot's facts (``facts``) and latch.

    ``latched`` is an Int: -1 (no rule held) or the index of a rule in ``latchable`` (default:
    every rule with ``hold_until``). For two robots, make two encodings over two
    :class:`FactVars` with distinct prefixes (and ``latch_name``s).
    """

    def __init__(
        self,
        ruleset: RuleSet,
        facts: FactVars | None = None,
        latchable: set[int] | None = None,
        latch_name: str = "latched",
        cache: bool = False,
    ) -> None:
        self.ruleset = ruleset
        self.cache = cache
        self.facts = facts if facts is not None else FactVars()
        z3 = self.z3 = self.facts.z3
        self.latched = z3.Int(self.facts.prefix + latch_name)
        rules = ruleset.rules
        self.when = [self.facts.term(r.when.tree) for r in rules]
        self.hold = [
            self.facts.term(r.hold_until.tree) if r.hold_until is not None else None for r in rules
        ]
        holding = {k for k, h in enumerate(self.hold) if h is not None}
        self.latchable = holding if latchable is None else latchable & holding
        self._fires: dict[int, Any] = {}
        self._unfires: dict[int, Any] = {}
        self._reached: dict[int, Any] = {}
        self._decides: dict[int, Any] = {}

    def latch_domain(self) -> Any:
        z3 = self.z3
        return z3.Or([self.latched == -1] + [self.latched == k for k in sorted(self.latchable)])

    def domain(self) -> Any:
        """The facts' domains and the latch's."""
        return self.z3.And(self.facts.domain(), self.latch_domain())

    def carries(self, k: int) -> Any:
        """Rule k is held and its release does not hold."""
        hold = self.hold[k]
        if hold is None or k not in self.latchable:
            return self.z3.BoolVal(False)
        return self.z3.And(self.latched == k, self.z3.Not(hold))

    def fires(self, k: int) -> Any:
        """Rule k decides if it is reached: its ``when`` holds or it carries its latch."""
        if not self.cache:
            return self.z3.Or(self.when[k], self.carries(k))
        if k not in self._fires:
            self._fires[k] = self.z3.Or(self.when[k], self.carries(k))
        return self._fires[k]

    def unfires(self, k: int) -> Any:
        """``Not(fires(k))``, made once."""
        if not self.cache:
            return self.z3.Not(self.fires(k))
        if k not in self._unfires:
            self._unfires[k] = self.z3.Not(self.fires(k))
        return self._unfires[k]

    def reached(self, k: int) -> Any:
        """No rule before k decides (cached: made once per k, straight through the C API, the
        very term ``z3.And([Not(fires(j)) for j < k])`` is, without k casts per call)."""
        if not self.cache:
            return self.z3.And([self.z3.Not(self.fires(j)) for j in range(k)])
        if k not in self._reached:
            z3 = self.z3
            args = [self.unfires(j).as_ast() for j in range(k)]
            array = (z3.Ast * len(args))(*args)
            ctx = self.facts.ctx
            self._reached[k] = z3.BoolRef(z3.Z3_mk_and(ctx.ref(), len(args), array), ctx)
        return self._reached[k]

    def decides(self, k: int) -> Any:
        """The formula under which rule k decides."""
        if not self.cache:
            return self.z3.And(self.reached(k), self.fires(k))
        if k not in self._decides:
            self._decides[k] = self.z3.And(self.reached(k), self.fires(k))
        return self._decides[k]

    def default_decides(self) -> Any:
        return self.reached(len(self.when))

    def decision(self) -> Any:
        """The deciding rule's index (-1: the default action) as one nested if-then-else."""
        out = self.z3.IntVal(-1)
        for k in reversed(range(len(self.when))):
            out = self.z3.If(self.fires(k), k, out)
        return out


# --------------------------------------------------------------------------- findings


@dataclass(frozen=True)
class Finding:
    """One thing ``verify`` found about a rule set."""

    kind: str
    """unsatisfiable | dead | constant | gap | unknown"""
    message: str
    rule: str | None = None
    """The rule it is about (None: the rule set, e.g. a gap)."""
    key: str | None = None
    """when | hold_until, where it matters."""
    cover: tuple[str, ...] = ()
    """dead: the earlier rules that together cover the rule."""
    expr: str | None = None
    """constant: the sub-condition's source; gap: the condition under which no rule decides."""
    value: bool | None = None
    """constant: the value it always has."""
    witness: dict[str, Any] | None = None
    """Fact values (the facts read) that show it, replayed through the engine."""
    certain: bool = True
    """False: a divisor that can be 0 is involved, so the finding may not hold (docs)."""

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind, "message": self.message}
        for key in ("rule", "key", "expr", "value", "witness"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.cover:
            out["cover"] = list(self.cover)
        if not self.certain:
            out["certain"] = False
        return out


@dataclass
class PropertyResult:
    """What ``verify`` found of one property: ``holds``, ``fails`` (with a counterexample the
    engine replayed) or ``unknown`` (the solver gave up, or its counterexample did not replay)."""

    id: str
    description: str
    verdict: str
    """The property's verdict as YAML writes it, e.g. ``never: [proceed]``."""
    when: str
    pair: bool
    status: str
    message: str
    source: str = ""
    counterexample: dict[str, Any] | None = None
    """Single: {given, held, rule, action}; pair: {a: {...}, b: {...}} (each robot's view)."""
    tests: list[dict[str, Any]] = field(default_factory=list)
    """The counterexample as rule test cases (rules/tests/*.yaml), failing until it is fixed."""

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "id": self.id,
            "status": self.status,
            "verdict": self.verdict,
            "when": self.when,
            "pair": self.pair,
            "message": self.message,
            "file": Path(self.source).name,
        }
        if self.counterexample is not None:
            out["counterexample"] = self.counterexample
        if self.tests:
            out["tests"] = self.tests
        return out


@dataclass
class Report:
    name: str
    source: str
    findings: list[Finding] = field(default_factory=list)
    properties: list[PropertyResult] = field(default_factory=list)

    @property
    def failed(self) -> list[PropertyResult]:
        """The properties not proven (fails or unknown)."""
        return [p for p in self.properties if p.status != "holds"]

    def as_json(self) -> dict[str, Any]:
        return {
            "rules": self.name,
            "file": Path(self.source).name,
            "findings": [f.as_json() for f in self.findings],
            "properties": [p.as_json() for p in self.properties],
        }


def _src(text: str, node: Node) -> str:
    return " ".join(text[node.start : node.end].split())


class _Verifier:
    def __init__(
        self,
        ruleset: RuleSet,
        timeout_ms: int,
        incremental: bool | None = None,
        budget_s: float | None = BUDGET_S,
    ) -> None:
        self.rs = ruleset
        self.timeout_ms = timeout_ms
        self.budget_s = budget_s
        self.deadline = math.inf if budget_s is None else time.monotonic() + budget_s
        self.incremental = (
            len(ruleset.rules) >= INCREMENTAL_FROM if incremental is None else incremental
        )
        z3 = self.z3 = z3_module()
        self.solver = z3.Solver()
        self.solver.set("timeout", timeout_ms)
        self.findings: list[Finding] = []
        enc = Encoding(ruleset, cache=self.incremental)
        self.solver.add(enc.facts.domain())
        # a rule is held only once it decided, and it first decides through its `when`
        # (where no earlier rule's `when` holds: any other latch only blocks it)
        try:
            self.latchable = {
                k
                for k in enc.latchable
                if self.sat(enc.latched == -1, enc.reached(k), enc.when[k]) == "sat"
            }
        except _OutOfTime:  # (every latch, then: what is left is reported unknown)
            self.latchable = set(enc.latchable)
        self.enc = Encoding(ruleset, enc.facts, self.latchable, cache=self.incremental)
        self.solver.add(self.enc.latch_domain())
        if self.incremental:
            self._incremental_solver()
        self.unsat_when: set[int] = set()
        self.unsat_hold: set[int] = set()
        self.dead_rules: set[int] = set()
        self.may = [
            bool(r.when.divisors or (r.hold_until is not None and r.hold_until.divisors))
            for r in ruleset.rules
        ]

    def budget(self, solver: Any) -> None:
        """Give ``solver``'s next query at most what is left of the budget, to within a
        second (its timeout lowered only once the budget left is a second short of it: setting
        it is no free call, and it would change which models z3 finds); _OutOfTime when spent."""
        left = (self.deadline - time.monotonic()) * 1000
        if left <= 0:
            raise _OutOfTime
        if left < getattr(solver, "budget_ms", self.timeout_ms) - 1000:
            solver.budget_ms = max(1, int(left))
            solver.set("timeout", solver.budget_ms)

    def spent(self, result: str) -> str:
        if result == "unknown" and time.monotonic() >= self.deadline:
            raise _OutOfTime
        return result

    def sat(self, *formulas: Any, assumptions: tuple[Any, ...] = ()) -> str:
        s = self.solver
        self.budget(s)
        s.push()
        s.add(*formulas)
        result = str(s.check(*assumptions))
        if result == "sat":
            self.model = s.model()
        elif result == "unsat":
            self.core = s.unsat_core()
        s.pop()
        return self.spent(result)

    def _incremental_solver(self) -> None:
        """The solver of the incremental queries: the domains, and for each rule j
        ``reaches#j ⇒ not fires(j)``, ``fires#j ⇒ fires(j)``, ``unwhen#j ⇒ not when(j)``."""
        z3, enc, n = self.z3, self.enc, len(self.rs.rules)
        s = self.inc = z3.Solver()
        s.set("timeout", self.timeout_ms)
        s.add(enc.facts.domain(), enc.latch_domain())
        self.track = [z3.Bool(f"reaches#{j}") for j in range(n)]
        self.firing = [z3.Bool(f"fires#{j}") for j in range(n)]
        self.unwhen = [z3.Bool(f"unwhen#{j}") for j in range(n)]
        for j in range(n):
            s.add(
                z3.Implies(self.track[j], enc.unfires(j)),
                z3.Implies(self.firing[j], enc.fires(j)),
                z3.Implies(self.unwhen[j], z3.Not(enc.when[j])),
            )

    def within(
        self, k: int, *formulas: Any, assumptions: tuple[Any, ...] = (), model: bool = False
    ) -> str:
        """Whether ``formulas`` hold somewhere rule k is reached (the incremental solver; the
        model kept only when asked for)."""
        s = self.inc
        self.budget(s)
        if formulas:  # (an assumption-only query needs no push/pop, which is costly in z3)
            s.push()
            s.add(*formulas)
        result = str(s.check(*self.track[:k], *assumptions))
        if result == "sat" and model:
            self.model = s.model()
        elif result == "unsat":
            self.core = s.unsat_core()
        if formulas:
            s.pop()
        return self.spent(result)

    def in_reach(self, k: int, *formulas: Any) -> str:
        """``sat`` of ``formulas``, which hold rule k reached unless incremental."""
        return self.within(k, *formulas) if self.incremental else self.sat(*formulas)

    def unknown(self, what: str, rule: str | None = None) -> None:
        self.findings.append(
            Finding("unknown", f"the solver gave up on {what} (time limit)", rule=rule)
        )

    def run(self) -> list[Finding]:
        for phase, what in (
            (self.unsatisfiable, "the unsatisfiable conditions"),
            (self.dead, "the rules that never decide"),
            (self.constants, "the constant sub-conditions"),
            (self.gaps, "the gaps"),
        ):
            try:
                phase()
            except _OutOfTime:
                self.findings.append(
                    Finding(
                        "unknown",
                        f"the time budget ({self.budget_s:g} s) ran out while looking for {what}:"
                        " the rest was not looked for",
                    )
                )
                break
        return self.findings

    # -- unsatisfiable conditions

    def unsatisfiable(self) -> None:
        for k, rule in enumerate(self.rs.rules):
            for key, cond, term in (
                ("when", rule.when, self.enc.when[k]),
                ("hold_until", rule.hold_until, self.enc.hold[k]),
            ):
                if cond is None:
                    continue
                result = self.sat(term)
                if result == "unknown":
                    self.unknown(f"rule '{rule.id}' {key}", rule.id)
                if result != "unsat":
                    continue
                (self.unsat_when if key == "when" else self.unsat_hold).add(k)
                what = "never holds" if key == "when" else "never holds: the latch never releases"
                self.findings.append(
                    Finding(
                        "unsatisfiable",
                        f"rule '{rule.id}': {key} '{_src(cond.text, cond.tree)}' {what}",
                        rule=rule.id,
                        key=key,
                        expr=_src(cond.text, cond.tree),
                        certain=not self.may[k],
                    )
                )

    # -- rules that never decide

    def dead(self) -> None:
        z3, enc, rules = self.z3, self.enc, self.rs.rules
        for k, rule in enumerate(rules):
            if k in self.unsat_when or k == 0:
                continue
            if self.incremental:
                track, guards = self.track[:k], []
            else:
                track = [z3.Bool(f"reaches#{j}") for j in range(k)]
                guards = [z3.Implies(track[j], z3.Not(enc.fires(j))) for j in range(k)]

            def covered(rest: tuple[Any, ...], k: int = k, guards: list = guards) -> str:
                """Unsat: rule k never fires where the rules tracked in ``rest`` do not."""
                if self.incremental:
                    return self.within(0, assumptions=(self.firing[k], *rest))
                return self.sat(enc.fires(k), *guards, assumptions=rest)

            result = covered(tuple(track))
            if result == "unknown":
                self.unknown(f"whether rule '{rule.id}' can decide", rule.id)
            if result != "unsat":
                continue
            self.dead_rules.add(k)
            core = {str(c) for c in self.core}
            cover = [j for j in range(k) if str(track[j]) in core]
            for j in reversed(list(cover)):  # greedily: drop a rule while the rest still covers
                rest = tuple(track[i] for i in cover if i != j)
                if covered(rest) == "unsat":
                    cover.remove(j)
            names = [rules[j].id for j in cover]
            quoted = ", ".join(f"'{n}'" for n in names)
            self.findings.append(
                Finding(
                    "dead",
                    f"rule '{rule.id}' can never decide: "
                    + (
                        f"{quoted} come{'s' * (len(names) == 1)} first and "
                        + ("hold" if len(names) == 1 else "together hold")
                        + " wherever it does"
                    ),
                    rule=rule.id,
                    key="when",
                    cover=tuple(names),
                    certain=not any(self.may[j] for j in [*cover, k]),
                )
            )

    # -- constant sub-conditions

    def constants(self) -> None:
        z3, enc = self.z3, self.enc
        for k, rule in enumerate(self.rs.rules):
            if k in self.unsat_when or k in self.dead_rules:
                continue
            reached = z3.BoolVal(True) if self.incremental else enc.reached(k)
            self.walk(k, "when", rule.when.text, rule.when.tree, reached, True)
            if rule.hold_until is not None and k in self.latchable and k not in self.unsat_hold:
                ctx = z3.And(reached, z3.Not(enc.when[k]), enc.latched == k)
                self.walk(k, "hold_until", rule.hold_until.text, rule.hold_until.tree, ctx, True)

    def walk(self, k: int, key: str, text: str, node: Node, ctx: Any, root: bool) -> None:
        """Report the outermost boolean nodes that are constant where they are evaluated
        (``ctx``: the rule reached, the earlier clauses of a chain holding or failing)."""
        z3, rule = self.z3, self.rs.rules[k]
        term = self.enc.facts.term(node)
        if self.in_reach(k, ctx) != "sat":
            return  # not reached at all: what makes it so is reported
        always: bool | None = None
        # a whole `when` is tested alone (true wherever reached is only an 'else' rule)
        if (
            self.sat(z3.BoolVal(True), z3.Not(term))
            if root
            else self.in_reach(k, ctx, z3.Not(term))
        ) == "unsat":
            always = True
        elif not root and self.in_reach(k, ctx, term) == "unsat":
            always = False  # (a whole condition never true where reached: dead or unsatisfiable)
        if always is not None:
            where = "for every valuation" if root else "where it is evaluated"
            expr = _src(text, node)
            self.findings.append(
                Finding(
                    "constant",
                    f"rule '{rule.id}' {key}: '{expr}' is always {str(always).lower()} {where}",
                    rule=rule.id,
                    key=key,
                    expr=expr,
                    value=always,
                    certain=not self.may[k],
                )
            )
            return
        if isinstance(node, BoolChain):
            before: list[Any] = []
            for item in node.items:
                self.walk(k, key, text, item, z3.And(ctx, *before), False)
                t = self.enc.facts.term(item)
                before.append(t if node.op == "and" else z3.Not(t))
        elif isinstance(node, Unary) and node.op == "not":
            self.walk(k, key, text, node.operand, ctx, root)  # (`not` of a whole condition)
        elif isinstance(node, Binary) and node.op in ("==", "!="):
            for side in (node.left, node.right):
                if side.type is bool and side.paths():
                    self.walk(k, key, text, side, ctx, False)

    # -- gaps: where only the default action decides

    def gaps(self) -> None:
        """One finding when some valuation with no rule held is decided by the default action:
        the exact set of them, as the negations of the rules' ``when`` (those implied by the
        others dropped), and one witness valuation."""
        z3, enc, rules = self.z3, self.enc, self.rs.rules
        no_latch = enc.latched == -1
        n = len(rules)
        result = (
            self.within(n, no_latch, model=True)
            if self.incremental
            else self.sat(no_latch, enc.default_decides())
        )
        if result == "unknown":
            self.unknown("the gaps")
        if result != "sat":
            return
        model = self.model
        witness = enc.facts.witness(model)
        replayed = self.rs.first_match(enc.facts.facts(model), None).rule is None
        needed = list(range(len(rules)))
        for k in reversed(range(len(rules))):  # drop a rule whose negation the others imply
            if self.incremental:
                rest = tuple(self.unwhen[j] for j in needed if j != k)
                result = self.within(0, no_latch, enc.when[k], assumptions=rest)
            else:
                others = [z3.Not(enc.when[j]) for j in needed if j != k]
                result = self.sat(no_latch, *others, enc.when[k])
            if result == "unsat":
                needed.remove(k)
        expr = " and ".join(_negate(rules[k].when.text, rules[k].when.tree) for k in needed)
        self.findings.append(
            Finding(
                "gap",
                f"no rule decides when {expr or 'true'} (with no rule held: the default "
                f"action '{self.rs.default_action.value}' decides)",
                expr=expr or "true",
                witness=witness if replayed else None,
                certain=replayed and not any(self.may),
            )
        )


def _negate(text: str, node: Node) -> str:
    """``not (node)`` as the fact language writes it, the negation pushed into ``not``, a
    comparison and an ``or`` chain."""
    if isinstance(node, Unary) and node.op == "not":
        inner = node.operand
        src = _src(text, inner)
        return (
            src
            if isinstance(inner, (PathRef, Binary, Literal)) or src.startswith("(")
            else f"({src})"
        )
    if isinstance(node, PathRef):
        return f"not {node.path}"
    if isinstance(node, Binary) and node.op in _NEGATE:
        return f"{_src(text, node.left)} {_NEGATE[node.op]} {_src(text, node.right)}"
    if isinstance(node, BoolChain) and node.op == "or":
        return " and ".join(_negate(text, i) for i in node.items)
    src = _src(text, node)
    return f"not {src}" if src.startswith("(") and src.endswith(")") else f"not ({src})"


_NEGATE = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "==": "!=", "!=": "=="}


def _fmt_witness(witness: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in witness.items())


def verify(
    ruleset: RuleSet,
    timeout_ms: int = TIMEOUT_MS,
    properties: Sequence[Property] | None = None,
    findings: bool = True,
    incremental: bool | None = None,
    budget_s: float | None = BUDGET_S,
) -> Report:
    """What ``verify`` finds about a rule set (see the module doc; ``findings=False``: none of
    them) and the verdict on each property (default: the rule set's own); ``incremental``:
    force the incremental queries on or off (default: from :data:`INCREMENTAL_FROM` rules);
    ``budget_s``: the time budget (:data:`BUDGET_S`; None: none)."""
    v = _Verifier(ruleset, timeout_ms, incremental, budget_s)
    props = ruleset.properties if properties is None else properties
    return Report(
        ruleset.name,
        ruleset.source,
        v.run() if findings else [],
        [prove(v, prop) for prop in props],
    )


# --------------------------------------------------------------------------- properties


def _acts(enc: Encoding, acts: frozenset[Action]) -> Any:
    """Where the decision of ``enc`` is one of ``acts``."""
    z3, rs = enc.z3, enc.ruleset
    terms = [enc.decides(k) for k, r in enumerate(rs.rules) if r.action in acts]
    if rs.default_action in acts:
        terms.append(enc.default_decides())
    return z3.Or(terms) if terms else z3.BoolVal(False)


_VIEW: dict[str, Condition] = {}


def _view_condition(text: str) -> Condition:
    if text not in _VIEW:
        _VIEW[text] = Condition(text, FIELD_TYPES, FIELD_RANGES)
    return _VIEW[text]


def _relation_holds(rel: Relation, a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    k, left, right = rel.kind, rel.left, rel.right
    if k == "view":
        cond = _view_condition(left)
        return cond(a) and cond(b)
    if k == "mirror":
        return bool(a[left] == b[right[0]] and b[left] == a[right[0]])
    if k == "same":
        return bool(a[left] == b[left])
    if k == "distinct":
        return bool(a[left] != b[left])
    if k == "count":
        return bool(a[left] == int(a[right[0]]) + int(b[right[0]]))
    assert k == "at_most"
    return int(a[left]) + int(b[left]) <= max(a[r] for r in right)


def pair_violations(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
    """The relations of :data:`sa_rules.facts.PAIR_RELATIONS` that two robots' fact mappings
    (each the other's ``other``, in a two-robot situation) break, one line each (the fuzzer's
    run-time check of what pair properties assume)."""
    out = []
    for rel in PAIR_RELATIONS:
        if not _relation_holds(rel, a, b):
            out.append(
                f"{rel.kind} {rel.left}" + (f" ~ {', '.join(rel.right)}" if rel.right else "")
            )
    return out


def pair_constraints(a: FactVars, b: FactVars) -> Any:
    """:data:`sa_rules.facts.PAIR_RELATIONS` over two robots' fact variables."""
    z3 = a.z3
    out = []

    def one(f: FactVars, path: str) -> Any:
        return z3.If(f.var(path), 1, 0)

    for rel in PAIR_RELATIONS:
        k, left, right = rel.kind, rel.left, rel.right
        if k == "view":
            tree = _view_condition(left).tree
            out += [a.term(tree), b.term(tree)]
        elif k == "mirror":
            out += [a.var(left) == b.var(right[0]), b.var(left) == a.var(right[0])]
        elif k == "same":
            out.append(a.var(left) == b.var(left))
        elif k == "distinct":
            out.append(a.var(left) != b.var(left))
        elif k == "count":
            out.append(a.var(left) == one(a, right[0]) + one(b, right[0]))
        else:
            out.append(z3.Or([one(a, left) + one(b, left) <= a.var(r) for r in right]))
    return z3.And(out)


def _plain(v: Any) -> Any:
    return v.value if isinstance(v, Enum) else v


def _differs(facts: Mapping[str, Any], paths: Sequence[str]) -> dict[str, Any]:
    """The facts of ``paths`` whose value is not the neutral default, JSON-friendly."""
    base = default_facts()
    return {p: _plain(facts[p]) for p in sorted(paths) if facts[p] != base[p]}


def _minimal(
    given: dict[str, Any], held: str | None, bad: Any, kept: Mapping[str, Any] | None = None
) -> tuple[dict[str, Any], str | None]:
    """Drop the latch, then each fact (back to its default), while ``bad(facts, held)`` still
    holds (with the facts ``kept`` too): the facts that matter."""
    keep = dict(kept or {})
    if held is not None and bad(default_facts({**given, **keep}), None):
        held = None
    for path in list(given):
        trial = {p: v for p, v in given.items() if p != path}
        if bad(default_facts({**trial, **keep}), held):
            given = trial
    return given, held


def _case(name: str, given: dict[str, Any], held: str | None, expect: dict[str, Any]) -> dict:
    case: dict[str, Any] = {"name": name[:120], "given": given}
    if held is not None:
        case["held"] = held
    case["expect"] = expect
    return case


def _expect(inside: bool, acts: frozenset[Action]) -> dict[str, Any]:
    names = sorted(a.value for a in acts)
    return {"action_in": names} if inside else {"not_action": names}


def _decided(rs: RuleSet, facts: Mapping[str, Any], held: str | None) -> dict[str, Any]:
    d = rs.first_match(facts, held)
    return {"rule": d.rule, "action": d.action.value, **({"carried": True} if d.carried else {})}


def prove(v: _Verifier, prop: Property) -> PropertyResult:
    """Prove one property of ``v``'s rule set, or find a counterexample and replay it."""
    res = PropertyResult(
        prop.id,
        prop.description,
        prop.verdict,
        " ".join(prop.when.text.split()),
        prop.pair,
        "holds",
        "",
        prop.source,
    )
    try:
        if time.monotonic() >= v.deadline:
            raise _OutOfTime  # (before the pair's two encodings are made)
        (_prove_pair if prop.pair else _prove_one)(v, prop, res)
    except _Unknown as exc:
        res.status, res.message = "unknown", str(exc)
    except _OutOfTime:
        res.status = "unknown"
        res.message = f"the time budget ({v.budget_s:g} s) ran out: not proven"
    return res


class _Unknown(Exception):
    pass


class _OutOfTime(Exception):
    """The budget of one rule set's ``verify`` is spent (:data:`BUDGET_S`)."""


def _check(solver: Any, v: _Verifier) -> Any:
    result = v.spent(str(solver.check()))
    if result == "unknown":
        raise _Unknown("the solver gave up (time limit): not proven")
    return solver.model() if result == "sat" else None


def _latch_id(rs: RuleSet, model: Any, latched: Any) -> str | None:
    k = model.eval(latched, model_completion=True).as_long()
    return None if k < 0 else rs.rules[k].id


def _prove_one(v: _Verifier, prop: Property, res: PropertyResult) -> None:
    z3, enc, rs = v.z3, v.enc, v.rs
    when = enc.facts.term(prop.when.tree)
    inside = _acts(enc, prop.actions)
    never = prop.kind == "never"
    s = z3.Solver()
    s.set("timeout", v.timeout_ms)
    s.add(enc.domain(), when, inside if never else z3.Not(inside))
    v.budget(s)
    model = _check(s, v)
    if model is None:
        res.message = f"proven: where {res.when}, {_says(prop)}"
        return

    def bad(facts: Mapping[str, Any], held: str | None) -> bool:
        return prop.when(facts) and (rs.first_match(facts, held).action in prop.actions) == never

    facts, held = enc.facts.facts(model), _latch_id(rs, model, enc.latched)
    if not bad(facts, held):
        raise _Unknown("the solver's counterexample did not replay through the engine")
    given, held = _minimal(_differs(facts, list(enc.facts.vars)), held, bad)
    facts = default_facts(given)
    decided = _decided(rs, facts, held)
    res.status = "fails"
    res.counterexample = {"given": given, "held": held, **decided}
    res.message = (
        f"fails: where {res.when}, {_says(prop)}; but with {_fmt_given(given, held)}, "
        f"{_by(decided)}"
    )
    res.tests = [
        _case(
            f"property {prop.id}: {prop.verdict}",
            given,
            held,
            _expect(not never, prop.actions),
        )
    ]


def _says(prop: Property) -> str:
    acts = " or ".join(sorted(a.value for a in prop.actions))
    return {
        "never": f"{'neither robot is' if prop.pair else 'the robot is never'} told to {acts}",
        "always": f"{'both robots are' if prop.pair else 'the robot is'} always told to {acts}",
        "never_both": f"not both robots are told to {acts}",
        "exactly_one": (
            f"exactly one robot's view has {prop.each.text}"
            if prop.each is not None
            else f"exactly one robot is told to {acts}"
        ),
    }[prop.kind]


def _fmt_given(given: Mapping[str, Any], held: str | None) -> str:
    text = ", ".join(
        f"{k} = {'true' if v is True else 'false' if v is False else v}" for k, v in given.items()
    )
    text = text or "the default facts"
    return text + (f" (held: {held})" if held else "")


def _by(d: Mapping[str, Any]) -> str:
    who = f"rule '{d['rule']}'" if d["rule"] else "the default action"
    return f"{who} decides {d['action']}" + (" (held)" if d.get("carried") else "")


def _prove_pair(v: _Verifier, prop: Property, res: PropertyResult) -> None:
    z3, rs = v.z3, v.rs
    fa, fb = FactVars("a."), FactVars("b.")
    ea = Encoding(rs, fa, v.latchable, cache=v.incremental)
    eb = Encoding(rs, fb, v.latchable, cache=v.incremental)
    terms = [pair_constraints(fa, fb), fa.term(prop.when.tree)]
    if prop.when_other is not None:
        terms.append(fb.term(prop.when_other.tree))
    ina, inb = _acts(ea, prop.actions), _acts(eb, prop.actions)
    kind = prop.kind
    if prop.each is not None:
        bad = fa.term(prop.each.tree) == fb.term(prop.each.tree)
    else:
        bad = {
            "never": z3.Or(ina, inb),
            "always": z3.Or(z3.Not(ina), z3.Not(inb)),
            "never_both": z3.And(ina, inb),
            "exactly_one": ina == inb,
        }[kind]
    s = z3.Solver()
    s.set("timeout", v.timeout_ms)
    s.add(*terms, bad, ea.domain(), eb.domain())  # (the domains last: every variable made)
    v.budget(s)
    model = _check(s, v)
    if model is None:
        res.message = (
            f"proven: in every two-robot situation where {res.when}"
            + (f" (and, in B's view, {prop.when_other.text})" if prop.when_other else "")
            + f", {_says(prop)}"
        )
        return
    a, b = fa.facts(model), fb.facts(model)
    ha, hb = _latch_id(rs, model, ea.latched), _latch_id(rs, model, eb.latched)
    da, db = rs.first_match(a, ha), rs.first_match(b, hb)
    acts = prop.actions
    replays = not pair_violations(a, b) and prop.when(a)
    replays = replays and (prop.when_other is None or prop.when_other(b))
    if prop.each is not None:
        replays = replays and prop.each(a) == prop.each(b)
    else:
        xa, xb = da.action in acts, db.action in acts
        replays = (
            replays
            and {
                "never": xa or xb,
                "always": not (xa and xb),
                "never_both": xa and xb,
                "exactly_one": xa == xb,
            }[kind]
        )
    if not replays:
        raise _Unknown("the solver's counterexample did not replay through the engine")
    shown = sorted(set(rs.reads) | set(prop.when.paths) | set(_paths(prop)) | _PAIR_SHOWN)
    res.status = "fails"
    res.counterexample = {
        "a": {"given": _differs(a, shown), "held": ha, **_decided(rs, a, ha)},
        "b": {"given": _differs(b, shown), "held": hb, **_decided(rs, b, hb)},
    }
    ca, cb = res.counterexample["a"], res.counterexample["b"]
    res.message = (
        f"fails: in a two-robot situation where {res.when}, {_says(prop)}; but with robot A "
        f"{_fmt_given(ca['given'], ha)}, {_by(ca)}, and robot B {_fmt_given(cb['given'], hb)}, "
        f"{_by(cb)}"
    )
    if prop.each is not None:
        return  # (a statement about the facts: no rule test decides it)
    # the rule test: of the robot that should have decided otherwise
    lower = "a" if a["self.rank"] > b["self.rank"] else "b"
    higher = "b" if lower == "a" else "a"
    if kind == "never":
        who, inside = ("a" if da.action in acts else "b"), False
    elif kind == "always":
        who, inside = ("a" if da.action not in acts else "b"), True
    elif kind == "never_both" or da.action in acts:
        who, inside = lower, False  # both in: the lower-priority one should not be
    else:
        who, inside = higher, True  # neither: the priority robot should be
    facts, held = (a, ha) if who == "a" else (b, hb)
    view = prop.when if who == "a" else prop.when_other

    def off(f: Mapping[str, Any], h: str | None) -> bool:
        return (view is None or view(f)) and (rs.first_match(f, h).action in acts) != inside

    given = _differs(facts, shown)
    kept = {p: v for p, v in given.items() if p in _PAIR_SHOWN}  # (what makes it "the pair")
    given, held = _minimal({p: v for p, v in given.items() if p not in kept}, held, off, kept)
    given = dict(sorted({**given, **kept}.items()))
    res.tests = [
        _case(
            f"property {prop.id} (robot {who.upper()} of the pair): {prop.verdict}",
            given,
            held,
            _expect(inside, acts),
        )
    ]


_PAIR_SHOWN = {"self.rank", "other.rank"}
"""Shown in a pair counterexample too, and kept in its rule test: which robot ranks first."""


def _paths(prop: Property) -> list[str]:
    return [
        *(prop.when_other.paths if prop.when_other else ()),
        *(prop.each.paths if prop.each else ()),
    ]


def rule_test_yaml(ruleset: RuleSet, results: Sequence[PropertyResult], rules_path: str) -> str:
    """A rule test file (rules/tests/*.yaml) of the counterexamples' cases."""
    import yaml

    def flow(v: Any) -> str:
        return yaml.safe_dump(v, default_flow_style=True, width=10**6).strip()

    lines = [
        f"# The counterexamples `sa-rules verify` found to properties of {ruleset.name}: each",
        "# case fails until the rules are fixed. Run with `sa-rules test` on this file.",
        f"rules: {json_str(rules_path)}",
        "cases:",
    ]
    for r in results:
        for case in r.tests:
            lines.append(f"  - name: {json_str(case['name'])}")
            lines.append(f"    given: {flow(case['given'])}")
            if "held" in case:
                lines.append(f"    held: {case['held']}")
            lines.append(f"    expect: {flow(case['expect'])}")
    return "\n".join(lines) + "\n"


def json_str(text: str) -> str:
    import json

    return json.dumps(text)
