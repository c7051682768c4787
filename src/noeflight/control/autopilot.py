"""The autopilot (Sec. II.B, Fig. 2): slow loop -> force inverse -> fast loop -> stick.

A two-time-scale controller: at ``slow_rate_hz`` the slow-time-scale controller (Eqs. 1-4)
and the envelope (Eqs. 6-16) give the commanded acceleration ``a_c``, and the aerodynamic
force inverse turns it into the attitude command and the collective; at ``fast_rate_hz`` the
fast-time-scale controller and kinematic inverse turn the attitude command into cyclic and
pedal. Both rates must divide the base rate of the closed loop (``noeflight.rates``).

Bank and pitch within phi_max (design choices, see ``slow_update`` and ``fast_loop.py``):
the force inverse's roll and pitch commands are clipped to +-phi_max (the envelope's angle,
Eqs. 7-8), pass a critically damped attitude reference (which cannot overshoot them) and
are tracked with rate and acceleration feed-forward, the actuator and flapping lags
compensated. Measured max |bank| (Sec. IV fig6): 39.0 deg before, 30.2 deg after.

Heading: in forward flight the force inverse's wind frame points the nose along the air
velocity (zero sideslip); in hover it is commanded directly. ``PathCommand.heading_rad``
(a hover-turn) moves the commanded hover heading towards it at ``hover_turn_rate_deg_s``;
without it the hover heading is held where the wind frame last left it.

Usage (the closed loop)::

    ap = Autopilot(AutopilotParams(), vehicle_params, base_rate_hz=100.0)
    ap.reset(x0)
    for k in range(n):
        stick = ap.update(k, plant.x, path_command)
        plant.step(stick)

Everything a log needs is an attribute after each update: ``a_c_W``, ``a_d_W``, ``k``,
``envelope_case``, ``v_Hd_W``, ``attitude_cmd_rad`` (the clipped force-inverse command),
``attitude_ref`` and ``fast_att_cmd_rad`` (the reference the fast loop tracked),
``collective_cmd``, ``stick``, ...
"""

from __future__ import annotations

import math

import numpy as np

from noeflight.control.command import PathCommand
from noeflight.control.envelope import EnvelopeCase
from noeflight.control.fast_loop import (
    attitude_reference_step,
    euler_of_state,
    fast_loop_core,
    reference_transition,
)
from noeflight.control.force_inverse import FORCE_INVERSE_PASSES, ForceInverse, force_inverse_core
from noeflight.control.params import AutopilotParams
from noeflight.control.slow_loop import slow_loop_core
from noeflight.rates import RateSchedule
from noeflight.vehicle.model import scas_compiled
from noeflight.vehicle.params import HelicopterParams
from noeflight.vehicle.state import COLL, I_ACT_COLL, LAT, LONG, PED, SL_ACT, SL_P, SL_V

TWO_PI = 2.0 * math.pi


def _wrap(a: float) -> float:
    return (a + math.pi) % TWO_PI - math.pi


