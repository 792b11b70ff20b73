"""`sa-rules verify`: each finding on a planted rule set and not on its fixed variant, the shipped
rule sets, the CLI, and the encoding's agreement with the engine on random valuations."""

from __future__ import annotations

import json
import sys
from enum import Enum
from pathlib import Path

import pytest

z3 = pytest.importorskip("z3")

from click.testing import CliRunner  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cli.main import main  # noqa: E402
from sa_rules.facts import default_facts  # noqa: E402
from sa_rules.rules import RuleSet, load_rules, parse_rules  # noqa: E402
from sa_rules.verify import (  # noqa: E402
    DOMAINS,
    Encoding,
    domain_violations,
    pair_violations,
    verify,
)

ROOT = Path(__file__).resolve().parents[1]


def rules(*specs: tuple, default: str = "yield") -> RuleSet:
    """A rule set r0, r1, ... of (when, action[, hold_until]) in this order."""
    body = ""
    for i, (when, action, *hold) in enumerate(specs):
        body += f'  - id: r{i}\n    description: d\n    action: {action}\n    when: "{when}"\n'
        if hold:
            body += f'    hold_until: "{hold[0]}"\n'
    return parse_rules(f"name: planted\nrules:\n{body}default_action: {default}\n")


def found(rs: RuleSet, kind: str) -> list:
    return [f for f in verify(rs).findings if f.kind == kind]


# --------------------------------------------------------------------------- the domain table


def test_domains_from_the_fact_models():
    assert DOMAINS["self.load"].type is int and (
        DOMAINS["self.load"].lo,
        DOMAINS["self.load"].hi,
    ) == (0, 1)
    assert DOMAINS["self.rank"].lo == 1 and DOMAINS["projection.cost"].hi == 3
    assert issubclass(DOMAINS["self.arm"].type, Enum)
    assert domain_violations(default_facts()) == []
    bad = default_facts({"self.urgency": 1.5, "self.rank": 0})
    assert [v.split(" ")[0] for v in domain_violations(bad)] == ["self.urgency", "self.rank"]


# --------------------------------------------------------------------------- findings


def test_unsatisfiable_when_and_hold_until():
    rs = rules(
        ("self.loaded and not self.loaded", "wait"),
        ("self.load > 1", "wait"),
        ("self.loaded", "wait", "self.at_goal and not self.at_goal"),
    )
    got = {(f.rule, f.key) for f in found(rs, "unsatisfiable")}
    assert got == {("r0", "when"), ("r1", "when"), ("r2", "hold_until")}
    fixed = rules(
        ("self.loaded and not self.at_goal", "wait"),
        ("self.load >= 1", "wait"),
        ("self.loaded", "wait", "self.at_goal"),
    )
    assert found(fixed, "unsatisfiable") == []


def test_a_rule_shadowed_by_the_union_of_two_earlier_ones_check_misses():
    text_rules = [
        ("self.at_goal and self.v_mps > 1", "yield"),  # needless for the cover
        ("self.loaded and self.urgency > 0.5", "wait"),
        ("self.loaded and self.urgency <= 0.5", "yield"),
        ("self.loaded and self.zone.approaching", "proceed"),
    ]
    (dead,) = found(rules(*text_rules), "dead")
    assert dead.rule == "r3" and dead.cover == ("r1", "r2")
    assert "'r1', 'r2'" in dead.message
    # the fixed variant: urgency == 0.5 is left to the last rule
    fixed = rules(*text_rules[:2], ("self.loaded and self.urgency < 0.5", "yield"), text_rules[3])
    assert found(fixed, "dead") == []


def test_check_does_not_see_the_union(tmp_path):
    from sim.checks import check_file

    path = tmp_path / "union.yaml"
    path.write_text(
        "name: union\nrules:\n"
        "  - {id: a, description: d, action: wait, when: self.loaded and self.urgency > 0.5}\n"
        "  - {id: b, description: d, action: yield, when: self.loaded and self.urgency <= 0.5}\n"
        "  - {id: c, description: d, action: proceed, when: self.loaded and self.at_goal}\n"
    )
    assert check_file(path) == []
    (dead,) = found(load_rules(path), "dead")
    assert (dead.rule, dead.cover) == ("c", ("a", "b"))


