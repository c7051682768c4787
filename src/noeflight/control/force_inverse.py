"""Aerodynamic force inverse model (Sec. II.B): commanded acceleration -> collective + attitude.

The paper (after its Ref. 4) writes the force equations in the *wind frame* so that the
sideslip can be set to zero, and solves two of the three component equations for all the
solutions of the angle of attack ``alpha`` and the wind-axis roll ``phi_W`` in closed form,
then keeps the one that the third component equation confirms.

Frames and equations (all in this module's code):

- velocity frame V: ``R_WV = Rz(chi) Ry(gamma)``, x along the air velocity (track angle chi,
  flight-path angle gamma, positive up);
- wind frame: V rolled by ``phi_W`` about its x axis; body: the wind frame pitched by
  ``alpha`` about its y axis, so ``R_WB = R_WV Rx(phi_W) Ry(alpha)``: the air velocity in B is
  ``V (cos alpha, 0, sin alpha)``, zero sideslip;
- the steady force balance of the helicopter model (``noeflight.vehicle.model``): with zero
  body rates, the non-gravitational specific force in B is
  ``w = a_T n(a1, b1) + f(v_B)``: main-rotor thrust per mass ``a_T`` along the disc normal
  ``n`` (disc tilted by the flapping ``a1, b1``), plus the tail-rotor side force and the
  stability-derivative aerodynamics and fuselage drag ``f``. It must equal ``R_WB^T a_c``;
  in the velocity frame ``Rx(phi_W) Ry(alpha) w = c := R_WV^T a_c``.

Solution (closed form for alpha and phi_W, a few fixed-point passes for the small terms):

1. The disc tilt and the tail-rotor pitch that hold the moments at zero (steady flight)
   come from the model's linear control moments, a 3x3 solve, given the current guess of
   the air velocity in B and of the collective; ``f`` from the model at that guess.
2. ``a_T`` from the norm: ``|a_T n + f| = |c|`` (rotations keep lengths), the positive root.
3. The y and z component equations: ``(c_y, c_z) = Rot(phi_W) (w_y, zeta)`` with
   ``zeta(alpha) = -w_x sin alpha + w_z cos alpha``. Their norm gives
   ``zeta = +- sqrt(c_y^2 + c_z^2 - w_y^2)``, each with its ``phi_W``, and each ``zeta`` gives
   two ``alpha``: four candidate pairs (for a plain thrust vector these are ``phi_W`` and
   ``phi_W + pi``, each with ``alpha`` and ``-alpha``).
4. The third (x) component equation ``w_x cos alpha + w_z sin alpha = c_x`` and the
   physical requirement ``|alpha| < 90 deg`` (the rotor does not fly upside down, T > 0
   is built into step 2) identify the one correct pair.
5. Repeat 1-4 with the new attitude (``FORCE_INVERSE_PASSES``): ``f`` and the tilt depend
   weakly on the attitude through ``v_B``.

Low airspeed: wind axes are undefined as the airspeed goes to 0. The velocity frame is
then replaced by a *heading frame* ``Rz(psi_h)`` (level, along the commanded heading):
the same equations give the attitude with the nose on ``psi_h``. Between
``blend_lo_mps`` and ``blend_hi_mps`` of horizontal speed the frame is blended
continuously: ``chi_ref = psi_h + s wrap(chi - psi_h)``, ``gamma_ref = s gamma`` with the
smoothstep weight ``s`` (0 below, 1 above). So the heading follows the ground track in
forward flight and is commanded directly in hover. The autopilot passes the previous
reference heading as ``psi_h`` and limits the change of ``chi_ref`` per step (a rate limit):
when the velocity swings round at low speed (a reversal passes through the blend band)
the track turns faster than the yaw axis can follow, and the frame is then held behind it
(with some sideslip) rather than whipped round.

Named simplifications:
- Still air (as the plant): the air velocity is the inertial velocity.
- The wind frame is built on the *current* air velocity, not on Ref. 4's commanded
  velocity: zero sideslip is a property of the airflow the helicopter actually meets.
- The steady disc tilt of step 1 is computed at zero body rates (steady straight flight);
  in turns the rate-damping moments it leaves out are the fast loop's business, and they
  change the thrust direction by a fraction of a degree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from noeflight._jit import njit
from noeflight.control.fast_loop import EulerAngles
from noeflight.vehicle import params as hp
from noeflight.vehicle.model import aero_accelerations
from noeflight.vehicle.params import HelicopterParams

# Fixed-point passes of step 5: the aerodynamic force is a few percent of the thrust, so
# each pass shrinks the error by about that factor; 4 passes leave < 1e-6 m/s^2 (measured in
# tests/test_force_inverse.py).
FORCE_INVERSE_PASSES = 4
TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _wrap(a):
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True)
def _smoothstep(x):
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True)
def _rot_zyx_xy(chi, gam, phi_w, alpha):
    """R = Rz(chi) Ry(gam) Rx(phi_w) Ry(alpha) (active rotations, B -> W)."""
    cz, sz = math.cos(chi), math.sin(chi)
    cy, sy = math.cos(gam), math.sin(gam)
    cx, sx = math.cos(phi_w), math.sin(phi_w)
    ca, sa = math.cos(alpha), math.sin(alpha)
    Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    Ra = np.array([[ca, 0.0, sa], [0.0, 1.0, 0.0], [-sa, 0.0, ca]])
    return Rz @ Ry @ Rx @ Ra


@njit(cache=True)
def _dcm_to_euler(R):
    """3-2-1 Euler angles (phi, theta, psi) of R_WB."""
    s = -R[2, 0]
    s = min(1.0, max(-1.0, s))
    theta = math.asin(s)
    phi = math.atan2(R[2, 1], R[2, 2])
    psi = math.atan2(R[1, 0], R[0, 0])
    return EulerAngles(phi, theta, psi)


@njit(cache=True)
def alpha_phiw_candidates(w, c):
    """Step 3: the four (alpha, phi_W) pairs that solve the y and z component equations of
    ``Rx(phi_W) Ry(alpha) w = c``, with the third (x) equation's residual of each.

    Returns an array (4, 3): rows [alpha, phi_W, residual_x].
    """
    out = np.empty((4, 3))
    s2 = c[1] * c[1] + c[2] * c[2] - w[1] * w[1]
    s = math.sqrt(max(s2, 0.0))
    r = math.hypot(w[0], w[2])
    delta = math.atan2(w[0], w[2])  # zeta(alpha) = r cos(alpha + delta)
    ang_c = math.atan2(c[2], c[1])
    i = 0
    for zeta in (s, -s):
        phi_w = _wrap(ang_c - math.atan2(zeta, w[1]))
        ratio = min(1.0, max(-1.0, zeta / r)) if r > 0.0 else 0.0
        ac = math.acos(ratio)
        for sign in (1.0, -1.0):
            alpha = _wrap(-delta + sign * ac)
            resid = w[0] * math.cos(alpha) + w[2] * math.sin(alpha) - c[0]
            out[i, 0] = alpha
            out[i, 1] = phi_w
            out[i, 2] = resid
            i += 1
    return out


@njit(cache=True)
def select_candidate(cands):
    """Step 4: the pair with |alpha| < 90 deg that satisfies the third equation best."""
    best = -1
    best_r = math.inf
    for i in range(4):
        if abs(cands[i, 0]) < 0.5 * math.pi and abs(cands[i, 2]) < best_r:
            best_r = abs(cands[i, 2])
            best = i
    if best < 0:  # no pair with |alpha| < 90 deg: not reachable for T > 0; least residual
        for i in range(4):
            if abs(cands[i, 2]) < best_r:
                best_r = abs(cands[i, 2])
                best = i
    return best


class SteadyTilt(NamedTuple):
    """Step 1's steady rotor and tail-rotor settings and the aerodynamic force they go with."""

    a1: float  # longitudinal disc tilt, rad
    b1: float  # lateral disc tilt, rad
    theta_tr: float  # tail-rotor pitch, rad
    fx: float  # aerodynamic specific force in B at that air velocity, m/s^2
    fy: float
    fz: float


