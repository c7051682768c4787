"""What every guidance law shares: its output and the base class with the shared modules.

``GuidanceOutput`` is what the closed loop (``sim.loop``) takes from any law each guidance
cycle, and ``_GuidanceBase`` holds the pieces every law runs: the reference point on the route
(module 1 of Fig. 2, with the route progress), the ground track, and the altitude profile of
Fig. 4 with the climb- and descent-limited speeds of Sec. II.B. The laws (``guidance.py``: the
paper's and contour-only; ``vfh.py``: the VFH+ baseline; ``gym/law.py``: the agent's) build
on it, so none of them imports another.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight.control.command import PathCommand
from noeflight.guidance.altitude_profile import (
    AltitudeCommand,
    altitude_command,
    terrain_along_path,
)
from noeflight.guidance.modes import Mode
from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.path_selection import Selection
from noeflight.guidance.range_map import RangeMap
from noeflight.guidance.reference_point import PreparedRoute, ReferencePoint, reference_point
from noeflight.guidance.safe_speed import climb_limited_speed, descent_limited_speed
from noeflight.vehicle.geometry import BodyShape


@dataclass(frozen=True)
class GuidanceOutput:
    command: PathCommand
    mode: Mode
    reference_ne: tuple[float, float]
    path_end_ne: tuple[float, float]
    safe_speed_mps: float  # the speed limit in force (V_d = min(nominal, this))
    h_cmd_m: float  # commanded centre-of-gravity altitude, up (= -command.r_zd_m)
    events: tuple[tuple[str, str], ...]  # (kind, detail) of this cycle
    range_map: RangeMap | None = None  # for logs and plots
    selection: Selection | None = None
    reference: ReferencePoint | None = None


class _PriorView:
    """The database's prior as a height grid (for footprint_heights)."""

    def __init__(self, database) -> None:
        self.heights = database.prior
        self.origin_ne = database.origin_ne
        self.cell_m = database.cell_m


def _prior_along(database, p_ne, bearing: float, s: np.ndarray, radius: float) -> np.ndarray:
    """The prior terrain under the footprint along the path (as ``terrain_along_path``); the
    database's heights where it has no prior (a synthetic database)."""
    if getattr(database, "prior", None) is None:
        return terrain_along_path(database, p_ne, bearing, float(s[-1]), radius)[1]
    return terrain_along_path(_PriorView(database), p_ne, bearing, float(s[-1]), radius)[1]


