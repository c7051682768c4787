"""2D range map (Sec. II.A) on synthetic databases: known boxes, slopes, a pole."""

import math
from dataclasses import replace

import numpy as np
import pytest

from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.range_map import compute_range_map
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.params import DatabaseParams

P = GuidanceParams()
HALF_DIAG = math.sqrt(2.0)  # of a 2 m cell: the map may be this much nearer than the truth


def db_of(height, prior=None):
    """The real database with every cell seen at ``height(n, e)`` (cell centres at odd m), on
    the prior ``prior(n, e)`` (default: flat ground at 0, so that everything standing on it
    was sensed)."""
    prior = prior if prior is not None else (lambda n, e: np.zeros(np.broadcast(n, e).shape))
    db = InertialDatabase(
        lambda n, e: prior(np.asarray(n), np.asarray(e)), (0.0, 0.0), DatabaseParams()
    )
    n_c, e_c = db.cell_centers()
    nn, ee = np.meshgrid(n_c, e_c, indexing="ij")
    db.heights[:] = np.asarray(height(nn, ee), dtype=float).astype(np.float32)
    db.seen[:] = True
    return db


def box(n0, n1, e0, e1, top):
    return lambda n, e: np.where((n >= n0) & (n < n1) & (e >= e0) & (e < e1), top, 0.0)


def ranges_at(rmap, bearings_deg):
    return np.array([rmap.range_m[rmap.bin_of(math.radians(b))] for b in bearings_deg])


def test_box_ahead_gives_its_range_at_its_azimuths_and_nothing_elsewhere():
    rmap = compute_range_map(db_of(box(50, 60, -10, 10, 10.0)), (0.0, 0.0), 0.0, P)
    az = np.arange(-10, 11)
    truth = 50.0 / np.cos(np.radians(az))  # the front face, north = 50
    got = ranges_at(rmap, az)
    assert np.all(got <= truth + 1e-9)  # never farther than the obstacle
    assert np.all(got >= truth - HALF_DIAG - 0.6)
    # The face spans +-11.3 deg; beyond the cells' angular extent there is nothing.
    outside = [b for b in range(-180, 180) if abs(b) >= 14]
    assert np.all(ranges_at(rmap, outside) == P.range_map_max_m)


def test_box_to_the_east_with_heading_north():
    # Box 80..90 m east, 6 m wide, 12 m tall; the map is about the heading but holds all round.
    rmap = compute_range_map(db_of(box(-4, 2, 80, 90, 12.0)), (0.0, 0.0), 0.0, P)
    got = ranges_at(rmap, [89, 90, 91])
    truth = 80.0 / np.cos(np.radians([1.0, 0.0, 1.0]))
    assert np.all(got <= truth + 1e-9)
    assert np.all(got >= truth - HALF_DIAG - 0.6)
    assert ranges_at(rmap, [0])[0] == P.range_map_max_m


def test_slope_below_threshold_is_not_an_obstacle():
    # 0.2 rise per metre: 2 m over the 10 m window, below the 3 m rise (the "hills" slopes).
    slope = lambda n, e: 0.2 * n + 0.1 * e  # noqa: E731
    rmap = compute_range_map(db_of(slope), (0.0, 0.0), 0.0, P)
    assert np.all(rmap.range_m == P.range_map_max_m)


def test_steep_terrain_on_the_prior_is_not_an_obstacle():
    # "Terrain is not an obstacle": a 0.66 slope rises 6.6 m over the 10 m window (an
    # obstacle by the window test alone), but it lies on the prior terrain; a 10 m box on it
    # stands above the prior and is found.
    slope = lambda n, e: 0.66 * n  # noqa: E731
    rmap = compute_range_map(db_of(slope, prior=slope), (0.0, 0.0), 0.0, P)
    assert np.all(rmap.range_m == P.range_map_max_m)
    literal = compute_range_map(
        db_of(slope, prior=slope), (0.0, 0.0), 0.0, replace(P, obstacle_above_prior=False)
    )
    assert literal.range_m[literal.bin_of(0.0)] < 20.0  # the window test alone blocks it
    tree = lambda n, e: slope(n, e) + box(50, 54, -2, 2, 10.0)(n, e)  # noqa: E731
    rmap = compute_range_map(db_of(tree, prior=slope), (0.0, 0.0), 0.0, P)
    assert 50.0 - HALF_DIAG - 0.6 <= rmap.range_m[rmap.bin_of(0.0)] <= 50.0


