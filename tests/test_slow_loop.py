"""Slow-time-scale controller, Eqs. (1)-(4), and the path feeder, against hand numbers.

The slow loop is driven as the closed loop flies it: ``Autopilot.slow_update`` (the slow
loop, the envelope and the force inverse), its outputs read from the autopilot's attributes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.control.autopilot import Autopilot
from noeflight.control.command import PathCommand
from noeflight.control.envelope import EnvelopeCase
from noeflight.control.params import AutopilotParams
from noeflight.rates import SimParams
from noeflight.vehicle.params import generic_helicopter
from noeflight.vehicle.state import make_state

G = 9.80665


def slow_step(cmd: PathCommand, p_W, v_W, params: AutopilotParams) -> Autopilot:
    """One slow-loop step of the flown autopilot (the generic vehicle, g = G) at p_W, v_W."""
    ap = Autopilot(params, generic_helicopter(), base_rate_hz=SimParams().base_rate_hz)
    assert ap.vehicle.g_mps2 == G
    ap.slow_update(make_state(p_W=p_W, v_W=v_W), cmd)
    return ap


def test_eqs_1_to_4_inside_envelope():
    # tau_v = 2.5, k_r = 0.64, k_v = 1.44 (set here). Helicopter at p = (10, 20, -30) (30 m up),
    # v = (3, 0, 0.5). Path end (10 + 30, 20 + 40): Delta r_H = (30, 40), ||.|| = 50.
    # V_d = 5: Eq. (1) v_Hd = 5 (0.6, 0.8) = (3, 4).
    # gamma_d = atan(0.2): Eq. (2) v_zd = -5 * 0.2 = -1 (climbing 1 m/s).
    # Eq. (3) a_Hd = ((3, 4) - (3, 0)) / 2.5 = (0, 1.6).
    # r_zd = -32 (2 m above): Eq. (4) a_zd = 0.64 (-32 + 30) + 1.44 (-1 - 0.5) - g
    #   = -1.28 - 2.16 - 9.80665 = -13.24665.
    # Envelope (A_max 12.5): -a_zd > A_max -> a_zc = -12.5, horizontal limit
    # min(sqrt(0), ...) = 0, so a_Hc would be cut; use a larger A_max to stay inside:
    gains = dict(tau_v_s=2.5, k_r=0.64, k_v=1.44)
    p = AutopilotParams(a_max_mps2=20.0, **gains)
    cmd = PathCommand(end_ne=(40.0, 60.0), speed_mps=5.0, gamma_rad=math.atan(0.2), r_zd_m=-32.0)
    out = slow_step(cmd, np.array([10.0, 20.0, -30.0]), np.array([3.0, 0.0, 0.5]), p)
    np.testing.assert_allclose(out.v_Hd_W, [3.0, 4.0], rtol=1e-12)
    assert out.v_zd_mps == pytest.approx(-1.0)
    np.testing.assert_allclose(out.a_d_W, [0.0, 1.6, -13.24665], rtol=1e-12, atol=1e-12)
    # Inside with A_max = 20: ||a_c|| = 13.34, phi_c = atan(1.6 / 13.25) = 6.9 deg <= 30.
    assert out.envelope_case == EnvelopeCase.INSIDE
    np.testing.assert_allclose(out.a_c_W, out.a_d_W, rtol=0, atol=0)
    # With the default A_max = 12.5 the vertical takes it all (Step 1) and nothing is left
    # for the horizontal: a_c = (0, 0, -12.5).
    out = slow_step(
        cmd, np.array([10.0, 20.0, -30.0]), np.array([3.0, 0.0, 0.5]), AutopilotParams(**gains)
    )
    np.testing.assert_allclose(out.a_c_W, [0.0, 0.0, -12.5], atol=1e-12)


def test_hover_at_the_path_end_holds_still():
    # Delta r_H = 0: v_Hd = 0 (degenerate Eq. 1); at rest on the commanded altitude
    # a_d = (0, 0, -g) exactly.
    cmd = PathCommand(end_ne=(5.0, 5.0), speed_mps=7.0, gamma_rad=0.0, r_zd_m=-10.0)
    out = slow_step(cmd, np.array([5.0, 5.0, -10.0]), np.zeros(3), AutopilotParams())
    np.testing.assert_array_equal(out.v_Hd_W, [0.0, 0.0])
    np.testing.assert_allclose(out.a_c_W, [0.0, 0.0, -G], atol=1e-15)


def test_gamma_out_of_range_refused():
    cmd = PathCommand(end_ne=(5.0, 5.0), speed_mps=7.0, gamma_rad=math.pi / 2, r_zd_m=-10.0)
    with pytest.raises(ValueError):
        slow_step(cmd, np.zeros(3), np.zeros(3), AutopilotParams())


def test_path_feeder_carrot_slope_and_stop():
    from noeflight.control.path_feeder import PathFeeder, PathFeederParams

    # Legs: (0,0,h=10) -> (100,0,h=10) -> (100,100,h=20). Speed 5 m/s, look-ahead 4 s = 20 m.
    wp = np.array([[0.0, 0.0, 10.0], [100.0, 0.0, 10.0], [100.0, 100.0, 20.0]])
    # (The progress-rate limit is lifted here: these positions jump tens of metres apart.)
    V0 = np.zeros(3)
    fp = PathFeederParams(lookahead_s=4.0, stop_time_s=4.0, progress_rate_floor_mps=1e9)
    f = PathFeeder(wp, 5.0, fp)
    # At (30, 2, -10): projection s = 30 on leg 0, carrot at s = 50 -> (50, 0); level leg:
    # gamma 0, r_zd = -10; remaining 170 m -> V_d = min(5, 170/4) = 5.
    c = f.update(np.array([30.0, 2.0, -10.0]), V0)
    assert c.end_ne == pytest.approx((50.0, 0.0))
    assert (c.gamma_rad, c.r_zd_m, c.speed_mps) == pytest.approx((0.0, -10.0, 5.0))
    assert f.cross_track_m(np.array([30.0, 2.0, -10.0])) == pytest.approx(2.0)
    # At (95, 0): s = 95, carrot at s = 115 -> 15 m along leg 1: (100, 15).
    c = f.update(np.array([95.0, 0.0, -10.0]), V0)
    assert c.end_ne == pytest.approx((100.0, 15.0))
    # At (99, 40): on leg 1, s = 140 (projection (100, 40)); climb 10 m over 100 m:
    # gamma = atan(0.1), h(s) = 10 + 0.4 * 10 = 14 -> r_zd = -14; remaining 60 -> V_d = 5.
    c = f.update(np.array([99.0, 40.0, -14.0]), V0)
    assert c.end_ne == pytest.approx((100.0, 60.0))
    assert c.gamma_rad == pytest.approx(math.atan(0.1))
    assert c.r_zd_m == pytest.approx(-14.0)
    # Near the end, (100, 92): remaining 8 m -> V_d = 8 / 4 = 2, carrot clamped to the end.
    c = f.update(np.array([100.0, 92.0, -19.2]), V0)
    assert c.speed_mps == pytest.approx(2.0)
    assert c.end_ne == pytest.approx((100.0, 100.0))
    # Progress never goes back: returning to (30, 0) keeps s on leg 1.
    f.update(np.array([30.0, 0.0, -10.0]), V0)
    assert f.s_m >= 192.0


def test_path_feeder_progress_rate_limit():
    from noeflight.control.path_feeder import PathFeeder, PathFeederParams

    # Progress may advance at most (1.0 x |v_H| + 1 m/s) x period per update: with
    # v_H = 5 m/s and period 0.05 s that is 0.3 m, even if the projection jumps 50 m.
    wp = np.array([[0.0, 0.0, 10.0], [100.0, 0.0, 10.0]])
    f = PathFeeder(wp, 5.0, PathFeederParams(), period_s=0.05)
    f.update(np.array([50.0, 0.0, -10.0]), np.array([5.0, 0.0, 0.0]))
    assert f.s_m == pytest.approx(0.3)
    f.update(np.array([50.0, 0.0, -10.0]), np.array([5.0, 0.0, 0.0]))
    assert f.s_m == pytest.approx(0.6)


def test_the_descent_eq_4_asks_for_is_one_the_envelope_can_stop():
    # 7 m above the command (z down: r_zd - p_z = 7), already descending at 4 m/s, the command
    # itself level (gamma 0). Eq. (4): a_zd = 1.0 * 7 + 2.0 * (0 - 4) - g = -1 - g (accelerating
    # down, net 1 m/s^2 up-thrust short of g). The stoppable descent from 7 m with half of
    # A_max - g = 2.69 m/s^2: sqrt(2 * 0.5 * 2.69 * 7) = 4.34 m/s, capped at 3 m/s in all: the
    # reference rate is 3 m/s, so a_zd = 2.0 * (3 - 4) - g (decelerating the descent).
    p = AutopilotParams()
    g = 9.80665
    cmd = PathCommand(end_ne=(100.0, 0.0), speed_mps=5.0, gamma_rad=0.0, r_zd_m=-5.0)
    out = slow_step(cmd, np.array([0.0, 0.0, -12.0]), np.array([5.0, 0.0, 4.0]), p)
    assert out.a_d_W[2] == pytest.approx(2.0 * (3.0 - 4.0) - g)
    # 1 m above and level: sqrt(2.69) = 1.64 m/s; Eq. (4) asks 0.5 m/s (k_r / k_v * 1): as
    # written, bit for bit
    out = slow_step(cmd, np.array([0.0, 0.0, -6.0]), np.array([5.0, 0.0, 0.0]), p)
    assert out.a_d_W[2] == 1.0 * (-5.0 + 6.0) + 2.0 * (0.0 - 0.0) - g
    # below the command (climbing back up): Eq. (4) as written
    out = slow_step(cmd, np.array([0.0, 0.0, -2.0]), np.array([5.0, 0.0, 1.0]), p)
    assert out.a_d_W[2] == 1.0 * (-5.0 + 2.0) + 2.0 * (0.0 - 1.0) - g


def test_after_climbing_over_woods_the_descent_keeps_the_clearance():
    # flat ground, 8 trees/ha in the hills family's corridor (seed 1): climbing over the wood
    # and down again once reached the ground to 1.07 m (skids 1.4 m up at a 10 ft clearance)
    from noeflight.scenario.families import hills_scene
    from noeflight.sim.loop import fly

    r = fly(hills_scene(1, amplitude_m=0.5, density_per_ha=8).scenario, sensor_threads=1)
    assert r.summary["near_misses"] == 0 and r.summary["min_clearance_m"] > 1.5
    assert r.summary["min_skid_agl_m"] > 2.5


def test_the_envelope_fields_pass_through_the_slow_loop_by_name():
    # A fast reversal (v_H opposite to v_Hd, Case 1): the slow loop's a_c, k, case and
    # V_Hmax are the envelope's own for the desired acceleration of Eqs. (1)-(4).
    from noeflight.control.envelope import limit_acceleration

    p = AutopilotParams()
    cmd = PathCommand(end_ne=(-100.0, 0.0), speed_mps=8.0, gamma_rad=0.0, r_zd_m=-10.0)
    v_W = np.array([6.0, 1.0, 0.2])
    out = slow_step(cmd, np.array([0.0, 0.0, -10.5]), v_W, p)
    env = limit_acceleration(
        out.a_d_W[2], out.v_Hd_W, v_W[:2], tau_v_s=p.tau_v_s, a_min_mps2=p.a_min_mps2,
        a_max_mps2=p.a_max_mps2, phi_max_rad=math.radians(p.phi_max_deg),
    )  # fmt: skip
    case = out.envelope_case
    assert case == env.case and case in (EnvelopeCase.CASE1_PART1, EnvelopeCase.CASE1_PART2)
    assert 0.0 <= out.k < 1.0 and out.k == env.k and out.v_H_max_mps == env.v_H_max_mps
    np.testing.assert_array_equal(out.a_c_W, env.a_c_W)
    np.testing.assert_allclose(out.v_Hd_W, [-8.0, 0.0], atol=1e-12)


def test_the_heading_commands_acceleration_is_limited_through_a_turn_reversal():
    """_heading_limited (autopilot.yaw_accel_max_deg_s2): a target heading turning at
    -25 deg/s that reverses to +25 deg/s. The command's rate changes by at most a dt a slow
    period, never exceeds the heading rate limit, and the command rejoins the target; with
    the limit at 0 the command is the target."""
    p = AutopilotParams(yaw_accel_max_deg_s2=150.0)
    a = math.radians(p.yaw_accel_max_deg_s2)
    ap = Autopilot(p, generic_helicopter(), base_rate_hz=SimParams().base_rate_hz)
    dt = ap.dt_slow_s
    r_t = math.radians(25.0)
    target = [0.0]
    for k in range(1, 121):  # 6 s: 2 s left, then right
        target.append(target[-1] + (-r_t if k <= 40 else r_t) * dt)
    ap._has_cmd = False
    out = []
    for tgt in target:
        out.append(ap._heading_limited(tgt))
        ap._has_cmd = True
    rate = np.diff(np.unwrap(out)) / dt
    assert np.max(np.abs(np.diff(rate))) <= a * dt + 1e-9
    assert np.max(np.abs(rate)) <= math.radians(p.max_heading_rate_deg_s) + 1e-9
    # the reversal takes 2 r_t / a = 0.83 s of ramp and lags the target by up to ~20 deg
    # meanwhile; 2 s after it the command is on the target again
    err = np.abs(np.asarray(out) - np.asarray(target))
    assert err[-1] < math.radians(0.1) and np.max(err) < math.radians(25.0)
    # a steady turn is followed without lag once the rate is up
    assert np.max(err[30:40]) < math.radians(0.1)
    off = Autopilot(AutopilotParams(), generic_helicopter(), base_rate_hz=SimParams().base_rate_hz)
    assert off._yaw_acc_max == 0.0  # the default: off
