"""Replay of robot logs: the bag of a simulated trial replays to the trial's own decisions."""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import main
from cli.options import open_rules, open_scenario
from interop.bag import EPOCH_NS, write_trial_bag
from interop.messages import ODOMETRY, STRING, TF, TWIST, Builder
from interop.replay import grid, read_bag, replay
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS
from sim.explain import tick_entries, trace_trial

CELLS = [(s, m) for s in PAPER_SCENARIOS for m in PAPER_METHODS]


def write_bag(
    path: Path, topics: dict[str, tuple[str, list[tuple[int, object]]]], *, directory: bool = False
) -> Path:
    """A bare .mcap (or, with ``directory``, a rosbag2 directory) with the given topics:
    {topic: (msgtype, [(stamp_ns, message), ...])}."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    b = Builder()
    w = Writer(path.parent / path.stem, version=9, storage_plugin=StoragePlugin.MCAP)
    with w:
        conns = {t: w.add_connection(t, ty, typestore=b.ts) for t, (ty, _) in topics.items()}
        msgs = sorted((t_ns, topic, m) for topic, (_, ms) in topics.items() for t_ns, m in ms)
        for t_ns, topic, m in msgs:
            w.write(conns[topic], t_ns, b.serialize(m))
    if directory:
        return path.parent / path.stem
    (path.parent / path.stem / f"{path.stem}.mcap").rename(path)
    return path


def odometry(b: Builder, t_ns: int, rid: str, pose: tuple, frame: str = "map", v: float = 0.0):
    m = b.odometry(t_ns, rid, pose, (v, 0.0))
    m.header.frame_id = frame
    return m


@pytest.fixture(scope="module")
def cells(tmp_path_factory) -> dict[tuple[str, str], Path]:
    out = tmp_path_factory.mktemp("cells")
    return {
        (s, m): write_trial_bag(open_scenario(s), open_rules(m), out / f"{s}-{m}.mcap")
        and out / f"{s}-{m}.mcap"
        for s, m in CELLS
    }


@pytest.mark.parametrize("cell", CELLS, ids=[f"{s[:2]}-{m}" for s, m in CELLS])
def test_replaying_a_trial_bag_decides_what_the_trial_decided(cells, cell):
    """Every tick's explain entry — situation, score, rules, decision, filter — is the trial's."""
    sc, rs = open_scenario(cell[0]), open_rules(cell[1])
    _, expected, record = trace_trial(sc, rs)
    got = []
    for rt in replay(read_bag(cells[cell], sc), sc, rs):
        got.extend(tick_entries(rt.step.tick))
    assert len(got) == len(expected) + 2  # and one more tick: the final state
    assert got[: len(expected)] == expected
    assert record["ticks"] == len(expected) // 2


def test_replay_without_explaining_decides_the_same(cells):
    """The fast path (summary) takes the same decisions as the explained one."""
    sc, rs = open_scenario("s2"), open_rules("situation_aware")
    rec = read_bag(cells[("s2_intersection", "situation_aware")], sc)
    fast = [rt.step.decisions for rt in replay(rec, sc, rs, explain=False)]
    slow = [rt.step.decisions for rt in replay(rec, sc, rs, explain=True)]
    assert fast == slow


def jittered_bag(path: Path) -> tuple[Path, list[int]]:
    """r1: 30 Hz odometry with ±3 ms jitter and a 50 ms gap, in frame r1/odom placed in the map
    by /tf; r2: 30 Hz in the map frame, standing still. Returns the bag and r1's stamps."""
    b, rng = Builder(), random.Random(7)
    stamps = [EPOCH_NS + round((i / 30 + rng.uniform(-0.003, 0.003)) * 1e9) for i in range(90)]
    gap = (stamps[0] + 1.05e9, stamps[0] + 1.1e9)  # no sample in the 50 ms before tick 11
    stamps = [t for t in stamps if not gap[0] <= t <= gap[1]]
    r1 = [
        (t, odometry(b, t, "r1", (0.1 * (t - EPOCH_NS) / 1e9, 0.0, 0.0), "r1/odom", 0.1))
        for t in stamps
    ]
    r2 = [(t, odometry(b, t, "r2", (3.8, 1.7, -math.pi))) for t in stamps]
    tf = [(EPOCH_NS, b.tf(EPOCH_NS, {"r1": (0.25, 2.3, 0.0)}))]
    tf[0][1].transforms[0].child_frame_id = "r1/odom"
    return write_bag(
        path, {"/r1/odom": (ODOMETRY, r1), "/r2/odom": (ODOMETRY, r2), "/tf": (TF, tf)}
    ), stamps


