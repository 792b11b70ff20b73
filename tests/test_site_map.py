"""sa_rules.site_map: Nav2 map_server maps, classified as map_server does; the distance field
against brute force; the clearance bound; every bad input as one located line.

The expected cell values are written from the map_server documentation's formulas
(``p = (255 − x) / 255``, strict thresholds) and Humble's ``map_io.cpp`` (alpha averaged in
trinary mode, non-opaque = unknown in scale mode, raw = the value), not from the module's code.
Fixtures are written by the tests with Pillow into ``tmp_path``.
"""

from __future__ import annotations

import math
import re
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from sa_rules.errors import SaRulesError
from sa_rules.geometry import Rect, distance_to_rect
from sa_rules.site_map import (
    MAX_CELLS,
    OccupancyMap,
    load_map,
    squared_distance_to_blocked,
)

OCC, FREE_T = 0.65, 0.196
YAML = (
    "image: {image}\n"
    "resolution: 0.05\n"
    "origin: [0.0, 0.0, 0.0]\n"
    "negate: 0\n"
    "occupied_thresh: 0.65\n"
    "free_thresh: 0.196\n"
)


def write_map(
    tmp_path: Path,
    pixels: np.ndarray | None = None,
    *,
    name: str = "map.pgm",
    yaml_text: str | None = None,
    **fields: object,
) -> Path:
    """Write ``pixels`` (image rows, top first) as ``name`` and a map YAML naming it; ``fields``
    replace (or add) the YAML's values."""
    if pixels is not None:
        Image.fromarray(pixels).save(tmp_path / name)
    text = yaml_text if yaml_text is not None else YAML.format(image=name)
    for key, value in fields.items():
        line = f"{key}: {value}\n"
        if re.search(rf"^{key}:", text, flags=re.M):
            text = re.sub(rf"^{key}:.*\n", line.replace("\\", "\\\\"), text, flags=re.M)
        else:
            text += line
    path = tmp_path / "map.yaml"
    path.write_text(text)
    return path


ALL_GRAYS = np.arange(256, dtype=np.uint8).reshape(16, 16)


def cells_of(m: OccupancyMap) -> np.ndarray:
    """The occupancy values in image order (row 0 at the top), to compare with the pixels."""
    return m.occupancy[::-1]


def trinary(p: float) -> int:
    return 100 if p > OCC else (0 if p < FREE_T else -1)


def scale(p: float) -> int:
    if p > OCC:
        return 100
    if p < FREE_T:
        return 0
    return int(np.rint((p - FREE_T) / (OCC - FREE_T) * 100))


# --- classification, as map_server ----------------------------------------------------------


@pytest.mark.parametrize("negate", [0, 1])
def test_trinary_every_gray_value(tmp_path, negate):
    m = load_map(write_map(tmp_path, ALL_GRAYS, negate=negate))
    p = (ALL_GRAYS / 255.0) if negate else (255 - ALL_GRAYS.astype(int)) / 255.0
    expected = np.vectorize(trinary)(p)
    assert (cells_of(m) == expected).all()
    assert (m.occupied == (m.occupancy != 0)).all()
    # the documented landmarks: black occupied, white free, map_saver's 205 unknown
    if not negate:
        assert cells_of(m)[0, 0] == 100 and cells_of(m)[15, 15] == 0
        assert cells_of(m).ravel()[205] == -1 and cells_of(m).ravel()[254] == 0


@pytest.mark.parametrize("negate", [0, 1])
def test_scale_every_gray_value(tmp_path, negate):
    m = load_map(write_map(tmp_path, ALL_GRAYS, negate=negate, mode="scale"))
    p = (ALL_GRAYS / 255.0) if negate else (255 - ALL_GRAYS.astype(int)) / 255.0
    assert (cells_of(m) == np.vectorize(scale)(p)).all()
    assert m.mode == "scale"
    assert set(np.unique(m.occupancy)) > {0, 100, 1, 99}  # the gradient in between


