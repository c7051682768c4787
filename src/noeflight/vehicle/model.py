"""The helicopter: nonlinear 6-DOF rigid body with rotor, SCAS and actuators (Sec. III.A).

The paper flies "a six-degree-of-freedom point-mass system [whose] aerodynamics are specified
by stability derivatives corresponding to a generic helicopter with a built-in SCAS". This
module is that model, built on the AH-1S data of ``params.py``:

- rigid body: position and velocity in W, attitude quaternion q_WB, body rates; gravity;
  Euler's equations with the full inertia; fixed-step RK4 (quaternion renormalised per step);
- main rotor: thrust per mass a_T with a first-order lag to its collective steady value
  -Z_coll (theta0 - theta0_0), acting along the disc normal
  n_B = [sin a1 cos b1, sin b1, -cos a1 cos b1]; the disc tilts a1, b1 follow the cyclic
  1:1 with first-order flapping (tau = 16 / (Lock Omega));
- tail rotor: side force Y_tr theta_tr; control moments linear about the data sheet's hover
  rigging (torque reaction = the N-collective term);
- aerodynamic damping and coupling from the stability derivatives, interpolated in airspeed;
  the u-dependence is an integral of the tabulated slope so that the linearisation reproduces
  the table at every speed; quadratic fuselage drag per body axis;
- SCAS: pitch and roll rate damping and attitude hold, yaw rate damping, each clipped to
  +-20 % authority, added to the pilot's stick ahead of the actuators;
- actuators: first-order lags towards the commanded position clipped to the travel limits.

Named simplifications (each also noted where it is coded):
- Still air: the air velocity is the inertial velocity (no wind model in the scenario).
- X_coll (-0.63) and Y_coll (-0.43) of the data sheet are left out (under 1 % of Z_coll);
  Zq and Yr aerodynamic terms are not on the data sheet and are zero.
- Beyond the table's last speed (40 kt) the derivatives are held constant, except Zu, which
  fades linearly to zero over 20 kt (translational lift saturates instead of growing
  without bound).
- The table is for forward flight: sideward flight uses the coefficients at the total
  airspeed; for rearward flight X and M are odd in u and the Z-u part is mirrored (even,
  translational lift works both ways).
- Aerodynamic forces act at the CG (fuselage drag makes no moment).
- The rotor speed is constant (governed): no engine or rotor-speed dynamics.

All compiled functions take flat float64 arrays: the state ``x`` (layout in ``state.py``),
the stick ``[long, lat, coll, ped]`` and the packed parameters ``P`` (``params.pack``); those
that give several numbers return a ``NamedTuple`` (``AeroAccelerations``, ...), read by field.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from noeflight._jit import njit
from noeflight.frames import quat_derivative, quat_to_dcm
from noeflight.rates import SimParams
from noeflight.vehicle import params as hp
from noeflight.vehicle.params import (
    D_LP,
    D_LQ,
    D_LU,
    D_LV,
    D_MP,
    D_MQ,
    D_MU,
    D_MW,
    D_NP,
    D_NR,
    D_NU,
    D_NV,
    D_XU,
    D_XW,
    D_YU,
    D_YV,
    D_ZU,
    D_ZW,
    P_ACT_MAX,
    P_ACT_MIN,
    P_ACT_TAU,
    P_COLL_BIAS,
    P_COLL_GAIN,
    P_FX,
    P_FY,
    P_FZ,
    P_G,
    P_I,
    P_IINV,
    P_L_COLL,
    P_L_LAT,
    P_L_TR,
    P_LAT_GAIN,
    P_LONG_GAIN,
    P_M_COLL,
    P_M_LONG,
    P_M_TR,
    P_MASS,
    P_N_COLL,
    P_N_LAT,
    P_N_TR,
    P_NSPD,
    P_PED_GAIN,
    P_RHO,
    P_SCAS_AUTH,
    P_SCAS_ON,
    P_SCAS_PHI_REF,
    P_SCAS_PITCH_ATT,
    P_SCAS_PITCH_RATE,
    P_SCAS_ROLL_ATT,
    P_SCAS_ROLL_RATE,
    P_SCAS_THETA_REF,
    P_SCAS_YAW_RATE,
    P_TABLE,
    P_TAU_F,
    P_TAU_T,
    P_TH0_REF,
    P_TH0_ZERO,
    P_THTR_REF,
    P_TR_BIAS,
    P_X0,
    P_Y0,
    P_Y_TR,
    P_Z_COLL,
    P_ZU_FADE,
    HelicopterParams,
)
from noeflight.vehicle.state import (
    I_A1,
    I_ACT,
    I_ACT_COLL,
    I_ACT_LAT,
    I_ACT_LONG,
    I_ACT_PED,
    I_AT,
    I_B1,
    I_OMEGA,
    I_PD,
    I_PE,
    I_PN,
    I_Q,
    I_QW,
    I_QX,
    I_QY,
    I_QZ,
    I_RATE_P,
    I_RATE_Q,
    I_RATE_R,
    I_V,
    I_VD,
    I_VE,
    I_VN,
    LAT,
    LONG,
    N_STATE,
    PED,
    SL_OMEGA,
    SL_Q,
    SL_V,
)


# ---------------------------------------------------------------------------------------------
# What the compiled functions return (numba builds and reads these by field)
# ---------------------------------------------------------------------------------------------
class TableSegment(NamedTuple):
    """Where an airspeed falls in the derivative table."""

    i: int  # the segment [speed i, speed i + 1]
    w: float  # the weight of speed i + 1 (0 at speed i, 1 at speed i + 1)


class AeroAccelerations(NamedTuple):
    """Aerodynamic specific force (m/s^2) and angular acceleration (rad/s^2), in B."""

    fx: float
    fy: float
    fz: float
    L: float
    M: float
    N: float


class ControlAccelerations(NamedTuple):
    """The rotor's disc normal, the tail rotor's side force per mass (m/s^2) and the control
    angular accelerations (rad/s^2), in B."""

    nx: float
    ny: float
    nz: float
    fy_tr: float
    L: float
    M: float
    N: float


class ScasIncrements(NamedTuple):
    """The SCAS's stick increments (stick units), added ahead of the actuators."""

    d_long: float
    d_lat: float
    d_ped: float


