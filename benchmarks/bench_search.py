"""Failures found per 1000 trials: cross-entropy search against uniform sampling.

    python benchmarks/bench_search.py [--family aisle] [--rules situation_aware] [--n 300]
                                      [--seed 0] [--workers 2]

Runs `sa-rules stress RULES --family F --n N` twice, plainly and with `--search`, and counts
distinct failures (a failing layout's geometry to the centimetre, per rule set and kind of
failure) on the layouts the oracle solves, per 1000 rule-set trials. The issue's target: the
search finds at least twice as many as uniform sampling on a family where failures exist.
"""

from __future__ import annotations

import argparse
import time

from _common import header

from sim.catalog import resolve
from sim.studies.families import load_family
from sim.studies.stress import StressTally, stream


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="aisle")
    ap.add_argument("--rules", nargs="+", default=["situation_aware"])
    ap.add_argument("--n", type=int, default=300, help="layouts per mode (default 300)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    family = load_family(resolve("families", args.family))
    rules = tuple(str(resolve("rules", r)) for r in args.rules)
    header(f"bench_search: {args.family} × {', '.join(args.rules)}, {args.n} layouts per mode")
    print(
        f"{'mode':14s} {'layouts':>7s} {'solvable':>8s} {'trials':>6s} {'failing':>7s} {'distinct':>8s} {'per 1000':>8s} {'wall s':>7s}"
    )
    rates = {}
    for mode, search in (("uniform", False), ("cross-entropy", True)):
        tally = StressTally()
        t0 = time.perf_counter()
        for result in stream(family, rules, args.n, args.seed, search=search, workers=args.workers):
            tally.add(result)
        wall = time.perf_counter() - t0
        trials = sum(m.trials for m in tally.methods.values())
        failing = sum(m.trials - m.passed for m in tally.methods.values())
        distinct = len(tally.distinct_failures)
        rates[mode] = 1000 * distinct / trials if trials else 0.0
        print(
            f"{mode:14s} {tally.layouts:7d} {tally.solvable:8d} {trials:6d} {failing:7d} {distinct:8d} {rates[mode]:8.1f} {wall:7.1f}"
        )
    ratio = rates["cross-entropy"] / rates["uniform"] if rates["uniform"] else float("inf")
    print(f"\nsearch / uniform: {ratio:.2f}× distinct failures per 1000 trials (target ≥ 2)")


if __name__ == "__main__":
    main()