def test_jittered_30hz_odometry_with_a_gap_replays_with_its_sample_ages(tmp_path):
    """Zero-order hold onto the 10 Hz grid: each tick uses the latest sample, its age reported."""
    sc, rs = open_scenario("s1"), open_rules("situation_aware")
    path, stamps = jittered_bag(tmp_path / "jitter.mcap")
    rec = read_bag(path, sc)
    start, dt_ns, n = grid(rec, sc.spec.dt_s)
    ticks = list(replay(rec, sc, rs))
    assert len(ticks) == n == (stamps[-1] - start) // dt_ns + 1
    for k, rt in enumerate(ticks):
        t = start + k * dt_ns
        latest = max(s for s in stamps if s <= t)
        assert rt.ages_s["r1"] == (t - latest) / 1e9
        pose = rt.step.tick.state.robots["r1"].pose
        assert pose.x == pytest.approx(0.25 + 0.1 * (latest - EPOCH_NS) / 1e9)
        assert pose.y == pytest.approx(2.3)
    assert ticks[11].ages_s["r1"] > 0.05  # the gap shows
    assert max(rt.ages_s["r1"] for i, rt in enumerate(ticks) if i != 11) < 0.04


def test_replay_cli_reports_sample_ages(tmp_path):
    """jsonl: a header, every tick's entries with their replay facts, and the summary."""
    path, _ = jittered_bag(tmp_path / "jitter.mcap")
    res = CliRunner().invoke(
        main, ["replay", str(path), "--site", "s1", "-r", "situation_aware", "--format", "jsonl"]
    )
    assert res.exit_code == 0, res.output
    lines = [json.loads(x) for x in res.output.splitlines()]
    head, *entries, summary = lines
    assert head["type"] == "header" and head["ticks"] == len(entries) // 2
    assert all(0 <= e["replay"]["odom_age_s"] < 0.1 for e in entries)
    assert summary["robots"]["r1"]["odom_age_s"]["max"] > 0.05


def test_a_rosbag2_directory_replays_too(tmp_path):
    """A bag as `ros2 bag record` leaves it: a directory with metadata.yaml."""
    b = Builder()
    ts = [EPOCH_NS + k * 10**8 for k in range(3)]
    topics = {
        f"/{rid}/odom": (ODOMETRY, [(t, odometry(b, t, rid, pose)) for t in ts])
        for rid, pose in (("r1", (0.25, 2.3, 0.0)), ("r2", (3.8, 1.7, -math.pi)))
    }
    bag = write_bag(tmp_path / "rec.mcap", topics, directory=True)
    assert bag.is_dir() and (bag / "metadata.yaml").exists()
    sc, rs = open_scenario("s1"), open_rules("situation_aware")
    assert len(list(replay(read_bag(bag, sc), sc, rs))) == 3


def test_topic_map_offset_places_odometry_in_the_map(tmp_path):
    """A fixed odom → map offset from the topic map, arm and load topics read per robot."""
    b = Builder()
    t0 = EPOCH_NS
    r1 = [
        (t0 + k * 10**8, odometry(b, t0 + k * 10**8, "r1", (0.0, 0.0, 0.0), "odom"))
        for k in range(5)
    ]
    r2 = [
        (t0 + k * 10**8, odometry(b, t0 + k * 10**8, "r2", (0.0, 0.0, 0.0), "odom"))
        for k in range(5)
    ]
    arm = [(t0, b.string("sensing"))]
    load = [(t0, b.ts.types["std_msgs/msg/Bool"](data=False))]
    topics = {"/a/odom": (ODOMETRY, r1), "/b/odom": (ODOMETRY, r2), "/a/arm": (STRING, arm)}
    path = write_bag(tmp_path / "m.mcap", topics | {"/b/load": ("std_msgs/msg/Bool", load)})
    tmap = tmp_path / "map.yaml"
    tmap.write_text(
        "robots:\n"
        "  r1: {odom: /a/odom, arm: /a/arm, offset: [0.25, 2.3, 0]}\n"
        "  r2: {odom: /b/odom, load: /b/load, offset: [3.8, 1.7, 180]}\n"
    )
    sc, rs = open_scenario("s1"), open_rules("situation_aware")
    (first, *_) = replay(read_bag(path, sc, tmap), sc, rs)
    r1_, r2_ = (first.step.tick.state.robots[r] for r in ("r1", "r2"))
    assert (r1_.pose.x, r1_.pose.y) == (0.25, 2.3) and r1_.arm.value == "sensing"
    assert (r2_.pose.x, r2_.pose.y, abs(r2_.pose.theta)) == (3.8, 1.7, pytest.approx(math.pi))
    assert r2_.load == 0  # the site says 1; the recorded topic wins
    assert first.step.decisions["r1"].rule == "hold-while-sensing"


