"""Every number of a scenario has a physical range, and what the world would cost is
estimated and refused before it is built; the values the fuzzing found are refused by key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from noeflight.scenario import ScenarioError, load_scenario, loads_scenario
from noeflight.scenario.schema import number_ranges, ranges_markdown
from noeflight.world.build import build_world

DOCS = Path(__file__).resolve().parent.parent / "docs" / "scenarios.md"


def test_every_number_of_the_schema_has_a_finite_range():
    ranges = number_ranges()
    assert len(ranges) > 100  # the walk reached every table
    unbounded = {k: v for k, v in ranges.items() if "inf" in v}
    assert unbounded == {}


def test_the_docs_list_the_ranges_as_the_schema_enforces_them():
    assert ranges_markdown() in DOCS.read_text(), (
        "docs/scenarios.md, Ranges: paste noeflight.scenario.schema.ranges_markdown()"
    )


# (override, the key the refusal names, words of the message)
REFUSED = [
    ("sensor.max_range_m=1e308", "--set sensor.max_range_m", "less than or equal to 1000"),
    ("sensor.noise_m=1e308", "--set sensor.noise_m", "less than or equal to 100"),
    ("sensor.rate_hz=5e-324", "--set sensor.rate_hz", "greater than or equal to 0.01"),
    ("sim.log_rate_hz=5e-324", "--set sim.log_rate_hz", "greater than or equal to 0.01"),
    ("tree[0].crown_base_m=5e-324", "--set tree[0].crown_base_m", "0 (no trunk) or at least"),
    ("terrain.elevation_m=1e308", "--set terrain.elevation_m", "less than or equal to 9000"),
    ("terrain.prior_posting_m=0.001", "--set terrain.prior_posting_m", "greater than or equal"),
    ("flight.speed_kt=200", "--set flight.speed_kt", "less than or equal to 60"),
    ("flight.max_time_s=1e308", "--set flight.max_time_s", "less than or equal to 3600"),
    ("sim.base_rate_hz=1e308", "--set sim.base_rate_hz", "less than or equal to 1000"),
    ("route.goal_radius_m=1e308", "--set route.goal_radius_m", "less than or equal to 500"),
    ("sensor.pixels=10000", "--set sensor.pixels", "less than or equal to 512"),
    ("sensor.fov_deg=5e-324", "--set sensor.fov_deg", "greater than or equal to 1"),
    ("guidance.range_map_step_deg=1000", "--set guidance.range_map_step_deg", "equal to 10"),
    ("guidance.safety_margin_m=1e308", "--set guidance.safety_margin_m", "equal to 50"),
    ("guidance.max_hover_turns=-1", "--set guidance.max_hover_turns", "greater than or equal"),
    ("tree[0].height_m=100000", "--set tree[0].height_m", "less than or equal to 120"),
    ("tree[0].at=[1e7, 0]", "--set tree[0].at", "less than or equal to 50000"),
    ("guidance.search_envelope_deg=1e308", "--set guidance.search_envelope_deg", "180"),
    ("autopilot.lag_speedup=10", "--set autopilot.lag_speedup", "equal to 5"),
]


@pytest.mark.parametrize(("override", "where", "words"), REFUSED)
def test_values_the_fuzzing_found_are_refused_by_key(override, where, words):
    with pytest.raises(ScenarioError) as err:
        load_scenario("fig7", [override])
    first = err.value.problems[0]
    assert first.startswith(f"fig7.toml: {where}") and words in first, first


def test_a_region_density_implying_too_many_objects_is_refused():
    """200 per hectare over a 1 km square (100 ha) is 20 000 trees, twice what a region may
    hold: refused when the file loads, before any placement is tried."""
    text = (
        'name = "dense"\n[route]\nwaypoints = [[0, 0], [500, 0]]\n[[region]]\nkind = "tree"\n'
        "polygon = [[0, 0], [1000, 0], [1000, 1000], [0, 1000]]\ndensity_per_ha = 200\n"
        "height_m = 10\ncrown_radius_m = 2\n"
    )
    with pytest.raises(ScenarioError) as err:
        loads_scenario(text, "dense.toml")
    (line,) = err.value.problems
    assert line == (
        "dense.toml: region[0].density_per_ha: 200 per ha over 100 ha is 2e+04 objects, "
        "more than the 10000 a region may hold"
    )


def test_a_world_too_large_for_memory_is_refused_with_its_estimate():
    """A 45 km diagonal route: the flat terrain meshed at 4 m over 45.8 x 45.8 km is
    11 451^2 = 131 M vertices, ~73 GiB at 600 B each (measured 515): refused, not built."""
    sc = load_scenario("fig7", ["route.waypoints=[[0, 0], [45000, 45000]]"])
    with pytest.raises(ScenarioError) as err:
        build_world(sc)
    (line,) = err.value.problems
    assert line.startswith("fig7.toml: route.waypoints: the world around the route (45.8 x 45.8 km")
    need = float(line.split("would need about ")[1].split(" GiB")[0])
    assert need == pytest.approx(131.1e6 * 600 / 2**30, rel=0.01)


def test_an_obstacle_on_the_start_is_refused_before_flying():
    sc = load_scenario("fig7", ["tree[0].at=[0, 0]"])
    with pytest.raises(ScenarioError) as err:
        build_world(sc)
    (line,) = err.value.problems
    assert line.startswith("fig7.toml: flight.start: the helicopter at the start (10 ft")
    assert "touches an obstacle" in line
    assert not math.isnan(float(line.split("clearance ")[1].split(" m")[0]))


def test_the_lag_speedup_range_is_the_autopilots_own():
    from noeflight.control.params import LAG_SPEEDUP_MAX
    from noeflight.scenario.schema import AUTOPILOT_CHECKS

    assert AUTOPILOT_CHECKS["lag_speedup"]["le"] == LAG_SPEEDUP_MAX


def test_a_bad_waypoint_is_one_problem_not_also_too_few_waypoints():
    with pytest.raises(ScenarioError) as err:
        load_scenario("fig7", ["route.waypoints=[[0, 0], [1e7, 0]]"])
    assert err.value.problems == [
        "fig7.toml: --set route.waypoints (at route.waypoints[1][0]): must be less than or "
        "equal to 50000 (got 10000000.0)"
    ]
    with pytest.raises(ScenarioError) as err:  # a short list still says so
        load_scenario("fig7", ["route.waypoints=[[0, 0]]"])
    assert err.value.problems == [
        "fig7.toml: --set route.waypoints: needs at least 2 entries (got 1)"
    ]


def test_a_slow_flight_on_an_open_time_limit_is_refused_not_flown_for_days():
    """0.01 kt (5.1 mm/s) over 400 m: the runner's default limit 2.5 x 400 / 0.005144 + 60
    = 194 444 s, 54 h of simulated time."""
    text = 'name = "slow"\n[flight]\nspeed_kt = 0.01\n[route]\nwaypoints = [[0, 0], [400, 0]]\n'
    with pytest.raises(ScenarioError) as err:
        build_world(loads_scenario(text, "slow.toml"))
    (line,) = err.value.problems
    assert line == (
        "slow.toml: flight.speed_kt: at 0.01 kt the route (400 m) gives the flight up to "
        "194444 s, more than the 3600 s of one flight: fly faster, or set flight.max_time_s"
    )


def test_a_log_too_long_for_memory_is_refused_with_its_estimate():
    sc = load_scenario(
        "fig7", ["flight.max_time_s=3600", "sim.base_rate_hz=1000", "sim.log_rate_hz=1000"]
    )
    with pytest.raises(ScenarioError) as err:
        build_world(sc)
    assert err.value.problems == [
        "fig7.toml: sim.log_rate_hz: 1000 Hz over 3600 s is 3.6e+06 log rows (about 1.17 GiB), "
        "more than 1e+06"
    ]
