"""Stress campaigns: failure kinds, the table, logs and resume, failures written and shrunk,
and the cross-entropy search."""

from __future__ import annotations

import json

import pytest
import yaml
from click.testing import CliRunner

from cli.main import main
from sa_rules.rules import load_rules
from sim.catalog import resolve
from sim.scenario import load_scenario
from sim.studies.search import BINS, CrossEntropy, SteeredSource
from sim.studies.shrink import failure_of, shrink
from sim.studies.stress import LayoutTask, StressTally, category, run_layout
from sim.trial import run_trial

BASE = {
    "success": True,
    "conflict": 0,
    "stops": 0,
    "deadlocks_detected": 0,
    "deadlocks_resolved": 0,
}
LEFT = {"deadlocks_detected": 2, "deadlocks_resolved": 1}  # one deadlock left unresolved


@pytest.mark.parametrize(
    ("change", "kind"),
    [
        ({}, "pass"),
        ({"conflict": 1}, "conflict"),
        ({"conflict": 1, "stops": 2, "success": False}, "conflict"),
        ({"stops": 1}, "stopped"),
        ({"success": False, "stops": 1, **LEFT}, "stopped"),
        ({"success": False, **LEFT}, "deadlock"),
        ({"success": False, "deadlocks_detected": 3, "deadlocks_resolved": 3}, "too_slow"),
        ({"deadlocks_detected": 3, "deadlocks_resolved": 3}, "pass"),
        ({"success": False}, "too_slow"),
    ],
)
def test_failure_kinds(change, kind):
    assert category({**BASE, **change}) == kind


@pytest.mark.parametrize(
    ("scenario", "method", "kind"),
    [
        ("s1", "independent", "conflict"),
        ("s1", "fixed_priority", "deadlock"),
        ("s2", "independent", "conflict"),
        ("s3", "fixed_priority", "stopped"),
        ("s3", "situation_aware", "pass"),
    ],
)
def test_the_paper_cells_fail_for_the_paper_reasons(scenario, method, kind):
    rec = run_trial(
        load_scenario(resolve("scenarios", scenario)), load_rules(resolve("rules", method))
    )
    assert category(rec) == kind


def invoke(*args):
    return CliRunner().invoke(main, ["stress", *args])


def test_stress_table_and_json(tmp_path):
    res = invoke(
        "independent",
        "situation_aware",
        "--family",
        "crossing",
        "--n",
        "6",
        "--workers",
        "1",
        "--format",
        "json",
    )
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["layouts"] == 6 and summary["solvable"] + summary["not_shown_solvable"] == 6
    by = {m["method"]: m for m in summary["methods"]}
    assert by["independent"]["failures"] == {"conflict": 6}  # no yield at all: both admitted
    assert by["situation_aware"]["trials"] == summary["solvable"]
    res = invoke(
        "situation_aware",
        "--family",
        "crossing",
        "--n",
        "3",
        "--workers",
        "1",
        "--format",
        "markdown",
    )
    assert res.exit_code == 0 and "| situation_aware | 3/3 | 3 |" in res.output
    out = tmp_path / "s.json"
    res = invoke("independent", "--family", "crossing", "--n", "2", "--workers", "1", "--out", str(out))  # fmt: skip
    doc = json.loads(out.read_text())
    assert res.exit_code == 0 and [r["index"] for r in doc["results"]] == [0, 1]
    assert doc["methods"][0]["trials"] == 2 and doc["protocol"]["layouts"] == 2


def test_a_stress_log_resumes_to_the_same_summary(tmp_path):
    log = tmp_path / "s.jsonl"
    args = [
        "situation_aware",
        "--family",
        "multi",
        "--n",
        "4",
        "--workers",
        "1",
        "--format",
        "json",
        "--out",
        str(log),
    ]
    first = invoke(*args)
    assert first.exit_code == 0
    lines = log.read_text().splitlines()
    assert len(lines) == 5 and json.loads(lines[0])["type"] == "header"
    log.write_text("\n".join(lines[:3]) + "\n" + lines[3][:20])  # two layouts lost, one cut short
    again = invoke(*args, "--resume")
    assert again.exit_code == 0
    assert json.loads(again.stdout) == json.loads(first.stdout)
    assert log.read_text().splitlines()[1:] == lines[1:]
    other = invoke(*[a if a != "4" else "5" for a in args], "--resume")
    assert other.exit_code == 2 and "differs in layouts" in other.output


