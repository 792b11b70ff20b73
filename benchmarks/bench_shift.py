"""A shift's wall time and peak memory, beside ir-sim's bare physics for the same robots and steps.

    python benchmarks/bench_shift.py [--site warehouse] [--robots 8] [--hours 8] [--rules situation_aware]
        [--irsim-steps 3000]

Runs one shift (``sim.studies.shifts.run_shift``, seed 0, fast-forward on as ``sa-rules shift``
runs it) in this process and reports its wall time, ticks, the wall time per tick and the
process's peak RSS (``ru_maxrss``: run once per shift length, in a fresh process, to compare a
1-hour with an 8-hour shift). Then, with ir-sim installed (``pip install ir-sim``; without it
the script says so and still exits 0), ir-sim's bare ``env.step()`` for the same number of
diff-drive robots (radius, v_max, ω_max and dt of the site, 'dash' to a common goal,
collisions unchecked), headless, in the same process: ``--irsim-steps`` steps after 50 of
warm-up, the mean per step, times the shift's ticks (the physics of the same steps, with no
decisions at all).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import resource
import sys
import tempfile
import time

import yaml
from _common import header

from sa_rules.rules import load_rules
from sim.catalog import resolve
from sim.scenario import load_site
from sim.studies.shifts import run_shift


def irsim_step_s(spec, robots: int, steps: int) -> float | None:
    """ir-sim's mean wall time per env.step() for ``robots`` robots on the site (None: not
    installed)."""
    try:
        import irsim
    except ImportError:
        return None
    ws, c = spec.workspace, spec.controller
    world = {
        "world": {
            "height": ws.y_m[1] - ws.y_m[0], "width": ws.x_m[1] - ws.x_m[0],
            "offset": [ws.x_m[0], ws.y_m[0]], "step_time": spec.dt_s, "sample_time": spec.dt_s,
            "collision_mode": "unobstructed",
        },
        "robot": [{
            "number": robots,
            "distribution": {"name": "random", "range_low": [ws.x_m[0] + 1, ws.y_m[0] + 1, -3.14],
                             "range_high": [ws.x_m[1] - 1, ws.y_m[1] - 1, 3.14]},
            "kinematics": {"name": "diff"},
            "shape": {"name": "circle", "radius": spec.footprint_radius_m},
            "behavior": {"name": "dash"},
            "goal": [(ws.x_m[0] + ws.x_m[1]) / 2, (ws.y_m[0] + ws.y_m[1]) / 2, 0],
            "vel_min": [-c.v_max_mps, -c.omega_max_radps],
            "vel_max": [c.v_max_mps, c.omega_max_radps],
        }],
    }  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "world.yaml")
        with open(path, "w") as f:
            yaml.safe_dump(world, f)
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            env = irsim.make(path, display=False, disable_all_plot=True)
            for _ in range(50):
                env.step()
            t0 = time.perf_counter()
            for _ in range(steps):
                env.step()
            took = time.perf_counter() - t0
            env.end(0)
    return took / steps


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--site", default="warehouse")
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--hours", type=float, default=8.0)
    ap.add_argument("--rules", default="situation_aware")
    ap.add_argument("--irsim-steps", type=int, default=3000)
    args = ap.parse_args()
    header(f"shift: {args.site}, {args.robots} robots, {args.hours:g} h, {args.rules}")
    scenario = load_site(resolve("sites", args.site), args.robots)
    rules = load_rules(resolve("rules", args.rules))
    t0 = time.perf_counter()
    rec = run_shift(scenario, rules, args.hours, 0)
    wall = time.perf_counter() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    ticks = rec["ticks"]
    print(
        f"sa-rules shift: {wall:.1f} s wall for {ticks} ticks ({wall / ticks * 1e6:.0f} µs per tick)"
    )
    print(
        f"  {rec['tasks_completed']} tasks, {rec['collisions']} collisions, {rec['conflicts']} zone conflicts"
    )
    print(f"  peak RSS {rss_mb:.1f} MB")
    step = irsim_step_s(scenario.spec, args.robots, args.irsim_steps)
    if step is None:
        print("ir-sim: not installed (pip install ir-sim) — its side skipped")
        return 0
    physics = step * ticks
    print(
        f"ir-sim 'dash' physics, {args.robots} robots: {step * 1e3:.2f} ms per step "
        f"(mean of {args.irsim_steps}); the same {ticks} steps: {physics:.0f} s"
    )
    print(f"ratio ir-sim bare physics / sa-rules shift: {physics / wall:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