def test_constant_sub_conditions():
    rs = rules(
        ("self.loaded and (self.at_goal or not self.at_goal)", "wait"),
        ("self.v_mps >= 0 or self.v_mps < 0", "yield"),
    )
    got = {(f.rule, f.expr, f.value) for f in found(rs, "constant")}
    assert got == {
        ("r0", "(self.at_goal or not self.at_goal)", True),
        ("r1", "self.v_mps >= 0 or self.v_mps < 0", True),
    }
    fixed = rules(
        ("self.loaded and (self.at_goal or self.v_mps > 0)", "wait"),
        ("self.v_mps >= 0 or self.v_mps < -1", "yield"),
    )
    assert found(fixed, "constant") == []


def test_a_clause_the_earlier_rules_make_constant():
    rs = rules(("self.loaded", "wait"), ("not self.loaded and self.at_goal", "proceed"))
    (c,) = found(rs, "constant")
    assert (c.rule, c.expr, c.value) == ("r1", "not self.loaded", True)
    # an 'else' rule, true wherever it is reached, is no finding
    assert verify(rules(("self.loaded", "wait"), ("not self.loaded", "proceed"))).findings == []


def test_a_gap_in_a_two_rule_set_is_described_and_replays():
    rs = rules(("self.loaded", "wait"), ("self.at_goal", "proceed"))
    (gap,) = found(rs, "gap")
    assert gap.expr == "not self.loaded and not self.at_goal"
    assert rs.first_match(default_facts(gap.witness), None).rule is None
    assert found(rules(("self.loaded", "wait"), ("not self.loaded", "proceed")), "gap") == []


def test_a_gap_with_numbers_enumerations_and_division():
    rs = rules(
        ("self.arm in ['sensing', 'waiting']", "yield"),
        ("self.held_s > 0 and self.v_mps / self.held_s > 1", "wait"),
        ("abs(self.v_mps) < 0.5 and max(self.urgency, self.load) >= 1", "proceed"),
    )
    (gap,) = found(rs, "gap")
    assert rs.first_match(default_facts(gap.witness), None).rule is None and gap.certain


def test_a_divisor_that_can_be_0_makes_a_finding_may():
    rs = rules(("self.v_mps / self.held_s > 1 and not self.loaded", "wait"))
    (gap,) = found(rs, "gap")
    assert not gap.certain


def test_latches():
    rs = rules(
        ("self.zone.approaching and not self.zone.admitted", "wait", "self.zone.admitted"),
        ("self.at_goal", "proceed"),
        ("not self.at_goal", "yield"),
    )
    enc = Encoding(rs)
    s = z3.Solver()
    # r0 decides, through its latch, where its `when` does not hold
    s.add(enc.domain(), enc.decides(0), z3.Not(enc.when[0]))
    assert s.check() == z3.sat
    facts = enc.facts.facts(s.model())
    assert rs.first_match(facts, "r0").rule == "r0" and not rs.rules[0].when(facts)
    assert verify(rs).findings == []
    # a rule whose `when` never holds is never held either: unsatisfiable, not latchable
    never = rules(("self.loaded and not self.loaded", "wait", "self.at_goal"), ("true", "proceed"))
    kinds = [(f.kind, f.rule) for f in verify(never).findings]
    assert kinds == [("unsatisfiable", "r0"), ("constant", "r1")]


# --------------------------------------------------------------------------- the shipped rule sets


@pytest.mark.parametrize("name", ["independent", "fixed_priority", "situation_aware"])
def test_shipped_rule_sets_have_one_gap_a_robot_at_its_goal(name):
    rs = load_rules(ROOT / "rules" / f"{name}.yaml")
    (gap,) = verify(rs).findings
    assert gap.kind == "gap" and gap.certain
    assert gap.expr.endswith("self.at_goal") and gap.witness["self.at_goal"] is True
    assert rs.first_match(default_facts(gap.witness), None).rule is None


# --------------------------------------------------------------------------- the CLI


def run(*args: str):
    return CliRunner().invoke(main, ["verify", *args])


