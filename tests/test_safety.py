"""The safety layer (guidance/safety.py) on synthetic databases: the known-free room,
the sensor's blind band, the nose leading, turns on the spot sweeping the tail, the NOE
attitude limit; and the database's knowledge (carving, the body's footprint)."""

import math
from dataclasses import replace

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


# ---------------------------------------------------------------- descents and looking
def _looked_over_band(db, n0, n1, ceiling_m):
    """Cells between north n0 and n1 looked over by rays at ceiling_m, never returned from."""
    nn, _ = centres(db)
    m = (nn >= n0) & (nn < n1)
    db.seen[m] = False
    db.ceiling[m] = ceiling_m


def test_a_descent_is_held_while_the_room_at_the_commanded_height_would_not_stop():
    # Flying north at 15 kt with the skids at 8 m over a wood looked over at 6 m from north
    # 20 on (what stands under the rays is unknown): at 8 m the way is free, at 3 m (the
    # command) the looked-over cells block 13 m ahead, too short to stop from 15 kt.
    db = flat_db()
    _looked_over_band(db, 20.0, 80.0, 6.0)
    cg_below = BODY.skid_below_cg_m
    p_W = np.array([1.0, 1.0, -(8.0 + cg_below)])
    cmd = PathCommand((60.0, 1.0), V, 0.0, -(3.0 + cg_below))
    v_W = np.array([V, 0.0, 0.0])
    on = layer(replace(P, descent_room_check=True))
    off = layer(replace(P, descent_room_check=False))
    out, _ = on.apply(_gout(cmd), p_W, v_W, 0.0, db)
    assert out.command.r_zd_m == pytest.approx(p_W[2])  # the present height is held
    assert out.command.speed_mps == pytest.approx(V)  # and the speed, free at that height
    out_off, _ = off.apply(_gout(cmd), p_W, v_W, 0.0, db)
    assert out_off.command.r_zd_m == pytest.approx(cmd.r_zd_m)
    # with the wood seen (its crowns 6 m high, the ground between them free), the room at
    # 3 m is the crowns': the descent is still held; with open ground it is allowed
    db_open = flat_db()
    out, _ = on.apply(_gout(cmd), p_W, v_W, 0.0, db_open)
    assert out.command.r_zd_m == pytest.approx(cmd.r_zd_m)


def test_a_sink_under_way_is_arrested_where_the_room_below_would_not_stop():
    # The same wood, the command at the present height, but sinking at 3 m/s: arrested
    # v t_r + v^2 / (2 a) = 3 + 3 = 6 m lower, at 2 m, where the band blocks 13 m ahead: the
    # present height is commanded, level (not a braking flare, whose pitch would swing the tail
    # boom down into the crowns); the speed is kept. Level flight is left alone.
    db = flat_db()
    _looked_over_band(db, 20.0, 80.0, 6.0)
    cg_below = BODY.skid_below_cg_m
    p_W = np.array([1.0, 1.0, -(8.0 + cg_below)])
    cmd = PathCommand((60.0, 1.0), V, -0.1, p_W[2] + 1.0)  # the law: 1 m lower, descending
    on = layer(replace(P, descent_room_check=True))
    room_low = on.room(db, (1.0, 1.0), 0.0, 2.0, 0.0, 60.0)
    assert safe_speed(room_low, V, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m) < V
    out, st = on.apply(_gout(cmd), p_W, np.array([V, 0.0, 3.0]), 0.0, db)
    assert st.descent_held
    assert out.command.r_zd_m == pytest.approx(p_W[2]) and out.command.gamma_rad == 0.0
    assert out.command.speed_mps == pytest.approx(V)
    level = PathCommand((60.0, 1.0), V, 0.0, p_W[2])
    out, st = on.apply(_gout(level), p_W, np.array([V, 0.0, 3.0]), 0.0, db)  # sink alone
    assert st.descent_held and out.command.r_zd_m == pytest.approx(p_W[2])
    out, st = on.apply(_gout(level), p_W, np.array([V, 0.0, 0.0]), 0.0, db)
    assert not st.descent_held and out.command.speed_mps == pytest.approx(V)
    out, st = on.apply(_gout(level), p_W, np.array([V, 0.0, 3.0]), 0.0, flat_db())  # open
    assert not st.descent_held


