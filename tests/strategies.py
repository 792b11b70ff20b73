"""Hypothesis strategies (and a few plain builders) shared by the test modules.

Everything lives inside the paper's 4 m x 4 m workspace. Two flavours of coordinates:

* ``grid=True``: multiples of 1/16 m. They are exact binary fractions, so differences and the
  ratios the closed-form geometry computes involve no rounding that could flip a boundary
  case; use them when comparing boolean predicates against shapely exactly (touching corners,
  collinear edges, points on the boundary are all generated often).
* ``grid=False``: arbitrary floats in [0, 4]; use them with a tolerance.
"""

from __future__ import annotations

import math

from hypothesis import strategies as st

from sa_rules.common import Action, ArmState
from sa_rules.geometry import Rect
from sa_rules.motion import STOP, Command, Pose
from sa_rules.state import RobotObservation, Site

WORKSPACE = Rect(0.0, 0.0, 4.0, 4.0)
GRID = 1.0 / 16.0
GRID_N = 64  # 4 m / GRID
V_MAX = 0.5
OMEGA_MAX = 1.5
DTS = (0.05, 0.1, 0.2)


# --- scalars ----------------------------------------------------------------------------------


def coords(grid: bool = False) -> st.SearchStrategy[float]:
    """One coordinate in [0, 4] m."""
    if grid:
        return st.integers(0, GRID_N).map(lambda k: k * GRID)
    return st.floats(0.0, 4.0, allow_nan=False, allow_infinity=False)


def angles() -> st.SearchStrategy[float]:
    """A heading in [-pi, pi]."""
    return st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)


def dts() -> st.SearchStrategy[float]:
    return st.sampled_from(DTS)


# --- geometry ---------------------------------------------------------------------------------


def points(grid: bool = False) -> st.SearchStrategy[tuple[float, float]]:
    """A point inside the workspace."""
    return st.tuples(coords(grid), coords(grid))


_UNIT = st.floats(0.0, 1.0)


@st.composite
def rects(draw, grid: bool = False, min_size: float = GRID) -> Rect:
    """A non-degenerate axis-aligned rectangle inside the workspace (sides >= ``min_size``)."""
    if grid:
        k = max(1, math.ceil(min_size / GRID))
        x0 = draw(st.integers(0, GRID_N - k))
        x1 = draw(st.integers(x0 + k, GRID_N))
        y0 = draw(st.integers(0, GRID_N - k))
        y1 = draw(st.integers(y0 + k, GRID_N))
        return Rect(x0 * GRID, y0 * GRID, x1 * GRID, y1 * GRID)
    # Fractions of the free room rather than strategies built per draw: much cheaper to generate.
    span = 4.0 - min_size
    x0, y0 = draw(_UNIT) * span, draw(_UNIT) * span
    x1 = min(4.0, x0 + min_size + draw(_UNIT) * (span - x0))
    y1 = min(4.0, y0 + min_size + draw(_UNIT) * (span - y0))
    return Rect(x0, y0, x1, y1)


def poses(grid: bool = False) -> st.SearchStrategy[Pose]:
    """A pose inside the workspace with a heading in [-pi, pi]."""
    return st.builds(Pose, coords(grid), coords(grid), angles())


def commands(v_max: float = V_MAX, omega_max: float = OMEGA_MAX) -> st.SearchStrategy[Command]:
    """A velocity command with |v| <= v_max and |omega| <= omega_max (zero parts are common)."""
    v = st.one_of(st.just(0.0), st.floats(-v_max, v_max, allow_nan=False))
    w = st.one_of(st.just(0.0), st.floats(-omega_max, omega_max, allow_nan=False))
    return st.builds(Command, v, w)


def moving_commands(
    v_max: float = V_MAX, omega_max: float = OMEGA_MAX
) -> st.SearchStrategy[Command]:
    """A command that is not STOP."""
    return commands(v_max, omega_max).filter(lambda c: c != STOP)


_ANGLES = st.floats(-math.pi, math.pi, allow_nan=False, allow_infinity=False)
_POSES = st.builds(Pose, coords(), coords(), _ANGLES)


@st.composite
def pose_pair_apart(draw, d_lo: float, d_hi: float) -> tuple[Pose, Pose]:
    """Two poses ``d_lo``..``d_hi`` apart (close interactions; the second may leave the workspace)."""
    a = draw(_POSES)
    d = d_lo + draw(_UNIT) * (d_hi - d_lo)
    bearing = draw(_ANGLES)
    b = Pose(a.x + d * math.cos(bearing), a.y + d * math.sin(bearing), draw(_ANGLES))
    return a, b


@st.composite
def pose_near(draw, r: Rect, margin: float) -> Pose:
    """A pose within ``margin`` of the rectangle ``r`` (inside it or around it)."""
    x = r.xmin - margin + draw(_UNIT) * (r.xmax - r.xmin + 2 * margin)
    y = r.ymin - margin + draw(_UNIT) * (r.ymax - r.ymin + 2 * margin)
    return Pose(x, y, draw(_ANGLES))


# --- the site ---------------------------------------------------------------------------------


_ZONES = rects(min_size=0.2)
_OBSTACLE = rects(min_size=0.1)