def test_cli_exit_codes_and_json(tmp_path):
    clean = tmp_path / "clean.yaml"
    clean.write_text(
        "name: clean\nrules:\n"
        "  - {id: a, description: d, action: wait, when: self.loaded}\n"
        "  - {id: b, description: d, action: proceed, when: not self.loaded}\n"
    )
    assert run(str(clean)).exit_code == 0
    r = run("independent", "situation_aware", "--format", "json")
    assert r.exit_code == 1
    doc = json.loads(r.output)
    assert doc["found"] == 2 and [s["rules"] for s in doc["rule_sets"]] == [
        "independent",
        "situation_aware",
    ]
    assert doc["rule_sets"][0]["findings"][0]["expr"] == "self.at_goal"
    assert "gap" in run("independent").output
    bad = run("no_such_rules")
    assert bad.exit_code == 2 and "unknown rule set" in bad.output


def test_cli_without_z3(monkeypatch):
    monkeypatch.setitem(sys.modules, "z3", None)
    r = run("independent")
    assert (
        r.exit_code == 2 and r.output.strip() == "verify needs z3: pip install 'sa-rules[verify]'"
    )


# --------------------------------------------------------------------------- agreement with the engine

MIXED = rules(
    ("self.arm == 'sensing' and not self.at_goal", "yield"),
    ("self.route.blocked and self.route.obstacles >= 2", "recover", "not self.route.blocked"),
    ("self.held_s > 0 and self.v_mps / self.held_s > 1", "wait"),
    ("abs(self.v_mps - other.v_mps) < 0.5 and min(self.urgency, other.urgency) >= 0.5", "wait"),
    (
        "max(self.load, self.urgency) * 2 - self.rank > 0 or self.action in ['wait', 'yield']",
        "proceed",
        "self.at_goal",
    ),
    ("-self.v_mps <= 0.25 and self.loaded != other.loaded", "yield"),
)
SETS = [MIXED] + [
    load_rules(ROOT / "rules" / f"{n}.yaml") for n in ("fixed_priority", "situation_aware")
]
_QUARTERS = st.integers(-8, 8).map(lambda i: i / 4)  # exact binary fractions: no rounding


def _value(path: str):
    d = DOMAINS[path]
    if d.type is bool:
        return st.booleans()
    if issubclass(d.type, Enum):
        return st.sampled_from(list(d.type))
    lo = -2 if d.lo == -float("inf") else d.lo
    hi = 4 if d.hi == float("inf") else d.hi
    if d.type is int:
        return st.integers(int(lo), int(hi))
    return _QUARTERS.filter(lambda v: lo <= v <= hi)


@st.composite
def cases(draw):
    rs = draw(st.sampled_from(SETS))
    facts = {p: draw(_value(p)) for p in sorted(rs.reads)}
    latched = draw(st.sampled_from([None, *sorted(rs.latching)]))
    return rs, facts, latched


_ENCODINGS = {id(rs): Encoding(rs) for rs in SETS}


@settings(max_examples=150, deadline=None)
@given(cases())
def test_the_encoding_decides_as_the_engine(case):
    rs, facts, latched = case
    enc = _ENCODINGS[id(rs)]
    pairs = [(enc.latched, z3.IntVal(-1 if latched is None else rs.ids.index(latched)))]
    for path, var in enc.facts.vars.items():
        v = facts[path]
        if DOMAINS[path].type is bool:
            pairs.append((var, z3.BoolVal(v)))
        elif isinstance(v, Enum):
            pairs.append((var, z3.IntVal(list(type(v)).index(v))))
        elif DOMAINS[path].type is int:
            pairs.append((var, z3.IntVal(v)))
        else:
            pairs.append((var, z3.RealVal(str(v))))
    got = z3.simplify(z3.substitute(enc.decision(), *pairs)).as_long()
    decision = rs.first_match(default_facts(facts), latched)
    assert (rs.ids[got] if got >= 0 else None) == decision.rule


# --------------------------------------------------------------------------- properties

ZONE = "self.zone.approaching and not self.zone.admitted"


def with_props(specs: tuple, props: str) -> RuleSet:
    """``rules(*specs)`` with a ``properties:`` block (YAML text, indented by two)."""
    body = "".join(
        f'  - id: r{i}\n    description: d\n    action: {a}\n    when: "{w}"\n'
        + (f'    hold_until: "{h[0]}"\n' if h else "")
        for i, (w, a, *h) in enumerate(specs)
    )
    text = f"name: planted\nrules:\n{body}default_action: yield\nproperties:\n{props}"
    return parse_rules(text)