# ---------------------------------------------------------------------------------------------
# Stability-derivative table: interpolation and the closed-form u-integral
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _segment(P, V):
    """The segment of airspeed V >= 0 in the table (held beyond the end)."""
    n = int(P[P_NSPD])
    if n == 1:
        return TableSegment(0, 0.0)
    S = P_TABLE
    if V >= P[S + n - 1]:
        return TableSegment(n - 2, 1.0)
    i = 0
    while V > P[S + i + 1]:
        i += 1
    return TableSegment(i, (V - P[S + i]) / (P[S + i + 1] - P[S + i]))


@njit(cache=True)
def _coef(P, row, i, w):
    n = int(P[P_NSPD])
    base = P_TABLE + n * (1 + row)
    if n == 1:
        return P[base]
    return P[base + i] * (1.0 - w) + P[base + i + 1] * w


@njit(cache=True)
def coefficient(P, row, V):
    """Derivative ``DERIVATIVE_NAMES[row]`` interpolated linearly at airspeed V (m/s)."""
    seg = _segment(P, V)
    return _coef(P, row, seg.i, seg.w)


@njit(cache=True)
def _integral(P, row, U, fade):
    """Closed-form integral from 0 to U >= 0 of the piecewise-linear coefficient c_row(s).

    Beyond the table's last speed the coefficient is held (fade <= 0) or fades linearly to
    zero over ``fade`` m/s (and is zero after)."""
    n = int(P[P_NSPD])
    S = P_TABLE
    base = P_TABLE + n * (1 + row)
    total = 0.0
    for i in range(n - 1):
        s0 = P[S + i]
        s1 = P[S + i + 1]
        c0 = P[base + i]
        c1 = P[base + i + 1]
        if U <= s1:
            cu = c0 + (c1 - c0) * (U - s0) / (s1 - s0)
            return total + 0.5 * (c0 + cu) * (U - s0)
        total += 0.5 * (c0 + c1) * (s1 - s0)
    # beyond the table: the last coefficient, held or fading out
    d = U - P[S + n - 1]
    c = P[base + n - 1]
    if fade <= 0.0:
        return total + c * d
    d = min(d, fade)
    return total + c * (d - 0.5 * d * d / fade)


