"""Stress campaigns: rule sets on many sampled layouts of a family, judged against the oracle.

A *layout* is one sample of a family (family file, seed, index). For each layout the oracle
says whether it is solvable and how fast one-at-a-time driving solves it; then every rule set
runs it ``trials`` times (trial k perturbs the start poses with ``trial_rng(seed, k)``). A
trial *passes* when every robot arrived with no shared-zone conflict and no safety stop — the
oracle's own standard. A failing trial is classified by the first of: ``conflict`` (two robots
in or admitted to the zone at once), ``stopped`` (the safety filter had to stop a robot),
``deadlock`` (a deadlock — a wait-for cycle, or no progress for ``deadlock_s`` — was still
unresolved when the trial ended), ``too_slow`` (still moving at the timeout). Deadlocks that
the rules resolved are counted apart (detected, resolved). Only layouts the oracle solves count for
or against a rule set; the rest are reported apart as "not shown solvable".

Each layout is one task (:func:`run_layout`), so a campaign streams: results reach the log and
the tally as they come, and nothing grows with the number of layouts but the two lists the
tally keeps for quantiles (one float per trial).
"""

from __future__ import annotations

import hashlib
import math
import re
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from sa_rules.rules import RuleSet, load_rules
from sim.scenario import Scenario
from sim.studies.campaign import cell_engine, load_once
from sim.studies.families import Family, Sample, load_family
from sim.studies.oracle import solve
from sim.trial import run_trial

CATEGORIES = ("conflict", "stopped", "deadlock", "too_slow")


def category(rec: dict[str, Any]) -> str:
    """``pass`` or the kind of failure of one trial record (see the module docstring)."""
    if rec["success"] and not rec["conflict"] and rec["stops"] == 0:
        return "pass"
    if rec["conflict"]:
        return "conflict"
    if rec["stops"]:
        return "stopped"
    if rec["deadlocks_detected"] > rec["deadlocks_resolved"]:
        return "deadlock"
    return "too_slow"


@dataclass(frozen=True)
class LayoutTask:
    family: str
    """Path of the family file."""
    seed: int
    index: int
    rules: tuple[str, ...]
    """Paths of the rule files."""
    trials: int = 1
    steer: dict[str, list[float]] | None = None
    """A search's bucket probabilities per named draw (None: plain random sampling)."""
    engine: str = "scalar"
    """Or "batch": each trial on the batch engine where it supports the layout (the records
    are the same; see sim.studies.campaign.resolve_engine)."""


def sample_layout(task: LayoutTask) -> Sample:
    family = load_once(task.family, load_family)
    if task.steer is None:
        return family.sample(task.seed, task.index)
    from sim.studies.search import SteeredSource

    return family.sample(
        task.seed, task.index, lambda a: SteeredSource(task.seed, task.index, a, task.steer)
    )


def run_layout(task: LayoutTask) -> dict[str, Any]:
    """Sample one layout, ask the oracle, run every rule set on it: one compact result."""
    sample = sample_layout(task)
    verdict = solve(sample.scenario)
    results = []
    for path in task.rules:
        rules = load_once(path, load_rules)
        run: Callable[[Scenario, RuleSet, int, int], dict[str, Any]] = run_trial
        if cell_engine(task.engine, sample.scenario, rules) == "batch":
            from sim.batch import run_one as run
        for k in range(task.trials):
            rec = run(sample.scenario, rules, task.seed, k)
            kind = category(rec)
            results.append(
                {
                    "method": rules.name,
                    "trial": k,
                    "category": kind,
                    "success": rec["success"],
                    "time_s": rec["time_s"],
                    "conflict": rec["conflict"],
                    "stops": rec["stops"],
                    "deadlock_at_s": rec["deadlock_at_s"],
                    "deadlocks": [rec["deadlocks_detected"], rec["deadlocks_resolved"]],
                    "min_distance_m": rec["min_distance_m"],
                    "efficiency": (
                        round(rec["time_s"] / verdict.time_s, 6)
                        if verdict.solvable and kind == "pass"
                        else None
                    ),
                }
            )
    failed = verdict.solvable and any(r["category"] != "pass" for r in results)
    return {
        "family": sample.family.name,
        "seed": task.seed,
        "index": task.index,
        "scenario": sample.scenario.name,
        "robots": len(sample.scenario.spec.robots),
        "oracle": verdict.to_json(),
        "rejected": dict(sample.rejected),
        "results": results,
        "draws": sample.draws if task.steer is not None else None,
        "text": sample.text if failed else None,
    }


def layout_key(result: dict[str, Any]) -> tuple:
    return (result["family"], result["seed"], result["index"])


def signature(text: str) -> str:
    """A layout's identity for counting distinct failures: a digest of its geometry to the
    centimetre (16 bytes a failure, however many a campaign finds)."""
    body = "\n".join(
        line
        for line in text.splitlines()
        if not line.startswith(("#", "name:", "title:", "description:"))
    )
    body = re.sub(r"-?\d+\.\d+", lambda m: f"{float(m.group()):.2f}", body)
    return hashlib.blake2b(body.encode(), digest_size=16).hexdigest()


@dataclass
class MethodTally:
    trials: int = 0
    passed: int = 0
    success: int = 0
    conflict: int = 0
    deadlock: int = 0
    """Trials that ended in an unresolved deadlock."""
    deadlocked: int = 0
    """Trials in which a deadlock was detected."""
    resolved: int = 0
    """Trials in which every deadlock detected was resolved."""
    stopped: int = 0
    categories: Counter = field(default_factory=Counter)
    min_distances: list[float] = field(default_factory=list)
    efficiencies: list[float] = field(default_factory=list)
    failing_layouts: int = 0