@njit(cache=True)
def _steady_tilt(P, Minv, u, v, w, coll_pitch):
    """Step 1: (a1, b1, theta_tr) with zero steady moments at air velocity (u, v, w) in B
    and collective pitch ``coll_pitch`` (rad), from the model's linear control moments:
    L = L_lat b1 + L_tr dtr + L_coll dth0, M = M_long a1 + M_coll dth0 + M_tr dtr,
    N = N_coll dth0 + N_tr dtr + N_lat b1 (dtr, dth0 about the hover rigging)."""
    aero = aero_accelerations(P, u, v, w, 0.0, 0.0, 0.0)
    dth0 = coll_pitch - P[hp.P_TH0_REF]
    rl = -aero.L - P[hp.P_L_COLL] * dth0
    rm = -aero.M - P[hp.P_M_COLL] * dth0
    rn = -aero.N - P[hp.P_N_COLL] * dth0
    a1 = Minv[0, 0] * rl + Minv[0, 1] * rm + Minv[0, 2] * rn
    b1 = Minv[1, 0] * rl + Minv[1, 1] * rm + Minv[1, 2] * rn
    dtr = Minv[2, 0] * rl + Minv[2, 1] * rm + Minv[2, 2] * rn
    return SteadyTilt(a1, b1, P[hp.P_THTR_REF] + dtr, aero.fx, aero.fy, aero.fz)


