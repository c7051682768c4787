"""Fly a generated scene (``noeflight.scenario.families``) and reduce it to one table row.

``fly_scene(scene)`` returns a dict with: name, family, outcome, collided, collision_t_s,
min_clearance_m, flight_time_s, contour_frac (fraction of log rows in ``mode ==
"contour"``), mean_agl_m (``h_agl_m``, the centre of gravity), mean_skid_agl_m
(``skid_agl_m``), hover_turns (``counts["hover_turn"]``), near_misses (episodes of
``clearance_m`` under ``NEAR_MISS_M``: maximal runs of consecutive log rows under it), the
start and nominal speeds, and the outcome message.

A scene with a start speed other than its nominal one (a 0 kt hover start, which the
schema cannot express: ``flight.speed_kt`` must be > 0 and is also the start speed) is
started by re-trimming the helicopter prepared by ``noeflight.sim.loop.prepare`` at the
start speed; that path uses the loop's private ``_FlightLoop`` and is marked so.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from noeflight.scenario.families import Scene
from noeflight.sim import loop as _loop
from noeflight.sim.result import FlightResult

NEAR_MISS_M = 1.5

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


def near_miss_count(clearance_m: np.ndarray, threshold_m: float = NEAR_MISS_M) -> int:
    """Episodes with clearance under ``threshold_m``: maximal runs of consecutive rows under
    it. Non-finite rows (the last row of a reached flight has NaN) are not under it."""
    c = np.asarray(clearance_m, dtype=float)
    under = np.isfinite(c) & (c < threshold_m)
    if not under.any():
        return 0
    starts = under & ~np.concatenate(([False], under[:-1]))
    return int(np.count_nonzero(starts))


def fly_scenario_from(
    scene: Scene, *, sensor_threads: int = 1, sensor_pipeline: bool | None = None
) -> FlightResult:
    """Fly a scene with its start speed (a hover start if ``start_speed_kt`` is 0)."""
    return _loop.fly(scene.scenario, sensor_threads=sensor_threads, sensor_pipeline=sensor_pipeline)


def evaluate(scene: Scene, result: FlightResult, threshold_m: float = NEAR_MISS_M) -> dict:
    """The row of one flown scene (see the module doc)."""
    s = result.summary
    log = result.log
    mode = np.asarray(log.column("mode").to_pylist(), dtype=object)
    clear = log.column("clearance_m").to_numpy()
    t = log.column("t_s").to_numpy()
    collided = bool(s["collided"])
    return {
        "name": scene.name,
        "family": scene.family,
        "outcome": s["outcome"],
        "collided": collided,
        "collision_t_s": float(t[-1]) if collided and t.size else math.nan,
        "min_clearance_m": float(s["min_clearance_m"]),
        "near_misses": near_miss_count(clear, threshold_m),
        "flight_time_s": float(s["flight_time_s"]),
        "contour_frac": float(np.mean(mode == "contour")) if mode.size else 0.0,
        "mean_agl_m": float(np.nanmean(log.column("h_agl_m").to_numpy())),
        "mean_skid_agl_m": float(np.nanmean(log.column("skid_agl_m").to_numpy())),
        "hover_turns": int(s["counts"].get("hover_turn", 0)),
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
    threshold_m: float = NEAR_MISS_M,
) -> dict[str, Any]:
    """Fly one scene and return its row."""
    result = fly_scenario_from(
        scene, sensor_threads=sensor_threads, sensor_pipeline=sensor_pipeline
    )
    return evaluate(scene, result, threshold_m)


__all__ = [
    "NEAR_MISS_M",
    "ROW_COLUMNS",
    "evaluate",
    "fly_scene",
    "fly_scenario_from",
    "near_miss_count",
]
