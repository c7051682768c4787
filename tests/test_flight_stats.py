"""The summary's figures come from the flight (every plant tick), not from the log's rows;
"reached" is judged by progress along the route."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from noeflight.guidance.reference_point import PreparedRoute, project_on_route
from noeflight.scenario.load import load_scenario, loads_scenario
from noeflight.sim.flight_stats import (
    FS_PROGRESS,
    FlightStats,
    gather_tick,
    new_accumulator,
    route_progress,
)
from noeflight.sim.loop import fly
from noeflight.vehicle.state import I_P, I_Q, I_V, N_STATE
from noeflight.world.terrain import FlatTerrain

WALL_KEYS = ("wall_time_s", "realtime_factor", "timing_s")


def test_route_progress_is_the_guidance_projection():
    # Compiled for every tick; the same as the guidance's own (reference_point) on random
    # routes, points and windows, the windows included (doubling-back routes).
    rng = np.random.default_rng(3)
    for _ in range(300):
        w = np.cumsum(rng.normal(0.0, 60.0, size=(rng.integers(2, 7), 2)), axis=0)
        r = PreparedRoute.of(w)
        p = rng.normal(0.0, 150.0, size=2)
        s_min = rng.uniform(0.0, r.s_cum_m[-1])
        s_max = s_min + rng.uniform(0.0, 200.0)
        want, _, _ = project_on_route(r.waypoints_ne, r.s_cum_m, p, s_min, s_max)
        got = route_progress(r.waypoints_ne, r.s_cum_m, p[0], p[1], s_min, s_max)
        assert got == pytest.approx(want, abs=1e-9)


def _state(n, e, h, v=(0.0, 0.0, 0.0), roll_deg=0.0):
    x = np.zeros(N_STATE)
    x[I_P : I_P + 3] = (n, e, -h)
    x[I_V : I_V + 3] = v
    a = math.radians(roll_deg) / 2.0
    x[I_Q : I_Q + 4] = (math.cos(a), math.sin(a), 0.0, 0.0)
    return x


def test_gather_tick_against_hand_values():
    # Flat ground at 2 m; a square route returning to its start; three states.
    tr = FlatTerrain(2.0).repr()
    route = PreparedRoute.of([(0, 0), (100, 0), (100, 100), (0, 100), (0, 0)])
    acc = new_accumulator(0.5)  # states 0.5 s apart
    states = [
        (_state(0.0, 0.0, 5.0), (0.0, 0.0, 0.0)),
        (_state(30.0, 4.0, 7.0, v=(3.0, 4.0, 0.0), roll_deg=-20.0), (3.0, 0.0, -9.0)),
        (_state(60.0, 4.0, 6.0, v=(12.0, 0.0, 0.0), roll_deg=10.0), (0.0, 0.0, -9.0)),
    ]
    for x, a_c in states:
        gather_tick(acc, x, np.array(a_c), tr.kind, tr.fp, tr.waves, tr.grid, 2.03,
                    route.waypoints_ne, route.s_cum_m, 100.0)  # fmt: skip
    st = FlightStats.of(acc, 2.03)
    assert st.ticks == 3
    assert st.distance_m == pytest.approx(math.hypot(30.0, 4.0) + 30.0)
    assert st.mean_agl_m == pytest.approx((3.0 + 5.0 + 4.0) / 3.0)
    assert st.max_agl_m == pytest.approx(5.0)
    assert st.min_skid_agl_m == pytest.approx(3.0 - 2.03)
    assert st.mean_skid_agl_m == pytest.approx(4.0 - 2.03)
    assert st.max_cross_track_m == pytest.approx(4.0)
    assert st.max_bank_deg == pytest.approx(20.0)
    assert st.max_speed_mps == pytest.approx(12.0)
    assert st.max_accel_mps2 == pytest.approx(math.hypot(3.0, 9.0))
    # progress: 60 m along the first leg, although (0, 0) is also the route's end
    assert st.progress_m == pytest.approx(60.0)
    # jerk: accelerations (6, 8, 0) then (18, -8, 0) m/s^2 over 0.5 s, one jerk (24, -32, 0)
    assert st.rms_jerk_mps3 == pytest.approx(40.0)


def test_progress_does_not_jump_to_the_end_of_a_route_that_returns_to_its_start():
    tr = FlatTerrain(0.0).repr()
    route = PreparedRoute.of([(0, 0), (100, 0), (100, 100), (0, 0)])
    acc = new_accumulator(0.01)
    a_c = np.zeros(3)
    path = [(0.0, 0.5), (50.0, 0.0), (100.0, 0.0), (100.0, 100.0), (50.0, 50.0), (0.5, 0.0)]
    got = []
    for n, e in path:
        gather_tick(acc, _state(n, e, 5.0), a_c, tr.kind, tr.fp, tr.waves, tr.grid, 2.0,
                    route.waypoints_ne, route.s_cum_m, 100.0)  # fmt: skip
        got.append(acc[FS_PROGRESS])
    L = 200.0 + math.hypot(100.0, 100.0)
    np.testing.assert_allclose(got[:4], [0.0, 50.0, 100.0, 200.0], atol=1e-9)
    assert got[4] == pytest.approx(200.0 + math.hypot(50.0, 50.0))
    assert got[5] == pytest.approx(L - 0.5 / math.sqrt(2.0), abs=1e-6)


# An octagon (45 deg turns, 306 m) that returns to its start over open flat ground: the
# goal, its last waypoint, is where the flight starts. (Sharper corners than these, 90 deg and
# more, are not flown round on open ground today: the nose looks into unseen space on each
# new leg, and the flight circles; see docs/outputs.md.)
CLOSED_ROUTE = """
name = "closed-route"
seed = 2
[flight]
start = [0, 0]
max_time_s = 150
[route]
waypoints = [[0, 0], [35.4, 14.6], [50, 50], [35.4, 85.4], [0, 100], [-35.4, 85.4],
             [-50, 50], [-35.4, 14.6], [0, 0]]
