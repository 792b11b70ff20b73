"""Scenario files (``scenarios/*.yaml``): the model, its validation, and the site it implies."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator

from sa_rules.common import ArmState
from sa_rules.errors import SaRulesError, UnreadableFile, did_you_mean
from sa_rules.geometry import (
    Rect,
    distance_to_polyline,
    distance_to_rect,
    entry_along,
    inside,
    point_along,
    polyline_hits_rect,
)
from sa_rules.loading import Located, Path_, expect_kind, parse_yaml, read_yaml, validate
from sa_rules.perception import PARKING_MARGIN_M
from sa_rules.site_map import OccupancyMap, load_map
from sa_rules.state import Site, SiteZone
from sa_rules.text import Description, RobotId, ScenarioName, Title, ZoneId
from sim.faults import Faults
from sim.stations import Depot, Lanes, Station, Tasks, depot_id, ends, lane_graph, robot_id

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


class NamedZone(Zone):
    """One of several shared zones (``zones:``), each with its own admission queue."""

    id: ZoneId = Field(description="Unique zone id (at most 64 letters, digits, '_' and '-').")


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

    @property
    def tracking_margin_m(self) -> float:
        """How far the robot may stray toward an obstacle from a polyline it tracks, as the
        safety filter sees it: it leaves each corner up to ``waypoint_tolerance_m`` early, and
        a turning command's constant-ω rollout curls up to 2 v/ω_max to the side at the
        slowed-down speed (at full speed, below the slowdown angle, less: 9 cm for the
        paper's gains)."""
        v_turning = self.slowdown_factor * self.v_max_mps
        return self.waypoint_tolerance_m + 2.0 * v_turning / self.omega_max_radps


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
        [],
        description="Default waypoint sequence P_i^default; it is completed with the goal. "
        "Required unless route is 'plan'.",
    )
    route: Literal["plan"] | None = Field(
        None,
        description="'plan': the default route is planned from start to goal around the "
        "obstacles and the map's occupied cells (sa_rules.planning), instead of drawn.",
    )
    waiting_point: Point | None = Field(
        None, description="Where the robot waits for the zone (one zone: zone, or zones of one)."
    )
    waiting_points: dict[ZoneId, Point] = Field(
        {},
        description="Per zone id: where the robot waits for that zone. A zone on the robot's "
        "route with none is waited for on the route before it, where the robot keeps d_min "
        "from every other robot's route through that zone (computed once).",
    )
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
    return pts if pts and math.dist(pts[-1], goal) < 1e-9 else [*pts, (gx, gy)]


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
    zone: Zone | None = Field(None, description="The one shared zone (id 'zone'); or zones.")
    zones: list[NamedZone] | None = Field(
        None,
        min_length=1,
        description="The shared zones of a site, each with its own admission queue; a robot's "
        "route crosses them in order. Give zone or zones, not both.",
    )
    map: str | None = Field(
        None,
        description="A Nav2 map_server map (its YAML file, relative to this file): occupied and "
        "unknown cells are obstacles beside the boxes, and its bounds are the workspace unless "
        "workspace is given.",
    )
    obstacles: list[Box] = []
    robots: list[RobotSpec] = Field(
        [],
        description="The robots of a trial, at least two. A shift site gives depots instead "
        "(its fleet is drawn from them).",
    )
    stations: list[Station] = Field(
        [], description="A shift site's stations: where the arms sense, pick and place."
    )
    depots: list[Depot] = Field(
        [],
        description="A shift site's depots: robot rK starts at the K-th and rests there "
        "while it has no task (as many as the largest fleet).",
    )
    lanes: Lanes | None = Field(
        None,
        description="The routes' graph of a shift site (none: each leg is planned around the "
        "obstacles, or straight).",
    )
    tasks: Tasks | None = Field(None, description="A shift site's task stream.")
    faults: Faults | None = Field(
        None,
        description="A shift site's faults (breakdowns, a late and lossy view, noisy poses): "
        "sa-rules shift runs each shift with and without them.",
    )

    @property
    def zone_list(self) -> list[tuple[str, Zone]]:
        """Every shared zone with its id, in order (the one-zone form: id ``zone``)."""
        if self.zones is not None:
            return [(z.id, z) for z in self.zones]
        assert self.zone is not None
        return [("zone", self.zone)]


