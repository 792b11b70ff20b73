"""``sa-rules shift``: a site's fleet working task after task for simulated hours."""

from __future__ import annotations

import json
from pathlib import Path

import click

from cli.options import distinct, open_rules, output_path
from sa_rules.errors import SaRulesError

DEFAULT_RULES = ("independent", "fixed_priority", "situation_aware")


def _fleets(ctx, param, value: str) -> list[int]:
    try:
        sizes = [int(v) for v in value.split(",") if v.strip()]
    except ValueError:
        raise click.BadParameter(
            f"expected fleet sizes such as 2 or 2,4,8 (got '{value}')"
        ) from None
    if not sizes or any(n < 2 for n in sizes):
        raise click.BadParameter(f"expected fleet sizes of at least 2 robots (got '{value}')")
    return sorted(set(sizes))


@click.command("shift")
@click.argument("site")
@click.option(
    "--rules",
    "-r",
    "rules",
    multiple=True,
    metavar="METHOD",
    help="Rule set (repeatable): shipped name or path. Default: the paper's three.",
)
@click.option(
    "--hours",
    default=8.0,
    show_default=True,
    type=click.FloatRange(min=0.0, min_open=True),
    help="Simulated hours per shift.",
)
@click.option(
    "--robots",
    "fleets",
    default="2",
    show_default=True,
    callback=_fleets,
    metavar="N[,N...]",
    help="Fleet size, or sizes to sweep (robot rK starts at the site's K-th depot).",
)
@click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="First seed."
)
@click.option(
    "--seeds",
    default=1,
    show_default=True,
    type=click.IntRange(min=1),
    help="How many seeds (seed, seed+1, ...) each cell runs.",
)
@click.option(
    "--out",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Write the entries to FILE.json; the shifts' log (FILE.jsonl) beside it makes a killed run resumable.",
)
@click.option(
    "--curve",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Plot tasks per hour against fleet size, per rule set (PNG).",
)
@click.option(
    "--heatmap",
    type=click.Path(path_type=Path, dir_okay=False),
    help="Plot where robots waited, per rule set, for the largest fleet (PNG).",
)
@click.option(
    "--faults",
    "faults_file",
    type=click.Path(path_type=Path, dir_okay=False),
    help="A faults file (a faults: section): each shift runs with and without them, and the "
    "summary gives their cost. Default: the site's own faults: section, if any.",
)
@click.option(
    "--workers",
    default=None,
    type=click.IntRange(min=1),
    help="Worker processes, one shift each. Default: the machine's cores.",
)
@click.option(
    "--engine",
    type=click.Choice(["auto", "batch", "scalar"]),
    default="auto",
    show_default=True,
    help="Shifts run on the scalar engine (the batch engine does not run them yet): auto says so once; batch refuses.",
)
def shift(
    site, rules, hours, fleets, seed, seeds, out, curve, heatmap, faults_file, workers, engine
) -> None:
    """Run SITE's fleet through a shift of tasks, per rule set, and summarise it.

    SITE is a shift site (shipped: lab, warehouse; or a path): a scenario with stations,
    depots and tasks. Each robot drives to its task's stations; at each its arm works
    (arm state sensing: whether the base holds is the rule set's call) for the station's
    dwell; it carries its load (loaded_transport) from pick to place. Reported per rule set
    and fleet size, over the seeds: tasks completed and per hour, utilisation, per-zone
    waiting (mean, p95, max), zone conflicts, collisions, d_min breaches, safety stops and
    deadlocks per hour, and arm violations (ticks the base moved while its arm worked).
    """
    from rich.console import Console

    from sim.catalog import resolve
    from sim.scenario import load_site
    from sim.studies.results import write_atomic
    from sim.studies.shifts import ShiftLog

    out = output_path(out, (".json",), "--out")
    curve = output_path(curve, (".png",), "--curve")
    heatmap = output_path(heatmap, (".png",), "--heatmap")
    if curve is not None and len(fleets) < 2:
        raise SaRulesError("needs at least two fleet sizes (--robots 2,4,8)", field="--curve")
    if engine == "batch":
        raise SaRulesError(
            "the batch engine does not run shifts yet (task legs, arm work); use --engine scalar",
            field="--engine",
        )
    path = resolve("sites", site)
    scenario = load_site(path, max(fleets))  # every problem of the file, at the largest fleet
    rss = distinct([open_rules(r) for r in rules or DEFAULT_RULES], "rule set")
    faults = _faults(faults_file, scenario, min(fleets))
    if engine == "auto":
        click.echo(
            "shifts run on the scalar engine (the batch engine does not run task legs yet)",
            err=True,
        )
    log = None
    if out is not None:
        header = {"site": scenario.name, "site_sha256": scenario.sha256, "hours": hours}
        log = ShiftLog(out.with_suffix(".jsonl"), header)
    n_ticks = round(hours * 3600.0 / scenario.spec.dt_s)
    try:
        entries = _run(
            path, rss, fleets, list(range(seed, seed + seeds)), hours, log, n_ticks, workers,
            faults,
        )  # fmt: skip
    finally:
        if log is not None:
            log.close()
    console = Console()
    if not console.is_terminal:  # (a file or a pipe: no wrapping)
        console = Console(width=200)
    variants = [None] if faults is None else [None, faults.name]
    _print(console, entries, fleets, [(r.name, f) for r in rss for f in variants])
    if out is not None:
        doc = {"site": scenario.name, "hours": hours, "entries": entries}
        write_atomic(out, json.dumps(doc, indent=1) + "\n")
        click.echo(f"wrote {out} (log: {out.with_suffix('.jsonl')})", err=True)
    if curve is not None or heatmap is not None:
        from cli.pictures import shift_curve, shift_heatmap

        if curve is not None:
            shift_curve(entries, curve)
            click.echo(f"wrote {curve}", err=True)
        if heatmap is not None:
            shift_heatmap(entries, scenario, heatmap)  # (the largest fleet's)
            click.echo(f"wrote {heatmap}", err=True)


