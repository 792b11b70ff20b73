"""The files that `trials --out` and `stress --out` write validate against `sa-rules schema
results`, and the schema refuses what they never write."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any, get_args

import jsonschema
import pytest
from click.testing import CliRunner

from cli.main import main
from sa_rules.liveness import MAX_LOGGED
from sim.studies.result_files import Category
from sim.studies.stress import CATEGORIES

EXAMPLES = Path(__file__).parents[1] / "scenarios" / "examples"
ENGINE = ["--engine", "scalar", "--workers", "1"]
FAST = ["--trials", "1", "--seeds", "1", *ENGINE]


def run(*args: str | Path) -> None:
    res = CliRunner().invoke(main, [str(a) for a in args])
    assert res.exit_code == 0, res.output


def lines(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def schema() -> dict[str, Any]:
    res = CliRunner().invoke(main, ["schema", "results"])
    assert res.exit_code == 0
    out = json.loads(res.output)
    jsonschema.Draft202012Validator.check_schema(out)
    return out


def kind(schema: dict[str, Any], name: str) -> dict[str, Any]:
    """The schema of one kind of document or line (one of the root's $defs)."""
    return {"$ref": f"#/$defs/{name}", "$defs": schema["$defs"]}


def valid(obj: Any, schema: dict[str, Any]) -> bool:
    return jsonschema.Draft202012Validator(schema).is_valid(obj)


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> dict[str, Path]:
    """One file of each kind, written by the commands: the campaign .json has an unresolved
    deadlock and safety stops (fixed_priority on S3) and a recovery path (situation_aware on
    S3); its .jsonl has 3 and 4 robots and resolved deadlocks; the stress files have a failing
    layout (its YAML text) and, with --search, draws."""
    d = tmp_path_factory.mktemp("results")
    files = {k: d / k for k in ("c.json", "c.jsonl", "s.json", "s.jsonl")}
    run("trials", "-s", "s3", "-m", "fixed_priority", "-m", "situation_aware",
        *FAST, "--out", files["c.json"])  # fmt: skip
    run("trials", "-s", EXAMPLES / "s2_three_robots.yaml", "-s", EXAMPLES / "multi_0_106.yaml",
        "-m", "situation_aware", *FAST, "--out", files["c.jsonl"])  # fmt: skip
    run("stress", "situation_aware", "fixed_priority", "--family", "multi", "--n", "1",
        *ENGINE, "--out", files["s.json"])  # fmt: skip
    run("stress", "fixed_priority", "--family", "crossing", "--n", "2", "--search", *ENGINE,
        "--out", files["s.jsonl"])  # fmt: skip
    return files


def test_campaign_json_validates(schema, out):
    doc = json.loads(out["c.json"].read_text())
    assert valid(doc, schema)
    assert valid(doc, kind(schema, "CampaignFile"))
    trials = doc["trials"]
    robots = [r for t in trials for r in t["robots"].values()]
    assert any(t["deadlocks_detected"] > t["deadlocks_resolved"] for t in trials)
    assert any(r["path"] == "recovery" for r in robots)
    assert any(r["stop_events"] for r in robots)


def test_campaign_log_lines_validate(schema, out):
    header, *records = lines(out["c.jsonl"])
    assert valid(header, kind(schema, "CampaignLogHeader"))
    for rec in records:
        assert valid(rec, schema)
        assert valid(rec, kind(schema, "TrialRecord"))
    assert {len(r["robots"]) for r in records} == {3, 4}
    assert any(0 < r["deadlocks_detected"] == r["deadlocks_resolved"] for r in records)
    assert valid(header, schema) and not valid(header, kind(schema, "StressLogHeader"))


def test_stress_json_validates(schema, out):
    doc = json.loads(out["s.json"].read_text())
    assert valid(doc, schema)
    assert valid(doc, kind(schema, "StressFile"))
    assert any(r["text"] for r in doc["results"])


def test_stress_log_lines_validate(schema, out):
    header, *layouts = lines(out["s.jsonl"])
    assert valid(header, schema)
    assert valid(header, kind(schema, "StressLogHeader"))
    for layout in layouts:
        assert valid(layout, schema)
        assert valid(layout, kind(schema, "LayoutResult"))
    assert all(layout["draws"] for layout in layouts)


def test_the_schema_follows_the_code(schema):
    """The stress categories and the deadlock list's length are the code's."""
    assert get_args(Category) == ("pass", *CATEGORIES)
    deadlocks = schema["$defs"]["TrialRecord"]["properties"]["deadlocks"]
    assert deadlocks["maxItems"] == MAX_LOGGED


@pytest.fixture(scope="module")
def record(out) -> dict[str, Any]:
    """A real trial record with a safety stop and a deadlock."""
    trials = json.loads(out["c.json"].read_text())["trials"]
    return next(t for t in trials if t["stop_events"] and t["deadlocks"])


def broken(record: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The record spoiled in one way each."""
    cases = {}

    def case(name, change):
        rec = copy.deepcopy(record)
        change(rec)
        cases[name] = rec

    robot = next(rid for rid, r in record["robots"].items() if r["stop_events"])
    case("unknown key", lambda r: r.update(stops_issued=1))
    case("missing key", lambda r: r.pop("stop_events"))
    case("stops as a string", lambda r: r.update(stops=str(r["stops"])))
    case("unknown robot key", lambda r: r["robots"][robot].update(colour="red"))
    case("robot stops as a string", lambda r: r["robots"][robot].update(stops="1"))
    case("stop event without reason", lambda r: r["robots"][robot]["stop_events"][0].pop("reason"))
    case("unknown deadlock kind", lambda r: r["deadlocks"][0].update(kind="livelock"))
    case("unknown action", lambda r: r["robots"][robot]["action_s"].update(fly=1.0))
    case("conflict as a boolean", lambda r: r.update(conflict=True))
    return cases


@pytest.mark.parametrize(
    "name",
    [
        "unknown key",
        "missing key",
        "stops as a string",
        "unknown robot key",
        "robot stops as a string",
        "stop event without reason",
        "unknown deadlock kind",
        "unknown action",
        "conflict as a boolean",
    ],
)
def test_a_spoiled_record_is_refused(schema, out, record, name):
    """As a .jsonl line and inside a campaign .json alike."""
    assert valid(record, schema)
    bad = broken(record)[name]
    assert not valid(bad, schema)
    doc = json.loads(out["c.json"].read_text())
    doc["trials"][0] = bad
    assert not valid(doc, schema)


def test_spoiled_stress_lines_are_refused(schema, out):
    header, layout = lines(out["s.jsonl"])[:2]
    assert not valid({**header, "type": "trial"}, schema)
    assert not valid({**header, "protocol": {**header["protocol"], "extra": 1}}, schema)
    trial = {**layout["results"][0], "category": "crashed"}
    assert not valid({**layout, "results": [trial]}, schema)
    assert not valid({k: v for k, v in layout.items() if k != "oracle"}, schema)
