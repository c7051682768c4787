"""How a flight ends."""

from __future__ import annotations

from enum import Enum


class Outcome(Enum):
    REACHED = "reached"
    COLLIDED = "collided"
    TIMEOUT = "timeout"
    DIVERGED = "diverged"

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    Outcome.REACHED: "came within goal_radius_m of the last waypoint",
    Outcome.COLLIDED: "the helicopter's body touched the terrain or an object of the true world",
    Outcome.TIMEOUT: "max_time_s elapsed before the goal was reached",
    Outcome.DIVERGED: "the simulation became non-finite or left the flight envelope",
}
