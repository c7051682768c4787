"""Fast-time-scale controller and kinematic inverse, checked against the plant itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.control.autopilot import Autopilot
from noeflight.control.fast_loop import (
    attitude_reference_step,
    euler_rates,
    fast_loop_core,
    lag_lead_command,
    reference_transition,
)
from noeflight.control.force_inverse import tilt_moment_matrix
from noeflight.control.params import AutopilotParams
from noeflight.frames import euler_rates_to_body, euler_to_quat, quat_to_euler
from noeflight.rates import SimParams
from noeflight.vehicle import params as hp
from noeflight.vehicle.model import Helicopter, derivatives_compiled, scas_compiled
from noeflight.vehicle.params import HelicopterParams
from noeflight.vehicle.state import I_A1, I_ACT, I_B1, I_OMEGA, N_STATE, SL_OMEGA, SL_Q, SL_V
from noeflight.vehicle.trim import trim

H = HelicopterParams()
P = hp.pack(H)
MINV = tilt_moment_matrix(H)
OMEGA, ZETA = 4.0, 0.9


def random_state(rng):
    x = np.zeros(N_STATE)
    x[SL_V] = rng.uniform(-15, 15, 3) * np.array([1, 1, 0.2])
    phi, theta, psi = rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), rng.uniform(-3, 3)
    x[SL_Q] = euler_to_quat(phi, theta, psi)
    x[I_OMEGA : I_OMEGA + 3] = rng.uniform(-0.3, 0.3, 3)
    x[I_ACT + 2] = rng.uniform(0.4, 0.7)
    return x


def test_euler_rates_invert_the_kinematics():
    rng = np.random.default_rng(1)
    for _ in range(20):
        phi, theta = rng.uniform(-1, 1), rng.uniform(-1.2, 1.2)
        eta_d = rng.uniform(-1, 1, 3)
        w = euler_rates_to_body(phi, theta) @ eta_d
        np.testing.assert_allclose(euler_rates(phi, theta, *w), eta_d, atol=1e-12)


def test_commanded_body_acceleration_is_the_linear_law_through_the_kinematics():
    # Independent: eta(t) = eta + eta_dot t + eta_dd t^2 / 2 with eta_dd from the linear law
    # (by hand: omega^2 e + 2 zeta omega (0 - eta_dot)), omega_B(t) = E(eta(t)) eta_dot(t),
    # differentiated numerically at t = 0.
    rng = np.random.default_rng(2)
    for _ in range(10):
        x = random_state(rng)
        att_c = rng.uniform(-0.3, 0.3, 3)
        z3, wdes = np.zeros(3), np.full(3, np.nan)
        fast_loop_core(P, MINV, x, att_c, z3, z3, 0.5, OMEGA, ZETA, 1.0, wdes)
        eta = quat_to_euler(x[SL_Q].copy())
        eta_d = np.array(euler_rates(eta[0], eta[1], *x[I_OMEGA : I_OMEGA + 3]))
        e = att_c - eta
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        eta_dd = OMEGA**2 * e - 2 * ZETA * OMEGA * eta_d
        h = 1e-5

        def omega_at(t, eta=eta, eta_d=eta_d, eta_dd=eta_dd):
            et = eta + eta_d * t + 0.5 * eta_dd * t * t
            return euler_rates_to_body(et[0], et[1]) @ (eta_d + eta_dd * t)

        num = (omega_at(h) - omega_at(-h)) / (2 * h)
        np.testing.assert_allclose(wdes, num, rtol=1e-6, atol=1e-6)


def test_stick_produces_the_commanded_angular_acceleration_in_the_plant():
    # Put the actuators where (stick + SCAS) drives them and the disc at its steady tilt;
    # the plant's own Euler equations must then give exactly the commanded omega_dot.
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = random_state(rng)
        att_c = quat_to_euler(x[SL_Q].copy()) + rng.uniform(-0.05, 0.05, 3)
        wdes = np.full(3, np.nan)
        stick = fast_loop_core(
            P, MINV, x, att_c, np.zeros(3), np.zeros(3), x[I_ACT + 2], OMEGA, ZETA, 1.0, wdes
        )
        assert np.all(np.abs(stick[[0, 1, 3]]) < 1.0)  # not clipped in this test
        scas = scas_compiled(P, x)
        act = stick + np.array([scas.d_long, scas.d_lat, 0.0, scas.d_ped])
        x[I_ACT : I_ACT + 4] = act
        x[I_A1] = H.long_gain_rad * act[0]
        x[I_B1] = H.lat_gain_rad * act[1]
        xd = derivatives_compiled(x, stick, P)
        np.testing.assert_allclose(xd[SL_OMEGA], wdes, rtol=1e-9, atol=1e-9)


def test_lag_lead_command_by_hand():
    # n = 1: the uncompensated law, the command is the wanted steady position itself.
    assert lag_lead_command(0.3, 0.1, -0.2, 0.09, 0.05, 1.0) == pytest.approx(0.3, abs=1e-15)
    # n = 2, z_w = 0.3, z = 0.1, act = -0.2, tau_z = 0.1, tau_a = 0.05 (by hand):
    # z_dot = (-0.2 - 0.1) / 0.1 = -3; act_w = 0.1 + 2 (0.3 - 0.1) = 0.5;
    # c = -0.2 + 0.05 (1 - 2) (-3) + 2 (0.5 + 0.2) = -0.2 + 0.15 + 1.4 = 1.35.
    assert lag_lead_command(0.3, 0.1, -0.2, 0.1, 0.05, 2.0) == pytest.approx(1.35, abs=1e-12)
    # no second lag (the pedal): c = act + n (z_w - act) = -0.2 + 3 * 0.5 = 1.3
    assert lag_lead_command(0.3, 0.0, -0.2, 0.0, 0.05, 3.0) == pytest.approx(1.3, abs=1e-12)


@pytest.mark.parametrize("n", [2.0, 3.0])
def test_lag_compensation_drives_the_plant_chain_as_designed(n):
    # Independent route: the plant's own derivatives. With z_w the steady actuator position
    # of the uncompensated law (n = 1) and act_w = z + n (z_w - z) (z: the disc tilt in
    # actuator units), the compensated stick must make d/dt (act - act_w) =
    # -(n / tau_a) (act - act_w) in the plant, i.e. act_dot - (1 - n) z_dot.
    rng = np.random.default_rng(4)
    gains = {0: (H.long_gain_rad, I_A1), 1: (H.lat_gain_rad, I_B1)}
    for _ in range(20):
        x = random_state(rng)
        att_c = quat_to_euler(x[SL_Q].copy()) + rng.uniform(-0.005, 0.005, 3)
        z3 = np.zeros(3)
        coll = x[I_ACT + 2]
        w3 = np.empty(3)
        s1 = fast_loop_core(P, MINV, x, att_c, z3, z3, coll, OMEGA, ZETA, 1.0, w3)
        d = np.array(scas_compiled(P, x))
        z_w = s1[[0, 1, 3]] + d  # wanted steady actuator positions (stick + SCAS)
        # actuators and disc near (not at) where that wants them; this does not change z_w
        for i, ch in enumerate((0, 1, 3)):
            x[I_ACT + ch] = z_w[i] + rng.uniform(-0.02, 0.02)
        x[I_A1] = H.long_gain_rad * (z_w[0] + rng.uniform(-0.02, 0.02))
        x[I_B1] = H.lat_gain_rad * (z_w[1] + rng.uniform(-0.02, 0.02))
        s1b = fast_loop_core(P, MINV, x, att_c, z3, z3, coll, OMEGA, ZETA, 1.0, w3)
        np.testing.assert_allclose(s1b, s1, atol=1e-12)
        sn = fast_loop_core(P, MINV, x, att_c, z3, z3, coll, OMEGA, ZETA, n, w3)
        assert np.all(np.abs(sn[[0, 1, 3]]) < 1.0)  # not clipped in this test
        xd = derivatives_compiled(x, sn, P)
        for ch, (gain, i_tilt) in gains.items():
            tau_a = H.actuator_lag_s[ch]
            z = x[i_tilt] / gain
            z_dot = xd[i_tilt] / gain
            act = x[I_ACT + ch]
            act_w = z + n * (z_w[ch] - z)
            lhs = xd[I_ACT + ch] - (1.0 - n) * z_dot
            assert lhs == pytest.approx(-(n / tau_a) * (act - act_w), rel=1e-9, abs=1e-9)
        # pedal: first-order only, act_dot = n (z_w - act) / tau_a
        assert xd[I_ACT + 3] == pytest.approx(
            n * (z_w[2] - x[I_ACT + 3]) / H.actuator_lag_s[3], rel=1e-9, abs=1e-9
        )


def test_attitude_reference_is_the_exact_critically_damped_response():
    # Independent: the matrix exponential by scipy, and the ODE's own right-hand side.
    from scipy.linalg import expm

    w, dt = 4.0, 0.01
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * w]])
    np.testing.assert_allclose(reference_transition(w, dt), expm(A * dt), rtol=1e-12)
    ref = np.array([[0.1, 0.5], [-0.2, -0.3]])
    target = np.array([0.4, 0.0, 1.0])
    att, rate, acc = np.empty(3), np.empty(3), np.empty(3)
    e0 = ref[:, 0] - target[:2]
    r0 = ref[:, 1].copy()
    pre = np.zeros(4)
    attitude_reference_step(
        ref, pre, target, 0.25, w, reference_transition(w, dt), 1.0, dt, att, rate, acc
    )
    np.testing.assert_allclose(att[:2], [0.1, -0.2])
    np.testing.assert_allclose(rate, [0.5, -0.3, 0.25])
    np.testing.assert_allclose(acc, [-w * w * e0[0] - 2 * w * r0[0],
                                     -w * w * e0[1] - 2 * w * r0[1], 0.0])  # fmt: skip
    assert att[2] == 1.0
    for i in range(2):
        nxt = expm(A * dt) @ np.array([e0[i], r0[i]])
        np.testing.assert_allclose(ref[i], [target[i] + nxt[0], nxt[1]], rtol=1e-12)


def test_attitude_reference_never_leaves_the_command_bounds():
    # The critically damped reference is a weighted average (weights >= 0, sum 1) of its
    # start and the past commands: commands within +-30 deg, start at rest within them,
    # the reference stays within them, whatever the sequence (here: random steps every
    # 0.05 s between the bounds, the worst case for an underdamped filter).
    rng = np.random.default_rng(5)
    lim = math.radians(30.0)
    F = reference_transition(4.0, 0.01)
    ref = np.array([[lim, 0.0], [-lim, 0.0]])
    pre = np.zeros(4)
    att, rate, acc = np.empty(3), np.empty(3), np.empty(3)
    peak = 0.0
    for _ in range(400):
        target = np.array([rng.choice([-lim, lim]), rng.uniform(-lim, lim), 0.0])
        for _ in range(5):
            attitude_reference_step(ref, pre, target, 0.0, 4.0, F, 1.0, 0.01, att, rate, acc)
            peak = max(peak, np.max(np.abs(ref[:, 0])))
    assert peak <= lim * (1.0 + 1e-12)
    assert peak > 0.9 * lim  # it did go near the bounds


def _prefiltered(targets, rates, tau, w=4.0, dt=0.01):
    """Run step 0 over per-tick targets (n, 3) and heading-rate feed-forwards (n,)."""
    F = reference_transition(w, dt)
    alpha = 1.0 if tau <= 0 else -math.expm1(-dt / tau)
    ref, pre = np.zeros((2, 2)), np.zeros(4)
    att, rate, acc = np.empty(3), np.empty(3), np.empty(3)
    out = []
    for tgt, r in zip(targets, rates, strict=True):
        attitude_reference_step(ref, pre, tgt, r, w, F, alpha, dt, att, rate, acc)
        out.append(np.concatenate([att, rate, acc]))
    return np.array(out)


def test_command_prefilter_makes_the_reference_acceleration_continuous():
    # Step 0a: a pitch command stepping by 5 deg every slow period (0.05 s, the held 20 Hz
    # commands) steps the reference's acceleration by omega_r^2 x 5 deg = 1.4 rad/s^2
    # without the prefilter; with tau_pre = 0.1 s the largest tick-to-tick change is a
    # small fraction of it, and the reference still arrives (steady state = the command).
    n = 300
    targets = np.zeros((n, 3))
    targets[:, 1] = np.radians(5.0) * np.minimum(np.arange(n) // 5, 4)
    rates = np.zeros(n)
    raw = _prefiltered(targets, rates, 0.0)
    pre = _prefiltered(targets, rates, 0.1)
    jump_raw = np.max(np.abs(np.diff(raw[:, 7])))
    jump_pre = np.max(np.abs(np.diff(pre[:, 7])))
    assert jump_raw == pytest.approx(16.0 * math.radians(5.0), rel=0.05)
    assert jump_pre < 0.15 * jump_raw
    assert pre[-1, 1] == pytest.approx(math.radians(20.0), abs=1e-4)


def test_command_prefilter_turns_without_heading_lag():
    # A steady turn: heading commands on a ramp of 0.5 rad/s with that rate fed forward,
    # across the +-pi wrap. The prefiltered heading (about the fed-forward rate) ends on the
    # command, not tau_pre x rate behind it, and its rate feed-forward is the turn rate.
    n, dt, r = 800, 0.01, 0.5
    psi = (np.arange(n) * dt * r + math.pi) % (2 * math.pi) - math.pi
    targets = np.zeros((n, 3))
    targets[:, 2] = psi
    out = _prefiltered(targets, np.full(n, r), 0.1)
    err = (out[-1, 2] - psi[-1] + math.pi) % (2 * math.pi) - math.pi
    assert abs(err) < 1e-6
    assert out[-1, 5] == pytest.approx(r, rel=1e-9)


def test_command_prefilter_zero_is_the_unfiltered_law():
    rng = np.random.default_rng(3)
    targets = rng.uniform(-0.5, 0.5, (200, 3))
    rates = rng.uniform(-0.3, 0.3, 200)
    raw = _prefiltered(targets, rates, 0.0)
    np.testing.assert_array_equal(raw[:, 2], targets[:, 2])
    np.testing.assert_array_equal(raw[:, 5], rates)


@pytest.mark.parametrize("axis, step_deg", [(0, 10.0), (1, -8.0), (2, 20.0)])
def test_attitude_step_response_from_hover(axis, step_deg):
    # The closed fast loop on the full plant (flapping and actuator lags included). Roll and
    # pitch steps pass the critically damped reference (omega_r 4 rad/s, no overshoot, 90 %
    # at 0.97 s), which the second-order law (omega 4, zeta 0.9) tracks with its rate and
    # acceleration fed forward; the actuator and flapping lags are compensated (n = 3,
    # 0.047 s left). What remains is the leftover lag and the sideways drift a held bank
    # starts: allowed here 3 % overshoot and 2 % from 2 s on (measured: roll 1.0 %, ripple
    # 0.6 %; pitch and yaw none; without compensation and reference, roll overshot 16 %
    # with a 4.2 % ripple). The other two axes must stay within 1 deg.
    t0 = trim(H, 0.0, 0.0, p_W=(0.0, 0.0, -50.0))
    heli = Helicopter(H)
    heli.reset(t0.x)
    ap = Autopilot(AutopilotParams(), H, base_rate_hz=SimParams.base_rate_hz)
    ap.reset(t0.x)
    eta0 = np.array([t0.phi_rad, t0.theta_rad, t0.psi_rad])
    att_c = eta0.copy()
    att_c[axis] += math.radians(step_deg)
    ap.attitude_cmd_rad = att_c
    ap.collective_cmd = float(t0.x[I_ACT + 2])
    x = heli.x
    hist = []
    for _ in range(300):  # 3 s at 100 Hz
        x = heli.step(ap.fast_update(x))
        hist.append(quat_to_euler(x[SL_Q].copy()))
    hist = np.array(hist)
    resp = (hist[:, axis] - eta0[axis]) / math.radians(step_deg)
    assert resp.max() < 1.03
    assert np.max(np.abs(resp[199:] - 1.0)) < 0.02
    others = [i for i in range(3) if i != axis]
    assert np.degrees(np.max(np.abs(hist[:, others] - eta0[others]))) < 1.0


def test_uncompensated_roll_step_overshoots_as_noted():
    # The same roll step with lag_speedup = 1 (lags not compensated) overshoots more than
    # with the default n = 3 (both behind the same reference): the compensation does work.
    def overshoot(n):
        t0 = trim(H, 0.0, 0.0, p_W=(0.0, 0.0, -50.0))
        heli = Helicopter(H)
        heli.reset(t0.x)
        ap = Autopilot(AutopilotParams(lag_speedup=n), H, base_rate_hz=SimParams.base_rate_hz)
        ap.reset(t0.x)
        att_c = np.array([t0.phi_rad + math.radians(10.0), t0.theta_rad, t0.psi_rad])
        ap.attitude_cmd_rad = att_c
        ap.collective_cmd = float(t0.x[I_ACT + 2])
        x = heli.x
        peak = -np.inf
        for _ in range(300):
            x = heli.step(ap.fast_update(x))
            peak = max(peak, quat_to_euler(x[SL_Q].copy())[0])
        return (peak - t0.phi_rad) / math.radians(10.0) - 1.0

    o1, o3 = overshoot(1.0), overshoot(3.0)
    assert o1 > 0.08  # measured 12.6 %
    assert o3 < 0.5 * o1  # measured 1.0 %
