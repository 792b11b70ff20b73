"""Terminal rendering of traces (`sa-rules explain`)."""

from __future__ import annotations

from typing import Any

from rich.console import Console, Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

ACTION_STYLE = {"proceed": "green", "yield": "yellow", "wait": "cyan", "recover": "magenta"}


def _b(x: bool) -> str:
    return "true" if x else "false"


def _cmd(c: list[float]) -> str:
    return f"({c[0]:.2f} m/s, {c[1]:+.2f} rad/s)"


def entry(e: dict[str, Any]) -> Group:
    """One robot at one tick: situation, score, rules, decision, command and filter."""
    s, sc, d, sf = e["situation"], e["score"], e["decision"], e["safety"]
    z, r, p, o = s["zone"], s["route"], s["projection"], s["other"]
    action = d["action"]
    head = Text()
    head.append(f"t={e['t_s']:6.2f} s  tick {e['tick']:<4d} ", style="dim")
    head.append(f"{e['robot']}  ", style="bold")
    head.append(action, style=f"bold {ACTION_STYLE.get(action, '')}")
    head.append(f" ← {d['rule'] or '(default action)'}")
    if d["carried"]:
        head.append("  (held from an earlier tick)", style="italic")
    lines = [head]
    zone = "inside" if z["inside"] else ("approaching" if z["approaching"] else "away")
    if "id" in z:  # of several zones: which one, and whether the zones chained after it admit it
        zone = f"'{z['id']}' {zone}{'' if z['exit_clear'] else ' (exit not clear)'}"
    blocked = f"blocked by obstacles {r['obstacles']}" if r["blocked"] else "clear"
    lines.append(
        Text(
            f"  pose ({s['pose'][0]:.2f}, {s['pose'][1]:.2f}, {s['pose'][2]:+.2f})  v {s['v_mps']:.2f}"
            f"  load {s['load']}  arm {s['arm']}  zone {zone} {z['distance_m']:.2f} m"
            f"{' (occupied)' if z['occupied'] else ''}  route {blocked}"
            f"{' [recovery]' if r['on_recovery'] else ''}"
        )
    )
    if "task" in s:  # a shift's robot
        t = s["task"]
        lines.append(
            Text(
                f"  task {t['phase']} for {t['time_in_phase_s']:.1f} s, {t['tasks_done']} done"
                + ("  BROKEN DOWN (its motors stand)" if e["broken"] else ""),
                style="red" if e["broken"] else "",
            )
        )
    if r.get("detour"):
        lines.append(Text(f"  detour {_detour(r['detour'])}", style="magenta"))
    flags = [k for k in ("robot_conflict", "zone_conflict", "obstacle_conflict") if p[k]]
    lines.append(
        Text(
            f"  {o['robot']} at {o['distance_m']:.2f} m; projected min {p['min_distance_m']:.2f} m; "
            f"predicted: {', '.join(flags) or 'no conflict'}"
        )
    )
    queue = (
        "admitted"
        if z["admitted"]
        else (f"queue {z['queue_position']}" if z["queue_position"] else "")
    )
    if z["lets_pass"]:
        queue = f"lets {', '.join(z['lets_pass'])} pass first"
    lines.append(
        Text(
            f"  P = αL {sc['load']:.2f} + βQ {sc['urgency']:.2f} − γD {sc['distance']:.2f}"
            f" − δC {sc['conflict']:.2f} = {sc['total']:.2f}  rank {sc['rank']}"
            f"{'  (has priority)' if sc['has_priority'] else ''}"
            f"{'  zone: ' + queue if queue else ''}"
        )
    )
    if e["waits_for"]:
        lines.append(
            Text(
                "  waits for "
                + ", ".join(f"{w['robot']} ({w['because']})" for w in e["waits_for"]),
                style="cyan",
            )
        )
    if e["deadlock"]:
        dl = e["deadlock"]
        how = "; ".join(f"{x['from']} → {x['to']} ({x['because']})" for x in dl["edges"])
        lines.append(
            Text(
                f"  DEADLOCK ({dl['kind']}, since {dl['since_s']:.1f} s): {', '.join(dl['members'])}"
                + (f": {how}" if how else ""),
                style="bold red",
            )
        )
    for rr in e["rules"]:
        t = Text("    ")
        if rr["fired"]:
            t.append("✓ " if rr["decided"] else "· ", style="green" if rr["decided"] else "dim")
            t.append(rr["id"], style="bold" if rr["decided"] else "dim")
            if rr["carried"]:
                t.append("  held: release condition not met", style="italic")
            elif not rr["decided"]:
                t.append("  also holds, but an earlier rule decided", style="dim")
        else:
            t.append("✗ ", style="red")
            t.append(rr["id"])
            w = rr["why_not"]
            vals = ", ".join(f"{k} = {_fmt(v)}" for k, v in w["values"].items())
            t.append(f"  failed: {w['clause']}", style="red")
            if vals:
                t.append(f"  [{vals}]", style="dim")
        if rr["released"]:
            t.append("  (released this tick)", style="italic")
        if rr.get("undefined"):
            t.append(f"  ⚠ {_undefined(rr['undefined'])}", style="bold yellow")
        lines.append(t)
    verdict = Text("  requested ")
    verdict.append(_cmd(e["command"]["requested"]))
    if sf["intervened"]:
        verdict.append(f" → safety filter: {sf['verdict']}", style="bold red")
    else:
        verdict.append(" → safety filter: accepted")
    pa = e["pose_after"]
    verdict.append(
        f" → executed {_cmd(e['command']['executed'])} → pose ({pa[0]:.2f}, {pa[1]:.2f}, {pa[2]:+.2f})"
    )
    lines.append(verdict)
    return Group(*lines)


