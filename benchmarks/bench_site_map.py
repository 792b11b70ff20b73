"""Loading a Nav2 map, querying its clearance, and a tick on it (issue #21: "a Nav2 map of
1,000 × 1,000 cells loads in ≤ 1 s and a tick on it costs ≤ 1.2× the same scenario with its
obstacles as a few boxes").

    python benchmarks/bench_site_map.py [--size 1000] [--repeats 5] [--queries 100000]
        [--tick-size 1000] [--robots 3] [--tick-repeats 5]

Writes a warehouse-like map into a temporary folder — ``--size`` × ``--size`` cells at 5 cm,
walls around, rows of shelves (occupied, 0) with aisles and cross-aisles between them, a band
of unknown (205) cells, the rest free (254), as ``map_saver`` writes them — then times
``sa_rules.site_map.load_map`` (YAML, image decode, classification, the distance field) over
``--repeats`` loads, each in the same process (the first one apart: it pays the imports of
Pillow's plugins and numpy's first allocations), and ``clearance_m`` / ``occupied_at`` at
``--queries`` random points in the map (µs per call). Also the time of the size refusal of a
20,000 × 20,000 header.

Then the tick: a pair of scenarios in the temporary folder, the same site twice — a
``--tick-size`` × ``--tick-size`` map at 1 cm (10 m × 10 m at the default size) with four
shelves drawn in (0) on free floor (254), given as ``map:``; and the same four shelves as
``obstacles:`` boxes, ``workspace:`` the map's bounds, no map. Both have one ``zone:`` at the
centre and ``--robots`` robots (2 to 4) on drawn waypoints, two of them through the zone, so
the current engine runs either. Timed: ``sim.scenario.load_scenario`` of each (the map's YAML,
image, classification, distance field and covering rectangles, then the scenario's checks),
``--repeats`` loads after a first; and ``sim.trial.run_trial(scenario, rules)`` under
``rules/situation_aware.yaml`` with every tick computed (``fast_forward=False``), wall time
over ``record["ticks"]``, ``--tick-repeats`` trials after a warm-up. Prints the medians and the
ratio of the per-tick costs, map over boxes (the issue's bound: ≤ 1.2).
"""

from __future__ import annotations

import argparse
import random
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import header, median
from PIL import Image

from sa_rules.errors import SaRulesError
from sa_rules.rules import load_rules
from sa_rules.site_map import load_map
from sim.scenario import load_scenario
from sim.trial import run_trial

ROOT = Path(__file__).resolve().parents[1]

YAML = (
    "image: {image}\nresolution: 0.05\norigin: [-2.0, -3.0, 0.0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
)


