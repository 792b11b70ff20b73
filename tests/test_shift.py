"""Shifts: stations, task streams, arm phases, the shift campaign and its command."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from cli.main import main
from sa_rules.common import ArmState
from sa_rules.errors import SaRulesError
from sa_rules.geometry import Rect, TouchMemo, _clip_segment, polyline_hits_rect
from sa_rules.motion import Command, Pose
from sa_rules.rules import load_rules
from sim.faults import Breakdown, Faults, View, filter_site, latency_ticks
from sim.scenario import load_scenario, load_site
from sim.shift import RELEASE_M, Shift, spell_stats
from sim.stations import Graph
from sim.studies.shifts import _load, _save, run_shift, saturation

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "scenarios" / "sites" / "lab.yaml"
WAREHOUSE = ROOT / "scenarios" / "sites" / "warehouse.yaml"


def rules(name: str):
    return load_rules(ROOT / "rules" / f"{name}.yaml")


@pytest.fixture(scope="module")
def lab():
    return load_site(LAB, 2)


def test_sensing_robots_never_move_and_the_rule_holds_them(lab):
    """Tick by tick through a lab shift: a robot whose arm worked when the tick began
    stands exactly where it stood, and hold-while-sensing is what held it."""
    shift = Shift(lab, rules("situation_aware"), 0.1, 0)
    working_ticks = 0
    while not shift.done:
        before = {b.id: b.pose for b in shift.bodies if b.working}
        shift.run(1)
        for b in shift.bodies:
            if b.id in before:
                working_ticks += 1
                assert b.pose == before[b.id], f"{b.id} moved at tick {shift.tick}"
    rec = shift.summary()
    assert working_ticks > 0
    assert rec["rule_ticks"]["hold-while-sensing"] > 0
    assert rec["arm_violations"] == 0
    assert rec["tasks_completed"] > 0
    assert rec["conflicts"] == rec["collisions"] == rec["d_min_breaches"] == 0


def test_a_rule_set_that_ignores_the_arm_spoils_the_work(lab):
    """independent drives off while the arm works: each such tick is an arm violation and the
    work starts again, so it never finishes a task."""
    rec = run_shift(lab, rules("independent"), 0.1, 0)
    assert rec["arm_violations"] > 0
    assert rec["tasks_completed"] == 0


def test_load_and_arm_follow_the_phases(lab):
    """Between a pick and its place the robot is loaded (arm loaded_transport); while it
    works at a station its arm is sensing; otherwise stowed and unloaded."""
    shift = Shift(lab, rules("situation_aware"), 0.2, 0)
    seen = Counter()
    while not shift.done:
        shift.run(5)
        for b in shift.bodies:
            obs = b.observe()
            if b.working:
                assert obs.arm is ArmState.SENSING
            elif obs.arm is not ArmState.WAITING:
                visits = b.work.visits if b.work is not None else []
                carrying = bool(visits) and shift.executive.stations[visits[0]].phase == "place"
                assert obs.load == int(carrying)
                want = ArmState.LOADED_TRANSPORT if carrying else ArmState.SAFE_LOCOMOTION
                assert obs.arm is want
            seen[obs.arm] += 1
    assert seen[ArmState.LOADED_TRANSPORT] and seen[ArmState.SENSING]


def test_a_station_is_free_again_once_its_robot_has_left():
    """Stations are held from the leg that goes to them until the robot is RELEASE_M away."""
    scenario = load_site(LAB, 2)
    shift = Shift(scenario, rules("situation_aware"), 0.1, 0)
    while not shift.done:
        shift.run(1)
        for sid, rid in shift.executive.held.items():
            b = next(b for b in shift.bodies if b.id == rid)
            x, y = shift.executive.stations[sid].at
            mine = b.work is not None and sid in b.work.visits
            assert mine or math.hypot(b.pose.x - x, b.pose.y - y) < RELEASE_M


@pytest.mark.parametrize("name", ["situation_aware", "independent"])
def test_fast_forward_leaves_the_record_as_it_is(lab, name):
    records = []
    for ff in (True, False):
        shift = Shift(lab, rules(name), 0.15, 1)
        while not shift.done:
            shift.run(600, fast_forward=ff)
        records.append(shift.summary())
    assert records[0] == records[1]


def test_fast_forward_on_the_warehouse_counts_arrivals_it_skips():
    """independent deadlocks early; the skipped ticks still queue their tasks."""
    scenario = load_site(WAREHOUSE, 4)
    records = []
    for ff in (True, False):
        shift = Shift(scenario, rules("independent"), 0.05, 0)
        shift.run(10**6, fast_forward=ff)
        records.append(shift.summary())
    assert records[0] == records[1]
    assert records[0]["tasks_arrived"] > 20


def test_a_checkpointed_shift_resumes_to_the_same_record(lab, tmp_path):
    rs = rules("situation_aware")
    whole = run_shift(lab, rs, 0.2, 3)
    shift = Shift(lab, rs, 0.2, 3)
    shift.run(2345)
    ckpt = tmp_path / "s.ckpt"
    _save(shift, ckpt)
    again = _load(ckpt, lab, rs)
    assert again is not None and again.tick == 2345
    assert run_shift(lab, rs, 0.2, 3, checkpoint=ckpt) == whole
    assert not ckpt.exists()  # done: the checkpoint goes


def test_a_damaged_checkpoint_starts_the_shift_again(lab, tmp_path):
    ckpt = tmp_path / "s.ckpt"
    ckpt.write_bytes(b"not a pickle")
    assert _load(ckpt, lab, rules("situation_aware")) is None


def test_generator_gives_the_oldest_task_to_the_nearest_idle_robot():
    scenario = load_site(WAREHOUSE, 4)
    shift = Shift(scenario, rules("situation_aware"), 0.01, 0)
    ex = shift.executive
    first = list(ex.queue[0][1])
    x, y = ex.stations[first[0]].at
    nearest = min(shift.bodies, key=lambda b: (math.hypot(b.pose.x - x, b.pose.y - y), b.index))
    shift.run(1)
    assert nearest.work is not None and nearest.work.task == 0
    assert nearest.work.visits == first
    assert ex.held[first[0]] == nearest.id


def test_round_robin_gives_task_k_to_robot_k_mod_n(tmp_path):
    text = WAREHOUSE.read_text().replace("assign: nearest", "assign: round_robin")
    text = text.replace("map: maps/", f"map: {WAREHOUSE.parent}/maps/")
    path = tmp_path / "rr.yaml"
    path.write_text(text)
    shift = Shift(load_site(path, 3), rules("situation_aware"), 0.01, 0)
    shift.run(1)
    given = {b.work.task: b.index for b in shift.bodies if b.work is not None}
    assert given and all(b == k % 3 + 1 for k, b in given.items())


def test_spell_stats_are_exact_from_counts():
    spells = Counter({10: 18, 20: 1, 300: 1})  # 20 spells of 1 s, 2 s and 30 s, at 0.1 s
    s = spell_stats(spells, 0.1)
    assert s == {
        "spells": 20,
        "mean_s": round((180 + 20 + 300) / 20 * 0.1, 3),
        "p95_s": 2.0,
        "max_s": 30.0,
    }
    assert spell_stats(Counter(), 0.1)["spells"] == 0


def test_saturation_is_where_the_next_size_adds_under_five_percent():
    assert saturation([(2, 40.0), (4, 80.0), (8, 83.0), (16, 60.0)]) == 4
    assert saturation([(2, 40.0), (4, 80.0), (8, 160.0)]) is None
    assert saturation([(2, 40.0), (4, 41.9)]) == 2
    assert saturation([(2, 40.0), (4, 42.0)]) is None  # exactly 5 %: still rising


def test_graph_routes_are_shortest_and_one_way():
    g = Graph(
        {"a": (0.0, 0.0), "b": (1.0, 0.0), "c": (1.0, 1.0), "d": (0.0, 1.0)},
        [("a", "b"), ("b", "c"), ("a", "d"), ("d", "c"), ("c", "a")],
    )
    assert g.nodes_between("a", "c") == ["b", "c"]  # (a tie: the first found)
    assert g.nodes_between("c", "b") == ["a", "b"]
    assert g.nodes_between("a", "a") == ["a"]
    assert g.reachable("b") == {"a", "b", "c", "d"}
    assert Graph({"a": (0.0, 0.0), "b": (1.0, 0.0)}, [("a", "b")]).nodes_between("b", "a") is None


coord = st.floats(-3.0, 3.0, allow_nan=False)
point = st.tuples(coord, coord)


@st.composite
def rect(draw):
    x0, y0 = draw(coord), draw(coord)
    return Rect(x0, y0, x0 + draw(st.floats(0.0, 2.0)), y0 + draw(st.floats(0.0, 2.0)))


@settings(max_examples=300, deadline=None)
@given(
    rects=st.lists(rect(), min_size=1, max_size=5),
    here=point,
    waypoints=st.lists(point, max_size=5),
    moves=st.lists(point, max_size=3),
)
def test_touch_memo_answers_as_the_tests_it_remembers(rects, here, waypoints, moves):
    """Remembered or not, the same boxes as polyline_hits_rect, and the same zones as a clip
    of some segment (span_along's test), over several positions on one waypoint list."""
    rects = tuple(rects)
    boxes, zones = TouchMemo(), TouchMemo(clip=True)
    for h in [here, *moves]:
        route = [h, *waypoints]
        assert boxes.route(rects, h, waypoints) == [
            i for i, r in enumerate(rects) if polyline_hits_rect(route, r)
        ]
        want = [
            i
            for i, r in enumerate(rects)
            if (len(route) == 1 and polyline_hits_rect(route, r))
            or any(
                _clip_segment(*a, *b, r) is not None for a, b in zip(route, route[1:], strict=False)
            )
        ]
        assert zones.route(rects, h, waypoints) == want


def test_the_warehouse_site_is_what_its_tool_writes():
    done = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "make_warehouse_site.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr


# -- the command ---------------------------------------------------------------------------


def test_shift_command_writes_entries_and_resumes_from_its_log(tmp_path):
    out = tmp_path / "lab.json"
    args = [
        "shift",
        "lab",
        "-r",
        "situation_aware",
        "-r",
        "independent",
        "--hours",
        "0.05",
        "--seeds",
        "2",
        "--out",
        str(out),
        "--workers",
        "1",
    ]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    entries = {e["rules"]: e for e in data["entries"]}
    for e in entries.values():
        for key in (
            "rules",
            "robots",
            "hours",
            "tasks_completed",
            "tasks_per_hour",
            "conflicts",
            "collisions",
            "deadlocks_unresolved",
        ):
            assert key in e
        assert e["robots"] == 2 and e["seeds"] == [0, 1] and len(e["shifts"]) == 2
    assert entries["situation_aware"]["tasks_completed"] > 0
    assert "tasks per hour" in res.output
    log = out.with_suffix(".jsonl")
    assert len(log.read_text().splitlines()) == 1 + 4
    again = CliRunner().invoke(main, args)  # all four from the log
    assert again.exit_code == 0 and json.loads(out.read_text()) == data
    assert len(log.read_text().splitlines()) == 1 + 4
    with log.open("a") as f:  # a line cut short by a kill: dropped, the log stays whole
        f.write('{"rules": "situation_aw')
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 0 and json.loads(out.read_text()) == data
    lines = log.read_text().splitlines()
    assert [json.loads(line)["rules"] for line in lines[1:]].count("situation_aware") == 2
    assert len(log.read_text().splitlines()) == 1 + 4


def test_shift_command_sweeps_fleets_and_draws(tmp_path):
    curve, heat = tmp_path / "c.png", tmp_path / "h.png"
    res = CliRunner().invoke(
        main,
        [
            "shift",
            "warehouse",
            "-r",
            "situation_aware",
            "--hours",
            "0.02",
            "--robots",
            "2,3",
            "--curve",
            str(curve),
            "--heatmap",
            str(heat),
            "--workers",
            "1",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "tasks/h by fleet size" in res.output and "saturates" in res.output
    assert curve.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and heat.stat().st_size > 1000


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--engine", "batch"], "--engine: the batch engine does not run shifts yet"),
        (["--curve", "x.png"], "--curve: needs at least two fleet sizes"),
        (["--robots", "30"], "a fleet of 30 robots needs 30 depots (the site has 2)"),
        (["--out", "x.txt"], "--out: must end in .json"),
        (["--robots", "1"], "expected fleet sizes of at least 2 robots"),
        (["-r", "nope"], "unknown rule set 'nope'"),
    ],
)
def test_shift_command_refuses_bad_options_in_one_line(args, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(main, ["shift", "lab", "--hours", "0.01", *args])
    assert res.exit_code == 2
    assert message in res.output and "Traceback" not in res.output


def test_a_log_of_another_campaign_is_refused(tmp_path):
    out = tmp_path / "x.json"
    out.with_suffix(".jsonl").write_text('{"type": "header", "protocol": {"site": "other"}}\n')
    res = CliRunner().invoke(main, ["shift", "lab", "--hours", "0.01", "--out", str(out)])
    assert res.exit_code == 2
    assert "was written by another protocol (differs in site, site_sha256, hours)" in res.output


# -- bad site files ------------------------------------------------------------------------


def _site(tmp_path, edit) -> Path:
    data = yaml.safe_load(LAB.read_text())
    edit(data)
    path = tmp_path / "site.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: d["stations"][0].update(at=[3.0, 0.5]),
            "stations[0].at: lies inside obstacles[0] inflated by the footprint",
        ),
        (
            lambda d: d["tasks"]["fixed"]["r1"][0].append("nowhere"),
            "tasks.fixed.r1[0][3]: no station has id 'nowhere'",
        ),
        (
            lambda d: d.update(tasks={"generator": {"rate_per_h": 0}}),
            "tasks.generator.rate_per_h: input should be greater than 0 (got 0)",
        ),
        (
            lambda d: d.update(tasks={"generator": {"rate_per_h": 10, "picks": ["b_place"]}}),
            "station 'b_place' is a place station, not a pick one",
        ),
        (
            lambda d: d["tasks"]["fixed"].update(r3=[["a_scan"]]),
            "tasks.fixed.r3: no robot 'r3': the fleet's robots are r1 to r2",
        ),
        (
            lambda d: d["lanes"]["edges"].append(["west_in", "atlantis"]),
            "no node, station or depot has id 'atlantis'",
        ),
        (lambda d: d["lanes"]["two_way"].pop(), "the lanes give no way from"),
        (lambda d: d["stations"].append(dict(d["stations"][0])), "duplicate station id 'a_scan'"),
        (
            lambda d: d["stations"][0].update(dwell_s={"uniform": [5, 2]}),
            "stations[0].dwell_s: uniform: [a, b] needs a < b (got [5, 2])",
        ),
        (lambda d: d.update(depots=[]), "depots: a shift needs depots"),
        (
            lambda d: d["stations"][0].update(dwell_s="long"),
            "stations[0].dwell_s: expected seconds (a number > 0) or {uniform: [a, b]} (got 'long')",
        ),
        (
            lambda d: d["stations"][0].update(dwell_s=-1),
            "stations[0].dwell_s: expected seconds (a number > 0) or {uniform: [a, b]} (got -1)",
        ),
    ],
)
def test_bad_site_files_get_one_located_line(tmp_path, edit, message):
    path = _site(tmp_path, edit)
    with pytest.raises(SaRulesError) as exc:
        load_site(path, 2)
    assert message in str(exc.value)
    assert str(exc.value).startswith(str(path))


