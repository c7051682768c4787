"""The scenario schema: defaults, derived values, value checks, geometry checks, param tables."""

from __future__ import annotations

import dataclasses
import math

import pytest
from pydantic import ValidationError

from noeflight.control.params import AutopilotParams
from noeflight.guidance.params import KNOWN_LAWS, GuidanceParams
from noeflight.scenario.schema import (
    AUTOPILOT_CHECKS,
    GUIDANCE_CHECKS,
    SENSOR_CHECKS,
    HillsTerrain,
    Scenario,
    TreeRegion,
    polygon_area_m2,
    polygon_problem,
    segments_intersect,
    table_model,
)
from noeflight.sensing.params import SensorParams

MINIMAL = {"name": "m", "route": {"waypoints": [[0, 0], [100, 0]]}}


def scenario(**extra) -> Scenario:
    return Scenario.model_validate({**MINIMAL, **extra})


def error_locs(exc: ValidationError) -> list[tuple]:
    return [tuple(e["loc"]) for e in exc.errors()]


def test_minimal_file_gets_the_spec_defaults():
    s = scenario()
    assert (s.flight.speed_kt, s.flight.clearance_ft) == (15.0, 10.0)  # the paper's values
    assert s.flight.start == (0.0, 0.0)  # the first waypoint
    assert s.flight.heading_deg is None and s.flight.max_time_s is None
    assert s.route.goal_radius_m == 15.0
    assert s.terrain.kind == "flat" and s.terrain.elevation_m == 0.0
    assert s.terrain.prior_posting_m == 30.0
    assert s.seed == 0 and s.description == ""
    assert (s.sim.base_rate_hz, s.sim.log_rate_hz) == (100.0, 20.0)
    assert s.tree == s.house == s.pole == s.wire == s.region == ()


def test_units_at_the_edge():
    s = scenario(flight={"speed_kt": 15, "clearance_ft": 10})
    assert s.flight.speed_mps == pytest.approx(15 * 1852 / 3600)  # 7.7167 m/s
    assert s.flight.clearance_m == pytest.approx(3.048)


def test_start_defaults_to_first_waypoint_and_can_be_given():
    assert scenario(route={"waypoints": [[5, -7], [100, 0]]}).flight.start == (5.0, -7.0)
    assert scenario(flight={"start": [1, 2]}).flight.start == (1.0, 2.0)


def test_initial_heading_along_first_leg():
    # Leg from (0, 0) to (100, 100) [north, east]: heading 45 deg east of north.
    s = scenario(route={"waypoints": [[0, 0], [100, 100]]})
    assert s.initial_heading_rad() == pytest.approx(math.pi / 4)
    s = scenario(route={"waypoints": [[0, 0], [-100, 0]]})  # due south
    assert abs(s.initial_heading_rad()) == pytest.approx(math.pi)
    assert scenario(flight={"heading_deg": 90}).initial_heading_rad() == pytest.approx(math.pi / 2)


def test_derived_object_defaults():
    s = scenario(
        tree=[{"at": [1, 2], "height_m": 10, "crown_radius_m": 3}],
        house=[{"at": [50, 0], "size_m": [12, 8], "height_m": 7}],
        pole=[{"at": [3, 3], "height_m": 9}],
        wire=[{"from": [0, 1], "to": [0, 60], "height_m": 8}],
    )
    tree, house = s.tree[0], s.house[0]
    assert tree.crown_base_m == pytest.approx(3.0)  # 0.3 x 10 m
    assert (tree.trunk_radius_m, tree.crown_shape) == (0.3, "ellipsoid")
    assert house.eave_height_m == pytest.approx(4.2)  # 0.6 x 7 m
    assert house.heading_deg == 0.0
    assert s.pole[0].radius_m == 0.15
    assert s.wire[0].from_ == (0.0, 1.0) and s.wire[0].radius_m == 0.01


def test_integers_are_accepted_for_floats_but_nothing_is_coerced():
    assert scenario(flight={"speed_kt": 20}).flight.speed_kt == 20.0
    for bad in ("20", True, float("inf"), float("nan")):
        with pytest.raises(ValidationError) as info:
            scenario(flight={"speed_kt": bad})
        assert error_locs(info.value) == [("flight", "speed_kt")]
    with pytest.raises(ValidationError):
        scenario(sensor={"pixels": 64.0})  # an integer field takes no float


def test_every_problem_is_reported_at_once():
    with pytest.raises(ValidationError) as info:
        scenario(
            flight={"speed_kt": -1},
            tree=[{"at": [0, 0], "height_m": 10, "crown_radius_m": 3, "crown_base_m": 12}],
            sensor={"pixels": 1},
        )
    assert sorted(error_locs(info.value), key=str) == sorted(
        [("flight", "speed_kt"), ("tree", 0, "crown_base_m"), ("sensor", "pixels")], key=str
    )


