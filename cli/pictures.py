"""Pictures of scenarios, trials and campaigns (matplotlib, Agg backend).

The only module that imports matplotlib; ``cli.main`` imports it inside the commands that
draw, so ``sa-rules --help`` and ``sa-rules trials`` never pay for it. Figures are built as
plain :class:`~matplotlib.figure.Figure` objects (no pyplot state) so that tests can read the
drawn data back, and files are written atomically.
"""

from __future__ import annotations

import io
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import matplotlib
import numpy as np
import numpy.typing as npt

matplotlib.use("Agg")

from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch, Rectangle  # noqa: E402

from sa_rules.common import Action  # noqa: E402
from sa_rules.errors import SaRulesError  # noqa: E402
from sa_rules.geometry import Rect, inside  # noqa: E402
from sa_rules.motion import Pose  # noqa: E402
from sa_rules.planning import Plan  # noqa: E402
from sa_rules.rules import RuleSet  # noqa: E402
from sa_rules.site_map import OccupancyMap  # noqa: E402
from sa_rules.state import SiteZone  # noqa: E402
from sim.scenario import Scenario  # noqa: E402
from sim.trial import Tick, run_trial  # noqa: E402
from sim.world import start_detours  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

DPI = 100
TRIAL_SIZE_IN = (15.0, 8.0)
LAYOUT_SIZE_IN = (8.0, 5.8)
SUMMARY_SIZE_IN = (12.0, 8.0)
GIF_SIZE_IN, GIF_DPI = (4.8, 4.8), 80
GIF_FPS, GIF_MAX_FRAMES = 12, 90

AT_GOAL = "at goal"
DECISION_COLORS = {
    "proceed": "#2ca02c",
    "yield": "#ff7f0e",
    "wait": "#17becf",
    "recover": "#1f77b4",
    "back_off": "#bcbd22",
    AT_GOAL: "#b0b0b0",
}
assert set(DECISION_COLORS) == {*Action, AT_GOAL}, "every action needs a colour"
ROBOT_COLORS = (
    "#222222",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#393b79",
    "#637939",
    "#8c6d31",
    "#843c39",
)
ROBOT_LINESTYLES = ("-", "--", "-.", ":")
METHOD_COLORS = ("#8c8c8c", "#e6a23c", "#2a9d8f", "#6a4c93", "#c44e52")
STOP_MARKER: dict[str, Any] = {
    "marker": "X",
    "ms": 10,
    "color": "black",
    "mfc": "#ff3030",
    "zorder": 5,
}
STOP_BAR: dict[str, Any] = {"fc": "#ff3030", "ec": "black", "lw": 0.8}
ZONE_COLOR, OBSTACLE_COLOR = "#f2d16b", "#7f7f7f"
MAP_FREE, MAP_OCCUPIED, MAP_UNKNOWN = (255, 255, 255), (51, 51, 51), (176, 176, 176)
"""A map's cells: free white, occupied dark, unknown grey (RGB, 0..255)."""
FONT: dict[RcKeyType, Any] = {
    "font.size": 11,
    "axes.titlesize": 12,
    "axes.labelsize": 11,
    "legend.fontsize": 9.5,
}


@dataclass
class Recording:
    """One trial as the pictures need it, collected by an observer of ``run_trial``.

    Instant 0 is the initial pose and instant k+1 the pose after tick k, so ``poses`` and
    ``t_s`` have one more entry than the per-tick lists (``actions``, ``intervened``, ``v_mps``).
    """

    ids: list[str]
    dt_s: float
    t_s: list[float] = field(default_factory=list)
    poses: dict[str, list[Pose]] = field(default_factory=dict)
    actions: dict[str, list[str]] = field(default_factory=dict)
    intervened: dict[str, list[bool]] = field(default_factory=dict)
    v_mps: dict[str, list[float]] = field(default_factory=dict)
    record: dict[str, Any] = field(default_factory=dict)
    detours: dict[str, list[Plan]] = field(default_factory=dict)
    """Each robot's planned detours, in the order they were made."""

    def observe(self, t: Tick) -> None:
        if not self.t_s:
            self.t_s.append(t.state.t_s)
            for rid in self.ids:
                self.poses[rid] = [Pose(*t.state.robots[rid].pose)]
        self.t_s.append(t.state.t_s + self.dt_s)
        for rid in self.ids:
            done = t.state.robots[rid].at_goal
            act = AT_GOAL if done else t.evaluations[rid].decision.action.value
            if act == "proceed" and t.state.robots[rid].on_recovery:
                act = "recover"  # proceeding along the recovery path is drawn as recovery
            self.actions.setdefault(rid, []).append(act)
            self.intervened.setdefault(rid, []).append(t.verdicts[rid].intervened)
            self.v_mps.setdefault(rid, []).append(t.verdicts[rid].command.v)
            self.poses[rid].append(Pose(*t.poses[rid]))
        for rid, plan in t.detours.items():
            plans = self.detours.setdefault(rid, [])
            if plan.ok and (not plans or plans[-1] is not plan):
                plans.append(plan)

    def distance_m(self) -> list[float]:
        """The smallest centre-to-centre distance between any two robots, per instant."""
        out = []
        for k in range(len(self.t_s)):
            pts = [self.poses[rid][k][:2] for rid in self.ids]
            out.append(min(math.dist(a, b) for i, a in enumerate(pts) for b in pts[:i]))
        return out

    def action_at(self, rid: str, k: int) -> str:
        """The decision a robot is acting on at instant k (the last one at the final instant)."""
        acts = self.actions[rid]
        return acts[min(k, len(acts) - 1)]


