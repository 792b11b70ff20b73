"""A site's work: stations, depots, lanes and the task stream of a shift (the file's part).

A shift site is a scenario file with ``stations:`` (named poses where a robot's arm works:
``sensing``, ``pick`` or ``place``, each for a dwell time), ``depots:`` (where the robots of a
fleet start and rest; robot ``rK`` is the K-th depot), optionally ``lanes:`` (a directed graph
the routes follow, as Open-RMF's nav graphs: nodes, one-way edges and two-way edges; stations
and depots are nodes of it too) and ``tasks:`` (a fixed list of station visits per robot, or a
generator: pick/place pairs drawn at random, arriving at a rate). The runtime that drives the
robots through their tasks is :mod:`sim.shift`.
"""

from __future__ import annotations

import heapq
import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, field_validator, model_validator

from sa_rules.text import RobotId, ZoneId

Point = tuple[float, float]
PHASES = ("sensing", "pick", "place")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Uniform(_Strict):
    """A dwell drawn uniformly from [a, b] seconds for each visit (the shift's generator)."""

    uniform: tuple[PositiveFloat, PositiveFloat]

    @model_validator(mode="after")
    def _ordered(self) -> Uniform:
        a, b = self.uniform
        if not a < b:
            raise ValueError(f"uniform: [a, b] needs a < b (got [{a:g}, {b:g}])")
        return self


class Station(_Strict):
    """A named pose where a robot stands while its arm works."""

    id: ZoneId = Field(description="Unique station id (letters, digits, '_' and '-').")
    at: Point = Field(description="Where the robot stands: [x, y] in metres.")
    phase: Literal["sensing", "pick", "place"] = Field(
        description="What the arm does here: sensing, pick (the robot is loaded after it) or "
        "place (unloaded after it)."
    )
    dwell_s: PositiveFloat | Uniform = Field(
        description="How long the arm works here, in seconds: a number, or {uniform: [a, b]}."
    )

    @field_validator("dwell_s", mode="before")
    @classmethod
    def _dwell(cls, value: Any) -> Any:
        """One message for either form (a union's errors name pydantic's internals)."""
        if isinstance(value, dict) and set(value) == {"uniform"}:
            u = value["uniform"]
            if not (isinstance(u, list) and len(u) == 2 and all(_seconds(v) for v in u)):
                raise ValueError(f"uniform: [a, b] needs two numbers > 0 (got {u!r})")
            if not u[0] < u[1]:
                raise ValueError(f"uniform: [a, b] needs a < b (got [{u[0]:g}, {u[1]:g}])")
            return Uniform(uniform=(float(u[0]), float(u[1])))
        if not _seconds(value):
            raise ValueError(
                f"expected seconds (a number > 0) or {{uniform: [a, b]}} (got {value!r})"
            )
        return float(value)


def _seconds(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and v > 0 and v < float("inf")


class Depot(_Strict):
    """Where a robot of the fleet starts its shift and rests while it has no task."""

    at: Point
    heading_deg: float = 0.0


class Lanes(_Strict):
    """The routes' graph: named nodes, one-way ``edges`` and ``two_way`` edges. Stations and
    depots (``depot1``, ``depot2``, ...) are nodes too; a route is the shortest way on it."""

    nodes: dict[ZoneId, Point] = {}
    edges: list[tuple[ZoneId, ZoneId]] = Field(
        [], description="One-way lanes [from, to], by node, station or depot id."
    )
    two_way: list[tuple[ZoneId, ZoneId]] = Field(
        [], description="Lanes driven both ways [a, b] (a station's spur, say)."
    )


class Generator(_Strict):
    """Tasks arriving at random: a Poisson stream of pick/place pairs."""

    rate_per_h: PositiveFloat = Field(description="Mean arrivals per hour (exponential gaps).")
    picks: list[ZoneId] = Field(
        [], description="The pick stations drawn from (empty: every pick station)."
    )
    places: list[ZoneId] = Field(
        [], description="The place stations drawn from (empty: every place station)."
    )
    via: list[ZoneId] = Field(
        [], description="Sensing stations a task visits first, in order, before its pick."
    )
    assign: Literal["nearest", "round_robin"] = Field(
        "nearest",
        description="nearest: the oldest waiting task goes to the idle robot nearest its "
        "first station (straight-line); round_robin: task k goes to robot k mod N.",
    )
    backlog: int = Field(
        0, ge=0, description="Tasks already waiting when the shift starts (drawn first)."
    )


class Tasks(_Strict):
    """A shift's task stream: ``fixed`` visits per robot (repeated), or a ``generator``."""

    fixed: dict[RobotId, list[list[ZoneId]]] | None = Field(
        None,
        description="Per robot id (r1, r2, ...): its tasks, each a list of station ids visited "
        "in order; repeated from the first when done.",
    )
    generator: Generator | None = None

    @model_validator(mode="after")
    def _one(self) -> Tasks:
        if (self.fixed is None) == (self.generator is None):
            raise ValueError("give either fixed (tasks per robot) or generator, not both")
        for rid, tasks in (self.fixed or {}).items():
            if not tasks or any(not t for t in tasks):
                raise ValueError(f"fixed.{rid}: give at least one task of at least one station")
        return self


def depot_id(k: int) -> str:
    """The node id of depot ``k`` (0-based): ``depot1``, ..."""
    return f"depot{k + 1}"


def robot_id(k: int) -> str:
    """The id of the fleet's robot ``k`` (0-based), which starts at depot ``k``: ``r1``, ..."""
    return f"r{k + 1}"


def ends(stations: list[Station], depots: list[Depot]) -> dict[str, Point]:
    """Where each station and depot stands, by node id (a depot's: ``depot1``, ...)."""
    out = {s.id: s.at for s in stations}
    out.update({depot_id(k): d.at for k, d in enumerate(depots)})
    return out


def lane_graph(lanes: Lanes, ends: dict[str, Point]) -> Graph:
    """The lanes as a graph over their nodes and ``ends`` (stations and depots), each two-way
    lane an edge each way."""
    edges = [*lanes.edges, *lanes.two_way, *((b, a) for a, b in lanes.two_way)]
    return Graph({**ends, **lanes.nodes}, edges)


class Graph:
    """The lanes as a directed graph with Euclidean edge lengths; shortest routes by Dijkstra."""

    def __init__(self, points: dict[str, Point], edges: list[tuple[str, str]]) -> None:
        self.points = points
        self.succ: dict[str, list[tuple[str, float]]] = {n: [] for n in points}
        for a, b in edges:
            self.succ[a].append((b, math.dist(points[a], points[b])))

    def reachable(self, a: str) -> set[str]:
        """Every node some way from ``a`` leads to (``a`` too)."""
        seen, todo = {a}, [a]
        while todo:
            for m, _ in self.succ[todo.pop()]:
                if m not in seen:
                    seen.add(m)
                    todo.append(m)
        return seen

    def nodes_between(self, a: str, b: str) -> list[str] | None:
        """The nodes from ``a`` (excluded) to ``b`` (included) on the shortest way, or None."""
        if a == b:
            return [b]
        dist = {a: 0.0}
        prev: dict[str, str] = {}
        heap = [(0.0, a)]
        while heap:
            d, n = heapq.heappop(heap)
            if n == b:
                break
            if d > dist[n]:
                continue
            for m, w in self.succ[n]:
                if d + w < dist.get(m, math.inf):
                    dist[m], prev[m] = d + w, n
                    heapq.heappush(heap, (d + w, m))
        if b not in dist:
            return None
        out = [b]
        while out[-1] != a:
            out.append(prev[out[-1]])
        return out[-2::-1]