class Scenario:
    """A validated scenario and the site map it gives the engine.

    ``map`` is the Nav2 map the file names (None: none); its occupied and unknown cells are
    obstacles too, as the few rectangles that cover them (:meth:`OccupancyMap.rectangles`),
    after the file's boxes. ``waiting`` holds, per robot, where it waits for each zone.
    """

    def __init__(
        self,
        spec: ScenarioFile,
        source: str,
        sha256: str,
        occupancy: OccupancyMap | None = None,
        waiting: dict[str, dict[str, Point]] | None = None,
    ) -> None:
        self.spec = spec
        self.source = source
        self.sha256 = sha256
        self.map = occupancy
        self.site = site_of(spec, occupancy)
        self.waiting = waiting if waiting is not None else _one_zone_waiting(spec)

    @property
    def name(self) -> str:
        return self.spec.name


def obstacle_rects(spec: ScenarioFile, occupancy: OccupancyMap | None) -> tuple[Rect, ...]:
    boxes = tuple(o.rect for o in spec.obstacles)
    return boxes if occupancy is None else boxes + occupancy.rectangles()


def _one_zone_waiting(spec: ScenarioFile) -> dict[str, dict[str, Point]]:
    zid = spec.zone_list[0][0]
    return {
        r.id: {zid: r.waiting_point} if r.waiting_point is not None else {} for r in spec.robots
    }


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


def load_site(path: str | Path, fleet: int) -> Scenario:
    """Load a shift site with a fleet of ``fleet`` robots at its first depots."""
    return _build(read_yaml(path), fleet)


def _build(doc: Located, fleet: int | None = None) -> Scenario:
    expect_kind(doc, "scenario")
    spec, occupancy = prepare(validate(ScenarioFile, doc), doc)
    if fleet is not None:
        spec = with_fleet(spec, doc, fleet)
    elif len(spec.robots) < 2:
        shift = (
            " (a shift site: run it with sa-rules shift; explain it with --robots N)"
            if spec.depots
            else ""
        )
        raise doc.error(("robots",), f"give at least 2 robots{shift} (got {len(spec.robots)})")
    problems = geometry_problems(spec, doc, occupancy)
    if problems:
        raise problems[0]
    return assemble(spec, doc, occupancy, doc.file, doc.sha256)


def with_fleet(spec: ScenarioFile, doc: Located, n: int) -> ScenarioFile:
    """The site's spec with a fleet of ``n`` robots, ``rK`` standing at the K-th depot (its
    start and, until it has a task, its goal)."""
    if not spec.depots:
        raise doc.error(("depots",), "a shift needs depots: where each robot starts and rests")
    if not 1 <= n <= len(spec.depots):
        raise doc.error(
            ("depots",),
            f"a fleet of {n} robots needs {n} depots (the site has {len(spec.depots)})",
        )
    robots = [
        RobotSpec(
            id=robot_id(k),
            start=StartPose(x_m=d.at[0], y_m=d.at[1], heading_deg=d.heading_deg),
            goal=d.at,
            waypoints=[d.at],
        )
        for k, d in enumerate(spec.depots[:n])
    ]
    return spec.model_copy(update={"robots": robots})


