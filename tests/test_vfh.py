"""VFH+ baseline: certainty, histogram, hysteresis, turn mask, valleys and the cost function,
on synthetic databases and histograms whose answers are worked out by hand."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from noeflight.control.command import PathCommand
from noeflight.control.params import AutopilotParams
from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.vfh import (
    G_MPS2,
    VfhGuidance,
    VfhParams,
    VfhPlus,
    binary_histogram,
    candidates,
    choose,
    masked_histogram,
    primary_histogram,
    turn_limits,
    valleys,
    window_cells,
)
from noeflight.vehicle.geometry import BodyShape

VP = VfhParams()  # 72 sectors of 5 deg, s_max 40 deg (8 sectors), mu = 5, 2, 2
K = VP.n_sectors
RISE_MIN = GuidanceParams().obstacle_rise_m  # 3 m
CELL = 2.0
N = 100  # 200 m square test databases
P_NE = (100.0, 100.0)  # the helicopter at the centre (a cell corner)
ENLARGE = 8.0  # r_rs of the tests: half-width 5 m + margin 3 m
LAT = G_MPS2 * math.tan(math.radians(30.0))


def flat_db():
    return SimpleNamespace(heights=np.zeros((N, N), np.float32), origin_ne=(0.0, 0.0), cell_m=CELL)


def put(db, n, e, h):
    """Raise the cell containing (n, e) to height h."""
    db.heights[int(n // CELL), int(e // CELL)] = h


def blocked_at(*sectors):
    b = np.zeros(K, dtype=bool)
    b[list(sectors)] = True
    return b


def test_certainty_ramps_with_rise_over_local_ground_and_ignores_slopes():
    db = flat_db()
    put(db, 121, 101, 10.0)  # rise 10 m: certain
    put(db, 101, 121, 4.0)  # rise 4 m: (4 - 3) / (5 - 3) = 0.5
    put(db, 81, 101, 2.9)  # below the 3 m rise: nothing
    dn, de, c = window_cells(db.heights, db.origin_ne, CELL, P_NE, VP, RISE_MIN)
    got = sorted(zip(dn.tolist(), de.tolist(), c.tolist(), strict=True))
    assert got == [(1.0, 21.0, 0.5), (21.0, 1.0, 1.0)]  # cell centres 101 / 121
    # A smooth slope of 0.25 rises 2.5 m over the 10 m ground window: no obstacle.
    slope = flat_db()
    slope.heights[:] = (0.25 * CELL * np.arange(N))[:, None]
    assert len(window_cells(slope.heights, (0.0, 0.0), CELL, P_NE, VP, RISE_MIN)[0]) == 0


def test_cells_outside_the_active_window_do_not_count():
    db = flat_db()
    put(db, 100 + 51, 101, 10.0)  # 52 m away, window 50 m
    assert len(window_cells(db.heights, db.origin_ne, CELL, P_NE, VP, RISE_MIN)[0]) == 0


def test_primary_histogram_of_one_cell_by_hand():
    # One certain cell 20 m north. m = c^2 (a - b d^2), a = 4, b = 3 / 50^2: 4 - 0.48 = 3.52.
    # Enlarged by 10 m: gamma = asin(10/20) = 30 deg; sectors whose 5 deg extent overlaps
    # [-30, 30] deg: centres within 32.5 deg, i.e. 0, 5, ... 30 and 330, ... 355 (13 sectors).
    H = primary_histogram(np.array([20.0]), np.array([0.0]), np.array([1.0]), VP, 10.0)
    expect = np.zeros(K)
    expect[list(range(0, 7)) + list(range(66, 72))] = 3.52
    np.testing.assert_allclose(H, expect, rtol=1e-12, atol=1e-12)
    # Certainty 0.5 scales by 0.25; two cells add.
    H2 = primary_histogram(
        np.array([20.0, 20.0]), np.array([0.0, 0.0]), np.array([0.5, 1.0]), VP, 10.0
    )
    np.testing.assert_allclose(H2, expect * 1.25)


def test_a_cell_inside_the_enlargement_blocks_half_the_circle():
    # d = 4 m < r_rs = 8 m: gamma = 90 deg, a cell due east blocks bearings within 92.5 deg.
    H = primary_histogram(np.array([0.0]), np.array([4.0]), np.array([1.0]), VP, ENLARGE)
    bearings = np.arange(K) * 5.0
    np.testing.assert_array_equal(H > 0, np.abs(bearings - 90.0) <= 92.5)


def test_binary_histogram_hysteresis():
    H = np.array([0.2, 0.5, 1.0, 0.5])
    prev = np.array([True, True, False, False])
    np.testing.assert_array_equal(binary_histogram(H, prev, VP), [False, True, True, False])
    np.testing.assert_array_equal(binary_histogram(H, None, VP), [False, False, True, False])


def test_valleys_are_circular_runs():
    assert valleys(np.zeros(K, bool)) == [(0, K)]
    assert valleys(np.ones(K, bool)) == []
    b = blocked_at(70, 71, 0, 1, 2, 3, 30)
    assert valleys(b) == [(4, 26), (31, 39)]
    b = blocked_at(*range(10, 60))  # the free run wraps through north
    assert valleys(b) == [(60, 22)]


def test_obstacle_ahead_picks_the_nearer_free_valley_toward_the_target():
    # Blocked 350..15 deg (sectors 70..3), target and track north. The free run is 4..69:
    # candidates 4 sectors inside its edges (17.5 and 347.5 deg): 37.5 deg and 327.5 deg.
    b = blocked_at(70, 71, 0, 1, 2, 3)
    cands = candidates(b, 0.0, VP)
    np.testing.assert_allclose(np.degrees(cands), [37.5, -32.5])
    # g = 9 x deviation for both (mu1 + mu2 + mu3, all from north): the left one is nearer.
    assert math.degrees(choose(cands, 0.0, 0.0, None, VP)) == pytest.approx(-32.5)


def test_the_target_is_a_candidate_when_it_is_well_inside_a_wide_valley():
    b = blocked_at(*range(20, 40))  # blocked 100..195 deg, free 200..95 deg
    cands = candidates(b, math.radians(30.0), VP)
    np.testing.assert_allclose(np.degrees(cands), [-142.5, 77.5, 30.0])
    assert math.degrees(choose(cands, math.radians(30.0), 0.0, None, VP)) == pytest.approx(30.0)
    # Near a border (less than s_max/2 inside) it is not: the border candidate is taken.
    cands = candidates(b, math.radians(90.0), VP)
    np.testing.assert_allclose(np.degrees(cands), [-142.5, 77.5])


def test_a_narrow_valley_gives_its_centre():
    b = np.ones(K, bool)
    b[10:13] = False  # 50, 55, 60 deg: narrower than 8 sectors
    assert np.degrees(candidates(b, 0.0, VP)) == pytest.approx([55.0])
    assert candidates(np.ones(K, bool), 0.0, VP) == []


def test_the_previous_direction_breaks_a_symmetric_choice():
    # Blocked -15..15 deg symmetric about the target: candidates +-37.5 deg cost the same
    # for target and track; the previous direction decides (mu3).
    b = blocked_at(69, 70, 71, 0, 1, 2, 3)
    cands = candidates(b, 0.0, VP)
    np.testing.assert_allclose(sorted(np.degrees(cands)), [-37.5, 37.5])
    right, left = math.radians(37.5), math.radians(-37.5)
    assert choose(cands, 0.0, 0.0, right, VP) == pytest.approx(right)
    assert choose(cands, 0.0, 0.0, left, VP) == pytest.approx(left)


def test_turn_mask_by_hand():
    # v = 10 m/s, g tan 30 deg = 5.662 m/s^2: r = 100 / 5.662 = 17.66 m; right circle centre
    # (0, 17.66). A cell at (10, 20) is 10.27 m from it (< r + 8): right turns end at its
    # bearing atan2(20, 10) = 63.43 deg. A cell at (10, -45) is 29.1 m from the left centre
    # (0, -17.66) (> 25.66): no left limit.
    r = 100.0 / LAT
    dn, de, c = np.array([10.0, 10.0]), np.array([20.0, -45.0]), np.array([1.0, 1.0])
    left, right = turn_limits(dn, de, c, 0.0, r, ENLARGE, VP)
    assert left == -math.pi
    assert math.degrees(right) == pytest.approx(63.4349, abs=1e-3)
    m = masked_histogram(np.zeros(K, bool), 0.0, left, right)
    bearings = np.arange(K) * 5.0
    rel = (bearings + 180.0) % 360.0 - 180.0
    np.testing.assert_array_equal(m, rel > 63.4349)
    # At hover the helicopter turns on the spot: nothing is masked.
    assert turn_limits(dn, de, c, 0.0, 0.0, ENLARGE, VP) == (-math.pi, math.pi)


def wall(db, n, e_from, e_to, h=12.0):
    """Cells covering east [e_from, e_to) in the row containing n."""
    for e in np.arange(e_from, e_to - 1e-9, CELL):
        put(db, n, e, h)


def test_database_wall_ahead_turns_to_its_shorter_side():
    # A wall 20 m ahead from 6 m left to 16 m right of the track: around its left end.
    db = flat_db()
    wall(db, 121, 100 - 6, 100 + 16)
    av = VfhPlus(VP, RISE_MIN, ENLARGE, LAT)
    dec = av.update(db, P_NE, 0.0, 0.0, 0.0)
    assert dec.mode == "turn_left"
    assert -math.pi / 2 < dec.direction_rad < 0.0
    k = int(round((dec.direction_rad % (2 * math.pi)) / math.radians(VP.sector_deg))) % K
    assert not dec.masked[k] and dec.blocked[0]
    # Beyond its left end by the enlargement: edge at 6 m left, 20 m ahead -> the direction is
    # left of atan2(-6, 20) - asin(8 / 20.9) = -16.7 - 22.5 deg.
    assert math.degrees(dec.direction_rad) < -16.7 - 22.5
    # Mirror image: around the right end.
    db2 = flat_db()
    wall(db2, 121, 100 - 16, 100 + 6)
    dec2 = VfhPlus(VP, RISE_MIN, ENLARGE, LAT).update(db2, P_NE, 0.0, 0.0, 0.0)
    assert dec2.mode == "turn_right"
    assert dec2.direction_rad == pytest.approx(-dec.direction_rad, abs=1e-9)


def test_hysteresis_keeps_the_previous_choice_on_the_database():
    db = flat_db()
    wall(db, 121, 100 - 10, 100 + 10)  # symmetric about the track
    for prev, sign in ((math.radians(40.0), 1.0), (math.radians(-40.0), -1.0)):
        av = VfhPlus(VP, RISE_MIN, ENLARGE, LAT)
        av.previous_rad = prev
        d1 = av.update(db, P_NE, 0.0, 0.0, 0.0)
        assert math.copysign(1.0, d1.direction_rad) == sign
        d2 = av.update(db, P_NE, 0.0, 0.0, 0.0)  # and it stays there
        assert d2.direction_rad == d1.direction_rad
    # A sector between the thresholds stays as it was: fade the wall to a rise that gives a
    # magnitude between 0.3 and 0.9 in the sector straight ahead, after it was blocked.
    av = VfhPlus(VP, RISE_MIN, ENLARGE, LAT)
    av.update(db, P_NE, 0.0, 0.0, 0.0)
    assert av.binary[0]
    faint = flat_db()
    put(faint, 101 + 40, 101, RISE_MIN + 0.55 * (VP.rise_full_m - RISE_MIN))  # 41 m: c = 0.55
    H = av.update(faint, P_NE, 0.0, 0.0, 0.0).primary
    assert VP.threshold_low < H[0] < VP.threshold_high
    assert av.binary[0]  # still blocked
    fresh = VfhPlus(VP, RISE_MIN, ENLARGE, LAT)
    assert not fresh.update(faint, P_NE, 0.0, 0.0, 0.0).blocked[0]  # never was: stays free


def test_nothing_in_the_window_flies_at_the_target():
    dec = VfhPlus(VP, RISE_MIN, ENLARGE, LAT).update(flat_db(), P_NE, 0.0, 5.0, 0.3)
    assert dec.mode == "direct" and dec.direction_rad == pytest.approx(0.3)


def test_vfh_guidance_gives_the_paper_guidance_output():
    body = BodyShape(
        rotor_center_B=(0.0, 0.0, -2.0),
        rotor_radius_m=5.0,
        rotor_half_thickness_m=0.2,
        fuselage_a_B=(3.0, 0.0, 0.0),
        fuselage_b_B=(-8.0, 0.0, 0.0),
        fuselage_radius_m=1.0,
        skid_below_cg_m=1.5,
    )
    db = flat_db()
    wall(db, 121, 100 - 6, 100 + 16)
    g = VfhGuidance(
        GuidanceParams(law="vfh"),
        body,
        [(0.0, 100.0), (200.0, 100.0)],
        7.7,
        3.0,
        autopilot=AutopilotParams(),
    )
    p_W = np.array([100.0, 100.0, -4.5])
    out = g.update(p_W, np.array([0.0, 0.0, 0.0]), 0.0, db)
    assert isinstance(out.command, PathCommand)
    assert out.mode == "turn_left"
    dn = out.command.end_ne[0] - 100.0
    de = out.command.end_ne[1] - 100.0
    assert math.atan2(de, dn) == pytest.approx(g.last_decision.direction_rad)
    assert 0.0 <= out.command.speed_mps <= 7.7
    assert [k for k, _ in out.events] == ["turn_left"]
    assert out.reference_ne == pytest.approx(
        (100.0 + 7.7 * GuidanceParams().reference_lookahead_s, 100.0)
    )


def test_the_scenarios_bank_limit_sets_the_vfh_turn_radius():
    # a bug once: VfhGuidance built its own AutopilotParams(), so autopilot.phi_max_deg of
    # the scenario never reached the VFH+ baseline's turning circles
    import math as _m

    from noeflight.scenario import load_scenario as _load
    from noeflight.sim.loop import fly as _fly
    from noeflight.sim.loop import prepare as _prepare

    law = [("guidance.law", "vfh")]
    s30 = _prepare(_load("fig7", law), sensor_threads=1)
    s15 = _prepare(_load("fig7", [*law, ("autopilot.phi_max_deg", 15.0)]), sensor_threads=1)
    g = 9.80665
    assert s30.guidance._avoider.lat_accel_mps2 == pytest.approx(
        g * _m.tan(_m.radians(30.0)), rel=1e-3
    )
    assert s15.guidance._avoider.lat_accel_mps2 == pytest.approx(
        g * _m.tan(_m.radians(15.0)), rel=1e-3
    )
    a = _fly(_load("fig7", law), sensor_threads=1)
    b = _fly(_load("fig7", [*law, ("autopilot.phi_max_deg", 15.0)]), sensor_threads=1)
    assert not a.log.to_pandas().equals(b.log.to_pandas())
