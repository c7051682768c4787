"""`noe fly` and `noe report` end to end through the command line (cli.md)."""

from __future__ import annotations

import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from noeflight.cli import app

SCENARIO = """
name = "short-hop"
description = "A 160 m hop past one tree, for the CLI tests."
seed = 3

[flight]
speed_kt = 15
clearance_ft = 10
max_time_s = 60

[route]
waypoints = [[0, 0], [160, 0]]
goal_radius_m = 10

[[tree]]
at = [90, 4]
height_m = 11
crown_radius_m = 3
"""

SPEC_FILES = ("summary.json", "log.parquet", "topview.png", "report.html")


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    scen = d / "hop.toml"
    scen.write_text(SCENARIO)
    out = d / "out"
    r = CliRunner().invoke(
        app, ["fly", str(scen), "--out", str(out), "--snapshots", "3,8.5", "--quiet"]
    )
    return scen, out, r


@pytest.mark.slow
def test_fly_writes_the_spec_outputs(flown):
    _, out, r = flown
    assert r.exit_code == 0, r.output
    for name in SPEC_FILES:
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "short-hop"
    assert summary["outcome"] == "reached"
    log = pq.read_table(out / "log.parquet")
    assert log.num_rows > 100
    assert {"t_s", "north_m", "east_m", "h_m", "h_agl_m", "speed_mps", "mode"} <= set(
        log.column_names
    )
    # the snapshots asked for: one PNG each
    assert sorted(p.name for p in out.glob("snapshot_*.png")) == [
        "snapshot_003.0s.png",
        "snapshot_008.5s.png",
    ]


@pytest.mark.slow
def test_report_makes_the_same_report_again_from_the_folder(flown):
    _, out, _ = flown
    before = (out / "report.html").read_bytes()
    (out / "report.html").unlink()
    r = CliRunner().invoke(app, ["report", str(out)])
    assert r.exit_code == 0, r.output
    assert (out / "report.html").read_bytes() == before


@pytest.mark.slow
def test_refused_input_exits_2_and_leaves_the_folder_alone(flown):
    scen, out, _ = flown
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    cases = [
        (["fly", str(scen), "--out", str(out), "--set", "flight.speed_kt=-3"], "speed_kt"),
        (["fly", str(scen), "--out", str(out), "--snapshots", "3,soon"], "--snapshots"),
        (["fly", str(scen.parent / "missing.toml"), "--out", str(out)], "missing.toml"),
        (["report", str(scen.parent)], "summary.json"),
    ]
    for args, key in cases:
        p = subprocess.run(
            [sys.executable, "-m", "noeflight.cli", *args], capture_output=True, text=True
        )
        assert p.returncode == 2, (args, p.stderr)
        assert "Traceback" not in p.stderr
        assert key in p.stderr, (args, p.stderr)
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before


def test_fly_default_is_fig6():
    from noeflight.cli import DEFAULT_SCENARIO
    from noeflight.scenario import builtin_names

    assert DEFAULT_SCENARIO == "fig6" and "fig6" in builtin_names()
