"""`sa-rules explain` and sim.explain: traces, why-not, filters, views and --compare."""

from __future__ import annotations

import hashlib
import json
from functools import cache
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import main
from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.explain import first_divergence, select, tick_entries, trace_trial
from sim.scenario import load_scenario
from sim.trial import run_trial

ROOT = Path(__file__).resolve().parents[1]
SA_FILE = ROOT / "rules" / "situation_aware.yaml"
# Plain, uncoloured, unwrapped output whatever the environment of the test run.
ENV = {"COLUMNS": "200", "FORCE_COLOR": None, "TTY_COMPATIBLE": None, "NO_COLOR": "1"}


def invoke(*args: str, columns: int = 200):
    return CliRunner().invoke(main, list(args), env={**ENV, "COLUMNS": str(columns)})


@cache
def _jsonl_text(args: tuple[str, ...]) -> str:
    res = invoke("explain", *args, "--format", "jsonl")
    assert res.exit_code == 0, res.output
    return res.stdout


def jsonl(*args: str) -> list[dict]:
    """The parsed jsonl stream of `explain ARGS --format jsonl` (runs once per ARGS)."""
    return [json.loads(line) for line in _jsonl_text(args).splitlines()]


def ticks_of(objs: list[dict]) -> list[dict]:
    return [o for o in objs if o["type"] == "tick"]


@cache
def _trace(scenario: str, rules: str, seed: int = 0, trial: int = 0):
    return trace_trial(
        load_scenario(resolve("scenarios", scenario)),
        load_rules(resolve("rules", rules)),
        seed,
        trial,
    )


def trace(scenario: str, rules: str, seed: int = 0, trial: int = 0):
    """(header, entries, record) of a traced trial (cached: do not mutate)."""
    return _trace(scenario, rules, seed, trial)


def at(entries: list[dict], tick: int, robot: str) -> dict:
    (e,) = [e for e in entries if e["tick"] == tick and e["robot"] == robot]
    return e


def variant(tmp_path: Path, name: str, old: str, new: str) -> Path:
    """A copy of situation_aware.yaml with exactly one change."""
    text = SA_FILE.read_text()
    assert text.count(old) == 1, old
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def priority_holder(entries: list[dict]) -> str:
    (holder,) = [e["robot"] for e in entries if e["score"]["has_priority"]]
    return holder


def normalised(rec: dict) -> dict:
    return json.loads(json.dumps(rec))


# --- the jsonl stream --------------------------------------------------------------------


def test_jsonl_header_names_scenario_rules_hash_seed_and_trial():
    """The first jsonl line is a header with the rule file's sha256 over its bytes."""
    head = jsonl("s1", "--rules", "situation_aware", "--all")[0]
    assert head["type"] == "header"
    assert head["scenario"] == "s1_loaded_priority"
    assert head["rules"] == "situation_aware"
    assert head["rules_file"] == "situation_aware.yaml"
    assert head["rules_sha256"] == hashlib.sha256(SA_FILE.read_bytes()).hexdigest()
    assert (head["seed"], head["trial"]) == (0, 0)


def test_jsonl_has_one_entry_per_tick_and_robot_in_order():
    """Between header and outcome: every tick, each robot once, in scenario order."""
    objs = jsonl("s1", "--rules", "situation_aware", "--all")
    entries = ticks_of(objs)
    assert len(entries) == len(objs) - 2
    n = objs[-1]["ticks"]
    assert [(e["tick"], e["robot"]) for e in entries] == [
        (t, r) for t in range(n) for r in ("r1", "r2")
    ]


