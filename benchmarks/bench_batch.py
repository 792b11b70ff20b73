"""The paper's campaign on the scalar engine and on the batch engine (sim.batch), side by side.

    python benchmarks/bench_batch.py [--trials N] [--seeds K] [--workers W]
    python benchmarks/bench_batch.py --sizes 1 10 100 1000   # cost against batch size

The campaign is what `sa-rules trials` runs (3 scenarios × 3 methods × 100 trials over 5
base seeds = 900 trials, planned with sim.studies.campaign.plan). The scalar engine runs it with
sim.studies.campaign.run_jobs, serially and on W worker processes. The batch engine runs it in a fresh
process per measurement, one task per (cell, seed), with sim.parallel.imap: its wall time runs
from importing the engine (numba, the compiled loop, the rule kernels) to the last record, the worker pool's
start included. It is measured with a warm compile cache (numba's and the rule kernels', as
the earlier runs left them) and with a cold one (empty cache directories: every compile
counted). Every batch run's records must be the scalar serial ones: compared with ==, all of
them. µs per robot-tick: wall time per simulated tick and robot (ticks a fast-forward counts
are simulated ticks too).

``--sizes`` instead times one cell (S2 × situation_aware, seed 0, trials 0..B-1) for each batch
size B, in this process, serially, the engine loaded first: wall time per trial and per
simulated robot-tick on each engine, and their ratio. The compiled loop runs one trial after
another, so its cost per robot-tick should not depend on B beyond the per-call overhead.
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import header

from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario
from sim.studies.campaign import Job, load_once, plan, run_jobs


def campaign(trials: int, seeds: int) -> list[Job]:
    scenarios = [load_scenario(resolve("scenarios", s)) for s in PAPER_SCENARIOS]
    rulesets = [load_rules(resolve("rules", m)) for m in PAPER_METHODS]
    return plan(scenarios, rulesets, trials, list(range(min(seeds, trials))))


def groups(jobs: list[Job]) -> list[tuple[str, str, int, list[int]]]:
    """The jobs as one task per (scenario, rules, seed): its trial indices, in job order."""
    out: dict[tuple[str, str, int], list[int]] = {}
    for j in jobs:
        out.setdefault((j.scenario, j.rules, j.seed), []).append(j.trial)
    return [(*key, trials) for key, trials in out.items()]


def run_group(task: tuple[str, str, int, list[int]]) -> tuple[list[dict], list[int]]:
    from sim.batch.engine import run_cell

    scenario, rules, seed, trials = task
    return run_cell(load_once(scenario, load_scenario), load_once(rules, load_rules), seed, trials)


def child(trials: int, seeds: int, workers: int, out: str) -> None:
    """One batch measurement (in a process of its own): the records in job order, the
    trials handed back to the scalar engine, the wall time and the part of it spent loading
    the engine, pickled to ``out``."""
    jobs = campaign(trials, seeds)
    tasks = groups(jobs)
    t0 = time.perf_counter()
    import sim.batch.engine  # noqa: F401 - numba and the compiled loop, timed
    from sim.batch.kernels import kernel
    from sim.parallel import imap

    for path in {j.rules for j in jobs}:  # before the workers fork, as a campaign would
        kernel(load_once(path, load_rules))
    load = time.perf_counter() - t0
    results = list(imap(run_group, tasks, workers))
    wall = time.perf_counter() - t0
    by_key = {}
    handed_back = 0
    for (scenario, rules, seed, ts), (records, back) in zip(tasks, results, strict=True):
        handed_back += len(back)
        by_key.update({(scenario, rules, seed, t): r for t, r in zip(ts, records, strict=True)})
    records = [by_key[(j.scenario, j.rules, j.seed, j.trial)] for j in jobs]
    Path(out).write_bytes(pickle.dumps((records, handed_back, wall, load)))


def measure(args, workers: int, cache: Path | None) -> tuple[list[dict], int, float, float]:
    """Run :func:`child` in a fresh process; ``cache``: empty cache directories to use."""
    env = dict(os.environ)
    if cache is not None:
        env["NUMBA_CACHE_DIR"], env["SA_RULES_CACHE"] = str(cache / "numba"), str(cache)
    with tempfile.NamedTemporaryFile(suffix=".pickle") as f:
        cmd = [sys.executable, __file__, "--trials", str(args.trials), "--seeds", str(args.seeds)]
        subprocess.run([*cmd, "--child", str(workers), f.name], env=env, check=True)
        return pickle.loads(Path(f.name).read_bytes())


def by_size(sizes: list[int]) -> None:
    """The table of ``--sizes``: one cell, each batch size, both engines (see the docstring)."""
    from sim.batch import load
    from sim.batch.engine import run_cell
    from sim.trial import run_trial

    scenario = load_scenario(resolve("scenarios", "s2_intersection"))
    rules = load_rules(resolve("rules", "situation_aware"))
    load([rules])
    run_cell(scenario, rules, 0, range(1))  # warm
    print(f"{'B':>5s} {'scalar ms/trial':>15s} {'batch ms/trial':>14s} {'scalar µs/robot-tick':>20s} "
          f"{'batch µs/robot-tick':>19s} {'× scalar':>8s} {'records ==':>10s}")  # fmt: skip
    for b in sizes:
        t0 = time.perf_counter()
        scalar = [run_trial(scenario, rules, 0, t) for t in range(b)]
        ts = time.perf_counter() - t0
        t0 = time.perf_counter()
        batch, _ = run_cell(scenario, rules, 0, range(b))
        tb = time.perf_counter() - t0
        robot_ticks = sum(r["ticks"] * len(r["robots"]) for r in scalar)
        print(f"{b:5d} {ts / b * 1e3:15.2f} {tb / b * 1e3:14.3f} {ts / robot_ticks * 1e6:20.2f} "
              f"{tb / robot_ticks * 1e6:19.2f} {ts / tb:8.1f} {str(batch == scalar):>10s}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100, help="trials per cell (default 100)")
    ap.add_argument("--seeds", type=int, default=5, help="base seeds (default 5)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--sizes", type=int, nargs="+", help="time one cell at these batch sizes")
    ap.add_argument("--child", nargs=2, metavar=("WORKERS", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.sizes:
        header("bench_batch --sizes: s2_intersection × situation_aware, seed 0, trials 0..B-1")
        by_size(args.sizes)
        return
    if args.child:
        child(args.trials, args.seeds, int(args.child[0]), args.child[1])
        return
    jobs = campaign(args.trials, args.seeds)
    header(
        f"bench_batch: {len(PAPER_SCENARIOS)} scenarios × {len(PAPER_METHODS)} methods × "
        f"{args.trials} trials, {min(args.seeds, args.trials)} seeds = {len(jobs)} trials"
    )
    measure(args, 1, None)  # fills the warm cache (if it was empty, this run compiles)
    t0 = time.perf_counter()
    reference = run_jobs(jobs, 1)
    scalar = time.perf_counter() - t0
    robot_ticks = sum(r["ticks"] * len(r["robots"]) for r in reference)
    rows = [("scalar", "-", 1, scalar, 0.0, True, 0)]
    t0 = time.perf_counter()
    same = run_jobs(jobs, args.workers) == reference
    rows.append(("scalar", "-", args.workers, time.perf_counter() - t0, 0.0, same, 0))
    for cache in ("warm", "cold"):
        for w in (1, args.workers):
            with tempfile.TemporaryDirectory() as tmp:
                records, back, wall, load = measure(args, w, None if cache == "warm" else Path(tmp))
            rows.append(("batch", cache, w, wall, load, records == reference, back))
    scalar_on = {w: wall for engine, _, w, wall, *_ in rows if engine == "scalar"}
    print(
        f"{'engine':7s} {'cache':5s} {'workers':>7s} {'wall s':>7s} {'load s':>7s} "
        f"{'trials/s':>9s} {'× scalar':>8s} {'× same W':>8s} {'w/o load':>8s} "
        f"{'µs/robot-tick':>13s} {'records ==':>10s} {'handed back':>11s}"
    )
    for engine, cache, w, wall, load, same, back in rows:
        print(
            f"{engine:7s} {cache:5s} {w:7d} {wall:7.2f} {load:7.2f} {len(jobs) / wall:9.1f} "
            f"{scalar / wall:8.1f} {scalar_on[w] / wall:8.1f} {scalar_on[w] / (wall - load):8.1f}"
            f" {wall / robot_ticks * 1e6:13.2f} {str(same):>10s} {back:11d}"
        )
    print(
        f"\n# {robot_ticks} robot-ticks simulated; × scalar: against the scalar engine serial;"
        "\n# × same W: against the scalar engine on as many workers; w/o load: the same, the"
        "\n# batch run's load left out (the scalar runs' imports happened before their clocks)"
        "\n# load: of the wall time, importing numba, the loop and the kernels (compiling them, cold);"
        "\n# handed back: trials the compiled loop could not finish, run by the scalar engine"
    )


if __name__ == "__main__":
    main()