def prepare(spec: ScenarioFile, doc: Located) -> tuple[ScenarioFile, OccupancyMap | None]:
    """A validated spec's zone form checked and its map loaded (the map's bounds its
    workspace, unless it gives one); then :func:`geometry_problems`, then :func:`assemble`."""
    if (spec.zone is None) == (spec.zones is None):
        raise doc.error(("zones",) if spec.zones is not None else ("zone",),
            "give either zone (one shared zone) or zones (a list of them), not both"
            if spec.zones is not None else "missing: give zone (one shared zone) or zones (a list)")  # fmt: skip
    occupancy = None
    if spec.map is not None:
        path = _relative(doc.file, spec.map)
        try:
            occupancy = load_map(path)
        except UnreadableFile as exc:
            if exc.file != str(path):  # the map's image: its YAML's field names it
                raise
            raise doc.error(("map",), f"cannot read the map {spec.map}: {exc.message}") from None
        if "workspace" not in spec.model_fields_set:
            b = occupancy.bounds
            spec = spec.model_copy(
                update={"workspace": Workspace(x_m=(b.xmin, b.xmax), y_m=(b.ymin, b.ymax))}
            )
    return spec, occupancy


def assemble(
    spec: ScenarioFile, doc: Located, occupancy: OccupancyMap | None, source: str, sha256: str
) -> Scenario:
    """The scenario of a spec without geometry problems: routes planned, waiting points found."""
    spec = _planned_routes(spec, doc, occupancy)
    waiting = _site_waiting(spec, occupancy) if spec.zones is not None else None
    return Scenario(spec, source, sha256, occupancy, waiting)


def _relative(file: str, name: str) -> Path:
    path = Path(name)
    if path.is_absolute() or file.startswith("<"):
        return path
    return Path(file).parent / path


def _planned_routes(
    spec: ScenarioFile, doc: Located, occupancy: OccupancyMap | None
) -> ScenarioFile:
    """The spec with every ``route: plan`` robot's waypoints planned start → goal around the
    obstacles (the planner the detours use), or a located error naming the robot's route."""
    from sa_rules.planning import plan_detour  # (the planner needs a site: built here)

    if not any(r.route == "plan" for r in spec.robots):
        return spec
    site = site_of(spec, occupancy)
    robots = list(spec.robots)
    for i, r in enumerate(robots):
        if r.route != "plan":
            continue
        start = (r.start.x_m, r.start.y_m)
        route = [start, *r.default_path]
        plan = plan_detour(site, route, spec.controller.tracking_margin_m)
        if plan.path is not None:
            robots[i] = r.model_copy(update={"waypoints": [tuple(p) for p in plan.path]})
        elif plan.obstacles:  # blocked, and no way around
            raise doc.error(("robots", i, "route"), f"cannot plan from start to goal: {plan.why}")
        else:  # nothing in the way: the drawn waypoints (or straight to the goal)
            robots[i] = r.model_copy(update={"waypoints": r.default_path})
    return spec.model_copy(update={"robots": robots})


def site_of(spec: ScenarioFile, occupancy: OccupancyMap | None) -> Site:
    """The map the engine reasons over: the zones, the boxes and the map's rectangles, the
    walls and the robots' sizes."""
    zones = tuple(SiteZone(zid, z.rect, z.approach_m, z.capacity) for zid, z in spec.zone_list)
    first = zones[0]
    return Site(
        zone=first.rect,
        approach_m=first.approach_m,
        obstacles=obstacle_rects(spec, occupancy),
        footprint_radius_m=spec.footprint_radius_m,
        d_min_m=spec.d_min_m,
        horizon_s=spec.horizon_s,
        dt_s=spec.dt_s,
        workspace=spec.workspace.rect,
        zone_capacity=first.capacity,
        parks_in_way=_parks_in_way(spec),
        zones=zones if spec.zones is not None else (),
    )


HOLD_STEP_M = 0.05
"""How finely the route is searched back from a zone for where to wait for it."""


