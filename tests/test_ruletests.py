"""`sa-rules test` (rule tests as data) and `sa-rules trials --coverage`."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import main
from sa_rules.rules import load_rules
from sa_rules.ruletests import coverage, discover, run_file

ROOT = Path(__file__).resolve().parents[1]
RULE_TESTS = sorted((ROOT / "rules" / "tests").glob("*.yaml"))
SHIPPED_RULES = {p.stem: load_rules(p) for p in sorted((ROOT / "rules").glob("*.yaml"))}
SA = ROOT / "rules" / "situation_aware.yaml"
ENV = {"COLUMNS": "200", "FORCE_COLOR": None, "TTY_COMPATIBLE": None, "NO_COLOR": "1"}


def invoke(*args: str):
    return CliRunner().invoke(main, list(args), env=ENV)


@pytest.fixture
def here(tmp_path, monkeypatch):
    """Run in tmp_path, so that the reported file names are short and exact."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def write(name: str, text: str) -> str:
    Path(name).write_text(text.replace("SA_FILE", str(SA)))
    return name


def ln(needle: str, name: str) -> int:
    (line,) = [i for i, s in enumerate(Path(name).read_text().splitlines(), 1) if needle in s]
    return line


# --- the shipped rule tests -----------------------------------------------------------------


@pytest.mark.parametrize("path", RULE_TESTS, ids=lambda p: p.stem)
def test_shipped_rule_test_file_passes(path):
    """Every case of a shipped rules/tests/*.yaml passes."""
    _, results = run_file(path)
    assert results
    failures = [f"{r.line}: {r.name}: {r.message}" for r in results if not r.passed]
    assert failures == []


@pytest.mark.parametrize("path", RULE_TESTS, ids=lambda p: p.stem)
def test_shipped_rule_tests_make_every_rule_decide(path):
    """Each shipped rule set's tests make each of its rules decide at least once."""
    ruleset, results = run_file(path)
    counts = coverage(ruleset, results)
    assert list(counts) == ruleset.ids
    assert [rid for rid, n in counts.items() if n == 0] == []


def test_every_shipped_rule_set_has_a_test_file():
    """rules/tests/ holds one test file per shipped rule set."""
    tested = {run_file(p)[0].name for p in RULE_TESTS}
    assert tested == {rs.name for rs in SHIPPED_RULES.values()}


def test_cli_runs_the_shipped_tests_at_full_coverage():
    """`sa-rules test --min-coverage 100` exits 0 and prints 'N passed, 0 failed'."""
    n = sum(len(run_file(p)[1]) for p in discover([ROOT / "rules" / "tests"]))
    res = invoke("test", "--min-coverage", "100")
    assert res.exit_code == 0, res.output
    assert res.stdout.splitlines()[-1] == f"{n} passed, 0 failed"


def test_cli_prints_one_line_per_case_then_the_summary():
    """Without --coverage the output is one PASS line per case, then the summary."""
    n = sum(len(run_file(p)[1]) for p in RULE_TESTS)
    lines = invoke("test").stdout.splitlines()
    assert len(lines) == n + 1
    assert all(re.match(r"PASS \S+\.yaml:\d+: \S", line) for line in lines[:-1])
    assert lines[-1] == f"{n} passed, 0 failed"


def test_cli_coverage_lists_every_shipped_rule_with_its_count():
    """--coverage prints, per rule set, each rule with a non-zero case count."""
    out = invoke("test", "--coverage").stdout
    for rs in SHIPPED_RULES.values():
        assert f"coverage {rs.name}: {len(rs.ids)}/{len(rs.ids)} rules (100%)" in out
        for rid in rs.ids:
            assert re.search(rf"^  {re.escape(rid)} +[1-9]\d* cases?$", out, re.M), rid
    assert "never decides" not in out


# --- failing cases and tables ---------------------------------------------------------------

FAILING = """\
rules: SA_FILE
cases:
  - name: passes
    given: {self.at_goal: true}
    expect: {action: yield, rule: null}
  - name: wrongly expects a wait
    given: {self.zone.approaching: true, self.zone.admitted: true, other.zone.approaching: true}
    expect: {action: wait, rule: wait-for-priority-robot}
"""


def test_failing_case_exits_1_with_expected_actual_and_why_not(here):
    """A wrong expectation fails with what was expected, what was decided and why not."""
    res = invoke("test", write("t.yaml", FAILING))
    assert res.exit_code == 1
    assert res.stdout.splitlines() == [
        f"PASS t.yaml:{ln('- name: passes', 't.yaml')}: passes",
        f"FAIL t.yaml:{ln('- name: wrongly', 't.yaml')}: wrongly expects a wait: "
        "expected wait by wait-for-priority-robot, got proceed by proceed; "
        "'wait-for-priority-robot' did not fire: not self.zone.admitted  [self.zone.admitted = true]",
        "1 passed, 1 failed",
    ]