def results(rs: RuleSet) -> dict:
    return {p.id: p for p in verify(rs, findings=False).properties}


def test_never_and_always_proven_and_refuted_with_a_replayed_counterexample():
    props = (
        f'  - {{id: excl, when: "{ZONE}", never: [proceed]}}\n'
        "  - {id: goal, when: self.at_goal, always: [wait, yield]}\n"
    )
    bad = with_props((("not self.at_goal", "proceed"),), props)
    got = results(bad)
    assert got["goal"].status == "holds"
    excl = got["excl"]
    assert excl.status == "fails"
    cx = excl.counterexample
    assert cx["given"] == {"self.zone.approaching": True}  # only what matters
    assert (cx["rule"], cx["action"], cx["held"]) == ("r0", "proceed", None)
    facts = default_facts(cx["given"])  # replayed: the engine decides what verify printed
    assert bad.properties[0].when(facts) and bad.first_match(facts, None).rule == "r0"
    assert excl.tests[0]["expect"] == {"not_action": ["proceed"]}
    fixed = with_props(((ZONE, "wait"), ("not self.at_goal", "proceed")), props)
    assert {p.status for p in results(fixed).values()} == {"holds"}
    # always refuted: a latch is part of the counterexample when it matters
    held = with_props(
        (("self.loaded", "wait", "self.at_goal"), ("true", "yield")),
        "  - {id: a, when: not self.loaded, always: [yield]}\n",
    )
    a = results(held)["a"]
    assert a.status == "fails" and a.counterexample["held"] == "r0"
    assert a.tests[0]["held"] == "r0" and a.tests[0]["expect"] == {"action_in": ["yield"]}


def test_pair_properties_proven_and_refuted():
    props = (
        "  - {id: both, pair: true, when: projection.robot_conflict,"
        " when_other: projection.robot_conflict, never_both: [proceed]}\n"
        "  - {id: prio, pair: true, exactly_one: self.has_priority}\n"
        "  - {id: one, pair: true, when: projection.robot_conflict,"
        " when_other: projection.robot_conflict, exactly_one: [proceed]}\n"
    )
    naive = with_props((("not self.at_goal", "proceed"),), props)
    got = results(naive)
    assert got["prio"].status == "holds"  # from the relations alone
    assert got["both"].status == got["one"].status == "fails"
    a, b = got["both"].counterexample["a"], got["both"].counterexample["b"]
    assert a["action"] == b["action"] == "proceed"
    ranked = with_props(
        (
            ("projection.robot_conflict and other.rank < self.rank", "yield"),
            ("not self.at_goal", "proceed"),
        ),
        props,
    )
    got = results(ranked)
    assert got["both"].status == "holds"
    assert got["one"].status == "fails"  # at its goal the priority robot does not proceed


def test_pair_relations_hold_on_engine_facts_and_catch_a_broken_pair():
    a = default_facts({"self.has_priority": True})
    b = default_facts({"self.index": 2, "self.rank": 2, "other.index": 1, "other.rank": 1})
    b["other.has_priority"] = True
    assert pair_violations(a, b) == []
    broken = dict(b, **{"self.rank": 1})
    assert any("self.rank" in v for v in pair_violations(a, broken))


EMITTED = {
    "independent": {
        "zone-exclusion", "sensing-never-drives", "deadlock-gives-way", "no-mutual-proceed",
    },
    "fixed_priority": {"zone-exclusion", "sensing-never-drives", "deadlock-gives-way"},
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(EMITTED))
def test_emit_tests_run_with_sa_rules_test_and_fail_until_fixed(tmp_path, name):
    """A baseline's counterexamples, emitted as rule tests, fail under it, one case per
    failed property, and pass under situation_aware: it is the fix."""
    runner = CliRunner()
    out = tmp_path / "emitted"
    res = runner.invoke(
        main,
        ["verify", name, "--properties", "zone_safety", "--no-findings",
         "--emit-tests", str(out)],
    )  # fmt: skip
    assert res.exit_code == 1, res.output
    emitted = out / f"{name}.yaml"
    names = {
        line.split("property ", 1)[1].split(" ")[0].split(":")[0]
        for line in emitted.read_text().splitlines()
        if line.startswith("  - name: ")
    }
    assert names == EMITTED[name]  # a case per failed property, no more
    n = len(EMITTED[name])
    ran = runner.invoke(main, ["test", str(emitted)])
    assert ran.exit_code == 1 and f"0 passed, {n} failed" in ran.output, ran.output
    fixed = tmp_path / "fixed.yaml"
    text = emitted.read_text().splitlines()
    text = [
        f'rules: "{ROOT / "rules" / "situation_aware.yaml"}"' if t.startswith("rules:") else t
        for t in text
    ]
    fixed.write_text("\n".join(text) + "\n")
    ran = runner.invoke(main, ["test", str(fixed)])
    assert ran.exit_code == 0 and f"{n} passed, 0 failed" in ran.output, ran.output


