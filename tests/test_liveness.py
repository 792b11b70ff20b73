"""Liveness for N robots: ranks, the zone's queue, whom `other` means, projection with
intentions, the wait-for graph and its deadlocks, back_off, and the bad input around them."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cli.main import main
from sa_rules.common import Action, ArmState
from sa_rules.comprehension import Evaluation
from sa_rules.facts import Score, context, ranks
from sa_rules.geometry import Rect, inside
from sa_rules.liveness import Coordinator, cycles
from sa_rules.motion import STOP, Command, Pose
from sa_rules.perception import perceive
from sa_rules.projection import project
from sa_rules.rules import Decision, load_rules, parse_rules
from sa_rules.safety import Verdict
from sa_rules.state import RobotObservation, Site, WaitEdge
from sim.metrics import Metrics
from sim.scenario import parse_scenario
from sim.trial import run_trial
from sim.world import Body

ROOT = Path(__file__).parents[1]
SA = load_rules(ROOT / "rules" / "situation_aware.yaml")
SITE = Site(
    zone=Rect(1.5, 1.5, 2.5, 2.5),
    approach_m=1.0,
    obstacles=(),
    footprint_radius_m=0.2,
    d_min_m=0.5,
    horizon_s=1.5,
    dt_s=0.1,
    workspace=Rect(0.0, 0.0, 4.0, 4.0),
)


ACROSS = {"a": (3.6, 3.6), "b": (0.4, 0.4), "c": (3.6, 0.4), "d": (3.8, 0.5)}


def obs(rid, index, x, y, theta=0.0, *, waypoints=None, action=Action.PROCEED, load=0):
    """A robot observation; by default its route crosses the zone's centre to the far side."""
    waypoints = waypoints or ((2.0, 2.0), ACROSS[rid])
    return RobotObservation.build(
        {
            "id": rid,
            "index": index,
            "pose": Pose(x, y, theta),
            "velocity": STOP,
            "load": load,
            "arm": ArmState.SAFE_LOCOMOTION,
            "urgency": 0.5,
            "goal": tuple(waypoints[-1]),
            "waypoints": [tuple(p) for p in waypoints],
            "on_recovery": False,
            "has_recovery": False,
            "at_goal": False,
            "action": action,
        }
    )


def scores(**totals: float) -> dict[str, Score]:
    return {rid: Score(0.0, 0.0, 0.0, 0.0, t) for rid, t in totals.items()}


# --- ranks, the queue, `other` --------------------------------------------------------------


def test_ranks_are_a_total_order_even_when_the_pairwise_rule_is_not_transitive():
    """a ties b and b ties c (within the margin, lower index wins), but c beats a outright:
    a beats b, b beats c, c beats a — a cycle; ranks still order all three, by wins, then
    index."""
    st = perceive(0.0, [obs("a", 1, 0.5, 0.5), obs("b", 2, 0.5, 3.5), obs("c", 3, 3.5, 3.5)], SITE)
    r = ranks(st, scores(a=0.0, b=0.2, c=0.4), tie_margin=0.25)
    assert sorted(r.values()) == [1, 2, 3]
    assert r == {"a": 1, "b": 2, "c": 3}  # one win each: by index


def test_two_robots_rank_as_the_pairwise_rule_says():
    st = perceive(0.0, [obs("a", 1, 0.5, 0.5), obs("b", 2, 3.5, 3.5)], SITE)
    assert ranks(st, scores(a=1.0, b=2.0), 0.25) == {"a": 2, "b": 1}
    assert ranks(st, scores(a=1.9, b=2.0), 0.25) == {"a": 1, "b": 2}  # a tie: lower index


def test_the_zone_admits_one_robot_the_next_by_rank():
    """Three robots approaching: the highest-ranked is admitted, the others queue by rank."""
    robots = [obs("a", 1, 0.7, 2.0), obs("b", 2, 3.3, 2.0, math.pi), obs("c", 3, 2.0, 0.7, 1.57)]
    st = perceive(0.0, robots, SITE)
    assert sorted(st.zone.approaching) == ["a", "b", "c"]
    ctx = context(st, scores(a=1.0, b=3.0, c=2.0), 0.25, site=SITE)
    assert ctx.admitted == {"b"}
    assert ctx.queue == {"c": 1, "a": 2}