def record_trial(scenario: Scenario, rules: RuleSet, seed: int = 0, trial: int = 0) -> Recording:
    """Run one trial and keep what the pictures draw."""
    rec = Recording([r.id for r in scenario.spec.robots], scenario.spec.dt_s)
    rec.record = run_trial(scenario, rules, seed, trial, observer=rec.observe)
    return rec


# ---------------------------------------------------------------------------------- the map


def _rect(r: Rect, **kw: Any) -> Rectangle:
    return Rectangle((r.xmin, r.ymin), r.xmax - r.xmin, r.ymax - r.ymin, **kw)


def map_image(occupancy: OccupancyMap) -> npt.NDArray[np.uint8]:
    """The map's cells as RGB, rows from the bottom (draw with ``origin="lower"``): free white,
    occupied dark, unknown grey, scale/raw's in-between values 1..99 shaded between."""
    values = occupancy.occupancy
    known = np.clip(values, 0, 100).astype(np.float32) / 100.0
    free, occupied = np.array(MAP_FREE, np.float32), np.array(MAP_OCCUPIED, np.float32)
    shade = free + (occupied - free) * known[..., None]
    rgb = np.rint(shade).astype(np.uint8)
    rgb[values < 0] = MAP_UNKNOWN
    return rgb


def draw_map(ax, occupancy: OccupancyMap) -> None:
    """The map beneath everything else, each cell where the engine puts it."""
    b = occupancy.bounds
    ax.imshow(
        map_image(occupancy),
        extent=(b.xmin, b.xmax, b.ymin, b.ymax),
        origin="lower",
        interpolation="nearest",
        zorder=-1,
        gid="map",
    )


def map_handles(occupancy: OccupancyMap) -> list:
    """Legend entries for the kinds of cell the map has (besides free)."""
    values = occupancy.occupancy
    out = []
    if (values > 0).any():
        out.append(Patch(fc=_hex(MAP_OCCUPIED), ec="black", label="occupied (map)"))
    if (values < 0).any():
        out.append(Patch(fc=_hex(MAP_UNKNOWN), ec="black", label="unknown (map)"))
    return out


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#" + "".join(f"{v:02x}" for v in rgb)


def draw_site(ax, scenario: Scenario) -> tuple[SiteZone, ...]:
    """The map (if any), workspace, shared zones and obstacles; returns the zones."""
    spec = scenario.spec
    ws = spec.workspace.rect
    ax.add_patch(_rect(ws, fill=False, lw=1.5, ec="black"))
    if scenario.map is not None:
        draw_map(ax, scenario.map)
    zones = scenario.site.shared_zones
    for z in zones:
        ax.add_patch(
            _rect(z.rect, fc=ZONE_COLOR, ec="#b8962e", alpha=0.45, zorder=0, gid=f"zone:{z.id}")
        )
        if len(zones) > 1:  # named inside its top edge, clear of routes through the centre
            ax.annotate(
                z.id,
                ((z.rect.xmin + z.rect.xmax) / 2, z.rect.ymax),
                xytext=(0, -2),
                textcoords="offset points",
                ha="center",
                va="top",
                fontsize=9,
                color="#7a5c00",
                zorder=1,
                gid=f"zone_label:{z.id}",
            )
    for o in spec.obstacles:
        ax.add_patch(_rect(o.rect, fc=OBSTACLE_COLOR, ec="black", zorder=1))
        ax.add_patch(
            _rect(o.rect.inflated(spec.footprint_radius_m), fill=False, ls="--", ec="black", lw=1)
        )
    return zones


