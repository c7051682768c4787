"""The `noe` command: scenarios, show, check, refusals (exit 2), bugs (exit 1), --version.

Every file in tests/data/bad_scenarios/ has one problem and says in its header which location
the error line must name (``# expect: LOCATION``; a trailing ``*`` accepts a location that
starts with it), with optional ``# set: KEY=VALUE`` overrides and ``# needs: MODULE``.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import noeflight
from noeflight.cli import app
from noeflight.scenario import builtin_names, load_scenario, loads_scenario

BAD_DIR = Path(__file__).parent / "data" / "bad_scenarios"
BAD_FILES = sorted(BAD_DIR.glob("*.toml"))
NOE = Path(sys.executable).with_name("noe")
runner = CliRunner()


def header(path: Path, key: str) -> list[str]:
    prefix = f"# {key}:"
    return [
        line[len(prefix) :].strip()
        for line in path.read_text().splitlines()
        if line.startswith(prefix)
    ]


def located(line: str, expect: str) -> bool:
    """``line`` reads ``FILE: LOCATION: message`` with LOCATION as expected."""
    parts = line.split(": ", 2)
    if len(parts) < 3:
        return False
    if expect.endswith("*"):
        return parts[1].startswith(expect[:-1])
    return parts[1] == expect


def test_there_are_at_least_30_bad_files_each_with_an_expectation():
    assert len(BAD_FILES) >= 30
    for path in BAD_FILES:
        assert len(header(path, "expect")) == 1, path.name


@pytest.mark.parametrize("path", BAD_FILES, ids=lambda p: p.stem)
def test_bad_scenario_is_refused_with_its_key(path):
    for module in header(path, "needs"):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"needs {module} (the world builder), which is not in yet")
    (expect,) = header(path, "expect")
    args = ["check", str(path)]
    for item in header(path, "set"):
        args += ["--set", item]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    lines = result.stderr.splitlines()
    assert len(lines) == 1, lines  # one problem, one line
    assert lines[0].startswith(f"{path}: ")
    assert located(lines[0], expect), lines[0]
    assert "Traceback" not in result.output


def test_three_problems_three_lines(tmp_path):
    path = tmp_path / "three.toml"
    path.write_text(
        'name = "t"\nseed = -1\n[route]\nwaypoints = [[0, 0]]\n[sensor]\npixels = "128"\n'
    )
    result = runner.invoke(app, ["check", str(path), "--set", "flight.speed_kt=0"])
    assert result.exit_code == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 4
    assert sorted(line.split(": ")[1] for line in lines) == [
        "--set flight.speed_kt",
        "route.waypoints",
        "seed",
        "sensor.pixels",
    ]


def test_check_accepts_a_good_scenario_and_overrides():
    result = runner.invoke(app, ["check", "demo", "--set", "flight.speed_kt=20", "--seed", "3"])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("demo.toml: ok: 'demo'")
    assert "seed 3" in result.stdout


def test_scenarios_lists_every_builtin_with_its_description():
    result = runner.invoke(app, ["scenarios"])
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert [line.split()[0] for line in lines] == builtin_names()
    for line, name in zip(lines, builtin_names(), strict=True):
        assert line.endswith(load_scenario(name).description)


@pytest.mark.parametrize("name", builtin_names())
def test_show_prints_toml_that_loads_back_equal(name):
    result = runner.invoke(app, ["scenarios", "show", name])
    assert result.exit_code == 0
    assert loads_scenario(result.stdout) == load_scenario(name)


def test_show_refuses_an_unknown_name():
    result = runner.invoke(app, ["scenarios", "show", "nope"])
    assert result.exit_code == 2
    assert result.stderr.startswith("nope: no built-in scenario of that name")


def test_usage_errors_exit_2():
    assert runner.invoke(app, ["check"]).exit_code == 2  # missing argument
    assert runner.invoke(app, ["check", "demo", "--frobnicate"]).exit_code == 2
    assert runner.invoke(app, ["no-such-command"]).exit_code == 2


def test_a_bug_exits_1_with_its_exception(monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr("noeflight.scenario.load_scenario", broken)
    result = runner.invoke(app, ["check", "demo"])
    assert result.exit_code == 1
    assert isinstance(result.exception, RuntimeError)


def test_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert noeflight.__version__ in result.stdout


# A few runs of the installed console script: the real exit status and stderr, no traceback.
def noe(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(NOE), *args], capture_output=True, text=True, timeout=120)


def test_console_script_refuses_without_traceback():
    bad_toml = BAD_DIR / "bad_toml_syntax.toml"
    bad_set = BAD_DIR / "bad_set_value.toml"
    for args, where in (
        ([str(bad_toml)], "line 5, column 12"),
        ([str(bad_set), "--set", "flight.speed_kt=fast"], "--set flight.speed_kt"),
    ):
        proc = noe("check", *args)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr
        assert proc.stderr.splitlines() == [proc.stderr.splitlines()[0]]
        assert located(proc.stderr.splitlines()[0], where)


def test_console_script_ok_and_version():
    proc = noe("--version")
    assert proc.returncode == 0 and noeflight.__version__ in proc.stdout
    proc = noe("scenarios", "show", "demo")
    assert proc.returncode == 0
    assert loads_scenario(proc.stdout) == load_scenario("demo")