def test_a_station_in_an_occupied_map_cell_is_refused(tmp_path):
    text = WAREHOUSE.read_text().replace("map: maps/", f"map: {WAREHOUSE.parent}/maps/")
    text = text.replace("{id: pack1, at: [4, 0.6]", "{id: pack1, at: [4.5, 5]")  # a shelf
    path = tmp_path / "w.yaml"
    path.write_text(text)
    with pytest.raises(SaRulesError, match=r"stations\[24\]\.at: lies in an occupied"):
        load_site(path, 2)


def test_a_shift_site_is_not_a_trial_scenario():
    with pytest.raises(
        SaRulesError,
        match="give at least 2 robots .a shift site: run it with sa-rules shift; explain it",
    ):
        load_scenario(LAB)


def test_check_reads_a_shift_site(tmp_path):
    res = CliRunner().invoke(main, ["check", str(LAB), str(WAREHOUSE)])
    assert res.exit_code == 0, res.output
    bad = _site(tmp_path, lambda d: d["tasks"]["fixed"]["r1"][0].append("nowhere"))
    res = CliRunner().invoke(main, ["check", str(bad)])
    assert res.exit_code != 0 and "no station has id 'nowhere'" in res.output


def test_the_load_term_decides_in_every_lab_shift(lab):
    """Over each seed, an unloaded robot waits for a loaded one that beat it by the load term
    alone (the paper's loaded priority), and hold-while-sensing decides."""
    for seed in range(3):
        rec = run_shift(lab, rules("situation_aware"), 0.1, seed)
        assert rec["load_decided_ticks"] > 0
        assert rec["rule_ticks"]["hold-while-sensing"] > 0


