"""Loading scenarios: error lines, overrides, built-ins, and the TOML round trip."""

from __future__ import annotations

import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from noeflight.scenario import (
    ScenarioError,
    builtin_descriptions,
    builtin_names,
    builtin_path,
    dump_scenario,
    load_scenario,
    loads_scenario,
    parse_override,
    scenario_from_dict,
)
from noeflight.scenario.load import format_loc, parse_key, parse_value

MINIMAL = 'name = "m"\n[route]\nwaypoints = [[0, 0], [100, 0]]\n'

EVERYTHING = """
name = "everything"
description = "one of each"
seed = 7
[flight]
speed_kt = 12.5
clearance_ft = 15
start = [-3, 4]
heading_deg = 10
max_time_s = 400
[route]
waypoints = [[0, 0], [400, 0], [700, 250]]
goal_radius_m = 20
[terrain]
kind = "hills"
elevation_m = 2
amplitude_m = 8
wavelength_m = 250
prior_posting_m = 30
[[tree]]
at = [120, 5]
height_m = 12
crown_radius_m = 3
crown_shape = "cone"
crown_base_m = 2.5
[[house]]
at = [300, -40]
size_m = [12, 8]
height_m = 7
heading_deg = 30
[[pole]]
at = [350, 20]
height_m = 10
[[wire]]
from = [350, 20]
to = [350, 80]
height_m = 9.5
[[region]]
kind = "tree"
polygon = [[200, -60], [260, -60], [260, 60], [200, 60]]
density_per_ha = 30
height_m = [8, 15]
crown_radius_m = [2, 4]
crown_shape = ["cone", "ellipsoid"]
min_spacing_m = 6
[[region]]
kind = "house"
polygon = [[500, 0], [560, 0], [530, 60]]
count = 2
height_m = 6
length_m = [8, 12]
width_m = [6, 8]
[[region]]
kind = "pole"
polygon = [[600, 0], [660, 0], [630, 60]]
count = 3
height_m = [8, 11]
[sensor]
pixels = 64
[guidance]
law = "contour-only"
[autopilot]
tau_v_s = 3
[vehicle]
model = "generic"
[sim]
base_rate_hz = 200
log_rate_hz = 10
"""


def problems_of(fn, *args, **kwargs) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        fn(*args, **kwargs)
    return info.value.problems


def test_spec_example_is_accepted():
    # The example of docs/spec/scenario.md, every key as written there.
    s = loads_scenario(EVERYTHING)
    assert s.name == "everything" and s.seed == 7
    assert s.flight.start == (-3.0, 4.0) and s.flight.heading_deg == 10.0
    assert s.route.waypoints[2] == (700.0, 250.0)
    assert [r.kind for r in s.region] == ["tree", "house", "pole"]
    assert s.region[0].crown_shape == ("cone", "ellipsoid")
    assert s.region[1].heading_deg == (0.0, 360.0)  # random houses face any way
    assert s.sensor.pixels == 64 and s.autopilot.tau_v_s == 3.0


def test_a_file_with_three_problems_gives_three_lines(tmp_path):
    path = tmp_path / "three.toml"
    path.write_text(
        'name = "t"\n[flight]\nspeed_kt = -2\n[route]\nwaypoints = [[0, 0], [9, 0]]\n'
        "goal_radius = 3\n[[tree]]\nat = [1, 1]\nheight_m = 10\ncrown_radius_m = 0\n"
    )
    lines = problems_of(load_scenario, path)
    assert len(lines) == 3
    assert sorted(lines) == sorted(
        [
            f"{path}: flight.speed_kt: must be greater than 0 (got -2)",
            f"{path}: route.goal_radius: unknown key (did you mean 'goal_radius_m'?)",
            f"{path}: tree[0].crown_radius_m: must be greater than or equal to 0.001 (got 0)",
        ]
    )


def test_toml_syntax_error_names_the_line():
    (line,) = problems_of(loads_scenario, 'name = "x"\n\n[route\n', source="f.toml")
    assert line.startswith("f.toml: line 3, column ") and "invalid TOML" in line