[terrain]
kind = "flat"
"""


@pytest.mark.slow
def test_a_route_that_returns_to_its_start_is_reached_only_after_flying_it():
    sc = loads_scenario(CLOSED_ROUTE)
    r = fly(sc)
    s = r.summary
    assert s["outcome"] == "reached", s["outcome_message"]
    length = 8 * 2 * 50.0 * math.sin(math.radians(22.5))
    assert s["route_length_m"] == pytest.approx(length, rel=1e-3)
    assert s["progress_m"] >= s["route_length_m"] - sc.route.goal_radius_m
    # flown, not "reached" at the start (it was, at t = 0.01 s, by proximity alone)
    assert s["distance_m"] > 0.9 * length
    assert s["flight_time_s"] > 0.9 * length / sc.flight.speed_mps
    n, e = r.column("north_m"), r.column("east_m")
    assert np.max(n) > 40.0 and np.max(e) > 90.0 and np.min(n) < -40.0  # it went round


GAP_ROW = Path(__file__).parent / "data" / "scenarios" / "gap_row.toml"


def _fly_at(log_rate_hz: float):
    return fly(load_scenario(GAP_ROW, [("sim.log_rate_hz", log_rate_hz)]))


@pytest.mark.slow
def test_the_summary_is_the_flight_s_whatever_the_log_rate():
    # The same flight logged at 0.1 Hz (a row every 10 s), 20 Hz and at every base tick:
    # one summary (the log's rows differ); at every tick the log's own figures agree with it.
    low, mid, every = _fly_at(0.1), _fly_at(20.0), _fly_at(100.0)
    assert low.log.num_rows < 8 < mid.log.num_rows < every.log.num_rows
    a = {k: v for k, v in low.summary.items() if k not in WALL_KEYS}
    b = {k: v for k, v in mid.summary.items() if k not in WALL_KEYS}
    c = {k: v for k, v in every.summary.items() if k not in WALL_KEYS}
    assert a == b == c
    s = c
    agl = every.column("h_agl_m")
    assert s["mean_agl_m"] == pytest.approx(float(np.mean(agl)), rel=1e-12)
    assert s["max_agl_m"] == pytest.approx(float(np.max(agl)), rel=1e-12)
    assert s["min_skid_agl_m"] == pytest.approx(float(np.min(every.column("skid_agl_m"))))
    assert s["max_cross_track_m"] == pytest.approx(float(np.max(every.column("cross_track_m"))))
    assert s["max_bank_deg"] == pytest.approx(float(np.max(np.abs(every.column("phi_deg")))))
    assert s["max_pitch_deg"] == pytest.approx(float(np.max(np.abs(every.column("theta_deg")))))
    assert s["max_speed_mps"] == pytest.approx(float(np.max(every.column("speed_mps"))))
    n, e = every.column("north_m"), every.column("east_m")
    assert s["distance_m"] == pytest.approx(float(np.sum(np.hypot(np.diff(n), np.diff(e)))))
    mode = np.asarray(every.log.column("mode").to_pylist())[:-1]  # the ticks flown
    for m, t_m in s["mode_time_s"].items():
        assert t_m == pytest.approx(np.sum(mode == m) * 0.01, abs=1e-9), m
    assert sum(s["mode_time_s"].values()) == pytest.approx(s["flight_time_s"])
    # what the log's two rows at 0.1 Hz would have said (the bug: distance 385 m, not 421)
    n_lo, e_lo = low.column("north_m"), low.column("east_m")
    assert float(np.sum(np.hypot(np.diff(n_lo), np.diff(e_lo)))) < s["distance_m"]


@pytest.mark.slow
def test_a_blind_flight_collides_at_the_same_tick_whatever_the_log_rate():
    # With a 1 m sensor (blind) and the safety layer off, fig7's trees are flown
    # into at 14.3 s; at sim.log_rate_hz = 0.1 the flight was "reached", not collided.
    def blind(hz):
        return fly(
            load_scenario(
                "fig7",
                [
                    ("sensor.max_range_m", 1),
                    ("guidance.safety_layer", False),
                    ("sim.log_rate_hz", hz),
                ],
            )  # fmt: skip
        ).summary

    low, high = blind(0.1), blind(20.0)
    assert low["outcome"] == high["outcome"] == "collided"
    assert low["flight_time_s"] == high["flight_time_s"] == pytest.approx(14.32, abs=0.05)
    assert low["min_clearance_m"] == high["min_clearance_m"] <= 0.0
