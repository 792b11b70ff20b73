"""sim.controller: the paper's waypoint tracker (eqs. 9-12) and waypoint advancing."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from strategies import gains, points, poses

from sa_rules.motion import Pose
from sim.controller import advance, track
from sim.scenario import Controller

DEFAULT = Controller()  # k_v 1, k_omega 2, v_max 0.25, omega_max 1, slowdown above 0.5 rad to 0.2


def _heading_error(pose: Pose, target) -> float:
    """The heading error from the cross and dot products (independent of wrap_angle)."""
    dx, dy = target[0] - pose.x, target[1] - pose.y
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return math.atan2(c * dy - s * dx, c * dx + s * dy)


# --- track ------------------------------------------------------------------------------------


def test_target_straight_ahead_near():
    """0.1 m straight ahead: v = k_v e_d = 0.1, omega = 0."""
    cmd = track(Pose(1.0, 1.0, 0.0), (1.1, 1.0), DEFAULT)
    assert cmd.v == pytest.approx(0.1)
    assert cmd.omega == pytest.approx(0.0, abs=1e-12)


def test_target_straight_ahead_far_saturates():
    """2 m straight ahead: v saturates at v_max."""
    assert track(Pose(1.0, 1.0, 0.0), (3.0, 1.0), DEFAULT).v == DEFAULT.v_max_mps


def test_small_heading_error_is_proportional():
    """Heading error 0.2 rad (below the slowdown threshold): omega = k_omega e, no slowdown."""
    target = (1.0 + 2.0 * math.cos(0.2), 1.0 + 2.0 * math.sin(0.2))
    cmd = track(Pose(1.0, 1.0, 0.0), target, DEFAULT)
    assert cmd.omega == pytest.approx(0.4)
    assert cmd.v == DEFAULT.v_max_mps


def test_target_to_the_left_turns_left_saturated_and_slows():
    """90 degrees to the left: omega = +omega_max and v is scaled by the slowdown factor."""
    cmd = track(Pose(1.0, 1.0, 0.0), (1.0, 3.0), DEFAULT)
    assert cmd.omega == DEFAULT.omega_max_radps
    assert cmd.v == pytest.approx(DEFAULT.v_max_mps * DEFAULT.slowdown_factor)


def test_target_to_the_right_turns_right():
    """90 degrees to the right: omega = -omega_max."""
    assert track(Pose(1.0, 1.0, 0.0), (1.0, 0.0), DEFAULT).omega == -DEFAULT.omega_max_radps


def test_heading_error_wraps_across_pi():
    """Facing 170 degrees, target at -170 degrees: a 20 degree left turn, not 340 degrees right."""
    th = math.radians(170)
    target = (2.0 + math.cos(math.radians(-170)), 2.0 + math.sin(math.radians(-170)))
    cmd = track(Pose(2.0, 2.0, th), target, DEFAULT)
    assert cmd.omega == pytest.approx(DEFAULT.k_omega * math.radians(20))


def test_at_target_v_is_zero():
    """On the target: e_d = 0 so v = 0."""
    assert track(Pose(2.0, 2.0, 0.3), (2.0, 2.0), DEFAULT).v == 0.0


@given(poses(), points(), gains())
def test_track_bounds(pose, target, g):
    """0 <= v <= v_max and |omega| <= omega_max always."""
    cmd = track(pose, target, g)
    assert 0.0 <= cmd.v <= g.v_max_mps
    assert abs(cmd.omega) <= g.omega_max_radps


@given(poses(), points(), gains())
def test_track_follows_the_equations(pose, target, g):
    """v = clip(k_v e_d, 0, v_max) (times the slowdown above the threshold), omega = clip(k_omega e)."""
    e_d = math.dist((pose.x, pose.y), target)
    assume(e_d > 1e-6)
    e = _heading_error(pose, target)
    assume(abs(abs(e) - g.heading_slowdown_rad) > 1e-9 and math.pi - abs(e) > 1e-9)
    v = min(g.k_v * e_d, g.v_max_mps) * (
        g.slowdown_factor if abs(e) > g.heading_slowdown_rad else 1.0
    )
    w = min(max(g.k_omega * e, -g.omega_max_radps), g.omega_max_radps)
    cmd = track(pose, target, g)
    assert cmd.v == pytest.approx(v, rel=1e-9, abs=1e-12)
    assert cmd.omega == pytest.approx(w, rel=1e-6, abs=1e-9)


@given(poses(), points(), gains())
def test_omega_has_sign_of_heading_error(pose, target, g):
    """The robot turns towards the target: sign(omega) = sign(e_theta)."""
    assume(math.dist((pose.x, pose.y), target) > 1e-6)
    e = _heading_error(pose, target)
    assume(1e-6 < abs(e) < math.pi - 1e-6)
    assert math.copysign(1.0, track(pose, target, g).omega) == math.copysign(1.0, e)


@given(poses(), points(), gains())
def test_slowdown_only_above_threshold(pose, target, g):
    """Above heading_slowdown_rad the speed is the unslowed one times slowdown_factor, else unscaled."""
    e_d = math.dist((pose.x, pose.y), target)
    e = _heading_error(pose, target)
    assume(abs(abs(e) - g.heading_slowdown_rad) > 1e-9)
    full = min(g.k_v * e_d, g.v_max_mps)
    v = track(pose, target, g).v
    if abs(e) > g.heading_slowdown_rad:
        assert v == pytest.approx(full * g.slowdown_factor, abs=1e-12)
    else:
        assert v == pytest.approx(full, abs=1e-12)


# --- advance ----------------------------------------------------------------------------------

PATH = [(1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (3.0, 2.0)]


def test_advance_skips_a_reached_waypoint():
    """Within tolerance of the active waypoint: move on to the next."""
    assert advance(Pose(1.05, 1.0, 0.0), PATH, 0, DEFAULT) == 1


def test_advance_keeps_unreached_waypoint():
    """Farther than the tolerance: the active waypoint stays."""
    assert advance(Pose(1.1, 1.0, 0.0), PATH, 0, DEFAULT) == 0


def test_advance_skips_several_coinciding_waypoints():
    """Consecutive waypoints all within tolerance are skipped in one call."""
    path = [(1.0, 1.0), (1.02, 1.0), (1.0, 1.03), (3.0, 3.0)]
    assert advance(Pose(1.0, 1.0, 0.0), path, 0, DEFAULT) == 3


def test_advance_never_skips_the_last():
    """On the final waypoint the index stays on it."""
    assert advance(Pose(3.0, 2.0, 0.0), PATH, 3, DEFAULT) == 3
    assert advance(Pose(1.0, 1.0, 0.0), [(1.0, 1.0)], 0, DEFAULT) == 0


def test_advance_only_looks_at_the_active_waypoint():
    """Being near a later waypoint does not skip an unreached earlier one."""
    assert advance(Pose(2.0, 2.0, 0.0), PATH, 0, DEFAULT) == 0


@given(poses(grid=True), st.lists(points(grid=True), min_size=1, max_size=6), st.data(), gains())
def test_advance_properties(pose, path, data, g):
    """The index never goes back or past the end; it stops at the first unreached waypoint or the last."""
    start = data.draw(st.integers(0, len(path) - 1))
    i = advance(pose, path, start, g)
    assert start <= i <= len(path) - 1
    here = (pose.x, pose.y)
    assert all(math.dist(here, path[k]) <= g.waypoint_tolerance_m for k in range(start, i))
    assert i == len(path) - 1 or math.dist(here, path[i]) > g.waypoint_tolerance_m