def test_a_robot_inside_holds_the_zone_and_capacity_admits_more():
    robots = [obs("a", 1, 2.0, 2.0), obs("b", 2, 3.3, 2.0, math.pi), obs("c", 3, 2.0, 0.7, 1.57)]
    st = perceive(0.0, robots, SITE)
    ctx = context(st, scores(a=0.0, b=3.0, c=2.0), 0.25, site=SITE)
    assert ctx.admitted == {"a"} and ctx.queue == {"b": 1, "c": 2}
    wide = perceive(0.0, robots, dataclasses.replace(SITE, zone_capacity=2))
    ctx = context(wide, scores(a=0.0, b=3.0, c=2.0), 0.25, site=SITE)
    assert ctx.admitted == {"a", "b"} and ctx.queue == {"c": 1}


def test_a_robot_backing_off_gives_up_its_claim():
    robots = [obs("a", 1, 0.7, 2.0, action=Action.BACK_OFF), obs("b", 2, 3.3, 2.0, math.pi)]
    ctx = context(perceive(0.0, robots, SITE), scores(a=5.0, b=0.0), 0.25, site=SITE)
    assert ctx.admitted == {"b"} and "a" not in ctx.claimants


def test_other_is_the_highest_ranked_robot_in_conflict_else_the_queue_head_else_the_nearest():
    robots = [
        obs("a", 1, 0.7, 2.0, waypoints=((3.5, 2.0),)),
        obs("b", 2, 1.4, 2.0, math.pi, waypoints=((0.3, 2.0),)),  # head-on with a
        obs("c", 3, 2.0, 3.3, -1.57),  # approaching from the north
        obs("d", 4, 0.3, 3.5, waypoints=((0.3, 3.8),)),  # far away, not in the queue
    ]
    st = perceive(0.0, robots, SITE)
    nominal = {"a": Command(0.25, 0.0), "b": Command(0.25, 0.0), "c": Command(0.25, 0.0)}
    nominal["d"] = Command(0.25, 0.0)
    st = project(st, nominal, SITE)
    ctx = context(st, scores(a=1.0, b=0.0, c=3.0, d=0.0), 0.25, site=SITE)
    assert ctx.other["a"] == "b"  # in conflict
    assert ctx.claimants == ["c", "a"]  # c ranks first
    assert ctx.other["c"] == "a"  # at the head of the queue: the next in line
    assert ctx.other["d"] == "a"  # in no conflict and no queue: the nearest


# --- projection with intentions -------------------------------------------------------------


def test_a_waiting_robot_is_projected_standing_not_driving_its_route():
    """Issue 11's trap: b waits beside a's route; rolled forward with its nominal command it
    would cross it. Projected with its intention (stand), a sees no conflict."""
    a = obs("a", 1, 0.5, 2.0, waypoints=((3.5, 2.0),))
    b = obs("b", 2, 1.0, 1.4, math.pi / 2, waypoints=((1.0, 3.0),), action=Action.WAIT)
    st = perceive(0.0, [a, b], SITE)
    nominal = {"a": Command(0.25, 0.0), "b": Command(0.25, 0.0)}
    rolled = project(st, nominal, SITE).conflicts.robots
    assert rolled["a"].robot_conflict  # as the old projection saw it
    meant = project(st, nominal, SITE, {"a": nominal["a"], "b": STOP}).conflicts.robots
    assert not meant["a"].robot_conflict and not meant["a"].standing_conflict
    assert meant["b"].robot_conflict  # b's own question: if I proceed, I meet a


def test_a_robot_standing_in_the_way_is_a_standing_conflict():
    a = obs("a", 1, 0.5, 2.0, waypoints=((3.5, 2.0),))
    b = obs("b", 2, 1.1, 2.05, action=Action.YIELD)
    st = perceive(0.0, [a, b], SITE)
    p = project(
        st, {"a": Command(0.25, 0.0), "b": STOP}, SITE, {"a": Command(0.25, 0.0), "b": STOP}
    )
    assert p.conflicts.robots["a"].standing_conflict
    assert p.conflicts.robots["a"].conflicts_with == ["b"]


# --- the wait-for graph ---------------------------------------------------------------------


def edges(*pairs: str) -> list[WaitEdge]:
    return [WaitEdge(p[0], p[1], "rule") for p in pairs]


