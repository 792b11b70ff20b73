"""Replay a robot log: what the rules would have decided, tick by tick, without a simulator.

Each robot's odometry (and, when mapped, its recorded cmd_vel, arm state and load) is read
from a rosbag2 — a directory or a bare ``.mcap``/``.db3`` — by header stamp, put into the
site's map frame (a fixed offset from the topic map, or ``map → <odom frame>`` from ``/tf``),
and resampled onto the control grid by zero-order hold over the span every robot covers; the
age of the sample each tick used is kept. A :class:`~interop.link.Link` then decides on it.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from interop.link import Link, Observation, Step
from interop.messages import ODOMETRY, STRING, TF, TWIST, TWIST_STAMPED, typestore, yaw_of
from sa_rules.common import ArmState
from sa_rules.errors import SaRulesError, did_you_mean
from sa_rules.geometry import wrap_angle
from sa_rules.loading import read_yaml, validate
from sa_rules.motion import Command, Pose
from sa_rules.rules import RuleSet
from sa_rules.safety import filter_command
from sim.scenario import Scenario

LOAD_TYPES = {
    f"std_msgs/msg/{t}"
    for t in ("Bool", "Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32", "UInt64",
              "Float32", "Float64")
}  # fmt: skip
KINDS = {  # field of the topic map → message types accepted
    "odom": {ODOMETRY},
    "cmd_vel": {TWIST, TWIST_STAMPED},
    "arm": {STRING},
    "load": LOAD_TYPES,
    "tf": {TF},
}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RobotTopics(_Strict):
    """Which topics of the log are this robot's."""

    odom: str = Field(description="nav_msgs/msg/Odometry.")
    cmd_vel: str | None = Field(None, description="The recorded command (Twist or TwistStamped).")
    arm: str | None = Field(None, description="std_msgs/msg/String holding an arm state.")
    load: str | None = Field(None, description="std_msgs Bool, integer or float: loaded when ≠ 0.")
    offset: tuple[float, float, float] | None = Field(
        None,
        description="The odometry frame in the map: [x_m, y_m, yaw_deg]. Default: the identity "
        "for odometry in 'map', else map → <odom frame> from the tf topic.",
    )


class TopicMap(_Strict):
    """A topic map file: which topic is which robot and field."""

    robots: dict[str, RobotTopics]
    tf: str = "/tf"


def load_topic_map(path: str | Path, scenario: Scenario) -> TopicMap:
    doc = read_yaml(path)
    tmap = validate(TopicMap, doc)
    ids = [r.id for r in scenario.spec.robots]
    for rid in tmap.robots:
        if rid not in ids:
            raise doc.error(
                ("robots", rid),
                f"no robot '{rid}' in {scenario.name}{did_you_mean(rid, ids)}; its robots: {', '.join(ids)}",
            )
    missing = [rid for rid in ids if rid not in tmap.robots]
    if missing:
        raise doc.error(
            ("robots",), f"no topics for {', '.join(missing)} (the site's robots: {', '.join(ids)})"
        )
    return tmap


def default_topic_map(scenario: Scenario, topics: set[str]) -> TopicMap:
    """``/<id>/odom`` per robot, with ``cmd_vel``, ``arm_state`` and ``load`` where recorded."""
    robots = {}
    for r in scenario.spec.robots:
        t = {"odom": f"/{r.id}/odom"}
        for key, name in (("cmd_vel", "cmd_vel"), ("arm", "arm_state"), ("load", "load")):
            if f"/{r.id}/{name}" in topics:
                t[key] = f"/{r.id}/{name}"
        robots[r.id] = RobotTopics(**t)
    return TopicMap(robots=robots)


def _yaw(q: Any) -> float:
    if q.x == 0.0 and q.y == 0.0:
        return yaw_of(q.z, q.w)
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _stamp(msg: Any, bag_ns: int) -> int:
    h = getattr(msg, "header", None)
    return bag_ns if h is None else h.stamp.sec * 10**9 + h.stamp.nanosec


