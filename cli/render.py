"""Rendering of trial records and campaign tables (rich for terminals, markdown for docs)."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.table import Table

from sim.studies.paper import OVERALL, TABLE_I

# metric → (key, better): how "best in the scenario" is decided for bold
_BEST = {"success": max, "time": min, "stops": min, "conflicts": min, "min_distance": max}


def _best(cells: list[dict[str, Any]]) -> dict[str, set[tuple[str, str]]]:
    """Per metric, the (scenario, method) cells that hold the scenario's best value."""
    values = {
        "success": lambda c: c["success_rate"],
        "time": lambda c: c["time_s"]["mean"],
        "stops": lambda c: c["stops"]["mean"],
        "conflicts": lambda c: c["conflicts"]["mean"],
        "min_distance": lambda c: c["min_distance_m"]["mean"],
    }
    out: dict[str, set[tuple[str, str]]] = {m: set() for m in values}
    for scenario in dict.fromkeys(c["scenario"] for c in cells):
        group = [c for c in cells if c["scenario"] == scenario]
        for metric, get in values.items():
            best = _BEST[metric](get(c) for c in group)
            out[metric] |= {
                (c["scenario"], c["method"]) for c in group if abs(get(c) - best) < 1e-9
            }
    return out


def _ms(d: dict[str, float], digits: int = 2) -> str:
    return f"{d['mean']:.{digits}f} ± {d['std']:.{digits}f}"


def _delta(ours: float, theirs: float) -> str:
    """Relative difference, or the absolute one where the paper's value is 0."""
    if theirs == 0:
        return f"{round(ours - theirs, 2) + 0.0:+.2f}"  # + 0.0: no "-0.00"
    return f"{round(100 * (ours - theirs) / theirs, 1) + 0.0:+.1f}%"


def table_rows(
    cells: list[dict[str, Any]], paper: bool, events: bool = False
) -> tuple[list[str], list[list[tuple[str, bool]]]]:
    """Table I's rows; ``Stops`` counts stops as the paper does (``stops``), and with
    ``events`` a ``Stop events`` column gives the filter's stop events (``stop_events``)."""
    best = _best(cells)
    head = ["Scenario", "Method", "Success", "Time (s)", "Stops"]
    head += ["Stop events"] if events else []
    head += ["Conflicts", "Min dist (m)", "Deadlocks (resolved)"]
    if paper:
        head += ["Paper success", "Paper time (s)", "Δ time", "Paper stops", "Δ stops"]
        head += ["Paper conflicts"]
    rows = []
    for c in cells:
        key = (c["scenario"], c["method"])
        row = [
            (c["scenario"], False),
            (c["method"], False),
            (f"{100 * c['success_rate']:.1f}%", key in best["success"]),
            (_ms(c["time_s"]), key in best["time"]),
            (_ms(c["stops"]), key in best["stops"]),
            *([(_ms(c["stop_events"]), False)] if events else []),
            (_ms(c["conflicts"]), key in best["conflicts"]),
            (_ms(c["min_distance_m"]), key in best["min_distance"]),
            (f"{c['deadlocks']['detected']} ({c['deadlocks']['resolved']})", False),
        ]
        if paper:
            p = TABLE_I.get(key)
            if p is None:
                row += [("–", False)] * 6
            else:
                row += [
                    (f"{100 * p[0]:.1f}%", False),
                    (f"{p[1]:.2f} ± {p[2]:.2f}", False),
                    (_delta(c["time_s"]["mean"], p[1]), False),
                    (f"{p[3]:.2f} ± {p[4]:.2f}", False),
                    (_delta(c["stops"]["mean"], p[3]), False),
                    (f"{p[5]:.2f}", False),
                ]
        rows.append(row)
    return head, rows


