"""Planned detours (sa_rules.planning): shortest, clear of the obstacles by the plan's
clearance, followed without a safety stop, cached per blockage, and "no plan" when none can be."""

from __future__ import annotations

import dataclasses
import math
import time

import pytest
from hypothesis import assume, given, settings
from shapely.geometry import LineString, box
from strategies import WORKSPACE, detour_layouts, make_site

from sa_rules import planning
from sa_rules.common import Action
from sa_rules.geometry import Rect, distance_to_rect, inside
from sa_rules.motion import Pose, step
from sa_rules.planning import blocking, clearance_m, plan_detour
from sa_rules.safety import filter_command
from sa_rules.state import Site
from sim.controller import advance
from sim.scenario import Controller, RobotSpec, StartPose
from sim.world import Body

GAINS = Controller()
MARGIN = GAINS.tracking_margin_m
PALLET = Rect.centered(2.0, 0.8, 0.5, 0.8)  # S3's


def walled(*obstacles: Rect) -> Site:
    site = make_site(obstacles=obstacles)
    return Site(**{**site.__dict__, "workspace": WORKSPACE})


def legs(plan) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    pts = [plan.origin, *plan.path]
    return list(zip(pts, pts[1:], strict=False))


def ends_clear(site: Site, start, goal, c: float) -> bool:
    """Start and goal keep the plan's clearance from every box, and the start from the walls
    (a robot that starts nearer a wall, facing it, meets the filter before it has turned)."""
    x0, y0, x1, y1 = site.workspace
    walls = min(start.x - x0, x1 - start.x, start.y - y0, y1 - start.y)
    return walls >= c and all(
        min(distance_to_rect(*start[:2], o), distance_to_rect(*goal, o)) >= c
        for o in site.obstacles
    )


def test_the_clearance_is_the_footprint_plus_the_larger_margin():
    """r + max(d_min − 2r, tracking): for the paper's robots tracking (0.18 m) binds → 0.38 m."""
    assert MARGIN == pytest.approx(0.08 + 2 * 0.2 * 0.25 / 1.0)
    assert clearance_m(walled(), MARGIN) == pytest.approx(0.38)
    wide = Site(**{**walled().__dict__, "d_min_m": 1.0})
    assert clearance_m(wide, MARGIN) == pytest.approx(0.8)  # then d_min's gap binds


def test_s3s_pallet_is_passed_over_its_north_corners():
    """The shortest way round S3's pallet: up to its north-west corner, along, back down."""
    site = walled(PALLET)
    plan = plan_detour(site, [(0.4, 0.8), (3.6, 0.8)], MARGIN)
    c = clearance_m(site, MARGIN)
    assert plan.ok and plan.obstacles == (0,)
    b = PALLET.inflated(c)
    assert plan.path == ((b.xmin, b.ymax), (b.xmax, b.ymax), (3.6, 0.8))
    assert plan.why.startswith("planned around obstacles [0]: 3 waypoints")


@given(detour_layouts())
def test_a_plan_keeps_its_clearance_inside_the_walls(layout):
    """Every leg keeps the clearance from every box, every corner keeps it from the walls, and
    the plan ends at the goal."""
    site, start, goal = layout
    c = clearance_m(site, MARGIN)
    assume(ends_clear(site, start, goal, c))
    route = [(start.x, start.y), goal]
    assume(blocking(site, route))
    plan = plan_detour(site, route, MARGIN)
    assume(plan.ok)
    assert plan.path[-1] == goal
    for a, b in legs(plan):
        seg = LineString([a, b])
        for o in site.obstacles:
            assert seg.distance(box(*o)) >= c - 1e-9
    for p in plan.path[:-1]:
        assert inside(*p, WORKSPACE.inflated(-c + 1e-9))


