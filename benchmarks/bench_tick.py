"""µs per tick (median and p99 over trials) for every shipped scenario × method.

    python benchmarks/bench_tick.py [--trials N]

A tick is everything a control step does for both robots: perception, projection, rule
evaluation, decision, controller, safety filter, simulation step and metrics.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import time

from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario
from sim.trial import run_trial


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10)
    args = ap.parse_args()
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, {datetime.date.today()}")
    print(f"{'scenario':20s} {'method':16s} {'median µs':>10s} {'p99 µs':>8s} {'ticks':>7s}")
    for s in PAPER_SCENARIOS:
        sc = load_scenario(resolve("scenarios", s))
        for m in PAPER_METHODS:
            rs = load_rules(resolve("rules", m))
            per_tick = []
            ticks = 0
            for k in range(args.trials):
                t0 = time.perf_counter()
                rec = run_trial(sc, rs, 0, k)
                per_tick.append((time.perf_counter() - t0) / rec["ticks"] * 1e6)
                ticks += rec["ticks"]
            q = statistics.quantiles(per_tick, n=100) if len(per_tick) > 1 else per_tick * 99
            print(f"{s:20s} {m:16s} {statistics.median(per_tick):10.1f} {q[98]:8.1f} {ticks:7d}")


if __name__ == "__main__":
    main()
