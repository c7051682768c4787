"""Altitude profile generation (Sec. II.A, fourth block of Fig. 2; Fig. 4 a and b).

"The current technique is to command the vehicle to track the terrain altitude plus a preset
clearance altitude, with a commanded altitude rate sufficiently large to clear everything along
the selected path (Fig. 4a). The commanded altitude and altitude rate are subject to a
maximum-altitude-rate constraint applied to the terrain profile defined over a distance
corresponding to a few seconds of flight over the 2D path. As illustrated in Fig. 4b, the
commanded altitude is allowed to deviate from the terrain-plus-clearance altitude if the
look-ahead altitude profile slope exceeds the flight-path angle associated with the maximum
altitude rate."

Definitions used here:
- Terrain under the body: at each sample of the path (every half cell, so no cell is skipped)
  the highest database cell that the rotor disc's footprint (a disc of radius
  ``body.half_width_m`` about the centre of gravity: the largest horizontal half-extent) touches,
  exactly (distance from the point to the cell's square <= radius), not the cell under the centre;
  the disc is widened by the sample step (1 m) so the samples miss nothing in between.
- Required altitude of the lowest point (skids): that terrain + the clearance (10 ft).
  The centre-of-gravity command adds ``skid_below_cg_m``; r_zd = -(that) (down).
- Look-ahead: ``speed x profile_lookahead_s`` along the path's bearing from the helicopter,
  continued straight past the segment's end when the segment is shorter (the helicopter will
  keep flying; the next cycle has a new segment).
- Fig. 4b: with tan(gamma_max) = max_climb_rate / speed, the commanded profile is the lowest
  curve that is >= the required altitude everywhere ahead and climbs no steeper than gamma_max:
      c(s) = max over s' >= s of ( h_req(s') - (s' - s) tan(gamma_max) ).
  The command is c(0): the climb starts early enough for what is ahead, and it equals the
  terrain-plus-clearance wherever the look-ahead slope does not exceed gamma_max.
- Descents: the commanded altitude goes down no faster than ``max_descent_rate_mps`` per
  second of guidance time (the maximum-altitude-rate constraint applied on the way down; a
  climb is never delayed by it). It is never below c(0).
- gamma_d of Eq. (2): the slope from the command to c(V gamma_window_s), as a climb/descent
  rate clipped to the maximum rates, divided by V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight.guidance import _kernels

SAMPLES_PER_CELL = 2  # path samples per database cell: no cell is stepped over


@dataclass(frozen=True)
class AltitudeCommand:
    h_low_cmd_m: float  # commanded altitude (up) of the body's lowest point
    h_cg_cmd_m: float  # commanded altitude (up) of the centre of gravity
    r_zd_m: float  # Eq. (4): desired vertical position, down (= -h_cg_cmd_m)
    gamma_rad: float  # Eq. (2): desired flight-path angle, positive climbing
    h_required_now_m: float  # terrain + clearance under the body here (lowest point)


def footprint_heights(database, pts_ne: np.ndarray, radius_m: float) -> np.ndarray:
    """Highest database cell touched by a disc of ``radius_m`` about each point, (K,).

    Cells outside the database's grid are clipped to its border (the helicopter stays in the
    centre subgrid, 300 m from any border, far beyond the look-ahead).

    Compiled (``_kernels.footprint_heights``, the same arithmetic). Where a row's maximum is a
    zero reached by both +0.0 and -0.0 the sign numpy's reduction gives depends on its order,
    so then numpy's result is returned (``_footprint_heights_numpy``), as for a non-float
    height grid.
    """
    pts = np.ascontiguousarray(np.asarray(pts_ne, dtype=float).reshape(-1, 2))
    heights = database.heights
    if not (isinstance(heights, np.ndarray) and heights.dtype in (np.float32, np.float64)):
        return _footprint_heights_numpy(database, pts, radius_m)
    n0, e0 = database.origin_ne
    out = np.empty(len(pts))
    ambiguous = _kernels.footprint_heights(
        heights, float(n0), float(e0), float(database.cell_m), pts, float(radius_m), out
    )
    if ambiguous:
        return _footprint_heights_numpy(database, pts, radius_m)
    return out


def _footprint_heights_numpy(database, pts_ne: np.ndarray, radius_m: float) -> np.ndarray:
    """footprint_heights in numpy: the arithmetic the kernel follows (its reference)."""
    pts = np.asarray(pts_ne, dtype=float).reshape(-1, 2)
    cell = float(database.cell_m)
    n0, e0 = database.origin_ne
    heights = database.heights
    ni, nj = heights.shape
    m = int(math.ceil(radius_m / cell)) + 1
    off = np.arange(-m, m + 1)
    iq = np.floor((pts[:, 0] - n0) / cell).astype(np.int64)
    jq = np.floor((pts[:, 1] - e0) / cell).astype(np.int64)
    ii = iq[:, None, None] + off[None, :, None]  # (K, M, 1)
    jj = jq[:, None, None] + off[None, None, :]  # (K, 1, M)
    cn = n0 + (ii + 0.5) * cell
    ce = e0 + (jj + 0.5) * cell
    dn = np.maximum(np.abs(pts[:, 0, None, None] - cn) - 0.5 * cell, 0.0)
    de = np.maximum(np.abs(pts[:, 1, None, None] - ce) - 0.5 * cell, 0.0)
    touched = dn * dn + de * de <= radius_m * radius_m  # (K, M, M)
    hh = heights[np.clip(ii, 0, ni - 1), np.clip(jj, 0, nj - 1)].astype(float)
    return np.where(touched, hh, -np.inf).max(axis=(1, 2))


def terrain_along_path(
    database, p_ne, bearing_rad: float, length_m: float, radius_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(s, h): distances along the path (0 = here) and the footprint terrain there.

    Each sample's disc is widened by the sample step, so that it covers everything the disc
    of ``radius_m`` touches on its way to the next sample: terrain is never attributed to a
    sample later than where the body first meets it (the climb never starts late)."""
    ds = float(database.cell_m) / SAMPLES_PER_CELL
    n = int(math.ceil(max(length_m, 0.0) / ds)) + 1
    s = np.arange(n) * ds
    p = np.asarray(p_ne, dtype=float)[:2]
    pts = p + s[:, None] * np.array([math.cos(bearing_rad), math.sin(bearing_rad)])
    return s, footprint_heights(database, pts, radius_m + ds)


