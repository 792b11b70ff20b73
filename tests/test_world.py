"""sim.world: initial poses and their perturbation, bodies turning decisions into commands, arrival."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sa_rules.common import Action, ArmState
from sa_rules.geometry import wrap_angle
from sa_rules.motion import STOP, Command, Pose
from sim.controller import track
from sim.scenario import load_scenario, parse_scenario
from sim.trial import trial_rng
from sim.world import World

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
S2 = load_scenario(SCENARIOS / "s2_intersection.yaml")
S3 = load_scenario(SCENARIOS / "s3_blocked_path.yaml")
ALL = {p.stem: load_scenario(p) for p in sorted(SCENARIOS.glob("*.yaml"))}

TEMPLATE = """
name: t
title: test
timeout_s: 20
d_min_m: 0.5
horizon_s: 1.5
perturbation: {{position_m: {pos}, heading_rad: {head}}}
zone: {{center: [2.0, 2.0], length_m: 1.0, width_m: 1.0}}
robots:
  - id: a
    start: {{x_m: 0.5, y_m: 2.0, heading_deg: 180}}
    goal: [3.5, 2.0]
    waypoints: [[1.0, 2.0], [3.5, 2.0]]
  - id: b
    start: {{x_m: 2.0, y_m: 0.5, heading_deg: 90}}
    goal: [2.0, 3.5]
    waypoints: [[2.0, 3.5]]
"""


def _scenario(pos: float = 0.0, head: float = 0.0):
    return parse_scenario(TEMPLATE.format(pos=pos, head=head))


def _world(scenario=S2, seed: int = 0, trial: int = 0) -> World:
    return World(scenario, trial_rng(seed, trial))


def _body(world: World, rid: str):
    return next(b for b in world.bodies if b.id == rid)


# --- initial poses ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(ALL))
def test_same_seed_same_initial_poses(name):
    """The same generator seed gives bit-identical initial poses."""
    a, b = _world(ALL[name], 7, 3), _world(ALL[name], 7, 3)
    assert [x.pose for x in a.bodies] == [x.pose for x in b.bodies]


@pytest.mark.parametrize("name", sorted(ALL))
def test_different_trials_different_initial_poses(name):
    """Another trial index perturbs the initial poses differently."""
    a, b = _world(ALL[name], 0, 0), _world(ALL[name], 0, 1)
    assert all(x.pose != y.pose for x, y in zip(a.bodies, b.bodies, strict=True))


@pytest.mark.parametrize("name", sorted(ALL))
@given(seed=st.integers(0, 2**32 - 1), trial=st.integers(0, 10_000))
def test_perturbation_within_bounds(name, seed, trial):
    """Initial poses lie within +-position_m (x and y) and +-heading_rad of the scenario start."""
    sc = ALL[name]
    p = sc.spec.perturbation
    for body, spec in zip(_world(sc, seed, trial).bodies, sc.spec.robots, strict=True):
        assert abs(body.pose.x - spec.start.x_m) <= p.position_m + 1e-12
        assert abs(body.pose.y - spec.start.y_m) <= p.position_m + 1e-12
        dth = wrap_angle(body.pose.theta - math.radians(spec.start.heading_deg))
        assert abs(dth) <= p.heading_rad + 1e-12
        assert -math.pi <= body.pose.theta <= math.pi


@given(st.floats(0.0, 0.3), st.floats(0.0, 1.0), st.integers(0, 1000))
def test_custom_perturbation_within_bounds(pos, head, seed):
    """A scenario's own perturbation bounds are respected too."""
    sc = _scenario(pos, head)
    for body, spec in zip(
        World(sc, np.random.default_rng(seed)).bodies, sc.spec.robots, strict=True
    ):
        assert abs(body.pose.x - spec.start.x_m) <= pos + 1e-12
        assert abs(body.pose.y - spec.start.y_m) <= pos + 1e-12
        assert (
            abs(wrap_angle(body.pose.theta - math.radians(spec.start.heading_deg))) <= head + 1e-12
        )