@dataclass
class StressTally:
    """Running totals of a stress campaign (what its table shows)."""

    methods: dict[str, MethodTally] = field(default_factory=dict)
    layouts: int = 0
    solvable: int = 0
    robots: Counter = field(default_factory=Counter)
    rejected: Counter = field(default_factory=Counter)
    unsolved_why: Counter = field(default_factory=Counter)
    distinct_failures: set[tuple[str, str, str]] = field(default_factory=set)

    def add(self, result: dict[str, Any]) -> None:
        self.layouts += 1
        self.robots[result["robots"]] += 1
        self.rejected.update(result["rejected"])
        solvable = result["oracle"]["solvable"]
        if not solvable:
            why = re.sub(r"-?\d+(\.\d+)?", "#", result["oracle"]["why"] or "")
            self.unsolved_why[re.sub(r"^\S+ \([^)]*\): ", "", why)] += 1
            return
        self.solvable += 1
        failing: set[str] = set()
        for r in result["results"]:
            t = self.methods.setdefault(r["method"], MethodTally())
            t.trials += 1
            t.passed += r["category"] == "pass"
            t.success += r["success"]
            t.conflict += r["conflict"]
            detected, resolved = r["deadlocks"]
            t.deadlock += detected > resolved
            t.deadlocked += detected > 0
            t.resolved += 0 < detected == resolved
            t.stopped += r["stops"] > 0
            t.categories[r["category"]] += 1
            t.min_distances.append(r["min_distance_m"])
            if r["efficiency"] is not None:
                t.efficiencies.append(r["efficiency"])
            if r["category"] != "pass":
                failing.add(r["method"])
                if result["text"] is not None:
                    self.distinct_failures.add(
                        (signature(result["text"]), r["method"], r["category"])
                    )
        for m in failing:
            self.methods[m].failing_layouts += 1

    def rows(self) -> list[dict[str, Any]]:
        out = []
        for name, t in self.methods.items():
            n = t.trials or 1
            out.append(
                {
                    "method": name,
                    "solvable_layouts": self.solvable,
                    "trials": t.trials,
                    "pass_rate": round(t.passed / n, 6),
                    "success_rate": round(t.success / n, 6),
                    "conflict_rate": round(t.conflict / n, 6),
                    "deadlock_rate": round(t.deadlock / n, 6),
                    "deadlocked_rate": round(t.deadlocked / n, 6),
                    "resolved_rate": round(t.resolved / n, 6),
                    "stop_rate": round(t.stopped / n, 6),
                    "min_distance_p1_m": _quantile(t.min_distances, 0.01),
                    "median_efficiency": _quantile(t.efficiencies, 0.5),
                    "failures": {c: t.categories[c] for c in CATEGORIES if t.categories[c]},
                    "failing_layouts": t.failing_layouts,
                }
            )
        return out

    def summary(self) -> dict[str, Any]:
        return {
            "layouts": self.layouts,
            "solvable": self.solvable,
            "not_shown_solvable": self.layouts - self.solvable,
            "robots": dict(sorted(self.robots.items())),
            "rejected_draws": sum(self.rejected.values()),
            "rejected_reasons": dict(self.rejected.most_common(5)),
            "not_solvable_reasons": dict(self.unsolved_why.most_common(5)),
            "distinct_failures": len(self.distinct_failures),
            "methods": self.rows(),
        }


def _quantile(xs: list[float], q: float) -> float | None:
    """The q-quantile by linear interpolation between order statistics (None if empty)."""
    if not xs:
        return None
    s = sorted(xs)
    pos = q * (len(s) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return round(s[lo] + (s[hi] - s[lo]) * (pos - lo), 6)


def stream(
    family: Family,
    rules: tuple[str, ...],
    n: int,
    seed: int,
    trials: int = 1,
    *,
    search: bool = False,
    workers: int = 1,
    dask: str | None = None,
    done: dict[tuple, dict[str, Any]] | None = None,
    on_fresh: Callable[[dict[str, Any]], Any] | None = None,
    engine: str = "scalar",
) -> Iterator[dict[str, Any]]:
    """The results of layouts 0 … n-1 in index order: from ``done`` (a resumed log) when it
    has them, else run (``on_fresh`` sees each new one first). With ``search`` the layouts are
    drawn in rounds, each steered by the rounds before it (:mod:`sim.studies.search`). ``engine``:
    "batch" or "scalar", as sim.studies.campaign.resolve_engine gives it (the results are the same)."""
    from sim.parallel import Workers
    from sim.studies.search import CrossEntropy

    done = done or {}
    if engine == "batch":
        from sim.batch import load

        load([load_once(path, load_rules) for path in rules])  # before the workers fork

    def key(t: LayoutTask) -> tuple:
        return (family.name, t.seed, t.index)

    def run(pool: Workers, tasks: list[LayoutTask]) -> Iterator[dict[str, Any]]:
        fresh = pool.imap(run_layout, [t for t in tasks if key(t) not in done])
        try:
            for t in tasks:
                result = done.get(key(t))
                if result is None:
                    result = next(fresh)
                    if on_fresh is not None:
                        on_fresh(result)
                yield result
            for _ in fresh:  # nothing is left: this lets the pool's map end in order
                pass
        finally:
            fresh.close()

    with Workers(workers, dask) as pool:  # one pool (or cluster) for every round
        if not search:
            tasks = [
                LayoutTask(family.source, seed, i, rules, trials, None, engine) for i in range(n)
            ]
            yield from run(pool, tasks)
            return
        ce = CrossEntropy()
        for lo, hi in ce.rounds(n):
            steer = ce.steer()
            tasks = [
                LayoutTask(family.source, seed, i, rules, trials, steer, engine)
                for i in range(lo, hi)
            ]
            batch = list(run(pool, tasks))
            ce.update(batch)
            yield from batch
