"""Scenario files: the shipped ones load, and bad ones fail with one located line."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sa_rules.errors import SaRulesError
from sim.catalog import PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).parents[1]
BASE = (ROOT / "scenarios" / "s2_intersection.yaml").read_text()


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_shipped_scenarios_load(name):
    """S1, S2 and S3 load and use the paper's timeouts."""
    sc = load_scenario(resolve("scenarios", name))
    assert sc.spec.timeout_s == {"s1": 55, "s2": 50, "s3": 70}[name[:2]]
    assert sc.spec.workspace.rect == (0.0, 0.0, 4.0, 4.0)


def test_paths_end_at_the_goal():
    """The default and recovery paths are completed with the goal."""
    sc = load_scenario(resolve("scenarios", "s3"))
    r2 = sc.spec.robots[1]
    assert r2.default_path[-1] == r2.goal and r2.recovery[-1] == r2.goal


CASES = [
    (
        "timeout_s: 50",
        "timeout: 50",
        "s2.yaml:7: timeout: unknown key 'timeout' (did you mean 'timeout_s'?)",
    ),
    (
        "d_min_m: 0.5",
        "d_min_m: -0.5",
        "s2.yaml:8: d_min_m: input should be greater than 0 (got -0.5)",
    ),
    (
        "horizon_s: 1.5",
        "horizon_s: .nan",
        "s2.yaml:9: horizon_s: must be a finite number (got nan)",
    ),
    (
        "goal: [3.6, 2.0]",
        "goal: [4.6, 2.0]",
        "s2.yaml:15: robots[0].goal: must lie inside the workspace [0, 4] × [0, 4] (got [4.6, 2.0])",
    ),
    (
        "waiting_point: [0.9, 2.0]",
        "waiting_point: [1.9, 2.0]",
        "s2.yaml:17: robots[0].waiting_point: must lie outside the shared zone (got [1.9, 2.0])",
    ),
    (
        "id: r2",
        "id: r1",
        "s2.yaml:18: robots[1].id: duplicate robot id 'r1' (first used by robots[0])",
    ),
    (
        "waypoints: [[3.6, 2.0]]",
        "waypoints: []",
        "s2.yaml:16: robots[0].waypoints: give at least one waypoint, or route: plan",
    ),
    (
        "timeout_s: 50",
        "timeout_s: fifty",
        "s2.yaml:7: timeout_s: input should be a valid number, unable to parse string as a number (got 'fifty')",
    ),
    ("timeout_s: 50\n", "", "s2.yaml:2: timeout_s: required field is missing"),
    (
        "timeout_s: 50",
        "timeout_s: [50",
        "s2.yaml:8: YAML syntax error: expected ',' or ']', but got ':' (while parsing a flow sequence on line 7)",
    ),
    (
        "start: {x_m: 2.0, y_m: 0.4, heading_deg: 90}",
        "start: {x_m: 0.5, y_m: 2.0, heading_deg: 90}",
        "s2.yaml:19: robots[1].start: overlaps robot 'r1' (centres 0.10 m apart)",
    ),
    (
        "    waiting_point: [0.9, 2.0]",
        "    waitingpoint: [0.9, 2.0]",
        "s2.yaml:17: robots[0].waitingpoint: unknown key 'waitingpoint' (did you mean 'waiting_point'?)",
    ),
    (
        "    waiting_point: [0.9, 2.0]",
        "    waiting_point: [0.9, 2.0]\n    arm: sensng",
        "s2.yaml:18: robots[0].arm: must be one of 'safe_locomotion', 'loaded_transport', 'waiting' or "
        "'sensing' (got 'sensng') (did you mean 'sensing'?)",
    ),
    (
        "zone: {center: [2.0, 2.0]",
        "zone: {center: [3.8, 2.0]",
        "s2.yaml:10: zone: the zone must lie inside the workspace [0, 4] × [0, 4]",
    ),
]


@pytest.mark.parametrize(
    ("old", "new", "message"), CASES, ids=[c[2].split(": ")[1] + ":" + c[1][:18] for c in CASES]
)
def test_bad_scenario_is_one_located_line(old, new, message):
    """Each malformed scenario names file, line, field, expectation and what was found."""
    assert old in BASE
    with pytest.raises(SaRulesError, match=f"^{re.escape(message)}$"):
        parse_scenario(BASE.replace(old, new, 1), "s2.yaml")


def test_start_inside_an_obstacle_is_refused():
    """A start inside an inflated obstacle box cannot work."""
    text = BASE.replace(
        "obstacles: []", "obstacles: [{center: [0.5, 2.0], length_m: 0.3, width_m: 0.3}]"
    )
    with pytest.raises(SaRulesError, match=re.escape("robots[0].start: lies inside obstacles[0]")):
        parse_scenario(text, "s2.yaml")


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "file is empty, expected a YAML mapping"),
        (b"\x00\xff\xfe", "is not UTF-8 text (binary file?)"),
        (b"- 1\n- 2\n", "expected a YAML mapping at the top level (got list)"),
    ],
)
def test_unreadable_files(tmp_path, content, message):
    """Empty, binary and non-mapping files are refused with one line naming the file."""
    p = tmp_path / "x.yaml"
    p.write_bytes(content)
    with pytest.raises(SaRulesError, match=re.escape(message)):
        load_scenario(p)


def test_missing_file_and_directory(tmp_path):
    """A missing file and a directory are named as such."""
    with pytest.raises(SaRulesError, match="file not found"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(SaRulesError, match="is a directory"):
        load_scenario(tmp_path)


def test_python_tags_are_refused():
    """YAML is loaded safely: a Python object tag is not constructed."""
    text = BASE.replace("timeout_s: 50", "timeout_s: !!python/object/apply:os.system ['true']")
    with pytest.raises(SaRulesError, match="unsupported YAML tag"):
        parse_scenario(text, "s2.yaml")


def test_alias_bombs_are_refused():
    """Aliases that expand without bound are refused, in bounded time."""
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 9)]
    with pytest.raises(SaRulesError, match="alias bomb"):
        parse_scenario("\n".join(lines), "bomb.yaml")


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("dt_s: 2.0", "s2.yaml:8: dt_s: must not exceed horizon_s = 1.5 (got 2)"),
        ("dt_s: 60", "s2.yaml:8: dt_s: must not exceed horizon_s = 1.5 (got 60)"),
    ],
)
def test_step_must_fit_the_horizon(line, message):
    """The control step cannot be longer than the projection horizon."""
    text = BASE.replace("d_min_m: 0.5", line + "\nd_min_m: 0.5")
    with pytest.raises(SaRulesError, match=f"^{re.escape(message)}$"):
        parse_scenario(text, "s2.yaml")
