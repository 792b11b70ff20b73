"""The situation state S_t = {R, V, L, A, Z, O, C} and the observation O_i, as pydantic models.

Perception fills these every tick (with ``model_construct``: the inputs were validated when
the scenario loaded), projection adds C, comprehension reads them through :mod:`sa_rules.facts`.
Robots are keyed by id; nothing here assumes there are exactly two.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, NamedTuple, Self

from pydantic import BaseModel, ConfigDict, Field

from sa_rules.common import Action, ArmState, StationKind, TaskPhase
from sa_rules.geometry import Rect
from sa_rules.motion import Command, Pose

Point = tuple[float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    @classmethod
    def build(cls, values: dict[str, Any]) -> Self:
        """Make an instance from already-valid values, every field given, without validation.

        The hot path makes several of these per tick from values that were validated when the
        scenario loaded; ``model_construct`` costs more than the rest of the tick. The result
        equals ``model_validate`` of the same values (a test keeps it so). ``values`` becomes
        the instance's ``__dict__`` (a dict, not keywords: a keyword call costs a copy). Every
        field given, the fields set is every field: one set per model, shared by its instances
        (pydantic changes it only on an unfrozen model or a copy, which copies it first).
        """
        obj = _new(cls)
        _setattr(obj, "__dict__", values)
        fields = _EVERY_FIELD.get(cls)
        if fields is None:
            fields = _EVERY_FIELD[cls] = set(cls.model_fields)
        _set_fields_set(obj, fields)
        _set_extra(obj, None)
        _set_private(obj, None)
        return obj


# BaseModel's slots, set through their descriptors (a frozen model refuses __setattr__).
_new, _setattr = object.__new__, object.__setattr__
_set_fields_set = vars(BaseModel)["__pydantic_fields_set__"].__set__
_set_extra = vars(BaseModel)["__pydantic_extra__"].__set__
_set_private = vars(BaseModel)["__pydantic_private__"].__set__
_EVERY_FIELD: dict[type, set[str]] = {}


class TaskState(_Model):
    """A robot's task, as a shift's task executive reports it (none in a trial)."""

    phase: TaskPhase = Field(description="Where it is in its task.")
    time_in_phase_s: float = Field(ge=0, description="How long it has been in that phase.")
    tasks_done: int = Field(ge=0, description="Tasks it has completed so far.")
    station: StationKind = Field(
        description="What its task's next station is for (the one it drives to, works at or "
        "waits for): sensing, pick or place; none without a task."
    )


NO_TASK = TaskState.build(
    {"phase": TaskPhase.NONE, "time_in_phase_s": 0.0, "tasks_done": 0, "station": StationKind.NONE}
)
"""The task state of a robot that has none (every trial's)."""


class RobotObservation(_Model):
    """O_i = {R_i, V_i, L_i, A_i, G_i, P_i} plus the task facts a rule needs."""

    id: str
    index: int = Field(description="1-based order of the robot in the scenario ('robot 1').")
    pose: Pose = Field(description="R_i = (x, y, θ) in metres and radians.")
    velocity: Command = Field(description="V_i = (v, ω): the command executed last tick.")
    load: int = Field(description="L_i: 1 if loaded, else 0.")
    arm: ArmState = Field(description="A_i: manipulator state.")
    urgency: float = Field(description="Q_i: task urgency, from the scenario.")
    goal: Point = Field(description="G_i: the current goal.")
    waypoints: list[Point] = Field(description="P_i: the remaining active waypoint sequence.")
    on_recovery: bool = Field(description="Whether the active sequence is the recovery path.")
    has_recovery: bool = Field(
        description="Whether the robot has a recovery path: the scenario's, or a detour planned "
        "around the obstacles blocking its route."
    )
    at_goal: bool
    action: Action = Field(description="The action the robot executed last tick.")
    task: TaskState = Field(NO_TASK, description="Its task (a shift's; none in a trial).")

    @classmethod
    def build(cls, values: dict[str, Any]) -> Self:
        """As :meth:`_Model.build`; ``task`` may be left out (a trial's robot has none)."""
        if "task" not in values:
            values["task"] = NO_TASK
        return super().build(values)


class ZoneState(_Model):
    """Z: one shared zone, from the robots' poses and routes (the paper's rectangle test)."""

    id: str = Field("zone", description="The zone's id (the one-zone form: 'zone').")
    occupied: bool
    inside: list[str] = Field(description="Ids of the robots inside the zone.")
    approaching: list[str] = Field(
        description="Ids of robots outside the zone, within its approach distance, whose "
        "remaining route enters it (of several zones: first)."
    )
    on_route: list[str] = Field(description="Ids of robots whose remaining route enters the zone.")
    distance_m: dict[str, float] = Field(description="D_i: distance of each robot to the zone.")
    capacity: int = Field(1, description="How many robots the zone admits at once.")


class ObstacleState(_Model):
    """O: which obstacle boxes (inflated by the footprint) lie on each robot's remaining route,
    and which robots each robot would be an obstacle to once parked at its goal."""

    on_route: dict[str, list[int]]
    parked_in_way: dict[str, list[str]] = Field(
        default_factory=dict,
        description="Per robot approaching the zone: the other robots still driving whose "
        "remaining route enters the zone while this robot's goal lies inside it, or passes "
        "within d_min + PARKING_MARGIN_M of its goal (robots with none are left out).",
    )


class RobotProjection(_Model):
    """What the short-horizon prediction of one robot's requested motion found."""

    robot_conflict: bool = Field(
        description="Predicted distance to another robot below d_min, closing."
    )
    conflicts_with: list[str] = Field(
        description="Ids of the robots of robot_conflict and standing_conflict, in scenario order."
    )
    standing_conflict: bool = Field(
        description="The requested motion closes within d_min of where another robot stands "
        "now (the safety filter's other outcome: that robot stopped)."
    )
    min_distance_m: float = Field(description="Smallest predicted distance to another robot.")
    obstacle_conflict: bool = Field(description="Predicted entry into an inflated obstacle box.")
    zone_conflict: bool = Field(description="Predicted simultaneous occupancy of the shared zone.")
    cost: float = Field(description="C_i: the number of predicted conflicts (0–3).")


class ConflictState(_Model):
    """C: the projection of every robot over the horizon."""

    horizon_s: float
    robots: dict[str, RobotProjection]


class WaitEdge(NamedTuple):
    """One edge of the wait-for graph: ``waiter`` was held last tick because of ``holder``."""

    waiter: str
    holder: str
    cause: str
    """The rule that held it (its id) or ``safety filter``."""


class Deadlock(NamedTuple):
    members: tuple[str, ...]
    """In scenario order."""
    kind: str
    """``cycle`` (every member held by the next) or ``no progress`` (every robot still driving,
    for the deadlock time)."""
    since_s: float


class LivenessState(_Model):
    """Who waits for whom: the wait-for graph of the last tick and the deadlocks in it."""

    edges: list[WaitEdge] = Field(description="Who was held by whom, and by which rule.")
    held_s: dict[str, float] = Field(
        description="How long each robot has been held without a break (waiting, yielding or "
        "stopped by the safety filter)."
    )
    deadlocks: list[Deadlock] = Field(description="The deadlocks detected, oldest first.")
    holders: dict[str, list[str]] = Field(
        default_factory=dict, description="Per robot held by others: who holds it (from edges)."
    )
    blocking: dict[str, int] = Field(
        default_factory=dict, description="Per robot holding others: how many (from edges)."
    )
    membership: dict[str, Deadlock] = Field(
        default_factory=dict, description="Per robot in a deadlock: the first one it is in."
    )


class SituationState(_Model):
    """S_t. With several shared zones, ``zones`` holds each one's state, ``robot_zone`` each
    robot's zone (the one it is in, else the first its remaining route enters, else the
    nearest) and ``chains`` the zones each robot cannot stop between after that one; ``zone``
    is then the first zone's state."""

    t_s: float
    robots: dict[str, RobotObservation]
    zone: ZoneState
    obstacles: ObstacleState
    conflicts: ConflictState | None = None
    liveness: LivenessState | None = None
    zones: dict[str, ZoneState] | None = None
    robot_zone: dict[str, ZoneState] | None = None
    chains: dict[str, tuple[str, ...]] | None = None


class SiteZone(NamedTuple):
    """One shared zone of a site: an axis-aligned rectangle with its own admission queue."""

    id: str
    rect: Rect
    approach_m: float
    capacity: int


@dataclass(frozen=True)
class Site:
    """What every robot knows of the workspace: the map the engine reasons over.

    Built by the scenario loader; validated there.
    """

    zone: Rect
    approach_m: float
    obstacles: tuple[Rect, ...]
    footprint_radius_m: float
    d_min_m: float
    horizon_s: float
    dt_s: float
    workspace: Rect | None = None
    """The walls: the safety filter keeps every footprint inside (None: no walls)."""
    zone_capacity: int = 1
    """How many robots the shared zone admits at once."""
    parks_in_way: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Per robot: the robots whose whole default route (from their start) its goal lies within
    d_min + PARKING_MARGIN_M of — whom it would block, parked, even after they backed off."""
    zones: tuple[SiteZone, ...] = ()
    """Every shared zone, in the scenario's order; empty: the one zone above (id ``zone``).
    With more than one, ``zone``, ``approach_m`` and ``zone_capacity`` are the first one's."""

    @cached_property
    def shared_zones(self) -> tuple[SiteZone, ...]:
        return self.zones or (SiteZone("zone", self.zone, self.approach_m, self.zone_capacity),)

    @cached_property
    def zone_rects(self) -> tuple[Rect, ...]:
        """Each shared zone's rectangle, in order."""
        return tuple(z.rect for z in self.shared_zones)

    @cached_property
    def multi_zone(self) -> bool:
        """More than one shared zone: perception and the queue work per zone."""
        return len(self.shared_zones) > 1

    @cached_property
    def link_m(self) -> float:
        """Two zones a route enters one after the other are chained when it leaves the first
        less than this before it enters the second: the robot's body (two footprint radii)
        does not fit between them, so it cannot wait there without blocking one."""
        return 2.0 * self.footprint_radius_m

    def zone_at(self, x: float, y: float) -> int:
        """The index of the shared zone the point is inside, or -1 (zones do not overlap)."""
        for k, z in enumerate(self.shared_zones):
            r = z.rect
            if r.xmin <= x <= r.xmax and r.ymin <= y <= r.ymax:
                return k
        return -1

    @cached_property
    def inflated_obstacles(self) -> tuple[Rect, ...]:
        return tuple(o.inflated(self.footprint_radius_m) for o in self.obstacles)

    @cached_property
    def free_space(self) -> Rect | None:
        """Where a robot's centre may be: the workspace shrunk by the footprint radius."""
        return None if self.workspace is None else self.workspace.inflated(-self.footprint_radius_m)

    @cached_property
    def horizon_steps(self) -> int:
        return max(1, round(self.horizon_s / self.dt_s))
