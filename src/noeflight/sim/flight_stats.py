"""What summary.json says of the flight, gathered at every plant tick.

The log's rows are a sampling of the flight (``sim.log_rate_hz``, 20 Hz by default, as low
as 0.1 Hz); the summary's figures are not taken from them. ``gather_tick`` is called once per
base tick on the state the plant is in (and once more on the state a flight ends in when it
reaches its goal) and folds it into one accumulator array with the named layout below:
distance flown, height above the true ground (mean, max; the skids' least), largest
cross-track distance, bank, pitch, ground speed, commanded acceleration, the RMS jerk of
the centre of gravity (ride: the second difference of its velocity over the base tick), and
the progress
along the route that "reached" is judged by.

Progress along the route (the guidance's definition, ``guidance.reference_point``): the
arc length of the helicopter's closest point on the route polyline, searched only between
the progress so far and ``window_m`` further on (``GuidanceParams.progress_window_m``), and
never decreasing. So a route that doubles back or returns to its start is flown leg after
leg: being near its last waypoint at the start is progress 0, not the route's end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight._jit import njit
from noeflight.frames import quat_to_euler
from noeflight.guidance.reference_point import project_kernel
from noeflight.vehicle.state import I_PD, I_PE, I_PN, I_VD, I_VE, I_VN, SL_Q
from noeflight.world.terrain import terrain_eval

# Layout of the accumulator (one float64 array; nobody outside this module writes raw offsets)
FS_TICKS = 0  # states gathered
FS_DISTANCE = 1  # horizontal distance flown (m), summed tick to tick
FS_AGL_SUM = 2  # sum of the centre of gravity's height above the true ground (m)
FS_AGL_MAX = 3
FS_SKID_AGL_MIN = 4  # the skids' (lowest point's) least height above the true ground
FS_CROSS_MAX = 5  # largest horizontal distance from the route polyline (m)
FS_BANK_MAX = 6  # largest |bank| (rad)
FS_PITCH_MAX = 7  # largest |pitch| (rad)
FS_SPEED_MAX = 8  # largest ground speed, 3D (m/s)
FS_ACCEL_MAX = 9  # largest |a_c| commanded (m/s^2, Eq. 5 after the envelope)
FS_PROGRESS = 10  # progress along the route (m of arc length)
FS_PREV_N = 11  # the last state's position (for the distance)
FS_PREV_E = 12
FS_DT = 13  # the base tick (s): every gathered state is one tick after the one before
FS_PREV_V = 14  # the last state's velocity in W (3), for the acceleration
FS_PREV_A = 17  # the last acceleration in W (3), for the jerk (NaN until two differences)
FS_JERK_SQ = 20  # sum of |jerk|^2 over the ticks that have one ((m/s^3)^2)
FS_JERK_N = 21  # ticks with a jerk
N_FS = 22


def new_accumulator(dt_s: float) -> np.ndarray:
    """An empty accumulator for states gathered every ``dt_s`` seconds (the base tick)."""
    acc = np.zeros(N_FS)
    acc[FS_AGL_MAX] = -math.inf
    acc[FS_SKID_AGL_MIN] = math.inf
    acc[FS_PREV_N] = math.nan
    acc[FS_DT] = dt_s
    acc[FS_PREV_V] = math.nan
    acc[FS_PREV_A] = math.nan
    return acc


@njit(cache=True)
def route_progress(route_w, s_cum, pn, pe, s_min, s_max):
    """Arc length of the closest point of the route's part between arc lengths s_min and
    s_max (``reference_point.project_kernel``, the guidance's own): a leg outside the window
    is not searched, one partly inside only on that part."""
    if route_w.shape[0] < 2:
        return 0.0
    return project_kernel(route_w, s_cum, pn, pe, s_min, s_max)[0]


@njit(cache=True)
def polyline_distance(route_w, pn, pe):
    """Horizontal distance of (pn, pe) from the polyline ``route_w`` (N, 2) north-east: to
    the nearest point of its nearest leg. The package's one polyline distance: the summary's
    cross-track at every tick here, the log's column (``polyline_distances``)."""
    n_w = route_w.shape[0]
    if n_w < 2:
        dn, de = pn - route_w[0, 0], pe - route_w[0, 1]
        return math.sqrt(dn * dn + de * de)
    best = math.inf
    for k in range(n_w - 1):
        an, ae = route_w[k, 0], route_w[k, 1]
        dn, de = route_w[k + 1, 0] - an, route_w[k + 1, 1] - ae
        L2 = dn * dn + de * de
        t = ((pn - an) * dn + (pe - ae) * de) / L2 if L2 > 0.0 else 0.0
        t = min(max(t, 0.0), 1.0)
        qn, qe = pn - (an + t * dn), pe - (ae + t * de)
        best = min(best, math.sqrt(qn * qn + qe * qe))
    return best


@njit(cache=True)
def polyline_distances(route_w, n, e):
    """``polyline_distance`` of every point (n[i], e[i])."""
    out = np.empty(n.shape[0])
    for i in range(n.shape[0]):
        out[i] = polyline_distance(route_w, n[i], e[i])
    return out


@njit(cache=True)
def gather_tick(acc, x, a_c, tkind, tfp, twaves, tgrid, skid_below_m, route_w, s_cum, window_m):
    """Fold state ``x`` (with the commanded acceleration ``a_c`` in force) into ``acc``."""
    pn, pe, h = x[I_PN], x[I_PE], -x[I_PD]
    if not math.isnan(acc[FS_PREV_N]):
        acc[FS_DISTANCE] += math.hypot(pn - acc[FS_PREV_N], pe - acc[FS_PREV_E])
    acc[FS_PREV_N] = pn
    acc[FS_PREV_E] = pe
    ground = terrain_eval(tkind, tfp, twaves, tgrid, pn, pe).h
    agl = h - ground
    acc[FS_TICKS] += 1.0
    acc[FS_AGL_SUM] += agl
    acc[FS_AGL_MAX] = max(acc[FS_AGL_MAX], agl)
    acc[FS_SKID_AGL_MIN] = min(acc[FS_SKID_AGL_MIN], agl - skid_below_m)
    acc[FS_CROSS_MAX] = max(acc[FS_CROSS_MAX], polyline_distance(route_w, pn, pe))
    euler = quat_to_euler(x[SL_Q])  # (as the log's phi_deg, theta_deg)
    acc[FS_BANK_MAX] = max(acc[FS_BANK_MAX], abs(euler[0]))
    acc[FS_PITCH_MAX] = max(acc[FS_PITCH_MAX], abs(euler[1]))
    v0, v1, v2 = x[I_VN], x[I_VE], x[I_VD]
    acc[FS_SPEED_MAX] = max(acc[FS_SPEED_MAX], math.sqrt(v0 * v0 + v1 * v1 + v2 * v2))
    # ride: the CG's jerk in W, the second difference of the velocity over the base tick
    if not math.isnan(acc[FS_PREV_V]):
        dt = acc[FS_DT]
        a0 = (v0 - acc[FS_PREV_V]) / dt
        a1 = (v1 - acc[FS_PREV_V + 1]) / dt
        a2 = (v2 - acc[FS_PREV_V + 2]) / dt
        if not math.isnan(acc[FS_PREV_A]):
            j0 = (a0 - acc[FS_PREV_A]) / dt
            j1 = (a1 - acc[FS_PREV_A + 1]) / dt
            j2 = (a2 - acc[FS_PREV_A + 2]) / dt
            acc[FS_JERK_SQ] += j0 * j0 + j1 * j1 + j2 * j2
            acc[FS_JERK_N] += 1.0
        acc[FS_PREV_A] = a0
        acc[FS_PREV_A + 1] = a1
        acc[FS_PREV_A + 2] = a2
    acc[FS_PREV_V] = v0
    acc[FS_PREV_V + 1] = v1
    acc[FS_PREV_V + 2] = v2
    acc[FS_ACCEL_MAX] = max(
        acc[FS_ACCEL_MAX], math.sqrt(a_c[0] * a_c[0] + a_c[1] * a_c[1] + a_c[2] * a_c[2])
    )
    s0 = acc[FS_PROGRESS]
    acc[FS_PROGRESS] = max(s0, route_progress(route_w, s_cum, pn, pe, s0, s0 + window_m))


@dataclass(frozen=True)
class FlightStats:
    """The accumulator's figures, in the units of summary.json."""

    ticks: int
    distance_m: float
    mean_agl_m: float
    max_agl_m: float
    min_skid_agl_m: float
    mean_skid_agl_m: float
    max_cross_track_m: float
    max_bank_deg: float
    max_pitch_deg: float
    max_speed_mps: float
    max_accel_mps2: float
    progress_m: float
    rms_jerk_mps3: float  # root mean square of |jerk| of the CG (ride); 0 under three states

    @staticmethod
    def of(acc: np.ndarray, skid_below_m: float) -> FlightStats:
        n = int(acc[FS_TICKS])
        mean = float(acc[FS_AGL_SUM] / n) if n else 0.0
        return FlightStats(
            ticks=n,
            distance_m=float(acc[FS_DISTANCE]),
            mean_agl_m=mean,
            max_agl_m=float(acc[FS_AGL_MAX]) if n else 0.0,
            min_skid_agl_m=float(acc[FS_SKID_AGL_MIN]) if n else 0.0,
            mean_skid_agl_m=mean - float(skid_below_m) if n else 0.0,
            max_cross_track_m=float(acc[FS_CROSS_MAX]),
            max_bank_deg=math.degrees(float(acc[FS_BANK_MAX])),
            max_pitch_deg=math.degrees(float(acc[FS_PITCH_MAX])),
            max_speed_mps=float(acc[FS_SPEED_MAX]),
            max_accel_mps2=float(acc[FS_ACCEL_MAX]),
            progress_m=float(acc[FS_PROGRESS]),
            rms_jerk_mps3=(
                math.sqrt(acc[FS_JERK_SQ] / acc[FS_JERK_N]) if acc[FS_JERK_N] > 0 else 0.0
            ),
        )


__all__ = [
    "FlightStats",
    "N_FS",
    "gather_tick",
    "new_accumulator",
    "route_progress",
]
