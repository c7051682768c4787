"""A user's own guidance law, named by import path (guidance.law = "module:Class"), with its
own [guidance.params] validated by the class's Params; examples/laws/ flies one."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

import noeflight
from noeflight.cli import app
from noeflight.control.params import AutopilotParams
from noeflight.guidance.guidance import LawError, make_guidance, plugin_law
from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.safe_speed import safe_speed
from noeflight.protocols import GuidanceLaw, LawSetup
from noeflight.scenario import ScenarioError, dump_scenario, load_scenario, loads_scenario
from noeflight.sim.loop import NEAR_MISS_M, fly
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import generic_helicopter

REPO = Path(__file__).resolve().parent.parent
LAWS = REPO / "examples" / "laws"
EXAMPLE = LAWS / "terrain_hold.toml"
runner = CliRunner()

# Modules a test imports by path, written once into a folder put on sys.path.
MODULES = {
    "noe_test_laws": '''
        import math
        from dataclasses import dataclass

        from noeflight.control.command import PathCommand
        from noeflight.guidance.guidance import GuidanceOutput


        class NoUpdate:
            def reset(self):
                pass


        @dataclass
        class LooseParams:  # not frozen
            gain: float = 1.0


        class LooseLaw:
            Params = LooseParams

            def __init__(self, setup):
                pass

            def reset(self):
                pass

            def update(self, p_W, v_W, psi_rad, database):
                raise AssertionError("never flown")


        class Reckless:
            """Straight at the last waypoint at the nominal speed, holding the height it
            starts at: no avoidance and no slowing of its own."""

            def __init__(self, setup):
                self.setup = setup
                self.reset()

            def reset(self):
                self.r_zd = None

            def update(self, p_W, v_W, psi_rad, database):
                if self.r_zd is None:
                    self.r_zd = float(p_W[2])
                goal = self.setup.route[-1]
                cmd = PathCommand(goal, self.setup.speed_mps, 0.0, self.r_zd)
                return GuidanceOutput(cmd, "direct", goal, goal, self.setup.speed_mps,
                                      -self.r_zd, ())
    ''',
    "noe_test_broken_law": 'raise RuntimeError("boom at import")\n',
    "noe_test_law_needs_a_package": "import noe_no_such_dependency\n",
}


@pytest.fixture(scope="module", autouse=True)
def importable(tmp_path_factory):
    """examples/laws/ and the test modules on sys.path (as PYTHONPATH would put them)."""
    folder = tmp_path_factory.mktemp("laws")
    for name, text in MODULES.items():
        (folder / f"{name}.py").write_text(textwrap.dedent(text))
    saved = list(sys.path)
    sys.path[:0] = [str(LAWS), str(folder)]
    yield
    sys.path[:] = saved


def check(*args: str):
    """``noe check ARGS``: (exit status, stderr lines)."""
    result = runner.invoke(app, ["check", *args])
    assert "Traceback" not in result.output
    return result.exit_code, result.stderr.splitlines()


def example_with(tmp_path: Path, params_table: str) -> Path:
    """The example scenario with its [guidance.params] table replaced."""
    text = EXAMPLE.read_text()
    head = text[: text.index("[guidance.params]")]
    path = tmp_path / "law.toml"
    path.write_text(head + params_table)
    return path


# ------------------------------------------------------------------------------ loading
def test_the_example_scenario_names_its_law_and_params():
    from terrain_hold import TerrainHold, TerrainHoldParams

    sc = load_scenario(str(EXAMPLE))
    gp = sc.guidance_params()
    assert gp.law == "terrain_hold:TerrainHold"
    assert gp.params == TerrainHoldParams(height_m=5.0, lookahead_s=5.0)
    assert plugin_law(gp.law) is TerrainHold
    # written back with every parameter explicit, it loads back the same (and hashes)
    text = dump_scenario(sc)
    assert "[guidance.params]\nheight_m = 5.0\nlookahead_s = 5.0\nstop_clearance_m = 1.0" in text
    assert loads_scenario(text) == sc and hash(loads_scenario(text)) == hash(sc)
    # without the table: the dataclass's defaults
    bare = EXAMPLE.read_text().split("[guidance.params]")[0]
    assert loads_scenario(bare).guidance_params().params == TerrainHoldParams()
    assert check(str(EXAMPLE))[0] == 0


BAD_PARAMS = [
    ("height = 5.0", "guidance.params.height", "unknown key"),
    ('height_m = "high"', "guidance.params.height_m", 'must be a number (got "high")'),
    ("height_m = -2.0", "guidance.params.height_m", "must be greater than or equal to 0"),
    ("height_m = 0.0", "guidance.params", "height_m must be above 0 (got 0)"),
    ("lookahead_s = 900", "guidance.params.lookahead_s", "must be less than or equal to 600"),
]


@pytest.mark.parametrize(
    ("table", "where", "why"), BAD_PARAMS, ids=[b[1] + b[0] for b in BAD_PARAMS]
)
def test_bad_params_are_refused_naming_the_file_and_key(tmp_path, table, where, why):
    path = example_with(tmp_path, f"[guidance.params]\n{table}\n")
    status, lines = check(str(path))
    assert status == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{path}: {where}: {why}"), lines[0]


def test_params_that_are_not_a_table_and_set_overrides(tmp_path):
    path = example_with(tmp_path, "")
    path.write_text(path.read_text().replace('law = "terrain', 'params = 3\nlaw = "terrain'))
    assert check(str(path)) == (2, [f"{path}: guidance.params: must be a table (got 3)"])
    status, lines = check(str(EXAMPLE), "--set", "guidance.params.height_m=oops")
    assert status == 2
    assert lines == [f'{EXAMPLE}: --set guidance.params.height_m: must be a number (got "oops")']
    assert check(str(EXAMPLE), "--set", "guidance.params.height_m=7")[0] == 0


def test_the_command_line_with_the_folder_on_pythonpath_or_not():
    """The documented command: the law imports from PYTHONPATH; without it, one line."""
    src = str(Path(noeflight.__file__).resolve().parent.parent)

    def noe_check(*path: str) -> subprocess.CompletedProcess[str]:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([*path, src])}
        return subprocess.run(
            [sys.executable, "-m", "noeflight.cli", "check", str(EXAMPLE)],
            capture_output=True, text=True, env=env, timeout=300,
        )  # fmt: skip

    ok = noe_check(str(LAWS))
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.startswith(f"{EXAMPLE}: ok: 'terrain-hold'")
    refused = noe_check()
    assert refused.returncode == 2
    assert refused.stderr.splitlines() == [
        f"{EXAMPLE}: guidance.law: cannot import 'terrain_hold' (No module named "
        "'terrain_hold'): is its folder on PYTHONPATH?"
    ]


def test_a_built_in_law_takes_no_params_table():
    status, lines = check("fig7", "--set", "guidance.params.gain=2")
    assert status == 2
    assert lines == [
        "fig7.toml: --set guidance.params.gain: unknown key: the law 'paper' has no "
        "parameters of its own"
    ]


BAD_LAWS = [
    ("not a law", "must be one of 'paper', 'contour-only', 'vfh' or an import path"),
    ("noe_no_such_module.sub:Law", "cannot import 'noe_no_such_module.sub'"),
    ("terrain_hold:Nope", "module 'terrain_hold' has no 'Nope'"),
    ("noe_test_laws:NoUpdate", "'noe_test_laws:NoUpdate' is not a guidance law"),
    ("noe_test_laws:math", "'noe_test_laws:math' is not a guidance law"),
    ("noe_test_laws:LooseLaw", "noe_test_laws:LooseLaw.Params must be a frozen dataclass"),
    ("noe_test_broken_law:Law", "importing 'noe_test_broken_law' failed: RuntimeError: boom"),
    (
        "noe_test_law_needs_a_package:Law",
        "importing 'noe_test_law_needs_a_package' failed: ModuleNotFoundError: "
        "No module named 'noe_no_such_dependency'",
    ),
]


@pytest.mark.parametrize(("law", "why"), BAD_LAWS, ids=[b[0] for b in BAD_LAWS])
def test_a_law_that_cannot_be_used_is_one_line(tmp_path, law, why):
    path = example_with(tmp_path, "")
    path.write_text(path.read_text().replace("terrain_hold:TerrainHold", law))
    status, lines = check(str(path))
    assert status == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{path}: guidance.law: {why}"), lines[0]
    with pytest.raises(ScenarioError):
        load_scenario(str(path))


def test_every_unusable_law_raises_law_error():
    for law, why in BAD_LAWS:
        with pytest.raises(LawError) as info:
            plugin_law(law)
        assert str(info.value).startswith(why) and "\n" not in str(info.value)


# ------------------------------------------------------------------------------ building
BODY = body_shape(generic_helicopter())


def build(law: str = "terrain_hold:TerrainHold", params=None, route=((0, 0), (400, 0))):
    gp = GuidanceParams(law=law, params=params)
    return make_guidance(gp, BODY, route, 7.72, 3.048, autopilot=AutopilotParams())


def test_make_guidance_builds_the_law_from_its_setup():
    from terrain_hold import TerrainHoldParams

    law = build(route=[[0, 0], [400.0, 0]])
    assert isinstance(law, GuidanceLaw)
    s = law.setup
    assert isinstance(s, LawSetup)
    assert s.params == TerrainHoldParams()  # None: the class's defaults
    assert s.route == ((0.0, 0.0), (400.0, 0.0)) and s.speed_mps == 7.72
    assert s.guidance.law == "terrain_hold:TerrainHold" and s.body is BODY
    assert build(params=TerrainHoldParams(height_m=9.0)).setup.params.height_m == 9.0


def database(block_h: float = 0.0, north=(30.0, 50.0)):
    """A 700 m database of flat ground at 0 with a block ``block_h`` high across the route
    between ``north`` (m); the helicopter at the origin, in the centre."""
    cell = 2.0
    heights = np.zeros((350, 350), dtype=np.float32)
    n = -350.0 + (np.arange(350) + 0.5) * cell  # cell centres
    rows = (n >= north[0]) & (n <= north[1])
    heights[rows, :] = block_h
    return SimpleNamespace(heights=heights, origin_ne=(-350.0, -350.0), cell_m=cell)


def test_terrain_hold_holds_its_height_and_slows_for_what_it_cannot_clear():
    law = build()
    skid = BODY.skid_below_cg_m
    v = np.array([7.72, 0.0, 0.0])
    low = np.array([0.0, 0.0, -(3.048 + skid)])  # skids at the nominal clearance
    # flat ground: 5 m above it, at the nominal speed, "direct"
    out = law.update(low, v, 0.0, database())
    assert out.h_cmd_m == pytest.approx(5.0 + skid) and out.command.r_zd_m == -out.h_cmd_m
    assert out.command.speed_mps == 7.72 and out.mode == "direct"
    assert out.events[0][0] == "direct" and out.command.end_ne[1] == 0.0
    # a 12 m block 30 m ahead: hold 5 m above it; at 3 m it blocks the way, so the speed is
    # the stopping model's for the room up to where the footprint first reaches it
    out = law.update(low, v, 0.0, database(12.0))
    assert out.h_cmd_m == pytest.approx(12.0 + 5.0 + skid) and out.mode == "contour"
    reach = BODY.half_width_m  # the footprint's radius (widened by one sample step below)
    gp = GuidanceParams()
    fastest = safe_speed(30.0 - reach, 7.72, gp.stop_decel_mps2, gp.stop_reaction_s, 5.0)
    slowest = safe_speed(30.0 - reach - 2.0, 7.72, gp.stop_decel_mps2, gp.stop_reaction_s, 5.0)
    assert slowest <= out.command.speed_mps <= fastest < 7.72
    assert out.events[0][0] == "contour"
    # already above it by more than stop_clearance_m: nothing blocks, the nominal speed
    high = np.array([0.0, 0.0, -(13.5 + skid)])
    out = law.update(high, v, 0.0, database(12.0))
    assert out.command.speed_mps == 7.72 and out.events == ()  # still "contour": no event
    law.reset()
    assert law.update(high, v, 0.0, database(12.0)).events[0][0] == "contour"


# ------------------------------------------------------------------------------ flying
@pytest.mark.slow
def test_the_example_law_flies_over_the_wood_safely():
    sc = load_scenario(str(EXAMPLE))
    result = fly(sc)
    s = result.summary
    assert s["outcome"] == "reached", s["outcome_message"]
    assert s["near_misses"] == 0 and s["min_clearance_m"] > NEAR_MISS_M
    assert s["counts"]["contour"] >= 1  # it climbed over the wood: no way round it
    n, skid_agl = result.column("north_m"), result.column("skid_agl_m")
    over = (n > 160.0) & (n < 200.0)  # the wood
    tallest = sc.region[0].height_m[1]  # no tree of the region is taller
    assert np.nanmin(skid_agl[over]) > tallest  # above every crown all the way across
    assert np.nanmax(np.abs(result.column("east_m"))) < 2.0  # a straight line


WALL = """
name = "wall"
seed = 1
[flight]
max_time_s = 30
[route]
waypoints = [[0, 0], [200, 0]]
[[house]]
at = [60, 0]
size_m = [10, 60]
height_m = 20
heading_deg = 0
[guidance]
law = "noe_test_laws:Reckless"
"""


@pytest.mark.slow
def test_a_users_law_goes_through_the_same_safety_layer():
    """A law that flies at a wall at full speed: the safety layer stops it in seen space
    (every law goes through it); with the layer off it hits the wall."""
    safe = fly(loads_scenario(WALL, "wall.toml"))
    assert safe.summary["outcome"] == "timeout", safe.summary["outcome_message"]
    assert safe.summary["min_clearance_m"] > 0.0
    assert np.nanmax(safe.column("north_m")) < 55.0 - BODY.rotor_radius_m
    off = loads_scenario(WALL, "wall.toml", overrides=["guidance.safety_layer=false"])
    crash = fly(off)
    assert crash.summary["outcome"] == "collided"
    assert math.isclose(crash.column("speed_mps")[0], 7.72, rel_tol=0.01)