@njit(cache=True)
def _drag_slope_integral(P, U):
    """Integral from 0 to U of rho f_x min(s, s_last) / m: the fuselage-drag slope that the
    table's Xu already contains, added back to the rotor part up to the last table speed."""
    n = int(P[P_NSPD])
    s_last = P[P_TABLE + n - 1]
    k = P[P_RHO] * P[P_FX] / P[P_MASS]
    if U <= s_last:
        return 0.5 * k * U * U
    return k * (0.5 * s_last * s_last + s_last * (U - s_last))


@njit(cache=True)
def aero_accelerations(P, u, v, w, p, q, r):
    """Aerodynamic specific force (m/s^2) and angular acceleration (rad/s^2) in B.

    Stability derivatives (data sheet, AH-1S) plus quadratic fuselage drag, for the air
    velocity [u, v, w] and body rates [p, q, r].
    The u-terms are integrals so that d/du gives the tabulated Xu, Zu, Mu at every speed:
    X_u-part(u) = sgn(u) int_0^|u| (Xu(s) + rho f_x min(s, s_last) / m) ds (odd: drag opposes
    motion both ways), M_u-part likewise (odd: flapback reverses), Z_u-part(u) =
    int_0^|u| Zu(s) ds for u >= 0 and int_0^|u| Zu(s) ds + 2 Zu(0) u for u < 0 (even up to
    a slope kept continuous through hover: translational lift works backwards too).
    """
    V = math.sqrt(u * u + v * v + w * w)
    seg = _segment(P, V)
    i = seg.i
    wt = seg.w
    au = abs(u)
    sgn = 1.0 if u >= 0.0 else -1.0
    x_part = sgn * (_integral(P, D_XU, au, 0.0) + _drag_slope_integral(P, au))
    m_part = sgn * _integral(P, D_MU, au, 0.0)
    # Z: translational lift saturates beyond the table (params.zu_fade_kt)
    z_part = _integral(P, D_ZU, au, P[P_ZU_FADE])
    if u < 0.0:
        z_part += 2.0 * _coef(P, D_ZU, 0, 0.0) * u
    half_rho_m = 0.5 * P[P_RHO] / P[P_MASS]
    fx = x_part + _coef(P, D_XW, i, wt) * w - half_rho_m * P[P_FX] * au * u
    fy = _coef(P, D_YV, i, wt) * v - half_rho_m * P[P_FY] * abs(v) * v
    fz = z_part + _coef(P, D_ZW, i, wt) * w - half_rho_m * P[P_FZ] * abs(w) * w
    L = _coef(P, D_LV, i, wt) * v + _coef(P, D_LP, i, wt) * p + _coef(P, D_LQ, i, wt) * q
    M = m_part + _coef(P, D_MW, i, wt) * w + _coef(P, D_MQ, i, wt) * q + _coef(P, D_MP, i, wt) * p
    N = _coef(P, D_NV, i, wt) * v + _coef(P, D_NP, i, wt) * p + _coef(P, D_NR, i, wt) * r
    # Lu, Nu, Yu and the hover force offsets (zero on the data sheet: params.py), added last so
    # that zero adds nothing
    L += sgn * _integral(P, D_LU, au, 0.0)
    N += sgn * _integral(P, D_NU, au, 0.0)
    fy += sgn * _integral(P, D_YU, au, 0.0)
    fx += P[P_X0]
    fy += P[P_Y0]
    return AeroAccelerations(fx, fy, fz, L, M, N)


# ---------------------------------------------------------------------------------------------
# Rigging, rotor and control moments
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def collective_pitch(P, coll):
    """theta0 = 0.22 coll + 0.14 rad (JSBSim ah1s rigging)."""
    return P[P_COLL_GAIN] * coll + P[P_COLL_BIAS]