def test_jsonl_entries_carry_score_rules_decision_and_safety():
    """Each entry has tick, t_s, robot, the score terms, every rule, the decision and safety."""
    ids = load_rules(SA_FILE).ids
    for e in ticks_of(jsonl("s1", "--rules", "situation_aware", "--all")):
        assert {"tick", "t_s", "robot", "score", "rules", "decision", "safety"} <= set(e)
        s = e["score"]
        assert {"load", "urgency", "distance", "conflict", "total"} <= set(s)
        assert s["total"] == pytest.approx(
            s["load"] + s["urgency"] - s["distance"] - s["conflict"], abs=1e-3
        )
        assert [r["id"] for r in e["rules"]] == ids
        assert all(isinstance(r["fired"], bool) for r in e["rules"])
        assert {"action", "rule", "carried"} <= set(e["decision"])
        assert isinstance(e["safety"]["intervened"], bool)
        assert e["t_s"] == pytest.approx(e["tick"] * 0.1)


def test_jsonl_outcome_is_the_trial_record():
    """The last jsonl line is the outcome: run_trial's record for the same trial."""
    objs = jsonl("s1", "--rules", "situation_aware", "--all", "--seed", "1", "--trial", "2")
    out = objs[-1]
    assert out.pop("type") == "outcome"
    assert (objs[0]["seed"], objs[0]["trial"]) == (1, 2)
    sc = load_scenario(resolve("scenarios", "s1"))
    assert out == normalised(run_trial(sc, load_rules(SA_FILE), 1, 2))


@pytest.mark.parametrize("seed,trial", [(0, 0), (2, 3)])
@pytest.mark.parametrize("method", PAPER_METHODS)
@pytest.mark.parametrize("scenario", PAPER_SCENARIOS)
def test_tracing_does_not_change_the_trial(scenario, method, seed, trial):
    """run_trial with a tracing observer returns the same record as without one."""
    sc = load_scenario(resolve("scenarios", scenario))
    rs = load_rules(resolve("rules", method))
    entries: list[dict] = []
    traced = run_trial(sc, rs, seed, trial, observer=lambda t: entries.extend(tick_entries(t)))
    assert entries, "the observer saw no tick"
    assert traced == run_trial(sc, rs, seed, trial)


# --- why-not and held decisions ---------------------------------------------------------


def test_why_not_names_the_failed_clause_and_its_value():
    """S1 tick 0: r2's wait rule did not fire because the zone admits r2 (it has priority)."""
    _, entries, _ = trace("s1", "situation_aware")
    (rule,) = [r for r in at(entries, 0, "r2")["rules"] if r["id"] == "wait-for-priority-robot"]
    assert rule["fired"] is False
    assert rule["why_not"] == {
        "clause": "not self.zone.admitted",
        "values": {"self.zone.admitted": True},
    }


def test_unloaded_robot_waits_for_the_loaded_one_at_tick_0():
    """S1 tick 0: r1 waits, decided by wait-for-priority-robot on its own condition."""
    _, entries, _ = trace("s1", "situation_aware")
    e = at(entries, 0, "r1")
    assert e["decision"] == {"action": "wait", "rule": "wait-for-priority-robot", "carried": False}
    (rule,) = [r for r in e["rules"] if r["id"] == "wait-for-priority-robot"]
    assert rule["fired"] and rule["decided"] and rule["why_not"] is None


def test_fired_rules_have_no_why_not_and_unfired_ones_have_one():
    """Every rule that did not fire carries a clause; every rule that fired carries none."""
    _, entries, _ = trace("s1", "situation_aware")
    for e in entries:
        for r in e["rules"]:
            assert (r["why_not"] is None) == r["fired"], (e["tick"], e["robot"], r)