def _site_waiting(
    spec: ScenarioFile, occupancy: OccupancyMap | None
) -> dict[str, dict[str, Point]]:
    """Per robot, per zone its default route enters: where it waits for that zone. Given
    (``waiting_points``, or ``waiting_point`` with one zone), or else the point of its route
    before the zone within its approach distance, nearest the zone, that is outside every
    zone, clear of the obstacles by the footprint, d_min from every other robot's route through
    that zone from where that route enters it on (a robot coming up behind queues behind it),
    and d_min from the waiting points of that zone chosen before it, robot by robot in order
    (none such: the robot stands where it decides to wait)."""
    zones = spec.zone_list
    routes = {r.id: [(r.start.x_m, r.start.y_m), *r.default_path] for r in spec.robots}
    through = {
        zid: [rid for rid, route in routes.items() if polyline_hits_rect(route, z.rect)]
        for zid, z in zones
    }
    boxes = [o.inflated(spec.footprint_radius_m) for o in obstacle_rects(spec, occupancy)]
    rects = [z.rect for _, z in zones]
    taken: dict[str, list[Point]] = {zid: [] for zid, _ in zones}  # the points chosen so far
    out: dict[str, dict[str, Point]] = {}
    for r in spec.robots:
        mine: dict[str, Point] = {}
        for zid, z in zones:
            if r.id not in through[zid]:
                continue
            given = r.waiting_points.get(zid)
            if given is None and len(zones) == 1:
                given = r.waiting_point
            if given is not None:
                mine[zid] = (float(given[0]), float(given[1]))
                taken[zid].append(mine[zid])
                continue
            others = [_from_entry(routes[o], z.rect) for o in through[zid] if o != r.id]
            point = _hold_before(
                routes[r.id], z.rect, others, rects, boxes, spec.d_min_m, z.approach_m,
                taken[zid],
            )  # fmt: skip
            if point is not None:
                mine[zid] = point
                taken[zid].append(point)
        out[r.id] = mine
    return out


def _from_entry(route: list[Point], zone: Rect) -> list[Point]:
    """The part of ``route`` from where it first enters ``zone`` on."""
    s = entry_along(route, zone) or 0.0
    out = [point_along(route, s)]
    travelled = 0.0
    for a, b in zip(route, route[1:], strict=False):
        travelled += math.dist(a, b)
        if travelled > s:
            out.append(b)
    return out


def _hold_before(route, zone, others, rects, boxes, d_min, approach_m, taken=()) -> Point | None:
    """Walking back along ``route`` from where it first enters ``zone``, within its approach
    distance (a robot farther away is not approaching it, and would never be admitted): the
    first point outside every zone and obstacle, d_min from each route of ``others``."""
    entry = entry_along(route, zone)
    if entry is None or entry <= 0.0:
        return None
    s = entry - HOLD_STEP_M
    while s >= 0.0:
        x, y = point_along(route, s)
        if distance_to_rect(x, y, zone) > approach_m - HOLD_STEP_M:
            return None
        if (
            not any(inside(x, y, z) for z in rects)
            and not any(inside(x, y, b) for b in boxes)
            and all(distance_to_polyline(x, y, o) >= d_min for o in others)
            and all(math.hypot(x - tx, y - ty) >= d_min for tx, ty in taken)
        ):
            return (round(x, 6), round(y, 6))
        s -= HOLD_STEP_M
    return None


def geometry_problems(
    spec: ScenarioFile, doc: Located, occupancy: OccupancyMap | None = None
) -> list[SaRulesError]:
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
    problems.extend(_zone_problems(spec, doc, bounds))
    rects = [(zid, z.rect) for zid, z in spec.zone_list]
    zone_ids = [zid for zid, _ in rects]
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
        if not r.waypoints and r.route is None:
            problems.append(
                doc.error(("robots", i, "waypoints"), "give at least one waypoint, or route: plan")
            )
        if r.waiting_point is not None and len(rects) > 1:
            problems.append(
                doc.error(
                    ("robots", i, "waiting_point"),
                    "with several zones, give waiting_points: {ZONE_ID: [x, y]} per zone",
                )
            )
        waits: list[tuple[Path_, Point]] = [
            (("robots", i, "waiting_points", zid), p) for zid, p in r.waiting_points.items()
        ]
        if r.waiting_point is not None:
            waits.append((("robots", i, "waiting_point"), r.waiting_point))
        for where, p in waits:
            if where[-1] != "waiting_point" and where[-1] not in zone_ids:
                problems.append(
                    doc.error(
                        where,
                        f"no zone has id '{where[-1]}'{did_you_mean(str(where[-1]), zone_ids)}",
                    )
                )
            in_ws(where, p)
            for zid, z in rects:
                if distance_to_rect(*p, z) == 0.0:
                    what = "the shared zone" if spec.zones is None else f"zone '{zid}'"
                    problems.append(doc.error(where, f"must lie outside {what} (got {list(p)})"))
        if occupancy is not None:
            problems.extend(_map_problems(r, i, doc, occupancy, spec.footprint_radius_m))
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
    problems.extend(_station_problems(spec, doc, in_ws, boxes, occupancy))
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