def draw_layout(ax, scenario: Scenario, *, labels: bool = True) -> list:
    """The map (if any), workspace, shared zones, obstacles, and every robot's planned routes
    and waiting points; returns legend handles."""
    spec = scenario.spec
    ws = spec.workspace.rect
    zones = draw_site(ax, scenario)
    for i, r in enumerate(spec.robots):
        c = ROBOT_COLORS[i % len(ROBOT_COLORS)]
        start = (r.start.x_m, r.start.y_m)
        xs, ys = zip(start, *r.default_path, strict=True)
        ax.plot(xs, ys, ls=":", marker=".", ms=6, color=c, lw=1.3)
        if r.recovery:
            xs, ys = zip(*r.recovery, strict=True)  # taken up from wherever the robot is
            ax.plot(xs, ys, ls="-.", marker=".", ms=6, color=c, lw=1.3, alpha=0.8)
        for zid, point in scenario.waiting.get(r.id, {}).items():
            ax.plot(*point, marker="s", ms=9, mfc="white", mec=c, mew=1.8, ls="none",
                    gid=f"waiting:{r.id}:{zid}")  # fmt: skip
        ax.plot(*start, marker="o", ms=9, color=c, ls="none", zorder=4)
        ax.plot(*r.goal, marker="*", ms=15, color=c, mec="white", ls="none", zorder=4)
        if labels:
            back = math.radians(r.start.heading_deg) + math.pi
            ax.annotate(
                r.id,
                start,
                xytext=(13 * math.cos(back), 13 * math.sin(back)),
                textcoords="offset points",
                ha="center",
                va="center",
                fontsize=11,
                fontweight="bold",
                color=c,
            )
    pad = 0.1
    ax.set_xlim(ws.xmin - pad, ws.xmax + pad)
    ax.set_ylim(ws.ymin - pad, ws.ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.4, alpha=0.5)
    grey = "#555555"
    handles = [
        Patch(
            fc=ZONE_COLOR,
            ec="#b8962e",
            alpha=0.45,
            label="shared zone" if len(zones) == 1 else "shared zones",
        ),
        Line2D([], [], ls=":", marker=".", color=grey, label="default waypoints"),
        Line2D([], [], ls="none", marker="s", mfc="white", mec=grey, label="waiting point"),
        Line2D([], [], ls="none", marker="o", color=grey, label="start"),
        Line2D([], [], ls="none", marker="*", ms=12, color=grey, label="goal"),
    ]
    if any(r.recovery for r in spec.robots):
        handles.insert(2, Line2D([], [], ls="-.", color=grey, label="recovery path"))
    if scenario.map is not None:
        handles += map_handles(scenario.map)
    if spec.obstacles:
        handles += [
            Patch(fc=OBSTACLE_COLOR, ec="black", label="obstacle"),
            Patch(
                fill=False, ls="--", ec="black", label=f"+ footprint {spec.footprint_radius_m:g} m"
            ),
        ]
    return handles


def draw_detours(ax, scenario: Scenario, detours: dict[str, list[Plan]]) -> list:
    """Planned detours, each from where it was planned (dashed, diamond corners), and the
    obstacles inflated by the plans' clearance (dotted); returns legend handles."""
    ids = [r.id for r in scenario.spec.robots]
    plans = [(rid, p) for rid, ps in detours.items() for p in ps]
    for rid, plan in plans:
        c = ROBOT_COLORS[ids.index(rid) % len(ROBOT_COLORS)]
        assert plan.path is not None  # only plans that are ok are drawn (Recording, layout_figure)
        xs, ys = zip(plan.origin, *plan.path, strict=True)
        ax.plot(xs, ys, ls="--", marker="D", ms=4, color=c, lw=1.6, gid=f"detour:{rid}")
    if not plans:
        return []
    clearance = max(p.clearance_m for _, p in plans)
    for o in scenario.spec.obstacles:
        ax.add_patch(_rect(o.rect.inflated(clearance), fill=False, ls=":", ec="black", lw=0.8))
    grey = "#555555"
    return [
        Line2D([], [], ls="--", marker="D", ms=4, color=grey, label="planned detour"),
        Patch(fill=False, ls=":", ec="black", label=f"+ plan clearance {clearance:.2f} m"),
    ]


def _footprint(ax, pose: Pose, radius: float, color: str, **kw: Any) -> tuple[Circle, Line2D]:
    circle = Circle(pose[:2], radius, fill=False, ec=color, **kw)
    ax.add_patch(circle)
    (tick,) = ax.plot(*_heading(pose, radius), color=color, lw=kw.get("lw", 1.2))
    return circle, tick


