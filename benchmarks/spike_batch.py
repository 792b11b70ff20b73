"""Spike for issue 13: one cell run as a batch, two ways, against the scalar engine.

    .venv/bin/python benchmarks/spike_batch.py [--sizes 1 10 100 1000] [--seed 0]

The cell: scenarios/s2_intersection.yaml × rules/situation_aware.yaml, 2 robots, trials
``seed``, 0..B-1 (initial poses from ``sim.trial.trial_rng``, as ``sim.world.World`` draws
them). Three engines produce the same trial records:

- ``scalar``: ``sim.trial.run_trial``, the reference.
- ``numpy``: B trials in lockstep, every stage over (trials × robots) arrays: the unicycle
  rollout of every robot over the horizon at once (one (n, 4, H) array: nominal and requested
  command of both robots), pairwise distances, zone and wall tests, the rules as boolean
  array expressions (``and`` → ``&``), the latch as a boolean array, finished trials dropped
  from the arrays. Two float variants: ``numpy-exact`` (``math.atan2`` per element through
  ``np.frompyfunc``, and CPython's ``math.hypot`` algorithm ported to array operations) and
  ``numpy-fast`` (``np.arctan2`` and ``np.hypot``).
- ``numba``: the scalar algorithm, one trial after another, in one ``@njit`` function
  (libm's ``atan2``/``sin``/``cos``, which is what ``math`` calls, and CPython's ``hypot``
  algorithm ported). Compile time is reported apart and not counted.

THIS IS A MEASUREMENT, NOT THE PRODUCT: the batch engines hard-code this cell. The
situation_aware rule set is written out by hand as array / scalar expressions (its five rules,
in order, with the wait rule's ``hold_until`` latch), and the cell's shape is asserted, not
handled: exactly 2 robots, no obstacles (so ``route.blocked`` and the obstacle checks are
constant false, no detour planning), a default path that is the goal alone (the waypoint
index never moves), no recovery path, no arm in ``sensing`` (``hold-while-sensing`` can never
fire), every trial ends by arrival (no fast-forward: this cell never stands still; the
record is the same with or without it anyway).

Agreement is checked trial by trial against the scalar engine: the whole record (``==``),
and apart from it the discrete outcomes (success, each robot's arrival tick, each robot's
decision sequence tick by tick — the scalar one from an observer run — conflict, safety
stops) and the largest float differences (final poses, min distance) before rounding.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the tree this file is in, not whatever is installed
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _common import header  # noqa: E402

from sa_rules.geometry import wrap_angle  # noqa: E402
from sa_rules.rules import load_rules  # noqa: E402
from sim.scenario import Perturbation, Scenario, load_scenario  # noqa: E402
from sim.trial import run_trial, trial_rng  # noqa: E402

SCENARIO = ROOT / "scenarios" / "s2_intersection.yaml"
RULES = ROOT / "rules" / "situation_aware.yaml"

# The hard-coded rule set: codes 0..4 are the rules in file order, 5 the default.
RULE_IDS = (
    "hold-while-sensing",
    "recover-blocked-route",
    "wait-for-priority-robot",
    "yield-predicted-collision",
    "proceed",
)
DEFAULT = 5
PROCEED, YIELD, WAIT, RECOVER = 0, 1, 2, 3
ACTION_NAMES = ("proceed", "yield", "wait", "recover")
RULE_ACTION = np.array([YIELD, RECOVER, WAIT, YIELD, PROCEED, YIELD], dtype=np.int64)
WAIT_RULE = 2
NO_RULE_YET = 6  # last_rule before any tick was counted ("proceed", None)
R_ROBOT, R_WALL = 1, 3


# --------------------------------------------------------------------------- the cell


class Cell:
    """The cell's constants, with the shape the batch engines hard-code asserted."""

    def __init__(self, scenario, rules) -> None:
        spec, site = scenario.spec, scenario.site
        assert len(spec.robots) == 2, "the spike hard-codes 2 robots"
        assert not spec.obstacles, "the spike hard-codes no obstacles"
        assert rules.ids == list(RULE_IDS), rules.ids
        assert rules.latching == {"wait-for-priority-robot"}
        assert rules.default_action.value == "yield"
        for r in spec.robots:
            assert len(r.default_path) == 1 and r.recovery is None, "path = [goal] only"
            assert r.arm.value != "sensing" and r.waiting_point is not None
        c, w = spec.controller, rules.weights
        self.scenario, self.rules = scenario, rules
        self.ids = [r.id for r in spec.robots]
        self.dt = spec.dt_s
        self.H = site.horizon_steps
        self.d_min = site.d_min_m
        self.zone = tuple(site.zone)
        self.free = tuple(site.free_space)
        self.approach = site.approach_m
        self.n_ticks = round(spec.timeout_s / spec.dt_s)
        self.dead_ticks = round(spec.deadlock_s / spec.dt_s)
        self.goal = np.array([r.goal for r in spec.robots], dtype=float)
        self.waitp = np.array([r.waiting_point for r in spec.robots], dtype=float)
        self.load = np.array([float(r.load) for r in spec.robots])
        self.urgency = np.array([float(r.urgency) for r in spec.robots])
        self.gains = (
            c.k_v, c.k_omega, c.v_max_mps, c.omega_max_radps, c.heading_slowdown_rad,
            c.slowdown_factor, c.waypoint_tolerance_m, c.goal_tolerance_m,
        )  # fmt: skip
        self.weights = (w.alpha, w.beta, w.gamma, w.delta, rules.tie_margin)
        # one float vector for the compiled core
        self.params = np.array(
            [self.dt, float(self.H), self.d_min, *self.zone, *self.free, self.approach,
             *self.gains, *self.weights, float(self.n_ticks), float(self.dead_ticks)]
        )  # fmt: skip

    def initial_poses(self, seed: int, trials: range) -> np.ndarray:
        """(B, 2, 3): what sim.world.World draws for each trial."""
        spec = self.scenario.spec
        p = spec.perturbation
        out = np.empty((len(trials), 2, 3))
        for b, trial in enumerate(trials):
            rng = trial_rng(seed, trial)
            for i, r in enumerate(spec.robots):
                dx, dy, dth = rng.uniform(-1.0, 1.0, size=3)
                out[b, i, 0] = r.start.x_m + float(dx) * p.position_m
                out[b, i, 1] = r.start.y_m + float(dy) * p.position_m
                out[b, i, 2] = wrap_angle(
                    math.radians(r.start.heading_deg) + float(dth) * p.heading_rad
                )
        return out