@pytest.mark.parametrize("negate", [0, 1])
def test_raw_is_the_value_and_ignores_negate(tmp_path, negate):
    m = load_map(write_map(tmp_path, ALL_GRAYS, negate=negate, mode="raw"))
    x = ALL_GRAYS.astype(int)
    assert (cells_of(m) == np.where(x <= 100, x, -1)).all()
    assert m.occupied.sum() == 255  # only value 0 is free


def test_mode_is_case_insensitive_and_defaults_to_trinary(tmp_path):
    assert load_map(write_map(tmp_path, ALL_GRAYS, mode="Scale")).mode == "scale"
    assert load_map(write_map(tmp_path, ALL_GRAYS)).mode == "trinary"


def test_rgb_channels_are_averaged(tmp_path):
    rgb = np.array([[[255, 0, 0], [255, 255, 0], [255, 255, 240], [30, 60, 90]]], np.uint8)
    m = load_map(write_map(tmp_path, rgb, name="map.png"))
    means = rgb.astype(int).sum(axis=2) / 3  # 85, 170, 250, 60
    assert list(cells_of(m)[0]) == [trinary((255 - x) / 255) for x in means[0]]
    assert list(cells_of(m)[0]) == [100, -1, 0, 100]


def test_alpha_is_averaged_in_trinary_mode(tmp_path):
    """Humble averages alpha (255 = opaque) in as a fourth channel in trinary mode."""
    rgba = np.array(
        [[[0, 0, 0, 255], [255, 255, 255, 0], [255, 255, 255, 255], [0, 0, 0, 0]]], np.uint8
    )
    m = load_map(write_map(tmp_path, rgba, name="map.png"))
    # opaque black: mean 63.75 -> p 0.75; transparent white: 191.25 -> 0.25; transparent black:
    # 0 -> 1.0
    assert list(cells_of(m)[0]) == [100, -1, 0, 100]
    la = np.array([[[255, 0], [255, 255], [0, 255]]], np.uint8)  # gray + alpha: (3L + A) / 4
    m = load_map(write_map(tmp_path, la, name="map.png", mode="trinary"))
    assert list(cells_of(m)[0]) == [-1, 0, 100]


def test_alpha_in_scale_mode_makes_the_cell_unknown(tmp_path):
    rgba = np.array([[[0, 0, 0, 255], [255, 255, 255, 254], [255, 255, 255, 255]]], np.uint8)
    m = load_map(write_map(tmp_path, rgba, name="map.png", mode="scale"))
    assert list(cells_of(m)[0]) == [100, -1, 0]
    m = load_map(write_map(tmp_path, rgba, name="map.png", mode="raw"))  # raw: RGB only
    assert list(cells_of(m)[0]) == [0, -1, -1]


def test_palette_one_bit_and_16_bit_images(tmp_path):
    im = Image.fromarray(np.array([[0, 254, 205]], np.uint8)).convert("P")
    im.save(tmp_path / "p.png")
    assert list(cells_of(load_map(write_map(tmp_path, image="p.png")))[0]) == [100, 0, -1]
    Image.fromarray(np.array([[False, True]])).save(tmp_path / "b.png")
    assert list(cells_of(load_map(write_map(tmp_path, image="b.png")))[0]) == [100, 0]
    body = np.array([[0, 65535, 32768]], ">u2").tobytes()
    (tmp_path / "w.pgm").write_bytes(b"P5\n3 1\n65535\n" + body)
    assert list(cells_of(load_map(write_map(tmp_path, image="w.pgm")))[0]) == [100, 0, -1]
    (tmp_path / "a.pgm").write_bytes(b"P2\n3 1\n255\n0 254 205\n")  # plain (ASCII) PGM
    assert list(cells_of(load_map(write_map(tmp_path, image="a.pgm")))[0]) == [100, 0, -1]


# --- geometry: the y flip, the origin, the image path ---------------------------------------


