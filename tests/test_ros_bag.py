"""Trials as ROS 2 bags: read back by rosbags and, independently, by mcap_ros2."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import main
from interop.bag import DECISIONS_TOPIC, HEADER_KEY, SITE_TOPIC, TEXT_TOPIC, write_trial_bag
from interop.messages import quaternion_z_w, yaw_of

ROBOTS = ("r1", "r2")


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, tuple[Path, dict]]:
    """S1 under situation_aware written once in each storage."""
    from cli.options import open_rules, open_scenario

    sc, rs = open_scenario("s1"), open_rules("situation_aware")
    out = tmp_path_factory.mktemp("bags")
    return {s: (out / f"s1.{s}", write_trial_bag(sc, rs, out / f"s1.{s}")) for s in ("mcap", "db3")}


@pytest.fixture(scope="module")
def explained() -> list[dict]:
    """What ``explain --format jsonl`` prints for the same trial, one object per line."""
    res = CliRunner().invoke(main, ["explain", "s1", "-r", "situation_aware", "--format", "jsonl"])
    assert res.exit_code == 0, res.output
    return [json.loads(line) for line in res.output.splitlines()]


def read_rosbags(path: Path) -> list[tuple[str, str, int, object]]:
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as r:
        return [
            (c.topic, c.msgtype, t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages()
        ]


def read_mcap_ros2(path: Path, topics: list[str] | None = None) -> list:
    """Decode with mcap + mcap_ros2 only (no rosbags): (schema, channel, message, ros_msg)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return list(reader.iter_decoded_messages(topics=topics))


def expected_counts(ticks: int) -> dict[str, int]:
    per_tick = {f"/{r}/{t}": ticks for r in ROBOTS for t in ("cmd_vel", "cmd_vel_requested")}
    states = {f"/{r}/odom": ticks + 1 for r in ROBOTS} | {"/tf": ticks + 1}
    return {**per_tick, **states, TEXT_TOPIC: ticks, DECISIONS_TOPIC: 2 * ticks, SITE_TOPIC: 1}


@pytest.mark.parametrize("storage", ["mcap", "db3"])
def test_rosbags_finds_every_topic_with_a_message_per_tick(bags, storage):
    """Commands and texts: one per tick; odometry and tf: every tick boundary; the site once."""
    path, rec = bags[storage]
    counts = Counter(topic for topic, *_ in read_rosbags(path))
    assert counts == expected_counts(rec["ticks"])


def test_mcap_ros2_decodes_every_message_independently(bags):
    """The independent decoder reads the same topics, counts and types."""
    path, rec = bags["mcap"]
    msgs = read_mcap_ros2(path)
    assert Counter(ch.topic for _, ch, _, _ in msgs) == expected_counts(rec["ticks"])
    schema, _, _, cmd = next(m for m in msgs if m[1].topic == "/r1/cmd_vel")
    assert schema.name == "geometry_msgs/msg/TwistStamped"
    assert cmd.header.frame_id == "r1/base_link"


@pytest.mark.parametrize("storage", ["mcap", "db3"])
def test_last_odometry_is_the_final_pose(bags, storage):
    """The last odometry of each robot is the record's final pose, heading included."""
    path, rec = bags[storage]
    last = {t: m for t, _, _, m in read_rosbags(path) if t.endswith("/odom")}
    for rid in ROBOTS:
        p = last[f"/{rid}/odom"].pose.pose
        got = [p.position.x, p.position.y, yaw_of(p.orientation.z, p.orientation.w)]
        assert [round(v, 6) for v in got] == rec["robots"][rid]["final_pose"]


def test_mcap_ros2_sees_the_final_pose_too(bags):
    """The independent decoder finds the same final poses."""
    path, rec = bags["mcap"]
    for rid in ROBOTS:
        *_, (_, _, _, m) = read_mcap_ros2(path, [f"/{rid}/odom"])
        p = m.pose.pose.position
        assert [round(p.x, 6), round(p.y, 6)] == rec["robots"][rid]["final_pose"][:2]


