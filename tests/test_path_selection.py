"""2D path selection (Fig. 3) on synthetic range maps: every branch and the tie-breaks."""

import math

import numpy as np
import pytest

from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.path_selection import (
    PathSelector,
    Selection,
    corridor_free_length,
    corridor_is_clear,
    select_path,
    turning_candidates,
)
from noeflight.guidance.range_map import RangeMap

P = GuidanceParams()
HALF = 6.7  # body half-width (AH-1S rotor radius)
W = HALF + P.safety_margin_m  # corridor half-width, 9.7 m
ORIGIN = (0.0, 0.0)
REF = (30.0, 0.0)  # reference point due north


def rmap_with(*arcs, psi=0.0):
    """A full-circle map (1 deg bins) with obstacles: (from_deg, to_deg, range) inclusive."""
    m = RangeMap.clear(psi, P)
    r = m.range_m.copy()
    for a, b, rng in arcs:
        for d in range(a, b + 1):
            r[m.bin_of(math.radians(d))] = rng
    return RangeMap(m.bearing_rad, r, m.max_range_m, m.step_rad, m.full_circle)


def seg_dist(pt, a, b):
    pt, a, b = (np.asarray(x, float) for x in (pt, a, b))
    t = np.clip(np.dot(pt - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.hypot(*(pt - (a + t * (b - a)))))


# ---------------------------------------------------------------- corridor ("clear path")
def test_corridor_end_cap_reaches_length_plus_half_width():
    m = rmap_with((0, 0, 20.0))
    assert corridor_is_clear(m, 0.0, 10.0, W)  # reaches 19.7 m
    assert not corridor_is_clear(m, 0.0, 10.4, W)  # reaches 20.1 m


def test_corridor_side_uses_half_width_plus_margin():
    # At 45 deg: cross-track = along = r / sqrt(2).
    assert not corridor_is_clear(rmap_with((45, 45, 13.0)), 0.0, 30.0, W)  # 9.19 < 9.7
    assert corridor_is_clear(rmap_with((45, 45, 14.0)), 0.0, 30.0, W)  # 9.90 > 9.7
    # Abeam or behind never blocks: the helicopter is already past it.
    assert corridor_is_clear(rmap_with((90, 90, 5.0), (180, 180, 1.0)), 0.0, 30.0, W)


def test_free_length_is_where_the_half_width_disc_first_touches():
    assert corridor_free_length(rmap_with((0, 0, 50.0)), 0.0, W) == pytest.approx(50.0 - W)
    along, cross = 50.0 * math.cos(math.radians(10)), 50.0 * math.sin(math.radians(10))
    expect = along - math.sqrt(W**2 - cross**2)
    assert corridor_free_length(rmap_with((10, 10, 50.0)), 0.0, W) == pytest.approx(expect)
    assert corridor_free_length(rmap_with(), 0.0, W) == P.range_map_max_m


# ---------------------------------------------------------------- Fig. 3 branches
def test_direct_when_clear():
    # 50 deg at 15 m: 11.5 m to the side, outside the 9.7 m half-width.
    sel = select_path(rmap_with((50, 70, 15.0)), ORIGIN, REF, 0.0, 0.0, None, HALF, P)
    assert sel.mode == "direct" and sel.end_ne == REF and sel.bearing_rad == 0.0


def test_turning_point_passes_the_edge_at_half_width_plus_margin():
    m = rmap_with((-10, 14, 20.0))  # a wall across the direct path
    left, right = turning_candidates(m, ORIGIN, 0.0, W, P)
    tl, tr = left[0], right[0]
    # Left edge at -10.5 deg (bin boundary), tangent offset asin(9.7 / 20) = 29.02 deg.
    assert math.degrees(tl.bearing_rad) == pytest.approx(-10.5 - math.degrees(math.asin(W / 20)))
    assert math.degrees(tr.bearing_rad) == pytest.approx(14.5 + math.degrees(math.asin(W / 20)))
    for tp in (tl, tr):
        assert seg_dist(tp.edge_ne, ORIGIN, tp.end_ne) == pytest.approx(W)
        assert tp.length_m == pytest.approx(math.sqrt(20**2 - W**2) + P.turning_point_extend_m)


def test_both_clear_ground_track_between_takes_less_deviation_from_reference():
    m = rmap_with((-10, 14, 20.0))  # left path -39.5 deg, right path +43.5 deg
    sel = select_path(m, ORIGIN, REF, 0.0, 0.0, None, HALF, P)
    assert sel.left is not None and sel.right is not None
    assert sel.mode == "turn_left"
    assert sel.end_ne == sel.left.end_ne and sel.edge_ne == sel.left.edge_ne


def test_both_clear_ground_track_outside_takes_less_deviation_from_ground_track():
    m = rmap_with((-10, 14, 20.0))
    sel = select_path(m, ORIGIN, REF, 0.0, math.radians(60.0), None, HALF, P)
    assert sel.mode == "turn_right"  # 16.5 deg from the track, against 99.5 deg
    sel = select_path(m, ORIGIN, REF, 0.0, math.radians(-60.0), None, HALF, P)
    assert sel.mode == "turn_left"


def test_both_clear_previous_choice_wins():
    m = rmap_with((-10, 14, 20.0))
    first = select_path(m, ORIGIN, REF, 0.0, 0.0, None, HALF, P)
    prev = Selection("turn_right", first.right.end_ne, first.right.bearing_rad, first.right.edge_ne)
    # Ground track between, left has less deviation, but right was chosen last cycle.
    sel = select_path(m, ORIGIN, REF, 0.0, 0.0, prev, HALF, P)
    assert sel.mode == "turn_right"
    # A previous edge far from both does not count as a match.
    far = Selection("turn_right", (0.0, 0.0), 0.0, (200.0, 200.0))
    assert select_path(m, ORIGIN, REF, 0.0, 0.0, far, HALF, P).mode == "turn_left"


def test_one_clear_path_is_taken():
    # Right path (+43.5 deg) runs into an obstacle at 15 m on 30..60 deg; only left is clear.
    m = rmap_with((-10, 14, 20.0), (30, 60, 15.0))
    sel = select_path(m, ORIGIN, REF, 0.0, math.radians(60.0), None, HALF, P)
    assert sel.right is None and sel.mode == "turn_left"
    # Mirror: block the left, keep the right.
    m = rmap_with((-10, 14, 20.0), (-60, -30, 15.0))
    sel = select_path(m, ORIGIN, REF, 0.0, math.radians(-60.0), None, HALF, P)
    assert sel.left is None and sel.mode == "turn_right"


def test_paths_beyond_max_deviation_are_not_searched():
    # Wall over -60..60 deg: edge paths at -60.5-29 = -89.5 deg and +89.5 deg, within 90 deg.
    m = rmap_with((-60, 60, 20.0))
    left, right = turning_candidates(m, ORIGIN, 0.0, W, P)
    assert P.max_deviation_deg == 90.0
    assert [round(math.degrees(t.bearing_rad), 1) for t in left + right] == [-89.5, 89.5]
    # Wall over -62..62 deg: edge paths at -/+ 91.5 deg, beyond 90 deg.
    m = rmap_with((-62, 62, 20.0))
    left, right = turning_candidates(m, ORIGIN, 0.0, W, P)
    assert left == [] and right == []


def test_hover_turn_then_contour_when_pointing_at_reference():
    m = rmap_with((-100, 100, 20.0))  # dead end: no edge within the envelope
    sel = select_path(m, ORIGIN, REF, math.radians(30.0), math.radians(30.0), None, HALF, P)
    assert sel.mode == "hover_turn"
    assert sel.end_ne == ORIGIN and sel.bearing_rad == pytest.approx(0.0)
    # Still turning: 6 deg off is outside the 5 deg tolerance.
    sel = select_path(m, ORIGIN, REF, math.radians(6.0), 0.0, sel, HALF, P)
    assert sel.mode == "hover_turn"
    # Pointing at the reference point, still no clear path: straight to it (contour flight).
    sel = select_path(m, ORIGIN, REF, math.radians(4.0), 0.0, sel, HALF, P)
    assert sel.mode == "contour" and sel.end_ne == REF
    # Contour is kept while no path exists, even if the heading drifts while climbing over.
    sel = select_path(m, ORIGIN, REF, math.radians(20.0), 0.0, sel, HALF, P)
    assert sel.mode == "contour"
    # A clear direct path ends it.
    assert select_path(rmap_with(), ORIGIN, REF, 0.2, 0.0, sel, HALF, P).mode == "direct"


def test_path_selector_remembers_previous_choice():
    sel = PathSelector(P, HALF)
    m = rmap_with((-10, 14, 20.0))
    assert sel.update(m, ORIGIN, REF, 0.0, math.radians(60.0)).mode == "turn_right"
    # Now the ground track is between the paths; the remembered right edge keeps it right.
    assert sel.update(m, ORIGIN, REF, 0.0, 0.0).mode == "turn_right"
    sel.reset()
    assert sel.update(m, ORIGIN, REF, 0.0, 0.0).mode == "turn_left"


def test_second_dead_end_of_one_blockage_is_climbed_over_not_hover_turned():
    # "prefer contour flight in difficult spots over tenacious search for open paths":
    # one hover-turn per blockage (params.max_hover_turns = 1), counted until direct is clear.
    assert P.max_hover_turns == 1
    dead_end = rmap_with((-100, 100, 20.0))  # no edge within the envelope
    # A wall ahead over -10..30 deg with open ground on its left: a left turning path exists.
    one_way = rmap_with((-10, 30, 20.0))
    sel = PathSelector(P, HALF)
    th30 = math.radians(30.0)
    assert sel.update(dead_end, ORIGIN, REF, th30, th30).mode == "hover_turn"
    assert sel.update(dead_end, ORIGIN, REF, th30, th30).mode == "hover_turn"  # the same one
    assert sel.update(one_way, ORIGIN, REF, 0.0, 0.0).mode == "turn_left"  # found: followed
    # That path ends in a dead end too, heading 30 deg off: contour, not a second hover-turn.
    assert sel.update(dead_end, ORIGIN, REF, th30, th30).mode == "contour"
    # A clear direct path ends the blockage: the next dead end may hover-turn again.
    assert sel.update(rmap_with(), ORIGIN, REF, 0.0, 0.0).mode == "direct"
    assert sel.update(dead_end, ORIGIN, REF, th30, th30).mode == "hover_turn"


def test_turning_point_needs_room_behind_its_edge():
    # A wall at 20 m over -10..14 deg with a deeper face 18 m behind it on the left (38 m over
    # -40..-11 deg): the 18 m rise passes turning_point_jump_m (15 m) but leaves no room for
    # the corridor (2 x 9.7 m) behind the wall's edge: with turning_point_room_widths = 1 the
    # left path passes the deeper face's edge instead. A rise onto cells never looked at is an
    # opening as before: what lies behind is not known to be closed.
    from dataclasses import replace

    from noeflight.guidance.path_selection import _turning_candidates_numpy, turning_jump_m

    m = rmap_with((-40, -11, 38.0), (-10, 14, 20.0))
    base = replace(P, turning_point_room_widths=0.0)
    roomy = replace(P, turning_point_room_widths=1.0)
    assert turning_jump_m(base, W) == base.turning_point_jump_m == 15.0
    assert turning_jump_m(roomy, W) == pytest.approx(2.0 * W)
    edge_pocket = -10.5 - math.degrees(math.asin(W / 20.0))
    edge_face = -40.5 - math.degrees(math.asin(W / 38.0))
    # the same ranges, the deeper part unknown (no obstacle there)
    wall = rmap_with((-10, 14, 20.0)).range_m
    unseen = RangeMap(m.bearing_rad, m.range_m, m.max_range_m, m.step_rad, m.full_circle,
                      obstacle_m=wall, unknown_m=m.range_m)  # fmt: skip
    for fn in (turning_candidates, _turning_candidates_numpy):
        left, _ = fn(m, ORIGIN, 0.0, W, base)
        assert math.degrees(left[0].bearing_rad) == pytest.approx(edge_pocket)
        left, _ = fn(m, ORIGIN, 0.0, W, roomy)
        assert [round(math.degrees(t.bearing_rad), 6) for t in left] == [round(edge_face, 6)]
        left, _ = fn(unseen, ORIGIN, 0.0, W, roomy)
        assert math.degrees(left[0].bearing_rad) == pytest.approx(edge_pocket)


def test_goal_blocked_only_by_unseen_cells_is_flown_direct():
    # The goal 30 m north behind cells never looked at (unknown at 20 m over -20..20 deg), no
    # obstacle anywhere: Fig. 3 takes the lateral path round the unseen patch (the circling of
    # the forest-hills timeouts); with goal_unknown_direct and the reference point at the
    # route's end, the direct path (the safety layer paces it to the room seen).
    from dataclasses import replace

    def split(obstacle_m, unknown_m):
        c = RangeMap.clear(0.0, P)
        r = np.minimum(obstacle_m, unknown_m)
        return RangeMap(c.bearing_rad, r, c.max_range_m, c.step_rad, c.full_circle,
                        obstacle_m=obstacle_m, unknown_m=unknown_m)  # fmt: skip

    free = RangeMap.clear(0.0, P).range_m
    patch = rmap_with((-20, 20, 20.0)).range_m
    m = split(free.copy(), patch.copy())
    on = replace(P, goal_unknown_direct=True)
    off = replace(P, goal_unknown_direct=False)
    assert select_path(m, ORIGIN, REF, 0.0, 0.0, None, HALF, off, ref_is_goal=True).mode != "direct"
    assert select_path(m, ORIGIN, REF, 0.0, 0.0, None, HALF, on).mode != "direct"
    sel = select_path(m, ORIGIN, REF, 0.0, 0.0, None, HALF, on, ref_is_goal=True)
    assert sel.mode == "direct" and sel.end_ne == REF
    # An obstacle that blocks the way to the goal is gone round as before.
    m2 = split(patch.copy(), free.copy())
    assert select_path(m2, ORIGIN, REF, 0.0, 0.0, None, HALF, on, ref_is_goal=True).mode != "direct"


@pytest.mark.slow
def test_a_goal_behind_a_wall_nobody_looked_behind_is_reached():
    # The safety battery's wall start whose last leg ends behind the wall (the route turns
    # back round it): with Fig. 3's lateral search the helicopter circled the goal, its sensor
    # looking along the circle, until the time limit; goal_unknown_direct flies to it.
    from noeflight.scenario.families import walls
    from noeflight.scenario.load import scenario_from_dict, scenario_to_dict
    from noeflight.sim.loop import fly

    scene = next(s for s in walls() if s.name == "wall-W14.7m-toward71-0kt")
    sc = scene.scenario
    on = fly(sc, sensor_threads=1).summary
    data = scenario_to_dict(sc)
    # the circling as found: the goal key off, and the room rule, the continuous climb limit
    # and the climb lead at their neutral values (with them this flight happens to reach the
    # goal by another way, not by the mechanism under test)
    data.setdefault("guidance", {}).update(
        goal_unknown_direct=False,
        turning_point_room_widths=0.0,
        climb_limit_continuous=False,
        profile_climb_lead=False,
    )
    off = fly(scenario_from_dict(data, "<off>"), sensor_threads=1).summary
    assert on["outcome"] == "reached" and not on["collided"]
    assert off["outcome"] == "timeout" and not off["collided"]
