"""What the guidance hands the autopilot each cycle: the inputs of Eqs. (1)-(4)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PathCommand:
    """One path segment, in W (north-east-down).

    ``end_ne``: the horizontal end of the 2D path segment (reference point or turning point),
    ``Delta r_H`` of Eq. (1) is ``end_ne - p_W[:2]``.
    ``speed_mps``: V_d of Eq. (1), already limited by the safe speed.
    ``gamma_rad``: gamma_d of Eq. (2), the desired flight-path angle (positive climbing).
    ``r_zd_m``: r_zd of Eq. (4), the desired vertical position (down, i.e. -altitude).
    ``heading_rad``: a commanded heading for hover-and-turn, or None to follow the ground track.
    ``tilt_max_rad``: a tighter limit on the angle of a_c from the vertical and on the bank and
    pitch commands than the autopilot's phi_max (the safety layer's NOE attitude limit near the
    ground), or None.
    """

    end_ne: tuple[float, float]
    speed_mps: float
    gamma_rad: float
    r_zd_m: float
    heading_rad: float | None = None
    tilt_max_rad: float | None = None
