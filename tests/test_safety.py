"""sa_rules.safety.filter_command: accept the requested command or replace it with a stop."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from strategies import (
    commands,
    make_site,
    moving_commands,
    pose_near,
    pose_pair_apart,
    poses,
    rects,
    sites,
)

from sa_rules.geometry import Rect, signed_distance
from sa_rules.motion import STOP, Command, Pose, rollout, step
from sa_rules.safety import Verdict, filter_command
from sa_rules.state import Site

SITE = make_site(zone=Rect(3.5, 3.5, 3.9, 3.9))
FAST = Command(0.25, 0.0)


# --- examples ---------------------------------------------------------------------------------


@given(sites(), poses(), st.lists(st.tuples(st.just("o"), poses(), commands()), max_size=2))
def test_zero_command_always_accepted(site, pose, others):
    """STOP is accepted as is, whatever the surroundings, and is never an intervention."""
    v = filter_command(pose, STOP, others, site)
    assert v == Verdict(False, STOP)
    assert v.render() == "accepted"


def test_driving_into_robot_is_stopped():
    """Driving at a stopped robot 0.6 m ahead would close to 0.225 m: replaced by STOP, reason 'robot'."""
    v = filter_command(Pose(1.0, 2.0, 0.0), FAST, [("r2", Pose(1.6, 2.0, 0.0), STOP)], SITE)
    assert v.intervened and v.command == STOP
    assert (v.reason, v.against) == ("robot", "r2")
    assert v.predicted_m < SITE.d_min_m
    assert 0.0 < v.in_s <= SITE.horizon_s
    assert v.in_s == pytest.approx(0.5)  # 0.6 - 0.025 k < 0.5  =>  k = 5
    assert v.render().startswith("replaced by stop: r2 distance")


def test_head_on_both_stopped():
    """Head-on at 1 m with both requesting 0.25 m/s: each robot's filter stops it."""
    a, b = Pose(1.0, 2.0, 0.0), Pose(2.0, 2.0, math.pi)
    va = filter_command(a, FAST, [("b", b, FAST)], SITE)
    vb = filter_command(b, FAST, [("a", a, FAST)], SITE)
    assert va.intervened and vb.intervened
    assert va.reason == vb.reason == "robot"


def test_other_robot_stopping_is_covered():
    """Following a robot that requests to drive away is refused: it may be stopped by its own filter."""
    me, lead = Pose(1.0, 2.0, 0.0), Pose(1.55, 2.0, 0.0)
    v = filter_command(me, FAST, [("lead", lead, FAST)], SITE)
    assert v.intervened and v.reason == "robot"


def test_moving_apart_inside_d_min_is_accepted():
    """Closer than d_min but driving away: accepted (closing motion only)."""
    v = filter_command(Pose(2.0, 2.0, math.pi), FAST, [("b", Pose(2.3, 2.0, 0.0), STOP)], SITE)
    assert v == Verdict(False, FAST)


def test_turning_in_place_inside_d_min_is_accepted():
    """A pure rotation never closes the distance, even inside d_min."""
    cmd = Command(0.0, 1.0)
    assert filter_command(
        Pose(2.0, 2.0, 0.0), cmd, [("b", Pose(2.3, 2.0, 0.0), FAST)], SITE
    ) == Verdict(False, cmd)


def test_passing_at_safe_lateral_offset_is_accepted():
    """Lanes 0.6 m apart (> d_min) in opposite directions: accepted."""
    a, b = Pose(1.0, 2.3, 0.0), Pose(1.5, 1.7, math.pi)
    assert filter_command(a, FAST, [("b", b, FAST)], SITE) == Verdict(False, FAST)


def test_entering_inflated_obstacle_is_stopped():
    """Driving into a box inflated by the footprint is replaced by STOP, reason 'obstacle'."""
    site = make_site(
        zone=Rect(3.5, 3.5, 3.9, 3.9),
        obstacles=(Rect(0.0, 3.0, 0.4, 3.4), Rect(2.5, 0.0, 3.0, 1.0)),
    )
    v = filter_command(Pose(2.0, 0.5, 0.0), FAST, [], site)
    assert v.intervened and v.command == STOP
    assert (v.reason, v.against) == ("obstacle", "obstacle[1]")
    assert v.predicted_m < 0.0
    assert v.render().startswith("replaced by stop: obstacle[1] clearance")


