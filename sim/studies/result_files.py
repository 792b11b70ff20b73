"""Typed models of the result files that ``sa-rules trials --out`` and ``sa-rules stress --out``
write, and the JSON Schema ``sa-rules schema results`` prints from them.

The commands build their documents as plain dicts (:func:`sim.studies.results.document`,
:func:`sim.trial.run_trial`, :func:`sim.studies.stress.run_layout`, :class:`sim.studies.stress.StressTally`);
these models describe those dicts, key for key, and forbid any other key, so a file that
validates has exactly the fields documented here. The metric definitions are those of
:mod:`sim.metrics`.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, RootModel

from sa_rules.common import Action

DRAFT = "https://json-schema.org/draft/2020-12/schema"

Category = Literal["pass", "conflict", "stopped", "deadlock", "too_slow"]
"""A stress trial's outcome (:func:`sim.studies.stress.category`)."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


# ---------------------------------------------------------------- protocols and headers


class FileRef(_Strict):
    """An input file of the campaign: its name, file name and content digest."""

    name: str = Field(description="The scenario's, rule set's or family's name (its `name:`).")
    file: str = Field(description="The file's name, without its folder.")
    sha256: str = Field(
        pattern="^[0-9a-f]{64}$", description="SHA-256 of the file's bytes, in hex."
    )


class CampaignProtocol(_Strict):
    """What a `trials` campaign ran: the same protocol gives the same records."""

    scenarios: list[FileRef] = Field(description="The scenario files, in campaign order.")
    methods: list[FileRef] = Field(description="The rule set files, in campaign order.")
    trials_per_cell: int = Field(ge=1, description="Trials per (scenario, method) cell.")
    base_seeds: list[int] = Field(description="The base seeds the trials cycle through.")
    trial_seeding: str = Field(
        description="How trial k of a cell is seeded (a fixed sentence: base seed k % seeds, "
        "index k // seeds; numpy default_rng([seed, index]))."
    )


class StressProtocol(_Strict):
    """What a `stress` campaign ran: the same protocol gives the same results."""

    family: FileRef = Field(description="The scenario family file the layouts are drawn from.")
    methods: list[FileRef] = Field(description="The rule set files, in campaign order.")
    layouts: int = Field(ge=0, description="Layouts drawn (indices 0 … layouts-1).")
    seed: int = Field(description="The family seed the layouts are drawn with.")
    trials_per_layout: int = Field(
        ge=1,
        description="Trials of each rule set on each layout (trial k: start poses "
        "perturbed by default_rng([seed, k])).",
    )
    search: Literal["cross-entropy"] | None = Field(
        description="`cross-entropy` when the layouts were steered toward failures "
        "(`--search`), null for plain random sampling."
    )


class CampaignLogHeader(_Strict):
    """The first line of a `trials --out FILE.jsonl` log; every later line is a TrialRecord."""

    type: Literal["header"] = Field(description="Always `header`.")
    protocol: CampaignProtocol = Field(description="The campaign's protocol.")


class StressLogHeader(_Strict):
    """The first line of a `stress --out FILE.jsonl` log; every later line is a LayoutResult."""

    type: Literal["header"] = Field(description="Always `header`.")
    protocol: StressProtocol = Field(description="The stress campaign's protocol.")


# ---------------------------------------------------------------- trial records


class StopEvent(_Strict):
    """One safety stop event: an uninterrupted run of ticks in which the safety filter replaced
    the robot's non-zero requested command with zero."""

    t_s: float = Field(ge=0, description="When the filter began stopping the robot (s).")
    until_s: float | None = Field(
        description="When the robot was released (s); null: held to the end of the trial."
    )
    reason: str = Field(
        description="The filter's reason, e.g. `replaced by stop: r2 distance 0.31 m in 1.2 s` (the predicted distance to a robot, or clearance to an obstacle or the workspace wall, and when)."
    )


class DeadlockEpisode(_Strict):
    """One deadlock, from detection to its end (sa_rules.liveness)."""

    t_s: float = Field(ge=0, description="When it was detected (s).")
    kind: Literal["cycle", "no progress"] = Field(
        description="`cycle`: a cycle in the wait-for graph; `no progress`: no robot made "
        "progress for deadlock_s while not every robot had arrived."
    )
    members: list[str] = Field(description="The robots in it.")
    resolved_s: float | None = Field(
        description="When it ended (s); null: still going on when the trial ended."
    )
    resolved_by: list[str] = Field(
        description="What ended it: `robot: action (rule)` of each member that was no longer "
        "held, `robot: progress` for a stall ended by a robot's progress, or `graph changed`; "
        "empty while unresolved."
    )