def test_a_latched_rule_is_carried_while_its_release_condition_fails(tmp_path):
    """With a release that also wants r2 0.5 m from the zone, the latch holds r1 from tick 132,
    when the zone has admitted it but r2 is still that close."""
    rules = variant(
        tmp_path,
        "latched.yaml",
        "hold_until: self.zone.admitted",
        "hold_until: self.zone.admitted and other.zone.distance_m > 0.5",
    )
    entries = ticks_of(jsonl("s1", "--rules", str(rules), "--robot", "r1", "--all"))
    carried = [e["tick"] for e in entries if e["decision"]["carried"]]
    assert carried[0] == 132
    e = next(e for e in entries if e["tick"] == 132)
    assert e["decision"] == {"action": "wait", "rule": "wait-for-priority-robot", "carried": True}
    (rule,) = [r for r in e["rules"] if r["id"] == "wait-for-priority-robot"]
    assert rule["fired"] and rule["carried"] and rule["decided"]
    assert next(e for e in entries if e["tick"] == 131)["decision"]["carried"] is False


def test_rich_view_marks_a_held_decision(tmp_path):
    """The terminal view says a carried decision is held from an earlier tick."""
    rules = variant(
        tmp_path,
        "latched.yaml",
        "hold_until: self.zone.admitted",
        "hold_until: self.zone.admitted and other.zone.distance_m > 0.5",
    )
    res = invoke(
        "explain", "s1", "--rules", str(rules), "--robot", "r1", "--ticks", "132:132", "--all"
    )
    assert res.exit_code == 0
    assert "(held from an earlier tick)" in res.stdout
    assert "held: release condition not met" in res.stdout


# --- filters ---------------------------------------------------------------------------


def test_robot_filter_keeps_only_that_robot():
    """--robot r1 gives only r1's entries (every tick of them)."""
    entries = ticks_of(jsonl("s1", "--rules", "situation_aware", "--all", "--robot", "r1"))
    _, _, rec = trace("s1", "situation_aware")
    assert {e["robot"] for e in entries} == {"r1"}
    assert len(entries) == rec["ticks"]


def test_ticks_window_is_inclusive():
    """--ticks 10:20 gives ticks 10..20, both ends included."""
    entries = ticks_of(jsonl("s1", "--rules", "situation_aware", "--all", "--ticks", "10:20"))
    assert sorted({e["tick"] for e in entries}) == list(range(10, 21))
    assert len(entries) == 2 * 11


def test_ticks_window_may_be_open_ended():
    """--ticks 250: gives the ticks from 250 to the end of the trial."""
    _, _, rec = trace("s1", "situation_aware")
    entries = ticks_of(jsonl("s1", "--rules", "situation_aware", "--all", "--ticks", "250:"))
    assert sorted({e["tick"] for e in entries}) == list(range(250, rec["ticks"]))


def test_time_window_keeps_times_inside_it():
    """--time 1:2 gives only entries with 1 <= t_s <= 2."""
    entries = ticks_of(jsonl("s1", "--rules", "situation_aware", "--all", "--time", "1:2"))
    assert entries and all(1.0 <= e["t_s"] <= 2.0 for e in entries)
    assert sorted({e["tick"] for e in entries}) == list(range(10, 21))


def test_changes_keeps_the_ticks_where_a_robot_decision_or_verdict_changed():
    """--changes keeps a robot's first entry and those where (action, rule, intervened) changed."""
    full = ticks_of(jsonl("s1", "--rules", "situation_aware", "--all"))
    last: dict[str, tuple] = {}
    expected = []
    for e in full:
        key = (e["decision"]["action"], e["decision"]["rule"], e["safety"]["intervened"])
        if last.get(e["robot"]) != key:
            expected.append((e["tick"], e["robot"]))
        last[e["robot"]] = key
    got = ticks_of(jsonl("s1", "--rules", "situation_aware", "--changes"))
    assert [(e["tick"], e["robot"]) for e in got] == expected
    assert (0, "r1") in expected and (0, "r2") in expected and (132, "r1") in expected


def test_changes_are_measured_over_the_whole_trial_not_the_window():
    """--changes --ticks 10:200 --robot r1 gives tick 132 only, not the window's first tick."""
    got = ticks_of(
        jsonl("s1", "--rules", "situation_aware", "--changes", "--ticks", "10:200", "--robot", "r1")
    )
    assert [(e["tick"], e["decision"]["rule"]) for e in got] == [(132, "proceed")]


