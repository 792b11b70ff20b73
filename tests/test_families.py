"""Scenario families: seeded, reproducible sampling; derived geometry; bad family files."""

from __future__ import annotations

import math
import time
from collections import Counter
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

from cli.main import main
from sa_rules.geometry import Rect, distance_to_rect, inside
from sim.catalog import shipped
from sim.scenario import parse_scenario
from sim.studies.families import RandomSource, _before_zone, _Rand, load_family

FAMILIES = sorted(shipped("families"))


def test_the_issue_families_ship():
    assert FAMILIES == ["aisle", "blocked", "corridor", "crossing", "doors", "multi", "warehouse"]


@pytest.mark.parametrize("name", FAMILIES)
def test_a_sample_is_a_function_of_family_seed_and_index(name):
    """The same (family, seed, index) gives the same file byte for byte; others differ."""
    path = shipped("families")[name]
    a, b = load_family(path), load_family(path)
    texts = [a.sample(3, k).text for k in range(5)]
    assert texts == [b.sample(3, k).text for k in range(5)]
    assert len(set(texts)) == 5
    assert a.sample(4, 0).text != texts[0]


@pytest.mark.parametrize("name", FAMILIES)
def test_a_sample_file_loads_to_the_scenario_stress_runs(name):
    """The text `generate` writes parses back to exactly the scenario `stress` ran."""
    family = load_family(shipped("families")[name])
    for k in range(8):
        s = family.sample(0, k)
        assert parse_scenario(s.text).spec == s.scenario.spec


def test_multi_makes_three_and_four_robots():
    family = load_family(shipped("families")["multi"])
    counts = {len(family.sample(0, k).scenario.spec.robots) for k in range(20)}
    assert counts == {3, 4}


def test_generate_writes_scenarios_that_check_and_run(tmp_path):
    runner = CliRunner()
    res = runner.invoke(
        main, ["generate", "crossing", "--n", "3", "--seed", "7", "--out", str(tmp_path)]
    )
    assert res.exit_code == 0, res.output
    files = sorted(tmp_path.glob("*.yaml"))
    assert [f.name for f in files] == [f"crossing_7_{k}.yaml" for k in range(3)]
    res = runner.invoke(main, ["check", *map(str, files)])
    assert res.exit_code == 0, res.output
    res = runner.invoke(main, ["run", str(files[0]), "--rules", "situation_aware", "--json"])
    assert res.exit_code == 0 and '"scenario": "crossing_7_0"' in res.output
    again = tmp_path / "again"
    runner.invoke(main, ["generate", "crossing", "--n", "3", "--seed", "7", "--out", str(again)])
    assert [f.read_bytes() for f in files] == [f.read_bytes() for f in sorted(again.glob("*.yaml"))]


def test_invalid_draws_are_rejected_and_counted():
    """A draw that puts a start in an obstacle is drawn again, and the reason is counted."""
    family = load_family(shipped("families")["crossing"])
    reasons = sum((family.sample(0, k).rejected for k in range(60)), start=Counter())
    assert reasons and all("robots[" in r for r in reasons)


@given(st.floats(0, 1, exclude_max=True), st.floats(-5, 5), st.floats(0.01, 3))
def test_normal_is_clipped(u, mu, sigma):
    x = _Rand.normal(u, mu, sigma)
    assert mu - 3 * sigma - 1e-9 <= x <= mu + 3 * sigma + 1e-9
    y = _Rand.normal(u, mu, sigma, mu - sigma, mu + 2 * sigma)
    assert mu - sigma - 1e-9 <= y <= mu + 2 * sigma + 1e-9


@given(st.floats(0, 1, exclude_max=True), st.integers(-5, 5), st.integers(0, 5))
def test_randint_and_choice_cover_their_range(u, a, span):
    assert a <= _Rand.randint(u, a, a + span) <= a + span
    assert _Rand.choice(u, list(range(span + 1))) in range(span + 1)


@given(st.floats(0.3, 1.5), st.floats(0, 360), st.floats(0.05, 0.4))
def test_before_zone_is_a_distance_before_the_entry(r, deg, d):
    zone = Rect.centered(2.0, 2.0, 1.0, 1.0)
    a = math.radians(deg)
    p = [2.0 + (0.8 + r) * math.cos(a), 2.0 + (0.8 + r) * math.sin(a)]
    w = _before_zone(zone, p, [2.0, 2.0], d)
    assert not inside(*w, zone)
    assert distance_to_rect(*w, zone) <= d + 1e-6
    # on the segment, d before the entry point
    assert math.isclose(
        math.dist(w, p) + d + math.dist([2.0, 2.0], w) - d, math.dist(p, [2.0, 2.0]), abs_tol=1e-6
    )


FAMILY = """\
family: bad
title: A family with one mistake
let:
  a: uniform(0.5, 1.0)
{let}
scenario:
  timeout_s: 50
  d_min_m: 0.5
  horizon_s: 1.5
  zone: {{center: [2.0, 2.0], length_m: 1.0, width_m: 1.0}}
{obstacles}
robots:
  count: 2
  each:
    start: {{x_m: "0.4 + 3.2 * i", y_m: 2.0, heading_deg: "180 * i"}}
    goal: ["3.6 - 3.2 * i", 2.0]
    waypoints: [["3.6 - 3.2 * i", 2.0]]
{robot}
"""

