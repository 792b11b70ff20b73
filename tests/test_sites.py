"""Sites: several shared zones — perception per zone, chained admission, exit_clear, per-zone
waiting points, the scenario checks, and the corridor example."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from cli.main import main
from sa_rules.common import Action, ArmState
from sa_rules.facts import Score, context
from sa_rules.geometry import Rect, entry_along, point_along, polyline_length, span_along
from sa_rules.motion import STOP, Pose
from sa_rules.perception import perceive
from sa_rules.rules import load_rules
from sa_rules.state import RobotObservation, Site, SiteZone
from sim.scenario import load_scenario, parse_scenario
from sim.trial import run_trial

ROOT = Path(__file__).parents[1]
CORRIDOR = ROOT / "scenarios" / "examples" / "corridor_two_zones.yaml"
WEST, EAST = Rect(2.5, 1.6, 4.0, 2.4), Rect(4.0, 1.6, 5.5, 2.4)
SITE = Site(
    zone=WEST,
    approach_m=1.0,
    obstacles=(),
    footprint_radius_m=0.2,
    d_min_m=0.5,
    horizon_s=1.5,
    dt_s=0.1,
    workspace=Rect(0.0, 0.0, 8.0, 4.0),
    zones=(SiteZone("west", WEST, 1.0, 1), SiteZone("east", EAST, 1.0, 1)),
)
EASTBOUND = ((2.2, 2.0), (5.8, 2.0), (7.5, 2.0))
WESTBOUND = ((5.8, 2.0), (2.2, 2.0), (0.5, 2.0))


def obs(rid, index, x, y, waypoints, theta=0.0, action=Action.PROCEED):
    return RobotObservation.build(
        {
            "id": rid, "index": index, "pose": Pose(x, y, theta), "velocity": STOP, "load": 0,
            "arm": ArmState.SAFE_LOCOMOTION, "urgency": 0.5, "goal": waypoints[-1],
            "waypoints": list(waypoints), "on_recovery": False, "has_recovery": False,
            "at_goal": False, "action": action,
        }
    )  # fmt: skip


def scores(**totals: float) -> dict[str, Score]:
    return {rid: Score(0.0, 0.0, 0.0, 0.0, t) for rid, t in totals.items()}


# --- geometry along a route -------------------------------------------------------------------


def test_span_along_is_the_first_stretch_inside():
    r = Rect(1, 1, 2, 2)
    assert span_along([(0, 1.5), (3, 1.5)], r) == (1.0, 2.0)
    assert span_along([(0, 0), (0, 3)], r) is None
    enter, leave = span_along([(0, 0), (1.5, 1.5), (1.5, 3)], r)
    assert enter == pytest.approx(math.sqrt(2)) and leave == pytest.approx(1.5 * math.sqrt(2) + 0.5)
    # in, out and in again: only the first stretch
    assert span_along([(0, 1.5), (1.5, 1.5), (1.5, 0), (1.5, 3)], r) == pytest.approx((1.0, 2.0))


coords = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=2, max_size=5))
def test_the_span_is_inside_and_what_is_before_it_is_not(points):
    """Every point of the stretch is in the rectangle; no point before it is."""
    r = Rect(-1.0, -0.5, 1.0, 0.5)
    span = span_along(points, r)
    length = polyline_length(points)
    samples = [length * k / 200 for k in range(201)]
    inside = [s for s in samples if _in(point_along(points, s), r)]
    if span is None:
        assert not inside
        return
    enter, leave = span
    assert enter == entry_along(points, r)
    assert 0.0 <= enter <= leave <= length + 1e-9
    for s in samples:
        if enter + 1e-6 < s < leave - 1e-6:
            assert _in(point_along(points, s), r, 1e-6)
        if s < enter - 1e-6:
            assert not _in(point_along(points, s), r, -1e-6)


def _in(p, r, tol=0.0):
    return r.xmin - tol <= p[0] <= r.xmax + tol and r.ymin - tol <= p[1] <= r.ymax + tol


# --- perception and the queues ------------------------------------------------------------------


def test_a_robot_s_zone_is_the_one_it_is_in_else_the_next_on_its_route():
    a = obs("a", 1, 1.8, 2.0, EASTBOUND)
    b = obs("b", 2, 4.5, 2.0, WESTBOUND[1:], theta=math.pi)  # inside east, west next
    state = perceive(0.0, [a, b], SITE)
    assert state.robot_zone["a"].id == "west" and state.robot_zone["b"].id == "east"
    assert state.chains == {"a": ("east",), "b": ("west",)}
    assert state.zones["west"].approaching == ["a"] and state.zones["east"].inside == ["b"]
    assert state.zones["east"].approaching == []  # a approaches only its own zone


def test_admission_takes_every_chained_zone_at_once():
    """a approaches west with east chained after it; b is inside east, west next: b, inside,
    claims west first; a is not admitted (it could not leave west), though it ranks first."""
    a = obs("a", 1, 1.8, 2.0, EASTBOUND)
    b = obs("b", 2, 4.5, 2.0, WESTBOUND[1:], theta=math.pi)
    state = perceive(0.0, [a, b], SITE)
    ctx = context(state, scores(a=5.0, b=0.0), 0.25, site=SITE)
    assert ctx.admitted == {"b"}  # inside
    assert "a" not in ctx.exit_clear and "b" in ctx.exit_clear
    assert ctx.queue == {"a": 1}


def test_of_two_robots_entering_a_corridor_from_both_ends_one_is_admitted():
    a = obs("a", 1, 1.8, 2.0, EASTBOUND)
    b = obs("b", 2, 6.2, 2.0, WESTBOUND, theta=math.pi)
    state = perceive(0.0, [a, b], SITE)
    for first, second in (("a", "b"), ("b", "a")):
        ctx = context(state, scores(**{first: 1.0, second: 0.0}), 0.25, site=SITE)
        assert ctx.admitted == {first} and first in ctx.exit_clear
        assert second not in ctx.exit_clear and ctx.queue == {second: 1}


def test_zones_not_chained_are_claimed_one_at_a_time():
    """With a gap wider than the robot between the zones, a claims only west."""
    gap = dataclasses.replace(SITE, zones=(
        SiteZone("west", Rect(1.5, 1.6, 3.0, 2.4), 1.0, 1), SiteZone("east", EAST, 1.0, 1)
    ))  # fmt: skip
    a = obs("a", 1, 1.0, 2.0, EASTBOUND)
    b = obs("b", 2, 4.5, 2.0, WESTBOUND[1:], theta=math.pi)
    state = perceive(0.0, [a, b], gap)
    assert state.chains["a"] == ()
    ctx = context(state, scores(a=5.0, b=0.0), 0.25, site=gap)
    assert ctx.admitted == {"a", "b"} and "a" in ctx.exit_clear


def test_priority_distance_is_to_the_robot_s_own_zone():
    from sa_rules.comprehension import evaluate

    a = obs("a", 1, 1.8, 2.0, EASTBOUND)
    b = obs("b", 2, 6.5, 2.0, WESTBOUND, theta=math.pi)
    state = perceive(0.0, [a, b], SITE)
    rules = load_rules(ROOT / "rules" / "situation_aware.yaml")
    from sa_rules.projection import project

    state = project(state, {"a": STOP, "b": STOP}, SITE)
    ev = evaluate(rules, state, {}, site=SITE)
    gamma = rules.weights.gamma
    assert ev["a"].score.distance == pytest.approx(gamma * 0.7)  # to west, not east
    assert ev["b"].score.distance == pytest.approx(gamma * 1.0)  # to east


# --- the corridor example --------------------------------------------------------------------


@pytest.mark.parametrize("trial", range(3))
def test_situation_aware_crosses_the_corridor_and_the_baselines_deadlock(trial):
    scenario = load_scenario(CORRIDOR)
    sa = run_trial(scenario, load_rules(ROOT / "rules" / "situation_aware.yaml"), 0, trial)
    assert sa["success"] and sa["conflict"] == 0 and sa["stops"] == 0
    assert sa["min_distance_m"] >= scenario.spec.d_min_m
    for name in ("independent", "fixed_priority"):
        rec = run_trial(scenario, load_rules(ROOT / "rules" / f"{name}.yaml"), 0, trial)
        assert not rec["success"] and rec["conflict"] == 0
        assert rec["deadlocks"] and rec["deadlocks"][0]["resolved_s"] is None


def test_the_corridor_robots_wait_clear_of_each_other_s_route():
    scenario = load_scenario(CORRIDOR)
    w = scenario.waiting
    assert w == {"r1": {"west": w["r1"]["west"]}, "r2": {"east": w["r2"]["east"]}}  # east is beyond
    # r1's approach to it (as west is beyond r2's): it never waits for it from outside
    from sa_rules.geometry import distance_to_polyline

    r2 = scenario.spec.robots[1]
    r2_route = [(r2.start.x_m, r2.start.y_m), *r2.default_path]
    assert distance_to_polyline(*w["r1"]["west"], r2_route[1:]) >= scenario.spec.d_min_m


def test_explain_names_the_zone_of_each_decision():
    res = CliRunner().invoke(
        main, ["explain", str(CORRIDOR), "-r", "situation_aware", "--format", "jsonl"]
    )
    assert res.exit_code == 0
    import json

    ticks = [json.loads(line) for line in res.output.splitlines()][1:]
    zones = {t["situation"]["zone"]["id"] for t in ticks if t.get("type") == "tick"}
    assert zones == {"west", "east"}


# --- bad input ---------------------------------------------------------------------------------

SITE_YAML = CORRIDOR.read_text()


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("{id: east,", "{id: west,", "zones[1].id: duplicate zone id 'west' (first used by zones[0])"),
        ("center: [4.75, 2.0]", "center: [4.5, 2.0]",
         "zones[1]: zone 'east' overlaps zone 'west' (0.25 m × 0.80 m); zones may touch but not overlap"),
        ("    waypoints: [[2.2, 2.0], [5.8, 2.0], [7.5, 3.0]]\n",
         "    waypoints: [[2.2, 2.0], [5.8, 2.0], [7.5, 3.0]]\n    waiting_points: {west: [3.0, 2.0]}\n",
         "robots[0].waiting_points.west: must lie outside zone 'west' (got [3.0, 2.0])"),
        ("    waypoints: [[2.2, 2.0], [5.8, 2.0], [7.5, 3.0]]\n",
         "    waypoints: [[2.2, 2.0], [5.8, 2.0], [7.5, 3.0]]\n    waiting_points: {wset: [1.0, 2.0]}\n",
         "robots[0].waiting_points.wset: no zone has id 'wset' (did you mean 'west'?)"),
        ("    waypoints: [[2.2, 2.0], [5.8, 2.0], [7.5, 3.0]]\n",
         "    waypoints: [[2.2, 2.0], [5.8, 2.0], [7.5, 3.0]]\n    waiting_point: [1.0, 2.0]\n",
         "robots[0].waiting_point: with several zones, give waiting_points: {ZONE_ID: [x, y]} per zone"),
        ("timeout_s: 90\n", "timeout_s: 90\nzone: {center: [1, 1], length_m: 1, width_m: 1}\n",
         "zones: give either zone (one shared zone) or zones (a list of them), not both"),
    ],
)  # fmt: skip
def test_bad_sites_are_one_located_line(tmp_path, old, new, message):
    assert old in SITE_YAML
    bad = tmp_path / "site.yaml"
    bad.write_text(SITE_YAML.replace(old, new, 1))
    res = CliRunner().invoke(main, ["run", str(bad), "-r", "situation_aware"])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].endswith(message), res.output


def test_a_route_plan_goes_around_the_obstacles():
    text = SITE_YAML.replace(
        "    waypoints: [[2.2, 2.0], [5.8, 2.0], [7.5, 3.0]]\n", "    route: plan\n", 1
    )
    scenario = parse_scenario(text, "site.yaml")
    r1 = scenario.spec.robots[0]
    from sa_rules.geometry import polyline_hits_rect

    route = [(r1.start.x_m, r1.start.y_m), *r1.default_path]
    assert not any(polyline_hits_rect(route, b) for b in scenario.site.inflated_obstacles)
    assert r1.default_path[-1] == (7.5, 3.0)


RMF = sorted((ROOT / "scenarios" / "examples").glob("rmf_*.yaml"))


def test_the_open_rmf_reports_are_scenarios():
    assert [p.stem for p in RMF] == [
        "rmf_five_robots", "rmf_intersection_standoff", "rmf_place_swap", "rmf_zone_released",
    ]  # fmt: skip


@pytest.mark.parametrize("path", RMF, ids=[p.stem for p in RMF])
def test_situation_aware_passes_each_open_rmf_report(path):
    scenario = load_scenario(path)
    rules = load_rules(ROOT / "rules" / "situation_aware.yaml")
    for trial in range(2):
        rec = run_trial(scenario, rules, 0, trial)
        assert rec["success"] and rec["conflict"] == 0 and rec["stops"] == 0, rec["robots"]
        assert all(d["resolved_s"] is not None for d in rec["deadlocks"])


def test_explain_shows_where_each_robot_waits_for_each_zone():
    import json

    res = CliRunner().invoke(
        main,
        ["explain", str(CORRIDOR), "-r", "situation_aware", "--format", "jsonl", "--ticks", "0:0"],
    )
    head = json.loads(res.output.splitlines()[0])
    w = load_scenario(CORRIDOR).waiting
    assert head["zones"] == ["west", "east"]
    assert head["waiting_points"] == {
        rid: {z: [round(p[0], 4), round(p[1], 4)] for z, p in points.items()}
        for rid, points in w.items()
    }


def test_the_wait_for_graph_spans_zones():
    """a waits for west because east, chained after it, is held by b (inside east, west next):
    the queue holds a back for b, a robot in another zone."""
    from sa_rules.comprehension import evaluate
    from sa_rules.projection import project

    a = obs("a", 1, 1.8, 2.0, EASTBOUND)
    b = obs("b", 2, 4.5, 2.0, WESTBOUND[1:], theta=math.pi)
    state = project(perceive(0.0, [a, b], SITE), {"a": STOP, "b": STOP}, SITE)
    rules = load_rules(ROOT / "rules" / "situation_aware.yaml")
    ev = evaluate(rules, state, {}, site=SITE, explain=True)
    assert ev["a"].decision.rule == "wait-for-priority-robot"
    assert ev["a"].held_by == ("b",)
    assert ev["a"].facts["self.zone.exit_clear"] is False


def test_two_robots_are_not_given_one_waiting_point():
    """Both from the west, both for `door`: the first gets the point before the zone, the
    second none within d_min of it."""
    text = """
name: two_from_one_side
title: two robots for one door from one side
timeout_s: 60
d_min_m: 0.5
horizon_s: 1.5
workspace: {x_m: [0.0, 8.0], y_m: [0.0, 4.0]}
zones:
  - {id: door, center: [4.0, 2.0], length_m: 0.8, width_m: 1.0, approach_m: 1.0}
robots:
  - id: a
    start: {x_m: 1.5, y_m: 0.7, heading_deg: 45}
    goal: [6.0, 1.0]
    waypoints: [[3.0, 2.0], [5.0, 2.0], [6.0, 1.0]]
  - id: b
    start: {x_m: 1.4, y_m: 1.9, heading_deg: 0}
    goal: [6.0, 3.0]
    waypoints: [[3.0, 2.0], [5.0, 2.0], [6.0, 3.0]]
"""
    w = parse_scenario(text, "two.yaml").waiting
    points = [p["door"] for p in w.values() if "door" in p]
    assert points
    assert all(math.dist(p, q) >= 0.5 for p in points for q in points if p is not q)
