"""The guidance as a whole (Fig. 2's first four blocks) and the safe speed (Sec. II.B)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from noeflight.control.params import AutopilotParams
from noeflight.guidance import ContourOnlyGuidance, Guidance, GuidanceParams, make_guidance
from noeflight.guidance.params import stopping_distance
from noeflight.guidance.safe_speed import climb_limited_speed, safe_speed
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.params import DatabaseParams
from noeflight.vehicle.geometry import BodyShape

P = GuidanceParams()
BODY = BodyShape(
    rotor_center_B=(0.0, 0.0, -2.0),
    rotor_radius_m=6.7,
    rotor_half_thickness_m=0.2,
    fuselage_a_B=(4.5, 0.0, 0.0),
    fuselage_b_B=(-9.0, 0.0, 0.0),
    fuselage_radius_m=1.2,
    skid_below_cg_m=2.0,
)
V = 7.7166  # 15 kt
CLEAR = 3.048  # 10 ft
ROUTE = [(0.0, 0.0), (400.0, 0.0)]
H0 = CLEAR + BODY.skid_below_cg_m  # nominal cg altitude over flat ground at 0


def db_of(*boxes):
    """Flat ground at 0 (the prior) with boxes (n0, n1, e0, e1, top), every cell seen."""

    def h(n, e):
        n, e = np.asarray(n, dtype=float), np.asarray(e, dtype=float)
        out = np.zeros(np.broadcast(n, e).shape)
        for n0, n1, e0, e1, top in boxes:
            out = np.where((n >= n0) & (n < n1) & (e >= e0) & (e < e1), top, out)
        return out

    db = InertialDatabase(
        lambda n, e: np.zeros(np.broadcast(n, e).shape), (0.0, 0.0), DatabaseParams()
    )
    n_c, e_c = db.cell_centers()
    nn, ee = np.meshgrid(n_c, e_c, indexing="ij")
    db.heights[:] = h(nn, ee).astype(np.float32)
    db.seen[:] = True
    return db


def state(n=0.0, e=0.0, h=H0, vn=V, ve=0.0):
    return np.array([n, e, -h]), np.array([vn, ve, 0.0])


# ---------------------------------------------------------------- safe speed
def test_safe_speed_is_the_largest_that_stops_in_the_room():
    # v^2 / 3 + v = 30 - 5  ->  v = (-3 + sqrt(9 + 300)) / 2 = 7.2892
    v = safe_speed(30.0, 10.0, 1.5, 1.0, 5.0)
    assert v == pytest.approx((-3.0 + math.sqrt(309.0)) / 2.0)
    assert stopping_distance(v, 1.5, 1.0) == pytest.approx(25.0)
    assert stopping_distance(v + 0.01, 1.5, 1.0) > 25.0


def test_safe_speed_nominal_when_there_is_room_and_zero_without():
    assert safe_speed(150.0, V, 1.5, 1.0, 5.0) == V
    assert safe_speed(5.0, V, 1.5, 1.0, 5.0) == 0.0


def test_climb_limited_speed_hand_worked():
    # 10 m to climb 20 m ahead at 3 m/s after 1 s: v = 20 / (10 / 3 + 1) = 4.615 m/s.
    s = np.array([0.0, 10.0, 20.0])
    req = np.array([0.0, 0.5, 10.0])  # 0.5 m is within the 1 m tolerance: ignored
    v = climb_limited_speed(s, req, 0.0, V, 3.0, 1.0, 1.0)
    assert v == pytest.approx(20.0 / (10.0 / 3.0 + 1.0))
    assert climb_limited_speed(s, np.zeros(3), 0.0, V, 3.0, 1.0, 1.0) == V


def test_continuous_climb_limit_is_continuous_in_the_shortfall_and_hand_worked():
    # The point under the disc (s = 0), 1.5 m short with a 1 m tolerance: the step limit
    # stops the helicopter; the continuous one counts the 0.5 m excess at the response
    # distance (V x 1 s): v = V / (0.5 / 3 + 1).
    s = np.array([0.0, 0.5, 40.0])
    req = np.array([1.5, 1.5, 0.0])
    assert climb_limited_speed(s, req, 0.0, V, 3.0, 1.0, 1.0) == 0.0
    got = climb_limited_speed(s, req, 0.0, V, 3.0, 1.0, 1.0, continuous=True)
    assert got == pytest.approx(V / (0.5 / 3.0 + 1.0))
    # Continuous: from just within the tolerance to just beyond it the limit stays near V
    # (the step limit jumps from V to 0 there); and it falls monotonically as the excess grows.
    shortfalls = np.linspace(0.9, 4.0, 32)
    lims = [
        climb_limited_speed(s, np.array([h, h, 0.0]), 0.0, V, 3.0, 1.0, 1.0, continuous=True)
        for h in shortfalls
    ]
    assert np.all(np.diff(lims) <= 0.0)
    assert max(abs(np.diff(lims))) < 0.05 * V
    # far ahead the two differ by the tolerance only: 15 m to climb 40 m ahead
    far = np.array([0.0, 0.0, 15.0])
    assert climb_limited_speed(s, far, 0.0, V, 3.0, 1.0, 1.0) == pytest.approx(40.0 / 6.0)
    assert climb_limited_speed(s, far, 0.0, V, 3.0, 1.0, 1.0, continuous=True) == pytest.approx(
        40.0 / (14.0 / 3.0 + 1.0)
    )


# ---------------------------------------------------------------- the "paper" law
def test_open_field_is_direct_at_nominal_speed_and_clearance():
    g = Guidance(P, BODY, ROUTE, V, CLEAR)
    out = g.update(*state(), 0.0, db_of())
    assert out.mode == "direct"
    assert out.reference_ne == pytest.approx((V * P.reference_lookahead_s, 0.0))
    assert out.command.end_ne == out.reference_ne
    assert out.command.speed_mps == V and out.safe_speed_mps == V
    assert out.command.r_zd_m == pytest.approx(-H0) and out.h_cmd_m == pytest.approx(H0)
    assert out.command.gamma_rad == 0.0 and out.command.heading_rad is None
    assert [k for k, _ in out.events] == ["direct"]
    # No change, no event.
    assert g.update(*state(n=1.0), 0.0, db_of()).events == ()


def test_obstacle_ahead_turns_left_around_its_edge():
    # A wall 40 m ahead from 10 m left to 40 m right: the left edge needs less deviation.
    db = db_of((40, 44, -10, 40, 10.0))
    g = Guidance(P, BODY, ROUTE, V, CLEAR)
    out = g.update(*state(), 0.0, db)
    assert out.mode == "turn_left"
    assert [k for k, _ in out.events] == ["turn_left"]
    end = np.asarray(out.command.end_ne)
    # The path passes the wall's south-west corner (40, -10) at half-width + margin or more.
    w = BODY.half_width_m + P.safety_margin_m
    corner = np.array([40.0, -10.0])
    t = np.clip(np.dot(corner, end) / np.dot(end, end), 0.0, 1.0)
    assert np.hypot(*(corner - t * end)) >= w - 1e-9
    assert math.atan2(end[1], end[0]) < 0.0  # to the left (west) of north
    assert 0.0 < out.command.speed_mps <= V


def test_dead_end_hover_turn_alerts_the_pilot_then_contour_when_pointing():
    # A U of walls open to the south: no turning point within 75 deg of north.
    db = db_of((20, 24, -60, 60, 12.0), (-40, 24, -64, -60, 12.0), (-40, 24, 60, 64, 12.0))
    g = Guidance(P, BODY, ROUTE, V, CLEAR)
    psi = math.radians(30.0)
    out = g.update(*state(vn=0.0), psi, db)
    assert out.mode == "hover_turn"
    assert [k for k, _ in out.events] == ["hover_turn", "pilot_alert"]
    assert out.command.speed_mps == 0.0 and out.command.end_ne == (0.0, 0.0)
    assert out.command.heading_rad == pytest.approx(0.0)  # toward the reference bearing
    out = g.update(*state(vn=0.0), math.radians(3.0), db)
    assert out.mode == "contour" and [k for k, _ in out.events] == ["contour"]
    assert out.command.end_ne == out.reference_ne and out.command.heading_rad is None
    # Climbing over a 12 m wall 20 m ahead: slowed by the climb, command above the clearance.
    assert 0.0 < out.command.speed_mps < V
    assert out.command.gamma_rad > 0.0


def test_same_inputs_same_outputs_after_reset():
    db = db_of((40, 44, -10, 40, 10.0))
    g = Guidance(P, BODY, ROUTE, V, CLEAR)
    a = [g.update(*state(n=k * 0.77), 0.0, db) for k in range(5)]
    g.reset()
    b = [g.update(*state(n=k * 0.77), 0.0, db) for k in range(5)]
    assert [x.command for x in a] == [y.command for y in b]
    assert [x.events for x in a] == [y.events for y in b]


# ---------------------------------------------------------------- the "contour-only" law
def test_contour_only_goes_straight_and_climbs_over():
    db = db_of((25, 35, -20, 20, 8.0))
    g = make_guidance(
        replace(P, law="contour-only"), BODY, ROUTE, V, CLEAR, autopilot=AutopilotParams()
    )
    assert isinstance(g, ContourOnlyGuidance)
    out = g.update(*state(), 0.0, db)
    assert out.mode == "contour"
    assert out.command.end_ne == out.reference_ne  # on the route, no lateral deviation
    assert out.command.gamma_rad > 0.0 and out.h_cmd_m > H0
    g.reset()  # (the climb-limited speed would come back at climb_speed_recovery_mps2)
    clear = g.update(*state(n=200.0), 0.0, db_of())
    assert clear.mode == "direct" and clear.command.speed_mps == V


def test_law_factory():
    assert isinstance(
        make_guidance(P, BODY, ROUTE, V, CLEAR, autopilot=AutopilotParams()), Guidance
    )
    from noeflight.guidance.vfh import VfhGuidance

    assert isinstance(
        make_guidance(replace(P, law="vfh"), BODY, ROUTE, V, CLEAR, autopilot=AutopilotParams()),
        VfhGuidance,
    )
    with pytest.raises(ValueError):
        make_guidance(replace(P, law="nope"), BODY, ROUTE, V, CLEAR, autopilot=AutopilotParams())


def test_climb_limited_speed_recovers_at_its_rate():
    # Contour-only over a 3 m block under the rotor disc (the body 3 m short of the clearance
    # there): the climb-limited speed is 0. Next cycle the block is gone: the speed comes back
    # by climb_speed_recovery_mps2 x the cycle at most (1 m/s^2 x 0.1 s), not in one step; with
    # the key at 0, at once. A cut is always at once.
    block = db_of((-10, 10, -10, 10, 3.0))
    for rate, first_back in ((1.0, 0.1), (0.0, V)):
        params = replace(
            P, law="contour-only", climb_speed_recovery_mps2=rate, climb_limit_continuous=False
        )
        g = make_guidance(params, BODY, ROUTE, V, CLEAR, autopilot=AutopilotParams())
        assert g.update(*state(), 0.0, block).command.speed_mps == 0.0
        back = g.update(*state(n=1.0), 0.0, db_of()).command.speed_mps
        assert back == pytest.approx(first_back)
        if rate:
            again = g.update(*state(n=2.0), 0.0, db_of()).command.speed_mps
            assert again == pytest.approx(0.2)
            assert g.update(*state(n=3.0), 0.0, block).command.speed_mps == 0.0
