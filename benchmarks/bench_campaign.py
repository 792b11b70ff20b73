"""Wall time of the default campaign, serial and with worker processes, and trials/s.

    python benchmarks/bench_campaign.py [--trials N] [--seeds K] [--workers 2 4 ...]

The default is what `sa-rules trials` runs: the paper's 3 scenarios × 3 methods × 100 trials
per cell over 5 base seeds (900 trials), planned with sim.studies.campaign.plan and run with
sim.studies.campaign.run_jobs. The parallel runs include starting the process pool. Each parallel run
must give exactly the serial records: compared with == and as json.dumps text.
"""

from __future__ import annotations

import argparse
import json
import time

from _common import header

from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario
from sim.studies.campaign import plan, run_jobs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100, help="trials per cell (default 100)")
    ap.add_argument("--seeds", type=int, default=5, help="base seeds (default 5)")
    ap.add_argument("--workers", type=int, nargs="+", default=[2], help="pool sizes (default 2)")
    args = ap.parse_args()
    scenarios = [load_scenario(resolve("scenarios", s)) for s in PAPER_SCENARIOS]
    rulesets = [load_rules(resolve("rules", m)) for m in PAPER_METHODS]
    seeds = list(range(min(args.seeds, args.trials)))  # as `sa-rules trials` does
    jobs = plan(scenarios, rulesets, args.trials, seeds)
    header(
        f"bench_campaign: {len(scenarios)} scenarios × {len(rulesets)} methods × {args.trials} "
        f"trials, {len(seeds)} seeds = {len(jobs)} trials"
    )
    print(
        f"{'run':10s} {'workers':>7s} {'wall s':>8s} {'trials/s':>9s} {'speed-up':>8s} "
        f"{'== serial':>9s} {'same JSON':>9s}"
    )
    t0 = time.perf_counter()
    serial = run_jobs(jobs, 1)
    base = time.perf_counter() - t0
    serial_json = json.dumps(serial)
    print(
        f"{'serial':10s} {1:7d} {base:8.2f} {len(jobs) / base:9.1f} {1.0:8.2f} {'-':>9s} {'-':>9s}"
    )
    for w in args.workers:
        t0 = time.perf_counter()
        records = run_jobs(jobs, w)
        wall = time.perf_counter() - t0
        same, same_json = records == serial, json.dumps(records) == serial_json
        print(
            f"{'parallel':10s} {w:7d} {wall:8.2f} {len(jobs) / wall:9.1f} {base / wall:8.2f} "
            f"{str(same):>9s} {str(same_json):>9s}"
        )
    ticks = sum(r["ticks"] for r in serial)
    print(
        f"\n# {ticks} ticks simulated; serial {base / ticks * 1e6:.1f} µs per simulated tick, set-up"
        "\n# included (trials that stand still for good fast-forward: see bench_tick.py)"
    )


if __name__ == "__main__":
    main()
