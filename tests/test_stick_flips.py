"""The sticks of the built-in flights do not flip between their travel limits (a flip: from
one limit to the other within 0.5 s, ``noeflight.sim.metrics.stick_activity``), for the two
faults traced on fig6 (docs/autopilot.md, "Stick flips"), each removed by a key (off by
default until flown over the whole battery): each test flies the key on and off and sees the
flips go and come back, so it can fail."""

from __future__ import annotations

from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly
from noeflight.sim.metrics import sticks_activity
from noeflight.vehicle.params import VEHICLE_MODELS


def _flips(name: str, overrides: list[str]) -> dict[str, int]:
    sc0 = load_scenario(name, overrides)
    sc = load_scenario(name, [*overrides, f"sim.log_rate_hz={sc0.sim.base_rate_hz}"])
    vp = VEHICLE_MODELS[sc.vehicle.model]()
    r = fly(sc, sensor_threads=1)
    assert r.summary["outcome"] in ("reached", "timeout"), r.summary["outcome"]
    a = sticks_activity(r.log, vp.actuator_min, vp.actuator_max)
    return {ch: v["flips"] for ch, v in a.items()}


def test_a_cold_start_does_not_brake_and_accelerate_at_full_stick():
    """fig6's first 3 s: the room along a path 8-12 deg off the nose blinked between 0.5 m and
    34 m as the helicopter passed each cell beside it that was never in view; steering within
    what has been seen (guidance.steer_within_seen_steps) flies nearer the nose instead."""
    first = ["flight.max_time_s=3"]
    assert _flips("fig6", [*first, "guidance.steer_within_seen_steps=4"])["long"] == 0
    assert _flips("fig6", first)["long"] >= 3  # the default: off


def test_a_reversal_of_the_turn_ramps_the_pedal():
    """The path's side chosen again at 7 m/s reversed the wind frame's turn, and the heading
    command's rate with it, within a slow period: the pedal went from one travel limit to the
    other (fig6's first 45 s: 7 flips, 16 in the whole flight). The heading command's
    acceleration limit (autopilot.yaw_accel_max_deg_s2) ramps it."""
    first = ["flight.max_time_s=45"]
    assert _flips("fig6", [*first, "autopilot.yaw_accel_max_deg_s2=150"])["ped"] == 0
    assert _flips("fig6", first)["ped"] >= 5  # the default: off
