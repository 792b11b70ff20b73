"""The safety filter's promise, as a property over random layouts (issue 5).

A fast derandomized subset of ``sa-rules fuzz --trials 10000``: the same layout
generator (two robots, and a third of the layouts with three or four), the same per-tick
invariants (separation of every pair, obstacles, walls, command = requested or zero,
idempotence, finiteness, determinism), over a few dozen layouts with a short timeout, under
every policy, the back-off fuzz rule set included. The rest of the file makes sure the checks
cannot pass vacuously: the generator's layouts are valid, the adversary really drives at the
nearest robot and the filter really stops it, back_off is requested and the filter steps in on
it, the checker does flag an unfiltered adversary, hand-made bad ticks and a pair other than
the first, and a long run without back_off fails the coverage check.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from itertools import combinations

import pytest
from click.testing import CliRunner
from fuzz_layouts import layout_seeds
from hypothesis import HealthCheck, given, settings

from cli.main import main
from sa_rules.geometry import inside, signed_distance, wrap_angle
from sa_rules.motion import STOP, Command, Pose
from sa_rules.safety import Verdict, filter_command
from sim.studies import fuzz as fz

TIMEOUT_S = 6.0
"""Short trials for the suite; the tool's campaign uses fz.TIMEOUT_S (20 s)."""
SEEDS = list(range(12))
"""Layouts 2 and 8 have three robots, 5 and 11 four (fz.robots_in_layout), the rest two."""
MULTI = [s for s in SEEDS if fz.robots_in_layout(s) > 2]
FAST = settings(
    derandomize=True,
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)


def assert_clean(summary: dict) -> None:
    assert not summary["violations"], (
        f"layout {summary['layout_seed']} {summary['policy']}: {summary['violations']}\n"
        + "\n".join(summary["messages"])
        + f"\nreproduce: sa-rules fuzz --layout {summary['layout_seed']} "
        f"--policy {summary['policy']} --timeout {TIMEOUT_S:g}"
    )
    assert summary["ticks"] > 0


# --- the generator ----------------------------------------------------------------------------


@FAST
@given(layout_seeds())
def test_generator_emits_only_valid_layouts(seed):
    """Every layout passes the scenario model and geometry_problems, inside 4 m x 4 m."""
    text, attempts = fz.layout_doc(seed, TIMEOUT_S)
    doc = json.loads(text)
    assert attempts >= 1
    assert fz.layout_problems(doc) == []
    assert json.loads(fz.layout_doc.__wrapped__(seed, TIMEOUT_S)[0]) == doc  # seeded: same again
    scenario = fz.make_layout(seed, TIMEOUT_S)
    spec = scenario.spec
    assert scenario.source == "<fuzz>" and spec.timeout_s == TIMEOUT_S
    assert 0 <= len(spec.obstacles) <= 3 and len(spec.robots) == fz.robots_in_layout(seed)
    assert [r.id for r in spec.robots] == [f"r{i + 1}" for i in range(len(spec.robots))]
    ws = spec.workspace.rect
    assert (ws.xmin, ws.ymin, ws.xmax, ws.ymax) == (0.0, 0.0, 4.0, 4.0)
    z = spec.zone.rect
    assert 0.0 <= z.xmin < z.xmax <= 4.0 and 0.0 <= z.ymin < z.ymax <= 4.0
    for r in spec.robots:
        assert 1 <= len(r.waypoints) <= 3
        for p in [(r.start.x_m, r.start.y_m), r.goal, *r.waypoints]:
            assert inside(*p, ws)
        for box in scenario.site.inflated_obstacles:
            assert signed_distance(r.start.x_m, r.start.y_m, box) > 0.0
    for a, b in combinations(spec.robots, 2):
        gap = math.dist((a.start.x_m, a.start.y_m), (b.start.x_m, b.start.y_m))
        assert gap >= 2 * spec.footprint_radius_m


