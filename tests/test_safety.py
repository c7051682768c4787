"""The safety layer (guidance/safety.py) on synthetic databases: the known-free room,
the sensor's blind band, the nose leading, turns on the spot sweeping the tail, the NOE
attitude limit; and the database's knowledge (carving, the body's footprint)."""

import math

import numpy as np
import pytest

from noeflight.control.command import PathCommand
from noeflight.guidance.guidance import GuidanceOutput
from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.safe_speed import descent_limited_speed, safe_speed
from noeflight.guidance.safety import SafetyLayer, occupy_body, tail_parts
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.params import DatabaseParams
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import VEHICLE_MODELS

P = GuidanceParams()
BODY = body_shape(VEHICLE_MODELS["generic"]())
R = BODY.half_width_m
TAIL = tail_parts(BODY, R)
V = 7.7166
H_LOW = 3.048  # skids at 10 ft over flat ground at 0


def layer(params=P):
    return SafetyLayer(
        params,
        BODY,
        fov_rad=math.radians(60.0),
        mount_forward_m=4.5,
        speed_mps=V,
        phi_max_rad=math.radians(30.0),
    )


def flat_db(known=True):
    db = InertialDatabase(
        lambda n, e: np.zeros(np.broadcast(n, e).shape), (0.0, 0.0), DatabaseParams()
    )
    if known:
        db.seen[:] = True
    return db


def centres(db):
    n_c, e_c = db.cell_centers()
    return np.meshgrid(n_c, e_c, indexing="ij")


def put_box(db, n0, n1, e0, e1, top):
    nn, ee = centres(db)
    m = (nn >= n0) & (nn < n1) & (ee >= e0) & (ee < e1)
    db.heights[m] = top
    db.seen[m] = True


def room(db, bearing_deg, psi_deg=0.0, max_len=60.0, p=(1.0, 1.0), h_low=H_LOW):
    return layer().room(db, p, math.radians(bearing_deg), h_low, math.radians(psi_deg), max_len)


# ---------------------------------------------------------------- the known-free room
def test_room_is_the_distance_to_a_seen_obstacle_less_the_reach_and_margin():
    db = flat_db()
    put_box(db, 40, 44, -10, 10, 8.0)  # a wall across the way, face at north 40
    got = room(db, 0.0)
    want = 40.0 - 1.0 - (R + P.room_obstacle_margin_m)  # from north 1
    assert want - 0.05 <= got <= want + 0.05
    # nothing rising more than obstacle_rise_m above the prior is in the way: terrain
    db2 = flat_db()
    put_box(db2, 40, 44, -10, 10, 2.5)
    assert room(db2, 0.0) == 60.0
    # an obstacle below the body's lowest point does not block (it is being flown over)
    assert room(db, 0.0, h_low=9.0) == 60.0


def test_cells_never_looked_at_block_the_room_except_the_blind_band_ahead():
    db = flat_db(known=False)
    # a cold start: only the body's footprint is known, and a cone ahead from 12 m on
    occupy_body(db, BODY, TAIL, np.array([1.0, 1.0, -(H_LOW + BODY.skid_below_cg_m)]), 0.0)
    nn, ee = centres(db)
    cone = (nn - 5.5 > 0) & (np.abs(np.degrees(np.arctan2(ee - 1.0, nn - 5.5))) <= 30.0)
    db.seen[cone] = True
    # straight ahead: the tips' band nearer than ~23 m is the sensor's blind band: allowed
    assert room(db, 0.0) == 60.0
    # 40 deg off the nose: into cells never looked at, a few metres at most
    assert room(db, 40.0) < 3.0
    assert room(db, -90.0) < 1.0
    # the same bearing with the nose on it is blind-band again (psi 40): but its cone was not
    # seen, so beyond the blind band it stops
    assert room(db, 40.0, psi_deg=40.0) < 30.0