def test_image_row_zero_is_the_top_and_origin_is_the_lower_left_corner(tmp_path):
    img = np.full((3, 4), 254, np.uint8)
    img[0, 2] = 0  # top row, third column
    path = write_map(tmp_path, img, resolution=0.5, origin="[1.0, 2.0, 0.0]")
    m = load_map(path)
    assert (m.width, m.height, m.resolution_m, m.origin_m) == (4, 3, 0.5, (1.0, 2.0))
    assert m.bounds == Rect(1.0, 2.0, 3.0, 3.5)
    assert np.argwhere(m.occupied).tolist() == [[2, 2]]  # [j, i]: top row is j = height - 1
    # cell row r of the image lies at y = origin_y + (height - 1 - r) * resolution
    assert m.occupied_at(1.0 + 2.25 * 0.5 - 1e-9 + 0.1, 2.0 + 2 * 0.5 + 0.01)
    assert m.occupied_at(2.0, 3.0) and m.occupied_at(2.4999, 3.4999)
    assert not m.occupied_at(2.0, 2.9999) and not m.occupied_at(1.9999, 3.2)
    assert m.cell_of(1.0, 2.0) == (0, 0) and m.cell_of(0.9999, 2.0) is None
    assert m.occupied_at(0.0, 0.0) and m.occupied_at(3.0, 2.5)  # outside: not free
    assert m.occupied_at(math.nan, 2.5) and m.clearance_m(math.nan, 2.5) == 0.0
    xs, ys = m.cell_centres_m()
    assert xs.tolist() == [1.25, 1.75, 2.25, 2.75] and ys.tolist() == [2.25, 2.75, 3.25]
    # occupancy.ravel() is the OccupancyGrid's data: data[width * (height - y - 1) + x]
    data = m.occupancy.ravel()
    assert data[m.width * (m.height - 0 - 1) + 2] == 100 and data.sum() == 100 + 0


def test_image_path_is_relative_to_the_yaml_or_absolute(tmp_path, monkeypatch):
    sub = tmp_path / "site"
    sub.mkdir()
    path = write_map(sub, np.zeros((2, 2), np.uint8))
    monkeypatch.chdir(tmp_path)
    assert load_map(Path("site") / "map.yaml").image_file == str(Path("site") / "map.pgm")
    absolute = write_map(tmp_path, image=str(sub / "map.pgm"))
    assert load_map(absolute).occupied.all()
    assert load_map(path).sha256 == load_map(path).sha256


def test_the_arrays_are_read_only_and_the_hash_names_the_image(tmp_path):
    path = write_map(tmp_path, np.zeros((2, 2), np.uint8))
    m = load_map(path)
    with pytest.raises(ValueError):
        m.occupied[0, 0] = False
    write_map(tmp_path, np.full((2, 2), 1, np.uint8))
    assert load_map(path).sha256 != m.sha256


def test_yaw_zero_and_integer_values_load(tmp_path):
    m = load_map(write_map(tmp_path, ALL_GRAYS, origin="[-3, 4, -0.0]", resolution=1, negate=False))
    assert m.origin_m == (-3.0, 4.0) and m.resolution_m == 1.0 and not m.negate


def test_unknown_keys_are_ignored_as_map_server_does(tmp_path):
    assert load_map(write_map(tmp_path, ALL_GRAYS, comment="'from slam_toolbox'")).width == 16


# --- the distance field and the clearance ---------------------------------------------------


def brute_squared(blocked: np.ndarray) -> np.ndarray:
    js, is_ = np.nonzero(blocked)
    jj, ii = np.mgrid[: blocked.shape[0], : blocked.shape[1]]
    return ((jj[..., None] - js) ** 2 + (ii[..., None] - is_) ** 2).min(axis=-1)


def grid_of(values: st.SearchStrategy, max_side: int) -> st.SearchStrategy[list[list]]:
    """A rectangular list of rows, 1..max_side cells a side."""
    return st.tuples(st.integers(1, max_side), st.integers(1, max_side)).flatmap(
        lambda hw: st.lists(
            st.lists(values, min_size=hw[1], max_size=hw[1]), min_size=hw[0], max_size=hw[0]
        )
    )


grids = grid_of(st.sampled_from([0, 0, 0, 100, -1]), 12)