@pytest.mark.parametrize(
    ("graph", "found"),
    [
        (edges("ab"), []),
        (edges("ab", "ba"), [("a", "b")]),
        (edges("ab", "bc", "ca"), [("a", "b", "c")]),
        (edges("ab", "bc"), []),
        (edges("ab", "ba", "cd", "dc"), [("a", "b"), ("c", "d")]),
        (edges("da", "ab", "ba"), [("a", "b")]),  # d waits on the cycle, is not in it
    ],
)
def test_cycles_are_the_strongly_connected_parts(graph, found):
    assert sorted(cycles(graph, ["a", "b", "c", "d"])) == found


def test_a_cycle_is_a_deadlock_until_a_member_stops_being_held():
    rules = parse_rules(
        "name: t\nrules: [{id: w, description: d, when: 'not self.at_goal', action: yield}]\n"
    )
    c = Coordinator(rules, SITE, ["a", "b"], 10.0)
    from sa_rules.comprehension import Evaluation
    from sa_rules.rules import Decision
    from sa_rules.safety import Verdict

    st = perceive(0.0, [obs("a", 1, 0.5, 0.5), obs("b", 2, 3.5, 3.5)], SITE)

    def ev(action, held_by=()):
        return Evaluation(
            Score(0, 0, 0, 0, 0), False, Decision(action, "w"), None, {}, None, 1, None, held_by
        )

    ok = Verdict(False, STOP)
    c.settle(
        0.0, st, {"a": ev(Action.YIELD, ("b",)), "b": ev(Action.YIELD, ("a",))}, {"a": ok, "b": ok}
    )
    assert c.summary()["deadlocks_detected"] == 1
    assert c.liveness_state().membership["a"].kind == "cycle"
    c.settle(0.1, st, {"a": ev(Action.BACK_OFF), "b": ev(Action.YIELD, ("a",))}, {"a": ok, "b": ok})
    s = c.summary()
    assert (s["deadlocks_detected"], s["deadlocks_resolved"]) == (1, 1)
    assert s["deadlocks"][0]["resolved_by"] == ["a: back_off (w)"]


# --- whole trials ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["s2_three_robots", "s2_four_robots"])
def test_the_issue_s_crossings_succeed(name):
    """The S2 crossing with a third robot on the diagonal (and a fourth on the other one):
    situation_aware succeeds with no conflict and no safety stop."""
    from sim.scenario import load_scenario

    rec = run_trial(load_scenario(ROOT / "scenarios" / "examples" / f"{name}.yaml"), SA)
    assert rec["success"] and rec["conflict"] == 0 and rec["stops"] == 0


def test_a_deadlock_is_detected_and_resolved_by_backing_off():
    """A four-robot layout of the multi family (seed 0, sample 106) in which a waiting robot
    stands in the way of the one the zone admitted: a cycle, the waiting one backs off, and all
    arrive."""
    from sim.scenario import load_scenario

    rec = run_trial(load_scenario(ROOT / "scenarios" / "examples" / "multi_0_106.yaml"), SA)
    assert rec["success"] and rec["stops"] == 0
    first = rec["deadlocks"][0]
    assert first["kind"] == "cycle" and first["resolved_s"] is not None
    assert any("back_off (back-off-from-deadlock)" in how for how in first["resolved_by"])
    assert rec["deadlocks_detected"] == rec["deadlocks_resolved"]


def test_a_capacity_of_two_lets_two_robots_in_at_once():
    m = Metrics(["a", "b", "c"], 0.1, capacity=2)
    robots = [obs("a", 1, 1.9, 2.0), obs("b", 2, 2.1, 2.0), obs("c", 3, 0.5, 0.5)]
    st = perceive(0.0, robots, SITE)
    from sa_rules.comprehension import Evaluation
    from sa_rules.rules import Decision
    from sa_rules.safety import Verdict

    ev = Evaluation(Score(0, 0, 0, 0, 0), False, Decision(Action.PROCEED, None), None, {})
    m.update(st, {r: ev for r in "abc"}, {r: Verdict(False, STOP) for r in "abc"})
    assert m.conflict_at is None
    m.update(
        perceive(0.0, [*robots[:2], obs("c", 3, 2.0, 2.2)], SITE),
        {r: ev for r in "abc"},
        {r: Verdict(False, STOP) for r in "abc"},
    )
    assert m.conflict_at == 0.0


