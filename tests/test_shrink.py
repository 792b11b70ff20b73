"""Shrinking a failing layout (sim.studies.shrink): which simpler candidates it tries, which it keeps,
and where it stops. Real shrinks of small S3 variants under fixed priority (r2 stopped at the
pallet), and a stand-in for the trial where only the search itself is under test."""

from __future__ import annotations

import copy

import pytest
import yaml

from sa_rules.rules import load_rules
from sim.catalog import resolve
from sim.studies import shrink as shrinking
from sim.studies.shrink import failure_of, shrink

FIXED = load_rules(resolve("rules", "fixed_priority"))
S3 = yaml.safe_load(resolve("scenarios", "s3").read_text())
STILL = {"position_m": 0.0, "heading_rad": 0.0}
SHAKEN = {"position_m": 0.02, "heading_rad": 0.05}
ASIDE = {"center": [3.5, 2.0], "length_m": 0.2, "width_m": 0.2}  # on nobody's way
R3 = {"id": "r3", "start": {"x_m": 0.4, "y_m": 2.2, "heading_deg": 0}, "goal": [0.9, 2.2], "waypoints": [[0.9, 2.2]]}  # fmt: skip


def s3(**changes) -> dict:
    return {**copy.deepcopy(S3), **changes}


def bare_s3(**changes) -> dict:
    """S3 without its drawn paths and waiting points (fixed priority still stops r2)."""
    data = s3(**changes)
    data["robots"] = [
        {k: v for k, v in r.items() if k not in ("recovery_path", "waiting_point")}
        for r in data["robots"]
    ]
    return data


def test_shrinking_s3_removes_what_plays_no_part_and_the_perturbation():
    """An obstacle aside, waiting points, a drawn path, the perturbation go; the pallet stays."""
    data = s3(obstacles=[*S3["obstacles"], ASIDE], perturbation=SHAKEN)
    assert failure_of(data, FIXED, 3, 1) == "stopped"
    out = shrink(data, FIXED, 3, 1, "stopped")
    assert out.steps == [
        "removed obstacles[1]",
        "removed r1's waiting_point",
        "removed r2's recovery_path",
        "removed r2's waiting_point",
        "dropped the perturbation",
    ]
    assert (out.seed, out.trial, out.category) == (0, 0, "stopped")
    assert out.data["obstacles"] == S3["obstacles"]
    assert out.data["perturbation"] == STILL
    assert out.data["robots"] == bare_s3()["robots"]
    assert out.tried == len(out.steps) + 6  # each step kept at its first try; then none
    assert failure_of(out.data, FIXED, out.seed, out.trial) == "stopped"


def test_shrinking_removes_a_robot_and_keeps_the_others_as_they_were():
    """A third robot that drives its own short way: one robot goes, the other two unchanged."""
    data = bare_s3(robots=[*bare_s3()["robots"], R3], perturbation=STILL)
    out = shrink(data, FIXED, 0, 0, "stopped")
    assert out.steps[0].startswith("removed robot ")
    gone = out.steps[0].removeprefix("removed robot ")
    assert out.data["robots"] == [r for r in data["robots"] if r["id"] != gone]


@pytest.mark.parametrize(
    ("perturbation", "seed", "trial", "dropped"),
    [
        (SHAKEN, 0, 0, True),  # a perturbation, whatever the trial
        (STILL, 3, 1, True),  # no perturbation, but not trial (0, 0): that goes too
        (STILL, 0, 0, False),  # nothing to drop
    ],
)
def test_the_perturbation_is_dropped_only_when_there_is_one_or_a_trial_other_than_0_0(
    perturbation, seed, trial, dropped
):
    """The perturbation is dropped if the layout perturbs or the trial is not (0, 0); else not."""
    out = shrink(bare_s3(perturbation=perturbation), FIXED, seed, trial, "stopped")
    assert out.steps == (["dropped the perturbation"] if dropped else [])
    assert (out.seed, out.trial) == (0, 0) and out.data["perturbation"] == STILL


def _tiny(n_robots: int) -> dict:
    """A layout only the stand-in trial reads: digits to round and things to remove."""
    robots = [
        {"id": f"r{i}", "start": {"x_m": 0.4123, "y_m": 1.0 * i}, "waiting_point": [0.6, 1.0]}
        for i in range(n_robots)
    ]
    zone = {"center": [2.03456, 2.0], "length_m": 1.0}
    return {"zone": zone, "obstacles": [ASIDE, ASIDE], "robots": robots, "perturbation": SHAKEN}


def _always_failing(monkeypatch) -> list[dict]:
    tried: list[dict] = []
    monkeypatch.setattr(shrinking, "failure_of", lambda d, *a: tried.append(d) or "deadlock")
    return tried


def test_a_shrink_stops_at_its_candidate_budget(monkeypatch):
    """Every candidate still fails: the shrink keeps one per try and stops after the budget."""
    tried = _always_failing(monkeypatch)
    monkeypatch.setattr(shrinking, "MAX_CANDIDATES", 3)
    out = shrink(_tiny(4), FIXED, 0, 0, "deadlock")
    assert out.tried == 3 and len(tried) == 3
    assert out.steps == ["removed robot r0", "removed robot r1", "removed obstacles[0]"]


def test_a_shrink_never_tries_fewer_than_two_robots_and_says_how_it_rounded(monkeypatch):
    """No robot is removed below two; rounding says "2 decimals", then "1 decimal"; then it ends."""
    tried = _always_failing(monkeypatch)
    out = shrink(_tiny(3), FIXED, 0, 0, "deadlock")
    assert min(len(d["robots"]) for d in tried) == 2
    assert out.steps == [
        "removed robot r0",
        "removed obstacles[0]",
        "removed obstacles[0]",
        "removed r1's waiting_point",
        "removed r2's waiting_point",
        "dropped the perturbation",
        "rounded zone to 2 decimals",
        "rounded robots[0] to 2 decimals",
        "rounded robots[1] to 2 decimals",
        "rounded zone to 1 decimal",
        "rounded robots[0] to 1 decimal",
        "rounded robots[1] to 1 decimal",
    ]
    assert out.data["zone"]["center"] == [2.0, 2.0] and out.tried == len(tried) == 12
    assert [r["start"]["x_m"] for r in out.data["robots"]] == [0.4, 0.4]