@njit(cache=True)
def tail_rotor_pitch(P, ped):
    """theta_tr = bias - 0.37 ped (+ped = right pedal = nose right = less tail-rotor pitch)."""
    return P[P_TR_BIAS] - P[P_PED_GAIN] * ped


@njit(cache=True)
def thrust_steady(P, coll):
    """Steady thrust per mass for collective stick ``coll``: -Z_coll (theta0 - theta0_0)."""
    return -P[P_Z_COLL] * (collective_pitch(P, coll) - P[P_TH0_ZERO])


@njit(cache=True)
def control_accelerations(P, a1, b1, coll, ped):
    """Rotor and tail-rotor specific force and control angular acceleration in B.

    Thrust a_T is *not* an argument: the force returned is per unit thrust along the disc
    normal n_B plus the tail-rotor side force: the disc normal, the tail-rotor side force per
    mass, and the control moments per inertia, linear
    about the hover rigging (data sheet): L = 145.8 b1 + 6.38 dth_tr - 0.94 dth0;
    M = -26.5 a1 - 1.67 dth0 - 0.12 dth_tr; N = 11.3 dth0 - 9.89 dth_tr - 0.23 b1.
    """
    ca1 = math.cos(a1)
    cb1 = math.cos(b1)
    nx = math.sin(a1) * cb1
    ny = math.sin(b1)
    nz = -ca1 * cb1
    th_tr = tail_rotor_pitch(P, ped)
    dth0 = collective_pitch(P, coll) - P[P_TH0_REF]
    dtr = th_tr - P[P_THTR_REF]
    fy_tr = P[P_Y_TR] * th_tr
    L = P[P_L_LAT] * b1 + P[P_L_TR] * dtr + P[P_L_COLL] * dth0
    M = P[P_M_LONG] * a1 + P[P_M_COLL] * dth0 + P[P_M_TR] * dtr
    N = P[P_N_COLL] * dth0 + P[P_N_TR] * dtr + P[P_N_LAT] * b1
    return ControlAccelerations(nx, ny, nz, fy_tr, L, M, N)


# ---------------------------------------------------------------------------------------------
# SCAS
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def _clip(a, lo, hi):
    return lo if a < lo else (hi if a > hi else a)


@njit(cache=True)
def scas_compiled(P, x):
    """SCAS stick increments for state x; zero when disabled.

    Pitch: d_long = 0.281 (theta - theta_ref) + 0.727 q (nose up -> forward stick);
    roll: d_lat = -0.133 (phi - phi_ref) - 0.096 p (right bank -> left stick);
    yaw: d_ped = -0.33 r (rate damping only, see params). Each clipped to +-authority.
    """
    if P[P_SCAS_ON] == 0.0:
        return ScasIncrements(0.0, 0.0, 0.0)
    qw = x[I_QW]
    qx = x[I_QX]
    qy = x[I_QY]
    qz = x[I_QZ]
    phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = _clip(2.0 * (qw * qy - qz * qx), -1.0, 1.0)
    theta = math.asin(s)
    auth = P[P_SCAS_AUTH]
    d_long = P[P_SCAS_PITCH_ATT] * (theta - P[P_SCAS_THETA_REF])
    d_long += P[P_SCAS_PITCH_RATE] * x[I_RATE_Q]
    d_lat = P[P_SCAS_ROLL_ATT] * (phi - P[P_SCAS_PHI_REF]) + P[P_SCAS_ROLL_RATE] * x[I_RATE_P]
    d_ped = P[P_SCAS_YAW_RATE] * x[I_RATE_R]
    return ScasIncrements(
        _clip(d_long, -auth, auth), _clip(d_lat, -auth, auth), _clip(d_ped, -auth, auth)
    )


@njit(cache=True)
def actuator_command(P, x, stick):
    """The actuators' commanded positions: pilot stick (clipped to its travel) + SCAS,
    clipped to the actuator travel. Returns a new 4-vector."""
    scas = scas_compiled(P, x)
    cmd = np.empty(4)
    for k in range(4):
        cmd[k] = _clip(stick[k], P[P_ACT_MIN + k], P[P_ACT_MAX + k])
    cmd[LONG] += scas.d_long
    cmd[LAT] += scas.d_lat
    cmd[PED] += scas.d_ped
    for k in range(4):
        cmd[k] = _clip(cmd[k], P[P_ACT_MIN + k], P[P_ACT_MAX + k])
    return cmd


