"""The solvability oracle: is there *some* coordination that solves a layout?

It tries the simplest one there is: the robots drive one at a time, in some order. The robot
whose turn it is drives its default route — or, where an obstacle blocks the default route, its
recovery path, drawn or else planned (:mod:`sa_rules.planning`) — while every other robot
stands still: at its goal if its turn has been, at its start if not. An order solves the layout
when each robot in turn reaches its goal with no safety stop (the same filter as every trial)
and never inside the shared zone together with a standing robot, and the turns together end
within the timeout.

So the oracle is a *sufficient* test, not a complete one: a layout it solves is solvable; one
it does not ("not shown solvable") may still be solvable by a cleverer coordination (robots
moving at once, a detour closer to the obstacles than a plan goes), and it is reported apart,
never counted against a rule set. Each robot's turn depends only on which robots are already
at their goals, so the oracle simulates every (robot, robots done) pair once — N·2^(N−1)
single-robot runs, 4 for two robots and 32 for four — and finds the fastest order by dynamic
programming over the sets of robots done. The fastest order's time is the reference for a rule
set's efficiency.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from sa_rules.common import Action
from sa_rules.motion import STOP, Pose
from sa_rules.planning import blocking
from sa_rules.safety import filter_command
from sim.scenario import Perturbation, Scenario
from sim.world import World


@dataclass(frozen=True)
class Turn:
    """One robot's drive with a given set of robots already at their goals."""

    ok: bool
    time_s: float
    why: str | None = None


@dataclass(frozen=True)
class OracleVerdict:
    solvable: bool
    time_s: float | None
    """The fastest order's completion time (None when not shown solvable)."""
    order: tuple[str, ...] | None
    why: str | None = None
    """When not shown solvable: what stopped the first robot that could not drive."""

    def to_json(self) -> dict:
        return {
            "solvable": self.solvable,
            "time_s": self.time_s,
            "order": list(self.order) if self.order else None,
            "why": self.why,
        }


def solve(scenario: Scenario) -> OracleVerdict:
    """The fastest one-at-a-time order that solves ``scenario``, if there is one."""
    spec = scenario.spec
    ids = [r.id for r in spec.robots]
    n = len(ids)
    exact = Scenario(
        spec.model_copy(update={"perturbation": Perturbation(position_m=0.0, heading_rad=0.0)}),
        scenario.source,
        scenario.sha256,
        scenario.map,
        scenario.waiting,
    )
    best: dict[frozenset[int], tuple[float, tuple[int, ...]]] = {frozenset(): (0.0, ())}
    first_failure: str | None = None
    for size in range(1, n + 1):
        for members in combinations(range(n), size):
            done_after = frozenset(members)
            for k in members:
                before = done_after - {k}
                if before not in best:
                    continue
                turn = drive(exact, k, before)
                t0, order = best[before]
                if not turn.ok:
                    first_failure = first_failure or f"{ids[k]}{_after(order, ids)}: {turn.why}"
                    continue
                t = round(t0 + turn.time_s, 6)
                if t <= spec.timeout_s + 1e-9 and (
                    done_after not in best or t < best[done_after][0]
                ):
                    best[done_after] = (t, (*order, k))
    everyone = frozenset(range(n))
    if everyone not in best:
        return OracleVerdict(False, None, None, first_failure or "no order ends within the timeout")
    t, order = best[everyone]
    return OracleVerdict(True, t, tuple(ids[k] for k in order))


def _after(order: tuple[int, ...], ids: list[str]) -> str:
    return f" (after {', '.join(ids[k] for k in order)})" if order else " (first)"


def drive(scenario: Scenario, k: int, done: frozenset[int]) -> Turn:
    """Robot ``k`` drives alone; the robots in ``done`` stand at their goals, the rest at their
    starts. Ends at the first safety stop or zone conflict, which fail the turn."""
    spec, site = scenario.spec, scenario.site
    world = World(scenario, np.random.default_rng(0))  # no perturbation: the rng is not read
    for j in done:
        b = world.bodies[j]
        b.pose = Pose(b.spec.goal[0], b.spec.goal[1], b.pose.theta)
        b.wp, b.arrived_s = len(b.path) - 1, 0.0
    me = world.bodies[k]
    others = [b for b in world.bodies if b is not me]
    parked = [(b.id, b.pose, STOP) for b in others]
    standing: dict[int, str] = {}  # per zone: the first robot standing in it
    for b in others:
        z = site.zone_at(b.pose.x, b.pose.y)
        if z >= 0:
            standing.setdefault(z, b.id)
    blocked = blocking(site, [(me.pose.x, me.pose.y), *me.path[me.wp :]])
    action = Action.RECOVER if blocked and me.has_recovery() else Action.PROCEED
    actions = {b.id: Action.YIELD for b in others}
    actions[me.id] = action
    commands = {b.id: STOP for b in others}
    n_ticks = round(spec.timeout_s / spec.dt_s)
    for tick in range(n_ticks):
        if standing:
            z = site.zone_at(me.pose.x, me.pose.y)
            if z in standing:
                what = f"zone '{site.shared_zones[z].id}'" if site.multi_zone else "the zone"
                return Turn(
                    False, tick * spec.dt_s, f"inside {what} with {standing[z]} standing in it"
                )
        requested = me.command_for(action)
        verdict = filter_command(me.pose, requested, parked, site)
        if verdict.intervened:
            return Turn(False, tick * spec.dt_s, f"stopped by the filter ({verdict.render()})")
        commands[me.id] = requested
        world.step(commands, actions, (tick + 1) * spec.dt_s)
        if me.at_goal:
            return Turn(True, round((tick + 1) * spec.dt_s, 6))
    return Turn(False, spec.timeout_s, f"not at its goal within {spec.timeout_s:g} s")