def new_results(B: int, n_ticks: int, trace: bool) -> dict[str, np.ndarray]:
    """What a batch engine fills in per trial, from which the records are built."""
    MAXEV = 64
    return {
        "ticks": np.zeros(B, np.int64),
        "arrival": np.full((B, 2), -1, np.int64),  # the tick count at arrival (arrived_s = k dt)
        "final": np.zeros((B, 2, 3)),
        "min_d": np.full(B, np.inf),
        "rule_ticks": np.zeros((B, 2, 6), np.int64),
        "last_rule": np.full((B, 2), NO_RULE_YET, np.int64),
        "stopped": np.zeros((B, 2), np.int64),
        "n_ev": np.zeros((B, 2), np.int64),
        "ev_i": np.zeros((B, 2, MAXEV, 4), np.int64),  # start, until (-1), reason, tick count
        "ev_f": np.zeros((B, 2, MAXEV, 2)),  # predicted value, in_s
        "both_inside": np.full(B, -1, np.int64),
        "admitted": np.full(B, -1, np.int64),
        "deadlock": np.full(B, -1, np.int64),
        "trace": np.full((n_ticks, B, 2), -1, np.int8) if trace else np.zeros((1, 1, 2), np.int8),
    }


# --------------------------------------------------------------------------- records


def build_record(cell: Cell, seed: int, trial: int, res: dict, b: int, init: np.ndarray) -> dict:
    """The trial record, as sim.trial._record writes it, from a batch engine's arrays."""
    spec, dt, ids = cell.scenario.spec, cell.dt, cell.ids
    robots = {}
    arrived_s = []
    for i, rid in enumerate(ids):
        k = int(res["arrival"][b, i])
        a_s = None if k < 0 else k * dt
        arrived_s.append(a_s)
        counts = res["rule_ticks"][b, i]
        action_ticks: Counter = Counter()
        rule_ticks: Counter = Counter()
        for code in range(6):
            n = int(counts[code])
            if n:
                action_ticks[ACTION_NAMES[RULE_ACTION[code]]] += n
                rule_ticks[RULE_IDS[code] if code < DEFAULT else "(default)"] += n
        lr = int(res["last_rule"][b, i])
        if lr == NO_RULE_YET:
            last_action, last_rule = "proceed", None
        else:
            last_action = ACTION_NAMES[RULE_ACTION[lr]]
            last_rule = RULE_IDS[lr] if lr < DEFAULT else None
        events, issued = [], 0
        for e in range(int(res["n_ev"][b, i])):
            start, until, reason, nt = (int(v) for v in res["ev_i"][b, i, e])
            pred, in_s = (float(v) for v in res["ev_f"][b, i, e])
            against = ids[1 - i] if reason == R_ROBOT else "workspace wall"
            what = "distance" if reason == R_ROBOT else "clearance"
            text = f"replaced by stop: {against} {what} {pred:.2f} m in {in_s:.1f} s"
            events.append(
                {
                    "t_s": round(start * dt, 6),
                    "until_s": None if until < 0 else round(until * dt, 6),
                    "reason": text,
                }
            )
            issued += max(1, math.ceil(round(nt * dt / spec.stop_hold_s, 9)))
        fx, fy, fth = (float(v) for v in res["final"][b, i])
        robots[rid] = {
            "arrived": k >= 0,
            "arrival_s": None if a_s is None else round(a_s, 6),
            "path": "default",
            "final_pose": [round(fx, 6), round(fy, 6), round(fth, 6)],
            "initial_pose": [round(float(v), 6) for v in init[b, i]],
            "last_action": last_action,
            "last_rule": last_rule,
            "stops": len(events),
            "stopped_s": round(int(res["stopped"][b, i]) * dt, 6),
            "stop_events": events,
            "stops_issued": issued,
            "action_s": {a: round(n * dt, 6) for a, n in sorted(action_ticks.items())},
            "rule_ticks": dict(sorted(rule_ticks.items())),
        }
    success = all(a is not None for a in arrived_s)
    time_s = max(arrived_s) if success else spec.timeout_s  # type: ignore[type-var]
    bi, ad, dl = (int(res[k][b]) for k in ("both_inside", "admitted", "deadlock"))
    conflict_at, reason = None, None
    if bi >= 0:
        conflict_at, reason = bi * dt, f"both inside the zone: {', '.join(ids)}"
    if ad >= 0 and (conflict_at is None or ad < bi):
        conflict_at, reason = ad * dt, f"admitted to the zone without a yield: {', '.join(ids)}"
    r6 = lambda t: None if t is None else round(t, 6)  # noqa: E731
    return {
        "scenario": cell.scenario.name,
        "method": cell.rules.name,
        "seed": seed,
        "trial": trial,
        "success": success,
        "time_s": round(time_s, 6),
        "min_distance_m": round(float(res["min_d"][b]), 6),
        "stops": sum(r["stops"] for r in robots.values()),
        "stopped_s": round(sum(r["stopped_s"] for r in robots.values()), 6),
        "stops_issued": sum(r["stops_issued"] for r in robots.values()),
        "conflict": int(conflict_at is not None),
        "conflict_at_s": r6(conflict_at),
        "conflict_reason": reason,
        "both_inside_at_s": r6(None if bi < 0 else bi * dt),
        "admitted_at_s": r6(None if ad < 0 else ad * dt),
        "deadlock_at_s": r6(None if dl < 0 else (dl + cell.dead_ticks) * dt),
        "ticks": int(res["ticks"][b]),
        "robots": robots,
    }


# --------------------------------------------------------------------------- numpy lockstep


