"""Bad input, table-driven: every malformed file or argument gets one exact line and exit 2."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import main

ROOT = Path(__file__).parents[1]
S = (ROOT / "scenarios" / "s2_intersection.yaml").read_text()
R = (
    ROOT / "tests" / "data" / "two_robot_rules.yaml"
).read_text()  # the rule set as it was for two robots: its lines stay put

# name: (file kind, the file text, the exact error line; FILE stands for the file name)
CASES = {
    "scen_yaml_syntax": (
        "s",
        S.replace("timeout_s: 50", "timeout_s: [50"),
        "error: FILE:8: YAML syntax error: expected ',' or ']', but got ':' (while parsing a flow sequence on line 7)",
    ),
    "scen_wrong_type": (
        "s",
        S.replace("timeout_s: 50", "timeout_s: fifty"),
        "error: FILE:7: timeout_s: input should be a valid number, unable to parse string as a number (got 'fifty')",
    ),
    "scen_missing": (
        "s",
        S.replace("timeout_s: 50\n", ""),
        "error: FILE:2: timeout_s: required field is missing",
    ),
    "scen_unknown_key": (
        "s",
        S.replace("timeout_s: 50", "timeout: 50"),
        "error: FILE:7: timeout: unknown key 'timeout' (did you mean 'timeout_s'?)",
    ),
    "timeout_nan": (
        "s",
        S.replace("timeout_s: 50", "timeout_s: .nan"),
        "error: FILE:7: timeout_s: must be a finite number (got nan)",
    ),
    "timeout_inf": (
        "s",
        S.replace("timeout_s: 50", "timeout_s: .inf"),
        "error: FILE:7: timeout_s: must be a finite number (got inf)",
    ),
    "timeout_zero": (
        "s",
        S.replace("timeout_s: 50", "timeout_s: 0"),
        "error: FILE:7: timeout_s: input should be greater than 0 (got 0)",
    ),
    "dmin_neg": (
        "s",
        S.replace("d_min_m: 0.5", "d_min_m: -0.5"),
        "error: FILE:8: d_min_m: input should be greater than 0 (got -0.5)",
    ),
    "horizon_zero": (
        "s",
        S.replace("horizon_s: 1.5", "horizon_s: 0"),
        "error: FILE:9: horizon_s: input should be greater than 0 (got 0)",
    ),
    "vmax_zero": (
        "s",
        S.replace("horizon_s: 1.5", "horizon_s: 1.5\ncontroller: {v_max_mps: 0}"),
        "error: FILE:10: controller.v_max_mps: input should be greater than 0 (got 0)",
    ),
    "zone_size_neg": (
        "s",
        S.replace("length_m: 1.0", "length_m: -1.0"),
        "error: FILE:10: zone.length_m: input should be greater than 0 (got -1.0)",
    ),
    "dt_zero": (
        "s",
        S.replace("horizon_s: 1.5", "horizon_s: 1.5\ndt_s: 0"),
        "error: FILE:10: dt_s: input should be greater than 0 (got 0)",
    ),
    "goal_out": (
        "s",
        S.replace("goal: [3.6, 2.0]", "goal: [4.6, 2.0]"),
        "error: FILE:15: robots[0].goal: must lie inside the workspace [0, 4] × [0, 4] (got [4.6, 2.0])",
    ),
    "start_out": (
        "s",
        S.replace(
            "start: {x_m: 0.4, y_m: 2.0, heading_deg: 0}",
            "start: {x_m: -1, y_m: 2.0, heading_deg: 0}",
        ),
        "error: FILE:14: robots[0].start: must lie inside the workspace [0, 4] × [0, 4] (got [-1.0, 2.0])",
    ),
    "zone_out": (
        "s",
        S.replace("zone: {center: [2.0, 2.0]", "zone: {center: [3.8, 2.0]"),
        "error: FILE:10: zone: the zone must lie inside the workspace [0, 4] × [0, 4]",
    ),
    "wait_out": (
        "s",
        S.replace("waiting_point: [0.9, 2.0]", "waiting_point: [9, 2.0]"),
        "error: FILE:17: robots[0].waiting_point: must lie inside the workspace [0, 4] × [0, 4] (got [9.0, 2.0])",
    ),
    "start_in_obstacle": (
        "s",
        S.replace(
            "obstacles: []", "obstacles: [{center: [0.5, 2.0], length_m: 0.3, width_m: 0.3}]"
        ),
        "error: FILE:14: robots[0].start: lies inside obstacles[0] inflated by the footprint (got [0.4, 2.0])",
    ),
    "start_overlap": (
        "s",
        S.replace(
            "start: {x_m: 2.0, y_m: 0.4, heading_deg: 90}",
            "start: {x_m: 0.5, y_m: 2.0, heading_deg: 90}",
        ),
        "error: FILE:19: robots[1].start: overlaps robot 'r1' (centres 0.10 m apart)",
    ),
    "empty_waypoints": (
        "s",
        S.replace("waypoints: [[3.6, 2.0]]", "waypoints: []"),
        "error: FILE:16: robots[0].waypoints: give at least one waypoint, or route: plan",
    ),
    "dup_robot": (
        "s",
        S.replace("id: r2", "id: r1"),
        "error: FILE:18: robots[1].id: duplicate robot id 'r1' (first used by robots[0])",
    ),
    "unknown_arm": (
        "s",
        S.replace(
            "    waiting_point: [0.9, 2.0]", "    waiting_point: [0.9, 2.0]\n    arm: sensng"
        ),
        "error: FILE:18: robots[0].arm: must be one of 'safe_locomotion', 'loaded_transport', 'waiting' or 'sensing' (got 'sensng') (did you mean 'sensing'?)",
    ),
    "rules_dup_id": (
        "r",
        R.replace("id: proceed", "id: hold-while-sensing"),
        "error: FILE:30: rules[4].id: duplicate rule id 'hold-while-sensing' (first used by rules[0])",
    ),
    "rules_unknown_action": (
        "r",
        R.replace("action: recover", "action: recovr"),
        "error: FILE:20: rules[1].action: must be one of 'proceed', 'yield', 'wait', 'recover' or 'back_off' (got 'recovr') (did you mean 'recover'?)",
    ),
    "rules_cond_syntax": (
        "r",
        R.replace("when: not self.at_goal", "when: not (self.at_goal"),
        "error: FILE:32: rules[4].when: rule 'proceed': expected ')', found 'end of condition' (column 18)",
    ),
    "rules_cond_field": (
        "r",
        R.replace("when: not self.at_goal", "when: not self.at_gaol"),
        "error: FILE:32: rules[4].when: rule 'proceed': unknown field 'self.at_gaol' (did you mean 'self.at_goal'?) (column 5)",
    ),
    "rules_wrong_type": (
        "r",
        R.replace("tie_margin: 0.25", "tie_margin: lots"),
        "error: FILE:11: priority.tie_margin: input should be a valid number, unable to parse string as a number (got 'lots')",
    ),
    "rules_neg_margin": (
        "r",
        R.replace("tie_margin: 0.25", "tie_margin: -1"),
        "error: FILE:11: priority.tie_margin: input should be greater than or equal to 0 (got -1)",
    ),
    "rules_missing": (
        "r",
        R.replace("    action: recover\n", "\n"),
        "error: FILE:17: rules[1].action: required field is missing",
    ),
    # identifiers: bounded length and a character set; an over-long value is shown abridged
    "scen_name_pasted": (
        "s",
        S.replace("name: s2_intersection", "name: " + "a" * 75_000),
        "error: FILE:2: name: string should have at most 64 characters (got 'aaaaaaaaaaaaaaaaaaaa…', 75000 characters)",
    ),
    "scen_name_charset": (
        "s",
        S.replace("name: s2_intersection", "name: S2 intersection"),
        "error: FILE:2: name: string should match pattern '^[a-z0-9_]+$' (got 'S2 intersection')",
    ),
    "scen_title_long": (
        "s",
        S.replace("title: S2 intersection", "title: " + "T" * 121),
        "error: FILE:3: title: string should have at most 120 characters (got 'TTTTTTTTTTTTTTTTTTTT…', 121 characters)",
    ),
    "scen_title_two_lines": (
        "s",
        S.replace("title: S2 intersection", 'title: "S2\\nintersection"'),
        "error: FILE:3: title: string should match pattern '^[^\\x00-\\x1f\\x7f]*$' (got 'S2\\nintersection')",
    ),
    "scen_description_long": (
        "s",
        re.sub(r"description: >\n(  .*\n)+", "description: " + "d" * 2001 + "\n", S),
        "error: FILE:4: description: string should have at most 2000 characters (got 'dddddddddddddddddddd…', 2001 characters)",
    ),
    "robot_id_long": (
        "s",
        S.replace("id: r1", "id: r" + "1" * 64),
        "error: FILE:13: robots[0].id: string should have at most 64 characters (got 'r1111111111111111111…', 65 characters)",
    ),
    "robot_id_markup": (
        "s",
        S.replace("id: r1", "id: '[red]r1'"),
        "error: FILE:13: robots[0].id: string should match pattern '^[A-Za-z0-9_-]+$' (got '[red]r1')",
    ),
    "rules_name_markup": (
        "r",
        R.replace("name: situation_aware", "name: '[/bold]'"),
        "error: FILE:2: name: string should match pattern '^[A-Za-z0-9][A-Za-z0-9_.-]*$' (got '[/bold]')",
    ),
    "rules_name_long": (
        "r",
        R.replace("name: situation_aware", "name: " + "n" * 65),
        "error: FILE:2: name: string should have at most 64 characters (got 'nnnnnnnnnnnnnnnnnnnn…', 65 characters)",
    ),
    "rule_id_long": (
        "r",
        R.replace("id: proceed", "id: proceed-" + "x" * 60),
        "error: FILE:30: rules[4].id: string should have at most 64 characters (got 'proceed-xxxxxxxxxxxx…', 68 characters)",
    ),
    "rule_description_long": (
        "r",
        R.replace(
            "description: Nothing stands in the way, so follow the active waypoint sequence.",
            "description: " + "D" * 2001,
        ),
        "error: FILE:31: rules[4].description: string should have at most 2000 characters (got 'DDDDDDDDDDDDDDDDDDDD…', 2001 characters)",
    ),
    # division by a divisor that is always 0 makes ±inf (or 0 for 0 / 0): refused at load
    "rules_divide_by_zero": (
        "r",
        R.replace("when: not self.at_goal", "when: self.x_m / 0 > 1"),
        "error: FILE:32: rules[4].when: rule 'proceed': 'self.x_m / 0' divides by zero (column 12)",
    ),
    "rules_zero_over_zero": (
        "r",
        R.replace("when: not self.at_goal", "when: 0 / 0 > 1"),
        "error: FILE:32: rules[4].when: rule 'proceed': '0 / 0' divides by zero (column 5)",
    ),
    "rules_divide_by_zero_expression": (
        "r",
        R.replace("when: not self.at_goal", "when: self.x_m / (0.5 - 1 / 2) > 1"),
        "error: FILE:32: rules[4].when: rule 'proceed': 'self.x_m / (0.5 - 1 / 2)' divides by zero: '(0.5 - 1 / 2)' is always 0 here (column 12)",
    ),
    "rules_divide_by_guarded_zero": (
        "r",
        R.replace("when: not self.at_goal", "when: self.v_mps == 0 and self.x_m / self.v_mps > 1"),
        "error: FILE:32: rules[4].when: rule 'proceed': 'self.x_m / self.v_mps' divides by zero: 'self.v_mps' is always 0 here (column 32)",
    ),
    "rules_release_divides_by_zero": (
        "r",
        R.replace(
            "hold_until: not other.zone.inside",
            "hold_until: other.x_m * 0 / 0 > 0 and not other.zone.inside",
        ),
        "error: FILE:25: rules[2].hold_until: rule 'wait-for-priority-robot': 'other.x_m * 0 / 0' divides by zero (column 17)",
    ),
    "rules_constant_overflow": (
        "r",
        R.replace("when: not self.at_goal", "when: self.x_m > " + " * ".join(["1e9"] * 35)),
        "error: FILE:32: rules[4].when: rule 'proceed': '"
        + " * ".join(["1e9"] * 35)
        + "' is inf (numbers must stay within ±1e+09) (column 12)",
    ),
}


def run(*args: str, cwd: Path):
    import os

    old = os.getcwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(main, list(args))
    finally:
        os.chdir(old)


@pytest.mark.parametrize("name", list(CASES))
def test_bad_file_is_one_exact_line(tmp_path, name):
    """Each malformed scenario or rule file: exit 2, one line naming file, line, field and fix."""
    kind, text, message = CASES[name]
    (tmp_path / "bad.yaml").write_text(text)
    args = (
        ("run", "bad.yaml", "--rules", "independent")
        if kind == "s"
        else ("run", "s2", "--rules", "bad.yaml")
    )
    res = run(*args, cwd=tmp_path)
    assert res.exit_code == 2
    assert res.output == message.replace("FILE", "bad.yaml") + "\n"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "error: bad.yaml: file is empty, expected a YAML mapping"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "error: bad.yaml: is not UTF-8 text (binary file?)"),
        (
            b"just a string\n",
            "error: bad.yaml:1: expected a YAML mapping at the top level (got str)",
        ),
    ],
)
def test_unusable_files(tmp_path, content, message):
    """Empty, binary and non-mapping files are one line each."""
    (tmp_path / "bad.yaml").write_bytes(content)
    res = run("run", "bad.yaml", "--rules", "independent", cwd=tmp_path)
    assert (res.exit_code, res.output) == (2, message + "\n")


def test_missing_file_and_directory(tmp_path):
    """A missing file and a directory given as a file are one line each."""
    (tmp_path / "d.yaml").mkdir()
    res = run("run", "nope.yaml", "--rules", "independent", cwd=tmp_path)
    assert (res.exit_code, res.output) == (2, "error: nope.yaml: file not found\n")
    res = run("run", "s1", "--rules", "d.yaml", cwd=tmp_path)
    assert (res.exit_code, res.output) == (
        2,
        "error: d.yaml: is a directory, expected a YAML file\n",
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ("run", "s4", "--rules", "independent"),
            "unknown scenario 's4'; shipped: s1_loaded_priority, s2_intersection, s3_blocked_path",
        ),
        (
            ("run", "s2_intersecton", "--rules", "independent"),
            "unknown scenario 's2_intersecton' (did you mean 's2_intersection'?)",
        ),
        (
            ("run", "s1", "--rules", "fixed_priorty"),
            "unknown rule set 'fixed_priorty' (did you mean 'fixed_priority'?)",
        ),
        (("trials", "-m", "greedy"), "unknown rule set 'greedy'"),
        (("run", "s1", "--rules", "independent", "--seed", "-1"), "Invalid value for '--seed'"),
        (("trials", "--trials", "0"), "Invalid value for '--trials'"),
        (("trials", "--workers", "0"), "Invalid value for '--workers'"),
        (
            ("explain", "s1", "--rules", "independent", "--robot", "r3"),
            "no robot 'r3' in s1_loaded_priority",
        ),
        (
            ("explain", "s1", "--rules", "independent", "--ticks", "x:y"),
            "--ticks: expected START:END",
        ),
    ],
)
def test_bad_arguments(tmp_path, args, message):
    """Unknown names suggest the closest; out-of-range values are refused; exit 2, no traceback."""
    res = run(*args, cwd=tmp_path)
    assert res.exit_code == 2
    assert message in res.output and "Traceback" not in res.output
