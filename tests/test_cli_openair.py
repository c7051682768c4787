"""`noe openair` flies the autopilot's open-air demonstration and writes its time history."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
from typer.testing import CliRunner

from noeflight.cli import app


def test_noe_openair_writes_a_time_history_that_follows_the_climb(tmp_path):
    r = CliRunner().invoke(app, ["openair", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    table = pq.read_table(tmp_path / "openair.parquet")
    for col in ("t_s", "north_m", "east_m", "h_m", "speed_mps"):
        assert col in table.column_names
    t = table.column("t_s").to_numpy()
    h = table.column("h_m").to_numpy()
    assert np.all(np.diff(t) > 0)
    assert np.all(np.isfinite(h))
    # the demonstration climbs 10 m and ends in a hover
    assert h.max() - h[0] > 9.5
    assert table.column("speed_mps").to_numpy()[-1] < 0.5
