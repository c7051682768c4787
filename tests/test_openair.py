"""Open-air flights of autopilot + helicopter: the issue's demonstration requirements."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from noeflight.control.command import PathCommand
from noeflight.control.envelope import EnvelopeCase
from noeflight.control.params import AutopilotParams
from noeflight.sim.openair import (
    DEMO_DURATION_S,
    DEMO_WAYPOINTS_NEH,
    distance_to_polyline,
    fly_demo,
    fly_open_air,
    hover_state,
    run_open_air_demo,
)
from noeflight.sim.recorder import AUTOPILOT_COLUMNS
from noeflight.vehicle.params import HelicopterParams
from noeflight.vehicle.trim import trim

AP = AutopilotParams()
KT = 1852.0 / 3600.0


def _vec(log, prefix):
    return np.column_stack(
        [log[f"{prefix}_n_mps2"], log[f"{prefix}_e_mps2"], log[f"{prefix}_d_mps2"]]
    )


def _tilt_deg(a):
    return np.degrees(np.arctan2(np.hypot(a[:, 0], a[:, 1]), -a[:, 2]))


@pytest.fixture(scope="module")
def demo():
    log, _ = fly_demo()
    return log


def test_distance_to_polyline_by_hand():
    wp = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    pts = np.array([[5.0, 2.0], [12.0, 5.0], [-3.0, 4.0], [11.0, -1.0]])
    # (5,2): 2 from leg 1; (12,5): 2 from leg 2; (-3,4): 5 from (0,0); (11,-1): sqrt(2) from
    # the corner (10, 0).
    np.testing.assert_allclose(distance_to_polyline(pts, wp), [2.0, 2.0, 5.0, math.sqrt(2)])


def test_demo_path_tracking(demo):
    log = demo
    n, e = log["north_m"], log["east_m"]
    wp = np.array(DEMO_WAYPOINTS_NEH)
    # Straight legs: more than 40 m from any corner (25 m look-ahead before it, ~5 s of
    # settling after it) and past the first 40 m (the acceleration from hover).
    corners = wp[1:-1, :2]
    d_corner = np.min(np.hypot(n[:, None] - corners[:, 0], e[:, None] - corners[:, 1]), axis=1)
    flown = np.hypot(n - wp[0, 0], e - wp[0, 1]) > 40.0
    straight = (d_corner > 40.0) & (log["t_s"] > 5.0) & flown & (log["speed_mps"] > 5.0)
    assert straight.sum() > 400  # the mask is not empty: ~25 s of straight flight or more
    xt = log["cross_track_m"][straight]
    assert math.sqrt(np.mean(xt**2)) < 1.0
    # Altitude error against the commanded altitude, the whole flight (10 m climb included)
    assert np.max(np.abs(log["alt_err_m"])) < 0.5
    assert np.max(log["h_m"]) - np.min(log["h_m"]) > 9.5  # the climb was flown
    # Bank never beyond phi_max; the commanded acceleration never beyond A_max or phi_max
    assert np.max(np.abs(log["phi_deg"])) <= AP.phi_max_deg
    a_c = _vec(log, "ac")
    assert np.max(np.linalg.norm(a_c, axis=1)) <= AP.a_max_mps2 + 1e-9
    assert np.max(_tilt_deg(a_c)) <= AP.phi_max_deg + 1e-9
    # It flew the whole path at about 15 kt and came to a hover over the last waypoint.
    assert np.max(log["speed_mps"]) == pytest.approx(15 * KT, rel=0.1)
    assert math.hypot(n[-1] - wp[-1, 0], e[-1] - wp[-1, 1]) < 1.0
    assert log["speed_mps"][-1] < 0.2
    assert log["h_m"][-1] == pytest.approx(wp[-1, 2], abs=0.3)
    # The flown specific force follows the command (the fast loop and force inverse work):
    # RMS difference small against g.
    a_f = _vec(log, "af")
    assert math.sqrt(np.mean(np.sum((a_f - a_c) ** 2, axis=1))) < 0.5


def test_hover_turn_180_deg():
    x0 = hover_state((20.0, 30.0, -10.0), 0.0)
    cmd = PathCommand(end_ne=(20.0, 30.0), speed_mps=0.0, gamma_rad=0.0, r_zd_m=-10.0,
                      heading_rad=math.pi)  # fmt: skip
    log = fly_open_air(x0, lambda t, x: cmd, 20.0)
    # 180 deg at 20 deg/s takes 9 s; by 20 s it must have settled.
    err = (np.radians(log["psi_deg"][-1]) - math.pi + math.pi) % (2 * math.pi) - math.pi
    assert abs(math.degrees(err)) < 3.0
    # It turned on the spot: no altitude loss, little drift.
    assert np.max(np.abs(log["h_m"] - 10.0)) < 0.3
    assert np.max(np.hypot(log["north_m"] - 20.0, log["east_m"] - 30.0)) < 2.0
    assert np.max(np.abs(log["phi_deg"])) <= AP.phi_max_deg


def test_large_error_flown_within_phi_max_slowing_first():
    # At 30 kt north, the path is suddenly 300 m behind to the south-east, to be flown at
    # 30 kt. A time-based (4D) law with the gains of Eq. (4), a = k_r dr + k_v dv, would
    # ask |a_H| = 1.0 * 424 m + 2.0 * |v_d - v| (28.5 m/s) = 481 m/s^2: a bank of
    # atan(481 / 9.8) = 88.8 deg. Even Eq. (3) alone asks (v_Hd - v_H) / tau_v =
    # 28.5 / 1.5 = 19 m/s^2, 63 deg from the vertical.
    v = 30 * KT
    H = HelicopterParams()
    x0 = trim(H, v, 0.0, p_W=(0.0, 0.0, -15.0)).x
    cmd = PathCommand(end_ne=(-300.0, 300.0), speed_mps=v, gamma_rad=0.0, r_zd_m=-15.0)
    dr, dv = math.hypot(300, 300), math.hypot(v + v / math.sqrt(2), v / math.sqrt(2))
    assert math.degrees(math.atan((AP.k_r * dr + AP.k_v * dv) / 9.80665)) > 88.0
    log = fly_open_air(x0, lambda t, x: cmd, 25.0)
    a_d, a_c = _vec(log, "ad"), _vec(log, "ac")
    assert _tilt_deg(a_d)[0] > 60.0
    # Within the envelope throughout, and the bank within phi_max.
    assert np.max(_tilt_deg(a_c)) <= AP.phi_max_deg + 1e-9
    assert np.max(np.linalg.norm(a_c, axis=1)) <= AP.a_max_mps2 + 1e-9
    assert np.max(np.abs(log["phi_deg"])) <= AP.phi_max_deg
    # Slowing first: Case 1 part 1 (k = 0), all the horizontal authority straight against
    # the current velocity, and the speed falls before the track turns.
    assert log["envelope_case"][0] == EnvelopeCase.CASE1_PART1
    v_H = np.column_stack([log["vn_mps"], log["ve_mps"]])
    c0 = a_c[0, :2] @ v_H[0] / (np.linalg.norm(a_c[0, :2]) * np.linalg.norm(v_H[0]))
    assert c0 == pytest.approx(-1.0, abs=1e-9)
    i2 = int(np.searchsorted(log["t_s"], 2.0))
    assert np.all(np.diff(log["speed_mps"][: i2 + 1]) < 0.0)  # slows for 2 s
    assert np.max(np.abs(log["ve_mps"][:i2])) < 1.0  # ... hardly turning meanwhile
    # ... and ends up flying the new direction at the commanded speed, altitude held.
    d = np.array([-1.0, 1.0]) / math.sqrt(2)
    assert v_H[-1] @ d == pytest.approx(v, rel=0.05)
    assert np.max(np.abs(log["h_m"] - 15.0)) < 1.0


def test_run_open_air_demo_writes_parquet(tmp_path):
    path = run_open_air_demo(tmp_path)
    assert path == tmp_path / "openair.parquet"
    table = pq.read_table(path)
    for c in ("t_s", "north_m", "east_m", "h_m", "speed_mps", "phi_deg", "theta_deg",
              "psi_deg", "stick_long", "stick_lat", "stick_coll", "stick_ped", "ac_n_mps2",
              "ac_e_mps2", "ac_d_mps2", "k_envelope"):  # fmt: skip
        assert c in table.column_names
    t = table.column("t_s").to_numpy()
    assert len(t) == round(DEMO_DURATION_S * AP.slow_rate_hz) + 1  # one row per slow step
    np.testing.assert_allclose(np.diff(t), 1.0 / AP.slow_rate_hz, atol=1e-12)


# Closed-loop flights (guidance, sensor and all, sim.loop.fly): the bank stays within
# phi_max. Tolerance 1 deg: the fast loop's attitude reference never leaves +-phi_max (the
# force inverse's command is clipped to it and the critically damped reference cannot
# overshoot, tests/test_fast_loop.py), so the flown bank exceeds phi_max only by the fast
# loop's tracking error at the peak; the largest measured in the Sec. IV flights and the
# test scenes is 0.2 deg (fig6: 30.2 deg). 1 deg is well below what the autopilot without
# lag compensation and reference did (closed_row 31.9 deg, fig6 39.0 deg).
BANK_TOLERANCE_DEG = 1.0
SCENES = Path(__file__).parent / "data" / "scenarios"


def _closed_loop_max_bank(name_or_path):
    from noeflight.scenario.load import load_scenario
    from noeflight.sim.loop import fly

    sc = load_scenario(name_or_path)
    r = fly(sc)
    assert r.summary["outcome"] == "reached"
    phi_max = sc.autopilot_params().phi_max_deg
    return float(np.max(np.abs(r.log.column("phi_deg").to_numpy()))), phi_max


def test_closed_loop_bank_within_phi_max_closed_row():
    # closed_row: a sealed row of trees, a hover-turn and reversals (measured 26.1 deg).
    bank, phi_max = _closed_loop_max_bank(SCENES / "closed_row.toml")
    assert bank <= phi_max + BANK_TOLERANCE_DEG


@pytest.mark.slow
def test_closed_loop_bank_within_phi_max_fig6():
    bank, phi_max = _closed_loop_max_bank("fig6")  # measured 30.2 deg
    assert bank <= phi_max + BANK_TOLERANCE_DEG


def test_open_air_flights_are_judged_by_the_closed_loop():
    # The open-air flights fly sim.loop's one loop over flat ground at 0 m: commanded 5 m
    # below the ground from a hover at 5 m, the helicopter descends until the judge finds the
    # body touching the ground; the time history ends there (clearance <= 0, skids down).
    x0 = hover_state((0.0, 0.0, -5.0), 0.0)
    cmd = PathCommand(end_ne=(0.0, 0.0), speed_mps=0.0, gamma_rad=0.0, r_zd_m=5.0)
    log = fly_open_air(x0, lambda t, x: cmd, 30.0)
    assert log["t_s"][-1] < 30.0
    assert log["clearance_m"][-1] <= 0.0
    assert np.all(log["clearance_m"][:-1] > 0.0)
    assert log["skid_agl_m"][-1] < 0.5 < log["skid_agl_m"][0]
    # every row has the autopilot's inner commands, one row per slow-loop step
    assert set(AUTOPILOT_COLUMNS) <= set(log)
    np.testing.assert_allclose(np.diff(log["t_s"][:-1]), 1.0 / AP.slow_rate_hz, atol=1e-12)
