"""Altitude profile (Fig. 4): early climb at the maximum rate, never below terrain + clearance."""

import math

import numpy as np
import pytest

from noeflight.guidance.altitude_profile import (
    altitude_command,
    footprint_heights,
    profile_envelope,
    terrain_along_path,
)
from noeflight.guidance.params import GuidanceParams
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.params import DatabaseParams

P = GuidanceParams()
V = 7.7166  # 15 kt
CLEAR = 3.048  # 10 ft
SKID = 2.03
R = 6.7  # rotor radius: the footprint
STEP_N, STEP_H = 60.0, 10.0  # terrain steps up by 10 m at north = 60
TAN_G = P.max_climb_rate_mps / V


def step_db():
    return InertialDatabase(
        lambda n, e: np.where(np.asarray(n) >= STEP_N, STEP_H, 0.0), (0, 0), DatabaseParams()
    )


def command_at(db, x, h_prev=None, dt=0.0, speed=V):
    s, h = terrain_along_path(db, (x, 0.0), 0.0, speed * P.profile_lookahead_s, R)
    return altitude_command(
        s, h, speed, CLEAR, SKID, P.max_climb_rate_mps, P.max_descent_rate_mps,
        P.profile_lookahead_s, P.gamma_window_s, h_prev, dt,
    )  # fmt: skip


def test_envelope_hand_worked():
    # Required 3 m, then 13 m from s = 30: c(s) = max(3, 13 - (30 - s) tan g) before the step.
    s = np.arange(41.0)
    req = np.where(s >= 30.0, 13.0, 3.0)
    c = profile_envelope(s, req, TAN_G)
    expect = np.where(s >= 30.0, 13.0, np.maximum(3.0, 13.0 - (30.0 - s) * TAN_G))
    np.testing.assert_allclose(c, expect)
    # The climb begins 10 / tan g = 25.67 m before the step.
    assert s[np.argmax(c > 3.0)] == pytest.approx(math.ceil(30.0 - 10.0 / TAN_G))


def test_footprint_is_the_highest_cell_under_the_disc_not_the_centre():
    db = step_db()
    # Centre 7 m short of the step, disc of 6.7 m: the cells from n = 60 are 7 m away: no.
    assert footprint_heights(db, np.array([[53.0, 0.0]]), R)[0] == 0.0
    # 6.5 m short: the disc reaches over the step although the centre is on low ground.
    assert footprint_heights(db, np.array([[53.5, 0.0]]), R)[0] == STEP_H


def test_no_climb_before_it_is_needed_and_a_max_rate_climb_when_it_is():
    db = step_db()
    far = command_at(db, 0.0)  # the step is beyond the 38.6 m look-ahead
    assert far.h_low_cmd_m == pytest.approx(CLEAR)
    assert far.r_zd_m == pytest.approx(-(CLEAR + SKID))
    assert far.gamma_rad == 0.0
    # The body first touches the step at x = 60 - 6.7 = 53.3; 15 m before, the envelope is
    # 13.05 - d tan g with d within one sample (1 m) of 15 m, the samples being conservative.
    mid = command_at(db, 53.3 - 15.0)
    assert CLEAR + STEP_H - 15.0 * TAN_G <= mid.h_low_cmd_m <= CLEAR + STEP_H - 14.0 * TAN_G
    assert mid.gamma_rad == pytest.approx(math.atan(TAN_G))  # climbing at the maximum rate


def test_flown_at_the_rate_limit_the_climb_clears_the_step_in_time():
    """A point that flies at V and follows the command at no more than the maximum climb
    rate is at terrain + clearance (exact disc footprint) everywhere along the way."""
    db = step_db()
    dt = 1.0 / P.rate_hz
    h = CLEAR
    h_prev = None
    for k in range(int(75.0 / (V * dt))):
        x = k * V * dt
        cmd = command_at(db, x, h_prev, dt)
        h_prev = cmd.h_low_cmd_m
        h = min(cmd.h_low_cmd_m, h + P.max_climb_rate_mps * dt)  # climb at most at the rate
        need = CLEAR + (STEP_H if x >= STEP_N - R else 0.0)
        assert h >= need - 1e-9, f"at x = {x:.2f}: {h:.3f} < {need:.3f}"
        assert cmd.h_low_cmd_m >= need - 1e-9  # the command is never below it either


