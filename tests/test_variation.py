"""[variation]: a scenario as a family drawn from its seed (scenario/variation.py)."""

from __future__ import annotations

import math

import pytest

from noeflight.scenario import ScenarioError, load_scenario
from noeflight.scenario.load import (
    dump_scenario,
    loads_scenario,
    scenario_from_dict,
    scenario_to_dict,
)
from noeflight.scenario.variation import realize

VARIED = {
    "object_shift_m": 5.0,
    "size_scale": [0.85, 1.15],
    "start_shift_m": 3.0,
    "heading_deg": 10.0,
    "speed_scale": [0.9, 1.1],
}


def _with(name: str, variation: dict | None, seed: int = 0, **extra):
    d = scenario_to_dict(load_scenario(name))
    if variation is not None:
        d["variation"] = variation
    d["seed"] = seed
    d.update(extra)
    return scenario_from_dict(d, f"<{name}-varied>")


def test_without_a_variation_table_the_scenario_is_flown_as_it_is():
    sc = load_scenario("fig7")
    realized, draws = realize(sc)
    assert realized is sc and draws is None


def test_the_draws_stay_within_the_table_and_follow_the_seed():
    base = load_scenario("fig7")
    seen = set()
    for seed in range(12):
        sc = _with("fig7", VARIED, seed)
        r, d = realize(sc)
        assert r.variation is None
        again, _ = realize(sc)
        assert again == r  # same seed, same scene
        assert math.hypot(*d.start_shift_ne) <= 3.0
        assert abs(d.heading_delta_deg) <= 10.0
        assert 0.9 <= d.speed_scale <= 1.1
        assert r.flight.speed_kt == pytest.approx(base.flight.speed_kt * d.speed_scale)
        assert r.flight.heading_deg == pytest.approx(
            math.degrees(base.initial_heading_rad()) + d.heading_delta_deg
        )
        for o in d.objects:
            assert math.hypot(*o.shift_ne) <= 5.0
            assert 0.85 <= o.scale <= 1.15
        for t0, t1, o in zip(base.tree, r.tree, d.objects, strict=False):
            assert t1.at == pytest.approx((t0.at[0] + o.shift_ne[0], t0.at[1] + o.shift_ne[1]))
            assert t1.height_m == pytest.approx(t0.height_m * o.scale)
            assert t1.crown_radius_m == pytest.approx(t0.crown_radius_m * o.scale)
        seen.add(r.tree[0].at)
    assert len(seen) == 12  # every seed its own scene


def test_adding_an_object_leaves_the_others_draws_alone():
    sc = _with("fig7", VARIED, 4)
    d = scenario_to_dict(sc)
    d["tree"] = [*d["tree"], {"at": [500.0, 500.0], "height_m": 10.0, "crown_radius_m": 3.0}]
    more = scenario_from_dict(d, "<more>")
    r0, _ = realize(sc)
    r1, _ = realize(more)
    assert r1.tree[: len(r0.tree)] == r0.tree
    assert r1.flight == r0.flight


WIRED = """
name = "wired"
seed = 3
[route]
waypoints = [[0.0, 0.0], [300.0, 0.0]]
[[pole]]
at = [100.0, -20.0]
height_m = 9.0
[[pole]]
at = [100.0, 20.0]
height_m = 9.0
[[wire]]
from = [100.0, -20.0]
to = [100.0, 20.0]
height_m = 8.0
[variation]
object_shift_m = 4.0
size_scale = [0.8, 1.2]
"""


def test_a_wire_strung_on_poles_moves_and_scales_with_them():
    sc = loads_scenario(WIRED, "<wired>")
    r, d = realize(sc)
    poles = [o for o in d.objects if o.kind == "pole"]
    assert r.wire[0].from_ == r.pole[0].at and r.wire[0].to == r.pole[1].at
    f = (poles[0].scale + poles[1].scale) / 2
    assert r.wire[0].height_m == pytest.approx(8.0 * f)


def test_a_draw_out_of_range_is_one_line_naming_the_seed_and_the_key():
    d = scenario_to_dict(load_scenario("fig7"))
    d["tree"][0]["height_m"] = 119.0  # the largest tree is 120 m
    d["variation"] = {"size_scale": [1.5, 2.0]}
    sc = scenario_from_dict(d, "big.toml")
    with pytest.raises(ScenarioError) as e:
        realize(sc)
    (line,) = e.value.problems
    assert line.startswith(f"big.toml: variation: seed {sc.seed} draws tree[0].height_m out of its")


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ({"object_shift": 5.0}, "variation.object_shift"),
        ({"size_scale": [1.2, 0.8]}, "variation.size_scale"),
        ({"heading_deg": 200.0}, "variation.heading_deg"),
        ({"speed_scale": [0.0, 1.0]}, "variation.speed_scale"),
    ],
)
def test_bad_variation_tables_are_refused_when_the_file_loads(table, words):
    d = scenario_to_dict(load_scenario("fig7"))
    d["variation"] = table
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(d, "v.toml")
    assert any(words in line and line.startswith("v.toml: ") for line in e.value.problems)


SHORT = """
name = "short-varied"
seed = 2
[flight]
max_time_s = 40.0
[route]
waypoints = [[0.0, 0.0], [150.0, 0.0]]
[[tree]]
at = [90.0, 3.0]
height_m = 12.0
crown_radius_m = 4.0
[variation]
object_shift_m = 5.0
size_scale = [0.85, 1.15]
start_shift_m = 2.0
heading_deg = 5.0
speed_scale = [0.9, 1.1]
"""


def test_the_flight_flies_the_drawn_scene_and_its_saved_scenario_flies_it_again(tmp_path):
    from noeflight.sim.loop import fly

    sc = loads_scenario(SHORT, "<short>")
    a = fly(sc, sensor_threads=1)
    drawn, draws = realize(sc)
    assert a.summary["variation"] == draws.as_dict()
    assert "[variation]" not in a.scenario_toml
    assert a.scenario_toml == dump_scenario(drawn)
    b = fly(loads_scenario(a.scenario_toml, "<saved>"), sensor_threads=1)
    assert "variation" not in b.summary
    # the saved scene is the flight, bit for bit (NaN where the log has them, as equal)
    assert b.log.to_pandas().equals(a.log.to_pandas())
    plain = fly(
        scenario_from_dict({**scenario_to_dict(sc), "variation": None}, "<p>"), sensor_threads=1
    )
    assert not plain.log.to_pandas().equals(a.log.to_pandas())  # the draws changed it


def test_noe_check_refuses_a_draw_out_of_range_in_one_line(tmp_path):
    from typer.testing import CliRunner

    from noeflight.cli import app

    d = scenario_to_dict(load_scenario("fig7"))
    d["tree"][0]["height_m"] = 119.0
    d["variation"] = {"size_scale": [1.5, 2.0]}
    path = tmp_path / "big.toml"
    path.write_text(dump_scenario(scenario_from_dict(d, "<big>")))
    result = CliRunner().invoke(app, ["check", str(path)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "variation: seed" in lines[0] and "tree[0].height_m" in lines[0]
    assert "Traceback" not in result.output
