"""`sa-rules check`: one located line per problem, in line order, and the exit codes."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import main

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "rules").glob("*.yaml")) + sorted((ROOT / "scenarios").glob("*.yaml"))
SA = (
    ROOT / "tests" / "data" / "two_robot_rules.yaml"
)  # the rule set as it was for two robots: its lines stay put
S1 = ROOT / "scenarios" / "s1_loaded_priority.yaml"
S3 = ROOT / "scenarios" / "s3_blocked_path.yaml"


@pytest.fixture
def here(tmp_path, monkeypatch):
    """Run in tmp_path, so that the reported file names are short and exact."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def check(*files: str | Path):
    return CliRunner().invoke(main, ["check", *map(str, files)])


def bad(src: Path, *edits: tuple[str, str], name: str = "bad.yaml") -> str:
    """Write a copy of a shipped file with each (old, new) edit applied once; return its name.

    ``old`` is plain text, or a regular expression when it starts with ``re:``.
    """
    text = src.read_text()
    for old, new in edits:
        if old.startswith("re:"):
            text, n = re.subn(old[3:], new, text, flags=re.MULTILINE)
            assert n == 1, old
        else:
            assert text.count(old) == 1, old
            text = text.replace(old, new)
    Path(name).write_text(text)
    return name


def ln(needle: str, name: str = "bad.yaml", occurrence: int = 1) -> int:
    """The line number of the ``occurrence``-th line of ``name`` that contains ``needle``."""
    hits = [i for i, line in enumerate(Path(name).read_text().splitlines(), 1) if needle in line]
    assert len(hits) == 1 if occurrence == 1 else len(hits) >= occurrence, (needle, hits)
    return hits[occurrence - 1]


def problems(src: Path, *edits: tuple[str, str]) -> tuple[list[str], int]:
    res = check(bad(src, *edits))
    return res.stdout.splitlines(), res.exit_code


def test_shipped_files_are_clean():
    """Every shipped rule set and scenario checks clean: no output, exit code 0."""
    res = check(*SHIPPED)
    assert res.exit_code == 0, res.output
    assert res.stdout == ""
    assert res.stderr == f"{len(SHIPPED)} files checked: 0 problems\n"


# --- rule sets: structure -----------------------------------------------------------------
# Each test edits one thing in a shipped file and expects exactly one line (line numbers are
# looked up in the edited file, so that rewording a shipped file does not break the tests).


def test_unknown_key_suggests_the_known_one(here):
    """A misspelt key is reported at its line with the closest known key."""
    out = problems(SA, ("tie_margin:", "tie_margn:"))
    assert out == (
        [
            f"bad.yaml:{ln('tie_margn:')}: priority.tie_margn: unknown key 'tie_margn' "
            "(did you mean 'tie_margin'?)"
        ],
        1,
    )


def test_wrong_type_names_the_value(here):
    """A string where a number belongs is reported with the value."""
    out = problems(SA, ("re:tie_margin: [0-9.]+$", "tie_margin: lots"))
    assert out == (
        [
            f"bad.yaml:{ln('tie_margin: lots')}: priority.tie_margin: input should be a valid "
            "number, unable to parse string as a number (got 'lots')"
        ],
        1,
    )


def test_missing_field_is_reported_at_its_parent(here):
    """A rule without its description is reported at the rule's line."""
    out = problems(SA, ("re:(- id: hold-while-sensing\n)    description: .*\n", "\\1"))
    assert out == (
        [
            f"bad.yaml:{ln('- id: hold-while-sensing')}: rules[0].description: required field is missing"
        ],
        1,
    )


def test_unknown_field_in_a_condition_suggests_the_known_one(here):
    """A misspelt fact in a condition is reported with its column and a suggestion."""
    out = problems(SA, ("when: self.arm == 'sensing'", "when: self.armm == 'sensing'"))
    assert out == (
        [
            f"bad.yaml:{ln('self.armm')}: rules[0].when: rule 'hold-while-sensing': unknown "
            "field 'self.armm' (did you mean 'self.arm'?) (column 1)"
        ],
        1,
    )


def test_unknown_action_lists_the_actions(here):
    """A misspelt action lists the four actions and suggests the closest."""
    out = problems(SA, ("action: recover", "action: recovr"))
    assert out == (
        [
            f"bad.yaml:{ln('action: recovr')}: rules[1].action: must be one of 'proceed', "
            "'yield', 'wait', 'recover' or 'back_off' (got 'recovr') (did you mean 'recover'?)"
        ],
        1,
    )