def profile_envelope(s_m: np.ndarray, h_required_m: np.ndarray, tan_gamma_max: float) -> np.ndarray:
    """Fig. 4b: c(s) = max_{s' >= s} (h_req(s') - (s' - s) tan(gamma_max)), for every sample."""
    s = np.asarray(s_m, dtype=float)
    g = np.asarray(h_required_m, dtype=float) - s * tan_gamma_max
    return np.maximum.accumulate(g[::-1])[::-1] + s * tan_gamma_max


def _ahead_max(h: np.ndarray, m: int) -> np.ndarray:
    """h_max[k] = max(h[k : k + m + 1]): the highest requirement within m samples ahead.
    With it Fig. 4b's envelope is the profile led by m samples (``altitude_command``)."""
    out = np.array(h, dtype=float, copy=True)
    for k in range(1, min(m, len(h) - 1) + 1):
        np.maximum(out[:-k], h[k:], out=out[:-k])
    return out


def altitude_command(
    s_m: np.ndarray,
    h_terrain_m: np.ndarray,
    speed_mps: float,
    clearance_m: float,
    skid_below_cg_m: float,
    max_climb_rate_mps: float,
    max_descent_rate_mps: float,
    lookahead_s: float,
    gamma_window_s: float,
    h_low_prev_cmd_m: float | None = None,
    dt_s: float = 0.0,
    near_clear_m: float = 0.0,
    lead_s: float = 0.0,
) -> AltitudeCommand:
    """The commanded altitude and flight-path angle at the helicopter (s = 0), Fig. 4.

    ``s_m``/``h_terrain_m`` from ``terrain_along_path`` (they may reach beyond the look-ahead;
    only ``s <= speed x lookahead_s`` is used). ``h_low_prev_cmd_m``: last cycle's command of
    the lowest point, ``dt_s`` the time since (for the descent-rate limit); None at the start.
    ``near_clear_m``: the command also clears everything within this distance ahead,
    whatever the speed. At a hover (v = 0) Fig. 4b's slope is vertical and the profile would
    not climb for what stands ahead, while the safety layer lets the body move only towards
    what it is already above: in front of a wood it would wait for ever. Clearing the next
    body radius plus stopping margin first, it climbs in place, then moves on.

    ``lead_s`` (``GuidanceParams.profile_climb_lead``: the climb response time, else 0): the
    climb begins ``lead_s`` later than it is commanded, so Fig. 4b's profile reaches each
    height that much flight (speed x lead_s) earlier: c(s) = max over s' >= s of
    (h_req(s') - max(0, s' - s - speed lead_s) tan(gamma_max)). Without it the profile is
    the lowest curve that climbs at exactly the maximum rate from the last moment, and it may
    command a descent towards a rise that the body then meets short of its height.
    """
    s = np.asarray(s_m, dtype=float)
    h_req = np.asarray(h_terrain_m, dtype=float) + clearance_m
    near = float(np.max(h_req[s <= near_clear_m])) if near_clear_m > 0.0 else -np.inf
    v = max(float(speed_mps), 0.0)
    use = s <= v * lookahead_s
    use[0] = True
    s, h_req = s[use], h_req[use]
    if v > 0.0:
        tan_g = max_climb_rate_mps / v
        lead = int(math.ceil(v * lead_s / (s[1] - s[0]))) if lead_s > 0.0 and len(s) > 1 else 0
        c = profile_envelope(s, _ahead_max(h_req, lead), tan_g)
    else:
        c = h_req[:1]
        s = s[:1]
    h_cmd = max(float(c[0]), near)
    clearing = near > float(c[0])
    if h_low_prev_cmd_m is not None:
        h_cmd = max(h_cmd, h_low_prev_cmd_m - max_descent_rate_mps * dt_s)
    gamma = 0.0
    if v > 0.0 and len(s) > 1:
        k = min(int(np.searchsorted(s, v * gamma_window_s)), len(s) - 1)
        k = max(k, 1)
        rate = (float(c[k]) - h_cmd) / (s[k] / v)
        rate = min(max(rate, -max_descent_rate_mps), max_climb_rate_mps)
        gamma = math.atan2(rate, v)
    if clearing:
        # climbing in place for what stands just ahead: the flight-path angle of the maximum
        # climb rate (at a hover Eq. (2)'s V_d tan(gamma) is zero anyway; Eq. (4) climbs)
        gamma = math.atan2(max_climb_rate_mps, max(v, 1.0))
    h_cg = h_cmd + skid_below_cg_m
    return AltitudeCommand(h_cmd, h_cg, -h_cg, gamma, float(h_req[0]))
