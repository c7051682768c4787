"""A small path feeder: 3D waypoints -> the slow loop's ``PathCommand`` (tests and demos).

It stands in for the guidance (Sec. II.A) in open air: the path-segment end is a point a
fixed look-ahead distance ahead along the polyline from the helicopter's projection on it,
as the paper's reference point is "at a certain distance away from the helicopter,
corresponding to the distance traveled at a constant speed for a period of a few seconds";
gamma_d and r_zd come from the polyline's own height profile (the role of Fig. 4's altitude
profile). The speed is the nominal one, reduced to ``remaining / stop_time_s`` near the last
waypoint so that the helicopter comes to a hover there (the role of the paper's safe speed
limit). Waypoints are ``[north, east, h]`` with the height ``h`` up, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight.control.command import PathCommand


@dataclass(frozen=True)
class PathFeederParams:
    lookahead_s: float = 3.0  # look-ahead = speed x this ("a few seconds", Sec. II.A)
    min_lookahead_m: float = 5.0  # floor of the look-ahead at low speed
    stop_time_s: float = 4.0  # near the end V_d = remaining / this (first-order stop)
    # gamma_d is kept inside (-90, 90) deg (Eq. 2): a vertical leg is flown at this slope.
    max_gamma_deg: float = 80.0
    # The progress along the path advances at most this multiple of the horizontal speed
    # (plus the floor below): where the helicopter cuts a corner its projection would jump
    # ahead, and with it the commanded altitude of a climbing leg; limited, r_zd stays
    # continuous and the progress catches up within the next leg.
    progress_rate_factor: float = 1.0
    progress_rate_floor_mps: float = 1.0


class PathFeeder:
    """Feeds ``PathCommand`` s along a polyline of 3D waypoints.

    ``reset()`` starts at the first leg; ``update(p_W, v_W)`` returns the command for the
    helicopter at ``p_W`` with velocity ``v_W`` (north-east-down), called every
    ``period_s``. Progress along the path never goes back.
    """

    def __init__(
        self,
        waypoints_neh: np.ndarray,
        speed_mps: float,
        params: PathFeederParams = PathFeederParams(),
        period_s: float = 0.05,
    ) -> None:
        wp = np.asarray(waypoints_neh, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 3 or wp.shape[0] < 2:
            raise ValueError("waypoints must be an (N >= 2, 3) array of [north, east, h]")
        seg = np.diff(wp[:, :2], axis=0)
        self._len = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(self._len <= 0.0):
            raise ValueError("consecutive waypoints must differ horizontally")
        self.waypoints = wp
        self.speed_mps = float(speed_mps)
        self.params = params
        self.period_s = float(period_s)
        self._s0 = np.concatenate([[0.0], np.cumsum(self._len)])  # arc length at waypoints
        self.total_length_m = float(self._s0[-1])
        self.reset()

    def reset(self) -> None:
        self._leg = 0
        self.s_m = 0.0  # arc length of the helicopter's projection on the path

    def point_at(self, s: float) -> tuple[float, float, float]:
        """[north, east, h] at arc length s (clamped to the path)."""
        s = min(max(s, 0.0), self.total_length_m)
        i = int(np.searchsorted(self._s0, s, side="right") - 1)
        i = min(i, len(self._len) - 1)
        f = (s - self._s0[i]) / self._len[i]
        a, b = self.waypoints[i], self.waypoints[i + 1]
        return (
            float(a[0] + f * (b[0] - a[0])),
            float(a[1] + f * (b[1] - a[1])),
            float(a[2] + f * (b[2] - a[2])),
        )

    def leg_of(self, s: float) -> int:
        i = int(np.searchsorted(self._s0, s, side="right") - 1)
        return min(max(i, 0), len(self._len) - 1)

    def _project(self, p_ne: np.ndarray) -> float:
        """Arc length of the closest point on the current or the next leg (never backward;
        not further, so a path that comes back near itself is not short-cut)."""
        best_s, best_d2 = self.s_m, math.inf
        for i in range(self._leg, min(self._leg + 2, len(self._len))):
            a = self.waypoints[i, :2]
            d = self.waypoints[i + 1, :2] - a
            f = float(np.dot(p_ne - a, d)) / (self._len[i] ** 2)
            f = min(max(f, 0.0), 1.0)
            q = a + f * d
            d2 = float(np.sum((p_ne - q) ** 2))
            if d2 < best_d2 - 1e-12:
                best_d2, best_s = d2, self._s0[i] + f * self._len[i]
        return max(best_s, self.s_m)

    def cross_track_m(self, p_W: np.ndarray) -> float:
        """Horizontal distance from p_W to the leg the helicopter is on (for metrics)."""
        a = self.waypoints[self._leg, :2]
        d = self.waypoints[self._leg + 1, :2] - a
        r = np.asarray(p_W[:2], float) - a
        return float(abs(d[0] * r[1] - d[1] * r[0]) / self._len[self._leg])

    def update(self, p_W: np.ndarray, v_W: np.ndarray) -> PathCommand:
        p = self.params
        s_proj = self._project(np.asarray(p_W[:2], dtype=float))
        vh = math.hypot(v_W[0], v_W[1])
        rate = p.progress_rate_factor * vh + p.progress_rate_floor_mps
        self.s_m = min(s_proj, self.s_m + rate * self.period_s)
        self._leg = self.leg_of(self.s_m)
        lookahead = max(self.speed_mps * p.lookahead_s, p.min_lookahead_m)
        end_n, end_e, _ = self.point_at(self.s_m + lookahead)
        _, _, h = self.point_at(self.s_m)
        i = self._leg
        slope = (self.waypoints[i + 1, 2] - self.waypoints[i, 2]) / self._len[i]
        g_lim = math.radians(p.max_gamma_deg)
        gamma = min(max(math.atan(slope), -g_lim), g_lim)
        # Distance still to go: along the path, or straight to the last waypoint once past
        # it (an overshoot is flown back, not ignored).
        p_end = self.waypoints[-1, :2]
        to_end = math.hypot(p_end[0] - p_W[0], p_end[1] - p_W[1])
        remaining = max(self.total_length_m - self.s_m, to_end if self.s_m >= self._s0[-2] else 0.0)
        speed = min(self.speed_mps, remaining / p.stop_time_s)
        return PathCommand(
            end_ne=(end_n, end_e), speed_mps=speed, gamma_rad=gamma, r_zd_m=-h, heading_rad=None
        )