@st.composite
def sites(draw, max_obstacles: int = 3, with_obstacles: bool | None = None) -> Site:
    """A Site: zone, approach distance, 0-3 obstacles, footprint, d_min, horizon and dt."""
    lo = 1 if with_obstacles else 0
    hi = 0 if with_obstacles is False else max(lo, max_obstacles)
    dt = draw(dts())
    n = draw(st.integers(lo, hi))

    def scale(a: float, b: float) -> float:
        return a + draw(_UNIT) * (b - a)

    return Site(
        zone=draw(_ZONES),
        approach_m=scale(0.1, 2.0),
        obstacles=tuple(draw(_OBSTACLE) for _ in range(n)),
        footprint_radius_m=scale(0.05, 0.3),
        d_min_m=scale(0.2, 1.0),
        horizon_s=scale(dt, 2.0),
        dt_s=dt,
    )


# --- plain builders (not strategies) ----------------------------------------------------------


CENTRE_ZONE = Rect(1.5, 1.5, 2.5, 2.5)


def make_site(
    zone: Rect = CENTRE_ZONE,
    approach_m: float = 1.0,
    obstacles: tuple[Rect, ...] = (),
    footprint_radius_m: float = 0.2,
    d_min_m: float = 0.5,
    horizon_s: float = 1.5,
    dt_s: float = 0.1,
) -> Site:
    """A Site with the paper's defaults (1 m x 1 m zone at the centre, d_min 0.5, 1.5 s horizon)."""
    return Site(zone, approach_m, tuple(obstacles), footprint_radius_m, d_min_m, horizon_s, dt_s)


def observation(
    rid: str,
    pose: Pose | tuple[float, float, float],
    *,
    index: int = 1,
    velocity: Command = STOP,
    load: int = 0,
    arm: ArmState = ArmState.SAFE_LOCOMOTION,
    urgency: float = 0.5,
    goal: tuple[float, float] | None = None,
    waypoints: list[tuple[float, float]] | None = None,
    on_recovery: bool = False,
    has_recovery: bool = False,
    at_goal: bool = False,
    action: Action = Action.PROCEED,
) -> RobotObservation:
    """A RobotObservation the way sim.world.Body.observe builds it (goal = last waypoint)."""
    pose = Pose(*pose)
    if waypoints is None:
        waypoints = [goal] if goal is not None else [(pose.x, pose.y)]
    if goal is None:
        goal = waypoints[-1] if waypoints else (pose.x, pose.y)
    return RobotObservation.build(
        {
            "id": rid,
            "index": index,
            "pose": pose,
            "velocity": velocity,
            "load": load,
            "arm": arm,
            "urgency": urgency,
            "goal": tuple(goal),
            "waypoints": [tuple(p) for p in waypoints],
            "on_recovery": on_recovery,
            "has_recovery": has_recovery,
            "at_goal": at_goal,
            "action": action,
        }
    )


@st.composite
def observation_values(draw, rid: str | None = None) -> dict:
    """Valid field values of a RobotObservation, for build vs model_validate."""
    wps = draw(st.lists(points(), min_size=1, max_size=4))
    return dict(
        id=rid if rid is not None else draw(st.from_regex(r"[A-Za-z0-9_-]{1,6}", fullmatch=True)),
        index=draw(st.integers(1, 4)),
        pose=draw(poses()),
        velocity=draw(commands()),
        load=draw(st.integers(0, 1)),
        arm=draw(st.sampled_from(list(ArmState))),
        urgency=draw(st.floats(0.0, 1.0)),
        goal=wps[-1],
        waypoints=wps,
        on_recovery=draw(st.booleans()),
        has_recovery=draw(st.booleans()),
        at_goal=draw(st.booleans()),
        action=draw(st.sampled_from(list(Action))),
    )


# --- the simulator ----------------------------------------------------------------------------


def gains() -> st.SearchStrategy:
    """Waypoint-tracker gains (sim.scenario.Controller) over plausible ranges."""
    from sim.scenario import Controller

    return st.builds(
        Controller,
        k_v=st.floats(0.1, 5.0),
        k_omega=st.floats(0.1, 5.0),
        v_max_mps=st.floats(0.05, 0.5),
        omega_max_radps=st.floats(0.1, 1.5),
        heading_slowdown_rad=st.floats(0.1, 1.5),
        slowdown_factor=st.floats(0.0, 1.0),
        waypoint_tolerance_m=st.floats(0.01, 0.3),
        goal_tolerance_m=st.floats(0.01, 0.1),
    )


@st.composite
def detour_layouts(draw) -> tuple[Site, Pose, tuple[float, float]]:
    """A walled 4 m x 4 m site with 1-3 boxes in the middle, a start on the west side and a goal
    on the east side: the straight route between them is often blocked."""
    boxes = []
    for _ in range(draw(st.integers(1, 3))):
        x, y = draw(st.floats(1.0, 3.0)), draw(st.floats(0.8, 3.2))
        length, width = draw(st.floats(0.2, 0.9)), draw(st.floats(0.2, 0.9))
        boxes.append(Rect.centered(x, y, length, width))
    start = Pose(draw(st.floats(0.3, 0.8)), draw(st.floats(0.4, 3.6)), draw(angles()))
    goal = (draw(st.floats(3.2, 3.6)), draw(st.floats(0.6, 3.4)))
    site = Site(CENTRE_ZONE, 1.0, tuple(boxes), 0.2, 0.5, 1.5, 0.1, workspace=WORKSPACE)
    return site, start, goal
