"""`noe campaign`: a refused spec exits 2 with one line per problem, no traceback."""

from __future__ import annotations

from typer.testing import CliRunner

from noeflight.cli import app


def test_noe_campaign_refuses_a_bad_spec_with_exit_2(tmp_path):
    spec = tmp_path / "c.toml"
    spec.write_text('base = "no-such-scenario"\nflights_per_case = 0\n')
    r = CliRunner().invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert lines == ["c.toml: flights_per_case: must be at least 1"]
    spec.write_text('base = "no-such-scenario"\n')
    r = CliRunner().invoke(app, ["campaign", str(spec), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2
    assert r.output.strip().splitlines()[0].startswith("c.toml: base: no-such-scenario: ")
    assert "Traceback" not in r.output
