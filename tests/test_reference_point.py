"""Reference point prediction (Sec. II.A): on the route, off it, at corners, at the end."""

import math

import numpy as np
import pytest

from noeflight.guidance.reference_point import (
    point_at,
    project_on_route,
    reference_point,
    route_arc_lengths,
    route_array,
)

STRAIGHT = [(0.0, 0.0), (400.0, 0.0)]
CORNER = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]
D = 30.0  # look-ahead distance (nominal speed x a few seconds)
FAR = 25.0


def test_on_route_point_is_lookahead_ahead_of_projection():
    ref = reference_point(STRAIGHT, (100.0, 5.0), D, FAR)
    assert ref.point_ne == pytest.approx((130.0, 0.0))
    assert ref.progress_m == pytest.approx(100.0)
    assert ref.cross_track_m == pytest.approx(5.0)
    assert not ref.leading_back


def test_corner_distance_is_arc_length_along_the_route():
    # 10 m before the corner, 30 m of route ahead: 10 m to the corner, then 20 m east.
    ref = reference_point(CORNER, (90.0, 0.0), D, FAR)
    assert ref.point_ne == pytest.approx((100.0, 20.0))
    # After the corner, on the second leg.
    ref = reference_point(CORNER, (101.0, 40.0), D, FAR)
    assert ref.point_ne == pytest.approx((100.0, 70.0))


def test_end_of_route_stops_at_last_waypoint():
    assert reference_point(STRAIGHT, (390.0, 0.0), D, FAR).point_ne == pytest.approx((400.0, 0.0))
    # Past the end: still the last waypoint.
    assert reference_point(STRAIGHT, (420.0, 3.0), D, FAR).point_ne == pytest.approx((400.0, 0.0))


def test_far_off_route_point_lies_between_helicopter_and_route():
    p = (100.0, 60.0)
    ref = reference_point(STRAIGHT, p, D, FAR)
    # Hand computation: on-route point (130, 0), 67.08 m away; lead distance
    # sqrt(25^2 + 30^2) = 39.05 m along that line from the helicopter.
    f = math.hypot(FAR, D) / math.hypot(30.0, 60.0)
    assert ref.leading_back
    assert ref.point_ne == pytest.approx((100.0 + 30.0 * f, 60.0 - 60.0 * f))
    n, e = ref.point_ne
    assert 0.0 < e < 60.0  # between the helicopter and the route (east = cross-track)
    assert math.hypot(n - p[0], e - p[1]) == pytest.approx(math.hypot(FAR, D))


def test_continuous_at_the_far_threshold_on_a_straight_leg():
    inside = reference_point(STRAIGHT, (100.0, FAR - 1e-6), D, FAR).point_ne
    outside = reference_point(STRAIGHT, (100.0, FAR + 1e-6), D, FAR).point_ne
    assert inside == pytest.approx(outside, abs=1e-4)


def test_progress_floor_keeps_a_doubling_back_route_from_jumping_back():
    hairpin = [(0.0, 0.0), (200.0, 0.0), (200.0, 20.0), (0.0, 20.0)]
    # At (50, 12) the return leg (8 m) is nearer than the first leg (12 m). Without a progress
    # window the projection jumps to the return leg; with [40, 140] it stays on the first.
    free = reference_point(hairpin, (50.0, 12.0), D, FAR)
    held = reference_point(hairpin, (50.0, 12.0), D, FAR, s_min=40.0, window_m=100.0)
    assert free.progress_m > 200.0  # on the return leg
    assert held.progress_m == pytest.approx(50.0)
    assert held.point_ne == pytest.approx((80.0, 0.0))


def test_progress_floor_keeps_the_point_from_running_back():
    # The helicopter is pushed back to 60 m after having progressed to 80 m.
    ref = reference_point(STRAIGHT, (60.0, 0.0), D, FAR, s_min=80.0, window_m=100.0)
    assert ref.progress_m == pytest.approx(80.0)
    assert ref.point_ne == pytest.approx((110.0, 0.0))


def _numpy_projection(route_w, s_cum, p, s_min, s_max):
    """The numpy form project_on_route had before it was compiled: the reference."""
    s_min = min(max(s_min, 0.0), float(s_cum[-1]))
    s_max = max(s_max, s_min)
    a, d, seg_len = route_w[:-1], np.diff(route_w, axis=0), np.diff(s_cum)
    t_min = np.clip((s_min - s_cum[:-1]) / seg_len, 0.0, 1.0)
    t_max = np.clip((s_max - s_cum[:-1]) / seg_len, 0.0, 1.0)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / seg_len**2, t_min, t_max)
    q = a + t[:, None] * d
    dist = np.hypot(*(p - q).T)
    dist = np.where((s_cum[1:] >= s_min) & (s_cum[:-1] <= s_max), dist, np.inf)
    k = int(np.argmin(dist))
    return float(s_cum[k] + t[k] * seg_len[k]), q[k], float(dist[k])


def test_compiled_projection_and_point_at_equal_the_numpy_forms_bit_for_bit():
    rng = np.random.default_rng(7)
    for trial in range(3000):
        w = route_array(rng.normal(0.0, 300.0, (int(rng.integers(2, 8)), 2)).round(trial % 3))
        if len(w) < 2:
            continue
        s_cum = route_arc_lengths(w)
        p = rng.normal(0.0, 300.0, 2)
        s_min = rng.uniform(-50.0, s_cum[-1] + 50.0)
        s_max = s_min + (math.inf if trial % 4 == 0 else rng.uniform(0.0, 500.0))
        s, q, dist = project_on_route(w, s_cum, p, s_min, s_max)
        s0, q0, dist0 = _numpy_projection(w, s_cum, p, s_min, s_max)
        assert (s, dist) == (s0, dist0) and np.array_equal(q, q0)
        s = float(rng.uniform(-20.0, s_cum[-1] + 20.0)) if trial % 5 else float(s_cum[1])
        if s <= 0.0 or s >= s_cum[-1]:
            want = w[0] if s <= 0.0 else w[-1]
        else:
            k = int(np.searchsorted(s_cum, s, side="right")) - 1
            want = w[k] + (s - s_cum[k]) / (s_cum[k + 1] - s_cum[k]) * (w[k + 1] - w[k])
        assert np.array_equal(point_at(w, s_cum, s), want)
