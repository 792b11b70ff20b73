"""Loading a Nav2 map and querying its clearance (issue #21: a 1,000 × 1,000 map loads in ≤ 1 s).

    python benchmarks/bench_site_map.py [--size 1000] [--repeats 5] [--queries 100000]

Writes a warehouse-like map into a temporary folder — ``--size`` × ``--size`` cells at 5 cm,
walls around, rows of shelves (occupied, 0) with aisles and cross-aisles between them, a band
of unknown (205) cells, the rest free (254), as ``map_saver`` writes them — then times
``sa_rules.site_map.load_map`` (YAML, image decode, classification, the distance field) over
``--repeats`` loads, each in the same process (the first one apart: it pays the imports of
Pillow's plugins and numpy's first allocations), and ``clearance_m`` / ``occupied_at`` at
``--queries`` random points in the map (µs per call). Also the time of the size refusal of a
20,000 × 20,000 header. Prints the medians.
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
from sa_rules.site_map import load_map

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--queries", type=int, default=100_000)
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


if __name__ == "__main__":
    main()
