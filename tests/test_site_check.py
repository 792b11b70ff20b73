"""Scenarios with ``map:`` whose map cannot be used: one line, exit 2, never a traceback, and
a 20,000 × 20,000 header refused without decoding a pixel.

``run`` and ``plot`` load the scenario (and so its map) before anything else. ``check`` does
not load a scenario's map yet (``sim/checks.py`` validates the file and its geometry against
the default workspace), so its tests are marked xfail until it does.
"""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import pytest
from click.testing import CliRunner
from PIL import Image
from sites import SCENARIO, write_site

from cli.main import main

START_IN_SHELF = SCENARIO.format(map="site_map.yaml").replace(
    "start: {x_m: 0.5, y_m: 2.0", "start: {x_m: 1.0, y_m: 3.0"
)


@pytest.fixture
def here(tmp_path, monkeypatch):
    """Run in tmp_path, so that the reported file names are short and exact."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def missing(folder: Path) -> None:
    write_site(folder)
    (folder / "site.pgm").unlink()


def garbage(folder: Path) -> None:
    write_site(folder)
    (folder / "site.pgm").write_bytes(b"this is not an image\n")


def jpeg(folder: Path) -> None:
    """A real image, of a kind map_server does not write (and Pillow may not open here)."""
    write_site(folder, image="site.jpg")
    Image.new("L", (120, 80), 254).save(folder / "site.jpg", format="JPEG")


def huge(folder: Path) -> None:
    write_site(folder)
    (folder / "site.pgm").write_bytes(b"P5\n20000 20000\n255\n" + bytes(16))


def start_in_shelf(folder: Path) -> None:
    write_site(folder, scenario=START_IN_SHELF)


NOT_PGM = "cannot read the image: not a PGM, PNG or BMP file Pillow can decode"
TOO_LARGE = (
    "image is too large (400,000,000 cells; at most 16,000,000 allowed): save the map at a "
    "coarser resolution"
)
IMAGE_CASES = [
    (missing, "site_map.yaml:1: image: image file not found (image file 'site.pgm')"),
    (garbage, f"site_map.yaml:1: image: {NOT_PGM} (image file 'site.pgm')"),
    (jpeg, f"site_map.yaml:1: image: {NOT_PGM} (image file 'site.jpg')"),
    (huge, f"site_map.yaml:1: image: {TOO_LARGE} (image file 'site.pgm')"),
]
START_LINE = (
    f"site.yaml:{START_IN_SHELF.splitlines().index('    start: {x_m: 1.0, y_m: 3.0, heading_deg: 0}') + 1}: "
    "robots[0].start: lies in an occupied (or unknown) cell of the map (got [1.0, 3.0])"
)
COMMANDS = {
    "run": ["run", "site.yaml", "-r", "situation_aware"],
    "plot": ["plot", "site.yaml", "--scenario-only", "--out", "layout.png"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize(
    ("make", "line"),
    [*IMAGE_CASES, (start_in_shelf, START_LINE)],
    ids=["missing", "garbage", "jpeg", "huge", "start"],
)
def test_a_map_that_cannot_be_used_is_one_line_and_exit_2(here, command, make, line):
    make(here)
    res = CliRunner().invoke(main, COMMANDS[command])
    assert res.exit_code == 2, res.output
    assert res.output.splitlines() == [f"error: {line}"]
    assert not (here / "layout.png").exists()


def test_a_huge_header_is_refused_without_decoding(here, monkeypatch):
    """20,000 × 20,000 cells (400 MB as int8, 3.2 GB as the distance field): refused from the
    header; no pixel is decoded and the process allocates no more than a few MB for it."""

    def no_decoding(self, *args, **kwargs):
        raise AssertionError("the image was decoded")

    huge(here)
    monkeypatch.setattr(Image.Image, "load", no_decoding)
    tracemalloc.start()
    try:
        res = CliRunner().invoke(main, COMMANDS["plot"])
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert res.exit_code == 2, res.output
    assert res.output.splitlines() == [f"error: {IMAGE_CASES[3][1]}"]
    assert peak < 50 * 2**20


def test_the_site_itself_is_usable(here):
    """The unbroken site loads and runs: the cases above differ from it only as named."""
    write_site(here)
    res = CliRunner().invoke(main, [*COMMANDS["run"], "--json"])
    assert res.exit_code == 0, res.output


def test_check_on_a_clean_site_is_clean(here):
    write_site(here)
    res = CliRunner().invoke(main, ["check", "site.yaml"])
    assert (res.exit_code, res.stdout) == (0, "")


@pytest.mark.parametrize(("make", "line"), IMAGE_CASES, ids=["missing", "garbage", "jpeg", "huge"])
def test_check_a_map_that_cannot_be_read_is_one_line_and_exit_2(here, make, line):
    """As for an unreadable file: the line on stderr, then the summary; exit 2."""
    make(here)
    res = CliRunner().invoke(main, ["check", "site.yaml"])
    assert res.exit_code == 2
    assert res.stdout == ""
    assert res.stderr.splitlines() == [line, "1 file checked: 0 problems, 1 unreadable"]


def test_check_a_start_in_an_occupied_cell_is_one_problem(here):
    """A problem of the scenario, as a start inside an obstacle box: one line, exit 1."""
    start_in_shelf(here)
    res = CliRunner().invoke(main, ["check", "site.yaml"])
    assert (res.exit_code, res.stdout.splitlines()) == (1, [START_LINE])


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("goal: [5.5, 2.0]\n    waypoints: [[5.5, 2.0]]", "goal: [1.0, 3.0]\n    waypoints: [[1.0, 3.0]]", "robots[0].goal"),
        ("waypoints: [[5.5, 2.0]]", "waypoints: [[1.0, 3.0], [5.5, 2.0]]", "robots[0].waypoints[0]"),
    ],
    ids=["goal", "waypoint"],
)  # fmt: skip
def test_a_goal_or_waypoint_in_an_occupied_cell_is_one_line_and_exit_2(here, old, new, field):
    text = SCENARIO.format(map="site_map.yaml")
    assert old in text
    write_site(here, scenario=text.replace(old, new, 1))
    res = CliRunner().invoke(main, COMMANDS["run"])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert (
        len(lines) == 1
        and f": {field}: lies in an occupied (or unknown) cell of the map" in lines[0]
    )


def test_a_map_file_that_is_not_there_names_the_scenario_s_map_field(here):
    text = SCENARIO.format(map="elsewhere.yaml")
    write_site(here, scenario=text)
    res = CliRunner().invoke(main, COMMANDS["run"])
    assert res.exit_code == 2
    (line,) = res.output.strip().splitlines()
    assert line.startswith("error: site.yaml:") and line.endswith(
        ": map: cannot read the map elsewhere.yaml: file not found"
    )
    res = CliRunner().invoke(main, ["check", "site.yaml"])
    assert res.exit_code == 2 and res.stdout == ""