Pose = tuple[float, float, float]


class RobotRecord(_Strict):
    """One robot's outcome in a trial."""

    arrived: bool = Field(description="Whether it reached its goal before the timeout.")
    arrival_s: float | None = Field(description="When it reached its goal (s); null if it did not.")
    path: Literal["default", "recovery"] = Field(
        description="The path it was on at the end: its default path, or the scenario's "
        "recovery path (taken on a `recover` decision)."
    )
    final_pose: Pose = Field(description="Pose at the end: [x (m), y (m), heading (rad)].")
    initial_pose: Pose = Field(
        description="Pose at the start, after the trial's perturbation: [x (m), y (m), "
        "heading (rad)]."
    )
    last_action: Action = Field(description="The last action its rules decided before it arrived.")
    last_rule: str | None = Field(
        description="The id of the rule behind that action; null: the default (no rule fired)."
    )
    stopped_s: float = Field(ge=0, description="Robot-time under safety-filter interventions (s).")
    stop_events: list[StopEvent] = Field(
        description="Every safety stop event of this robot, in order (see stop_events in the "
        "trial record)."
    )
    stops: int = Field(
        ge=0,
        description="This robot's safety stops as the paper counts them: each stop "
        "event lasting d seconds counts ceil(d / stop_hold_s), at least 1.",
    )
    action_s: dict[Action, float] = Field(
        description="Time its rules decided each action before it arrived (s), by action; "
        "actions never decided are absent."
    )
    rule_ticks: dict[str, int] = Field(
        description="Ticks each rule decided before it arrived, by rule id; `(default)`: no "
        "rule fired. Rules that never decided are absent."
    )


class TrialRecord(_Strict):
    """One trial: a line of a `trials --out FILE.jsonl` log and an entry of `trials` in the
    campaign .json (the scalar and batch engines write the same record)."""

    scenario: str = Field(description="The scenario's name.")
    method: str = Field(description="The rule set's name.")
    seed: int = Field(description="The trial's base seed.")
    trial: int = Field(ge=0, description="The trial's index under that seed.")
    success: bool = Field(description="Every robot reached its goal before the timeout.")
    time_s: float = Field(
        ge=0, description="The last robot's arrival time, or the timeout when the trial failed (s)."
    )
    min_distance_m: float = Field(
        ge=0,
        description="The smallest centre-to-centre distance between any two robots "
        "over the trial, initial poses included (m).",
    )
    stop_events: int = Field(
        ge=0,
        description="Safety stop events, all robots: the times the safety filter "
        "began replacing a robot's non-zero requested command with zero (one per "
        "uninterrupted run of interventions per robot). A coordinated yield or wait is "
        "never a safety stop.",
    )
    stopped_s: float = Field(
        ge=0, description="Total robot-time under safety-filter interventions (s)."
    )
    stops: int = Field(
        ge=0,
        description="Safety stops as the paper counts them (Table I's Stops), all "
        "robots: a stop is issued when the filter begins replacing a robot's command and "
        "re-issued every stop_hold_s (a scenario parameter) while it goes on; a stop event "
        "lasting d seconds counts ceil(d / stop_hold_s).",
    )
    conflict: Literal[0, 1] = Field(
        description="1 if at any tick more robots than the zone's capacity were inside the "
        "shared zone at once, or were admitted to it at once (inside or approaching it "
        "while proceeding or recovering); else 0."
    )
    conflict_at_s: float | None = Field(
        description="The first tick of either kind of conflict (s); null: none."
    )
    conflict_reason: str | None = Field(
        description="What the first conflict was, e.g. `both inside the zone: r1, r2`; null: none."
    )
    both_inside_at_s: float | None = Field(
        description="The first time more robots than the capacity were inside the zone (s)."
    )
    admitted_at_s: float | None = Field(
        description="The first time more robots than the capacity were admitted to the "
        "zone without a yield, wait or back-off (s)."
    )
    deadlock_at_s: float | None = Field(
        description="The first time a deadlock was detected (s): a cycle in the wait-for "
        "graph, or no robot's progress for deadlock_s; null: none."
    )
    deadlocks_detected: int = Field(ge=0, description="Deadlocks detected.")
    deadlocks_resolved: int = Field(
        ge=0, description="Deadlocks detected that ended before the trial did."
    )
    deadlocks: list[DeadlockEpisode] = Field(
        max_length=20,
        description="The first 20 deadlocks, in order of detection.",
    )
    ticks: int = Field(ge=0, description="Ticks the trial ran (dt_s each).")
    robots: dict[str, RobotRecord] = Field(description="Each robot's outcome, by robot id.")


