"""Campaign wall time against the number of trials, serial and with 2 workers: how cost grows.

    python benchmarks/bench_scaling.py            # 10, 30, 100 trials per cell (90 … 900 trials)
    python benchmarks/bench_scaling.py --full     # also 300 and 1000 per cell (… 9000 trials)
    python benchmarks/bench_scaling.py --trials 10 100 --workers 4
    python benchmarks/bench_scaling.py --robots 2 3 4 8 [--ticks 200] [--repeats 5]

Each run is the paper's 3 scenarios × 3 methods with N trials per cell over 5 base seeds
(sim.studies.campaign.plan / run_jobs, as `sa-rules trials --trials N`). A straight-line fit
wall = fixed + per_trial × trials separates the fixed cost (for workers: starting the pool)
from the cost of a trial; constant trials/s means linear growth.

``--robots N …`` measures instead how a tick grows with the number of robots. For each N it
builds one scenario (in code, validated by sim.scenario.scenario_from_mapping): N robots spread
evenly on a ring of radius 2.4 m around a 1 m × 1 m shared zone at the centre of a 6 m × 6 m
workspace (the same geometry for every N, big enough for 8), each crossing the zone to a goal on
an inner ring 25° to the side of straight across (as in scenarios/families/multi.yaml), with a
waiting point 0.45 m before the zone and distinct urgencies. It runs the situation_aware rule set
for ``--ticks`` ticks (timeout = ticks × dt; a trial ends earlier only if every robot arrives),
every tick computed (``fast_forward=False``), no observer, ``--repeats`` times after a warm-up
(trials 0..repeats-1, seed 0; round-robin over the robot counts, so that a burst of load from
other processes falls on all of them), and reports the median µs per tick, per robot and per robot pair
(N(N-1)/2). A tick grows at most linearly in pairs when its per-pair cost does not grow with N.
"""

from __future__ import annotations

import argparse
import math
import time

from _common import header, median

from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario, scenario_from_mapping
from sim.studies.campaign import plan, run_jobs
from sim.trial import run_trial


def fit(xs: list[float], ys: list[float]) -> tuple[float, float]:
    """Least-squares line y = a + b x."""
    mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
    sxx = sum((x - mx) ** 2 for x in xs)
    b = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx if sxx else my / mx
    return my - b * mx, b


C, RING, GOAL_RING, WAIT_D, ZONE = 3.0, 2.4, 1.7, 0.45, 1.0


def ring_scenario(n: int, ticks: int, dt: float = 0.1) -> dict:
    """N robots on a ring around a central shared zone, each crossing it (a scenario mapping)."""
    robots = []
    for i in range(n):
        b = math.radians(90 + 360 * i / n)
        u = (math.cos(b), math.sin(b))
        start = (C + RING * u[0], C + RING * u[1])
        g = b + math.pi + math.radians(25)
        goal = [round(C + GOAL_RING * math.cos(g), 4), round(C + GOAL_RING * math.sin(g), 4)]
        # the waiting point: WAIT_D before the square zone's edge, on the way in
        r_wait = ZONE / 2 / max(abs(u[0]), abs(u[1])) + WAIT_D
        robots.append(
            {
                "id": f"r{i + 1}",
                "start": {
                    "x_m": round(start[0], 4),
                    "y_m": round(start[1], 4),
                    "heading_deg": round(math.degrees(b + math.pi), 4),
                },
                "goal": goal,
                "waypoints": [[C, C], goal],
                "waiting_point": [round(C + r_wait * u[0], 4), round(C + r_wait * u[1], 4)],
                "urgency": round(0.1 + 0.8 * i / max(1, n - 1), 4),
            }
        )
    return {
        "name": f"ring_{n}_robots",
        "title": f"{n} robots on a ring crossing one central shared zone",
        "workspace": {"x_m": [0.0, 2 * C], "y_m": [0.0, 2 * C]},
        "dt_s": dt,
        "timeout_s": round(ticks * dt, 6),
        "d_min_m": 0.5,
        "horizon_s": 1.5,
        "zone": {"center": [C, C], "length_m": ZONE, "width_m": ZONE, "approach_m": 1.0},
        "robots": robots,
    }


