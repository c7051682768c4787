"""Slow-time-scale controller (Sec. II.B): Eqs. (1)-(4), then the envelope (Eqs. 6-16).

Inputs: the guidance's ``PathCommand`` (Delta r_H, V_d, gamma_d, r_zd) and the positional
state ``p_W``, ``v_W`` (north-east-down). Output: the desired acceleration ``a_d`` and the
commanded acceleration ``a_c`` (Eq. 5) after the envelope, both specific forces in W with
gravity removed (hover is ``a_z = -g``). ``slow_loop_core`` is run by
``control.autopilot.Autopilot.slow_update``, the one slow-loop path (flown and tested).

Degenerate input: when the path end coincides with the helicopter (``||Delta r_H|| = 0``)
the direction of Eq. (1) is undefined; ``v_Hd := 0`` (hold still), which the envelope
handles as its hover case.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from noeflight._jit import njit
from noeflight.control.envelope import envelope_core

# ||Delta r_H|| (m) below which Eq. (1) has no direction: a millimetre is far below any
# position resolution that matters to the path.
DELTA_R_ZERO_M = 1e-3


class SlowLoopCore(NamedTuple):
    """What ``slow_loop_core`` returns (floats, W north-east-down; numba builds it by field)."""

    v_Hd_n: float  # desired horizontal velocity (Eq. 1), m/s
    v_Hd_e: float
    v_zd: float  # desired vertical velocity, down (Eq. 2), m/s
    a_Hd_n: float  # desired acceleration (Eqs. 3-4), m/s^2
    a_Hd_e: float
    a_zd: float
    a_Hc_n: float  # commanded acceleration after the envelope (Eq. 5), m/s^2
    a_Hc_e: float
    a_zc: float
    k: float  # speed scale of Eq. (9)
    case: int  # an EnvelopeCase value
    v_H_max: float  # Eq. (13), m/s


@njit(cache=True)
def slow_loop_core(
    end_n: float,
    end_e: float,
    V_d: float,
    gamma_d: float,
    r_zd: float,
    p_n: float,
    p_e: float,
    p_z: float,
    v_n: float,
    v_e: float,
    v_z: float,
    tau_v: float,
    k_r: float,
    k_v: float,
    g: float,
    a_min: float,
    a_max: float,
    phi_max: float,
    v_down_max: float,
    stop_fraction: float,
    brake_reserve: float,
):
    """Eqs. (1)-(4) and the envelope on floats."""
    dr_n = end_n - p_n
    dr_e = end_e - p_e
    dr = math.hypot(dr_n, dr_e)
    if dr > DELTA_R_ZERO_M:
        v_Hd_n = V_d * dr_n / dr  # Eq. (1)
        v_Hd_e = V_d * dr_e / dr
    else:
        v_Hd_n = 0.0  # degenerate (module doc)
        v_Hd_e = 0.0
    v_zd = -V_d * math.tan(gamma_d)  # Eq. (2)
    a_Hd_n = (v_Hd_n - v_n) / tau_v  # Eq. (3)
    a_Hd_e = (v_Hd_e - v_e) / tau_v
    a_zd = k_r * (r_zd - p_z) + k_v * (v_zd - v_z) - g  # Eq. (4)
    # Eq. (4) is k_v (v_zd + (k_r / k_v) e - v_z) - g with e = r_zd - p_z: a velocity loop on
    # the reference rate v_zd + (k_r / k_v) e. Named addition: above the command (e > 0) the
    # descent that reference asks for is limited to what the envelope can still stop within
    # the height left (stop_fraction of the largest upward acceleration, A_max - g, leaving
    # the rest for the attitude and rotor lags) and to v_down_max in all. Otherwise, a few
    # metres above the command after climbing over a wood, Eq. (4) built up a 6 m/s descent
    # that the saturated envelope (A_max) could not arrest: the skids came to 1.4 m of the
    # ground at a 10 ft clearance. Below the limit, Eq. (4) as the paper writes it.
    e_z = r_zd - p_z
    if e_z > 0.0:
        v_lim = math.sqrt(2.0 * stop_fraction * max(a_max - g, 0.0) * e_z)
        v_lim = min(v_lim, max(v_down_max - v_zd, 0.0))
        if k_r * e_z > k_v * v_lim:
            a_zd = k_v * (v_zd + v_lim - v_z) - g
    env = envelope_core(a_zd, v_Hd_n, v_Hd_e, v_n, v_e, tau_v, a_min, a_max, phi_max, brake_reserve)
    return SlowLoopCore(
        v_Hd_n=v_Hd_n,
        v_Hd_e=v_Hd_e,
        v_zd=v_zd,
        a_Hd_n=a_Hd_n,
        a_Hd_e=a_Hd_e,
        a_zd=a_zd,
        a_Hc_n=env.a_Hc_n,
        a_Hc_e=env.a_Hc_e,
        a_zc=env.a_zc,
        k=env.k,
        case=env.case,
        v_H_max=env.v_H_max,
    )