class Autopilot:
    """The autopilot with memory (hover heading, attitude command, held stick)."""

    def __init__(
        self,
        params: AutopilotParams,
        vehicle: HelicopterParams,
        base_rate_hz: float,
    ) -> None:
        self.params = params  # checked by the scenario's schema ([autopilot], the one place)
        self.vehicle = vehicle
        p = self.params
        sched = RateSchedule.build(
            base_rate_hz,
            {"autopilot.slow_rate_hz": p.slow_rate_hz, "autopilot.fast_rate_hz": p.fast_rate_hz},
        )
        self._slow_period = sched.periods["autopilot.slow_rate_hz"]
        self._fast_period = sched.periods["autopilot.fast_rate_hz"]
        self.dt_slow_s = 1.0 / p.slow_rate_hz
        self.inverse = ForceInverse(self.vehicle, p.blend_lo_mps, p.blend_hi_mps)
        self._P = self.inverse.P
        self._Minv = self.inverse.Minv
        self._phi_max = math.radians(p.phi_max_deg)
        self._turn_step = math.radians(p.hover_turn_rate_deg_s) * self.dt_slow_s
        self._max_heading_rate = math.radians(p.max_heading_rate_deg_s)
        self._heading_step = self._max_heading_rate * self.dt_slow_s
        self._g = self.vehicle.g_mps2
        self._ref_F = reference_transition(p.attitude_ref_omega_rad_s, 1.0 / p.fast_rate_hz)
        self._dt_fast_s = 1.0 / p.fast_rate_hz
        tau_pre = p.attitude_prefilter_tau_s
        self._pre_alpha = 1.0 if tau_pre <= 0.0 else -math.expm1(-self._dt_fast_s / tau_pre)
        self._yaw_acc_max = math.radians(p.yaw_accel_max_deg_s2)
        self.reset(None)

    # ------------------------------------------------------------------ memory
    def reset(self, x0: np.ndarray | None, heading_rad: float | None = None) -> None:
        """Start from state x0 (or blank): attitude command = the current attitude,
        collective = its actuator, hover heading = ``heading_rad`` or the current heading."""
        self.a_c_W = np.array([0.0, 0.0, -self._g])
        self.a_d_W = self.a_c_W.copy()
        self.v_Hd_W = np.zeros(2)
        self.v_zd_mps = 0.0
        self.k = 1.0
        self.envelope_case = EnvelopeCase.INSIDE
        self.v_H_max_mps = 0.0
        self.alpha_rad = 0.0
        self.phi_W_rad = 0.0
        self.wind_weight = 0.0
        self.a_T_cmd_mps2 = self._g
        self.attitude_cmd_rad = np.zeros(3)
        self.attitude_rate_ff_rad_s = np.zeros(3)
        # The fast loop's attitude reference (rows roll, pitch; columns angle, rate) and the
        # command it hands the fast loop (angle, rate, acceleration), fast_loop.py step 0.
        self.attitude_ref = np.zeros((2, 2))
        # its command prefilter (step 0a): roll, pitch, heading, heading rate
        self.attitude_pre = np.zeros(4)
        self.fast_att_cmd_rad = np.zeros(3)
        self.fast_rate_cmd_rad_s = np.zeros(3)
        self.fast_acc_cmd_rad_s2 = np.zeros(3)
        self.collective_cmd = 0.5
        self.stick = np.array([0.0, 0.0, 0.5, 0.0])
        self.omega_dot_des_B = np.zeros(3)
        self._has_cmd = False
        # the heading command's acceleration limit (_heading_limited): heading, rate, target
        self._psi_lim, self._r_lim, self._psi_target = 0.0, 0.0, 0.0
        if x0 is None:
            self.hover_heading_rad = 0.0 if heading_rad is None else float(heading_rad)
            return
        x0 = np.ascontiguousarray(x0, dtype=np.float64)
        att = euler_of_state(x0)
        self.hover_heading_rad = att.psi if heading_rad is None else float(heading_rad)
        self.attitude_cmd_rad = np.array([att.phi, att.theta, att.psi])
        # the reference starts at rest on the current attitude, inside +-phi_max
        self.attitude_ref[0, 0] = min(max(att.phi, -self._phi_max), self._phi_max)
        self.attitude_ref[1, 0] = min(max(att.theta, -self._phi_max), self._phi_max)
        self.attitude_pre[:3] = (self.attitude_ref[0, 0], self.attitude_ref[1, 0], att.psi)
        self.collective_cmd = float(x0[I_ACT_COLL])
        scas = scas_compiled(self._P, x0)
        act = x0[SL_ACT]
        self.stick = np.array(
            [act[LONG] - scas.d_long, act[LAT] - scas.d_lat, act[COLL], act[PED] - scas.d_ped]
        )

    # ------------------------------------------------------------------ loops
    def slow_update(self, x: np.ndarray, cmd: PathCommand) -> None:
        """Slow loop (Eqs. 1-4, envelope) and force inverse: a_c, attitude, collective."""
        p = self.params
        gamma = cmd.gamma_rad
        if not (-0.5 * math.pi < gamma < 0.5 * math.pi):
            raise ValueError("gamma_d must be in (-90 deg, 90 deg) (Eq. 2)")
        p_W = x[SL_P]
        v_W = x[SL_V]
        # phi_max of Eqs. (7)-(8), tightened by the command's NOE attitude limit near the
        # ground (PathCommand.tilt_max_rad, the safety layer's): the envelope then asks only
        # for what the limited attitude can produce.
        phi_max = self._phi_max
        if cmd.tilt_max_rad is not None and cmd.tilt_max_rad < phi_max:
            phi_max = float(cmd.tilt_max_rad)
        o = slow_loop_core(
            float(cmd.end_ne[0]),
            float(cmd.end_ne[1]),
            float(cmd.speed_mps),
            float(gamma),
            float(cmd.r_zd_m),
            p_W[0],
            p_W[1],
            p_W[2],
            v_W[0],
            v_W[1],
            v_W[2],
            p.tau_v_s,
            p.k_r,
            p.k_v,
            self._g,
            p.a_min_mps2,
            p.a_max_mps2,
            phi_max,
            p.descent_rate_max_mps,
            p.descent_stop_fraction,
            p.brake_reserve_mps2,
        )
        self.v_Hd_W = np.array([o.v_Hd_n, o.v_Hd_e])
        self.v_zd_mps = o.v_zd
        self.a_d_W = np.array([o.a_Hd_n, o.a_Hd_e, o.a_zd])
        self.a_c_W = np.array([o.a_Hc_n, o.a_Hc_e, o.a_zc])
        self.k = o.k
        self.envelope_case = EnvelopeCase(o.case)
        self.v_H_max_mps = o.v_H_max
        # Hover heading: towards a commanded heading at the hover-turn rate
        if cmd.heading_rad is not None:
            err = _wrap(float(cmd.heading_rad) - self.hover_heading_rad)
            step = min(max(err, -self._turn_step), self._turn_step)
            self.hover_heading_rad = _wrap(self.hover_heading_rad + step)
        fi = force_inverse_core(
            self._P,
            self._Minv,
            self.a_c_W,
            np.ascontiguousarray(v_W),
            self.hover_heading_rad,
            p.blend_lo_mps,
            p.blend_hi_mps,
            self._heading_step,
            self.alpha_rad,
            self.phi_W_rad,
            FORCE_INVERSE_PASSES,
        )
        if cmd.heading_rad is None:
            # hold the heading where the (blended) wind frame left it
            self.hover_heading_rad = float(fi.chi_ref)
        # The attitude command kept inside the envelope's angle (design choice): Eqs. (7)-(8)
        # bound the angle of a_c from the vertical by phi_max "with the notion that most of
        # a_c is generated by the main-rotor thrust"; the rest (tail-rotor side force, drag,
        # the pitch that a turn at the tilt limit adds to the Euler bank) can put the force
        # inverse's bank or pitch a few degrees beyond it (fig6: bank 32-33 deg at a 30 deg
        # tilt). Clipped, the flown specific force falls short of a_c by those few percent
        # of the horizontal force; the attitude stays within phi_max.
        phi_c = min(max(fi.phi, -phi_max), phi_max)
        theta_c = min(max(fi.theta, -phi_max), phi_max)
        psi_c = float(fi.psi)
        if self._yaw_acc_max > 0.0:
            psi_c = self._heading_limited(psi_c)
        att = np.array([phi_c, theta_c, psi_c])
        if self._has_cmd:
            # Feed-forward of the heading rate only (the steady turn rate, which the fast
            # loop would otherwise lag by 2 zeta / omega_f); roll and pitch commands are
            # steady in a steady turn. Bounded by the heading rate limit.
            r = _wrap(att[2] - self.attitude_cmd_rad[2]) / self.dt_slow_s
            r = min(max(r, -self._max_heading_rate), self._max_heading_rate)
            self.attitude_rate_ff_rad_s = np.array([0.0, 0.0, r])
        self._has_cmd = True
        self.attitude_cmd_rad = att
        self.a_T_cmd_mps2 = float(fi.a_T)
        self.alpha_rad = float(fi.alpha)
        self.phi_W_rad = float(fi.phi_W)
        self.wind_weight = float(fi.s)
        coll = self.inverse.collective_stick(float(fi.coll_pitch))
        self.collective_cmd = min(max(coll, 0.0), 1.0)

    def _heading_limited(self, target: float) -> float:
        """The heading command with its acceleration limited (``yaw_accel_max_deg_s2``, design
        choice): it follows the force inverse's heading ``target`` at the target's own rate plus
        a correction of the last command's error over two slow periods (so a steady turn is
        followed with no lag), or the rate that would just stop on it at the limit
        (``sqrt(2 a |e|)``, the time-optimal approach), whichever is less; the rate changes by
        at most ``a dt`` a slow period and stays within the heading rate limit. A reversal of
        the wind frame's turn (the path's side chosen again) then ramps the yaw rate instead of
        stepping it, which slammed the pedal from one travel limit to the other within 0.15 s
        (fig6 at 7 m/s). Roll and pitch stay the force inverse's, for
        its heading: in the few tenths of a second the limit binds the flown heading lags it
        by a few degrees (the specific force turned by as much)."""
        dt = self.dt_slow_s
        a = self._yaw_acc_max
        if not self._has_cmd:
            self._psi_lim, self._r_lim, self._psi_target = target, 0.0, target
            return target
        r_t = _wrap(target - self._psi_target) / dt
        r_t = min(max(r_t, -self._max_heading_rate), self._max_heading_rate)
        e = _wrap(self._psi_target - self._psi_lim)  # the last command's error
        self._psi_target = target
        close = min(abs(e) / (2.0 * dt), math.sqrt(2.0 * a * abs(e)))
        want = r_t + math.copysign(close, e)
        r = self._r_lim + min(max(want - self._r_lim, -a * dt), a * dt)
        self._r_lim = min(max(r, -self._max_heading_rate), self._max_heading_rate)
        self._psi_lim = _wrap(self._psi_lim + self._r_lim * dt)
        return self._psi_lim

    def fast_update(self, x: np.ndarray) -> np.ndarray:
        """Fast loop and kinematic inverse: the stick for the current attitude command."""
        p = self.params
        attitude_reference_step(
            self.attitude_ref,
            self.attitude_pre,
            self.attitude_cmd_rad,
            self.attitude_rate_ff_rad_s[2],
            p.attitude_ref_omega_rad_s,
            self._ref_F,
            self._pre_alpha,
            self._dt_fast_s,
            self.fast_att_cmd_rad,
            self.fast_rate_cmd_rad_s,
            self.fast_acc_cmd_rad_s2,
        )
        self.stick = fast_loop_core(
            self._P,
            self._Minv,
            x,
            self.fast_att_cmd_rad,
            self.fast_rate_cmd_rad_s,
            self.fast_acc_cmd_rad_s2,
            self.collective_cmd,
            p.fast_omega_rad_s,
            p.fast_zeta,
            p.lag_speedup,
            self.omega_dot_des_B,
        )
        return self.stick

    def update(self, tick: int, x: np.ndarray, cmd: PathCommand) -> np.ndarray:
        """Run whichever loops are due at base tick ``tick``; returns the stick to hold."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        if tick % self._slow_period == 0:
            self.slow_update(x, cmd)
        if tick % self._fast_period == 0:
            self.fast_update(x)
        return self.stick