def _faults(path: Path | None, scenario, fleet: int):
    """The faults a campaign runs: the file's, else the site's; every robot they name in the
    smallest fleet."""
    from sa_rules.loading import format_path, read_yaml, validate
    from sim.faults import FaultsFile
    from sim.stations import robot_id

    doc = None
    if path is not None:
        doc = read_yaml(path)
        faults = validate(FaultsFile, doc).faults
    else:
        faults = scenario.spec.faults
    if faults is None:
        return None
    ids = {robot_id(k) for k in range(fleet)}
    for k, b in enumerate(faults.breakdowns):
        if b.robot not in ids:
            where = ("faults", "breakdowns", k, "robot")
            message = f"no robot '{b.robot}' in a fleet of {fleet} (r1 to r{fleet})"
            if doc is not None:
                raise doc.error(where, message)
            raise SaRulesError(message, file=scenario.source, field=format_path(where))
    return faults


def _run(path, rss, fleets, seeds, hours, log, n_ticks, workers, faults=None):
    """Every entry, with a progress bar: simulated hours and tasks, live for the shift this
    process runs, shift by shift for those run on workers."""
    import os

    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from sim.studies import shifts

    console = Console(stderr=True)
    bar = Progress(
        TextColumn("[bold]shifts"), BarColumn(), TextColumn("{task.fields[hours]} h simulated, {task.fields[tasks]} tasks"), TimeElapsedColumn(),
        console=console, transient=True, disable=not console.is_terminal,
    )  # fmt: skip
    n_shifts = len(fleets) * len(rss) * len(seeds) * (1 if faults is None else 2)
    workers = workers or os.cpu_count() or 1
    with bar:
        job = bar.add_task("shifts", total=n_ticks * n_shifts, hours="0.0", tasks=0)
        ticks, tasks, live = [0], [0], [0, 0]

        def show() -> None:
            h = (ticks[0] + live[0]) * hours / n_ticks
            bar.update(
                job, completed=ticks[0] + live[0], hours=f"{h:.1f}", tasks=tasks[0] + live[1]
            )

        def progress(step: int, done: int) -> None:  # the shift under way in this process
            live[0] += step
            live[1] = done
            show()

        def finished(rec) -> None:
            ticks[0] += rec["ticks"]
            tasks[0] += rec["tasks_completed"]
            live[0] = live[1] = 0
            show()

        shifts.PROGRESS[0] = progress if workers == 1 or n_shifts == 1 else None
        try:
            return shifts.campaign(path, rss, fleets, seeds, hours, log, workers, finished, faults)
        finally:
            shifts.PROGRESS[0] = None