@given(grids)
def test_distance_field_is_exact(rows):
    grid = np.array(rows, np.int8)
    m = OccupancyMap.from_grid(grid, resolution_m=0.1)
    ring = np.pad(grid != 0, 1, constant_values=True)  # outside the map is not free
    expected = brute_squared(ring)[1:-1, 1:-1]
    assert (m.squared_distance_cells == expected).all()
    assert np.allclose(m.distance_field_m(), np.sqrt(expected) * 0.1, rtol=0, atol=1e-12)


@given(grid_of(st.booleans(), 20))
def test_transform_without_padding_matches_brute_force(rows):
    blocked = np.array(rows)
    d2 = squared_distance_to_blocked(blocked)
    if blocked.any():
        assert (d2 == brute_squared(blocked)).all()
    else:
        h, w = blocked.shape
        assert (d2 >= (h + w) ** 2).all()


def true_distance(m: OccupancyMap, x: float, y: float) -> float:
    """From the point to the nearest not-free cell square, or to the outside of the map."""
    b = m.bounds
    best = min(x - b.xmin, b.xmax - x, y - b.ymin, b.ymax - y)
    r = m.resolution_m
    x0, y0 = m.origin_m
    for j, i in np.argwhere(m.occupied):
        cell = Rect(x0 + i * r, y0 + j * r, x0 + (i + 1) * r, y0 + (j + 1) * r)
        best = min(best, distance_to_rect(x, y, cell))
    return best


@given(grids, st.floats(0, 1), st.floats(0, 1), st.sampled_from([0.05, 0.1, 1.0]))
def test_clearance_is_a_lower_bound_and_not_far_below(rows, u, v, res):
    grid = np.array(rows, np.int8)
    m = OccupancyMap.from_grid(grid, resolution_m=res, origin_m=(-1.5, 2.25))
    b = m.bounds
    x = b.xmin + u * (b.xmax - b.xmin) * 0.999999
    y = b.ymin + v * (b.ymax - b.ymin) * 0.999999
    truth = true_distance(m, x, y)
    c = m.clearance_m(x, y)
    assert 0.0 <= c <= truth + 1e-12
    assert c >= truth - (3 * math.sqrt(0.5) - 0.5) * res - 1e-9
    if m.occupied_at(x, y):
        assert c == 0.0


def test_clearance_at_a_cell_centre_is_within_a_fifth_of_a_cell():
    grid = np.zeros((21, 21), np.int8)
    grid[10, 10] = 100
    m = OccupancyMap.from_grid(grid, resolution_m=1.0)
    # centre of cell (15, 10): 5 cells from the blocked centre, 4.5 from its square
    c = m.clearance_m(15.5, 10.5)
    assert 4.5 - (math.sqrt(0.5) - 0.5) - 1e-9 <= c <= 4.5
    assert m.clearance_m(10.5, 10.5) == 0.0 and m.clearance_m(-0.1, 5.0) == 0.0


def test_from_grid_refuses_what_is_not_a_grid():
    with pytest.raises(ValueError, match="non-empty 2-D"):
        OccupancyMap.from_grid(np.zeros((0, 3)), resolution_m=1.0)
    with pytest.raises(ValueError, match="resolution_m must be > 0"):
        OccupancyMap.from_grid(np.zeros((2, 3)), resolution_m=0.0)


# --- bad input: one located line each -------------------------------------------------------

G = np.zeros((2, 2), np.uint8)

