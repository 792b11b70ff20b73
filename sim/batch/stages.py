"""The compiled stages the loop calls that read more than one robot: projection, ranks, the
zone's queue, whom ``other`` means, and the liveness bookkeeping. Each mirrors the scalar
function it names, in the same order of operations. Robot sets are bit masks (bit i: robot i).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sa_rules.liveness import PROGRESS_M
from sim.batch.core import (
    distance_to_polyline,
    distance_to_rect,
    enters_box,
    hypot,
    inside,
    rollout,
    signed_distance,
    span_along,
    track,
    zone_at,
)
from sim.batch.layout import (
    A_BACK_OFF,
    EP_CYCLE,
    HOW_GRAPH_CHANGED,
    HOW_MEMBERS,
    M_DETECTED,
    M_FIRST,
    M_OPEN,
    M_PROGRESS_TICK,
    M_RESOLVED,
    M_STALL_MEMBERS,
    M_STALLED,
    MAX_LOGGED,
    SP,
)


@njit(cache=True)
def in_zone(x, y, zone, zones):
    """Body._in_zone: inside the shared zone (of several, the rows of ``zones``: any)."""
    if zones.shape[0] > 1:
        return zone_at(x, y, zones) >= 0
    return inside(x, y, zone)


@njit(cache=True)
def toward_waiting(i, x, y, th, spec, gains, zone, zones, dt):
    """Body._toward_waiting (without a back-off's hold) and Body._outside_zone."""
    if spec[i, SP.HAS_WAITING] == 0.0:
        return 0.0, 0.0
    tx, ty = spec[i, SP.WAITING_X], spec[i, SP.WAITING_Y]
    if hypot(x[i] - tx, y[i] - ty) <= gains[6]:
        return 0.0, 0.0
    return track_outside_zone(i, x, y, th, tx, ty, gains, zone, zones, dt)


@njit(cache=True)
def track_outside_zone(i, x, y, th, tx, ty, gains, zone, zones, dt):
    """Body._outside_zone(track(pose, target)): toward (tx, ty), or a stop if the next step
    would take robot i from outside into the zone."""
    v, w = track(x[i], y[i], th[i], tx, ty, gains)
    if v <= 0.0 or in_zone(x[i], y[i], zone, zones):
        return v, w
    nx = x[i] + v * math.cos(th[i]) * dt
    ny = y[i] + v * math.sin(th[i]) * dt
    return (0.0, 0.0) if in_zone(nx, ny, zone, zones) else (v, w)


@njit(cache=True)
def remaining(x, y, path, wp, n):
    """Body.remaining_m."""
    total = 0.0
    for k in range(wp, n):
        px, py = path[k, 0], path[k, 1]
        total += hypot(px - x, py - y)
        x, y = px, py
    return total


@njit(cache=True)
def tracks(n, x, y, th, cmd_v, cmd_w, dt, n_h, tx, ty, row, base_v, base_w, base_row):
    """motion.rollout of every robot's command (cmd_v, cmd_w) into rows row + i of (tx, ty),
    copied from row base_row + i where the command is (base_v, base_w), whose track is there
    already (motion.rollout's cache: the same command from the same pose, the same track)."""
    for i in range(n):
        if base_row >= 0 and cmd_v[i] == base_v[i] and cmd_w[i] == base_w[i]:
            for k in range(n_h):
                tx[row + i, k], ty[row + i, k] = tx[base_row + i, k], ty[base_row + i, k]
        else:
            rollout(x[i], y[i], th[i], cmd_v[i], cmd_w[i], dt, n_h, tx[row + i], ty[row + i])


@njit(cache=True)
def project(n, x, y, nv, nw, iv, iw, zone_d, site, zone, zones, boxes, tx, ty, conf, way, min_d,
            zone_conflict, obstacle_conflict, reach, flags):  # fmt: skip
    """projection.project with requested = the nominal commands (nv, nw) and the others as
    intended (iv, iw), over the tracks of :func:`tracks` (row i: robot i's nominal rollout,
    n + i its intended one); ``reach`` (n floats) and ``flags`` (4 × n booleans) are scratch.
    Of several zones (the rows of ``zones``), ``zone_d`` is each robot's distance to the
    nearest and a zone clash is two tracks in the same zone at once."""
    multi = zones.shape[0] > 1
    dt, n_h, d_min = site[0], int(site[1]), site[2]
    near, inear, same, standing = flags[0], flags[1], flags[2], flags[3]
    for i in range(n):
        reach[i] = r = abs(nv[i]) * n_h * dt
        near[i] = zone_d[i] <= r
        same[i] = iv[i] == nv[i] and iw[i] == nw[i]
        inear[i] = near[i] if same[i] else zone_d[i] <= abs(iv[i]) * n_h * dt
        standing[i] = iv[i] == 0.0 and iw[i] == 0.0
    for i in range(n):
        for j in range(i + 1, n):
            d0 = hypot(x[i] - x[j], y[i] - y[j])
            d_i = _min_distance(tx[i], ty[i], tx[n + j], ty[n + j], n_h)
            if same[i] and same[j]:
                d_j = d_i
            else:
                d_j = _min_distance(tx[n + i], ty[n + i], tx[j], ty[j], n_h)
            if d_i < d_min and d_i < d0:
                conf[i] |= 1 << j
            if d_j < d_min and d_j < d0:
                conf[j] |= 1 << i
            if standing[j]:
                if conf[i] >> j & 1:
                    way[i] |= 1 << j
            elif d0 - reach[i] < d_min and _closes(tx[i], ty[i], x[j], y[j], n_h, d_min, d0):
                way[i] |= 1 << j
            if standing[i]:
                if conf[j] >> i & 1:
                    way[j] |= 1 << i
            elif d0 - reach[j] < d_min and _closes(tx[j], ty[j], x[i], y[i], n_h, d_min, d0):
                way[j] |= 1 << i
            if d_i < min_d[i]:
                min_d[i] = d_i
            if d_j < min_d[j]:
                min_d[j] = d_j
            if multi:
                if near[i] and inear[j] and _site_clash(tx[i], ty[i], tx[n + j], ty[n + j], n_h,
                                                        zones):  # fmt: skip
                    zone_conflict[i] = True
                if near[j] and inear[i] and _site_clash(tx[j], ty[j], tx[n + i], ty[n + i], n_h,
                                                        zones):  # fmt: skip
                    zone_conflict[j] = True
                continue
            if near[i] and inear[j] and _zone_clash(tx[i], ty[i], tx[n + j], ty[n + j], n_h, zone):
                zone_conflict[i] = True
            if near[j] and inear[i] and _zone_clash(tx[j], ty[j], tx[n + i], ty[n + i], n_h, zone):
                zone_conflict[j] = True
    for i in range(n):
        for b in range(boxes.shape[0]):
            s0 = signed_distance(x[i], y[i], boxes[b])
            if s0 > reach[i]:
                continue
            obstacle_conflict[i] = enters_box(tx[i], ty[i], n_h, boxes[b], s0, 0.0) >= 0
            if obstacle_conflict[i]:
                break


@njit(cache=True)
def _min_distance(ax, ay, bx, by, n):
    """``min(geometry.distances(...))``."""
    best = np.inf
    for k in range(n):
        d = hypot(ax[k] - bx[k], ay[k] - by[k])
        if d < best:
            best = d
    return best


@njit(cache=True)
def _closes(xs, ys, ox, oy, n, d_min, d0):
    """projection._closes."""
    best = np.inf
    for k in range(n):
        d = hypot(xs[k] - ox, ys[k] - oy)
        if d < best:
            best = d
    return best < d_min and best < d0


@njit(cache=True)
def _zone_clash(ax, ay, bx, by, n, zone):
    """projection.project's zone_clash: both tracks in the zone at the same sample."""
    for k in range(n):
        if inside(ax[k], ay[k], zone) and inside(bx[k], by[k], zone):
            return True
    return False


@njit(cache=True)
def _site_clash(ax, ay, bx, by, n, zones):
    """projection.project's zone_clash of several zones: both tracks in the same zone at the
    same sample."""
    for k in range(n):
        a = zone_at(ax[k], ay[k], zones)
        if a >= 0 and a == zone_at(bx[k], by[k], zones):
            return True
    return False


@njit(cache=True)
def ranks(n, score, tie_margin, rank, order, wins):
    """facts.ranks (by wins over facts.beats, then index; with two robots, the pair's winner
    first): ``rank`` 1-based, ``order`` the robots by rank; ``wins`` is scratch."""
    wins[:] = 0
    for i in range(n):
        for j in range(n):
            if j != i:
                pi, pj = score[i], score[j]
                if abs(pi - pj) <= tie_margin:
                    wins[i] += i < j
                else:
                    wins[i] += pi > pj
    for i in range(n):
        order[i] = i
    for a in range(1, n):  # a stable insertion sort by (-wins, index)
        k = a
        while k > 0 and wins[order[k - 1]] < wins[order[k]]:
            order[k - 1], order[k] = order[k], order[k - 1]
            k -= 1
    for k in range(n):
        rank[order[k]] = k + 1


@njit(cache=True)
def clear_first(start, stop, claim, x, y, rx, ry, rn, d_min, spec, parks=True):
    """facts.context: of the waiting robots ``claim[start:stop]``, first those no other one
    stands in the way of (facts._stands_in_way); when each is in another's way, first one
    whose goal is not beside the others' routes (Site.parks_in_way; not with ``parks``
    False: facts.site_queue's order)."""
    waiting = claim[start:stop].copy()
    mask = 0
    for r in waiting:
        mask |= 1 << r
    clear = np.zeros(len(waiting), np.bool_)
    for a in range(len(waiting)):
        r = waiting[a]
        clear[a] = True
        for o in waiting:
            if o == r:
                continue
            d = distance_to_polyline(x[o], y[o], rx[r], ry[r], rn[r])
            if d < d_min and d < hypot(x[o] - x[r], y[o] - y[r]) - 1e-9:
                clear[a] = False
                break
    if parks and not clear.any():
        for a in range(len(waiting)):
            if int(spec[waiting[a], SP.PARKS_IN_WAY]) & mask == 0:
                clear[a] = True
                break
    k = start
    for first in (True, False):
        for a in range(len(waiting)):
            if clear[a] == first:
                claim[k] = waiting[a]
                k += 1


@njit(cache=True)
def others(n, x, y, rank, claim, n_claim, with_mask, projecting, out):
    """Whom ``other.*`` means for each robot: facts.context (two robots) and
    facts.important_others; into ``out``."""
    if n == 2:
        out[0], out[1] = 1, 0
        return
    for i in range(n):
        out[i] = _other_of(i, n, x, y, rank, claim, n_claim, with_mask, projecting)


@njit(cache=True)
def _other_of(i, n, x, y, rank, queue, m, with_mask, projecting):
    """facts.important_others for robot ``i`` whose queue is ``queue[:m]``: the highest-ranked
    robot it is predicted to conflict with; else, in the queue, its head (at the head: the next
    in line); else the nearest."""
    if projecting and with_mask[i]:
        best = -1
        for j in range(n):
            if with_mask[i] >> j & 1 and (best < 0 or rank[j] < rank[best]):
                best = j
        return best
    if _index(queue, m, i) >= 0 and m > 1:
        return queue[1] if queue[0] == i else queue[0]
    best, best_d = -1, np.inf
    for j in range(n):
        if j != i:
            d = hypot(x[j] - x[i], y[j] - y[i])
            if d < best_d:
                best, best_d = j, d
    return best


@njit(cache=True)
def cycles(edges, n_edges, n, out):
    """liveness.cycles: the strongly connected components of more than one robot, as masks
    into ``out``, in the order Tarjan's algorithm finds them from the robots in order (here
    without recursion: ``frames`` holds each visit's robot and its next successor); returns
    how many."""
    succ, n_succ = np.zeros((n, n), np.int64), np.zeros(n, np.int64)
    for e in range(n_edges):
        w = edges[e, 0]
        succ[w, n_succ[w]] = edges[e, 1]
        n_succ[w] += 1
    index, low = np.full(n, -1), np.zeros(n, np.int64)
    on_stack, stack, frames = (
        np.zeros(n, np.bool_),
        np.zeros(n, np.int64),
        np.zeros((n, 2), np.int64),
    )
    counter = top = found = 0
    for root in range(n):
        if n_succ[root] == 0 or index[root] >= 0:
            continue
        depth = 0
        frames[0, 0], frames[0, 1] = root, 0
        index[root] = low[root] = counter
        counter += 1
        stack[top], on_stack[root] = root, True
        top += 1
        while depth >= 0:
            v, k = frames[depth, 0], frames[depth, 1]
            if k < n_succ[v]:
                frames[depth, 1] += 1
                w = succ[v, k]
                if index[w] < 0:  # visit(w)
                    depth += 1
                    frames[depth, 0], frames[depth, 1] = w, 0
                    index[w] = low[w] = counter
                    counter += 1
                    stack[top], on_stack[w] = w, True
                    top += 1
                elif on_stack[w]:
                    low[v] = min(low[v], index[w])
                continue
            if low[v] == index[v]:
                comp, size = 0, 0
                while True:
                    top -= 1
                    w = stack[top]
                    on_stack[w] = False
                    comp |= 1 << w
                    size += 1
                    if w == v:
                        break
                if size > 1:
                    out[found] = comp
                    found += 1
            depth -= 1
            if depth >= 0:  # back in the visit of v's parent
                u = frames[depth, 0]
                low[u] = min(low[u], low[v])
    return found


@njit(cache=True)
def settle_cycles(found, n_found, open_cycles, mem, episodes, tick, held, act, decision):
    """Coordinator.settle once the wait-for graph has changed: a cycle still there keeps its
    episode, a new one opens one, and the others end; ``open_cycles`` rows: members, episode."""
    n = len(held)
    n_open = mem[M_OPEN]
    if n_found == 0 and n_open == 0:
        return
    still, kept = np.zeros((n, 2), np.int64), np.zeros(n, np.bool_)
    for f in range(n_found):
        ep = -1
        for c in range(n_open):
            if not kept[c] and open_cycles[c, 0] == found[f]:
                ep, kept[c] = open_cycles[c, 1], True
                break
        if ep < 0:
            ep = open_episode(mem, episodes, np.int64(EP_CYCLE), found[f], tick)
        still[f, 0], still[f, 1] = found[f], ep
    for c in range(n_open):  # ended this tick
        if kept[c]:
            continue
        members, ep = open_cycles[c, 0], open_cycles[c, 1]
        how = 0  # the members no longer held, with what they decided
        for j in range(n):
            if members >> j & 1 and held[j] == 0:
                how |= 1 << j
        close_episode(
            mem, episodes, ep, tick, np.int64(HOW_MEMBERS if how else HOW_GRAPH_CHANGED), how
        )
        if ep < episodes.shape[0]:
            for j in range(n):
                episodes[ep, 6 + j], episodes[ep, 6 + n + j] = act[j], decision[j]
    for f in range(n_found):
        open_cycles[f, 0], open_cycles[f, 1] = still[f, 0], still[f, 1]
    mem[M_OPEN] = n_found


@njit(cache=True)
def open_episode(mem, episodes, kind, members, tick):
    """Coordinator._open: returns the episode's number."""
    ep = mem[M_DETECTED]
    if ep < MAX_LOGGED:
        episodes[ep, 0], episodes[ep, 1], episodes[ep, 2] = kind, members, tick
    if mem[M_FIRST] < 0 or tick < mem[M_FIRST]:
        mem[M_FIRST] = tick
    mem[M_DETECTED] += 1
    return ep


@njit(cache=True)
def close_episode(mem, episodes, ep, tick, how, who):
    """Coordinator._close."""
    if ep < MAX_LOGGED:
        episodes[ep, 3], episodes[ep, 4], episodes[ep, 5] = tick, how, who
    mem[M_RESOLVED] += 1


@njit(cache=True)
def progress(tick, x, y, wp, on_rec, arrived, paths, plen, best, best_set, mem, episodes,
             deadlock_ticks, no_progress, by_progress):  # fmt: skip
    """Coordinator.progress after ``tick`` ticks, the remaining routes of the robots not at
    their goals keyed by (robot, on recovery)."""
    n = len(x)
    moved, members = -1, 0
    for i in range(n):
        if arrived[i] >= 0:
            continue
        members |= 1 << i
        k = 1 if on_rec[i] else 0
        r = remaining(x[i], y[i], paths[i, k], wp[i], plen[i, k])
        if not best_set[i, k]:
            best[i, k], best_set[i, k] = r, True
        elif r < best[i, k] - PROGRESS_M:
            best[i, k] = r
            mem[M_PROGRESS_TICK] = tick
            if moved < 0:
                moved = i
    if mem[M_STALLED] >= 0 and moved >= 0:
        close_episode(mem, episodes, mem[M_STALLED], tick, by_progress, moved)
        mem[M_STALLED], mem[M_STALL_MEMBERS] = -1, 0
    n_ticks = deadlock_ticks
    if mem[M_STALLED] < 0 and n_ticks >= 0 and members and tick - mem[M_PROGRESS_TICK] >= n_ticks:
        mem[M_STALLED] = open_episode(
            mem, episodes, no_progress, members, mem[M_PROGRESS_TICK] + n_ticks
        )
        mem[M_STALL_MEMBERS] = members


@njit(cache=True)
def snapshot(buf, x, y, th, cv, cw, action, wp, on_rec, arrived, latch, stopping, edges, n_edges,
             open_cycles, mem, by_tick, tick):  # fmt: skip
    """sim.trial._dynamic_state into ``buf``; returns its length. Coordinator.key: the tick
    while the rules read a fact that changes as time passes, else the wait-for graph, the open
    cycles and whether a stall is going on."""
    k = 0
    for i in range(len(x)):
        buf[k], buf[k + 1], buf[k + 2], buf[k + 3], buf[k + 4] = x[i], y[i], th[i], cv[i], cw[i]
        buf[k + 5], buf[k + 6], buf[k + 7] = action[i], wp[i], on_rec[i]
        buf[k + 8], buf[k + 9], buf[k + 10] = arrived[i] >= 0, latch[i], stopping[i]
        k += 11
    if by_tick:
        buf[k], buf[k + 1] = 1.0, tick
        return k + 2
    buf[k], buf[k + 1], buf[k + 2] = 0.0, mem[M_STALLED] >= 0, mem[M_OPEN]
    k += 3
    for c in range(mem[M_OPEN]):
        buf[k] = open_cycles[c, 0]
        k += 1
    for e in range(n_edges):
        buf[k], buf[k + 1], buf[k + 2] = edges[e, 0], edges[e, 1], edges[e, 2]
        k += 3
    return k


@njit(cache=True)
def perceive_site(n, x, y, rx, ry, rn, at_goal, zones, zmeta, link, k_in, dist, on_route, own,
                  chain, n_chain, approaching, spans):  # fmt: skip
    """perception._perceive_site's zones, per robot: the zone it is in (``k_in``, -1: none),
    its distance to each zone, whether its remaining route enters each, its zone (``own``:
    the one it is in, else the first its route enters by arc length, else the nearest), its
    chain (the zones after that one its route enters, each less than ``link`` after leaving
    the one before) and whether it approaches its zone. ``zmeta`` rows: approach, capacity;
    ``spans`` (zones × 3) is scratch."""
    nz = zones.shape[0]
    for i in range(n):
        k_in[i] = zone_at(x[i], y[i], zones)
        m = 0
        for k in range(nz):
            dist[i, k] = distance_to_rect(x[i], y[i], zones[k])
            on_route[i, k] = False
            if at_goal[i]:
                continue
            got, enter, leave = span_along(rx[i], ry[i], rn[i], zones[k])
            if got:
                on_route[i, k] = True
                spans[m, 0], spans[m, 1], spans[m, 2] = enter, k, leave
                m += 1
        for a in range(1, m):  # spans.sort(): by entry, then zone (a stable insertion sort)
            c = a
            while c > 0 and spans[c - 1, 0] > spans[c, 0]:
                for f in range(3):
                    spans[c - 1, f], spans[c, f] = spans[c, f], spans[c - 1, f]
                c -= 1
        first, skip, last = 0, -1, 0.0
        if k_in[i] >= 0:
            o, skip = k_in[i], k_in[i]
            for c in range(m):
                if int(spans[c, 1]) == o:
                    last = spans[c, 2]
                    break
        elif m > 0:
            o, first, last = int(spans[0, 1]), 1, spans[0, 2]
        else:
            o, first = 0, m
            for k in range(1, nz):
                if dist[i, k] < dist[i, o]:
                    o = k
        n_chain[i] = 0
        for c in range(first, m):
            k = int(spans[c, 1])
            if k == skip:
                continue
            if spans[c, 0] - last >= link:
                break
            chain[i, n_chain[i]] = k
            n_chain[i] += 1
            last = spans[c, 2]
        own[i] = o
        approaching[i] = k_in[i] < 0 and m > 0 and dist[i, o] <= zmeta[o, 0]


@njit(cache=True)
def _index(items, n_items, j):
    for k in range(n_items):
        if items[k] == j:
            return k
    return -1


@njit(cache=True)
def site_queue(n, order, rank, k_in, own, chain, n_chain, approaching, action, defers, zmeta, x,
               y, rx, ry, rn, d_min, spec, granted, queue_at, exit_clear, claims, n_claims,
               queues, n_queue):  # fmt: skip
    """facts.site_queue: the claims granted in one order (the robots inside a zone with a
    chain, by rank; then the robots approaching their zone, by their place in that zone's
    waiting list, then rank), each when every zone it names has room; into ``granted``,
    ``queue_at`` (0: none), ``exit_clear`` and each robot's queue (``claims``, ``n_claims``).
    ``queues`` (zones × n) and ``n_queue`` are scratch: each zone's queue."""
    nz = zmeta.shape[0]
    room = np.zeros(nz, np.int64)
    for z in range(nz):
        room[z], n_queue[z] = int(zmeta[z, 1]), 0
    for i in range(n):
        granted[i], queue_at[i], exit_clear[i] = False, 0, n_chain[i] == 0
    for k in range(n):  # each zone's robots inside, by rank
        i = order[k]
        z = k_in[i]
        if z >= 0:
            queues[z, n_queue[z]] = i
            n_queue[z] += 1
            room[z] -= 1
            granted[i] = True
    # the claims, in the order granted: committed robots (inside, with a chain) by rank, then
    # the approaching ones by (place in their zone's waiting list, rank)
    turn, n_turn = np.zeros(n, np.int64), 0
    for k in range(n):
        i = order[k]
        if k_in[i] >= 0 and n_chain[i] > 0:
            turn[n_turn] = i
            n_turn += 1
    place = np.zeros(n, np.int64)
    waiting, n_wait = np.zeros(n, np.int64), 0
    n_first = n_turn
    for z in range(nz):
        n_wait = 0
        for k in range(n):
            i = order[k]
            if approaching[i] and own[i] == z and action[i] != A_BACK_OFF and defers[i] == 0:
                waiting[n_wait] = i
                n_wait += 1
        if n_wait > 1:
            clear_first(0, n_wait, waiting, x, y, rx, ry, rn, d_min, spec, False)
        for k in range(n_wait):
            place[waiting[k]] = k
            turn[n_turn] = waiting[k]
            n_turn += 1
    for a in range(n_first + 1, n_turn):  # approaching.sort(): by (place, rank)
        c = a
        while c > n_first and (
            place[turn[c - 1]] > place[turn[c]]
            or (place[turn[c - 1]] == place[turn[c]] and rank[turn[c - 1]] > rank[turn[c]])
        ):
            turn[c - 1], turn[c] = turn[c], turn[c - 1]
            c -= 1
    in_needs = np.zeros(n, np.bool_)
    for t in range(n_turn):
        i = turn[t]
        in_needs[i] = True
        committed = t < n_first  # needs its chain; an approaching robot its zone too
        if not committed:
            z = own[i]
            queues[z, n_queue[z]] = i
            n_queue[z] += 1
        for c in range(n_chain[i]):
            z = chain[i, c]
            queues[z, n_queue[z]] = i
            n_queue[z] += 1
        free = True
        for c in range(n_chain[i]):
            free = free and room[chain[i, c]] > 0
        if free:
            exit_clear[i] = True
        if free and (committed or room[own[i]] > 0):
            if not committed:
                room[own[i]] -= 1
            for c in range(n_chain[i]):
                room[chain[i, c]] -= 1
            granted[i] = True
    for i in range(n):
        o = own[i]
        q = queues[o]
        if not in_needs[i]:
            for k in range(n_queue[o]):
                claims[i, k] = q[k]
            n_claims[i] = n_queue[o]
            continue
        c = 0
        for h in range(-1, n_chain[i]):  # the robots ahead of it in each zone it needs
            z = o if h < 0 else chain[i, h]
            at = _index(queues[z], n_queue[z], i)
            for k in range(max(at, 0)):
                j = queues[z, k]
                if _index(claims[i], c, j) < 0:
                    claims[i, c] = j
                    c += 1
        n_ahead = c
        claims[i, c] = i
        c += 1
        at = _index(q, n_queue[o], i)
        if at >= 0:
            for k in range(at + 1, n_queue[o]):
                if _index(claims[i], n_ahead, q[k]) < 0:
                    claims[i, c] = q[k]
                    c += 1
        n_claims[i] = c
        if not granted[i]:
            waits = 1
            for k in range(n_ahead):
                waits += not granted[claims[i, k]]
            queue_at[i] = waits


@njit(cache=True)
def others_site(n, x, y, rank, claims, n_claims, with_mask, projecting, out):
    """:func:`others` of several zones: each robot's own queue (facts.important_others with
    claims)."""
    if n == 2:
        out[0], out[1] = 1, 0
        return
    for i in range(n):
        out[i] = _other_of(i, n, x, y, rank, claims[i], n_claims[i], with_mask, projecting)