def tilt_moment_matrix(params: HelicopterParams) -> np.ndarray:
    """The inverse of the control-moment matrix on (a1, b1, dtr) [rows L, M, N]."""
    M = np.array(
        [
            [0.0, params.L_lat, params.L_tr],
            [params.M_long, 0.0, params.M_tr],
            [0.0, params.N_lat, params.N_tr],
        ]
    )
    return np.linalg.inv(M)


class ForceInverseCore(NamedTuple):
    """What ``force_inverse_core`` returns (floats; numba builds it by field)."""

    phi: float  # commanded attitude, 3-2-1 Euler angles, rad
    theta: float
    psi: float
    a_T: float  # main-rotor thrust per mass, m/s^2
    coll_pitch: float  # collective blade pitch for a_T (steady thrust), rad
    alpha: float  # angle of attack against the reference frame (zero sideslip), rad
    phi_W: float  # wind-axis roll, rad
    chi_ref: float  # heading of the reference frame, rad
    gamma_ref: float
    s: float  # the wind frame's weight: 0 heading frame (hover), 1 wind frame
    a1: float  # the steady disc tilts assumed, rad
    b1: float


@njit(cache=True)
def force_inverse_core(
    P, Minv, a_c, v_W, psi_h, blend_lo, blend_hi, max_turn, alpha0, phiw0, passes
):
    """Steps 1-5; the reference heading moves from psi_h by at most max_turn (rad)."""
    vh = math.hypot(v_W[0], v_W[1])
    chi = math.atan2(v_W[1], v_W[0])
    gam = math.atan2(-v_W[2], vh)
    s = _smoothstep((vh - blend_lo) / (blend_hi - blend_lo))
    turn = s * _wrap(chi - psi_h)
    turn = min(max(turn, -max_turn), max_turn)
    chi_ref = _wrap(psi_h + turn)
    gam_ref = s * gam
    # c = R_WV^T a_c, R_WV = Rz(chi_ref) Ry(gam_ref)
    cz, sz = math.cos(chi_ref), math.sin(chi_ref)
    cy, sy = math.cos(gam_ref), math.sin(gam_ref)
    t0 = cz * a_c[0] + sz * a_c[1]
    t1 = -sz * a_c[0] + cz * a_c[1]
    c = np.empty(3)
    c[0] = cy * t0 - sy * a_c[2]
    c[1] = t1
    c[2] = sy * t0 + cy * a_c[2]
    c_norm = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
    alpha = alpha0
    phi_w = phiw0
    a_T = c_norm
    a1 = 0.0
    b1 = 0.0
    th0_zero = P[hp.P_TH0_ZERO]
    zc = -P[hp.P_Z_COLL]
    w = np.empty(3)
    for _ in range(passes):
        R = _rot_zyx_xy(chi_ref, gam_ref, phi_w, alpha)
        u = R[0, 0] * v_W[0] + R[1, 0] * v_W[1] + R[2, 0] * v_W[2]
        v = R[0, 1] * v_W[0] + R[1, 1] * v_W[1] + R[2, 1] * v_W[2]
        ww = R[0, 2] * v_W[0] + R[1, 2] * v_W[1] + R[2, 2] * v_W[2]
        coll_pitch = th0_zero + a_T / zc  # thrust_steady inverted
        tilt = _steady_tilt(P, Minv, u, v, ww, coll_pitch)
        a1 = tilt.a1
        b1 = tilt.b1
        fx = tilt.fx
        fy = tilt.fy + P[hp.P_Y_TR] * tilt.theta_tr
        fz = tilt.fz
        nx = math.sin(a1) * math.cos(b1)
        ny = math.sin(b1)
        nz = -math.cos(a1) * math.cos(b1)
        # Step 2: |a_T n + f| = |c|
        df = nx * fx + ny * fy + nz * fz
        ff = fx * fx + fy * fy + fz * fz
        a_T = -df + math.sqrt(max(df * df - ff + c_norm * c_norm, 0.0))
        w[0] = a_T * nx + fx
        w[1] = a_T * ny + fy
        w[2] = a_T * nz + fz
        cands = alpha_phiw_candidates(w, c)
        i = select_candidate(cands)
        alpha = cands[i, 0]
        phi_w = cands[i, 1]
    R = _rot_zyx_xy(chi_ref, gam_ref, phi_w, alpha)
    att = _dcm_to_euler(R)
    return ForceInverseCore(
        phi=att.phi,
        theta=att.theta,
        psi=att.psi,
        a_T=a_T,
        coll_pitch=th0_zero + a_T / zc,
        alpha=alpha,
        phi_W=phi_w,
        chi_ref=chi_ref,
        gamma_ref=gam_ref,
        s=s,
        a1=a1,
        b1=b1,
    )


