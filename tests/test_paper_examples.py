"""The paper's Sec. IV examples (built-in fig6 .. fig9) flown in closed loop, each judged from
its own log: where the track passes, when the deviation begins, which events happen in what
order. Geometry of each scene: the comments of src/noeflight/scenario/builtin/fig*.toml.

Not yet achieved (xfail, strict: a pass is reported so the marker gets removed): see the
reason of each marker.
"""

import numpy as np
import pytest

from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly

T_NORTH = 150.0  # the two trees T: centres at north 150, crowns east 20.5..42.5
T_WEST_EDGE_E = 20.5
G_FRONT_N = 190.5  # the group's front row, crown edge
LANE_N = (155.5, 190.5)  # the opening between T and the group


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


def _get(flights, name):
    if name not in flights:
        flights[name] = fly(load_scenario(name))
    return flights[name]


@pytest.mark.slow
def test_fig6_keeps_near_the_route_and_deviates_around_trees(flights):
    r = _get(flights, "fig6")
    s = r.summary
    assert s["outcome"] == "reached" and not s["collided"]
    assert s["max_cross_track_m"] < 60.0
    assert s["counts"].get("turn_left", 0) + s["counts"].get("turn_right", 0) >= 2


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="fig7: after entering the opening the lane path exceeds "
    "the 75 deg maximum deviation; the helicopter hover-turns and climbs over",
)
def test_fig7_passes_the_two_trees_on_its_right_and_goes_through_the_opening(flights):
    r = _get(flights, "fig7")
    s = r.summary
    assert s["outcome"] == "reached" and not s["collided"]
    n, e = r.column("north_m"), r.column("east_m")
    abeam = np.abs(n - T_NORTH) < 5.5
    assert np.all(e[abeam] < T_WEST_EDGE_E)  # T on the helicopter's right
    in_lane = (n > LANE_N[0]) & (n < LANE_N[1]) & (e > 45.0)
    assert in_lane.any()  # out of the bay through the opening, east of T
    assert "contour" not in s["counts"]  # no climb


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="fig8: the dead end is seen early (first decision south "
    "of T) but the flight then hover-turns and climbs over",
)
def test_fig8_goes_around_the_whole_group_early(flights):
    r = _get(flights, "fig8")
    s = r.summary
    assert s["outcome"] == "reached" and not s["collided"]
    _, n_dev = _first_deviation(r)
    assert n_dev is not None and n_dev < T_NORTH - 10.0  # still south of T
    assert "contour" not in s["counts"]


@pytest.mark.slow
def test_fig9_enters_like_fig7_finds_the_dead_end_late_and_climbs_over(flights):
    r = _get(flights, "fig9")
    s = r.summary
    assert s["outcome"] == "reached" and not s["collided"]
    kinds = [ev.kind for ev in r.events if ev.kind not in ("database_shift", "pilot_alert")]
    assert "contour" in kinds
    first_turn = next(i for i, k in enumerate(kinds) if k != "direct")
    assert kinds[first_turn] in ("turn_left", "turn_right")  # a lateral path first (as fig7)
    assert kinds.index("contour") > first_turn  # the climb comes after: the dead end found late
    _, n_dev = _first_deviation(r)
    assert n_dev > T_NORTH - 10.0  # the deviation begins as late as in fig7
    t = r.column("t_s")
    t_contour = next(ev.t for ev in r.events if ev.kind == "contour")
    n_at = float(np.interp(t_contour, t, r.column("north_m")))
    assert n_at > T_NORTH  # inside the bay, behind T, when it climbs
