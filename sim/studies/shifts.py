"""Shift campaigns: rule sets × fleet sizes × seeds of one site, resumable, summarised.

Each shift (:class:`sim.shift.Shift`) is one (rule set, fleet size, seed). With a log (the
``--out`` file's ``.jsonl``), a finished shift is one line of it, and a shift under way is
checkpointed every ``CHECKPOINT_TICKS`` ticks beside it (``.jsonl.<rules>-<robots>-<seed>.ckpt``,
its whole dynamic state, pickled): a killed campaign rerun with the same arguments skips what
is done and goes on from the last checkpoint, to the same records as an uninterrupted run.
"""

from __future__ import annotations

import json
import math
import os
import pickle
from collections.abc import Callable, Iterator
from pathlib import Path
from statistics import mean
from typing import Any

from sa_rules.errors import SaRulesError
from sa_rules.rules import RuleSet
from sim.scenario import Scenario
from sim.shift import Shift

CHECKPOINT_TICKS = 6000
"""A shift under way is saved every this many ticks (10 simulated minutes at 0.1 s)."""
SATURATION_GAIN = 0.05
"""A fleet is saturated at size N when the next size adds less than this share of tasks/h."""
STEP_TICKS = 600
"""Ticks between progress reports (a simulated minute)."""


class ShiftLog:
    """The campaign's ``.jsonl``: a header line, then one line per finished shift."""

    def __init__(self, path: Path, header: dict[str, Any]) -> None:
        self.path, self.header = path, header
        self.done: dict[tuple[str, int, int], dict[str, Any]] = {}
        if path.exists():
            lines = path.read_text().splitlines()
            try:
                first = json.loads(lines[0]) if lines else None
            except json.JSONDecodeError:
                first = None
            if first != {"header": header}:
                raise SaRulesError(
                    "is the log of another shift campaign (site, rules, hours or faults "
                    "differ): delete it or choose another --out",
                    file=str(path),
                )
            for line in lines[1:]:
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:  # a line cut short by a kill: rerun that shift
                    continue
                self.done[(rec["rules"], rec["robots"], rec["seed"])] = rec
        else:
            path.write_text(json.dumps({"header": header}) + "\n")

    def add(self, rec: dict[str, Any]) -> None:
        with self.path.open("a") as f:
            f.write(json.dumps(rec) + "\n")
            f.flush()
            os.fsync(f.fileno())
        self.done[(rec["rules"], rec["robots"], rec["seed"])] = rec

    def checkpoint(self, key: tuple[str, int, int]) -> Path:
        rules, robots, seed = key
        return self.path.with_name(f"{self.path.name}.{rules}-{robots}-{seed}.ckpt")


