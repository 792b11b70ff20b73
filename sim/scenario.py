"""Scenario files (``scenarios/*.yaml``): the model, its validation, and the site it implies."""

from __future__ import annotations

import math
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator

from sa_rules.common import ArmState
from sa_rules.errors import SaRulesError
from sa_rules.geometry import Rect, distance_to_polyline, distance_to_rect, inside
from sa_rules.loading import Located, Path_, expect_kind, parse_yaml, read_yaml, validate
from sa_rules.perception import PARKING_MARGIN_M
from sa_rules.state import Site
from sa_rules.text import Description, RobotId, ScenarioName, Title

Point = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Workspace(_Strict):
    x_m: tuple[float, float] = (0.0, 4.0)
    y_m: tuple[float, float] = (0.0, 4.0)

    @model_validator(mode="after")
    def _ordered(self) -> Workspace:
        if not (self.x_m[0] < self.x_m[1] and self.y_m[0] < self.y_m[1]):
            raise ValueError(
                f"bounds must be [min, max] with min < max (got x {list(self.x_m)}, y {list(self.y_m)})"
            )
        return self

    @property
    def rect(self) -> Rect:
        return Rect(self.x_m[0], self.y_m[0], self.x_m[1], self.y_m[1])


class Box(_Strict):
    """An axis-aligned rectangle given by its centre, length (along x) and width (along y)."""

    center: Point
    length_m: PositiveFloat
    width_m: PositiveFloat

    @property
    def rect(self) -> Rect:
        return Rect.centered(self.center[0], self.center[1], self.length_m, self.width_m)


class Zone(Box):
    approach_m: PositiveFloat = Field(
        1.0,
        description="A robot within this distance whose route enters the zone is 'approaching'.",
    )
    capacity: int = Field(
        1, ge=1, description="How many robots the zone admits at once (its admission queue)."
    )


class StartPose(_Strict):
    x_m: float
    y_m: float
    heading_deg: float = 0.0


class Controller(_Strict):
    """The waypoint tracker of the paper (eqs. 9–12)."""

    k_v: PositiveFloat = Field(1.0, description="Linear gain: v = clip(k_v e_d, 0, v_max).")
    k_omega: PositiveFloat = Field(2.0, description="Angular gain: ω = clip(k_ω e_θ, ±ω_max).")
    v_max_mps: PositiveFloat = 0.25
    omega_max_radps: PositiveFloat = 1.0
    heading_slowdown_rad: PositiveFloat = Field(
        0.5, description="Above this heading error the linear velocity is scaled down."
    )
    slowdown_factor: float = Field(0.2, ge=0.0, le=1.0)
    waypoint_tolerance_m: PositiveFloat = 0.08
    goal_tolerance_m: PositiveFloat = 0.05


class Perturbation(_Strict):
    """Seeded initial-pose noise: uniform in ±position_m (x and y) and ±heading_rad."""

    position_m: float = Field(0.02, ge=0.0)
    heading_rad: float = Field(0.02, ge=0.0)


class RobotSpec(_Strict):
    id: RobotId = Field(
        description="Unique id: at most 64 letters, digits, '_' and '-' (shown in every table)."
    )
    start: StartPose
    goal: Point
    waypoints: list[Point] = Field(
        min_length=1,
        description="Default waypoint sequence P_i^default; it is completed with the goal.",
    )
    waiting_point: Point | None = None
    recovery_path: list[Point] | None = Field(None, min_length=1)
    load: int = Field(0, ge=0, le=1)
    arm: ArmState = ArmState.SAFE_LOCOMOTION
    urgency: float = Field(0.5, ge=0.0, le=1.0)

    @property
    def default_path(self) -> list[Point]:
        return _ending_at(self.waypoints, self.goal)

    @property
    def recovery(self) -> list[Point] | None:
        return _ending_at(self.recovery_path, self.goal) if self.recovery_path else None


def _ending_at(points: list[Point], goal: Point) -> list[Point]:
    pts = [(x, y) for x, y in points]  # validated 2-tuples (a list from code works too)
    gx, gy = goal
    return pts if math.dist(pts[-1], goal) < 1e-9 else [*pts, (gx, gy)]


