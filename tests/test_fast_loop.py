"""Fast-time-scale controller and kinematic inverse, checked against the plant itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.control.autopilot import Autopilot
from noeflight.control.fast_loop import euler_rates, fast_loop_core
from noeflight.control.force_inverse import tilt_moment_matrix
from noeflight.frames import euler_rates_to_body, euler_to_quat, quat_to_euler
from noeflight.vehicle import params as hp
from noeflight.vehicle.model import Helicopter, derivatives_compiled, scas_compiled
from noeflight.vehicle.params import HelicopterParams
from noeflight.vehicle.state import I_A1, I_ACT, I_B1, I_OMEGA, N_STATE, SL_Q, SL_V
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
        _, wdes = fast_loop_core(P, MINV, x, att_c, np.zeros(3), 0.5, OMEGA, ZETA)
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
        stick, wdes = fast_loop_core(P, MINV, x, att_c, np.zeros(3), x[I_ACT + 2], OMEGA, ZETA)
        assert np.all(np.abs(stick[[0, 1, 3]]) < 1.0)  # not clipped in this test
        d_long, d_lat, d_ped = scas_compiled(P, x)
        act = stick + np.array([d_long, d_lat, 0.0, d_ped])
        x[I_ACT : I_ACT + 4] = act
        x[I_A1] = H.long_gain_rad * act[0]
        x[I_B1] = H.lat_gain_rad * act[1]
        xd = derivatives_compiled(x, stick, P)
        np.testing.assert_allclose(xd[10:13], wdes, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("axis, step_deg", [(0, 10.0), (1, -8.0), (2, 20.0)])
def test_attitude_step_response_from_hover(axis, step_deg):
    # The closed fast loop on the full plant (flapping and actuator lags included). The
    # second-order law alone (omega 4 rad/s, zeta 0.9) would overshoot 0.15 % and be within
    # 2 % after 4 / (zeta omega) = 1.1 s. The lags it does not invert (0.05 s + 0.09 s, see
    # fast_loop.py) and the sideways drift a held bank starts (whose moments the loop chases
    # through those lags) cost overshoot and a slow ripple: allowed here 20 % overshoot and
    # 5 % from 2 s on (measured: roll 16 %, ripple 4.2 %; pitch 3 %; yaw none). The other
    # two axes must stay within 1 deg.
    t0 = trim(H, 0.0, 0.0, p_W=(0.0, 0.0, -50.0))
    heli = Helicopter(H)
    heli.reset(t0.x)
    ap = Autopilot(vehicle=H)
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
    assert resp.max() < 1.20
    assert np.max(np.abs(resp[199:] - 1.0)) < 0.05
    others = [i for i in range(3) if i != axis]
    assert np.degrees(np.max(np.abs(hist[:, others] - eta0[others]))) < 1.0