@dataclass
class Series:
    """Samples of one quantity, in stamp order."""

    stamps: list[int] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)

    def at(self, t_ns: int) -> tuple[Any, int] | None:
        """The latest sample at or before ``t_ns`` and its age (ns), if any."""
        i = bisect_right(self.stamps, t_ns) - 1
        return None if i < 0 else (self.values[i], t_ns - self.stamps[i])

    def sort(self) -> None:
        if any(a > b for a, b in zip(self.stamps, self.stamps[1:], strict=False)):
            pairs = sorted(zip(self.stamps, self.values, strict=True), key=lambda p: p[0])
            self.stamps, self.values = [p[0] for p in pairs], [p[1] for p in pairs]


@dataclass
class Recording:
    """What the log holds for each robot, in the map frame."""

    odom: dict[str, Series]
    cmd_vel: dict[str, Series]
    arm: dict[str, Series]
    load: dict[str, Series]


def read_bag(path: Path, scenario: Scenario, topic_map: Path | None = None) -> Recording:
    """Read the mapped topics of ``path``; every problem is one line naming the bag."""
    bag = str(path)
    ts = typestore()  # raises the missing-extra error
    from rosbags.rosbag2 import Reader

    try:
        # The mapped topics' types are standard messages, the same in Humble and Jazzy: they
        # are decoded with the Jazzy store (checked against the bag's type hashes where it has
        # them), without compiling every definition the bag embeds.
        with Reader(path) as r:
            conns: dict[str, list] = {}
            for c in r.connections:
                conns.setdefault(c.topic, []).append(c)
            tmap = (
                default_topic_map(scenario, set(conns))
                if topic_map is None
                else load_topic_map(topic_map, scenario)
            )
            wanted: dict[str, str] = {}  # topic → kind
            for t in tmap.robots.values():
                for kind in ("odom", "cmd_vel", "arm", "load"):
                    topic = getattr(t, kind)
                    if topic is not None:
                        wanted[topic] = kind
            for topic, kind in wanted.items():
                if topic not in conns:
                    have = ", ".join(sorted(conns)) or "none"
                    raise SaRulesError(
                        f"not in the bag{did_you_mean(topic, list(conns))}; its topics: {have}",
                        file=bag,
                        field=topic,
                    )
                for c in conns[topic]:
                    if c.msgtype not in KINDS[kind]:
                        raise SaRulesError(
                            f"unknown message type '{c.msgtype}' for {kind} (expected {' or '.join(sorted(KINDS[kind]))})",
                            file=bag,
                            field=topic,
                        )
                    if (
                        c.digest
                        and c.digest.startswith("RIHS01_")
                        and c.digest != ts.hash_rihs01(c.msgtype)
                    ):
                        raise SaRulesError(
                            f"'{c.msgtype}' differs from the ROS 2 standard definition (type hash {c.digest})",
                            file=bag,
                            field=topic,
                        )
            use_tf = tmap.tf in conns and any(t.offset is None for t in tmap.robots.values())
            if use_tf:
                wanted[tmap.tf] = "tf"
            raw: dict[str, Series] = {topic: Series() for topic in wanted}
            odom_frames: dict[str, set[str]] = {t: set() for t, k in wanted.items() if k == "odom"}
            tf: dict[str, Series] = {}
            selected = [
                c for t in wanted for c in conns.get(t, []) if c.msgtype in KINDS[wanted[t]]
            ]
            for c, t_ns, data in r.messages(connections=selected):
                msg = ts.deserialize_cdr(data, c.msgtype)
                kind, s = wanted[c.topic], raw[c.topic]
                if kind == "tf":
                    for tr in msg.transforms:
                        if tr.header.frame_id.lstrip("/") == "map":
                            v, q = tr.transform.translation, tr.transform.rotation
                            ser = tf.setdefault(tr.child_frame_id.lstrip("/"), Series())
                            ser.stamps.append(_stamp(tr, t_ns))
                            ser.values.append((v.x, v.y, _yaw(q)))
                    continue
                s.stamps.append(_stamp(msg, t_ns))
                if kind == "odom":
                    p, tw = msg.pose.pose, msg.twist.twist
                    frame = msg.header.frame_id.lstrip("/")
                    odom_frames[c.topic].add(frame)
                    s.values.append((frame, p.position.x, p.position.y, _yaw(p.orientation),
                                     tw.linear.x, tw.angular.z))  # fmt: skip
                elif kind == "cmd_vel":
                    tw = msg.twist if c.msgtype == TWIST_STAMPED else msg
                    s.values.append(Command(tw.linear.x, tw.angular.z))
                elif kind == "arm":
                    try:
                        s.values.append(ArmState(msg.data))
                    except ValueError:
                        states = ", ".join(a.value for a in ArmState)
                        raise SaRulesError(
                            f"unknown arm state '{msg.data}' (expected one of {states})",
                            file=bag,
                            field=c.topic,
                        ) from None
                else:
                    s.values.append(1 if msg.data else 0)
    except SaRulesError:
        raise
    except FileNotFoundError:
        raise SaRulesError(
            "no such bag (a rosbag2 directory, .mcap or .db3)", file=bag, field="bag"
        ) from None
    except Exception as exc:  # rosbags, sqlite3, zstd and CDR errors alike: an unreadable bag
        raise SaRulesError(
            f"cannot be read ({type(exc).__name__}: {exc})", file=bag, field="bag"
        ) from None
    for s in [*raw.values(), *tf.values()]:
        s.sort()
    rec = Recording({}, {}, {}, {})
    for rid, t in tmap.robots.items():
        series = raw[t.odom]
        if not series.stamps:
            raise SaRulesError(f"no messages for {rid}", file=bag, field=t.odom)
        rec.odom[rid] = _in_map(series, rid, t, tf, bag, tmap.tf)
        for kind in ("cmd_vel", "arm", "load"):
            topic = getattr(t, kind)
            if topic is not None:
                getattr(rec, kind)[rid] = raw[topic]
    return rec


