"""Where a tick's time goes: µs per tick in each stage of run_trial, over the 9 shipped cells.

    python benchmarks/profile_stages.py [--trials N] [--seed S]

Each stage function that sim.trial calls (perceive, project, evaluate, filter_command) and
each world and metrics method it calls (Body.observe, Body.nominal, Body.command_for,
World.step, Metrics.update, Metrics.distance) is wrapped, in this process only, with a timer;
run_trial itself is not changed, and runs with every tick computed (``fast_forward=False``)
and no observer, as the hot path runs. "rest of the loop" is the trial's wall time minus the
stages: the loop's own dictionaries, the fast-forward check, setting up the trial and its
record. A wrapper costs about 0.2 µs per call, a dozen calls per tick: the stage figures
include it.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

from _common import header

import sim.trial
from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.metrics import Metrics
from sim.scenario import load_scenario
from sim.world import Body, World

now = time.perf_counter_ns
spent: defaultdict[str, int] = defaultdict(int)

STAGES = {
    "observe (S_t inputs)": (Body, "observe"),
    "perceive": (sim.trial, "perceive"),
    "controller (nominal)": (Body, "nominal"),
    "project": (sim.trial, "project"),
    "evaluate (scores, facts, rules)": (sim.trial, "evaluate"),
    "decision -> command": (Body, "command_for"),
    "safety filter": (sim.trial, "filter_command"),
    "metrics": (Metrics, "update"),
    "sim step": (World, "step"),
    "min distance": (Metrics, "distance"),
}


def timed(name: str, fn):
    def wrapper(*args, **kwargs):
        t0 = now()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[name] += now() - t0

    return wrapper


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=3, help="trials per cell (default 3)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    header(
        f"profile_stages: µs per tick by stage, {args.trials} trials per cell, every tick computed"
    )
    originals = {name: getattr(owner, attr) for name, (owner, attr) in STAGES.items()}
    for name, (owner, attr) in STAGES.items():
        setattr(owner, attr, timed(name, originals[name]))
    ticks, wall = 0, 0
    try:
        for s in PAPER_SCENARIOS:
            sc = load_scenario(resolve("scenarios", s))
            for m in PAPER_METHODS:
                rs = load_rules(resolve("rules", m))
                for k in range(args.trials):
                    t0 = now()
                    ticks += sim.trial.run_trial(sc, rs, args.seed, k, fast_forward=False)["ticks"]
                    wall += now() - t0
    finally:
        for name, (owner, attr) in STAGES.items():
            setattr(owner, attr, originals[name])
    rows = [*spent.items(), ("rest of the loop", wall - sum(spent.values()))]
    print(f"{'stage':34s} {'µs/tick':>8s} {'share':>6s}")
    for name, ns in rows:
        print(f"{name:34s} {ns / ticks / 1e3:8.1f} {100 * ns / wall:5.1f}%")
    print(f"{'whole tick':34s} {wall / ticks / 1e3:8.1f} 100.0%")
    print(f"\n# {ticks} ticks of {len(PAPER_SCENARIOS) * len(PAPER_METHODS) * args.trials} trials")


if __name__ == "__main__":
    main()
