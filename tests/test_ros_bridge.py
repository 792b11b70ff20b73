"""The rosbridge link, against a fake rosbridge server whose other side is the simulator."""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import threading
import time

import pytest

from cli.options import open_rules, open_scenario
from interop.link import Link, Observation
from interop.rosbridge import Bridge
from sa_rules.geometry import wrap_angle
from sa_rules.motion import STOP, Command, Pose, step


class FakeRosbridge:
    """rosbridge's JSON protocol on 127.0.0.1; the robots are unicycles that take one Δt step
    each time every robot has been sent a command (lockstep, so tests run faster than real time)."""

    def __init__(self, scenario) -> None:
        spec = scenario.spec
        self.dt = spec.dt_s
        self.poses = {
            r.id: Pose(r.start.x_m, r.start.y_m, math.radians(r.start.heading_deg))
            for r in spec.robots
        }
        self.commands = {rid: STOP for rid in self.poses}
        self.received: dict[str, list[Command]] = {rid: [] for rid in self.poses}
        self.fresh: set[str] = set()
        self.subscribers: list[tuple[object, str]] = []
        self.odometry = True
        self.odometry_stopped_at: float | None = None
        ready = threading.Event()
        self.thread = threading.Thread(target=lambda: asyncio.run(self._serve(ready)), daemon=True)
        self.thread.start()
        assert ready.wait(5)

    async def _serve(self, ready: threading.Event) -> None:
        from websockets.asyncio.server import serve

        self.loop, self.done = asyncio.get_running_loop(), asyncio.Event()
        async with serve(self._client, "127.0.0.1", 0) as server:
            self.port = server.sockets[0].getsockname()[1]
            ready.set()
            await self.done.wait()

    def odom(self, rid: str) -> str:
        x, y, th = self.poses[rid]
        v, w = self.commands[rid]
        q = {"x": 0.0, "y": 0.0, "z": math.sin(th / 2), "w": math.cos(th / 2)}
        msg = {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "map"},
            "child_frame_id": f"{rid}/base_link",
            "pose": {"pose": {"position": {"x": x, "y": y, "z": 0.0}, "orientation": q}},
            "twist": {
                "twist": {"linear": {"x": v, "y": 0, "z": 0}, "angular": {"x": 0, "y": 0, "z": w}}
            },
        }
        return json.dumps({"op": "publish", "topic": f"/{rid}/odom", "msg": msg})

    async def _publish_odometry(self) -> None:
        from websockets.exceptions import ConnectionClosed

        for ws, topic in self.subscribers if self.odometry else ():
            try:
                await ws.send(self.odom(topic.split("/")[1]))
            except ConnectionClosed:  # that client has gone
                pass

    async def _client(self, ws) -> None:
        from websockets.exceptions import ConnectionClosed

        with contextlib.suppress(ConnectionClosed):  # a client that goes away just goes
            await self._serve_client(ws)

    async def _serve_client(self, ws) -> None:
        async for raw in ws:
            m = json.loads(raw)
            if m["op"] == "subscribe":
                self.subscribers.append((ws, m["topic"]))
                await self._publish_odometry()
            elif m["op"] == "publish":
                rid = m["topic"].split("/")[1]
                tw = m["msg"]["twist"]
                self.commands[rid] = Command(tw["linear"]["x"], tw["angular"]["z"])
                self.received[rid].append(self.commands[rid])
                self.fresh.add(rid)
                if self.fresh == set(self.poses):
                    self.fresh.clear()
                    for r, p in self.poses.items():
                        x, y, th = step(p, self.commands[r], self.dt)
                        self.poses[r] = Pose(x, y, wrap_angle(th))
                    await self._publish_odometry()

    def stop_odometry(self) -> None:
        self.odometry, self.odometry_stopped_at = False, time.monotonic()

    def close(self) -> None:
        if not self.thread.is_alive():
            return
        self.loop.call_soon_threadsafe(self.done.set)
        self.thread.join(5)


@pytest.fixture()
def s2():
    sc = open_scenario("s2")
    server = FakeRosbridge(sc)
    yield sc, server
    server.close()


