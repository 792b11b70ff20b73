"""Safety stops as the paper counts them (``stops``): one issue when a stop begins and one more
every ``stop_hold_s`` it lasts; the filter's events (``stop_events``) are kept beside it."""

from __future__ import annotations

import csv
import io
import math
from functools import cache
from pathlib import Path

import pytest
from strategies import make_site, observation

from cli.render import markdown_table, table_rows
from sa_rules.common import Action
from sa_rules.comprehension import Decision, Evaluation
from sa_rules.facts import Score
from sa_rules.motion import STOP, Command
from sa_rules.perception import perceive
from sa_rules.rules import load_rules
from sa_rules.safety import Verdict
from sim.metrics import Metrics
from sim.scenario import Scenario, load_scenario
from sim.studies.campaign import aggregate
from sim.studies.paper import TABLE_I
from sim.studies.results import csv_text
from sim.trial import run_trial

ROOT = Path(__file__).resolve().parent.parent
SITE = make_site()
DT = 0.1
ACCEPTED = Verdict(False, Command(0.25, 0.0))
INTERVENED = Verdict(True, STOP, "robot", "r2", 0.4, 0.5)
STOPPING_CELLS = [cell for cell, row in TABLE_I.items() if row[3] > 0]


@cache
def scenario(name: str, stop_hold_s: float | None = None) -> Scenario:
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    if stop_hold_s is None:
        return sc
    return Scenario(sc.spec.model_copy(update={"stop_hold_s": stop_hold_s}), sc.source, sc.sha256)


@cache
def ruleset(name: str):
    return load_rules(ROOT / "rules" / f"{name}.yaml")


def _feed(metrics: Metrics, flags: list[bool]) -> None:
    """One tick per flag: r1 intervened or accepted, r2 always accepted."""
    ev = Evaluation(Score(0.0, 0.0, 0.0, 0.0, 0.0), False, Decision(Action.PROCEED, None), None, {})
    for k, stopped in enumerate(flags):
        state = perceive(
            k * DT,
            [
                observation("r1", (0.2, 0.2, 0.0), goal=(0.2, 0.4)),
                observation("r2", (3.8, 3.8, 0.0), goal=(3.8, 3.6), index=2),
            ],
            SITE,
        )
        verdicts = {"r1": INTERVENED if stopped else ACCEPTED, "r2": ACCEPTED}
        metrics.update(state, {"r1": ev, "r2": ev}, verdicts)


def test_a_robot_held_three_seconds_with_a_half_second_hold_gets_six_stops():
    """Held 30 ticks of 0.1 s = 3.0 s, re-issued every 0.5 s: issues at 0, 0.5, ..., 2.5 s = 6."""
    m = Metrics(["r1", "r2"], DT, stop_hold_s=0.5)
    _feed(m, [True] * 30)
    assert (len(m.robots["r1"].stop_events), m.robots["r1"].stopped_ticks) == (1, 30)
    assert m.stops("r1") == 6
    assert m.stops("r2") == 0


def test_a_stop_lasting_past_a_re_issue_is_issued_again():
    """3.1 s held with a 0.5 s hold: a seventh issue at 3.0 s; 0.1 s held: one issue."""
    m = Metrics(["r1", "r2"], DT, stop_hold_s=0.5)
    _feed(m, [True] * 31 + [False] + [True])
    assert len(m.robots["r1"].stop_events) == 2
    assert m.stops("r1") == 7 + 1


def test_the_paper_default_counts_a_held_minute():
    """With the fitted 0.585 s, a robot held 58.5 s gets exactly 100 stops, 58.6 s gets 101."""
    hold = scenario("s2_intersection").spec.stop_hold_s
    assert hold == 0.585
    for ticks, issued in ((585, 100), (586, 101)):
        m = Metrics(["r1", "r2"], DT, stop_hold_s=hold)
        _feed(m, [True] * ticks)
        assert m.stops("r1") == issued


def test_an_infinite_hold_counts_the_filter_events():
    """Without re-issue (stop_hold_s = ∞, the Metrics default) each event is one stop."""
    m = Metrics(["r1", "r2"], DT)
    _feed(m, [True, True, False, True, True, True, False])
    assert m.stops("r1") == len(m.robots["r1"].stop_events) == 2