def _in_map(
    s: Series, rid: str, t: RobotTopics, tf: dict[str, Series], bag: str, tf_topic: str
) -> Series:
    """Odometry samples as (Pose in the map frame, Command)."""
    out = Series(s.stamps, [])
    for stamp, (frame, x, y, th, v, w) in zip(s.stamps, s.values, strict=True):
        if t.offset is not None:
            ox, oy, oth = t.offset[0], t.offset[1], math.radians(t.offset[2])
        elif frame == "map":
            out.values.append((Pose(x, y, wrap_angle(th)), Command(v, w)))
            continue
        elif frame in tf:
            (ox, oy, oth), _ = tf[frame].at(stamp) or (tf[frame].values[0], 0)
        else:
            raise SaRulesError(
                f"{rid}'s odometry is in frame '{frame}' and there is no map → {frame} transform on "
                f"{tf_topic}: give offset: [x_m, y_m, yaw_deg] for {rid} in a topic map (--map)",
                file=bag,
                field=t.odom,
            )
        c, sn = math.cos(oth), math.sin(oth)
        pose = Pose(ox + c * x - sn * y, oy + sn * x + c * y, wrap_angle(th + oth))
        out.values.append((pose, Command(v, w)))
    return out


@dataclass(frozen=True)
class ReplayTick:
    step: Step
    ages_s: dict[str, float]
    """How old each robot's odometry sample was at this tick."""
    recorded: dict[str, Command | None]
    """The command each robot was executing (zero-order hold of cmd_vel), when recorded."""
    unsafe: dict[str, str | None]
    """The safety filter's objection to the recorded command, if it would have stopped it."""


