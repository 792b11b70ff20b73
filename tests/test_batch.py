"""The batch engine (sim.batch) gives the scalar engine's records, and says what it cannot run.

On a machine without the compiled loop, tests/conftest.py compiles it in the background while
the other tests run, and runs this module's tests last; the machine's cache keeps it. The whole paper campaign is compared in benchmarks/bench_batch.py.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sa_rules.common import Action, ArmState
from sa_rules.facts import FIELDS, default_facts
from sa_rules.rules import load_rules, parse_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.scenario import load_scenario, parse_scenario, scenario_from_mapping
from sim.studies.families import load_family
from sim.trial import run_trial

numba = pytest.importorskip("numba")
pytestmark = pytest.mark.batch

from test_liveness import WALLED  # noqa: E402

import sim.batch  # noqa: E402 - after the skip
from sim.batch.kernels import kernel  # noqa: E402
from sim.batch.layout import fact_slots  # noqa: E402


def run_cell(*args):
    """sim.batch.engine.run_cell, imported when a test first runs the loop (not when the
    module is collected: the suite compiles the loop in the background meanwhile)."""
    from sim.batch.engine import run_cell as run

    return run(*args)


TRIALS = range(10)
EXAMPLES = Path(__file__).parents[1] / "scenarios" / "examples"


@pytest.mark.parametrize("method", PAPER_METHODS)
@pytest.mark.parametrize("scenario", PAPER_SCENARIOS)
def test_paper_cells_give_the_scalar_records(scenario: str, method: str) -> None:
    s, r = load_scenario(resolve("scenarios", scenario)), load_rules(resolve("rules", method))
    assert sim.batch.supports(s, r) is None
    assert sim.batch.run_trials(s, r, 0, TRIALS) == [run_trial(s, r, 0, t) for t in TRIALS]


_WIDE = """
name: wide_reader
priority:
  weights: {alpha: 3.0, beta: 1.0, gamma: 0.7, delta: 0.5}
  tie_margin: 0.1
rules:
  - id: recover
    description: blocked
    when: self.route.blocked and self.route.has_recovery and not self.route.on_recovery and self.route.waypoints_left >= 1
    action: recover
  - id: near-yield
    description: close and further to go
    when: other.distance_m < 0.9 and self.route.remaining_m > other.route.remaining_m + 0.3 and not other.at_goal
    action: yield
  - id: queue-wait
    description: queue
    when: self.queue_position > 0 or (zone.occupants >= zone.capacity and not self.zone.inside and self.zone.distance_m < 0.6 and others.any_inside)
    action: wait
    hold_until: self.held_s > 3.0 or not others.any_inside
  - id: score-wait
    description: scores
    when: self.v_mps > 0.2 and others.nearest_m < 1.3 and self.score < other.score and abs(self.heading_rad - other.heading_rad) > 1.0 and self.zone.approaching
    action: wait
    hold_until: other.blocking == 0 and (not other.zone.on_route or other.zone.admitted)
  - id: projected
    description: projection
    when: projection.conflicts > 0 and projection.min_distance_m < 0.45 and (self.rank > other.rank or projection.standing_conflict) and self.omega_radps < 0.9
    action: yield
  - id: stuck
    description: deadlock
    when: self.in_deadlock and deadlock.members >= 2 and self.blocked_by > 0 and self.index == 2
    action: yield
  - id: go
    description: otherwise
    when: not self.at_goal and self.arm != 'sensing' and self.task.phase == 'none' and self.task.tasks_done == 0 and other.task.time_in_phase_s < 1 and self.task.station != 'pick'
    action: proceed