def test_bridge_drives_s2_to_success_under_situation_aware(s2):
    """Odometry in, filtered commands out, until both robots are at their goals; then zeros."""
    sc, server = s2
    bridge = Bridge(Link(sc, open_rules("situation_aware")), f"ws://127.0.0.1:{server.port}")
    try:
        out = bridge.run(period_s=0.01)
    finally:
        bridge.close()
    assert out.reason == "every robot is at its goal" and not out.safe_stop
    tol = sc.spec.controller.goal_tolerance_m + 0.01
    for r in sc.spec.robots:
        assert math.dist(server.poses[r.id][:2], r.goal) < tol
    assert all(cmds[-1] == STOP for cmds in server.received.values())


def test_stale_odometry_stops_every_robot_within_the_limit(s2):
    """Odometry stops arriving: the bridge sends zeros to both robots once it is too old."""
    sc, server = s2
    bridge = Bridge(
        Link(sc, open_rules("situation_aware")), f"ws://127.0.0.1:{server.port}", stale_s=0.2
    )

    def kill_after_20(step) -> None:
        if bridge.link.ticks == 20:
            server.stop_odometry()

    try:
        out = bridge.run(period_s=0.01, on_step=kill_after_20)
    finally:
        bridge.close()
    assert out.safe_stop and out.reason.startswith("stale odometry: r1's is")
    assert max(out.odom_age_s.values()) <= 0.2 + 0.05  # one control period past the limit
    moving_before = [cmds[19] for cmds in server.received.values()]
    assert any(c != STOP for c in moving_before)
    assert all(cmds[-1] == STOP for cmds in server.received.values())


@pytest.mark.parametrize("interrupt", [KeyboardInterrupt, RuntimeError])
def test_ctrl_c_or_an_error_sends_zeros_to_every_robot(s2, interrupt):
    """Ctrl-C or an exception mid-run: every robot's last command is zero, then it propagates."""
    sc, server = s2
    bridge = Bridge(Link(sc, open_rules("situation_aware")), f"ws://127.0.0.1:{server.port}")

    def stop_at_10(step) -> None:
        if bridge.link.ticks == 10:
            raise interrupt()

    with pytest.raises(interrupt):
        bridge.run(period_s=0.01, on_step=stop_at_10)
    bridge.close()  # returns once the connection has closed, after the zeros
    assert any(c != STOP for cmds in server.received.values() for c in cmds)
    assert all(cmds[-1] == STOP for cmds in server.received.values())


def test_lost_connection_ends_the_bridge(s2):
    """The server goes away: the bridge says so instead of carrying on."""
    sc, server = s2
    bridge = Bridge(Link(sc, open_rules("situation_aware")), f"ws://127.0.0.1:{server.port}")

    def close_after_5(step) -> None:
        if bridge.link.ticks == 5:
            server.close()

    try:
        out = bridge.run(period_s=0.01, on_step=close_after_5)
    finally:
        bridge.close()
    assert out.safe_stop and out.reason.startswith("lost the connection")


def test_no_server_is_one_line():
    """Nothing listening: a one-line error naming the URL."""
    import socket

    from sa_rules.errors import SaRulesError

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    sc = open_scenario("s2")
    with pytest.raises(SaRulesError, match="no rosbridge server answered at ws://127.0.0.1:"):
        Bridge(
            Link(sc, open_rules("situation_aware")), f"ws://127.0.0.1:{port}", connect_timeout_s=0.5
        )


def test_link_never_returns_an_unfiltered_command():
    """Driving two robots head-on: the link's commands are the filter's, stops included."""
    sc, rs = open_scenario("s1"), open_rules("independent")
    link = Link(sc, rs)
    s = link.step(
        {"r1": Observation(Pose(1.5, 2.0, 0.0)), "r2": Observation(Pose(1.9, 2.0, math.pi))}
    )
    assert s.commands == {rid: v.command for rid, v in s.tick.verdicts.items()}
    assert s.commands["r1"] == STOP and s.tick.verdicts["r1"].intervened


def test_bridge_command_ends_when_the_robots_are_at_their_goals(s2):
    """`sa-rules bridge`: connects, prints decisions, and ends once every robot has arrived."""
    from click.testing import CliRunner

    from cli.main import main

    sc, server = s2
    server.poses = {r.id: Pose(*r.goal, 0.0) for r in sc.spec.robots}
    url = f"ws://127.0.0.1:{server.port}"
    res = CliRunner().invoke(
        main, ["bridge", "--rosbridge", url, "--site", "s2", "-r", "situation_aware"]
    )
    assert res.exit_code == 0, res.output
    assert f"connected to {url}" in res.output and "done after 2 ticks" in res.output