def test_select_combines_filters():
    """sim.explain.select applies robot, tick window and rule filters together."""
    _, entries, _ = trace("s1", "situation_aware")
    got = select(entries, robot="r1", ticks=(100, 140), rule="wait-for-priority-robot")
    assert [e["tick"] for e in got] == list(range(100, 132))
    assert all(e["robot"] == "r1" for e in got)


def test_rule_filter_gives_the_ticks_where_the_rule_fired():
    """--rule recover-blocked-route in S3 gives exactly r2's tick 0, where it decided."""
    entries = ticks_of(jsonl("s3", "--rules", "situation_aware", "--rule", "recover-blocked-route"))
    assert [(e["tick"], e["robot"], e["decision"]["rule"]) for e in entries] == [
        (0, "r2", "recover-blocked-route")
    ]


@pytest.mark.parametrize(
    "args,message",
    [
        (
            ["--ticks", "abc"],
            "error: --ticks: expected START:END, e.g. 120:180 or 12.5: (got 'abc')",
        ),
        (["--ticks", "20:10"], "error: --ticks: START must not be after END (got '20:10')"),
        (["--time", "x:1"], "error: --time: expected START:END, e.g. 120:180 or 12.5: (got 'x:1')"),
        (
            ["--robot", "r11"],
            "error: --robot: no robot 'r11' in s1_loaded_priority (did you mean 'r1'?); "
            "robots: r1, r2",
        ),
        (
            ["--rule", "wait-for-priority"],
            "error: --rule: no rule 'wait-for-priority' in situation_aware "
            "(did you mean 'wait-for-priority-robot'?)",
        ),
    ],
)
def test_bad_filter_is_one_line_and_exit_code_2(args, message):
    """A bad filter value is one error line on stderr, exit code 2, no traceback."""
    res = invoke("explain", "s1", "--rules", "situation_aware", *args)
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [message]
    assert res.stdout == ""
    assert "Traceback" not in res.output


# --- the terminal view -----------------------------------------------------------------


def test_rich_view_shows_rules_why_not_and_outcome():
    """The default view of S1 shows the wait rule, failed clauses and the outcome line."""
    res = invoke("explain", "s1", "--rules", "situation_aware")
    assert res.exit_code == 0
    out = res.stdout
    assert "wait-for-priority-robot" in out
    assert "failed: not self.zone.admitted" in out
    assert "situation_aware: success in 25.70 s" in out


def test_rich_view_for_one_robot_is_short():
    """The default (--changes) view of r1 in S1 is a screenful, not hundreds of ticks."""
    res = invoke("explain", "s1", "--rules", "situation_aware", "--robot", "r1", columns=80)
    assert res.exit_code == 0
    assert len(res.stdout.splitlines()) < 150
    assert "2 of 514 tick×robot entries shown" in res.stdout


# --- --compare -------------------------------------------------------------------------


def test_compare_jsonl_reports_divergence_at_tick_0_in_s1():
    """S1 situation aware vs fixed priority: r1 waits under one and proceeds under the other."""
    objs = jsonl("s1", "--rules", "situation_aware", "--compare", "fixed_priority")
    assert [o["type"] for o in objs] == ["header", "header", "divergence", "outcome", "outcome"]
    div = objs[2]
    assert div["tick"] == 0
    a = {e["robot"]: e["decision"]["action"] for e in div["a"]}
    b = {e["robot"]: e["decision"]["action"] for e in div["b"]}
    assert (a["r1"], b["r1"]) == ("wait", "proceed")
    assert (objs[3]["rules"], objs[4]["rules"]) == ("situation_aware", "fixed_priority")
    assert objs[3]["success"] is True and objs[4]["success"] is False


