"""Fast-time-scale controller and kinematic inverse (Sec. II.B, after the paper's Ref. 4).

1. A linear law on the Euler angular accelerations, from the attitude command of the force
   inverse and the angular state (second-order error dynamics, ``omega_f``, ``zeta_f``):
   ``eta_dd = omega_f^2 (eta_c - eta) + 2 zeta_f omega_f (eta_dot_c - eta_dot)``,
   ``eta = (phi, theta, psi)``, the heading error wrapped to [-pi, pi).
2. The kinematic inverse: ``omega_B = E(phi, theta) eta_dot`` (``frames.euler_rates_to_body``)
   so ``omega_dot_B = E eta_dd + E_dot eta_dot``.
3. The moment inverse of the helicopter model: Euler's equations give the control angular
   acceleration needed, ``omega_dot_B + I^-1 (omega x I omega) - (aerodynamic moments)``;
   the model's control moments are linear in the disc tilts (a1, b1) and the tail-rotor
   pitch (``L = L_lat b1 + L_tr dtr + L_coll dth0`` ...), a 3x3 solve with the collective
   at its current actuator position; cyclic and pedal follow from the rigging.
4. The SCAS is a known function of the state (``vehicle.model.scas_compiled``): the
   actuators are driven to (pilot stick + SCAS), so the stick is the wanted actuator
   position minus the SCAS output.

Named simplifications:
- The flapping (0.09 s) and actuator (0.05 s) lags between the stick and the disc tilt are
  not inverted: the tilt is assumed to follow the stick at once. They add ~30 deg of phase
  at omega_f = 4 rad/s, which the damping zeta_f = 0.9 absorbs (closed-loop tests).
- Travel limits are applied last (clipping), without priority between channels.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from noeflight.frames import euler_rates_to_body
from noeflight.vehicle import params as hp
from noeflight.vehicle.model import aero_accelerations, scas_compiled
from noeflight.vehicle.state import I_ACT, I_OMEGA, I_Q, I_V

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _clip(a, lo, hi):
    return lo if a < lo else (hi if a > hi else a)


@njit(cache=True)
def euler_of_state(x):
    qw, qx, qy, qz = x[I_Q], x[I_Q + 1], x[I_Q + 2], x[I_Q + 3]
    phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = _clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0)
    theta = math.asin(s)
    psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return phi, theta, psi


@njit(cache=True)
def euler_rates(phi, theta, p, q, r):
    """eta_dot = E^-1 omega_B (3-2-1 kinematics; theta away from +-90 deg)."""
    sf, cf = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    tt = math.tan(theta)
    phi_d = p + (q * sf + r * cf) * tt
    theta_d = q * cf - r * sf
    psi_d = (q * sf + r * cf) / ct
    return phi_d, theta_d, psi_d


@njit(cache=True)
def fast_loop_core(P, Minv, x, att_c, rate_c, coll_cmd, omega_f, zeta_f):
    """Stick [long, lat, coll, ped] for attitude command att_c = (phi, theta, psi), Euler-rate
    feed-forward rate_c, collective stick coll_cmd. Also returns the wanted body angular
    acceleration (for logs and tests): (stick, omega_dot_des)."""
    phi, theta, psi = euler_of_state(x)
    p = x[I_OMEGA]
    q = x[I_OMEGA + 1]
    r = x[I_OMEGA + 2]
    phi_d, theta_d, psi_d = euler_rates(phi, theta, p, q, r)
    # 1. linear law on the Euler angular accelerations
    w2 = omega_f * omega_f
    c1 = 2.0 * zeta_f * omega_f
    e_psi = (att_c[2] - psi + math.pi) % TWO_PI - math.pi
    edd0 = w2 * (att_c[0] - phi) + c1 * (rate_c[0] - phi_d)
    edd1 = w2 * (att_c[1] - theta) + c1 * (rate_c[1] - theta_d)
    edd2 = w2 * e_psi + c1 * (rate_c[2] - psi_d)
    # 2. kinematic inverse: omega_dot = E eta_dd + E_dot eta_dot
    E = euler_rates_to_body(phi, theta)
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    wd0 = E[0, 0] * edd0 + E[0, 2] * edd2 - ct * theta_d * psi_d
    wd1 = E[1, 1] * edd1 + E[1, 2] * edd2 - sf * phi_d * theta_d
    wd1 += (cf * ct * phi_d - sf * st * theta_d) * psi_d
    wd2 = E[2, 1] * edd1 + E[2, 2] * edd2 - cf * phi_d * theta_d
    wd2 += (-sf * ct * phi_d - cf * st * theta_d) * psi_d
    # 3. moment inverse: control = omega_dot + I^-1 (omega x I omega) - aerodynamic part
    vN, vE, vD = x[I_V], x[I_V + 1], x[I_V + 2]
    qw, qx, qy, qz = x[I_Q], x[I_Q + 1], x[I_Q + 2], x[I_Q + 3]
    # R_WB columns (frames.quat_to_dcm), v_B = R^T v_W
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r10 = 2.0 * (qx * qy + qw * qz)
    r20 = 2.0 * (qx * qz - qw * qy)
    r01 = 2.0 * (qx * qy - qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r21 = 2.0 * (qy * qz + qw * qx)
    r02 = 2.0 * (qx * qz + qw * qy)
    r12 = 2.0 * (qy * qz - qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    u = r00 * vN + r10 * vE + r20 * vD
    v = r01 * vN + r11 * vE + r21 * vD
    w = r02 * vN + r12 * vE + r22 * vD
    _, _, _, La, Ma, Na = aero_accelerations(P, u, v, w, p, q, r)
    Ip0 = P[hp.P_I + 0] * p + P[hp.P_I + 1] * q + P[hp.P_I + 2] * r
    Ip1 = P[hp.P_I + 3] * p + P[hp.P_I + 4] * q + P[hp.P_I + 5] * r
    Ip2 = P[hp.P_I + 6] * p + P[hp.P_I + 7] * q + P[hp.P_I + 8] * r
    g0 = q * Ip2 - r * Ip1
    g1 = r * Ip0 - p * Ip2
    g2 = p * Ip1 - q * Ip0
    gyro0 = P[hp.P_IINV + 0] * g0 + P[hp.P_IINV + 1] * g1 + P[hp.P_IINV + 2] * g2
    gyro1 = P[hp.P_IINV + 3] * g0 + P[hp.P_IINV + 4] * g1 + P[hp.P_IINV + 5] * g2
    gyro2 = P[hp.P_IINV + 6] * g0 + P[hp.P_IINV + 7] * g1 + P[hp.P_IINV + 8] * g2
    coll_act = x[I_ACT + 2]
    dth0 = P[hp.P_COLL_GAIN] * coll_act + P[hp.P_COLL_BIAS] - P[hp.P_TH0_REF]
    rl = wd0 + gyro0 - La - P[hp.P_L_COLL] * dth0
    rm = wd1 + gyro1 - Ma - P[hp.P_M_COLL] * dth0
    rn = wd2 + gyro2 - Na - P[hp.P_N_COLL] * dth0
    a1 = Minv[0, 0] * rl + Minv[0, 1] * rm + Minv[0, 2] * rn
    b1 = Minv[1, 0] * rl + Minv[1, 1] * rm + Minv[1, 2] * rn
    dtr = Minv[2, 0] * rl + Minv[2, 1] * rm + Minv[2, 2] * rn
    # rigging: a1 = long_gain * long, b1 = lat_gain * lat, theta_tr = tr_bias - ped_gain * ped
    act_long = a1 / P[hp.P_LONG_GAIN]
    act_lat = b1 / P[hp.P_LAT_GAIN]
    act_ped = (P[hp.P_TR_BIAS] - (P[hp.P_THTR_REF] + dtr)) / P[hp.P_PED_GAIN]
    # 4. subtract the SCAS (a known function of the state)
    d_long, d_lat, d_ped = scas_compiled(P, x)
    stick = np.empty(4)
    stick[0] = _clip(act_long - d_long, P[hp.P_ACT_MIN + 0], P[hp.P_ACT_MAX + 0])
    stick[1] = _clip(act_lat - d_lat, P[hp.P_ACT_MIN + 1], P[hp.P_ACT_MAX + 1])
    stick[2] = _clip(coll_cmd, P[hp.P_ACT_MIN + 2], P[hp.P_ACT_MAX + 2])
    stick[3] = _clip(act_ped - d_ped, P[hp.P_ACT_MIN + 3], P[hp.P_ACT_MAX + 3])
    wdes = np.empty(3)
    wdes[0] = wd0
    wdes[1] = wd1
    wdes[2] = wd2
    return stick, wdes
