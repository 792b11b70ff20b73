"""The compiled building blocks of the batch engine: the scalar engine's geometry, motion,
tracker and safety filter, transliterated to ``@njit`` functions over plain floats and arrays.

Each function names the scalar function it mirrors; the arithmetic is written in the same
order, so that the floats are the same bits (numba's ``math.sin/cos/atan2`` are libm's, which
is what :mod:`math` calls; :func:`hypot` is CPython's own ``math.hypot``). A box is a float
array ``[xmin, ymin, xmax, ymax]``; a polyline is a pair of coordinate arrays and a length.
Importing this module imports numba (and points numba's cache at :mod:`sim.batch.cache`):
only :mod:`sim.batch.engine` and :func:`sim.batch.supports` do.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numba import njit

from sim.batch.cache import install_locator
from sim.batch.layout import STOP_OBSTACLE, STOP_ROBOT, STOP_WALL

install_locator()  # before the first @njit(cache=True)


@njit(cache=True)
def hypot(a, b):
    """CPython 3.11's ``math.hypot(a, b)`` (and ``math.dist``) for finite floats:
    ``vector_norm`` in Modules/mathmodule.c — frexp scaling, error-free squares (Dekker's
    product, exact like the C code's fma), a compensated sum and one correction step. libm's
    hypot differs from it in the last bit for ~0.6 % of inputs."""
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


@njit(cache=True)
def wrap_angle(a):
    """geometry.wrap_angle."""
    w = (a + math.pi) % (2.0 * math.pi) - math.pi
    return -math.pi if w >= math.pi else w


@njit(cache=True)
def clip(x, lo, hi):
    """geometry.clip."""
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True)
def inside(x, y, r):
    """geometry.inside."""
    return r[0] <= x <= r[2] and r[1] <= y <= r[3]


@njit(cache=True)
def distance_to_rect(x, y, r):
    """geometry.distance_to_rect."""
    dx = r[0] - x if x < r[0] else (x - r[2] if x > r[2] else 0.0)
    dy = r[1] - y if y < r[1] else (y - r[3] if y > r[3] else 0.0)
    return hypot(dx, dy)


@njit(cache=True)
def signed_distance(x, y, r):
    """geometry.signed_distance."""
    a, b = r[0] - x, x - r[2]
    dx = a if a > b else b
    a, b = r[1] - y, y - r[3]
    dy = a if a > b else b
    if dx <= 0.0 and dy <= 0.0:
        return dx if dx > dy else dy
    return hypot(dx if dx > 0.0 else 0.0, dy if dy > 0.0 else 0.0)


@njit(cache=True)
def segment_hits_rect(x0, y0, x1, y1, r):
    """geometry.segment_hits_rect."""
    xmin, ymin, xmax, ymax = r[0], r[1], r[2], r[3]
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
        t0, t1 = (a if a > t0 else t0), (b if b < t1 else t1)
    if dy != 0.0:
        a, b = (ymin - y0) / dy, (ymax - y0) / dy
        if a > b:
            a, b = b, a
        t0, t1 = (a if a > t0 else t0), (b if b < t1 else t1)
    return t0 <= t1


@njit(cache=True)
def polyline_hits_rect(xs, ys, n, r):
    """geometry.polyline_hits_rect."""
    if n == 0:
        return False
    if n == 1:
        return inside(xs[0], ys[0], r)
    for k in range(1, n):
        if segment_hits_rect(xs[k - 1], ys[k - 1], xs[k], ys[k], r):
            return True
    return False


@njit(cache=True)
def _clip_segment(x0, y0, x1, y1, r):
    """geometry._clip_segment: (touches, t0, t1)."""
    dx, dy = x1 - x0, y1 - y0
    t0, t1 = 0.0, 1.0
    for side in range(4):
        if side == 0:
            p, q = -dx, x0 - r[0]
        elif side == 1:
            p, q = dx, r[2] - x0
        elif side == 2:
            p, q = -dy, y0 - r[1]
        else:
            p, q = dy, r[3] - y0
        if p == 0.0:
            if q < 0.0:
                return False, 0.0, 0.0
            continue
        t = q / p
        if p < 0.0:
            if t > t1:
                return False, 0.0, 0.0
            t0 = t if t > t0 else t0  # max(t0, t)
        else:
            if t < t0:
                return False, 0.0, 0.0
            t1 = t if t < t1 else t1  # min(t1, t)
    return True, t0, t1


@njit(cache=True)
def span_along(xs, ys, n, r):
    """geometry.span_along: (touches, where it enters, where it leaves that stretch)."""
    if n == 0:
        return False, 0.0, 0.0
    if n == 1:
        return inside(xs[0], ys[0], r), 0.0, 0.0
    s, found, start, end = 0.0, False, 0.0, 0.0
    for k in range(1, n):
        ax, ay, bx, by = xs[k - 1], ys[k - 1], xs[k], ys[k]
        length = hypot(bx - ax, by - ay)
        got, t0, t1 = _clip_segment(ax, ay, bx, by, r)
        if got:
            if not found:
                found, start = True, s + t0 * length
            elif t0 > 1e-12:  # left the rectangle and came back: the first stretch ended
                break
            end = s + t1 * length
            if t1 < 1.0 - 1e-12:
                break
        elif found:
            break
        s += length
    return found, start, end


@njit(cache=True)
def zone_at(x, y, zones):
    """Site.zone_at: the index of the zone (a row of ``zones``) the point is in, or -1."""
    for k in range(zones.shape[0]):
        if inside(x, y, zones[k]):
            return k
    return -1


@njit(cache=True)
def distance_to_polyline(x, y, xs, ys, n):
    """geometry.distance_to_polyline."""
    best = hypot(x - xs[0], y - ys[0])
    for k in range(1, n):
        ax, ay, bx, by = xs[k - 1], ys[k - 1], xs[k], ys[k]
        dx, dy = bx - ax, by - ay
        seg = dx * dx + dy * dy
        t = 0.0 if seg == 0.0 else clip(((x - ax) * dx + (y - ay) * dy) / seg, 0.0, 1.0)
        d = hypot(x - ax - t * dx, y - ay - t * dy)
        if d < best:
            best = d
    return best


@njit(cache=True)
def polyline_length(xs, ys, n):
    """geometry.polyline_length (``sum`` of ``math.dist``, from the first point)."""
    total = 0.0
    for k in range(1, n):
        total += hypot(xs[k - 1] - xs[k], ys[k - 1] - ys[k])
    return total


@njit(cache=True)
def rollout(x, y, th, v, w, dt, n, xs, ys):
    """motion.rollout's positions (sample k: after k + 1 steps) into ``xs``, ``ys``."""
    if v == 0.0 and w == 0.0:
        xs[:n] = x
        ys[:n] = y
        return
    w_dt = w * dt
    for k in range(n):
        x, y, th = x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, th + w_dt
        xs[k], ys[k] = x, y


@njit(cache=True)
def enters_box(xs, ys, n, box, s0, margin):
    """geometry.enters_box: the first sample inside ``box`` and deeper than the start, or -1."""
    if s0 > margin:
        for k in range(n):
            if box[0] < xs[k] < box[2] and box[1] < ys[k] < box[3]:
                return k
        return -1
    for k in range(n):
        s = signed_distance(xs[k], ys[k], box)
        if s < 0.0 and s < s0 - margin:
            return k
    return -1


@njit(cache=True)
def track(x, y, th, tx, ty, gains):
    """sim.controller.track; ``gains``: k_v, k_omega, v_max, omega_max, heading_slowdown,
    slowdown_factor, waypoint_tolerance, goal_tolerance."""
    dx, dy = tx - x, ty - y
    e_d = hypot(dx, dy)
    e_theta = wrap_angle(math.atan2(dy, dx) - th)
    v = clip(gains[0] * e_d, 0.0, gains[2])
    if abs(e_theta) > gains[4]:
        v *= gains[5]
    w = clip(gains[1] * e_theta, -gains[3], gains[3])
    return v, w


@njit(cache=True)
def advance(x, y, px, py, n, index, tolerance):
    """sim.controller.advance over the path ``px[:n]``, ``py[:n]``."""
    while index < n - 1 and hypot(x - px[index], y - py[index]) <= tolerance:
        index += 1
    return index


@njit(cache=True)
def filter_command(i, x, y, v, w, mx, my, xs_all, ys_all, vs, ws, txs, tys, site, boxes):
    """safety.filter_command for robot ``i`` at (x, y) requesting (v, w), whose rollout is
    (mx, my), against every other robot j at its pose moving by (vs[j], ws[j]), whose rollout
    is row j of (txs, tys), or standing. Returns (intervened, reason, against, predicted, k):
    ``k`` the sample (the verdict's in_s is (k + 1) dt), ``against`` a robot or box index.
    ``site``: dt, horizon steps, d_min, the free-space box (4), whether there are walls."""
    if v == 0.0 and w == 0.0:
        return False, -1, -1, 0.0, -1
    dt, n, d_min = site[0], int(site[1]), site[2]
    reach = abs(v) * n * dt
    for j in range(len(xs_all)):
        if j == i:
            continue
        ox, oy, ov, ow = xs_all[j], ys_all[j], vs[j], ws[j]
        gap = hypot(x - ox, y - oy)
        if gap - reach - abs(ov) * n * dt >= d_min:
            continue
        stops = ov == 0.0 and ow == 0.0
        for outcome in range(1 if stops else 2):  # as requested (a stop: one outcome), stopped
            for k in range(n):
                px, py = (txs[j, k], tys[j, k]) if outcome == 0 else (ox, oy)
                d = hypot(mx[k] - px, my[k] - py)
                d_still = hypot(x - px, y - py)
                if d < d_min and d < d_still - 1e-12:
                    return True, STOP_ROBOT, j, d, k
    for b in range(boxes.shape[0]):
        box = boxes[b]
        s0 = signed_distance(x, y, box)
        if s0 > reach:
            continue
        k = enters_box(mx, my, n, box, s0, 1e-12)
        if k >= 0:
            return True, STOP_OBSTACLE, b, signed_distance(mx[k], my[k], box), k
    if site[7] != 0.0:
        free = site[3:7]
        out0 = distance_to_rect(x, y, free)
        out = distance_to_rect(mx[0], my[0], free)
        if out > 0.0 and out > out0 + 1e-12:
            return True, STOP_WALL, -1, -out, 0
    return False, -1, -1, 0.0, -1


@lru_cache(maxsize=1)
def hypot_matches() -> bool:
    """Whether the compiled port of ``math.hypot`` gives this interpreter's bits (it follows
    CPython 3.11's algorithm, which other versions may change) on a fixed sample."""
    rng = np.random.default_rng(13)
    for scale in (1e-3, 1.0, 1e3):
        for a, b in rng.uniform(-scale, scale, size=(2000, 2)):
            if hypot(a, b) != math.hypot(a, b):
                return False
    return True
