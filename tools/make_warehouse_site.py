"""Write the shipped ``warehouse`` shift site: its Nav2 map (PGM + YAML) and its scenario.

    python tools/make_warehouse_site.py          # writes scenarios/sites/warehouse.yaml, maps/
    python tools/make_warehouse_site.py --check  # exit 1 if the committed files differ

The site: four north-south aisles cross three east-west cross-aisles; each of the twelve
crossings is a shared zone (one robot at a time). Between them stand six shelf blocks, each
with two pick bays on each long face (24 pick stations). Six packing stations (place) stand on
the south wall, and 21 depots on the north, west and east walls. Every aisle and cross-aisle
has a lane each way, keeping right 0.4 m off its centre line; each station and depot hangs off
its nearest lane by a short spur, driven both ways. The shelves (bays cut into them) and the
walls are the map's occupied cells; the scenario gives no boxes of its own.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "scenarios" / "sites"
RES = 0.05
WIDTH, HEIGHT = 19.0, 16.0
AISLES = [2.0, 7.0, 12.0, 17.0]  # x of the north-south aisles
ROWS = [2.0, 8.0, 14.0]  # y of the east-west cross-aisles
HALF = 1.0  # half an aisle's width (and of a crossing zone)
LANE = 0.4  # a lane's offset from its aisle's centre line
BAY_DEPTH, BAY_HALF = 0.7, 0.45  # a pick bay cut into a shelf face
STATION_IN = 0.2  # how far into its bay a pick station stands
WALL = 0.1  # the occupied border


def blocks() -> list[tuple[float, float, float, float]]:
    """The shelf blocks: (x0, y0, x1, y1)."""
    out = []
    for xa, xb in zip(AISLES, AISLES[1:], strict=False):
        for ya, yb in zip(ROWS, ROWS[1:], strict=False):
            out.append((xa + HALF, ya + HALF, xb - HALF, yb - HALF))
    return out


def bays() -> list[tuple[str, float, float, float, float, float, float]]:
    """Each pick bay: (station id, station x, y, lane x, and the bay's x0, x1)."""
    out = []
    for k, (x0, y0, x1, y1) in enumerate(blocks()):
        for side, face, into in (("w", x0, 1.0), ("e", x1, -1.0)):
            lane_x = face - into * (HALF - LANE)
            for n, y in enumerate((y0 + 1.3, y1 - 1.3)):
                x = face + into * STATION_IN
                lo, hi = sorted((face, face + into * BAY_DEPTH))
                out.append((f"shelf{k + 1}{side}{n + 1}", x, y, lane_x, lo, hi))
    return out


def layout():
    """Stations (id, (x, y), phase, lane node (x, y)), depots ((x, y), heading, node)."""
    picks = [(sid, (x, y), "pick", (lane_x, y)) for sid, x, y, lane_x, _lo, _hi in bays()]
    places = []
    for xa, xb in zip(AISLES, AISLES[1:], strict=False):
        for x in (xa + HALF + 1.0, xb - HALF - 1.0):
            places.append((f"pack{len(places) + 1}", (x, 0.6), "place", (x, ROWS[0] - LANE)))
    depots = []
    for xa, xb in zip(AISLES, AISLES[1:], strict=False):
        for x in np.linspace(xa + HALF + 0.6, xb - HALF - 0.6, 3):
            depots.append(
                ((round(float(x), 3), 15.4), 270.0, (round(float(x), 3), ROWS[-1] + LANE))
            )
    for ya, yb in zip(ROWS, ROWS[1:], strict=False):
        for y in np.linspace(ya + HALF + 1.0, yb - HALF - 1.0, 3):
            y = round(float(y), 3)
            depots.append(((0.55, y), 0.0, (AISLES[0] - LANE, y)))
            depots.append(((WIDTH - 0.55, y), 180.0, (AISLES[-1] + LANE, y)))
    return picks + places, depots


def occupancy() -> np.ndarray:
    """True where occupied, row 0 at the bottom (y = 0)."""
    ny, nx = round(HEIGHT / RES), round(WIDTH / RES)
    occ = np.zeros((ny, nx), dtype=bool)
    ys = (np.arange(ny) + 0.5) * RES
    xs = (np.arange(nx) + 0.5) * RES

    def fill(x0, y0, x1, y1, value=True):
        occ[np.ix_((ys > y0) & (ys < y1), (xs > x0) & (xs < x1))] = value

    for x0, y0, x1, y1 in blocks():
        fill(x0, y0, x1, y1)
    for _sid, _x, y, _lane, lo, hi in bays():  # the bays, cut from the face into the shelf
        fill(lo - RES, y - BAY_HALF, hi, y + BAY_HALF, False)
    occ[:, :2] = occ[:, -2:] = True
    occ[:2, :] = occ[-2:, :] = True
    return occ


def pgm(occ: np.ndarray) -> bytes:
    img = np.where(occ, 0, 254).astype(np.uint8)[::-1]  # the image's first row is the top
    return f"P5\n{img.shape[1]} {img.shape[0]}\n255\n".encode() + img.tobytes()


def f(v: float) -> str:
    return f"{round(v, 3):g}"


def pt(p) -> str:
    return f"[{f(p[0])}, {f(p[1])}]"


def scenario() -> str:
    stations, depots = layout()
    nodes: dict[tuple[float, float], str] = {}
    lines_nodes: list[str] = []

    def node(p, name=None) -> str:
        p = (round(p[0], 3), round(p[1], 3))
        if p not in nodes:
            nodes[p] = name or f"n{len(nodes) + 1}"
            lines_nodes.append(f"    {nodes[p]}: {pt(p)}")
        return nodes[p]

    # lane nodes: the four lane crossings of each crossing, and each spur's foot
    for x in AISLES:
        for y in ROWS:
            for dx in (-LANE, LANE):
                for dy in (-LANE, LANE):
                    node((x + dx, y + dy))
    spurs = []
    for sid, _at, _phase, foot in stations:
        spurs.append((sid, node(foot)))
    for k, (_at, _h, foot) in enumerate(depots):
        spurs.append((f"depot{k + 1}", node(foot)))
    # the lanes: each a line of nodes, in driving order
    edges = []
    for x in AISLES:
        for dx, up in ((LANE, True), (-LANE, False)):  # northbound keeps right: east of centre
            pts = sorted((p for p in nodes if abs(p[0] - (x + dx)) < 1e-6), key=lambda p: p[1])
            pts = pts if up else pts[::-1]
            edges += [(nodes[a], nodes[b]) for a, b in zip(pts, pts[1:], strict=False)]
    for y in ROWS:
        for dy, east in ((-LANE, True), (LANE, False)):  # eastbound keeps right: south of centre
            pts = sorted((p for p in nodes if abs(p[1] - (y + dy)) < 1e-6), key=lambda p: p[0])
            pts = pts if east else pts[::-1]
            edges += [(nodes[a], nodes[b]) for a, b in zip(pts, pts[1:], strict=False)]
    out = [
        "# yaml-language-server: $schema=../../schemas/scenario.schema.json",
        "# Generated by tools/make_warehouse_site.py: edit that, not this.",
        "name: warehouse",
        "title: A warehouse shift site, shelves and crossings on a Nav2 map",
        "description: >",
        "  Four north-south aisles cross three east-west cross-aisles; each of the twelve",
        "  crossings is a shared zone (one robot at a time). Six shelf blocks stand between them,",
        "  each with two pick bays on each long face (24 pick stations); six packing stations",
        "  (place) stand on the south wall and 21 depots on the north, west and east walls. Every",
        "  aisle has a lane each way, keeping right; stations and depots hang off the nearest",
        "  lane by a spur. Tasks (a pick bay, then a packing station) arrive at 600 an hour and",
        "  go to the nearest idle robot. The shelves and walls are the map's occupied cells.",
        "map: maps/warehouse.yaml",
        "timeout_s: 60",
        "d_min_m: 0.5",
        "horizon_s: 1.5",
        "zones:",
    ]
    for c, x in enumerate(AISLES):
        for r, y in enumerate(ROWS):
            out.append(
                f"  - {{id: x{c + 1}{'abc'[r]}, center: {pt((x, y))}, length_m: {f(2 * HALF)}, "
                f"width_m: {f(2 * HALF)}, approach_m: 1.0}}"
            )
    out.append("stations:")
    for sid, at, phase, _foot in stations:
        dwell = "{uniform: [4, 8]}" if phase == "pick" else "5"
        out.append(f"  - {{id: {sid}, at: {pt(at)}, phase: {phase}, dwell_s: {dwell}}}")
    out.append("depots:")
    for at, heading, _foot in depots:
        out.append(f"  - {{at: {pt(at)}, heading_deg: {f(heading)}}}")
    out += ["lanes:", "  nodes:", *lines_nodes, "  edges:"]
    out += [f"    - [{a}, {b}]" for a, b in edges]
    out.append("  two_way:")
    out += [f"    - [{s}, {n}]" for s, n in spurs]
    out += [
        "tasks:",
        "  generator: {rate_per_h: 600, backlog: 20, assign: nearest}",
        "",
    ]
    return "\n".join(out)


MAP_YAML = (
    "image: warehouse.pgm\nmode: trinary\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n"
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the committed files differ")
    args = ap.parse_args()
    files = {
        OUT / "warehouse.yaml": scenario().encode(),
        OUT / "maps" / "warehouse.yaml": MAP_YAML.encode(),
        OUT / "maps" / "warehouse.pgm": pgm(occupancy()),
    }
    stale = [p for p, data in files.items() if not p.exists() or p.read_bytes() != data]
    if args.check:
        for p in stale:
            print(f"{p} is not what tools/make_warehouse_site.py writes", file=sys.stderr)
        return 1 if stale else 0
    for p, data in files.items():
        p.parent.mkdir(exist_ok=True)
        p.write_bytes(data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