def test_compare_rich_view_names_the_tick_and_both_outcomes():
    """The terminal compare view names the divergence tick and prints both outcomes."""
    res = invoke("explain", "s1", "--rules", "situation_aware", "--compare", "fixed_priority")
    assert res.exit_code == 0
    assert "First divergence at tick 0 (t = 0.00 s):" in res.stdout
    assert "situation_aware: success" in res.stdout
    assert "fixed_priority: failure" in res.stdout


def test_s2_actions_agree_while_robots_drive_though_rule_ids_differ():
    """S2, situation aware vs fixed priority: same actions before tick 134, other rule ids."""
    _, ea, ra = trace("s2", "situation_aware")
    _, eb, rb = trace("s2", "fixed_priority")
    assert [(e["tick"], e["robot"]) for e in ea] == [(e["tick"], e["robot"]) for e in eb]
    before = [(x, y) for x, y in zip(ea, eb, strict=True) if x["tick"] < 134]
    assert all(x["decision"]["action"] == y["decision"]["action"] for x, y in before)
    assert {x["decision"]["rule"] for x, _ in before} == {"proceed", "wait-for-priority-robot"}
    assert {y["decision"]["rule"] for _, y in before} == {
        "robot1-has-priority",
        "follow-default-path",
        "wait-outside-zone",
    }
    same = ("success", "time_s", "min_distance_m", "stops", "conflict", "ticks")
    assert {k: ra[k] for k in same} == {k: rb[k] for k in same}


def test_s2_never_diverges_once_robots_at_their_goals_are_ignored():
    """S2: the decisions differ only for r1 at its goal (default yield vs proceed), which do not count."""
    _, ea, _ = trace("s2", "situation_aware")
    _, eb, _ = trace("s2", "fixed_priority")
    assert first_divergence(ea, eb) is None
    a, b = at(ea, 134, "r1"), at(eb, 134, "r1")
    assert a["situation"]["at_goal"] and b["situation"]["at_goal"]
    assert (a["decision"]["action"], a["decision"]["rule"]) == ("yield", None)
    assert (b["decision"]["action"], b["decision"]["rule"]) == ("proceed", "robot1-has-priority")


def test_compare_divergence_is_found_for_the_chosen_robot_only(tmp_path):
    """With --robot, the first divergence is the first tick where that robot's action differs."""
    _, ea, _ = trace("s1", "situation_aware")
    _, eb, _ = trace("s1", "fixed_priority")
    assert first_divergence(ea, eb, "r1") == 0
    r2a = [e for e in ea if e["robot"] == "r2"]
    r2b = [e for e in eb if e["robot"] == "r2"]
    first = next(
        x["tick"]
        for x, y in zip(r2a, r2b, strict=False)
        if x["decision"]["action"] != y["decision"]["action"]
    )
    assert first_divergence(ea, eb, "r2") == first


def test_compare_with_an_identical_rule_set_never_diverges(tmp_path):
    """Comparing a rule set with a copy of itself says the decisions never diverge."""
    copy = tmp_path / "copy.yaml"
    copy.write_bytes(SA_FILE.read_bytes())
    res = invoke("explain", "s1", "--rules", "situation_aware", "--compare", str(copy))
    assert res.exit_code == 0
    assert "The two rule sets make the same decisions at every tick." in res.stdout
    objs = jsonl("s1", "--rules", "situation_aware", "--compare", str(copy))
    assert objs[2] == {"type": "divergence", "tick": None, "a": [], "b": []}


