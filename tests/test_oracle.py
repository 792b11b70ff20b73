"""The solvability oracle: the paper's layouts are solvable; impossible ones are not shown so."""

from __future__ import annotations

import pytest

from sim.catalog import resolve
from sim.oracle import drive, solve
from sim.scenario import load_scenario, parse_scenario

S2 = """\
name: s2_variant
title: S2 variant
timeout_s: 50
d_min_m: 0.5
horizon_s: 1.5
zone: {{center: [2.0, 2.0], length_m: 1.0, width_m: 1.0}}
obstacles: [{obstacles}]
robots:
  - id: r1
    start: {{x_m: 0.4, y_m: 2.0, heading_deg: 0}}
    goal: {g1}
    waypoints: [{g1}]
  - id: r2
    start: {{x_m: 2.0, y_m: 0.4, heading_deg: 90}}
    goal: {g2}
    waypoints: [[2.0, 2.0], {g2}]
"""


@pytest.mark.parametrize("name", ["s1", "s2", "s3"])
def test_the_paper_layouts_are_solvable(name):
    sc = load_scenario(resolve("scenarios", name))
    v = solve(sc)
    assert v.solvable and v.why is None
    assert 0 < v.time_s <= sc.spec.timeout_s
    assert sorted(v.order) == ["r1", "r2"]


def test_s1_needs_the_loaded_robot_first():
    """r1's station is inside the aisle: parked there, it would share the zone with r2."""
    sc = load_scenario(resolve("scenarios", "s1"))
    assert solve(sc).order == ("r2", "r1")
    assert not drive(sc, 1, frozenset({0})).ok
    assert "inside the zone with r1 standing in it" in drive(sc, 1, frozenset({0})).why


def test_s3_drives_the_recovery_path_around_the_pallet():
    sc = load_scenario(resolve("scenarios", "s3"))
    turn = drive(sc, 1, frozenset())
    assert turn.ok and turn.time_s > 3.2 / 0.25  # longer than the straight lane


def test_two_goals_closer_than_d_min_are_not_shown_solvable():
    sc = parse_scenario(S2.format(obstacles="", g1="[3.0, 2.0]", g2="[3.0, 2.4]"))
    v = solve(sc)
    assert not v.solvable and v.time_s is None and v.order is None
    assert "stopped by the filter" in v.why


def test_a_goal_walled_in_by_obstacles_is_not_shown_solvable():
    walls = ", ".join(
        [
            "{center: [3.2, 2.0], length_m: 0.1, width_m: 1.2}",
            "{center: [3.6, 2.55], length_m: 0.8, width_m: 0.1}",
            "{center: [3.6, 1.45], length_m: 0.8, width_m: 0.1}",
        ]
    )
    sc = parse_scenario(S2.format(obstacles=walls, g1="[3.6, 2.0]", g2="[2.0, 3.6]"))
    v = solve(sc)
    assert not v.solvable
    assert v.why.startswith("r1") and "obstacle" in v.why


def test_a_sequential_plan_longer_than_the_timeout_is_not_shown_solvable():
    text = S2.format(obstacles="", g1="[3.6, 2.0]", g2="[2.0, 3.6]").replace(
        "timeout_s: 50", "timeout_s: 20"
    )
    v = solve(parse_scenario(text))
    assert not v.solvable and v.why == "no order ends within the timeout"


def s3_without_recovery():
    text = resolve("scenarios", "s3").read_text()
    lines = [ln for ln in text.splitlines() if "recovery_path" not in ln]
    return parse_scenario("\n".join(lines).replace("name: s3_blocked_path", "name: s3_planned"))


def test_a_blocked_route_without_a_recovery_path_is_driven_round_a_planned_detour():
    """S3 without its drawn path: r2 takes the planned detour, so the layout is solvable."""
    sc = s3_without_recovery()
    turn = drive(sc, 1, frozenset())
    assert turn.ok and turn.time_s > 3.2 / 0.25
    v = solve(sc)
    assert v.solvable and sorted(v.order) == ["r1", "r2"]