def test_raw_box_out_of_reach_but_inflated_in_reach():
    """The same approach is fine with a negligible footprint: the inflation is what stops it."""
    site = make_site(
        zone=Rect(3.5, 3.5, 3.9, 3.9),
        obstacles=(Rect(2.5, 0.0, 3.0, 1.0),),
        footprint_radius_m=0.01,
    )
    assert not filter_command(Pose(2.0, 0.5, 0.0), FAST, [], site).intervened


def test_leaving_obstacle_accepted_going_deeper_stopped():
    """Inside an inflated box: driving out is accepted, driving deeper is not."""
    site = make_site(zone=Rect(3.5, 3.5, 3.9, 3.9), obstacles=(Rect(2.5, 0.0, 3.0, 1.0),))
    assert not filter_command(Pose(2.4, 0.5, math.pi), FAST, [], site).intervened
    deeper = filter_command(Pose(2.4, 0.5, 0.0), FAST, [], site)
    assert deeper.intervened and deeper.reason == "obstacle"


def test_robot_check_before_obstacle_check():
    """When both apply, the robot is reported (the robot check runs first)."""
    site = make_site(zone=Rect(3.5, 3.5, 3.9, 3.9), obstacles=(Rect(2.5, 0.0, 3.0, 1.0),))
    v = filter_command(Pose(2.0, 0.5, 0.0), FAST, [("b", Pose(2.3, 0.5, 0.0), STOP)], site)
    assert v.reason == "robot"


# --- properties -------------------------------------------------------------------------------

others_lists = st.lists(st.tuples(st.sampled_from(["b", "c"]), poses(), commands()), max_size=2)


@st.composite
def _close_scene(draw):
    """A site and a robot with one other robot between 0.05 m and d_min + 1 m away."""
    site = draw(sites())
    me, other = draw(pose_pair_apart(0.05, site.d_min_m + 1.0))
    return site, me, draw(commands()), [("b", other, draw(commands()))]


@given(_close_scene())
def test_output_is_request_or_stop(scene):
    """The filter never invents a command: it returns the request (accepted) or STOP (intervened)."""
    site, me, req, others = scene
    v = filter_command(me, req, others, site)
    if v.intervened:
        assert v.command == STOP and req != STOP
        assert v.reason in ("robot", "obstacle")
    else:
        assert v.command == req and v.reason is None
    assert abs(v.command.v) <= abs(req.v) and abs(v.command.omega) <= abs(req.omega)


@given(_close_scene())
def test_filter_is_idempotent(scene):
    """Filtering the output again changes nothing: STOP stays STOP, an accepted command is accepted."""
    site, me, req, others = scene
    v = filter_command(me, req, others, site)
    again = filter_command(me, v.command, others, site)
    assert not again.intervened
    assert again.command == v.command
    assert filter_command(me, req, others, site) == v  # and it is deterministic


@given(sites(), poses(), moving_commands())
def test_alone_in_free_space_nothing_to_avoid(site, me, req):
    """Without other robots, only an obstacle can be a reason to intervene."""
    v = filter_command(me, req, [], site)
    assert v.reason in (None, "obstacle")
    if not site.obstacles:
        assert not v.intervened


@st.composite
def _two_robots_apart(draw):
    """A site and two robots at least d_min apart, often close, with their requested commands."""
    site = draw(sites())
    a, b = draw(pose_pair_apart(site.d_min_m, site.d_min_m + 0.5))
    return site, a, b, draw(commands()), draw(commands())


def _one_tick(site: Site, a: Pose, b: Pose, ca: Command, cb: Command):
    va = filter_command(a, ca, [("b", b, cb)], site)
    vb = filter_command(b, cb, [("a", a, ca)], site)
    return va, vb, step(a, va.command, site.dt_s), step(b, vb.command, site.dt_s)


