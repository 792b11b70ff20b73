"""``sa-rules generate``, ``stress`` and ``tune``: how far a rule set generalises."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import click

from cli.options import distinct, engine_option, open_rules, output_path, pool_options
from sa_rules.errors import SaRulesError


def _family(name: str):
    from sim.catalog import resolve
    from sim.studies.families import load_family

    return load_family(resolve("families", name))


@click.command()
@click.argument("family")
@click.option(
    "--n", "n", default=10, show_default=True, type=click.IntRange(min=1), help="Layouts to sample."
)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Base seed.")
@click.option(
    "--start",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Index of the first layout.",
)
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Directory for the scenario files (created if missing).",
)
def generate(family: str, n: int, seed: int, start: int, out_dir: Path) -> None:
    """Sample N layouts of FAMILY (a shipped family such as crossing, or a family file) as
    ordinary scenario files FAMILY_SEED_INDEX.yaml: they pass `check` and run with every
    command. The same family, seed and index give the same file, byte for byte."""
    from sim.studies.results import write_atomic

    fam = _family(family)
    out_dir.mkdir(parents=True, exist_ok=True)
    rejected = 0
    for index in range(start, start + n):
        sample = fam.sample(seed, index)
        rejected += sum(sample.rejected.values())
        write_atomic(out_dir / f"{sample.scenario.name}.yaml", sample.text)
    click.echo(
        f"wrote {n} layout{'s' * (n != 1)} of {fam.name} to {out_dir} "
        f"({rejected} invalid draw{'s' * (rejected != 1)} rejected)",
        err=True,
    )


@click.command()
@click.argument("methods", nargs=-1, required=True, metavar="RULES...")
@click.option(
    "--family",
    "-f",
    "family",
    required=True,
    help="Family: shipped name (crossing, aisle, blocked, corridor, multi, warehouse, doors) or a family file.",
)
@click.option(
    "--n",
    "n",
    default=100,
    show_default=True,
    type=click.IntRange(min=1),
    help="Layouts to sample.",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Base seed of the layouts.",
)
@click.option(
    "--trials",
    default=1,
    show_default=True,
    type=click.IntRange(min=1),
    help="Perturbed trials per layout and rule set.",
)
@pool_options
@engine_option
@click.option(
    "--search",
    is_flag=True,
    help="Spend the budget adaptively (cross-entropy over the family's draws) to find failures faster.",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write results: .json (summary and every layout) or .jsonl (a resumable log, one layout a line).",
)
@click.option("--resume", is_flag=True, help="Continue the campaign logged in --out FILE.jsonl.")
@click.option(
    "--failures",
    "failures_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write every failing layout as a scenario file, and shrunk versions beside them.",
)
@click.option(
    "--shrink",
    "shrink_limit",
    default=3,
    show_default=True,
    type=click.IntRange(min=0),
    help="Failures shrunk per rule set and kind of failure (with --failures).",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["rich", "markdown", "json"]),
    default="rich",
    show_default=True,
)
def stress(methods, family, n, seed, trials, workers, dask, engine, search, out, resume, failures_dir, shrink_limit, fmt) -> None:  # fmt: skip
    """Run each rule set RULES on N sampled layouts of a family, judged against the oracle.

    The oracle drives the robots one at a time in every order; a layout no order solves is
    "not shown solvable" and counts for no rule set. A trial passes when every robot arrives
    with no zone conflict and no safety stop; a failing one is a conflict, stopped (by the
    safety filter), deadlock (a wait-for cycle, or no progress for deadlock_s, still
    unresolved at the end) or too slow. "Deadlocks resolved" is the share of trials in which
    every deadlock detected was resolved, of the share in which one was detected. Efficiency
    is a passing trial's time over the oracle's best one-at-a-time time.
    """
    from sim.studies.stress import StressTally

    output_path(out, (".json", ".jsonl"), "--out")
    if resume and (out is None or out.suffix != ".jsonl"):
        raise SaRulesError("needs --out FILE.jsonl (the log to continue)", field="--resume")
    fam = _family(family)
    rss = distinct([open_rules(m) for m in methods], "rule set")
    from sim.studies.campaign import resolve_engine

    engine = resolve_engine(engine, rss)
    protocol = {
        "family": {"name": fam.name, "file": Path(fam.source).name, "sha256": fam.sha256},
        "methods": [{"name": r.name, "file": Path(r.source).name, "sha256": r.sha256} for r in rss],
        "layouts": n,
        "seed": seed,
        "trials_per_layout": trials,
        "search": "cross-entropy" if search else None,
    }
    log = None
    if out is not None and out.suffix == ".jsonl":
        from sim.studies.results import TrialLog
        from sim.studies.stress import layout_key

        log = TrialLog(out, protocol, resume, key=layout_key)
    tally = StressTally()
    failing: list[dict] = []
    results: list[dict] = []
    console = _progress_console()
    try:
        for result in _results(
            fam, rss, n, seed, trials, search, workers, dask, engine, log, console
        ):
            tally.add(result)
            if failures_dir is not None and result["text"] is not None:
                failing.append(result)
            if out is not None and log is None:
                results.append(result)
    except KeyboardInterrupt:
        saved = f"; {len(log.done)} of {n} layouts are saved in {out}, run the same command with --resume to finish" if log else ""  # fmt: skip
        click.echo(f"interrupted{saved}", err=True)
        sys.exit(130)
    finally:
        if log is not None:
            log.close()
    summary = {"protocol": protocol, **tally.summary()}
    _print_stress(summary, fmt)
    if out is not None and log is None:
        from sim.studies.results import write_atomic

        write_atomic(out, json.dumps({**summary, "results": results}, indent=1) + "\n")
        click.echo(f"wrote {len(results)} layouts to {out}", err=True)
    if failures_dir is not None:
        from cli.failures import write_failures

        written = write_failures(
            failing, rss, failures_dir, shrink_limit, workers or os.cpu_count() or 1
        )
        click.echo(
            f"wrote {written} failing layouts to {failures_dir} (index: failures.jsonl)", err=True
        )


def _progress_console():
    from rich.console import Console

    return Console(stderr=True)


def _results(fam, rss, n, seed, trials, search, workers, dask, engine, log, console):
    """Every layout's result in index order (see sim.studies.stress.stream), with a progress bar."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from sim.studies.stress import stream

    bar = Progress(
        TextColumn("[bold]layouts"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        console=console, transient=True, disable=not console.is_terminal,
    )  # fmt: skip
    with bar:
        job = bar.add_task("layouts", total=n)
        for result in stream(
            fam, tuple(r.source for r in rss), n, seed, trials,
            search=search, workers=workers or os.cpu_count() or 1, dask=dask,
            done=log.done if log is not None else None,
            on_fresh=log.append if log is not None else None, engine=engine,
        ):  # fmt: skip
            bar.advance(job)
            yield result


def _print_stress(summary: dict, fmt: str) -> None:
    if fmt == "json":
        click.echo(json.dumps(summary, indent=1))
        return
    head = ["Rule set", "Solvable", "Trials", "Pass", "Success", "Conflict", "Deadlock", "Deadlocks resolved", "Safety stop", "Min dist p1 (m)", "Median efficiency", "Failures"]  # fmt: skip
    rows = []
    for m in summary["methods"]:
        rows.append(
            [
                m["method"],
                f"{m['solvable_layouts']}/{summary['layouts']}",
                str(m["trials"]),
                _pct(m["pass_rate"]),
                _pct(m["success_rate"]),
                _pct(m["conflict_rate"]),
                _pct(m["deadlock_rate"]),
                f"{_pct(m['resolved_rate'])} of {_pct(m['deadlocked_rate'])}",
                _pct(m["stop_rate"]),
                "–" if m["min_distance_p1_m"] is None else f"{m['min_distance_p1_m']:.2f}",
                "–" if m["median_efficiency"] is None else f"{m['median_efficiency']:.2f}",
                ", ".join(f"{k} {v}" for k, v in m["failures"].items()) or "none",
            ]
        )
    p = summary["protocol"]
    title = (
        f"{p['family']['name']}: {summary['layouts']} layouts (seed {p['seed']}) × "
        f"{p['trials_per_layout']} trial{'s' * (p['trials_per_layout'] > 1)}"
        + (", cross-entropy search" if p["search"] else "")
    )
    notes = [
        f"not shown solvable: {summary['not_shown_solvable']} of {summary['layouts']} layouts"
        + (
            f" ({_top(summary['not_solvable_reasons'])})" if summary["not_solvable_reasons"] else ""
        ),
        f"robots per layout: {', '.join(f'{k}: {v}' for k, v in summary['robots'].items())}; "
        f"invalid draws rejected: {summary['rejected_draws']}"
        + (f" ({_top(summary['rejected_reasons'])})" if summary["rejected_reasons"] else ""),
        f"distinct failing layouts (per rule set and kind): {summary['distinct_failures']}",
    ]
    if fmt == "markdown":
        click.echo(f"**{title}**\n")
        click.echo("| " + " | ".join(head) + " |")
        click.echo("|" + "---|" * len(head))
        for r in rows:
            click.echo("| " + " | ".join(r) + " |")
        click.echo("\n" + "\n".join(f"- {x}" for x in notes))
        return
    from rich.console import Console
    from rich.table import Table

    console = Console()
    if not console.is_terminal:
        console = Console(width=200)
    t = Table(title=title)
    for h in head:
        t.add_column(h, justify="left" if h in ("Rule set", "Failures") else "right")
    for r in rows:
        t.add_row(*r)
    console.print(t)
    for x in notes:
        console.print(x, highlight=False)


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def _top(reasons: dict) -> str:
    reason, count = next(iter(reasons.items()))
    return f"commonest: {reason} ×{count}"


@click.command()
@click.argument("method", metavar="RULES")
@click.option(
    "--family", "-f", "family", help="Train on layouts of this family (shipped name or file)."
)
@click.option(
    "--scenario",
    "-s",
    "scenarios",
    multiple=True,
    metavar="S",
    help="Train on these scenarios instead (repeatable; e.g. the paper's s1 s2 s3).",
)
@click.option(
    "--param",
    "-p",
    "params",
    multiple=True,
    required=True,
    metavar="PATH=LOW:HIGH",
    help="A number of the rule file to tune, e.g. priority.weights.alpha=0:20 (repeatable).",
)
@click.option(
    "--budget",
    default=100,
    show_default=True,
    type=click.IntRange(min=1),
    help="Candidates to try.",
)
@click.option(
    "--n",
    "n",
    default=30,
    show_default=True,
    type=click.IntRange(min=1),
    help="Training layouts of the family.",
)
@click.option(
    "--validate",
    "n_validate",
    default=100,
    show_default=True,
    type=click.IntRange(min=0),
    help="Held-out layouts of the family (base seed SEED+1: disjoint draws).",
)
@click.option(
    "--trials",
    default=1,
    show_default=True,
    type=click.IntRange(min=1),
    help="Perturbed trials per layout.",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Seeds the layouts and the sampler.",
)
@pool_options
@engine_option
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="The tuned rule file (.yaml). Default: NAME_tuned.yaml here.",
)
def tune(method, family, scenarios, params, budget, n, n_validate, trials, seed, workers, dask, engine, out) -> None:  # fmt: skip
    """Search the numbers of the rule set RULES (weights, margins) for the highest pass rate on
    solvable layouts, then efficiency, with Optuna (seeded, ask/tell in batches of 8, so the
    same command finds the same numbers). The best is validated on held-out layouts and on the
    paper's three scenarios, and written as a rule file whose header says how it was tuned."""
    import yaml

    from sim.parallel import Workers
    from sim.studies import tune as t

    if (family is None) == (not scenarios):
        raise SaRulesError("give either --family F or --scenario S (repeatable)", field="tune")
    rules = open_rules(method)
    out = output_path(out or Path(f"{rules.name}_tuned.yaml"), (".yaml",), "--out")
    doc = yaml.safe_load(Path(rules.source).read_text(encoding="utf-8"))
    ps = t.parse_params(params, doc)
    t.require_optuna()  # before any layout is run
    from sim.studies.campaign import resolve_engine

    engine = resolve_engine(engine, [rules])
    with Workers(workers or os.cpu_count() or 1, dask) as pool:  # one pool for every batch
        lines, tuned_doc = _tune(
            rules, doc, ps, family, scenarios, n, n_validate, trials, budget, seed, pool.imap,
            engine,
        )  # fmt: skip
    from sim.studies.results import write_atomic

    header = (
        f"# tuned by sa-rules tune from {Path(rules.source).name} (sha256 {rules.sha256[:12]}): "
        f"Optuna TPE, seed {seed}, {budget} candidates, objective: pass rate on solvable layouts, then efficiency\n"
        + "".join(f"# {line}\n" for line in lines)
    )
    write_atomic(out, t.dump_rules(tuned_doc, header))
    for line in lines:
        click.echo(line)
    click.echo(f"wrote {out}", err=True)


