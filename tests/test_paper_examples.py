"""The paper's Sec. IV examples (built-in fig6 .. fig9) flown in closed loop, each judged from
its own log: where the track passes, when the deviation begins, which events happen in what
order. Geometry of each scene: the comments of src/noeflight/scenario/builtin/fig*.toml.

One flight per scenario and plant, shared by its assertions (fig7's also by fig9's
comparison). Every example is flown on both plants (``vehicle.model``): the generic model and
JSBSim's AH-1S, with the same guidance and autopilot, judged by the same assertions.
"""

import numpy as np
import pytest

from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly
from noeflight.sim.metrics import cross_track
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import VEHICLE_MODELS
from noeflight.world.build import build_world
from noeflight.world.obstacles import Tree

T_NORTH = 120.0  # the two trees T: centres at north 120, crowns east 2.5..24.5
T_HALF_N = 5.5  # T's crown radius: abeam T is |north - 120| < 5.5
T_WEST_EDGE_E = 2.5
T_EAST_EDGE_E = 24.5
G_FRONT_N = 165.0  # the group's front row, crown edge
LANE_N = (125.5, 165.0)  # the opening between T and the group


def _kinds(result):
    return [ev.kind for ev in result.events if ev.kind not in ("database_shift", "pilot_alert")]


def _first_deviation(result):
    """(t, north) of the first turn_* or hover_turn event."""
    n = result.column("north_m")
    t = result.column("t_s")
    for ev in result.events:
        if ev.kind in ("turn_left", "turn_right", "hover_turn", "contour"):
            return ev.t, float(np.interp(ev.t, t, n))
    return None, None


@pytest.fixture(scope="module")
def flights():
    return {}


PLANTS = ("generic", "jsbsim")


def _get(flights, name, model):
    if (name, model) not in flights:
        flights[name, model] = fly(load_scenario(name, [("vehicle.model", model)]))
    return flights[name, model]


def _distance_to_polyline(p_ne, waypoints):
    """Horizontal distance of each point (N, 2) to the piecewise-linear route (the loop's
    cross-track, checked by hand in tests/test_sim_parts.py)."""
    p = np.asarray(p_ne, dtype=float).reshape(-1, 2)
    return cross_track(p[:, 0], p[:, 1], np.asarray(waypoints, dtype=float))


@pytest.mark.slow
@pytest.mark.parametrize("model", PLANTS)
def test_fig6_keeps_near_the_route_and_deviates_around_every_tree_in_its_way(flights, model):
    # Sec. IV: "the helicopter flies in proximity to the nominal trajectory and ... deviates
    # from it to avoid all the obstacles, which consist only of trees in this example."
    sc = load_scenario("fig6", [("vehicle.model", model)])
    r = _get(flights, "fig6", model)
    s = r.summary
    assert s["outcome"] == "reached" and not s["collided"] and s["min_clearance_m"] > 0.0
    # Deviates *around*: no contour flight (climbing over a tree is not going around it).
    assert s["counts"].get("contour", 0) == 0
    assert s["counts"].get("turn_left", 0) >= 2 and s["counts"].get("turn_right", 0) >= 2
    body = body_shape(VEHICLE_MODELS[sc.vehicle.model]())
    rotor_diameter = 2.0 * body.rotor_radius_m  # 13.4 m for the AH-1S
    track = np.c_[r.column("north_m"), r.column("east_m")]
    xt = _distance_to_polyline(track, sc.route.waypoints)
    # "In proximity to the nominal trajectory": never more than two rotor diameters off, and
    # within one rotor diameter for four fifths of the flight (the log is at a fixed rate).
    assert np.max(xt) < 2.0 * rotor_diameter
    assert np.mean(xt < rotor_diameter) > 0.8
    # Every tree standing on the route (one the helicopter would touch flying the route
    # exactly: crown within the body's half-width of it) is passed around: the track keeps
    # more than the half-width from its crown, so the rotor never overflies it.
    trees = [o.spec for o in build_world(sc).objects if isinstance(o.spec, Tree)]
    assert len(trees) == 300
    at = np.array([t.at for t in trees])
    crown = np.array([t.crown_radius_m for t in trees])
    on_route = _distance_to_polyline(at, sc.route.waypoints) < crown + body.half_width_m
    assert on_route.sum() >= 5  # the scene does put trees in the way
    for c, rc in zip(at[on_route], crown[on_route], strict=True):
        assert np.min(np.hypot(*(track - c).T)) - rc > body.half_width_m, (c, rc)


