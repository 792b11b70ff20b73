"""A small site written into a folder: a Nav2 map (PGM + YAML) with two shelves and a wall
gap, two shared zones, three robots with waiting points given and computed. Shared by the
tests of pictures, bags and ``check`` on sites."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

RESOLUTION_M = 0.05
WIDTH, HEIGHT = 120, 80
"""Cells: 6 m × 4 m at 5 cm."""
SHELVES = ((0.6, 2.8, 1.4, 3.4), (4.4, 0.6, 5.4, 1.2))
"""Occupied boxes (xmin, ymin, xmax, ymax), metres: what the map's ``rectangles()`` give."""
UNKNOWN_BOX = (5.4, 3.2, 5.8, 3.6)
"""A patch of unmapped floor (205), metres."""

MAP_YAML = (
    "image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
)

SCENARIO = """\
name: two_zone_site
title: Two zones on a map
description: Three robots, two shared zones, a Nav2 map with two shelves.
timeout_s: 40
d_min_m: 0.5
horizon_s: 1.5
map: {map}
zones:
  - {{id: west, center: [2.0, 2.0], length_m: 0.8, width_m: 0.8, approach_m: 0.8}}
  - {{id: east, center: [4.0, 2.0], length_m: 0.8, width_m: 0.8, approach_m: 0.8}}
robots:
  - id: r1
    start: {{x_m: 0.5, y_m: 2.0, heading_deg: 0}}
    goal: [5.5, 2.0]
    waypoints: [[5.5, 2.0]]
    waiting_points: {{west: [1.2, 2.0], east: [3.2, 2.0]}}
  - id: r2
    start: {{x_m: 2.0, y_m: 0.5, heading_deg: 90}}
    goal: [2.0, 3.6]
    waypoints: [[2.0, 3.6]]
  - id: r3
    start: {{x_m: 4.0, y_m: 3.5, heading_deg: -90}}
    goal: [4.0, 0.4]
    waypoints: [[4.0, 0.4]]
    waiting_points: {{east: [4.0, 2.8]}}
"""


def map_pixels() -> np.ndarray:
    """The map image (rows from the top, as written): free 254, shelves 0, unknown 205."""
    img = np.full((HEIGHT, WIDTH), 254, np.uint8)
    for box, value in [*((b, 0) for b in SHELVES), (UNKNOWN_BOX, 205)]:
        i0, j0, i1, j1 = (round(v / RESOLUTION_M) for v in box)
        img[HEIGHT - j1 : HEIGHT - j0, i0:i1] = value
    return img


def write_site(folder: Path, *, image: str = "site.pgm", scenario: str | None = None) -> Path:
    """Write the map (``image`` + ``site_map.yaml``) and the scenario; return the scenario."""
    Image.fromarray(map_pixels()).save(folder / image)
    (folder / "site_map.yaml").write_text(MAP_YAML.format(image=image))
    path = folder / "site.yaml"
    path.write_text(scenario if scenario is not None else SCENARIO.format(map="site_map.yaml"))
    return path