def test_failing_case_where_the_expected_rule_fired_too_late(here):
    """When the expected rule holds but an earlier one decides, the failure says so."""
    write(
        "t.yaml",
        """\
rules: SA_FILE
cases:
  - name: sensing beats recovery
    given: {self.arm: sensing, self.route.blocked: true, self.route.has_recovery: true}
    expect: {action: recover, rule: recover-blocked-route}
""",
    )
    (result,) = run_file("t.yaml")[1]
    assert not result.passed
    assert result.message == (
        "expected recover by recover-blocked-route, got yield by hold-while-sensing; "
        "'recover-blocked-route' fired, but 'hold-while-sensing' comes first"
    )


def test_carried_expectation_is_checked(here):
    """expect.carried: true fails when the rule decides on its own condition."""
    write(
        "t.yaml",
        """\
rules: SA_FILE
cases:
  - name: not held
    held: wait-for-priority-robot
    given: {self.zone.approaching: true, other.zone.approaching: true}
    expect: {action: wait, rule: wait-for-priority-robot, carried: true}
""",
    )
    (result,) = run_file("t.yaml")[1]
    assert not result.passed
    assert result.decided == "wait-for-priority-robot"


TABLE = """\
rules: SA_FILE
tables:
  - name: recovery
    given: {self.route.has_recovery: true}
    columns: [self.route.blocked, self.route.on_recovery, action, rule]
    rows:
      - [true, false, recover, recover-blocked-route]
      - [true, true, proceed, proceed]
      - [false, false, proceed, proceed]
"""


def test_table_rows_expand_to_one_case_each(here):
    """A table with three rows gives three cases, each at its row's line, named by its values."""
    _, results = run_file(write("t.yaml", TABLE))
    lines = Path("t.yaml").read_text().splitlines()
    rows = [i for i, s in enumerate(lines, 1) if s.startswith("      - [")]
    assert [(r.line, r.name, r.passed) for r in results] == [
        (rows[0], "recovery [self.route.blocked=true, self.route.on_recovery=false]", True),
        (rows[1], "recovery [self.route.blocked=true, self.route.on_recovery=true]", True),
        (rows[2], "recovery [self.route.blocked=false, self.route.on_recovery=false]", True),
    ]
    assert [r.decided for r in results] == ["recover-blocked-route", "proceed", "proceed"]


def test_table_rows_are_lines_of_the_cli_output(here):
    """`sa-rules test` prints one line per table row."""
    res = invoke("test", write("t.yaml", TABLE))
    assert res.exit_code == 0
    assert len(res.stdout.splitlines()) == 4
    assert res.stdout.splitlines()[-1] == "3 passed, 0 failed"


# --- coverage ---------------------------------------------------------------------------------

ONLY_PROCEED = """\
rules: SA_FILE
cases:
  - name: drives
    expect: {action: proceed, rule: proceed}
"""


def test_coverage_flags_rules_that_never_decide(here):
    """--coverage lists every rule with its count and flags the rules no case makes decide."""
    res = invoke("test", "--coverage", write("t.yaml", ONLY_PROCEED))
    assert res.exit_code == 0
    lines = res.stdout.splitlines()
    start = lines.index("coverage situation_aware: 1/6 rules (17%)")
    table = lines[start + 1 : start + 7]
    assert [line.split()[0] for line in table] == load_rules(SA).ids
    for line in table:
        if line.split()[0] == "proceed":
            assert line.split()[1:] == ["1", "case"]
        else:
            assert line.endswith("0 cases  <- never decides"), line


def test_min_coverage_above_the_actual_fails(here):
    """--min-coverage 50 with 1 of 6 rules covered exits 1 and says why."""
    res = invoke("test", "--min-coverage", "50", write("t.yaml", ONLY_PROCEED))
    assert res.exit_code == 1
    assert res.stdout.splitlines()[-1] == "1 passed, 0 failed"
    assert res.stderr.splitlines() == ["rule coverage 16.7% is below --min-coverage 50%"]


def test_min_coverage_at_the_actual_passes(here):
    """--min-coverage equal to the actual coverage passes."""
    res = invoke("test", "--min-coverage", "16.6", write("t.yaml", ONLY_PROCEED))
    assert res.exit_code == 0


# --- bad test files -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "given,needle,message",
    [
        (
            "{self.zone.aproaching: true}",
            "given:",
            "cases[0].given.self.zone.aproaching: unknown fact 'self.zone.aproaching' "
            "(did you mean 'self.zone.approaching'?)",
        ),
        ("{self.loaded: 1}", "given:", "cases[0].given.self.loaded: must be true or false (got 1)"),
        (
            "{self.arm: sensng}",
            "given:",
            "cases[0].given.self.arm: must be one of ['safe_locomotion', 'loaded_transport', "
            "'waiting', 'sensing'] (got 'sensng') (did you mean 'sensing'?)",
        ),
        (
            "{self.urgency: high}",
            "given:",
            "cases[0].given.self.urgency: must be a number (got 'high')",
        ),
    ],
    ids=["unknown-fact", "bool-type", "enum-value", "number-type"],
)
def test_bad_fact_is_one_located_line_and_exit_code_2(here, given, needle, message):
    """A wrong fact name or value type is one located error line, exit code 2."""
    write(
        "t.yaml",
        f"rules: SA_FILE\ncases:\n  - name: c\n    given: {given}\n"
        "    expect: {action: proceed, rule: proceed}\n",
    )
    res = invoke("test", "t.yaml")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [f"error: t.yaml:{ln(needle, 't.yaml')}: {message}"]
    assert "Traceback" not in res.output


