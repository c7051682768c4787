"""The Python API (noeflight.api, docs/api.md) and the loop's seams (noeflight.protocols)."""

from __future__ import annotations

import dataclasses
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import noeflight
from noeflight.api import overrides_list, with_overrides
from noeflight.control.params import AutopilotParams
from noeflight.guidance.guidance import make_guidance
from noeflight.guidance.params import KNOWN_LAWS
from noeflight.protocols import GuidanceLaw, PendingFrame, Plant, RangeSensor
from noeflight.scenario import ScenarioError
from noeflight.scenario.load import load_scenario as load_with_set
from noeflight.sim import loop
from noeflight.sim.result import FlightResult

REPO = Path(__file__).resolve().parent.parent
API_DOC = REPO / "docs" / "api.md"
SRC = Path(noeflight.__file__).resolve().parent.parent


def short(name: str = "demo", **overrides):
    """A scenario flown for a few seconds only."""
    return noeflight.load_scenario(name, **{"flight.max_time_s": 6, **overrides})


# ------------------------------------------------------------------------------ loading
def test_import_noeflight_loads_none_of_the_simulation():
    code = (
        "import sys, noeflight\n"
        "heavy = [m for m in ('numba', 'pydantic', 'pyarrow', 'matplotlib', 'noeflight.api',"
        " 'noeflight.sim.loop') if m in sys.modules]\n"
        "print(heavy)\n"
        "noeflight.load_scenario\n"
        "print('noeflight.api' in sys.modules)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["[]", "True"]


def test_lazy_names_are_the_api_and_unknown_names_raise():
    assert noeflight.load_scenario is noeflight.api.load_scenario
    assert noeflight.fly is noeflight.api.fly
    assert noeflight.FlightResult is FlightResult
    assert noeflight.ScenarioError is ScenarioError
    assert {"fly", "load_scenario", "FlightResult"} <= set(dir(noeflight))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        noeflight.nothing  # noqa: B018


def test_overrides_flatten_nested_tables_in_order():
    pairs = overrides_list(
        {"flight": {"speed_kt": 20, "start": [0, 1]}, "seed": 3, "guidance.law": "vfh"}
    )
    assert pairs == [
        ("flight.speed_kt", 20),
        ("flight.start", [0, 1]),
        ("seed", 3),
        ("guidance.law", "vfh"),
    ]
    assert overrides_list({"guidance": {"params": {"a": {"b": 1}}}}) == [("guidance.params.a.b", 1)]


def test_dotted_and_nested_overrides_are_the_set_option():
    by_set = load_with_set(
        "demo",
        overrides=["flight.speed_kt=20", "region[0].count=5", 'guidance.law="contour-only"'],
        seed=7,
    )
    dotted = noeflight.load_scenario(
        "demo",
        seed=7,
        **{"flight.speed_kt": 20, "region[0].count": 5, "guidance.law": "contour-only"},
    )
    nested = noeflight.load_scenario(
        "demo",
        seed=7,
        flight={"speed_kt": 20},
        guidance={"law": "contour-only"},
        **{"region[0].count": 5},
    )
    assert by_set == dotted == nested
    assert by_set.flight.speed_kt == 20.0 and by_set.region[0].count == 5
    assert with_overrides(noeflight.load_scenario("demo"), seed=7, **{
        "flight.speed_kt": 20, "region[0].count": 5, "guidance.law": "contour-only"
    }) == by_set  # fmt: skip


def test_problems_name_the_scenario_and_the_key():
    with pytest.raises(ScenarioError) as info:
        noeflight.load_scenario("fig7", flight={"speed_kt": "fast"}, nosuch={"key": 1})
    assert info.value.problems == [
        "fig7.toml: --set nosuch.key: unknown key",
        'fig7.toml: --set flight.speed_kt: must be a number (got "fast")',
    ]
    with pytest.raises(ScenarioError, match="no such file or built-in scenario"):
        noeflight.load_scenario("no-such-scenario")


def test_with_overrides_keeps_a_scenario_given_none():
    sc = noeflight.load_scenario("fig6")
    assert with_overrides(sc) is sc
    assert with_overrides(sc, seed=9).seed == 9 and with_overrides(sc, seed=9).source == sc.source


# ------------------------------------------------------------------------------ flying
@pytest.mark.slow
def test_fly_is_the_loop_bit_for_bit_and_the_result_draws(tmp_path):
    sc = short(seed=2)
    via_api = noeflight.fly("demo", seed=2, **{"flight.max_time_s": 6})
    direct = loop.fly(sc)
    assert via_api.log.equals(direct.log)
    assert via_api.events == direct.events
    assert via_api.summary["min_clearance_m"] == direct.summary["min_clearance_m"]
    # an override given to fly() on a loaded scenario is the same as loading it with it
    slower = noeflight.fly(short(), **{"flight.speed_kt": 10, "seed": 2})
    assert slower.summary["scenario"] == "demo"
    assert "speed_kt = 10.0" in slower.scenario_toml and "seed = 2" in slower.scenario_toml

    df = via_api.to_pandas()
    assert list(df.columns) == via_api.log.column_names
    assert len(df) == via_api.log.num_rows
    np.testing.assert_array_equal(df["h_agl_m"].to_numpy(), via_api.column("h_agl_m"))
    assert list(df["mode"].astype(str)) == via_api.log.column("mode").to_pylist()

    import matplotlib.pyplot as plt

    before = plt.get_fignums()
    fig = via_api.plot()
    top, alt = fig.axes[:2]
    assert top.get_title() == "demo: top view (timeout)"
    assert alt.get_title() == "Altitude profile"
    # the map at one scale: its box has the aspect of its limits
    (x0, x1), (y0, y1) = top.get_xlim(), top.get_ylim()
    box = top.get_position()
    w_in, h_in = fig.get_size_inches()
    assert box.height * h_in / (box.width * w_in) == pytest.approx((y1 - y0) / (x1 - x0), 1e-3)
    # the altitude profile draws the flown altitude of the log
    flown = [line for line in alt.get_lines() if line.get_label() == "flown"]
    np.testing.assert_array_equal(flown[0].get_ydata(), via_api.column("h_m"))
    png = io.BytesIO()
    fig.savefig(png, format="png")
    assert png.getvalue()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plt.get_fignums() == before  # no pyplot state: nothing left open
    # a flight folder loaded back draws too (its world built again from its scenario)
    loaded = FlightResult.load(via_api.save(tmp_path / "flight"))
    assert loaded.world is None
    assert [ax.get_title() for ax in loaded.plot().axes[:2]] == [
        top.get_title(),
        "Altitude profile",
    ]


def test_to_pandas_without_pandas_names_what_to_install(monkeypatch):
    result = FlightResult("x", "", None, [], {})  # type: ignore[arg-type]
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas -> ImportError
    with pytest.raises(ImportError, match="needs pandas.*pip install"):
        result.to_pandas()


# ------------------------------------------------------------------------------ the seams
@pytest.fixture(scope="module")
def setup():
    return loop.prepare(short())


def test_the_built_in_parts_satisfy_the_protocols(setup):
    assert isinstance(setup.helicopter, Plant)
    assert isinstance(setup.sensor, RangeSensor)
    assert isinstance(setup.guidance, GuidanceLaw)
    R = np.eye(3)
    pending = setup.sensor.scan_start(setup.x0[:3], R)
    assert isinstance(pending, PendingFrame)
    frame = pending.finish()
    assert frame.points_W.shape[1] == 3 and frame.ranges.shape == (128, 128)
    setup.sensor.settle()
    sc = setup.scenario
    for law in KNOWN_LAWS:
        gp = sc.guidance_params()
        gp = dataclasses.replace(gp, law=law)
        g = make_guidance(
            gp,
            setup.body,
            sc.route.waypoints,
            sc.flight.speed_mps,
            3.0,
            autopilot=AutopilotParams(),
        )
        assert isinstance(g, GuidanceLaw), law


def test_the_other_plant_and_sensors_satisfy_them_too(setup):
    from noeflight.sensing.true_map import TrueMapSensor

    assert isinstance(TrueMapSensor(setup.world, setup.database), RangeSensor)
    if importlib_available("jsbsim"):
        from noeflight.vehicle.jsbsim_plant import JSBSimOptions, JSBSimPlant

        assert isinstance(JSBSimPlant.bare(JSBSimOptions()), Plant)
    if importlib_available("gymnasium"):
        from noeflight.gym.law import CommandLaw
        from noeflight.gym.params import NoeEnvParams

        sc = setup.scenario
        law = CommandLaw(NoeEnvParams(), sc.guidance_params(), setup.body,
                         sc.route.waypoints, sc.flight.speed_mps, 3.0)  # fmt: skip
        assert isinstance(law, GuidanceLaw)


def test_what_lacks_a_method_is_not_one():
    class OnlyUpdate:
        def update(self, p_W, v_W, psi_rad, database):
            return None

    class NoParams:  # a plant without its model
        def reset(self, x0): ...
        def step(self, stick, dt): ...
        def derivatives(self, x, stick): ...

        x = None

    assert not isinstance(OnlyUpdate(), GuidanceLaw)
    assert not isinstance(NoParams(), Plant)
    assert not isinstance(object(), RangeSensor)


def importlib_available(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


# ------------------------------------------------------------------------------ docs/api.md
def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.S | re.M)


def test_the_doc_has_examples_and_the_readme_points_to_it():
    assert len(python_blocks(API_DOC.read_text())) >= 6
    assert "docs/api.md" in (REPO / "README.md").read_text()


@pytest.mark.slow
def test_every_example_of_the_doc_runs(tmp_path, monkeypatch, capsys):
    """Each ```python block of docs/api.md, in order, in one namespace, from a folder that
    holds the repository's examples/ (as its top folder does), so nothing is written there."""
    (tmp_path / "examples").symlink_to(REPO / "examples")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))  # the doc's sys.path.insert is undone
    namespace: dict = {"__name__": "api_doc"}
    for i, block in enumerate(python_blocks(API_DOC.read_text())):
        code = compile(block, f"docs/api.md block {i + 1}", "exec")
        exec(code, namespace)  # noqa: S102
    assert (tmp_path / "demo-flight.png").is_file()
    assert (tmp_path / "demo-flight" / "summary.json").is_file()
    assert namespace["law_result"].summary["outcome"] == "reached"
    assert "timeout" in capsys.readouterr().out