def _detour(d: dict[str, Any]) -> str:
    """``from (0.40, 0.80): planned around obstacles [0]: ... → (1.35, 1.60) → ...``."""
    via = "".join(f" → ({x:.2f}, {y:.2f})" for x, y in d["path"] or [])
    return f"from ({d['origin'][0]:.2f}, {d['origin'][1]:.2f}): {d['why']}{via}"


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return _b(v)
    if isinstance(v, str):
        return repr(v)
    return f"{v:g}" if isinstance(v, float) else str(v)


def _undefined(found: list[dict[str, Any]]) -> str:
    """``self.x_m / self.v_mps = inf (divided by 0)``: what a condition's arithmetic made."""
    return ", ".join(
        f"{u['expr']} = {u['value'] if isinstance(u['value'], str) else _fmt(u['value'])}"
        + (" (divided by 0)" if u["by_zero"] else "")
        for u in found
    )


def header(console: Console, h: dict[str, Any]) -> None:
    if "shift" in h:
        lo, hi = h["shift"]["ticks"]
        faults = h["shift"]["faults"]
        which = f"a shift of {len(h['robots'])} robots, seed {h['seed']}, ticks {lo}–{hi}" + (
            f", faults {faults}" if faults else ""
        )
    else:
        which = f"seed {h['seed']} trial {h['trial']}"
    console.print(
        f"[bold]{h['scenario']}[/bold] under [bold]{h['rules']}[/bold] ({h['rules_file']}, "
        f"sha256 {h['rules_sha256'][:12]}), {which}, Δt {h['dt_s']} s"
    )
    if "waiting_points" in h:  # a site: its zones, and where each robot waits for each
        console.print(f"zones {', '.join(h['zones'])}; waiting points:")
        for rid, points in h["waiting_points"].items():
            where = ", ".join(f"{z} ({p[0]:.2f}, {p[1]:.2f})" for z, p in points.items())
            console.print(f"  {rid}: {where or 'none (it waits where it decides to)'}")


def outcome(rec: dict[str, Any]) -> str:
    if "tasks_completed" in rec:  # a shift, at the window's end
        return (
            f"{rec['rules']}: {rec['tasks_completed']} tasks in {rec['hours'] * 3600:.1f} s; "
            f"{rec['safety_stops']} safety stops, {rec['conflicts']} zone conflicts, "
            f"{rec['collisions']} collisions, min distance {rec['min_distance_m']:.2f} m"
        )
    ok = "[green]success[/green]" if rec["success"] else "[red]failure[/red]"
    arrivals = ", ".join(
        f"{rid} {'at ' + format(r['arrival_s'], '.1f') + ' s' if r['arrived'] else 'not arrived'}"
        for rid, r in rec["robots"].items()
    )
    return (
        f"{rec['method']}: {ok} in {rec['time_s']:.2f} s ({arrivals}); {rec['stops']} safety stops, "
        f"conflict {rec['conflict']}, min distance {rec['min_distance_m']:.2f} m"
    )


def trace(
    console: Console,
    h: dict[str, Any],
    entries: list[dict[str, Any]],
    rec: dict[str, Any],
    shown: int,
) -> None:
    header(console, h)
    for e in entries:
        console.print(entry(e))
    console.print(f"[dim]{len(entries)} of {shown} tick×robot entries shown[/dim]")
    console.print(outcome(rec))


def compare(
    console: Console,
    ha: dict[str, Any],
    hb: dict[str, Any],
    tick: int | None,
    at_a: list[dict[str, Any]],
    at_b: list[dict[str, Any]],
    ra: dict[str, Any],
    rb: dict[str, Any],
) -> None:
    header(console, ha)
    header(console, hb)
    if tick is None:
        console.print("The two rule sets make the same decisions at every tick.")
    else:
        t_s = (at_a or at_b)[0]["t_s"]
        console.print(f"First divergence at tick {tick} (t = {t_s:.2f} s):")
        by_robot_a = {e["robot"]: e for e in at_a}
        by_robot_b = {e["robot"]: e for e in at_b}
        for rid in dict.fromkeys([*by_robot_a, *by_robot_b]):
            grid = Table.grid(expand=True, padding=(0, 1))
            grid.add_column(ratio=1)
            grid.add_column(ratio=1)
            grid.add_row(*(
                Panel(entry(side[rid]) if rid in side else Text("(trial over)"), title=h["rules"])
                for side, h in ((by_robot_a, ha), (by_robot_b, hb))
            ))  # fmt: skip
            console.print(grid)
    console.print(outcome(ra))
    console.print(outcome(rb))