@pytest.mark.slow
@pytest.mark.parametrize("model", PLANTS)
def test_fig7_passes_the_two_trees_on_its_right_and_goes_through_the_opening(flights, model):
    r = _get(flights, "fig7", model)
    s = r.summary
    assert s["outcome"] == "reached" and not s["collided"]
    n, e = r.column("north_m"), r.column("east_m")
    kinds = _kinds(r)
    # T blocks the route: the first decision passes it on its left (T on the helicopter's
    # right), the next one turns right, into the opening behind T.
    first = next(i for i, k in enumerate(kinds) if k != "direct")
    assert kinds[first] == "turn_left"
    assert "turn_right" in kinds[first:]
    abeam = np.abs(n - T_NORTH) < T_HALF_N
    assert abeam.any() and np.all(e[abeam] < T_WEST_EDGE_E)  # T on the helicopter's right
    # Out through the opening: between T and the group, east of T.
    in_lane = (n > LANE_N[0]) & (n < LANE_N[1]) & (e > T_EAST_EDGE_E)
    assert in_lane.any()
    assert "contour" not in s["counts"]  # no climb
    # the scene's gates (fig7.toml) name it: through the opening, round G's east end
    assert s["gates_crossed"] == ["opening", "round_east_end"]


@pytest.mark.slow
@pytest.mark.parametrize("model", PLANTS)
def test_fig8_goes_around_the_whole_group_early(flights, model):
    r = _get(flights, "fig8", model)
    s = r.summary
    assert s["outcome"] == "reached" and not s["collided"]
    t_dev, n_dev = _first_deviation(r)
    assert n_dev is not None and n_dev < T_NORTH - 40.0  # far south of T, at the first decision
    kinds = _kinds(r)
    assert kinds[1] == "turn_right"  # round the whole group, T included, on its east side
    n, e = r.column("north_m"), r.column("east_m")
    abeam = np.abs(n - T_NORTH) < T_HALF_N
    assert abeam.any() and np.all(e[abeam] > T_EAST_EDGE_E)  # T on the left: not in the bay
    assert "contour" not in s["counts"] and "hover_turn" not in s["counts"]
    # the gates (fig8.toml): round the whole group, decided at T's row, before the group
    assert s["gates_crossed"] == ["round_early", "round_east_end"]


@pytest.mark.slow
@pytest.mark.parametrize("model", PLANTS)
def test_fig9_enters_like_fig7_finds_the_dead_end_late_and_climbs_over(flights, model):
    r = _get(flights, "fig9", model)
    r7 = _get(flights, "fig7", model)
    s = r.summary
    assert s["outcome"] == "reached" and not s["collided"]
    kinds = _kinds(r)
    assert "contour" in kinds
    first_turn = next(i for i, k in enumerate(kinds) if k != "direct")
    assert kinds[first_turn] == "turn_left"  # past T on its right, as in fig7
    assert kinds.index("contour") > first_turn  # the climb comes after: the dead end found late
    t_dev, _ = _first_deviation(r)
    assert t_dev == pytest.approx(_first_deviation(r7)[0])  # the same first decision as fig7
    n, e = r.column("north_m"), r.column("east_m")
    abeam = np.abs(n - T_NORTH) < T_HALF_N
    assert abeam.any() and np.all(e[abeam] < T_WEST_EDGE_E)  # entered the bay as in fig7
    t = r.column("t_s")
    t_contour = next(ev.t for ev in r.events if ev.kind == "contour")
    n_at = float(np.interp(t_contour, t, n))
    assert n_at > T_NORTH  # beside or behind T, in the opening, when it climbs
    # Over the crowns ahead (12 m trees): the centre of gravity well above them at the group.
    over = (n > G_FRONT_N) & (n < G_FRONT_N + 28.0)
    assert over.any() and np.min(r.column("h_agl_m")[over]) > 12.0
    # the gates (fig9.toml): over the trees, above their 12 m, and through no other gate
    assert s["gates_crossed"] == ["over_trees"]
    assert all(g["above"] for g in s["gates"])