def test_alpha_zero_hands_the_aisle_to_robot_1_from_tick_0(tmp_path):
    """With alpha = 0 the S1 priority tie goes to r1: divergence at tick 0. r1's station is
    in r2's way, so r1 lets r2 pass first all the same, and both arrive as with alpha = 10
    (before the N-robot rules this variant timed out)."""
    rules = variant(tmp_path, "alpha0.yaml", "alpha: 10.0", "alpha: 0.0")
    objs = jsonl("s1", "--rules", "situation_aware", "--compare", str(rules))
    div = objs[2]
    assert div["tick"] == 0
    a = {e["robot"]: e["decision"]["action"] for e in div["a"]}
    b = {e["robot"]: e["decision"]["action"] for e in div["b"]}
    assert a == {"r1": "wait", "r2": "proceed"}
    assert b == {"r1": "proceed", "r2": "wait"}
    assert priority_holder(div["b"]) == "r1"
    ra, rb = objs[3], objs[4]
    assert (ra["success"], ra["time_s"]) == (True, 25.7)
    assert (rb["success"], rb["time_s"]) == (True, 25.7)


def test_zero_tie_margin_diverges_at_tick_4_in_s2(tmp_path):
    """With tie_margin 0, S2's near tie goes to the closer r2: r1 waits from tick 4."""
    rules = variant(tmp_path, "tie0.yaml", "tie_margin: 0.25", "tie_margin: 0.0")
    objs = jsonl("s2", "--rules", "situation_aware", "--compare", str(rules))
    div = objs[2]
    assert div["tick"] == 4
    a = {e["robot"]: e["decision"]["action"] for e in div["a"]}
    b = {e["robot"]: e["decision"]["action"] for e in div["b"]}
    assert a == {"r1": "proceed", "r2": "wait"}
    assert b == {"r1": "wait", "r2": "proceed"}
    ra, rb = objs[3], objs[4]
    assert ra["robots"]["r1"]["arrival_s"] < ra["robots"]["r2"]["arrival_s"]
    assert rb["robots"]["r1"]["arrival_s"] > rb["robots"]["r2"]["arrival_s"]


# --- divisions by 0 and non-finite values ----------------------------------------------

INF_RULES = """name: per_speed
rules:
  - id: long-time-to-go
    description: Proceed while the time to go at the present speed is long.
    when: self.route.remaining_m / self.v_mps > 30
    action: proceed
  - id: never
    description: Wait when a product with nothing in it is large.
    when: self.route.remaining_m / self.v_mps * 0 > 1
    action: wait
default_action: proceed
"""


@pytest.fixture
def per_speed(tmp_path):
    path = tmp_path / "per_speed.yaml"
    path.write_text(INF_RULES)
    return path


def test_a_rule_decided_by_a_division_by_zero_says_so(per_speed):
    """At tick 0 the robot stands still: the rule that decides divided by 0 and read inf."""
    _, entries, _ = trace_trial(load_scenario(resolve("scenarios", "s1")), load_rules(per_speed))
    first, second = at(entries, 0, "r1")["rules"]
    assert first["decided"] and first["undefined"] == [
        {"expr": "self.route.remaining_m / self.v_mps", "value": "inf", "by_zero": True}
    ]
    assert not second["fired"] and second["undefined"] == [
        {"expr": "self.route.remaining_m / self.v_mps", "value": "inf", "by_zero": True},
        {"expr": "self.route.remaining_m / self.v_mps * 0", "value": "nan", "by_zero": False},
    ]


def test_rules_with_finite_arithmetic_have_no_undefined_key(per_speed):
    """Once the robot moves, nothing is undefined and the key is absent (as for every
    shipped rule set, whose traces are unchanged)."""
    _, entries, _ = trace_trial(load_scenario(resolve("scenarios", "s1")), load_rules(per_speed))
    assert all("undefined" not in r for r in at(entries, 1, "r1")["rules"])
    _, shipped, _ = trace("s1", "situation_aware")
    assert all("undefined" not in r for e in shipped for r in e["rules"])


