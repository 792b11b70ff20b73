"""The batch engine's per-trial loop: ``sim.trial.run_trial`` with its stages inlined.

:func:`run` is compiled once (``cache=True``) for every rule set: the rule set comes in as its
kernel, a first-class function ``decide(facts, latched) -> rule index, or -1 for the default
action`` (:mod:`sim.batch.kernels`). Every block below names the scalar function it mirrors;
the order of the stages and of the arithmetic is theirs. A back-off is computed here too
(sim.world.Body._backing_off and its hold point). What the loop does not keep room for (more
stop events or detours than ``layout.MAX_EVENTS`` / ``layout.MAX_PLANS``) ends the trial early
with a status saying why (``layout.BAILS``): the caller then runs that trial on the scalar
engine.

A detour is planned in Python (sa_rules.planning, with shapely), by replay: the loop takes the
plans made so far, each keyed by where it was planned from (robot, position, active waypoint).
When a robot needs one that is not among them, the loop writes the request (``o_request``) and
returns NEED_PLAN; the caller plans it and runs the trial again from its start, which, the
trial being deterministic, reaches the same request and finds the plan.

Like run_trial, the loop fast-forwards a fixed point: a tick in which no robot moved and that
left the dynamic state (sim.trial._dynamic_state) as it found it.

Counters start as ``np.int64(0)`` and constants passed on as ``np.int64(...)``, not as bare
ints: numba compiles a callee once more for every literal argument it is given (about 40 extra
compilations of the helpers, a sixth of the first compile's time).

numba's own cache would not see a change to the functions :func:`run` calls; the cache of
:mod:`sim.batch.cache` is keyed by the text of every module of this package, so it does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types

from sim.batch.core import (
    advance,
    clip,
    distance_to_polyline,
    distance_to_rect,
    filter_command,
    hypot,
    inside,
    polyline_hits_rect,
    polyline_length,
    rollout,
    track,
    wrap_angle,
    zone_at,
)
from sim.batch.layout import (
    A_BACK_OFF,
    A_PROCEED,
    A_RECOVER,
    A_WAIT,
    A_YIELD,
    ARM_WAITING,
    BAIL_BACK_OFF,
    BAIL_EVENTS,
    EP_NO_PROGRESS,
    HOW_PROGRESS,
    M_COUNT,
    M_DETECTED,
    M_FIRST,
    M_OPEN,
    M_RESOLVED,
    M_STALL_MEMBERS,
    M_STALLED,
    MAX_EVENTS,
    NEED_PLAN,
    OK,
    SAFETY_CAUSE,
    SP,
    STOP_ROBOT,
    R,
    S,
    T,
)
from sim.batch.stages import (
    clear_first,
    cycles,
    in_zone,
    others,
    others_site,
    perceive_site,
    progress,
    project,
    ranks,
    settle_cycles,
    site_queue,
    snapshot,
    toward_waiting,
    track_outside_zone,
    tracks,
)


@njit(cache=True)
def _count(mask, n):
    c = 0
    for j in range(n):
        c += mask >> j & 1
    return c


@njit(cache=True)
def _count_arrived(arrived):
    c = 0
    for a in arrived:
        c += a >= 0
    return c


@njit(cache=True)
def _blocked_move(i, x, y, th, v, w, iv, iw, itx, ity, site, boxes, scratch):
    """``not free(pose, cmd)`` of sim.trial.control: the safety filter would stop robot i's
    move (v, w) against the others as they intend (iv, iw; their rollouts itx, ity)."""
    rollout(x[i], y[i], th[i], v, w, site[0], int(site[1]), scratch[0], scratch[1])
    return filter_command(
        i, x[i], y[i], v, w, scratch[0], scratch[1], x, y, iv, iw, itx, ity, site, boxes
    )[0]


@njit(cache=True)
def _stopped(intervened, v, w):
    """Per robot, as a mask: the filter's command is a stop."""
    mask = 0
    for i in range(len(v)):
        if intervened[i] or (v[i] == 0.0 and w[i] == 0.0):
            mask |= 1 << i
    return mask


@njit(cache=True)
def _same(a, n_a, b, n_b):
    """``a[:n_a] == b[:n_b]`` as lists compare (an element-wise loop compiles much faster
    than numba's array comparison)."""
    if n_a != n_b:
        return False
    for k in range(n_a):
        if a[k] != b[k]:
            return False
    return True


@njit(cache=True)
def _copy(src, dst, n):
    for k in range(n):
        dst[k] = src[k]


@njit(cache=True)
def _contains(items, n_items, j):
    for k in range(n_items):
        if items[k] == j:
            return True
    return False


@njit(cache=True)
def _blocked_from(i, px, py, pth, v, w, x, y, iv, iw, itx, ity, site, boxes, scratch):
    """``not free(probe, cmd)`` of sim.trial.control for robot i at (px, py) heading pth (a
    back-off's probe pose)."""
    rollout(px, py, pth, v, w, site[0], int(site[1]), scratch[0], scratch[1])
    return filter_command(
        i, px, py, v, w, scratch[0], scratch[1], x, y, iv, iw, itx, ity, site, boxes
    )[0]


@njit(cache=True)
def _find_plan(i, x, y, wp, plan_key, o_request):
    """The index of the plan made for robot i from (x, y) at active waypoint wp, or -1 after
    writing the request for it into ``o_request``."""
    for p in range(plan_key.shape[0]):
        key = plan_key[p]
        if key[0] == i and key[1] == x and key[2] == y and key[3] == wp:
            return p
    o_request[0], o_request[1], o_request[2], o_request[3] = i, x, y, wp
    return -1


@njit(cache=True)
def _nearest_on_polyline(x, y, xs, ys, n):
    """geometry.nearest_on_polyline."""
    best, nx, ny = hypot(x - xs[0], y - ys[0]), xs[0], ys[0]
    for k in range(1, n):
        ax, ay, bx, by = xs[k - 1], ys[k - 1], xs[k], ys[k]
        dx, dy = bx - ax, by - ay
        seg = dx * dx + dy * dy
        t = 0.0 if seg == 0.0 else clip(((x - ax) * dx + (y - ay) * dy) / seg, 0.0, 1.0)
        qx, qy = ax + t * dx, ay + t * dy
        d = hypot(x - qx, y - qy)
        if d < best:
            best, nx, ny = d, qx, qy
    return nx, ny


