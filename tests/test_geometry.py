"""sa_rules.geometry against shapely as the oracle."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, example, given
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, box
from strategies import angles, coords, points, rects

from sa_rules.geometry import (
    Rect,
    clip,
    distance_to_rect,
    enters_box,
    inside,
    polyline_hits_rect,
    polyline_length,
    segment_hits_rect,
    signed_distance,
    wrap_angle,
)
from sa_rules.motion import Track


def _shape(pts):
    """The shapely geometry of a polyline; a Point when all its vertices coincide."""
    if len(set(pts)) == 1:
        return Point(pts[0])
    return LineString(pts)


# --- inside -----------------------------------------------------------------------------------


@given(points(grid=True), rects(grid=True))
def test_inside_equals_covers_on_grid(p, r):
    """inside() is shapely's covers() (boundary inclusive), exactly, on grid points."""
    assert inside(*p, r) == box(*r).covers(Point(p))


@given(points(), rects())
def test_inside_equals_covers_floats(p, r):
    """inside() is shapely's covers() for arbitrary float points and rectangles."""
    assert inside(*p, r) == box(*r).covers(Point(p))


@pytest.mark.parametrize("p", [(1.0, 1.0), (2.0, 1.0), (2.0, 3.0), (1.0, 2.5), (1.5, 2.0)])
def test_inside_boundary_and_corners_count(p):
    """Corners and edge points of the rectangle are inside (the paper's <= test)."""
    assert inside(*p, Rect(1.0, 1.0, 2.0, 3.0))


@pytest.mark.parametrize("p", [(0.999, 2.0), (2.001, 2.0), (1.5, 0.999), (1.5, 3.001)])
def test_inside_just_outside(p):
    """Points just beyond any edge are not inside."""
    assert not inside(*p, Rect(1.0, 1.0, 2.0, 3.0))


# --- distances --------------------------------------------------------------------------------


@given(points(), rects())
def test_distance_to_rect_equals_shapely(p, r):
    """distance_to_rect is shapely's point-polygon distance (0 inside)."""
    assert distance_to_rect(*p, r) == pytest.approx(box(*r).distance(Point(p)), abs=1e-9)


@given(points(), rects())
def test_signed_distance_outside_is_distance(p, r):
    """Outside the rectangle the signed distance is the (positive) Euclidean distance."""
    assume(not box(*r).covers(Point(p)))
    s = signed_distance(*p, r)
    assert s > 0.0
    assert s == pytest.approx(box(*r).distance(Point(p)), abs=1e-9)


@st.composite
def _rect_and_point_in_it(draw):
    r = draw(rects())
    return r, (draw(st.floats(r.xmin, r.xmax)), draw(st.floats(r.ymin, r.ymax)))


@given(_rect_and_point_in_it())
def test_signed_distance_inside_is_minus_depth(rp):
    """Inside (or on) the rectangle it is minus the distance to the boundary."""
    r, p = rp
    b = box(*r)
    assert b.covers(Point(p))
    s = signed_distance(*p, r)
    assert s <= 0.0
    assert s == pytest.approx(-b.exterior.distance(Point(p)), abs=1e-9)


@given(points(grid=True), rects(grid=True))
def test_signed_distance_sign_on_grid(p, r):
    """Sign: negative strictly inside, zero on the boundary, positive outside (exact on grid)."""
    b, q = box(*r), Point(p)
    s = signed_distance(*p, r)
    if b.contains(q):
        assert s < 0.0
    elif b.boundary.covers(q):
        assert s == 0.0
    else:
        assert s > 0.0


# --- segments and polylines -------------------------------------------------------------------


@given(points(grid=True), points(grid=True), rects(grid=True))
def test_segment_hits_rect_equals_intersects_on_grid(a, b, r):
    """segment_hits_rect is LineString.intersects(box) exactly, touching cases included."""
    assert segment_hits_rect(*a, *b, r) == _shape([a, b]).intersects(box(*r))


@given(points(), points(), rects())
def test_segment_hits_rect_equals_intersects_floats(a, b, r):
    """For float inputs it agrees with shapely whenever the answer is not a near-tangency."""
    g, bx = _shape([a, b]), box(*r)
    clear_miss = g.distance(bx) > 1e-9
    clear_hit = g.intersects(box(*r.inflated(-1e-9)))
    assume(clear_miss or clear_hit)
    assert segment_hits_rect(*a, *b, r) == clear_hit


