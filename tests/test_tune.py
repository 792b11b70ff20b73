"""Tuning: reproducible, validated, and written as a rule file that loads."""

from __future__ import annotations

import sys

import yaml
from click.testing import CliRunner

from cli.main import main
from sa_rules.rules import load_rules
from sim.catalog import resolve
from sim.parallel import imap
from sim.studies import tune as t

PARAMS = ["priority.weights.alpha=0:20", "priority.tie_margin=0:1"]


def _run(seed):
    doc = yaml.safe_load(resolve("rules", "situation_aware").read_text())
    params = t.parse_params(PARAMS, doc)
    family = str(resolve("families", "aisle"))
    train = t.solvable_layouts([t.Layout(family, 0, i) for i in range(6)], imap)
    return t.tune(doc, params, train, 1, 10, seed, imap)


def test_the_same_seed_tries_the_same_candidates_and_finds_the_same_best():
    a, b = _run(3), _run(3)
    assert a == b
    best, score, history = a
    assert len(history) == 10 and history[0]["values"] == {
        "priority.weights.alpha": 10.0,
        "priority.tie_margin": 0.25,
    }
    assert len({tuple(h["values"].values()) for h in history}) == 10  # the sampler explores
    assert score["value"] == max(h["value"] for h in history) >= history[0]["value"]
    assert _run(4)[2] != history


def test_tune_writes_a_validated_rule_file(tmp_path):
    out = tmp_path / "tuned.yaml"
    args = ["tune", "situation_aware", "--family", "crossing", *sum((["-p", p] for p in PARAMS), []),
            "--budget", "8", "--n", "4", "--validate", "4", "--workers", "1", "--out", str(out)]  # fmt: skip
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    assert "validation (crossing: 4 layouts, seed 1" in res.output
    assert "the paper's S1, S2, S3: pass 100.0%" in res.output
    text = out.read_text()
    assert text.startswith("# tuned by sa-rules tune from situation_aware.yaml")
    assert load_rules(out).name == "situation_aware_tuned"


def test_tuning_on_the_paper_scenarios_keeps_table_one(tmp_path):
    res = CliRunner().invoke(
        main,
        ["tune", "situation_aware", "-s", "s1", "-s", "s2", "-s", "s3", "-p", PARAMS[0], "--budget", "8",
         "--workers", "1", "--out", str(tmp_path / "t.yaml")],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "pass 100.0% (the original's 100.0%)" in res.output
    assert "the paper's S1, S2, S3: pass 100.0%" in res.output


def test_bad_params_and_a_missing_extra_are_one_line(tmp_path, monkeypatch):
    base = ["tune", "situation_aware", "--family", "crossing", "--out", str(tmp_path / "x.yaml")]
    for param, message in [
        ("alpha=0:1", "--param: 'alpha' is not in the rule file"),
        (
            "priority.weights.alpha=3:1",
            "--param: LOW must be below HIGH (got 'priority.weights.alpha=3:1')",
        ),
        ("priority.weights", "--param: expected PATH=LOW:HIGH"),
        ("name=0:1", "--param: 'name' is 'situation_aware', not a number"),
    ]:
        res = CliRunner().invoke(main, [*base, "-p", param])
        assert res.exit_code == 2 and message in res.output, res.output
    res = CliRunner().invoke(main, ["tune", "situation_aware", "-p", PARAMS[0]])
    assert res.exit_code == 2 and "give either --family F or --scenario S" in res.output
    monkeypatch.setitem(sys.modules, "optuna", None)
    res = CliRunner().invoke(main, [*base, "-p", PARAMS[0]])
    assert res.exit_code == 2 and "needs the tune extra: pip install 'sa-rules[tune]'" in res.output