@njit(cache=True)
def _toward_waiting(i, x, y, th, spec, gains, zone, zones, dt, has_hold, hold):
    """Body._toward_waiting (with a back-off's hold) and Body._outside_zone."""
    if not has_hold[i]:
        return toward_waiting(i, x, y, th, spec, gains, zone, zones, dt)
    hx, hy = hold[i, 0], hold[i, 1]
    ahead = (hx - x[i]) * math.cos(th[i]) + (hy - y[i]) * math.sin(th[i])
    if ahead <= 0.0 or hypot(x[i] - hx, y[i] - hy) <= gains[6]:
        return 0.0, 0.0
    return track_outside_zone(i, x, y, th, hx, hy, gains, zone, zones, dt)


@njit(cache=True)
def _stays_out(px, py, pth, v, site, zone, zones):
    """Body._stays_out: the next step of (v, any omega) from (px, py, pth)."""
    nx = px + v * math.cos(pth) * site[0]
    ny = py + v * math.sin(pth) * site[0]
    if site[7] != 0.0 and not inside(nx, ny, site[3:7]):
        return False
    if zones.shape[0] > 1:  # of several zones: not into one other than the one it is in
        k = zone_at(nx, ny, zones)
        return k < 0 or k == zone_at(px, py, zones)
    return not inside(nx, ny, zone) or inside(px, py, zone)


@njit(cache=True)
def _back_along(i, way, x, y, th, gains, site, zone, zones, check, iv, iw, itx, ity, boxes,
                scratch):  # fmt: skip
    """Body._back_along: (found, v, omega); ``check``: with control's ``free``."""
    xi, yi, ti = x[i], y[i], th[i]
    err = wrap_angle(way - ti)
    v = gains[2]
    if abs(err) > math.pi / 2:
        err, v = wrap_angle(err + math.pi), -v
    pth = ti + err
    if not _stays_out(xi, yi, pth, v, site, zone, zones):
        return False, 0.0, 0.0
    if check and _blocked_from(
        i, xi, yi, pth, v, 0.0, x, y, iv, iw, itx, ity, site, boxes, scratch
    ):
        return False, 0.0, 0.0
    w_max = gains[3]
    turn = clip(gains[1] * err, -w_max, w_max)
    if abs(err) > _BACK_OFF_ALIGNED:
        return True, 0.0, turn
    if _stays_out(xi, yi, ti, v, site, zone, zones):
        return True, v, turn
    return True, 0.0, turn


_BACK_OFF_TURNS = np.array([0.0, math.pi / 6, -math.pi / 6, math.pi / 3, -math.pi / 3])
_BACK_OFF_ALIGNED = math.pi / 6


@njit(cache=True)
def _backing_off(i, x, y, th, away, n_away, back_turn, no_turn, gains, site, zone, zones, check,
                 iv, iw, itx, ity, boxes, scratch):  # fmt: skip
    """Body._backing_off (``check``: with control's ``free``, which sets the turn taken;
    without, the others' projection of the robot: the turn it took last)."""
    xi, yi, ti = x[i], y[i], th[i]
    ux = uy = 0.0
    for k in range(n_away[i]):
        ax, ay = away[i, k, 0], away[i, k, 1]
        d = hypot(xi - ax, yi - ay)
        if d == 0.0:
            d = 1.0
        ux, uy = ux + (xi - ax) / d, uy + (yi - ay) / d
    way = math.atan2(uy, ux) if ux != 0.0 or uy != 0.0 else ti + math.pi
    if not check:
        if no_turn[i]:
            return 0.0, 0.0
        ok, v, w = _back_along(i, way + back_turn[i], x, y, th, gains, site, zone, zones, False,
                               iv, iw, itx, ity, boxes, scratch)  # fmt: skip
        return (v, w) if ok else (0.0, 0.0)
    no_turn[i] = True
    for t in range(5 if n_away[i] > 0 else 1):
        turn = _BACK_OFF_TURNS[t]
        ok, v, w = _back_along(i, way + turn, x, y, th, gains, site, zone, zones, True, iv, iw,
                               itx, ity, boxes, scratch)  # fmt: skip
        if ok:
            back_turn[i], no_turn[i] = turn, False
            return v, w
    return 0.0, 0.0


_Z_FIRST, _Z_LAST = int(R.ZONE_INSIDE), int(R.ZONE_ADMITTED)
_Z_IN, _Z_APPROACHING, _Z_ON_ROUTE, _Z_DISTANCE = (
    int(R.ZONE_INSIDE),
    int(R.ZONE_APPROACHING),
    int(R.ZONE_ON_ROUTE),
    int(R.ZONE_DISTANCE_M),
)


@njit(cache=True)
def _other_zone(col, o, z, k_in, z_dist, z_route, z_appr, own, admitted):
    """facts.ROBOT_FACTS' ``other.zone.*`` of several zones: robot o and the deciding robot's
    zone z (admitted and approaching: and z is o's zone too)."""
    if col == _Z_IN:
        return 1.0 if k_in[o] == z else 0.0
    if col == _Z_APPROACHING:
        return 1.0 if z_appr[o] and own[o] == z else 0.0
    if col == _Z_ON_ROUTE:
        return 1.0 if z_route[o, z] else 0.0
    if col == _Z_DISTANCE:
        return z_dist[o, z]
    return 1.0 if admitted[o] and own[o] == z else 0.0


KERNEL = types.FunctionType(types.int64(types.float64[::1], types.int64))
"""A rule set's compiled kernel, as :func:`run` takes it."""
_F1, _I1 = types.float64[::1], types.int64[::1]
_F2, _I2 = types.float64[:, ::1], types.int64[:, ::1]
SIGNATURE = types.int64(
    KERNEL, _F1, _F1, _F1, _I1, types.float64[:, :, :, ::1], _I2, _F2, _F1, _F1, _F1, _F2,
    _F2, _F2, types.float64[:, :, ::1], _I2, _I2, types.int64, _I2, _F2, _I2, _I2, types.int64[:, :, ::1], _F2, _I1, _F1, _I2,
    types.float64[:, :, ::1], _F2, types.float64[:, :, ::1], _I1, _F1,
)  # fmt: skip