def test_recorded_command_the_filter_would_stop_is_counted(tmp_path):
    """Two robots driving head-on at each other: their recorded commands are unsafe."""
    b = Builder()
    t0 = EPOCH_NS
    ts = [t0 + k * 10**8 for k in range(5)]
    topics = {
        "/r1/odom": (ODOMETRY, [(t, odometry(b, t, "r1", (1.5, 2.0, 0.0), v=0.25)) for t in ts]),
        "/r2/odom": (
            ODOMETRY,
            [(t, odometry(b, t, "r2", (2.0, 2.0, -math.pi), v=0.25)) for t in ts],
        ),
        "/r1/cmd_vel": (TWIST, [(t, b.twist(0.25, 0.0)) for t in ts]),
        "/r2/cmd_vel": (TWIST, [(t, b.twist(0.25, 0.0)) for t in ts]),
    }
    path = write_bag(tmp_path / "headon.mcap", topics)
    res = CliRunner().invoke(
        main, ["replay", str(path), "--site", "s1", "-r", "independent", "--format", "jsonl"]
    )
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output.splitlines()[-1])
    assert summary["robots"]["r1"]["recorded_unsafe_ticks"] == 5
    assert summary["robots"]["r1"]["first_recorded_unsafe_tick"] == 0


def test_replay_summary_and_rich_views_run(cells):
    """The default views print without error and name the rule that decided."""
    path = cells[("s1_loaded_priority", "situation_aware")]
    for fmt in ("rich", "summary"):
        res = CliRunner().invoke(
            main, ["replay", str(path), "--site", "s1", "-r", "situation_aware", "--format", fmt]
        )
        assert res.exit_code == 0, res.output
        assert "wait-for-priority-robot" in res.output


@pytest.fixture(scope="module")
def bad(tmp_path_factory, cells) -> dict[str, tuple[list[str], str]]:
    """Bad bags and topic maps, each with the text its one-line error must contain."""
    tmp_path = tmp_path_factory.mktemp("bad")
    write_bag(tmp_path / "empty.mcap", {"/other": (STRING, [(EPOCH_NS, Builder().string("x"))])})
    good = cells[("s1_loaded_priority", "situation_aware")]
    data = good.read_bytes()
    (tmp_path / "truncated.mcap").write_bytes(data[: len(data) // 2])
    write_trial_bag(open_scenario("s1"), open_rules("independent"), tmp_path / "whole.db3")
    (tmp_path / "truncated.db3").write_bytes((tmp_path / "whole.db3").read_bytes()[:50_000])
    (tmp_path / "corrupt.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 10)
    (tmp_path / "map.yaml").write_text("robots:\n  r1: {odom: /r1/odom}\n  r9: {odom: /r9/odom}\n")
    (tmp_path / "other.yaml").write_text(
        "robots:\n  r1: {odom: /r1/odom}\n  r2: {odom: /sa_rules/decisions}\n"
    )
    t = str(tmp_path)
    return {
        "missing topic map": ([str(good), "--map", f"{t}/nomap.yaml"], "file not found"),
        "missing topics": ([f"{t}/empty.mcap"], "/r1/odom: not in the bag"),
        "unknown type": (
            [str(good), "--map", f"{t}/other.yaml"],
            "/sa_rules/decisions: unknown message type 'std_msgs/msg/String' for odom",
        ),
        "truncated": ([f"{t}/truncated.mcap"], "truncated.mcap: bag: cannot be read"),
        "truncated db3": ([f"{t}/truncated.db3"], "truncated.db3: bag: cannot be read"),
        "corrupt": ([f"{t}/corrupt.mcap"], "corrupt.mcap: bag: cannot be read"),
        "robot the site lacks": (
            [str(good), "--map", f"{t}/map.yaml"],
            "map.yaml:3: robots.r9: no robot 'r9' in s1_loaded_priority",
        ),
        "missing bag": ([f"{t}/nothere.mcap"], "nothere.mcap: bag: no such bag"),
    }


@pytest.mark.parametrize(
    "case",
    [
        "missing topic map",
        "missing topics",
        "unknown type",
        "truncated",
        "truncated db3",
        "corrupt",
        "robot the site lacks",
        "missing bag",
    ],
)
def test_bad_input_is_one_line_and_exit_2(bad, case):
    """Bad bags and topic maps: `FILE: what: message`, exit 2, no traceback."""
    args, expected = bad[case]
    res = CliRunner().invoke(main, ["replay", *args, "--site", "s1", "-r", "situation_aware"])
    assert res.exit_code == 2, res.output
    assert len(res.output.strip().splitlines()) == 1 and "Traceback" not in res.output
    assert res.output.startswith("error: ") and expected in res.output, res.output
