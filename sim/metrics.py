"""Per-trial metrics, accumulated tick by tick.

Definitions (also in the README):

* **success** — every robot reached its goal before the timeout.
* **time_s** — the last robot's arrival time, or the timeout when the trial failed.
* **min_distance_m** — the smallest centre-to-centre distance between any two robots over the
  trial (initial poses included).
* **stop_events** — safety stop events: the number of times the safety filter *began*
  replacing a robot's non-zero requested command with zero (one event per uninterrupted run of
  interventions, per robot). ``stopped_s`` is the total robot-time spent under such
  interventions. A coordinated yield or wait requests zero itself and is never a safety stop.
* **stops** — safety stops as the paper counts them (Table I's ``Stops``): a stop is issued
  when the filter begins replacing a robot's command and re-issued every ``stop_hold_s`` (a
  scenario parameter) for as long as it goes on doing so, each issue counted; a stop event
  lasting ``d`` seconds counts ``ceil(d / stop_hold_s)``. It is a way of counting, not of
  filtering: the filter still decides every tick afresh.
* **deadlock_at_s** — the first time a deadlock was detected (:mod:`sa_rules.liveness`): a
  cycle in the wait-for graph, or no robot's progress for ``deadlock_s`` (the rule set's or the
  scenario's) while not every robot had arrived; a robot makes progress when its remaining
  route becomes ``PROGRESS_M`` shorter than it has ever been on its current path.
  ``deadlocks_detected`` / ``deadlocks_resolved`` count them and those that ended before the
  trial did; ``deadlocks`` lists the first 20 (when, kind, members, what ended them).
* **conflict** — 1 if at any tick more robots than the zone's capacity (1 unless the scenario
  says otherwise) were inside the shared zone at once, or were *admitted* to it at once (inside
  or approaching it while proceeding or recovering, i.e. without a yield, wait or back-off
  decision); else 0.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from sa_rules.common import Action
from sa_rules.comprehension import Evaluation
from sa_rules.safety import Verdict
from sa_rules.state import SituationState, ZoneState

ADMITTING = (Action.PROCEED, Action.RECOVER)
_NAME = {a: a.value for a in Action}


@dataclass
class RobotTally:
    def stops(self, dt: float, stop_hold_s: float) -> int:
        """One issue when each stop event begins and one more every ``stop_hold_s`` it lasts."""
        issues = (math.ceil(round(n * dt / stop_hold_s, 9)) for n in self.stop_event_ticks)
        return sum(max(1, k) for k in issues)  # an infinite hold: one issue per event

    stop_events: list[dict[str, Any]] = field(default_factory=list)
    """Every safety stop: when it began, when the robot was released (None: held to the end),
    and the filter's reason."""
    stop_event_ticks: list[int] = field(default_factory=list)
    """How many ticks each of ``stop_events`` lasted."""
    stopped_ticks: int = 0
    stopping: bool = False
    action_ticks: Counter = field(default_factory=Counter)
    rule_ticks: Counter = field(default_factory=Counter)
    last_action: str = "proceed"
    last_rule: str | None = None


class Metrics:
    def __init__(
        self,
        robot_ids: list[str],
        dt: float,
        stop_hold_s: float = math.inf,
        capacity: int = 1,
    ) -> None:
        self.dt = dt
        self.stop_hold_s = stop_hold_s
        """Re-issue period of a lasting safety stop; infinite: one issue per stop event."""
        self.capacity = capacity
        self.robots = {rid: RobotTally() for rid in robot_ids}
        self.min_distance = math.inf
        self.conflict_at: float | None = None
        """The first tick of either kind of zone conflict."""
        self.conflict_reason: str | None = None
        self.both_inside_at: float | None = None
        self.admitted_at: float | None = None

    def stops(self, rid: str) -> int:
        """Robot ``rid``'s safety stops as the paper counts them."""
        return self.robots[rid].stops(self.dt, self.stop_hold_s)

    def distance(self, poses: list[tuple[float, float]]) -> None:
        for i in range(len(poses)):
            for j in range(i):
                d = math.dist(poses[i], poses[j])
                if d < self.min_distance:
                    self.min_distance = d

    def update(
        self,
        state: SituationState,
        evals: dict[str, Evaluation],
        verdicts: dict[str, Verdict],
        ticks: int = 1,
    ) -> None:
        """Account for one tick, or for ``ticks`` identical ones (a trial's fast-forward)."""
        robots = state.robots
        for rid, tally in self.robots.items():
            if robots[rid].at_goal:
                continue
            d = evals[rid].decision
            action = _NAME[d.action]
            tally.action_ticks[action] += ticks
            tally.rule_ticks[d.rule or "(default)"] += ticks
            tally.last_action, tally.last_rule = action, d.rule
            v = verdicts[rid]
            if v.intervened:
                tally.stopped_ticks += ticks
                if not tally.stopping:
                    tally.stop_events.append(
                        {"t_s": round(state.t_s, 6), "until_s": None, "reason": v.render()}
                    )
                    tally.stop_event_ticks.append(0)
                tally.stop_event_ticks[-1] += ticks
            elif tally.stopping:
                tally.stop_events[-1]["until_s"] = round(state.t_s, 6)
            tally.stopping = v.intervened
        for z in (state.zone,) if state.zones is None else state.zones.values():
            self._zone(state, z, evals)

    def _zone(self, state: SituationState, z: ZoneState, evals: dict[str, Evaluation]) -> None:
        """The zone conflicts of one zone this tick (of several zones, named by id)."""
        capacity = self.capacity if state.zones is None else z.capacity
        name = "the zone" if state.zones is None else f"zone '{z.id}'"
        if self.both_inside_at is None and len(z.inside) > capacity:
            self.both_inside_at = state.t_s
            self._reason(state.t_s, f"both inside {name}: {', '.join(z.inside)}")
        # an admitted robot is inside or approaching: with no more of those, none to count
        if self.admitted_at is None and len(z.inside) + len(z.approaching) > capacity:
            admitted = [
                rid
                for rid in state.robots
                if (rid in z.inside or rid in z.approaching)
                and evals[rid].decision.action in ADMITTING
            ]
            if len(admitted) > capacity:
                self.admitted_at = state.t_s
                self._reason(
                    state.t_s, f"admitted to {name} without a yield: {', '.join(admitted)}"
                )

    def _reason(self, t: float, reason: str) -> None:
        if self.conflict_at is None:
            self.conflict_at, self.conflict_reason = t, reason