def test_zero_perturbation_is_the_start_pose():
    """With no perturbation the bodies start exactly at the scenario's start (heading wrapped)."""
    w = World(_scenario(0.0, 0.0), np.random.default_rng(1))
    assert _body(w, "a").pose == Pose(0.5, 2.0, wrap_angle(math.pi))
    assert _body(w, "b").pose == Pose(2.0, 0.5, math.pi / 2)


def test_bodies_start_on_default_path():
    """Bodies start on their default path (ending at the goal), index in scenario order, proceeding."""
    w = _world(S3)
    r1, r2 = w.bodies
    assert (r1.index, r2.index) == (1, 2)
    assert r2.path == [(3.6, 0.8)] and r2.wp == 0 and not r2.on_recovery
    assert r2.command == STOP and r2.action is Action.PROCEED and r2.arrived_s is None


def test_observe_reports_remaining_waypoints_and_arm():
    """observe() gives the remaining waypoints and shows the waiting arm during a wait."""
    w = World(_scenario(), np.random.default_rng(0))
    a = _body(w, "a")
    a.wp = 1
    o = a.observe()
    assert o.waypoints == [(3.5, 2.0)] and o.goal == (3.5, 2.0)
    assert o.arm is ArmState.SAFE_LOCOMOTION
    a.action = Action.WAIT
    assert a.observe().arm is ArmState.WAITING


# --- command_for ------------------------------------------------------------------------------


def test_yield_is_stop():
    """A yield decision requests zero and leaves the path alone."""
    b = _body(_world(S3), "r2")
    assert b.command_for(Action.YIELD) == STOP
    assert not b.on_recovery and b.wp == 0


def test_proceed_is_nominal_tracking():
    """Proceed tracks the active waypoint."""
    b = _body(_world(S2), "r1")
    assert b.command_for(Action.PROCEED) == track(b.pose, b.path[0], b.gains)


def test_wait_drives_to_waiting_point_then_stops():
    """Wait tracks the waiting point until within tolerance, then requests zero."""
    b = _body(_world(S2), "r1")  # starts at (0.4, 2.0); waiting point (0.9, 2.0)
    cmd = b.command_for(Action.WAIT)
    assert cmd == track(b.pose, b.spec.waiting_point, b.gains) and cmd.v > 0.0
    b.pose = Pose(0.9 - 0.5 * b.gains.waypoint_tolerance_m, 2.0, 0.0)
    assert b.command_for(Action.WAIT) == STOP
    b.pose = Pose(*b.spec.waiting_point, 1.0)
    assert b.command_for(Action.WAIT) == STOP


def test_wait_without_waiting_point_is_stop():
    """A robot with no waiting point holds where it is."""
    b = _body(World(_scenario(), np.random.default_rng(0)), "a")
    assert b.spec.waiting_point is None
    assert b.command_for(Action.WAIT) == STOP


def test_wait_reaches_the_waiting_point_in_closed_loop():
    """Integrating the wait commands brings the robot to its waiting point, where it stops."""
    w = _world(S2)
    b = _body(w, "r1")
    for k in range(200):
        cmds = {x.id: (x.command_for(Action.WAIT) if x is b else STOP) for x in w.bodies}
        if cmds[b.id] == STOP:
            break
        w.step(cmds, {x.id: Action.WAIT for x in w.bodies}, (k + 1) * w.dt)
    assert math.dist((b.pose.x, b.pose.y), b.spec.waiting_point) <= b.gains.waypoint_tolerance_m
    assert b.command_for(Action.WAIT) == STOP


