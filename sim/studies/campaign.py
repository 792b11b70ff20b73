"""Campaigns: many trials over scenarios × methods × seeds, and their Table I aggregation."""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from sa_rules.errors import SaRulesError
from sa_rules.liveness import require_fit
from sa_rules.rules import RuleSet, load_rules
from sim.parallel import run_all
from sim.scenario import Scenario, load_scenario
from sim.trial import run_trial


@dataclass(frozen=True)
class Job:
    scenario: str  # path
    rules: str  # path
    seed: int
    trial: int
    engine: str = "scalar"
    """Which engine runs it: scalar (sim.trial.run_trial) or batch (sim.batch, the same record)."""


def plan(
    scenarios: list[Scenario],
    rulesets: list[RuleSet],
    trials: int,
    seeds: list[int],
    engine: str = "scalar",
) -> list[Job]:
    """Trial k of a cell uses base seed ``seeds[k % len(seeds)]`` and index ``k // len(seeds)``.

    A rule set that tells fewer robots apart than a scenario has is refused here, before any
    trial runs or a log is started; so is ``engine="batch"`` without numba. Records are the
    same whichever engine runs a cell."""
    for s in scenarios:
        for r in rulesets:
            require_fit(r, [robot.id for robot in s.spec.robots])
    engine = resolve_engine(engine, rulesets)
    runs = {(s.source, r.source): cell_engine(engine, s, r) for s in scenarios for r in rulesets}
    return [
        Job(s.source, r.source, seeds[k % len(seeds)], k // len(seeds), runs[s.source, r.source])
        for s in scenarios
        for r in rulesets
        for k in range(trials)
    ]


def resolve_engine(engine: str, rulesets: Sequence[RuleSet] = ()) -> str:
    """The engine that runs the campaign, batch or scalar, for the one asked for: "auto" the
    batch engine when numba is installed and the loop is compiled, else the scalar one (with
    numba but no compiled loop, it starts compiling it in the background for the next
    command); "batch" the batch engine, compiling it first if need be, refused in one line
    without numba; "scalar" the reference engine only. Either way, a cell the batch engine
    does not support runs on the scalar one (:func:`cell_engine`). The background compile
    compiles the kernels of ``rulesets`` too, the rule sets the command will run."""
    if engine == "scalar":
        return "scalar"
    from sim import batch

    if not batch.installed():
        if engine == "batch":
            raise SaRulesError(batch.NEEDS_NUMBA, field="--engine")
        return "scalar"
    if engine == "auto" and not batch.ready():
        batch.start_background_compile(rulesets)
        return "scalar"
    return "batch"


def cell_engine(engine: str, scenario: Scenario, rules: RuleSet) -> str:
    """The engine that runs a cell: ``engine`` (resolved) where it supports the cell; where it
    does not, the scalar engine, and why is said on stderr once per process and reason."""
    if engine == "batch":
        from sim.batch import supports

        reason = supports(scenario, rules)
        if reason is None:
            return "batch"
        if reason not in _FELL_BACK:
            _FELL_BACK.add(reason)
            print(
                f"{scenario.name} × {rules.name}: {reason}; it runs on the scalar engine, "
                "whose records are the same",
                file=sys.stderr,
            )
    return "scalar"


_FELL_BACK: set[str] = set()


_CACHE: dict[str, Any] = {}


def load_once(path: str, loader: Callable[[str], Any]) -> Any:
    """``loader(path)``, loaded once per process (workers load each file they run once)."""
    if path not in _CACHE:
        _CACHE[path] = loader(path)
    return _CACHE[path]


def run_job(job: Job) -> dict[str, Any]:
    scenario, rules = load_once(job.scenario, load_scenario), load_once(job.rules, load_rules)
    if job.engine == "batch":
        from sim.batch import run_one

        return run_one(scenario, rules, job.seed, job.trial)
    return run_trial(scenario, rules, job.seed, job.trial)


def run_jobs(
    jobs: list[Job],
    workers: int = 1,
    on_result: Callable[[dict[str, Any]], None] | None = None,
    *,
    dask: str | None = None,
) -> list[dict[str, Any]]:
    """Run ``jobs`` (see :mod:`sim.parallel` for where); results come back in job order.
    The batch engine and its rule kernels are loaded (compiled, the first time) here, before
    any worker forks, so that the workers share them."""
    batch = sorted({j.rules for j in jobs if j.engine == "batch"})
    if batch:
        from sim.batch import load

        load([load_once(path, load_rules) for path in batch])
    return run_all(run_job, jobs, workers, on_result, dask=dask)


def _mean_std(xs: list[float]) -> dict[str, float]:
    n = len(xs)
    mean = sum(xs) / n
    std = math.sqrt(sum((x - mean) ** 2 for x in xs) / n)
    return {"mean": round(mean, 6), "std": round(std, 6)}


def aggregate(
    records: Iterable[dict[str, Any]],
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Table I cells (mean ± population std per scenario and method) and the overall lines."""
    cells: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in records:
        cells.setdefault((r["scenario"], r["method"]), []).append(r)
    out = []
    for (scenario, method), rs in cells.items():
        out.append(
            {
                "scenario": scenario,
                "method": method,
                "trials": len(rs),
                "success_rate": round(sum(r["success"] for r in rs) / len(rs), 6),
                "time_s": _mean_std([r["time_s"] for r in rs]),
                "stop_events": _mean_std([r["stop_events"] for r in rs]),
                "stops": _mean_std([r["stops"] for r in rs]),
                "conflicts": _mean_std([r["conflict"] for r in rs]),
                "min_distance_m": _mean_std([r["min_distance_m"] for r in rs]),
                "deadlocks": {
                    "detected": sum(r["deadlocks_detected"] for r in rs),
                    "resolved": sum(r["deadlocks_resolved"] for r in rs),
                },
            }
        )
    methods: dict[str, list[dict[str, Any]]] = {}
    for c in out:
        methods.setdefault(c["method"], []).append(c)
    overall = []
    for method, cs in methods.items():
        n = sum(c["trials"] for c in cs)
        wins = sum(c["success_rate"] * c["trials"] for c in cs)
        overall.append({"method": method, "trials": n, "success_rate": round(wins / n, 6)})
    return out, overall


def rule_coverage(
    records: list[dict[str, Any]], rulesets: list[RuleSet]
) -> dict[str, dict[str, dict[str, int]]]:
    """Per method and rule: robot-ticks it decided, and trials in which it decided at least once."""
    out = {
        r.name: {rid: {"ticks": 0, "trials": 0} for rid in [*r.ids, "(default)"]} for r in rulesets
    }
    for rec in records:
        table = out[rec["method"]]
        decided: set[str] = set()
        for robot in rec["robots"].values():
            for rid, n in robot["rule_ticks"].items():
                table[rid]["ticks"] += n
                decided.add(rid)
        for rid in decided:
            table[rid]["trials"] += 1
    return out
