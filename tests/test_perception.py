"""sa_rules.perception: the zone state Z, the obstacle state O and the observation model."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError
from shapely.geometry import LineString, Point, box
from strategies import make_site, observation, observation_values, points, rects

from sa_rules.geometry import Rect, distance_to_rect, inside
from sa_rules.motion import Pose
from sa_rules.perception import perceive, route_of
from sa_rules.state import NO_TASK, RobotObservation, Site

ZONE = Rect(1.5, 1.5, 2.5, 2.5)  # the S2 intersection: centre (2, 2), 1 m x 1 m
SITE = make_site(zone=ZONE, approach_m=1.0)


def _zone(*obs, site: Site = SITE):
    return perceive(0.0, list(obs), site).zone


# --- the zone -----------------------------------------------------------------------------------


@pytest.mark.parametrize("xy", [(1.5, 1.5), (2.5, 2.5), (1.5, 2.0), (2.0, 2.5), (2.0, 2.0)])
def test_inside_is_boundary_inclusive(xy):
    """The paper's rectangle test: edges and corners count as inside, with distance 0."""
    z = _zone(observation("a", (*xy, 0.0), goal=(3.6, 2.0)))
    assert z.inside == ["a"] and z.occupied
    assert z.distance_m["a"] == 0.0


def test_outside_robot_not_inside_and_distance():
    """A robot 0.5 m west of the zone is not inside and is 0.5 m from it."""
    z = _zone(observation("a", (1.0, 2.0, 0.0), goal=(0.2, 2.0)))
    assert z.inside == [] and not z.occupied
    assert z.distance_m["a"] == pytest.approx(0.5)


def test_approaching_when_route_enters_within_approach_distance():
    """Outside, 0.5 m away, route through the zone: approaching and on route."""
    z = _zone(observation("a", (1.0, 2.0, 0.0), goal=(3.6, 2.0)))
    assert z.approaching == ["a"] and z.on_route == ["a"] and z.inside == []


def test_approach_distance_is_inclusive():
    """Exactly approach_m from the zone (0.5 -> 1.5 is 1.0 m) still counts as approaching."""
    z = _zone(observation("a", (0.5, 2.0, 0.0), goal=(3.6, 2.0)))
    assert z.distance_m["a"] == 1.0
    assert z.approaching == ["a"]


def test_beyond_approach_distance_on_route_only():
    """1.1 m away with the route entering: on route but not approaching."""
    z = _zone(observation("a", (0.4, 2.0, 0.0), goal=(3.6, 2.0)))
    assert z.on_route == ["a"] and z.approaching == []


def test_near_zone_but_route_avoids_it_is_not_approaching():
    """Close to the zone but driving away from it: neither approaching nor on route."""
    z = _zone(observation("a", (1.2, 2.0, 0.0), goal=(0.2, 2.0)))
    assert z.approaching == [] and z.on_route == []
    assert z.distance_m["a"] == pytest.approx(0.3)


def test_route_entering_via_later_waypoint_counts():
    """The remaining route (all waypoints, not just the next) decides whether it enters."""
    z = _zone(observation("a", (1.0, 1.0, 0.0), waypoints=[(1.0, 0.5), (2.0, 0.5), (2.0, 3.5)]))
    assert z.on_route == ["a"] and z.approaching == ["a"]


def test_inside_robot_is_on_route_but_not_approaching():
    """A robot inside the zone has a route that starts there, and is not 'approaching'."""
    z = _zone(observation("a", (2.0, 2.0, 0.0), goal=(3.6, 2.0)))
    assert z.inside == ["a"] and z.on_route == ["a"] and z.approaching == []


def test_robot_at_goal_neither_on_route_nor_approaching():
    """A robot at its goal has no remaining route: not on route, not approaching, even inside."""
    near = observation("a", (1.0, 2.0, 0.0), goal=(3.6, 2.0), at_goal=True)
    within = observation("b", (2.0, 2.0, 0.0), goal=(2.0, 2.0), index=2, at_goal=True)
    z = _zone(near, within)
    assert z.on_route == [] and z.approaching == []
    assert z.inside == ["b"]


def test_two_robots_lists_in_order():
    """Ids are listed in robot order; distance_m has every robot."""
    z = _zone(
        observation("r1", (1.0, 2.0, 0.0), goal=(3.6, 2.0)),
        observation("r2", (2.0, 2.0, 0.0), goal=(2.0, 3.6), index=2),
        observation("r3", (2.0, 0.2, 0.0), goal=(2.0, 3.6), index=3),
    )
    assert z.inside == ["r2"]
    assert z.approaching == ["r1"]
    assert z.on_route == ["r1", "r2", "r3"]
    assert set(z.distance_m) == {"r1", "r2", "r3"}


@given(
    rects(grid=True, min_size=0.25),
    st.floats(0.1, 2.0),
    points(grid=True),
    st.lists(points(grid=True), min_size=1, max_size=4),
    st.booleans(),
)
def test_zone_state_matches_shapely(zone, approach, p, wps, at_goal):
    """inside/on_route/approaching/distance follow their definitions, with shapely as the oracle."""
    site = make_site(zone=zone, approach_m=approach)
    z = _zone(observation("a", (*p, 0.0), waypoints=wps, at_goal=at_goal), site=site)
    zb, route = box(*zone), [p, *wps]
    is_in = zb.covers(Point(p))
    enters = not at_goal and (Point(p) if len(set(route)) == 1 else LineString(route)).intersects(
        zb
    )
    d = zb.distance(Point(p))
    assert (z.inside == ["a"]) == is_in == z.occupied
    assert z.distance_m["a"] == pytest.approx(d, abs=1e-9)
    assert (z.on_route == ["a"]) == enters
    assert (z.approaching == ["a"]) == (enters and not is_in and z.distance_m["a"] <= approach)