def _heading(pose: Pose, radius: float) -> tuple[list[float], list[float]]:
    x, y, th = pose
    return [x, x + radius * math.cos(th)], [y, y + radius * math.sin(th)]


L = TypeVar("L")


def _runs(labels: Sequence[L]) -> list[tuple[int, int, L]]:
    """Maximal runs of equal labels as (first index, end index exclusive, label)."""
    out: list[tuple[int, int, L]] = []
    for k, lab in enumerate(labels):
        if out and out[-1][2] == lab:
            out[-1] = (out[-1][0], k + 1, lab)
        else:
            out.append((k, k + 1, lab))
    return out


def footprint_every_s(duration_s: float) -> float:
    """A few seconds between drawn footprints: about eight per trial, at least 2 s apart."""
    return max(2.0, float(math.ceil(duration_s / 8)))


def layout_figure(scenario: Scenario) -> Figure:
    """The layout alone, for checking a scenario being written."""
    with matplotlib.rc_context(FONT):
        fig = Figure(figsize=LAYOUT_SIZE_IN, dpi=DPI, layout="constrained")
        ax = fig.add_subplot()
        handles = draw_layout(ax, scenario)
        detours = {rid: [p] for rid, p in start_detours(scenario).items() if p.ok}
        handles += draw_detours(ax, scenario, detours)
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1), borderaxespad=0)
        ax.set_title(f"{scenario.spec.title} ({scenario.name}): layout")
    return fig


def trial_figure(scenario: Scenario, rec: Recording) -> Figure:
    """Map of the trial beside its distance, speed and decision time series."""
    spec, r = scenario.spec, rec.record
    with matplotlib.rc_context(FONT):
        fig = Figure(figsize=TRIAL_SIZE_IN, dpi=DPI, layout="constrained")
        grid = fig.add_gridspec(3, 2, width_ratios=[1.0, 1.05], height_ratios=[1, 1, 0.8])
        ax = fig.add_subplot(grid[:, 0])
        handles = draw_layout(ax, scenario)
        handles += draw_detours(ax, scenario, rec.detours)
        every = footprint_every_s(r["time_s"])
        stride = max(1, round(every / rec.dt_s))
        for i, rid in enumerate(rec.ids):
            c = ROBOT_COLORS[i % len(ROBOT_COLORS)]
            poses = rec.poses[rid]
            xs, ys = [p.x for p in poses], [p.y for p in poses]
            segs = [[(xs[k], ys[k]), (xs[k + 1], ys[k + 1])] for k in range(len(poses) - 1)]
            colors = [DECISION_COLORS[a] for a in rec.actions[rid]]
            ax.add_collection(LineCollection(segs, colors=colors, lw=5, alpha=0.75, zorder=2))
            ax.plot(xs, ys, color=c, lw=1.0, zorder=3, gid=f"trajectory:{rid}")
            for k in range(0, len(poses), stride):
                _footprint(ax, poses[k], spec.footprint_radius_m, c, lw=1.0, alpha=0.6, zorder=3)
            for start, end, act in _runs(rec.actions[rid]):
                if act in ("yield", "wait") and (end - start) * rec.dt_s >= 1.0:
                    p, color = poses[end], DECISION_COLORS[act]
                    ax.plot(p.x, p.y, "o", ms=11, mfc="none", mec=color, mew=2.5)
                    left = p.x > sum(spec.workspace.x_m) / 2  # keep the text inside the map
                    ax.annotate(
                        f"{rid} {act}s {rec.t_s[start]:.1f}–{rec.t_s[end]:.1f} s",
                        p[:2],
                        xytext=(-10 if left else 10, -20),
                        textcoords="offset points",
                        ha="right" if left else "left",
                        fontsize=9.5,
                        color=color,
                        bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1},
                    )
            hit = [poses[k] for k, v in enumerate(rec.intervened[rid]) if v]
            if hit:
                xs, ys = [p.x for p in hit], [p.y for p in hit]
                ax.plot(xs, ys, ls="none", gid=f"interventions:{rid}", **STOP_MARKER)
        handles += [
            Line2D([], [], color=DECISION_COLORS[a], lw=5, alpha=0.75, label=a)
            for a in DECISION_COLORS
        ]
        handles += [
            Line2D([], [], ls="none", label="safety filter stop", **STOP_MARKER),
            Patch(**STOP_BAR, label="held by the filter"),
            Line2D(
                [],
                [],
                ls="none",
                marker="o",
                ms=12,
                mfc="none",
                mec="#555555",
                label=f"footprint every {every:g} s",
            ),
        ]
        fig.legend(handles=handles, loc="outside lower center", ncol=9, frameon=False)
        _time_series(fig, grid, spec, rec)
        outcome = (
            f"success in {r['time_s']:.1f} s"
            if r["success"]
            else f"failure (timeout {r['time_s']:.0f} s)"
        )
        fig.suptitle(
            f"{spec.title} ({scenario.name}) × {r['method']} · seed {r['seed']} trial {r['trial']}"
            f" · {outcome}",
            fontsize=14,
            fontweight="bold",
        )
    return fig