def _zone_problems(spec: ScenarioFile, doc: Located, bounds: str) -> list[SaRulesError]:
    ws = spec.workspace.rect
    problems = []
    zones = spec.zone_list
    where = (lambda k: ("zone",)) if spec.zones is None else (lambda k: ("zones", k))
    first: dict[str, int] = {}
    for k, (zid, zone) in enumerate(zones):
        z = zone.rect
        if zid in first:
            problems.append(
                doc.error(
                    (*where(k), "id"),
                    f"duplicate zone id '{zid}' (first used by zones[{first[zid]}])",
                )
            )
        first.setdefault(zid, k)
        if not (
            ws.xmin <= z.xmin and z.xmax <= ws.xmax and ws.ymin <= z.ymin and z.ymax <= ws.ymax
        ):
            what = "the zone" if spec.zones is None else f"zone '{zid}'"
            problems.append(doc.error(where(k), f"{what} must lie inside the workspace {bounds}"))
        for m in range(k):
            o = zones[m][1].rect
            w = min(z.xmax, o.xmax) - max(z.xmin, o.xmin)
            h = min(z.ymax, o.ymax) - max(z.ymin, o.ymin)
            if w > 1e-9 and h > 1e-9:
                problems.append(
                    doc.error(
                        where(k),
                        f"zone '{zid}' overlaps zone '{zones[m][0]}' ({w:.2f} m × {h:.2f} m); "
                        "zones may touch but not overlap",
                    )
                )
    return problems


def _map_problems(
    r: RobotSpec, i: int, doc: Located, occupancy: OccupancyMap, radius: float
) -> list[SaRulesError]:
    """A start, goal, waypoint or waiting point in (or within the footprint of) a not-free
    cell of the map. A route that merely crosses one is blocked, and planned around."""
    points: list[tuple[Path_, Point]] = [
        (("robots", i, "start"), (r.start.x_m, r.start.y_m)),
        (("robots", i, "goal"), r.goal),
        *((("robots", i, "waypoints", j), p) for j, p in enumerate(r.waypoints)),
        *((("robots", i, "waiting_points", z), p) for z, p in r.waiting_points.items()),
    ]
    if r.waiting_point is not None:
        points.append((("robots", i, "waiting_point"), r.waiting_point))
    problems = []
    for where, p in points:
        if occupancy.occupied_at(*p):
            problems.append(
                doc.error(
                    where, f"lies in an occupied (or unknown) cell of the map (got {list(p)})"
                )
            )
        elif occupancy.clearance_m(*p) < radius:
            problems.append(
                doc.error(
                    where,
                    f"lies within footprint_radius_m = {radius:g} m of an occupied cell of the "
                    f"map (got {list(p)})",
                )
            )
    return problems


