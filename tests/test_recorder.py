"""The flight log's Arrow table (sim.recorder.Recorder.to_table)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pyarrow as pa

from noeflight.sim.recorder import NUMERIC_COLUMNS, Recorder


def _reference_table(rec: Recorder) -> pa.Table:
    """What pa.array gives (the way the table was once built)."""
    cols = {c: pa.array(rec.array(c)) for c in rec.columns}
    cols["mode"] = pa.array(list(rec._mode[: rec.n]), type=pa.string()).dictionary_encode()
    return pa.table(cols)


def test_table_is_the_pa_array_table():
    rng = np.random.default_rng(3)
    rec = Recorder(10)
    modes = ["direct", "turn_left", "direct", "hover_turn", "contour", "é-mode", "direct"]
    for k in range(40):  # beyond the capacity: the recorder grows
        values = rng.normal(size=len(NUMERIC_COLUMNS))
        values[rng.random(len(values)) < 0.2] = np.nan
        values[rng.random(len(values)) < 0.05] = -0.0
        rec.append_values(modes[k % len(modes)], rec.index(NUMERIC_COLUMNS), values)
    got, want = rec.to_table(), _reference_table(rec)
    assert got.schema == want.schema
    for c in NUMERIC_COLUMNS:  # NaN stays NaN (not null), bit for bit
        assert got.column(c).null_count == want.column(c).null_count == 0
        assert got.column(c).to_numpy().tobytes() == want.column(c).to_numpy().tobytes()
        assert got.column(c).to_numpy().tobytes() == rec.array(c).tobytes()
    assert got.column("mode").equals(want.column("mode"))
    assert got.column("mode").to_pylist() == [modes[k % len(modes)] for k in range(40)]


def test_empty_table():
    rec = Recorder(4)
    assert rec.to_table().equals(_reference_table(rec))


def test_no_pandas_import():
    """Building the log and writing it does not import pandas (0.3-0.8 s of a `noe fly`)."""
    code = (
        "import sys, tempfile, os\n"
        "import pyarrow.parquet as pq\n"
        "from noeflight.sim.recorder import NUMERIC_COLUMNS, Recorder\n"
        "r = Recorder(4)\n"
        "r.append_values('direct', r.index(NUMERIC_COLUMNS), [1.0] * len(NUMERIC_COLUMNS))\n"
        "d = tempfile.mkdtemp()\n"
        "pq.write_table(r.to_table(), os.path.join(d, 'log.parquet'))\n"
        "print('pandas' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