def _time_series(fig: Figure, grid, spec, rec: Recording) -> None:
    ticks_t = rec.t_s[:-1]
    ax_d = fig.add_subplot(grid[0, 1])
    pair = "–".join(rec.ids) if len(rec.ids) == 2 else "closest pair"
    ax_d.plot(rec.t_s, rec.distance_m(), color="black", lw=1.6, label=f"distance {pair}")
    ax_d.axhline(
        spec.d_min_m, color="#d62728", ls="--", lw=1.2, label=f"d_min = {spec.d_min_m:g} m"
    )
    ax_d.set_ylim(bottom=0)
    ax_d.set_ylabel("distance (m)")
    ax_d.legend(loc="best")
    ax_v = fig.add_subplot(grid[1, 1], sharex=ax_d)
    for i, rid in enumerate(rec.ids):
        c = ROBOT_COLORS[i % len(ROBOT_COLORS)]
        ls = ROBOT_LINESTYLES[i % len(ROBOT_LINESTYLES)]
        ax_v.step(
            ticks_t, rec.v_mps[rid], where="post", color=c, ls=ls, lw=1.6, label=f"{rid} speed"
        )
    v_max = spec.controller.v_max_mps
    ax_v.axhline(v_max, color="#999999", ls=":", lw=1, label="v_max")
    ax_v.set_ylim(-0.02 * v_max, 1.4 * v_max)
    ax_v.set_ylabel("speed (m/s)")
    ax_v.legend(loc="upper right", ncol=3)
    ax_a = fig.add_subplot(grid[2, 1], sharex=ax_d)
    for i, rid in enumerate(rec.ids):
        runs = _runs(rec.actions[rid])
        for start, end, act in runs:
            ax_a.broken_barh(
                [(rec.t_s[start], rec.t_s[end] - rec.t_s[start])],
                (i - 0.35, 0.7),
                color=DECISION_COLORS[act],
            )
        held = [
            (rec.t_s[a], rec.t_s[b] - rec.t_s[a]) for a, b, v in _runs(rec.intervened[rid]) if v
        ]
        ax_a.broken_barh(held, (i + 0.15, 0.2), **STOP_BAR)
    ax_a.set_yticks(range(len(rec.ids)), rec.ids)
    ax_a.set_ylim(len(rec.ids) - 0.45, -0.55)
    ax_a.set_xlabel("time (s)")
    ax_a.set_ylabel("decision")
    ax_a.set_xlim(0, rec.t_s[-1])
    for a in (ax_d, ax_v, ax_a):
        a.grid(True, axis="x", lw=0.4, alpha=0.6)


# ------------------------------------------------------------------------------- animation


def gif_instants(n_instants: int, max_frames: int = GIF_MAX_FRAMES) -> list[int]:
    """The instants a GIF shows: evenly spread, always the first and the last, no repeats."""
    if n_instants <= max_frames:
        return list(range(n_instants))
    step = (n_instants - 1) / (max_frames - 1)
    return sorted({round(j * step) for j in range(max_frames)})


