"""A trial played live to Foxglove over its WebSocket protocol (foxglove-sdk).

The same ROS 2 topics as a bag (CDR with ros2msg schemas, so Foxglove's ROS panels read them),
plus a 3-D scene on ``/sa_rules/scene``: footprints coloured by decision, headings, each shared
zone shaded while occupied, waiting points and each robot's remaining active path; a
scenario's Nav2 map on ``/map`` (nav_msgs/OccupancyGrid). Playback starts
when a client subscribes, paced at ``speed`` × wall time; afterwards the last state stays up
(site and scene re-sent every second, for panels opened late) until Ctrl-C.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from typing import Any

from interop.bag import (
    ACTION_RGBA,
    DECISIONS_TOPIC,
    MAP_TOPIC,
    SITE_TOPIC,
    TEXT_TOPIC,
    decision_text,
    drawn_obstacles,
    site_markers,
)
from interop.messages import CMD_TYPES, MARKERS, OCCUPANCY_GRID, ODOMETRY, STRING, TF, Builder
from sa_rules.errors import SaRulesError
from sa_rules.geometry import inside
from sa_rules.rules import RuleSet
from sim.explain import tick_entries
from sim.scenario import Scenario
from sim.trial import Tick, run_trial

SCENE_TOPIC = "/sa_rules/scene"
FOXGLOVE_EXTRA = "needs the foxglove extra: pip install 'sa-rules[foxglove]'"


def zones_occupied(scenario: Scenario, t: Tick, poses: dict[str, Any]) -> list[bool]:
    """Per shared zone, whether it is occupied: the engine's view with one zone (as before),
    a robot's centre inside it with several."""
    zones = scenario.site.shared_zones
    if len(zones) == 1:
        return [bool(t.state.zone.occupied)]
    return [any(inside(p[0], p[1], z.rect) for p in poses.values()) for z in zones]


def _scene(fm: Any, scenario: Scenario, t: Tick, poses: dict[str, Any], entries: list[dict]) -> Any:
    """The tick's SceneUpdate: zone (shaded while occupied), obstacles, robots, paths."""
    site, spec = scenario.site, scenario.spec

    def pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> Any:
        return fm.Pose(
            position=fm.Vector3(x=x, y=y, z=z),
            orientation=fm.Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)),
        )

    def color(rgba: tuple) -> Any:
        return fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])

    def box(r: Any, z: float, rgba: tuple) -> Any:
        return fm.CubePrimitive(
            pose=pose((r.xmin + r.xmax) / 2, (r.ymin + r.ymax) / 2, z / 2),
            size=fm.Vector3(x=r.xmax - r.xmin, y=r.ymax - r.ymin, z=z),
            color=color(rgba),
        )

    zones = site.shared_zones
    entities = []
    for z, occupied in zip(zones, zones_occupied(scenario, t, poses), strict=True):
        zone_rgba = (1.0, 0.3, 0.2, 0.35) if occupied else (1.0, 0.8, 0.2, 0.15)
        entities.append(
            fm.SceneEntity(
                frame_id="map",
                id="zone" if len(zones) == 1 else f"zone/{z.id}",
                cubes=[box(z.rect, 0.02, zone_rgba)],
            )
        )
    entities.append(
        fm.SceneEntity(
            frame_id="map",
            id="obstacles",
            cubes=[box(o, 0.4, (0.5, 0.5, 0.5, 0.9)) for o in drawn_obstacles(scenario)],
        )
    )
    by_robot = {e["robot"]: e for e in entries}
    r_m = site.footprint_radius_m
    for spec_r in spec.robots:
        rid = spec_r.id
        x, y, th = poses[rid]
        e = by_robot[rid]
        rgba = ACTION_RGBA[e["decision"]["action"]]
        obs = t.state.robots[rid]
        path = [(x, y), *obs.waypoints]
        cylinders = [
            fm.CylinderPrimitive(
                pose=pose(x, y, 0.05),
                size=fm.Vector3(x=2 * r_m, y=2 * r_m, z=0.1),
                bottom_scale=1.0,
                top_scale=1.0,
                color=color((*rgba[:3], 0.6)),
            )
        ]
        for wx, wy in scenario.waiting.get(rid, {}).values():
            cylinders.append(
                fm.CylinderPrimitive(
                    pose=pose(wx, wy, 0.005),
                    size=fm.Vector3(x=0.12, y=0.12, z=0.01),
                    bottom_scale=1.0,
                    top_scale=1.0,
                    color=color((1.0, 0.75, 0.1, 0.9)),
                )
            )
        path_rgba = (0.6, 0.3, 0.9, 0.9) if obs.on_recovery else (0.3, 0.5, 0.9, 0.9)
        entities.append(
            fm.SceneEntity(
                frame_id="map",
                id=rid,
                cylinders=cylinders,
                arrows=[
                    fm.ArrowPrimitive(
                        pose=pose(x, y, 0.12, th),
                        shaft_length=r_m,
                        shaft_diameter=0.03,
                        head_length=0.08,
                        head_diameter=0.08,
                        color=color((0.1, 0.1, 0.1, 1.0)),
                    )
                ],
                lines=[
                    fm.LinePrimitive(
                        thickness=0.02,
                        points=[fm.Point3(x=px, y=py, z=0.01) for px, py in path],
                        color=color(path_rgba),
                    )
                ],
                texts=[
                    fm.TextPrimitive(
                        pose=pose(x, y, 0.45),
                        billboard=True,
                        font_size=14.0,
                        scale_invariant=True,
                        color=color((0.1, 0.1, 0.1, 1.0)),
                        text=decision_text(e),
                    )
                ],
            )
        )
    return fm.SceneUpdate(entities=entities)


