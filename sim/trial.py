"""One trial: the tick pipeline, in the one place that knows the order of the stages."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sa_rules.common import Action
from sa_rules.comprehension import Evaluation
from sa_rules.geometry import nearest_on_polyline
from sa_rules.liveness import Coordinator
from sa_rules.motion import STOP, Command, Pose
from sa_rules.perception import route_of
from sa_rules.planning import Plan
from sa_rules.rules import RuleSet
from sa_rules.safety import Verdict, filter_command
from sa_rules.state import Deadlock, RobotObservation, Site, SituationState, WaitEdge
from sim.metrics import Metrics
from sim.scenario import Scenario
from sim.world import Body, World

_WAIT, _BACK_OFF = Action.WAIT, Action.BACK_OFF


def trial_rng(seed: int, trial: int) -> np.random.Generator:
    """The trial's own generator, derived from (base seed, trial index) and nothing else."""
    return np.random.default_rng([seed, trial])


@dataclass(frozen=True)
class Tick:
    """Everything one tick computed, handed to an observer (tracing, plotting)."""

    tick: int
    state: SituationState
    nominal: dict[str, Command]
    evaluations: dict[str, Evaluation]
    requested: dict[str, Command]
    verdicts: dict[str, Verdict]
    poses: dict[str, Pose]
    """Every robot's pose after the tick's simulation step."""
    detours: dict[str, Plan] = field(default_factory=dict)
    """The planned detour (or the reason there is none) of each robot that has one."""
    waits: tuple[WaitEdge, ...] = ()
    """The wait-for graph this tick's decisions and verdicts made."""
    deadlocks: tuple[Deadlock, ...] = ()
    """The deadlocks in it, and a stall if one is going on."""


def control(
    coordinator: Coordinator,
    bodies: Sequence[Body],
    t_s: float,
    observations: list[RobotObservation] | None = None,
    *,
    explain: bool = False,
    filter_site: Site | None = None,
) -> tuple[
    SituationState,
    dict[str, Command],
    dict[str, Evaluation],
    dict[str, Command],
    dict[str, Verdict],
]:
    """The deciding half of a tick, for the simulator and for a robot link alike: observe,
    perceive, project, evaluate, turn decisions into commands, filter them, and settle the
    wait-for graph. Returns (state, nominal, evaluations, requested, verdicts). ``filter_site``:
    the site the safety filter reasons on, when it needs a larger margin than the engine's
    (a coordinator that sees the world late, :mod:`sim.faults`)."""
    site = coordinator.site
    fsite = site if filter_site is None else filter_site
    obs = [b.observe() for b in bodies] if observations is None else observations
    nominal: dict[str, Command] = {}
    intended: dict[str, Command] = {}
    projecting = explain or coordinator.projecting
    for b in bodies:  # (a loop, not two comprehensions: each is a call)
        cmd = nominal[b.id] = b.nominal()
        if projecting:
            intended[b.id] = b.intent(cmd)
    if not projecting:
        intended = nominal
    state, evals = coordinator.decide(t_s, obs, nominal, intended, explain=explain)
    if state.robot_zone is not None:  # of several zones: each waits for its own
        for b in bodies:
            b.zone_id = state.robot_zone[b.id].id
    requested = {}
    for b in bodies:
        e = evals[b.id]
        action = e.decision.action
        if action is not _BACK_OFF and action is not _WAIT:
            requested[b.id] = b.command_for(action, nominal[b.id])
            continue
        away = _away(state, coordinator.edges, b.id) if action is _BACK_OFF else ()
        # a waiting robot stops short of the routes of those it waits for (worked out only if
        # it drives to where it waits)
        clear_of = (
            (route_of(state.robots[o]) for o in e.held_by) if e.held_by and action is _WAIT else ()
        )

        # A robot getting out of the way (backing off, or driving to where it waits) goes only
        # where it is free: not toward another robot, moving as intended or standing (asked
        # only of a move: a robot waiting where it waits requests a stop).
        def free(pose: Pose, cmd: Command, b: Body = b) -> bool:
            others = [(o.id, o.pose, intended[o.id]) for o in bodies if o is not b]
            return not filter_command(pose, cmd, others, fsite).intervened

        cmd = b.command_for(action, nominal[b.id], away, clear_of, free)
        requested[b.id] = cmd if cmd == STOP or free(b.pose, cmd) else STOP
    verdicts = {}
    for b in bodies:
        others = [(o.id, o.pose, requested[o.id]) for o in bodies if o is not b]
        verdicts[b.id] = filter_command(b.pose, requested[b.id], others, fsite)
    coordinator.settle(t_s, state, evals, verdicts)
    return state, nominal, evals, requested, verdicts


def _away(
    state: SituationState, edges: list[WaitEdge], rid: str
) -> tuple[tuple[float, float], ...]:
    """What a robot backing off leaves: of each robot it held up last tick, the point of its
    route nearest to this one (or, standing on that route, the robot itself)."""
    me = state.robots[rid].pose
    out = []
    for e in edges:
        if e.holder != rid:
            continue
        w = state.robots[e.waiter]
        px, py = nearest_on_polyline(me.x, me.y, route_of(w))
        if math.hypot(me.x - px, me.y - py) < 1e-6:
            px, py = w.pose.x, w.pose.y
        out.append((px, py))
    return tuple(out)


