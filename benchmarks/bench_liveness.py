"""Tick cost before/after a change: untraced µs per tick of the 9 paper cells in two source trees.

    python benchmarks/bench_liveness.py [--base COMMIT] [--after PATH] [--repeats 7] [--trials 10]
    python benchmarks/bench_liveness.py --stages [--repeats 3] [--trials 3]   # where it goes

Issue #11's budget: the wait-for graph and the N-robot aggregates may cost at most 10 % of the
two-robot tick of the commit before that work (``--base``, default 8a72b88). The figure is
bench_tick's "mean, untraced" column: whole-trial wall time / ticks, every tick computed
(``fast_forward=False``), no observer (so ``explain=False``), for ``--trials`` trials (seed 0,
trial 0..N-1) after one warm-up trial.

The base commit is exported once with ``git archive`` into a directory under the system temp
dir (``sa_bench_<commit>``, reused on later runs; no worktree is registered in the repository).
Two long-lived worker processes, one per tree (``PYTHONPATH`` = that tree, so its ``sa_rules``,
``sim``, ``rules`` and ``scenarios`` are imported; each worker checks it), time the cells on
request. The driver interleaves them: each repeat runs every cell in both trees back to back,
alternating which tree goes first, so load from other processes on the shared CPUs falls on
both alike. Per cell it reports the median over repeats for each tree, the change, and the
ratio of the summed medians (all 9 cells, ticks weighted equally per cell) and its geometric
mean. The load average is printed before and after.

``--stages`` answers where the difference goes: in each tree, the functions a tick calls
(observe, nominal, intent, perceive, the liveness facts put into S_t, project, the N-robot
context of ranks / queue / ``other`` / liveness, the rest of evaluate, command_for, the safety
filter, the wait-for graph, progress, metrics, sim step) are wrapped, in that worker only, with
a timer that counts each call's time *exclusive* of the wrapped calls inside it; a stage missing
from a tree shows 0. "rest of the loop" is wall time minus the stages. It runs the 9 cells ×
``--trials`` trials per repeat, interleaved, and reports the median µs per tick of each stage,
before and after, and the difference. A wrapper costs a few tenths of a µs per call.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import header, median

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_BASE = "8a72b8874cbce61db16f36462c73056a814b1c87"


def export(commit: str) -> Path:
    """The base commit's files in a temp directory (exported once, then reused)."""
    full = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", commit], check=True, capture_output=True, text=True
    ).stdout.strip()
    dest = Path(tempfile.gettempdir()) / f"sa_bench_{full[:12]}"
    if not (dest / ".complete").exists():
        dest.mkdir(parents=True, exist_ok=True)
        archive = subprocess.Popen(
            ["git", "-C", str(ROOT), "archive", full], stdout=subprocess.PIPE
        )
        subprocess.run(["tar", "-x", "-C", str(dest)], stdin=archive.stdout, check=True)
        if archive.wait():
            raise SystemExit(f"git archive {full} failed")
        (dest / ".complete").write_text(full)
    return dest


# --- worker: one per tree, reads "scenario method trials" lines, answers with JSON -------------


def worker(tree: str) -> None:
    import sa_rules
    import sim
    from sa_rules.rules import load_rules
    from sim.catalog import resolve
    from sim.scenario import load_scenario
    from sim.trial import run_trial

    for mod in (sa_rules, sim):
        if not Path(mod.__file__).resolve().is_relative_to(Path(tree).resolve()):
            raise SystemExit(f"worker for {tree} imported {mod.__name__} from {mod.__file__}")
    cache: dict[tuple[str, str], tuple] = {}
    spent = None
    print(json.dumps({"ready": tree}), flush=True)
    for line in sys.stdin:
        s, m, n = line.split()
        if s == "stages":
            from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS

            if spent is None:
                cells = [
                    (load_scenario(resolve("scenarios", a)), load_rules(resolve("rules", b)))
                    for a in PAPER_SCENARIOS
                    for b in PAPER_METHODS
                ]
                spent = instrument()
                stage_run(spent, cells, 1)  # warm-up
            print(json.dumps(stage_run(spent, cells, int(n))), flush=True)
            continue
        if (s, m) not in cache:
            cache[s, m] = (load_scenario(resolve("scenarios", s)), load_rules(resolve("rules", m)))
        sc, rs = cache[s, m]
        run_trial(sc, rs, 0, 0, fast_forward=False)  # warm-up
        ticks, t0 = 0, time.perf_counter_ns()
        for k in range(int(n)):
            ticks += run_trial(sc, rs, 0, k, fast_forward=False)["ticks"]
        us = (time.perf_counter_ns() - t0) / 1e3 / ticks
        print(json.dumps({"us": us, "ticks": ticks}), flush=True)