# ---------------------------------------------------------------- campaign .json


class MeanStd(_Strict):
    """A metric over a cell's trials."""

    mean: float = Field(description="The mean over the cell's trials.")
    std: float = Field(ge=0, description="The population standard deviation.")


class DeadlockCounts(_Strict):
    """A cell's deadlocks, summed over its trials."""

    detected: int = Field(ge=0, description="Deadlocks detected.")
    resolved: int = Field(ge=0, description="Deadlocks that ended before their trial did.")


class Cell(_Strict):
    """One Table I cell: a scenario and a method over its trials."""

    scenario: str = Field(description="The scenario's name.")
    method: str = Field(description="The rule set's name.")
    trials: int = Field(ge=1, description="Trials in the cell.")
    success_rate: float = Field(ge=0, le=1, description="Share of successful trials.")
    time_s: MeanStd = Field(description="Trial time (s; a failed trial counts the timeout).")
    stop_events: MeanStd = Field(description="Safety stop events per trial.")
    stops: MeanStd = Field(description="Safety stops per trial as the paper counts them.")
    conflicts: MeanStd = Field(description="The 0/1 zone conflict per trial.")
    min_distance_m: MeanStd = Field(description="Minimum robot distance per trial (m).")
    deadlocks: DeadlockCounts = Field(description="Deadlocks over the cell's trials.")


class Overall(_Strict):
    """One method over every scenario of the campaign."""

    method: str = Field(description="The rule set's name.")
    trials: int = Field(ge=1, description="Its trials, all scenarios.")
    success_rate: float = Field(ge=0, le=1, description="Share of them that succeeded.")


class CampaignFile(_Strict):
    """A `trials --out FILE.json` document."""

    protocol: CampaignProtocol = Field(description="What the campaign ran.")
    cells: list[Cell] = Field(description="Table I: one cell per scenario and method.")
    overall: list[Overall] = Field(description="Success per method over every scenario.")
    trials: list[TrialRecord] = Field(description="Every trial's record, in campaign order.")


# ---------------------------------------------------------------- stress


class OracleVerdict(_Strict):
    """The oracle's verdict on a layout: the robots driven one at a time, in every order."""

    solvable: bool = Field(description="Some one-at-a-time order brings every robot home.")
    time_s: float | None = Field(
        description="The fastest such order's completion time (s); null: not shown solvable."
    )
    order: list[str] | None = Field(
        description="That order, by robot id; null: not shown solvable."
    )
    why: str | None = Field(
        description="When not shown solvable: what stopped the first robot that could not "
        "drive; else null."
    )


class LayoutTrial(_Strict):
    """One trial of one rule set on a layout."""

    method: str = Field(description="The rule set's name.")
    trial: int = Field(ge=0, description="The trial's index (start poses perturbed by it).")
    category: Category = Field(
        description="`pass` (every robot arrived, no conflict, no safety stop) or the first "
        "failure kind of: `conflict`, `stopped` (a safety stop), `deadlock` (a deadlock "
        "unresolved at the end), `too_slow` (still moving at the timeout)."
    )
    success: bool = Field(description="Every robot reached its goal before the timeout.")
    time_s: float = Field(
        ge=0, description="The last arrival, or the timeout when the trial failed (s)."
    )
    conflict: Literal[0, 1] = Field(description="1 if there was a zone conflict; else 0.")
    stops: int = Field(ge=0, description="Safety stops as the paper counts them, all robots.")
    deadlock_at_s: float | None = Field(
        description="The first time a deadlock was detected (s); null: none."
    )
    deadlocks: tuple[int, int] = Field(
        description="[deadlocks detected, deadlocks resolved before the trial ended]."
    )
    min_distance_m: float = Field(
        ge=0, description="The smallest centre-to-centre distance between two robots (m)."
    )
    efficiency: float | None = Field(
        description="A passing trial's time over the oracle's best one-at-a-time time; null "
        "when the trial failed or the layout is not shown solvable."
    )