# ---------------------------------------------------------------------------------------------
# The equations of motion
# ---------------------------------------------------------------------------------------------


@njit(cache=True)
def derivatives_compiled(x, stick, P):
    """dx/dt for state x and pilot stick [long, lat, coll, ped] (P: params.pack)."""
    xdot = np.empty(N_STATE)
    q = x[SL_Q]
    R = quat_to_dcm(q)
    vN = x[I_VN]
    vE = x[I_VE]
    vD = x[I_VD]
    # Air velocity in B (still air): v_B = R^T v_W
    u = R[0, 0] * vN + R[1, 0] * vE + R[2, 0] * vD
    v = R[0, 1] * vN + R[1, 1] * vE + R[2, 1] * vD
    w = R[0, 2] * vN + R[1, 2] * vE + R[2, 2] * vD
    p = x[I_RATE_P]
    qr = x[I_RATE_Q]
    r = x[I_RATE_R]
    a_T = x[I_AT]
    a1 = x[I_A1]
    b1 = x[I_B1]
    act_long = x[I_ACT_LONG]
    act_lat = x[I_ACT_LAT]
    act_coll = x[I_ACT_COLL]
    act_ped = x[I_ACT_PED]

    aero = aero_accelerations(P, u, v, w, p, qr, r)
    ctrl = control_accelerations(P, a1, b1, act_coll, act_ped)
    fx = aero.fx + a_T * ctrl.nx
    fy = aero.fy + (a_T * ctrl.ny + ctrl.fy_tr)
    fz = aero.fz + a_T * ctrl.nz

    # Translational: p_dot = v_W; v_dot = R f_B + g e_D
    xdot[I_PN] = vN
    xdot[I_PE] = vE
    xdot[I_PD] = vD
    for k in range(3):
        xdot[I_V + k] = R[k, 0] * fx + R[k, 1] * fy + R[k, 2] * fz
    xdot[I_VD] += P[P_G]

    # Attitude kinematics
    qd = quat_derivative(q, x[SL_OMEGA])
    for k in range(4):
        xdot[I_Q + k] = qd[k]

    # Euler's equations: omega_dot = alpha - I^-1 (omega x I omega), alpha = the moments per
    # inertia (the data sheet's moment rows are angular accelerations)
    Ip0 = P[P_I + 0] * p + P[P_I + 1] * qr + P[P_I + 2] * r
    Ip1 = P[P_I + 3] * p + P[P_I + 4] * qr + P[P_I + 5] * r
    Ip2 = P[P_I + 6] * p + P[P_I + 7] * qr + P[P_I + 8] * r
    g0 = qr * Ip2 - r * Ip1
    g1 = r * Ip0 - p * Ip2
    g2 = p * Ip1 - qr * Ip0
    alpha = (aero.L + ctrl.L, aero.M + ctrl.M, aero.N + ctrl.N)
    for k in range(3):
        xdot[I_OMEGA + k] = alpha[k] - (
            P[P_IINV + 3 * k] * g0 + P[P_IINV + 3 * k + 1] * g1 + P[P_IINV + 3 * k + 2] * g2
        )

    # Rotor: thrust lag, first-order flapping towards the cyclic's 1:1 steady tilt
    xdot[I_AT] = (thrust_steady(P, act_coll) - a_T) / P[P_TAU_T]
    xdot[I_A1] = (P[P_LONG_GAIN] * act_long - a1) / P[P_TAU_F]
    xdot[I_B1] = (P[P_LAT_GAIN] * act_lat - b1) / P[P_TAU_F]

    # Actuators: first-order lags towards (pilot + SCAS) clipped to the travel
    cmd = actuator_command(P, x, stick)
    for k in range(4):
        xdot[I_ACT + k] = (cmd[k] - x[I_ACT + k]) / P[P_ACT_TAU + k]
    return xdot


