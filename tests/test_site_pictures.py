"""Pictures of sites: every shared zone, the Nav2 map beneath, every waiting point."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image
from sites import SHELVES, UNKNOWN_BOX, write_site

from cli import pictures
from cli.main import main
from sim.scenario import load_scenario


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    return load_scenario(write_site(tmp_path_factory.mktemp("site")))


def by_gid(ax, prefix: str) -> dict[str, object]:
    """The axes' artists whose gid starts with ``prefix``, by the rest of the gid."""
    return {
        a.get_gid()[len(prefix) :]: a
        for a in ax.get_children()
        if isinstance(a.get_gid(), str) and a.get_gid().startswith(prefix)
    }


def test_every_zone_is_drawn_and_named(site):
    """Each shared zone is a rectangle where the scenario puts it, labelled with its id."""
    fig = pictures.layout_figure(site)
    ax = fig.axes[0]
    zones = by_gid(ax, "zone:")
    assert list(zones) == ["west", "east"]
    for z in site.site.shared_zones:
        patch = zones[z.id]
        x, y = patch.get_xy()
        assert (x, y, x + patch.get_width(), y + patch.get_height()) == pytest.approx(z.rect)
    labels = by_gid(ax, "zone_label:")
    assert {k: a.get_text() for k, a in labels.items()} == {"west": "west", "east": "east"}


def test_one_zone_is_drawn_without_a_label():
    """S1's one zone (id 'zone') is drawn as before: one rectangle, no label, no map."""
    from cli.options import open_scenario

    sc = open_scenario("s1")
    ax = pictures.layout_figure(sc).axes[0]
    assert list(by_gid(ax, "zone:")) == ["zone"]
    assert not by_gid(ax, "zone_label:") and not by_gid(ax, "map")
    assert list(by_gid(ax, "waiting:")) == [f"{r.id}:zone" for r in sc.spec.robots]


def test_every_waiting_point_is_drawn_given_or_computed(site):
    """A marker per robot and zone it waits for: r1's two given, r2's computed, r3's given."""
    ax = pictures.layout_figure(site).axes[0]
    drawn = {k: tuple(np.ravel(a.get_xydata())) for k, a in by_gid(ax, "waiting:").items()}
    expected = {
        f"{rid}:{zid}": pytest.approx(p)
        for rid, ps in site.waiting.items()
        for zid, p in ps.items()
    }
    assert drawn == expected
    assert set(drawn) == {"r1:west", "r1:east", "r2:west", "r3:east"}


def test_the_map_is_drawn_beneath_with_its_extent_and_rows_from_the_bottom(site):
    """The map image spans the map's bounds, origin lower, under everything; its cells are
    free white, occupied dark and unknown grey where the map has them."""
    ax = pictures.layout_figure(site).axes[0]
    image = by_gid(ax, "map")[""]
    m = site.map
    assert tuple(image.get_extent()) == pytest.approx(m.bounds[0::2] + m.bounds[1::2])
    assert image.origin == "lower"
    assert image.get_zorder() < min(a.get_zorder() for a in by_gid(ax, "zone:").values())
    rgb = np.asarray(image.get_array())
    assert rgb.shape == (m.height, m.width, 3)

    def at(x: float, y: float) -> tuple[int, ...]:
        cell = m.cell_of(x, y)
        assert cell is not None
        return tuple(int(v) for v in rgb[cell[1], cell[0]])

    for xmin, ymin, xmax, ymax in SHELVES:
        assert at((xmin + xmax) / 2, (ymin + ymax) / 2) == pictures.MAP_OCCUPIED
    xmin, ymin, xmax, ymax = UNKNOWN_BOX
    assert at((xmin + xmax) / 2, (ymin + ymax) / 2) == pictures.MAP_UNKNOWN
    assert at(3.0, 3.5) == pictures.MAP_FREE
    labels = [h.get_label() for h in pictures.draw_layout(ax, site)]
    assert "occupied (map)" in labels and "unknown (map)" in labels


def test_in_between_values_are_shaded_between_free_and_occupied():
    """scale/raw's 1..99 lie between white and dark, in order; -1 is grey."""
    from sa_rules.site_map import OccupancyMap

    m = OccupancyMap.from_grid([[0, 25, 50, 99, 100, -1]], resolution_m=0.1)
    rgb = pictures.map_image(m)[0]
    assert tuple(rgb[0]) == pictures.MAP_FREE and tuple(rgb[4]) == pictures.MAP_OCCUPIED
    assert tuple(rgb[5]) == pictures.MAP_UNKNOWN
    assert list(rgb[:5, 0]) == sorted(rgb[:5, 0], reverse=True)


def test_the_gif_says_which_zones_are_occupied():
    """One zone: "zone occupied" as before; several: the occupied ones by id."""
    from sa_rules.geometry import Rect
    from sa_rules.state import SiteZone

    one = [SiteZone("zone", Rect(0, 0, 1, 1), 1.0, 1)]
    two = [SiteZone("a", Rect(0, 0, 1, 1), 1.0, 1), SiteZone("b", Rect(2, 0, 3, 1), 1.0, 1)]
    assert pictures._occupied_text(one, [True]) == "   zone occupied"
    assert pictures._occupied_text(one, [False]) == ""
    assert pictures._occupied_text(two, [False, True]) == "   occupied: b"
    assert pictures._occupied_text(two, [True, True]) == "   occupied: a, b"
    assert pictures._occupied_text(two, [False, False]) == ""


def test_plot_and_gif_of_a_site(tmp_path, site):
    """``plot`` draws a two-zone site on a map, picture and animation."""
    out, gif = tmp_path / "t.png", tmp_path / "t.gif"
    res = CliRunner().invoke(
        main, ["plot", site.source, "-r", "situation_aware", "--out", str(out), "--gif", str(gif)]
    )
    assert res.exit_code == 0, res.output
    with Image.open(out) as im:
        assert im.size == (1500, 800)
    with Image.open(gif) as im:
        assert im.n_frames > 10
