"""The helicopter's body for clearance and collision: the main-rotor disc, the fuselage capsule
(nose to tail boom), the tail-rotor disc and the two skid tubes ("the whole body
clears": the tail rotor and the skids were missing).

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
    # Tail rotor: a flat disc (its plane is the body x-z plane, normal y_B) of this radius and
    # half-thickness about this centre. Radius 0 = none.
    tail_rotor_center_B: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tail_rotor_radius_m: float = 0.0
    tail_rotor_half_thickness_m: float = 0.0
    # Skid tubes: capsules from each front point to each rear point (B). Empty = none.
    skid_tubes_B: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = ()
    skid_tube_radius_m: float = 0.0

    def rotor_center(self) -> np.ndarray:
        return np.asarray(self.rotor_center_B, dtype=float)

    @property
    def half_width_m(self) -> float:
        """Largest horizontal half-extent of the body about the centre of gravity (level)."""
        hub = self.rotor_center()
        return float(max(self.rotor_radius_m + np.hypot(hub[0], hub[1]), self.fuselage_radius_m))

    def sample_points_B(self, n_rim: int = 72) -> tuple[np.ndarray, np.ndarray]:
        """Points of every part (B) and a radius each, such that the lowest point of the body
        at any attitude is the lowest (point + radius straight down): the rotor discs' rims on
        both faces (radius 0) and the capsules' end spheres (the fuselage's, the skid tubes').
        Used for the attitude at which the body reaches the ground (the safety layer's NOE
        attitude limit)."""
        pts: list[np.ndarray] = []
        rad: list[np.ndarray] = []
        t = np.linspace(0.0, 2.0 * np.pi, n_rim, endpoint=False)
        hub = self.rotor_center()
        for dz in (-self.rotor_half_thickness_m, self.rotor_half_thickness_m):
            pts.append(
                np.stack(
                    [
                        hub[0] + self.rotor_radius_m * np.cos(t),
                        hub[1] + self.rotor_radius_m * np.sin(t),
                        np.full(n_rim, hub[2] + dz),
                    ],
                    axis=1,
                )  # fmt: skip
            )
            rad.append(np.zeros(n_rim))
        if self.tail_rotor_radius_m > 0.0:
            c = np.asarray(self.tail_rotor_center_B, dtype=float)
            for dy in (-self.tail_rotor_half_thickness_m, self.tail_rotor_half_thickness_m):
                pts.append(
                    np.stack(
                        [
                            c[0] + self.tail_rotor_radius_m * np.cos(t),
                            np.full(n_rim, c[1] + dy),
                            c[2] + self.tail_rotor_radius_m * np.sin(t),
                        ],
                        axis=1,
                    )  # fmt: skip
                )
                rad.append(np.zeros(n_rim))
        ends = [
            (self.fuselage_a_B, self.fuselage_radius_m),
            (self.fuselage_b_B, self.fuselage_radius_m),
        ]
        for a, b in self.skid_tubes_B:
            ends += [(a, self.skid_tube_radius_m), (b, self.skid_tube_radius_m)]
        for c, r in ends:
            pts.append(np.asarray(c, dtype=float).reshape(1, 3))
            rad.append(np.array([float(r)]))
        return np.vstack(pts), np.concatenate(rad)


# Half-thickness of the rotor disc for clearance (chosen): the teetering blades' flapping
# and coning move the tips a few tenths of a metre about the hub plane.
ROTOR_HALF_THICKNESS_M = 0.3
# Tail rotor (chosen): its blades flap little; 0.15 m covers the hub and the blades' coning.
TAIL_ROTOR_HALF_THICKNESS_M = 0.15
# Skid tube radius (chosen): the tubes are ~3 in in diameter; the contact points of JSBSim
# are the tubes' bottoms, so the tube axis is taken there (conservative by the radius).
SKID_TUBE_RADIUS_M = 0.05


def body_shape(params) -> BodyShape:
    """The clearance shape of ``params`` (a ``HelicopterParams``; sources in params.py).

    Rotor disc at the hub (JSBSim ah1s: 6.5 ft above, 0.33 ft forward of the CG), radius
    22 ft; fuselage capsule along the body x-axis through the CG from the nose (175 in ahead
    of the CG) to the tail (fuselage length 44 ft 7 in), its radius included in that length;
    skids 80 in below the CG. Hub height + skid height = 4.01 m, against the published
    13 ft 5 in (4.09 m) to the top of the rotor head.

    Tail rotor and skids (JSBSim ah1s.xml, structural frame x aft, y right, z up, inches, CG
    at (172, 0, 75)): tail-rotor hub at (496.67, 16, 119), i.e. 8.25 m aft, 0.41 m right and
    1.12 m above the CG; radius 4.25 ft (8.5 ft diameter, Engines/ah1s_tail_rotor.xml); skid
    contacts at x = 115.9 in (front) and 235 in (rear), y = +-42 in, z = -4 / -5 in: tubes
    1.43 m ahead to 1.60 m aft of the CG, 1.07 m either side, 2.03 m below it.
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
        tail_rotor_center_B=params.tail_rotor_center_B,
        tail_rotor_radius_m=params.tail_rotor_radius_m,
        tail_rotor_half_thickness_m=TAIL_ROTOR_HALF_THICKNESS_M,
        skid_tubes_B=tuple(
            (
                (params.skid_front_of_cg_m, y, params.skid_below_cg_m),
                (-params.skid_rear_of_cg_m, y, params.skid_below_cg_m),
            )
            for y in (-params.skid_half_track_m, params.skid_half_track_m)
        ),
        skid_tube_radius_m=SKID_TUBE_RADIUS_M,
    )