@njit(cache=True)
def rk4_step_compiled(x, stick, P, dt):
    """One fixed RK4 step of length dt (the stick held); quaternion renormalised."""
    k1 = derivatives_compiled(x, stick, P)
    k2 = derivatives_compiled(x + 0.5 * dt * k1, stick, P)
    k3 = derivatives_compiled(x + 0.5 * dt * k2, stick, P)
    k4 = derivatives_compiled(x + dt * k3, stick, P)
    xn = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    nq = math.sqrt(xn[I_QW] ** 2 + xn[I_QX] ** 2 + xn[I_QY] ** 2 + xn[I_QZ] ** 2)
    for k in range(4):
        xn[I_Q + k] /= nq
    return xn


@njit(cache=True)
def rk4_steps_compiled(x, stick, P, dt, n):
    """n RK4 steps with the pilot stick held."""
    for _ in range(n):
        x = rk4_step_compiled(x, stick, P, dt)
    return x


# ---------------------------------------------------------------------------------------------
# Python-facing API (parameters as the frozen dataclass)
# ---------------------------------------------------------------------------------------------

BASE_DT_S = 1.0 / SimParams.base_rate_hz  # the closed loop's default base step (0.01 s)


def _P(params: HelicopterParams) -> np.ndarray:
    return hp.pack(params)


