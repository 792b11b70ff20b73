"""``sa-rules``: run one trial, or a campaign that prints the paper's Table I."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import click

from cli import generality, ros, verify
from cli.options import (
    distinct,
    engine_option,
    one_trial,
    open_rules,
    open_scenario,
    output_path,
    pool_options,
)
from cli.shift import shift
from sa_rules.errors import SaRulesError


class _Group(click.Group):
    """Every user error becomes one line on stderr and exit code 2; never a traceback."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except SaRulesError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(2)
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            sys.exit(130)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="sa-rules")
def main() -> None:
    """Situation-aware locomotion for dual mobile cobots, as YAML rule sets.

    SCENARIO and METHOD are shipped names (s1_loaded_priority or just s1; independent,
    fixed_priority, situation_aware) or paths to YAML files.

    \b
    sa-rules run s1 --rules situation_aware     one trial, with its outcome per robot
    sa-rules trials                             the paper's 900-trial campaign and Table I
    sa-rules plot s1 -r situation_aware --out t.png   a trial as a picture (--gif: animated)
    """


@main.command()
@one_trial
@click.option("--json", "as_json", is_flag=True, help="Print the trial record as JSON.")
@click.option(
    "--bag",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also write the trial as a ROS 2 bag: .mcap or .db3 (sqlite3). Needs the ros extra.",
)
@click.option(
    "--cmd-type",
    type=click.Choice(["stamped", "twist"]),
    default="stamped",
    show_default=True,
    help="cmd_vel as geometry_msgs/TwistStamped or plain Twist (bag and live view).",
)
@click.option(
    "--live",
    is_flag=True,
    help="Play the trial to Foxglove over its WebSocket protocol. Needs the foxglove and ros extras.",
)
@click.option("--host", default="127.0.0.1", show_default=True, help="Live view: address to bind.")
@click.option(
    "--port",
    default=8765,
    show_default=True,
    type=click.IntRange(0, 65535),
    help="Live view: port (0: any free one).",
)
@click.option(
    "--speed",
    default=1.0,
    show_default=True,
    type=click.FloatRange(min=0.0, min_open=True),
    help="Live view: multiple of wall speed.",
)
def run(scenario, rules, seed, trial, as_json, bag, cmd_type, live, host, port, speed) -> None:
    """Run one trial of SCENARIO under the rule set METHOD."""
    from sim.trial import run_trial

    output_path(bag, (".mcap", ".db3"), "--bag")
    sc, rs = open_scenario(scenario), open_rules(rules)
    if bag is not None:
        from interop.bag import write_trial_bag

        rec = write_trial_bag(sc, rs, bag, seed, trial, cmd_type)
        click.echo(f"wrote {bag} ({rec['ticks']} ticks)", err=True)
    if live:
        from interop.live import play

        rec = play(sc, rs, seed, trial, host=host, port=port, speed=speed, cmd_type=cmd_type,
                   announce=lambda text: click.echo(text, err=True))  # fmt: skip
    elif bag is None:
        rec = run_trial(sc, rs, seed, trial)
    if as_json:
        click.echo(json.dumps(rec, indent=1))
        return
    from rich.console import Console

    from cli.render import print_trial

    print_trial(Console(), rec)


