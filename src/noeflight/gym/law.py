"""The environment's guidance law: the agent's command in place of Fig. 3's path selection.

The closed loop (``noeflight.sim.loop``) calls ``CommandLaw.update`` at every guidance cycle
as it calls the paper's ``Guidance.update``; its ``GuidanceOutput`` then goes through the same
safety layer and autopilot. Each cycle:

1. the reference point (module 1 of Fig. 2, the paper's, with its route progress);
2. the command's bearing is the reference bearing (helicopter -> reference point) plus the
   agent's ``bearing_rad``; the segment ends at the reference point's distance along it (at
   least ``min_segment_m``), so a zero bearing commands the reference point itself;
3. the altitude profile (Fig. 4) along that bearing, with the climb- and descent-limited
   speeds of Sec. II.B capping the agent's speed; the agent's ``height_m`` raises the
   commanded altitude above the profile;
4. at or below ``hover_speed_mps`` the command is the paper's hover-and-turn: hold the
   position (V_d = 0), turn the nose to the bearing, the profile along the ground track.

The observation is computed at the same cycle, before the agent decides (``situation``), and
the reference point is not computed twice: ``update`` reuses the situation of the cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from noeflight.control.command import PathCommand
from noeflight.guidance.guidance import GuidanceOutput, _GuidanceBase
from noeflight.guidance.modes import Mode
from noeflight.guidance.path_selection import Selection
from noeflight.guidance.reference_point import ReferencePoint
from noeflight.gym.params import NoeEnvParams


@dataclass(frozen=True)
class GuidanceCommand:
    """The action, named: bearing relative to the reference bearing (rad, positive to the
    right, i.e. clockwise seen from above), speed V_d (m/s), height above the altitude
    profile (m)."""

    bearing_rad: float
    speed_mps: float
    height_m: float
    # Where the segment ends (W north, east), for expert policies that know it (the paper's
    # turning point); None: the reference point's distance along the bearing. Not part of the
    # Box action (``NoeEnv.step_command`` takes it).
    end_ne: tuple[float, float] | None = None


@dataclass(frozen=True)
class Situation:
    """What the law starts its cycle from (``_GuidanceBase._situation``), kept for ``update``."""

    k: int
    p_ne: tuple[float, float]
    h_cg_m: float
    chi_rad: float
    speed_h_mps: float
    reference: ReferencePoint
    reference_bearing_rad: float  # from north; the heading when the point is right here
    reference_distance_m: float


class CommandLaw(_GuidanceBase):
    """Guidance law driven by a ``GuidanceCommand`` per cycle (module docstring)."""

    def __init__(self, env_params: NoeEnvParams, *args, **kwargs) -> None:
        self.env_params = env_params
        super().__init__(*args, **kwargs)

    def reset(self) -> None:
        super().reset()
        self.command = GuidanceCommand(0.0, 0.0, 0.0)
        self._situ: Situation | None = None

    def situation(self, k: int, p_W, v_W, psi_rad: float) -> Situation:
        """The reference point and the motion at base tick ``k`` (once per cycle)."""
        if self._situ is not None and self._situ.k == k:
            return self._situ
        p_ne, h_cg, chi, speed_h, ref = self._situation(p_W, v_W, psi_rad)
        dist, bearing = self._range_and_bearing(p_ne, ref.point_ne)
        self._situ = Situation(
            k, p_ne, h_cg, chi, speed_h, ref, psi_rad if bearing is None else bearing, dist
        )
        return self._situ

    def update(self, p_W, v_W, psi_rad: float, database) -> GuidanceOutput:
        situ = self._situ
        if situ is None or situ.p_ne != (float(p_W[0]), float(p_W[1])):
            situ = self.situation(-1, p_W, v_W, psi_rad)  # driven without an observation
        self._situ = None
        E = self.env_params
        c = self.command
        p_ne, ref = situ.p_ne, situ.reference
        bearing = situ.reference_bearing_rad + c.bearing_rad
        hover = c.speed_mps <= E.hover_speed_mps
        if hover:
            mode = Mode.HOVER_TURN
        elif abs(c.bearing_rad) <= math.radians(E.direct_tolerance_deg):
            mode = Mode.DIRECT
        else:
            mode = Mode.TURN_RIGHT if c.bearing_rad > 0.0 else Mode.TURN_LEFT
        # the profile along the ground track while holding still (where it still goes)
        along = situ.chi_rad if hover else bearing
        v_d, alt = self._profile(
            database, p_ne, situ.h_cg_m, along, 0.0 if hover else c.speed_mps, situ.speed_h_mps
        )
        r_zd = alt.r_zd_m - c.height_m
        if hover:
            end = p_ne
            cmd = PathCommand(p_ne, 0.0, 0.0, r_zd, heading_rad=bearing)
            v_d = 0.0
        else:
            if c.end_ne is not None:
                end = (float(c.end_ne[0]), float(c.end_ne[1]))
            elif c.bearing_rad == 0.0 and situ.reference_distance_m >= E.min_segment_m:
                end = ref.point_ne  # exactly the reference point
            else:
                d = max(situ.reference_distance_m, E.min_segment_m)
                end = (p_ne[0] + d * math.cos(bearing), p_ne[1] + d * math.sin(bearing))
            cmd = PathCommand(end, v_d, alt.gamma_rad, r_zd)
        detail = (
            f"ref bearing {math.degrees(situ.reference_bearing_rad):.1f} deg, path bearing "
            f"{math.degrees(bearing):.1f} deg, speed {c.speed_mps:.2f} m/s, "
            f"height +{c.height_m:.1f} m"
        )
        return GuidanceOutput(
            command=cmd,
            mode=mode,
            reference_ne=ref.point_ne,
            path_end_ne=end,
            safe_speed_mps=v_d,
            h_cmd_m=alt.h_cg_cmd_m + c.height_m,
            events=self._mode_events(mode, detail),
            selection=Selection(mode, end, bearing),
            reference=ref,
        )
