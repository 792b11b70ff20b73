"""The solvability oracle: the paper's layouts are solvable; impossible ones are not shown so."""

from __future__ import annotations

import math

import pytest

from sim.catalog import resolve
from sim.scenario import load_scenario, parse_scenario
from sim.studies.oracle import Turn, drive, solve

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


STILL = "perturbation: {position_m: 0.0, heading_rad: 0.0}\n"  # what solve() drives


def s2_exact(replace: tuple[str, str] = ("", ""), **goals: str):
    """The S2 variant from its exact starts (r1 west to east, r2 south to north)."""
    goals = {"obstacles": "", "g1": "[3.6, 2.0]", "g2": "[2.0, 3.6]", **goals}
    return parse_scenario(STILL + S2.format(**goals).replace(*replace))


def test_the_oracle_time_is_the_sum_of_its_orders_turns():
    """The verdict's time is its first robot's turn plus its second's, after the first."""
    sc = s2_exact()
    v = solve(sc)
    first, second = (["r1", "r2"].index(r) for r in v.order)
    turns = drive(sc, first, frozenset()), drive(sc, second, frozenset({first}))
    assert all(t.ok for t in turns)
    assert v.time_s == pytest.approx(turns[0].time_s + turns[1].time_s, abs=1e-9)
    assert v.time_s == pytest.approx(13.4 + 13.8, abs=1e-9)


def test_the_timeout_boundary_is_the_fastest_orders_time():
    """An order ending exactly at the timeout solves the layout; 0.5 s less, none does."""
    t = solve(s2_exact()).time_s
    at = solve(s2_exact(("timeout_s: 50", f"timeout_s: {t}")))
    assert at.solvable and at.time_s == t
    short = s2_exact(("timeout_s: 50", f"timeout_s: {t - 0.5}"))
    assert drive(short, 0, frozenset()).ok and drive(short, 1, frozenset()).ok
    v = solve(short)
    assert not v.solvable and v.why == "no order ends within the timeout"


def test_a_turn_longer_than_the_timeout_fails_at_the_timeout():
    """A 13.4 s drive with a 10 s timeout: the turn fails at 10 s, and says so."""
    sc = s2_exact(("timeout_s: 50", "timeout_s: 10"))
    assert drive(sc, 0, frozenset()) == Turn(False, 10.0, "not at its goal within 10 s")
    assert solve(sc).why == "r1 (first): not at its goal within 10 s"


def test_a_failed_turn_reports_when_and_why():
    """A failed turn's time is when it entered the zone or met the filter; its why says which."""
    s1 = parse_scenario(STILL + resolve("scenarios", "s1").read_text())
    turn = drive(s1, 1, frozenset({0}))
    assert not turn.ok and turn.why == "inside the zone with r1 standing in it"
    assert 1.2 - 1e-9 <= turn.time_s <= 1.3 + 1e-9
    close = s2_exact(g1="[3.0, 2.0]", g2="[3.0, 2.4]")
    turn = drive(close, 1, frozenset({0}))
    assert not turn.ok and turn.why.startswith("stopped by the filter (replaced by stop: r1 ")
    route_m = 1.6 + math.dist((2.0, 2.0), (3.0, 2.4))
    assert 0.5 * route_m / 0.25 < turn.time_s < route_m / 0.25


def test_a_clear_route_is_driven_as_drawn_though_there_is_a_recovery_path():
    """S3 without its pallet: r2 drives its lane as if it had no recovery path (faster)."""
    text = STILL + resolve("scenarios", "s3").read_text()
    lines = text.splitlines()
    pallet = next(i for i, ln in enumerate(lines) if ln.startswith("obstacles:"))
    clear = "\n".join([*lines[:pallet], "obstacles: []", *lines[pallet + 2 :]])
    no_recovery = "\n".join(ln for ln in clear.splitlines() if "recovery_path" not in ln)
    lane = drive(parse_scenario(clear), 1, frozenset())
    assert lane.ok and lane == drive(parse_scenario(no_recovery), 1, frozenset())
    assert lane.time_s < drive(parse_scenario(text), 1, frozenset()).time_s


def test_the_oracles_times_are_whole_microseconds():
    """At dt 0.0333333 s, turn and verdict times are rounded to the microsecond (402 ticks)."""
    sc = s2_exact(("horizon_s: 1.5", "horizon_s: 1.5\ndt_s: 0.0333333"))
    v = solve(sc)
    turns = [drive(sc, 0, frozenset()), drive(sc, 1, frozenset({0}))]
    for t in [v.time_s, *(t.time_s for t in turns)]:
        assert t == round(t, 6)
    assert v.time_s == round(turns[0].time_s + turns[1].time_s, 6)
