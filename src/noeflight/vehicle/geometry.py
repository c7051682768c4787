"""The helicopter's body for clearance and collision: a rotor disc and a fuselage capsule.

All positions are in B (forward-right-down, metres from the centre of gravity). The world
measures clearance from these exact shapes (``noeflight.world``), not from a point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BodyShape:
    # Main-rotor disc: a flat disc of this radius centred at the hub, normal along -z_B
    # (the disc's tilt by flapping, a few degrees, is neglected for clearance: at 6.7 m
    # radius 3 deg moves the tip by 0.35 m, which the guidance's safety margin covers).
    rotor_center_B: tuple[float, float, float]
    rotor_radius_m: float
    rotor_half_thickness_m: float
    # Fuselage (nose to tail-rotor), as a capsule: the segment a-b swept by a sphere.
    fuselage_a_B: tuple[float, float, float]
    fuselage_b_B: tuple[float, float, float]
    fuselage_radius_m: float
    # Skids: the lowest point of the body below the centre of gravity.
    skid_below_cg_m: float

    def rotor_center(self) -> np.ndarray:
        return np.asarray(self.rotor_center_B, dtype=float)

    @property
    def half_width_m(self) -> float:
        """Largest horizontal half-extent of the body about the centre of gravity (level)."""
        hub = self.rotor_center()
        return float(max(self.rotor_radius_m + np.hypot(hub[0], hub[1]), self.fuselage_radius_m))


# Half-thickness of the rotor disc for clearance (chosen): the teetering blades' flapping
# and coning move the tips a few tenths of a metre about the hub plane.
ROTOR_HALF_THICKNESS_M = 0.3


def body_shape(params) -> BodyShape:
    """The clearance shape of ``params`` (a ``HelicopterParams``; sources in params.py).

    Rotor disc at the hub (JSBSim ah1s: 6.5 ft above, 0.33 ft forward of the CG), radius
    22 ft; fuselage capsule along the body x-axis through the CG from the nose (175 in ahead
    of the CG) to the tail (fuselage length 44 ft 7 in), its radius included in that length;
    skids 80 in below the CG. Hub height + skid height = 4.01 m, against the published
    13 ft 5 in (4.09 m) to the top of the rotor head.
    """
    r = params.fuselage_radius_m
    nose = params.nose_forward_of_cg_m
    tail = params.fuselage_length_m - nose
    return BodyShape(
        rotor_center_B=(params.hub_forward_of_cg_m, 0.0, -params.hub_above_cg_m),
        rotor_radius_m=params.rotor_radius_m,
        rotor_half_thickness_m=ROTOR_HALF_THICKNESS_M,
        fuselage_a_B=(nose - r, 0.0, 0.0),
        fuselage_b_B=(-(tail - r), 0.0, 0.0),
        fuselage_radius_m=r,
        skid_below_cg_m=params.skid_below_cg_m,
    )
