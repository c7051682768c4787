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