def _save(shift: Shift, path: Path) -> None:
    """Pickle the shift's dynamic state (:meth:`Shift.__getstate__`), atomically."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(pickle.dumps(shift, protocol=pickle.HIGHEST_PROTOCOL))
    os.replace(tmp, path)


def _load(path: Path, scenario: Scenario, rules: RuleSet) -> Shift | None:
    try:
        shift = pickle.loads(path.read_bytes())
    except Exception:  # a checkpoint of older code, or damaged: start that shift again
        return None
    shift.attach(scenario, rules)
    return shift


def run_shift(
    scenario: Scenario,
    rules: RuleSet,
    hours: float,
    seed: int,
    log: ShiftLog | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """One shift's record: from the log when it is done, from its checkpoint when one is
    there, else from the start. ``progress(ticks, tasks)`` is told as it goes."""
    key = (rules.name, len(scenario.spec.robots), seed)
    if log is not None and key in log.done:
        rec = log.done[key]
        if progress is not None:
            progress(rec["ticks"], rec["tasks_completed"])
        return rec
    ckpt = log.checkpoint(key) if log is not None else None
    shift = _load(ckpt, scenario, rules) if ckpt is not None and ckpt.exists() else None
    if shift is None:
        shift = Shift(scenario, rules, hours, seed)
    reported = 0
    while not shift.done:
        shift.run(STEP_TICKS)
        if progress is not None:
            progress(shift.tick - reported, shift.tasks_done)
            reported = shift.tick
        if ckpt is not None and shift.tick % CHECKPOINT_TICKS == 0 and not shift.done:
            _save(shift, ckpt)
    rec = shift.summary()
    if log is not None:
        log.add(rec)
        if ckpt is not None and ckpt.exists():
            ckpt.unlink()
    return rec


def saturation(curve: list[tuple[int, float]]) -> int | None:
    """The fleet size at which throughput saturates: the first size whose next adds less
    than ``SATURATION_GAIN`` of its tasks per hour (None: it still rises at the largest)."""
    for (n, tph), (_, nxt) in zip(curve, curve[1:], strict=False):
        if nxt < tph * (1.0 + SATURATION_GAIN):
            return n
    return None


def aggregate(records: list[dict[str, Any]]) -> dict[str, Any]:
    """One entry per rule set and fleet size: totals and means over its seeds."""
    first = records[0]
    hours = sum(r["hours"] for r in records)
    done = sum(r["tasks_completed"] for r in records)
    zones: dict[str, dict[str, float]] = {}
    for z in first["zones"]:
        zs = [r["zones"][z] for r in records]
        spells = sum(s["spells"] for s in zs)
        zones[z] = {
            "utilisation": round(mean(s["utilisation"] for s in zs), 4),
            "waits": spells,
            "wait_mean_s": round(sum(s["mean_s"] * s["spells"] for s in zs) / spells, 3)
            if spells
            else 0.0,
            "wait_p95_s": max(s["p95_s"] for s in zs),
            "wait_max_s": max(s["max_s"] for s in zs),
        }
    util = [u for r in records for u in r["utilisation"].values()]
    return {
        "site": first["site"],
        "rules": first["rules"],
        "robots": first["robots"],
        "hours": first["hours"],
        "seeds": [r["seed"] for r in records],
        "tasks_completed": done,
        "tasks_per_hour": round(done / hours, 3) if hours else 0.0,
        "utilisation": round(mean(util), 4),
        "zones": zones,
        "conflicts": sum(r["conflicts"] for r in records),
        "collisions": sum(r["collisions"] for r in records),
        "d_min_breaches": sum(r["d_min_breaches"] for r in records),
        "min_distance_m": min(r["min_distance_m"] for r in records),
        "safety_stops_per_hour": round(sum(r["safety_stops"] for r in records) / hours, 3),
        "deadlocks_per_hour": round(sum(r["deadlocks_detected"] for r in records) / hours, 3),
        "deadlocks_resolved": sum(r["deadlocks_resolved"] for r in records),
        "deadlocks_unresolved": sum(r["deadlocks_unresolved"] for r in records),
        "arm_violations": sum(r["arm_violations"] for r in records),
        "shifts": records,
    }


def campaign(
    site: Callable[[int], Scenario],
    rule_sets: list[RuleSet],
    fleets: list[int],
    seeds: list[int],
    hours: float,
    log: ShiftLog | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Iterator[dict[str, Any]]:
    """Every (fleet size, rule set)'s entry, in that order, each over every seed."""
    for n in fleets:
        scenario = site(n)
        for rules in rule_sets:
            recs = [run_shift(scenario, rules, hours, s, log, progress) for s in seeds]
            yield aggregate(recs)


def ticks_of(scenario: Scenario, hours: float) -> int:
    return round(hours * 3600.0 / scenario.spec.dt_s)


def heat(records: list[dict[str, Any]]) -> dict[tuple[int, int], int]:
    """The waiting heat maps of shifts, summed: (row, column) → ticks."""
    out: dict[tuple[int, int], int] = {}
    for r in records:
        for j, i, n in r.get("heat", []):
            out[(j, i)] = out.get((j, i), 0) + n
    return out


def finite(x: float) -> float | None:
    return x if math.isfinite(x) else None
