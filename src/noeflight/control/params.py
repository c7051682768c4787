"""Autopilot parameters (Sec. II.B). The one place where their defaults live.

The scenario file's ``[autopilot]`` table is validated against these fields (same names).
"""

from __future__ import annotations

from dataclasses import dataclass

# Largest lag_speedup accepted: the compensated actuator's discrete error shrinks by
# 1 - n (1 - exp(-dt / tau_act)) per 0.01 s step, 1 - 0.181 n, which is stable for n < 11;
# 5 keeps it monotone (>= 0.09) and the stick's high-frequency gain n^2 at most 25.
LAG_SPEEDUP_MAX = 5.0


@dataclass(frozen=True)
class AutopilotParams:
    # Slow-time-scale controller, Eqs. (1)-(4)
    # tau_v, horizontal velocity loop time constant, Eq. (3). 1.5 s: with the path feeder's
    # 3 s look-ahead the cross-track mode has zeta = 0.5 sqrt(3 / 1.5) = 0.71 (a slower loop,
    # 2.5 s, gives 0.55 and a 5.8 m overshoot after 90 deg corners at 15 kt); the attitude
    # loop (omega_f 4 rad/s) stays > 5x faster than 1 / tau_v.
    tau_v_s: float = 1.5
    # k_r, k_v: altitude gains of Eq. (4), (1/s^2) and (1/s). 1.0 and 2.0: s^2 + k_v s + k_r
    # is critically damped at sqrt(k_r) = 1 rad/s, still 4x slower than the attitude loop;
    # the altitude error where the demo path starts to climb is 0.32 m.
    k_r: float = 1.0
    k_v: float = 2.0
    # The descent Eq. (4)'s altitude error may ask for (slow_loop.py, named addition): at most
    # this in all (the guidance's max_descent_rate_mps, 3 m/s), and no more than stops within
    # the height left with this fraction of the envelope's largest upward acceleration
    # (A_max - g = 2.7 m/s^2; half, for the attitude and rotor lags before it acts).
    descent_rate_max_mps: float = 3.0
    descent_stop_fraction: float = 0.5
    # Maneuverability envelope, Eqs. (6)-(16)
    a_min_mps2: float = 2.0  # A_min: smallest thrust acceleration (not negative thrust)
    a_max_mps2: float = 12.5  # A_max: largest commanded acceleration magnitude (~1.27 g)
    phi_max_deg: float = 30.0  # phi_max: largest angle of a_c from the vertical
    # Braking reserve (envelope.py, named addition): when Eq. (3) asks to slow down, up to
    # this much of A_max is kept for the horizontal instead of the vertical's priority
    # taking all of it. 0 = the paper's Step 1.
    brake_reserve_mps2: float = 3.0
    # Loop rates (each must divide the plant's base rate)
    slow_rate_hz: float = 20.0
    fast_rate_hz: float = 100.0
    # Fast-time-scale controller: second-order attitude error dynamics
    fast_omega_rad_s: float = 4.0
    fast_zeta: float = 0.9
    # Attitude reference of the fast loop (fast_loop.py, step 0): critically damped at this
    # natural frequency. 4 rad/s (chosen): the bandwidth of the attitude loop it feeds, so the
    # flown attitude responds about as fast as the attitude loop alone would (90 % of a step
    # in 0.97 s, against 0.8 s without the reference), while staying > 5x faster than
    # 1 / tau_v.
    attitude_ref_omega_rad_s: float = 4.0
    # Command prefilter of the fast loop (fast_loop.py, step 0a): the slow loop's attitude
    # and heading commands approach each new value with this time constant instead of
    # stepping, so the reference's acceleration feed-forward has no steps for the lag
    # compensation to amplify into stick pulses at the travel limits. 0 = no prefilter.
    attitude_prefilter_tau_s: float = 0.05
    # The heading command's acceleration limit (autopilot.py, _heading_limited): the yaw rate
    # commanded ramps through a reversal of the turn instead of stepping (fig6: the pedal from
    # one travel limit to the other within 0.15 s as the path's side was chosen again at
    # 7 m/s). 0 (the default) = no limit. Measured (docs/autopilot.md, "Stick flips"): 60, 90
    # and 150 deg/s^2 all take the built-ins' pedal flips to 0; at 60 and 90 the heading lags
    # the track in turns and the U dead end (tests/test_closed_loop.py) gains a hover-turn and
    # a contour climb, at 150 (70 % of the yaw authority, about 3.7 rad/s^2 per unit pedal)
    # it does not. Off until flown over the whole battery.
    yaw_accel_max_deg_s2: float = 0.0
    # Lag compensation of the fast loop (fast_loop.py, step 4): the measured actuator (0.05 s)
    # and flapping (0.09 s) lags are driven n times faster by backstepping through them;
    # 1 = uncompensated. 3 (chosen, measured on attitude steps and the Sec. IV flights): the
    # remaining 0.047 s of lag costs ~10 deg of phase at omega_f; the stick's high-frequency
    # gain grows as n^2 = 9, so larger n saturates the cyclic on the slow loop's command steps.
    # The discrete chain (stick held 0.01 s against tau_act / n) is stable for n < 11.
    lag_speedup: float = 3.0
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
    # The reference heading of the force inverse (track in forward flight) turns at most at
    # this rate. A 30 deg bank at 15 kt turns at g tan(30) / 7.7 m/s = 42 deg/s; 45 deg/s
    # binds only below that speed, where a reversal swings the velocity round.
    max_heading_rate_deg_s: float = 45.0
