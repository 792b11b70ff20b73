"""Batch-engine parity on sampled layouts: every divergence from the scalar engine, listed.

    python benchmarks/parity_batch.py [--family multi] [--layouts 300] [--trials 1]
                                      [--method situation_aware ...] [--seed 0]

For N layouts of a family (as `sa-rules stress` samples them) × T trials × each rule set, and
the shipped back-off example scenarios/examples/multi_0_106.yaml × 10 trials: sim.batch's
records must be `==` (and JSON byte-identical) to sim.trial.run_trial's. Each divergent trial
is printed with the layout's index, the trial and the first record keys that differ; at the end,
how many trials the loop handed back to the scalar engine, and why. Exits 1 on any divergence.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from sa_rules.rules import load_rules
from sim.batch.engine import run_cell
from sim.catalog import resolve
from sim.families import load_family
from sim.scenario import load_scenario
from sim.trial import run_trial

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="multi", help="shipped family name or file")
    ap.add_argument("--layouts", type=int, default=300)
    ap.add_argument("--trials", type=int, default=1, help="trials per layout")
    ap.add_argument(
        "--method", action="append", help="rule set (repeatable; default situation_aware)"
    )
    ap.add_argument("--seed", type=int, default=0, help="base seed of the layouts")
    args = ap.parse_args()
    family = load_family(resolve("families", args.family))
    cells = [
        (family.sample(args.seed, i).scenario, range(args.trials)) for i in range(args.layouts)
    ]
    cells.append((load_scenario(ROOT / "scenarios" / "examples" / "multi_0_106.yaml"), range(10)))
    t0 = time.perf_counter()
    trials = divergent = 0
    reasons: dict[str, int] = {}
    for method in args.method or ["situation_aware"]:
        rules = load_rules(resolve("rules", method))
        for s, ts in cells:
            records, handed_back = run_cell(s, rules, args.seed, ts)
            for _, why in handed_back:
                reasons[why] = reasons.get(why, 0) + 1
            for t, rec in zip(ts, records, strict=True):
                trials += 1
                ref = run_trial(s, rules, args.seed, t)
                if rec != ref or json.dumps(rec) != json.dumps(ref):
                    divergent += 1
                    keys = [k for k in ref if rec.get(k) != ref[k]][:5]
                    print(f"divergent: {s.name} × {method}, seed {args.seed} trial {t}: {keys}")
    wall = time.perf_counter() - t0
    print(
        f"{trials} trials: handed back {sum(reasons.values())} {reasons}, "
        f"divergent {divergent} ({wall:.1f} s)"
    )
    return 1 if divergent else 0


if __name__ == "__main__":
    sys.exit(main())