def test_failures_are_written_shrunk_and_replay_the_same_way(tmp_path):
    res = invoke(
        "fixed_priority",
        "--family",
        "aisle",
        "--n",
        "12",
        "--workers",
        "1",
        "--failures",
        str(tmp_path),
        "--shrink",
        "1",
    )
    assert res.exit_code == 0, res.output
    index = [json.loads(line) for line in (tmp_path / "failures.jsonl").read_text().splitlines()]
    assert index, "the aisle family makes fixed priority deadlock (a station inside the aisle)"
    rules = load_rules(resolve("rules", "fixed_priority"))
    for entry in index:
        sc = load_scenario(tmp_path / entry["scenario"])
        assert category(run_trial(sc, rules, entry["seed"], entry["trial"])) == entry["category"]
        assert entry["replay"].startswith(
            f"sa-rules explain {tmp_path / entry['scenario']} --rules "
        )
    shrunk = [e for e in index if e["shrunk"]]
    assert len(shrunk) == len({e["category"] for e in index})  # --shrink 1 per kind
    for e in shrunk:
        text = (tmp_path / e["shrunk"]).read_text()
        assert text.startswith(f"# shrunk from {e['scenario']}: still fails ({e['category']})")
        sc = load_scenario(tmp_path / e["shrunk"])
        replay = text.splitlines()[1].split()
        seed, trial = (
            int(replay[replay.index("--seed") + 1]),
            int(replay[replay.index("--trial") + 1]),
        )
        assert category(run_trial(sc, rules, seed, trial)) == e["category"]


def test_shrinking_a_failing_multi_layout_keeps_its_failure():
    """The shrunk layout is smaller (fewer robots, obstacles or digits) and fails the same way."""
    rules = load_rules(resolve("rules", "fixed_priority"))
    result = next(
        r
        for i in range(10)
        if (r := run_layout(LayoutTask(str(resolve("families", "multi")), 0, i, (rules.source,))))[
            "text"
        ]
        and r["robots"] == 4
    )
    kind = result["results"][0]["category"]
    data = yaml.safe_load(result["text"])
    out = shrink(data, rules, 0, 0, kind)
    assert out.steps and out.category == kind
    assert failure_of(out.data, rules, out.seed, out.trial) == kind
    assert len(out.data["robots"]) < 4 or _digits(out.data) < _digits(data)


def _digits(v) -> int:
    if isinstance(v, float):
        return len(repr(v).split(".")[-1])
    if isinstance(v, dict):
        return sum(_digits(x) for x in v.values())
    if isinstance(v, list):
        return sum(_digits(x) for x in v)
    return 0


def test_cross_entropy_moves_toward_the_failing_bins():
    ce = CrossEntropy()
    fail = {"category": "deadlock", "min_distance_m": 1.0}
    ok = {"category": "pass", "min_distance_m": 1.0}
    batch = [
        {
            "index": k,
            "oracle": {"solvable": True},
            "draws": {"x": 0.05 if k < 4 else 0.95},
            "results": [fail if k < 4 else ok],
        }
        for k in range(20)
    ]
    ce.update(batch)
    p = ce.probs["x"]
    assert len(p) == BINS and abs(sum(p) - 1) < 1e-6
    assert p[0] > 0.5 and all(q >= 0.03 for q in p)
    src = SteeredSource(0, 0, 0, ce.steer())
    draws = [src.draw("x") for _ in range(400)]
    assert sum(d < 1 / BINS for d in draws) > 200
    assert SteeredSource(0, 0, 0, ce.steer()).draw("x") == SteeredSource(0, 0, 0, ce.steer()).draw(
        "x"
    )


def test_the_tally_counts_only_solvable_layouts():
    tally = StressTally()
    r = {"category": "deadlock", "success": False, "conflict": 0, "stops": 0, "deadlock_at_s": 10.0, "deadlocks": [1, 0], "min_distance_m": 1.0, "efficiency": None, "method": "m", "trial": 0}  # fmt: skip
    tally.add(
        {
            "robots": 2,
            "rejected": {},
            "oracle": {"solvable": False, "why": "r1 (first): x 1.5"},
            "results": [r],
            "text": None,
        }
    )
    tally.add(
        {
            "robots": 2,
            "rejected": {},
            "oracle": {"solvable": True, "why": None},
            "results": [r],
            "text": "a: 1.234",
        }
    )
    (row,) = tally.rows()
    assert row["trials"] == 1 and row["deadlock_rate"] == 1.0 and row["failures"] == {"deadlock": 1}
    assert tally.summary()["not_shown_solvable"] == 1
    assert tally.summary()["not_solvable_reasons"] == {"x #": 1}
