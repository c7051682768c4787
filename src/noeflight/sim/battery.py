"""Fly a generated scene (``noeflight.scenario.families``) and reduce it to one table row.

``fly_scene(scene)`` returns a dict with: name, family, outcome, collided, collision_t_s,
min_clearance_m, flight_time_s, contour_frac (the fraction of the flight time in
``contour``), mean_agl_m (the centre of gravity above the true ground), mean_skid_agl_m
(the skids), hover_turns (``counts["hover_turn"]``), near_misses (episodes under 1.5 m judged
at every tick, one under way at t = 0 not counted), the start and nominal speeds, and the
outcome message. Every figure is the flight's own summary (gathered at every plant tick,
``sim.flight_stats``), none is taken from the log's rows."""

from __future__ import annotations

import math
from typing import Any

from noeflight.guidance.modes import Mode
from noeflight.scenario.families import Scene
from noeflight.sim import loop as _loop
from noeflight.sim.result import FlightResult

NEAR_MISS_M = _loop.NEAR_MISS_M  # the flight's own threshold (summary near_misses)

ROW_COLUMNS = (
    "name",
    "family",
    "outcome",
    "collided",
    "collision_t_s",
    "min_clearance_m",
    "near_misses",
    "flight_time_s",
    "contour_frac",
    "mean_agl_m",
    "mean_skid_agl_m",
    "hover_turns",
    "start_speed_kt",
    "nominal_speed_kt",
    "wall_time_s",
    "message",
)


def fly_scenario_from(
    scene: Scene, *, sensor_threads: int = 1, sensor_pipeline: bool | None = None
) -> FlightResult:
    """Fly a scene with its start speed (a hover start if ``start_speed_kt`` is 0)."""
    return _loop.fly(scene.scenario, sensor_threads=sensor_threads, sensor_pipeline=sensor_pipeline)


def evaluate(scene: Scene, result: FlightResult) -> dict:
    """The row of one flown scene (see the module doc)."""
    s = result.summary
    collided = bool(s["collided"])
    return {
        "name": scene.name,
        "family": scene.family,
        "outcome": s["outcome"],
        "collided": collided,
        "collision_t_s": float(s["flight_time_s"]) if collided else math.nan,
        "min_clearance_m": float(s["min_clearance_m"]),
        "near_misses": int(s.get("near_misses", 0)),
        "flight_time_s": float(s["flight_time_s"]),
        "contour_frac": float(s["contour_frac"]),
        "mean_agl_m": float(s["mean_agl_m"]),
        "mean_skid_agl_m": float(s["mean_skid_agl_m"]),
        "hover_turns": int(s["counts"].get(Mode.HOVER_TURN, 0)),
        "start_speed_kt": float(scene.start_speed_kt),
        "nominal_speed_kt": float(scene.nominal_speed_kt),
        "wall_time_s": float(s["wall_time_s"]),
        "message": str(s.get("outcome_message", "")),
    }


def fly_scene(
    scene: Scene,
    *,
    sensor_threads: int = 1,
    sensor_pipeline: bool | None = None,
) -> dict[str, Any]:
    """Fly one scene and return its row."""
    result = fly_scenario_from(
        scene, sensor_threads=sensor_threads, sensor_pipeline=sensor_pipeline
    )
    return evaluate(scene, result)


__all__ = [
    "NEAR_MISS_M",
    "ROW_COLUMNS",
    "evaluate",
    "fly_scene",
    "fly_scenario_from",
]
