"""The start height (world/build.py ``start_altitude_m``): the skids at ``flight.clearance_ft``
above the highest ground under the body and, at speed, ahead within the stopping distance of
the safe speed's stopping model (Sec. II.B), so that a flight starting at speed can stop before
any rise without climbing."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from noeflight.api import fly
from noeflight.scenario.load import load_scenario
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import VEHICLE_MODELS
from noeflight.world.build import build_world, start_altitude_m

FOREST_HILLS = Path(__file__).parents[1] / "examples/campaigns/battery/scenes/forest_hills.toml"
BODY = body_shape(VEHICLE_MODELS["generic"]())


def _height(overrides, seed=None):
    sc = load_scenario(str(FOREST_HILLS), overrides=overrides, seed=seed)
    world = build_world(sc)
    try:
        return sc, world, start_altitude_m(sc, world, BODY)
    finally:
        world.close()


def _ground_ahead(sc, world, length_m: float, step_m: float = 0.5) -> float:
    """The highest true ground on the initial heading's centre line within length_m."""
    n0, e0 = sc.flight.start
    psi = sc.initial_heading_rad()
    s = np.arange(0.0, length_m, step_m)
    return float(np.max(world.ground_height(n0 + s * math.cos(psi), e0 + s * math.sin(psi))))


def test_over_level_ground_the_start_height_does_not_depend_on_speed():
    for kt in (0, 5, 30):
        sc = load_scenario("fig7", overrides=[f"flight.speed_kt={kt}"] if kt else
                           ["flight.speed_kt=5", "flight.start_speed_kt=0"])  # fmt: skip
        world = build_world(sc)
        try:
            h0 = start_altitude_m(sc, world, BODY)
        finally:
            world.close()
        assert h0 == pytest.approx(sc.flight.clearance_m + BODY.skid_below_cg_m, abs=1e-9)


def test_a_start_at_speed_facing_a_hillside_starts_above_the_ground_it_needs_to_stop():
    """Forest hills, seed 104: 25 m of rise in the first 55 m along the heading."""
    sc, world, h30 = _height(["flight.speed_kt=30"], seed=104)
    gp = sc.guidance_params()
    v = sc.flight.start_speed_mps
    d_stop = v * gp.stop_reaction_s + v * v / (2 * gp.stop_decel_mps2) + gp.stop_margin_m
    assert d_stop == pytest.approx(99.8, abs=0.1)
    world = build_world(sc)
    try:
        ahead = _ground_ahead(sc, world, d_stop)
        here = float(world.ground_height(*sc.flight.start))
    finally:
        world.close()
    assert ahead - here > 20.0  # the scene is what the docstring says
    skids = h30 - BODY.skid_below_cg_m
    assert skids >= ahead + sc.flight.clearance_m - 1e-9
    # at rest the same start is lower: only the ground under the body counts
    _, _, h0 = _height(["flight.speed_kt=30", "flight.start_speed_kt=0"], seed=104)
    assert h0 < h30 - 15.0


def test_a_start_at_30_kt_facing_a_hillside_is_flown_clear():
    """Before the start height took the ground ahead, this start (the forest-hills battery,
    3.47 trees/ha, 30 kt, seed 104) hit the hillside 1.1 s after the start."""
    sc = load_scenario(
        str(FOREST_HILLS),
        overrides=["flight.speed_kt=30", "region[0].density_per_ha=3.47", "flight.max_time_s=10"],
        seed=104,
    )
    r = fly(sc, sensor_threads=1)
    assert r.summary["outcome"] != "collided"
    assert r.summary["min_clearance_m"] > 1.5  # not even a near miss
