"""Autopilot parameters (Sec. II.B). The one place where their defaults live.

The scenario file's ``[autopilot]`` table is validated against these fields (same names).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class AutopilotParams:
    # Slow-time-scale controller, Eqs. (1)-(4)
    tau_v_s: float = 2.5  # tau_v, horizontal velocity loop time constant, Eq. (3)
    k_r: float = 0.64  # k_r, altitude gain (1/s^2), Eq. (4)
    k_v: float = 1.44  # k_v, altitude-rate gain (1/s), Eq. (4)
    # Maneuverability envelope, Eqs. (6)-(16)
    a_min_mps2: float = 2.0  # A_min: smallest thrust acceleration (not negative thrust)
    a_max_mps2: float = 12.5  # A_max: largest commanded acceleration magnitude (~1.27 g)
    phi_max_deg: float = 30.0  # phi_max: largest angle of a_c from the vertical
    # Loop rates (each must divide the plant's base rate)
    slow_rate_hz: float = 20.0
    fast_rate_hz: float = 100.0
    # Fast-time-scale controller: second-order attitude error dynamics
    fast_omega_rad_s: float = 4.0
    fast_zeta: float = 0.9
    # Aerodynamic force inverse: below blend_lo the attitude is solved in the heading frame
    # (wind axes are undefined at zero airspeed), above blend_hi in the wind frame, smoothly
    # in between (horizontal speed). Chosen: at 1.5 m/s a 0.5 m/s^2 side acceleration turns
    # the velocity at 0.33 rad/s, which the heading could still follow; 4 m/s (~8 kt) is
    # well under the paper's 15 kt NOE speed, so forward flight is always in wind axes.
    blend_lo_mps: float = 1.5
    blend_hi_mps: float = 4.0
    # Hover-turn: the commanded heading (PathCommand.heading_rad) is approached at this rate
    # so that the yaw channel (about 3.7 rad/s^2 per unit pedal) is not saturated.
    hover_turn_rate_deg_s: float = 20.0