def test_fast_forwarded_ticks_count_as_computed_ones():
    """update(..., ticks=n) issues as many stops as n single updates."""
    a, b = Metrics(["r1", "r2"], DT, stop_hold_s=0.3), Metrics(["r1", "r2"], DT, stop_hold_s=0.3)
    _feed(a, [True] * 20)
    _feed(b, [True])
    state = perceive(
        0.1,
        [
            observation("r1", (0.2, 0.2, 0.0), goal=(0.2, 0.4)),
            observation("r2", (3.8, 3.8, 0.0), goal=(3.8, 3.6), index=2),
        ],
        SITE,
    )
    ev = Evaluation(Score(0.0, 0.0, 0.0, 0.0, 0.0), False, Decision(Action.PROCEED, None), None, {})
    b.update(state, {"r1": ev, "r2": ev}, {"r1": INTERVENED, "r2": ACCEPTED}, ticks=19)
    assert a.stops("r1") == b.stops("r1") == 7


@pytest.mark.parametrize("cell", STOPPING_CELLS)
def test_trial_issues_follow_the_stop_events(cell):
    """In a trial, every stop event held d seconds issues ceil(d / stop_hold_s) stops."""
    sc = scenario(cell[0])
    rec = run_trial(sc, ruleset(cell[1]), 0, 0)
    hold = sc.spec.stop_hold_s
    for r in rec["robots"].values():
        durations = [(e["until_s"] or rec["time_s"]) - e["t_s"] for e in r["stop_events"]]
        assert r["stops"] == sum(math.ceil(round(d / hold, 9)) for d in durations)
    assert rec["stops"] == sum(r["stops"] for r in rec["robots"].values())


@pytest.mark.parametrize("cell", STOPPING_CELLS)
def test_the_hold_changes_the_count_and_nothing_else(cell):
    """stop_hold_s is a way of counting: another value leaves every other field as it was."""
    a = run_trial(scenario(cell[0]), ruleset(cell[1]), 0, 0)
    b = run_trial(scenario(cell[0], 1.0), ruleset(cell[1]), 0, 0)
    assert b["stops"] < a["stops"]
    for rec in (a, b):
        rec.pop("stops")
        for r in rec["robots"].values():
            r.pop("stops")
    assert a == b


@pytest.mark.parametrize("cell", list(TABLE_I))
def test_stops_are_within_ten_percent_of_the_paper(cell):
    """With the fitted stop_hold_s every cell's count is the paper's mean ± 10 % (0 where 0)."""
    paper = TABLE_I[cell][3]
    recs = [run_trial(scenario(cell[0]), ruleset(cell[1]), seed, 0) for seed in (0, 1)]
    for r in recs:
        if paper == 0:
            assert r["stops"] == 0
        else:
            assert abs(r["stops"] - paper) / paper <= 0.10


def test_table_i_shows_the_paper_count_and_markdown_the_events_beside_it():
    """Stops = stops (the paper's count); markdown adds Stop events; --paper adds the difference per cell."""
    recs = [run_trial(scenario("s3_blocked_path"), ruleset("independent"), 0, 0)]
    cells, overall = aggregate(recs)
    head, rows = table_rows(cells, paper=True)
    values = dict(zip(head, (v for v, _ in rows[0]), strict=True))
    assert "Stop events" not in head
    assert values["Stops"] == f"{recs[0]['stops']:.2f} ± 0.00"
    assert values["Paper stops"] == "117.39 ± 0.84"
    ours = recs[0]["stops"]
    assert values["Δ stops"] == f"{100 * (ours - 117.39) / 117.39:+.1f}%"
    md = markdown_table(cells, overall, paper=True).splitlines()
    assert "| Stops | Stop events |" in md[0]
    assert f"| **{ours:.2f} ± 0.00** | 1.00 ± 0.00 |" in md[2]  # the only cell: the best


def test_a_paper_zero_shows_an_absolute_difference():
    """Where the paper has 0 stops, Δ stops is the absolute difference (no division by 0)."""
    recs = [run_trial(scenario("s3_blocked_path"), ruleset("situation_aware"), 0, 0)]
    head, rows = table_rows(aggregate(recs)[0], paper=True)
    assert rows[0][head.index("Δ stops")][0] == "+0.00"


def test_csv_rows_carry_both_counts():
    """The CSV carries the paper's stops beside the stop events and stopped_s."""
    rec = run_trial(scenario("s2_intersection"), ruleset("independent"), 0, 0)
    (values,) = csv.DictReader(io.StringIO(csv_text([rec])))
    assert values["stop_events"] == str(rec["stop_events"]) == "2"
    assert values["stops"] == str(rec["stops"])
    assert values["stopped_s"] == str(rec["stopped_s"])
