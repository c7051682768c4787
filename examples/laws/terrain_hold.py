"""An example of a user's own guidance law: "terrain hold".

Fly the route's legs straight (no lateral avoidance at all), at a constant height above the
highest point of the inertial database's terrain under the footprint ahead (trees included),
and slow down to the safe speed for what the helicopter could not yet clear at its present
height: the paper's stopping model (Sec. II.B, ``guidance.safe_speed``) applied to the room
before the first cell that rises within ``stop_clearance_m`` of the skids. So it climbs over a
wood it meets, slowing (to a hover if it must) until it is high enough to pass over it.

Plug it in by import path, with this folder on PYTHONPATH::

    [guidance]
    law = "terrain_hold:TerrainHold"

    [guidance.params]          # TerrainHold.Params: unknown keys, wrong types refused
    height_m = 5.0

It is built as ``TerrainHold(setup)`` from a ``noeflight.protocols.LawSetup`` and satisfies
``noeflight.protocols.GuidanceLaw``; the closed loop puts its command through the same safety
layer as the built-in laws. ``terrain_hold.toml`` beside this file flies it over a wood.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight.control.command import PathCommand
from noeflight.guidance.altitude_profile import terrain_along_path
from noeflight.guidance.guidance import GuidanceOutput
from noeflight.guidance.modes import Mode
from noeflight.guidance.reference_point import PreparedRoute, reference_point
from noeflight.guidance.safe_speed import safe_speed
from noeflight.protocols import LawSetup


@dataclass(frozen=True)
class TerrainHoldParams:
    """The law's own parameters: the scenario's ``[guidance.params]`` table."""

    height_m: float = 5.0  # the skids' height above the highest database cell ahead
    lookahead_s: float = 5.0  # how far ahead (at the nominal speed) that cell is looked for
    # a cell rising to within this of the skids' present height blocks the way (the room)
    stop_clearance_m: float = 1.0

    def __post_init__(self) -> None:
        if self.height_m <= 0.0:
            raise ValueError(f"height_m must be above 0 (got {self.height_m:g})")
        if self.lookahead_s <= 0.0:
            raise ValueError(f"lookahead_s must be above 0 (got {self.lookahead_s:g})")


class TerrainHold:
    """Straight along the route at a constant height above the database's terrain."""

    Params = TerrainHoldParams

    def __init__(self, setup: LawSetup) -> None:
        self.setup = setup
        self.p: TerrainHoldParams = setup.params
        self.g = setup.guidance  # the [guidance] table: look-ahead, stopping model, margins
        self.route = PreparedRoute.of(setup.route)
        self.reset()

    def reset(self) -> None:
        self._progress_m = 0.0
        self._mode: Mode | None = None

    def update(self, p_W, v_W, psi_rad: float, database) -> GuidanceOutput:
        S, P, G = self.setup, self.p, self.g
        p_ne = (float(p_W[0]), float(p_W[1]))
        h_cg = -float(p_W[2])
        skid = S.body.skid_below_cg_m
        # 1. the reference point on the route (module 1 of Fig. 2), with the route progress
        ref = reference_point(
            self.route,
            p_ne,
            S.speed_mps * G.reference_lookahead_s,
            G.far_off_route_m,
            s_min=self._progress_m,
            window_m=G.progress_window_m,
        )
        self._progress_m = max(self._progress_m, ref.progress_m)
        dn, de = ref.point_ne[0] - p_ne[0], ref.point_ne[1] - p_ne[1]
        bearing = math.atan2(de, dn) if math.hypot(dn, de) > 0.0 else psi_rad
        # 2. the database's terrain under the footprint along the straight line
        reach = S.speed_mps * P.lookahead_s
        s, h_ter = terrain_along_path(database, p_ne, bearing, reach, S.body.half_width_m)
        h_skids = max(float(h_ter.max()) + P.height_m, float(h_ter[0]) + S.clearance_m)
        h_cmd = h_skids + skid  # the centre of gravity's altitude, up
        # 3. the safe speed (Sec. II.B's stopping model) before what it cannot clear yet
        blocked = np.nonzero(h_ter > h_cg - skid - P.stop_clearance_m)[0]
        room = float(s[blocked[0]]) if len(blocked) else math.inf
        v_d = safe_speed(room, S.speed_mps, G.stop_decel_mps2, G.stop_reaction_s, G.stop_margin_m)
        climbing = float(h_ter.max()) - float(h_ter[0]) > G.obstacle_rise_m
        mode = Mode.CONTOUR if climbing else Mode.DIRECT
        events: tuple[tuple[str, str], ...] = ()
        if mode != self._mode:
            events = ((mode, f"hold {h_skids:.1f} m, room {room:.0f} m"),)
        self._mode = mode
        return GuidanceOutput(
            command=PathCommand(ref.point_ne, v_d, 0.0, -h_cmd),
            mode=mode,
            reference_ne=ref.point_ne,
            path_end_ne=ref.point_ne,
            safe_speed_mps=v_d,
            h_cmd_m=h_cmd,
            events=events,
            reference=ref,
        )