def gif_frames(scenario: Scenario, rec: Recording) -> list:
    """One palette image per sampled instant (Pillow).

    The static map is rendered once; each frame restores it and draws only the moving artists
    (blitting), which is about twenty times faster than redrawing the figure.
    """
    from PIL import Image

    spec, r = scenario.spec, rec.record
    radius = spec.footprint_radius_m
    with matplotlib.rc_context({**FONT, "font.size": 9, "axes.labelsize": 9}):
        fig = Figure(figsize=GIF_SIZE_IN, dpi=GIF_DPI, layout="constrained")
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        draw_layout(ax, scenario, labels=False)
        ax.set_title(
            f"{scenario.name} × {r['method']} · seed {r['seed']} trial {r['trial']}", fontsize=9
        )
        shared = scenario.site.shared_zones
        zones = [ax.add_patch(_rect(z.rect, fc="#e4572e", alpha=0.35, zorder=0)) for z in shared]
        dynamic: list = [*zones]
        robots = []
        for i, rid in enumerate(rec.ids):
            c = ROBOT_COLORS[i % len(ROBOT_COLORS)]
            (trail,) = ax.plot([], [], color=c, lw=1.2)
            circle, heading = _footprint(ax, rec.poses[rid][0], radius, c, lw=2)
            label = ax.text(0, 0, "", ha="center", fontsize=9, fontweight="bold", color=c)
            label.set_bbox({"fc": "white", "alpha": 0.9, "lw": 1.5, "pad": 2})
            robots.append((rid, trail, circle, heading, label))
            dynamic += [trail, circle, heading, label]
        clock = ax.text(
            0.02, 0.975, "", transform=ax.transAxes, va="top", fontsize=10, fontweight="bold"
        )
        clock.set_bbox({"fc": "white", "ec": "none", "alpha": 0.9, "pad": 1})
        dynamic.append(clock)
        for a in dynamic:
            a.set_animated(True)
        canvas.draw()
        fig.set_layout_engine("none")
        background = canvas.copy_from_bbox(fig.bbox)
        frames = []
        for k in gif_instants(len(rec.t_s)):
            occupied = [False] * len(shared)
            for rid, trail, circle, heading, label in robots:
                poses = rec.poses[rid]
                p = poses[k]
                trail.set_data([q.x for q in poses[: k + 1]], [q.y for q in poses[: k + 1]])
                circle.center = (p.x, p.y)
                heading.set_data(*_heading(p, radius))
                act = rec.action_at(rid, k)
                label.set_position((p.x, p.y + radius + 0.08))
                flags = rec.intervened[rid]
                stopped = flags[min(k, len(flags) - 1)]
                label.set_text(f"{rid}: {act}" + (" · filter stop" if stopped else ""))
                bbox = label.get_bbox_patch()
                assert bbox is not None  # the labels are made with a bbox
                bbox.set_edgecolor(DECISION_COLORS[act])
                for j, z in enumerate(shared):
                    occupied[j] |= inside(p.x, p.y, z.rect)
            for patch, busy in zip(zones, occupied, strict=True):
                patch.set_visible(busy)
            clock.set_text(f"t = {rec.t_s[k]:5.1f} s" + _occupied_text(shared, occupied))
            canvas.restore_region(background)
            for a in dynamic:
                ax.draw_artist(a)
            rgba = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba())
            frames.append(rgba.convert("RGB"))
    # One palette for all frames keeps colours steady and lets the GIF store only what changed.
    w, h = frames[0].size
    montage = Image.new("RGB", (w, h * len(frames)))
    for j, f in enumerate(frames):
        montage.paste(f, (0, h * j))
    palette = montage.quantize(colors=64)
    return [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]


def _occupied_text(zones: Sequence[SiteZone], occupied: Sequence[bool]) -> str:
    """What the GIF's clock says of the zones: "zone occupied" with one, else which ones."""
    if len(zones) == 1:
        return "   zone occupied" if occupied[0] else ""
    busy = [z.id for z, o in zip(zones, occupied, strict=True) if o]
    return f"   occupied: {', '.join(busy)}" if busy else ""


def write_gif(scenario: Scenario, rec: Recording, path: Path) -> None:
    frames = gif_frames(scenario, rec)
    durations = [round(1000 / GIF_FPS)] * len(frames)
    durations[-1] = 1500  # hold the outcome before looping

    def save(tmp: str) -> None:
        frames[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=frames[1:],
            duration=durations,
            loop=0,
            optimize=False,
        )

    _atomic(path, save)


# ------------------------------------------------------------------------------ campaigns


def _pooled(cells: list[dict[str, Any]], key: str) -> dict[str, float]:
    """Mean and population std over the trials of several cells, from their own mean ± std."""
    n = sum(c["trials"] for c in cells)
    mean = sum(c["trials"] * c[key]["mean"] for c in cells) / n
    second = sum(c["trials"] * (c[key]["std"] ** 2 + c[key]["mean"] ** 2) for c in cells) / n
    return {"mean": mean, "std": math.sqrt(max(0.0, second - mean**2))}