def _print(console, entries, fleets, names) -> None:
    from rich.table import Table

    from sim.studies.shifts import saturation

    by = {(e["robots"], e["rules"], e["faults"]): e for e in entries}
    for n in fleets:
        first = by[(n, *names[0])]
        t = Table(
            title=f"{first['site']}: {n} robots, {first['hours']:g} h × {len(first['seeds'])} seed(s)"
        )
        t.add_column("")
        for name in names:
            t.add_column(_label(name), justify="right")
        rows = [
            ("tasks completed", lambda e: str(e["tasks_completed"])),
            ("tasks per hour", lambda e: f"{e['tasks_per_hour']:.1f}"),
            ("utilisation", lambda e: f"{100 * e['utilisation']:.0f} %"),
            ("zone conflicts", lambda e: str(e["conflicts"])),
            ("collisions", lambda e: str(e["collisions"])),
            ("d_min breaches", lambda e: str(e["d_min_breaches"])),
            ("min distance (m)", lambda e: f"{e['min_distance_m']:.2f}"),
            ("safety stops / h", lambda e: f"{e['safety_stops_per_hour']:.1f}"),
            ("deadlocks / h", lambda e: f"{e['deadlocks_per_hour']:.1f}"),
            ("unresolved deadlocks", lambda e: str(e["deadlocks_unresolved"])),
            ("arm violations", lambda e: str(e["arm_violations"])),
        ]
        if any(f is not None for _, f in names):
            rows.insert(
                4,
                (
                    "zone conflicts, true poses",
                    lambda e: (
                        ""
                        if e.get("occupancy_conflicts") is None
                        else str(e["occupancy_conflicts"])
                    ),
                ),
            )
            rows.append(
                (
                    "fault cost (tasks/h)",
                    lambda e: (
                        f"{e.get('fault_cost_tasks_per_hour', 0.0):.1f}" if e["faults"] else ""
                    ),
                )
            )
        for label, cell in rows:
            t.add_row(label, *(cell(by[(n, *name)]) for name in names))
        for z in first["zones"]:
            t.add_row(
                f"zone {z}: wait mean / p95 / max (s)",
                *(
                    "{wait_mean_s:.1f} / {wait_p95_s:.1f} / {wait_max_s:.1f}".format(
                        **by[(n, *name)]["zones"][z]
                    )
                    for name in names
                ),
            )
            t.add_row(
                f"zone {z}: utilisation",
                *(f"{100 * by[(n, *name)]['zones'][z]['utilisation']:.0f} %" for name in names),
            )
        console.print(t)
    if len(fleets) > 1:
        t = Table(title="tasks/h by fleet size")
        t.add_column("robots", justify="right")
        for name in names:
            t.add_column(_label(name), justify="right")
        for n in fleets:
            t.add_row(str(n), *(_flagged(by[(n, *name)]) for name in names))
        sat = []
        for name in names:
            s = saturation([(n, by[(n, *name)]["tasks_per_hour"]) for n in fleets])
            sat.append(f"at {s}" if s is not None else f"not by {fleets[-1]}")
        t.add_row("saturates", *sat)
        console.print(t)
        console.print(
            "saturates at N: the next fleet size adds less than 5 % tasks per hour; "
            "* marks an entry with zone conflicts or collisions"
        )


def _label(name: tuple[str, str | None]) -> str:
    rules, faults = name
    return rules if faults is None else f"{rules} + {faults}"


def _flagged(e) -> str:
    flag = "*" if e["conflicts"] or e["collisions"] else ""
    return f"{e['tasks_per_hour']:.1f}{flag}"
