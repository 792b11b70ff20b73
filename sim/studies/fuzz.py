"""Fuzz the safety filter's promise over random layouts: ``sa-rules fuzz``.

    sa-rules fuzz --trials 10000 [--seed 0] [--workers 2] [--engine batch]
    sa-rules fuzz --layout 1234 --policy adversarial     # replay one trial

Engines: by default the rule-set policies run on ``sim.trial.run_trial`` (the reference), each
tick seen through its observer hook. ``--engine batch`` runs them on the batch engine's compiled
loop instead (``sim.batch``, the ``fast`` extra), which writes a row per tick and robot (poses
before and after, nominal and requested command, action, the filter's verdict) that
:func:`trace_ticks` turns into the same types, so the same checks read the loop's own numbers.
A trial the loop hands back (more detours or stop events than it keeps) is checked on the
scalar engine and counted as such; the adversary is its own loop either way. With either
engine the determinism rerun is ``run_trial``'s, so on the batch engine it also checks that both
engines give one record, and the printed records digest is the same for both.

How trials are counted: trial ``k`` (0 <= k < --trials) runs layout number ``k // 5`` under
policy ``POLICIES[k % 5]``: the three shipped rule sets through ``sim.trial.run_trial``, the
adversarial loop, then the back-off rule set :data:`BACK_OFF_FUZZ_RULES` (fuzzing only: every
robot backs off whenever another one is near or it is held) through ``run_trial``. So
``--trials 10000`` is 2,000 random layouts x 5 policies = 10,000 trials. Layout number ``i`` has the layout seed ``seed * 1_000_000 + i``; the layout is drawn
with ``numpy.random.default_rng(layout_seed)`` and the trial's start perturbation comes from
``run_trial(..., seed=layout_seed, trial=0)`` (the adversarial loop uses the same generator,
so all five policies start from the same poses).

Robots: a third of the layouts have more than two robots (:func:`robots_in_layout`: layout
seed % 6 == 2 -> 3 robots, == 5 -> 4 robots, else 2), with more routes through the shared zone
(the N-robot crossing), a third robot now and then started next to the close pair, and head-on
layouts as a ring (each robot drives to the next one's start). The two-robot layouts are drawn
exactly as before N robots were added. The adversary drives at the *nearest* other robot.

Coverage: every tick of a rule-set policy counts the action each robot's rules requested
(``proceed``, ``yield``, ``wait``, ``recover``, ``back_off``) and, per action, the ticks on which
the filter replaced the resulting command by zero; the report prints both. ``back_off`` (back
or ahead at full speed, see ``sim.world.Body._backing_off``) comes from the shipped
situation_aware rules resolving deadlocks (mostly in the multi-robot layouts) and, far more
often and with no regard for what is behind the robot, from the back-off fuzz rule set. A run of at least
``COVERAGE_MIN_TRIALS`` (1000) trials fails (exit 1, ``COVERAGE FAILURE``) if some action was
never requested. A ``back_off`` goes only where it is free (``sim.trial.control`` checks it
against where the others stand and are going), so the filter seldom has to stop one; it
checks every one all the same, and the report says how often it stopped one.

Invariants checked on every tick of every trial (see :class:`Checker`):

* ``distance``: for every pair of robots, the centres never come closer than
  ``min(d_min, d0) - slack``, where ``d0`` is the pair's initial distance and ``slack`` the sum
  of both robots' largest step travel (``2 * v_max * dt``). The tighter bound without slack is counted too (``strict distance``,
  for information; the filter's design keeps it as well).
* ``obstacle``: no centre enters an obstacle box inflated by the footprint that it was not
  already inside at the start; inside one it started in, it never gets deeper than at the start.
* ``wall`` (extra): no centre leaves the free space (workspace shrunk by the footprint) unless it
  started outside it (start perturbation), and then it never gets farther out.
* ``command``: the executed command is the requested one or zero (never faster, in v or ω), the
  verdict's ``intervened`` flag says which, and the world integrated exactly that command.
* ``idempotent``: filtering the executed command again (same inputs) returns it unchanged; so does
  filtering it against the other robots' *executed* commands instead of their requested ones.
* ``finite``: no NaN or infinity in poses, commands, verdicts, the situation state (walked
  field by field), or the trial record (walked as JSON, and ``json.dumps(allow_nan=False)``).
* ``domain``: every fact a robot's rules could read lies in its declared domain
  (:data:`sa_rules.verify.DOMAINS`: its type, finite, within its ``Field`` bounds), which is
  what ``sa-rules verify`` assumes of the facts (ticks of the scalar engine, which carry them).
* ``pair``: in a two-robot tick, the two robots' facts keep the relations
  :data:`sa_rules.facts.PAIR_RELATIONS` declares (this one's ``other.*`` is that one's
  ``self.*``, ranks distinct, …): what ``verify``'s pair properties assume.
* ``determinism``: a rerun of the same (layout seed, policy), without an observer, gives an
  ``==`` record with identical JSON text. Across worker counts: the printed digest of all records
  does not depend on --workers.

Exit status 1 when any invariant was violated (or, see above, coverage is missing).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import cache, lru_cache
from itertools import combinations
from typing import Any

import numpy as np
from pydantic import BaseModel

from sa_rules.common import Action, ArmState
from sa_rules.errors import SaRulesError
from sa_rules.geometry import distance_to_rect, signed_distance, wrap_angle
from sa_rules.loading import Located
from sa_rules.motion import STOP, Command, Pose, step
from sa_rules.rules import RuleSet, load_rules, parse_rules
from sa_rules.safety import Verdict, filter_command
from sa_rules.site_map import OccupancyMap
from sa_rules.verify import domain_violations, pair_violations
from sim.catalog import PAPER_METHODS, resolve
from sim.scenario import Scenario, ScenarioFile, assemble, geometry_problems
from sim.trial import Tick, run_trial, trial_rng
from sim.world import Body, World

ADVERSARIAL = "adversarial"
BACK_OFF_FUZZ = "back_off_fuzz"
POLICIES = (*PAPER_METHODS, ADVERSARIAL, BACK_OFF_FUZZ)
BACK_OFF_FUZZ_RULES = """\
name: back_off_fuzz
description: >
  Fuzzing only (sim/fuzz.py): drive the new back_off action far more often than the
  shipped rules do. A robot backs off, back or ahead at full speed, whenever another
  robot is within 1 m or it has been held for half a second, until it is 1.5 m clear or has
  stopped (at a wall, or stopped by the filter); else it proceeds.