def hypot_exact(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """CPython 3.11's math.hypot(a, b) (Modules/mathmodule.c, vector_norm), elementwise:
    frexp scaling, error-free squares (Dekker's product, exact like the C code's fma), a
    compensated sum, a square root and one differential correction. np.hypot is libm's, which
    differs from math.hypot in the last bit for ~0.6 % of inputs."""
    a, b = np.abs(a), np.abs(b)
    mx = np.maximum(a, b)
    scale = np.ldexp(1.0, -np.frexp(mx)[1])
    csum = np.ones_like(mx)
    f1 = np.zeros_like(mx)
    f2 = np.zeros_like(mx)
    for x in (a * scale, b * scale):
        hi = x * x
        c = 134217729.0 * x
        xh = c - (c - x)
        xl = x - xh
        lo = ((xh * xh - hi) + xh * xl + xl * xh) + xl * xl
        s = csum + hi
        f2 = f2 + (hi - (s - csum))
        csum = s
        f1 = f1 + lo
    h = np.sqrt(csum - 1.0 + (f1 + f2))
    m = -h
    hi = m * h
    c = 134217729.0 * m
    mh = c - (c - m)
    ml = m - mh
    c = 134217729.0 * h
    hh = c - (c - h)
    hl = h - hh
    lo = ((mh * hh - hi) + mh * hl + ml * hh) + ml * hl
    s = csum + hi
    f2 = f2 + (hi - (s - csum))
    f1 = f1 + lo
    x = s - 1.0 + (f1 + f2)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = h + x / (2.0 * h)
        out = h / scale
    return np.where(mx == 0.0, 0.0, out)


_atan2_py = np.frompyfunc(math.atan2, 2, 1)


def atan2_exact(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """math.atan2 per element (numpy's arctan2 is SVML's on this AVX-512 machine and differs
    from libm's in the last bit for ~8 % of inputs)."""
    return _atan2_py(y, x).astype(np.float64)


def wrap(a: np.ndarray) -> np.ndarray:
    w = (a + math.pi) % (2.0 * math.pi) - math.pi  # np.mod rounds like Python's float %
    return np.where(w >= math.pi, -math.pi, w)


def dist_rect(x, y, r, hyp):
    xmin, ymin, xmax, ymax = r
    dx = np.where(x < xmin, xmin - x, np.where(x > xmax, x - xmax, 0.0))
    dy = np.where(y < ymin, ymin - y, np.where(y > ymax, y - ymax, 0.0))
    return hyp(dx, dy)


def seg_hits_rect(x0, y0, x1, y1, r):
    """geometry.segment_hits_rect over arrays (Liang–Barsky, same arithmetic)."""
    xmin, ymin, xmax, ymax = r
    out = ((x0 < xmin) & (x1 < xmin)) | ((x0 > xmax) & (x1 > xmax))
    out |= ((y0 < ymin) & (y1 < ymin)) | ((y0 > ymax) & (y1 > ymax))
    t0 = np.zeros_like(x0)
    t1 = np.ones_like(x0)
    with np.errstate(divide="ignore", invalid="ignore"):
        for p0, p1, lo_, hi_ in ((x0, x1, xmin, xmax), (y0, y1, ymin, ymax)):
            d = p1 - p0
            a, b = (lo_ - p0) / d, (hi_ - p0) / d
            a, b = np.where(a > b, b, a), np.where(a > b, a, b)
            nz = d != 0.0
            t0 = np.where(nz & (a > t0), a, t0)
            t1 = np.where(nz & (b < t1), b, t1)
    return ~out & (t0 <= t1)


def track_np(x, y, th, tx, ty, gains, hyp, atan2):
    kv, kw, vmax, wmax, thr, slow = gains[:6]
    dx, dy = tx - x, ty - y
    e_d = hyp(dx, dy)
    e = wrap(atan2(dy, dx) - th)
    v = kv * e_d
    v = np.where(v < 0.0, 0.0, np.where(v > vmax, vmax, v))
    v = np.where(np.abs(e) > thr, v * slow, v)
    w = kw * e
    w = np.where(w < -wmax, -wmax, np.where(w > wmax, wmax, w))
    return v, w


def run_numpy(cell: Cell, init: np.ndarray, exact: bool = True, trace: bool = False) -> dict:
    """B trials in lockstep; rows of finished trials are dropped from the state arrays."""
    hyp = hypot_exact if exact else np.hypot
    atan2 = atan2_exact if exact else np.arctan2
    B = init.shape[0]
    dt, H, d_min, zone, free = cell.dt, cell.H, cell.d_min, cell.zone, cell.free
    kv, kw, vmax, wmax, thr, slow, wp_tol, goal_tol = cell.gains
    alpha, beta, gamma, delta, tie = cell.weights
    res = new_results(B, cell.n_ticks, trace)
    GX, GY = cell.goal[:, 0], cell.goal[:, 1]
    WX, WY = cell.waitp[:, 0], cell.waitp[:, 1]
    a_load, b_urg = alpha * cell.load, beta * cell.urgency
    zx0, zy0, zx1, zy1 = zone
    # live state, one row per running trial
    tid = np.arange(B)
    X, Y, TH = init[:, :, 0].copy(), init[:, :, 1].copy(), init[:, :, 2].copy()
    AG = np.zeros((B, 2), bool)
    arrival = np.full((B, 2), -1, np.int64)
    latch = np.zeros((B, 2), bool)
    stopping = np.zeros((B, 2), bool)
    cur_ev = np.full((B, 2), -1, np.int64)  # index of the open stop event
    min_d = hyp(X[:, 0] - X[:, 1], Y[:, 0] - Y[:, 1])
    best = hyp(GX - X, GY - Y)
    ptick = np.zeros(B, np.int64)
    rule_ticks = np.zeros((B, 2, 6), np.int64)
    last_rule = np.full((B, 2), NO_RULE_YET, np.int64)
    stopped = np.zeros((B, 2), np.int64)
    both_inside = np.full(B, -1, np.int64)
    admitted = np.full(B, -1, np.int64)
    deadlock = np.full(B, -1, np.int64)
    ev_i, ev_f, n_ev = res["ev_i"], res["ev_f"], res["n_ev"]
    r2 = np.arange(2)
    tick = 0
    while tid.size and tick < cell.n_ticks:
        n = tid.size
        rows = np.arange(n)
        # perceive
        D = dist_rect(X, Y, zone, hyp)
        inside = (zx0 <= X) & (X <= zx1) & (zy0 <= Y) & (Y <= zy1)
        enters = ~AG & seg_hits_rect(
            X, Y, np.broadcast_to(GX, X.shape), np.broadcast_to(GY, X.shape), zone
        )
        appr = enters & ~inside & (D <= cell.approach)
        # nominal command (STOP at the goal)
        vn, wn = track_np(X, Y, TH, GX, GY, cell.gains, hyp, atan2)
        vn, wn = np.where(AG, 0.0, vn), np.where(AG, 0.0, wn)
        # project the nominal commands: rollout of both robots over the horizon
        xs, ys = _rollout(X, Y, TH, vn, wn, dt, H)
        reach = np.abs(vn) * H * dt
        near = D <= reach
        d0 = hyp(X[:, 0] - X[:, 1], Y[:, 0] - Y[:, 1])
        dmin = hyp(xs[:, 0] - xs[:, 1], ys[:, 0] - ys[:, 1]).min(axis=1)
        rc = (dmin < d_min) & (dmin < d0)
        inz = (zx0 <= xs) & (xs <= zx1) & (zy0 <= ys) & (ys <= zy1)
        zc = near[:, 0] & near[:, 1] & (inz[:, 0] & inz[:, 1]).any(axis=1)
        cost = (rc.astype(np.int64) + zc).astype(float)
        # evaluate: scores, priority, the rules as boolean arrays (self = column i, other = 1 - i)
        P = a_load + b_urg - gamma * D - delta * cost[:, None]
        tied = np.abs(P[:, 0] - P[:, 1]) <= tie
        hp = np.stack(
            [np.where(tied, True, P[:, 0] > P[:, 1]), np.where(tied, False, P[:, 1] > P[:, 0])], 1
        )
        o_in, o_ap = inside[:, ::-1], appr[:, ::-1]
        r_wait = (appr & ~hp & (o_in | o_ap)) | (latch & ~(~o_in & ~o_ap))
        r_yield = rc[:, None] & ~hp
        r_proceed = ~AG
        # hold-while-sensing and recover-blocked-route: constant false in this cell
        dec = np.where(r_wait, 2, np.where(r_yield, 3, np.where(r_proceed, 4, DEFAULT)))
        latch = dec == WAIT_RULE
        action = RULE_ACTION[dec]
        if trace:
            res["trace"][tick, tid] = dec
        # command: proceed → nominal, yield → stop, wait → drive to the waiting point
        vw, ww = track_np(X, Y, TH, WX, WY, cell.gains, hyp, atan2)
        at_wp = hyp(X - WX, Y - WY) <= wp_tol
        waiting = action == WAIT
        vr = np.where(AG | (action == YIELD) | (waiting & at_wp), 0.0, np.where(waiting, vw, vn))
        wr = np.where(AG | (action == YIELD) | (waiting & at_wp), 0.0, np.where(waiting, ww, wn))
        # safety filter: rollouts of the requested commands
        mx, my = _rollout(X, Y, TH, vr, wr, dt, H)
        moving = ~((vr == 0.0) & (wr == 0.0))
        reach_r = np.abs(vr) * H * dt
        gap = hyp(X[:, 0] - X[:, 1], Y[:, 0] - Y[:, 1])
        iv = np.zeros((n, 2), bool)
        reason = np.zeros((n, 2), np.int64)
        pred = np.zeros((n, 2))
        k_at = np.zeros((n, 2), np.int64)
        for i in (0, 1):
            j = 1 - i
            check = moving[:, i] & ~(gap - reach_r[:, i] - reach_r[:, j] >= d_min)
            # outcome 1: the other robot does what it requested (only if that is not a stop)
            d1 = hyp(mx[:, i] - mx[:, j], my[:, i] - my[:, j])
            s1 = hyp(X[:, i, None] - mx[:, j], Y[:, i, None] - my[:, j])
            v1 = (d1 < d_min) & (d1 < s1 - 1e-12) & moving[:, j, None]
            # outcome 2: the other robot stops
            d2 = hyp(mx[:, i] - X[:, j, None], my[:, i] - Y[:, j, None])
            s2 = hyp(X[:, i] - X[:, j], Y[:, i] - Y[:, j])[:, None]
            v2 = (d2 < d_min) & (d2 < s2 - 1e-12)
            a1, a2 = v1.any(axis=1), v2.any(axis=1)
            k = np.where(a1, v1.argmax(axis=1), v2.argmax(axis=1))
            hit = check & (a1 | a2)
            iv[:, i] = hit
            reason[:, i] = np.where(hit, R_ROBOT, 0)
            pred[:, i] = np.where(a1, d1[rows, k], d2[rows, k])
            k_at[:, i] = k
            # walls, one step ahead
            out0 = dist_rect(X[:, i], Y[:, i], free, hyp)
            out = dist_rect(mx[:, i, 0], my[:, i, 0], free, hyp)
            wall = moving[:, i] & ~hit & (out > 0.0) & (out > out0 + 1e-12)
            iv[:, i] |= wall
            reason[:, i] = np.where(wall, R_WALL, reason[:, i])
            pred[:, i] = np.where(wall, -out, pred[:, i])
            k_at[:, i] = np.where(wall, 0, k_at[:, i])
        # metrics (robots that were not at the goal when perceived)
        live = ~AG
        np.add.at(rule_ticks, (np.repeat(tid, 2), np.tile(r2, n), dec.ravel()), live.ravel())
        last_rule = np.where(live, dec, last_rule)
        stopped += iv & live
        begin = live & iv & ~stopping
        end = live & ~iv & stopping
        if begin.any() or end.any() or stopping.any():
            for b, i in zip(*np.nonzero(begin), strict=False):
                t_, e = tid[b], n_ev[tid[b], i]
                ev_i[t_, i, e] = (tick, -1, reason[b, i], 0)
                ev_f[t_, i, e] = (pred[b, i], (k_at[b, i] + 1) * dt)
                n_ev[t_, i] += 1
                cur_ev[b, i] = e
            for b, i in zip(*np.nonzero(live & iv), strict=False):
                ev_i[tid[b], i, cur_ev[b, i], 3] += 1
            for b, i in zip(*np.nonzero(end), strict=False):
                ev_i[tid[b], i, cur_ev[b, i], 1] = tick
        stopping = np.where(live, iv, stopping)
        bi = (both_inside < 0) & inside[:, 0] & inside[:, 1]
        both_inside[bi] = tick
        adm = (inside | appr) & ((action == PROCEED) | (action == RECOVER))
        ad = (admitted < 0) & adm[:, 0] & adm[:, 1]
        admitted[ad] = tick
        # step
        v = np.where(iv, 0.0, vr)
        w = np.where(iv, 0.0, wr)
        X, Y, TH = X + v * np.cos(TH) * dt, Y + v * np.sin(TH) * dt, wrap(TH + w * dt)
        new = ~AG & (hyp(X - GX, Y - GY) <= goal_tol)
        arrival[new] = tick + 1
        AG = AG | new
        d = hyp(X[:, 0] - X[:, 1], Y[:, 0] - Y[:, 1])
        min_d = np.where(d < min_d, d, min_d)
        rem = hyp(GX - X, GY - Y)
        better = ~AG & (rem < best - 0.05)
        best = np.where(better, rem, best)
        ptick = np.where(better.any(axis=1), tick + 1, ptick)
        dl = (deadlock < 0) & (tick + 1 - ptick >= cell.dead_ticks)
        deadlock[dl] = ptick[dl]
        tick += 1
        done = AG.all(axis=1) | (tick >= cell.n_ticks)
        if done.any():
            t_ = tid[done]
            res["ticks"][t_] = tick
            res["arrival"][t_] = arrival[done]
            res["final"][t_] = np.stack([X[done], Y[done], TH[done]], axis=2)
            res["min_d"][t_] = min_d[done]
            res["last_rule"][t_] = last_rule[done]
            res["stopped"][t_] = stopped[done]
            res["both_inside"][t_] = both_inside[done]
            res["admitted"][t_] = admitted[done]
            res["deadlock"][t_] = deadlock[done]
            keep = ~done
            tid, X, Y, TH, AG, arrival = (
                tid[keep],
                X[keep],
                Y[keep],
                TH[keep],
                AG[keep],
                arrival[keep],
            )
            latch, stopping, cur_ev, min_d, best = (
                latch[keep],
                stopping[keep],
                cur_ev[keep],
                min_d[keep],
                best[keep],
            )
            ptick, last_rule, stopped = ptick[keep], last_rule[keep], stopped[keep]
            both_inside, admitted, deadlock = both_inside[keep], admitted[keep], deadlock[keep]
    res["rule_ticks"][:] = rule_ticks
    return res


def _rollout(X, Y, TH, v, w, dt, H):
    """motion.rollout for every (trial, robot) at once: (n, 2, H) xs and ys."""
    xs = np.empty(X.shape + (H,))
    ys = np.empty(X.shape + (H,))
    x, y, th = X, Y, TH
    w_dt = w * dt
    for k in range(H):
        x, y, th = x + v * np.cos(th) * dt, y + v * np.sin(th) * dt, th + w_dt
        xs[..., k] = x
        ys[..., k] = y
    return xs, ys


# --------------------------------------------------------------------------- numba core


def make_numba():
    """Compile the per-trial core (imported here so that the other engines run without numba)."""
    from numba import njit

    @njit(cache=False)
    def hyp(a, b):  # CPython 3.11 math.hypot for two finite floats
        a, b = abs(a), abs(b)
        mx = a if a > b else b
        if mx == 0.0:
            return mx
        scale = math.ldexp(1.0, -math.frexp(mx)[1])
        csum, f1, f2 = 1.0, 0.0, 0.0
        for x in (a * scale, b * scale):
            hi = x * x
            c = 134217729.0 * x
            xh = c - (c - x)
            xl = x - xh
            lo = ((xh * xh - hi) + xh * xl + xl * xh) + xl * xl
            s = csum + hi
            f2 += hi - (s - csum)
            csum = s
            f1 += lo
        h = math.sqrt(csum - 1.0 + (f1 + f2))
        m = -h
        hi = m * h
        c = 134217729.0 * m
        mh = c - (c - m)
        ml = m - mh
        c = 134217729.0 * h
        hh = c - (c - h)
        hl = h - hh
        lo = ((mh * hh - hi) + mh * hl + ml * hh) + ml * hl
        s = csum + hi
        f2 += hi - (s - csum)
        f1 += lo
        x = s - 1.0 + (f1 + f2)
        h += x / (2.0 * h)
        return h / scale

    @njit(cache=False)
    def wrap1(a):
        w = (a + math.pi) % (2.0 * math.pi) - math.pi
        return -math.pi if w >= math.pi else w

    @njit(cache=False)
    def drect(x, y, x0, y0, x1, y1):
        dx = x0 - x if x < x0 else (x - x1 if x > x1 else 0.0)
        dy = y0 - y if y < y0 else (y - y1 if y > y1 else 0.0)
        return hyp(dx, dy)

    @njit(cache=False)
    def seg_hits(x0, y0, x1, y1, xmin, ymin, xmax, ymax):
        if (x0 < xmin and x1 < xmin) or (x0 > xmax and x1 > xmax):
            return False
        if (y0 < ymin and y1 < ymin) or (y0 > ymax and y1 > ymax):
            return False
        t0, t1 = 0.0, 1.0
        dx, dy = x1 - x0, y1 - y0
        if dx != 0.0:
            a, b = (xmin - x0) / dx, (xmax - x0) / dx
            if a > b:
                a, b = b, a
            t0 = a if a > t0 else t0
            t1 = b if b < t1 else t1
        if dy != 0.0:
            a, b = (ymin - y0) / dy, (ymax - y0) / dy
            if a > b:
                a, b = b, a
            t0 = a if a > t0 else t0
            t1 = b if b < t1 else t1
        return t0 <= t1

    @njit(cache=False)
    def track1(x, y, th, tx, ty, kv, kw, vmax, wmax, thr, slow):
        dx, dy = tx - x, ty - y
        e_d = hyp(dx, dy)
        e = wrap1(math.atan2(dy, dx) - th)
        v = kv * e_d
        v = 0.0 if v < 0.0 else (vmax if v > vmax else v)
        if abs(e) > thr:
            v *= slow
        w = kw * e
        w = -wmax if w < -wmax else (wmax if w > wmax else w)
        return v, w

    @njit(cache=False)
    def roll(xs, ys, row, x, y, th, v, w, dt, H):
        w_dt = w * dt
        for k in range(H):
            x, y, th = x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, th + w_dt
            xs[row, k] = x
            ys[row, k] = y

    @njit(cache=False)
    def run(init, P, goal, waitp, load, urg, tr, ticks_o, arrival_o, final_o, min_d_o,
            rule_o, last_o, stopped_o, n_ev_o, ev_i_o, ev_f_o, both_o, adm_o, dead_o, trace_o):  # fmt: skip
        dt, H, d_min = P[0], int(P[1]), P[2]
        zx0, zy0, zx1, zy1 = P[3], P[4], P[5], P[6]
        fx0, fy0, fx1, fy1 = P[7], P[8], P[9], P[10]
        approach = P[11]
        kv, kw, vmax, wmax, thr, slow, wp_tol, goal_tol = (
            P[12],
            P[13],
            P[14],
            P[15],
            P[16],
            P[17],
            P[18],
            P[19],
        )
        alpha, beta, gamma, delta, tie = P[20], P[21], P[22], P[23], P[24]
        n_ticks, dead_ticks = int(P[25]), int(P[26])
        B = init.shape[0]
        X, Y, TH = np.empty(2), np.empty(2), np.empty(2)
        AG = np.zeros(2, np.bool_)
        latch = np.zeros(2, np.bool_)
        stopping = np.zeros(2, np.bool_)
        cur_ev = np.zeros(2, np.int64)
        best = np.empty(2)
        D, vn, wn, vr, wr = np.empty(2), np.empty(2), np.empty(2), np.empty(2), np.empty(2)
        reach, Pm = np.empty(2), np.empty(2)
        inside, appr = np.zeros(2, np.bool_), np.zeros(2, np.bool_)
        hp, iv = np.zeros(2, np.bool_), np.zeros(2, np.bool_)
        dec = np.zeros(2, np.int64)
        act = np.zeros(2, np.int64)
        reason = np.zeros(2, np.int64)
        pred = np.zeros(2)
        k_at = np.zeros(2, np.int64)
        xs, ys = np.empty((4, H)), np.empty((4, H))
        for b in range(B):
            for i in range(2):
                X[i], Y[i], TH[i] = init[b, i, 0], init[b, i, 1], init[b, i, 2]
                AG[i] = False
                latch[i] = False
                stopping[i] = False
                best[i] = hyp(goal[i, 0] - X[i], goal[i, 1] - Y[i])
            min_d = hyp(X[0] - X[1], Y[0] - Y[1])
            ptick, both, adm, dead = 0, -1, -1, -1
            tick = 0
            while tick < n_ticks and not (AG[0] and AG[1]):
                for i in range(2):  # perceive, nominal command
                    D[i] = drect(X[i], Y[i], zx0, zy0, zx1, zy1)
                    inside[i] = zx0 <= X[i] <= zx1 and zy0 <= Y[i] <= zy1
                    enters = not AG[i] and seg_hits(
                        X[i], Y[i], goal[i, 0], goal[i, 1], zx0, zy0, zx1, zy1
                    )
                    appr[i] = enters and not inside[i] and D[i] <= approach
                    if AG[i]:
                        vn[i], wn[i] = 0.0, 0.0
                    else:
                        vn[i], wn[i] = track1(
                            X[i], Y[i], TH[i], goal[i, 0], goal[i, 1], kv, kw, vmax, wmax, thr, slow
                        )
                    roll(xs, ys, i, X[i], Y[i], TH[i], vn[i], wn[i], dt, H)
                    reach[i] = abs(vn[i]) * H * dt
                # project
                d0 = hyp(X[0] - X[1], Y[0] - Y[1])
                dmin = math.inf
                zc = False
                for k in range(H):
                    d = hyp(xs[0, k] - xs[1, k], ys[0, k] - ys[1, k])
                    if d < dmin:
                        dmin = d
                    if (zx0 <= xs[0, k] <= zx1 and zy0 <= ys[0, k] <= zy1) and (
                        zx0 <= xs[1, k] <= zx1 and zy0 <= ys[1, k] <= zy1
                    ):
                        zc = True
                rc = dmin < d_min and dmin < d0
                zc = zc and D[0] <= reach[0] and D[1] <= reach[1]
                cost = float(int(rc) + int(zc))
                # evaluate
                for i in range(2):
                    Pm[i] = alpha * load[i] + beta * urg[i] - gamma * D[i] - delta * cost
                tied = abs(Pm[0] - Pm[1]) <= tie
                hp[0] = True if tied else Pm[0] > Pm[1]
                hp[1] = False if tied else Pm[1] > Pm[0]
                for i in range(2):
                    o = 1 - i
                    if appr[i] and not hp[i] and (inside[o] or appr[o]):
                        dec[i] = 2
                    elif latch[i] and not (not inside[o] and not appr[o]):
                        dec[i] = 2
                    elif rc and not hp[i]:
                        dec[i] = 3
                    elif not AG[i]:
                        dec[i] = 4
                    else:
                        dec[i] = 5
                    latch[i] = dec[i] == 2
                    act[i] = (YIELD, RECOVER, WAIT, YIELD, PROCEED, YIELD)[dec[i]]
                    if tr:
                        trace_o[tick, b, i] = dec[i]
                    # command
                    if AG[i] or act[i] == YIELD:
                        vr[i], wr[i] = 0.0, 0.0
                    elif act[i] == WAIT:
                        if hyp(X[i] - waitp[i, 0], Y[i] - waitp[i, 1]) <= wp_tol:
                            vr[i], wr[i] = 0.0, 0.0
                        else:
                            vr[i], wr[i] = track1(
                                X[i],
                                Y[i],
                                TH[i],
                                waitp[i, 0],
                                waitp[i, 1],
                                kv,
                                kw,
                                vmax,
                                wmax,
                                thr,
                                slow,
                            )
                    else:
                        vr[i], wr[i] = vn[i], wn[i]
                    roll(xs, ys, 2 + i, X[i], Y[i], TH[i], vr[i], wr[i], dt, H)
                # safety filter
                for i in range(2):
                    o = 1 - i
                    iv[i] = False
                    if vr[i] == 0.0 and wr[i] == 0.0:
                        continue
                    mine_reach = abs(vr[i]) * H * dt
                    gap = hyp(X[i] - X[o], Y[i] - Y[o])
                    if not (gap - mine_reach - abs(vr[o]) * H * dt >= d_min):
                        o_moving = not (vr[o] == 0.0 and wr[o] == 0.0)
                        for outcome in range(2):
                            if outcome == 0 and not o_moving:
                                continue
                            for k in range(H):
                                tx = xs[2 + o, k] if outcome == 0 else X[o]
                                ty = ys[2 + o, k] if outcome == 0 else Y[o]
                                d = hyp(xs[2 + i, k] - tx, ys[2 + i, k] - ty)
                                ds = hyp(X[i] - tx, Y[i] - ty)
                                if d < d_min and d < ds - 1e-12:
                                    iv[i], reason[i], pred[i], k_at[i] = True, R_ROBOT, d, k
                                    break
                            if iv[i]:
                                break
                    if not iv[i]:
                        out0 = drect(X[i], Y[i], fx0, fy0, fx1, fy1)
                        out = drect(xs[2 + i, 0], ys[2 + i, 0], fx0, fy0, fx1, fy1)
                        if out > 0.0 and out > out0 + 1e-12:
                            iv[i], reason[i], pred[i], k_at[i] = True, R_WALL, -out, 0
                # metrics
                for i in range(2):
                    if AG[i]:
                        continue
                    rule_o[b, i, dec[i]] += 1
                    last_o[b, i] = dec[i]
                    if iv[i]:
                        stopped_o[b, i] += 1
                        if not stopping[i]:
                            e = n_ev_o[b, i]
                            ev_i_o[b, i, e, 0], ev_i_o[b, i, e, 1], ev_i_o[b, i, e, 2] = (
                                tick,
                                -1,
                                reason[i],
                            )
                            ev_f_o[b, i, e, 0], ev_f_o[b, i, e, 1] = pred[i], (k_at[i] + 1) * dt
                            n_ev_o[b, i] += 1
                            cur_ev[i] = e
                        ev_i_o[b, i, cur_ev[i], 3] += 1
                    elif stopping[i]:
                        ev_i_o[b, i, cur_ev[i], 1] = tick
                    stopping[i] = iv[i]
                if both < 0 and inside[0] and inside[1]:
                    both = tick
                if adm < 0:
                    a0 = (inside[0] or appr[0]) and (act[0] == PROCEED or act[0] == RECOVER)
                    a1 = (inside[1] or appr[1]) and (act[1] == PROCEED or act[1] == RECOVER)
                    if a0 and a1:
                        adm = tick
                # step, arrival, distance, progress
                for i in range(2):
                    v, w = (0.0, 0.0) if iv[i] else (vr[i], wr[i])
                    th = TH[i]
                    X[i], Y[i] = X[i] + v * math.cos(th) * dt, Y[i] + v * math.sin(th) * dt
                    TH[i] = wrap1(th + w * dt)
                    if not AG[i] and hyp(X[i] - goal[i, 0], Y[i] - goal[i, 1]) <= goal_tol:
                        AG[i] = True
                        arrival_o[b, i] = tick + 1
                d = hyp(X[0] - X[1], Y[0] - Y[1])
                if d < min_d:
                    min_d = d
                for i in range(2):
                    if not AG[i]:
                        r = hyp(goal[i, 0] - X[i], goal[i, 1] - Y[i])
                        if r < best[i] - 0.05:
                            best[i] = r
                            ptick = tick + 1
                if dead < 0 and tick + 1 - ptick >= dead_ticks:
                    dead = ptick
                tick += 1
            ticks_o[b] = tick
            for i in range(2):
                final_o[b, i, 0], final_o[b, i, 1], final_o[b, i, 2] = X[i], Y[i], TH[i]
            min_d_o[b], both_o[b], adm_o[b], dead_o[b] = min_d, both, adm, dead

    def run_numba(cell: Cell, init: np.ndarray, trace: bool = False) -> dict:
        res = new_results(init.shape[0], cell.n_ticks, trace)
        run(init, cell.params, cell.goal, cell.waitp, cell.load, cell.urgency, trace,
            res["ticks"], res["arrival"], res["final"], res["min_d"], res["rule_ticks"],
            res["last_rule"], res["stopped"], res["n_ev"], res["ev_i"], res["ev_f"],
            res["both_inside"], res["admitted"], res["deadlock"], res["trace"])  # fmt: skip
        return res

    return run_numba


# --------------------------------------------------------------------------- the comparison


def scalar_reference(cell: Cell, seed: int, trials: range):
    """The scalar engine through its observer: records, per-tick decision codes, and the
    unrounded final poses and min distance (the record rounds them to 6 decimals)."""
    code = {rid: k for k, rid in enumerate(RULE_IDS)}
    records, traces, finals, mins = [], [], [], []
    for trial in trials:
        seq: list[list[int]] = []
        last: list = []
        m = [math.inf]

        def obs(t, seq=seq, last=last, m=m):
            seq.append([code.get(t.evaluations[rid].decision.rule, DEFAULT) for rid in cell.ids])
            p = [t.poses[rid] for rid in cell.ids]
            last[:] = p
            d = math.dist(p[1][:2], p[0][:2])
            if d < m[0]:
                m[0] = d

        records.append(run_trial(cell.scenario, cell.rules, seed, trial, observer=obs))
        init = cell.initial_poses(seed, range(trial, trial + 1))[0]
        d0 = math.dist(init[1, :2].tolist(), init[0, :2].tolist())
        traces.append(np.array(seq, dtype=np.int8))
        finals.append(np.array(last, dtype=float))
        mins.append(d0 if d0 < m[0] else m[0])
    return records, traces, finals, mins


def timed(fn, min_s: float = 0.3, max_reps: int = 15):
    """Median wall time of ``fn()`` over enough repetitions to fill ``min_s``, and the last
    result."""
    times = []
    while len(times) < max_reps and (not times or sum(times) < min_s):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return sorted(times)[len(times) // 2], out


def discrete(rec: dict) -> tuple:
    """The discrete outcomes of a record: success, conflict, safety stops, ticks, and per
    robot the arrival time and the stop events' start times."""
    return (
        rec["success"], rec["conflict"], rec["conflict_reason"], rec["stops"],
        rec["stops_issued"], rec["ticks"], rec["deadlock_at_s"],
        [(v["arrival_s"], v["stops"], [e["t_s"] for e in v["stop_events"]], v["rule_ticks"])
         for v in rec["robots"].values()],
    )  # fmt: skip


def agreement(cell: Cell, engines: dict, seed: int, N: int) -> list[dict]:
    """Print how each engine's trials agree with the scalar engine's; return the scalar records."""
    ref, ref_traces, ref_final, ref_min = scalar_reference(cell, seed, range(N))
    waits = sum(bool((t == WAIT_RULE).any()) for t in ref_traces)
    yields = sum(bool((t == 3).any()) for t in ref_traces)
    print(
        f"scalar: {N} trials, {sum(r['success'] for r in ref)} succeed, {waits} with a wait, "
        f"{yields} with a predicted-collision yield, {sum(r['stops'] > 0 for r in ref)} with a "
        f"safety stop ({sum(r['stops'] for r in ref)} stops), {sum(r['conflict'] for r in ref)} "
        f"with a conflict, ticks {min(r['ticks'] for r in ref)}–{max(r['ticks'] for r in ref)}"
    )
    init = cell.initial_poses(seed, range(N))
    for name, fn in engines.items():
        res = fn(init, trace=True)
        recs = [build_record(cell, seed, t, res, b, init) for b, t in enumerate(range(N))]
        same_rec = sum(a == r for a, r in zip(recs, ref, strict=False))
        same_disc = sum(discrete(a) == discrete(r) for a, r in zip(recs, ref, strict=False))
        same_seq = nbit = 0
        dpose = dmin = 0.0
        bad = []
        for b, r in enumerate(ref):
            tr = res["trace"][: r["ticks"], b]
            ok = tr.shape == ref_traces[b].shape and bool((tr == ref_traces[b]).all())
            same_seq += ok
            nbit += bool((res["final"][b] == ref_final[b]).all()) and res["min_d"][b] == ref_min[b]
            dpose = max(dpose, float(np.abs(res["final"][b] - ref_final[b]).max()))
            dmin = max(dmin, abs(float(res["min_d"][b]) - ref_min[b]))
            if not ok or discrete(recs[b]) != discrete(r):
                bad.append(b)
        print(
            f"{name:12s} records == scalar: {same_rec}/{N}; discrete outcomes equal: "
            f"{same_disc}/{N}; decision sequences equal: {same_seq}/{N}; final poses and min "
            f"distance bit-identical: {nbit}/{N}; max |Δ final pose| {dpose:.2e}, "
            f"max |Δ min distance| {dmin:.2e} (unrounded)"
            + (f"; diverging trials: {bad[:20]}" if bad else "")
        )

    return ref


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 10, 100, 1000])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-numba", action="store_true")
    ap.add_argument(
        "--wide",
        type=float,
        nargs=2,
        metavar=("POS_M", "HEAD_RAD"),
        default=None,
        help="also check agreement with a widened perturbation (default: off)",
    )
    ap.add_argument("--wide-trials", type=int, default=300)
    args = ap.parse_args()
    header("spike: batch engine for one cell (s2_intersection × situation_aware), issue 13")
    commit = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    print(f"# tree: {ROOT} (HEAD {commit or 'not a git checkout'}), numpy {np.__version__}")
    cell = Cell(load_scenario(SCENARIO), load_rules(RULES))
    seed = args.seed
    engines = {
        "numpy-exact": lambda init, trace=False: run_numpy(cell, init, True, trace),
        "numpy-fast": lambda init, trace=False: run_numpy(cell, init, False, trace),
    }
    if not args.no_numba:
        import numba

        t = time.perf_counter()
        run_numba = make_numba()
        run_numba(cell, cell.initial_poses(seed, range(1)))
        print(f"# numba {numba.__version__}: compile {time.perf_counter() - t:.1f} s (not counted)")
        engines["numba"] = lambda init, trace=False: run_numba(cell, init, trace)

    def batch(engine, B):
        trials = range(B)
        init = cell.initial_poses(seed, trials)
        res = engines[engine](init)
        return [build_record(cell, seed, t, res, b, init) for b, t in enumerate(trials)]

    def scalar(B):
        return [run_trial(cell.scenario, cell.rules, seed, t) for t in range(B)]

    # --- agreement, over the largest size
    N = max(args.sizes)
    print(f"\n## agreement with the scalar engine, trials 0..{N - 1} (seed {seed})\n")
    ref = agreement(cell, engines, seed, N)
    if args.wide is not None:
        pos, head = args.wide
        spec = cell.scenario.spec
        wide = Scenario(
            spec.model_copy(
                update={"perturbation": Perturbation(position_m=pos, heading_rad=head)}
            ),
            cell.scenario.source,
            cell.scenario.sha256,
        )
        wcell = Cell(wide, cell.rules)
        wengines = {
            "numpy-exact": lambda init, trace=False: run_numpy(wcell, init, True, trace),
            "numpy-fast": lambda init, trace=False: run_numpy(wcell, init, False, trace),
        }
        if "numba" in engines:
            wengines["numba"] = lambda init, trace=False: run_numba(wcell, init, trace)
        print(
            f"\n## code-path check, NOT the cell's figures: the same cell with the perturbation "
            f"widened in memory to ±{pos} m, ±{head} rad (waits, safety stops, walls), "
            f"trials 0..{args.wide_trials - 1}\n"
        )
        agreement(wcell, wengines, seed, args.wide_trials)

    # --- throughput
    print("\n## throughput (median wall time; the batch engines' time includes drawing the")
    print("## initial poses and building the records from the arrays)\n")
    cols = ["scalar", *engines]
    print("| B | " + " | ".join(f"{c} trials/s" for c in cols) + " | "
          + " | ".join(f"{c} µs/robot-tick" for c in cols) + " |")  # fmt: skip
    print("|---" * (1 + 2 * len(cols)) + "|")
    summary = {}
    for B in args.sizes:
        robot_ticks = 2 * sum(r["ticks"] for r in ref[:B])
        row_tps, row_us = [], []
        for c in cols:
            reps = 3 if B >= 1000 else 15
            fn = (lambda B=B: scalar(B)) if c == "scalar" else (lambda c=c, B=B: batch(c, B))
            s, out = timed(fn, max_reps=reps)
            if c == "scalar":
                assert out == ref[:B], "scalar records differ with and without an observer"
            row_tps.append(B / s)
            row_us.append(s / robot_ticks * 1e6)
            summary[(c, B)] = B / s
        print(f"| {B} | " + " | ".join(f"{x:,.0f}" for x in row_tps) + " | "
              + " | ".join(f"{x:.2f}" for x in row_us) + " |", flush=True)  # fmt: skip
    Bm = max(args.sizes)
    init = cell.initial_poses(seed, range(Bm))
    robot_ticks = 2 * sum(r["ticks"] for r in ref[:Bm])
    t_init, _ = timed(lambda: cell.initial_poses(seed, range(Bm)), max_reps=3)
    print(f"\nat B = {Bm}: drawing the initial poses {t_init * 1e3:.0f} ms;", end="")
    for c in engines:
        s, res = timed(lambda c=c: engines[c](init), max_reps=3)
        t_rec, _ = timed(
            lambda res=res: [
                build_record(cell, seed, t, res, b, init) for b, t in enumerate(range(Bm))
            ],
            max_reps=3,
        )
        print(f" {c}: engine alone {s * 1e3:.0f} ms ({s / robot_ticks * 1e6:.2f} µs/robot-tick), "
              f"records {t_rec * 1e3:.0f} ms;", end="")  # fmt: skip
    print(f"\n\n# load average after: {os.getloadavg()[0]:.2f}")
    print("\n## verdict\n")
    for c in engines:
        ratios = ", ".join(
            f"B={B}: {summary[(c, B)] / summary[('scalar', B)]:.1f}×" for B in args.sizes
        )
        print(f"{c}: trials/s against the scalar engine, {ratios}")


if __name__ == "__main__":
    main()