STAGES: list[tuple[str, list[tuple[str, str]]]] = [
    ("observe", [("sim.world", "Body.observe")]),
    ("controller (nominal)", [("sim.world", "Body.nominal")]),
    ("intent (for projection)", [("sim.world", "Body.intent")]),
    ("perceive", [("sa_rules.perception", "perceive")]),
    (
        "liveness facts into S_t",
        [
            ("sa_rules.liveness", "Coordinator.liveness_state"),
            ("sa_rules.liveness", "_with_liveness"),
        ],
    ),
    ("project", [("sa_rules.projection", "project")]),
    (
        "context: ranks, queue, other, liveness",
        [
            ("sa_rules.facts", "context"),
            ("sa_rules.facts", "priority_holders"),
            ("sa_rules.facts", "nearest_other"),
        ],
    ),
    ("evaluate (facts, rules, rest)", [("sa_rules.comprehension", "evaluate")]),
    ("decision -> command", [("sim.world", "Body.command_for")]),
    ("safety filter", [("sa_rules.safety", "filter_command")]),
    ("wait-for graph (settle)", [("sa_rules.liveness", "Coordinator.settle")]),
    (
        "progress",
        [("sa_rules.liveness", "Coordinator.progress"), ("sim.metrics", "Metrics.progress")],
    ),
    ("metrics", [("sim.metrics", "Metrics.update"), ("sim.metrics", "Metrics.distance")]),
    ("sim step", [("sim.world", "World.step")]),
    ("remaining routes", [("sim.trial", "_remaining")]),
]


def instrument() -> dict[str, int]:
    """Wrap every stage function (where the tree has it) with an exclusive timer."""
    import importlib

    spent: dict[str, int] = {name: 0 for name, _ in STAGES}
    stack = [0]  # time spent in wrapped calls inside the current one
    now = time.perf_counter_ns

    def timed(name, fn):
        def wrapper(*args, **kwargs):
            stack.append(0)
            t0 = now()
            try:
                return fn(*args, **kwargs)
            finally:
                dt = now() - t0
                spent[name] += dt - stack.pop()
                stack[-1] += dt

        return wrapper

    for name, targets in STAGES:
        for modname, qual in targets:
            try:
                mod = importlib.import_module(modname)
            except ImportError:
                continue
            owner_name, _, attr = qual.rpartition(".")
            owner = getattr(mod, owner_name, None) if owner_name else mod
            fn = getattr(owner, attr, None) if owner is not None else None
            if fn is None:
                continue
            w = timed(name, fn)
            if owner_name:
                setattr(owner, attr, w)
                continue
            for m in list(sys.modules.values()):  # every module that imported it by name
                if getattr(m, "__dict__", None) is not None and m.__dict__.get(attr) is fn:
                    setattr(m, attr, w)
    return spent


def stage_run(spent: dict[str, int], cells: list, trials: int) -> dict:
    from sim.trial import run_trial

    for k in spent:
        spent[k] = 0
    ticks, t0 = 0, time.perf_counter_ns()
    for sc, rs in cells:
        for k in range(trials):
            ticks += run_trial(sc, rs, 0, k, fast_forward=False)["ticks"]
    wall = time.perf_counter_ns() - t0
    out = {name: ns / 1e3 / ticks for name, ns in spent.items()}
    out["rest of the loop"] = (wall - sum(spent.values())) / 1e3 / ticks
    out["total (wall)"] = wall / 1e3 / ticks
    return {"stages": out, "ticks": ticks}