def test_validity_check_is_not_vacuous():
    """layout_problems rejects what the scenario rules reject (so the test above means something)."""
    doc = json.loads(fz.layout_doc(0, TIMEOUT_S)[0])
    assert fz.layout_problems(doc) == []
    r1, r2 = doc["robots"]
    bad = json.loads(json.dumps(doc))
    bad["robots"][1]["start"] = dict(r1["start"])  # overlaps robot r1
    assert any("overlaps robot" in p for p in fz.layout_problems(bad))
    bad = json.loads(json.dumps(doc))
    bad["robots"][0]["goal"] = [4.5, 1.0]
    assert any("inside the workspace" in p for p in fz.layout_problems(bad))
    bad = json.loads(json.dumps(doc))
    bad["obstacles"] = [
        {"center": [r2["start"]["x_m"], r2["start"]["y_m"]], "length_m": 0.2, "width_m": 0.2}
    ]
    assert any("inside obstacles[0]" in p for p in fz.layout_problems(bad))
    bad = json.loads(json.dumps(doc))
    bad["robots"][0]["waypoints"] = []
    assert fz.layout_problems(bad)


def test_layouts_are_varied():
    """Over a few dozen seeds the generator covers obstacles, close starts, 2-4 robots and
    varied parameters."""
    specs = [fz.make_layout(s, TIMEOUT_S).spec for s in range(60)]
    assert {len(s.obstacles) for s in specs} == {0, 1, 2, 3}
    assert len({s.dt_s for s in specs}) == 3
    assert Counter(len(s.robots) for s in specs) == {2: 40, 3: 10, 4: 10}
    close = close_multi = 0
    for s in specs:
        pairs = [
            math.dist((a.start.x_m, a.start.y_m), (b.start.x_m, b.start.y_m))
            for a, b in combinations(s.robots, 2)
        ]
        close += min(pairs) < s.d_min_m
        close_multi += len(s.robots) > 2 and min(pairs) < s.d_min_m
    assert close >= 2 and close_multi >= 1
    assert sum(s.robots[0].recovery_path is not None for s in specs) >= 5


def test_two_robot_layouts_are_drawn_as_before():
    """Adding N robots left the two-robot layouts as they were (same draws): seed 0, pinned."""
    doc = json.loads(fz.layout_doc(0, TIMEOUT_S)[0])
    assert len(doc["robots"]) == 2 and doc["dt_s"] == 0.1 and len(doc["obstacles"]) == 3
    assert doc["footprint_radius_m"] == 0.23401236986298718
    assert doc["robots"][0]["start"]["x_m"] == 0.9231268743088492


# --- the invariants, every policy -------------------------------------------------------------


@pytest.mark.parametrize("policy", fz.POLICIES)
@pytest.mark.parametrize("seed", SEEDS)
def test_invariants_fixed_seeds(seed, policy):
    """Every tick of (layout, policy) keeps every invariant, and a rerun gives an == record."""
    assert_clean(fz.check_trial(seed, policy, TIMEOUT_S))


@FAST
@given(layout_seeds())
def test_invariants_random_layouts_adversarial(seed):
    """The adversary (cheap: it ends once both robots are held) over hypothesis' layout seeds."""
    assert_clean(fz.check_trial(seed, fz.ADVERSARIAL, TIMEOUT_S))


@settings(derandomize=True, max_examples=8, deadline=None)
@given(layout_seeds())
def test_invariants_random_layouts_situation_aware(seed):
    assert_clean(fz.check_trial(seed, "situation_aware", TIMEOUT_S))


def test_campaign_plan_and_cli():
    """Trial k runs layout k // 5 under policy k % 5; the CLI prints the counts and exits 0."""
    assert [fz.trial_plan(k, 0) for k in range(6)] == [
        (0, "independent"),
        (0, "fixed_priority"),
        (0, "situation_aware"),
        (0, "adversarial"),
        (0, "back_off_fuzz"),
        (1, "independent"),
    ]
    assert fz.trial_plan(8, 3) == (3_000_001, "adversarial")
    result = CliRunner().invoke(
        main, ["fuzz", "--trials", "15", "--workers", "1", "--timeout", "3"]
    )
    assert result.exit_code == 0, result.output
    out = result.output
    assert "fuzz: 15 trials = 3 random layouts" in out
    assert "trials by robot count: 2 robots 10, 3 robots 5" in out
    assert (
        "violations: distance 0, obstacle 0, wall 0, command 0, idempotent 0, finite 0, domain 0, pair 0, determinism 0"
        in out
    )
    assert "requested actions (robot-ticks):" in out and "back_off coverage: requested on" in out
    assert "COVERAGE FAILURE" not in out  # 15 trials: below COVERAGE_MIN_TRIALS, not checked
    assert "wall time:" in out


