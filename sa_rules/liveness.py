"""Liveness: who waits for whom, the deadlocks that makes, and the engine's memory across ticks.

Each tick ends with a **wait-for graph**: an edge i → j when robot i was held (a ``wait`` or
``yield`` decision, or a safety stop) because of robot j — the robot its deciding rule held it
back for (:attr:`~sa_rules.comprehension.Evaluation.held_by`), or the robot the safety filter
stopped it for. Two kinds of **deadlock** are detected:

* ``cycle``: a cycle in the graph. Only held robots have edges, so every member is held, each
  by the next; nobody in it can move until one of them gives way. Seen the tick after it
  forms.
* ``no progress``: no robot's remaining route has become ``PROGRESS_M`` shorter than it ever
  was (on its current path) for the deadlock time, while not every robot has arrived; every
  robot still driving is a member. The backstop for stalls no graph shows (a robot held by
  an obstacle, a robot that waits for nobody).

The next tick's rules read them as facts (``self.in_deadlock``, ``deadlock.*``, ``self.
blocked_by``, ``self.blocking``, ``self.held_s``); :class:`Coordinator` carries them, and the
rule latches, from one tick to the next, and keeps a log of every deadlock (when, who, kind,
and what ended it) for the trial record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from sa_rules.comprehension import HOLDING, Evaluation, evaluate
from sa_rules.errors import SaRulesError
from sa_rules.facts import DEADLOCK_FACTS, HELD_FACTS
from sa_rules.geometry import polyline_length
from sa_rules.motion import Command, new_tuple
from sa_rules.perception import perceive, route_of
from sa_rules.projection import project
from sa_rules.rules import RuleSet
from sa_rules.safety import Verdict
from sa_rules.state import (
    Deadlock,
    LivenessState,
    RobotObservation,
    Site,
    SituationState,
    WaitEdge,
)

PROGRESS_M = 0.05
"""A robot makes progress when its remaining route becomes this much shorter than ever."""
MAX_LOGGED = 20
"""Deadlocks kept in a trial record (all are counted)."""


def cycles(edges: list[WaitEdge], order: list[str]) -> list[tuple[str, ...]]:
    """The strongly connected components of the graph with more than one robot, each in
    ``order`` (Tarjan's algorithm; a graph of a handful of robots)."""
    succ: dict[str, list[str]] = {}
    for e in edges:
        succ.setdefault(e.waiter, []).append(e.holder)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[tuple[str, ...]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in succ.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(tuple(r for r in order if r in comp))

    for v in order:
        if v in succ and v not in index:
            visit(v)
    return out


@dataclass
class Episode:
    """One deadlock, from detection to its end, for the trial record."""

    kind: str
    members: tuple[str, ...]
    t_s: float
    resolved_s: float | None = None
    resolved_by: list[str] = field(default_factory=list)
    """What ended it: ``robot: action (rule)`` of each member that was not held when it ended,
    or ``robot: progress`` for a stall that ended by a robot's progress."""

    def record(self) -> dict[str, Any]:
        return {
            "t_s": round(self.t_s, 6),
            "kind": self.kind,
            "members": list(self.members),
            "resolved_s": None if self.resolved_s is None else round(self.resolved_s, 6),
            "resolved_by": self.resolved_by,
        }


class Coordinator:
    """The engine from one tick to the next: perceive, project and evaluate the robots'
    observations, carrying the rule latches and the wait-for graph.

    A driver (the simulator's trial, a ROS link) calls, each tick, :meth:`progress` with the
    robots' remaining routes, :meth:`decide`, then — once the safety filter has answered —
    :meth:`settle`.
    """

    def __init__(self, rules: RuleSet, site: Site, ids: list[str], deadlock_s: float) -> None:
        require_fit(rules, ids)
        self.rules, self.site, self.ids = rules, site, ids
        self.dt = site.dt_s
        s = rules.deadlock_s or deadlock_s
        self.deadlock_ticks = round(s / self.dt) if math.isfinite(s) else None
        self.projecting = rules.uses_projection
        self.reads_queue, self.reads_liveness = rules.reads_queue, rules.reads_liveness
        self.relations = rules.reads_queue or len(ids) > 2
        """Whether perception works out who would park in whose way (the queue needs it)."""
        self.latches: dict[str, str | None] = {}
        self.edges: list[WaitEdge] = []
        self.held: dict[str, int] = {}
        """Ticks each robot has been held without a break."""
        self.best: dict[tuple[str, bool], float] = {}
        """Per robot and path (default, recovery): the shortest remaining route so far."""
        self.progress_tick = 0
        """The last tick after which some robot had made progress."""
        self.stalled: Episode | None = None
        self.episodes: list[Episode] = []
        self.open: dict[tuple[str, ...], Episode] = {}
        """The cycles found at the last tick, by members."""
        self.detected = self.resolved = 0
        self._live: tuple[tuple, LivenessState] | None = None
        self.reads_time = bool(rules.reads & HELD_FACTS)
        """Whether the rules read a fact that changes while everything stands still."""
        self.reads_stall = bool(rules.reads & DEADLOCK_FACTS)
        """Whether they read deadlocks (which a stall not yet detected will change)."""

    # -- each tick ----------------------------------------------------------------------------

    def progress(self, tick: int, remaining: dict[tuple[str, bool], float]) -> None:
        """Remaining route of each robot still driving, keyed by (id, on recovery path), after
        ``tick`` ticks; a ``tick`` past ticks not computed (fast-forward) counts them too."""
        best = self.best
        moved = None
        for key, r in remaining.items():
            if key not in best:
                best[key] = r
            elif r < best[key] - PROGRESS_M:
                best[key] = r
                self.progress_tick = tick
                moved = moved or key[0]
        if self.stalled is not None and moved is not None:
            self._close(self.stalled, tick * self.dt, [f"{moved}: progress"])
            self.stalled = None
        n = self.deadlock_ticks
        if self.stalled is None and n is not None and remaining and tick - self.progress_tick >= n:
            members = tuple(r for r in self.ids if any(k[0] == r for k in remaining))
            self.stalled = self._open("no progress", members, (self.progress_tick + n) * self.dt)

    def restart(self, rid: str, tick: int) -> None:
        """Robot ``rid`` starts a new route after ``tick`` ticks (a shift's next leg): its
        progress is measured on the new one, and the new start counts as progress."""
        for key in [k for k in self.best if k[0] == rid]:
            del self.best[key]
        self.progress_tick = max(self.progress_tick, tick)

    def decide(
        self,
        t_s: float,
        observations: list[RobotObservation],
        nominal: dict[str, Command],
        intended: dict[str, Command],
        *,
        explain: bool = False,
    ) -> tuple[SituationState, dict[str, Evaluation]]:
        """This tick's state (projected when the rules need it or when explaining) and every
        robot's evaluation; the latches move on."""
        site = self.site
        live = None
        if explain or self.reads_liveness:
            fresh = explain or self.reads_time
            if self.edges or self.stalled is not None or self.open or (self.held and fresh):
                live = self.liveness_state(fresh)
        relations = explain or self.relations
        state = perceive(t_s, observations, site, relations=relations, liveness=live)
        if explain or self.projecting:
            state = project(state, nominal, site, intended)
        evals = evaluate(self.rules, state, self.latches, explain=explain, site=site)
        self.latches = {rid: e.latch for rid, e in evals.items()}
        return state, evals

    def settle(
        self,
        t_s: float,
        state: SituationState,
        evals: dict[str, Evaluation],
        verdicts: dict[str, Verdict],
    ) -> None:
        """The wait-for graph of the tick just decided (at ``t_s``), and the cycles in it."""
        edges: list[WaitEdge] = []
        held = self.held
        robots = state.robots
        for rid, e in evals.items():
            v = verdicts[rid]
            holding = e.decision.action in HOLDING
            if not (holding or v.intervened) or robots[rid].at_goal:
                if held:
                    held.pop(rid, None)
                continue
            held[rid] = held.get(rid, 0) + 1
            if holding and e.held_by:
                cause = e.decision.rule or "(default)"
                for o in e.held_by:
                    edges.append(new_tuple(WaitEdge, (rid, o, cause)))
            if v.intervened and v.reason == "robot" and v.against not in e.held_by:
                edges.append(new_tuple(WaitEdge, (rid, v.against, "safety filter")))
        if edges == self.edges:  # the same graph: the same cycles, still going on
            return
        self.edges = edges
        found = cycles(edges, self.ids) if len(edges) > 1 else []
        if not found and not self.open:
            return
        still = {}
        for members in found:
            ep = self.open.pop(members, None) or self._open("cycle", members, t_s)
            still[members] = ep
        for members, ep in self.open.items():  # ended this tick
            how = [
                f"{m}: {evals[m].decision.action.value} ({evals[m].decision.rule or 'default'})"
                for m in members
                if m in evals and m not in held
            ]
            self._close(ep, t_s, how or ["graph changed"])
        self.open = still

    # -- reading the memory -------------------------------------------------------------------

    def liveness_state(self, fresh: bool = True) -> LivenessState:
        """The memory as the next tick's rules read it. Not ``fresh``: the last one made, if
        the graph and the deadlocks are as they were then (only its held times are old, and
        a rule set that reads those asks for a fresh one)."""
        key = (self.edges, tuple(self.open), self.stalled)
        if not fresh and self._live is not None and self._live[0] == key:
            return self._live[1]
        deadlocks = [Deadlock(ep.members, ep.kind, ep.t_s) for ep in self.open.values()]
        if self.stalled is not None:
            deadlocks.append(Deadlock(self.stalled.members, "no progress", self.stalled.t_s))
        holders: dict[str, list[str]] = {}
        blocking: dict[str, int] = {}
        for e in self.edges:
            holders.setdefault(e.waiter, []).append(e.holder)
            blocking[e.holder] = blocking.get(e.holder, 0) + 1
        membership: dict[str, Deadlock] = {}
        for d in deadlocks:
            for m in d.members:
                membership.setdefault(m, d)
        live = LivenessState.build(
            {
                "edges": self.edges,
                "held_s": {rid: n * self.dt for rid, n in self.held.items()},
                "deadlocks": deadlocks,
                "holders": holders,
                "blocking": blocking,
                "membership": membership,
            }
        )
        self._live = (key, live)
        return live

    def key(self, tick: int) -> tuple:
        """What of the memory the next tick reads (for fast-forward: a tick that leaves it and
        the world unchanged is a fixed point). While the rules read a fact that changes as
        time passes — ``held_s``, or a stall not yet detected — no tick is."""
        if self.reads_time or (self.reads_stall and self.stalled is None):
            return (tick,)
        return (tuple(self.edges), tuple(self.open), self.stalled is not None)

    def summary(self) -> dict[str, Any]:
        """The trial record's deadlock fields."""
        first = min((ep.t_s for ep in self.episodes), default=None)
        return {
            "deadlock_at_s": None if first is None else round(first, 6),
            "deadlocks_detected": self.detected,
            "deadlocks_resolved": self.resolved,
            "deadlocks": [ep.record() for ep in self.episodes[:MAX_LOGGED]],
        }

    def _open(self, kind: str, members: tuple[str, ...], t_s: float) -> Episode:
        ep = Episode(kind, members, t_s)
        self.episodes.append(ep)
        self.detected += 1
        return ep

    def _close(self, ep: Episode, t_s: float, how: list[str]) -> None:
        ep.resolved_s, ep.resolved_by = t_s, how
        self.resolved += 1


def require_fit(rules: RuleSet, ids: list[str]) -> None:
    """Refuse more robots than the rule set tells apart (its ``max_robots``)."""
    if rules.max_robots is not None and len(ids) > rules.max_robots:
        raise SaRulesError(
            f"the rule set '{rules.name}' tells at most {rules.max_robots} robots apart, "
            f"but the scenario has {len(ids)} ({', '.join(ids)})",
            file=rules.source,
            field="max_robots",
        )


def remaining_routes(observations: list[RobotObservation]) -> dict[tuple[str, bool], float]:
    """Each driving robot's remaining route length, keyed by (id, on recovery path)."""
    return {
        (o.id, o.on_recovery): polyline_length(route_of(o)) for o in observations if not o.at_goal
    }