@given(detour_layouts())
def test_a_plan_is_no_longer_than_a_path_with_more_room(layout):
    """Shortest: with less clearance to keep, the plan is never longer (and never shorter than
    the straight line)."""
    site, start, goal = layout
    route = [(start.x, start.y), goal]
    assume(blocking(site, route))
    tight, roomy = plan_detour(site, route, MARGIN), plan_detour(site, route, MARGIN / 2)
    assume(tight.ok and ends_clear(site, start, goal, tight.clearance_m))
    length = sum(math.dist(a, b) for a, b in legs(tight))
    assert roomy.ok
    assert sum(math.dist(a, b) for a, b in legs(roomy)) <= length + 1e-9
    assert length >= math.dist(route[0], goal)


@settings(max_examples=40)
@given(detour_layouts())
def test_following_a_plan_never_meets_an_obstacle_or_wall_stop(layout):
    """The waypoint controller tracks a plan to the goal and the safety filter accepts every
    command on the way: the clearance covers the tracking."""
    site, start, goal = layout
    c = clearance_m(site, MARGIN)
    assume(ends_clear(site, start, goal, c))
    spec = RobotSpec(id="r", start=StartPose(x_m=start.x, y_m=start.y), goal=goal, waypoints=[goal])
    body = Body(spec, 1, start, GAINS, path=spec.default_path, site=site)
    assume(body.has_recovery() and body.plan() is not None)
    for _ in range(1200):
        cmd = body.command_for(Action.RECOVER)
        verdict = filter_command(body.pose, cmd, [], site)
        assert not verdict.intervened, verdict.render()
        body.pose = Pose(*step(body.pose, cmd, site.dt_s))
        body.wp = advance(body.pose, body.path, body.wp, GAINS)
        if (
            body.wp == len(body.path) - 1
            and math.dist(body.pose[:2], goal) <= GAINS.goal_tolerance_m
        ):
            break
    else:
        pytest.fail("did not reach the goal")


@given(detour_layouts())
def test_plans_are_deterministic(layout):
    site, start, goal = layout
    route = [(start.x, start.y), goal]
    assert plan_detour(site, route, MARGIN) == plan_detour(site, route, MARGIN)


def test_a_goal_walled_in_gets_no_plan():
    """Three walls and the workspace's east wall enclose the goal: no plan, and a reason."""
    walls = (Rect(3.15, 1.4, 3.25, 2.6), Rect(3.2, 2.5, 4.0, 2.6), Rect(3.2, 1.4, 4.0, 1.5))
    site = walled(*walls)
    plan = plan_detour(site, [(0.4, 2.0), (3.6, 2.0)], MARGIN)
    assert not plan.ok and plan.path is None
    assert (
        plan.why
        == "no plan: no path keeps 0.38 m from the obstacles to (3.60, 2.00) inside the walls"
    )


def test_a_route_through_a_gap_narrower_than_the_clearance_gets_no_plan():
    """Two boxes 0.6 m apart leave room for the footprint (0.4 m), not for the plan (0.76 m)."""
    site = walled(Rect(1.8, 0.0, 2.2, 1.7), Rect(1.8, 2.3, 2.2, 4.0))
    assert not plan_detour(site, [(0.4, 2.0), (3.6, 2.0)], MARGIN).ok


def test_an_end_nearer_a_box_than_the_clearance_narrows_only_that_box():
    """A goal 0.25 m from a box: that box is kept 0.249 m off, the pallet 0.38 m."""
    station = Rect(3.0, 2.45, 3.8, 2.8)
    site = walled(PALLET, station)
    plan = plan_detour(site, [(0.4, 0.8), (3.6, 0.8), (3.6, 2.2)], MARGIN)
    assert plan.ok and plan.path[-1] == (3.6, 2.2)
    pts = [plan.origin, *plan.path]
    near = min(LineString(pts).distance(box(*station)), 9.0)
    assert near >= 0.249 - 1e-9
    assert LineString(pts).distance(box(*PALLET)) >= 0.38 - 1e-9


def test_a_robot_inside_the_footprint_of_a_box_gets_no_plan():
    site = walled(PALLET)
    plan = plan_detour(site, [(1.6, 0.8), (3.6, 0.8)], MARGIN)
    assert plan.why == "no plan: the robot is within the footprint of obstacles[0]"


