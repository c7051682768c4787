"""The safe speed limit on V_d (Sec. II.B before Eq. (1); Sec. IV, remark 1).

"The 2D range map is re-examined beyond the path segment to determine how much more room is
available in that direction before an obstacle is encountered; this additional margin
establishes a safe speed limit, which in turn constrains the desired speed V_d." and (Sec. IV)
the guidance "commands a deceleration to a speed just sufficiently low to guarantee enough room
for subsequent deceleration-to-hover by checking the forward path for remaining clearance."

Stopping model: a reaction time t_r at constant speed, then a constant deceleration a_dec:
    d_stop(v) = v t_r + v^2 / (2 a_dec)   (guidance.params.stopping_distance).
The safe speed is the largest v with d_stop(v) <= room - margin (the positive root), capped
at the nominal speed: it slows only as much as the room needs.

Climb-limited speed (the same idea in the vertical, for the altitude profile of Fig. 4): the
highest speed at which the maximum climb rate, after a response time, still brings the lowest
point of the body to the required altitude before each point ahead.
"""

from __future__ import annotations

import math

import numpy as np


def safe_speed(
    room_m: float,
    nominal_mps: float,
    decel_mps2: float,
    reaction_s: float,
    margin_m: float,
) -> float:
    """Largest v <= nominal with d_stop(v) <= room - margin (0 when there is no room)."""
    avail = room_m - margin_m
    if avail <= 0.0:
        return 0.0
    a, t = decel_mps2, reaction_s
    # v^2 / (2 a) + t v - avail = 0, positive root.
    v = a * (-t + math.sqrt(t * t + 2.0 * avail / a))
    return float(min(nominal_mps, v))


def climb_limited_speed(
    s_m: np.ndarray,
    h_required_m: np.ndarray,
    h_now_m: float,
    nominal_mps: float,
    climb_rate_mps: float,
    response_s: float,
    tolerance_m: float,
    continuous: bool = False,
) -> float:
    """Largest v <= nominal such that, for every point ahead at distance s needing a climb
    dh = h_required - h_now > tolerance, the time to reach it covers the climb:
        s / v >= dh / climb_rate + response   <=>   v <= s / (dh / climb_rate + response).
    ``h_now_m`` and ``h_required_m`` refer to the same point of the body (its lowest).

    ``continuous`` (``GuidanceParams.climb_limit_continuous``): the limit is continuous in
    the shortfall. A point counts with its excess over the tolerance, e = dh - tolerance
    (the tolerance is left to the altitude loop, as above), and a point nearer than the
    response distance (nominal x response) counts as lying at it:
        v <= max(s, nominal response) / (e / climb_rate + response).
    Slowing down cannot reach the point under the disc (s = 0) any later; what it buys is the
    response time, and the limit then falls smoothly from the nominal speed as the excess
    grows (to half of it at e = climb_rate x response) instead of jumping from nominal to 0
    at the tolerance."""
    need = np.asarray(h_required_m, dtype=float) - h_now_m
    mask = need > tolerance_m
    if not mask.any():
        return float(nominal_mps)
    s = np.asarray(s_m, dtype=float)[mask]
    if continuous:
        s = np.maximum(s, nominal_mps * response_s)
        v = s / ((need[mask] - tolerance_m) / climb_rate_mps + response_s)
    else:
        v = s / (need[mask] / climb_rate_mps + response_s)
    return float(min(nominal_mps, max(0.0, float(v.min()))))


def descent_limited_speed(
    s_m: np.ndarray,
    h_required_m: np.ndarray,
    h_now_m: float,
    nominal_mps: float,
    descent_rate_mps: float,
    response_s: float,
    tolerance_m: float,
) -> float:
    """The mirror of ``climb_limited_speed`` for ground that falls away ("descents
    follow the terrain down, within limits"): the largest v <= nominal such that, for every
    point ahead at distance s lying dh = h_now - h_required > tolerance below, the maximum
    descent rate after the response time brings the body down by the time it gets there:
        v <= s / (dh / descent_rate + response).
    Not a safety limit (being high is safe) but NOE's: on a steep down-slope the helicopter
    slows so that it can stay near the ground instead of sailing off the crest."""
    need = h_now_m - np.asarray(h_required_m, dtype=float)
    mask = need > tolerance_m
    if not mask.any():
        return float(nominal_mps)
    v = np.asarray(s_m, dtype=float)[mask] / (need[mask] / descent_rate_mps + response_s)
    return float(min(nominal_mps, max(0.0, float(v.min()))))