def test_duplicate_rule_id_names_the_first_use(here):
    """A second rule with an existing id is reported at its id."""
    out = problems(SA, ("id: yield-predicted-collision", "id: proceed"))
    line = ln("- id: proceed", occurrence=2)
    assert out == (
        [f"bad.yaml:{line}: rules[4].id: duplicate rule id 'proceed' (first used by rules[3])"],
        1,
    )


# --- rule sets: lint ----------------------------------------------------------------------

YIELD_WHEN = "when: projection.robot_conflict and not self.has_priority"


def test_rule_after_when_true_can_never_fire(here):
    """An earlier `when: true` is constant and makes every later rule unreachable."""
    out = problems(SA, (YIELD_WHEN, "when: true"))
    assert out == (
        [
            f"bad.yaml:{ln('when: true')}: rules[3].when: rule 'yield-predicted-collision': "
            "condition is always true (it reads no field)",
            f"bad.yaml:{ln('when: not self.at_goal')}: rules[4].when: rule 'proceed' can never "
            "fire: rules[3] ('yield-predicted-collision') comes first and holds whenever it does",
        ],
        1,
    )


def test_rule_whose_clauses_include_an_earlier_rule_can_never_fire(here):
    """A later rule whose `and` clauses contain all of an earlier rule's is unreachable."""
    stricter = (
        "when: not self.has_priority and self.zone.approaching and projection.robot_conflict"
        " and (other.zone.inside or other.zone.approaching)"
    )
    out = problems(SA, (YIELD_WHEN, stricter))
    assert out == (
        [
            f"bad.yaml:{ln(stricter)}: rules[3].when: rule 'yield-predicted-collision' can never "
            "fire: rules[2] ('wait-for-priority-robot') comes first and holds whenever it does"
        ],
        1,
    )


def test_constant_condition_is_reported(here):
    """A condition that reads no field is reported as always false."""
    out = problems(SA, (YIELD_WHEN, "when: 1 > 2"))
    assert out == (
        [
            f"bad.yaml:{ln('when: 1 > 2')}: rules[3].when: rule 'yield-predicted-collision': "
            "condition is always false (it reads no field)"
        ],
        1,
    )


def test_constant_release_condition_is_reported(here):
    """A constant hold_until is reported at its own line."""
    out = problems(SA, ("re:hold_until: .*$", "hold_until: true"))
    assert out == (
        [
            f"bad.yaml:{ln('hold_until: true')}: rules[2].hold_until: rule "
            "'wait-for-priority-robot': condition is always true"
        ],
        1,
    )


# --- scenarios ----------------------------------------------------------------------------


def test_goal_outside_the_workspace(here):
    """A goal beyond the workspace bounds is reported at the goal."""
    out = problems(S1, ("goal: [3.3, 2.3]", "goal: [4.3, 2.3]"))
    assert out == (
        [
            f"bad.yaml:{ln('goal: [4.3, 2.3]')}: robots[0].goal: must lie inside the workspace "
            "[0, 4] × [0, 4] (got [4.3, 2.3])"
        ],
        1,
    )


def test_start_inside_an_obstacle(here):
    """A start inside an inflated obstacle is reported at the start."""
    start = "start: {x_m: 0.4, y_m: 0.8, heading_deg: 0}"
    out = problems(S3, (start, "start: {x_m: 2.0, y_m: 0.8, heading_deg: 0}"))
    assert out == (
        [
            f"bad.yaml:{ln('x_m: 2.0, y_m: 0.8')}: robots[1].start: lies inside obstacles[0] "
            "inflated by the footprint (got [2.0, 0.8])"
        ],
        1,
    )


def test_zone_outside_the_workspace(here):
    """A zone that sticks out of the workspace is reported at the zone."""
    out = problems(S1, ("zone: {center: [2.0, 2.0]", "zone: {center: [2.0, 3.8]"))
    assert out == (
        [f"bad.yaml:{ln('zone:')}: zone: the zone must lie inside the workspace [0, 4] × [0, 4]"],
        1,
    )


def test_waiting_point_inside_the_zone(here):
    """A waiting point inside the shared zone is reported at the waiting point."""
    out = problems(S1, ("waiting_point: [0.4, 2.3]", "waiting_point: [1.0, 2.3]"))
    assert out == (
        [
            f"bad.yaml:{ln('waiting_point: [1.0, 2.3]')}: robots[0].waiting_point: must lie "
            "outside the shared zone (got [1.0, 2.3])"
        ],
        1,
    )


# --- several problems, unreadable files, other failures -----------------------------------