@main.command()
@click.option(
    "--scenario",
    "-s",
    "scenarios",
    multiple=True,
    metavar="S",
    help="Scenario (repeatable). Default: S1, S2, S3.",
)
@click.option(
    "--method",
    "-m",
    "methods",
    multiple=True,
    metavar="M",
    help="Rule set (repeatable). Default: the paper's three.",
)
@click.option(
    "--trials",
    default=100,
    show_default=True,
    type=click.IntRange(min=1),
    help="Trials per scenario and method.",
)
@click.option(
    "--seeds",
    default=5,
    show_default=True,
    type=click.IntRange(min=1),
    help="Number of base seeds (0, 1, ...); trials are spread over them.",
)
@pool_options
@engine_option
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write results: .json (cells, overall, trials), .csv (per-trial rows), or .jsonl (a "
    "trial log: each finished trial appended and flushed at once, resumable).",
)
@click.option(
    "--resume",
    is_flag=True,
    help="Continue the campaign logged in --out FILE.jsonl: run only its missing trials.",
)
@click.option(
    "--paper/--no-paper",
    default=False,
    show_default=True,
    help="Show the paper's Table I values beside ours.",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["rich", "markdown"]),
    default="rich",
    show_default=True,
    help="Table format.",
)
@click.option(
    "--coverage",
    "show_coverage",
    is_flag=True,
    help="Also report which rules decided, how often, in how many trials.",
)
@click.option(
    "--plot",
    "plot_path",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Also draw the comparison chart (success, time, stops, conflicts) as a .png.",
)
def trials(
    scenarios,
    methods,
    trials,
    seeds,
    workers,
    dask,
    engine,
    out,
    resume,
    paper,
    fmt,
    show_coverage,
    plot_path,
) -> None:
    """Run a campaign (default: the paper's 3 scenarios × 3 methods × 100 trials over 5 seeds)
    and print Table I: mean ± std per scenario and method, best values bold, and the overall
    success per method."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from cli.render import markdown_table, print_table
    from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS
    from sim.studies.campaign import aggregate, plan, run_jobs
    from sim.studies.results import TrialLog, write_results

    output_path(out, (".json", ".csv", ".jsonl"), "--out")
    if resume and (out is None or out.suffix != ".jsonl"):
        raise SaRulesError("needs --out FILE.jsonl (the trial log to continue)", field="--resume")
    output_path(plot_path, (".png",), "--plot")
    scs = distinct([open_scenario(s) for s in scenarios or PAPER_SCENARIOS], "scenario")
    rss = distinct([open_rules(m) for m in methods or PAPER_METHODS], "rule set")
    base_seeds = list(range(min(seeds, trials)))
    jobs = plan(scs, rss, trials, base_seeds, engine)
    workers = workers or os.cpu_count() or 1
    protocol = {
        "scenarios": [
            {"name": s.name, "file": Path(s.source).name, "sha256": s.sha256} for s in scs
        ],
        "methods": [{"name": r.name, "file": Path(r.source).name, "sha256": r.sha256} for r in rss],
        "trials_per_cell": trials,
        "base_seeds": base_seeds,
        "trial_seeding": "trial k of a cell: base seed k % seeds, index k // seeds; numpy default_rng([seed, index])",
    }
    name = {x.source: x.name for x in [*scs, *rss]}
    keys = [(name[j.scenario], name[j.rules], j.seed, j.trial) for j in jobs]
    log = TrialLog(out, protocol, resume) if out is not None and out.suffix == ".jsonl" else None
    pending = [j for j, k in zip(jobs, keys, strict=True) if log is None or k not in log.done]
    console = Console(stderr=True)
    with Progress(
        TextColumn("[bold]trials"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as bar:
        task = bar.add_task("trials", total=len(jobs), completed=len(jobs) - len(pending))

        def finished(rec: dict) -> None:
            if log is not None:
                log.append(rec)
            bar.advance(task)

        try:
            new = run_jobs(pending, workers, on_result=finished, dask=dask)
        except KeyboardInterrupt:
            saved = (
                f"; {len(log.done)} of {len(jobs)} trials are saved in {out}, run the same command with --resume to finish"
                if log
                else ""
            )
            click.echo(f"interrupted{saved}", err=True)
            sys.exit(130)
        finally:
            if log is not None:
                log.close()
    records = [log.done[k] for k in keys] if log is not None else new
    if log is not None:
        click.echo(
            f"{len(pending)} trials run, {len(jobs) - len(pending)} resumed from {out}", err=True
        )
    cells, overall = aggregate(records)
    out_console = Console()
    if not out_console.is_terminal:  # logs and pipes: do not wrap tables at 80 columns
        out_console = Console(width=160)
    if fmt == "markdown":
        click.echo(markdown_table(cells, overall, paper))
    else:
        print_table(out_console, cells, overall, paper)
    if show_coverage:
        from cli.render import print_coverage
        from sim.studies.campaign import rule_coverage

        print_coverage(out_console, rule_coverage(records, rss))
    if out is not None and log is None:
        write_results(out, protocol, records)
        click.echo(f"wrote {len(records)} trials to {out}", err=True)
    if plot_path is not None:
        from cli.pictures import save_png, summary_figure

        save_png(summary_figure(cells, overall), plot_path)
        click.echo(f"wrote {plot_path}", err=True)


@main.command()
@one_trial(rules_required=False)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the picture (.png): the map beside distance, speeds and decisions over time.",
)
@click.option(
    "--gif",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the trial as an animated .gif.",
)
@click.option(
    "--scenario-only",
    is_flag=True,
    help="Draw the layout alone (zone, obstacles, routes); no trial is run.",
)
def plot(scenario, rules, seed, trial, out, gif, scenario_only) -> None:
    """Draw one trial of SCENARIO under METHOD: where each robot went, what it decided where,
    where the safety filter stopped it, and how close the robots came."""
    output_path(out, (".png",), "--out")
    output_path(gif, (".gif",), "--gif")
    if scenario_only:
        if gif is not None or rules is not None:
            bad = "--gif" if gif is not None else "--rules"
            raise SaRulesError("draws no trial, so it takes neither --rules nor --gif", field=bad)
        if out is None:
            raise SaRulesError("give --out FILE.png for the layout", field="--scenario-only")
    elif rules is None:
        raise SaRulesError("give the rule set to run (or --scenario-only)", field="--rules")
    elif out is None and gif is None:
        raise SaRulesError("give --out FILE.png, --gif FILE.gif, or both", field="plot")
    sc = open_scenario(scenario)
    rs = None if scenario_only else open_rules(rules)
    from cli import pictures

    if rs is None:
        pictures.save_png(pictures.layout_figure(sc), out)
        click.echo(f"wrote {out}", err=True)
        return
    rec = pictures.record_trial(sc, rs, seed, trial)
    if out is not None:
        pictures.save_png(pictures.trial_figure(sc, rec), out)
        click.echo(f"wrote {out}", err=True)
    if gif is not None:
        pictures.write_gif(sc, rec, gif)
        click.echo(f"wrote {gif}", err=True)


@main.command()
@click.argument("kind", type=click.Choice(["rules", "scenario", "family", "results"]))
def schema(kind: str) -> None:
    """Print the JSON Schema of a rule set, scenario or scenario family file (editors use it
    to check YAML), or of the result files that trials and stress write with --out (results:
    a .json file, or any line of a .jsonl log)."""
    if kind == "results":
        from sim.studies.result_files import results_schema

        click.echo(json.dumps(results_schema(), indent=2))
        return
    from pydantic import BaseModel

    from sa_rules.rules import RuleSetFile
    from sim.scenario import ScenarioFile
    from sim.studies.families import FamilyFile

    models: dict[str, type[BaseModel]] = {
        "rules": RuleSetFile,
        "scenario": ScenarioFile,
        "family": FamilyFile,
    }
    model = models[kind]
    click.echo(json.dumps(model.model_json_schema(), indent=2))


def _window(text: str | None, option: str, cast: type) -> tuple | None:
    """``'120:180'``, ``':50'`` or ``'10:'`` → (lo, hi); either end may be open."""
    if text is None:
        return None
    lo, sep, hi = text.partition(":")
    try:
        if not sep:
            raise ValueError
        window = (cast(lo) if lo else None, cast(hi) if hi else None)
        if any(w is not None and not math.isfinite(w) for w in window):
            raise ValueError
    except ValueError:
        raise SaRulesError(
            f"expected START:END, e.g. 120:180 or 12.5: (got '{text}')", field=option
        ) from None
    if window[0] is not None and window[1] is not None and window[0] > window[1]:
        raise SaRulesError(f"START must not be after END (got '{text}')", field=option)
    return window


MAX_SHIFT_WINDOW_S = 600.0
"""The longest window of a shift ``explain`` traces (ten minutes of 8 robots: ~50,000 entries)."""


def _shift_ticks(window: dict[str, tuple | None], dt: float) -> tuple[int, int]:
    """The ticks of a shift's window, from ``--ticks`` or ``--time`` (default: the first
    minute); its end is required (the shift runs to it)."""
    ticks, time = window["ticks"], window["time"]
    if ticks is None and time is not None:
        lo, hi = time
        ticks = (
            None if lo is None else math.ceil(lo / dt - 1e-9),
            None if hi is None else math.floor(hi / dt + 1e-9),
        )
    lo, hi = ticks if ticks is not None else (0, round(60.0 / dt) - 1)
    field = "--time" if time is not None else "--ticks"
    if hi is None:
        raise SaRulesError("a shift's window needs an end (e.g. 1200:1260)", field=field)
    lo = lo or 0
    if (hi - lo + 1) * dt > MAX_SHIFT_WINDOW_S + 1e-9:
        raise SaRulesError(
            f"a shift's window is at most {MAX_SHIFT_WINDOW_S:g} s (every tick of every robot "
            f"is kept to show it; got {(hi - lo + 1) * dt:g} s)",
            field=field,
        )
    return lo, hi


@main.command()
@one_trial
@click.option("--robot", help="Only this robot.")
@click.option(
    "--ticks",
    "ticks",
    metavar="A:B",
    help="Only ticks A..B (inclusive; either end may be left open).",
)
@click.option("--time", "time_window", metavar="A:B", help="Only times A..B seconds.")
@click.option(
    "--changes/--all",
    default=None,
    help="Only ticks where a robot's decision or filter verdict changed (default for the terminal view), or every tick (default for jsonl).",
)
@click.option("--rule", "rule_id", metavar="ID", help="Only ticks where this rule fired.")
@click.option(
    "--format", "fmt", type=click.Choice(["rich", "jsonl"]), default="rich", show_default=True
)
@click.option(
    "--compare",
    "other",
    metavar="OTHER_RULES",
    help="Run the same trial under a second rule set and show where the decisions first diverge.",
)
@click.option(
    "--robots",
    "fleet",
    type=click.IntRange(min=2),
    help="SCENARIO is a shift site (lab, warehouse, or a path): explain a shift of this many "
    "robots, in the window of --time or --ticks (default: its first minute; at most 600 s). "
    "The ticks before the window run untraced.",
)
@click.option(
    "--faults",
    "faults_file",
    type=click.Path(path_type=Path),
    help="With --robots: the shift's faults, a file with one faults: section (default: the site's).",
)
def explain(
    scenario, rules, seed, trial, robot, ticks, time_window, changes, rule_id, fmt, other,
    fleet, faults_file,
) -> None:  # fmt: skip
    """Show every decision of one trial, tick by tick: the situation each robot's rules read,
    its priority score term by term, every rule (for those that did not fire, the clause that
    failed and the values that made it fail), the decision, and the safety filter's verdict.
    With --robots, of a window of a shift instead (each robot's task, and whether it stood
    broken down, too)."""
    from rich.console import Console

    from cli import explain_view as view
    from sa_rules.errors import did_you_mean
    from sim.explain import first_divergence, select, trace_shift, trace_trial

    if fleet is None and faults_file is not None:
        raise SaRulesError("applies to a shift: give --robots N too", field="--faults")
    if fleet is not None:
        from cli.shift import _faults
        from sim.catalog import resolve
        from sim.scenario import load_site

        if trial or other is not None:
            field = "--trial" if trial else "--compare"
            raise SaRulesError("a shift has no trials to compare or pick from", field=field)
        sc = load_site(resolve("sites", scenario), fleet)
    else:
        from sim.catalog import shipped

        if scenario in shipped("sites") and scenario not in shipped("scenarios"):
            raise SaRulesError(
                f"'{scenario}' is a shift site: explain a window of its shift with --robots N",
                field="SCENARIO",
            )
        sc = open_scenario(scenario)
    rs = open_rules(rules)
    ids = [r.id for r in sc.spec.robots]
    if robot is not None and robot not in ids:
        raise SaRulesError(
            f"no robot '{robot}' in {sc.name}{did_you_mean(robot, ids)}; robots: {', '.join(ids)}",
            field="--robot",
        )
    if rule_id is not None and rule_id not in rs.ids:
        raise SaRulesError(
            f"no rule '{rule_id}' in {rs.name}{did_you_mean(rule_id, rs.ids)}", field="--rule"
        )
    window = {
        "ticks": _window(ticks, "--ticks", int),
        "time": _window(time_window, "--time", float),
    }
    narrowed = ticks is not None or time_window is not None or rule_id is not None
    if other is not None and (narrowed or changes is not None):
        raise SaRulesError(
            "shows the first divergence; it takes no --ticks, --time, --rule, --changes or --all",
            field="--compare",
        )
    console = Console()
    if other is not None:
        ro = open_rules(other)
        ha, ea, ra = trace_trial(sc, rs, seed, trial)
        hb, eb, rb = trace_trial(sc, ro, seed, trial)
        tick = first_divergence(ea, eb, robot)
        at_a = [e for e in ea if e["tick"] == tick and (robot is None or e["robot"] == robot)]
        at_b = [e for e in eb if e["tick"] == tick and (robot is None or e["robot"] == robot)]
        if fmt == "jsonl":
            for obj in (
                ha,
                hb,
                {"type": "divergence", "tick": tick, "a": at_a, "b": at_b},
                {"type": "outcome", "rules": rs.name, **ra},
                {"type": "outcome", "rules": ro.name, **rb},
            ):
                click.echo(json.dumps(obj))
        else:
            view.compare(console, ha, hb, tick, at_a, at_b, ra, rb)
        return
    if fleet is not None:
        span = _shift_ticks(window, sc.spec.dt_s)
        h, entries, rec = trace_shift(sc, rs, seed, span, _faults(faults_file, sc, fleet))
        window = {}  # (the trace is the window)
    else:
        h, entries, rec = trace_trial(sc, rs, seed, trial)
    if changes is None:  # the terminal view shows changes only, unless a window or rule is asked
        changes = fmt == "rich" and not narrowed
    shown = select(entries, robot=robot, changes=changes, rule=rule_id, **window)
    if fmt == "jsonl":
        click.echo(json.dumps(h))
        for e in shown:
            click.echo(json.dumps(e))
        click.echo(json.dumps({"type": "outcome", **rec}))
    else:
        view.trace(console, h, shown, rec, len(entries))


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option(
    "--verify",
    "with_verify",
    is_flag=True,
    help="Also run `sa-rules verify` on the rule set files that load: its findings and the "
    "file's own properties, one line each (needs the verify extra).",
)
def check(files: tuple[Path, ...], with_verify: bool) -> None:
    """Check rule set and scenario FILES without running them.

    Prints one line per problem, FILE:LINE: rule-or-field: message. Exit code 0 when every
    file is clean, 1 when a problem was found, 2 when a file cannot be read at all.
    """
    from sa_rules.errors import UnreadableFile
    from sim.checks import check_file

    if with_verify:
        verify.require_z3()
    found, unreadable = 0, 0
    for f in files:
        try:
            problems = check_file(f)
        except UnreadableFile as exc:
            click.echo(str(exc), err=True)
            unreadable += 1
            continue
        for p in problems:
            click.echo(str(p))
        found += len(problems)
        if with_verify and not problems:
            found += _verify_lines(f)
    n = len(files)
    summary = f"{n} file{'s' * (n != 1)} checked: {found} problem{'s' * (found != 1)}"
    click.echo(summary + (f", {unreadable} unreadable" if unreadable else ""), err=True)
    sys.exit(2 if unreadable else 1 if found else 0)


def _verify_lines(path: Path) -> int:
    """``check --verify``: verify's findings and failed properties of a rule set file, one
    ``FILE:LINE: rule-or-property: message`` line each; how many."""
    from sa_rules.loading import kind_of, read_yaml
    from sa_rules.rules import load_rules
    from sa_rules.verify import verify as verify_rules

    if kind_of(read_yaml(path).data) != "rule set":
        return 0
    ruleset = load_rules(path)
    report = verify_rules(ruleset)
    lines = {r.id: r.line for r in ruleset.rules}
    plines = {p.id: p.line for p in ruleset.properties}
    n = 0
    for f in report.findings:
        where = f"{path}:{lines.get(f.rule or '') or 1}: {f.rule or 'rules'}"
        click.echo(f"{where}: verify {f.kind}{'' if f.certain else ' (may)'}: {f.message}")
        n += 1
    for p in report.failed:
        click.echo(f"{path}:{plines.get(p.id) or 1}: property '{p.id}': {p.message}")
        n += 1
    return n


@main.command("test")
@click.argument("paths", nargs=-1, type=click.Path(path_type=Path))
@click.option(
    "--coverage",
    "show_coverage",
    is_flag=True,
    help="Report, per rule, how many cases made it decide.",
)
@click.option(
    "--min-coverage",
    type=click.FloatRange(0, 100),
    metavar="P",
    help="Fail when fewer than P% of the rules decide at least one case.",
)
def test_cmd(paths: tuple[Path, ...], show_coverage: bool, min_coverage: float | None) -> None:
    """Run rule tests (YAML cases; default: the shipped rules/tests/).

    Prints one line per case, then 'N passed, M failed'; a failing case says what was
    expected, what was decided, and why the expected rule did not fire. Exit code 1 on a
    failure or when coverage is below --min-coverage.
    """
    from importlib.resources import files

    from sa_rules.ruletests import coverage, discover, run_file

    targets = discover(list(paths) or [Path(str(files("rules") / "tests"))])
    passed = failed = 0
    covered = total = 0
    reports = []
    for f in targets:
        ruleset, results = run_file(f)
        for r in results:
            where = f"{r.file}:{r.line}"
            if r.passed:
                passed += 1
                click.echo(f"PASS {where}: {r.name}")
            else:
                failed += 1
                click.echo(f"FAIL {where}: {r.name}: {r.message}")
        counts = coverage(ruleset, results)
        covered += sum(1 for n in counts.values() if n)
        total += len(counts)
        reports.append((ruleset, counts))
    if show_coverage or min_coverage is not None:
        for ruleset, counts in reports:
            hit = sum(1 for n in counts.values() if n)
            click.echo(
                f"coverage {ruleset.name}: {hit}/{len(counts)} rules ({100 * hit / len(counts):.0f}%)"
            )
            for rid, n in counts.items():
                click.echo(
                    f"  {rid:32s} {n:3d} case{'s' * (n != 1)}" + ("" if n else "  <- never decides")
                )
    click.echo(f"{passed} passed, {failed} failed")
    pct = 100 * covered / total if total else 100.0
    if min_coverage is not None and pct < min_coverage:
        click.echo(f"rule coverage {pct:.1f}% is below --min-coverage {min_coverage:g}%", err=True)
        sys.exit(1)
    sys.exit(1 if failed else 0)


for command in (
    generality.generate,
    generality.stress,
    generality.tune,
    generality.fuzz,
    ros.replay,
    ros.bridge,
    verify.verify,
    shift,
):
    main.add_command(command)