def warehouse(size: int) -> np.ndarray:
    """Image rows (top first): walls, shelves 1 m deep in pairs, 2 m aisles, cross-aisles."""
    img = np.full((size, size), 254, np.uint8)
    img[:4], img[-4:], img[:, :4], img[:, -4:] = 0, 0, 0, 0
    for top in range(40, size - 60, 80):  # a double shelf: 40 cells (2 m), then a 2 m aisle
        img[top : top + 40, 40 : size - 40] = 0
        for cross in range(200, size - 100, 240):  # 3 m cross-aisles through the shelves
            img[top : top + 40, cross : cross + 60] = 254
    img[size // 2 : size // 2 + 20, size // 3 : size // 3 + 100] = 205  # unmapped floor
    return img


TICK_RESOLUTION_M = 0.01
SHELVES_M = ((2.0, 2.0, 4.0, 2.6), (6.0, 2.0, 8.0, 2.6), (2.0, 7.4, 4.0, 8.0), (6.0, 7.4, 8.0, 8.0))
"""The four shelves (xmin, ymin, xmax, ymax) of the 10 m × 10 m site, scaled with its size."""

TICK_ROBOTS = (  # id, start (x, y, heading), waypoints (the last is the goal), in 10 m units
    ("r1", (1.0, 5.0, 0), [(4.0, 5.0), (9.0, 5.0)]),  # west to east through the zone
    ("r2", (5.0, 1.0, 90), [(5.0, 4.0), (5.0, 6.8)]),  # south to north into the zone and out
    ("r3", (1.0, 9.0, 0), [(3.0, 9.0), (5.0, 8.8), (9.0, 8.8)]),  # along the north shelves
    ("r4", (9.0, 1.0, 180), [(5.8, 1.2), (1.0, 1.2)]),  # along the south shelves
)

TICK_SCENARIO = """\
name: bench_site_{kind}
title: bench_site_map, obstacles as {kind}
timeout_s: 90
d_min_m: 0.5
horizon_s: 1.5
{site}
zone: {{center: [{c:g}, {c:g}], length_m: 1.0, width_m: 1.0, approach_m: 1.0}}
robots:
{robots}"""


def shelf_map(size: int) -> np.ndarray:
    """Image rows (top first): free floor with the four shelves, ``size`` cells a side."""
    img = np.full((size, size), 254, np.uint8)
    scale = size * TICK_RESOLUTION_M / 10.0
    for xmin, ymin, xmax, ymax in SHELVES_M:
        i0, i1 = (round(v * scale / TICK_RESOLUTION_M) for v in (xmin, xmax))
        j0, j1 = (round(v * scale / TICK_RESOLUTION_M) for v in (ymin, ymax))
        img[size - j1 : size - j0, i0:i1] = 0
    return img


def tick_scenarios(folder: Path, size: int, robots: int) -> tuple[Path, Path]:
    """Write the map, its YAML and the two scenarios; return (with the map, with boxes)."""
    scale = size * TICK_RESOLUTION_M / 10.0
    side = size * TICK_RESOLUTION_M
    Image.fromarray(shelf_map(size)).save(folder / "shelves.pgm")
    (folder / "shelves.yaml").write_text(
        YAML.format(image="shelves.pgm")
        .replace("resolution: 0.05", f"resolution: {TICK_RESOLUTION_M}")
        .replace("origin: [-2.0, -3.0, 0.0]", "origin: [0.0, 0.0, 0.0]")
    )
    lines = []
    for rid, (x, y, heading), points in TICK_ROBOTS[:robots]:
        pts = [[round(px * scale, 6), round(py * scale, 6)] for px, py in points]
        lines += [
            f"  - id: {rid}",
            f"    start: {{x_m: {x * scale:g}, y_m: {y * scale:g}, heading_deg: {heading}}}",
            f"    goal: {pts[-1]}",
            f"    waypoints: {pts}",
        ]
    boxes = "\n".join(
        f"  - {{center: [{(a + c) / 2 * scale:g}, {(b + d) / 2 * scale:g}], "
        f"length_m: {(c - a) * scale:g}, width_m: {(d - b) * scale:g}}}"
        for a, b, c, d in SHELVES_M
    )
    sites = {
        "map": "map: shelves.yaml",
        "boxes": f"workspace: {{x_m: [0, {side:g}], y_m: [0, {side:g}]}}\nobstacles:\n{boxes}",
    }
    paths = []
    for kind, site in sites.items():
        text = TICK_SCENARIO.format(kind=kind, site=site, c=side / 2, robots="\n".join(lines))
        (folder / f"{kind}.yaml").write_text(text + "\n")
        paths.append(folder / f"{kind}.yaml")
    return paths[0], paths[1]


def tick_cost(folder: Path, size: int, robots: int, repeats: int) -> None:
    """The issue's tick measurement: load and per-tick cost, map against boxes."""
    with_map, with_boxes = tick_scenarios(folder, size, robots)
    rules = load_rules(ROOT / "rules" / "situation_aware.yaml")
    per_tick: dict[str, float] = {}
    obstacles: dict[str, list] = {}
    for name, path in (("map", with_map), ("boxes", with_boxes)):
        loads = []
        for _ in range(repeats + 1):
            start = time.perf_counter()
            sc = load_scenario(path)
            loads.append(time.perf_counter() - start)
        rec = run_trial(sc, rules, fast_forward=False)  # warm-up
        runs = []
        for _ in range(repeats):
            start = time.perf_counter()
            rec = run_trial(sc, rules, fast_forward=False)
            runs.append((time.perf_counter() - start) / rec["ticks"])
        per_tick[name] = median(runs)
        obstacles[name] = sorted(sc.site.obstacles)
        arrived = sum(r["arrived"] for r in rec["robots"].values())
        print(
            f"{name:>5}: {len(sc.site.obstacles)} obstacle rectangles; load first "
            f"{loads[0] * 1e3:7.1f} ms, median of {repeats} {median(loads[1:]) * 1e3:7.1f} ms; "
            f"{rec['ticks']} ticks ({arrived}/{robots} arrived, "
            f"{'success' if rec['success'] else 'timeout'}), "
            f"{per_tick[name] * 1e6:7.1f} µs per tick (median of {repeats}; "
            f"min {min(runs) * 1e6:.1f}, max {max(runs) * 1e6:.1f})"
        )
    a, b = obstacles["map"], obstacles["boxes"]
    if len(a) == len(b):
        gap = max(
            abs(u - v) for ra, rb in zip(a, b, strict=True) for u, v in zip(ra, rb, strict=True)
        )
        print(f"the map's rectangles are the boxes to within {gap:.1e} m")
    print(f"tick ratio, map / boxes: {per_tick['map'] / per_tick['boxes']:.3f}  (target ≤ 1.2)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--queries", type=int, default=100_000)
    ap.add_argument("--tick-size", type=int, default=1000, help="cells a side of the tick's map")
    ap.add_argument("--robots", type=int, default=3, choices=range(2, 5))
    ap.add_argument("--tick-repeats", type=int, default=5)
    args = ap.parse_args()
    header(f"bench_site_map: a {args.size} x {args.size} Nav2 map, load and clearance queries")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        Image.fromarray(warehouse(args.size)).save(folder / "warehouse.pgm")
        (folder / "warehouse.yaml").write_text(YAML.format(image="warehouse.pgm"))
        times = []
        for _ in range(args.repeats + 1):
            start = time.perf_counter()
            m = load_map(folder / "warehouse.yaml")
            times.append(time.perf_counter() - start)
        cells = m.width * m.height
        counts = {v: int((m.occupancy == v).sum()) for v in (0, 100, -1)}
        print(
            f"map: {m.width} x {m.height} cells = {cells:,}; free {counts[0]:,}, "
            f"occupied {counts[100]:,}, unknown {counts[-1]:,}"
        )
        print(f"load, first (imports, first allocations): {times[0] * 1e3:8.1f} ms")
        print(
            f"load, median of {args.repeats}:                 {median(times[1:]) * 1e3:8.1f} ms"
            f"  (min {min(times[1:]) * 1e3:.1f}, max {max(times[1:]) * 1e3:.1f}; target 1000)"
        )
        print(f"  per cell: {median(times[1:]) / cells * 1e9:.0f} ns")

        rng = random.Random(0)
        b = m.bounds
        pts = [
            (rng.uniform(b.xmin, b.xmax), rng.uniform(b.ymin, b.ymax)) for _ in range(args.queries)
        ]
        for name, fn in (("clearance_m", m.clearance_m), ("occupied_at", m.occupied_at)):
            runs = []
            for _ in range(3):
                start = time.perf_counter()
                for x, y in pts:
                    fn(x, y)
                runs.append(time.perf_counter() - start)
            print(
                f"{name}: {median(runs) / args.queries * 1e6:.2f} µs per call "
                f"({args.queries:,} random points, median of 3)"
            )

        (folder / "big.pgm").write_bytes(b"P5\n20000 20000\n255\n" + bytes(16))
        (folder / "big.yaml").write_text(YAML.format(image="big.pgm"))
        start = time.perf_counter()
        try:
            load_map(folder / "big.yaml")
        except SaRulesError:
            pass
        print(f"20,000 x 20,000 header refused in {(time.perf_counter() - start) * 1e3:.1f} ms")

        print()
        side = args.tick_size * TICK_RESOLUTION_M
        print(
            f"tick: a {args.tick_size} x {args.tick_size} map at {TICK_RESOLUTION_M:g} m "
            f"({side:g} m x {side:g} m, four shelves) against the same shelves as boxes, "
            f"{args.robots} robots, one zone, rules/situation_aware.yaml"
        )
        tick_cost(folder, args.tick_size, args.robots, args.tick_repeats)


if __name__ == "__main__":
    main()