SHIPPED = {
    ("situation_aware", "zone_safety"): {"holds"},
    ("situation_aware", "priority"): {"priority-robot-never-waits"},
    ("fixed_priority", "priority"): set(),
    ("fixed_priority", "zone_safety"): {
        "zone-exclusion", "sensing-never-drives", "deadlock-gives-way",
    },
    ("independent", "zone_safety"): {
        "zone-exclusion", "sensing-never-drives", "deadlock-gives-way", "no-mutual-proceed",
    },
}  # fmt: skip


@pytest.mark.parametrize(("name", "props"), sorted(SHIPPED))
def test_the_shipped_properties_hold_and_the_baselines_fail_as_documented(name, props):
    from cli.verify import open_properties

    report = verify(load_rules(ROOT / "rules" / f"{name}.yaml"), properties=open_properties(props))
    failed = {p.id for p in report.failed}
    want = SHIPPED[(name, props)]
    assert failed == (set() if want == {"holds"} else want)
    assert all(p.status != "unknown" for p in report.properties)
    for p in report.failed:  # each counterexample replays: the engine decides what verify says
        cx = p.counterexample
        for view in [cx] if "given" in cx else [cx["a"], cx["b"]]:
            rs = load_rules(ROOT / "rules" / f"{name}.yaml")
            d = rs.first_match(default_facts(view["given"]), view["held"])
            if "given" in cx:
                assert (d.rule, d.action.value) == (view["rule"], view["action"])


def test_cli_properties_exit_codes_and_json():
    runner = CliRunner()
    ok = runner.invoke(
        main, ["verify", "situation_aware", "--properties", "zone_safety", "--no-findings"]
    )
    assert ok.exit_code == 0, ok.output
    res = runner.invoke(
        main,
        ["verify", "fixed_priority", "--properties", "zone_safety", "--property",
         "zone-exclusion", "--no-findings", "--format", "json"],
    )  # fmt: skip
    assert res.exit_code == 1
    doc = json.loads(res.output)
    (p,) = doc["rule_sets"][0]["properties"]
    assert (p["id"], p["status"], doc["properties_failed"]) == ("zone-exclusion", "fails", 1)
    assert p["tests"][0]["expect"] == {"not_action": ["proceed"]}
    unknown = runner.invoke(main, ["verify", "situation_aware", "--property", "nope"])
    assert unknown.exit_code == 2 and "no property 'nope'" in unknown.output


@pytest.mark.parametrize(
    ("prop", "line"),
    [
        (
            "  - {id: p, when: self.lodaed, never: [proceed]}\n",
            "x.yaml:8: properties[0].when: property 'p': unknown field 'self.lodaed' "
            "(did you mean 'self.loaded'?) (column 1)",
        ),
        (
            "  - {id: p, never: [proceed], always: [wait]}\n",
            "x.yaml:8: properties[0]: property 'p': give exactly one of never, always, "
            "never_both, exactly_one (got never, always)",
        ),
        (
            "  - {id: p, never: [proceed], colour: red}\n",
            "x.yaml:8: properties[0].colour: unknown key 'colour'; expected one of: id, "
            "description, when, when_other, pair, never, always, never_both, exactly_one",
        ),
        (
            "  - {id: p, never: [wait]}\n  - {id: p, never: [proceed]}\n",
            "x.yaml:9: properties[1].id: duplicate property id 'p' (first used by properties[0])",
        ),
        (
            "  - {id: p, never_both: [proceed]}\n",
            "x.yaml:8: properties[0].never_both: property 'p': never_both needs pair: true",
        ),
    ],
)
def test_bad_property_yaml_is_one_located_line_exit_2(tmp_path, prop, line):
    base = (ROOT / "tests" / "x.yaml").name
    f = tmp_path / base
    f.write_text(
        "name: t\nrules:\n  - id: r\n    description: d\n    when: self.loaded\n    action: wait\n"
        "properties:\n" + prop
    )
    res = CliRunner().invoke(main, ["verify", str(f)])
    assert res.exit_code == 2
    assert res.output.strip() == f"error: {line.replace('x.yaml', str(f))}"


