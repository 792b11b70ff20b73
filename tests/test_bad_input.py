"""Bad input, table-driven: every malformed file or argument gets one exact line and exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import main

ROOT = Path(__file__).parents[1]
S = (ROOT / "scenarios" / "s2_intersection.yaml").read_text()
R = (ROOT / "rules" / "situation_aware.yaml").read_text()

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
        "error: FILE:16: robots[0].waypoints: list should have at least 1 item after validation, not 0",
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
        "error: FILE:20: rules[1].action: must be one of 'proceed', 'yield', 'wait' or 'recover' (got 'recovr') (did you mean 'recover'?)",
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
