"""The paper's Table I pattern on a few seeds of every scenario × method, for the paper's reasons."""

from __future__ import annotations

import pytest

from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario
from sim.studies.paper import TABLE_I
from sim.trial import run_trial

SEEDS = [(0, 0), (3, 1), (4, 7)]


@pytest.fixture(scope="module")
def records() -> dict[tuple[str, str], list[dict]]:
    out = {}
    for s in PAPER_SCENARIOS:
        sc = load_scenario(resolve("scenarios", s))
        for m in PAPER_METHODS:
            rs = load_rules(resolve("rules", m))
            out[(s, m)] = [run_trial(sc, rs, seed, k) for seed, k in SEEDS]
    return out


@pytest.mark.parametrize("cell", list(TABLE_I))
def test_success_matches_the_paper(records, cell):
    """Every trial of a cell succeeds exactly when the paper's row says 100%."""
    assert [r["success"] for r in records[cell]] == [TABLE_I[cell][0] == 1.0] * len(SEEDS)


@pytest.mark.parametrize("cell", list(TABLE_I))
def test_stops_and_conflicts_are_present_where_the_paper_has_them(records, cell):
    """Safety stops and zone conflicts appear in exactly the cells where the paper reports them."""
    _, _, _, stops, _, conflicts = TABLE_I[cell]
    for r in records[cell]:
        assert (r["stop_events"] > 0) == (stops > 0)
        assert (r["stops"] > 0) == (stops > 0)
        assert r["conflict"] == conflicts


@pytest.mark.parametrize("cell", [c for c, row in TABLE_I.items() if row[0] == 1.0])
def test_succeeding_times_are_within_30_percent_of_the_paper(records, cell):
    """Completion times of the succeeding cells are of the paper's order."""
    paper = TABLE_I[cell][1]
    for r in records[cell]:
        assert abs(r["time_s"] - paper) / paper < 0.30


@pytest.mark.parametrize("cell", [c for c, row in TABLE_I.items() if row[0] == 0.0])
def test_failing_cells_end_at_the_timeout(records, cell):
    """A failed trial's time is its scenario's timeout."""
    timeout = load_scenario(resolve("scenarios", cell[0])).spec.timeout_s
    assert all(r["time_s"] == timeout for r in records[cell])


def test_s1_fixed_priority_deadlocks_on_a_coordination_wait(records):
    """S1 fixed priority: the loaded r2 waits for r1 to clear the aisle, which r1's task never does."""
    for r in records[("s1_loaded_priority", "fixed_priority")]:
        r1, r2 = r["robots"]["r1"], r["robots"]["r2"]
        assert r1["arrived"] and not r2["arrived"]
        assert (r2["last_action"], r2["last_rule"]) == ("wait", "wait-outside-zone")
        assert r2["stops"] == 0


def test_s1_situation_aware_gives_the_loaded_robot_the_aisle(records):
    """S1 situation aware: the unloaded r1 waits, the loaded r2 never does, and r2 arrives first."""
    for r in records[("s1_loaded_priority", "situation_aware")]:
        r1, r2 = r["robots"]["r1"], r["robots"]["r2"]
        assert r1["action_s"].get("wait", 0) > 5.0
        assert "wait" not in r2["action_s"]
        assert r2["arrival_s"] < r1["arrival_s"]


def test_s1_independent_passes_inside_the_aisle_without_safety_stops(records):
    """S1 independent: both robots use the aisle at once, clear of d_min, so no filter stop."""
    for r in records[("s1_loaded_priority", "independent")]:
        assert r["conflict"] == 1 and r["stops"] == 0
        assert r["both_inside_at_s"] is not None
        assert r["min_distance_m"] >= 0.5


def test_s2_independent_is_a_mutual_safety_block(records):
    """S2 independent: both robots are held by the safety filter, each by the other."""
    for r in records[("s2_intersection", "independent")]:
        assert r["admitted_at_s"] is not None  # both head into the zone without yielding
        for rid, other in (("r1", "r2"), ("r2", "r1")):
            rob = r["robots"][rid]
            assert not rob["arrived"] and rob["stops"] >= 1
            assert rob["stop_events"][0]["reason"].startswith(f"replaced by stop: {other} distance")


def test_s2_fixed_priority_and_situation_aware_behave_identically(records):
    """S2: no robot is loaded, the tie goes to robot 1, so both methods give the same trials."""
    fp = records[("s2_intersection", "fixed_priority")]
    sa = records[("s2_intersection", "situation_aware")]
    for a, b in zip(fp, sa, strict=True):
        assert a["time_s"] == b["time_s"]
        assert a["robots"]["r2"]["action_s"] == b["robots"]["r2"]["action_s"]
        assert a["robots"]["r2"]["action_s"]["wait"] > 0


@pytest.mark.parametrize("method", ["independent", "fixed_priority"])
def test_s3_baselines_are_stopped_in_front_of_the_obstacle(records, method):
    """S3 baselines keep the default path and the filter stops r2 at the obstacle."""
    for r in records[("s3_blocked_path", method)]:
        r2 = r["robots"]["r2"]
        assert r2["path"] == "default" and not r2["arrived"]
        assert "obstacle[0]" in r2["stop_events"][0]["reason"]


def test_s3_situation_aware_recovers_before_the_filter_acts(records):
    """S3 situation aware takes the recovery path at once and is never stopped."""
    for r in records[("s3_blocked_path", "situation_aware")]:
        r2 = r["robots"]["r2"]
        assert r2["path"] == "recovery" and r2["stops"] == 0
        assert r2["rule_ticks"]["recover-blocked-route"] == 1
