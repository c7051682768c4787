"""The environment's parameters: the one place where its defaults live (docs/gym.md).

``NoeEnvParams`` sets the action's bounds and meaning, the observation's bounds, the episode
source's seeding and the sensor mode; ``RewardWeights`` the weight of each named reward term.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace


class SensorMode(enum.StrEnum):
    """What fills the inertial database."""

    # The scenario's range sensor (Sec. III.B), as `noe fly`: ray cast every sensor period.
    RANGE = "range"
    # No sensor: the true surface, sampled on a lattice, enters the database as the window
    # scrolls (``noeflight.sensing.true_map``); fast, for training. Collisions are still judged
    # against the exact world.
    TRUE_MAP = "true-map"


@dataclass(frozen=True)
class RewardWeights:
    """The weight of each named reward term (``info["reward_terms"]`` holds the terms
    unweighted; the reward is their weighted sum). Units of each term:

    - ``progress``: metres of new progress along the route this step (the arc length of the
      helicopter's closest route point, never counted twice: >= 0);
    - ``exposure``: metre-seconds of height above the true ground (the centre of gravity's
      height above the terrain under it, times the step's duration);
    - ``near_miss``: near-miss episodes begun this step (clearance under the loop's 1.5 m);
    - ``collision``: 1 on the step the body touches the true world.
    """

    progress: float = 1.0  # per metre: flying the route at 15 kt earns ~0.77 per step
    exposure: float = -0.02  # per metre-second: 3 m above the ground costs 0.006 per step
    near_miss: float = -10.0  # per episode
    collision: float = -100.0  # once

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    def with_keys(self, weights: Mapping[str, float]) -> RewardWeights:
        """These weights with some replaced by key; an unknown key is refused by name."""
        unknown = sorted(set(weights) - set(self.names()))
        if unknown:
            raise ValueError(
                f"reward weight(s) {', '.join(unknown)} unknown; "
                f"the terms are {', '.join(self.names())}"
            )
        return replace(self, **{k: float(v) for k, v in weights.items()})


@dataclass(frozen=True)
class NoeEnvParams:
    # ---- the action: [bearing_rad, speed_mps, height_m] (docs/gym.md) ----
    # The path bearing relative to the reference bearing, within +- this: the paper's path
    # selection never goes beyond GuidanceParams.max_deviation_deg (90) of it.
    max_bearing_deg: float = 90.0
    # The commanded speed V_d, 0 .. this (m/s; 40 kt). The altitude profile's climb- and
    # descent-limited speeds (at most the scenario's nominal speed) and the safety layer
    # limit it further.
    max_speed_mps: float = 20.6
    # At or below this commanded speed the command is a hover-turn: hold the position at
    # V_d = 0 and turn the nose to the bearing (as Fig. 3's hover-and-turn).
    hover_speed_mps: float = 0.05
    # The commanded height above the altitude profile (Fig. 4), 0 .. this (m).
    max_height_m: float = 30.0
    # The segment commanded ends at the reference point's distance along the bearing, at
    # least this far (m): Eq. (1) needs a direction.
    min_segment_m: float = 5.0
    # |bearing| up to this is reported as Mode.DIRECT, beyond as TURN_LEFT / TURN_RIGHT.
    direct_tolerance_deg: float = 1.0
    # ---- the observation's bounds (values are clipped into them) ----
    distance_bound_m: float = 2000.0  # reference distance, cross-track, route remaining
    speed_bound_mps: float = 60.0  # each velocity component
    height_bound_m: float = 500.0  # height above the database's ground (+-)
    rate_bound_radps: float = 5.0  # yaw rate
    # ---- episodes ----
    # True: every reset draws a new scenario seed from the episode's seed (random regions,
    # sensor noise and, where the scenario has one, its variation change with it); False: each
    # scenario flies with its own seed (fig7 then flies as `noe fly fig7`).
    reseed: bool = True
    sensor: SensorMode = SensorMode.RANGE
    # The true map's lattice: samples per cell side (2: every 1 m over the 2 m cells).
    true_map_samples_per_cell: int = 2
    # Ray-casting threads of the range sensor (as `noe fly`).
    sensor_threads: int = 2
    reward: RewardWeights = field(default_factory=RewardWeights)

    def __post_init__(self) -> None:
        problems = []
        if not 0.0 < self.max_bearing_deg <= 180.0:
            problems.append("max_bearing_deg must be in (0, 180]")
        for name in ("max_speed_mps", "max_height_m", "min_segment_m", "distance_bound_m"):
            if not getattr(self, name) > 0.0:
                problems.append(f"{name} must be > 0")
        if not 0.0 <= self.hover_speed_mps < self.max_speed_mps:
            problems.append("hover_speed_mps must be in [0, max_speed_mps)")
        if self.true_map_samples_per_cell < 1:
            problems.append("true_map_samples_per_cell must be >= 1")
        if problems:
            raise ValueError("; ".join(problems))