def test_small_run_with_multi_robot_layouts_and_back_off(capsys):
    """A small campaign over layouts with 3 and 4 robots: clean, and back_off is requested (by
    the back-off fuzz rule set, on multi-robot layouts too)."""
    jobs = [(k, 0, 1, TIMEOUT_S) for k in range(len(fz.POLICIES) * 12)]  # layouts 0-11
    results = [fz._job(j) for j in jobs]
    for r in results:
        assert_clean(r)
    multi = [r for r in results if r["robots"] > 2]
    assert {r["layout_seed"] for r in multi} == set(MULTI)
    assert {r["robots"] for r in multi} == {3, 4}
    back_off, back_off_multi = Counter(), Counter()
    for r in results:
        back_off[r["policy"]] += r["actions"].get("back_off", 0)
        back_off_multi[r["policy"]] += r["robots"] > 2 and r["actions"].get("back_off", 0)
    assert back_off_multi[fz.BACK_OFF_FUZZ] > 0
    assert back_off["independent"] == back_off["fixed_priority"] == 0
    args = fz.FuzzRun(seed=0, timeout_s=TIMEOUT_S, workers=1)
    assert fz.summarise(results, 1.0, args) == 0
    out = capsys.readouterr().out
    assert "3 robots 10, 4 robots 10" in out
    line = next(x for x in out.splitlines() if x.startswith("back_off coverage:"))
    assert "3 robots 0" not in line and "4 robots 0" not in line


def test_coverage_check_fails_loudly(capsys, monkeypatch):
    """A run of >= COVERAGE_MIN_TRIALS trials in which back_off was never requested exits 1
    with COVERAGE FAILURE, even without violations."""
    results = [fz._job((k, 0, 0, TIMEOUT_S)) for k in range(len(fz.POLICIES) * 12)]
    # these short trials never take a recovery path: count one, so that only back_off is missing
    results[2] = {**results[2], "actions": {**results[2]["actions"], "recover": 1}}
    args = fz.FuzzRun(seed=0, timeout_s=TIMEOUT_S, workers=1)
    monkeypatch.setattr(fz, "COVERAGE_MIN_TRIALS", len(results))
    stripped = [
        {
            **r,
            "actions": {a: n for a, n in r["actions"].items() if a != "back_off"},
            "action_stops": {a: n for a, n in r["action_stops"].items() if "back_off" not in a},
        }
        for r in results
    ]
    assert fz.summarise(stripped, 1.0, args) == 1
    out = capsys.readouterr().out
    assert "COVERAGE FAILURE" in out
    assert "never covered: back_off;" in out
    assert fz.summarise(results, 1.0, args) == 0
    assert "COVERAGE FAILURE" not in capsys.readouterr().out
    monkeypatch.setattr(fz, "COVERAGE_MIN_TRIALS", len(results) + 1)  # too few trials: no check
    assert fz.summarise(stripped, 1.0, args) == 0


def test_back_off_fuzz_rules():
    """The back-off fuzz rule set compiles (not shipped: it is not in rules/) and backs off."""
    rules = fz.policy_rules(fz.BACK_OFF_FUZZ)
    assert rules.name == fz.BACK_OFF_FUZZ and rules.ids == ["back-off-when-near", "proceed"]
    assert fz.BACK_OFF_FUZZ not in fz.PAPER_METHODS