# --- obstacles ----------------------------------------------------------------------------------


OBSTACLES = (Rect(0.2, 3.2, 0.6, 3.6), Rect(1.8, 0.4, 2.2, 1.2))  # far away; on the south lane


def test_obstacle_on_route_listed_by_index():
    """The pallet on the south lane (index 1) is listed; the far box (index 0) is not."""
    site = make_site(obstacles=OBSTACLES)
    s = perceive(0.0, [observation("r2", (0.4, 0.8, 0.0), goal=(3.6, 0.8))], site)
    assert s.obstacles.on_route == {"r2": [1]}


def test_obstacle_grazed_within_footprint_is_listed():
    """A lane 0.15 m beside the raw box lies in the box inflated by the 0.2 m footprint."""
    site = make_site(obstacles=OBSTACLES, footprint_radius_m=0.2)
    s = perceive(0.0, [observation("a", (0.4, 1.35, 0.0), goal=(3.6, 1.35))], site)
    assert s.obstacles.on_route == {"a": [1]}


def test_obstacle_beyond_footprint_not_listed():
    """A lane 0.25 m beside the raw box is clear of the 0.2 m inflation."""
    site = make_site(obstacles=OBSTACLES, footprint_radius_m=0.2)
    s = perceive(0.0, [observation("a", (0.4, 1.45, 0.0), goal=(3.6, 1.45))], site)
    assert s.obstacles.on_route == {"a": []}


def test_all_obstacles_on_route_listed_in_order():
    """A route crossing both boxes lists both indices in order."""
    site = make_site(obstacles=OBSTACLES)
    s = perceive(0.0, [observation("a", (2.0, 0.2, 0.0), waypoints=[(2.0, 3.4), (0.4, 3.4)])], site)
    assert s.obstacles.on_route == {"a": [0, 1]}


def test_obstacles_ignored_at_goal():
    """A robot at its goal has no remaining route, so no obstacle is on it."""
    site = make_site(obstacles=OBSTACLES)
    s = perceive(0.0, [observation("a", (2.0, 0.8, 0.0), goal=(2.0, 0.8), at_goal=True)], site)
    assert s.obstacles.on_route == {"a": []}


@given(
    st.lists(rects(grid=True), max_size=3),
    st.sampled_from([0.0625, 0.125, 0.25]),
    points(grid=True),
    st.lists(points(grid=True), min_size=1, max_size=4),
)
def test_obstacles_on_route_match_shapely(obstacles, footprint, p, wps):
    """Listed indices are those whose inflated box the remaining route touches (shapely oracle)."""
    site = make_site(obstacles=tuple(obstacles), footprint_radius_m=footprint)
    s = perceive(0.0, [observation("a", (*p, 0.0), waypoints=wps)], site)
    route = [p, *wps]
    g = Point(p) if len(set(route)) == 1 else LineString(route)
    expected = [i for i, o in enumerate(obstacles) if g.intersects(box(*o.inflated(footprint)))]
    assert s.obstacles.on_route == {"a": expected}


# --- the state and the observation model --------------------------------------------------------


def test_route_of_is_position_then_waypoints():
    """The remaining route starts at the robot's position."""
    o = observation("a", (1.0, 2.0, 0.3), waypoints=[(2.0, 2.0), (3.0, 3.0)])
    assert route_of(o) == [(1.0, 2.0), (2.0, 2.0), (3.0, 3.0)]


def test_perceive_keeps_time_and_robots_and_leaves_conflicts_empty():
    """S_t carries t and the observations by id; C is left for projection."""
    a = observation("a", (1.0, 2.0, 0.0), goal=(3.6, 2.0))
    b = observation("b", (2.0, 1.0, 0.0), goal=(2.0, 3.6), index=2)
    s = perceive(4.2, [a, b], SITE)
    assert s.t_s == 4.2
    assert s.robots == {"a": a, "b": b}
    assert s.conflicts is None


@given(observation_values())
def test_build_equals_model_validate(values):
    """RobotObservation.build(v) == RobotObservation.model_validate(v) for valid values."""
    values = {**values, "task": NO_TASK}
    built = RobotObservation.build(dict(values))
    validated = RobotObservation.model_validate(values)
    assert built == validated
    assert validated == built
    assert built.model_dump() == validated.model_dump()
    assert built.model_fields_set == validated.model_fields_set
    untasked = {k: v for k, v in values.items() if k != "task"}  # a trial's robot: none given
    assert RobotObservation.build(dict(untasked)).model_dump() == validated.model_dump()


def test_build_is_frozen():
    """A built observation is as immutable as a validated one."""
    o = observation("a", (1.0, 2.0, 0.0))
    with pytest.raises(ValidationError):
        o.index = 3  # type: ignore[misc]


def test_perceive_accepts_poses_as_pose():
    """Observations carry Pose and the zone state reads x, y from it."""
    o = observation("a", Pose(2.0, 2.0, 1.0), goal=(3.6, 2.0))
    assert isinstance(o.pose, Pose)
    assert perceive(0.0, [o], SITE).zone.inside == ["a"]
    assert inside(o.pose.x, o.pose.y, ZONE) and distance_to_rect(o.pose.x, o.pose.y, ZONE) == 0.0