def summary_table(
    cells: list[dict[str, Any]], overall: list[dict[str, Any]]
) -> tuple[list[str], list[str], dict[str, dict[tuple[str, str], tuple[float, float]]]]:
    """(groups, methods, metric → (group, method) → (value, error bar)); groups end with 'overall'."""
    groups = list(dict.fromkeys(c["scenario"] for c in cells)) + ["overall"]
    methods = list(dict.fromkeys(c["method"] for c in cells))
    data: dict[str, dict[tuple[str, str], tuple[float, float]]] = {
        "success": {},
        "time_s": {},
        "stops": {},
        "conflicts": {},
    }
    fields = {"time_s": "time_s", "stops": "stops", "conflicts": "conflicts"}  # as Table I
    for c in cells:
        g = (c["scenario"], c["method"])
        data["success"][g] = (100 * c["success_rate"], 0.0)
        for key, f in fields.items():
            data[key][g] = (c[f]["mean"], c[f]["std"])
    for line in overall:
        m = line["method"]
        data["success"][("overall", m)] = (100 * line["success_rate"], 0.0)
        mine = [c for c in cells if c["method"] == m]
        for key, f in fields.items():
            p = _pooled(mine, f)
            data[key][("overall", m)] = (p["mean"], p["std"])
    return groups, methods, data


def summary_figure(cells: list[dict[str, Any]], overall: list[dict[str, Any]]) -> Figure:
    """The paper's Figure 2: four grouped bar charts, groups = scenarios + overall, bars = methods."""
    groups, methods, data = summary_table(cells, overall)
    panels = [
        ("success", "Success rate (%)", "{:.0f}%"),
        ("time_s", "Completion time (s), mean ± std", "{:.1f}"),
        ("stops", "Safety stops per trial, mean ± std", "{:.4g}"),  # 115, not 115.00
        ("conflicts", "Shared-zone conflicts per trial, mean ± std", "{:.2f}"),
    ]
    n_trials = sorted({c["trials"] for c in cells})
    with matplotlib.rc_context(FONT):
        fig = Figure(figsize=SUMMARY_SIZE_IN, dpi=DPI, layout="constrained")
        axes = fig.subplots(2, 2)
        width = 0.8 / len(methods)
        for ax, (key, title, fmt) in zip(axes.flat, panels, strict=True):
            top = 0.0
            for j, m in enumerate(methods):
                xs = [g + (j - (len(methods) - 1) / 2) * width for g in range(len(groups))]
                vals = [data[key].get((grp, m), (math.nan, 0.0)) for grp in groups]
                ys, errs = [v for v, _ in vals], [e for _, e in vals]
                bars = ax.bar(
                    xs,
                    ys,
                    width * 0.92,
                    yerr=errs if any(errs) else None,
                    capsize=3,
                    color=METHOD_COLORS[j % len(METHOD_COLORS)],
                    label=m,
                    gid=f"{key}:{m}",
                )
                ax.bar_label(bars, labels=[fmt.format(y) for y in ys], fontsize=8, padding=2)
                top = max([top, *(y + e for y, e in zip(ys, errs, strict=True) if y == y)])
            ax.set_xticks(range(len(groups)), [g.replace("_", "\n", 1) for g in groups])
            ax.set_title(title)
            ax.set_ylim(0, (top or 1.0) * 1.18)
            ax.grid(True, axis="y", lw=0.4, alpha=0.6)
            ax.set_axisbelow(True)
        axes[0, 0].set_ylim(0, 115)
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=len(methods), frameon=False)
        per = "/".join(str(n) for n in n_trials)
        n_sc, n_m = len(groups) - 1, len(methods)
        fig.suptitle(
            f"{n_sc} scenario{'s' * (n_sc != 1)} × {n_m} method{'s' * (n_m != 1)}, {per} trials "
            "per cell (mean ± population std; overall pools every trial of a method)",
            fontsize=14,
            fontweight="bold",
        )
    return fig


# ---------------------------------------------------------------------------------- files