def run_trial(
    scenario: Scenario,
    rules: RuleSet,
    seed: int = 0,
    trial: int = 0,
    *,
    observer: Callable[[Tick], None] | None = None,
    fast_forward: bool = True,
) -> dict[str, Any]:
    """Run one trial to completion or timeout and return its record.

    A tick is a function of the trial's dynamic state (poses, commands, actions, path progress,
    latches, the wait-for graph, safety-stop flags) and of nothing else, time included. So
    when a tick leaves that state exactly as it found it (the robots are standing still:
    waiting behind an occupied zone, stopped for good by the filter), every later tick would
    repeat it, and with ``fast_forward`` the remaining ticks are counted in one go instead of
    computed. The record is the same either way (a test runs every shipped cell both ways); an
    ``observer`` sees every tick, so it turns fast-forwarding off.
    """
    spec = scenario.spec
    world = World(scenario, trial_rng(seed, trial))
    initial = {
        b.id: [round(b.pose.x, 6), round(b.pose.y, 6), round(b.pose.theta, 6)] for b in world.bodies
    }
    ids = [b.id for b in world.bodies]
    coordinator = Coordinator(rules, scenario.site, ids, spec.deadlock_s)
    metrics = Metrics(ids, spec.dt_s, spec.stop_hold_s, scenario.site.zone_capacity)
    metrics.distance([(b.pose.x, b.pose.y) for b in world.bodies])
    coordinator.progress(0, _remaining(world))
    n_ticks = round(spec.timeout_s / spec.dt_s)
    explain = observer is not None
    fast_forward = fast_forward and not explain
    bodies = world.bodies
    tick = 0
    before = None  # the dynamic state this tick starts from, when it may be a fixed point
    while tick < n_ticks and not world.arrived:
        t = tick * spec.dt_s
        state, nominal, evals, requested, verdicts = control(
            coordinator, bodies, t, explain=explain
        )
        metrics.update(state, evals, verdicts)
        # what this tick's decisions made of the wait-for graph (as a robot link sees it too)
        live = coordinator.liveness_state() if observer is not None else None
        commands, actions = {}, {}
        for b in bodies:
            commands[b.id], actions[b.id] = verdicts[b.id].command, evals[b.id].decision.action
        world.step(commands, actions, (tick + 1) * spec.dt_s)
        metrics.distance([(b.pose.x, b.pose.y) for b in bodies])
        coordinator.progress(tick + 1, _remaining(world))
        if observer is not None and live is not None:  # live is None without an observer
            poses = {b.id: b.pose for b in world.bodies}
            detours = {b.id: b.detour for b in bodies if b.detour is not None}
            observer(
                Tick(
                    tick, state, nominal, evals, requested, verdicts, poses, detours,
                    tuple(live.edges), tuple(live.deadlocks),
                )
            )  # fmt: skip
        tick += 1
        # Only a tick in which no robot moved can have left the state as it found it.
        if fast_forward and set(commands.values()) == {STOP}:
            after = _dynamic_state(world, coordinator, metrics, tick)
            if after == before and tick < n_ticks:
                metrics.update(state, evals, verdicts, ticks=n_ticks - tick)
                tick = n_ticks
                coordinator.progress(tick, _remaining(world))
            before = after
        else:
            before = None
    return _record(scenario, rules, seed, trial, world, metrics, coordinator, initial, tick)


def _remaining(world: World) -> dict[tuple[str, bool], float]:
    return {
        (b.id, b.on_recovery): b.remaining_m() for b in world.bodies if b.arrived_s is None
    }  # (not b.at_goal, inlined)


def _dynamic_state(world: World, coordinator: Coordinator, metrics: Metrics, tick: int) -> tuple:
    """Everything a tick reads that can change from one tick to the next."""
    return (
        [
            (b.pose, b.command, b.action, b.wp, b.on_recovery, b.at_goal, b.hold)
            for b in world.bodies
        ],
        coordinator.latches,
        coordinator.key(tick),
        [t.stopping for t in metrics.robots.values()],
    )


def _record(
    scenario, rules, seed, trial, world, metrics, coordinator, initial, ticks
) -> dict[str, Any]:
    spec = scenario.spec
    success = all(b.at_goal for b in world.bodies)
    time_s = max(b.arrived_s for b in world.bodies) if success else spec.timeout_s
    robots = {}
    for b in world.bodies:
        t = metrics.robots[b.id]
        robots[b.id] = {
            "arrived": b.at_goal,
            "arrival_s": None if b.arrived_s is None else round(b.arrived_s, 6),
            "path": "recovery" if b.on_recovery else "default",
            "final_pose": [round(b.pose.x, 6), round(b.pose.y, 6), round(b.pose.theta, 6)],
            "initial_pose": initial[b.id],
            "last_action": t.last_action,
            "last_rule": t.last_rule,
            "stopped_s": round(t.stopped_ticks * spec.dt_s, 6),
            "stop_events": t.stop_events,
            "stops": metrics.stops(b.id),
            "action_s": {a: round(n * spec.dt_s, 6) for a, n in sorted(t.action_ticks.items())},
            "rule_ticks": dict(sorted(t.rule_ticks.items())),
        }
    return {
        "scenario": scenario.name,
        "method": rules.name,
        "seed": seed,
        "trial": trial,
        "success": success,
        "time_s": round(time_s, 6),
        "min_distance_m": round(metrics.min_distance, 6),
        "stop_events": sum(len(r["stop_events"]) for r in robots.values()),
        "stopped_s": round(sum(r["stopped_s"] for r in robots.values()), 6),
        "stops": sum(r["stops"] for r in robots.values()),
        "conflict": int(metrics.conflict_at is not None),
        "conflict_at_s": _t(metrics.conflict_at),
        "conflict_reason": metrics.conflict_reason,
        "both_inside_at_s": _t(metrics.both_inside_at),
        "admitted_at_s": _t(metrics.admitted_at),
        **coordinator.summary(),
        "ticks": ticks,
        "robots": robots,
    }


def _t(t: float | None) -> float | None:
    return None if t is None else round(t, 6)