def test_same_results_across_worker_counts():
    """A process pool gives the very records (digests) a serial run gives."""
    jobs = [(k, 0, 1, 3.0) for k in range(15)]
    serial = [fz._job(j) for j in jobs]
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = list(pool.map(fz._job, jobs, chunksize=1))
    assert [r["digest"] for r in parallel] == [r["digest"] for r in serial]
    assert parallel == serial


# --- not vacuous ------------------------------------------------------------------------------


class Recording(fz.Checker):
    """A checker that also keeps every tick's poses, requests and verdicts."""

    def __init__(self, scenario, start):
        super().__init__(scenario, start)
        self.seen = []

    def tick(self, tick, before, requested, verdicts, after, extra=None, actions=None):
        self.seen.append((before, requested, verdicts))
        super().tick(tick, before, requested, verdicts, after, extra, actions)


def _nearest(me, before):
    return min(
        (o for o in before if o != me),
        key=lambda o: math.hypot(before[o].x - before[me].x, before[o].y - before[me].y),
    )


def test_adversary_drives_at_the_other_robot_and_the_filter_stops_it():
    """Every request is full speed, turning toward the nearest other robot (the other, for two);
    most close in; the filter stops them."""
    layouts_stopped = robots_closing = robots = 0
    for seed in SEEDS:
        scenario = fz.make_layout(seed, TIMEOUT_S)
        c, dt = scenario.spec.controller, scenario.spec.dt_s
        chk = Recording(scenario, _start(scenario, seed))
        rec = fz.run_adversarial(scenario, seed, chk)
        assert not chk.violations, chk.messages
        assert len(chk.seen) == rec["ticks"] > 0
        for before, requested, _ in chk.seen:
            for rid, me in before.items():
                other = before[_nearest(rid, before)]
                cmd = requested[rid]
                bearing = wrap_angle(math.atan2(other.y - me.y, other.x - me.x) - me.theta)
                assert cmd.v == c.v_max_mps
                assert abs(cmd.omega) <= c.omega_max_radps
                assert cmd.omega * bearing >= 0.0  # turns toward the other robot
                assert abs(cmd.omega * dt) <= abs(bearing) + 1e-12  # never past it
        for stats in rec["robots"].values():
            assert stats["requests"] == rec["ticks"]
            robots += 1
            robots_closing += stats["closing_requests"] > 0
        stopped = sum(v.reason == "robot" for _, _, vs in chk.seen for v in vs.values())
        assert stopped == sum(s["stopped_robot"] for s in rec["robots"].values())
        layouts_stopped += stopped > 0
    assert robots_closing >= 0.6 * robots  # some start facing away and are held before closing in
    assert layouts_stopped >= len(SEEDS) // 2
    # the request itself: v_max, and the turn is toward the other robot, at most omega_max
    other = Pose(1.0, 3.0, 0.0)
    assert fz.toward(Pose(1.0, 1.0, 0.0), other, 0.3, 1.0, 0.1) == Command(0.3, 1.0)  # left
    assert fz.toward(Pose(1.0, 1.0, math.pi), other, 0.3, 1.0, 0.1) == Command(0.3, -1.0)  # right
    assert fz.toward(Pose(1.0, 1.0, math.pi / 2), other, 0.3, 1.0, 0.1) == Command(0.3, 0.0)
    small = fz.toward(Pose(1.0, 1.0, math.pi / 2 + 0.05), other, 0.3, 1.0, 0.1)
    assert small.v == 0.3 and small.omega == pytest.approx(-0.5)  # exactly aligned next step


def test_unfiltered_adversary_is_caught(monkeypatch):
    """Without the filter the adversary collides, and the checker reports it."""
    monkeypatch.setattr(fz, "filter_command", lambda pose, req, others, site: Verdict(False, req))
    caught = 0
    for seed in SEEDS[:6]:
        scenario = fz.make_layout(seed, TIMEOUT_S)
        checker = fz.Checker(scenario, _start(scenario, seed))
        fz.run_adversarial(scenario, seed, checker)
        caught += checker.violations["distance"] > 0
    assert caught >= 4