@njit(SIGNATURE, cache=True)
def run(decide, x, y, th, wp, paths, plen, spec, gains, site, zone, boxes, zones, zmeta, waits,
        rules, slots, n_ticks,
        o_robot, o_pose, o_actions, o_rules, o_events, o_predicted, o_trial, o_min,
        o_episodes, o_trace, plan_key, plan_path, plan_len, o_request):  # fmt: skip
    """One trial of the rule set ``decide`` from its initial poses (``x``, ``y``, ``th``,
    active waypoints ``wp``); fills the ``o_*`` arrays (see :meth:`sim.batch.layout.Cell.
    outputs`); returns OK, or why the scalar engine must run the trial. An ``o_trace`` with
    rows (one per tick: ``layout.T``'s columns per robot) is filled tick by tick, and then
    every tick is computed (no fast-forward), as run_trial does for an observer. ``plan_key``
    (robot, x, y, active waypoint), ``plan_path``, ``plan_len`` (-1: no plan could be made):
    the detours planned so far (see the module)."""
    n, n_rules, n_boxes = len(x), rules.shape[0], boxes.shape[0]
    dt, n_h, d_min = site[0], int(site[1]), site[2]
    approach, capacity, reach_parked = site[8], int(site[9]), site[10]
    deadlock_ticks, projecting, queueing = int(site[11]), site[12] != 0.0, site[13] != 0.0
    weights, tie_margin, default_action = site[14:18], site[18], int(site[19])
    reads_time, reads_stall = site[20] != 0.0, site[21] != 0.0
    max_len = paths.shape[2] + 1
    # the dynamic state: Body (command, action, path, arrival), Coordinator, Metrics
    cv, cw = np.zeros(n), np.zeros(n)
    action = np.full(n, A_PROCEED)
    on_rec = np.zeros(n, np.bool_)
    arrived = np.full(n, -1)
    latch = np.full(n, -1)
    edges = np.zeros((n * n + n, 3), np.int64)  # waiter, holder, cause
    n_edges = np.int64(0)
    held = np.zeros(n, np.int64)
    best, best_set = np.zeros((n, 2)), np.zeros((n, 2), np.bool_)
    mem = np.zeros(M_COUNT, np.int64)
    mem[M_STALLED] = mem[M_FIRST] = -1
    open_cycles, found = np.zeros((n, 2), np.int64), np.zeros(n, np.int64)  # members, episode
    stopping = np.zeros(n, np.bool_)
    min_distance = np.inf
    # a back-off: Body.hold, Body.away, Body.back_turn (no_turn: None)
    has_hold, hold = np.zeros(n, np.bool_), np.zeros((n, 2))
    away, n_away = np.zeros((n, n, 2)), np.zeros(n, np.int64)
    back_turn, no_turn = np.zeros(n), np.zeros(n, np.bool_)
    # a planned detour: Body.detour (an index into the plans, -1: None), Body._blockage
    detour, blockage = np.full(n, -1), np.zeros((n, 3), np.int64)  # set, waypoint, boxes
    # one tick's scratch
    rx, ry, rn = np.zeros((n, max_len)), np.zeros((n, max_len)), np.zeros(n, np.int64)
    cmd = np.zeros((6, n))  # the nominal, intended and requested commands (v, omega)
    nv, nw, iv, iw, qv, qw = cmd[0], cmd[1], cmd[2], cmd[3], cmd[4], cmd[5]
    # rollouts: rows 0..n-1 the nominal commands, n.. the intended, 2n.. the requested
    tx, ty, scratch = np.zeros((3 * n, n_h)), np.zeros((3 * n, n_h)), np.zeros((2, n_h))
    t_rob, t_sh = np.zeros((n, R.COUNT)), np.zeros((n, S.COUNT))
    facts = np.zeros(slots.shape[0])
    rank, order, claim = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64)
    held_by, n_held_by = np.zeros((n, n), np.int64), np.zeros(n, np.int64)
    new_edges = np.zeros((n * n + n, 3), np.int64)
    v_int = np.zeros(n, np.bool_)
    v_reason, v_against, v_k = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64)
    v_pred = np.zeros(n)
    decision, act = np.zeros(n, np.int64), np.zeros(n, np.int64)
    at_goal, other = np.zeros(n, np.bool_), np.zeros(n, np.int64)
    parked, defers, queue_at = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64)
    admitted = np.zeros(n, np.bool_)
    p_conf, p_way, p_min = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n)
    p_zone, p_obst = np.zeros(n, np.bool_), np.zeros(n, np.bool_)
    work, reach, flags = np.zeros(n, np.int64), np.zeros(n), np.zeros((4, n), np.bool_)
    size = 11 * n + 3 + n + 3 * len(edges) + 3 * n  # of a snapshot, and the holds
    before, after = np.zeros(size), np.zeros(size)
    n_before = np.int64(-1)  # the dynamic state after the last tick, when no robot moved in it
    tracing = o_trace.shape[0] > 0
    no_progress, by_progress = np.int64(EP_NO_PROGRESS), np.int64(HOW_PROGRESS)
    # of several zones (the rows of ``zones``; ``zmeta`` rows: approach, capacity; ``waits``:
    # per robot and zone, whether it has a waiting point there and where): perception, the
    # queue and the metrics work per zone, and a robot waits where it waits for its own
    nz = zones.shape[0]
    multi = nz > 1
    link, reads_liveness = site[22], site[23] != 0.0
    k_in, own = np.full(n, -1), np.zeros(n, np.int64)
    z_dist, z_route = np.zeros((n, nz)), np.zeros((n, nz), np.bool_)
    chain, n_chain = np.zeros((n, nz), np.int64), np.zeros(n, np.int64)
    z_appr, exit_clear = np.zeros(n, np.bool_), np.ones(n, np.bool_)
    spans, zone_d = np.zeros((nz, 3)), np.zeros(n)
    claims, n_claims = np.zeros((n, n), np.int64), np.zeros(n, np.int64)
    queues, n_queue = np.zeros((nz, n), np.int64), np.zeros(nz, np.int64)
    z_inside, z_approaching = np.zeros(nz, np.int64), np.zeros(nz, np.int64)
    if multi:  # spec's waiting point is Body.waits[Body.zone_id]: none before the first
        spec = spec.copy()  # decision (none is read: every robot starts proceeding)
        for i in range(n):
            spec[i, SP.HAS_WAITING] = 0.0

    # run_trial before the first tick: Metrics.distance, Coordinator.progress(0, ...)
    for i in range(n):
        for j in range(i):
            d = hypot(x[i] - x[j], y[i] - y[j])
            if d < min_distance:
                min_distance = d
    tick = np.int64(0)
    progress(tick, x, y, wp, on_rec, arrived, paths, plen, best, best_set, mem, o_episodes,
             deadlock_ticks, no_progress, by_progress)  # fmt: skip
    while tick < n_ticks and _count_arrived(arrived) < n:
        for i in range(n):
            at_goal[i] = arrived[i] >= 0
        # -- observe: Body.observe, perception.route_of, Body.has_recovery, Body.nominal
        for i in range(n):
            k = 1 if on_rec[i] else 0
            m = plen[i, k] - wp[i]
            rx[i, 0], ry[i, 0], rn[i] = x[i], y[i], m + 1
            for p in range(m):
                rx[i, 1 + p], ry[i, 1 + p] = paths[i, k, wp[i] + p, 0], paths[i, k, wp[i] + p, 1]
            if spec[i, SP.MAY_PLAN] != 0.0 and not at_goal[i] and not on_rec[i]:
                mask = 0  # Body.plan, as Body.has_recovery calls it
                for b in range(n_boxes):
                    if polyline_hits_rect(rx[i], ry[i], rn[i], boxes[b]):
                        mask |= 1 << b
                if mask == 0:
                    detour[i], blockage[i, 0] = -1, 0
                elif not blockage[i, 0] or blockage[i, 1] != wp[i] or blockage[i, 2] != mask:
                    detour[i] = _find_plan(i, x[i], y[i], wp[i], plan_key, o_request)
                    if detour[i] < 0:
                        return NEED_PLAN
                    blockage[i, 0], blockage[i, 1], blockage[i, 2] = 1, wp[i], mask
            if at_goal[i]:
                nv[i], nw[i] = 0.0, 0.0
            else:
                px, py = paths[i, k, wp[i], 0], paths[i, k, wp[i], 1]
                nv[i], nw[i] = track(x[i], y[i], th[i], px, py, gains)
        # -- the intentions the others' projection sees: Body.intent
        for i in range(n):
            a = action[i]
            if not projecting:
                iv[i], iw[i] = nv[i], nw[i]
            elif at_goal[i] or a == A_YIELD:
                iv[i], iw[i] = 0.0, 0.0
            elif a == A_WAIT:
                iv[i], iw[i] = _toward_waiting(
                    i, x, y, th, spec, gains, zone, zones, dt, has_hold, hold
                )
            elif a == A_BACK_OFF:
                iv[i], iw[i] = _backing_off(
                    i, x, y, th, away, n_away, back_turn, no_turn, gains, site, zone, zones,
                    False, iv, iw, tx[n : 2 * n], ty[n : 2 * n], boxes, scratch,
                )  # fmt: skip
            else:
                iv[i], iw[i] = nv[i], nw[i]
        tracks(n, x, y, th, nv, nw, dt, n_h, tx, ty, np.int64(0), nv, nw, np.int64(-1))
        tracks(n, x, y, th, iv, iw, dt, n_h, tx, ty, n, nv, nw, np.int64(0))
        # -- perceive: perception.perceive
        n_inside = n_approaching = 0
        if multi:  # perception._perceive_site: each robot's zone facts are of its own zone
            perceive_site(n, x, y, rx, ry, rn, at_goal, zones, zmeta, link, k_in, z_dist,
                          z_route, own, chain, n_chain, z_appr, spans)  # fmt: skip
            z_inside[:] = 0
            z_approaching[:] = 0
            for i in range(n):
                o = own[i]
                t_rob[i, R.ZONE_DISTANCE_M] = z_dist[i, o]
                t_rob[i, R.ZONE_INSIDE] = k_in[i] >= 0
                t_rob[i, R.ZONE_ON_ROUTE] = z_route[i, o]
                t_rob[i, R.ZONE_APPROACHING] = z_appr[i]
                if k_in[i] >= 0:
                    z_inside[k_in[i]] += 1
                z_approaching[o] += z_appr[i]
        for i in range(n):
            if not multi:
                d = distance_to_rect(x[i], y[i], zone)
                is_in = inside(x[i], y[i], zone)
                enters = not at_goal[i] and polyline_hits_rect(rx[i], ry[i], rn[i], zone)
                approaching = enters and not is_in and d <= approach
                t_rob[i, R.ZONE_DISTANCE_M] = d
                t_rob[i, R.ZONE_INSIDE] = is_in
                t_rob[i, R.ZONE_ON_ROUTE] = enters
                t_rob[i, R.ZONE_APPROACHING] = approaching
                n_inside += is_in
                n_approaching += approaching
            blocked = 0
            if not at_goal[i]:
                for b in range(n_boxes):
                    blocked += polyline_hits_rect(rx[i], ry[i], rn[i], boxes[b])
            t_rob[i, R.ROUTE_OBSTACLES] = blocked
            t_rob[i, R.ROUTE_BLOCKED] = blocked > 0
        parked[:] = 0  # obstacles.parked_in_way, as masks
        if multi and queueing and n > 1:  # of each robot approaching its zone
            for i in range(n):
                if not z_appr[i]:
                    continue
                gx, gy = spec[i, SP.GOAL_X], spec[i, SP.GOAL_Y]
                goal_in_zone = inside(gx, gy, zones[own[i]])
                for j in range(n):
                    if j == i or at_goal[j]:
                        continue
                    if (goal_in_zone and z_route[j, own[i]]) or (
                        distance_to_polyline(gx, gy, rx[j], ry[j], rn[j]) < reach_parked
                    ):
                        parked[i] |= 1 << j
        elif not multi and queueing and n_approaching > 0 and n > 1:
            for i in range(n):
                if at_goal[i] or t_rob[i, R.ZONE_APPROACHING] == 0.0:
                    continue
                gx, gy = spec[i, SP.GOAL_X], spec[i, SP.GOAL_Y]
                goal_in_zone = inside(gx, gy, zone)
                for j in range(n):
                    if j == i or at_goal[j]:
                        continue
                    if (goal_in_zone and t_rob[j, R.ZONE_ON_ROUTE] != 0.0) or (
                        distance_to_polyline(gx, gy, rx[j], ry[j], rn[j]) < reach_parked
                    ):
                        parked[i] |= 1 << j
        # -- project: projection.project (requested: the nominal commands)
        p_conf[:] = 0
        p_way[:] = 0
        p_min[:] = np.inf
        p_zone[:] = False
        p_obst[:] = False
        if projecting:
            for i in range(n):  # of several zones: the nearest
                zone_d[i] = t_rob[i, R.ZONE_DISTANCE_M]
                for k in range(nz if multi else 0):
                    if k == 0 or z_dist[i, k] < zone_d[i]:
                        zone_d[i] = z_dist[i, k]
            project(n, x, y, nv, nw, iv, iw, zone_d, site, zone, zones, boxes, tx, ty, p_conf,
                    p_way, p_min, p_zone, p_obst, reach, flags)  # fmt: skip
        # -- score and rank: comprehension.evaluate, facts.score, facts.ranks
        for i in range(n):
            cost = float((p_conf[i] != 0) + p_zone[i] + p_obst[i]) if projecting else 0.0
            a_ = weights[0] * spec[i, SP.LOAD]
            b_ = weights[1] * spec[i, SP.URGENCY]
            g_ = weights[2] * t_rob[i, R.ZONE_DISTANCE_M]
            d_ = weights[3] * cost
            t_rob[i, R.SCORE] = a_ + b_ - g_ - d_
            t_sh[i, S.PROJECTION_COST] = cost
        ranks(n, t_rob[:, R.SCORE], tie_margin, rank, order, work)
        # -- the zone's queue: facts.context
        defers[:] = 0
        admitted[:] = False
        queue_at[:] = 0
        n_claim = np.int64(0)
        if multi:  # facts.context's site_queue, unless it returns early (two robots, no
            # queue read, no liveness state)
            exit_clear[:] = True
            n_claims[:] = 0
            live = n_edges > 0 or mem[M_STALLED] >= 0 or mem[M_OPEN] > 0
            for i in range(n):
                live = live or (reads_time and held[i] > 0)
            if n > 2 or queueing or (reads_liveness and live):
                for i in range(n):
                    for j in range(n):
                        if parked[i] >> j & 1 and not (parked[j] >> i & 1 and rank[i] < rank[j]):
                            defers[i] |= 1 << j
                site_queue(n, order, rank, k_in, own, chain, n_chain, z_appr, action, defers,
                           zmeta, x, y, rx, ry, rn, d_min, spec, admitted, queue_at, exit_clear,
                           claims, n_claims, queues, n_queue)  # fmt: skip
        elif queueing:
            for i in range(n):
                for j in range(n):
                    if parked[i] >> j & 1 and not (parked[j] >> i & 1 and rank[i] < rank[j]):
                        defers[i] |= 1 << j
            for k in range(n):  # inside, by rank
                if t_rob[order[k], R.ZONE_INSIDE] != 0.0:
                    claim[n_claim] = order[k]
                    n_claim += 1
            n_in = n_claim
            for k in range(n):  # then waiting, by rank
                i = order[k]
                if (
                    t_rob[i, R.ZONE_APPROACHING] != 0.0
                    and action[i] != A_BACK_OFF
                    and not defers[i]
                ):
                    claim[n_claim] = i
                    n_claim += 1
            if n_claim - n_in > 1:
                clear_first(n_in, n_claim, claim, x, y, rx, ry, rn, d_min, spec)
            places = max(capacity, int(n_in))
            for k in range(n_claim):
                if k < places:
                    admitted[claim[k]] = True
                else:
                    queue_at[claim[k]] = k - places + 1
        for i in range(n):
            work[i] = p_conf[i] | p_way[i]
        if multi:
            others_site(n, x, y, rank, claims, n_claims, work, projecting, other)
        else:
            others(n, x, y, rank, claim, n_claim, work, projecting, other)
        # -- the liveness facts: Coordinator.liveness_state, facts.context
        for i in range(n):
            blocking, holder = 0, -1
            for e in range(n_edges):
                if edges[e, 1] == i:
                    blocking += 1
                if edges[e, 0] == i and (holder < 0 or rank[edges[e, 1]] < rank[holder]):
                    holder = edges[e, 1]
            t_rob[i, R.BLOCKING] = blocking
            t_rob[i, R.BLOCKED_BY] = 0 if holder < 0 else holder + 1
            t_rob[i, R.HELD_S] = held[i] * dt
            # the first deadlock it is in: the cycle, then the stall
            mask = 0
            for c in range(mem[M_OPEN]):
                if open_cycles[c, 0] >> i & 1:
                    mask = open_cycles[c, 0]
                    break
            if mask == 0 and mem[M_STALLED] >= 0 and mem[M_STALL_MEMBERS] >> i & 1:
                mask = mem[M_STALL_MEMBERS]
            t_rob[i, R.IN_DEADLOCK] = mask != 0
            members, lowest, gives = 0, 0, 0
            for j in range(n):
                if mask >> j & 1 and not admitted[j]:
                    gives |= 1 << j
            gives = gives if gives else mask
            for j in range(n):
                members += mask >> j & 1
                if gives >> j & 1 and rank[j] > lowest:
                    lowest = rank[j]
            t_sh[i, S.DEADLOCK_MEMBERS], t_sh[i, S.DEADLOCK_LOWEST_RANK] = members, lowest
        # -- the facts: facts.ROBOT_FACTS, facts.SHARED_FACTS
        for i in range(n):
            k = 1 if on_rec[i] else 0
            t_rob[i, R.INDEX] = i + 1
            t_rob[i, R.X_M], t_rob[i, R.Y_M], t_rob[i, R.HEADING_RAD] = x[i], y[i], th[i]
            t_rob[i, R.V_MPS], t_rob[i, R.OMEGA_RADPS] = cv[i], cw[i]
            t_rob[i, R.DISTANCE_M] = 0.0
            t_rob[i, R.LOADED] = spec[i, SP.LOAD] == 1.0
            t_rob[i, R.LOAD] = spec[i, SP.LOAD]
            t_rob[i, R.ARM] = ARM_WAITING if action[i] == A_WAIT else spec[i, SP.ARM]
            t_rob[i, R.URGENCY] = spec[i, SP.URGENCY]
            t_rob[i, R.AT_GOAL] = at_goal[i]
            t_rob[i, R.ACTION] = action[i]
            t_rob[i, R.HAS_PRIORITY] = rank[i] == 1
            t_rob[i, R.RANK] = rank[i]
            t_rob[i, R.QUEUE_POSITION] = queue_at[i]
            t_rob[i, R.ZONE_ADMITTED] = admitted[i]
            # (one zone: nothing chained after it)
            t_rob[i, R.ZONE_EXIT_CLEAR] = 1.0 if not multi or exit_clear[i] else 0.0
            t_rob[i, R.ROUTE_HAS_RECOVERY] = (
                spec[i, SP.DRAWN_RECOVERY] != 0.0
                or on_rec[i]
                or (
                    spec[i, SP.MAY_PLAN] != 0.0
                    and not at_goal[i]
                    and detour[i] >= 0
                    and plan_len[detour[i]] >= 0
                )
            )
            t_rob[i, R.ROUTE_ON_RECOVERY] = on_rec[i]
            t_rob[i, R.ROUTE_GOAL_IN_WAY] = _count(defers[i], n)
            t_rob[i, R.ROUTE_REMAINING_M] = polyline_length(rx[i], ry[i], rn[i])
            t_rob[i, R.ROUTE_WAYPOINTS_LEFT] = plen[i, k] - wp[i]
        for i in range(n):
            nearest = np.inf
            for j in range(n):
                if j != i:
                    d = hypot(x[j] - x[i], y[j] - y[i])
                    if d < nearest:
                        nearest = d
            c_in, c_ap, cap = n_inside, n_approaching, capacity
            if multi:  # the robot's own zone
                c_in, c_ap, cap = z_inside[own[i]], z_approaching[own[i]], int(zmeta[own[i], 1])
            t_sh[i, S.OTHERS_COUNT] = n - 1
            t_sh[i, S.OTHERS_ANY_INSIDE] = c_in > t_rob[i, R.ZONE_INSIDE]
            t_sh[i, S.OTHERS_APPROACHING] = c_ap - t_rob[i, R.ZONE_APPROACHING]
            t_sh[i, S.OTHERS_NEAREST_M] = nearest
            t_sh[i, S.ZONE_OCCUPIED] = c_in > 0
            t_sh[i, S.ZONE_OCCUPANTS] = c_in
            t_sh[i, S.ZONE_CAPACITY] = cap
            t_sh[i, S.PROJECTION_ROBOT_CONFLICT] = p_conf[i] != 0
            t_sh[i, S.PROJECTION_CONFLICTS] = _count(p_conf[i] | p_way[i], n)
            t_sh[i, S.PROJECTION_STANDING_CONFLICT] = p_way[i] != 0
            t_sh[i, S.PROJECTION_OBSTACLE_CONFLICT] = p_obst[i]
            t_sh[i, S.PROJECTION_ZONE_CONFLICT] = p_zone[i]
            t_sh[i, S.PROJECTION_MIN_DISTANCE_M] = p_min[i]
            o = other[i]
            t_sh[i, S.OTHER_DISTANCE_M] = hypot(x[o] - x[i], y[o] - y[i])
        # -- decide: comprehension.evaluate, RuleSet.first_match, comprehension._held_by
        for i in range(n):
            o = other[i]
            for s in range(slots.shape[0]):
                role, col = slots[s, 0], slots[s, 1]
                if role == 0:
                    facts[s] = t_rob[i, col]
                elif role == 1:
                    facts[s] = t_rob[o, col]
                    if multi and _Z_FIRST <= col <= _Z_LAST:  # other.zone.*: of self's zone
                        facts[s] = _other_zone(col, o, own[i], k_in, z_dist, z_route, z_appr,
                                               own, admitted)  # fmt: skip
                else:
                    facts[s] = t_sh[i, col]
            if multi:  # its own zone's queue (facts.Context.claims)
                n_claim = n_claims[i]
                for k in range(n_claim):
                    claim[k] = claims[i, k]
            rule = decide(facts, latch[i])
            decision[i] = rule
            act[i] = rules[rule, 0] if rule >= 0 else default_action
            latch[i] = rule if rule >= 0 and rules[rule, 1] != 0 else -1
            n_held_by[i] = 0
            if rule >= 0 and (act[i] == A_WAIT or act[i] == A_YIELD):
                if rules[rule, 2] != 0:
                    held_by[i, 0], n_held_by[i] = o, 1
                if rules[rule, 3] != 0:
                    # the claimants ahead of it; out of the queue, those it lets pass first
                    ahead = -1
                    for k in range(n_claim):
                        if claim[k] == i:
                            ahead = k
                    for k in range(ahead if ahead >= 0 else n):
                        j = claim[k] if ahead >= 0 else k
                        if ahead < 0 and not defers[i] >> j & 1:
                            continue
                        if not _contains(held_by[i], n_held_by[i], j):
                            held_by[i, n_held_by[i]] = j
                            n_held_by[i] += 1
        if multi:  # sim.trial.control: each robot waits for its zone (Body.zone_id)
            for i in range(n):
                o = own[i]
                spec[i, SP.HAS_WAITING] = waits[i, o, 0]
                spec[i, SP.WAITING_X], spec[i, SP.WAITING_Y] = waits[i, o, 1], waits[i, o, 2]
        # -- the requested commands: sim.trial.control, Body.command_for, Body._waiting
        for i in range(n):
            a = act[i]
            if at_goal[i] or a == A_YIELD:
                v, w = 0.0, 0.0
            elif a == A_WAIT:
                v, w = _toward_waiting(i, x, y, th, spec, gains, zone, zones, dt, has_hold, hold)
                if n_held_by[i] and v > 0.0 and (has_hold[i] or spec[i, SP.HAS_WAITING] != 0.0):
                    if has_hold[i]:
                        wx, wy = hold[i, 0], hold[i, 1]
                    else:
                        wx, wy = spec[i, SP.WAITING_X], spec[i, SP.WAITING_Y]
                    sx = x[i] + v * math.cos(th[i]) * dt
                    sy = y[i] + v * math.sin(th[i]) * dt
                    for h in range(n_held_by[i]):  # a waiting point in their way is given up
                        j = held_by[i, h]
                        if distance_to_polyline(wx, wy, rx[j], ry[j], rn[j]) >= d_min:
                            continue
                        d = distance_to_polyline(sx, sy, rx[j], ry[j], rn[j])
                        if d < d_min and d < distance_to_polyline(x[i], y[i], rx[j], ry[j], rn[j]):
                            v, w = 0.0, 0.0
                            break
                # it drives to where it waits only where that is free of the others' intentions
                if (
                    not (v == 0.0 and w == 0.0)
                    and _blocked_move(
                        i,
                        x,
                        y,
                        th,
                        v,
                        w,
                        iv,
                        iw,
                        tx[n : 2 * n],
                        ty[n : 2 * n],
                        site,
                        boxes,
                        scratch,
                    )  # fmt: skip
                ):
                    v, w = 0.0, 0.0
            elif a == A_BACK_OFF:
                # sim.trial._away: of each robot it held up last tick, the point of its route
                # nearest to this one (or, standing on that route, the robot itself)
                c = 0
                for e in range(n_edges):
                    if edges[e, 1] != i:
                        continue
                    if c >= n:
                        return BAIL_BACK_OFF
                    j = edges[e, 0]
                    px, py = _nearest_on_polyline(x[i], y[i], rx[j], ry[j], rn[j])
                    if hypot(x[i] - px, y[i] - py) < 1e-6:
                        px, py = x[j], y[j]
                    away[i, c, 0], away[i, c, 1] = px, py
                    c += 1
                n_away[i] = c
                v, w = _backing_off(i, x, y, th, away, n_away, back_turn, no_turn, gains, site,
                                    zone, zones, True, iv, iw, tx[n : 2 * n], ty[n : 2 * n],
                                    boxes, scratch)  # fmt: skip
                if not (v == 0.0 and w == 0.0) and _blocked_move(
                    i, x, y, th, v, w, iv, iw, tx[n : 2 * n], ty[n : 2 * n], site, boxes, scratch
                ):
                    v, w = 0.0, 0.0
            elif a == A_RECOVER and not on_rec[i] and spec[i, SP.DRAWN_RECOVERY] != 0.0:
                on_rec[i], wp[i] = True, 0
                v, w = track(x[i], y[i], th[i], paths[i, 1, 0, 0], paths[i, 1, 0, 1], gains)
            elif (
                a == A_RECOVER
                and not on_rec[i]
                and spec[i, SP.MAY_PLAN] != 0.0
                and detour[i] >= 0
                and plan_len[detour[i]] >= 0
            ):  # Body._planned_path: planned again from here if it has moved since
                p = detour[i]
                if hypot(x[i] - plan_key[p, 1], y[i] - plan_key[p, 2]) > gains[6]:
                    p = detour[i] = _find_plan(i, x[i], y[i], wp[i], plan_key, o_request)
                    if p < 0:
                        return NEED_PLAN
                m = plan_len[p]
                if m >= 0:
                    for q in range(m):
                        paths[i, 1, q, 0], paths[i, 1, q, 1] = (
                            plan_path[p, q, 0],
                            plan_path[p, q, 1],
                        )
                    plen[i, 1] = m
                    on_rec[i], wp[i] = True, 0
                    v, w = track(x[i], y[i], th[i], paths[i, 1, 0, 0], paths[i, 1, 0, 1], gains)
                else:
                    v, w = nv[i], nw[i]
            else:
                v, w = nv[i], nw[i]
            qv[i], qw[i] = v, w
        # -- the safety filter: safety.filter_command against the others' requests
        tracks(n, x, y, th, qv, qw, dt, n_h, tx, ty, 2 * n, nv, nw, np.int64(0))
        for i in range(n):
            v_int[i], v_reason[i], v_against[i], v_pred[i], v_k[i] = filter_command(
                i, x[i], y[i], qv[i], qw[i], tx[2 * n + i], ty[2 * n + i], x, y, qv, qw,
                tx[2 * n :], ty[2 * n :], site, boxes,
            )  # fmt: skip
        if tracing:  # the tick as the fuzzer's observer sees it (sim.trial.Tick)
            for i in range(n):
                row = o_trace[tick, i]
                row[T.X], row[T.Y], row[T.THETA] = x[i], y[i], th[i]
                row[T.NOMINAL_V], row[T.NOMINAL_OMEGA] = nv[i], nw[i]
                row[T.V], row[T.OMEGA], row[T.ACTION] = qv[i], qw[i], act[i]
                row[T.INTERVENED], row[T.REASON], row[T.AGAINST] = (
                    v_int[i],
                    v_reason[i],
                    v_against[i],
                )
                row[T.PREDICTED_M], row[T.IN_STEPS] = v_pred[i], v_k[i] + 1
        # -- settle the wait-for graph: Coordinator.settle
        m_edges = np.int64(0)
        for i in range(n):
            holding = act[i] == A_WAIT or act[i] == A_YIELD
            if not (holding or v_int[i]) or at_goal[i]:
                held[i] = 0
                continue
            held[i] += 1
            if holding:
                for h in range(n_held_by[i]):
                    new_edges[m_edges, 0], new_edges[m_edges, 1] = i, held_by[i, h]
                    new_edges[m_edges, 2] = decision[i] if decision[i] >= 0 else n_rules
                    m_edges += 1
            if (
                v_int[i]
                and v_reason[i] == STOP_ROBOT
                and not _contains(held_by[i], n_held_by[i], v_against[i])
            ):
                new_edges[m_edges, 0], new_edges[m_edges, 1] = i, v_against[i]
                new_edges[m_edges, 2] = SAFETY_CAUSE
                m_edges += 1
        if not _same(new_edges.ravel(), 3 * m_edges, edges.ravel(), 3 * n_edges):
            _copy(new_edges.ravel(), edges.ravel(), 3 * m_edges)
            n_edges = m_edges
            n_found = cycles(edges, n_edges, n, found) if n_edges > 1 else np.int64(0)
            settle_cycles(found, n_found, open_cycles, mem, o_episodes, tick, held, act, decision)
        # -- metrics: Metrics.update
        for i in range(n):
            if at_goal[i]:
                continue
            o_actions[i, act[i]] += 1
            o_rules[i, decision[i] if decision[i] >= 0 else n_rules] += 1
            o_robot[i, 2], o_robot[i, 3] = act[i], decision[i]
            if v_int[i]:
                o_robot[i, 4] += 1
                if not stopping[i]:
                    e = o_robot[i, 5]
                    if e >= MAX_EVENTS:
                        return BAIL_EVENTS
                    o_events[i, e, 0], o_events[i, e, 1], o_events[i, e, 2] = tick, -1, v_reason[i]
                    o_events[i, e, 3], o_events[i, e, 4], o_events[i, e, 5] = (
                        v_against[i],
                        0,
                        v_k[i],
                    )
                    o_predicted[i, e] = v_pred[i]
                    o_robot[i, 5] += 1
                o_events[i, o_robot[i, 5] - 1, 4] += 1
            elif stopping[i]:
                o_events[i, o_robot[i, 5] - 1, 1] = tick
            stopping[i] = v_int[i]
        for z in range(nz if multi else 0):  # Metrics._zone, zone by zone
            cap = int(zmeta[z, 1])
            if o_trial[1] < 0 and z_inside[z] > cap:
                o_trial[1], o_trial[8] = tick, z
                for i in range(n):
                    if k_in[i] == z:
                        o_trial[2] |= 1 << i
            if o_trial[3] < 0 and z_inside[z] + z_approaching[z] > cap:
                mask, count = 0, 0
                for i in range(n):
                    if (k_in[i] == z or (z_appr[i] and own[i] == z)) and (
                        act[i] == A_PROCEED or act[i] == A_RECOVER
                    ):
                        mask |= 1 << i
                        count += 1
                if count > cap:
                    o_trial[3], o_trial[4], o_trial[9] = tick, mask, z
        if not multi and o_trial[1] < 0 and n_inside > capacity:
            o_trial[1] = tick
            for i in range(n):
                if t_rob[i, R.ZONE_INSIDE] != 0.0:
                    o_trial[2] |= 1 << i
        if not multi and o_trial[3] < 0:
            mask, count = 0, 0
            for i in range(n):
                if (t_rob[i, R.ZONE_INSIDE] != 0.0 or t_rob[i, R.ZONE_APPROACHING] != 0.0) and (
                    act[i] == A_PROCEED or act[i] == A_RECOVER
                ):
                    mask |= 1 << i
                    count += 1
            if count > capacity:
                o_trial[3], o_trial[4] = tick, mask
        # -- the world steps: World.step (the filter's answer: the request, or a stop)
        for i in range(n):
            v, w = (0.0, 0.0) if v_int[i] else (qv[i], qw[i])
            nx = x[i] + v * math.cos(th[i]) * dt
            ny = y[i] + v * math.sin(th[i]) * dt
            x[i], y[i], th[i] = nx, ny, wrap_angle(th[i] + w * dt)
            cv[i], cw[i] = v, w
            if tracing:
                o_trace[tick, i, T.X_AFTER], o_trace[tick, i, T.Y_AFTER] = nx, ny
                o_trace[tick, i, T.THETA_AFTER] = th[i]
            action[i] = act[i]
            if action[i] == A_BACK_OFF:  # Body.note_position
                has_hold[i], hold[i, 0], hold[i, 1] = True, nx, ny
            elif has_hold[i] and in_zone(nx, ny, zone, zones):
                has_hold[i] = False
            k = 1 if on_rec[i] else 0
            last = plen[i, k]
            wp[i] = advance(nx, ny, paths[i, k, :, 0], paths[i, k, :, 1], last, wp[i], gains[6])
            gx, gy = spec[i, SP.GOAL_X], spec[i, SP.GOAL_Y]
            if arrived[i] < 0 and wp[i] == last - 1 and hypot(nx - gx, ny - gy) <= gains[7]:
                arrived[i] = tick + 1
                cv[i], cw[i] = 0.0, 0.0
        for i in range(n):  # Metrics.distance
            for j in range(i):
                d = hypot(x[i] - x[j], y[i] - y[j])
                if d < min_distance:
                    min_distance = d
        progress(tick + 1, x, y, wp, on_rec, arrived, paths, plen, best, best_set, mem,
                 o_episodes, deadlock_ticks, no_progress, by_progress)  # fmt: skip
        tick += 1
        # -- run_trial's fast-forward: a tick in which no robot moved and that left the dynamic
        # state as it found it is a fixed point; the remaining ticks are counted in one go
        if tracing or _count(_stopped(v_int, qv, qw), n) < n:
            n_before = np.int64(-1)
            continue
        by_tick = reads_time or (reads_stall and mem[M_STALLED] < 0)  # Coordinator.key
        n_after = snapshot(after, x, y, th, cv, cw, action, wp, on_rec, arrived, latch, stopping,
                           edges, n_edges, open_cycles, mem, by_tick, tick)  # fmt: skip
        for i in range(n):  # Body.hold (None: a zero flag)
            after[n_after] = has_hold[i]
            after[n_after + 1] = hold[i, 0] if has_hold[i] else 0.0
            after[n_after + 2] = hold[i, 1] if has_hold[i] else 0.0
            n_after += 3
        if _same(after, n_after, before, n_before) and tick < n_ticks:
            k = n_ticks - tick  # Metrics.update(..., ticks=k)
            for i in range(n):
                if at_goal[i]:
                    continue
                o_actions[i, act[i]] += k
                o_rules[i, decision[i] if decision[i] >= 0 else n_rules] += k
                if v_int[i]:
                    o_robot[i, 4] += k
                    o_events[i, o_robot[i, 5] - 1, 4] += k
            tick = n_ticks
            progress(tick, x, y, wp, on_rec, arrived, paths, plen, best, best_set, mem,
                     o_episodes, deadlock_ticks, no_progress, by_progress)  # fmt: skip
        _copy(after, before, n_after)
        n_before = n_after
    for i in range(n):
        o_pose[i, 0], o_pose[i, 1], o_pose[i, 2] = x[i], y[i], th[i]
        o_robot[i, 0], o_robot[i, 1] = arrived[i], on_rec[i]
    o_trial[0], o_trial[5], o_trial[6], o_trial[7] = (
        tick,
        mem[M_DETECTED],
        mem[M_RESOLVED],
        mem[M_FIRST],
    )
    o_min[0] = min_distance
    return OK