class _GuidanceBase:
    def __init__(
        self,
        params: GuidanceParams,
        body: BodyShape,
        route,
        speed_mps: float,
        clearance_m: float,
    ) -> None:
        if len(route) < 1:
            raise ValueError("the route needs at least one waypoint")
        self.params = params
        self.body = body
        self.route = [(float(n), float(e)) for n, e in route]
        self.speed_mps = float(speed_mps)
        self.clearance_m = float(clearance_m)
        self.half_width_m = float(body.half_width_m)
        self.dt_s = 1.0 / params.rate_hz
        self.reset()

    def reset(self) -> None:
        self._progress_m = 0.0
        self._h_low_prev: float | None = None
        self._v_climb_prev: float | None = None  # last cycle's climb-limited speed
        self._mode: Mode | None = None

    # ---- shared pieces ----
    def _prepared_route(self) -> PreparedRoute:
        """``self.route``'s arrays, rebuilt only when the route has changed."""
        key = tuple(self.route)
        if getattr(self, "_route_key", None) != key:
            self._route_key = key
            self._route_arrays = PreparedRoute.of(key)
        return self._route_arrays

    def _reference(self, p_ne) -> ReferencePoint:
        ref = reference_point(
            self._prepared_route(),
            p_ne,
            self.speed_mps * self.params.reference_lookahead_s,
            self.params.far_off_route_m,
            s_min=self._progress_m,
            window_m=self.params.progress_window_m,
            from_position=self.params.reference_from == "position",
        )
        self._progress_m = max(self._progress_m, ref.progress_m)
        return ref

    def _situation(self, p_W, v_W, psi_rad: float):
        """What every law starts its cycle from: the horizontal position, the centre of
        gravity's altitude (up), the ground track and horizontal speed, and the reference
        point (module 1 of Fig. 2)."""
        p_ne = (float(p_W[0]), float(p_W[1]))
        chi, speed_h = self._ground_track(v_W, psi_rad)
        return p_ne, -float(p_W[2]), chi, speed_h, self._reference(p_ne)

    @staticmethod
    def _range_and_bearing(p_ne, point_ne) -> tuple[float, float | None]:
        """Distance to a point and its bearing from north (None when it is right here)."""
        d = np.asarray(point_ne) - np.asarray(p_ne)
        dist = float(np.hypot(*d))
        return dist, (math.atan2(d[1], d[0]) if dist > 0.0 else None)

    def _ground_track(self, v_W, psi_rad: float) -> tuple[float, float]:
        vn, ve = float(v_W[0]), float(v_W[1])
        speed_h = math.hypot(vn, ve)
        if speed_h >= self.params.ground_track_min_speed_mps:
            return math.atan2(ve, vn), speed_h
        return psi_rad, speed_h

    def _profile(
        self, database, p_ne, h_cg: float, bearing: float, speed_limit: float, speed_h: float
    ) -> tuple[float, AltitudeCommand]:
        """Climb-limited V_d and the altitude command along ``bearing`` (Fig. 4)."""
        P = self.params
        skid = self.body.skid_below_cg_m
        reach = max(self.speed_mps, speed_h) * P.profile_lookahead_s
        s, h_ter = terrain_along_path(database, p_ne, bearing, reach, self.half_width_m)
        v_climb = climb_limited_speed(
            s,
            h_ter + self.clearance_m,
            h_cg - skid,
            self.speed_mps,
            P.max_climb_rate_mps,
            P.climb_response_s,
            P.climb_tolerance_m,
            P.climb_limit_continuous,
        )
        if P.climb_speed_recovery_mps2 > 0.0 and self._v_climb_prev is not None:
            v_climb = min(v_climb, self._v_climb_prev + P.climb_speed_recovery_mps2 * self.dt_s)
        self._v_climb_prev = v_climb
        # the descent limit follows the bare terrain (the prior under the footprint), not the
        # obstacles the footprint brushes: passing a tree is not a descent
        # ... and measures the fall from the terrain-following altitude here (not from where the
        # helicopter is: high over a wood in contour flight it is not sailing off a crest)
        h_req_prior = _prior_along(database, p_ne, bearing, s, self.half_width_m) + self.clearance_m
        v_descent = descent_limited_speed(
            s,
            h_req_prior,
            min(h_cg - skid, float(h_req_prior[0])),
            self.speed_mps,
            P.max_descent_rate_mps,
            P.climb_response_s,
            P.descent_tolerance_m,
        )
        # (a floor: the descent limit never stops the helicopter, being high is safe)
        v_d = min(speed_limit, v_climb, max(v_descent, P.descent_min_speed_mps))
        alt = altitude_command(
            s,
            h_ter,
            max(v_d, speed_h),  # the speed the helicopter may actually fly at meanwhile
            self.clearance_m,
            skid,
            P.max_climb_rate_mps,
            P.max_descent_rate_mps,
            P.profile_lookahead_s,
            P.gamma_window_s,
            self._h_low_prev,
            self.dt_s,
            lead_s=P.climb_response_s if P.profile_climb_lead else 0.0,
            near_clear_m=(
                # beyond where the safety layer's room stops the body (reach + its margin +
                # the stop margin) by a cell and a half, so what stops it is cleared
                (self.half_width_m + P.room_obstacle_margin_m + P.stop_margin_m + 3.0)
                if P.clear_ahead_first and speed_h < P.clear_ahead_speed_mps
                else 0.0
            ),
        )
        self._h_low_prev = alt.h_low_cmd_m
        return v_d, alt

    def _mode_events(self, mode: Mode, detail: str) -> tuple[tuple[str, str], ...]:
        events: list[tuple[str, str]] = []
        if mode != self._mode:
            events.append((mode, detail))
            if mode == Mode.HOVER_TURN:
                events.append(("pilot_alert", "no clear path: hover-and-turn " + detail))
        self._mode = mode
        return tuple(events)