@given(_two_robots_apart())
def test_two_robots_one_tick_keep_d_min_minus_travel(scene):
    """Executing both filtered commands never brings robots closer than d_min minus one step's travel."""
    site, a, b, ca, cb = scene
    va, vb, a1, b1 = _one_tick(site, a, b, ca, cb)
    travel = (abs(va.command.v) + abs(vb.command.v)) * site.dt_s
    assert math.dist(a1[:2], b1[:2]) >= site.d_min_m - travel - 1e-9


@given(_two_robots_apart())
def test_two_robots_one_tick_keep_d_min(scene):
    """Stronger: since each filter also covers the other robot stopping, d_min itself is kept."""
    site, a, b, ca, cb = scene
    _, _, a1, b1 = _one_tick(site, a, b, ca, cb)
    assert math.dist(a1[:2], b1[:2]) >= site.d_min_m - 1e-9


@st.composite
def _robots_near_an_obstacle(draw):
    """A site with one obstacle and two robots around it (inside or out), far enough apart."""
    site = draw(sites(max_obstacles=1, with_obstacles=True))
    box = site.inflated_obstacles[0]
    a = draw(pose_near(box, 0.6))
    b = draw(pose_near(box, 0.6))
    return site, a, b, draw(commands()), draw(commands())


@given(_robots_near_an_obstacle())
def test_two_robots_one_tick_never_enter_obstacle(scene):
    """After one tick of filtered commands no robot is inside an inflated box it was not in."""
    site, a, b, ca, cb = scene
    _, _, a1, b1 = _one_tick(site, a, b, ca, cb)
    for p0, p1 in ((a, a1), (b, b1)):
        for box in site.inflated_obstacles:
            s0 = signed_distance(p0.x, p0.y, box)
            if s0 >= 0.0:
                assert signed_distance(p1.x, p1.y, box) >= -1e-9
            else:  # already inside: never deeper
                assert signed_distance(p1.x, p1.y, box) >= s0 - 1e-9


@given(rects(min_size=0.2), st.floats(0.05, 0.3), poses(), moving_commands())
def test_obstacle_verdict_matches_rollout(obstacle, footprint, me, req):
    """With a single robot, the filter intervenes iff some predicted pose is deeper in the box."""
    site = make_site(
        zone=Rect(0.0, 0.0, 0.1, 0.1), obstacles=(obstacle,), footprint_radius_m=footprint
    )
    box = site.inflated_obstacles[0]
    s0 = signed_distance(me.x, me.y, box)
    track = rollout(me, req, site.dt_s, site.horizon_steps)
    s = [signed_distance(p.x, p.y, box) for p in track.poses]
    assume(all(abs(x - min(0.0, s0)) > 1e-9 for x in s))  # no knife-edge cases
    expected = any(x < 0.0 and x < s0 for x in s)
    assert filter_command(me, req, [], site).intervened == expected


# --- workspace walls ---------------------------------------------------------------------------

WALLED = Site(
    Rect(1.5, 1.5, 2.5, 2.5), 1.0, (), 0.2, 0.5, 1.5, 0.1, workspace=Rect(0.0, 0.0, 4.0, 4.0)
)


def test_wall_stops_a_step_that_carries_the_footprint_out():
    """A robot 0.21 m from the west wall driving west is stopped: its footprint would cross it."""
    v = filter_command(Pose(0.21, 2.0, math.pi), FAST, [], WALLED)
    assert v.intervened and v.reason == "wall" and v.command == STOP


def test_wall_allows_driving_toward_it_while_a_step_stays_clear():
    """Only the next step counts for walls: a goal near a wall stays reachable."""
    assert not filter_command(Pose(0.3, 2.0, math.pi), FAST, [], WALLED).intervened


def test_wall_allows_moving_back_inside():
    """A robot already too close to a wall may drive away from it."""
    assert not filter_command(Pose(0.1, 2.0, 0.0), FAST, [], WALLED).intervened