def test_rich_view_marks_the_infinite_quotient(per_speed):
    """The rule line of the terminal view shows the division and its value."""
    res = invoke(
        "explain", "s1", "--rules", str(per_speed), "--robot", "r1", "--ticks", "0:0", columns=400
    )
    assert res.exit_code == 0
    lines = res.stdout.splitlines()
    assert (
        "    ✓ long-time-to-go  ⚠ self.route.remaining_m / self.v_mps = inf (divided by 0)" in lines
    )
    assert (
        "    ✗ never  failed: self.route.remaining_m / self.v_mps * 0 > 1  "
        "[self.route.remaining_m = 3.0445, self.v_mps = 0]  "
        "⚠ self.route.remaining_m / self.v_mps = inf (divided by 0), "
        "self.route.remaining_m / self.v_mps * 0 = nan"
    ) in lines


def test_jsonl_stays_json_with_non_finite_values(per_speed):
    """Non-finite values are written as text, so every line parses as strict JSON."""
    res = invoke("explain", "s1", "--rules", str(per_speed), "--ticks", "0:0", "--format", "jsonl")
    assert res.exit_code == 0
    objs = [
        json.loads(line, parse_constant=lambda c: pytest.fail(c))
        for line in res.stdout.splitlines()
    ]
    assert any("undefined" in r for o in ticks_of(objs) for r in o["rules"])


# --- planned detours ----------------------------------------------------------------------


def _scenario_text(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


def test_the_trace_says_when_a_detour_was_planned(tmp_path):
    """S3 without its drawn path: at tick 0 r2's trace shows the detour it planned (from where,
    through which corners, to its goal) and recovers onto it; r1's route is clear: no detour."""
    text = (ROOT / "scenarios" / "s3_blocked_path.yaml").read_text()
    path = _scenario_text(
        tmp_path / "s3_planned.yaml",
        "\n".join(ln for ln in text.splitlines() if "recovery_path" not in ln),
    )
    objs = jsonl(path, "--rules", "situation_aware", "--all")
    first = at(ticks_of(objs), 0, "r2")
    route = first["situation"]["route"]
    assert route["has_recovery"] and route["detour"]["planned"]
    assert route["detour"]["path"][-1] == [3.6, 0.8]
    assert route["detour"]["why"].startswith("planned around obstacles [0]: 3 waypoints")
    assert first["decision"] == {
        "action": "recover",
        "rule": "recover-blocked-route",
        "carried": False,
    }
    assert at(ticks_of(objs), 0, "r1")["situation"]["route"]["detour"] is None
    assert objs[-1]["success"] and objs[-1]["stops"] == 0
    out = invoke("explain", path, "--rules", "situation_aware", "--robot", "r2").stdout
    x, y = route["detour"]["origin"]
    assert f"detour from ({x:.2f}, {y:.2f}): planned around obstacles [0]" in out


def test_a_goal_walled_in_is_no_plan_in_the_trace(tmp_path):
    """The goal is boxed in: r1's trace says there is no plan and why; has_recovery stays
    false, and the trial ends at its timeout."""
    from test_oracle import S2

    walls = ", ".join(
        [
            "{center: [3.2, 2.0], length_m: 0.1, width_m: 1.2}",
            "{center: [3.6, 2.55], length_m: 0.8, width_m: 0.1}",
            "{center: [3.6, 1.45], length_m: 0.8, width_m: 0.1}",
        ]
    )
    path = _scenario_text(
        tmp_path / "walled.yaml", S2.format(obstacles=walls, g1="[3.6, 2.0]", g2="[2.0, 3.6]")
    )
    objs = jsonl(path, "--rules", "situation_aware", "--all")
    route = at(ticks_of(objs), 0, "r1")["situation"]["route"]
    assert route["blocked"] and not route["has_recovery"]
    assert route["detour"]["planned"] is False and route["detour"]["path"] is None
    assert route["detour"]["why"] == (
        "no plan: no path keeps 0.38 m from the obstacles to (3.60, 2.00) inside the walls"
    )
    assert not objs[-1]["success"]
    out = invoke("explain", path, "--rules", "situation_aware", "--robot", "r1").stdout
    assert "no plan: no path keeps 0.38 m" in out