class LayoutResult(_Strict):
    """One layout of a stress campaign: a line of a `stress --out FILE.jsonl` log and an entry
    of `results` in the stress .json."""

    family: str = Field(description="The family's name.")
    seed: int = Field(description="The family seed the layout was drawn with.")
    index: int = Field(ge=0, description="The layout's index under that seed.")
    scenario: str = Field(description="The sampled scenario's name.")
    robots: int = Field(ge=1, description="Robots in the layout.")
    oracle: OracleVerdict = Field(description="The oracle's verdict on the layout.")
    rejected: dict[str, int] = Field(
        description="Draws refused before this layout was accepted, by reason."
    )
    results: list[LayoutTrial] = Field(
        description="Every rule set's trials on it, rule set by rule set."
    )
    draws: dict[str, float] | None = Field(
        description="With --search: each named random draw's value in [0, 1); else null."
    )
    text: str | None = Field(
        description="The layout as a scenario YAML file when it is solvable and some trial "
        "failed (to replay or shrink it); else null."
    )


class StressMethod(_Strict):
    """One rule set over the solvable layouts of a stress campaign."""

    method: str = Field(description="The rule set's name.")
    solvable_layouts: int = Field(ge=0, description="Layouts the oracle solved (those counted).")
    trials: int = Field(ge=0, description="Its trials on them.")
    pass_rate: float = Field(ge=0, le=1, description="Share of trials that passed.")
    success_rate: float = Field(ge=0, le=1, description="Share in which every robot arrived.")
    conflict_rate: float = Field(ge=0, le=1, description="Share with a zone conflict.")
    deadlock_rate: float = Field(
        ge=0, le=1, description="Share that ended in an unresolved deadlock."
    )
    deadlocked_rate: float = Field(
        ge=0, le=1, description="Share in which a deadlock was detected."
    )
    resolved_rate: float = Field(
        ge=0,
        le=1,
        description="Share in which every deadlock detected was resolved (of deadlocked_rate).",
    )
    stop_rate: float = Field(ge=0, le=1, description="Share with at least one safety stop.")
    min_distance_p1_m: float | None = Field(
        description="The 1st percentile of the trials' minimum robot distance (m); null: no trials."
    )
    median_efficiency: float | None = Field(
        description="The median efficiency of the passing trials; null: none passed."
    )
    failures: dict[Category, int] = Field(
        description="Failing trials by kind; kinds with none are absent."
    )
    failing_layouts: int = Field(ge=0, description="Layouts on which some trial failed.")


class StressFile(_Strict):
    """A `stress --out FILE.json` document: the summary `stress --format json` prints, and
    every layout's result."""

    protocol: StressProtocol = Field(description="What the stress campaign ran.")
    layouts: int = Field(ge=0, description="Layouts drawn.")
    solvable: int = Field(ge=0, description="Layouts the oracle solved.")
    not_shown_solvable: int = Field(
        ge=0, description="Layouts the oracle did not solve (counted for no rule set)."
    )
    robots: dict[str, int] = Field(description="Layouts by number of robots.")
    rejected_draws: int = Field(ge=0, description="Invalid draws refused, all layouts.")
    rejected_reasons: dict[str, int] = Field(
        description="The 5 commonest reasons draws were refused, with their counts."
    )
    not_solvable_reasons: dict[str, int] = Field(
        description="The 5 commonest reasons layouts were not shown solvable (numbers as #)."
    )
    distinct_failures: int = Field(
        ge=0,
        description="Distinct failing layouts, per rule set and failure kind (layouts "
        "told apart by their geometry to the centimetre).",
    )
    methods: list[StressMethod] = Field(description="One row per rule set.")
    results: list[LayoutResult] = Field(description="Every layout's result, in index order.")


# ---------------------------------------------------------------- the schema


class ResultFile(
    RootModel[
        CampaignFile | StressFile | CampaignLogHeader | StressLogHeader | TrialRecord | LayoutResult
    ]
):
    """A result file of `sa-rules trials --out` or `sa-rules stress --out` (.json), or one
    line of their .jsonl logs. A .json file is one document: `$defs/CampaignFile` (trials) or
    `$defs/StressFile` (stress). A .jsonl log is one JSON value per line: a header line
    (`$defs/CampaignLogHeader` or `$defs/StressLogHeader`), then one `$defs/TrialRecord`
    (trials) or `$defs/LayoutResult` (stress) per line. This schema accepts any of the six, so
    validate a .json file whole and a .jsonl file line by line against it; to require one kind,
    validate against `{"$ref": "#/$defs/KIND", "$defs": <this schema's $defs>}`. Every object
    with named fields refuses a key it does not list; only maps keyed by robot, rule, action,
    reason or robot count take any key."""


def results_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) that ``sa-rules schema results`` prints."""
    return {"$schema": DRAFT, **ResultFile.model_json_schema()}