def _station_problems(
    spec: ScenarioFile,
    doc: Located,
    in_ws: Callable[[tuple, Point], None],
    boxes: list[Rect],
    occupancy: OccupancyMap | None,
) -> list[SaRulesError]:
    """A station or depot off the free floor, an id used twice, a lane or task naming no
    station (or the wrong kind of one). A station inside a shared zone is allowed: a robot
    working there holds the zone."""
    problems: list[SaRulesError] = []
    places: list[tuple[Path_, Point]] = [
        *((("stations", k, "at"), s.at) for k, s in enumerate(spec.stations)),
        *((("depots", k, "at"), d.at) for k, d in enumerate(spec.depots)),
    ]
    for where, p in places:
        in_ws(where, p)
        for k, box in enumerate(boxes):
            if inside(*p, box):
                problems.append(
                    doc.error(
                        where,
                        f"lies inside obstacles[{k}] inflated by the footprint (got {list(p)})",
                    )
                )
        if occupancy is not None and occupancy.clearance_m(*p) < spec.footprint_radius_m:
            what = "in" if occupancy.occupied_at(*p) else "within the footprint of"
            problems.append(
                doc.error(
                    where, f"lies {what} an occupied (or unknown) cell of the map (got {list(p)})"
                )
            )
    phase: dict[str, str] = {}
    for k, s in enumerate(spec.stations):
        if s.id in phase:
            problems.append(doc.error(("stations", k, "id"), f"duplicate station id '{s.id}'"))
        phase.setdefault(s.id, s.phase)
    nodes = set(phase) | {depot_id(k) for k in range(len(spec.depots))}
    if spec.lanes is not None:
        for nid in spec.lanes.nodes:
            if nid in nodes:
                problems.append(
                    doc.error(("lanes", "nodes", nid), f"'{nid}' is a station or depot already")
                )
        nodes |= set(spec.lanes.nodes)
        for key in ("edges", "two_way"):
            for k, edge in enumerate(getattr(spec.lanes, key)):
                for end in edge:
                    if end not in nodes:
                        problems.append(
                            doc.error(
                                ("lanes", key, k),
                                f"no node, station or depot has id '{end}'"
                                f"{did_you_mean(end, sorted(nodes))}",
                            )
                        )

    if spec.lanes is not None and not any(
        p.field and p.field.startswith("lanes") for p in problems
    ):
        problems.extend(_unreachable(spec, doc))

    def station(where: Path_, sid: str, want: str | None = None) -> None:
        if sid not in phase:
            problems.append(
                doc.error(where, f"no station has id '{sid}'{did_you_mean(sid, sorted(phase))}")
            )
        elif want is not None and phase[sid] != want:
            problems.append(
                doc.error(where, f"station '{sid}' is a {phase[sid]} station, not a {want} one")
            )

    tasks = spec.tasks
    if tasks is not None and not spec.stations:
        problems.append(doc.error(("tasks",), "tasks need stations: give stations"))
    elif tasks is not None and tasks.generator is not None:
        g = tasks.generator
        for key, want in (("picks", "pick"), ("places", "place"), ("via", "sensing")):
            for k, sid in enumerate(getattr(g, key)):
                station(("tasks", "generator", key, k), sid, want)
        for key, want in (("picks", "pick"), ("places", "place")):
            if not getattr(g, key) and want not in phase.values():
                problems.append(
                    doc.error(("tasks", "generator"), f"the generator needs a {want} station")
                )
    elif tasks is not None and tasks.fixed is not None:
        for rid, visits in tasks.fixed.items():
            number = _robot_number(rid)
            if number is None or number > len(spec.depots):
                problems.append(
                    doc.error(
                        ("tasks", "fixed", rid),
                        f"no robot '{rid}': the fleet's robots are r1 to r{len(spec.depots)}",
                    )
                )
            for t, visit in enumerate(visits):
                for v, sid in enumerate(visit):
                    station(("tasks", "fixed", rid, t, v), sid)
    return problems


def _unreachable(spec: ScenarioFile, doc: Located) -> list[SaRulesError]:
    """The first station or depot the lanes give no way to from another one."""
    assert spec.lanes is not None
    points = ends(spec.stations, spec.depots)
    graph = lane_graph(spec.lanes, points)
    spare = {depot_id(k) for k in range(len(spec.robots), len(spec.depots))}  # beyond the fleet
    checked = [e for e in points if e not in spare]  # the stations and the fleet's depots
    for a in checked:
        reached = graph.reachable(a)
        for b in checked:
            if b not in reached:
                return [doc.error(("lanes",), f"the lanes give no way from '{a}' to '{b}'")]
    return []


def _robot_number(rid: str) -> int | None:
    """K of a fleet robot's id rK, or None."""
    return int(rid[1:]) if rid[:1] == "r" and rid[1:].isdigit() and rid[1] != "0" else None
