"""Obstacle-avoidance guidance parameters (Sec. II.A). The one place where their defaults live.

The scenario file's ``[guidance]`` table is validated against these fields (same names).
"""

from __future__ import annotations

from dataclasses import dataclass

# The guidance laws a scenario may name in [guidance] law: the paper's (Sec. II.A) and the
# baselines to compare it with. The scenario schema validates `law` against this tuple.
KNOWN_LAWS = ("paper", "contour-only", "vfh")


@dataclass(frozen=True)
class GuidanceParams:
    law: str = "paper"  # "paper" | baselines as they are added ("contour-only", ...)
    rate_hz: float = 10.0  # guidance cycle rate
    # Reference point prediction
    reference_lookahead_s: float = 4.0  # distance ahead = nominal speed x this
    far_off_route_m: float = 25.0  # beyond this the reference point leads back to the route
    # 2D range map
    range_map_sector_deg: float = 200.0  # full width of the sector about the heading
    range_map_step_deg: float = 1.0  # azimuth discretisation
    range_map_max_m: float = 150.0  # rays are scanned this far in the database
    obstacle_rise_m: float = 3.0  # "sufficiently large increase of altitude" (see range_map)
    # 2D path selection (Fig. 3)
    safety_margin_m: float = 3.0  # added to the helicopter's half-width for a "clear path"
    max_deviation_deg: float = 75.0  # search envelope about the reference-point bearing
    turning_point_jump_m: float = 15.0  # range discontinuity that makes a turning point
    hover_turn_tolerance_deg: float = 5.0  # "pointing directly at the reference point"
    # Altitude profile (Fig. 4)
    profile_lookahead_s: float = 5.0  # look-ahead distance = speed x this
    max_climb_rate_mps: float = 3.0  # maximum altitude rate