@given(points(grid=True), rects(grid=True))
def test_zero_length_segment_is_point_test(p, r):
    """A zero-length segment hits the rectangle iff its point is covered by it."""
    assert segment_hits_rect(*p, *p, r) == box(*r).covers(Point(p)) == inside(*p, r)


@pytest.mark.parametrize(
    "seg, hit",
    [
        ((0.0, 0.0, 1.0, 1.0), True),  # ends on the corner
        ((0.0, 2.0, 2.0, 0.0), True),  # passes through the corner (1, 1)
        ((0.0, 1.9, 1.9, 0.0), False),  # passes just below the corner
        ((1.0, 0.0, 1.0, 4.0), True),  # runs along the left edge
        ((0.5, 0.5, 3.5, 3.5), True),  # crosses the whole box
        ((1.5, 1.5, 1.6, 1.6), True),  # entirely inside
        ((2.5, 0.0, 2.5, 4.0), False),  # parallel, to the right
    ],
)
def test_segment_hits_rect_examples(seg, hit):
    """Hand-checked touching, crossing, containing and missing segments."""
    r = Rect(1.0, 1.0, 2.0, 2.0)
    assert segment_hits_rect(*seg, r) is hit
    assert _shape([seg[:2], seg[2:]]).intersects(box(*r)) is hit


@given(st.lists(points(grid=True), min_size=1, max_size=6), rects(grid=True))
def test_polyline_hits_rect_equals_intersects(pts, r):
    """polyline_hits_rect is shapely intersects (a single point is the point test)."""
    assert polyline_hits_rect(pts, r) == _shape(pts).intersects(box(*r))


@given(st.lists(points(grid=True), min_size=2, max_size=6), rects(grid=True))
def test_polyline_hits_iff_some_segment_hits(pts, r):
    """A polyline touches the rectangle iff one of its segments does."""
    assert polyline_hits_rect(pts, r) == any(
        segment_hits_rect(*a, *b, r) for a, b in zip(pts, pts[1:], strict=False)
    )


def test_polyline_empty_does_not_hit():
    """An empty polyline touches nothing."""
    assert polyline_hits_rect([], Rect(0.0, 0.0, 4.0, 4.0)) is False


@given(st.lists(points(), min_size=1, max_size=6))
def test_polyline_length_equals_shapely(pts):
    """polyline_length is the shapely length (0 for a single point)."""
    expected = 0.0 if len(pts) == 1 else LineString(pts).length
    assert polyline_length(pts) == pytest.approx(expected, abs=1e-9)


# --- angles -----------------------------------------------------------------------------------


@given(st.floats(-1e3, 1e3, allow_nan=False))
def test_wrap_angle_range(a):
    """wrap_angle lands in [-pi, pi)."""
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi


@given(st.floats(-1e3, 1e3, allow_nan=False))
@example(math.pi)
@example(-math.pi)
@example(3 * math.pi)
def test_wrap_angle_is_equivalent_mod_2pi(a):
    """wrap_angle(a) differs from a by a whole number of turns."""
    turns = (a - wrap_angle(a)) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-9)


@given(angles())
def test_wrap_angle_fixes_principal_range(a):
    """Angles already in [-pi, pi] come back as the same direction (pi may become -pi)."""
    assert abs(math.remainder(wrap_angle(a) - a, 2 * math.pi)) < 1e-12
    if -3.0 <= a <= 3.0:  # away from the seam the value itself is kept
        assert wrap_angle(a) == pytest.approx(a, abs=1e-12)


@given(st.floats(-1e3, 1e3, allow_nan=False))
def test_wrap_angle_idempotent(a):
    """Wrapping twice is wrapping once."""
    assert wrap_angle(wrap_angle(a)) == pytest.approx(wrap_angle(a), abs=1e-12)


@pytest.mark.parametrize(
    "a, w", [(math.pi, -math.pi), (-math.pi, -math.pi), (2 * math.pi, 0.0), (0.0, 0.0)]
)
def test_wrap_angle_examples(a, w):
    """pi and -pi both map to -pi (half-open range), a full turn to 0."""
    assert wrap_angle(a) == pytest.approx(w, abs=1e-15)