def grid(rec: Recording, dt_s: float) -> tuple[int, int, int]:
    """(first tick's stamp, Δt, number of ticks): the span every robot's odometry covers."""
    start = max(s.stamps[0] for s in rec.odom.values())
    end = min(s.stamps[-1] for s in rec.odom.values())
    dt_ns = round(dt_s * 1e9)
    return start, dt_ns, max(0, (end - start) // dt_ns + 1)


def _held(series: dict[str, Series], rid: str, t_ns: int) -> Any:
    """The value the zero-order hold gives at ``t_ns`` (None: not recorded, or not yet)."""
    sample = series[rid].at(t_ns) if rid in series else None
    return None if sample is None else sample[0]


def replay(
    rec: Recording, scenario: Scenario, rules: RuleSet, *, explain: bool = True
) -> Iterator[ReplayTick]:
    """Decide at every tick of the grid, on the samples the zero-order hold gives."""
    site, dt = scenario.site, scenario.spec.dt_s
    start, dt_ns, n = grid(rec, dt)
    link = Link(scenario, rules, explain=explain)
    ids = link.ids
    for k in range(n):
        t_ns = start + k * dt_ns
        obs, ages, recorded = {}, {}, {}
        for rid in ids:
            (pose, vel), age = rec.odom[rid].at(t_ns)  # type: ignore[misc]
            obs[rid] = Observation(pose, vel, _held(rec.load, rid, t_ns), _held(rec.arm, rid, t_ns))
            ages[rid] = age / 1e9
            recorded[rid] = _held(rec.cmd_vel, rid, t_ns)
        s = link.step(obs, t_s=k * dt)
        unsafe: dict[str, str | None] = {}
        for rid in ids:
            mine = recorded[rid]
            if mine is None:
                unsafe[rid] = None
                continue
            others = [(o, obs[o].pose, recorded[o] or s.tick.requested[o]) for o in ids if o != rid]
            v = filter_command(obs[rid].pose, mine, others, site)
            unsafe[rid] = v.render() if v.intervened else None
        yield ReplayTick(s, ages, recorded, unsafe)


def entry_extras(rt: ReplayTick, rid: str) -> dict[str, Any]:
    """What a replay adds to a robot's explain entry."""
    rc = rt.recorded[rid]
    return {
        "odom_age_s": round(rt.ages_s[rid], 4),
        "recorded_command": None if rc is None else [round(c, 4) for c in rc],
        "recorded_unsafe": rt.unsafe[rid],
    }


class Summary:
    """Decisions per robot, predicted conflicts, and recorded commands the filter would stop."""

    def __init__(self, ids: list[str]) -> None:
        self.ticks = 0
        self.decisions: dict[str, Counter[str]] = {rid: Counter() for rid in ids}
        self.predicted: dict[str, Counter[str]] = {rid: Counter() for rid in ids}
        self.stopped = {rid: 0 for rid in ids}
        self.recorded = {rid: 0 for rid in ids}
        self.unsafe: dict[str, list[int]] = {rid: [] for rid in ids}
        self.ages: dict[str, list[float]] = {rid: [] for rid in ids}

    def add(self, rt: ReplayTick) -> None:
        self.ticks += 1
        t = rt.step.tick
        assert t.state.conflicts is not None
        for rid, e in t.evaluations.items():
            d = e.decision
            self.decisions[rid][f"{d.action.value} ← {d.rule or '(default action)'}"] += 1
            p = t.state.conflicts.robots[rid]
            for k in ("robot_conflict", "zone_conflict", "obstacle_conflict"):
                self.predicted[rid][k] += getattr(p, k)
            self.stopped[rid] += t.verdicts[rid].intervened
            self.recorded[rid] += rt.recorded[rid] is not None
            if rt.unsafe[rid] is not None:
                self.unsafe[rid].append(t.tick)
            self.ages[rid].append(rt.ages_s[rid])

    def as_dict(self) -> dict[str, Any]:
        return {
            "type": "summary",
            "ticks": self.ticks,
            "robots": {
                rid: {
                    "decisions": dict(self.decisions[rid].most_common()),
                    "predicted": dict(self.predicted[rid]),
                    "filter_stops": self.stopped[rid],
                    "recorded_command_ticks": self.recorded[rid],
                    "recorded_unsafe_ticks": len(self.unsafe[rid]),
                    "first_recorded_unsafe_tick": self.unsafe[rid][0] if self.unsafe[rid] else None,
                    "odom_age_s": {
                        "max": round(max(self.ages[rid], default=0.0), 4),
                        "mean": round(sum(self.ages[rid]) / max(1, len(self.ages[rid])), 4),
                    },
                }
                for rid in self.decisions
            },
        }
