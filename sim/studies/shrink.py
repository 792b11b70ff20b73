"""Shrinking a failing layout to the smallest scenario that still fails the same way.

Hypothesis-style: try simpler candidates — a robot fewer, an obstacle fewer, no perturbation,
numbers with fewer digits — and keep the first that is still a valid scenario, still solvable
by the oracle (a shrink must not turn a rule-set failure into an impossible layout) and still
fails under the same rule set with the same kind of failure; repeat until no candidate is
kept. What comes out is not the smallest possible scenario, only one no single step shrinks.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from sa_rules.errors import SaRulesError
from sa_rules.rules import RuleSet
from sim.scenario import scenario_from_mapping
from sim.studies.families import rounded
from sim.studies.oracle import solve
from sim.studies.stress import category
from sim.trial import run_trial

MAX_CANDIDATES = 120
"""Candidates tried per shrink, at most: each costs an oracle call and one trial."""


@dataclass
class Shrunk:
    data: dict[str, Any]
    seed: int
    trial: int
    category: str
    steps: list[str]
    """What each kept step did, in order."""
    tried: int


def failure_of(data: dict[str, Any], rules: RuleSet, seed: int, trial: int) -> str | None:
    """The failure kind of ``data`` under ``rules`` (None: invalid, not solvable, or passing)."""
    try:
        scenario = scenario_from_mapping(data, "<shrink>")
    except SaRulesError:
        return None
    if not solve(scenario).solvable:
        return None
    kind = category(run_trial(scenario, rules, seed, trial))
    return None if kind == "pass" else kind


def shrink(data: dict[str, Any], rules: RuleSet, seed: int, trial: int, kind: str) -> Shrunk:
    """The smallest variant of the failing ``data`` (seed, trial) this search finds."""
    current, steps, tried = copy.deepcopy(data), [], 0
    changed = True
    while changed and tried < MAX_CANDIDATES:
        changed = False
        for what, cand, s, t in _candidates(current, seed, trial):
            if tried >= MAX_CANDIDATES:
                break
            tried += 1
            if failure_of(cand, rules, s, t) == kind:
                current, seed, trial = cand, s, t
                steps.append(what)
                changed = True
                break
    return Shrunk(current, seed, trial, kind, steps, tried)


def _candidates(
    data: dict[str, Any], seed: int, trial: int
) -> Iterator[tuple[str, dict, int, int]]:
    robots = data["robots"]
    if len(robots) > 2:
        for i, r in enumerate(robots):
            yield (
                f"removed robot {r['id']}",
                {**data, "robots": robots[:i] + robots[i + 1 :]},
                seed,
                trial,
            )
    obstacles = data.get("obstacles") or []
    for j in range(len(obstacles)):
        yield (
            f"removed obstacles[{j}]",
            {**data, "obstacles": obstacles[:j] + obstacles[j + 1 :]},
            seed,
            trial,
        )
    for i, r in enumerate(robots):
        for key in ("recovery_path", "waiting_point"):
            if r.get(key) is not None:
                rest = {k: v for k, v in r.items() if k != key}
                yield (
                    f"removed {r['id']}'s {key}",
                    {**data, "robots": [*robots[:i], rest, *robots[i + 1 :]]},
                    seed,
                    trial,
                )
    still = {"position_m": 0.0, "heading_rad": 0.0}
    if data.get("perturbation") != still or (seed, trial) != (0, 0):
        yield "dropped the perturbation", {**data, "perturbation": still}, 0, 0
    for digits in (2, 1):
        for part in ("zone", "obstacles", *(f"robots[{i}]" for i in range(len(robots)))):
            cand = _rounded(data, part, digits)
            if cand != data:
                yield f"rounded {part} to {digits} decimal{'s' * (digits > 1)}", cand, seed, trial


def _rounded(data: dict[str, Any], part: str, digits: int) -> dict[str, Any]:
    out = copy.deepcopy(data)
    if part.startswith("robots["):
        i = int(part[7:-1])
        out["robots"][i] = rounded(out["robots"][i], digits)
    elif part in out:
        out[part] = rounded(out[part], digits)
    return out
