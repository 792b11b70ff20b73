"""Wall time of `sa-rules verify` on large generated rule sets: findings and properties.

    python benchmarks/bench_verify.py [--rules 10 100 1000] [--repeat 3] [--seed 0]

For each size, generates (seeded) a rule set of that many rules in the shape of the shipped
ones: each rule a conjunction of 1-4 clauses over ~60 facts of one robot, the other robot, the
zone and the projection (booleans and their negations, number thresholds, enumeration
memberships, a few `abs`/`min`/`max` and sums), a random action, one rule in eight with a
`hold_until`; and times `verify` as `sa-rules verify RULES --properties zone_safety` runs it:
every finding (unsatisfiable, dead, constant, gap) and the four zone-safety properties (three
single-robot, one pair). Prints the median wall time per size with what was found. The issue's
target: 1,000 rules in ≤ 10 s on 2 cores, or unknowns reported (z3 runs on one core).
"""

from __future__ import annotations

import argparse
import random
import time
from collections import Counter

from _common import header, median

from cli.verify import open_properties
from sa_rules.common import Action, ArmState
from sa_rules.rules import RuleSet, parse_rules
from sa_rules.verify import DOMAINS, verify

_SKIP = ("index", "x_m", "y_m", "heading_rad", "omega_radps", "score", "queue_position")


def _facts() -> dict[str, list[str]]:
    by_kind: dict[str, list[str]] = {"bool": [], "num": [], "arm": [], "action": []}
    for path, d in DOMAINS.items():
        if path.startswith("deadlock.") or path.endswith(_SKIP):
            continue
        if d.type is bool:
            by_kind["bool"].append(path)
        elif d.type in (int, float):
            by_kind["num"].append(path)
        elif d.type.__name__ == "ArmState":
            by_kind["arm"].append(path)
        elif d.type.__name__ == "Action":
            by_kind["action"].append(path)
    return by_kind


FACTS = _facts()


def _bound(path: str, rnd: random.Random) -> str:
    d = DOMAINS[path]
    lo = 0.0 if d.lo == -float("inf") else d.lo
    hi = lo + 4 if d.hi == float("inf") else d.hi
    if d.type is int:
        return str(rnd.randint(int(lo), int(hi)))
    return str(round(rnd.uniform(lo, hi) * 4) / 4)


def _clause(rnd: random.Random) -> str:
    r = rnd.random()
    if r < 0.5:
        return ("not " if rnd.random() < 0.35 else "") + rnd.choice(FACTS["bool"])
    if r < 0.8:
        path = rnd.choice(FACTS["num"])
        return f"{path} {rnd.choice(['<', '<=', '>', '>='])} {_bound(path, rnd)}"
    if r < 0.88:
        a, b = rnd.sample(FACTS["num"], 2)
        fn = rnd.choice(["abs", "min", "max", "+"])
        term = (
            f"abs({a} - {b})" if fn == "abs" else f"{a} + {b}" if fn == "+" else f"{fn}({a}, {b})"
        )
        return f"{term} {rnd.choice(['<', '>='])} {_bound(a, rnd)}"
    if r < 0.95:
        members = rnd.sample([m.value for m in ArmState], rnd.randint(1, 2))
        return f"{rnd.choice(FACTS['arm'])} in {members}"
    acts = rnd.sample([a.value for a in Action], 2)
    return f"{rnd.choice(FACTS['action'])} {rnd.choice(['==', '!='])} '{acts[0]}'"


def ruleset(n: int, seed: int, shape: str = "fleet") -> RuleSet:
    """A seeded rule set of ``n`` rules (see the module doc); ``fleet``: each rule for one
    robot of 50 (``self.index == i`` first), as a fleet's rule table is; ``flat``: no such
    clause, so that most of a large set is dead (covered by the earlier rules)."""
    rnd = random.Random(seed)
    body = []
    actions = [a.value for a in Action]
    for i in range(n):
        clauses = [_clause(rnd) for _ in range(rnd.choice([1, 2, 2, 3, 3, 4]))]
        if shape == "fleet":
            clauses.insert(0, f"self.index == {1 + i % 50}")
        when = " and ".join(clauses)
        rule = f"  - id: r{i}\n    description: d\n    action: {rnd.choice(actions)}\n"
        rule += f'    when: "{when}"\n'
        if rnd.random() < 0.125:
            rule += f'    hold_until: "{_clause(rnd)}"\n'
        body.append(rule)
    return parse_rules(f"name: generated_{n}\nrules:\n{''.join(body)}default_action: yield\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rules", type=int, nargs="+", default=[10, 100, 1000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shape", choices=["fleet", "flat"], default="fleet")
    args = ap.parse_args()
    props = open_properties("zone_safety")
    header(
        f"bench_verify: verify (findings + {len(props)} zone_safety properties) of generated "
        f"{args.shape} rule sets, seed {args.seed}, median of {args.repeat}"
    )
    print(f"{'rules':>6s} {'median s':>9s} {'min s':>7s}  found")
    for n in args.rules:
        rs = ruleset(n, args.seed, args.shape)
        times, report = [], None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            report = verify(rs, properties=props)
            times.append(time.perf_counter() - t0)
        assert report is not None
        kinds = Counter(f.kind for f in report.findings)
        status = Counter(p.status for p in report.properties)
        found = ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())) or "nothing"
        verdicts = ", ".join(f"{k} {v}" for k, v in sorted(status.items()))
        print(f"{n:6d} {median(times):9.2f} {min(times):7.2f}  {found}; properties: {verdicts}")


if __name__ == "__main__":
    main()