def test_every_problem_of_a_rule_set_is_reported_in_line_order(here):
    """Structure, condition and duplicate-id problems of one file all come out, by line."""
    res = check(
        bad(
            SA,
            ("id: yield-predicted-collision", "id: proceed"),
            ("action: recover", "action: recovr"),
            ("when: self.arm == 'sensing'", "when: self.armm == 'sensing'"),
            ("tie_margin:", "tie_margn:"),
        )
    )
    assert res.exit_code == 1
    assert [line.split(": ", 2)[:2] for line in res.stdout.splitlines()] == [
        [f"bad.yaml:{ln('tie_margn:')}", "priority.tie_margn"],
        [f"bad.yaml:{ln('self.armm')}", "rules[0].when"],
        [f"bad.yaml:{ln('action: recovr')}", "rules[1].action"],
        [f"bad.yaml:{ln('- id: proceed', occurrence=2)}", "rules[4].id"],
    ]
    assert res.stderr == "1 file checked: 4 problems\n"


def test_every_geometry_problem_of_a_scenario_is_reported_in_line_order(here):
    """A scenario with two layout problems reports both, by line."""
    res = check(
        bad(
            S1,
            ("waiting_point: [3.6, 1.7]", "waiting_point: [3.0, 1.7]"),
            ("goal: [3.3, 2.3]", "goal: [4.3, 2.3]"),
        )
    )
    assert res.exit_code == 1
    assert res.stdout.splitlines() == [
        f"bad.yaml:{ln('goal: [4.3, 2.3]')}: robots[0].goal: must lie inside the workspace "
        "[0, 4] × [0, 4] (got [4.3, 2.3])",
        f"bad.yaml:{ln('waiting_point: [3.0, 1.7]')}: robots[1].waiting_point: must lie outside "
        "the shared zone (got [3.0, 1.7])",
    ]


def test_problems_of_several_files_are_all_reported(here):
    """Each file's problems are reported, and the summary counts files and problems."""
    a = bad(SA, ("action: recover", "action: recovr"), name="a.yaml")
    b = bad(S1, ("goal: [3.3, 2.3]", "goal: [4.3, 2.3]"), name="b.yaml")
    res = check(a, SA, b)
    assert res.exit_code == 1
    assert [line.split(":", 2)[:2] for line in res.stdout.splitlines()] == [
        ["a.yaml", str(ln("action: recovr", "a.yaml"))],
        ["b.yaml", str(ln("goal: [4.3, 2.3]", "b.yaml"))],
    ]
    assert res.stderr == "3 files checked: 2 problems\n"


def test_missing_file_is_exit_code_2(here):
    """A file that does not exist cannot be read: one line on stderr, exit code 2."""
    res = check("nothere.yaml")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        "nothere.yaml: file not found",
        "1 file checked: 0 problems, 1 unreadable",
    ]


def test_directory_is_exit_code_2(here):
    """A directory is not a YAML file: exit code 2."""
    Path("sub").mkdir()
    res = check("sub")
    assert res.exit_code == 2
    assert res.stderr.splitlines()[0] == "sub: is a directory, expected a YAML file"


def test_unreadable_file_wins_over_problems(here):
    """With an unreadable file among files with problems the exit code is 2."""
    res = check(bad(SA, ("action: recover", "action: recovr")), "nothere.yaml")
    assert res.exit_code == 2
    assert len(res.stdout.splitlines()) == 1
    assert res.stderr.splitlines()[-1] == "2 files checked: 1 problem, 1 unreadable"


def test_yaml_syntax_error_is_a_problem_with_its_line(here):
    """A YAML syntax error is reported at its line, exit code 1."""
    out = problems(SA, ("re:(tie_margin: [0-9.]+)$", "\\1: 3"))
    assert out == (
        [f"bad.yaml:{ln('tie_margin:')}: YAML syntax error: mapping values are not allowed here"],
        1,
    )


def test_file_of_neither_kind_is_reported(here):
    """A mapping with neither 'rules', 'robots' nor 'family' is reported at line 1."""
    Path("other.yaml").write_text("name: x\nfoo: 1\n")
    res = check("other.yaml")
    assert res.exit_code == 1
    assert res.stdout.splitlines() == [
        "other.yaml:1: neither a rule set (no 'rules' key), a rule test ('rules' naming a file), "
        "a scenario (no 'robots' key), a scenario family (no 'family' key) nor a faults file "
        "(no 'faults' key)"
    ]


