"""Trials/s of the local process pool and of Dask (a LocalCluster) on the same campaign.

    python benchmarks/bench_dask.py [--trials N] [--workers W] [--repeat R]

N trials (default 10,000) of the paper's campaign cells: 3 scenarios × 3 methods × N/9 trials
per cell over 5 base seeds, planned with sim.studies.campaign.plan and run with sim.studies.campaign.run_jobs,
once on a process pool of W workers (default 2) and once with dask="local" (what
`sa-rules trials --dask local --workers W` does: a LocalCluster of W one-thread workers). Both
include starting the workers. CPU s is the CPU time of this process (with Dask: the scheduler
and client too) and of its workers, which other processes on the machine do not change as much
as they change wall time. Every run's records must equal the first pool run's as JSON text;
--repeat alternates the two and compares the fastest run of each.
"""

from __future__ import annotations

import argparse
import json
import resource
import time

from _common import header

from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.parallel import DASK_CHUNK, DASK_WINDOW
from sim.scenario import load_scenario
from sim.studies.campaign import plan, run_jobs


def run(jobs: list, workers: int, dask: str | None) -> tuple[list, float, float]:
    """The records, wall seconds and CPU seconds (this process and its reaped workers)."""
    cpu0, t0 = cpu_s(), time.perf_counter()
    records = run_jobs(jobs, workers, dask=dask)
    return records, time.perf_counter() - t0, cpu_s() - cpu0


def cpu_s() -> float:
    own, workers = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + workers.ru_utime + workers.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10_000, help="trials in all (default 10000)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--repeat", type=int, default=1, help="pool, Dask, pool, ... (default 1)")
    args = ap.parse_args()
    scenarios = [load_scenario(resolve("scenarios", s)) for s in PAPER_SCENARIOS]
    rulesets = [load_rules(resolve("rules", m)) for m in PAPER_METHODS]
    per_cell = max(1, args.trials // (len(scenarios) * len(rulesets)))
    jobs = plan(scenarios, rulesets, per_cell, list(range(min(5, per_cell))))
    header(
        f"bench_dask: {len(scenarios)} scenarios × {len(rulesets)} methods × {per_cell} trials "
        f"= {len(jobs)} trials, {args.workers} workers; Dask chunks of ≤ {DASK_CHUNK} trials, "
        f"{DASK_WINDOW} per worker thread in flight"
    )
    print(f"{'run':12s} {'wall s':>8s} {'trials/s':>9s} {'CPU s':>8s} {'CPU ms/trial':>12s} {'same JSON':>9s}")  # fmt: skip
    best: dict[str, tuple[float, float]] = {}
    reference = None
    for _ in range(args.repeat):
        for name, dask in [("pool", None), ("dask local", "local")]:
            records, wall, cpu = run(jobs, args.workers, dask)
            text = json.dumps(records)
            reference = reference or text
            best[name] = min(best.get(name, (wall, cpu)), (wall, cpu))
            print(
                f"{name:12s} {wall:8.2f} {len(jobs) / wall:9.1f} {cpu:8.1f} "
                f"{cpu / len(jobs) * 1e3:12.2f} {str(text == reference):>9s}"
            )
    (pool_wall, pool_cpu), (dask_wall, dask_cpu) = best["pool"], best["dask local"]
    print(
        f"\n# Dask / pool (fastest run of each): throughput {pool_wall / dask_wall:.3f} "
        f"({(pool_wall / dask_wall - 1) * 100:+.1f} %), CPU per trial {dask_cpu / pool_cpu:.3f} "
        f"({(dask_cpu / pool_cpu - 1) * 100:+.1f} %)"
    )


if __name__ == "__main__":
    main()
