"""sa_rules.projection: robot, obstacle and zone conflicts predicted over the horizon."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from strategies import commands, make_site, observation, pose_pair_apart, poses, sites

from sa_rules.geometry import Rect, inside, signed_distance
from sa_rules.motion import STOP, Command, Pose, rollout
from sa_rules.perception import perceive
from sa_rules.projection import project

FAR_ZONE = Rect(3.5, 3.5, 3.9, 3.9)  # out of everybody's way in the hand-built cases


def _project(poses_by_id, cmds, site):
    obs = [observation(rid, p, index=i + 1) for i, (rid, p) in enumerate(poses_by_id.items())]
    return project(perceive(0.0, obs, site), cmds, site)


def test_projection_fills_conflicts_only():
    """perceive leaves C empty; project fills it and keeps the rest of S_t."""
    site = make_site(zone=FAR_ZONE)
    state = perceive(1.5, [observation("a", (1, 1, 0)), observation("b", (3, 1, 0), index=2)], site)
    assert state.conflicts is None
    out = project(state, {"a": STOP, "b": STOP}, site)
    assert out.conflicts is not None and out.conflicts.horizon_s == site.horizon_s
    assert set(out.conflicts.robots) == {"a", "b"}
    assert (out.t_s, out.robots, out.zone, out.obstacles) == (
        state.t_s,
        state.robots,
        state.zone,
        state.obstacles,
    )


def test_head_on_flags_robot_conflict_for_both():
    """Two robots 1 m apart driving at each other at 0.25 m/s close to 0.25 m: both flagged."""
    site = make_site(zone=FAR_ZONE)
    c = _project(
        {"a": Pose(1.0, 2.0, 0.0), "b": Pose(2.0, 2.0, math.pi)},
        {"a": Command(0.25, 0.0), "b": Command(0.25, 0.0)},
        site,
    ).conflicts.robots
    for rid in ("a", "b"):
        assert c[rid].robot_conflict
        assert not c[rid].zone_conflict and not c[rid].obstacle_conflict
        assert c[rid].min_distance_m == pytest.approx(0.25)
        assert c[rid].cost == 1.0


def test_moving_apart_inside_d_min_is_not_a_conflict():
    """Robots 0.3 m apart (< d_min) driving away from each other are not flagged."""
    site = make_site(zone=FAR_ZONE)
    c = _project(
        {"a": Pose(1.8, 2.0, math.pi), "b": Pose(2.1, 2.0, 0.0)},
        {"a": Command(0.25, 0.0), "b": Command(0.25, 0.0)},
        site,
    ).conflicts.robots
    for rid in ("a", "b"):
        assert not c[rid].robot_conflict
        assert c[rid].min_distance_m == pytest.approx(0.35)  # after the first step
        assert c[rid].cost == 0.0


def test_standing_still_inside_d_min_is_not_a_conflict():
    """Two stopped robots closer than d_min are not 'closing'."""
    c = _project(
        {"a": Pose(2.0, 2.0, 0.0), "b": Pose(2.3, 2.0, 0.0)},
        {"a": STOP, "b": STOP},
        make_site(zone=FAR_ZONE),
    ).conflicts.robots
    assert not c["a"].robot_conflict and not c["b"].robot_conflict
    assert c["a"].min_distance_m == pytest.approx(0.3)


def test_far_apart_head_on_beyond_horizon_is_not_a_conflict():
    """Closing head-on but still 2.25 m apart at the end of the horizon: no conflict."""
    c = _project(
        {"a": Pose(0.5, 2.0, 0.0), "b": Pose(3.5, 2.0, math.pi)},
        {"a": Command(0.25, 0.0), "b": Command(0.25, 0.0)},
        make_site(zone=FAR_ZONE),
    ).conflicts.robots
    assert not c["a"].robot_conflict
    assert c["a"].min_distance_m == pytest.approx(2.25)


def test_entering_inflated_obstacle_flags_obstacle_conflict():
    """0.3 m from the inflated box, 0.375 m of travel: the robot is predicted to enter it."""
    site = make_site(zone=FAR_ZONE, obstacles=(Rect(2.5, 0.0, 3.0, 1.0),), footprint_radius_m=0.2)
    c = _project(
        {"a": Pose(2.0, 0.5, 0.0), "b": Pose(0.5, 3.0, 0.0)},
        {"a": Command(0.25, 0.0), "b": STOP},
        site,
    ).conflicts.robots
    assert c["a"].obstacle_conflict and c["a"].cost == 1.0
    assert not c["b"].obstacle_conflict and c["b"].cost == 0.0


def test_obstacle_only_conflicts_through_the_footprint():
    """The raw box is 0.5 m away (out of reach); only the 0.2 m inflation makes it a conflict."""
    obstacle = Rect(2.5, 0.0, 3.0, 1.0)
    args = (
        {"a": Pose(2.0, 0.5, 0.0), "b": Pose(0.5, 3.0, 0.0)},
        {"a": Command(0.25, 0.0), "b": STOP},
    )
    slim = _project(*args, make_site(zone=FAR_ZONE, obstacles=(obstacle,), footprint_radius_m=0.01))
    assert not slim.conflicts.robots["a"].obstacle_conflict


def test_driving_away_from_obstacle_is_not_a_conflict():
    """A robot inside an inflated box driving out of it is not flagged."""
    site = make_site(zone=FAR_ZONE, obstacles=(Rect(2.5, 0.0, 3.0, 1.0),))
    c = _project(
        {"a": Pose(2.4, 0.5, math.pi), "b": Pose(0.5, 3.0, 0.0)},
        {"a": Command(0.25, 0.0), "b": STOP},
        site,
    ).conflicts.robots
    assert not c["a"].obstacle_conflict


def test_both_predicted_in_zone_flags_zone_conflict():
    """Two robots entering the 1 m zone from the west and the north at once: zone conflict."""
    site = make_site(zone=Rect(1.5, 1.5, 2.5, 2.5))
    c = _project(
        {"a": Pose(1.3, 2.0, 0.0), "b": Pose(2.4, 2.7, -math.pi / 2)},
        {"a": Command(0.25, 0.0), "b": Command(0.25, 0.0)},
        site,
    ).conflicts.robots
    for rid in ("a", "b"):
        assert c[rid].zone_conflict
        assert not c[rid].robot_conflict
        assert c[rid].cost == 1.0


def test_only_one_robot_in_zone_is_no_zone_conflict():
    """One robot entering the zone while the other stays out: no zone conflict."""
    c = _project(
        {"a": Pose(1.3, 2.0, 0.0), "b": Pose(2.4, 3.5, 0.0)},
        {"a": Command(0.25, 0.0), "b": STOP},
        make_site(),
    ).conflicts.robots
    assert not c["a"].zone_conflict and not c["b"].zone_conflict


def test_head_on_inside_zone_costs_two():
    """Closing head-on inside the zone is a robot and a zone conflict: cost 2."""
    c = _project(
        {"a": Pose(1.6, 2.0, 0.0), "b": Pose(2.4, 2.0, math.pi)},
        {"a": Command(0.25, 0.0), "b": Command(0.25, 0.0)},
        make_site(),
    ).conflicts.robots
    for rid in ("a", "b"):
        assert c[rid].robot_conflict and c[rid].zone_conflict and not c[rid].obstacle_conflict
        assert c[rid].cost == 2.0


@given(sites(), pose_pair_apart(0.05, 1.5), commands(), commands())
def test_cost_is_number_of_flags(site, pair, ca, cb):
    """C_i counts the flags, so it is an integer in 0..3."""
    a, b = pair
    c = _project({"a": a, "b": b}, {"a": ca, "b": cb}, site).conflicts.robots
    for p in c.values():
        assert p.cost == p.robot_conflict + p.zone_conflict + p.obstacle_conflict
        assert p.cost in (0.0, 1.0, 2.0, 3.0)


@given(sites(), pose_pair_apart(0.05, 1.5), commands(), commands())
def test_pairwise_flags_are_symmetric(site, pair, ca, cb):
    """With two robots, the robot and zone flags and the predicted distance are the same for both."""
    a, b = pair
    c = _project({"a": a, "b": b}, {"a": ca, "b": cb}, site).conflicts.robots
    assert c["a"].robot_conflict == c["b"].robot_conflict
    assert c["a"].zone_conflict == c["b"].zone_conflict
    assert c["a"].min_distance_m == c["b"].min_distance_m


@given(sites(), pose_pair_apart(0.05, 1.5), commands(), commands())
def test_flags_match_an_independent_rollout(site, pair, ca, cb):
    """Each flag is what a direct reading of the two rollouts says."""
    a, b = pair
    n, dt = site.horizon_steps, site.dt_s
    ra, rb = rollout(a, ca, dt, n).poses, rollout(b, cb, dt, n).poses
    d0 = math.dist(a[:2], b[:2])
    ds = [math.dist(p[:2], q[:2]) for p, q in zip(ra, rb, strict=True)]
    c = _project({"a": a, "b": b}, {"a": ca, "b": cb}, site).conflicts.robots
    assert c["a"].min_distance_m == pytest.approx(min(ds))
    assert c["a"].robot_conflict == any(d < site.d_min_m and d < d0 for d in ds)
    assert c["a"].zone_conflict == any(
        inside(p.x, p.y, site.zone) and inside(q.x, q.y, site.zone)
        for p, q in zip(ra, rb, strict=True)
    )
    entering = any(
        signed_distance(p.x, p.y, box) < min(0.0, signed_distance(a.x, a.y, box))
        for box in site.inflated_obstacles
        for p in ra
    )
    assert c["a"].obstacle_conflict == entering


@given(sites(), poses(), poses())
def test_stopped_robots_have_no_conflicts_but_zone(site, a, b):
    """With both robots stopped, only a zone conflict (both already inside) can be flagged."""
    c = _project({"a": a, "b": b}, {"a": STOP, "b": STOP}, site).conflicts.robots
    both_in = inside(a.x, a.y, site.zone) and inside(b.x, b.y, site.zone)
    for p in c.values():
        assert not p.robot_conflict and not p.obstacle_conflict
        assert p.zone_conflict == both_in
        assert p.min_distance_m == pytest.approx(math.dist(a[:2], b[:2]))
