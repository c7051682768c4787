"""How long a flight may last: ``flight.max_time_s``, or the default the scenario implies.

Used by the closed loop (``sim.loop``, when the flight times out) and by the checks made
before a world is built (``world.build.duration_problems``), so both read it from here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from noeflight.scenario.schema import Scenario

# Default max_time_s when the scenario leaves it open: the route at the nominal speed,
# times this factor, plus a fixed allowance for hover-turns and climbs.
TIMEOUT_FACTOR = 2.5
TIMEOUT_ALLOWANCE_S = 60.0


def default_max_time_s(scenario: Scenario) -> float:
    """``flight.max_time_s``, or TIMEOUT_FACTOR x (start to first waypoint + route length) /
    nominal speed + TIMEOUT_ALLOWANCE_S."""
    if scenario.flight.max_time_s is not None:
        return float(scenario.flight.max_time_s)
    route = np.asarray(scenario.route.waypoints, dtype=float)
    start = np.asarray(scenario.flight.start, dtype=float)
    length = float(np.linalg.norm(route[0] - start)) + scenario.route.length_m()
    return TIMEOUT_FACTOR * length / scenario.flight.speed_mps + TIMEOUT_ALLOWANCE_S