def test_check_verify_reports_findings_and_failed_properties(tmp_path):
    f = tmp_path / "r.yaml"
    f.write_text(
        "name: t\nrules:\n  - {id: go, description: d, when: not self.at_goal, action: proceed}\n"
        f'properties:\n  - {{id: excl, when: "{ZONE}", never: [proceed]}}\n'
    )
    res = CliRunner().invoke(main, ["check", str(f), "--verify"])
    assert res.exit_code == 1
    lines = [x for x in res.output.splitlines() if x.startswith(str(f))]
    assert [x.split(": ")[1] for x in lines] == ["rules", "property 'excl'"]
    assert CliRunner().invoke(main, ["check", str(f)]).exit_code == 0


# ----------------------------------------------------- agreement on random rule sets (issue #23)

import os  # noqa: E402
import re  # noqa: E402

from hypothesis import HealthCheck, assume  # noqa: E402
from test_conditions import BOOLEAN  # noqa: E402 - the condition strategies of the language

from sa_rules.errors import SaRulesError  # noqa: E402

AGREEMENT_EXAMPLES = int(os.environ.get("VERIFY_AGREEMENT_EXAMPLES", "25"))
"""Random rule sets per run: the suite's few; VERIFY_AGREEMENT_EXAMPLES=1000 for the issue's."""

_ACTIONS = ["proceed", "yield", "wait", "recover", "back_off"]
_KINDS = {
    "p": sorted(p for p, d in DOMAINS.items() if d.type is bool and not p.startswith("deadlock")),
    "x": sorted(p for p, d in DOMAINS.items() if d.type is float),
    "n": sorted(p for p, d in DOMAINS.items() if d.type is int),
    "arm": sorted(p for p, d in DOMAINS.items() if d.type.__name__ == "ArmState"),
}
_PLACEHOLDER = re.compile(r"\b(p|q|r|x|y|n|arm)\b")


@st.composite
def random_rule_sets(draw):
    """2-6 rules (random actions, some with hold_until) and 1-2 properties, their conditions
    from the condition language's strategy (tests/test_conditions.py) over real facts: its
    placeholders p, q, r, x, y, n, arm bound to facts of their type for this set, ``/`` made
    ``*`` (a quotient of binary fractions is not one: doubles and exact reals would part)."""
    names = {
        ph: draw(st.sampled_from(_KINDS["p" if ph in "pqr" else "x" if ph in "xy" else ph]))
        for ph in ("p", "q", "r", "x", "y", "n", "arm")
    }

    def cond() -> str:
        text = draw(BOOLEAN).replace("/", "*")
        return _PLACEHOLDER.sub(lambda m: names[m.group(1)], text)

    body = ""
    for i in range(draw(st.integers(2, 6))):
        body += f"  - id: r{i}\n    description: d\n    action: {draw(st.sampled_from(_ACTIONS))}\n"
        body += f'    when: "{cond()}"\n'
        if draw(st.booleans()) and draw(st.booleans()):
            body += f'    hold_until: "{cond()}"\n'
    props = ""
    for i in range(draw(st.integers(1, 2))):
        acts = draw(st.lists(st.sampled_from(_ACTIONS), min_size=1, max_size=2, unique=True))
        verdict = draw(st.sampled_from(["never", "always"]))
        props += f'  - {{id: p{i}, when: "{cond()}", {verdict}: [{", ".join(acts)}]}}\n'
    default = draw(st.sampled_from(_ACTIONS))
    text = f"name: random\nrules:\n{body}default_action: {default}\nproperties:\n{props}"
    try:
        return parse_rules(text)
    except SaRulesError:
        assume(False)  # a divisor that can be 0 and the like: `check` and loading refuse it