def test_a_faults_file_is_checked(here):
    """A shift's --faults file: its fields, each problem on its line."""
    Path("f.yaml").write_text("faults:\n  latency_s: -1\n  bogus: 2\n")
    res = check("f.yaml")
    assert res.exit_code == 1
    assert res.stdout.splitlines() == [
        "f.yaml:2: faults.latency_s: input should be greater than or equal to 0 (got -1)",
        "f.yaml:3: faults.bogus: unknown key 'bogus'; expected one of: name, breakdowns, "
        "latency_s, dropout, pose_noise_m, heading_noise_rad, margin_per_s, noise_margin",
    ]
    assert check(str(ROOT / "scenarios" / "examples" / "lab_breakdown.yaml")).exit_code == 0


def test_no_traceback_on_any_problem(here):
    """Problems never produce a traceback."""
    res = check(bad(SA, ("re:tie_margin: ([0-9.]+)$", "tie_margin: [\\1")), "nothere.yaml")
    assert res.exit_code == 2
    assert "Traceback" not in res.output


# --- divisors that can be 0 -----------------------------------------------------------------


def _can_be_zero(divisor: str, quotient: str, column: int, reads: str = "") -> str:
    reads = f" (it reads {reads})" if reads else ""
    guard = reads[len(" (it reads ") : -1] if reads else divisor
    return (
        f"rule 'yield-predicted-collision': divisor '{divisor}' can be 0{reads}, which makes "
        f"'{quotient}' infinite; guard it, e.g. '{guard} > 0 and ...' (column {column})"
    )


@pytest.mark.parametrize(
    ("when", "message"),
    [
        (f"1 / self.{f} > 0.5", _can_be_zero(f"self.{f}", f"1 / self.{f}", 5))
        for f in (
            "route.waypoints_left",
            "v_mps",
            "omega_radps",
            "zone.distance_m",
            "route.remaining_m",
            "route.obstacles",
            "x_m",
            "score",
        )
    ]
    + [
        ("1 / other.distance_m > 0.5", _can_be_zero("other.distance_m", "1 / other.distance_m", 5)),
        ("1 / zone.occupants > 0.5", _can_be_zero("zone.occupants", "1 / zone.occupants", 5)),
        (
            "self.route.remaining_m / (self.v_mps - 0.1) < 3",
            _can_be_zero(
                "(self.v_mps - 0.1)",
                "self.route.remaining_m / (self.v_mps - 0.1)",
                26,
                reads="self.v_mps",
            ),
        ),
        (
            "self.v_mps > 0 or 1 / self.v_mps > 2",
            _can_be_zero("self.v_mps", "1 / self.v_mps", 23),
        ),
        # guarded, or a field whose declared range excludes 0: nothing to report
        ("self.v_mps > 0 and self.route.remaining_m / self.v_mps < 3", None),
        ("self.route.waypoints_left >= 1 and 2 / self.route.waypoints_left > 1", None),
        ("zone.occupants == 0 or 1 / zone.occupants < 1", None),
        ("abs(self.omega_radps) > 0.01 and 1 / self.omega_radps > 2", None),
        ("1 / self.index > 0.6", None),
        ("1 / (self.zone.distance_m + 0.1) > 2", None),
        ("1 / (abs(self.x_m) + 1) > 0.5", None),
    ],
)
def test_divisor_that_can_be_zero_is_reported(here, when, message):
    """A divisor that reads a field that can be 0, unguarded, is one problem at its line."""
    out = problems(SA, (YIELD_WHEN, f"when: {when}"))
    expected = [f"bad.yaml:{ln('when: ' + when)}: rules[3].when: {message}"] if message else []
    assert out == (expected, 1 if message else 0)


def test_release_divisor_that_can_be_zero_is_reported(here):
    """A divisor in hold_until is reported at the hold_until line."""
    release = "hold_until: self.route.remaining_m / self.v_mps > 2"
    out = problems(SA, ("re:hold_until: .*$", release))
    assert out == (
        [
            f"bad.yaml:{ln(release)}: rules[2].hold_until: rule 'wait-for-priority-robot': "
            "divisor 'self.v_mps' can be 0, which makes 'self.route.remaining_m / self.v_mps' "
            "infinite; guard it, e.g. 'self.v_mps > 0 and ...' (column 26)"
        ],
        1,
    )


def test_division_by_zero_is_a_problem_of_check_too(here):
    """A divisor that is always 0 fails the load, so `check` reports it as well."""
    out = problems(SA, (YIELD_WHEN, "when: self.x_m / 0 > 1"))
    assert out == (
        [
            f"bad.yaml:{ln('self.x_m / 0')}: rules[3].when: rule 'yield-predicted-collision': "
            "'self.x_m / 0' divides by zero (column 12)"
        ],
        1,
    )