def test_locations_are_zero_indexed_in_file_order():
    text = MINIMAL + "".join(
        f"[[tree]]\nat = [{10 * i}, 0]\nheight_m = {h}\ncrown_radius_m = 2\n"
        for i, h in enumerate([5, 6, -1])
    )
    (line,) = problems_of(loads_scenario, text, source="s.toml")
    assert line.startswith("s.toml: tree[2].height_m: ")


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("20", 20),
        ("20.5", 20.5),
        ("hills", "hills"),
        ('"20"', "20"),
        ("true", True),
        ("[1, 2]", [1, 2]),
        ("{ kind = 'flat' }", {"kind": "flat"}),
        ("two words", "two words"),
    ],
)
def test_override_values_are_toml_or_a_bare_string(text, value):
    assert parse_value(text) == value
    assert parse_override(f"a.b={text}") == ("a.b", value)


def test_keys_parse_and_format_back():
    assert parse_key("region[0].density_per_ha") == ("region", 0, "density_per_ha")
    assert format_loc(("tree", 3, "height_m")) == "tree[3].height_m"
    assert format_loc(parse_key("route.waypoints[1]")) == "route.waypoints[1]"
    for bad in ("", "a..b", "a[x]", "a[-1]", "1a", "a.b="):
        with pytest.raises(ValueError):
            parse_key(bad)


def test_overrides_apply_before_validation():
    s = loads_scenario(
        EVERYTHING,
        overrides=[
            "flight.speed_kt=20",
            "region[0].density_per_ha=10",
            "terrain={ kind = 'flat', elevation_m = 3 }",  # a whole table
            "sensor.noise_m=0.5",
            "flight.speed_kt=22",  # the last one wins
            ("route.waypoints", [[0, 0], [50, 50]]),  # a pair, as a campaign sweep gives it
        ],
    )
    assert s.flight.speed_kt == 22.0
    assert s.region[0].density_per_ha == 10.0
    assert s.terrain.kind == "flat" and s.terrain.elevation_m == 3.0
    assert s.sensor.noise_m == 0.5
    assert s.route.waypoints == ((0.0, 0.0), (50.0, 50.0))
    # A table the file does not have is created.
    assert loads_scenario(MINIMAL, overrides=["guidance.law=vfh"]).guidance.law == "vfh"
    assert loads_scenario(MINIMAL, overrides=["terrain.kind=hills"]).terrain.amplitude_m == 8.0


def test_overridden_kind_is_validated_with_the_files_other_keys():
    # The file's hills keys stay when only the kind is overridden: the same validation refuses.
    lines = problems_of(
        loads_scenario, EVERYTHING, source="e.toml", overrides=["terrain.kind=flat"]
    )
    assert sorted(lines) == [
        "e.toml: terrain.amplitude_m: not a key of kind = 'flat' (only of kind = 'hills')",
        "e.toml: terrain.wavelength_m: not a key of kind = 'flat' (only of kind = 'hills')",
    ]


def test_override_problems_are_located_at_the_option():
    lines = problems_of(
        loads_scenario,
        MINIMAL,
        source="m.toml",
        overrides=[
            "flight.speed_kt=fast",
            "flight.sped_kt=3",
            "tree[0].height_m=3",
            "nonsense",
            "terrain.kind=hills",
            "terrain.path=x.tif",  # a key of dem terrain, set for hills
        ],
        seed=-1,
    )
    assert sorted(lines) == sorted(
        [
            "m.toml: --set flight.sped_kt: unknown key (did you mean 'speed_kt'?)",
            "m.toml: --set tree[0].height_m: no tree[0]: the scenario has none (indexed from 0)",
            "m.toml: --set nonsense: expected KEY=VALUE, e.g. flight.speed_kt=20",
            'm.toml: --set flight.speed_kt: must be a number (got "fast")',
            "m.toml: --set terrain.path: not a key of kind = 'hills' (only of kind = 'dem')",
            "m.toml: --seed: must be greater than or equal to 0 (got -1)",
        ]
    )