def test_ranges_accept_a_scalar_as_a_fixed_value_and_refuse_reversed():
    base = {"kind": "tree", "polygon": [[0, 0], [10, 0], [10, 10]], "count": 2}
    r = TreeRegion.model_validate({**base, "height_m": 9, "crown_radius_m": [2, 4]})
    assert r.height_m == (9.0, 9.0) and r.crown_radius_m == (2.0, 4.0)
    assert r.trunk_radius_m == (0.3, 0.3) and r.crown_shape == ("ellipsoid",)
    cone = {"height_m": 9, "crown_radius_m": 2, "crown_shape": "cone"}
    r = TreeRegion.model_validate({**base, **cone})
    assert r.crown_shape == ("cone",)
    with pytest.raises(ValidationError) as info:
        TreeRegion.model_validate({**base, "height_m": [15, 8], "crown_radius_m": 2})
    assert error_locs(info.value) == [("height_m",)]
    with pytest.raises(ValidationError) as info:
        TreeRegion.model_validate({**base, "height_m": [0, 8], "crown_radius_m": 2})
    assert error_locs(info.value) == [("height_m", 0)]  # a size must be > 0


def test_region_area_by_hand():
    # A 60 m x 120 m rectangle: 7200 m^2 = 0.72 ha.
    s = scenario(
        region=[
            {
                "kind": "pole",
                "polygon": [[200, -60], [260, -60], [260, 60], [200, 60]],
                "density_per_ha": 5,
                "height_m": 9,
            }
        ]
    )
    assert s.region[0].area_m2 == pytest.approx(7200.0)
    assert s.region[0].area_ha == pytest.approx(0.72)
    assert s.region[0].count is None and s.region[0].density_per_ha == 5.0


def test_polygon_checks():
    square = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0))
    assert polygon_problem(square) is None
    assert polygon_area_m2(square) == pytest.approx(100.0)  # shoelace, by hand: 10 x 10
    ell = ((0.0, 0.0), (20.0, 0.0), (20.0, 5.0), (5.0, 5.0), (5.0, 20.0), (0.0, 20.0))
    assert polygon_problem(ell) is None  # concave is fine
    assert abs(polygon_area_m2(ell)) == pytest.approx(20 * 5 + 5 * 15)
    bowtie = ((0.0, 0.0), (10.0, 10.0), (10.0, 0.0), (0.0, 10.0))
    assert "cross" in polygon_problem(bowtie)
    closed = (*square, (0.0, 0.0))
    assert "repeats the first vertex" in polygon_problem(closed)
    spike = ((0.0, 0.0), (10.0, 0.0), (20.0, 0.0), (5.0, 0.0), (0.0, 10.0))
    assert polygon_problem(spike) is not None
    flat_triangle = ((0.0, 0.0), (5.0, 0.0), (10.0, 0.0))
    assert "zero area" in polygon_problem(flat_triangle)
    # A vertex touching a non-adjacent edge is a self-intersection too.
    touching = ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (5.0, 0.0), (0.0, 10.0))
    assert polygon_problem(touching) is not None


def test_segments_intersect_cases():
    assert segments_intersect((0, 0), (2, 2), (0, 2), (2, 0))  # an X
    assert not segments_intersect((0, 0), (1, 0), (0, 1), (1, 1))  # parallel
    assert segments_intersect((0, 0), (2, 0), (1, 0), (3, 0))  # collinear overlap
    assert not segments_intersect((0, 0), (1, 0), (2, 0), (3, 0))  # collinear apart
    assert segments_intersect((0, 0), (2, 0), (1, 0), (1, 5))  # T junction


def test_terrain_kinds_carry_only_their_keys():
    s = scenario(terrain={"kind": "hills"})
    assert isinstance(s.terrain, HillsTerrain)
    assert (s.terrain.amplitude_m, s.terrain.wavelength_m) == (8.0, 250.0)
    with pytest.raises(ValidationError) as info:
        scenario(terrain={"kind": "flat", "wavelength_m": 100})
    assert error_locs(info.value) == [("terrain", "flat", "wavelength_m")]


def test_dem_path_is_resolved_relative_to_the_scenario_file(tmp_path):
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "valley.tif").write_bytes(b"")  # existence is all the schema checks
    raw = {**MINIMAL, "terrain": {"kind": "dem", "path": "maps/valley.tif"}}
    s = Scenario.model_validate(raw, context={"base_dir": tmp_path})
    assert s.terrain.path == str((tmp_path / "maps" / "valley.tif").resolve())
    assert s.terrain.origin is None
    with pytest.raises(ValidationError) as info:
        Scenario.model_validate(raw, context={"base_dir": tmp_path / "maps"})
    assert error_locs(info.value) == [("terrain", "dem", "path")]