def print_table(
    console: Console, cells: list[dict[str, Any]], overall: list[dict[str, Any]], paper: bool
) -> None:
    head, rows = table_rows(cells, paper)
    t = Table(title="Scenario results (mean ± std over trials; best per scenario in bold)")
    for h in head:
        t.add_column(h, justify="left" if h in ("Scenario", "Method") else "right")
    last = None
    for row in rows:
        if last is not None and row[0][0] != last:
            t.add_section()
        last = row[0][0]
        t.add_row(*[f"[bold]{v}[/bold]" if bold else v for v, bold in row])
    console.print(t)
    o = Table(title="Overall")
    for h in ["Method", "Trials", "Success"] + (["Paper success"] if paper else []):
        o.add_column(h, justify="left" if h == "Method" else "right")
    for line in overall:
        extra = (
            [f"{100 * OVERALL[line['method']]:.1f}%"]
            if paper and line["method"] in OVERALL
            else ([] if not paper else ["–"])
        )
        o.add_row(line["method"], str(line["trials"]), f"{100 * line['success_rate']:.1f}%", *extra)
    console.print(o)


def markdown_table(cells: list[dict[str, Any]], overall: list[dict[str, Any]], paper: bool) -> str:
    head, rows = table_rows(cells, paper, events=True)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        lines.append("| " + " | ".join(f"**{v}**" if bold else v for v, bold in row) + " |")
    lines.append("")
    lines.append("| Method | Trials | Success |" + (" Paper success |" if paper else ""))
    lines.append("|---|---|---|" + ("---|" if paper else ""))
    for line in overall:
        known = line["method"] in OVERALL
        extra = (f" {100 * OVERALL[line['method']]:.1f}% |" if known else " – |") if paper else ""
        lines.append(
            f"| {line['method']} | {line['trials']} | {100 * line['success_rate']:.1f}% |{extra}"
        )
    return "\n".join(lines)


def print_trial(console: Console, rec: dict[str, Any]) -> None:
    ok = "[green]success[/green]" if rec["success"] else "[red]failure[/red]"
    console.print(
        f"[bold]{rec['scenario']}[/bold] × [bold]{rec['method']}[/bold]  seed {rec['seed']} trial {rec['trial']}: "
        f"{ok} in {rec['time_s']:.2f} s, min distance {rec['min_distance_m']:.2f} m, "
        f"{rec['stops']} safety stops as the paper counts them ({rec['stop_events']} stop "
        f"events, {rec['stopped_s']:.1f} s stopped), conflict {rec['conflict']}"
        + (
            f" at {rec['conflict_at_s']:.1f} s ({rec['conflict_reason']})"
            if rec["conflict"]
            else ""
        )
        + (
            f"; {rec['deadlocks_detected']} deadlock(s) detected (first at "
            f"{rec['deadlock_at_s']:.1f} s), {rec['deadlocks_resolved']} resolved"
            if rec["deadlocks_detected"]
            else ""
        )
    )
    t = Table()
    for h in [
        "Robot",
        "Arrived",
        "Path",
        "Stops",
        "Time per action (s)",
        "Last decision",
        "First safety stop",
    ]:
        t.add_column(h)
    for rid, r in rec["robots"].items():
        arrived = f"{r['arrival_s']:.2f} s" if r["arrived"] else "no"
        acts = ", ".join(f"{a} {s:.1f}" for a, s in r["action_s"].items())
        last = f"{r['last_action']} ({r['last_rule'] or 'default'})"
        fs = (
            f"{r['stop_events'][0]['t_s']:.1f} s: {r['stop_events'][0]['reason']}"
            + (f" (+{len(r['stop_events']) - 1} more)" if len(r["stop_events"]) > 1 else "")
            if r["stop_events"]
            else "–"
        )
        t.add_row(rid, arrived, r["path"], str(r["stops"]), acts, last, fs)
    console.print(t)


def print_coverage(console: Console, cov: dict[str, dict[str, dict[str, int]]]) -> None:
    t = Table(
        title="Rule coverage across the campaign (robot-ticks decided; trials where it decided)"
    )
    for h in ("Method", "Rule", "Ticks", "Trials"):
        t.add_column(h, justify="right" if h in ("Ticks", "Trials") else "left")
    for method, rules in cov.items():
        for rid, c in rules.items():
            if rid == "(default)" and not c["ticks"]:
                continue
            never = " [red](never decides)[/red]" if not c["ticks"] else ""
            t.add_row(method, rid + never, str(c["ticks"]), str(c["trials"]))
        t.add_section()
    console.print(t)