def play(
    scenario: Scenario,
    rules: RuleSet,
    seed: int = 0,
    trial: int = 0,
    *,
    host: str = "127.0.0.1",
    port: int = 8765,
    speed: float = 1.0,
    cmd_type: str = "stamped",
    announce: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Serve the trial live until Ctrl-C; return its record."""
    try:
        import foxglove
        import foxglove.messages as fm
        from foxglove.channels import SceneUpdateChannel
        from foxglove.websocket import ServerListener
    except ImportError:
        raise SaRulesError(FOXGLOVE_EXTRA) from None
    b = Builder()  # needs rosbags: the ros extra
    ticks: list[Tick] = []
    record = run_trial(scenario, rules, seed, trial, observer=ticks.append)
    ids, dt = [r.id for r in scenario.spec.robots], scenario.spec.dt_s
    cmd_msgtype = CMD_TYPES[cmd_type]
    subscribed: list[int] = []

    class Listener(ServerListener):
        def on_subscribe(self, client: Any, channel: Any) -> None:
            subscribed.append(1)

    ctx = foxglove.Context()
    try:
        server = foxglove.start_server(
            name="sa_rules", host=host, port=port, context=ctx, server_listener=Listener(),
            supported_encodings=["cdr"],
        )  # fmt: skip
    except Exception as exc:  # a port in use, an address that is not ours
        raise SaRulesError(f"cannot serve on {host}:{port} ({exc})", field="--live") from None

    def channel(topic: str, msgtype: str) -> Any:
        msgdef, _ = b.ts.generate_msgdef(msgtype, ros_version=2)
        schema = foxglove.Schema(name=msgtype, encoding="ros2msg", data=msgdef.encode())
        return foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=ctx)

    site_ch = channel(SITE_TOPIC, MARKERS)
    map_ch = None if scenario.map is None else channel(MAP_TOPIC, OCCUPANCY_GRID)
    odom = {rid: channel(f"/{rid}/odom", ODOMETRY) for rid in ids}
    cmd = {rid: channel(f"/{rid}/cmd_vel", cmd_msgtype) for rid in ids}
    req = {rid: channel(f"/{rid}/cmd_vel_requested", cmd_msgtype) for rid in ids}
    tf_ch, text_ch = channel("/tf", TF), channel(TEXT_TOPIC, MARKERS)
    decisions_ch = channel(DECISIONS_TOPIC, STRING)
    scene_ch = SceneUpdateChannel(SCENE_TOPIC, context=ctx)

    def ser(msg: Any) -> bytes:
        return bytes(b.serialize(msg))  # the SDK takes bytes, not memoryview

    def send_site(now: int) -> None:
        site_ch.log(ser(site_markers(b, scenario, now)), log_time=now)
        if map_ch is not None and scenario.map is not None:
            map_ch.log(ser(b.occupancy_grid(now, scenario.map)), log_time=now)

    def send(t: Tick, entries: list[dict], now: int) -> None:
        robots = t.state.robots
        for e in entries:
            rid, frame = e["robot"], f"{e['robot']}/base_link"
            o = robots[rid]
            odom[rid].log(ser(b.odometry(now, rid, tuple(o.pose), tuple(o.velocity))), log_time=now)
            cmd[rid].log(
                ser(b.command(cmd_msgtype, now, frame, *t.verdicts[rid].command)), log_time=now
            )
            req[rid].log(ser(b.command(cmd_msgtype, now, frame, *t.requested[rid])), log_time=now)
            decisions_ch.log(ser(b.string(json.dumps(e))), log_time=now)
        tf_ch.log(ser(b.tf(now, {rid: tuple(robots[rid].pose) for rid in ids})), log_time=now)
        texts = [
            b.marker(now, "decision", i, "TEXT_VIEW_FACING", pose=(*robots[e["robot"]].pose[:2], 0.0),
                     z_m=0.45, scale=(0, 0, 0.12), rgba=ACTION_RGBA[e["decision"]["action"]],
                     text=decision_text(e), lifetime_ns=round(2e9 * dt / speed))
            for i, e in enumerate(entries)
        ]  # fmt: skip
        text_ch.log(ser(b.markers(texts)), log_time=now)
        poses = {rid: tuple(robots[rid].pose) for rid in ids}
        scene_ch.log(_scene(fm, scenario, t, poses, entries), log_time=now)

    url = f"ws://{host}:{server.port}"
    announce(
        f"live view: in Foxglove, Open connection → Foxglove WebSocket → {url} "
        "(panels: docs/foxglove_layout.json); waiting for a client; Ctrl-C ends"
    )
    try:
        while not subscribed:
            time.sleep(0.02)
        time.sleep(0.3)  # let the client subscribe to the rest of the channels
        send_site(time.time_ns())
        start, last_site = time.monotonic(), time.monotonic()
        entries: list[dict] = []
        for t in ticks:
            entries = tick_entries(t)
            delay = start + t.tick * dt / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            send(t, entries, time.time_ns())
            if time.monotonic() - last_site > 1.0:
                send_site(time.time_ns())
                last_site = time.monotonic()
        ok = "success" if record["success"] else "failure"
        announce(
            f"trial over ({ok} in {record['time_s']:.1f} s); showing the last state until Ctrl-C"
        )
        while True:
            now = time.time_ns()
            send_site(now)
            if ticks:
                send(ticks[-1], entries, now)
            time.sleep(1.0)
    except KeyboardInterrupt:
        announce("live view closed")
    finally:
        server.stop()
    return record
