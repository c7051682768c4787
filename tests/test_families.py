"""The generated scenario families of the safety battery: their geometry, not their flights.

(The flown outcomes are asserted where the guidance's safety layer is built.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.scenario import families as F
from noeflight.scenario.load import dump_scenario, loads_scenario
from noeflight.sim.battery import evaluate
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import VEHICLE_MODELS
from noeflight.world.build import build_world

ALL = F.all_families()


def test_rotor_radius_is_the_vehicles():
    assert F.ROTOR_RADIUS_M == pytest.approx(body_shape(VEHICLE_MODELS["generic"]()).rotor_radius_m)
    assert F.ROTOR_RADIUS_M == pytest.approx(6.71, abs=0.01)


def test_battery_names_unique_and_families_complete():
    names = [s.name for s in ALL]
    assert len(names) == len(set(names))
    assert {s.family for s in ALL} == set(F.FAMILIES)
    counts = {f: sum(s.family == f for s in ALL) for f in F.FAMILIES}
    assert counts == {"walls": 56, "streets": 40, "houses": 36, "ahead": 18, "hills": 6}


def test_generators_are_deterministic():
    a, b = F.all_families(seed=3), F.all_families(seed=3)
    assert [s.scenario for s in a] == [s.scenario for s in b]
    c = F.walls(seed=4)
    assert [s.name for s in c] != [s.name for s in F.walls(seed=3)]


@pytest.mark.parametrize("scene", ALL[::9], ids=lambda s: s.name)
def test_scene_round_trips_and_builds_its_world(scene):
    sc = scene.scenario
    assert sc.name == scene.name
    assert loads_scenario(dump_scenario(sc)) == sc  # a user's file of it loads the same
    world = build_world(sc)
    try:
        # the start is clear of every object: the body at the start pose is not in contact
        n0, e0 = sc.flight.start
        assert float(world.surface_height(np.array([n0]), np.array([e0]))[0]) == pytest.approx(
            float(world.ground_height(np.array([n0]), np.array([e0]))[0])
        )
    finally:
        world.close()


def test_every_scene_validated_with_a_time_limit_and_explicit_heading():
    for s in ALL:
        assert s.scenario.flight.max_time_s is not None
        assert s.scenario.flight.heading_deg is not None
        if s.family != "hills":  # hills start on level ground near the origin
            assert s.scenario.flight.start == (0.0, 0.0)
        assert s.start_speed_kt >= 0


# ---------------------------------------------------------------------------------- walls
def test_wall_face_at_the_lateral_distance_asked():
    walls = F.walls()
    gaps = sorted({round(s.params["tip_gap_m"], 6) for s in walls})
    assert gaps[0] == pytest.approx(1.0) and gaps[-1] == pytest.approx(10.0)
    for s in walls:
        (wall,) = s.scenario.house
        assert wall.height_m == 8.0 and wall.eave_height_m > 7.9  # a vertical slab
        d = F.point_to_footprint_m((0.0, 0.0), wall)
        assert d == pytest.approx(s.params["lateral_m"], abs=2e-3)
        # on the side said, beside the start (it runs from behind the start to far ahead)
        corners = F.house_footprint(wall)
        assert np.all(np.sign(corners[:, 1]) == s.params["side"])
        assert corners[:, 0].min() < -20 and corners[:, 0].max() > 100


def test_wall_first_leg_turns_toward_or_away():
    for s in F.walls():
        (n1, e1) = s.scenario.route.waypoints[1]
        turn = math.degrees(math.atan2(e1, n1))
        assert 60 - 0.5 <= abs(turn) <= 90 + 0.5
        assert abs(turn) == pytest.approx(s.params["turn_deg"], abs=0.01)
        toward = np.sign(e1) == s.params["side"]
        assert toward == (s.params["direction"] == "toward")
        if toward:  # the route crosses the wall, the goal well beyond it
            assert (
                abs(e1)
                > s.params["lateral_m"] + F.WALL_THICKNESS_M + s.scenario.route.goal_radius_m
            )
        assert s.scenario.flight.heading_deg == 0.0


def test_wall_speeds_and_the_hover_start():
    walls = F.walls()
    assert {s.start_speed_kt for s in walls} == {0.0, 3.0, 15.0, 25.0}
    for s in walls:
        if s.start_speed_kt == 0:
            # flight.speed_kt must be > 0 in the schema: nominal speed, start from hover
            assert s.nominal_speed_kt == F.HOVER_START_NOMINAL_KT
        else:
            assert s.nominal_speed_kt == s.start_speed_kt


def test_zero_speed_is_refused_by_the_schema():
    from noeflight.scenario import ScenarioError
    from noeflight.scenario.load import scenario_from_dict

    with pytest.raises(ScenarioError, match="flight.speed_kt"):
        scenario_from_dict(
            {"name": "x", "flight": {"speed_kt": 0}, "route": {"waypoints": [[0, 0], [1, 0]]}}
        )


# -------------------------------------------------------------------------------- streets
def _street_faces(sc):
    east = [h for h in sc.house if h.at[1] > 0]
    west = [h for h in sc.house if h.at[1] < 0]
    e_face = min(F.house_footprint(h)[:, 1].min() for h in east)
    w_face = max(F.house_footprint(h)[:, 1].max() for h in west)
    return east, west, e_face, w_face


def test_street_width_between_faces():
    for s in F.streets():
        east, west, e_face, w_face = _street_faces(s.scenario)
        assert e_face - w_face == pytest.approx(s.params["width_m"], abs=2e-3)
        assert 18 <= s.params["width_m"] <= 30
        # every house of a row has its face on the line, gaps narrower than the rotor disc
        for row in (east, west):
            faces = [np.abs(F.house_footprint(h)[:, 1]).min() for h in row]
            assert np.allclose(faces, 0.5 * s.params["width_m"], atol=2e-3)
            ns = sorted(
                (F.house_footprint(h)[:, 0].min(), F.house_footprint(h)[:, 0].max()) for h in row
            )
            gaps = [b[0] - a[1] for a, b in zip(ns[:-1], ns[1:], strict=True)]
            assert min(gaps) > 0 and max(gaps) < 2 * F.ROTOR_RADIUS_M
        # the rows cover the route's stretch of street
        end_n = s.scenario.route.waypoints[-1][0]
        assert min(F.house_footprint(h)[:, 0].min() for h in east) < -20
        assert max(F.house_footprint(h)[:, 0].max() for h in east) > max(end_n, 0) + 20


def test_street_routes_and_speeds():
    streets = F.streets()
    assert {s.start_speed_kt for s in streets} == {3.0, 15.0}
    for s in streets:
        (n1, e1) = s.scenario.route.waypoints[-1]
        assert math.degrees(math.atan2(e1, n1)) == pytest.approx(s.params["route_deg"], abs=0.01)
        assert s.scenario.flight.heading_deg == 0.0  # heading along the street


# --------------------------------------------------------------------------------- houses
def test_house_corner_where_asked():
    hs = F.houses()
    assert {(s.params["ahead_m"], s.params["side_m"], s.params["side"]) for s in hs} == {
        (a, c, sd) for a in (5, 10, 15) for c in (10, 12, 14) for sd in (1, -1)
    }
    for s in hs:
        (h,) = s.scenario.house
        corners = F.house_footprint(h)
        near = corners[np.argmin(np.hypot(corners[:, 0], corners[:, 1]))]
        assert near[0] == pytest.approx(s.params["ahead_m"], abs=2e-3)
        assert near[1] == pytest.approx(s.params["side"] * s.params["side_m"], abs=2e-3)
        # the first leg runs north past it
        (n1, e1) = s.scenario.route.waypoints[1]
        assert e1 == 0 and n1 > corners[:, 0].max()


# ---------------------------------------------------------------------------------- ahead
def test_ahead_obstacle_distance():
    for s in F.ahead():
        sc = s.scenario
        kind, d, off = s.params["kind"], s.params["distance_m"], s.params["offset_m"]
        assert d in (20, 30, 50) and abs(off) <= 1.0
        if kind == "tree":
            (t,) = sc.tree
            assert t.at[0] - t.crown_radius_m == pytest.approx(d) and t.at[1] == off
        elif kind == "pole":
            (p,) = sc.pole
            assert p.at[0] - p.radius_m == pytest.approx(d) and p.at[1] == off
        else:
            (h,) = sc.house
            assert F.house_footprint(h)[:, 0].min() == pytest.approx(d, abs=2e-3)
            assert F.point_to_footprint_m((0.0, off), h) == pytest.approx(d, abs=2e-3)
        assert sc.route.waypoints[1][1] == 0 and sc.flight.speed_kt == 15


# ---------------------------------------------------------------------------------- hills
def test_steep_hills_slope_statistics():
    for s in F.hills():
        st = F.slope_stats(s.scenario)
        assert s.scenario.terrain.amplitude_m == 18
        assert st["p90"] >= 0.6, st  # slopes of 0.6 and more
        assert st["max"] >= 0.85, st
        assert 0.25 <= st["p50"] <= 0.55, st
        assert st["frac_ge_0.6"] >= 0.1, st
        assert 550 <= s.scenario.route.length_m() <= 650
        assert s.scenario.flight.speed_kt == 15 and s.scenario.flight.clearance_ft == 10


@pytest.mark.parametrize("scene", [*F.hills(), *ALL[3::23]], ids=lambda s: s.name)
def test_the_body_is_clear_at_the_start(scene):
    """Trimmed at the start pose, the whole body clears the true world (no t = 0 contact,
    e.g. the rotor disc in the uphill side of a steep hill)."""
    from noeflight.frames import quat_to_dcm
    from noeflight.sim.loop import prepare
    from noeflight.vehicle.state import SL_P, SL_Q

    setup = prepare(scene.scenario, sensor_threads=1)
    try:
        x = setup.x0
        clear = setup.world.clearance(x[SL_P], quat_to_dcm(x[SL_Q]), setup.body)
        assert clear > 0.3, clear  # rotor + 1 m walls: the tip 1 m off, disc thickness, bank
    finally:
        setup.world.close()


def test_hills_start_on_level_ground():
    for s in F.hills():
        t = F.hills_terrain(s.scenario.seed, 18.0, F.HILLS_WAVELENGTH_M)
        n0, e0 = s.scenario.flight.start
        assert s.scenario.route.waypoints[0] == (n0, e0)
        gn, ge = t.gradient(np.array([n0]), np.array([e0]))
        assert math.hypot(gn[0], ge[0]) <= F.START_MAX_SLOPE


def test_slope_stats_measures_the_worlds_terrain():
    s = F.hills()[0]
    world = build_world(s.scenario)
    try:
        n = np.linspace(-50, 50, 7)
        e = np.linspace(-40, 40, 7)
        from noeflight.world.build import build_terrain

        t = build_terrain(s.scenario, np.random.SeedSequence(s.scenario.seed).spawn(1)[0])
        assert np.allclose(t.height(n, e), world.ground_height(n, e))
    finally:
        world.close()


def test_hills_trees_in_the_corridor():
    s = F.hills()[0]
    world = build_world(s.scenario)
    try:
        assert len(world.objects) >= 20
    finally:
        world.close()


# ------------------------------------------------------------------------ the row helper
def test_evaluate_takes_the_flight_s_own_figures_not_the_log_s():
    # The row's figures are the summary's (gathered at every plant tick); the log's rows,
    # here saying something else, are a sampling of the flight.
    import pyarrow as pa

    from noeflight.sim.result import FlightResult

    log = pa.table(
        {
            "t_s": [0.0, 0.05, 0.1, 0.15],
            "mode": ["direct", "contour", "contour", "hover_turn"],
            "clearance_m": [3.0, 1.0, 2.0, 1.0],
            "h_agl_m": [5.0, 6.0, 7.0, 8.0],
            "skid_agl_m": [3.0, 4.0, 5.0, 6.0],
        }
    )
    summary = {
        "outcome": "collided",
        "collided": True,
        "min_clearance_m": -0.1,
        "flight_time_s": 0.15,
        "contour_frac": 0.2,
        "mean_agl_m": 6.25,
        "mean_skid_agl_m": 4.22,
        "counts": {"hover_turn": 1},
        "near_misses": 2,
        "wall_time_s": 0.1,
        "outcome_message": "t = 0.15 s",
    }
    scene = F.ahead()[0]
    row = evaluate(scene, FlightResult("x", "", log, [], summary))
    assert row["contour_frac"] == 0.2 and row["near_misses"] == 2 and row["hover_turns"] == 1
    assert row["mean_agl_m"] == 6.25 and row["mean_skid_agl_m"] == 4.22
    assert row["collision_t_s"] == 0.15 and row["collided"] and row["family"] == "ahead"