# -- faults ----------------------------------------------------------------------------------


def test_a_broken_robot_stands_and_its_arm_stops(lab):
    faults = Faults(breakdowns=[Breakdown(robot="r1", at_s=20.0, for_s=30.0)])
    shift = Shift(lab, rules("situation_aware"), 0.05, 0, faults)
    shift.run(200)
    r1 = shift.bodies[0]
    pose, work = r1.pose, None if r1.work is None else (list(r1.work.visits), r1.work.left)
    shift.run(300 - 1)  # up to t = 49.9 s: still broken
    assert r1.pose == pose
    assert (None if r1.work is None else (list(r1.work.visits), r1.work.left)) == work
    shift.run(10**6)
    rec = shift.summary()
    assert rec["faults"] == "faults" and rec["collisions"] == 0 and rec["tasks_completed"] > 0


def test_a_breakdown_in_the_passage_is_survived_and_costs_tasks(lab):
    """r1 breaks down in the passage for five minutes: r2 waits (no collision, no conflict),
    and both go on once it is repaired."""
    shift = Shift(lab, rules("situation_aware"), 0.25, 0)
    while (
        not shift.done
        and shift.scenario.site.zone_at(shift.bodies[0].pose.x, shift.bodies[0].pose.y) < 0
    ):
        shift.run(1)
    at = shift.tick * 0.1
    faults = Faults(name="down", breakdowns=[Breakdown(robot="r1", at_s=at, for_s=300.0)])
    hit = run_shift(lab, rules("situation_aware"), 0.25, 0, faults=faults)
    clean = run_shift(lab, rules("situation_aware"), 0.25, 0)
    assert hit["collisions"] == hit["conflicts"] == hit["occupancy_conflicts"] == 0
    assert "occupancy_conflicts" not in clean  # (the poses it decides on are the true ones)
    assert hit["tasks_completed"] < clean["tasks_completed"]
    assert hit["tasks_by_robot"]["r1"] > 0 and hit["tasks_by_robot"]["r2"] > 0  # both resumed