def test_a_clear_route_needs_no_plan():
    assert plan_detour(walled(PALLET), [(0.4, 3.0), (3.6, 3.0)], MARGIN).why == (
        "no plan: the route is not blocked"
    )


def test_planning_is_bounded_by_the_number_of_boxes():
    """Past MAX_CORNERS the planner answers at once; below, a dense field is planned in time."""
    many = tuple(Rect.centered(0.9 + 0.02 * i, 2.0, 0.01, 0.01) for i in range(101))
    t0 = time.perf_counter()
    plan = plan_detour(walled(*many), [(0.4, 2.0), (3.6, 2.0)], MARGIN)
    assert plan.why.startswith("no plan: 101 obstacles are more than a plan may search")
    grid = tuple(
        Rect.centered(0.9 + 0.3 * i, 0.5 + 0.3 * j, 0.05, 0.05) for i in range(8) for j in range(10)
    )
    plan_detour(walled(*grid), [(0.4, 2.0), (3.6, 2.0)], MARGIN)
    assert time.perf_counter() - t0 < 60  # a generous bound: never a hang


def _body(site: Site, recovery=None) -> Body:
    spec = RobotSpec(
        id="r2", start=StartPose(x_m=0.4, y_m=0.8), goal=(3.6, 0.8), waypoints=[(3.6, 0.8)],
        recovery_path=recovery,
    )  # fmt: skip
    return Body(spec, 1, Pose(0.4, 0.8, 0.0), GAINS, path=spec.default_path, site=site)


def test_a_body_plans_once_per_blockage(monkeypatch):
    """Observed tick after tick while blocked, the body plans once; a new blockage (another
    waypoint) plans again; a clear route forgets the plan."""
    calls = []
    real = planning.plan_detour
    monkeypatch.setattr("sim.world.plan_detour", lambda *a: calls.append(a) or real(*a))
    body = _body(walled(PALLET))
    for k in range(5):
        body.pose = Pose(0.4 + 0.01 * k, 0.8, 0.0)
        assert body.has_recovery() and body.observe().has_recovery
    assert len(calls) == 1 and body.plan().origin == (0.4, 0.8)
    body.path, body.wp = [(0.8, 0.8), (3.6, 0.8)], 1
    body.plan()
    assert len(calls) == 2
    body.path = [(0.4, 3.0), (3.6, 3.0)]
    assert body.plan() is None and not body.has_recovery()


def test_recovering_follows_the_plan_and_replans_from_where_the_robot_is():
    body = _body(walled(PALLET))
    first = body.plan()
    body.pose = Pose(0.7, 0.8, 0.0)  # drove on since the plan was made
    body.command_for(Action.RECOVER)
    assert body.on_recovery and body.detour is not first and body.detour.origin == (0.7, 0.8)
    assert body.path == list(body.detour.path)


def test_a_drawn_recovery_path_is_never_replaced_by_a_plan():
    body = _body(walled(PALLET), recovery=[(1.1, 0.8), (1.5, 1.8), (2.5, 1.8), (2.9, 0.8)])
    assert body.plan() is None and body.has_recovery()
    body.command_for(Action.RECOVER)
    assert body.path == body.spec.recovery and body.detour is None


def test_a_plan_is_frozen():
    """A plan is shared from tick to tick (cached per blockage): it cannot be changed."""
    plan = plan_detour(walled(PALLET), [(0.4, 0.8), (3.6, 0.8)], MARGIN)
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.path = None  # type: ignore[misc]
    assert hash(plan) == hash(plan_detour(walled(PALLET), [(0.4, 0.8), (3.6, 0.8)], MARGIN))


def test_exactly_max_corners_are_searched():
    """100 boxes (400 corners, the cap) are planned around; 101 are not."""
    row = [Rect.centered(0.9 + 0.02 * i, 2.0, 0.01, 0.01) for i in range(101)]
    assert 4 * 100 == planning.MAX_CORNERS
    plan = plan_detour(walled(*row[:100]), [(0.4, 2.0), (3.6, 2.0)], MARGIN)
    assert plan.ok and plan.obstacles == tuple(range(100))
    assert not plan_detour(walled(*row), [(0.4, 2.0), (3.6, 2.0)], MARGIN).ok