class ScenarioFile(_Strict):
    """A scenario file."""

    name: ScenarioName = Field(
        description="Unique name: at most 64 lower-case letters, digits and '_'."
    )
    title: Title = Field(description="One line of at most 120 characters, no control characters.")
    description: Description = Field("", description="Free text, at most 2000 characters.")
    workspace: Workspace = Field(default_factory=Workspace)
    dt_s: PositiveFloat = Field(0.1, description="Control and integration step.")
    timeout_s: PositiveFloat
    d_min_m: PositiveFloat = Field(description="Minimum allowed centre-to-centre separation.")
    horizon_s: PositiveFloat = Field(description="Projection and safety-filter horizon.")
    footprint_radius_m: PositiveFloat = Field(
        0.2, description="Robot footprint radius; inflates obstacles."
    )
    deadlock_s: PositiveFloat = Field(
        10.0,
        description="A trial is deadlocked once no robot has made progress (its remaining route "
        "shorter by 5 cm than ever before) for this long while not every robot has arrived.",
    )
    stop_hold_s: PositiveFloat = Field(
        0.585,
        description="Safety stops as the paper counts them: a stop is issued when the filter "
        "begins replacing a robot's command and again every stop_hold_s it goes on doing so. "
        "Fitted to the paper's three stopping cells of Table I; it changes no motion.",
    )
    perturbation: Perturbation = Field(default_factory=Perturbation)
    controller: Controller = Field(default_factory=Controller)
    zone: Zone
    obstacles: list[Box] = []
    robots: list[RobotSpec] = Field(min_length=2)


class Scenario:
    """A validated scenario and the site map it gives the engine."""

    def __init__(self, spec: ScenarioFile, source: str, sha256: str) -> None:
        self.spec = spec
        self.source = source
        self.sha256 = sha256
        self.site = Site(
            zone=spec.zone.rect,
            approach_m=spec.zone.approach_m,
            obstacles=tuple(o.rect for o in spec.obstacles),
            footprint_radius_m=spec.footprint_radius_m,
            d_min_m=spec.d_min_m,
            horizon_s=spec.horizon_s,
            dt_s=spec.dt_s,
            workspace=spec.workspace.rect,
            zone_capacity=spec.zone.capacity,
            parks_in_way=_parks_in_way(spec),
        )

    @property
    def name(self) -> str:
        return self.spec.name


def _parks_in_way(spec: ScenarioFile) -> dict[str, tuple[str, ...]]:
    """Per robot, the robots whose default route from their start passes within
    d_min + PARKING_MARGIN_M of its goal."""
    reach = spec.d_min_m + PARKING_MARGIN_M
    routes = {r.id: [(r.start.x_m, r.start.y_m), *r.default_path] for r in spec.robots}
    out = {}
    for r in spec.robots:
        way = tuple(
            o.id
            for o in spec.robots
            if o is not r and distance_to_polyline(*r.goal, routes[o.id]) < reach
        )
        if way:
            out[r.id] = way
    return out


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file; problems raise a located SaRulesError."""
    return _build(read_yaml(path))


def parse_scenario(text: str, file: str = "<string>") -> Scenario:
    return _build(parse_yaml(text, file))


def scenario_from_mapping(data: dict, file: str) -> Scenario:
    """A scenario from an already parsed mapping (a sampled or shrunk layout): the same
    validation as a file's, with no line numbers to report."""
    return _build(Located(data, {}, file, ""))


def _build(doc: Located) -> Scenario:
    expect_kind(doc, "scenario")
    spec = validate(ScenarioFile, doc)
    problems = geometry_problems(spec, doc)
    if problems:
        raise problems[0]
    return Scenario(spec, doc.file, doc.sha256)


