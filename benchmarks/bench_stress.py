"""Throughput and memory of a stress campaign, oracle included.

    python benchmarks/bench_stress.py [--family crossing] [--trials 10000] [--workers 2]

Runs `sa-rules stress independent fixed_priority situation_aware --family F` on enough layouts
for the given number of rule-set trials (three per layout), as the command does (results
streamed from the process pool into the tally, nothing kept per trial but two floats), and
prints rule-set trials per second of wall time — the oracle's one-at-a-time drives and the
sampling included — with the parent's resident memory every tenth of the way, so that a leak
would show as growth. The issue's targets: at least the paper campaign's trials per second
(`bench_campaign.py`, same machine), and flat memory over 10,000 trials.
"""

from __future__ import annotations

import argparse
import resource
import time

from _common import header

from sim.catalog import PAPER_METHODS, resolve
from sim.studies.families import load_family
from sim.studies.stress import StressTally, stream


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="crossing")
    ap.add_argument("--trials", type=int, default=10_000, help="rule-set trials (default 10,000)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    family = load_family(resolve("families", args.family))
    rules = tuple(str(resolve("rules", m)) for m in PAPER_METHODS)
    n = -(-args.trials // len(rules))
    header(
        f"bench_stress: {args.family}, {n} layouts × {len(rules)} rule sets, {args.workers} workers"
    )
    tally = StressTally()
    marks = {max(1, n * k // 10) for k in range(1, 11)}
    print(f"{'layouts':>7s} {'trials':>7s} {'wall s':>7s} {'trials/s':>8s} {'RSS MB':>7s}")
    t0 = time.perf_counter()
    for k, result in enumerate(stream(family, rules, n, args.seed, workers=args.workers), 1):
        tally.add(result)
        if k in marks:
            wall = time.perf_counter() - t0
            trials = k * len(rules)
            print(f"{k:7d} {trials:7d} {wall:7.1f} {trials / wall:8.1f} {rss_mb():7.1f}")
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"\npeak RSS of a worker: {children:.0f} MB; solvable {tally.solvable}/{tally.layouts}")


if __name__ == "__main__":
    main()