def _tune(rules, doc, ps, family, scenarios, n, n_validate, trials, budget, seed, run, engine):
    """Train, validate and check on the paper's scenarios: the report lines and the tuned file."""
    from sim.catalog import PAPER_SCENARIOS, resolve
    from sim.studies import tune as t

    if family is not None:
        fam = _family(family)
        train = [t.Layout(fam.source, seed, i) for i in range(n)]
        held = [t.Layout(fam.source, seed + 1, i) for i in range(n_validate)]
        where = f"{fam.name}: {n} layouts, seed {seed}"
    else:
        train = [t.Layout(None, 0, 0, str(resolve("scenarios", s))) for s in scenarios]
        held = []
        where = ", ".join(scenarios)
    train = t.solvable_layouts(train, run)
    if not train:
        raise SaRulesError("no training layout is solvable: nothing to tune on", field="--family")
    console = _progress_console()
    best, best_score, history = t.tune(
        doc, ps, train, trials, budget, seed, run, engine=engine,
        on_batch=lambda k, v: console.print(f"  {k}/{budget} candidates, best {v:.4f}", highlight=False) if console.is_terminal else None,
    )  # fmt: skip
    start = history[0]
    tuned_doc = t.with_values(doc, best, ps)
    tuned_doc["name"] = f"{rules.name}_tuned"
    lines = [
        f"training ({where}; {len(train)} solvable × {trials} trial{'s' * (trials > 1)}): pass {_pct(best_score['pass_rate'])} (the original's {_pct(start['pass_rate'])})",
    ]
    tuned_text = t.dump_rules(tuned_doc)
    if held:
        held = t.solvable_layouts(held, run)
        v_tuned, v_orig = t.score([tuned_text, t.dump_rules(doc)], held, trials, run, engine)
        lines.append(
            f"validation ({fam.name}: {n_validate} layouts, seed {seed + 1}, {len(held)} solvable): "
            f"pass {_pct(v_tuned['pass_rate'])} (the original's {_pct(v_orig['pass_rate'])})"
        )
    paper = t.solvable_layouts(
        [t.Layout(None, 0, 0, str(resolve("scenarios", s))) for s in PAPER_SCENARIOS], run
    )
    on_paper = t.score([tuned_text], paper, 1, run, engine)[0]
    lines.append(f"the paper's S1, S2, S3: pass {_pct(on_paper['pass_rate'])}")
    lines.append("best: " + ", ".join(f"{k} = {v:g}" for k, v in best.items()))
    return lines, tuned_doc