def test_wrap_angle_upper_end_is_open():
    """The documented range is half-open: the float just below -pi must not wrap to +pi."""
    a = math.nextafter(-math.pi, -math.inf)
    assert wrap_angle(a) < math.pi


# --- Rect constructors ------------------------------------------------------------------------


@given(points(), st.floats(0.01, 4.0), st.floats(0.01, 4.0))
def test_rect_centered(c, length, width):
    """Rect.centered has the given centre, length along x and width along y."""
    r = Rect.centered(c[0], c[1], length, width)
    assert (r.xmin + r.xmax) / 2 == pytest.approx(c[0], abs=1e-12)
    assert (r.ymin + r.ymax) / 2 == pytest.approx(c[1], abs=1e-12)
    assert r.xmax - r.xmin == pytest.approx(length, abs=1e-12)
    assert r.ymax - r.ymin == pytest.approx(width, abs=1e-12)
    assert inside(c[0], c[1], r)


def test_rect_centered_paper_zone():
    """The S1 aisle: centre (2, 2), 3 m long, 1 m wide."""
    assert Rect.centered(2.0, 2.0, 3.0, 1.0) == Rect(0.5, 1.5, 3.5, 2.5)


@given(rects(), st.one_of(st.just(0.0), st.floats(1e-6, 1.0)))
def test_rect_inflated_is_square_buffer(r, m):
    """inflated(m) moves every side out by m: shapely's mitred buffer of the box."""
    inf = r.inflated(m)
    assert inf == (r.xmin - m, r.ymin - m, r.xmax + m, r.ymax + m)
    expected = box(*r).buffer(m, join_style="mitre").bounds if m > 0 else tuple(r)
    assert tuple(inf) == pytest.approx(expected, abs=1e-9)


@st.composite
def _rect_margin_and_point_near(draw):
    r, m = draw(rects()), draw(st.floats(0.01, 1.0))
    u, v = draw(st.floats(0.0, 1.0)), draw(st.floats(0.0, 1.0))
    p = (r.xmin - m + u * (r.xmax - r.xmin + 2 * m), r.ymin - m + v * (r.ymax - r.ymin + 2 * m))
    return r, m, p


@given(_rect_margin_and_point_near())
def test_rect_inflated_covers_points_within_margin(rmp):
    """Every point within distance m of the rectangle is inside the inflated one."""
    r, m, p = rmp
    assume(distance_to_rect(*p, r) < m - 1e-9)
    assert inside(*p, r.inflated(m))


@given(rects())
def test_rect_inflated_zero_is_identity(r):
    """inflated(0) is the same rectangle and still a Rect."""
    assert r.inflated(0.0) == r
    assert isinstance(r.inflated(0.0), Rect)


@given(coords(), coords(), rects())
def test_distance_matches_signed_distance_outside(x, y, r):
    """distance_to_rect is max(signed_distance, 0)."""
    assert distance_to_rect(x, y, r) == pytest.approx(max(signed_distance(x, y, r), 0.0), abs=1e-12)


@given(
    st.lists(points(), min_size=1, max_size=15),
    rects(),
    st.sampled_from([0.0, 1e-12]),
    st.sampled_from([None, 0.0, 1e-13]),
)
def test_enters_box_is_the_first_sample_deeper_inside(samples, r, margin, start_override):
    """enters_box = the first k with signed distance < 0 and < s0 − margin (its definition)."""
    start = samples[0]
    s0 = signed_distance(*start, r) if start_override is None else start_override
    track = Track(tuple(p[0] for p in samples), tuple(p[1] for p in samples), (0.0,) * len(samples))
    expected = next(
        (
            k
            for k, (x, y) in enumerate(samples)
            if signed_distance(x, y, r) < 0.0 and signed_distance(x, y, r) < s0 - margin
        ),
        None,
    )
    assert enters_box(track, r, s0, margin) == expected


@given(st.floats(allow_nan=False), st.floats(-5, 0), st.floats(0, 5))
def test_clip_is_min_of_max(x, lo, hi):
    """clip(x, lo, hi) == min(max(x, lo), hi), signed zeros included."""
    got, want = clip(x, lo, hi), min(max(x, lo), hi)
    assert got == want and math.copysign(1, got) == math.copysign(1, want)