def test_nearly_stopped_before_unknown_the_nose_turns_to_look_at_it():
    # A hover whose way (15 deg right of the nose) is ended by cells never looked at beside
    # the helicopter (outside the field of view, and nearer than the sensor sees the ground):
    # without looking it would wait there for ever; with look_at_unknown the heading is
    # commanded towards the cell that ends the room.
    db = flat_db()
    nn, ee = centres(db)
    db.seen[(ee > 7.0) & (ee < 12.0) & (nn > -2.0) & (nn < 40.0)] = False
    p_W = np.array([1.0, 1.0, -(H_LOW + BODY.skid_below_cg_m)])
    b = math.radians(15.0)
    cmd = PathCommand((1.0 + 40 * math.cos(b), 1.0 + 40 * math.sin(b)), V, 0.0, p_W[2])
    look = layer(replace(P, look_at_unknown=True))
    wait = layer(replace(P, look_at_unknown=False))
    out_w, st_w = wait.apply(_gout(cmd), p_W, np.zeros(3), 0.0, db)
    assert out_w.command.speed_mps < P.creep_speed_mps and out_w.command.heading_rad is None
    core = look.room_core(db, (1.0, 1.0), b, H_LOW, 0.0, 60.0)
    assert core.block_code == 2
    out, st = look.apply(_gout(cmd), p_W, np.zeros(3), 0.0, db)
    assert st.nose_turn
    want = math.atan2(core.block_e - 1.0, core.block_n - 1.0)
    assert out.command.heading_rad == pytest.approx(want)
    assert math.degrees(want) > P.yaw_check_deg


def test_straight_down_not_below_what_may_stand_under_the_body():
    # Hovering with the skids at 11 m over cells flown over at that height but never
    # returned from (the top of a wall passed in a climb): told to come down to 3 m, the
    # command stops at what may stand there (11 m + the tolerance, so here: the present
    # height). With the cells seen (bare ground) the descent is allowed.
    db = flat_db()
    nn, ee = centres(db)
    under = np.hypot(nn - 1.0, ee - 1.0) < 10.0
    db.seen[under] = False
    db.ceiling[under] = 11.0
    cg_below = BODY.skid_below_cg_m
    p_W = np.array([1.0, 1.0, -(11.0 + cg_below)])
    cmd = PathCommand((1.0, 1.0), 0.0, 0.0, -(3.0 + cg_below))
    on = layer(replace(P, descent_room_check=True))
    out, _ = on.apply(_gout(cmd), p_W, np.zeros(3), 0.0, db)
    assert out.command.r_zd_m == pytest.approx(p_W[2])
    out, _ = on.apply(_gout(cmd), p_W, np.zeros(3), 0.0, flat_db())
    assert out.command.r_zd_m == pytest.approx(cmd.r_zd_m)
    # a rise of at most obstacle_rise_m above the prior is terrain: it does not hold it
    db.ceiling[under] = P.obstacle_rise_m * 0.9
    out, _ = on.apply(_gout(cmd), p_W, np.zeros(3), 0.0, db)
    assert out.command.r_zd_m == pytest.approx(cmd.r_zd_m)