def test_seed_argument_replaces_the_files_seed():
    assert loads_scenario(EVERYTHING).seed == 7
    assert loads_scenario(EVERYTHING, seed=11).seed == 11


def test_dict_input_is_not_modified():
    raw = tomllib.loads(MINIMAL)
    before = repr(raw)
    scenario_from_dict(raw, overrides=["flight.speed_kt=30"])
    assert repr(raw) == before


def test_unknown_name_or_missing_file():
    (line,) = problems_of(load_scenario, "no-such-scenario")
    assert line.startswith("no-such-scenario: no such file or built-in scenario (built-ins: ")
    (line,) = problems_of(load_scenario, "missing/dir/x.toml")
    assert line == "missing/dir/x.toml: no such file or built-in scenario"


def test_builtins_are_registered_and_valid():
    names = builtin_names()
    assert "demo" in names
    descriptions = builtin_descriptions()
    assert set(descriptions) == set(names)
    for name in names:
        assert builtin_path(name).name == f"{name}.toml"
        s = load_scenario(name)
        assert s.description == descriptions[name] and s.description
        assert s.source == f"{name}.toml"
    (line,) = problems_of(builtin_path, "nope")
    assert line.startswith("nope: no built-in scenario of that name")


def test_demo_is_the_scene_it_says():
    s = load_scenario("demo")
    assert s.terrain.kind == "hills"
    assert len(s.route.waypoints) == 4  # three legs
    assert s.route.length_m() == pytest.approx(350 + (250**2 + 200**2) ** 0.5 + 300)
    assert len(s.tree) >= 3 and len(s.house) >= 1 and len(s.pole) == 2 and len(s.wire) == 1
    assert [r.kind for r in s.region] == ["tree"]


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_round_trip(name):
    s = load_scenario(name)
    again = loads_scenario(dump_scenario(s))
    assert again == s
    assert dump_scenario(again) == dump_scenario(s)


def test_round_trip_of_everything_and_of_a_dem(tmp_path):
    s = loads_scenario(EVERYTHING)
    assert loads_scenario(dump_scenario(s)) == s
    (tmp_path / "v.tif").write_bytes(b"")
    dem = loads_scenario(
        MINIMAL + '[terrain]\nkind = "dem"\npath = "v.tif"\norigin = [37.4, -122.1]\n',
        base_dir=tmp_path,
    )
    text = dump_scenario(dem)
    assert loads_scenario(text, base_dir="/") == dem  # the path is written resolved


def test_dump_makes_defaults_explicit():
    raw = tomllib.loads(dump_scenario(loads_scenario(MINIMAL)))
    assert raw["flight"]["speed_kt"] == 15.0 and raw["flight"]["start"] == [0.0, 0.0]
    assert raw["sensor"]["pixels"] == 128 and raw["guidance"]["law"] == "paper"
    assert "heading_deg" not in raw["flight"]  # unset optional keys stay out (TOML has no null)
    assert "tree" not in raw


@settings(max_examples=40, deadline=None)
@given(
    speed=st.floats(0.01, 60, allow_nan=False),  # within flight.speed_kt's range
    n=st.floats(-1e4, 1e4, allow_nan=False),
    e=st.floats(-1e4, 1e4, allow_nan=False),
    h=st.floats(0.1, 60, allow_nan=False),
    description=st.text(max_size=30),
)
def test_round_trip_is_exact_for_any_floats_and_text(speed, n, e, h, description):
    raw = tomllib.loads(MINIMAL)
    raw["description"] = description
    raw["flight"] = {"speed_kt": speed}
    raw["tree"] = [{"at": [n, e], "height_m": h, "crown_radius_m": 1.0, "trunk_radius_m": 0.2}]
    s = scenario_from_dict(raw)
    assert loads_scenario(dump_scenario(s)) == s