BAD = [
    ("  b: uniform(3, 1)", "", "", "bad.yaml:5: let.b: uniform(a, b) needs a < b (got 3, 1)"),
    (
        "  b: unifrm(0, 1)",
        "",
        "",
        "bad.yaml:5: let.b: unknown function 'unifrm' (did you mean 'uniform'?)",
    ),
    ("  b: aa + 1", "", "", "bad.yaml:5: let.b: unknown name 'aa' (did you mean 'a'?) in 'aa + 1'"),
    ("  b: __import__('os')", "", "", "bad.yaml:5: let.b: unknown function '__import__'"),
    (
        "  b: a.real",
        "",
        "",
        "bad.yaml:5: let.b: 'Attribute' is not allowed in a family expression ('a.real')",
    ),
    (
        '  b: "(lambda: 1)()"',
        "",
        "",
        "bad.yaml:5: let.b: only plain calls such as uniform(0, 1) are allowed",
    ),
    ("  b: a / (a - a)", "", "", "bad.yaml:5: let.b: division by zero in 'a / (a - a)'"),
    (
        "",
        "",
        "    id: uniform(1, 2)",
        "bad.yaml:18: robots.each.id: expects plain text, not an expression (got 'uniform(1, 2)')",
    ),
    (
        "",
        "",
        "    urgency: uniform(1, 2)",
        "bad.yaml:18: robots.each.urgency: in a sample: input should be less than or equal to 1",
    ),
    (
        "",
        "",
        "    load: choice([])",
        "bad.yaml:18: robots.each.load: choice([...]) needs a non-empty list (got [])",
    ),
    (
        "",
        "  obstacles: [{center: [uniform(1, 2), 2.0], length_m: 1, width_m: 1}]",
        "",
        "bad.yaml:11: scenario.obstacles[0].center[0]: cannot parse expression 'uniform(1' ('(' was never closed); in a flow collection",
    ),
    ('''  b: "'x' * 2"''', "", "", "bad.yaml:5: let.b: arithmetic needs numbers (got 'x' and 2)"),
]


@pytest.mark.parametrize(
    ("let", "obstacles", "robot", "message"), BAD, ids=[b[3].split(": ", 2)[-1][:40] for b in BAD]
)
def test_a_bad_family_is_one_located_line_and_exit_2(tmp_path, let, obstacles, robot, message):
    path = tmp_path / "bad.yaml"
    path.write_text(FAMILY.format(let=let, obstacles=obstacles, robot=robot))
    res = CliRunner().invoke(
        main, ["generate", str(path), "--n", "2", "--out", str(tmp_path / "out")]
    )
    assert res.exit_code == 2
    line = res.output.strip().splitlines()[-1]
    assert line.startswith("error: ") and message in line.replace(str(tmp_path) + "/", ""), line
    assert "Traceback" not in res.output
    res = CliRunner().invoke(main, ["check", str(path)])
    assert res.exit_code == 1 and message in res.output.replace(str(tmp_path) + "/", "")


def test_a_family_that_cannot_make_valid_layouts_says_so_in_bounded_time(tmp_path):
    """Starts always inside an obstacle: every draw is invalid; it gives up with the reason."""
    path = tmp_path / "bad.yaml"
    path.write_text(
        FAMILY.format(
            let="",
            robot="",
            obstacles="  obstacles: [{center: ['uniform(0.3, 0.5)', 2.0], length_m: 0.5, width_m: 0.5}]",
        )
    )
    t0 = time.perf_counter()
    res = CliRunner().invoke(main, ["generate", str(path), "--out", str(tmp_path / "out")])
    assert time.perf_counter() - t0 < 10
    assert res.exit_code == 2
    assert (
        "more than 90% of draws are invalid (max_invalid_share): no valid layout in 88 draws"
        in res.output
    )
    assert (
        "commonest reason: robots[0].start: lies inside obstacles[0] inflated by the footprint"
        in res.output
    )


def test_a_file_that_is_not_a_family(tmp_path):
    res = CliRunner().invoke(main, ["generate", "s1_loaded_priority.yaml", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "file not found" in res.output
    res = CliRunner().invoke(
        main, ["generate", str(Path("scenarios/s1_loaded_priority.yaml")), "--out", str(tmp_path)]
    )
    assert res.exit_code == 2 and "is not a scenario family (no 'family' key)" in res.output


def test_random_source_is_numpy_seeded():
    a, b = RandomSource(1, 2, 0), RandomSource(1, 2, 0)
    assert [a.u("x") for _ in range(3)] == [b.u("x") for _ in range(3)]


def test_require_rejects_draws_and_counts_the_reason(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        FAMILY.format(let="  b: uniform(0, 1)\nrequire: ['b > 0.5']", obstacles="", robot="")
    )
    family = load_family(path)
    samples = [family.sample(0, k) for k in range(30)]
    reasons = sum((s.rejected for s in samples), start=Counter())
    assert set(reasons) == {"require[0]: b > 0.5"} and sum(reasons.values()) > 10
    assert all(s.draws["let.b#0"] > 0.5 for s in samples)
