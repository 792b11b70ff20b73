"""A trial as a rosbag2 (MCAP or sqlite3) that ``ros2 bag play`` and Foxglove open.

Stamps are simulated time from a fixed epoch, so the same trial gives the same bytes. Odometry
and ``/tf`` are states, sampled at every tick boundary (ticks + 1 messages: the start and the
final pose); commands, decision texts and decision records belong to a tick (one per tick, the
decision records one per tick and robot, as ``explain --format jsonl`` writes them). The
zones, obstacles, routes and waiting points are written once, on a transient-local topic; a
scenario's Nav2 map once on ``/map``, as map_server latches it.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from interop.messages import (
    CMD_TYPES,
    MARKERS,
    OCCUPANCY_GRID,
    ODOMETRY,
    ROS_EXTRA,
    STRING,
    TF,
    Builder,
)
from sa_rules.errors import SaRulesError
from sa_rules.geometry import Rect
from sa_rules.motion import STOP
from sa_rules.rules import RuleSet
from sim.explain import header, tick_entries
from sim.scenario import Scenario
from sim.trial import Tick, run_trial

EPOCH_NS = 1_704_067_200 * 10**9
"""2024-01-01T00:00:00Z: simulated time 0 of every bag."""
SITE_TOPIC = "/sa_rules/site"
MAP_TOPIC = "/map"
"""The scenario's Nav2 map, if it has one: one nav_msgs/OccupancyGrid at the start,
reliable, transient local, keep last 1 (map_server's QoS)."""
DECISIONS_TOPIC = "/sa_rules/decisions"
TEXT_TOPIC = "/sa_rules/decision_text"
HEADER_KEY = "sa_rules.header"
OUTCOME_KEY = "sa_rules.outcome"

ACTION_RGBA = {
    "proceed": (0.2, 0.8, 0.3, 1.0),
    "wait": (1.0, 0.75, 0.1, 1.0),
    "yield": (1.0, 0.35, 0.1, 1.0),
    "recover": (0.3, 0.6, 1.0, 1.0),
}


def stamp_ns(tick: int, dt_s: float) -> int:
    return EPOCH_NS + tick * round(dt_s * 1e9)


def decision_text(entry: dict[str, Any]) -> str:
    d = entry["decision"]
    rule = d["rule"] or "default"
    held = " (held)" if d["carried"] else ""
    stop = " · safety stop" if entry["safety"]["intervened"] else ""
    return f"{entry['robot']}: {d['action']} ← {rule}{held}{stop}"


def drawn_obstacles(scenario: Scenario) -> tuple[Rect, ...]:
    """The obstacles drawn as boxes: all of them, or with a map only the file's boxes (the
    map's cells travel on ``/map``, not as one box per covering rectangle)."""
    if scenario.map is None:
        return scenario.site.obstacles
    return tuple(o.rect for o in scenario.spec.obstacles)


def site_markers(b: Builder, scenario: Scenario, t_ns: int) -> Any:
    """Every shared zone (ns ``zone``, id = its index; named by a text marker in ns
    ``zone_label`` when there are several), obstacles, walls, routes, waiting points (ns
    ``ROBOT/waiting_point``, id = the zone's index) and goals, as one MarkerArray."""
    spec, site = scenario.spec, scenario.site
    zones = site.shared_zones
    ms = [b.box(t_ns, "zone", k, z.rect, (1.0, 0.8, 0.2, 0.25), 0.02) for k, z in enumerate(zones)]
    if len(zones) > 1:
        for k, z in enumerate(zones):
            zr = z.rect
            centre = ((zr.xmin + zr.xmax) / 2, (zr.ymin + zr.ymax) / 2, 0.0)
            ms.append(
                b.marker(t_ns, "zone_label", k, "TEXT_VIEW_FACING", pose=centre, z_m=0.1,
                         scale=(0, 0, 0.12), rgba=(0.5, 0.35, 0.0, 1.0), text=z.id)
            )  # fmt: skip
    ms += [
        b.box(t_ns, "obstacles", i, r, (0.5, 0.5, 0.5, 0.9), 0.4)
        for i, r in enumerate(drawn_obstacles(scenario))
    ]
    zone_index = {z.id: k for k, z in enumerate(zones)}
    w = site.workspace
    if w is not None:
        corners = [(w.xmin, w.ymin), (w.xmax, w.ymin), (w.xmax, w.ymax), (w.xmin, w.ymax)]
        ms.append(
            b.marker(t_ns, "walls", 0, "LINE_STRIP", scale=(0.03, 0, 0), rgba=(0.2, 0.2, 0.2, 1.0),
                     points=[*corners, corners[0]])
        )  # fmt: skip
    for i, r in enumerate(spec.robots):
        start = (r.start.x_m, r.start.y_m)
        paths = [("default", r.default_path, (0.3, 0.5, 0.9, 0.8))]
        if r.recovery is not None:
            paths.append(("recovery", r.recovery, (0.6, 0.3, 0.9, 0.8)))
        for name, path, rgba in paths:
            ms.append(
                b.marker(t_ns, f"{r.id}/{name}_path", 0, "LINE_STRIP", scale=(0.02, 0, 0),
                         rgba=rgba, points=[start, *path], z_m=0.01)
            )  # fmt: skip
        for zid, point in scenario.waiting.get(r.id, {}).items():
            ms.append(
                b.marker(t_ns, f"{r.id}/waiting_point", zone_index[zid], "CYLINDER",
                         pose=(*point, 0.0), scale=(0.1, 0.1, 0.02), rgba=(1.0, 0.75, 0.1, 0.9))
            )  # fmt: skip
        ms.append(
            b.marker(t_ns, f"{r.id}/goal", 0, "CYLINDER", pose=(*r.goal, 0.0),
                     scale=(0.1, 0.1, 0.02), rgba=(0.2, 0.8, 0.3, 0.9))
        )  # fmt: skip
        ms.append(
            b.marker(t_ns, f"{r.id}/label", i, "TEXT_VIEW_FACING", pose=(*r.goal, 0.0), z_m=0.15,
                     scale=(0, 0, 0.12), text=f"{r.id} goal")
        )  # fmt: skip
    return b.markers(ms)


def write_trial_bag(
    scenario: Scenario,
    rules: RuleSet,
    path: Path,
    seed: int = 0,
    trial: int = 0,
    cmd_type: str = "stamped",
) -> dict[str, Any]:
    """Run one trial and write it to ``path`` (``.mcap`` or ``.db3``); return its record."""
    try:
        from rosbags.interfaces import (
            Qos,
            QosDurability,
            QosHistory,
            QosLiveliness,
            QosReliability,
            QosTime,
        )
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    except ImportError:
        raise SaRulesError(ROS_EXTRA) from None

    def qos(depth: int, durability: Any) -> list[Any]:
        zero = QosTime(0, 0)
        return [Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE, durability,
                    zero, zero, QosLiveliness.AUTOMATIC, zero, False)]  # fmt: skip

    suffix = path.suffix.lower()
    storage = {".mcap": StoragePlugin.MCAP, ".db3": StoragePlugin.SQLITE3}[suffix]
    b = Builder()
    ts, ids, dt = b.ts, [r.id for r in scenario.spec.robots], scenario.spec.dt_s
    cmd_msgtype = CMD_TYPES[cmd_type]
    tmp = Path(tempfile.mkdtemp(prefix=".sa_rules-bag-", dir=path.parent))
    try:
        writer = Writer(tmp / path.stem, version=9, storage_plugin=storage)
        if storage is StoragePlugin.MCAP:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        with writer as w:
            w.set_custom_data(HEADER_KEY, json.dumps(header(scenario, rules, seed, trial)))
            volatile = qos(10, QosDurability.VOLATILE)

            def conn(topic: str, msgtype: str, q: list[Any] = volatile) -> Any:
                return w.add_connection(topic, msgtype, typestore=ts, offered_qos_profiles=q)

            latched = qos(1, QosDurability.TRANSIENT_LOCAL)  # as map_server publishes /map
            site = conn(SITE_TOPIC, MARKERS, latched)
            grid = None if scenario.map is None else conn(MAP_TOPIC, OCCUPANCY_GRID, latched)
            odom = {rid: conn(f"/{rid}/odom", ODOMETRY) for rid in ids}
            cmd = {rid: conn(f"/{rid}/cmd_vel", cmd_msgtype) for rid in ids}
            req = {rid: conn(f"/{rid}/cmd_vel_requested", cmd_msgtype) for rid in ids}
            tf = conn("/tf", TF)
            text = conn(TEXT_TOPIC, MARKERS)
            decisions = conn(DECISIONS_TOPIC, STRING)
            ser = b.serialize
            w.write(site, EPOCH_NS, ser(site_markers(b, scenario, EPOCH_NS)))
            if grid is not None and scenario.map is not None:
                w.write(grid, EPOCH_NS, ser(b.occupancy_grid(EPOCH_NS, scenario.map)))
            last: list[Tick] = []
            life_ns = 2 * round(dt * 1e9)

            def write_state(t_ns: int, poses: dict, velocities: dict) -> None:
                for rid in ids:
                    w.write(
                        odom[rid], t_ns, ser(b.odometry(t_ns, rid, poses[rid], velocities[rid]))
                    )
                w.write(tf, t_ns, ser(b.tf(t_ns, poses)))

            def observe(t: Tick) -> None:
                t_ns = stamp_ns(t.tick, dt)
                robots = t.state.robots
                write_state(
                    t_ns,
                    {rid: tuple(robots[rid].pose) for rid in ids},
                    {rid: tuple(robots[rid].velocity) for rid in ids},
                )
                texts = []
                for i, e in enumerate(tick_entries(t)):
                    rid = e["robot"]
                    frame = f"{rid}/base_link"
                    w.write(
                        cmd[rid],
                        t_ns,
                        ser(b.command(cmd_msgtype, t_ns, frame, *t.verdicts[rid].command)),
                    )
                    w.write(
                        req[rid], t_ns, ser(b.command(cmd_msgtype, t_ns, frame, *t.requested[rid]))
                    )
                    w.write(decisions, t_ns, ser(b.string(json.dumps(e))))
                    p = robots[rid].pose
                    texts.append(
                        b.marker(t_ns, "decision", i, "TEXT_VIEW_FACING", pose=(p.x, p.y, 0.0), z_m=0.45,
                                 scale=(0, 0, 0.12), rgba=ACTION_RGBA[e["decision"]["action"]],
                                 text=decision_text(e), lifetime_ns=life_ns)
                    )  # fmt: skip
                w.write(text, t_ns, ser(b.markers(texts)))
                last[:] = [t]

            record = run_trial(scenario, rules, seed, trial, observer=observe)
            if last:  # the state the last tick left: the final poses
                t = last[0]
                moving = {rid: not record["robots"][rid]["arrived"] for rid in ids}
                write_state(
                    stamp_ns(t.tick + 1, dt),
                    {rid: tuple(t.poses[rid]) for rid in ids},
                    {rid: tuple(t.verdicts[rid].command if moving[rid] else STOP) for rid in ids},
                )
            w.set_custom_data(OUTCOME_KEY, json.dumps(record))
        os.replace(tmp / path.stem / f"{path.stem}{suffix}", path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return record