def test_cells_never_looked_at_block_from_the_blind_radius_on():
    # "Unknown is not free": a database that has seen only a 60 deg cone ahead (and
    # the body's own footprint) is blocked elsewhere at the first unseen cell, from
    # unknown_blind_m on; nearer, the safety layer answers for the body.
    db = db_of(lambda n, e: np.zeros(np.broadcast(n, e).shape))
    n_c, e_c = db.cell_centers()
    nn, ee = np.meshgrid(n_c, e_c, indexing="ij")
    cone = (nn > 0.0) & (np.abs(np.degrees(np.arctan2(ee, nn))) <= 30.0)
    db.seen[:] = cone
    rmap = compute_range_map(db, (0.0, 0.0), 0.0, P)
    assert rmap.range_m[rmap.bin_of(0.0)] == P.range_map_max_m  # inside the cone: free
    side = rmap.range_m[rmap.bin_of(math.radians(90.0))]
    assert P.unknown_blind_m - HALF_DIAG <= side <= P.unknown_blind_m + 1.0
    assert np.all(rmap.obstacle_m == P.range_map_max_m)  # no obstacle: only unknown
    # a cell looked over by a ray (a finite ceiling) is known
    db.ceiling[:] = np.where(cone, np.inf, 0.5).astype(np.float32)
    assert np.all(compute_range_map(db, (0.0, 0.0), 0.0, P).range_m == P.range_map_max_m)
    off = replace(P, unknown_is_blocked=False)
    assert compute_range_map(db_of(lambda n, e: 0 * n), (0.0, 0.0), 0.0, off).unknown_m is None


def test_box_on_a_slope_is_found_relative_to_the_slope():
    slope = lambda n, e: 0.2 * n  # noqa: E731
    on_slope = lambda n, e: slope(n, e) + box(50, 60, -10, 10, 10.0)(n, e)  # noqa: E731
    flat = compute_range_map(db_of(box(50, 60, -10, 10, 10.0)), (0.0, 0.0), 0.0, P)
    hill = compute_range_map(db_of(on_slope), (0.0, 0.0), 0.0, P)
    np.testing.assert_array_equal(hill.range_m, flat.range_m)


def test_steep_ramp_becomes_an_obstacle_where_the_rise_exceeds_the_threshold():
    # Ramp of 0.4 from north 40: cell centres (odd metres) at 47 rise 2.8 m over the ground
    # 10 m before them, at 49 rise 3.6 m > 3 m: the first obstacle cell is centred at (49, +-1),
    # range sqrt(49^2 + 1) - half-diagonal.
    rmap = compute_range_map(db_of(lambda n, e: 0.4 * np.maximum(n - 40.0, 0.0)), (0, 0), 0.0, P)
    assert ranges_at(rmap, [0])[0] == pytest.approx(math.hypot(49.0, 1.0) - HALF_DIAG, abs=1e-9)


def test_low_wall_below_rise_is_not_an_obstacle_and_a_taller_one_is():
    low = compute_range_map(db_of(box(30, 32, -20, 20, 2.9)), (0.0, 0.0), 0.0, P)
    tall = compute_range_map(db_of(box(30, 32, -20, 20, 3.1)), (0.0, 0.0), 0.0, P)
    assert np.all(low.range_m == P.range_map_max_m)
    assert ranges_at(tall, [0])[0] == pytest.approx(math.hypot(31.0, 1.0) - HALF_DIAG)


def test_single_cell_pole_is_never_missed():
    # One 2 m cell, 10 m tall, at ~104 m: narrower than 1 deg seen from there (1.1 deg).
    pole = box(100, 102, 30, 32, 10.0)
    rmap = compute_range_map(db_of(pole), (0.0, 0.0), 0.0, P)
    hit = np.nonzero(rmap.range_m < P.range_map_max_m)[0]
    assert len(hit) >= 1
    r = math.hypot(101.0, 31.0) - HALF_DIAG
    assert rmap.range_m[hit] == pytest.approx(np.full(len(hit), r))
    b = math.degrees(math.atan2(31.0, 101.0))
    assert np.all(np.abs(np.degrees(rmap.bearing_rad[hit]) - b) <= 1.5)


def test_partial_sector_layout_and_heading():
    p = replace(P, range_map_sector_deg=200.0)
    rmap = compute_range_map(db_of(box(50, 60, -10, 10, 10.0)), (0.0, 0.0), math.pi / 2, p)
    assert rmap.n == 201 and not rmap.full_circle
    assert math.degrees(rmap.bearing_rad[0]) == pytest.approx(-10.0)
    assert math.degrees(rmap.bearing_rad[-1]) == pytest.approx(-170.0)  # 190 deg, wrapped
    # The box at bearing 0 is 90 deg left of the east heading: inside the 200 deg sector.
    assert ranges_at(rmap, [0])[0] <= 50.0
    assert rmap.bin_of(math.radians(-100.0)) is None  # behind, outside the sector


def test_same_input_same_map_bit_for_bit():
    db = db_of(box(50, 60, -10, 10, 10.0))
    a = compute_range_map(db, (1.3, -0.7), 0.2, P)
    b = compute_range_map(db, (1.3, -0.7), 0.2, P)
    np.testing.assert_array_equal(a.range_m, b.range_m)