def _atomic(path: Path, write: Callable[[str], None]) -> None:
    """Let ``write`` fill a temporary file beside ``path``, then rename it: never half a file."""
    tmp = str(path) + ".tmp"
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; a picture is an ordinary file
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise SaRulesError(f"cannot write the picture ({exc.strerror or exc})", file=path) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_png(fig: Figure, path: Path) -> None:
    """Write ``fig`` as a PNG of exactly figsize × dpi pixels (no bbox cropping)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=fig.dpi, metadata={"Software": None})

    def write(tmp: str) -> None:
        Path(tmp).write_bytes(buf.getvalue())

    _atomic(path, write)


def shift_curve(entries: list[dict[str, Any]], path: Path) -> None:
    """Tasks per hour against fleet size, one line per rule set; hollow markers: entries with
    zone conflicts or collisions."""
    entries = [e for e in entries if e.get("faults") is None]
    fig = Figure(figsize=(6.4, 4.2), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    names = list(dict.fromkeys(e["rules"] for e in entries))
    for name in names:
        mine = sorted((e for e in entries if e["rules"] == name), key=lambda e: e["robots"])
        xs = [e["robots"] for e in mine]
        (line,) = ax.plot(xs, [e["tasks_per_hour"] for e in mine], marker="o", label=name)
        bad = [e for e in mine if e["conflicts"] or e["collisions"]]
        if bad:
            ax.plot(
                [e["robots"] for e in bad], [e["tasks_per_hour"] for e in bad], ls="none",
                marker="o", mfc="white", mec=line.get_color(), ms=9,
            )  # fmt: skip
    first = entries[0]
    ax.set_xlabel("robots")
    ax.set_ylabel("tasks per hour")
    ax.set_xticks(sorted({e["robots"] for e in entries}))
    ax.set_ylim(bottom=0)
    ax.set_title(f"{first['site']}: {first['hours']:g} h shifts, {len(first['seeds'])} seed(s)")
    ax.grid(alpha=0.3)
    ax.legend(title="hollow: conflicts or collisions", fontsize=8, title_fontsize=8)
    fig.tight_layout()
    save_png(fig, path)


def shift_heatmap(entries: list[dict[str, Any]], scenario: Scenario, path: Path) -> None:
    """Where the robots of the largest fleet waited (a wait, or a yield on the way), summed over
    the seeds, one panel per rule set, over the site's layout."""
    n = max(e["robots"] for e in entries)
    mine = [e for e in entries if e["robots"] == n and e.get("faults") is None]
    ws = scenario.spec.workspace.rect
    aspect = (ws.ymax - ws.ymin) / (ws.xmax - ws.xmin)
    fig = Figure(figsize=(4.2 * len(mine), 4.2 * aspect + 0.8), dpi=100)
    FigureCanvasAgg(fig)
    for k, e in enumerate(mine):
        ax = fig.add_subplot(1, len(mine), k + 1)
        draw_site(ax, scenario)
        _draw_work(ax, scenario)
        first = e["shifts"][0]
        cell, (x0, y0) = first["heat_cell_m"], first["heat_origin"]
        shape = (math.ceil((ws.ymax - ws.ymin) / cell), math.ceil((ws.xmax - ws.xmin) / cell))
        grid = np.zeros(shape)
        for rec in e["shifts"]:
            for j, i, ticks in rec["heat"]:
                grid[j, i] += ticks * scenario.spec.dt_s
        masked = np.ma.masked_where(grid <= 0, grid)
        im = ax.imshow(
            masked, origin="lower", extent=(x0, x0 + shape[1] * cell, y0, y0 + shape[0] * cell),
            cmap="magma_r", alpha=0.85, zorder=3, interpolation="nearest",
        )  # fmt: skip
        if grid.any():
            fig.colorbar(im, ax=ax, shrink=0.7, label="robot-seconds waiting")
        ax.set_xlim(ws.xmin, ws.xmax)
        ax.set_ylim(ws.ymin, ws.ymax)
        ax.set_aspect("equal")
        ax.set_title(f"{e['rules']}: {e['tasks_per_hour']:.0f} tasks/h", fontsize=9)
    fig.suptitle(f"{scenario.name}: where {n} robots waited ({mine[0]['hours']:g} h)", fontsize=10)
    fig.tight_layout()
    save_png(fig, path)


PHASE_MARKERS = {"sensing": ("D", "#1f77b4"), "pick": ("^", "#2ca02c"), "place": ("v", "#d62728")}


def _draw_work(ax, scenario: Scenario) -> None:
    """A shift site's lanes (grey), stations (by phase) and depots (squares)."""
    spec = scenario.spec
    points = {s.id: s.at for s in spec.stations}
    points.update({f"depot{k + 1}": d.at for k, d in enumerate(spec.depots)})
    if spec.lanes is not None:
        points.update(spec.lanes.nodes)
        segs = [(points[a], points[b]) for a, b in [*spec.lanes.edges, *spec.lanes.two_way]]
        ax.add_collection(LineCollection(segs, colors="#9a9a9a", linewidths=0.6, zorder=2))
    for st in spec.stations:
        marker, color = PHASE_MARKERS[st.phase]
        ax.plot(*st.at, marker=marker, ms=5, color=color, ls="none", zorder=4)
    for d in spec.depots:
        ax.plot(*d.at, marker="s", ms=4, mfc="white", mec="#555555", ls="none", zorder=4)
