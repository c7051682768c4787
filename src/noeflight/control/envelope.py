"""The maneuverability envelope of the slow-time-scale controller: Eqs. (6)-(16), Steps 1-4.

The commanded acceleration ``a_c = [a_Hc, a_zc]`` (Eq. 5, W frame, z down, gravity already
taken out, so hover is ``a_zc = -g``) must satisfy

- Eq. (6): ``A_min <= ||a_c|| <= A_max``, imposed through Eqs. (10)-(11) on ``a_zc`` alone;
- Eq. (7)-(8): the angle of ``a_c`` from the vertical, ``phi_c = atan(||a_Hc|| / -a_zc)``,
  at most ``phi_max``.

The vertical component has priority (close to the ground it must never be traded away); the
horizontal one is brought inside by scaling the desired horizontal velocity by ``k >= 0``
(Eq. 9), which trades time along the path for 3D tracking, as the paper argues. The choice
of ``k`` follows Cases 1 and 2 of the paper, drawn in Fig. 5 a-g.

Named addition, the braking reserve (``AutopilotParams.brake_reserve_mps2``; 0 = the paper's
Step 1 exactly): when Eq. (3) asks to slow down (the part of ``a_Hd`` against the velocity,
``a_brk``), Eq. (11)'s bound on the vertical becomes ``sqrt(A_max^2 - min(a_brk, reserve)^2)``
instead of ``A_max``. Without it a climb demand that saturates A_max leaves Eq. (12) no
horizontal acceleration at all (``a_H_lim = 0``, k = 0) and the helicopter cannot brake:
climbing a hillside steeper than it can follow, or climbing out of a gap in a wood at
30 kt, it kept its speed towards what it had to stop short of. Braking lowers the climb the
terrain ahead asks for, so the reserve serves the vertical too; Eq. (6) still holds.

Degenerate input, ``||v_Hd|| = 0`` (hover, or the end of the path reached): Eq. (9) does
not depend on ``k`` at all, ``a_Hc = -v_H / tau_v``. When that violates Eq. (12) the
procedure does what Case 1 part 1 does (``k = 0``, then the hard limit of Step 4); we
report ``k = 0`` and ``EnvelopeCase.HOVER``.

The core is a numba function of floats returning a ``NamedTuple`` (``EnvelopeCore``; called
from the compiled slow loop); the ``limit_acceleration`` wrapper returns a named result with
vectors for everyone else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from noeflight._jit import njit

# Below this ||v_Hd|| (m/s) the desired horizontal velocity is treated as zero: Eqs. (15)-(16)
# divide by ||v_Hd||^2, and 1e-9 m/s is far below any speed the guidance commands.
V_HD_ZERO_MPS = 1e-9


class EnvelopeCase(IntEnum):
    """Which branch of the procedure produced ``a_c`` (Fig. 5 letters)."""

    INSIDE = 0  # Step 2 stop: the desired acceleration is inside, k = 1 (Fig. 5g)
    CASE1_PART1 = 1  # v_Hd.v_H < 0, ||v_H|| > V_Hmax: k = 0, then Step 4 limit (Fig. 5a)
    CASE1_PART2 = 2  # v_Hd.v_H < 0, ||v_H|| <= V_Hmax: k = k_1 (Fig. 5b)
    CASE2_PART1 = 3  # v_Hd.v_H >= 0, Delta^2 < 0: k = projection, then Step 4 (Fig. 5c)
    CASE2_PART2_K1 = 4  # v_Hd.v_H >= 0, k_1 < 1: k = k_1 (Fig. 5d, e)
    CASE2_PART2_K2 = 5  # v_Hd.v_H >= 0, k_2 > 1: k = k_2 (Fig. 5f)
    HOVER = 6  # ||v_Hd|| = 0 and outside: k = 0, then Step 4 limit (see module doc)


@dataclass(frozen=True)
class EnvelopeResult:
    a_c_W: np.ndarray  # commanded acceleration [a_Hc_n, a_Hc_e, a_zc], m/s^2 (Eq. 5)
    k: float  # the speed scale of Eq. (9); 1 when untouched
    case: EnvelopeCase
    v_H_max_mps: float  # V_H,max of Eq. (13)


class EnvelopeCore(NamedTuple):
    """What ``envelope_core`` returns (floats; numba builds and reads it by field)."""

    a_Hc_n: float  # commanded horizontal acceleration, north (Eq. 9 after Step 4), m/s^2
    a_Hc_e: float
    a_zc: float  # commanded vertical acceleration, down (Eqs. 10-11), m/s^2
    k: float  # the speed scale of Eq. (9)
    case: int  # an EnvelopeCase value
    v_H_max: float  # V_H,max of Eq. (13), m/s


@njit(cache=True)
def envelope_core(
    a_zd: float,
    v_Hd_n: float,
    v_Hd_e: float,
    v_H_n: float,
    v_H_e: float,
    tau_v: float,
    a_min: float,
    a_max: float,
    phi_max: float,
    brake_reserve: float = 0.0,
) -> EnvelopeCore:
    """Steps 1-4 on floats. ``brake_reserve``: the braking reserve (module doc; 0 = the
    paper's Step 1 exactly)."""
    # Step 1: a_Hc := a_Hd = (v_Hd - v_H) / tau_v (Eq. 3); a_zc := a_zd (Eq. 4) clipped to
    # A_min <= -a_zc <= A_max, i.e. Eqs. (10) and (11).
    a_Hd_n = (v_Hd_n - v_H_n) / tau_v
    a_Hd_e = (v_Hd_e - v_H_e) / tau_v
    a_z_max = a_max
    if brake_reserve > 0.0:
        # Braking reserve (named addition, module doc): the part of a_Hd that opposes the
        # velocity, up to brake_reserve, is kept out of the vertical's share of A_max.
        v_h = math.hypot(v_H_n, v_H_e)
        if v_h > 0.0:
            a_brk = -(a_Hd_n * v_H_n + a_Hd_e * v_H_e) / v_h
            a_res = min(max(a_brk, 0.0), brake_reserve)
            if a_res > 0.0:
                a_z_max = max(math.sqrt(max(a_max * a_max - a_res * a_res, 0.0)), a_min)
    a_zc = -min(max(-a_zd, a_min), a_z_max)
    # Eq. (12): the largest horizontal magnitude allowed with this a_zc (-a_zc >= A_min >= 0;
    # max(0, .) guards the square root against rounding when -a_zc = A_max).
    a_H_lim = min(math.sqrt(max(a_max * a_max - a_zc * a_zc, 0.0)), -a_zc * math.tan(phi_max))
    v_H_max = tau_v * a_H_lim  # Eq. (13)
    # Step 2: phi_c of Eq. (8) and ||a_c|| of Eq. (6) with the temporary a_Hc. Given the
    # clipped a_zc both tests together are exactly ||a_Hd|| <= a_H_lim (Eq. 12); they are
    # written out as the paper states them.
    a_H = math.hypot(a_Hd_n, a_Hd_e)
    a_norm = math.sqrt(a_H * a_H + a_zc * a_zc)
    phi_c = math.atan2(a_H, -a_zc)
    if a_norm <= a_max and phi_c <= phi_max:
        return EnvelopeCore(a_Hd_n, a_Hd_e, a_zc, 1.0, 0, v_H_max)
    # Step 3: k from Cases 1 and 2 with Eqs. (14)-(16).
    n2 = v_Hd_n * v_Hd_n + v_Hd_e * v_Hd_e  # ||v_Hd||^2
    dot = v_Hd_n * v_H_n + v_Hd_e * v_H_e  # v_Hd . v_H
    h2 = v_H_n * v_H_n + v_H_e * v_H_e  # ||v_H||^2
    if n2 <= V_HD_ZERO_MPS * V_HD_ZERO_MPS:
        # Degenerate: Eq. (9) does not depend on k; act as Case 1 part 1 (module doc).
        k = 0.0
        case = 6
    else:
        delta2 = dot * dot - n2 * (h2 - v_H_max * v_H_max)  # Eq. (16), squared
        if dot < 0.0:
            if h2 > v_H_max * v_H_max:
                # Case 1 part 1 (Fig. 5a): no k >= 0 satisfies Eq. (13); k = 0 violates least.
                k = 0.0
                case = 1
            else:
                # Case 1 part 2 (Fig. 5b): k_2 <= 0 <= k_1 < 1, take k_1 (Eq. 15, + root).
                # (0 <= k_1 < 1 holds exactly, ||v_H|| <= V_Hmax and Step 2 refused k = 1;
                # the clip guards rounding.)
                k = min(max((dot + math.sqrt(max(delta2, 0.0))) / n2, 0.0), 1.0)
                case = 2
        else:
            if delta2 < 0.0:
                # Case 2 part 1 (Fig. 5c): no real root; k minimising the error between
                # ||k v_Hd - v_H|| and V_Hmax is the projection of v_H on v_Hd.
                k = dot / n2
                case = 3
            else:
                delta = math.sqrt(delta2)
                k1 = (dot + delta) / n2  # Eq. (15), k_1 >= k_2
                k2 = (dot - delta) / n2
                if k1 < 1.0:
                    k = k1  # Case 2 part 2 (Fig. 5d, e)
                    case = 4
                elif k2 > 1.0:
                    k = k2  # Case 2 part 2 (Fig. 5f)
                    case = 5
                else:
                    # k_2 <= 1 <= k_1 is Fig. 5g, which Step 2 has accepted; only rounding
                    # on the boundary ||v_Hd - v_H|| = V_Hmax gets here, and k = 1 is a root.
                    k = 1.0
                    case = 0
    # Eq. (9)
    a_Hc_n = (k * v_Hd_n - v_H_n) / tau_v
    a_Hc_e = (k * v_Hd_e - v_H_e) / tau_v
    # Step 4: after Case 1 part 1 or Case 2 part 1 (and the degenerate case), scale a_Hc to
    # the magnitude limit of Eq. (12). After the root cases a_Hc is on the limit already;
    # the same scaling then only removes rounding, which a near-double root amplifies to
    # ~sqrt(machine eps) ||v|| through the square root of Eq. (16).
    m = math.hypot(a_Hc_n, a_Hc_e)
    if m > a_H_lim:
        s = a_H_lim / m
        a_Hc_n *= s
        a_Hc_e *= s
    return EnvelopeCore(a_Hc_n, a_Hc_e, a_zc, k, case, v_H_max)


def limit_acceleration(
    a_zd: float,
    v_Hd: np.ndarray,
    v_H: np.ndarray,
    *,
    tau_v_s: float,
    a_min_mps2: float,
    a_max_mps2: float,
    phi_max_rad: float,
    brake_reserve_mps2: float = 0.0,
) -> EnvelopeResult:
    """The envelope procedure (Steps 1-4) on the desired acceleration of Eqs. (3)-(4).

    ``v_Hd`` (Eq. 1) and ``v_H`` are horizontal [north, east] vectors, m/s; ``a_zd`` (Eq. 4)
    is down, m/s^2. The desired horizontal acceleration is Eq. (3) of these.
    ``brake_reserve_mps2``: the braking reserve (module doc); 0 = the paper's Step 1.
    """
    if not (0.0 <= a_min_mps2 <= a_max_mps2):
        raise ValueError("need 0 <= A_min <= A_max (Eq. 6)")
    if not (0.0 <= phi_max_rad < 0.5 * math.pi):
        raise ValueError("need phi_max in [0, pi/2) (Eq. 7)")
    o = envelope_core(
        float(a_zd),
        float(v_Hd[0]),
        float(v_Hd[1]),
        float(v_H[0]),
        float(v_H[1]),
        float(tau_v_s),
        float(a_min_mps2),
        float(a_max_mps2),
        float(phi_max_rad),
        float(brake_reserve_mps2),
    )
    return EnvelopeResult(
        np.array([o.a_Hc_n, o.a_Hc_e, o.a_zc]), float(o.k), EnvelopeCase(o.case), float(o.v_H_max)
    )