# --- back_off and waiting, in the simulator -------------------------------------------------


def body(x, y, theta, site=SITE) -> Body:
    from sim.scenario import Controller, RobotSpec

    spec = RobotSpec(id="r", start={"x_m": x, "y_m": y}, goal=(3.5, 2.0), waypoints=[(3.5, 2.0)])
    return Body(spec, 1, Pose(x, y, theta), Controller(), path=[(3.5, 2.0)], site=site)


def test_back_off_drives_away_from_the_robot_it_holds_up():
    b = body(1.0, 0.5, 0.0)
    assert b.command_for(Action.BACK_OFF, away=((1.6, 0.5),)) == Command(-0.25, 0.0)  # ahead: back
    assert b.command_for(Action.BACK_OFF, away=((0.4, 0.5),)) == Command(0.25, 0.0)  # behind: on
    assert b.command_for(Action.BACK_OFF) == Command(-0.25, 0.0)  # nobody: back


def test_back_off_off_a_route_beside_it_turns_first():
    """The route to leave lies beside the robot (straight back or ahead would run along it):
    it turns toward the way off it, in place, before it drives."""
    b = body(1.0, 0.5, 0.0)
    cmd = b.command_for(Action.BACK_OFF, away=((1.0, 0.2),))  # the route's nearest point: south
    assert cmd.v == 0.0 and cmd.omega > 0.0  # turn left, to face north
    b.pose = Pose(1.0, 0.5, math.pi / 2)
    assert b.command_for(Action.BACK_OFF, away=((1.0, 0.2),)) == Command(0.25, 0.0)


def test_back_off_stops_where_every_way_runs_into_a_wall():
    """In a corner, with the point to leave in front, every way back runs into a wall."""
    corner = body(0.21, 0.21, math.pi / 4)
    assert corner.command_for(Action.BACK_OFF, away=((1.0, 1.0),)) == STOP


def test_back_off_blocked_straight_away_takes_a_free_way_to_the_side():
    """When the way straight away is not free (another robot stands there), the robot takes
    the first free one of the ways 30° and 60° to either side, turning toward it first."""
    b = body(1.0, 0.5, 0.0)
    behind = math.pi  # the point to leave is ahead, so the way straight away is back

    def free_beyond(width: float):
        def free(pose: Pose, cmd: Command) -> bool:  # a robot stands within ``width`` of it
            heading = pose.theta + (math.pi if cmd.v < 0 else 0.0)
            return abs(math.remainder(heading - behind, 2 * math.pi)) > width

        return free

    cmd = b.command_for(Action.BACK_OFF, away=((1.6, 0.5),), free=free_beyond(0.1))
    assert b.back_turn == pytest.approx(math.pi / 6)  # 30° to the left of straight back
    assert cmd.v == -0.25 and cmd.omega > 0.0  # within 30°: it backs off, steering onto it
    b.action = Action.BACK_OFF
    assert b.intent(STOP) == cmd  # the others see it go the way it took
    cmd = b.command_for(Action.BACK_OFF, away=((1.6, 0.5),), free=free_beyond(0.6))
    assert b.back_turn == pytest.approx(math.pi / 3)
    assert cmd.v == 0.0 and cmd.omega > 0.0  # 60° to the side: it turns in place first
    assert b.command_for(Action.BACK_OFF, away=((1.6, 0.5),), free=lambda p, c: False) == STOP


@settings(max_examples=150, deadline=None)
@given(
    x=st.floats(0.2, 3.8), y=st.floats(0.2, 3.8), theta=st.floats(-math.pi, math.pi),
    ax=st.floats(0.0, 4.0), ay=st.floats(0.0, 4.0),
)  # fmt: skip
def test_back_off_never_leaves_the_walls_or_drives_into_the_zone(x, y, theta, ax, ay):
    """Backing off for 3 s from any pose outside the zone, away from any point: the centre
    stays inside the free space and out of the shared zone."""
    from sa_rules.motion import step

    assume(not inside(x, y, SITE.zone))
    b = body(x, y, theta)
    for _ in range(30):
        cmd = b.command_for(Action.BACK_OFF, away=((ax, ay),))
        b.pose = Pose(*step(b.pose, cmd, SITE.dt_s))
        assert inside(b.pose.x, b.pose.y, SITE.free_space)
        assert not inside(b.pose.x, b.pose.y, SITE.zone)