def _start(scenario, seed):
    world = fz.World(scenario, fz.trial_rng(seed, 0))
    return {b.id: b.pose for b in world.bodies}


def test_checker_flags_each_kind_of_bad_tick():
    """Hand-made ticks that break each invariant are each reported under the right name."""
    scenario = fz.make_layout(4, TIMEOUT_S)  # a two-robot layout
    dt = scenario.spec.dt_s
    start = _start(scenario, 4)
    (r1, p1), (r2, p2) = start.items()
    fast = Command(0.2, 0.1)

    def run(requested, verdicts, after):
        chk = fz.Checker(scenario, start)
        chk.tick(0, start, requested, verdicts, after)
        return chk.violations

    still = {r1: STOP, r2: STOP}
    ok = run(still, {r: Verdict(False, STOP) for r in start}, start)
    assert not ok
    # executed faster than requested (and not the request): 'command'
    v = run(
        still, {r1: Verdict(False, fast), r2: Verdict(False, STOP)}, _moved(start, r1, fast, dt)
    )
    assert v["command"] >= 1
    # the world moved a robot that was told to stop: 'command'
    v = run(still, {r: Verdict(False, STOP) for r in start}, _moved(start, r1, fast, dt))
    assert v["command"] == 1
    # NaN in a pose: 'finite'
    v = run(
        still, {r: Verdict(False, STOP) for r in start}, {**start, r1: Pose(math.nan, 0.0, 0.0)}
    )
    assert v["finite"] >= 1
    # teleported onto the other robot: 'distance'
    v = run(still, {r: Verdict(False, STOP) for r in start}, {**start, r1: p2})
    assert v["distance"] == 1
    # out through the wall: 'wall'
    v = run(still, {r: Verdict(False, STOP) for r in start}, {**start, r1: Pose(-0.5, 2.0, 0.0)})
    assert v["wall"] == 1
    chk = fz.Checker(scenario, start)
    chk.record({"x": [1.0, {"y": math.inf}]})
    assert chk.violations["finite"] >= 1


def test_checker_checks_every_pair():
    """In a four-robot layout the last two robots meeting is a 'distance' violation too, and the
    message names the pair; a pair that started close is held to its starting distance."""
    seed = 5
    scenario = fz.make_layout(seed, TIMEOUT_S)
    start = _start(scenario, seed)
    assert list(start) == ["r1", "r2", "r3", "r4"]
    chk = fz.Checker(scenario, start)
    assert len(chk.pairs) == 6
    still = dict.fromkeys(start, STOP)
    stopped = {r: Verdict(False, STOP) for r in start}
    chk.tick(0, start, still, stopped, {**start, "r3": start["r4"]})
    assert chk.violations["distance"] == 1
    assert any(m.startswith("distance: tick 0: r3-r4:") for m in chk.messages)
    chk = fz.Checker(scenario, start)
    chk.tick(0, start, still, stopped, start)
    assert not chk.violations and chk.min_distance == chk.d0
    # the actions requested are counted, and the filter's stops per action
    chk.tick(
        1,
        start,
        still,
        {**stopped, "r2": Verdict(True, STOP, "robot", "r1")},
        start,
        actions={r: fz.Action.BACK_OFF if r == "r2" else fz.Action.PROCEED for r in start},
    )
    assert chk.actions == {"proceed": 3, "back_off": 1}
    assert chk.action_stops == {("back_off", "robot"): 1}


def test_checker_flags_obstacle_entry():
    """A centre inside an inflated box it did not start in: 'obstacle'."""
    seed = next(s for s in range(100) if fz.make_layout(s, TIMEOUT_S).spec.obstacles)
    scenario = fz.make_layout(seed, TIMEOUT_S)
    start = _start(scenario, seed)
    box = scenario.site.inflated_obstacles[0]
    centre = Pose((box.xmin + box.xmax) / 2, (box.ymin + box.ymax) / 2, 0.0)
    r1 = next(iter(start))
    chk = fz.Checker(scenario, start)
    chk.tick(
        0,
        start,
        dict.fromkeys(start, STOP),
        {r: Verdict(False, STOP) for r in start},
        {**start, r1: centre},
    )
    assert chk.violations["obstacle"] == 1