def _f64(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def derivatives(params: HelicopterParams, x, stick) -> np.ndarray:
    """dx/dt of the full state for the pilot's stick [long, lat, coll, ped]."""
    return derivatives_compiled(_f64(x), _f64(stick), _P(params))


def rk4_step(params: HelicopterParams, x, stick, dt: float = BASE_DT_S) -> np.ndarray:
    """The state after one RK4 step of dt seconds with the stick held."""
    return rk4_step_compiled(_f64(x), _f64(stick), _P(params), float(dt))


def scas_output(params: HelicopterParams, x) -> np.ndarray:
    """The SCAS's stick increments [d_long, d_lat, 0, d_ped] for state x (pure).

    The actuators are driven towards clip(clip(stick) + scas_output(x)); an autopilot that
    wants the actuators at s flies the stick s - scas_output(x).
    """
    scas = scas_compiled(_P(params), _f64(x))
    return np.array([scas.d_long, scas.d_lat, 0.0, scas.d_ped])


def airspeed(x) -> float:
    """Airspeed, m/s (still air: |v_W|)."""
    return float(np.linalg.norm(np.asarray(x)[SL_V]))


def thrust_per_mass(params: HelicopterParams, coll: float) -> float:
    """Steady main-rotor thrust per mass (m/s^2) for collective stick ``coll``."""
    return float(thrust_steady(_P(params), float(coll)))


def collective_for_thrust(params: HelicopterParams, a_T: float) -> float:
    """The collective stick whose steady thrust per mass is a_T (inverse of thrust_per_mass,
    not clipped to the travel)."""
    theta0 = params.theta0_zero_thrust_rad + a_T / (-params.Z_coll)
    return (theta0 - params.coll_bias_rad) / params.coll_gain_rad


def disc_tilt_steady(params: HelicopterParams, long: float, lat: float) -> tuple[float, float]:
    """Steady disc tilt (a1, b1), rad, for cyclic actuator positions: 1:1 with the cyclic
    blade angle (0.17 rad per unit long, 0.14 rad per unit lat)."""
    return params.long_gain_rad * long, params.lat_gain_rad * lat


def cyclic_for_disc_tilt(params: HelicopterParams, a1: float, b1: float) -> tuple[float, float]:
    """The cyclic actuator positions (long, lat) whose steady disc tilt is (a1, b1)."""
    return a1 / params.long_gain_rad, b1 / params.lat_gain_rad


def aero_force_moment_B(params: HelicopterParams, v_air_B, omega_B=(0.0, 0.0, 0.0)):
    """(specific force in B, angular acceleration in B) of the stability-derivative
    aerodynamics and fuselage drag alone (no rotor thrust, no control moments)."""
    a = aero_accelerations(_P(params), *map(float, v_air_B), *map(float, omega_B))
    return np.array([a.fx, a.fy, a.fz]), np.array([a.L, a.M, a.N])


def steady_specific_force_B(
    params: HelicopterParams, v_air_B, coll: float, a1: float, b1: float, ped: float
) -> np.ndarray:
    """Non-gravitational specific force in B (m/s^2) at zero body rates, with the thrust at
    the collective's steady value along the disc tilted by (a1, b1), the tail rotor's side
    force for ``ped`` and the aerodynamic force for air velocity v_air_B."""
    P = _P(params)
    fa, _ = aero_force_moment_B(params, v_air_B)
    c = control_accelerations(P, float(a1), float(b1), coll, ped)
    a_T = thrust_steady(P, float(coll))
    return fa + np.array([a_T * c.nx, a_T * c.ny + c.fy_tr, a_T * c.nz])


def steady_specific_force_W(
    params: HelicopterParams, v_W, q_WB, coll: float, a1: float, b1: float, ped: float
) -> np.ndarray:
    """steady_specific_force_B rotated into W, for inertial velocity v_W (still air)."""
    R = quat_to_dcm(_f64(q_WB))
    v_B = R.T @ _f64(v_W)
    return R @ steady_specific_force_B(params, v_B, coll, a1, b1, ped)


def control_moment_matrix(params: HelicopterParams) -> tuple[np.ndarray, np.ndarray]:
    """(G, stick_ref): with the flapping in steady state, the control angular acceleration
    [L, M, N] (rad/s^2) is exactly G @ (actuators - stick_ref), G 3x4 over
    [long, lat, coll, ped]. stick_ref is the data sheet's hover rigging (theta0 15.2 deg,
    theta_tr 0.144 rad, cyclic centred)."""
    p = params
    cg, pg = p.coll_gain_rad, -p.ped_gain_rad  # d theta0 / d coll, d theta_tr / d ped
    G = np.array(
        [
            [0.0, p.L_lat * p.lat_gain_rad, p.L_coll * cg, p.L_tr * pg],
            [p.M_long * p.long_gain_rad, 0.0, p.M_coll * cg, p.M_tr * pg],
            [0.0, p.N_lat * p.lat_gain_rad, p.N_coll * cg, p.N_tr * pg],
        ]
    )
    stick_ref = np.array(
        [
            0.0,
            0.0,
            (p.theta0_ref_rad - p.coll_bias_rad) / p.coll_gain_rad,
            (p.tr_bias_rad - p.theta_tr_ref_rad) / p.ped_gain_rad,
        ]
    )
    return G, stick_ref


class Helicopter:
    """The plant with memory: ``reset(x0)``, ``step(stick, dt)``, ``x``.

    ``step`` integrates one fixed RK4 step with the pilot's stick held (the closed loop calls
    it at the 100 Hz base rate).
    """

    def __init__(self, params: HelicopterParams | None = None):
        self.params = params if params is not None else hp.generic_helicopter()
        self._P = hp.pack(self.params)
        self._x = np.zeros(N_STATE)
        self._x[I_QW] = 1.0

    def reset(self, x0) -> None:
        x = np.array(x0, dtype=np.float64)
        if x.shape != (N_STATE,):
            raise ValueError(f"state must have {N_STATE} entries, got shape {x.shape}")
        x[SL_Q] /= np.linalg.norm(x[SL_Q])
        self._x = x

    @property
    def x(self) -> np.ndarray:
        """The current state (a copy)."""
        return self._x.copy()

    def step(self, stick, dt: float = BASE_DT_S) -> np.ndarray:
        self._x = rk4_step_compiled(self._x, _f64(stick), self._P, float(dt))
        return self._x

    def derivatives(self, x, stick) -> np.ndarray:
        """dx/dt at state x for the pilot's stick (pure; the ``Plant`` interface)."""
        return derivatives_compiled(_f64(x), _f64(stick), self._P)

    def set_scas_reference(self, phi_ref_rad: float, theta_ref_rad: float) -> None:
        """Move the SCAS attitude-hold references (as JSBSim's theta/phi-trim inputs)."""
        P = self._P.copy()
        P[P_SCAS_PHI_REF] = phi_ref_rad
        P[P_SCAS_THETA_REF] = theta_ref_rad
        P.setflags(write=False)
        self._P = P
