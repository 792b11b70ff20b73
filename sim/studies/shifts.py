"""Shift campaigns: rule sets × fleet sizes × seeds of one site, resumable, summarised.

Each shift (:class:`sim.shift.Shift`) is one (rule set, fleet size, seed). With a log (the
``--out`` file's ``.jsonl``), a finished shift is one line of it, and a shift under way is
checkpointed every ``CHECKPOINT_TICKS`` ticks beside it (``.jsonl.<rules>-<robots>-<seed>.ckpt``,
its whole dynamic state, pickled): a killed campaign rerun with the same arguments skips what
is done and goes on from the last checkpoint, to the same records as an uninterrupted run.
"""

from __future__ import annotations

import os
import pickle
from collections.abc import Callable
from pathlib import Path
from statistics import mean
from typing import Any

from sa_rules.rules import RuleSet
from sim.faults import Faults
from sim.scenario import Scenario
from sim.shift import Shift
from sim.studies.results import TrialLog

CHECKPOINT_TICKS = 6000
"""A shift under way is saved every this many ticks (10 simulated minutes at 0.1 s)."""
SATURATION_GAIN = 0.05
"""A fleet is saturated at size N when the next size adds less than this share of tasks/h."""
STEP_TICKS = 600
"""Ticks between progress reports (a simulated minute)."""


class ShiftLog(TrialLog):
    """The campaign's ``.jsonl`` (a :class:`~sim.studies.results.TrialLog`, resumed whenever it
    exists): a header naming the site and the shift length, then one line per finished shift,
    the newest of each :data:`Key` counting."""

    def __init__(self, path: Path, header: dict[str, Any]) -> None:
        super().__init__(path, header, resume=True, key=key_of)

    def record(self, key: Key, rules_sha256: str) -> dict[str, Any] | None:
        """The newest record of shift ``key`` by these very rules, if the log has one."""
        rec = self.done.get(key)
        return rec if rec is not None and rec["rules_sha256"] == rules_sha256 else None

    def checkpoint(self, key: Key, rules_sha256: str) -> Path:
        rules, robots, seed, faults = key
        tail = "" if faults is None else f"-{faults}"
        name = f"{self.path.name}.{rules}-{rules_sha256[:8]}-{robots}-{seed}{tail}.ckpt"
        return self.path.with_name(name)


Key = tuple[str, int, int, str | None]
"""A shift: (rule set's name, fleet size, seed, faults' key or None); a log holds shifts of
several rule sets, fleets and faults, the newest of each by the rule file's digest."""


def key_of(rec: dict[str, Any]) -> Key:
    return (rec["rules"], rec["robots"], rec["seed"], rec["faults_key"])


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
    checkpoint: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    faults: Faults | None = None,
) -> dict[str, Any]:
    """One shift's record: from its ``checkpoint`` when one is there, else from the start;
    saved there every ``CHECKPOINT_TICKS`` ticks, and the file removed once it is done.
    ``progress(ticks, tasks)`` is told as it goes."""
    shift = _load(checkpoint, scenario, rules) if checkpoint and checkpoint.exists() else None
    if shift is None:
        shift = Shift(scenario, rules, hours, seed, faults)
    reported = shift.tick
    while not shift.done:
        shift.run(STEP_TICKS)
        if progress is not None:
            progress(shift.tick - reported, shift.tasks_done)
            reported = shift.tick
        if checkpoint is not None and shift.tick % CHECKPOINT_TICKS == 0 and not shift.done:
            _save(shift, checkpoint)
    rec = shift.summary()
    if checkpoint is not None and checkpoint.exists():
        checkpoint.unlink()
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
        "faults": first["faults"],
        "robots": first["robots"],
        "hours": first["hours"],
        "seeds": [r["seed"] for r in records],
        "tasks_completed": done,
        "tasks_per_hour": round(done / hours, 3) if hours else 0.0,
        "utilisation": round(mean(util), 4),
        "zones": zones,
        "conflicts": sum(r["conflicts"] for r in records),
        "occupancy_conflicts": sum(r["occupancy_conflicts"] for r in records)
        if all("occupancy_conflicts" in r for r in records)
        else None,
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


def _shift_task(task: tuple[str, int, str, float, int, str | None, str | None]) -> dict[str, Any]:
    """One shift, by file paths, numbers and the faults' JSON (what a worker is sent)."""
    from sa_rules.rules import load_rules
    from sim.scenario import load_site
    from sim.studies.campaign import load_once

    site, n, rules, hours, seed, ckpt, faults = task
    scenario = load_once(f"{site}#{n}", lambda _: load_site(site, n))
    rs = load_once(rules, load_rules)
    path = None if ckpt is None else Path(ckpt)
    f = None if faults is None else Faults.model_validate_json(faults)
    return run_shift(scenario, rs, hours, seed, path, PROGRESS[0], f)


PROGRESS: list[Callable[[int, int], None] | None] = [None]
"""Told ``(ticks, tasks)`` as a shift run in this process goes (the CLI's bar)."""


def campaign(
    site: Path,
    rule_sets: list[RuleSet],
    fleets: list[int],
    seeds: list[int],
    hours: float,
    log: ShiftLog | None = None,
    workers: int = 1,
    done: Callable[[dict[str, Any]], None] | None = None,
    faults: Faults | None = None,
) -> list[dict[str, Any]]:
    """Every (fleet size, rule set)'s entry, in that order, each over every seed, and with
    ``faults`` that entry again under them (with its cost: tasks per hour lost). The shifts
    not in the log run on ``workers`` processes (``done`` is told of each shift's record)."""
    from sim.parallel import imap

    variants = [None] if faults is None else [None, faults]
    recs: dict[Key, dict[str, Any]] = {}
    todo = []
    for n in fleets:
        for rs in rule_sets:
            for f in variants:
                for seed in seeds:
                    key = (rs.name, n, seed, None if f is None else f.key)
                    old = None if log is None else log.record(key, rs.sha256)
                    if old is not None:
                        recs[key] = old
                        if done is not None:
                            done(old)
                        continue
                    ckpt = None if log is None else str(log.checkpoint(key, rs.sha256))
                    text = None if f is None else f.model_dump_json()
                    todo.append((str(site), n, rs.source, hours, seed, ckpt, text))
    for rec in imap(_shift_task, todo, min(workers, len(todo))):
        recs[key_of(rec)] = rec
        if log is not None:
            log.append(rec)
        if done is not None:
            done(rec)
    out = []
    for n in fleets:
        for rs in rule_sets:
            clean = aggregate([recs[(rs.name, n, seed, None)] for seed in seeds])
            out.append(clean)
            if faults is not None:
                hit = aggregate([recs[(rs.name, n, seed, faults.key)] for seed in seeds])
                hit["tasks_per_hour_without_faults"] = clean["tasks_per_hour"]
                hit["fault_cost_tasks_per_hour"] = round(
                    clean["tasks_per_hour"] - hit["tasks_per_hour"], 3
                )
                out.append(hit)
    return out
