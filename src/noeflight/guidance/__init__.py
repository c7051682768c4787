"""Obstacle-avoidance guidance (Sec. II.A; the first four blocks of Fig. 2).

reference_point -> range_map -> path_selection (Fig. 3) -> altitude_profile (Fig. 4), with the
safe speed of Sec. II.B; ``guidance.Guidance`` runs them each cycle. See docs/guidance.md.
"""

from noeflight.guidance.guidance import (
    EVENT_KINDS,
    ContourOnlyGuidance,
    Guidance,
    GuidanceOutput,
    make_guidance,
)
from noeflight.guidance.modes import Mode
from noeflight.guidance.params import KNOWN_LAWS, GuidanceParams

__all__ = [
    "EVENT_KINDS",
    "KNOWN_LAWS",
    "ContourOnlyGuidance",
    "Guidance",
    "GuidanceOutput",
    "GuidanceParams",
    "Mode",
    "make_guidance",
]