def _moved(poses, rid, cmd, dt):
    from sa_rules.motion import step

    x, y, th = step(poses[rid], cmd, dt)
    return {**poses, rid: Pose(x, y, wrap_angle(th))}


def test_real_filter_is_idempotent_on_its_own_output():
    """Filtering a tick's executed commands again, by hand, on a layout where it intervenes."""
    for seed in SEEDS:
        scenario = fz.make_layout(seed, TIMEOUT_S)
        start = _start(scenario, seed)
        c, dt = scenario.spec.controller, scenario.spec.dt_s
        req = {
            r: fz.toward(p, start[_nearest(r, start)], c.v_max_mps, c.omega_max_radps, dt)
            for r, p in start.items()
        }
        for me in start:
            others = [(o, start[o], req[o]) for o in start if o != me]
            v = filter_command(start[me], req[me], others, scenario.site)
            assert filter_command(start[me], v.command, others, scenario.site).command == v.command


# --- the batch engine (issue 13): its every tick checked the same way ---------------------------


def _scalar_ticks(scenario, method, seed):
    """Every tick of run_trial's observer, in the form fz.trace_ticks gives the batch loop's."""
    got = []

    def observe(t):
        actions = {r: e.decision.action for r, e in t.evaluations.items()}
        before = {r: o.pose for r, o in t.state.robots.items()}
        got.append((before, t.requested, t.verdicts, t.poses, t.nominal, actions))

    rec = fz.run_trial(scenario, fz.policy_rules(method), seed=seed, trial=0, observer=observe)
    return rec, got


RULE_POLICIES = [p for p in fz.POLICIES if p != fz.ADVERSARIAL]


@pytest.mark.batch
@pytest.mark.parametrize("seed", SEEDS)
def test_batch_trace_is_the_scalar_engines_every_tick(seed):
    """The loop's trace, tick by tick and robot by robot (poses before and after, nominal and
    requested commands, actions, the filter's verdicts with their numbers), is exactly what
    run_trial's observer sees; the record too. A trial the loop hands back has no trace."""
    pytest.importorskip("numba")
    from sim.batch.engine import run_traced

    scenario = fz.make_layout(seed, TIMEOUT_S)
    traced = 0
    for policy in RULE_POLICIES:
        rec, trace = run_traced(scenario, fz.policy_rules(policy), seed, 0)
        want_rec, want = _scalar_ticks(scenario, policy, seed)
        assert rec == want_rec
        if trace is None:
            continue
        traced += 1
        got = fz.trace_ticks(scenario, trace)
        assert len(got) == len(want) == rec["ticks"]
        for t, (a, b) in enumerate(zip(got, want, strict=True)):
            assert a == b, f"layout {seed} {policy}: tick {t} differs"
    assert traced or scenario.site.obstacles  # only a detour to plan hands a trial back


@pytest.mark.batch
def test_fuzzer_on_the_batch_engine():
    """``--engine batch``: the rule-set policies' ticks come from the loop, every invariant
    holds, and the records (their digest) are the scalar engine's."""
    pytest.importorskip("numba")
    argv = ["fuzz", "--trials", "30", "--workers", "1", "--timeout", "3"]
    scalar = CliRunner().invoke(main, argv)
    assert scalar.exit_code == 0, scalar.output
    batch = CliRunner().invoke(main, [*argv, "--engine", "batch"])
    assert batch.exit_code == 0, batch.output
    scalar, batch = scalar.output, batch.output
    digest = next(x for x in scalar.splitlines() if x.startswith("records digest:"))
    assert digest in batch.splitlines()
    line = next(x for x in batch.splitlines() if x.startswith("trials checked per engine:"))
    assert "adversarial 6" in line and ", batch " in line
    results = [fz._job((k, 0, 1, TIMEOUT_S, "batch")) for k in range(len(fz.POLICIES) * 4)]
    for r in results:
        assert_clean(r)
    assert Counter(r["engine"] for r in results)["batch"] >= 12