def test_noe_attitude_limit_counts_the_crowns_under_the_body():
    # 4 m above a wood whose crowns reach 12 m (CG at 16 m) beside the centre of gravity,
    # within the body's reach (the CG over a gap): measured from the ground under the CG the
    # limit is the full phi_max; from the crowns under the body's reach it is what 4 m
    # allows, as over open ground 4 m up.
    db = flat_db()
    put_box(db, -20, 20, 4, 20, 12.0)
    p_W = np.array([1.0, 1.0, -16.0])
    cmd = PathCommand((60.0, 1.0), V, 0.0, p_W[2])
    on = layer(replace(P, tilt_over_obstacles=True))
    off = layer(replace(P, tilt_over_obstacles=False))
    v_W = np.array([V, 0.0, 0.0])
    _, st_on = on.apply(_gout(cmd), p_W, v_W, 0.0, db)
    _, st_off = off.apply(_gout(cmd), p_W, v_W, 0.0, db)
    assert st_off.tilt_max_rad == pytest.approx(math.radians(30.0))
    assert st_on.tilt_max_rad == pytest.approx(on.tilt_limit(4.0))
    assert st_on.tilt_max_rad < math.radians(25.0)


def test_a_bearing_on_the_nose_cones_edge_is_inside_the_cone():
    # The nose leading sends the helicopter along psi +- cone_rad; the blind band must apply
    # there as inside the cone, whatever the rounding of the bearing's difference from psi (a
    # 3 kt street start hovered to its timeout on that edge).
    sl = layer()
    db = flat_db(known=False)
    p_W = np.array([1.0, 1.0, -(H_LOW + BODY.skid_below_cg_m)])
    psi = math.radians(-20.0)
    occupy_body(db, BODY, TAIL, p_W, psi)
    for k in range(200):  # many headings: some put psi + cone a rounding outside the cone
        psi_k = psi + 1e-3 * k
        edge = psi_k + sl.cone_rad
        inside = psi_k + 0.999 * sl.cone_rad
        r_edge = sl.room(db, (1.0, 1.0), edge, H_LOW, psi_k, 40.0)
        r_in = sl.room(db, (1.0, 1.0), inside, H_LOW, psi_k, 40.0)
        assert r_edge > 0.5 * r_in, k


def test_a_cold_start_steers_within_what_has_been_seen_instead_of_braking():
    """fig6's first 2 s: at 15 kt, a path 10 deg right of the nose closes on the cells beside
    the body that were never in view (their squares within the rotor's reach); the room along
    it blinked to 0.5 m each time a cell was passed, and the sticks flipped between braking and
    accelerating. With steer_within_seen_steps the direction turns towards the nose, where the
    sensor has looked, at the speed flown; without it the speed is cut."""
    db = flat_db(known=False)
    p_W = np.array([1.0, 1.0, -(H_LOW + BODY.skid_below_cg_m)])
    occupy_body(db, BODY, TAIL, p_W, 0.0)
    nn, ee = centres(db)
    db.seen[(nn > 6.0) & (np.abs(ee - 1.0) < 0.6 * (nn - 5.5))] = True  # the cone ahead
    b = math.radians(10.0)
    cmd = PathCommand((1.0 + 60 * math.cos(b), 1.0 + 60 * math.sin(b)), V, 0.0, p_W[2])
    v_W = np.array([V, 0.0, 0.0])
    off = layer(P)  # the default: off
    out0, st0 = off.apply(_gout(cmd), p_W, v_W, 0.0, db)
    core = off.room_core(db, (1.0, 1.0), b, H_LOW, 0.0, 60.0)
    assert core.block_code == 2 and core.room < 5.0  # a cell beside the body, never seen
    assert out0.command.speed_mps < 0.5 * V  # braking for it
    on = layer(replace(P, steer_within_seen_steps=4))
    out, st = on.apply(_gout(cmd), p_W, v_W, 0.0, db)
    bearing = math.atan2(out.command.end_ne[1] - 1.0, out.command.end_ne[0] - 1.0)
    assert 0.0 <= bearing < b  # towards the nose
    assert out.command.speed_mps == pytest.approx(V)  # at the speed flown
    # ... and only as far as has been seen: the room along it stops that speed
    room = on.room(db, (1.0, 1.0), bearing, H_LOW, 0.0, 80.0)
    stop = V * P.stop_reaction_s + V * V / (2 * P.stop_decel_mps2) + P.stop_margin_m
    assert room >= st.room_m - 1e-9 and st.room_m >= stop
