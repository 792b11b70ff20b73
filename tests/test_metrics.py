"""sim.metrics (and the trial record): safety stops, conflicts, minimum distance, determinism."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import pytest
from strategies import make_site, observation

from sa_rules.common import Action
from sa_rules.comprehension import Decision, Evaluation
from sa_rules.facts import Score
from sa_rules.motion import STOP, Command
from sa_rules.perception import perceive
from sa_rules.rules import load_rules
from sa_rules.safety import Verdict
from sim.metrics import Metrics
from sim.scenario import load_scenario
from sim.trial import run_trial

ROOT = Path(__file__).resolve().parent.parent
SCENARIO_NAMES = ("s1_loaded_priority", "s2_intersection", "s3_blocked_path")
METHOD_NAMES = ("independent", "fixed_priority", "situation_aware")

SITE = make_site()  # zone [1.5, 2.5] x [1.5, 2.5], approach 1 m
DT = 0.1
GO = Command(0.25, 0.0)
ACCEPTED = Verdict(False, GO)
INTERVENED = Verdict(True, STOP, "robot", "r2", 0.4, 0.5)


@cache
def scenario(name: str):
    return load_scenario(ROOT / "scenarios" / f"{name}.yaml")


@cache
def ruleset(name: str):
    return load_rules(ROOT / "rules" / f"{name}.yaml")


def _eval(action: Action) -> Evaluation:
    return Evaluation(Score(0.0, 0.0, 0.0, 0.0, 0.0), False, Decision(action, None), None, {})


def _state(t, r1=(0.2, 0.2), r2=(3.8, 3.8), goal1=(0.2, 0.4), goal2=(3.8, 3.6), at_goal1=False):
    """Two robots; by default far from the zone with routes that avoid it."""
    return perceive(
        t,
        [
            observation("r1", (*r1, 0.0), goal=goal1, at_goal=at_goal1),
            observation("r2", (*r2, 0.0), goal=goal2, index=2),
        ],
        SITE,
    )


def _run(metrics, ticks, state_fn=_state):
    """Feed ticks of ((action1, verdict1), (action2, verdict2)) to the metrics."""
    for k, ((a1, v1), (a2, v2)) in enumerate(ticks):
        metrics.update(state_fn(k * DT), {"r1": _eval(a1), "r2": _eval(a2)}, {"r1": v1, "r2": v2})


# --- safety stops -----------------------------------------------------------------------------


def test_stop_counted_once_per_run_of_interventions():
    """T T F T T T F: two stop events and five stopped ticks for r1, nothing for r2."""
    m = Metrics(["r1", "r2"], DT)
    pattern = [True, True, False, True, True, True, False]
    _run(
        m,
        [
            ((Action.PROCEED, INTERVENED if x else ACCEPTED), (Action.PROCEED, ACCEPTED))
            for x in pattern
        ],
    )
    assert len(m.robots["r1"].stop_events) == 2
    assert m.robots["r1"].stopped_ticks == 5
    assert (len(m.robots["r2"].stop_events), m.robots["r2"].stopped_ticks) == (0, 0)


def test_every_stop_event_is_recorded():
    """Each stop event keeps its start, its release (None while held) and the verdict text."""
    m = Metrics(["r1", "r2"], DT)
    other = Verdict(True, STOP, "obstacle", "obstacle[0]", -0.1, 0.3)
    ticks = [ACCEPTED, INTERVENED, ACCEPTED, other]
    _run(m, [((Action.PROCEED, v), (Action.PROCEED, ACCEPTED)) for v in ticks])
    assert m.robots["r1"].stop_events == [
        {"t_s": 0.1, "until_s": 0.2, "reason": INTERVENED.render()},
        {"t_s": 0.3, "until_s": None, "reason": other.render()},
    ]
    assert len(m.robots["r1"].stop_events) == 2


def test_runs_are_per_robot():
    """Each robot has its own runs: overlapping interventions of two robots are two events."""
    m = Metrics(["r1", "r2"], DT)
    _run(
        m,
        [
            ((Action.PROCEED, INTERVENED), (Action.PROCEED, ACCEPTED)),
            ((Action.PROCEED, INTERVENED), (Action.PROCEED, INTERVENED)),
            ((Action.PROCEED, ACCEPTED), (Action.PROCEED, INTERVENED)),
        ],
    )
    assert (len(m.robots["r1"].stop_events), m.robots["r1"].stopped_ticks) == (1, 2)
    assert (len(m.robots["r2"].stop_events), m.robots["r2"].stopped_ticks) == (1, 2)


@pytest.mark.parametrize("action", [Action.WAIT, Action.YIELD])
def test_coordinated_stop_is_not_a_safety_stop(action):
    """A wait or yield requests zero itself; the filter accepts it, so nothing is counted."""
    m = Metrics(["r1", "r2"], DT)
    _run(m, [((action, Verdict(False, STOP)), (Action.PROCEED, ACCEPTED))] * 5)
    assert (len(m.robots["r1"].stop_events), m.robots["r1"].stopped_ticks) == (0, 0)
    assert m.robots["r1"].stop_events == []
    assert m.robots["r1"].action_ticks[action.value] == 5


def test_ticks_at_goal_are_not_counted():
    """Once a robot is at its goal its ticks (and any verdicts) are ignored."""
    m = Metrics(["r1", "r2"], DT)
    _run(
        m,
        [((Action.YIELD, INTERVENED), (Action.PROCEED, ACCEPTED))] * 3,
        state_fn=lambda t: _state(t, at_goal1=True),
    )
    assert (len(m.robots["r1"].stop_events), m.robots["r1"].stopped_ticks) == (0, 0)
    assert sum(m.robots["r1"].action_ticks.values()) == 0
    assert m.robots["r2"].action_ticks["proceed"] == 3


# --- conflicts ---------------------------------------------------------------------------------


def _conflict(r1, r2, a1, a2, goal1=(3.6, 2.0), goal2=(2.0, 3.6)):
    m = Metrics(["r1", "r2"], DT)
    state = perceive(
        2.5,
        [
            observation("r1", (*r1, 0.0), goal=goal1),
            observation("r2", (*r2, 0.0), goal=goal2, index=2),
        ],
        SITE,
    )
    m.update(state, {"r1": _eval(a1), "r2": _eval(a2)}, {"r1": ACCEPTED, "r2": ACCEPTED})
    return m


def test_both_inside_is_a_conflict_whatever_the_decisions():
    """Two robots inside the zone at once is a conflict even if both decided to yield."""
    m = _conflict((1.8, 2.0), (2.2, 2.2), Action.YIELD, Action.YIELD)
    assert m.conflict_at == 2.5
    assert m.conflict_reason.startswith("both inside the zone")


@pytest.mark.parametrize(
    "a1, a2",
    [
        (Action.PROCEED, Action.PROCEED),
        (Action.RECOVER, Action.PROCEED),
        (Action.PROCEED, Action.RECOVER),
    ],
)
def test_inside_and_approaching_both_admitted_is_a_conflict(a1, a2):
    """One inside and one approaching, both proceeding or recovering: admitted at once."""
    m = _conflict((2.0, 2.0), (2.0, 1.0), a1, a2)
    assert m.conflict_at == 2.5
    assert m.conflict_reason.startswith("admitted to the zone without a yield")


def test_both_approaching_and_proceeding_is_a_conflict():
    """Both approaching while proceeding is a conflict too."""
    m = _conflict((1.0, 2.0), (2.0, 1.0), Action.PROCEED, Action.PROCEED)
    assert m.conflict_at is not None


@pytest.mark.parametrize("held", [Action.WAIT, Action.YIELD])
def test_one_holding_back_is_no_conflict(held):
    """If one of the two robots waits or yields outside the zone, there is no conflict."""
    assert _conflict((2.0, 2.0), (2.0, 1.0), Action.PROCEED, held).conflict_at is None
    assert _conflict((1.0, 2.0), (2.0, 1.0), held, Action.PROCEED).conflict_at is None


def test_one_far_away_is_no_conflict():
    """Inside and proceeding while the other is beyond the approach distance: no conflict."""
    assert _conflict((2.0, 2.0), (2.0, 0.2), Action.PROCEED, Action.PROCEED).conflict_at is None


def test_conflict_time_is_the_first():
    """conflict_at keeps the first tick with a conflict."""
    m = Metrics(["r1", "r2"], DT)
    for t in (1.0, 1.1):
        s = _state(t, r1=(1.8, 2.0), r2=(2.2, 2.0))
        m.update(
            s,
            {"r1": _eval(Action.PROCEED), "r2": _eval(Action.PROCEED)},
            {"r1": ACCEPTED, "r2": ACCEPTED},
        )
    assert m.conflict_at == 1.0


def test_min_distance_is_running_minimum():
    """distance() keeps the smallest pairwise distance seen over all calls."""
    m = Metrics(["a", "b", "c"], DT)
    assert m.min_distance == math.inf
    m.distance([(0.0, 0.0), (3.0, 0.0), (0.0, 4.0)])
    assert m.min_distance == 3.0
    m.distance([(0.0, 0.0), (1.0, 1.0), (3.0, 3.0)])
    assert m.min_distance == pytest.approx(math.sqrt(2))
    m.distance([(0.0, 0.0), (2.0, 0.0), (0.0, 2.0)])
    assert m.min_distance == pytest.approx(math.sqrt(2))


# --- real trials, checked against an observer ---------------------------------------------------


@cache
def observed(scenario_name: str, method: str, seed: int = 0, trial: int = 0):
    """Run a trial and recompute its metrics independently from every tick the observer sees."""
    ticks = []
    rec = run_trial(scenario(scenario_name), ruleset(method), seed, trial, observer=ticks.append)
    return rec, ticks


def _poses(tick):
    return [(r.pose.x, r.pose.y) for r in tick.state.robots.values()]


@pytest.mark.parametrize("method", METHOD_NAMES)
@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_trial_stops_match_runs_of_interventions(name, method):
    """Per robot, stop events = runs of consecutive intervened ticks, stopped_s = their time."""
    rec, ticks = observed(name, method)
    dt = scenario(name).spec.dt_s
    for rid, r in rec["robots"].items():
        flags = [t.verdicts[rid].intervened for t in ticks if not t.state.robots[rid].at_goal]
        runs = sum(1 for i, f in enumerate(flags) if f and (i == 0 or not flags[i - 1]))
        assert len(r["stop_events"]) == runs
        assert r["stopped_s"] == pytest.approx(sum(flags) * dt)
    assert rec["stop_events"] == sum(len(r["stop_events"]) for r in rec["robots"].values())


@pytest.mark.parametrize("method", METHOD_NAMES)
@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_trial_coordinated_stops_never_intervened(name, method):
    """Whenever a robot requests zero (yield, wait held, at goal) the filter does not intervene."""
    _, ticks = observed(name, method)
    for t in ticks:
        for rid, cmd in t.requested.items():
            if cmd == STOP:
                assert not t.verdicts[rid].intervened


@pytest.mark.parametrize("method", METHOD_NAMES)
@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_trial_conflict_matches_zone_occupancy(name, method):
    """conflict = 1 iff some tick had both inside, or two admitted; conflict_at_s is the first such tick."""
    rec, ticks = observed(name, method)
    first = None
    for t in ticks:
        z = t.state.zone
        admitted = [
            rid
            for rid in t.state.robots
            if (rid in z.inside or rid in z.approaching)
            and t.evaluations[rid].decision.action in (Action.PROCEED, Action.RECOVER)
        ]
        if len(z.inside) >= 2 or len(admitted) >= 2:
            first = t.state.t_s
            break
    assert rec["conflict"] == int(first is not None)
    assert rec["conflict_at_s"] == (None if first is None else round(first, 6))


@pytest.mark.parametrize("method", METHOD_NAMES)
@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_trial_min_distance_is_minimum_over_trial(name, method):
    """min_distance_m is the smallest distance over every tick, the final poses included."""
    rec, ticks = observed(name, method)
    final = [(p.x, p.y) for p in ticks[-1].poses.values()]  # the poses after the last step
    ds = [math.dist(*_poses(t)) for t in ticks] + [math.dist(*final)]
    assert rec["min_distance_m"] == pytest.approx(min(ds), abs=1e-6)
    assert rec["min_distance_m"] >= scenario(name).spec.d_min_m  # the filter kept d_min


def test_independent_intersection_has_safety_stops_situation_aware_none():
    """S2: independent robots are stopped by the filter; the situation-aware rules avoid that by waiting."""
    ind, _ = observed("s2_intersection", "independent")
    sa, _ = observed("s2_intersection", "situation_aware")
    assert ind["stops"] >= 1 and ind["stopped_s"] > 0
    assert sa["stops"] == 0 and sa["stopped_s"] == 0.0
    assert any(r["action_s"].get("wait", 0) > 0 for r in sa["robots"].values())


def test_loaded_priority_independent_conflicts_situation_aware_does_not():
    """S1: ignoring the aisle puts both robots in it; the situation-aware rules do not."""
    assert observed("s1_loaded_priority", "independent")[0]["conflict"] == 1
    assert observed("s1_loaded_priority", "situation_aware")[0]["conflict"] == 0


def test_run_trial_is_deterministic():
    """Same scenario, rules, seed and trial: identical records (==)."""
    sc, rs = scenario("s2_intersection"), ruleset("situation_aware")
    assert run_trial(sc, rs, 3, 5) == run_trial(sc, rs, 3, 5)


def test_run_trial_observer_does_not_change_record():
    """Running with an observer gives the same record as without."""
    sc, rs = scenario("s3_blocked_path"), ruleset("situation_aware")
    assert run_trial(sc, rs, 0, 0) == observed("s3_blocked_path", "situation_aware")[0]


@pytest.mark.parametrize("method", METHOD_NAMES)
@pytest.mark.parametrize("scenario_name", SCENARIO_NAMES)
def test_fast_forward_gives_the_record_of_every_tick_computed(scenario_name, method):
    """Counting the ticks of a standing-still state in one go changes nothing in the record."""
    sc, rs = scenario(scenario_name), ruleset(method)
    for seed, trial in ((0, 0), (1, 3)):
        assert run_trial(sc, rs, seed, trial) == run_trial(sc, rs, seed, trial, fast_forward=False)


def test_fast_forward_skips_the_ticks_of_a_deadlock(monkeypatch):
    """S3 independent: r2 stands at the pallet until the timeout; those ticks are not computed."""
    import sa_rules.liveness

    calls = []
    evaluate = sa_rules.liveness.evaluate
    monkeypatch.setattr(
        sa_rules.liveness, "evaluate", lambda *a, **k: calls.append(1) or evaluate(*a, **k)
    )
    sc, rs = scenario("s3_blocked_path"), ruleset("independent")
    rec = run_trial(sc, rs, 0, 0)
    assert not rec["success"] and rec["ticks"] == round(sc.spec.timeout_s / sc.spec.dt_s)
    assert len(calls) < rec["ticks"] / 2
    assert rec["robots"]["r2"]["stopped_s"] > 0.5 * sc.spec.timeout_s  # counted, not computed


def test_different_trials_perturb_initial_poses():
    """Different trial indices (or seeds) start from different perturbed poses."""
    sc, rs = scenario("s2_intersection"), ruleset("situation_aware")
    a, b, c = run_trial(sc, rs, 0, 0), run_trial(sc, rs, 0, 1), run_trial(sc, rs, 1, 0)
    for rid in a["robots"]:
        assert a["robots"][rid]["initial_pose"] != b["robots"][rid]["initial_pose"]
        assert a["robots"][rid]["initial_pose"] != c["robots"][rid]["initial_pose"]
    assert (a["seed"], a["trial"], b["trial"], c["seed"]) == (0, 0, 1, 1)


def test_record_time_and_success():
    """A successful trial's time is the last arrival; a failed one reports the timeout."""
    ok, _ = observed("s2_intersection", "situation_aware")
    assert ok["success"] and ok["time_s"] == max(r["arrival_s"] for r in ok["robots"].values())
    bad, _ = observed("s3_blocked_path", "independent")  # the pallet blocks r2's default route
    assert not bad["success"]
    assert bad["time_s"] == scenario("s3_blocked_path").spec.timeout_s
    assert not bad["robots"]["r2"]["arrived"] and bad["robots"]["r2"]["arrival_s"] is None
