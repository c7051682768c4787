"""Aerodynamic force inverse: round trip through the helicopter model's own equations.

Independent check: for the attitude and collective the inverse returns, a Newton solve on the
plant's derivative function (noeflight.vehicle.model.derivatives_compiled) finds the cyclic
and pedal that hold the body rates at zero (steady flight, rotor states at their steady
values); the plant's translational acceleration there, minus gravity, must equal the
command within 2 % or 0.05 m/s^2 (the issue's tolerance).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.control.force_inverse import (
    ForceInverse,
    _dcm_to_euler,
    _rot_zyx_xy,
    alpha_phiw_candidates,
    select_candidate,
)
from noeflight.frames import euler_to_quat, quat_to_dcm
from noeflight.vehicle import params as hp
from noeflight.vehicle.model import derivatives_compiled, thrust_steady
from noeflight.vehicle.params import HelicopterParams
from noeflight.vehicle.state import I_A1, I_ACT, I_AT, I_B1, N_STATE, SL_Q, SL_V
from noeflight.vehicle.trim import trim

H = HelicopterParams()
P = hp.pack(H)
G = H.g_mps2
KT = 1852.0 / 3600.0
FI = ForceInverse(H, blend_lo_mps=1.5, blend_hi_mps=4.0)


def steady_specific_force(phi, theta, psi, coll, v_W):
    """The plant's specific force (W) at this attitude and collective, with the cyclic and
    pedal that zero the angular accelerations (Newton on the plant's derivatives)."""
    P_off = P.copy()
    P_off[hp.P_SCAS_ON] = 0.0

    def state(z):
        x = np.zeros(N_STATE)
        x[SL_V] = v_W
        x[SL_Q] = euler_to_quat(phi, theta, psi)
        act = np.array([z[0], z[1], coll, z[2]])
        x[I_ACT : I_ACT + 4] = act
        x[I_AT] = thrust_steady(P, coll)
        x[I_A1] = H.long_gain_rad * act[0]
        x[I_B1] = H.lat_gain_rad * act[1]
        return x

    def res(z):
        x = state(z)
        return derivatives_compiled(x, x[I_ACT : I_ACT + 4].copy(), P_off)

    z = np.array([0.0, 0.0, -0.39])
    for _ in range(30):
        r = res(z)[10:13]
        if np.max(np.abs(r)) < 1e-12:
            break
        J = np.empty((3, 3))
        for j in range(3):
            dz = np.zeros(3)
            dz[j] = 1e-6
            J[:, j] = (res(z + dz)[10:13] - res(z - dz)[10:13]) / 2e-6
        z = z - np.linalg.solve(J, r)
    xd = res(z)
    assert np.max(np.abs(xd[10:13])) < 1e-9
    return xd[3:6] - np.array([0.0, 0.0, G])


def check(a_c, v_W, psi_h):
    r = FI.solve(a_c, v_W, psi_h)
    a = steady_specific_force(r.phi_rad, r.theta_rad, r.psi_rad, r.collective, v_W)
    err = np.linalg.norm(a - a_c)
    assert err <= max(0.02 * np.linalg.norm(a_c), 0.05), (a_c, v_W, a, err)
    return r, a


def test_hover_matches_the_plant_trim():
    # Independent: the vehicle's trim (Newton on all 6 accelerations) at hover, heading 0.3.
    t = trim(H, 0.0, 0.3)
    r = FI.solve(np.array([0.0, 0.0, -G]), np.zeros(3), 0.3)
    assert r.phi_rad == pytest.approx(t.phi_rad, abs=1e-9)
    assert r.theta_rad == pytest.approx(t.theta_rad, abs=1e-9)
    assert r.psi_rad == pytest.approx(0.3, abs=1e-9)
    assert r.collective == pytest.approx(t.actuators[2], abs=1e-9)
    assert r.wind_weight == 0.0


@pytest.mark.parametrize("speed_kt", [10.0, 25.0, 40.0])
def test_level_flight_matches_the_plant_trim_with_zero_sideslip(speed_kt):
    v = speed_kt * KT
    t = trim(H, v, 1.0)
    v_W = v * np.array([math.cos(1.0), math.sin(1.0), 0.0])
    r = FI.solve(np.array([0.0, 0.0, -G]), v_W, psi_h=-2.0)  # psi_h ignored at speed
    assert r.wind_weight == 1.0
    # Trim points the nose along the track; the inverse zeroes the sideslip: the two differ
    # by the tiny sideslip the trim has (< 0.05 deg), so compare to 1e-3 rad.
    assert r.phi_rad == pytest.approx(t.phi_rad, abs=1e-3)
    assert r.theta_rad == pytest.approx(t.theta_rad, abs=1e-3)
    assert r.collective == pytest.approx(t.actuators[2], abs=1e-3)
    R = quat_to_dcm(euler_to_quat(r.phi_rad, r.theta_rad, r.psi_rad))
    v_B = R.T @ v_W
    assert abs(v_B[1]) < 1e-9 * v  # zero sideslip
    assert v_B[2] / v_B[0] == pytest.approx(math.tan(r.alpha_rad), abs=1e-12)


def test_round_trip_random_commands_inside_the_envelope():
    rng = np.random.default_rng(20240611)
    a_min, a_max, phi_max = 2.0, 12.5, math.radians(30)
    n = 60
    for _ in range(n):
        a_z = -rng.uniform(max(a_min, 6.0), a_max)  # rotor thrust up, inside Eqs. (10)-(11)
        lim = min(math.sqrt(a_max**2 - a_z**2), -a_z * math.tan(phi_max))  # Eq. (12)
        mag = rng.uniform(0.0, lim)
        ang = rng.uniform(-math.pi, math.pi)
        a_c = np.array([mag * math.cos(ang), mag * math.sin(ang), a_z])
        speed = rng.uniform(0.0, 40.0 * KT)
        trk = rng.uniform(-math.pi, math.pi)
        gam = rng.uniform(-0.2, 0.2)
        v_W = speed * np.array(
            [math.cos(trk) * math.cos(gam), math.sin(trk) * math.cos(gam), -math.sin(gam)]
        )
        check(a_c, v_W, rng.uniform(-math.pi, math.pi))


def _other_roots(a_c, v_W, psi_h):
    """The chosen attitude and every other pair that solves the y and z equations."""
    r = FI.solve(a_c, v_W, psi_h)
    R_WB = _rot_zyx_xy(r.chi_ref_rad, r.gamma_ref_rad, r.phi_W_rad, r.alpha_rad)
    R_WV = _rot_zyx_xy(r.chi_ref_rad, r.gamma_ref_rad, 0.0, 0.0)
    w = R_WB.T @ a_c  # the body force at the solution
    c = R_WV.T @ a_c
    cands = alpha_phiw_candidates(w, c)
    best = select_candidate(cands)
    assert cands[best, 0] == pytest.approx(r.alpha_rad, abs=1e-9)
    others = []
    for i in range(4):
        if i == best:
            continue
        Ri = _rot_zyx_xy(r.chi_ref_rad, r.gamma_ref_rad, cands[i, 1], cands[i, 0])
        # Each candidate solves the y and z component equations exactly ...
        np.testing.assert_allclose((R_WV.T @ Ri @ w)[1:], c[1:], atol=1e-9)
        others.append((cands[i], _dcm_to_euler(Ri)))
    return r, cands[best], others


@pytest.mark.parametrize(
    "a_c, v_W",
    [
        # Accelerate forward from hover: nose down. The other alpha root is nose up.
        (np.array([3.0, 0.0, -G]), np.zeros(3)),
        # Decelerate hard at 30 kt: nose up; the other root noses down.
        (np.array([-4.0, 1.0, -10.0]), np.array([30.0 * KT, 0.0, 0.0])),
        # Climbing turn at 20 kt heading east.
        (np.array([0.5, -3.0, -11.0]), np.array([0.0, 20.0 * KT, -1.0])),
    ],
)
def test_third_equation_picks_the_one_right_root(a_c, v_W):
    r, best, others = _other_roots(a_c, v_W, 0.0)
    ok = steady_specific_force(r.phi_rad, r.theta_rad, r.psi_rad, r.collective, v_W)
    assert np.linalg.norm(ok - a_c) <= max(0.02 * np.linalg.norm(a_c), 0.05)
    assert abs(best[2]) < 1e-9  # the chosen pair also satisfies the third equation
    n_alpha_ok = 0
    for cand, (phi, theta, psi) in others:
        dpsi = abs((psi - r.psi_rad + math.pi) % (2 * math.pi) - math.pi)
        attitude_change = max(abs(phi - r.phi_rad), abs(theta - r.theta_rad), dpsi)
        assert attitude_change > math.radians(3.0)  # a genuinely different attitude
        if abs(cand[0]) >= 0.5 * math.pi:
            # |alpha| > 90 deg: the helicopter turned tail first to the reference frame
            # (heading off by about 180 deg): refused by step 4 whatever its residual.
            assert dpsi > math.radians(150.0)
        if abs(cand[0]) < 0.5 * math.pi:
            # The tempting root (|alpha| < 90 deg, right side up) fails the third equation,
            # and flying it would give the wrong acceleration.
            n_alpha_ok += 1
            assert abs(cand[2]) > 0.1
            wrong = steady_specific_force(phi, theta, psi, r.collective, v_W)
            assert np.linalg.norm(wrong - a_c) > 0.5
    assert n_alpha_ok >= 1


def test_low_speed_blend_is_continuous_and_commands_heading_in_hover():
    a_c = np.array([0.5, 0.2, -G])
    # Hover: the nose on psi_h whatever it is.
    for psi_h in (-3.0, 0.0, 2.0):
        r = FI.solve(a_c, np.zeros(3), psi_h)
        assert r.psi_rad == pytest.approx(psi_h, abs=0.01)
    # Across the blend band (1.5-4 m/s, track north, psi_h = 1 rad): heading moves smoothly
    # from psi_h to the track, with no step larger than the band allows.
    psis = []
    for vh in np.linspace(0.0, 5.0, 101):
        r = FI.solve(a_c, np.array([vh, 0.0, 0.0]), 1.0)
        psis.append(r.psi_rad)
    psis = np.array(psis)
    assert psis[0] == pytest.approx(1.0, abs=0.01)
    assert psis[-1] == pytest.approx(0.0, abs=0.01)
    assert np.max(np.abs(np.diff(psis))) < 0.05  # smoothstep: max slope 1.5 / 2.5 m/s