@pytest.mark.parametrize(
    ("n", "ids"), [(8, "[0, 1, 2, 3, 4, 5, 6, 7]"), (9, "[0, 1, 2, 3, 4, 5, … 3 more]")]
)
def test_the_obstacles_planned_around_are_listed_in_full_up_to_eight(n, ids):
    """The plan's line lists up to 8 obstacles; from 9 on, the first 6 and how many more."""
    row = [Rect.centered(1.0 + 0.2 * i, 2.0, 0.05, 0.05) for i in range(n)]
    plan = plan_detour(walled(*row), [(0.4, 2.0), (3.6, 2.0)], MARGIN)
    assert plan.ok and plan.why.startswith(f"planned around obstacles {ids}: ")


def test_a_plan_rejoins_the_route_at_the_end_of_its_last_blocked_leg():
    """Blocked on its first leg: round the pallet to that leg's end, then the rest as drawn."""
    route = [(0.4, 0.8), (3.0, 0.8), (3.0, 3.0), (3.6, 3.0)]
    plan = plan_detour(walled(PALLET), route, MARGIN)
    b = PALLET.inflated(clearance_m(walled(PALLET), MARGIN))
    assert plan.path == ((b.xmin, b.ymax), (b.xmax, b.ymax), *route[1:])


def test_the_robot_exactly_at_the_refusal_bound_is_named_not_its_route():
    """0.201 m (footprint + 1 mm) from a box is too near to plan from; the robot is named."""
    box_ = Rect(0.5, 1.6, 0.9, 2.4)
    assert distance_to_rect(0.299, 2.0, box_) == 0.2 + planning._SHORT_OF_M  # exactly
    plan = plan_detour(walled(box_), [(0.299, 2.0), (3.6, 2.0)], MARGIN)
    assert plan.why == "no plan: the robot is within the footprint of obstacles[0]"


def test_a_route_ending_within_the_footprint_of_a_box_gets_no_plan():
    """The detour's rejoin point 0.15 m from a box: no plan, and the route is named."""
    site = walled(PALLET, Rect(3.0, 2.45, 3.8, 2.8))
    plan = plan_detour(site, [(0.4, 0.8), (3.0, 0.8), (3.0, 2.3)], MARGIN)
    assert plan.why == "no plan: the route is within the footprint of obstacles[1]"


def test_a_plan_keeps_its_clearance_when_both_ends_do():
    """An end just beyond c from a box (within 1 mm of it) keeps the box inflated by c."""
    o = Rect(2.3, 1.75, 2.8, 2.25)
    site = walled(o)
    c = clearance_m(site, MARGIN)
    start, goal = (0.5, 2.0), (2.8 + c + 0.0005, 2.0)
    assert c < distance_to_rect(*goal, o) < c + 1e-3
    plan = plan_detour(site, [start, goal], MARGIN)
    assert plan.ok
    assert LineString([plan.origin, *plan.path]).distance(box(*o)) >= c - 1e-9


def test_an_end_nearer_a_box_than_c_is_planned_to_with_the_box_inflated_just_short_of_it():
    """The rejoin point 0.25 m from a box (under c, beyond the footprint): a plan, keeping
    0.25 m less 1 mm from that box."""
    o = Rect(2.3, 1.75, 2.8, 2.25)
    site = walled(o)
    c = clearance_m(site, MARGIN)
    start, goal = (0.5, 2.0), (2.8 + 0.25, 2.0)
    assert site.footprint_radius_m + 1e-3 < 0.25 < c
    plan = plan_detour(site, [start, goal], MARGIN)
    assert plan.ok, plan.why
    assert LineString([plan.origin, *plan.path]).distance(box(*o)) >= 0.25 - 1e-3 - 1e-9
