"""Output paths stay where they are meant to go, and `noe report` refuses a damaged
flight folder with one line naming the file (exit 2, no traceback, nothing overwritten)."""

from __future__ import annotations

import shutil

import pytest
from typer.testing import CliRunner

from noeflight.cli import app
from noeflight.scenario import load_scenario
from noeflight.sim.loop import fly
from noeflight.sim.result import folder_name

runner = CliRunner()


@pytest.mark.parametrize(
    ("name", "folder"),
    [
        ("../../escape", "escape"),
        ("/etc/passwd", "etc_passwd"),
        ("a\x00b", "a_b"),
        ("..", "scenario"),
        ("my scenario (v2)", "my_scenario_v2"),
        ("x" * 300, "x" * 100),
        ("fig6", "fig6"),
    ],
)
def test_the_output_folder_name_is_one_safe_path_component(name, folder):
    assert folder_name(name) == folder


@pytest.fixture(scope="module")
def flight_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("flight")
    fly(load_scenario("fig7", ["flight.max_time_s=0.5"])).save(out)
    return out


def _damaged(flight_dir, tmp_path, damage):
    copy = tmp_path / "f"
    shutil.copytree(flight_dir, copy)
    damage(copy)
    return copy


DAMAGES = {
    "bad summary": (lambda d: (d / "summary.json").write_text('{"a":'), "summary.json: not valid"),
    "summary a list": (lambda d: (d / "summary.json").write_text("[1]"), "not a JSON object"),
    "no events": (
        lambda d: (d / "summary.json").write_text('{"scenario": "x", "events": 3}'),
        "summary.json: key `events` is not a list",
    ),
    "no log": (lambda d: (d / "log.parquet").unlink(), "log.parquet: missing"),
    "truncated log": (
        lambda d: (d / "log.parquet").write_bytes((d / "log.parquet").read_bytes()[:500]),
        "log.parquet: not a readable Parquet file",
    ),
    "no scenario": (lambda d: (d / "scenario.toml").unlink(), "scenario.toml: missing"),
    "bad scenario": (
        lambda d: (d / "scenario.toml").write_text("name = = 1\n"),
        "scenario.toml: line 1, column 8: invalid TOML",
    ),
}


@pytest.mark.parametrize("case", sorted(DAMAGES))
def test_report_refuses_a_damaged_folder_naming_the_file(flight_dir, tmp_path, case):
    damage, words = DAMAGES[case]
    folder = _damaged(flight_dir, tmp_path, damage)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    res = runner.invoke(app, ["report", str(folder)])
    assert res.exit_code == 2, res.output
    (line,) = res.output.strip().splitlines()
    assert line.startswith(str(folder)) and words in line, line
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before  # nothing touched


def test_report_of_a_file_is_refused(tmp_path):
    f = tmp_path / "x.txt"
    f.write_text("x")
    res = runner.invoke(app, ["report", str(f)])
    assert res.exit_code == 2 and "not a folder" in res.output


def test_fly_refuses_an_out_that_is_a_file_before_flying(tmp_path):
    f = tmp_path / "taken"
    f.write_text("keep me")
    res = runner.invoke(app, ["fly", "fig7", "--out", str(f), "--quiet"])
    assert res.exit_code == 2
    assert res.output.strip() == f"--out: {f} is a file, not a folder"
    assert f.read_text() == "keep me"


def test_fly_refuses_an_out_with_a_nul(tmp_path):
    """Refused by the option's own parsing (a usage error, exit 2), before anything is flown."""
    res = runner.invoke(app, ["fly", "fig7", "--out", f"{tmp_path}/a\x00b", "--quiet"])
    assert res.exit_code == 2 and "null byte" in res.output and "Traceback" not in res.output
    assert list(tmp_path.iterdir()) == []


def test_a_scenario_name_cannot_write_outside_noe_out(tmp_path, monkeypatch):
    """name = "../../escape": the flight goes to ./noe-out/escape/, nowhere else."""
    src = tmp_path / "esc.toml"
    text = (
        'name = "../../escape"\n[flight]\nmax_time_s = 0.3\n'
        "[route]\nwaypoints = [[0, 0], [100, 0]]\n"
    )
    src.write_text(text)
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    res = runner.invoke(app, ["fly", str(src), "--quiet"])
    assert res.exit_code == 0, res.output
    assert (work / "noe-out" / "escape" / "summary.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "esc.toml"]
