"""Batch-engine parity on sampled `multi` layouts, where robots back off.

    python benchmarks/parity_batch_multi.py [--layouts N] [--method M]

For N layouts of scenarios/families/multi.yaml (as `sa-rules stress` samples them) × 1 trial
and scenarios/examples/multi_0_106.yaml × 10 trials: sim.batch's records must be `==` (and
JSON byte-identical) to sim.trial.run_trial's. Prints how many trials the loop handed back to
the scalar engine, and why; exits 1 on any mismatch.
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
    ap.add_argument("--layouts", type=int, default=300)
    ap.add_argument("--method", default="situation_aware")
    args = ap.parse_args()
    rules = load_rules(resolve("rules", args.method))
    family = load_family(ROOT / "scenarios" / "families" / "multi.yaml")
    cells = [(family.sample(0, i).scenario, [0]) for i in range(args.layouts)]
    cells.append((load_scenario(ROOT / "scenarios" / "examples" / "multi_0_106.yaml"), range(10)))
    t0 = time.perf_counter()
    trials = mismatches = 0
    reasons: dict[str, int] = {}
    for s, ts in cells:
        records, handed_back = run_cell(s, rules, 0, ts)
        for _, why in handed_back:
            reasons[why] = reasons.get(why, 0) + 1
        for t, rec in zip(ts, records, strict=True):
            trials += 1
            ref = run_trial(s, rules, 0, t)
            if rec != ref or json.dumps(rec) != json.dumps(ref):
                mismatches += 1
                print(f"mismatch: {s.name} trial {t}")
    wall = time.perf_counter() - t0
    print(
        f"{trials} trials ({args.method}): handed back {sum(reasons.values())} {reasons}, "
        f"mismatches {mismatches} ({wall:.1f} s)"
    )
    return 1 if mismatches else 0


if __name__ == "__main__":
    sys.exit(main())