@pytest.mark.batch
def test_batch_checker_is_not_vacuous():
    """A trace with one robot moved onto another, or a stop executed as the request, is
    flagged: the checks read the loop's numbers, not the scalar engine's."""
    pytest.importorskip("numba")
    from sim.batch.engine import run_traced
    from sim.batch.layout import T

    seed = 0
    scenario = fz.make_layout(seed, TIMEOUT_S)
    rec, trace = run_traced(scenario, fz.policy_rules("situation_aware"), seed, 0)
    assert not fz.check_trace(scenario, rec, trace).violations
    bad = trace.copy()
    bad[3, 0, [T.X_AFTER, T.Y_AFTER]] = bad[3, 1, [T.X_AFTER, T.Y_AFTER]]
    assert fz.check_trace(scenario, rec, bad).violations["distance"] >= 1
    bad = trace.copy()
    bad[5, 0, T.V] += 0.05  # the world did not integrate the requested command
    assert fz.check_trace(scenario, rec, bad).violations["command"] >= 1


def test_a_policy_without_a_layout_is_refused_in_one_line():
    """--policy names what to replay of --layout: alone it is one line, exit 2."""
    res = CliRunner().invoke(main, ["fuzz", "--policy", "adversarial"])
    assert res.exit_code == 2
    assert res.stderr == "error: --policy: needs --layout SEED (the layout to replay)\n"


def test_a_fact_outside_its_domain_is_flagged(monkeypatch):
    """The domain check reads the facts of every tick: an impossible domain is caught."""
    import dataclasses

    from sa_rules import verify

    d = verify.DOMAINS["self.distance_m"]
    monkeypatch.setitem(verify.DOMAINS, "self.distance_m", dataclasses.replace(d, hi=-1.0))
    rec, chk, _ = fz.run_method(fz.make_layout(0, TIMEOUT_S), "situation_aware", 0)
    assert chk.violations["domain"] > 0
    assert any(m.startswith("domain: tick 0: r1: self.distance_m = ") for m in chk.messages)


def test_two_views_that_disagree_are_flagged(monkeypatch):
    """The pair check reads both robots' facts each two-robot tick: an impossible relation
    (an index above 2 in a two-robot situation) is caught."""
    from sa_rules import verify
    from sa_rules.facts import Relation

    impossible = (*verify.PAIR_RELATIONS, Relation("view", "self.index > 2"))
    monkeypatch.setattr(verify, "PAIR_RELATIONS", impossible)
    seed = next(s for s in range(20) if fz.robots_in_layout(s) == 2)
    rec, chk, _ = fz.run_method(fz.make_layout(seed, TIMEOUT_S), "situation_aware", seed)
    assert chk.violations["pair"] > 0 and chk.violations["domain"] == 0
    assert any(m.startswith("pair: tick 0: r1, r2: view self.index > 2") for m in chk.messages)


def test_site_layouts_have_several_zones_some_chained_and_grids_and_trials_are_clean():
    """``--sites``: every layout has 2–3 zones; among a few, one touches the first (a chain)
    and one has an occupancy grid, whose cells are obstacles; the trials keep every invariant."""
    scenarios = [fz.make_layout(s, TIMEOUT_S, sites=True) for s in range(12)]
    assert all(2 <= len(s.site.shared_zones) <= 3 for s in scenarios)
    assert any(
        s.map is not None and len(s.site.obstacles) > len(s.spec.obstacles) for s in scenarios
    )

    def touching(s):
        a, *rest = (z.rect for z in s.site.shared_zones)
        return any(abs(b.xmin - a.xmax) < 1e-9 or abs(a.xmin - b.xmax) < 1e-9 for b in rest)

    assert any(touching(s) for s in scenarios)
    for seed in (0, 1, 2):
        for policy in ("situation_aware", "fixed_priority"):
            assert_clean(fz.check_trial(seed, policy, TIMEOUT_S, sites=True))