default_action: yield
"""


@pytest.mark.parametrize("scenario", PAPER_SCENARIOS)
def test_a_rule_set_reading_many_facts_gives_the_scalar_records(scenario: str) -> None:
    """Decisions that turn on distances, scores, headings, speeds, the queue, held times and
    the wait-for graph: the facts' values, not only the paper rule sets' few, must agree."""
    s, r = load_scenario(resolve("scenarios", scenario)), parse_rules(_WIDE, "wide.yaml")
    trials = range(5)
    assert sim.batch.run_trials(s, r, 0, trials) == [run_trial(s, r, 0, t) for t in trials]


def _s3_planned():
    """S3 without its drawn recovery path: r2 plans a detour around the pallet."""
    text = resolve("scenarios", "s3_blocked_path").read_text()
    lines = [ln for ln in text.splitlines() if "recovery_path" not in ln]
    return parse_scenario("\n".join(lines), "s3_planned.yaml")


@pytest.mark.parametrize("method", PAPER_METHODS)
def test_planned_detours_run_on_the_loop(method: str) -> None:
    """A robot without a drawn recovery path plans a detour (in Python, by replay from the
    trial's start): the loop runs every trial itself, and the records are the scalar engine's."""
    planned, r = _s3_planned(), load_rules(resolve("rules", method))
    records, handed_back = run_cell(planned, r, 0, TRIALS)
    assert handed_back == []
    assert records == [run_trial(planned, r, 0, t) for t in TRIALS]
    if method == "situation_aware":
        assert all(rec["robots"]["r2"]["path"] == "recovery" for rec in records)


def test_no_plan_and_too_many_plans() -> None:
    """A goal walled in: no plan can exist, the robot never recovers, the records agree. A
    trial that needs more plans than a trial keeps is handed back to the scalar engine."""
    from sim.batch import layout

    walled = parse_scenario(WALLED, "walled.yaml")
    r = load_rules(resolve("rules", "situation_aware"))
    records, handed_back = run_cell(walled, r, 0, range(2))
    assert handed_back == [] and not records[0]["success"]
    assert records == [run_trial(walled, r, 0, t) for t in range(2)]
    planned = _s3_planned()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(layout, "MAX_PLANS", 0)
        records, handed_back = run_cell(planned, r, 0, range(2))
    assert handed_back == [(0, "detour planning"), (1, "detour planning")]
    assert records == [run_trial(planned, r, 0, t) for t in range(2)]


def test_backing_off_robots_run_on_the_loop() -> None:
    """In this multi-robot layout robots back off (the way away from those they hold up, the
    turns to either side of it, waiting at the hold point after): the loop runs every trial
    itself, and the records are the scalar engine's."""
    s = load_scenario(EXAMPLES / "multi_0_106.yaml")
    r = load_rules(resolve("rules", "situation_aware"))
    records, handed_back = run_cell(s, r, 0, TRIALS)
    assert handed_back == []
    assert records == [run_trial(s, r, 0, t) for t in TRIALS]


@pytest.mark.parametrize("method", PAPER_METHODS)
@pytest.mark.parametrize("example", ["s2_three_robots", "s2_four_robots"])
def test_more_robots_give_the_scalar_records(example: str, method: str) -> None:
    """Three and four robots: ranks by wins, the queue's order, whom ``other`` means, and
    wait-for cycles found by Tarjan's algorithm."""
    s, r = load_scenario(EXAMPLES / f"{example}.yaml"), load_rules(resolve("rules", method))
    trials = range(3)
    assert sim.batch.run_trials(s, r, 0, trials) == [run_trial(s, r, 0, t) for t in trials]


def _many_robots():
    """A scenario of 64 robots: more than the batch engine's bit masks tell apart."""
    robots = [
        {"id": f"r{i}", "start": {"x_m": 1.0 + i, "y_m": 1.0}, "goal": [1.0 + i, 3.0],
         "waypoints": [[1.0 + i, 3.0]]}
        for i in range(64)
    ]  # fmt: skip
    return scenario_from_mapping(
        {
            "name": "many", "title": "many", "timeout_s": 10, "d_min_m": 0.5, "horizon_s": 1.5,
            "workspace": {"x_m": [0, 70], "y_m": [0, 4]},
            "zone": {"center": [30, 2], "length_m": 1, "width_m": 1}, "robots": robots,
        },
        "many.yaml",
    )  # fmt: skip


def test_supports_refuses_more_robots_than_its_masks_hold_in_one_line() -> None:
    s = _many_robots()
    reason = sim.batch.supports(s, load_rules(resolve("rules", "independent")))
    assert reason is not None and "\n" not in reason and "63 robots" in reason
    with pytest.raises(ValueError, match="63 robots"):
        sim.batch.run_trials(s, load_rules(resolve("rules", "independent")), 0, [0])


def test_a_cell_the_batch_engine_cannot_run_falls_back_and_says_why_once(capsys) -> None:
    """cell_engine: the scalar engine for a cell the loop refuses, the reason on stderr once."""
    from sim.studies.campaign import _FELL_BACK, cell_engine

    s = _many_robots()
    r = load_rules(resolve("rules", "independent"))
    _FELL_BACK.clear()
    assert [cell_engine("batch", s, r) for _ in range(3)] == ["scalar"] * 3
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("many × independent: the batch engine tells")
    assert err[0].endswith("it runs on the scalar engine, whose records are the same")
    paper = load_scenario(resolve("scenarios", "s1"))
    assert cell_engine("batch", paper, r) == "batch" and capsys.readouterr().err == ""


def test_supports_without_numba_says_how_to_get_it(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "numba" else real(name, *a)
    )
    s, r = (
        load_scenario(resolve("scenarios", "s2_intersection")),
        load_rules(resolve("rules", "independent")),
    )
    assert sim.batch.supports(s, r) == "the batch engine needs numba: pip install 'sa-rules[fast]'"


_SYNTHETIC = """
name: synthetic
rules:
  - id: arithmetic
    description: numbers, division (by 0 too), calls and unary minus
    when: self.score / other.distance_m > 2 * abs(-self.urgency) + min(self.rank, other.rank, 3)
    action: yield
  - id: enums
    description: an enumeration compared, and listed
    when: self.arm in ['sensing', 'waiting'] or (other.action == 'back_off' and not self.loaded)
    action: wait
    hold_until: self.held_s >= 1.5 or max(self.queue_position, 0) != 0
  - id: counts
    description: integers and booleans
    when: others.count - zone.occupants <= 0 and projection.robot_conflict != false
    action: back_off
  - id: rest
    description: the rest
    when: not self.at_goal
    action: proceed
default_action: yield
"""


def _random_facts(rng: np.random.Generator) -> dict:
    facts = default_facts()
    for path, (t, _) in FIELDS.items():
        if t is bool:
            facts[path] = bool(rng.integers(2))
        elif t is int:
            facts[path] = int(rng.integers(0, 4))
        elif t is float:
            facts[path] = float(rng.choice([0.0, rng.uniform(-3, 3)]))
        else:
            facts[path] = list(t)[rng.integers(len(t))]
    return facts


def _slots(facts: dict, paths: list[str]) -> np.ndarray:
    def value(v: object) -> float:
        if isinstance(v, (Action, ArmState)):
            return float(list(type(v)).index(v))
        return float(v)  # type: ignore[arg-type]

    return np.array([value(facts[p]) for p in paths])


@pytest.mark.parametrize("source", [*PAPER_METHODS, "synthetic"])
def test_a_rule_sets_kernel_decides_as_its_scalar_form(source: str) -> None:
    """On random facts and latches, the compiled kernel picks the rule first_match picks."""
    rules = (
        parse_rules(_SYNTHETIC) if source == "synthetic" else load_rules(resolve("rules", source))
    )
    decide = kernel(rules)
    paths, _ = fact_slots(rules)
    rng = np.random.default_rng(7)
    for _ in range(2000):
        facts = _random_facts(rng)
        k = int(rng.integers(-1, len(rules.rules)))
        latched = rules.ids[k] if k >= 0 else None
        expected = rules.first_match(facts, latched).rule
        got = decide(_slots(facts, paths), k)
        assert (rules.ids[got] if got >= 0 else None) == expected, facts


def test_importing_the_package_does_not_import_numba() -> None:
    code = "import sim, sim.batch, sys; assert 'numba' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("family", ["aisle", "blocked", "corridor", "crossing", "multi"])
def test_sampled_layouts_give_the_scalar_records(family: str) -> None:
    """Layouts of every shipped family (as `sa-rules stress` samples them), every paper rule
    set: records identical, whether the loop finished the trial or handed it back."""
    f = load_family(Path(__file__).parents[1] / "scenarios" / "families" / f"{family}.yaml")
    for index in range(3):
        s = f.sample(0, index).scenario
        for method in PAPER_METHODS:
            r = load_rules(resolve("rules", method))
            assert sim.batch.run_trials(s, r, 0, [0]) == [run_trial(s, r, 0, 0)]


_SITE_WIDE = """
name: site_reader
rules:
  - id: exit-blocked
    description: its chain has no room
    when: self.zone.approaching and not self.zone.exit_clear and self.held_s < 6.0
    action: wait
  - id: queue
    description: queue
    when: self.queue_position > 1 or (self.zone.approaching and not self.zone.admitted and other.zone.admitted)
    action: wait
    hold_until: self.zone.admitted
  - id: busy
    description: the robot's own zone, from its point of view
    when: self.zone.approaching and others.any_inside and zone.occupants >= zone.capacity and others.approaching >= 0
    action: yield
    hold_until: not zone.occupied
  - id: other-in-my-zone
    description: other.zone.* are of self's zone
    when: other.zone.inside and other.zone.distance_m < 0.1 and not other.zone.exit_clear and self.zone.on_route and self.zone.distance_m < 1.2 and not self.zone.inside
    action: wait
  - id: stuck
    description: deadlock
    when: self.in_deadlock and self.rank == deadlock.lowest_rank and other.zone.on_route
    action: back_off
    hold_until: self.blocking == 0
  - id: go
    description: otherwise
    when: not self.at_goal
    action: proceed
"""

_SITE_NO_QUEUE = """
name: site_no_queue
rules:
  - id: exit-blocked
    description: exit_clear without the queue read (two robots, no liveness state yet)
    when: self.zone.approaching and not self.zone.exit_clear and self.held_s < 3.0
    action: wait
  - id: head-on
    description: other's view of self's zone
    when: self.zone.approaching and (other.zone.inside or other.zone.approaching) and self.index == 2
    action: wait
    hold_until: not other.zone.inside and not other.zone.approaching
  - id: go
    description: otherwise
    when: not self.at_goal
    action: proceed
"""


def _sites():
    """Sites of several zones: two warehouse layouts (6 and 12 crossings), two doors layouts
    of three rooms (two doorways), one of two rooms (one zone, given as zones:), and the
    corridor of two touching zones."""
    families = Path(__file__).parents[1] / "scenarios" / "families"
    warehouse, doors = (load_family(families / f"{f}.yaml") for f in ("warehouse", "doors"))
    cells = [(warehouse.sample(0, i).scenario, [0]) for i in (0, 1)]
    cells += [(doors.sample(0, i).scenario, [0]) for i in (0, 3, 2)]
    return [*cells, (load_scenario(EXAMPLES / "corridor_two_zones.yaml"), [0, 1])]


@pytest.mark.parametrize("method", [*PAPER_METHODS, "site_reader"])
def test_sites_of_several_zones_give_the_scalar_records(method: str) -> None:
    """Each robot's zone and chain, the chained claims granted atomically, other.zone.* of the
    deciding robot's zone, exit_clear, per-zone waiting points, projection's per-zone clash and
    the per-zone conflict metrics: the shipped rule sets and one that reads the site's facts."""
    r = (
        parse_rules(_SITE_WIDE, "site.yaml")
        if method == "site_reader"
        else load_rules(resolve("rules", method))
    )
    sites = _sites()
    assert sum(s.site.multi_zone for s, _ in sites) == 5
    for s, trials in sites:
        assert sim.batch.supports(s, r) is None
        assert sim.batch.run_trials(s, r, 0, trials) == [run_trial(s, r, 0, t) for t in trials]


def test_exit_clear_without_the_queue_gives_the_scalar_records() -> None:
    """Two robots and a rule set reading no queue: self.zone.exit_clear is every robot's until
    the liveness state appears (facts.context's early return), then the site queue's."""
    r = parse_rules(_SITE_NO_QUEUE, "no_queue.yaml")
    assert not r.reads_queue
    s = load_scenario(EXAMPLES / "corridor_two_zones.yaml")
    trials = range(3)
    assert sim.batch.run_trials(s, r, 0, trials) == [run_trial(s, r, 0, t) for t in trials]


# --- the engine option of trials and stress ----------------------------------------------------


def _cli(*args: str):
    from click.testing import CliRunner

    from cli.main import main

    return CliRunner().invoke(main, list(args))


def test_trials_on_the_batch_engine_write_the_scalar_json(tmp_path: Path) -> None:
    """`trials --engine batch` and `--engine scalar` write the same file, byte for byte."""
    out = {}
    for engine in ("batch", "scalar"):
        out[engine] = tmp_path / f"{engine}.json"
        res = _cli("trials", "--trials", "3", "--workers", "1", "--engine", engine, "--out", str(out[engine]))  # fmt: skip
        assert res.exit_code == 0, res.output
    assert out["batch"].read_bytes() == out["scalar"].read_bytes()


def test_stress_on_the_batch_engine_gives_the_scalar_results() -> None:
    """The same stress table and layouts, each engine (a multi layout's back-off included)."""
    args = ("stress", "situation_aware", "independent", "--family", "multi", "--n", "6", "--workers", "1", "--format", "json")  # fmt: skip
    batch, scalar = _cli(*args, "--engine", "batch"), _cli(*args, "--engine", "scalar")
    assert batch.exit_code == scalar.exit_code == 0, batch.output
    assert batch.stdout == scalar.stdout


def test_engine_batch_without_numba_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    """Asked for by name, the batch engine without numba is refused before anything runs;
    `auto` runs the scalar engine instead."""
    monkeypatch.setattr(sim.batch, "installed", lambda: False)
    res = _cli("trials", "--trials", "1", "--workers", "1", "--engine", "batch")
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [f"error: --engine: {sim.batch.NEEDS_NUMBA}"]
    from sim.studies.campaign import resolve_engine

    assert resolve_engine("auto") == "scalar"


def _plain(x) -> bool:
    """Only the built-in types sim.trial._record uses (numpy scalars compare equal but round
    and format differently downstream)."""
    if isinstance(x, dict):
        return all(type(k) is str and _plain(v) for k, v in x.items())
    if isinstance(x, list):
        return all(_plain(v) for v in x)
    return x is None or type(x) in (bool, int, float, str)


def test_records_hold_only_built_in_types() -> None:
    """Every value of a batch record is of a built-in type, as in the scalar record."""
    s = load_scenario(EXAMPLES / "s2_three_robots.yaml")
    records, _ = run_cell(s, load_rules(resolve("rules", "situation_aware")), 0, range(3))
    assert all(_plain(r) for r in records)


def test_tuning_scores_the_same_on_either_engine_and_shares_kernels() -> None:
    """A tuning's candidates (rule texts differing in their weights) score the same on both
    engines, and share one compiled kernel: their conditions are the same."""
    import yaml

    from sim.studies import tune as t

    doc = yaml.safe_load(resolve("rules", "situation_aware").read_text())
    params = t.parse_params(["priority.weights.alpha=0:20"], doc)
    texts = [t.dump_rules(t.with_values(doc, {"priority.weights.alpha": a}, params)) for a in (1.0, 15.0)]  # fmt: skip
    family = str(resolve("families", "aisle"))
    layouts = t.solvable_layouts([t.Layout(family, 0, i) for i in range(4)], map)
    assert t.score(texts, layouts, 1, map, "batch") == t.score(texts, layouts, 1, map, "scalar")
    a, b = (parse_rules(text, "candidate.yaml") for text in texts)
    assert a.sha256 != b.sha256 and kernel(a) is kernel(b)
