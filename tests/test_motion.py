"""sa_rules.motion: the unicycle step and the cached constant-command rollout."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import angles, commands, dts, poses

from sa_rules.motion import STOP, Command, Pose, rollout, step


def _stepped(pose, cmd, dt, n):
    out, p = [], pose
    for _ in range(n):
        p = step(p, cmd, dt)
        out.append(p)
    return tuple(out)


@given(poses(), commands(), dts(), st.integers(1, 40))
def test_rollout_is_bit_identical_to_repeated_step(pose, cmd, dt, n):
    """rollout(pose, cmd, dt, n) == step applied n times, compared with == (no tolerance)."""
    assert rollout(pose, cmd, dt, n).poses == _stepped(pose, cmd, dt, n)


@given(poses(), dts(), st.integers(1, 40))
def test_zero_command_returns_pose_n_times(pose, dt, n):
    """STOP predicts the current pose at every step."""
    out = rollout(pose, STOP, dt, n).poses
    assert out == (pose,) * n
    assert len(out) == n


@given(poses(), st.floats(-0.5, 0.5), dts(), st.integers(1, 40))
def test_straight_line_closed_form(pose, v, dt, n):
    """omega = 0: x_k = x + k v cos(theta) dt, y_k likewise, heading unchanged."""
    out = rollout(pose, Command(v, 0.0), dt, n).poses
    for k, p in enumerate(out, start=1):
        assert p.x == pytest.approx(pose.x + k * v * math.cos(pose.theta) * dt, abs=1e-9)
        assert p.y == pytest.approx(pose.y + k * v * math.sin(pose.theta) * dt, abs=1e-9)
        assert p.theta == pose.theta


@given(poses(), st.floats(-1.5, 1.5), dts(), st.integers(1, 40))
def test_pure_rotation_closed_form(pose, w, dt, n):
    """v = 0: the position never moves and theta_k = theta + k omega dt."""
    out = rollout(pose, Command(0.0, w), dt, n).poses
    for k, p in enumerate(out, start=1):
        assert (p.x, p.y) == (pose.x, pose.y)
        assert p.theta == pytest.approx(pose.theta + k * w * dt, abs=1e-9)


@given(angles(), st.floats(0.05, 0.5), dts(), st.integers(1, 40))
def test_straight_travel_distance(theta, v, dt, n):
    """A straight rollout covers exactly k v dt after k steps."""
    pose = Pose(2.0, 2.0, theta)
    for k, p in enumerate(rollout(pose, Command(v, 0.0), dt, n).poses, start=1):
        assert math.dist((p.x, p.y), (2.0, 2.0)) == pytest.approx(k * v * dt, abs=1e-9)


def test_quarter_turn_example():
    """A turn in place by pi/2 over 10 steps of 0.1 s at omega = pi/2 ends facing +y."""
    out = rollout(Pose(1.0, 1.0, 0.0), Command(0.0, math.pi / 2), 0.1, 10).poses
    assert out[-1].theta == pytest.approx(math.pi / 2)
    assert (out[-1].x, out[-1].y) == (1.0, 1.0)


def test_step_example():
    """One step east at 0.25 m/s for 0.1 s moves 0.025 m along x."""
    assert step(Pose(1.0, 2.0, 0.0), Command(0.25, 0.5), 0.1) == pytest.approx((1.025, 2.0, 0.05))


@given(poses(), commands(), dts(), st.integers(1, 20))
def test_rollout_returns_an_immutable_track(pose, cmd, dt, n):
    """The (cached) result is a Track of tuples of floats; it cannot be modified."""
    out = rollout(pose, cmd, dt, n)
    assert all(type(c) is tuple and len(c) == n for c in out)
    with pytest.raises(TypeError):
        out.xs[0] = 0.0  # type: ignore[index]
    with pytest.raises(AttributeError):
        out.xs = ()  # type: ignore[misc]


@given(poses(), commands(), dts(), st.integers(1, 20))
def test_rollout_cache_returns_equal_results(pose, cmd, dt, n):
    """Repeated calls return the same value (the cache does not change results)."""
    first = rollout(pose, cmd, dt, n)
    assert rollout(Pose(*pose), Command(*cmd), dt, n) == first
    assert first.poses == _stepped(pose, cmd, dt, n)


def test_rollout_cache_does_not_leak_plain_tuples():
    """Asking with a Pose always yields Poses, whatever was asked before."""
    xyz = (1.234567, 0.5, 0.25)
    rollout(xyz, STOP, 0.1, 2)  # type: ignore[arg-type]  # a caller ignoring the type hint
    assert all(type(p) is Pose for p in rollout(Pose(*xyz), STOP, 0.1, 2).poses)