def test_flying_along_a_wall_already_within_reach_is_allowed_nearing_it_is_not():
    db = flat_db()
    put_box(db, -40, 80, 8, 10, 8.0)  # a wall to the east: cells from east 8 (7 m from e = 1)
    assert room(db, 0.0) == 60.0  # along it: the distance does not shrink
    assert room(db, 180.0) == 60.0
    assert room(db, 30.0) < 1.0  # towards it
    assert room(db, -30.0) == 60.0  # away from it


def test_the_room_limits_the_speed_and_the_nose_leads():
    db = flat_db(known=False)
    sl = layer()
    p_W = np.array([1.0, 1.0, -(H_LOW + BODY.skid_below_cg_m)])
    occupy_body(db, BODY, TAIL, p_W, 0.0)
    nn, ee = centres(db)
    db.seen[(nn > 6.0) & (np.abs(ee - 1.0) < 0.6 * (nn - 5.5))] = True  # the cone ahead
    # the law asks for a path 70 deg right, into space never looked at, at 15 kt
    cmd = PathCommand((1.0 + 46.0 * math.cos(1.22), 1.0 + 46.0 * math.sin(1.22)), V, 0.0, -5.0)
    out, st = sl.apply(_gout(cmd), p_W, np.array([V, 0.0, 0.0]), 0.0, db)
    bearing = math.degrees(math.atan2(out.command.end_ne[1] - 1.0, out.command.end_ne[0] - 1.0))
    assert bearing == pytest.approx(20.0, abs=0.5)  # through the nose cone's edge
    # ... at what the room along the edge allows
    assert (
        out.command.speed_mps
        <= safe_speed(st.room_m, V, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m) + 1e-9
    )
    # braking hard at 15 kt: no turn meanwhile (the heading is held)
    assert out.command.heading_rad is None
    # slower (2 m/s): behind the helicopter nothing has been looked at, so the tail may not
    # swing there and the heading is not commanded
    slow = np.array([2.0, 0.0, 0.0])
    out, st = sl.apply(_gout(cmd), p_W, slow, 0.0, db)
    assert st.yaw_blocked == 2 and out.command.heading_rad is None
    # with its surroundings seen, the nose is commanded to the direction
    nn, ee = centres(db)
    db.seen[np.hypot(nn - 1.0, ee - 1.0) < 14.0] = True
    out, st = sl.apply(_gout(cmd), p_W, slow, 0.0, db)
    assert st.nose_turn and not st.yaw_blocked
    assert out.command.heading_rad == pytest.approx(1.22)
    # a hover, told to go 90 deg right on a cold start: it moves only within the nose cone
    db2 = flat_db(known=False)
    occupy_body(db2, BODY, TAIL, p_W, 0.0)
    db2.seen[(nn > 6.0) & (np.abs(ee - 1.0) < 0.6 * (nn - 5.5))] = True
    cmd = PathCommand((1.0, 40.0), V, 0.0, -5.0)
    out, st = sl.apply(_gout(cmd), p_W, np.zeros(3), 0.0, db2)
    b = math.degrees(math.atan2(out.command.end_ne[1] - 1.0, out.command.end_ne[0] - 1.0))
    assert abs(b) <= 20.5 or out.command.speed_mps == 0.0


def test_a_turn_on_the_spot_may_not_sweep_the_tail_into_a_wall():
    db = flat_db()
    put_box(db, -40, 80, -10, -8, 8.0)  # a wall to the west: cells from 8 m off the centre
    sl = layer()
    p_ne = (0.0, 0.0)
    # nose right: the tail (8.25 m aft, tail rotor 1.3 m) swings west into the wall
    assert sl.yaw_sweep(db, p_ne, 0.0, math.radians(60.0), H_LOW) == 1
    # nose left: the tail swings east, away from it
    assert sl.yaw_sweep(db, p_ne, 0.0, math.radians(-60.0), H_LOW) == 0
    # unknown behind (a cold start): not free either
    db2 = flat_db(known=False)
    assert sl.yaw_sweep(db2, p_ne, 0.0, math.radians(-30.0), H_LOW) == 2


