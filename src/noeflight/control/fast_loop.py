"""Fast-time-scale controller and kinematic inverse (Sec. II.B, after the paper's Ref. 4).

0. Attitude reference (design choice, not in the paper; ``attitude_reference_step``): the
   roll and pitch commands of the force inverse (steps every slow-loop period, already
   clipped to +-phi_max by the autopilot) pass through a critically damped second-order
   model at ``omega_r``; it gives the fast loop a smooth command with its rate and
   acceleration to feed forward. Critically damped (zeta = 1) because its impulse response
   is never negative: the reference is a weighted average of past commands and of its
   start, so it never leaves [-phi_max, phi_max] (an underdamped one overshoots a step).
   It is advanced exactly for a command held over the fast period (the matrix exponential).
1. A linear law on the Euler angular accelerations, from the attitude command and the
   angular state (second-order error dynamics, ``omega_f``, ``zeta_f``), with the
   reference's acceleration fed forward:
   ``eta_dd = eta_dd_c + omega_f^2 (eta_c - eta) + 2 zeta_f omega_f (eta_dot_c - eta_dot)``,
   ``eta = (phi, theta, psi)``, the heading error wrapped to [-pi, pi). The heading command
   is not filtered: its rate feed-forward comes from the autopilot (and its acceleration
   feed-forward is zero).
2. The kinematic inverse: ``omega_B = E(phi, theta) eta_dot`` (``frames.euler_rates_to_body``)
   so ``omega_dot_B = E eta_dd + E_dot eta_dot``.
3. The moment inverse of the helicopter model: Euler's equations give the control angular
   acceleration needed, ``omega_dot_B + I^-1 (omega x I omega) - (aerodynamic moments)``;
   the model's control moments are linear in the disc tilts (a1, b1) and the tail-rotor
   pitch (``L = L_lat b1 + L_tr dtr + L_coll dth0`` ...), a 3x3 solve with the collective
   at its current actuator position; cyclic and pedal follow from the rigging.
4. Lag compensation (design choice, not in the paper; ``lag_lead_command``): steps 1-3 give
   the *steady* actuator position that would produce the wanted disc tilt (and tail-rotor
   pitch). Between stick and disc there are two first-order lags, the actuator (0.05 s) and
   the flapping (0.09 s); uncompensated they add ~30 deg of phase at omega_f = 4 rad/s,
   which cost 16 % roll overshoot in attitude steps and a bank beyond phi_max in the closed
   loop. Both lagged states are measured (the state vector holds them), so the stick is
   found by backstepping through them: the tilt is driven towards its wanted value with
   time constant ``tau_flap / n`` and the actuator towards the position that needs, with
   ``tau_act / n`` (``n = lag_speedup``; n = 1 is the uncompensated law exactly).
5. The SCAS is a known function of the state (``vehicle.model.scas_compiled``): the
   actuators are driven to (pilot stick + SCAS), so the stick is the wanted actuator
   position minus the SCAS output.

Named simplifications:
- The lag compensation holds the wanted tilt constant over the lag (its rate is not fed
  forward): the chain stick -> tilt keeps lags of tau / n (n = 3: 0.017 s + 0.030 s) instead
  of being inverted exactly, which would need the time derivative of the wanted tilt.
- The collective is not compensated (the thrust follows the slow loop's collective through
  its own 0.1 s actuator and 0.136 s inflow lags).
- Travel limits are applied last (clipping), without priority between channels.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from noeflight._jit import njit
from noeflight.frames import euler_rates_to_body
from noeflight.vehicle import params as hp
from noeflight.vehicle.model import aero_accelerations, scas_compiled
from noeflight.vehicle.state import (
    COLL,
    I_A1,
    I_ACT_COLL,
    I_ACT_LAT,
    I_ACT_LONG,
    I_ACT_PED,
    I_B1,
    I_QW,
    I_QX,
    I_QY,
    I_QZ,
    I_RATE_P,
    I_RATE_Q,
    I_RATE_R,
    I_VD,
    I_VE,
    I_VN,
    LAT,
    LONG,
    PED,
)

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _clip(a, lo, hi):
    return lo if a < lo else (hi if a > hi else a)


class EulerAngles(NamedTuple):
    """3-2-1 Euler angles of R_WB, rad."""

    phi: float  # roll
    theta: float  # pitch
    psi: float  # heading


class EulerRates(NamedTuple):
    """Their time derivatives, rad/s."""

    phi_dot: float
    theta_dot: float
    psi_dot: float


@njit(cache=True)
def euler_of_state(x):
    qw, qx, qy, qz = x[I_QW], x[I_QX], x[I_QY], x[I_QZ]
    phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = _clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0)
    theta = math.asin(s)
    psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return EulerAngles(phi, theta, psi)


@njit(cache=True)
def euler_rates(phi, theta, p, q, r):
    """eta_dot = E^-1 omega_B (3-2-1 kinematics; theta away from +-90 deg)."""
    sf, cf = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    tt = math.tan(theta)
    phi_d = p + (q * sf + r * cf) * tt
    theta_d = q * cf - r * sf
    psi_d = (q * sf + r * cf) / ct
    return EulerRates(phi_d, theta_d, psi_d)


def reference_transition(omega_r: float, dt: float) -> np.ndarray:
    """exp(A dt) of the critically damped reference ``e_dd = -omega_r^2 e - 2 omega_r e_dot``
    (e = reference - command, command held): ``exp(-w t) [[1 + w t, t], [-w^2 t, 1 - w t]]``."""
    w = float(omega_r)
    d = math.exp(-w * dt)
    return np.array([[d * (1.0 + w * dt), d * dt], [-d * w * w * dt, d * (1.0 - w * dt)]])


@njit(cache=True)
def attitude_reference_step(
    ref, pre, target, yaw_rate_ff, omega_r, F, pre_alpha, dt, att_c, rate_c, acc_c
):
    """Step 0: fill the fast loop's command (att_c, rate_c, acc_c) for this fast step from the
    reference state ``ref`` (rows roll, pitch; columns angle, rate) and the force inverse's
    ``target`` (phi, theta, psi), then advance ``ref`` by one fast period (``F`` from
    ``reference_transition``) with the target held. Heading: the target and the given rate
    feed-forward, no acceleration feed-forward.

    Step 0a, the command prefilter (``pre``: roll, pitch, heading, heading rate;
    ``pre_alpha = 1 - exp(-dt / tau_pre)``): the slow loop's commands step every slow period,
    and a step of the reference's target is a step of its acceleration output, which the lag
    compensation (step 4) multiplies by ~n^2 into a one-tick stick pulse at the travel limit;
    a drop of the guidance's speed followed by a rise within a few cycles pulses it to the
    opposite limit (the "stick limit cycle" of the avoidance turns). The prefilter turns each
    step into a first-order approach with time constant tau_pre, so the reference's
    acceleration is continuous. The heading is prefiltered about the fed-forward rate
    (``psi_f += r_f dt + alpha wrap(psi_c - psi_f - r_f dt)``), so a steady turn has no lag,
    and the rate feed-forward (a difference of successive commands) is smoothed the same way.
    ``pre_alpha = 1`` (tau_pre = 0) passes the commands through: the unfiltered law exactly."""
    w2 = omega_r * omega_r
    if pre_alpha >= 1.0:
        pre[0] = target[0]
        pre[1] = target[1]
        pre[2] = target[2]
        pre[3] = yaw_rate_ff
    else:
        pre[0] += pre_alpha * (target[0] - pre[0])
        pre[1] += pre_alpha * (target[1] - pre[1])
        pre[3] += pre_alpha * (yaw_rate_ff - pre[3])
        pred = pre[2] + pre[3] * dt
        pre[2] = pred + pre_alpha * ((target[2] - pred + math.pi) % TWO_PI - math.pi)
    for i in range(2):
        pos = ref[i, 0]
        rate = ref[i, 1]
        e = pos - pre[i]
        att_c[i] = pos
        rate_c[i] = rate
        acc_c[i] = -w2 * e - 2.0 * omega_r * rate
        ref[i, 0] = pre[i] + F[0, 0] * e + F[0, 1] * rate
        ref[i, 1] = F[1, 0] * e + F[1, 1] * rate
    att_c[2] = pre[2]
    rate_c[2] = pre[3]
    acc_c[2] = 0.0


@njit(cache=True)
def lag_lead_command(z_w, z, act, tau_z, tau_a, n):
    """Step 4: the actuator command (stick + SCAS) for the chain
    ``act_dot = (c - act) / tau_a``, ``z_dot = (act - z) / tau_z`` (z: the disc tilt in
    actuator units, tilt / rigging gain), so that z goes to its wanted steady value z_w.

    Backstepping on the measured z and act: the wanted tilt rate is
    ``z_dot_w = n (z_w - z) / tau_z``, which needs ``act_w = z + tau_z z_dot_w``; the
    actuator is driven to it as ``act_dot = act_w_dot + n (act_w - act) / tau_a``, with
    ``act_w_dot = (1 - n) z_dot`` (z_w held, see the module's simplifications). Then
    ``act - act_w`` decays with tau_a / n and z follows z_w with tau_z / n. For tau_z = 0
    (no second lag: the pedal) ``c = act + n (z_w - act)``. n = 1 gives c = z_w."""
    if tau_z <= 0.0:
        return act + n * (z_w - act)
    z_dot = (act - z) / tau_z
    act_w = z + n * (z_w - z)
    return act + tau_a * (1.0 - n) * z_dot + n * (act_w - act)


@njit(cache=True)
def fast_loop_core(
    P, Minv, x, att_c, rate_c, acc_c, coll_cmd, omega_f, zeta_f, lag_n, omega_dot_des_B
):
    """Stick [long, lat, coll, ped] for attitude command att_c = (phi, theta, psi), Euler-rate
    and Euler-acceleration feed-forward rate_c and acc_c, collective stick coll_cmd;
    ``lag_n`` the speed-up of the compensated actuator and flapping lags (step 4;
    1 = uncompensated). The wanted body angular acceleration of step 2 (rad/s^2) is written
    into ``omega_dot_des_B`` (3,), for logs and tests. (An output array, not a returned tuple:
    the stick alone crosses back into Python at 100 Hz, as cheaply as one array can.)"""
    att = euler_of_state(x)
    phi = att.phi
    theta = att.theta
    psi = att.psi
    p = x[I_RATE_P]
    q = x[I_RATE_Q]
    r = x[I_RATE_R]
    rates = euler_rates(phi, theta, p, q, r)
    phi_d = rates.phi_dot
    theta_d = rates.theta_dot
    psi_d = rates.psi_dot
    # 1. linear law on the Euler angular accelerations
    w2 = omega_f * omega_f
    c1 = 2.0 * zeta_f * omega_f
    e_psi = (att_c[2] - psi + math.pi) % TWO_PI - math.pi
    edd0 = acc_c[0] + w2 * (att_c[0] - phi) + c1 * (rate_c[0] - phi_d)
    edd1 = acc_c[1] + w2 * (att_c[1] - theta) + c1 * (rate_c[1] - theta_d)
    edd2 = acc_c[2] + w2 * e_psi + c1 * (rate_c[2] - psi_d)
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
    vN, vE, vD = x[I_VN], x[I_VE], x[I_VD]
    qw, qx, qy, qz = x[I_QW], x[I_QX], x[I_QY], x[I_QZ]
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
    aero = aero_accelerations(P, u, v, w, p, q, r)
    Ip0 = P[hp.P_I + 0] * p + P[hp.P_I + 1] * q + P[hp.P_I + 2] * r
    Ip1 = P[hp.P_I + 3] * p + P[hp.P_I + 4] * q + P[hp.P_I + 5] * r
    Ip2 = P[hp.P_I + 6] * p + P[hp.P_I + 7] * q + P[hp.P_I + 8] * r
    g0 = q * Ip2 - r * Ip1
    g1 = r * Ip0 - p * Ip2
    g2 = p * Ip1 - q * Ip0
    gyro0 = P[hp.P_IINV + 0] * g0 + P[hp.P_IINV + 1] * g1 + P[hp.P_IINV + 2] * g2
    gyro1 = P[hp.P_IINV + 3] * g0 + P[hp.P_IINV + 4] * g1 + P[hp.P_IINV + 5] * g2
    gyro2 = P[hp.P_IINV + 6] * g0 + P[hp.P_IINV + 7] * g1 + P[hp.P_IINV + 8] * g2
    coll_act = x[I_ACT_COLL]
    dth0 = P[hp.P_COLL_GAIN] * coll_act + P[hp.P_COLL_BIAS] - P[hp.P_TH0_REF]
    rl = wd0 + gyro0 - aero.L - P[hp.P_L_COLL] * dth0
    rm = wd1 + gyro1 - aero.M - P[hp.P_M_COLL] * dth0
    rn = wd2 + gyro2 - aero.N - P[hp.P_N_COLL] * dth0
    a1 = Minv[0, 0] * rl + Minv[0, 1] * rm + Minv[0, 2] * rn
    b1 = Minv[1, 0] * rl + Minv[1, 1] * rm + Minv[1, 2] * rn
    dtr = Minv[2, 0] * rl + Minv[2, 1] * rm + Minv[2, 2] * rn
    # rigging: a1 = long_gain * long, b1 = lat_gain * lat, theta_tr = tr_bias - ped_gain * ped
    act_long = a1 / P[hp.P_LONG_GAIN]
    act_lat = b1 / P[hp.P_LAT_GAIN]
    act_ped = (P[hp.P_TR_BIAS] - (P[hp.P_THTR_REF] + dtr)) / P[hp.P_PED_GAIN]
    # 4. lag compensation through the measured flapping and actuator states
    if lag_n != 1.0:
        tau_f = P[hp.P_TAU_F]
        act_long = lag_lead_command(
            act_long,
            x[I_A1] / P[hp.P_LONG_GAIN],
            x[I_ACT_LONG],
            tau_f,
            P[hp.P_ACT_TAU + LONG],
            lag_n,
        )
        act_lat = lag_lead_command(
            act_lat, x[I_B1] / P[hp.P_LAT_GAIN], x[I_ACT_LAT], tau_f, P[hp.P_ACT_TAU + LAT], lag_n
        )
        act_ped = lag_lead_command(act_ped, 0.0, x[I_ACT_PED], 0.0, P[hp.P_ACT_TAU + PED], lag_n)
    # 5. subtract the SCAS (a known function of the state)
    scas = scas_compiled(P, x)
    stick = np.empty(4)
    stick[LONG] = _clip(act_long - scas.d_long, P[hp.P_ACT_MIN + LONG], P[hp.P_ACT_MAX + LONG])
    stick[LAT] = _clip(act_lat - scas.d_lat, P[hp.P_ACT_MIN + LAT], P[hp.P_ACT_MAX + LAT])
    stick[COLL] = _clip(coll_cmd, P[hp.P_ACT_MIN + COLL], P[hp.P_ACT_MAX + COLL])
    stick[PED] = _clip(act_ped - scas.d_ped, P[hp.P_ACT_MIN + PED], P[hp.P_ACT_MAX + PED])
    omega_dot_des_B[0] = wd0
    omega_dot_des_B[1] = wd1
    omega_dot_des_B[2] = wd2
    return stick