@click.command()
@click.option(
    "--trials",
    default=10_000,
    show_default=True,
    type=click.IntRange(min=1),
    help="Trials in all: random layouts × the five policies (three rule sets, an adversary, a back-off rule set).",
)
@click.option(
    "--seed",
    default=0,
    show_default=True,
    type=click.IntRange(min=0),
    help="Base seed of the layout seeds.",
)
@click.option(
    "--workers", default=2, show_default=True, type=click.IntRange(min=1), help="Worker processes."
)
@click.option(
    "--timeout",
    "timeout_s",
    default=20.0,
    show_default=True,
    type=click.FloatRange(min=0, min_open=True),
    help="timeout_s of every layout.",
)
@click.option(
    "--rerun-every",
    default=1,
    show_default=True,
    type=click.IntRange(min=0),
    help="Rerun every K-th trial and compare records (determinism; 0: none).",
)
@click.option(
    "--engine",
    type=click.Choice(["scalar", "batch"]),
    default="scalar",
    show_default=True,
    help="What runs the rule-set policies: the reference engine, or the batch engine's loop with its every tick traced and checked (needs the fast extra).",
)
@click.option(
    "--layout", type=click.IntRange(min=0), help="Replay this one layout seed verbosely, then exit."
)
@click.option(
    "--policy",
    type=click.Choice(
        ["independent", "fixed_priority", "situation_aware", "adversarial", "back_off_fuzz"]
    ),
    help="With --layout: only this policy.",
)
@click.option(
    "--sites",
    is_flag=True,
    help="Fuzz sites: several shared zones (some touching: chained), waiting points per zone, "
    "occupancy grids beside the boxes.",
)
def fuzz(trials, seed, workers, timeout_s, rerun_every, engine, layout, policy, sites) -> None:  # fmt: skip
    """Fuzz the safety filter over random layouts: on every tick of every trial, no two robots
    closer than the filter allows, no obstacle or wall entered, the executed command the
    requested one or zero, every number finite, every record reproducible. Exit 1 on any
    violation (each printed with the command that replays it)."""
    from sim.studies import fuzz as fz

    if policy is not None and layout is None:
        raise SaRulesError("needs --layout SEED (the layout to replay)", field="--policy")
    if layout is not None:
        fz.load_engine(engine)
        sys.exit(fz.replay(layout, policy, engine, timeout_s, sites))
    sys.exit(fz.fuzz(fz.FuzzRun(trials, seed, workers, timeout_s, rerun_every, engine, sites)))
