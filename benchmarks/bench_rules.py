"""Rule evaluation cost against rule-set size (10, 100, 1000 rules): is it linear?

    python benchmarks/bench_rules.py [--sizes 10 100 1000] [--trials N]

Each rule set of N rules is N − 5 synthetic rules followed by the 5 shipped situation_aware
rules (so trials still behave), written as YAML text and loaded with sa_rules.rules.parse_rules.
The synthetic conditions read realistic fields (zone distance, speeds, separation, arm, score,
route) and are chosen never to fire, so every tick evaluates all of them before a shipped rule
decides — the worst case for a first-match rule set. Measured:

- decide µs per tick: sa_rules.comprehension.decide for both robots, (a) on a realistic
  default_facts mapping (a loaded robot approaching the zone) and (b) on the facts of every
  tick of a real S1 situation_aware trial (collected through run_trial's observer, with the
  latches of that trial);
- µs per rule: the marginal cost, (decide(N) − decide(5 shipped)) / (N − 5), on the S1 facts;
- growth: decide(N) / decide(previous N), next to the ratio of the sizes;
- trial µs per tick: whole S1 trials with the N-rule set (no observer), and whether their
  records equal those of the shipped rule set (the synthetic rules never decide).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import yaml
from _common import header

from sa_rules.comprehension import decide
from sa_rules.facts import default_facts
from sa_rules.rules import load_rules, parse_rules
from sim.catalog import resolve
from sim.scenario import load_scenario
from sim.trial import run_trial

ACTIONS = ("yield", "wait", "proceed")


def synthetic_condition(k: int) -> str:
    """The k-th synthetic condition: realistic fields, thresholds that are never met."""
    return (
        f"self.zone.distance_m < {k / 100:.2f} and not self.at_goal and other.v_mps > {1 + k / 1000:.3f}",
        f"other.distance_m < {0.3 + k / 10000:.4f} and projection.min_distance_m < 0.01 and self.v_mps > 0",
        f"self.arm == 'sensing' and self.loaded and other.score > {100 + k}",
        f"self.route.remaining_m > {50 + k / 10:.1f} or (self.zone.inside and zone.occupants > 2)",
    )[k % 4]


def ruleset_text(n: int, shipped_path) -> str:
    """YAML text of a rule set: n − len(shipped) synthetic rules, then the shipped rules."""
    doc = yaml.safe_load(Path(shipped_path).read_text(encoding="utf-8"))
    synthetic = [
        {
            "id": f"synthetic-{k:04d}",
            "description": f"Synthetic rule {k}, never fires.",
            "when": synthetic_condition(k),
            "action": ACTIONS[k % 3],
        }
        for k in range(n - len(doc["rules"]))
    ]
    doc["name"] = f"synthetic_{n}"
    doc["rules"] = synthetic + doc["rules"]
    return yaml.safe_dump(doc, sort_keys=False)


def per_tick_us(ruleset, ticks, min_s: float = 0.2) -> float:
    """Best-of-3 µs to decide every robot of one tick, over ``ticks`` [(facts, latch), ...]."""
    reps = 1
    while True:
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter_ns()
            for _ in range(reps):
                for tick in ticks:
                    for facts, latch in tick:
                        decide(ruleset, facts, latch)
            best = min(best, time.perf_counter_ns() - t0)
        if best >= min_s * 1e9 / 3 or reps > 10_000:
            return best / 1e3 / reps / len(ticks)
        reps *= 4


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    ap.add_argument("--trials", type=int, default=3, help="S1 trials per size (default 3)")
    args = ap.parse_args()
    shipped_path = resolve("rules", "situation_aware")
    shipped = load_rules(shipped_path)
    s1 = load_scenario(resolve("scenarios", "s1_loaded_priority"))

    # (a) a loaded robot approaching the zone, the other robot driving towards it.
    me = {"self.zone.approaching": True, "self.zone.on_route": True, "self.zone.distance_m": 0.6,
          "self.v_mps": 0.25, "self.loaded": True, "self.load": 1, "self.urgency": 0.8,
          "self.route.remaining_m": 2.5, "self.route.waypoints_left": 1,
          "other.v_mps": 0.2, "other.zone.distance_m": 0.9, "other.zone.approaching": True,
          "other.distance_m": 1.4, "projection.min_distance_m": 1.1}  # fmt: skip
    mirrored = {k.replace("self.", "@").replace("other.", "self.").replace("@", "other."): v
                for k, v in me.items()}  # fmt: skip
    neutral = [[(default_facts(me), None), (default_facts(mirrored), None)]]
    # (b) every tick of a real S1 trial, with the latches that trial carried.
    real: list[list] = []
    latches: dict = {}

    def observe(t) -> None:
        real.append([(e.facts, latches.get(rid)) for rid, e in t.evaluations.items()])
        latches.update({rid: e.latch for rid, e in t.evaluations.items()})

    run_trial(s1, shipped, 0, 0, observer=observe)
    reference = [run_trial(s1, shipped, 0, k) for k in range(args.trials)]

    header(f"bench_rules: rule evaluation against rule-set size ({len(real)} S1 ticks of facts)")
    print(
        f"{'rules':>6s} {'decide µs/tick':>14s} {'decide µs/tick':>14s} {'µs/rule':>8s} "
        f"{'growth':>13s} {'S1 trial':>9s} {'same':>5s}"
    )
    print(
        f"{'':6s} {'(neutral)':>14s} {'(S1 facts)':>14s} {'(marg.)':>8s} "
        f"{'(vs sizes)':>13s} {'µs/tick':>9s} {'rec.':>5s}"
    )
    base_n = len(shipped.rules)
    prev = base = None
    for n in [base_n, *args.sizes]:
        rs = (
            shipped
            if n == base_n
            else parse_rules(ruleset_text(n, shipped_path), f"<synthetic {n}>")
        )
        a, b = per_tick_us(rs, neutral), per_tick_us(rs, real)
        t0, ticks, same = time.perf_counter_ns(), 0, True
        for k in range(args.trials):
            rec = run_trial(s1, rs, 0, k)
            ticks += rec["ticks"]
            same &= {**rec, "method": ""} == {**reference[k], "method": ""}
        trial = (time.perf_counter_ns() - t0) / 1e3 / ticks
        marginal = f"{(b - base) / (n - base_n):8.3f}" if base is not None else f"{'-':>8s}"
        growth = f"×{b / prev[1]:.2f} (×{n / prev[0]:.0f})" if prev else "-"
        print(f"{n:6d} {a:14.1f} {b:14.1f} {marginal} {growth:>13s} {trial:9.1f} {str(same):>5s}")
        prev = (n, b)
        base = b if base is None else base
    print("\n# decide = sa_rules.comprehension.decide for both robots of a tick (first match, no")
    print("# explain); the synthetic rules never fire, so all N conditions are evaluated. Linear")
    print("# growth = a constant marginal µs/rule; growth ≤ the size ratio.")


if __name__ == "__main__":
    main()