def test_a_late_lossy_view_gets_a_margin_that_grows_with_its_age(lab):
    faults = Faults(latency_s=0.3, dropout=0.2)
    view = View(faults, latency_ticks(faults, 0.1), np.random.default_rng(0))
    poses = {"r1": Pose(0.0, 0.0, 0.0), "r2": Pose(1.0, 0.0, 0.0)}
    for tick in range(50):
        view.update(
            tick,
            [(r, Pose(p.x + 0.01 * tick, p.y, 0.0), Command(0.1, 0.0)) for r, p in poses.items()],
        )
        assert view.age(tick) >= min(tick, 3)  # never fresher than the latency
        for r in poses:
            sent = view.seen[r][0]
            assert view.pose(r)[0].x == pytest.approx(poses[r].x + 0.01 * sent)
    cache: dict = {}
    site = lab.site
    a = filter_site(site, faults, 0.3, 0.25, cache)
    b = filter_site(site, faults, 0.6, 0.25, cache)
    assert a.d_min_m == pytest.approx(site.d_min_m + 0.15) and b.d_min_m == pytest.approx(
        site.d_min_m + 0.3
    )
    assert filter_site(site, faults, 0.3, 0.25, cache) is a


def test_occupancy_conflicts_count_spells_of_true_poses(lab):
    """Two robots truly in the lab's passage at once is one spell until one leaves."""
    shift = Shift(lab, rules("situation_aware"), 0.1, 0)
    m, site, (a, b) = shift.metrics, lab.site, shift.bodies
    zone = site.shared_zones[0].rect
    mid = Pose((zone.xmin + zone.xmax) / 2, (zone.ymin + zone.ymax) / 2, 0.0)
    away = a.pose
    for poses, total in [((mid, away), 0), ((mid, mid), 1), ((mid, mid), 1), ((away, mid), 1),
                         ((mid, mid), 2)]:  # fmt: skip
        a.pose, b.pose = poses
        m.occupancy(site, shift.bodies)
        assert m.occupancy_conflicts == total