def test_noe_attitude_limit_keeps_the_tail_off_the_ground():
    sl = layer()
    h_cg = H_LOW + BODY.skid_below_cg_m  # 10 ft
    tilt = sl.tilt_limit(h_cg)
    # nose up by the limit: the tail boom's end (7.94 m aft, radius 1.2) is attitude_clearance_m
    # above the ground or more, and 1 deg more would not be
    low = 7.944 * math.sin(tilt) + 1.2
    assert h_cg - low >= P.attitude_clearance_m - 0.05
    assert h_cg - (7.944 * math.sin(tilt + math.radians(1.0)) + 1.2) < P.attitude_clearance_m
    assert math.degrees(tilt) == pytest.approx(17.5, abs=1.0)
    assert sl.tilt_limit(100.0) == pytest.approx(math.radians(30.0))  # high: phi_max
    assert sl.tilt_limit(2.0) == pytest.approx(math.radians(P.min_tilt_deg))  # never below


def test_descent_limited_speed_hand_worked():
    # 12 m below, 20 m ahead, at 3 m/s after 1 s: v = 20 / (12 / 3 + 1) = 4 m/s
    s = np.array([0.0, 10.0, 20.0])
    req = np.array([0.0, -2.0, -12.0])  # -2 m is within the 3 m tolerance
    assert descent_limited_speed(s, req, 0.0, V, 3.0, 1.0, 3.0) == pytest.approx(4.0)
    assert descent_limited_speed(s, np.zeros(3), 0.0, V, 3.0, 1.0, 3.0) == V


# ---------------------------------------------------------------- the database's knowledge
def test_carving_marks_the_ground_a_ray_passed_low_over_and_no_more():
    db = flat_db(known=False)
    origin = np.array([0.0, 0.0, -5.0])  # 5 m up
    hit = np.array([[41.0, 1.0, 0.0]])  # a ground return 41 m north
    db.fuse(hit)
    db.carve(origin, hit)
    i, j, _ = db.cell_index(np.array([41.0, 31.0, 5.0]), np.array([1.0, 1.0, 1.0]))
    assert db.seen[i[0], j[0]]
    # 10 m back the ray was 5 * 10 / 41 = 1.22 m up; 36 m back (beyond carve_back_m = 40? no:
    # 36 < 40) 4.39 m up
    assert db.ceiling[i[1], j[1]] == pytest.approx(5.0 * 10.0 / 41.0, abs=0.15)
    assert db.ceiling[i[2], j[2]] == pytest.approx(5.0 * 36.0 / 41.0, abs=0.15)
    # a cell off the ray's line is untouched
    k, m, _ = db.cell_index(np.array([21.0]), np.array([9.0]))
    assert db.ceiling[k[0], m[0]] == np.inf
    known = db.known()
    assert known[i[1], j[1]] and not known[k[0], m[0]]


def test_the_body_footprint_is_known_at_its_lowest_point():
    db = flat_db(known=False)
    occupy_body(db, BODY, TAIL, np.array([0.0, 0.0, -(H_LOW + BODY.skid_below_cg_m)]), 0.0)
    nn, ee = centres(db)
    r = np.hypot(nn, ee)
    assert np.all(db.ceiling[r <= R - 1.5] == np.float32(H_LOW))
    tail = (np.abs(ee) < 0.9) & (nn < -7.0) & (nn > -9.0)
    assert np.all(np.isfinite(db.ceiling[tail]))  # the tail boom's cells too
    assert np.all(db.ceiling[r > 11.0] == np.inf)


def _gout(cmd):
    return GuidanceOutput(
        command=cmd,
        mode="direct",
        reference_ne=cmd.end_ne,
        path_end_ne=cmd.end_ne,
        safe_speed_mps=cmd.speed_mps,
        h_cmd_m=-cmd.r_zd_m,
        events=(),
    )
