"""Batch-engine parity on sampled layouts: every divergence from the scalar engine, listed.

    python benchmarks/parity_batch.py [--family multi] [--layouts 300] [--trials 1]
                                      [--method situation_aware ...] [--seed 0]
                                      [--scenario FILE ...]

For N layouts of a family (as `sa-rules stress` samples them) × T trials × each rule set, and
each ``--scenario`` file × 10 trials (default: the shipped back-off example
scenarios/examples/multi_0_106.yaml): sim.batch's records must be `==` (and JSON
byte-identical) to sim.trial.run_trial's. Each divergent trial is printed with the layout's
index, the trial and the first record keys that differ; at the end, how many trials the loop
handed back to the scalar engine, and why, and the time each engine took (the batch engine's
without its compile: the loop and the kernels are loaded first). Exits 1 on any divergence.

Sites of several zones, e.g.: ``--family warehouse --layouts 1000 --method situation_aware
--method fixed_priority --method independent --scenario
scenarios/examples/corridor_two_zones.yaml``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from sa_rules.rules import load_rules
from sim.batch import load
from sim.batch.engine import run_cell
from sim.catalog import resolve
from sim.scenario import load_scenario
from sim.studies.families import load_family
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
    ap.add_argument(
        "--scenario",
        action="append",
        help="a scenario file run for 10 trials too (repeatable; default the back-off example)",
    )
    args = ap.parse_args()
    family = load_family(resolve("families", args.family))
    cells = [
        (family.sample(args.seed, i).scenario, range(args.trials)) for i in range(args.layouts)
    ]
    examples = args.scenario or [str(ROOT / "scenarios" / "examples" / "multi_0_106.yaml")]
    cells += [(load_scenario(f), range(10)) for f in examples]
    methods = [load_rules(resolve("rules", m)) for m in args.method or ["situation_aware"]]
    load(methods)  # the compile (or the cache's load) is not the batch engine's time
    t0 = time.perf_counter()
    trials = divergent = 0
    batch_s = scalar_s = 0.0
    reasons: dict[str, int] = {}
    for rules in methods:
        method = rules.name
        for s, ts in cells:
            t1 = time.perf_counter()
            records, handed_back = run_cell(s, rules, args.seed, ts)
            batch_s += time.perf_counter() - t1
            for _, why in handed_back:
                reasons[why] = reasons.get(why, 0) + 1
            for t, rec in zip(ts, records, strict=True):
                trials += 1
                t1 = time.perf_counter()
                ref = run_trial(s, rules, args.seed, t)
                scalar_s += time.perf_counter() - t1
                if rec != ref or json.dumps(rec) != json.dumps(ref):
                    divergent += 1
                    keys = [k for k in ref if rec.get(k) != ref[k]][:5]
                    print(f"divergent: {s.name} × {method}, seed {args.seed} trial {t}: {keys}")
    wall = time.perf_counter() - t0
    print(
        f"{trials} trials: handed back {sum(reasons.values())} {reasons}, "
        f"divergent {divergent} ({wall:.1f} s; batch {batch_s:.1f} s, scalar {scalar_s:.1f} s: "
        f"{scalar_s / batch_s if batch_s else float('nan'):.1f}× faster)"
    )
    return 1 if divergent else 0


if __name__ == "__main__":
    sys.exit(main())
