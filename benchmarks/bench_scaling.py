"""Campaign wall time against the number of trials, serial and with 2 workers: how cost grows.

    python benchmarks/bench_scaling.py            # 10, 30, 100 trials per cell (90 … 900 trials)
    python benchmarks/bench_scaling.py --full     # also 300 and 1000 per cell (… 9000 trials)
    python benchmarks/bench_scaling.py --trials 10 100 --workers 4

Each run is the paper's 3 scenarios × 3 methods with N trials per cell over 5 base seeds
(sim.campaign.plan / run_jobs, as `sa-rules trials --trials N`). A straight-line fit
wall = fixed + per_trial × trials separates the fixed cost (for workers: starting the pool)
from the cost of a trial; constant trials/s means linear growth.
"""

from __future__ import annotations

import argparse
import time

from _common import header

from sa_rules.rules import load_rules
from sim.campaign import plan, run_jobs
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario


def fit(xs: list[float], ys: list[float]) -> tuple[float, float]:
    """Least-squares line y = a + b x."""
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx if sxx else my / mx
    return my - b * mx, b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, nargs="+", default=[10, 30, 100], help="trials per cell")
    ap.add_argument("--full", action="store_true", help="trials per cell 10, 30, 100, 300, 1000")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    per_cell = [10, 30, 100, 300, 1000] if args.full else args.trials
    scenarios = [load_scenario(resolve("scenarios", s)) for s in PAPER_SCENARIOS]
    rulesets = [load_rules(resolve("rules", m)) for m in PAPER_METHODS]
    header(f"bench_scaling: campaign wall time against trials, serial and {args.workers} workers")
    w = args.workers
    print(
        f"{'per cell':>8s} {'trials':>7s} {'serial s':>9s} {'trials/s':>9s} "
        f"{f'{w} workers s':>12s} {'trials/s':>9s} {'speed-up':>8s} {'== serial':>9s}"
    )
    totals, serial_s, parallel_s = [], [], []
    for n in per_cell:
        jobs = plan(scenarios, rulesets, n, list(range(min(5, n))))
        t0 = time.perf_counter()
        serial = run_jobs(jobs, 1)
        t1 = time.perf_counter()
        parallel = run_jobs(jobs, w)
        t2 = time.perf_counter()
        totals.append(len(jobs))
        serial_s.append(t1 - t0)
        parallel_s.append(t2 - t1)
        print(
            f"{n:8d} {len(jobs):7d} {t1 - t0:9.2f} {len(jobs) / (t1 - t0):9.1f} "
            f"{t2 - t1:12.2f} {len(jobs) / (t2 - t1):9.1f} {(t1 - t0) / (t2 - t1):8.2f} "
            f"{str(parallel == serial):>9s}"
        )
    if len(totals) > 1:
        for name, ys in (("serial", serial_s), (f"{w} workers", parallel_s)):
            a, b = fit(totals, ys)
            print(
                f"# {name:10s} wall ≈ {a:6.2f} s + {b * 1e3:6.2f} ms × trials "
                f"(900 trials ≈ {a + 900 * b:.1f} s, 9000 ≈ {a + 9000 * b:.1f} s)"
            )


if __name__ == "__main__":
    main()