class Worker:
    def __init__(self, tree: Path) -> None:
        env = {**os.environ, "PYTHONPATH": str(tree)}
        self.proc = subprocess.Popen(
            [sys.executable, __file__, "--worker", str(tree)],
            cwd=tree,
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        ready = self.proc.stdout.readline()
        if not ready:
            raise SystemExit(f"the worker for {tree} did not start")

    def stages(self, trials: int) -> dict:
        return self.time("stages", "-", trials)

    def time(self, scenario: str, method: str, trials: int) -> dict:
        self.proc.stdin.write(f"{scenario} {method} {trials}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit("a worker died")
        return json.loads(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def stages(args) -> None:
    base = export(args.base)
    header(
        f"bench_liveness --stages: µs per tick by stage (exclusive), 9 paper cells × {args.trials}"
        f" trials, {args.repeats} interleaved repeats, before = {args.base[:10]}, after = "
        f"{args.after}"
    )
    trees = {"before": Worker(base), "after": Worker(Path(args.after))}
    got: dict[str, list[dict]] = {"before": [], "after": []}
    loads = [os.getloadavg()[0]]
    try:
        for r in range(args.repeats):
            for name in ("before", "after") if r % 2 == 0 else ("after", "before"):
                got[name].append(trees[name].stages(args.trials)["stages"])
            loads.append(os.getloadavg()[0])
    finally:
        for w in trees.values():
            w.close()
    names = list(got["after"][0])
    print(f"{'stage':40s} {'before':>8s} {'after':>8s} {'Δ µs':>8s} {'Δ % of before tick':>19s}")
    med = {t: {n: median([g[n] for g in got[t]]) for n in names} for t in got}
    total_b = med["before"]["total (wall)"]
    for n in names:
        b, a = med["before"][n], med["after"][n]
        if n == "total (wall)":
            print("-" * 87)
        print(f"{n:40s} {b:8.2f} {a:8.2f} {a - b:+8.2f} {100 * (a - b) / total_b:+18.1f}%")
    print(
        f"\n# medians over repeats; wrappers included (a few tenths of a µs per call). Load "
        f"average {min(loads):.2f}–{max(loads):.2f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default=DEFAULT_BASE, help="commit measured as 'before'")
    ap.add_argument("--after", default=str(ROOT), help="tree measured as 'after' (this one)")
    ap.add_argument("--repeats", type=int, default=7, help="interleaved repeats (default 7)")
    ap.add_argument("--trials", type=int, default=10, help="trials per cell per repeat (10)")
    ap.add_argument("--stages", action="store_true", help="µs per tick by stage, both trees")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker)
        return
    if args.stages:
        stages(args)
        return

    from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS

    base = export(args.base)
    head = subprocess.run(
        ["git", "-C", args.after, "describe", "--always", "--dirty"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    header(
        f"bench_liveness: untraced µs per tick, before = {args.base[:10]}, after = {args.after} "
        f"({head}); {args.repeats} interleaved repeats × {args.trials} trials per cell, seed 0"
    )
    trees = {"before": Worker(base), "after": Worker(Path(args.after))}
    cells = [(s, m) for s in PAPER_SCENARIOS for m in PAPER_METHODS]
    runs: dict[tuple[str, str, str], list[float]] = {}
    ticks: dict[tuple[str, str, str], int] = {}
    loads = [os.getloadavg()[0]]
    t0 = time.perf_counter()
    try:
        for r in range(args.repeats):
            for i, (s, m) in enumerate(cells):
                order = ("before", "after") if (r + i) % 2 == 0 else ("after", "before")
                for name in order:
                    got = trees[name].time(s, m, args.trials)
                    runs.setdefault((name, s, m), []).append(got["us"])
                    ticks[name, s, m] = got["ticks"] // args.trials
            loads.append(os.getloadavg()[0])
    finally:
        for w in trees.values():
            w.close()
    print(
        f"{'scenario':20s} {'method':16s} {'ticks b/a':>9s} {'before µs':>10s} {'after µs':>9s}"
        f" {'change':>8s}   {'spread before':>13s} {'spread after':>13s}"
    )
    sums = {"before": 0.0, "after": 0.0}
    logs = []
    for s, m in cells:
        b, a = median(runs["before", s, m]), median(runs["after", s, m])
        sums["before"] += b
        sums["after"] += a
        logs.append(math.log(a / b))
        sb = f"{min(runs['before', s, m]):.1f}–{max(runs['before', s, m]):.1f}"
        sa = f"{min(runs['after', s, m]):.1f}–{max(runs['after', s, m]):.1f}"
        tk = f"{ticks['before', s, m]}/{ticks['after', s, m]}"
        print(
            f"{s:20s} {m:16s} {tk:>9s} {b:10.1f} {a:9.1f} {100 * (a / b - 1):+7.1f}%"
            f"   {sb:>13s} {sa:>13s}"
        )
    ratio = sums["after"] / sums["before"]
    geo = math.exp(sum(logs) / len(logs))
    print(
        f"\n# overall after/before: {ratio:.3f} (sum of the 9 medians), geometric mean of the"
        f" per-cell ratios {geo:.3f}"
    )
    print(f"# budget (issue #11): ≤ 1.10 → {'within' if max(ratio, geo) <= 1.10 else 'OVER'}")
    print(
        f"# load average (1 min) during the run: {min(loads):.2f}–{max(loads):.2f} "
        f"(2 CPUs shared with other processes); wall {time.perf_counter() - t0:.0f} s"
    )
    print("# ticks b/a = ticks per trial (mean) before/after; spread = min–max over the repeats")


if __name__ == "__main__":
    main()
