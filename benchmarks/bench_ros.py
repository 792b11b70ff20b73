"""Bag export and replay speed for every paper cell (targets: export ≤ 1 s, replay ≥ 1,000 ticks/s).

    python benchmarks/bench_ros.py [--repeat 3]

Per scenario × method (seed 0, trial 0), best of ``--repeat`` runs:

- export: ``write_trial_bag`` to .mcap (zstd) and to .db3: the traced trial, building and
  serialising every message, writing and closing the bag (what ``run --bag`` costs beyond
  loading the files), and the file size;
- replay: reading the MCAP back (``read_bag``: decode, frames, series) and deciding at every
  tick (``replay``), with ``explain=False`` (the summary view) and ``explain=True`` (the rich
  and jsonl views, also building every explain entry); ticks/s counts both reading and deciding.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from _common import header

from interop.bag import write_trial_bag
from interop.replay import read_bag, replay
from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.explain import tick_entries
from sim.scenario import load_scenario


def best(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    header("bench_ros: trial → rosbag2 export, and replay of the bag")
    print(
        f"{'scenario':<20} {'method':<16} {'ticks':>5} {'mcap s':>7} {'db3 s':>6} {'mcap KiB':>8} "
        f"{'db3 KiB':>8} {'replay t/s':>10} {'explained t/s':>13}"
    )
    worst_export, worst_replay = 0.0, float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for s in PAPER_SCENARIOS:
            sc = load_scenario(resolve("scenarios", s))
            for m in PAPER_METHODS:
                rs = load_rules(resolve("rules", m))
                mcap, db3 = Path(tmp) / f"{s}-{m}.mcap", Path(tmp) / f"{s}-{m}.db3"
                t_mcap, rec = best(lambda: write_trial_bag(sc, rs, mcap), args.repeat)  # noqa: B023
                t_db3, _ = best(lambda: write_trial_bag(sc, rs, db3), args.repeat)  # noqa: B023

                def fast() -> int:
                    return sum(1 for _ in replay(read_bag(mcap, sc), sc, rs, explain=False))  # noqa: B023

                def explained() -> int:
                    n = 0
                    for rt in replay(read_bag(mcap, sc), sc, rs, explain=True):  # noqa: B023
                        tick_entries(rt.step.tick)
                        n += 1
                    return n

                t_fast, n = best(fast, args.repeat)
                t_slow, _ = best(explained, args.repeat)
                worst_export = max(worst_export, t_mcap, t_db3)
                worst_replay = min(worst_replay, n / t_fast, n / t_slow)
                print(
                    f"{s:<20} {m:<16} {rec['ticks']:>5} {t_mcap:>7.3f} {t_db3:>6.3f} "
                    f"{mcap.stat().st_size / 1024:>8.0f} {db3.stat().st_size / 1024:>8.0f} "
                    f"{n / t_fast:>10.0f} {n / t_slow:>13.0f}"
                )
    print()
    print(
        f"slowest export {worst_export:.3f} s (target ≤ 1 s); slowest replay {worst_replay:.0f} ticks/s (target ≥ 1,000)"
    )


if __name__ == "__main__":
    main()
