"""A link to real robots through rosbridge (JSON over WebSocket), built on :class:`Link`.

The robot side runs ``ros2 launch rosbridge_server rosbridge_websocket_launch.xml``. The bridge
subscribes each robot's odometry and publishes its cmd_vel at the control rate. It stops — zero
commands to every robot, then a message saying why — when a robot's odometry is older than the
stale limit, when the connection drops (then nothing can be sent: the robots' own cmd_vel
timeout must stop them), on any exception and on Ctrl-C. It never publishes a command the
safety filter has not passed. Verified against a fake rosbridge server only, not on ROS.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlparse

from interop.link import Link, Observation, Step
from interop.messages import CMD_TYPES, ODOMETRY, TWIST
from interop.replay import TopicMap, default_topic_map
from sa_rules.errors import SaRulesError
from sa_rules.geometry import wrap_angle
from sa_rules.motion import STOP, Command, Pose

ROS_EXTRA = "needs the ros extra: pip install 'sa-rules[ros]'"


def yaw_of_dict(q: dict[str, float]) -> float:
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def observation(msg: dict[str, Any], offset: tuple[float, float, float] | None) -> Observation:
    """A rosbridge Odometry message (a dict) as an observation in the map frame."""
    p, tw = msg["pose"]["pose"], msg["twist"]["twist"]
    x, y, th = p["position"]["x"], p["position"]["y"], yaw_of_dict(p["orientation"])
    if offset is not None:
        ox, oy, oth = offset[0], offset[1], math.radians(offset[2])
        c, s = math.cos(oth), math.sin(oth)
        x, y, th = ox + c * x - s * y, oy + s * x + c * y, th + oth
    return Observation(Pose(x, y, wrap_angle(th)), Command(tw["linear"]["x"], tw["angular"]["z"]))


def twist_message(cmd: Command, msgtype: str, frame: str) -> dict[str, Any]:
    twist = {
        "linear": {"x": cmd.v, "y": 0.0, "z": 0.0},
        "angular": {"x": 0.0, "y": 0.0, "z": cmd.omega},
    }
    if msgtype == TWIST:
        return twist
    now = time.time_ns()
    stamp = {"sec": now // 10**9, "nanosec": now % 10**9}
    return {"header": {"stamp": stamp, "frame_id": frame}, "twist": twist}


@dataclass(frozen=True)
class Outcome:
    reason: str
    safe_stop: bool
    """True when the bridge stopped the robots because something was wrong."""
    ticks: int
    odom_age_s: dict[str, float]
    zeros_sent: bool
    """Whether the final zero commands could be sent (not after a lost connection)."""


class Bridge:
    """Drive the robots of ``link``'s scenario over a rosbridge connection at ``url``."""

    def __init__(
        self,
        link: Link,
        url: str,
        *,
        topic_map: TopicMap | None = None,
        cmd_type: str = "stamped",
        stale_s: float = 0.5,
        connect_timeout_s: float = 5.0,
    ) -> None:
        try:
            import roslibpy
        except ImportError:
            raise SaRulesError(ROS_EXTRA) from None
        u = urlparse(url)
        if u.scheme not in ("ws", "wss") or not u.hostname:
            raise SaRulesError(f"expected ws://HOST:PORT (got '{url}')", field="--rosbridge")
        self.link, self.stale_s, self.url = link, stale_s, url
        self.topics = topic_map or default_topic_map(link.scenario, set())
        self.msgtype = CMD_TYPES[cmd_type]
        self._roslibpy = roslibpy
        self.ros = roslibpy.Ros(host=u.hostname, port=u.port or 9090, is_secure=u.scheme == "wss")
        try:
            self.ros.run(timeout=connect_timeout_s)
        except Exception:
            self._stop_trying()
            raise SaRulesError(
                f"no rosbridge server answered at {url} within {connect_timeout_s:g} s",
                field="--rosbridge",
            ) from None
        self.latest: dict[str, tuple[float, Observation]] = {}
        self.problem: str | None = None
        self.publishers = {}
        self.subscribers = []
        for rid, t in self.topics.robots.items():
            sub = roslibpy.Topic(self.ros, t.odom, ODOMETRY)
            sub.subscribe(self._on_odom(rid, t.offset))
            self.subscribers.append(sub)
            pub = roslibpy.Topic(self.ros, t.cmd_vel or f"/{rid}/cmd_vel", self.msgtype)
            pub.advertise()
            self.publishers[rid] = pub

    def _on_odom(self, rid: str, offset: tuple | None) -> Callable[[dict], None]:
        def on(msg: dict) -> None:
            frame = msg.get("header", {}).get("frame_id", "").lstrip("/")
            if offset is None and frame != "map":
                self.problem = (
                    f"{rid}'s odometry is in frame '{frame}', not 'map': give its offset "
                    "[x_m, y_m, yaw_deg] in a topic map (--map)"
                )
                return
            self.latest[rid] = (time.monotonic(), observation(msg, offset))

        return on

    def publish(self, commands: dict[str, Command]) -> None:
        for rid, cmd in commands.items():
            frame = f"{rid}/base_link"
            self.publishers[rid].publish(
                self._roslibpy.Message(twist_message(cmd, self.msgtype, frame))
            )

    def stop_all(self) -> None:
        """Zero commands to every robot (when the connection still allows it)."""
        if self.ros.is_connected:
            self.publish({rid: STOP for rid in self.publishers})

    def _stop_trying(self) -> None:
        """roslibpy reconnects for ever after a failed or lost connection (with random
        back-off, in its event loop's thread): a bridge that has ended stays ended."""
        from twisted.internet import reactor

        reactor.callFromThread(self.ros.factory.stopTrying)

    def close(self, timeout_s: float = 2.0) -> None:
        """Unsubscribe and disconnect, waiting until the connection has closed: the close
        handshake comes after every message published before it (the final zeros)."""
        for t in self.subscribers:
            t.unsubscribe()
        for t in self.publishers.values():
            t.unadvertise()
        with contextlib.suppress(Exception):  # closing anyway
            self.ros.close()
        self._stop_trying()
        deadline = time.monotonic() + timeout_s
        while self.ros.is_connected and time.monotonic() < deadline:
            time.sleep(0.01)

    def run(
        self,
        *,
        period_s: float | None = None,
        first_odom_timeout_s: float = 5.0,
        on_step: Callable[[Step], None] | None = None,
    ) -> Outcome:
        """Control until every robot has arrived or something is wrong; always end with zeros.

        ``period_s``: the wall time between control steps (default: the scenario's Δt; tests
        run faster against a simulator that steps when it receives commands).
        """
        period = self.link.scenario.spec.dt_s if period_s is None else period_s
        ids = self.link.ids
        ages: dict[str, float] = {}
        try:
            deadline = time.monotonic() + first_odom_timeout_s
            while len(self.latest) < len(ids):
                if self.problem:
                    return self._stop(self.problem, ages)
                if time.monotonic() > deadline:
                    silent = [
                        f"{r} ({self.topics.robots[r].odom})" for r in ids if r not in self.latest
                    ]
                    return self._stop(
                        f"no odometry within {first_odom_timeout_s:g} s from {', '.join(silent)}",
                        ages,
                    )
                time.sleep(0.005)
            next_t = time.monotonic()
            while True:
                if not self.ros.is_connected:
                    return self._stop(
                        "lost the connection to rosbridge; no zero command could be sent, the robots' own cmd_vel timeout must stop them",
                        ages,
                    )
                if self.problem:
                    return self._stop(self.problem, ages)
                now = time.monotonic()
                latest = dict(self.latest)
                ages = {rid: now - latest[rid][0] for rid in ids}
                stale = [rid for rid in ids if ages[rid] > self.stale_s]
                if stale:
                    old = ", ".join(f"{rid}'s is {ages[rid]:.2f} s old" for rid in stale)
                    return self._stop(f"stale odometry: {old} (limit {self.stale_s:g} s)", ages)
                step = self.link.step({rid: latest[rid][1] for rid in ids})
                self.publish(step.commands)
                if on_step is not None:
                    on_step(step)
                if self.link.arrived:
                    return self._stop("every robot is at its goal", ages, safe_stop=False)
                next_t += period
                time.sleep(max(0.0, next_t - time.monotonic()))
        finally:  # an exception, Ctrl-C or a normal end: zeros to every robot, always
            self.stop_all()

    def _stop(self, reason: str, ages: dict[str, float], *, safe_stop: bool = True) -> Outcome:
        self.stop_all()
        return Outcome(reason, safe_stop, self.link.ticks, ages, self.ros.is_connected)