def _decision(enc: Encoding, rs: RuleSet, facts: dict, latched: str | None):
    """The encoding's decision (rule id or None) with ``facts`` substituted; None when it is
    not a number (a division by 0, which the encoding leaves open)."""
    pairs = [(enc.latched, z3.IntVal(-1 if latched is None else rs.ids.index(latched)))]
    for path, var in enc.facts.vars.items():
        v, t = facts[path], DOMAINS[path].type
        if t is bool:
            pairs.append((var, z3.BoolVal(v)))
        elif isinstance(v, Enum):
            pairs.append((var, z3.IntVal(list(type(v)).index(v))))
        else:
            pairs.append((var, z3.IntVal(v) if t is int else z3.RealVal(str(v))))
    got = z3.simplify(z3.substitute(enc.decision(), *pairs))
    return ("none", None) if not z3.is_int_value(got) else ("rule", got.as_long())


@settings(
    max_examples=AGREEMENT_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(random_rule_sets(), st.data())
def test_verify_and_the_engine_agree_on_random_rule_sets(rs, data):
    report = verify(rs)
    enc = Encoding(rs)
    unsat = {(f.rule, f.key) for f in report.findings if f.kind == "unsatisfiable"}
    dead = {f.rule for f in report.findings if f.kind == "dead"}
    paths = sorted(set(rs.reads) | {p for prop in rs.properties for p in prop.when.paths})
    by_id = {r.id: r for r in rs.rules}
    for _ in range(8):  # (a) and (c) on random in-domain valuations
        facts = default_facts({p: data.draw(_value(p)) for p in paths})
        latched = data.draw(st.sampled_from([None, *sorted(rs.latching)]))
        engine = rs.first_match(facts, latched)
        kind, got = _decision(enc, rs, facts, latched)
        if kind == "rule":
            assert (rs.ids[got] if got >= 0 else None) == engine.rule
        for rule, key in unsat:
            cond = by_id[rule].when if key == "when" else by_id[rule].hold_until
            assert cond is not None and not cond(facts)
        if latched is None or engine.rule != latched:  # (a rule is held only after deciding)
            assert engine.rule not in dead
    for f in report.findings:  # (b) every witness replays
        if f.kind == "gap" and f.witness is not None:
            assert rs.first_match(default_facts(f.witness), None).rule is None
    for p in report.properties:
        if p.status == "fails":
            cx = p.counterexample
            d = rs.first_match(default_facts(cx["given"]), cx["held"])
            assert (d.rule, d.action.value) == (cx["rule"], cx["action"])
            prop = next(q for q in rs.properties if q.id == p.id)
            assert prop.when(default_facts(cx["given"]))
            assert (d.action in prop.actions) == (prop.kind == "never")
    # the incremental queries (large sets) find the same on small ones
    inc = verify(rs, incremental=True)
    assert {(f.kind, f.rule, f.key, f.expr) for f in inc.findings} == {
        (f.kind, f.rule, f.key, f.expr) for f in report.findings
    }
    assert [p.status for p in inc.properties] == [p.status for p in report.properties]


def test_a_spent_budget_is_reported_unknown_never_proven():
    from cli.verify import open_properties

    rs = load_rules(ROOT / "rules" / "situation_aware.yaml")
    report = verify(rs, properties=open_properties("zone_safety"), budget_s=0.0)
    (f,) = report.findings
    assert f.kind == "unknown" and "time budget (0 s) ran out" in f.message
    assert {p.status for p in report.properties} == {"unknown"}
    assert {p.status for p in verify(rs, properties=open_properties("zone_safety")).properties} == {
        "holds"
    }


def test_the_cli_budget_reports_unknown_when_spent_and_zero_means_none():
    """--budget: a spent budget proves nothing and says unknown (exit 1); 0 is no budget."""
    from click.testing import CliRunner

    from cli.main import main

    tiny = CliRunner().invoke(
        main, ["verify", "situation_aware", "--budget", "1e-9", "--format", "json"]
    )
    assert tiny.exit_code == 1, tiny.output
    kinds = {f["kind"] for rs in json.loads(tiny.stdout)["rule_sets"] for f in rs["findings"]}
    assert kinds == {"unknown"}
    none = CliRunner().invoke(
        main, ["verify", "situation_aware", "--budget", "0", "--format", "json"]
    )
    kinds = {f["kind"] for rs in json.loads(none.stdout)["rule_sets"] for f in rs["findings"]}
    assert kinds == {"gap"}
