"""ROS 2 interoperability commands: ``replay`` a robot's log, ``bridge`` to robots via rosbridge.

(``run --bag`` and ``run --live`` are options of ``run``.) Everything heavy is imported inside
the commands, so ``sa-rules --help`` stays fast.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from cli.options import open_rules, open_scenario
from sa_rules.errors import SaRulesError


def _replay_header(bag: Path, sc: Any, rs: Any, start_ns: int, n: int) -> dict[str, Any]:
    return {
        "type": "header",
        "bag": str(bag),
        "scenario": sc.name,
        "scenario_file": Path(sc.source).name,
        "scenario_sha256": sc.sha256,
        "rules": rs.name,
        "rules_file": Path(rs.source).name,
        "rules_sha256": rs.sha256,
        "dt_s": sc.spec.dt_s,
        "robots": [r.id for r in sc.spec.robots],
        "start_ns": start_ns,
        "ticks": n,
    }


def _site_and_rules(command):
    """--site and --rules: what the robots' world is, and which rules decide in it."""
    for decorate in reversed([
        click.option("--site", required=True, metavar="SCENARIO", help="The site: a scenario (name or path) giving its zones, obstacles and map, routes and robots."),
        click.option("--rules", "-r", "rules", required=True, metavar="METHOD", help="Rule set: shipped name or path."),
    ]):  # fmt: skip
        command = decorate(command)
    return command


@click.command()
@click.argument("bag", type=click.Path(path_type=Path))
@_site_and_rules
@click.option(
    "--map",
    "topic_map",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Topic map (YAML): which topic is which robot and field. Default: /<id>/odom, and /<id>/cmd_vel, /<id>/arm_state, /<id>/load when recorded.",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["rich", "jsonl", "summary"]),
    default="rich",
    show_default=True,
)
@click.option("--robot", help="Only this robot (rich and jsonl views).")
@click.option(
    "--changes/--all",
    default=None,
    help="Only ticks where a decision or filter verdict changed (default for rich), or every tick (default for jsonl).",
)
def replay(bag, site, rules, topic_map, fmt, robot, changes) -> None:  # fmt: skip
    """Replay a robot log (a rosbag2 directory, .mcap or .db3): what the rules would have decided
    at each tick, from the recorded odometry, with no simulator.

    Odometry is resampled onto the site's control grid (zero-order hold, each sample's age
    reported); the summary counts decisions per robot, predicted conflicts, and ticks where the
    recorded command is one the safety filter would have stopped.
    """
    from interop.replay import Summary, entry_extras, grid, read_bag
    from interop.replay import replay as run_replay

    sc, rs = open_scenario(site), open_rules(rules)
    ids = [r.id for r in sc.spec.robots]
    if robot is not None and robot not in ids:
        raise SaRulesError(
            f"no robot '{robot}' in {sc.name}; robots: {', '.join(ids)}", field="--robot"
        )
    rec = read_bag(bag, sc, topic_map)
    start_ns, _, n = grid(rec, sc.spec.dt_s)
    if n == 0:
        raise SaRulesError("the robots' odometry spans share no tick", file=str(bag), field="bag")
    h = _replay_header(bag, sc, rs, start_ns, n)
    summary = Summary(ids)
    if fmt == "summary":
        for rt in run_replay(rec, sc, rs, explain=False):
            summary.add(rt)
        _print_summary(h, summary.as_dict())
        return
    from sim.explain import select, tick_entries

    if changes is None:
        changes = fmt == "rich"
    if fmt == "jsonl":
        click.echo(json.dumps(h))
    else:
        from rich.console import Console

        from cli import explain_view as view

        console = Console()
        console.print(
            f"[bold]{bag.name}[/bold] replayed on {sc.name} under [bold]{rs.name}[/bold] "
            f"({Path(rs.source).name}, sha256 {rs.sha256[:12]}): {n} ticks of {sc.spec.dt_s} s"
        )
    last: dict[str, dict[str, Any]] = {}
    for rt in run_replay(rec, sc, rs, explain=True):
        summary.add(rt)
        entries = tick_entries(rt.step.tick)
        for e in entries:
            e["replay"] = entry_extras(rt, e["robot"])
        shown = []
        for e in entries:  # select() compares with the robot's previous entry: feed it that one
            prev = last.get(e["robot"])
            keep = select([prev, e] if prev else [e], robot=robot, changes=changes)
            last[e["robot"]] = e
            if keep and keep[-1] is e:
                shown.append(e)
        for e in shown:
            if fmt == "jsonl":
                click.echo(json.dumps(e))
            else:
                console.print(view.entry(e))
                x = e["replay"]
                rc = x["recorded_command"]
                note = f"  odometry {1000 * x['odom_age_s']:.0f} ms old"
                if rc is not None:
                    note += f"; recorded command ({rc[0]:.2f} m/s, {rc[1]:+.2f} rad/s)"
                    note += (
                        f": the filter would have {x['recorded_unsafe']}"
                        if x["recorded_unsafe"]
                        else ""
                    )
                console.print(note, style="dim", highlight=False)
    if fmt == "jsonl":
        click.echo(json.dumps(summary.as_dict()))
    else:
        _print_summary(h, summary.as_dict())