# name: (YAML fields to replace, or full YAML text; the exact line; FILE is the YAML's path)
BAD = {
    "missing": (
        {"yaml_text": YAML.format(image="map.pgm").replace("resolution: 0.05\n", "")},
        "FILE:1: resolution: required field is missing",
    ),
    "misspelt": (
        {"yaml_text": YAML.format(image="map.pgm").replace("resolution:", "resolutoin:")},
        "FILE:1: resolution: required field is missing ('resolutoin' is a misspelling?)",
    ),
    "resolution_type": (
        {"resolution": "fine"},
        "FILE:2: resolution: must be a number (got 'fine')",
    ),
    "resolution_bool": ({"resolution": "true"}, "FILE:2: resolution: must be a number (got True)"),
    "resolution_zero": (
        {"resolution": "0"},
        "FILE:2: resolution: must be > 0 metres per cell (got 0)",
    ),
    "resolution_negative": (
        {"resolution": "-0.05"},
        "FILE:2: resolution: must be > 0 metres per cell (got -0.05)",
    ),
    "origin_short": (
        {"origin": "[1, 2]"},
        "FILE:3: origin: must be [x, y, yaw], three numbers (got [1, 2])",
    ),
    "origin_text": (
        {"origin": "[1, a, 0]"},
        "FILE:3: origin: must be [x, y, yaw], three numbers (got [1, 'a', 0])",
    ),
    "origin_scalar": (
        {"origin": "0"},
        "FILE:3: origin: must be [x, y, yaw], three numbers (got 0)",
    ),
    "origin_yaw": (
        {"origin": "[0, 0, 0.5]"},
        "FILE:3: origin: yaw must be 0 (got 0.5 rad): Nav2's costmap ignores a map's yaw, so a rotated map is not where the robot's stack puts it; rotate the image instead",
    ),
    "negate": ({"negate": "2"}, "FILE:4: negate: must be 0 or 1 (got 2)"),
    "negate_text": ({"negate": "maybe"}, "FILE:4: negate: must be 0 or 1 (got 'maybe')"),
    "occupied_high": (
        {"occupied_thresh": "1.5"},
        "FILE:5: occupied_thresh: must be in [0, 1] (got 1.5)",
    ),
    "free_negative": ({"free_thresh": "-0.1"}, "FILE:6: free_thresh: must be in [0, 1] (got -0.1)"),
    "free_above_occupied": (
        {"free_thresh": "0.7"},
        "FILE:6: free_thresh: must be less than occupied_thresh (0.7 >= 0.65)",
    ),
    "free_equal_occupied": (
        {"free_thresh": "0.65"},
        "FILE:6: free_thresh: must be less than occupied_thresh (0.65 >= 0.65)",
    ),
    "thresh_text": (
        {"occupied_thresh": "high"},
        "FILE:5: occupied_thresh: must be a number (got 'high')",
    ),
    "mode": (
        {"mode": "ternary"},
        "FILE:7: mode: must be one of trinary, scale, raw (got 'ternary') (did you mean 'trinary'?)",
    ),
    "mode_type": ({"mode": "3"}, "FILE:7: mode: must be one of trinary, scale, raw (got 3)"),
    "image_empty": ({"image": "''"}, "FILE:1: image: must be the image's file name (got '')"),
    "image_list": (
        {"image": "[a.pgm]"},
        "FILE:1: image: must be the image's file name (got ['a.pgm'])",
    ),
    "not_a_mapping": (
        {"yaml_text": "- image: map.pgm\n"},
        "FILE:1: expected a YAML mapping of map parameters (got list)",
    ),
    "yaml_syntax": ({"yaml_text": "image: [map.pgm\n"}, "FILE:2: YAML syntax error"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_yaml_is_one_located_line(tmp_path, name):
    fields, line = BAD[name]
    path = write_map(tmp_path, G, **fields)
    with pytest.raises(SaRulesError, match="^" + re.escape(line.replace("FILE", str(path)))) as e:
        load_map(path)
    assert "\n" not in str(e.value)


def image_error(path: Path, image: Path, problem: str) -> str:
    return "^" + re.escape(f"{path}:1: image: {problem} (image file {str(image)!r})") + "$"


def test_missing_image_and_a_directory(tmp_path):
    path = write_map(tmp_path, image="nowhere.pgm")
    with pytest.raises(
        SaRulesError, match=image_error(path, tmp_path / "nowhere.pgm", "image file not found")
    ):
        load_map(path)
    (tmp_path / "d.pgm").mkdir()
    path = write_map(tmp_path, image="d.pgm")
    with pytest.raises(
        SaRulesError, match=image_error(path, tmp_path / "d.pgm", "is a directory, not an image")
    ):
        load_map(path)


def test_image_pillow_cannot_read(tmp_path):
    (tmp_path / "t.pgm").write_text("not an image\n")
    path = write_map(tmp_path, image="t.pgm")
    problem = "cannot read the image: not a PGM, PNG or BMP file Pillow can decode"
    with pytest.raises(SaRulesError, match=image_error(path, tmp_path / "t.pgm", problem)):
        load_map(path)
    Image.fromarray(G).save(tmp_path / "g.gif")  # a format Pillow reads, but not a map's
    path = write_map(tmp_path, image="g.gif")
    with pytest.raises(SaRulesError, match=image_error(path, tmp_path / "g.gif", problem)):
        load_map(path)
    (tmp_path / "z.pgm").write_bytes(b"P5\n0 4\n255\n")
    path = write_map(tmp_path, image="z.pgm")
    with pytest.raises(SaRulesError, match=r"z\.pgm'\)$"):
        load_map(path)


def test_truncated_image(tmp_path):
    (tmp_path / "t.pgm").write_bytes(b"P5\n100 100\n255\n" + bytes(10))
    path = write_map(tmp_path, image="t.pgm")
    problem = "cannot decode the image (image file is truncated (10 bytes not processed))"
    with pytest.raises(SaRulesError, match=image_error(path, tmp_path / "t.pgm", problem)):
        load_map(path)


@pytest.mark.parametrize(
    ("w", "h", "size"),
    [
        (20_000, 20_000, "400,000,000 cells"),  # past Pillow's own bomb check: it raises at open
        (10_000, 10_000, "10000 x 10000 = 100,000,000 cells"),  # Pillow warns at open
        (4_001, 4_000, "4001 x 4000 = 16,004,000 cells"),  # only the cap refuses it
    ],
)
def test_too_large_image_is_refused_from_its_header(tmp_path, w, h, size):
    """A PGM header promising w × h cells and a 16-byte body: the refusal reads the header
    only (a decode would fail on the truncated body, and take 400 MB), fast, warning-free."""
    (tmp_path / "big.pgm").write_bytes(f"P5\n{w} {h}\n255\n".encode() + bytes(16))
    path = write_map(tmp_path, image="big.pgm")
    problem = (
        f"image is too large ({size}; at most {MAX_CELLS:,} allowed): save the map at a "
        "coarser resolution"
    )
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a DecompressionBombWarning would fail the test
        with pytest.raises(SaRulesError, match=image_error(path, tmp_path / "big.pgm", problem)):
            load_map(path)
    assert time.perf_counter() - start < 0.5


def test_a_png_header_is_checked_before_decoding_too(tmp_path):
    """A real PNG of 5,000 × 4,000 cells (one colour, so a few KB): refused, not decoded."""
    Image.new("L", (5000, 4000), 254).save(tmp_path / "big.png")
    assert (tmp_path / "big.png").stat().st_size < 100_000
    path = write_map(tmp_path, image="big.png")
    with pytest.raises(SaRulesError, match=re.escape("(5000 x 4000 = 20,000,000 cells;")):
        load_map(path)


def test_transform_in_column_blocks_matches_brute_force(monkeypatch):
    """A wide map is transformed a block of columns at a time: the blocks join seamlessly."""
    import sa_rules.site_map as site_map

    monkeypatch.setattr(site_map, "_BLOCK_CELLS", 10)  # 256 columns a block: 3 blocks
    rng = np.random.default_rng(7)
    blocked = rng.random((5, 600)) < 0.01
    blocked[2, 255:258] = False
    assert (squared_distance_to_blocked(blocked) == brute_squared(blocked)).all()
    assert (squared_distance_to_blocked(blocked.T) == brute_squared(blocked.T)).all()


# --- the covering rectangles ------------------------------------------------------------------


def raster(m: OccupancyMap, rects) -> np.ndarray:
    """How many of the rectangles (metres) cover each cell, ``[j, i]`` as the map's arrays."""
    count = np.zeros((m.height, m.width), np.int64)
    x0, y0 = m.origin_m
    r = m.resolution_m
    for rect in rects:
        i0, i1 = (round((v - x0) / r) for v in (rect.xmin, rect.xmax))
        j0, j1 = (round((v - y0) / r) for v in (rect.ymin, rect.ymax))
        for v, want in ((rect.xmin, i0), (rect.xmax, i1)):
            assert v == pytest.approx(x0 + want * r, abs=1e-9)  # on cell boundaries
        for v, want in ((rect.ymin, j0), (rect.ymax, j1)):
            assert v == pytest.approx(y0 + want * r, abs=1e-9)
        assert 0 <= i0 < i1 <= m.width and 0 <= j0 < j1 <= m.height
        count[j0:j1, i0:i1] += 1
    return count


@given(grid_of(st.sampled_from([0, 0, 100, -1, 37]), 14), st.sampled_from([0.05, 0.1, 0.25, 1.0]))
def test_rectangles_cover_exactly_the_not_free_cells_without_overlap(rows, res):
    """Rasterised, the rectangles are ``occupied``: every not-free cell (occupied, unknown,
    in between) covered once, no free cell covered."""
    m = OccupancyMap.from_grid(np.array(rows, np.int8), resolution_m=res, origin_m=(-1.5, 2.25))
    count = raster(m, m.rectangles())
    assert (count <= 1).all(), "rectangles overlap"
    assert ((count == 1) == m.occupied).all()
    assert m.rectangles() is m.rectangles()  # computed once


def separated_boxes(max_boxes: int, side: int) -> st.SearchStrategy[list[tuple[int, ...]]]:
    """Up to ``max_boxes`` boxes (i0, j0, i1, j1) in cells on a side × side grid, no two
    touching: at least one free cell between them along x or along y (diagonal gaps too)."""
    box = st.tuples(st.integers(0, side - 1), st.integers(0, side - 1)).flatmap(
        lambda ij: st.tuples(
            st.just(ij[0]),
            st.just(ij[1]),
            st.integers(ij[0] + 1, min(side, ij[0] + 8)),
            st.integers(ij[1] + 1, min(side, ij[1] + 8)),
        )
    )

    def apart(a: tuple[int, ...], b: tuple[int, ...]) -> bool:
        return a[2] < b[0] or b[2] < a[0] or a[3] < b[1] or b[3] < a[1]

    return st.lists(box, max_size=max_boxes).filter(
        lambda bs: all(apart(a, b) for k, a in enumerate(bs) for b in bs[:k])
    )


@given(separated_boxes(5, 24))
def test_k_boxes_that_do_not_touch_give_k_rectangles(boxes):
    """A map drawn as k boxes (none touching another) is k rectangles: the boxes themselves."""
    grid = np.zeros((24, 24), np.int8)
    for i0, j0, i1, j1 in boxes:
        grid[j0:j1, i0:i1] = 100
    m = OccupancyMap.from_grid(grid, resolution_m=0.1, origin_m=(1.0, -2.0))
    got = sorted(tuple(round(v, 9) for v in r) for r in m.rectangles())
    expected = sorted(
        (round(1.0 + i0 * 0.1, 9), round(-2.0 + j0 * 0.1, 9), round(1.0 + i1 * 0.1, 9),
         round(-2.0 + j1 * 0.1, 9))
        for i0, j0, i1, j1 in boxes
    )  # fmt: skip
    assert got == expected


def test_a_drawn_map_gives_its_boxes(tmp_path):
    """Two shelves and an unknown patch drawn into a PGM: three rectangles, where drawn."""
    from sites import SHELVES, UNKNOWN_BOX, map_pixels

    Image.fromarray(map_pixels()).save(tmp_path / "site.pgm")
    m = load_map(write_map(tmp_path, image="site.pgm"))
    got = sorted(tuple(round(v, 9) for v in r) for r in m.rectangles())
    assert got == sorted([*SHELVES, UNKNOWN_BOX])