def test_a_waiting_robot_does_not_drive_into_the_zone():
    from sim.scenario import Controller, RobotSpec

    spec = RobotSpec(
        id="r", start={"x_m": 1.45, "y_m": 1.3}, goal=(3.5, 2.0), waypoints=[(3.5, 2.0)],
        waiting_point=(1.3, 2.6),
    )  # fmt: skip
    b = Body(spec, 1, Pose(1.6, 1.48, math.pi / 2), Controller(), path=[(3.5, 2.0)], site=SITE)
    assert b.command_for(Action.WAIT) == STOP  # its next step to the waiting point enters the zone
    b.pose = Pose(1.6, 1.3, math.pi / 2)
    assert b.command_for(Action.WAIT).v > 0  # two steps before the zone: it drives on


# --- bad input --------------------------------------------------------------------------------


def invoke(*args: str):
    return CliRunner().invoke(main, list(args))


def test_a_zone_capacity_below_one_is_one_line(tmp_path):
    text = (ROOT / "scenarios" / "s2_intersection.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("approach_m: 1.0}", "approach_m: 1.0, capacity: 0}"))
    res = invoke("run", str(bad), "-r", "situation_aware")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [
        f"error: {bad}:10: zone.capacity: input should be greater than or equal to 1 (got 0)"
    ]


def test_more_robots_than_the_rules_tell_apart_is_one_line(tmp_path):
    two = tmp_path / "two.yaml"
    two.write_text(
        "name: two_only\nmax_robots: 2\n"
        "rules: [{id: go, description: d, when: not self.at_goal, action: proceed}]\n"
    )
    three = str(ROOT / "scenarios" / "examples" / "s2_three_robots.yaml")
    line = (
        f"error: {two}: max_robots: the rule set 'two_only' tells at most 2 robots apart, "
        "but the scenario has 3 (r1, r2, r3)"
    )
    for args in (["run", three], ["explain", three], ["trials", "-s", three, "--trials", "1"]):
        res = invoke(*args, "-r" if args[0] != "trials" else "-m", str(two))
        assert (res.exit_code, res.stderr.splitlines()) == (2, [line]), args


WALLED = """\
name: walled
title: A goal walled in by three boxes and the east wall
timeout_s: 20
d_min_m: 0.5
horizon_s: 1.5
zone: {center: [1.5, 3.4], length_m: 0.6, width_m: 0.6, approach_m: 0.5}
obstacles:
  - {center: [3.6, 2.7], length_m: 0.8, width_m: 0.2}
  - {center: [3.6, 1.3], length_m: 0.8, width_m: 0.2}
  - {center: [3.0, 2.0], length_m: 0.2, width_m: 1.6}
robots:
  - {id: r1, start: {x_m: 0.4, y_m: 2.0}, goal: [3.6, 2.0], waypoints: [[3.6, 2.0]]}
  - {id: r2, start: {x_m: 0.4, y_m: 0.4}, goal: [1.0, 0.4], waypoints: [[1.0, 0.4]]}
"""


def test_a_detour_that_cannot_exist_is_a_stated_no_plan(tmp_path):
    path = tmp_path / "walled.yaml"
    path.write_text(WALLED)
    rec = run_trial(parse_scenario(WALLED, str(path)), SA)
    assert not rec["success"] and rec["robots"]["r2"]["arrived"]
    res = invoke("explain", str(path), "-r", "situation_aware", "--robot", "r1")
    assert res.exit_code == 0
    assert "no plan" in res.stdout


# --- the coordinator's memory, tick by tick ---------------------------------------------------

YIELDING = parse_rules(
    "name: t\nrules: [{id: w, description: d, when: 'not self.at_goal', action: yield}]\n"
)
ACCEPTED = Verdict(False, STOP)


def held(action=Action.YIELD, rule="w", held_by=()) -> Evaluation:
    """An evaluation deciding ``action`` by ``rule`` (None: the default), held for ``held_by``."""
    return Evaluation(
        Score(0, 0, 0, 0, 0), False, Decision(action, rule), None, {}, None, 1, None, held_by
    )