def _print_summary(h: dict[str, Any], s: dict[str, Any]) -> None:
    click.echo(f"{h['bag']}: {s['ticks']} ticks replayed under {h['rules']} on {h['scenario']}")
    for rid, r in s["robots"].items():
        decided = ", ".join(f"{k} {v}" for k, v in r["decisions"].items())
        pred = ", ".join(
            f"{k.removesuffix('_conflict')} {v}" for k, v in r["predicted"].items() if v
        )
        first = r["first_recorded_unsafe_tick"]
        if not r["recorded_command_ticks"]:
            unsafe = "no recorded cmd_vel"
        else:
            unsafe = (
                f"recorded commands the filter would have stopped: {r['recorded_unsafe_ticks']}"
            )
            unsafe += f" (first at tick {first})" if first is not None else ""
        age = r["odom_age_s"]
        click.echo(f"{rid}: {decided}")
        click.echo(
            f"    predicted conflicts (ticks): {pred or 'none'}; safety-filter stops: "
            f"{r['filter_stops']}; {unsafe}; "
            f"odometry age max {1000 * age['max']:.0f} ms, mean {1000 * age['mean']:.0f} ms"
        )


@click.command()
@click.option(
    "--rosbridge",
    "url",
    required=True,
    metavar="ws://HOST:PORT",
    help="The robots' rosbridge server (ros2 launch rosbridge_server rosbridge_websocket_launch.xml).",
)
@_site_and_rules
@click.option(
    "--map",
    "topic_map",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Topic map (YAML): each robot's odom and cmd_vel topics and odom → map offset. Default: /<id>/odom in the map frame, /<id>/cmd_vel.",
)
@click.option(
    "--cmd-type",
    type=click.Choice(["stamped", "twist"]),
    default="stamped",
    show_default=True,
    help="cmd_vel as TwistStamped or plain Twist.",
)
@click.option(
    "--stale-s",
    default=0.5,
    show_default=True,
    type=click.FloatRange(min=0.0, min_open=True),
    help="Stop every robot when any robot's odometry is older than this.",
)
def bridge(url, site, rules, topic_map, cmd_type, stale_s) -> None:  # fmt: skip
    """Drive real robots through rosbridge: subscribe each robot's odometry, publish its
    safety-filtered cmd_vel at the control rate. Stale odometry, an error or Ctrl-C sends zero
    commands to every robot and ends with a message saying why; so does a lost connection,
    except that nothing can be sent then (the robots' own cmd_vel timeout must stop them)."""
    import sys

    from interop.link import Link
    from interop.replay import load_topic_map
    from interop.rosbridge import Bridge

    sc, rs = open_scenario(site), open_rules(rules)
    tmap = None if topic_map is None else load_topic_map(topic_map, sc)
    b = Bridge(Link(sc, rs), url, topic_map=tmap, cmd_type=cmd_type, stale_s=stale_s)
    ids = ", ".join(b.link.ids)
    click.echo(
        f"connected to {url}: driving {ids} on {sc.name} under {rs.name} at {1 / sc.spec.dt_s:g} Hz; Ctrl-C stops every robot",
        err=True,
    )
    last: dict[str, Any] = {}

    def show(step: Any) -> None:
        for rid, d in step.decisions.items():
            if last.get(rid) != d:
                last[rid] = d
                click.echo(
                    f"t={step.tick.state.t_s:7.2f} s  {rid}  {d.action.value} ← {d.rule or '(default action)'}"
                )

    try:
        out = b.run(on_step=show)
    except KeyboardInterrupt:
        click.echo(f"interrupted: zero commands sent to {ids}", err=True)
        sys.exit(130)
    except Exception as exc:  # the robots are stopped (Bridge.run's finally); say why, briefly
        click.echo(
            f"stopped after an error ({type(exc).__name__}: {exc}); zero commands sent to {ids}",
            err=True,
        )
        sys.exit(1)
    finally:
        b.close()
    if out.safe_stop:
        zeros = f"; zero commands sent to {ids}" if out.zeros_sent else ""
        click.echo(f"stopped: {out.reason}{zeros}", err=True)
        sys.exit(1)
    click.echo(f"done after {out.ticks} ticks: {out.reason}", err=True)
