"""Per-step cost of the same two-robot 4 m × 4 m crossing in ir-sim and in sa-rules.

    pip install ir-sim        # optional benchmark dependency (import name: irsim)
    python benchmarks/compare_irsim.py [--episodes N]

The crossing is the shipped S2 scenario (s2_intersection): r1 west → east along y = 2, r2
south → north along x = 2, both reaching the 1 m × 1 m centre zone at once. The ir-sim world is
built from that scenario's spec (workspace, starts, goals, footprint radius, v_max, ω_max,
dt; arrival within ir-sim's default goal_threshold of 0.1 m, which its rvo needs, where sa-rules
uses 0.05 m), written to a temporary YAML file and run headless in the same process, in two
variants:

- dash: each robot drives straight at its goal, no decisions at all (collision_mode
  'unobstructed', so they pass through each other; collisions are still checked);
- rvo: reciprocal velocity obstacles, ir-sim's own avoidance (collision_mode 'stop').

ir-sim: every env.step() timed (median, mean) until both robots are done or the scenario's
timeout. sa-rules, for each shipped method: the mean is whole run_trial wall time / ticks with no
observer (a full tick: perception, rules, projection, decision, controller, safety filter, step,
metrics, for both robots); the median is over ticks timed through the observer hook with
explain off (see bench_tick.py). Ratio = mean / the sa-rules situation_aware mean. Without ir-sim
installed, only the sa-rules side is reported and the script still exits 0.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import sys
import tempfile
import time

import yaml
from _common import header, median
from bench_tick import traced_ticks

from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, resolve
from sim.scenario import load_scenario
from sim.trial import run_trial


def irsim_world(spec, behavior: str) -> dict:
    """An ir-sim world dict for the scenario's two robots (starts, goals, limits, dt)."""
    ws, c = spec.workspace, spec.controller
    robots = spec.robots
    beh = (
        {"name": "dash"}
        if behavior == "dash"
        else {"name": "rvo", "vxmax": c.v_max_mps, "vymax": c.v_max_mps, "acce": 1.0, "factor": 1.0}
    )
    return {
        "world": {
            "height": ws.y_m[1] - ws.y_m[0], "width": ws.x_m[1] - ws.x_m[0],
            "offset": [ws.x_m[0], ws.y_m[0]], "step_time": spec.dt_s, "sample_time": spec.dt_s,
            "collision_mode": "unobstructed" if behavior == "dash" else "stop",
            "control_mode": "auto",
        },
        "robot": [{
            "number": len(robots), "distribution": {"name": "manual"},
            "kinematics": {"name": "diff"},
            "shape": [{"name": "circle", "radius": spec.footprint_radius_m}] * len(robots),
            "state": [[r.start.x_m, r.start.y_m, math.radians(r.start.heading_deg)] for r in robots],
            "goal": [[*r.goal, math.radians(r.start.heading_deg)] for r in robots],
            "vel_min": [-c.v_max_mps, -c.omega_max_radps],
            "vel_max": [c.v_max_mps, c.omega_max_radps],
            "behavior": [beh] * len(robots),
        }],
    }  # fmt: skip


def run_irsim(irsim, spec, behavior: str, episodes: int) -> tuple[list[float], int, str]:
    """µs of every env.step() over ``episodes`` runs; steps of the last run; how it ended."""
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        yaml.safe_dump(irsim_world(spec, behavior), f)
    steps_us: list[float] = []
    try:
        for _ in range(episodes):
            env = irsim.make(f.name, display=False, headless=True, log_level="ERROR")
            n, limit = 0, round(spec.timeout_s / spec.dt_s)
            while n < limit and not env.done():
                t0 = time.perf_counter_ns()
                env.step()
                steps_us.append((time.perf_counter_ns() - t0) / 1e3)
                n += 1
            ended = "both at goal" if env.done() else "timeout"
            ended += ", collided" if any(r.collision for r in env.robot_list) else ""
            env.end(0)
    finally:
        os.unlink(f.name)
    return steps_us, n, ended


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=5, help="runs of each side (default 5)")
    args = ap.parse_args()
    sc = load_scenario(resolve("scenarios", "s2_intersection"))
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # ir-sim prints its backend probing
            import irsim
        version = irsim.__version__
    except Exception as exc:  # noqa: BLE001 - any failure to import means "not available"
        irsim, version = None, f"not available ({type(exc).__name__}: {exc})"
    header(f"compare_irsim: S2 4 m × 4 m crossing, {args.episodes} runs each; ir-sim {version}")
    print(
        f"{'simulator':10s} {'controller':26s} {'steps':>6s} {'median µs':>10s} {'mean µs':>9s} "
        f"{'ratio':>7s}  end of run"
    )
    rows = []
    for m in PAPER_METHODS:
        rs = load_rules(resolve("rules", m))
        run_trial(sc, rs, 0, 0)  # warm-up
        t0, ticks = time.perf_counter_ns(), 0
        for k in range(args.episodes):
            rec = run_trial(sc, rs, 0, k)
            ticks += rec["ticks"]
        mean = (time.perf_counter_ns() - t0) / 1e3 / ticks
        med = median(traced_ticks(sc, rs, 0, args.episodes, explain=False))
        end = "success" if rec["success"] else "timeout"
        end += f", min distance {rec['min_distance_m']:.2f} m"
        rows.append((m, rec["ticks"], med, mean, end))
    ref = next(mean for m, _, _, mean, _ in rows if m == "situation_aware")
    for m, n, med, mean, end in rows:
        print(f"{'sa-rules':10s} {m:26s} {n:6d} {med:10.1f} {mean:9.1f} {mean / ref:7.2f}  {end}")
    if irsim is None:
        print("\n# ir-sim could not be imported, so only the sa-rules side was measured.")
        print("# Install the optional dependency with `pip install ir-sim` and run again.")
        return
    for behavior, label in (("dash", "dash (no decisions)"), ("rvo", "rvo (reciprocal avoidance)")):
        try:
            steps, n, ended = run_irsim(irsim, sc.spec, behavior, args.episodes)
        except Exception as exc:  # noqa: BLE001 - report and carry on
            print(f"{'ir-sim':10s} {label:26s} failed: {type(exc).__name__}: {exc}")
            continue
        mean = sum(steps) / len(steps)
        print(
            f"{'ir-sim':10s} {label:26s} {n:6d} {median(steps):10.1f} {mean:9.1f} "
            f"{mean / ref:7.2f}  {ended}"
        )
    print(
        "\n# µs per step for both robots; steps = of the last run. sa-rules mean: whole trials, no"
    )
    print("# observer; median: per tick via the observer, explain off. ratio = mean / sa-rules")
    print("# situation_aware mean (ir-sim's dash makes no decisions at all).")


if __name__ == "__main__":
    sys.exit(main())
