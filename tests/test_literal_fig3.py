"""The readings of Fig. 3 that depart from the paper's text, each behind a key (
item 3; docs/guidance.md, "As built and literal")."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.path_selection import Selection, select_path
from noeflight.guidance.range_map import RangeMap
from noeflight.guidance.reference_point import point_at_distance, reference_point
from noeflight.scenario import ScenarioError, load_scenario

P = GuidanceParams()
HALF = 6.7
REF = (30.0, 0.0)


def rmap_with(*arcs):
    m = RangeMap.clear(0.0, P)
    r = m.range_m.copy()
    for a, b, rng in arcs:
        for d in range(a, b + 1):
            r[m.bin_of(math.radians(d))] = rng
    return RangeMap(m.bearing_rad, r, m.max_range_m, m.step_rad, m.full_circle)


def test_the_contour_latch_holds_contour_and_the_literal_reading_takes_the_lateral_path():
    # climbing over: direct blocked, a left turning path clear
    m = rmap_with((-10, 30, 20.0))
    previous = Selection("contour", REF, 0.0)
    latched = select_path(m, (0.0, 0.0), REF, 0.0, 0.0, previous, HALF, P)
    assert latched.mode == "contour"
    literal = dataclasses.replace(P, contour_latch=False)
    assert select_path(m, (0.0, 0.0), REF, 0.0, 0.0, previous, HALF, literal).mode == "turn_left"


ROUTE = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]


def test_the_literal_reference_point_is_at_the_lookahead_distance_from_the_helicopter():
    # on a straight leg, on the route: the two readings agree
    a = reference_point(ROUTE, (10.0, 0.0), 46.0, 25.0)
    b = reference_point(ROUTE, (10.0, 0.0), 46.0, 25.0, from_position=True)
    assert a.point_ne == pytest.approx((56.0, 0.0)) and b.point_ne == pytest.approx((56.0, 0.0))
    # off the route by 10 m: 46 m from the helicopter, not 46 m along the route
    b = reference_point(ROUTE, (10.0, 10.0), 46.0, 25.0, from_position=True)
    assert math.dist(b.point_ne, (10.0, 10.0)) == pytest.approx(46.0)
    assert b.point_ne[1] == pytest.approx(0.0) and b.point_ne[0] < 56.0
    # before a corner: 46 m in a straight line is further along the route than 46 m of arc
    a = reference_point(ROUTE, (90.0, 0.0), 46.0, 25.0)
    b = reference_point(ROUTE, (90.0, 0.0), 46.0, 25.0, from_position=True)
    assert a.point_ne == pytest.approx((100.0, 36.0))
    assert math.dist(b.point_ne, (90.0, 0.0)) == pytest.approx(46.0)
    assert b.point_ne[0] == pytest.approx(100.0) and b.point_ne[1] > 36.0  # further along
    # the route ends nearer than the look-ahead: its last waypoint
    end = point_at_distance(
        np.array(ROUTE), np.array([0.0, 100.0, 200.0]), (100.0, 90.0), 190.0, 46.0
    )
    assert tuple(end) == (100.0, 100.0)


def test_the_readings_are_scenario_keys_and_reach_the_flight():
    from noeflight.sim.loop import prepare

    sc = load_scenario(
        "fig7",
        [
            ("guidance.contour_latch", False),
            ("guidance.max_hover_turns", 100),
            ("guidance.reference_from", "position"),
            ("database.sensor_replaces_prior", False),
        ],
    )
    s = prepare(sc, sensor_threads=1)
    assert s.database.params.sensor_replaces_prior is False
    assert s.guidance.params.contour_latch is False
    assert s.guidance.params.reference_from == "position"
    with pytest.raises(ScenarioError) as e:
        load_scenario("fig7", [("guidance.reference_from", "helicopter")])
    assert "guidance.reference_from" in e.value.problems[0]


@pytest.mark.parametrize(
    ("override", "words"),
    [
        (("database.subgrids", 6), "must be odd"),
        (("database.subgrid_m", 500.0), "cells a side"),
        (("database.subgrids", 3), "does not hold guidance.range_map_max_m"),
        (("database.cell_m", 3.0), "must divide subgrid_m"),
    ],
)
def test_database_geometry_that_cannot_work_is_refused(override, words):
    with pytest.raises(ScenarioError) as e:
        load_scenario("fig7", [override])
    assert any(words in line and "database." in line for line in e.value.problems)


def test_the_paper_law_takes_its_reference_point_as_the_key_says():
    from noeflight.guidance.guidance import Guidance
    from noeflight.vehicle.geometry import body_shape
    from noeflight.vehicle.params import VEHICLE_MODELS

    body = body_shape(VEHICLE_MODELS["generic"]())
    p = (10.0, 10.0)  # 10 m off the first leg
    for reading, from_position in (("route", False), ("position", True)):
        g = Guidance(dataclasses.replace(P, reference_from=reading), body, ROUTE, 7.7, 3.0)
        look = 7.7 * P.reference_lookahead_s
        want = reference_point(
            ROUTE, p, look, P.far_off_route_m, window_m=P.progress_window_m,
            from_position=from_position,
        )  # fmt: skip
        assert g._reference(p).point_ne == pytest.approx(want.point_ne)
    assert math.dist(g._reference(p).point_ne, p) == pytest.approx(7.7 * P.reference_lookahead_s)