@pytest.mark.parametrize("storage", ["mcap", "db3"])
def test_decisions_are_explain_jsonl(bags, explained, storage):
    """Each decision record is the line ``explain --format jsonl`` prints for that tick and robot."""
    path, _ = bags[storage]
    got = [json.loads(m.data) for t, _, _, m in read_rosbags(path) if t == DECISIONS_TOPIC]
    assert got == [e for e in explained if e["type"] == "tick"]


def test_mcap_ros2_decisions_are_explain_jsonl(bags, explained):
    """The same through the independent decoder."""
    path, _ = bags["mcap"]
    got = [json.loads(m.data) for *_, m in read_mcap_ros2(path, [DECISIONS_TOPIC])]
    assert got == [e for e in explained if e["type"] == "tick"]


def test_header_names_scenario_rules_hash_and_seed(bags, explained):
    """The bag's metadata carries the explain header: scenario, rule file and sha256, seed."""
    from mcap.reader import make_reader

    with bags["mcap"][0].open("rb") as f:
        (meta,) = list(make_reader(f).iter_metadata())
    info = meta.metadata["serialized_metadata"]
    assert meta.name == "rosbag2" and HEADER_KEY in info
    import yaml

    header = json.loads(yaml.safe_load(info)["custom_data"][HEADER_KEY])
    assert header == explained[0]
    assert header["rules_sha256"] and header["seed"] == 0


def test_stamps_are_simulated_time_from_the_fixed_epoch(bags):
    """Tick k is stamped epoch + k·dt, header stamps equal to the bag's."""
    from interop.bag import EPOCH_NS

    path, rec = bags["mcap"]
    stamps = [(t, m.header.stamp) for top, _, t, m in read_rosbags(path) if top == "/r1/odom"]
    assert stamps[0][0] == EPOCH_NS and stamps[-1][0] == EPOCH_NS + rec["ticks"] * 10**8
    assert all(s.sec * 10**9 + s.nanosec == t for t, s in stamps)


def test_site_markers_are_transient_local_and_static(bags):
    """Zone and routes come once, on a latched topic (a late subscriber still gets them)."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bags["mcap"][0]]) as r:
        (c,) = [c for c in r.connections if c.topic == SITE_TOPIC]
        assert c.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
        (_, _, raw), *rest = list(r.messages(connections=[c]))
        ms = r.deserialize(raw, c.msgtype).markers
    assert not rest and ms[0].ns == "zone" and ms[0].type == 1  # CUBE


@pytest.mark.parametrize("storage", ["mcap", "db3"])
def test_same_command_twice_gives_the_same_bytes(tmp_path, bags, storage):
    """A rerun writes a byte-identical bag."""
    first, _ = bags[storage]
    again = tmp_path / first.name
    res = CliRunner().invoke(main, ["run", "s1", "-r", "situation_aware", "--bag", str(again)])
    assert res.exit_code == 0, res.output
    assert again.read_bytes() == first.read_bytes()


def test_cmd_type_twist_writes_plain_twists(tmp_path):
    """``--cmd-type twist`` writes geometry_msgs/Twist on cmd_vel."""
    out = tmp_path / "t.mcap"
    res = CliRunner().invoke(
        main, ["run", "s2", "-r", "independent", "--bag", str(out), "--cmd-type", "twist"]
    )
    assert res.exit_code == 0, res.output
    types = {top: ty for top, ty, _, _ in read_rosbags(out)}
    assert types["/r1/cmd_vel"] == types["/r2/cmd_vel_requested"] == "geometry_msgs/msg/Twist"


def test_bag_suffix_is_checked_before_running(tmp_path):
    """A bag path that is neither .mcap nor .db3 is one line, exit 2."""
    res = CliRunner().invoke(
        main, ["run", "s1", "-r", "independent", "--bag", str(tmp_path / "x.bag")]
    )
    assert res.exit_code == 2
    assert res.output.strip() == "error: --bag: must end in .mcap or .db3 (got 'x.bag')"


def test_headings_round_trip_exactly():
    """A heading written as a quaternion decodes to the very same float."""
    import random

    rng = random.Random(1)
    for theta in [
        -math.pi,
        0.0,
        math.pi / 2,
        *(rng.uniform(-math.pi, math.pi) for _ in range(2000)),
    ]:
        assert yaw_of(*quaternion_z_w(theta)) == theta