def test_latency_with_dropouts_keeps_the_lab_safe(lab):
    faults = Faults(name="late", latency_s=0.3, dropout=0.1, pose_noise_m=0.01)
    for seed in range(2):
        rec = run_shift(lab, rules("situation_aware"), 0.1, seed, faults=faults)
        assert rec["collisions"] == rec["d_min_breaches"] == rec["conflicts"] == 0
        assert rec["occupancy_conflicts"] == 0
        assert rec["tasks_completed"] > 0


def test_shift_command_reports_the_cost_of_faults(tmp_path):
    faults = tmp_path / "f.yaml"
    faults.write_text(
        "faults:\n  name: late\n  latency_s: 0.2\n  breakdowns:\n    - {robot: r2, at_s: 10, for_s: 100}\n"
    )
    out = tmp_path / "o.json"
    res = CliRunner().invoke(
        main,
        [
            "shift",
            "lab",
            "-r",
            "situation_aware",
            "--hours",
            "0.05",
            "--faults",
            str(faults),
            "--out",
            str(out),
            "--workers",
            "1",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "situation_aware + late" in res.output and "fault cost (tasks/h)" in res.output
    entries = json.loads(out.read_text())["entries"]
    assert [e["faults"] for e in entries] == [None, "late"]
    hit = entries[1]
    assert hit["fault_cost_tasks_per_hour"] == pytest.approx(
        entries[0]["tasks_per_hour"] - hit["tasks_per_hour"]
    )
    faults.write_text("faults:\n  breakdowns:\n    - {robot: r7, at_s: 10, for_s: 100}\n")
    res = CliRunner().invoke(main, ["shift", "lab", "--hours", "0.05", "--faults", str(faults)])
    assert (
        res.exit_code == 2
        and "faults.breakdowns[0].robot: no robot 'r7' in a fleet of 2" in res.output
    )


@pytest.mark.parametrize("site", [LAB, WAREHOUSE])
def test_leg_waiting_points_are_those_of_every_whole_route(site):
    """Testing only the segments near a zone finds the same waiting points as testing every
    route of the site through it, whole (what _hold_before was written for)."""
    from sim.scenario import _from_entry, _hold_before
    from sim.shift import Router

    scenario = load_site(site, 2)
    router = Router(scenario)
    spec = scenario.spec
    names = list(router.points)[:: max(1, len(router.points) // 8)]
    checked = 0
    for a in names:
        for b in names:
            r = router.route(a, b) if a != b else None
            if r is None:
                continue
            start, path = router.points[a], r[0]
            route = [start, *path]
            got = router.waits(start, path)
            for zid, z in spec.zone_list:
                if not polyline_hits_rect(route, z.rect):
                    continue
                mine = _from_entry(route, z.rect)
                whole = [part for part, _ in router.through(zid) if part != mine]
                want = _hold_before(
                    route, z.rect, whole, router._rects, router._boxes, spec.d_min_m, z.approach_m
                )
                assert got.get(zid) == want
                checked += 1
    assert checked > 3


# -- task facts ------------------------------------------------------------------------------

HOLD_WHILE_WORKING = """\
name: hold_while_working
description: Hold while the arm works (read off the task), wait for the zone, else drive.
priority:
  weights: {alpha: 10.0, beta: 2.0, gamma: 0.5, delta: 1.0}
rules:
  - id: hold-while-working
    description: The task says the arm works, so the base holds.
    when: self.task.phase == 'working'
    action: yield
  - id: wait-for-zone
    description: Wait outside the zone until it admits this robot.
    when: self.zone.approaching and not self.zone.admitted
    action: wait
    hold_until: self.zone.admitted
  - id: yield-to-conflict
    description: Stop for a predicted conflict with a higher-ranked robot, or a standing one.
    when: (projection.robot_conflict and other.rank < self.rank) or projection.standing_conflict
    action: yield
  - id: drive
    description: Otherwise drive on.
    when: not self.at_goal
    action: proceed
default_action: yield
"""


def test_a_rule_on_the_task_phase_holds_the_base(lab, tmp_path):
    """A rule set of its own that reads self.task.phase (not the arm) holds a working robot:
    no arm violation, tasks done, the rule decides."""
    path = tmp_path / "hold_while_working.yaml"
    path.write_text(HOLD_WHILE_WORKING)
    rec = run_shift(lab, load_rules(path), 0.1, 0)
    assert rec["arm_violations"] == 0 and rec["tasks_completed"] > 0
    assert rec["rule_ticks"]["hold-while-working"] > 0


def test_task_facts_follow_the_executive(lab):
    """self.task.phase is working while the arm works, driving on a leg to a station; the time
    in phase counts up from the tick it began; tasks_done counts; self.task.station is what the
    task's next station is for."""
    shift = Shift(lab, rules("situation_aware"), 0.05, 0)
    seen, stations = Counter(), Counter()
    kind = {st.id: st.phase for st in lab.spec.stations}
    last: dict[str, tuple] = {}
    while not shift.done:
        shift.run(1)
        for b in shift.bodies:
            b.tick = shift.tick  # (as the executive sets it before the next decision)
            task = b.observe().task
            want = b.task_phase()
            assert task.phase is want
            assert task.tasks_done == b.tasks_done
            before = last.get(b.id)
            if before is not None and before[0] is task.phase:
                assert task.time_in_phase_s == pytest.approx(before[1] + 0.1)
            last[b.id] = (task.phase, task.time_in_phase_s)
            seen[task.phase.value] += 1
            next_station = b.work.visits[0] if b.work is not None else None
            assert task.station.value == kind.get(next_station, "none")
            stations[task.phase.value, task.station.value] += 1
    assert seen["working"] and seen["driving"]
    # the lab's cycle: sense, pick, place; self.task.station says which the robot is at
    assert {k for k in stations if k[0] == "working"} == {
        ("working", "sensing"),
        ("working", "pick"),
        ("working", "place"),
    }
    assert ("driving", "place") in stations


def test_a_trial_robot_has_no_task():
    from sa_rules.facts import default_facts
    from sim.catalog import resolve

    scenario = load_scenario(resolve("scenarios", "s1"))
    from sim.world import World

    obs = World(scenario, np.random.default_rng(0)).bodies[0].observe()
    assert obs.task.phase.value == "none" and obs.task.tasks_done == 0
    assert obs.task.station.value == "none"
    assert default_facts()["self.task.phase"].value == "none"
    assert default_facts()["self.task.station"].value == "none"


def test_fast_forward_keeps_a_rule_on_the_time_in_phase_exact(lab, tmp_path):
    text = HOLD_WHILE_WORKING.replace(
        "when: self.task.phase == 'working'",
        "when: self.task.phase == 'working' and self.task.time_in_phase_s < 30",
    )
    path = tmp_path / "timed.yaml"
    path.write_text(text)
    rs = load_rules(path)
    records = []
    for ff in (True, False):
        shift = Shift(lab, rs, 0.05, 0)
        shift.run(10**6, fast_forward=ff)
        records.append(shift.summary())
    assert records[0] == records[1]


def test_a_station_inside_a_zone_holds_the_zone_while_its_robot_works(tmp_path):
    """As S1's inspection station stands in the aisle: r1 senses inside the passage; while it
    works there it holds the zone, and r2 never enters it."""

    def edit(d):
        d["stations"].append({"id": "inspect", "at": [3.0, 1.8], "phase": "sensing", "dwell_s": 8})
        d["lanes"]["edges"].remove(["east_in", "east_out"])
        d["lanes"]["edges"] += [["east_in", "inspect"], ["inspect", "east_out"]]
        d["tasks"]["fixed"]["r1"] = [["a_scan", "a_pick", "inspect", "b_place"]]

    scenario = load_site(_site(tmp_path, edit), 2)
    shift = Shift(scenario, rules("situation_aware"), 0.15, 0)
    site = scenario.site
    inspected = 0
    while not shift.done:
        shift.run(1)
        r1, r2 = shift.bodies
        if r1.working and r1.work.visits[0] == "inspect":
            inspected += 1
            assert site.zone_at(r1.pose.x, r1.pose.y) >= 0
            assert site.zone_at(r2.pose.x, r2.pose.y) < 0
    rec = shift.summary()
    assert inspected > 0 and rec["tasks_completed"] > 0
    assert rec["conflicts"] == rec["collisions"] == 0


# -- explain ------------------------------------------------------------------------------


def _explain(*args):
    return CliRunner().invoke(main, ["explain", "lab", "-r", "situation_aware", *args])


def test_explain_shows_a_window_of_a_shift_with_each_robots_task(tmp_path):
    """The window's ticks only, each robot's task with them; a robot broken down executes
    nothing (whatever the filter let through), and the entries say so."""
    faults = tmp_path / "f.yaml"
    faults.write_text(
        "faults:\n  name: down\n  breakdowns:\n    - {robot: r2, at_s: 10, for_s: 5}\n"
    )
    res = _explain(
        "--robots", "2", "--time", "9.5:10.5", "--faults", str(faults), "--format", "jsonl"
    )
    assert res.exit_code == 0, res.output
    lines = [json.loads(line) for line in res.output.splitlines()]
    head, entries, outcome = lines[0], lines[1:-1], lines[-1]
    assert head["shift"] == {"faults": "down", "ticks": [95, 105]} and "trial" not in head
    assert sorted({e["tick"] for e in entries}) == list(range(95, 106))
    assert {e["situation"]["task"]["phase"] for e in entries} <= {
        "driving",
        "working",
        "waiting",
        "none",
    }
    broken = [e for e in entries if e["broken"]]
    assert {e["robot"] for e in broken} == {"r2"} and {e["tick"] for e in broken} == set(
        range(100, 106)
    )
    assert all(e["command"]["executed"] == [0.0, 0.0] for e in broken)
    assert outcome["type"] == "outcome" and outcome["ticks"] == 106 and "heat" not in outcome
    down = Faults(name="down", breakdowns=[Breakdown(robot="r2", at_s=10, for_s=5)])
    plain = Shift(load_site(LAB, 2), rules("situation_aware"), 10.6 / 3600, 0, down)
    plain.run(106)
    untraced = plain.summary()
    del untraced["heat"]
    assert {k: v for k, v in outcome.items() if k != "type"} == untraced  # tracing only looks
    changes = _explain("--robots", "2", "--time", "9.5:10.5", "--faults", str(faults), "--changes",
                       "--format", "jsonl", "--robot", "r2")  # fmt: skip
    ticks = [json.loads(line)["tick"] for line in changes.output.splitlines()[1:-1]]
    assert ticks[0] == 95 and 100 in ticks  # breaking down is a change


def test_explain_of_a_shift_reads_like_a_trials():
    res = _explain("--robots", "2", "--ticks", "200:201", "--robot", "r1")
    assert res.exit_code == 0, res.output
    assert "a shift of 2 robots, seed 0, ticks 200–201" in " ".join(res.output.split())
    assert "task working" in res.output and "hold-while-sensing" in res.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robots", "2", "--time", "10:"], "--time: a shift's window needs an end"),
        (["--robots", "2", "--trial", "1"], "--trial: a shift has no trials"),
        (["--robots", "2", "--time", "0:600.1"], "--time: a shift's window is at most 600 s"),
        (["--robots", "2", "--ticks", "10:6010"], "--ticks: a shift's window is at most 600 s"),
        (["--faults", "x.yaml"], "--faults: applies to a shift: give --robots N too"),
        ([], "SCENARIO: 'lab' is a shift site: explain a window of its shift with --robots N"),
    ],
)
def test_explain_of_a_shift_refuses_what_it_cannot_show(args, message):
    res = _explain(*args)
    assert res.exit_code == 2 and message in res.output