def geometry_problems(spec: ScenarioFile, doc: Located) -> list[SaRulesError]:
    """Every layout problem that cannot work, each naming the field that is wrong."""
    problems: list[SaRulesError] = []
    ws = spec.workspace.rect
    bounds = f"[{ws.xmin:g}, {ws.xmax:g}] × [{ws.ymin:g}, {ws.ymax:g}]"

    free = ws.inflated(-spec.footprint_radius_m)

    def in_ws(path: tuple, p: Point) -> None:
        if not inside(p[0], p[1], ws):
            problems.append(
                doc.error(path, f"must lie inside the workspace {bounds} (got {list(p)})")
            )
        elif not inside(p[0], p[1], free):
            problems.append(
                doc.error(
                    path,
                    f"must lie at least footprint_radius_m = {spec.footprint_radius_m:g} m from the "
                    f"workspace walls (got {list(p)})",
                )
            )

    if spec.dt_s > spec.horizon_s:
        problems.append(
            doc.error(
                ("dt_s",), f"must not exceed horizon_s = {spec.horizon_s:g} (got {spec.dt_s:g})"
            )
        )
    if spec.dt_s >= spec.timeout_s:
        problems.append(
            doc.error(
                ("dt_s",),
                f"must be shorter than timeout_s = {spec.timeout_s:g} (got {spec.dt_s:g})",
            )
        )
    z = spec.zone.rect
    if not (ws.xmin <= z.xmin and z.xmax <= ws.xmax and ws.ymin <= z.ymin and z.ymax <= ws.ymax):
        problems.append(doc.error(("zone",), f"the zone must lie inside the workspace {bounds}"))
    seen: dict[str, int] = {}
    boxes = [o.rect.inflated(spec.footprint_radius_m) for o in spec.obstacles]
    for i, r in enumerate(spec.robots):
        if r.id in seen:
            problems.append(
                doc.error(
                    ("robots", i, "id"),
                    f"duplicate robot id '{r.id}' (first used by robots[{seen[r.id]}])",
                )
            )
        seen.setdefault(r.id, i)
        start = (r.start.x_m, r.start.y_m)
        in_ws(("robots", i, "start"), start)
        in_ws(("robots", i, "goal"), r.goal)
        for j, p in enumerate(r.waypoints):
            in_ws(("robots", i, "waypoints", j), p)
        for j, p in enumerate(r.recovery_path or []):
            in_ws(("robots", i, "recovery_path", j), p)
        if r.waiting_point is not None:
            in_ws(("robots", i, "waiting_point"), r.waiting_point)
            if distance_to_rect(*r.waiting_point, z) == 0.0:
                problems.append(
                    doc.error(
                        ("robots", i, "waiting_point"),
                        f"must lie outside the shared zone (got {list(r.waiting_point)})",
                    )
                )
        for k, box in enumerate(boxes):
            if inside(*start, box):
                problems.append(
                    doc.error(
                        ("robots", i, "start"),
                        f"lies inside obstacles[{k}] inflated by the footprint (got {list(start)})",
                    )
                )
            points: list[tuple[Path_, Point | None]] = [  # the waiting point is optional
                (("robots", i, "waiting_point"), r.waiting_point),
                *((("robots", i, "waypoints", j), p) for j, p in enumerate(r.waypoints)),
                *(
                    (("robots", i, "recovery_path", j), p)
                    for j, p in enumerate(r.recovery_path or [])
                ),
            ]
            for where, point in points:
                if point is not None and point != r.goal and inside(*point, box):
                    problems.append(
                        doc.error(
                            where,
                            f"lies inside obstacles[{k}] inflated by the footprint (got {list(point)})",
                        )
                    )
            if inside(*r.goal, box):
                problems.append(
                    doc.error(
                        ("robots", i, "goal"),
                        f"lies inside obstacles[{k}] inflated by the footprint (got {list(r.goal)})",
                    )
                )
    for i, a in enumerate(spec.robots):
        for j in range(i):
            b = spec.robots[j]
            d = math.dist((a.start.x_m, a.start.y_m), (b.start.x_m, b.start.y_m))
            if d < 2 * spec.footprint_radius_m:
                problems.append(
                    doc.error(
                        ("robots", i, "start"), f"overlaps robot '{b.id}' (centres {d:.2f} m apart)"
                    )
                )
    return problems
