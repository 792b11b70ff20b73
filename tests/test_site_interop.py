"""Sites in ROS 2 bags and the live view: every zone a marker, the waiting points of every zone,
and the Nav2 map on ``/map`` as map_server latches it."""

from __future__ import annotations

import asyncio
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from sites import write_site

from cli.main import main
from interop.bag import EPOCH_NS, MAP_TOPIC, SITE_TOPIC, write_trial_bag
from sim.scenario import load_scenario

ROOT = Path(__file__).parents[1]


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    return load_scenario(write_site(tmp_path_factory.mktemp("site")))


@pytest.fixture(scope="module")
def bags(site, tmp_path_factory) -> dict[str, Path]:
    from cli.options import open_rules

    out, rs = tmp_path_factory.mktemp("bags"), open_rules("situation_aware")
    paths = {s: out / f"site.{s}" for s in ("mcap", "db3")}
    for p in paths.values():
        write_trial_bag(site, rs, p)
    return paths


def read(path: Path, topic: str) -> tuple[object, list[tuple[int, object]]]:
    """The topic's connection and its (stamp, message)s, through rosbags."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as r:
        (c,) = [c for c in r.connections if c.topic == topic]
        return c, [(t, r.deserialize(raw, c.msgtype)) for _, t, raw in r.messages([c])]


@pytest.mark.parametrize("storage", ["mcap", "db3"])
def test_the_map_is_one_latched_occupancy_grid(site, bags, storage):
    """/map: one nav_msgs/OccupancyGrid at the start, reliable, transient local, keep last 1,
    frame map, the map's resolution, size and origin, its cells row-major from the bottom."""
    c, msgs = read(bags[storage], MAP_TOPIC)
    assert c.msgtype == "nav_msgs/msg/OccupancyGrid"
    (q,) = c.ext.offered_qos_profiles
    assert (q.reliability.name, q.durability.name, q.history.name, q.depth) == (
        "RELIABLE",
        "TRANSIENT_LOCAL",
        "KEEP_LAST",
        1,
    )
    ((stamp, grid),) = msgs
    m = site.map
    assert stamp == EPOCH_NS and grid.header.frame_id == "map"
    assert (grid.info.width, grid.info.height) == (m.width, m.height) == (120, 80)
    assert grid.info.resolution == pytest.approx(m.resolution_m)
    o = grid.info.origin
    assert (o.position.x, o.position.y, o.orientation.z, o.orientation.w) == (0.0, 0.0, 0.0, 1.0)
    assert grid.data.dtype == np.int8
    assert np.array_equal(grid.data, m.occupancy.ravel())
    assert set(np.unique(grid.data).tolist()) == {-1, 0, 100}
    # row-major from the bottom: the cell at (x, y) is data[j * width + i]
    i, j = m.cell_of(1.0, 3.0)  # inside the upper-left shelf
    assert grid.data[j * m.width + i] == 100 and grid.data[(m.height - 1 - j) * m.width + i] == 0


def test_an_independent_decoder_reads_the_map(site, bags):
    """mcap_ros2 (no rosbags) decodes the same grid."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with bags["mcap"].open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        ((schema, _, _, grid),) = list(reader.iter_decoded_messages(topics=[MAP_TOPIC]))
    assert schema.name == "nav_msgs/msg/OccupancyGrid"
    assert (grid.info.width, grid.info.height) == (120, 80)
    assert bytes(np.asarray(grid.data, np.int8)) == site.map.occupancy.tobytes()


def test_every_zone_and_waiting_point_is_a_marker(site, bags):
    """Zones: ns 'zone', id = index, named by a text; waiting points per robot and zone (given
    or computed), id = the zone's index; the map's cells are not repeated as boxes."""
    _, ((_, arr),) = read(bags["mcap"], SITE_TOPIC)
    ms = arr.markers
    zones = {m.id: m for m in ms if m.ns == "zone"}
    assert sorted(zones) == [0, 1]
    for k, z in enumerate(site.site.shared_zones):
        p, s = zones[k].pose.position, zones[k].scale
        r = z.rect
        got = (p.x - s.x / 2, p.y - s.y / 2, p.x + s.x / 2, p.y + s.y / 2)
        assert got == pytest.approx(tuple(r))
    assert {m.id: m.text for m in ms if m.ns == "zone_label"} == {0: "west", 1: "east"}
    index = {z.id: k for k, z in enumerate(site.site.shared_zones)}
    waits = {
        (m.ns.split("/")[0], m.id): (m.pose.position.x, m.pose.position.y)
        for m in ms
        if m.ns.endswith("/waiting_point")
    }
    assert waits == {
        (rid, index[zid]): pytest.approx(p)
        for rid, points in site.waiting.items()
        for zid, p in points.items()
    }
    assert len(waits) == 4
    assert not [m for m in ms if m.ns == "obstacles"]  # no boxes in the file; the map is on /map


def test_a_one_zone_bag_has_no_map_and_one_zone_marker(tmp_path):
    """S1: no /map topic, one zone marker (id 0), its waiting points as before."""
    from rosbags.highlevel import AnyReader

    out = tmp_path / "s1.mcap"
    res = CliRunner().invoke(main, ["run", "s1", "-r", "situation_aware", "--bag", str(out)])
    assert res.exit_code == 0, res.output
    with AnyReader([out]) as r:
        assert MAP_TOPIC not in {c.topic for c in r.connections}
    _, ((_, arr),) = read(out, SITE_TOPIC)
    assert [(m.ns, m.id) for m in arr.markers if m.ns.startswith("zone")] == [("zone", 0)]
    assert sorted(m.ns for m in arr.markers if m.ns.endswith("/waiting_point")) == [
        "r1/waiting_point",
        "r2/waiting_point",
    ]


def test_replay_takes_a_site_with_a_map(site, bags):
    """``replay --site`` loads a scenario with a map (relative to the scenario file)."""
    res = CliRunner().invoke(
        main,
        ["replay", str(bags["mcap"]), "--site", site.source, "-r", "situation_aware",
         "--format", "summary"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "ticks replayed" in res.output


def test_the_live_view_serves_the_map(site):
    """``run --live`` on a site advertises /map as an OccupancyGrid and sends the grid."""
    from test_ros_live import subscribe_all

    from interop.messages import typestore

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-c", "from cli.main import main; main()", "run", site.source,
           "-r", "situation_aware", "--live", "--port", "0", "--speed", "50", "--json"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stderr is not None
        line = proc.stderr.readline()
        url = re.search(r"ws://127\.0\.0\.1:\d+", line)
        assert url, line
        channels, first = asyncio.run(subscribe_all(url.group(0)))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    topics = {c["topic"]: c for c in channels.values()}
    assert topics[MAP_TOPIC]["schemaName"] == "nav_msgs/msg/OccupancyGrid"
    grid = typestore().deserialize_cdr(first[MAP_TOPIC], "nav_msgs/msg/OccupancyGrid")
    assert (grid.info.width, grid.info.height) == (120, 80)
    assert np.array_equal(grid.data, site.map.occupancy.ravel())
    assert proc.returncode == 0, err