@dataclass(frozen=True)
class ForceInverseResult:
    phi_rad: float  # commanded attitude, 3-2-1 Euler angles
    theta_rad: float
    psi_rad: float
    a_T_mps2: float  # main-rotor thrust per mass
    collective: float  # collective stick (not clipped) for a_T, steady thrust
    alpha_rad: float  # angle of attack against the reference frame (zero sideslip)
    phi_W_rad: float  # wind-axis roll
    chi_ref_rad: float  # heading of the reference frame (track in forward flight)
    gamma_ref_rad: float
    wind_weight: float  # 0: heading frame (hover), 1: wind frame
    a1_rad: float  # steady disc tilts assumed
    b1_rad: float


class ForceInverse:
    """The force inverse for one helicopter model (pure: no memory besides the model)."""

    def __init__(self, vehicle: HelicopterParams, blend_lo_mps: float, blend_hi_mps: float):
        if not 0.0 <= blend_lo_mps < blend_hi_mps:
            raise ValueError("need 0 <= blend_lo_mps < blend_hi_mps")
        self.vehicle = vehicle
        self.P = hp.pack(vehicle)
        self.Minv = tilt_moment_matrix(vehicle)
        self.blend_lo_mps = float(blend_lo_mps)
        self.blend_hi_mps = float(blend_hi_mps)

    def collective_stick(self, coll_pitch_rad: float) -> float:
        v = self.vehicle
        return (coll_pitch_rad - v.coll_bias_rad) / v.coll_gain_rad

    def solve_raw(
        self,
        a_c_W: np.ndarray,
        v_W: np.ndarray,
        psi_h: float,
        alpha0=0.0,
        phiw0=0.0,
        max_turn_rad: float = math.pi,
    ) -> ForceInverseCore:
        return force_inverse_core(
            self.P,
            self.Minv,
            np.ascontiguousarray(a_c_W, dtype=np.float64),
            np.ascontiguousarray(v_W, dtype=np.float64),
            float(psi_h),
            self.blend_lo_mps,
            self.blend_hi_mps,
            float(max_turn_rad),
            float(alpha0),
            float(phiw0),
            FORCE_INVERSE_PASSES,
        )

    def solve(self, a_c_W, v_W, psi_h: float, alpha0=0.0, phiw0=0.0) -> ForceInverseResult:
        """Attitude and collective for the commanded specific force ``a_c_W`` (W, gravity
        removed) at velocity ``v_W``; ``psi_h`` is the heading used at low speed."""
        o = self.solve_raw(a_c_W, v_W, psi_h, alpha0, phiw0)
        return ForceInverseResult(
            phi_rad=float(o.phi),
            theta_rad=float(o.theta),
            psi_rad=float(o.psi),
            a_T_mps2=float(o.a_T),
            collective=self.collective_stick(float(o.coll_pitch)),
            alpha_rad=float(o.alpha),
            phi_W_rad=float(o.phi_W),
            chi_ref_rad=float(o.chi_ref),
            gamma_ref_rad=float(o.gamma_ref),
            wind_weight=float(o.s),
            a1_rad=float(o.a1),
            b1_rad=float(o.b1),
        )