def test_unknown_rule_in_expect_suggests_the_known_one(here):
    """An expected rule id that the rule set does not have is reported with a suggestion."""
    write(
        "t.yaml",
        "rules: SA_FILE\ncases:\n  - name: c\n    expect: {action: proceed, rule: procede}\n",
    )
    res = invoke("test", "t.yaml")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        "error: t.yaml:4: cases[0].expect.rule: no rule 'procede' in situation_aware "
        "(did you mean 'proceed'?)"
    ]


def test_unknown_held_rule_suggests_the_known_one(here):
    """A held rule id that the rule set does not have is reported with a suggestion."""
    write(
        "t.yaml",
        "rules: SA_FILE\ncases:\n  - name: c\n    held: wait-for-priority\n"
        "    expect: {action: proceed, rule: proceed}\n",
    )
    res = invoke("test", "t.yaml")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        "error: t.yaml:4: cases[0].held: no rule 'wait-for-priority' in situation_aware "
        "(did you mean 'wait-for-priority-robot'?)"
    ]


def test_row_length_mismatch_is_reported_at_the_row(here):
    """A table row with too few values is reported at that row."""
    write(
        "t.yaml",
        "rules: SA_FILE\ntables:\n  - name: t\n    columns: [self.at_goal, action, rule]\n"
        "    rows:\n      - [false, proceed, proceed]\n      - [true, yield]\n",
    )
    res = invoke("test", "t.yaml")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        "error: t.yaml:7: tables[0].rows[1]: row has 2 values for 3 columns"
    ]


def test_missing_rule_set_file_is_reported_at_the_rules_key(here):
    """A rule set path that does not exist is reported at the 'rules' line."""
    write(
        "t.yaml",
        "rules: ../nothere.yaml\ncases:\n  - name: c\n    expect: {action: proceed, rule: proceed}\n",
    )
    res = invoke("test", "t.yaml")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        "error: t.yaml:1: rules: rule set file '../nothere.yaml' not found (relative to .)"
    ]


def test_unknown_expected_action_suggests_the_known_one(here):
    """A misspelt expected action is a validation error with a suggestion."""
    write(
        "t.yaml",
        "rules: SA_FILE\ncases:\n  - name: c\n    expect: {action: proced, rule: proceed}\n",
    )
    res = invoke("test", "t.yaml")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        "error: t.yaml:4: cases[0].expect.action: must be one of 'proceed', 'yield', 'wait', "
        "'recover' or 'back_off' (got 'proced') (did you mean 'proceed'?)"
    ]


def test_missing_test_file_is_exit_code_2(here):
    """A test path that does not exist is one error line and exit code 2."""
    res = invoke("test", "nothere.yaml")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == ["error: nothere.yaml: file not found"]


def test_directory_without_test_files_is_exit_code_2(here):
    """A directory with no *.yaml in it is one error line and exit code 2."""
    Path("empty").mkdir()
    res = invoke("test", "empty")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == ["error: no rule test files found in empty"]


# --- trials --coverage --------------------------------------------------------------------------


def test_trials_coverage_lists_every_rule_with_tick_and_trial_counts():
    """trials --coverage has a row per rule of each rule set; hold-while-sensing never decides."""
    res = invoke("trials", "--trials", "2", "--seeds", "1", "--coverage", "--workers", "1")
    assert res.exit_code == 0, res.output
    rows = {}
    for line in res.stdout.splitlines():
        cells = [c.strip() for c in line.strip("│ ").split("│")]
        if len(cells) == 4 and cells[0] in SHIPPED_RULES and cells[2].isdigit():
            rid = cells[1].removesuffix(" (never decides)")
            rows[(cells[0], rid)] = (
                int(cells[2]),
                int(cells[3]),
                cells[1].endswith("(never decides)"),
            )
    for name, rs in SHIPPED_RULES.items():
        for rid in rs.ids:
            assert (name, rid) in rows, (name, rid)
            ticks, trials, never = rows[(name, rid)]
            assert 0 <= trials <= 6 and never == (ticks == 0) and (ticks == 0) == (trials == 0)
    assert rows[("situation_aware", "hold-while-sensing")] == (0, 0, True)
    assert rows[("situation_aware", "wait-for-priority-robot")][0] > 0
    assert rows[("independent", "follow-default-path")][1] == 6