def test_recover_switches_to_recovery_path_once():
    """The first recover switches path (index reset); later ones keep the progress made."""
    w = _world(S3)
    b = _body(w, "r2")
    cmd = b.command_for(Action.RECOVER)
    assert b.on_recovery and b.path == b.spec.recovery and b.wp == 0
    assert cmd == track(b.pose, b.spec.recovery[0], b.gains)
    b.pose = Pose(*b.spec.recovery[0], 0.0)  # reach the first recovery waypoint
    w.step({x.id: STOP for x in w.bodies}, {x.id: Action.RECOVER for x in w.bodies}, w.dt)
    assert b.wp == 1  # the step advanced past the reached waypoint
    b.command_for(Action.RECOVER)
    b.command_for(Action.PROCEED)
    assert b.on_recovery and b.path == b.spec.recovery and b.wp == 1


def test_recover_without_recovery_path_proceeds_on_default():
    """A robot without a recovery path keeps its default path and tracks it."""
    b = _body(_world(S3), "r1")
    cmd = b.command_for(Action.RECOVER)
    assert not b.on_recovery and b.path == b.spec.default_path
    assert cmd == track(b.pose, b.path[0], b.gains)


@pytest.mark.parametrize("action", list(Action))
def test_at_goal_every_action_is_stop(action):
    """Once arrived, every decision requests zero."""
    b = _body(_world(S3), "r2")
    b.arrived_s = 1.0
    assert b.command_for(action) == STOP
    assert b.nominal() == STOP


# --- stepping and arrival ---------------------------------------------------------------------


def test_step_integrates_wraps_and_records():
    """step() integrates the unicycle, wraps theta, and records command and action."""
    w = _world(S2)
    r1, r2 = w.bodies
    r1.pose = Pose(1.0, 2.0, math.pi - 0.01)
    w.step({"r1": Command(0.25, 1.0), "r2": STOP}, {"r1": Action.PROCEED, "r2": Action.YIELD}, 0.1)
    assert r1.pose.x == pytest.approx(1.0 + 0.025 * math.cos(math.pi - 0.01))
    assert r1.pose.theta == pytest.approx(-math.pi + 0.09)
    assert r1.command == Command(0.25, 1.0) and r1.action is Action.PROCEED
    assert r2.command == STOP and r2.action is Action.YIELD


def test_arrival_sets_arrived_s_and_stops():
    """Stepping into the goal tolerance on the last waypoint sets arrived_s = t_next and STOP."""
    w = _world(S2)
    r1 = _body(w, "r1")
    r1.pose = Pose(3.6 - 0.07, 2.0, 0.0)
    w.step({"r1": Command(0.25, 0.0), "r2": STOP}, {"r1": Action.PROCEED, "r2": Action.YIELD}, 4.2)
    assert r1.at_goal and r1.arrived_s == 4.2
    assert r1.command == STOP
    assert _body(w, "r2").arrived_s is None
    w.step({"r1": STOP, "r2": STOP}, {"r1": Action.YIELD, "r2": Action.YIELD}, 4.3)
    assert r1.arrived_s == 4.2  # arrival is recorded once


def test_no_arrival_before_the_last_waypoint():
    """Standing on the goal while an earlier waypoint is active is not arrival."""
    w = _world(S3)
    r2 = _body(w, "r2")
    r2.command_for(Action.RECOVER)  # recovery path, index 0 of 5
    r2.pose = Pose(3.6, 0.8, 0.0)
    w.step({"r1": STOP, "r2": STOP}, {"r1": Action.YIELD, "r2": Action.RECOVER}, 0.1)
    assert not r2.at_goal


def test_proceeding_alone_arrives():
    """Driving one robot with its nominal commands reaches the goal and records the time."""
    w = _world(S2)
    r1 = _body(w, "r1")
    k = 0
    while not r1.at_goal and k < 400:
        cmds = {b.id: (b.command_for(Action.PROCEED) if b is r1 else STOP) for b in w.bodies}
        k += 1
        w.step(cmds, {b.id: Action.PROCEED for b in w.bodies}, k * w.dt)
    assert r1.at_goal and r1.arrived_s == pytest.approx(k * w.dt)
    assert (
        math.dist((r1.pose.x, r1.pose.y), r1.spec.goal)
        <= w.scenario.spec.controller.goal_tolerance_m
    )