def test_param_tables_mirror_the_dataclasses():
    s = scenario()
    assert s.sensor_params() == SensorParams()
    assert s.guidance_params() == GuidanceParams()
    assert s.autopilot_params() == AutopilotParams()
    for table, cls in (("sensor", SensorParams), ("guidance", GuidanceParams)):
        model = type(getattr(s, table))
        assert set(model.model_fields) == {f.name for f in dataclasses.fields(cls)}
    s = scenario(sensor={"pixels": 64, "fov_deg": 45}, guidance={"law": "contour-only"})
    assert s.sensor_params() == dataclasses.replace(SensorParams(), pixels=64, fov_deg=45.0)
    assert s.guidance_params().law == "contour-only"


def test_value_checks_name_existing_fields():
    # A field renamed in a params dataclass must be renamed in the checks too.
    for checks, cls in (
        (SENSOR_CHECKS, SensorParams),
        (GUIDANCE_CHECKS, GuidanceParams),
        (AUTOPILOT_CHECKS, AutopilotParams),
    ):
        assert set(checks) <= {f.name for f in dataclasses.fields(cls)}


@pytest.mark.parametrize("law", KNOWN_LAWS)
def test_known_laws_are_accepted(law):
    assert scenario(guidance={"law": law}).guidance.law == law


def test_rates_must_divide_the_base_rate():
    assert scenario(sensor={"rate_hz": 25}, sim={"base_rate_hz": 100}).sensor.rate_hz == 25.0
    with pytest.raises(ValidationError) as info:
        scenario(sensor={"rate_hz": 30})  # 100 / 30 = 3.33 ticks
    assert error_locs(info.value) == [("sensor", "rate_hz")]
    with pytest.raises(ValidationError) as info:
        scenario(autopilot={"fast_rate_hz": 200})  # faster than the plant
    assert error_locs(info.value) == [("autopilot", "fast_rate_hz")]


def test_equality_and_hash_ignore_the_source():
    a, b = scenario(), scenario()
    b._source = "elsewhere.toml"
    assert a == b and hash(a) == hash(b)
    assert a != scenario(seed=1)
    with pytest.raises(ValidationError):
        a.seed = 3  # frozen


def test_unlisted_fields_get_the_rule_of_their_unit_suffix():
    @dataclasses.dataclass(frozen=True)
    class Made:
        rate_hz: float = 5.0
        margin_m: float = 1.0
        offset_m: float = -2.0  # listed below as signed
        label: str = "x"

    model = table_model("made", Made, {"offset_m": {}})
    assert model().model_dump() == {"rate_hz": 5.0, "margin_m": 1.0, "offset_m": -2.0, "label": "x"}
    assert model(offset_m=-9).offset_m == -9.0
    for bad in ({"rate_hz": 0}, {"margin_m": -0.1}, {"label": 3}, {"other": 1}):
        with pytest.raises(ValidationError):
            model(**bad)


def test_autopilot_blend_band_must_be_ordered():
    if "blend_lo_mps" not in {f.name for f in dataclasses.fields(AutopilotParams)}:
        pytest.skip("AutopilotParams has no blend band")
    with pytest.raises(ValidationError) as info:
        scenario(autopilot={"blend_lo_mps": 5, "blend_hi_mps": 4})
    assert error_locs(info.value) == [("autopilot", "blend_lo_mps")]


def test_docs_name_every_key_of_the_hand_written_tables():
    from pathlib import Path

    from noeflight.scenario import schema

    docs = (Path(__file__).parents[1] / "docs" / "scenarios.md").read_text()
    models = [
        schema.Scenario,
        schema.Flight,
        schema.Route,
        schema.FlatTerrain,
        schema.HillsTerrain,
        schema.DemTerrain,
        schema.Tree,
        schema.House,
        schema.Pole,
        schema.Wire,
        schema.TreeRegion,
        schema.HouseRegion,
        schema.PoleRegion,
        schema.Vehicle,
        schema.Sim,
    ]
    keys = {(f.alias or name) for m in models for name, f in m.model_fields.items()}
    missing = sorted(k for k in keys if f"`{k}`" not in docs and f"[{k}]" not in docs)
    assert missing == []


def test_models_built_in_python_resolve_the_same_defaults():
    from noeflight.scenario.schema import Flight, Route

    route = Route(waypoints=((3.0, 4.0), (100.0, 0.0)))
    s = Scenario(name="py", route=route, flight=Flight(speed_kt=20))
    assert s.flight.start == (3.0, 4.0) and s.flight.speed_kt == 20.0
    assert Scenario(name="py", route=route).flight.start == (3.0, 4.0)
    assert s == scenario(
        name="py", route={"waypoints": [[3, 4], [100, 0]]}, flight={"speed_kt": 20}
    )