def two_robots():
    return [obs("a", 1, 0.5, 0.5), obs("b", 2, 3.5, 3.5)]


def test_a_stall_is_detected_on_the_deadlock_tick_and_ended_by_the_robot_that_progresses():
    """A 0.5 s stall opens on tick 5, not 4 (5 cm less is no progress), and names who ends it."""
    c = Coordinator(YIELDING, SITE, ["a", "b"], 0.5)
    far = {("a", False): 3.0, ("b", False): 2.0}
    c.progress(0, far)
    c.progress(4, far)
    assert c.summary()["deadlocks_detected"] == 0
    c.progress(5, {**far, ("a", False): 2.95})
    s = c.summary()
    assert s["deadlocks_detected"] == 1 and s["deadlock_at_s"] == 0.5
    assert s["deadlocks"][0]["kind"] == "no progress" and s["deadlocks"][0]["members"] == ["a", "b"]
    c.progress(6, {**far, ("b", False): 1.9})
    ep = c.summary()["deadlocks"][0]
    assert (ep["resolved_s"], ep["resolved_by"]) == (0.6, ["b: progress"])


def test_an_edge_names_the_rule_that_held_the_robot_or_the_default():
    """A yield by rule w for b is the edge a → b (w); by the default action, (default)."""
    c = Coordinator(YIELDING, SITE, ["a", "b"], 10.0)
    st, ok, go = (
        perceive(0.0, two_robots(), SITE),
        {"a": ACCEPTED, "b": ACCEPTED},
        held(Action.PROCEED),
    )
    c.settle(0.0, st, {"a": held(held_by=("b",)), "b": go}, ok)
    assert c.edges == [WaitEdge("a", "b", "w")]
    c.settle(0.1, st, {"a": held(rule=None, held_by=("b",)), "b": go}, ok)
    assert c.edges == [WaitEdge("a", "b", "(default)")]


def test_a_safety_stop_against_a_robot_is_an_edge_once():
    """A filter stop for b is the edge a → b (safety filter), unless a rule holds a for b."""
    c = Coordinator(YIELDING, SITE, ["a", "b"], 10.0)
    st = perceive(0.0, two_robots(), SITE)
    stopped = Verdict(True, STOP, "robot", "b", 0.4, 0.5)
    go = held(Action.PROCEED)
    c.settle(0.0, st, {"a": go, "b": go}, {"a": stopped, "b": ACCEPTED})
    assert c.edges == [WaitEdge("a", "b", "safety filter")]
    c.settle(0.1, st, {"a": held(held_by=("b",)), "b": go}, {"a": stopped, "b": ACCEPTED})
    assert c.edges == [WaitEdge("a", "b", "w")]


def test_explaining_reads_the_memory_fresh_and_with_relations():
    """Explaining shows held times as of now (edge or none) and who parks in whose way, unread."""
    c = Coordinator(YIELDING, SITE, ["a", "b"], 10.0)
    assert not (c.reads_time or c.relations)
    st = perceive(0.0, two_robots(), SITE)
    stop = {"a": STOP, "b": STOP}
    c.settle(0.0, st, {"a": held(), "b": held(Action.PROCEED)}, {"a": ACCEPTED, "b": ACCEPTED})
    state, _ = c.decide(0.1, two_robots(), stop, stop, explain=True)
    assert c.edges == [] and state.liveness.held_s == {"a": pytest.approx(0.1)}
    edge = {"a": held(held_by=("b",)), "b": held(Action.PROCEED)}
    c.settle(0.1, st, edge, {"a": ACCEPTED, "b": ACCEPTED})
    c.decide(0.2, two_robots(), stop, stop, explain=True)
    c.settle(0.2, st, edge, {"a": ACCEPTED, "b": ACCEPTED})  # the same graph
    state, _ = c.decide(0.3, two_robots(), stop, stop, explain=True)
    assert state.liveness.held_s == {"a": pytest.approx(0.3)}
    to_the_zone = [obs("a", 1, 0.8, 2.0, waypoints=((2.0, 2.0),)), obs("b", 2, 3.5, 2.0)]
    state, _ = c.decide(0.4, to_the_zone, stop, stop, explain=True)
    assert state.obstacles.parked_in_way == {"a": ["b"]}