rules:
  - id: back-off-when-near
    description: Another robot is near, or this one has been held a moment, so back off.
    when: not self.at_goal and (others.nearest_m < 1.0 or self.held_s > 0.5)
    action: back_off
    hold_until: others.nearest_m > 1.5 or self.v_mps == 0.0
  - id: proceed
    description: Nothing near, so follow the route.
    when: not self.at_goal
    action: proceed
default_action: yield
"""
"""The back-off fuzz policy's rule set (not shipped: it lives here, not in rules/). Its text is
kept as it was written, the old path of this module included: its sha256 is in every fuzz record,
so the records digests of earlier runs stay comparable."""
INVARIANTS = (
    "distance", "obstacle", "wall", "command", "idempotent", "finite", "domain", "pair",
    "determinism",
)  # fmt: skip
TIMEOUT_S = 20.0
WORKSPACE = 4.0
TOL = 1e-9
"""Float slack on the geometric invariants (the filter itself compares with 1e-12 margins)."""
LAYOUT_ATTEMPTS = 10_000
ACTIONS = tuple(a.value for a in Action)
COVERAGE_MIN_TRIALS = 1000
"""A run of at least this many trials fails unless every action (``back_off`` included) was
requested on some tick and the filter stepped in on some ``back_off`` request."""


def layout_seed_of(base_seed: int, layout_index: int) -> int:
    return base_seed * 1_000_000 + layout_index


def trial_plan(k: int, base_seed: int) -> tuple[int, str]:
    """Trial ``k`` -> (layout seed, policy)."""
    return layout_seed_of(base_seed, k // len(POLICIES)), POLICIES[k % len(POLICIES)]


# --- layouts ----------------------------------------------------------------------------------


def robots_in_layout(layout_seed: int) -> int:
    """How many robots layout ``layout_seed`` has: 3 when ``seed % 6 == 2``, 4 when
    ``seed % 6 == 5``, else 2 (a third of the layouts, and of the trials, have 3 or 4 robots).
    A function of the seed alone, so a replay of ``--layout SEED`` draws the same layout."""
    return {2: 3, 5: 4}.get(layout_seed % 6, 2)


def _draw_layout(
    rng: np.random.Generator, name: str, timeout_s: float, n: int = 2
) -> dict[str, Any]:
    """One candidate scenario document with ``n`` robots (it may be invalid; the caller
    validates). For ``n == 2`` the draws are exactly those of the two-robot generator the
    campaign started with (every extra draw is made only when ``n > 2``)."""

    def u(a: float, b: float) -> float:
        return float(rng.uniform(a, b))

    dt = float(rng.choice([0.05, 0.1, 0.2], p=[0.1, 0.5, 0.4]))
    fp = u(0.1, 0.3)
    d_min = u(max(0.2, 1.5 * fp), 0.9)
    horizon = u(max(dt, 0.3), 2.0)
    lo, hi = fp, WORKSPACE - fp  # the free space for robot centres

    def free_point() -> list[float]:
        return [u(lo, hi), u(lo, hi)]

    def near(a: list[float]) -> list[float]:
        """A point at a random bearing, between touching and just beyond d_min from ``a``."""
        d, bearing = u(2 * fp + 0.01, d_min + 0.3), u(-math.pi, math.pi)
        return [a[0] + d * math.cos(bearing), a[1] + d * math.sin(bearing)]

    zl, zw = u(0.3, 2.0), u(0.3, 2.0)
    zone: dict[str, Any] = {
        "center": [u(zl / 2, WORKSPACE - zl / 2), u(zw / 2, WORKSPACE - zw / 2)],
        "length_m": zl,
        "width_m": zw,
        "approach_m": u(0.2, 1.5),
    }
    obstacles = [
        {"center": [u(0.2, 3.8), u(0.2, 3.8)], "length_m": u(0.1, 1.0), "width_m": u(0.1, 1.0)}
        for _ in range(int(rng.integers(0, 4)))
    ]
    starts = [free_point() for _ in range(n)]
    if rng.random() < 0.2:  # start close together, possibly closer than d_min
        starts[1] = near(starts[0])
        if n > 2 and rng.random() < 0.5:  # a cluster of three: the third next to one of them
            starts[2] = near(starts[int(rng.integers(0, 2))])
    goals = [free_point() for _ in range(n)]
    if rng.random() < 0.25:  # head-on (a ring for n > 2): each drives to the next one's start
        goals = [
            [starts[(i + 1) % n][0] + u(-0.1, 0.1), starts[(i + 1) % n][1] + u(-0.1, 0.1)]
            for i in range(n)
        ]
    # every route crosses the shared zone (more often with more robots: the N-robot crossing)
    through_zone = rng.random() < (0.5 if n == 2 else 0.7)
    if obstacles and rng.random() < 0.3:  # put the first box on robot 1's straight route
        f = u(0.3, 0.7)
        s, g = starts[0], goals[0]
        obstacles[0]["center"] = [s[0] + f * (g[0] - s[0]), s[1] + f * (g[1] - s[1])]
    vmax, wmax = u(0.15, 0.5), u(0.5, 2.5)

    def via(s: list[float], g: list[float]) -> list[float]:
        """A waypoint near the segment s-g (a random one now and then), kept off the walls."""
        if rng.random() < 0.2:
            return free_point()
        f, off = u(0.15, 0.85), u(-0.6, 0.6)
        dx, dy = g[0] - s[0], g[1] - s[1]
        norm = math.hypot(dx, dy) or 1.0
        x, y = s[0] + f * dx - off * dy / norm, s[1] + f * dy + off * dx / norm
        return [min(max(x, lo), hi), min(max(y, lo), hi)]

    robots = []
    for i in range(n):
        wps = [via(starts[i], goals[i]) for _ in range(int(rng.integers(1, 4)))]
        if through_zone:
            wps[len(wps) // 2] = [
                zone["center"][0] + u(-0.1, 0.1),
                zone["center"][1] + u(-0.1, 0.1),
            ]
        robot: dict[str, Any] = {
            "id": f"r{i + 1}",
            "start": {"x_m": starts[i][0], "y_m": starts[i][1], "heading_deg": u(-180, 180)},
            "goal": goals[i],
            "waypoints": wps,
            "load": int(rng.integers(0, 2)),
            "arm": str(rng.choice([a.value for a in ArmState if a is not ArmState.WAITING])),
            "urgency": u(0.0, 1.0),
        }
        if rng.random() < 0.7:
            robot["waiting_point"] = free_point()
        if rng.random() < 0.5:
            robot["recovery_path"] = [free_point() for _ in range(int(rng.integers(1, 4)))]
        robots.append(robot)
    return {
        "name": name,
        "title": f"fuzz layout {name}",
        "dt_s": dt,
        "timeout_s": timeout_s,
        "d_min_m": d_min,
        "horizon_s": horizon,
        "footprint_radius_m": fp,
        "controller": {
            "v_max_mps": vmax,
            "omega_max_radps": wmax,
            "k_v": u(0.5, 2.0),
            "k_omega": u(1.0, 4.0),
        },
        "zone": zone,
        "obstacles": obstacles,
        "robots": robots,
    }


def _as_site(rng: np.random.Generator, doc: dict[str, Any]) -> dict[str, Any]:
    """A site from a drawn layout (``--sites``): its zone and one or two more (one of them, now
    and then, touching it: a chain), some routes through the extra zones too, waiting points
    per zone or none (computed), and now and then a Nav2-like occupancy grid (``_grid``: blocks
    of cells at 5 cm, which the layout's map becomes) beside the boxes."""

    def u(a: float, b: float) -> float:
        return float(rng.uniform(a, b))

    first = doc.pop("zone")
    zones = [{"id": "a", **first}]
    for k in range(int(rng.integers(1, 3))):
        zl, zw = u(0.3, 1.5), u(0.3, 1.5)
        if rng.random() < 0.5:  # touching the first, east or west of it: a chain
            side = 1 if rng.random() < 0.5 else -1
            cx = first["center"][0] + side * (first["length_m"] + zl) / 2
            center = [cx, first["center"][1] + u(-0.2, 0.2)]
        else:
            center = [u(zl / 2, WORKSPACE - zl / 2), u(zw / 2, WORKSPACE - zw / 2)]
        zones.append({
            "id": "bc"[k], "center": center, "length_m": zl, "width_m": zw,
            "approach_m": u(0.2, 1.5), "capacity": 1 if rng.random() < 0.8 else 2,
        })  # fmt: skip
    doc["zones"] = zones
    for robot in doc["robots"]:
        if rng.random() < 0.5:  # through an extra zone as well
            z = zones[int(rng.integers(1, len(zones)))]
            robot["waypoints"].insert(
                int(rng.integers(0, len(robot["waypoints"]))),
                [z["center"][0] + u(-0.1, 0.1), z["center"][1] + u(-0.1, 0.1)],
            )
        point = robot.pop("waiting_point", None)
        if point is not None and rng.random() < 0.7:
            robot["waiting_points"] = {str(rng.choice([z["id"] for z in zones])): point}
    if rng.random() < 0.5:
        cells = int(WORKSPACE / GRID_M)
        blocks = []
        for _ in range(int(rng.integers(1, 4))):
            i0, j0 = int(rng.integers(0, cells - 4)), int(rng.integers(0, cells - 4))
            blocks.append([i0, j0, i0 + int(rng.integers(1, 10)), j0 + int(rng.integers(1, 10))])
        doc["_grid"] = blocks
    return doc


GRID_M = 0.05
"""The cell of a fuzzed site's occupancy grid."""


def _occupancy(doc: dict[str, Any]) -> OccupancyMap | None:
    blocks = doc.get("_grid")
    if not blocks:
        return None
    cells = int(WORKSPACE / GRID_M)
    grid = np.zeros((cells, cells), dtype=np.int8)
    for i0, j0, i1, j1 in blocks:
        grid[j0 : min(j1, cells), i0 : min(i1, cells)] = 100
    return OccupancyMap.from_grid(grid, resolution_m=GRID_M, file="<fuzz grid>")


def _spec_of(doc: dict[str, Any]) -> tuple[ScenarioFile, OccupancyMap | None]:
    return ScenarioFile.model_validate({k: v for k, v in doc.items() if k != "_grid"}), _occupancy(
        doc
    )


def layout_problems(doc: dict[str, Any]) -> list[str]:
    """Why ``doc`` is not a valid scenario (empty when it is), via the project's own checks."""
    try:
        spec, occupancy = _spec_of(doc)
    except Exception as exc:  # pydantic ValidationError
        return [str(exc).splitlines()[0]]
    problems = geometry_problems(spec, Located(doc, {}, "<fuzz>", ""), occupancy)
    return [str(e) for e in problems]


@lru_cache(maxsize=64)
def layout_doc(
    layout_seed: int, timeout_s: float = TIMEOUT_S, sites: bool = False
) -> tuple[str, int]:
    """(JSON text of the layout, number of candidates drawn): the first valid candidate."""
    rng = np.random.default_rng(layout_seed)
    name = f"fuzz_{layout_seed}"
    n = robots_in_layout(layout_seed)
    for attempt in range(1, LAYOUT_ATTEMPTS + 1):
        doc = _draw_layout(rng, name, timeout_s, n)
        if sites:
            doc = _as_site(rng, doc)
        if not layout_problems(doc):
            return json.dumps(doc), attempt
    raise RuntimeError(f"no valid layout for seed {layout_seed} in {LAYOUT_ATTEMPTS} attempts")


def make_layout(layout_seed: int, timeout_s: float = TIMEOUT_S, sites: bool = False) -> Scenario:
    """The scenario of ``layout_seed``: valid by construction (``geometry_problems`` is empty)."""
    doc = json.loads(layout_doc(layout_seed, timeout_s, sites)[0])
    if not sites:
        return Scenario(ScenarioFile.model_validate(doc), source="<fuzz>", sha256="")
    spec, occupancy = _spec_of(doc)
    return assemble(spec, Located(doc, {}, "<fuzz>", ""), occupancy, "<fuzz>", "")


@cache
def policy_rules(method: str) -> RuleSet:
    """The rule set of a rule-set policy: a shipped one, or the back-off fuzz rule set."""
    if method == BACK_OFF_FUZZ:
        return parse_rules(BACK_OFF_FUZZ_RULES, "<sim.studies.fuzz.BACK_OFF_FUZZ_RULES>")
    return load_rules(resolve("rules", method))


# --- invariants -------------------------------------------------------------------------------


_LEAF = (str, bool, int, type(None))


def all_finite(obj: Any) -> bool:
    """Whether every float inside ``obj`` (models, dataclass verdicts, containers) is finite.

    The fast check that runs on every tick; :func:`nonfinite` finds the path when it fails.
    """
    stack = [obj]
    pop, push = stack.pop, stack.extend
    while stack:
        o = pop()
        t = type(o)
        if t is float:
            if o - o != 0.0:  # inf - inf and nan - nan are nan
                return False
        elif t is dict:
            push(o.values())
        elif isinstance(o, (tuple, list)):  # Pose and Command are NamedTuples
            push(o)
        elif isinstance(o, BaseModel):
            push(o.__dict__.values())
        elif t is Verdict:
            push((o.command, o.predicted_m, o.in_s))
        elif not isinstance(o, _LEAF):
            return False
    return True


def nonfinite(obj: Any, path: str = "") -> str | None:
    """The path of the first NaN/infinite float inside ``obj`` (models, containers), or None."""
    if isinstance(obj, float):
        return None if math.isfinite(obj) else f"{path} = {obj}"
    if isinstance(obj, _LEAF):
        return None
    if isinstance(obj, dict):
        for k, v in obj.items():
            if (p := nonfinite(v, f"{path}.{k}")) is not None:
                return p
        return None
    if isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            if (p := nonfinite(v, f"{path}[{i}]")) is not None:
                return p
        return None
    if isinstance(obj, BaseModel):
        return nonfinite(obj.__dict__, path)
    if isinstance(obj, Verdict):
        return nonfinite([obj.command, obj.predicted_m, obj.in_s], path)
    return f"{path}: unexpected type {type(obj).__name__}"


class Checker:
    """Checks every tick of one trial against the invariants; collects violations."""

    MAX_KEPT = 5  # violation messages kept per invariant (all are counted)

    def __init__(self, scenario: Scenario, start: dict[str, Pose]) -> None:
        spec, site = scenario.spec, scenario.site
        self.site = site
        self.dt = spec.dt_s
        self.ids = list(start)
        self.violations: Counter[str] = Counter()
        self.messages: list[str] = []
        self.ticks = 0
        self.strict_distance = 0
        self.interventions: Counter[str] = Counter()
        self.actions: Counter[str] = Counter()
        """Robot-ticks per requested action (rule-set policies; the adversary has none)."""
        self.action_stops: Counter[tuple[str, str]] = Counter()
        """Robot-ticks per (requested action, filter reason) on which the filter stepped in."""
        self.pairs = list(combinations(self.ids, 2))
        """Every pair of robots: the separation invariant holds pairwise, for N robots."""
        self.d0_pair = {
            (i, j): math.hypot(start[i].x - start[j].x, start[i].y - start[j].y)
            for i, j in self.pairs
        }
        self.bound_pair = {pq: min(site.d_min_m, d) for pq, d in self.d0_pair.items()}
        self.close_pair = {pq: d < site.d_min_m for pq, d in self.d0_pair.items()}
        self.d0 = min(self.d0_pair.values())
        """The smallest starting distance over all pairs."""
        self.bound = min(self.bound_pair.values())
        self.slack = 2 * spec.controller.v_max_mps * spec.dt_s
        self.min_distance = self.d0
        self.min_margin = {False: math.inf, True: math.inf}
        """Smallest distance minus the slack-free bound (negative: the strict bound broke), over
        the pairs that started at least d_min apart (False) and those that started closer."""
        boxes = site.inflated_obstacles
        self.box0 = {r: [signed_distance(p.x, p.y, box) for box in boxes] for r, p in start.items()}
        free = site.free_space
        assert free is not None  # every fuzz layout has its workspace
        self.free = free
        self.wall0 = {r: distance_to_rect(p.x, p.y, free) for r, p in start.items()}
        for r, p in start.items():
            self._finite(f"start pose {r}", p, -1)

    def fail(self, invariant: str, tick: int, message: str) -> None:
        self.violations[invariant] += 1
        if sum(1 for m in self.messages if m.startswith(invariant + ":")) < self.MAX_KEPT:
            self.messages.append(f"{invariant}: tick {tick}: {message}")

    def _finite(self, what: str, obj: Any, tick: int) -> None:
        if not all_finite(obj):
            self.fail("finite", tick, f"{what}{nonfinite(obj)}")

    def tick(
        self,
        tick: int,
        before: dict[str, Pose],
        requested: dict[str, Command],
        verdicts: dict[str, Verdict],
        after: dict[str, Pose],
        extra: dict[str, Any] | None = None,
        actions: dict[str, Action] | None = None,
    ) -> None:
        self.ticks += 1
        site = self.site
        if actions is not None:
            for r, a in actions.items():
                self.actions[a.value] += 1
                if verdicts[r].intervened:
                    self.action_stops[(a.value, str(verdicts[r].reason))] += 1
        for name, obj in (("requested", requested), ("verdicts", verdicts), ("after", after)):
            self._finite(name, obj, tick)
        for name, obj in (extra or {}).items():
            self._finite(name, obj, tick)
        executed = {r: v.command for r, v in verdicts.items()}
        for r in self.ids:
            req, v, cmd = requested[r], verdicts[r], executed[r]
            if v.reason is not None:
                self.interventions[v.reason] += 1
            # (c) the requested command or zero, never faster; the flag says which
            if cmd != req and cmd != STOP:
                self.fail("command", tick, f"{r}: executed {cmd} is neither {req} nor STOP")
            if abs(cmd.v) > abs(req.v) or abs(cmd.omega) > abs(req.omega):
                self.fail("command", tick, f"{r}: executed {cmd} faster than requested {req}")
            if v.intervened != (cmd != req):
                self.fail("command", tick, f"{r}: intervened={v.intervened} but {req} -> {cmd}")
            x, y, th = step(before[r], cmd, self.dt)
            if (after[r].x, after[r].y) != (x, y) or after[r].theta != wrap_angle(th):
                self.fail(
                    "command", tick, f"{r}: world moved {before[r]} -> {after[r]} under {cmd}"
                )
            # (c) idempotent: the same inputs, and the other robot's executed command instead
            others = [(o, before[o], requested[o]) for o in self.ids if o != r]
            again = filter_command(before[r], cmd, others, site)
            if again.command != cmd:
                self.fail("idempotent", tick, f"{r}: refiltering {cmd} gave {again.command}")
            others_exec = [(o, before[o], executed[o]) for o in self.ids if o != r]
            if (
                others_exec != others
                and (again := filter_command(before[r], cmd, others_exec, site)).command != cmd
            ):
                self.fail(
                    "idempotent",
                    tick,
                    f"{r}: {cmd} refused against the others' executed commands ({again.render()})",
                )
            # (b) obstacles, and the walls
            p = after[r]
            for k, box in enumerate(site.inflated_obstacles):
                s, s0 = signed_distance(p.x, p.y, box), self.box0[r][k]
                if s < min(0.0, s0) - TOL:
                    what = "entered" if s0 >= 0.0 else f"went deeper (start {s0:.6f}) into"
                    self.fail(
                        "obstacle",
                        tick,
                        f"{r} {what} inflated obstacles[{k}] {box}: signed distance {s:.6f} at "
                        f"({p.x:.6f}, {p.y:.6f})",
                    )
            out, out0 = distance_to_rect(p.x, p.y, self.free), self.wall0[r]
            if out > out0 + TOL:
                self.fail(
                    "wall", tick, f"{r} {out:.6f} m outside the free space (start {out0:.6f})"
                )
        # (a) robot separation, every pair
        strict = False
        for i, j in self.pairs:
            pa, pb = after[i], after[j]
            d = math.hypot(pa.x - pb.x, pa.y - pb.y)
            bound = self.bound_pair[(i, j)]
            self.min_distance = min(self.min_distance, d)
            close = self.close_pair[(i, j)]
            self.min_margin[close] = min(self.min_margin[close], d - bound)
            strict |= d < bound - TOL
            if d < bound - self.slack - TOL:
                self.fail(
                    "distance",
                    tick,
                    f"{i}-{j}: distance {d:.6f} < min(d_min {site.d_min_m:.6f}, start "
                    f"{self.d0_pair[(i, j)]:.6f}) - slack {self.slack:.6f}; poses {before} -> "
                    f"{after}, requested {requested}, executed {executed}",
                )
        self.strict_distance += strict

    def record(self, rec: dict[str, Any]) -> None:
        self._finite("record", rec, -1)
        try:
            json.dumps(rec, allow_nan=False)
        except ValueError as exc:
            self.fail("finite", -1, f"record does not serialise as strict JSON: {exc}")


# --- trials -----------------------------------------------------------------------------------


def run_method(
    scenario: Scenario, method: str, layout_seed: int, engine: str = "scalar"
) -> tuple[dict, Checker, str]:
    """A rule-set policy's trial, every tick checked, and the engine that ran it: ``run_trial``
    through its observer hook, or (``engine="batch"``) the batch engine's compiled loop with
    its tick trace; a trial the loop hands back runs on the scalar engine."""
    if engine == "batch":
        from sim.batch.engine import run_traced

        rec, trace = run_traced(scenario, policy_rules(method), layout_seed, 0)
        if trace is not None:
            return rec, check_trace(scenario, rec, trace), "batch"
        engine = "scalar (handed back)"
    checker: list[Checker] = []

    def observe(t: Tick) -> None:
        before = {r: o.pose for r, o in t.state.robots.items()}
        if not checker:
            checker.append(Checker(scenario, before))
        checker[0].tick(
            t.tick,
            before,
            t.requested,
            t.verdicts,
            t.poses,
            {"state": t.state, "nominal": t.nominal},
            {r: e.decision.action for r, e in t.evaluations.items()},
        )
        for r, e in t.evaluations.items():  # what `sa-rules verify` assumes of every fact
            for problem in domain_violations(e.facts):
                checker[0].fail("domain", t.tick, f"{r}: {problem}")
        zones = t.state.robot_zone
        if len(t.evaluations) == 2 and (zones is None or len({z.id for z in zones.values()}) == 1):
            # and of the two views of a two-robot situation (about one zone)
            (ra, a), (rb, b) = ((r, e.facts) for r, e in t.evaluations.items())
            for problem in pair_violations(a, b):
                checker[0].fail("pair", t.tick, f"{ra}, {rb}: {problem}")

    rec = run_trial(scenario, policy_rules(method), seed=layout_seed, trial=0, observer=observe)
    if not checker:  # no tick ran (cannot happen for valid fuzz layouts; keep the check honest)
        checker.append(start_checker(scenario, layout_seed))
    checker[0].record(rec)
    return rec, checker[0], engine


def trace_ticks(scenario: Scenario, trace: np.ndarray) -> list[tuple[dict, ...]]:
    """The batch loop's trace (per tick and robot, the columns of ``sim.batch.layout.T``) as
    the scalar engine's types, per tick: (poses before, requested commands, verdicts, poses
    after, nominal commands, requested actions), each keyed by robot id."""
    from sim.batch.layout import ACTIONS as LOOP_ACTIONS
    from sim.batch.layout import STOP_OBSTACLE, STOP_ROBOT, T

    ids, dt = [r.id for r in scenario.spec.robots], scenario.spec.dt_s
    ticks = []
    for rows in trace.tolist():
        tick: tuple[dict, ...] = ({}, {}, {}, {}, {}, {})
        before, requested, verdicts, after, nominal, actions = tick
        for rid, row in zip(ids, rows, strict=True):
            before[rid] = Pose(row[T.X], row[T.Y], row[T.THETA])
            after[rid] = Pose(row[T.X_AFTER], row[T.Y_AFTER], row[T.THETA_AFTER])
            req = requested[rid] = Command(row[T.V], row[T.OMEGA])
            nominal[rid] = Command(row[T.NOMINAL_V], row[T.NOMINAL_OMEGA])
            actions[rid] = LOOP_ACTIONS[int(row[T.ACTION])]
            if not row[T.INTERVENED]:
                verdicts[rid] = Verdict(False, req)
                continue
            reason, k = int(row[T.REASON]), int(row[T.AGAINST])
            why, against = (
                ("robot", ids[k])
                if reason == STOP_ROBOT
                else ("obstacle", f"obstacle[{k}]")
                if reason == STOP_OBSTACLE
                else ("wall", "workspace wall")
            )
            verdicts[rid] = Verdict(
                True, STOP, why, against, row[T.PREDICTED_M], row[T.IN_STEPS] * dt
            )
        ticks.append(tick)
    return ticks


def check_trace(scenario: Scenario, rec: dict[str, Any], trace: np.ndarray) -> Checker:
    """The checks of :func:`run_method`'s observer, on every tick of the batch loop's trace."""
    checker = None
    for t, (before, requested, verdicts, after, nominal, actions) in enumerate(
        trace_ticks(scenario, trace)
    ):
        if checker is None:
            checker = Checker(scenario, before)
        checker.tick(t, before, requested, verdicts, after, {"nominal": nominal}, actions)
    if checker is None:
        checker = start_checker(scenario, rec["seed"])
    checker.record(rec)
    return checker


def start_checker(scenario: Scenario, layout_seed: int) -> Checker:
    """A checker for the trial's start poses (as the world draws them)."""
    world = World(scenario, trial_rng(layout_seed, 0))
    return Checker(scenario, {b.id: b.pose for b in world.bodies})


def toward(pose: Pose, target: Pose, v_max: float, omega_max: float, dt: float) -> Command:
    """Drive straight at ``target``: full speed, turning toward it at up to omega_max."""
    err = wrap_angle(math.atan2(target.y - pose.y, target.x - pose.x) - pose.theta)
    return Command(v_max, min(max(err / dt, -omega_max), omega_max))


def nearest(body: Body, bodies: list[Body]) -> Body:
    """The other robot nearest to ``body`` (the first in scenario order on a tie)."""
    return min(
        (o for o in bodies if o is not body),
        key=lambda o: math.hypot(o.pose.x - body.pose.x, o.pose.y - body.pose.y),
    )


def run_adversarial(
    scenario: Scenario, layout_seed: int, checker: Checker | None = None
) -> dict[str, Any]:
    """Each tick each robot requests a command straight at the nearest other robot (the only
    other one in a two-robot layout); sim/trial.py's filter call.

    The loop is a pure function of the poses, so it ends early once a tick leaves every pose
    unchanged (the robots are held: the rest of the trial would repeat that tick).
    """
    spec, site = scenario.spec, scenario.site
    world = World(scenario, trial_rng(layout_seed, 0))
    dt, c = spec.dt_s, spec.controller
    bodies = world.bodies
    ids = [b.id for b in bodies]
    keys = ("requests", "closing_requests", "stopped_robot", "stopped_obstacle", "stopped_wall")
    stats = {r: Counter(dict.fromkeys(keys, 0)) for r in ids}
    min_d = math.inf
    n_ticks = round(spec.timeout_s / dt)
    tick = 0
    while tick < n_ticks:
        before = {b.id: b.pose for b in bodies}
        target = {b.id: nearest(b, bodies) for b in bodies}
        requested = {
            b.id: toward(b.pose, target[b.id].pose, c.v_max_mps, c.omega_max_radps, dt)
            for b in bodies
        }
        verdicts = {
            b.id: filter_command(
                b.pose,
                requested[b.id],
                [(o.id, o.pose, requested[o.id]) for o in bodies if o is not b],
                site,
            )
            for b in bodies
        }
        world.step(
            {r: v.command for r, v in verdicts.items()},
            dict.fromkeys(ids, Action.PROCEED),
            (tick + 1) * dt,
        )
        after = {b.id: b.pose for b in bodies}
        for b in bodies:
            s = stats[b.id]
            s["requests"] += 1
            p, q, other = before[b.id], step(before[b.id], requested[b.id], dt), target[b.id].pose
            if math.hypot(q.x - other.x, q.y - other.y) < math.hypot(p.x - other.x, p.y - other.y):
                s["closing_requests"] += 1
            v = verdicts[b.id]
            if v.intervened:
                s[f"stopped_{v.reason}"] += 1
        for i, j in combinations(ids, 2):
            a, b2 = after[i], after[j]
            min_d = min(min_d, math.hypot(a.x - b2.x, a.y - b2.y))
        if checker is not None:
            checker.tick(tick, before, requested, verdicts, after)
        tick += 1
        if after == before:
            break
    return {
        "scenario": scenario.name,
        "method": ADVERSARIAL,
        "seed": layout_seed,
        "ticks": tick,
        "held": tick < n_ticks,
        "min_distance_m": min_d,
        "robots": {
            b.id: {"final_pose": list(b.pose), **{k: stats[b.id][k] for k in keys}} for b in bodies
        },
    }


def run_policy(
    scenario: Scenario, policy: str, layout_seed: int, engine: str = "scalar"
) -> tuple[dict, Checker, str]:
    """The trial checked, and what ran it (the adversary: its own loop, on either engine)."""
    if policy == ADVERSARIAL:
        checker = start_checker(scenario, layout_seed)
        rec = run_adversarial(scenario, layout_seed, checker)
        checker.record(rec)
        return rec, checker, ADVERSARIAL
    return run_method(scenario, policy, layout_seed, engine)


def rerun(scenario: Scenario, policy: str, layout_seed: int) -> dict[str, Any]:
    """The same trial again, unobserved, on the scalar engine (the way campaigns run it; for
    a trial checked on the batch engine, this is also the check that both give one record)."""
    if policy == ADVERSARIAL:
        return run_adversarial(scenario, layout_seed)
    return run_trial(scenario, policy_rules(policy), seed=layout_seed, trial=0)


def check_trial(
    layout_seed: int,
    policy: str,
    timeout_s: float = TIMEOUT_S,
    rerun_it: bool = True,
    engine: str = "scalar",
    sites: bool = False,
) -> dict:
    """Run (layout seed, policy) with every invariant checked; a small picklable summary."""
    scenario = make_layout(layout_seed, timeout_s, sites)
    rec, chk, ran_on = run_policy(scenario, policy, layout_seed, engine)
    text = json.dumps(rec)
    if rerun_it:
        again = rerun(scenario, policy, layout_seed)
        if again != rec or json.dumps(again) != text:
            chk.fail("determinism", -1, f"rerun differs: {rec} != {again}")
    return {
        "layout_seed": layout_seed,
        "policy": policy,
        "engine": ran_on,
        "ticks": chk.ticks,
        "violations": dict(chk.violations),
        "messages": chk.messages,
        "robots": len(chk.ids),
        "strict_distance": chk.strict_distance,
        "min_margin_far": chk.min_margin[False],
        "min_margin_close": chk.min_margin[True],
        "started_close": chk.d0 < scenario.spec.d_min_m,
        "near_miss": chk.min_distance < scenario.spec.d_min_m + 0.1,
        "interventions": dict(chk.interventions),
        "actions": dict(chk.actions),
        "action_stops": {f"{a}:{why}": k for (a, why), k in chk.action_stops.items()},
        "success": rec.get("success"),
        "digest": hashlib.sha256(text.encode()).hexdigest(),
    }


def fuzz_trial(
    k: int,
    base_seed: int = 0,
    rerun_every: int = 1,
    timeout_s: float = TIMEOUT_S,
    engine: str = "scalar",
    sites: bool = False,
) -> dict:
    """Run and check trial ``k`` of the campaign (see the module docstring for the plan)."""
    layout_seed, policy = trial_plan(k, base_seed)
    rerun_it = bool(rerun_every) and k % rerun_every == 0
    return {"trial": k, **check_trial(layout_seed, policy, timeout_s, rerun_it, engine, sites)}


def _job(args: tuple[int, int, int, float, str, bool]) -> dict:
    return fuzz_trial(*args)


# --- the command line -------------------------------------------------------------------------


def summarise(results: list[dict], wall_s: float, args: FuzzRun) -> int:
    total: Counter[Any] = Counter()
    ticks: Counter[Any] = Counter()
    inter: Counter[Any] = Counter()
    strict: Counter[Any] = Counter()
    close: Counter[Any] = Counter()
    near: Counter[Any] = Counter()
    success: Counter[Any] = Counter()
    per_policy: Counter[Any] = Counter()
    by_robots: Counter[Any] = Counter()
    actions: Counter[Any] = Counter()
    action_stops: Counter[Any] = Counter()
    trials_with: Counter[Any] = Counter()
    margin = {(p, c): math.inf for p in POLICIES for c in (False, True)}
    bad: list[dict] = []
    engines = Counter(r["engine"] for r in results)
    for r in results:
        p = r["policy"]
        per_policy[p] += 1
        by_robots[r["robots"]] += 1
        for a, n in r["actions"].items():
            actions[(p, a)] += n
            actions[a] += n
            trials_with[(a, r["robots"])] += n > 0
        action_stops.update(r["action_stops"])
        ticks[p] += r["ticks"]
        total.update(r["violations"])
        for reason, n in r["interventions"].items():
            inter[(p, reason)] += n
        strict[p] += r["strict_distance"] > 0
        close[p] += r["started_close"]
        near[p] += r["near_miss"]
        success[p] += bool(r["success"])
        margin[(p, False)] = min(margin[(p, False)], r["min_margin_far"])
        margin[(p, True)] = min(margin[(p, True)], r["min_margin_close"])
        if r["violations"]:
            bad.append(r)
    digest = hashlib.sha256("".join(r["digest"] for r in results).encode()).hexdigest()
    layouts = len({r["layout_seed"] for r in results})
    print(
        f"fuzz: {len(results)} trials = {layouts} random layouts x policies "
        f"({', '.join(POLICIES)}), trial k -> layout k // {len(POLICIES)}, policy k % {len(POLICIES)}; "
        f"base seed {args.seed}, timeout {args.timeout_s:g} s, {args.workers} worker(s)"
    )
    print(
        "trials checked per engine: "
        + ", ".join(f"{e} {n}" for e, n in sorted(engines.items()))
        + (
            " (the determinism rerun is the scalar engine's, so it also checks that both "
            "engines give one record; handed back: a trial the batch loop could not finish)"
            if "batch" in engines
            else ""
        )
    )
    print(
        f"ticks checked: {sum(ticks.values())}; trials by robot count: "
        + ", ".join(f"{n} robots {by_robots[n]}" for n in sorted(by_robots))
    )
    print(
        f"{'policy':<17}{'trials':>7}{'ticks':>9}{'success':>8}{'close':>7}{'near':>6}"
        f"{'stop:robot':>11}{'stop:obst':>10}{'stop:wall':>10}{'margin far':>12}{'margin close':>13}"
    )
    for p in POLICIES:
        if not per_policy[p]:
            continue
        print(
            f"{p:<17}{per_policy[p]:>7}{ticks[p]:>9}{success[p] if p != ADVERSARIAL else '-':>8}"
            f"{close[p]:>7}{near[p]:>6}{inter[(p, 'robot')]:>11}{inter[(p, 'obstacle')]:>10}"
            f"{inter[(p, 'wall')]:>10}{margin[(p, False)]:>12.6f}{margin[(p, True)]:>13.6f}"
        )
    print(
        "  success: every robot arrived; close: trials in which a pair of robots started closer "
        "than d_min; near: two robots came within d_min + 0.1 m; stop:*: robot-ticks on which the "
        "filter replaced a request by zero; margin far / close: smallest distance a pair reached "
        "minus d_min (pairs that started at least d_min apart) / minus its starting distance "
        "(pairs that started closer); the distance invariant allows down to -slack"
    )
    print("requested actions (robot-ticks):")
    print(f"  {'policy':<17}" + "".join(f"{a:>10}" for a in ACTIONS))
    for p in POLICIES:
        if per_policy[p] and p != ADVERSARIAL:
            print(f"  {p:<17}" + "".join(f"{actions[(p, a)]:>10}" for a in ACTIONS))
    print(f"  {'all':<17}" + "".join(f"{actions[a]:>10}" for a in ACTIONS))
    bo_stops = {why: action_stops[f"back_off:{why}"] for why in ("robot", "obstacle", "wall")}
    bo_trials = {n: trials_with[("back_off", n)] for n in sorted(by_robots)}
    print(
        f"back_off coverage: requested on {actions['back_off']} robot-ticks in "
        f"{sum(bo_trials.values())} trials ("
        + ", ".join(f"{n} robots {k}" for n, k in bo_trials.items())
        + f"); the filter replaced it by zero on {sum(bo_stops.values())} ("
        + ", ".join(f"{why} {k}" for why, k in bo_stops.items())
        + ")"
    )
    uncovered = [a for a in ACTIONS if not actions[a]]
    coverage_failed = len(results) >= COVERAGE_MIN_TRIALS and bool(uncovered)
    if coverage_failed:
        print(
            f"COVERAGE FAILURE: {len(results)} trials (>= {COVERAGE_MIN_TRIALS}) never covered: "
            f"{', '.join(uncovered)}; the filter was not checked against every action"
        )
    print(
        "violations: "
        + ", ".join(f"{inv} {total[inv]}" for inv in INVARIANTS)
        + f"  (trials with any violation: {len(bad)})"
    )
    print(
        "info: trials below the slack-free bound min(d_min, d0): "
        + ", ".join(f"{p} {strict[p]}" for p in POLICIES)
    )
    for r in bad[:20]:
        print(
            f"VIOLATION trial {r['trial']} layout {r['layout_seed']} {r['policy']}: {r['violations']}"
        )
        for m in r["messages"][:3]:
            print(f"    {m}")
        print(
            f"    reproduce: sa-rules fuzz --layout {r['layout_seed']} "
            f"--policy {r['policy']} --timeout {args.timeout_s:g}"
            f"{' --sites' if args.sites else ''}"
        )
    if len(bad) > 20:
        print(f"... and {len(bad) - 20} more violating trials")
    print(f"violating layout seeds: {sorted({r['layout_seed'] for r in bad}) or 'none'}")
    print(f"records digest: {digest}")
    print(f"wall time: {wall_s:.1f} s ({len(results) / max(wall_s, 1e-9):.0f} trials/s)")
    return 1 if bad or coverage_failed else 0


def replay(
    layout: int, policy: str | None, engine: str, timeout_s: float, sites: bool = False
) -> int:
    """One layout seed, verbosely: the layout, then each policy's ticks, bounds and violations."""
    text, attempts = layout_doc(layout, timeout_s, sites)
    print(f"layout {layout} (valid after {attempts} candidate(s)):")
    print(json.dumps(json.loads(text), indent=1))
    scenario = make_layout(layout, timeout_s, sites)
    status = 0
    for name in [policy] if policy else POLICIES:
        rec, chk, ran_on = run_policy(scenario, name, layout, engine)
        if rerun(scenario, name, layout) != rec:
            chk.fail("determinism", -1, "rerun differs")
        print(
            f"\n{name} ({ran_on}): {chk.ticks} ticks, d0 {chk.d0:.6f}, min distance {chk.min_distance:.6f}, "
            f"bound {chk.bound:.6f} - slack {chk.slack:.6f}, interventions {dict(chk.interventions)}"
        )
        if chk.actions:
            print(f"  requested actions (robot-ticks): {dict(chk.actions)}")
        print(f"  violations: {dict(chk.violations) or 'none'}")
        for m in chk.messages:
            print(f"    {m}")
        status |= bool(chk.violations)
    return status


@dataclass(frozen=True)
class FuzzRun:
    """One fuzz campaign: ``trials`` trials (layouts x the five policies) from base ``seed``."""

    trials: int = 10_000
    seed: int = 0
    workers: int = 2
    timeout_s: float = TIMEOUT_S
    rerun_every: int = 1
    """Rerun every K-th trial for determinism (0: none)."""
    engine: str = "scalar"
    sites: bool = False
    """Fuzz sites: several zones (some chained), waiting points per zone, occupancy grids."""


def load_engine(engine: str) -> None:
    """Load the batch engine's loop and the rule-set policies' kernels before workers fork."""
    if engine == "batch":
        import sim.batch

        if not sim.batch.installed():
            raise SaRulesError(sim.batch.NEEDS_NUMBA, field="--engine")
        sim.batch.load([policy_rules(p) for p in POLICIES if p != ADVERSARIAL])


def fuzz(run: FuzzRun) -> int:
    """Run the campaign, print its report; 1 if an invariant was violated or coverage is missing."""
    load_engine(run.engine)
    jobs = [
        (k, run.seed, run.rerun_every, run.timeout_s, run.engine, run.sites)
        for k in range(run.trials)
    ]
    t0 = time.perf_counter()
    if run.workers <= 1:
        results = [_job(j) for j in jobs]
    else:
        # whole layouts per chunk (5 consecutive trials share one cached layout)
        chunk = max(
            len(POLICIES),
            min(40, len(jobs) // (run.workers * 16)) // len(POLICIES) * len(POLICIES),
        )
        with ProcessPoolExecutor(max_workers=run.workers) as pool:
            results = list(pool.map(_job, jobs, chunksize=chunk))
    return summarise(results, time.perf_counter() - t0, run)