def test_descent_is_rate_limited_and_hover_uses_the_footprint_only():
    db = InertialDatabase(
        lambda n, e: np.zeros_like(np.asarray(n, dtype=float)), (0, 0), DatabaseParams()
    )
    dt = 0.1
    cmd = command_at(db, 0.0, h_prev=CLEAR + 10.0, dt=dt)
    assert cmd.h_low_cmd_m == pytest.approx(CLEAR + 10.0 - P.max_descent_rate_mps * dt)
    assert cmd.gamma_rad == pytest.approx(-math.atan(P.max_descent_rate_mps / V))
    hover = command_at(step_db(), 50.0, speed=0.0)  # step 10 m ahead, beyond the footprint
    assert hover.h_low_cmd_m == pytest.approx(CLEAR) and hover.gamma_rad == 0.0


def test_never_below_terrain_plus_clearance_on_random_terrain():
    rng = np.random.default_rng(4)
    s = np.arange(40.0)
    for _ in range(20):
        req = np.cumsum(rng.normal(0.0, 1.0, s.size)) + CLEAR
        c = profile_envelope(s, req, TAN_G)
        assert np.all(c >= req - 1e-12)
        assert np.all(np.diff(c) <= TAN_G * 1.0 + 1e-12)  # never climbs steeper than the limit


def test_the_climb_lead_reaches_each_height_a_response_distance_earlier():
    """``lead_s``: the profile is Fig. 4b's shifted by speed x lead_s towards the helicopter:
    a point that follows it with its climb starting lead_s late still clears the step."""
    db = step_db()
    lead = P.climb_response_s
    x = 53.3 - 15.0  # the body meets the step 15 m ahead
    plain = command_at(db, x)
    s, h = terrain_along_path(db, (x, 0.0), 0.0, V * P.profile_lookahead_s, R)
    led = altitude_command(
        s, h, V, CLEAR, SKID, P.max_climb_rate_mps, P.max_descent_rate_mps,
        P.profile_lookahead_s, P.gamma_window_s, None, 0.0, lead_s=lead,
    )  # fmt: skip
    # 15 m less the 7.7 m of the response distance (within a sample of 0.5 m each way)
    d = 15.0 - V * lead
    assert (
        CLEAR + STEP_H - (d + 1.0) * TAN_G <= led.h_low_cmd_m <= CLEAR + STEP_H - (d - 1.0) * TAN_G
    )
    assert led.h_low_cmd_m > plain.h_low_cmd_m + V * lead * TAN_G - 1.0 * TAN_G
    # lead 0 is the paper's envelope, bit for bit
    zero = altitude_command(
        s, h, V, CLEAR, SKID, P.max_climb_rate_mps, P.max_descent_rate_mps,
        P.profile_lookahead_s, P.gamma_window_s, None, 0.0, lead_s=0.0,
    )  # fmt: skip
    assert zero == plain
    # flown with the climb starting lead_s after it is commanded, the body clears the step
    dt = 1.0 / P.rate_hz
    h_body, h_prev, cmds = CLEAR, None, []
    for k in range(int(75.0 / (V * dt))):
        xk = k * V * dt
        s, hh = terrain_along_path(db, (xk, 0.0), 0.0, V * P.profile_lookahead_s, R)
        cmd = altitude_command(
            s, hh, V, CLEAR, SKID, P.max_climb_rate_mps, P.max_descent_rate_mps,
            P.profile_lookahead_s, P.gamma_window_s, h_prev, dt, lead_s=lead,
        )  # fmt: skip
        h_prev = cmd.h_low_cmd_m
        cmds.append(cmd.h_low_cmd_m)
        late = cmds[max(0, len(cmds) - 1 - int(round(lead / dt)))]  # the command lead_s ago
        h_body = min(max(h_body, late), h_body + P.max_climb_rate_mps * dt)
        need = CLEAR + (STEP_H if xk >= STEP_N - R else 0.0)
        assert h_body >= need - 1e-9, f"at x = {xk:.2f}: {h_body:.3f} < {need:.3f}"
