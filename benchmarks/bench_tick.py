"""µs per tick for every shipped scenario × method: median and p99 over ticks, and the mean.

    python benchmarks/bench_tick.py [--trials N] [--seed S] [--batch B]

A tick is everything a control step does for both robots: perception, projection, rule
evaluation, decision, controller, safety filter, simulation step and metrics.

Three figures per scenario × method, over ``--trials`` trials (seed S, trial 0..N-1):

- per tick, traced: each tick timed through run_trial's observer hook, as the
  perf_counter_ns difference between consecutive observer calls (the first tick of a trial
  has no predecessor and is dropped). With an observer, run_trial passes explain=True to
  evaluate, which evaluates every rule and computes why-nots, and it builds a Tick record:
  this column OVERSTATES the cost of a tick.
- per tick, no explain: the same, with the coordinator's evaluate wrapped (in this process only)
  to force explain=False, so only the Tick record and the timestamp are extra.
- mean, untraced: whole-trial wall time / ticks with no observer and every tick computed
  (``fast_forward=False``; includes building the world and the trial record).
- campaign: the same with fast-forwarding on, the way campaigns run: a tick that leaves the
  dynamic state unchanged (robots standing still for good) ends the computing, and the
  remaining ticks are counted. Shown as wall time per *simulated* tick and the share of
  ticks computed; it is not a per-tick cost, it is what a campaign pays per simulated tick.
- batch: ``--batch`` trials (default 100: a batch, as campaigns run the engine) of the cell on
  the batch engine (``sim.batch``, the ``fast`` extra; its compile or cache load done before the
  clock starts), wall time per simulated tick as the campaign column, and per robot-tick;
  ``-`` without numba.
"""

from __future__ import annotations

import argparse
import time

from _common import header, median, percentile

import sa_rules.liveness as liveness
from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario
from sim.trial import run_trial

_evaluate = liveness.evaluate
now = time.perf_counter_ns


def _no_explain(*args, explain=False, **kwargs):
    return _evaluate(*args, **kwargs)


def traced_ticks(scenario, rules, seed: int, trials: int, explain: bool) -> list[float]:
    """µs of every tick (but each trial's first) of ``trials`` trials, timed by the observer."""
    liveness.evaluate = _evaluate if explain else _no_explain
    out: list[float] = []
    try:
        for k in range(trials):
            stamps: list[int] = []
            run_trial(scenario, rules, seed, k, observer=lambda _t, s=stamps: s.append(now()))
            out += [(b - a) / 1e3 for a, b in zip(stamps[:-1], stamps[1:], strict=True)]
    finally:
        liveness.evaluate = _evaluate
    return out


def untraced_mean(scenario, rules, seed: int, trials: int, fast_forward: bool) -> tuple[float, int]:
    """Whole-trial µs per simulated tick with no observer, and the ticks simulated."""
    run_trial(scenario, rules, seed, 0)  # warm-up
    ticks, t0 = 0, time.perf_counter_ns()
    for k in range(trials):
        ticks += run_trial(scenario, rules, seed, k, fast_forward=fast_forward)["ticks"]
    return (time.perf_counter_ns() - t0) / 1e3 / ticks, ticks


def computed_ticks(scenario, rules, seed: int, trials: int) -> int:
    """How many ticks the fast-forwarding trials compute (counted at the rule stage)."""
    count = 0

    def counting(*args, **kwargs):
        nonlocal count
        count += 1
        return _evaluate(*args, **kwargs)

    liveness.evaluate = counting
    try:
        for k in range(trials):
            run_trial(scenario, rules, seed, k)
    finally:
        liveness.evaluate = _evaluate
    return count


def batch_mean(scenario, rules, seed: int, trials: int) -> float | None:
    """The batch engine's wall µs per simulated tick over the same trials (None: no numba)."""
    import sim.batch

    if sim.batch.supports(scenario, rules) is not None:
        return None
    from sim.batch.engine import run_cell

    sim.batch.load([rules])
    run_cell(scenario, rules, seed, range(1))  # warm-up
    t0 = time.perf_counter_ns()
    records, _ = run_cell(scenario, rules, seed, range(trials))
    return (time.perf_counter_ns() - t0) / 1e3 / sum(r["ticks"] for r in records)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--trials", type=int, default=5, help="trials per scenario × method (default 5)"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--batch", type=int, default=100, help="trials of the batch column (default 100)"
    )
    args = ap.parse_args()
    header(
        f"bench_tick: µs per tick (both robots), {args.trials} trials per cell ({args.batch} on"
        f" the batch engine), seed {args.seed}"
    )
    print(
        f"{'':37s} {'traced (explain=True)':>21s}  {'traced, no explain':>19s}  {'untraced':>8s}"
        f"  {'campaign (fast-forward)':>24s}  {'batch engine':>20s}"
    )
    print(
        f"{'scenario':20s} {'method':16s} {'median':>10s} {'p99':>10s}  {'median':>9s} {'p99':>9s}"
        f"  {'mean':>8s}  {'per sim. tick':>13s} {'computed':>10s}  {'per sim. tick':>13s}"
        f" {'/robot':>6s}"
    )
    for s in PAPER_SCENARIOS:
        sc = load_scenario(resolve("scenarios", s))
        for m in PAPER_METHODS:
            rs = load_rules(resolve("rules", m))
            mean, ticks = untraced_mean(sc, rs, args.seed, args.trials, fast_forward=False)
            campaign, _ = untraced_mean(sc, rs, args.seed, args.trials, fast_forward=True)
            computed = computed_ticks(sc, rs, args.seed, args.trials)
            ex = traced_ticks(sc, rs, args.seed, args.trials, explain=True)
            no = traced_ticks(sc, rs, args.seed, args.trials, explain=False)
            batch = batch_mean(sc, rs, args.seed, args.batch)
            n = len(sc.spec.robots)
            print(
                f"{s:20s} {m:16s} {median(ex):10.1f} {percentile(ex, 99):10.1f}  "
                f"{median(no):9.1f} {percentile(no, 99):9.1f}  {mean:8.1f}  {campaign:13.1f}"
                f" {100 * computed / ticks:9.0f}%  "
                + (
                    f"{batch:13.2f} {batch / n:6.2f}"
                    if batch is not None
                    else f"{'-':>13s} {'-':>6s}"
                )
            )
    print(
        "\n# µs per tick. traced = per-tick times from the observer hook (median, p99 over ticks);"
    )
    print(
        "# explain=True also evaluates every rule and its why-not, so it overstates; untraced mean"
    )
    print("# = whole-trial time / ticks without an observer, every tick computed; campaign = the")
    print("# same with fast-forward, per simulated tick, and the share of ticks it computes;")
    print(f"# batch engine = {args.batch} trials on sim.batch, per simulated tick and per")
    print("# robot-tick ('-': numba is not installed).")


if __name__ == "__main__":
    main()