def robots_mode(counts: list[int], ticks: int, repeats: int) -> None:
    rules = load_rules(resolve("rules", "situation_aware"))
    header(
        f"bench_scaling --robots: µs per tick against robots, situation_aware, {ticks} ticks, "
        f"median of {repeats} trials, every tick computed"
    )
    print(
        f"{'robots':>6s} {'pairs':>5s} {'ticks':>6s} {'arrived':>7s} {'µs/tick':>9s} "
        f"{'µs/robot':>9s} {'µs/pair':>8s} {'tick ×':>7s} {'pairs ×':>7s} {'per-pair ×':>10s}"
    )
    scenarios = {n: scenario_from_mapping(ring_scenario(n, ticks), f"<ring {n}>") for n in counts}
    for sc in scenarios.values():
        run_trial(sc, rules, 0, 0, fast_forward=False)  # warm-up
    per_tick: dict[int, list[float]] = {n: [] for n in counts}
    ran: dict[int, list[int]] = {n: [] for n in counts}
    arrived: dict[int, list[int]] = {n: [] for n in counts}
    for k in range(repeats):  # round-robin over the robot counts: a burst of load hits them all
        for n in counts:
            t0 = time.perf_counter_ns()
            rec = run_trial(scenarios[n], rules, 0, k, fast_forward=False)
            per_tick[n].append((time.perf_counter_ns() - t0) / 1e3 / rec["ticks"])
            ran[n].append(rec["ticks"])
            arrived[n].append(sum(r["arrived"] for r in rec["robots"].values()))
    rows = []
    for n in counts:
        us, pairs = median(per_tick[n]), n * (n - 1) // 2
        rows.append((n, pairs, us))
        n0, p0, us0 = rows[0]
        print(
            f"{n:6d} {pairs:5d} {median(ran[n]):6d} {f'{median(arrived[n])}/{n}':>7s} {us:9.1f} "
            f"{us / n:9.1f} {us / pairs:8.1f} {us / us0:7.2f} {pairs / p0:7.2f} "
            f"{(us / pairs) / (us0 / p0):10.2f}"
        )
    worst = max(r[2] / r[1] for r in rows[1:]) / (rows[0][2] / rows[0][1]) if len(rows) > 1 else 1
    growth = [
        (math.log(b[2] / a[2]) / math.log(b[1] / a[1]))
        for a, b in zip(rows[:-1], rows[1:], strict=True)
        if b[1] > a[1]
    ]
    print(
        f"\n# per-pair cost, largest relative to {rows[0][0]} robots: {worst:.2f} → tick growth "
        f"{'at most linear' if worst <= 1.0 else 'FASTER than linear'} in robot pairs"
    )
    if growth:
        print(
            "# local exponent d log(tick) / d log(pairs) between successive N: "
            + ", ".join(f"{e:.2f}" for e in growth)
            + " (1 = linear in pairs, 0.5 = linear in robots)"
        )
    print(
        "# ticks = ticks run (a trial ends early only if all robots arrive); arrived = robots at"
        " their goal at the end (median)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, nargs="+", default=[10, 30, 100], help="trials per cell")
    ap.add_argument("--full", action="store_true", help="trials per cell 10, 30, 100, 300, 1000")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--robots", type=int, nargs="+", help="tick cost against robot count instead (2 3 4 8)"
    )
    ap.add_argument("--ticks", type=int, default=200, help="--robots: ticks per trial (200)")
    ap.add_argument("--repeats", type=int, default=7, help="--robots: trials per count (7)")
    args = ap.parse_args()
    if args.robots:
        if min(args.robots) < 2:
            ap.error("--robots: at least 2 robots")
        robots_mode(sorted(args.robots), args.ticks, args.repeats)
        return
    per_cell = [10, 30, 100, 300, 1000] if args.full else args.trials
    scenarios = [load_scenario(resolve("scenarios", s)) for s in PAPER_SCENARIOS]
    rulesets = [load_rules(resolve("rules", m)) for m in PAPER_METHODS]
    header(f"bench_scaling: campaign wall time against trials, serial and {args.workers} workers")
    w = args.workers
    print(
        f"{'per cell':>8s} {'trials':>7s} {'serial s':>9s} {'trials/s':>9s} "
        f"{f'{w} workers s':>12s} {'trials/s':>9s} {'speed-up':>8s} {'== serial':>9s}"
    )
    totals, serial_s, parallel_s = [], [], []
    for n in per_cell:
        jobs = plan(scenarios, rulesets, n, list(range(min(5, n))))
        t0 = time.perf_counter()
        serial = run_jobs(jobs, 1)
        t1 = time.perf_counter()
        parallel = run_jobs(jobs, w)
        t2 = time.perf_counter()
        totals.append(len(jobs))
        serial_s.append(t1 - t0)
        parallel_s.append(t2 - t1)
        print(
            f"{n:8d} {len(jobs):7d} {t1 - t0:9.2f} {len(jobs) / (t1 - t0):9.1f} "
            f"{t2 - t1:12.2f} {len(jobs) / (t2 - t1):9.1f} {(t1 - t0) / (t2 - t1):8.2f} "
            f"{str(parallel == serial):>9s}"
        )
    if len(totals) > 1:
        for name, ys in (("serial", serial_s), (f"{w} workers", parallel_s)):
            a, b = fit(totals, ys)
            print(
                f"# {name:10s} wall ≈ {a:6.2f} s + {b * 1e3:6.2f} ms × trials "
                f"(900 trials ≈ {a + 900 * b:.1f} s, 9000 ≈ {a + 9000 * b:.1f} s)"
            )


if __name__ == "__main__":
    main()
