"""One row per flight, and how the rows reach ``DIR/results.parquet`` without ever corrupting it.

Storage (why this way)
----------------------
Each finished flight is written as its own one-row Parquet file ``DIR/rows/<flight_id>.parquet``:
written under a temporary name in the same folder, then renamed (``os.replace``, atomic on
POSIX). A kill (even SIGKILL) at any moment leaves either the complete row file or none, plus
at worst a ``*.tmp`` file that is ignored and removed on the next start. A row file that cannot
be read back (damaged on disk) is renamed ``*.parquet.corrupt``, named in a message, and its
flight is flown again. The row files are the
truth; ``results.parquet`` is rebuilt from them (in memory) and rewritten the same atomic way
after every flight, so it is always a complete, readable table of the flights finished so far.
An append log was rejected: Parquet cannot be appended to in place, and a JSON-lines log would
need its own torn-record recovery and type inference when read back.
(No ``fsync``: the contract is surviving a killed process, not a power cut.)

Columns
-------
``flight_id`` (a hash of the scenario as written in the spec, the overrides and the seed: the
identity used to skip finished flights), ``case``, ``case_label``, ``flight`` (0..N-1 within the
case), ``seed``, the swept keys as written (``flight.speed_kt``, ``file``), ``status``
(``"ok"`` or ``"failed"``), ``error`` (empty when ok), then every ``summary.json`` field,
flattened: nested tables join with ``_`` (``counts.contour`` -> ``counts_contour``; a count that
a flight never saw is 0), lists become their JSON text (``events`` is the JSON of the event list,
so nothing is lost).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

RESULTS_FILE = "results.parquet"
ROWS_DIR = "rows"
ROW_SUFFIX = ".parquet"
TMP_SUFFIX = ".tmp"
CORRUPT_SUFFIX = ".corrupt"  # an unreadable row file, set aside on resume
COUNTS_PREFIX = "counts_"
STATUS_OK = "ok"
STATUS_FAILED = "failed"
# The columns every row has, before the swept values and the summary.
ID_COLUMNS = ("flight_id", "case", "case_label", "flight", "seed")
STATUS_COLUMNS = ("status", "error")
FLIGHT_ID_CHARS = 16  # 64 bits of sha256: a collision among a campaign's flights is negligible


def flight_id(source_label: str, overrides: tuple[str, ...], seed: int) -> str:
    """Stable identity of a flight: same scenario (as written), overrides and seed -> same id."""
    text = json.dumps([source_label, list(overrides), int(seed)], separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:FLIGHT_ID_CHARS]


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested tables joined with ``_``; lists as JSON text; scalars as they are."""
    out: dict = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, prefix=f"{name}_"))
        elif isinstance(v, list | tuple):
            out[name] = json.dumps(v, separators=(",", ":"))
        else:
            out[name] = v
    return out


def _atomic_write_table(table: pa.Table, path: Path) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=TMP_SUFFIX)
    os.close(fd)
    try:
        pq.write_table(table, tmp)
        # mkstemp makes the file private (0600); give it the mode an ordinary write would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def combine(rows: list[dict]) -> pa.Table:
    """One table from row dicts: columns in first-seen order, sorted by (case, flight).

    Counts a flight never recorded are 0 for flights that finished; other missing values null.
    """
    rows = sorted(rows, key=lambda r: (r["case"], r["flight"]))
    columns: dict[str, None] = {}
    for r in rows:
        for k in r:
            columns.setdefault(k, None)
    filled = []
    for r in rows:
        full = {}
        for c in columns:
            v = r.get(c)
            if v is None and c.startswith(COUNTS_PREFIX) and r.get("status") == STATUS_OK:
                v = 0
            full[c] = v
        filled.append(full)
    if not filled:
        return pa.table({c: pa.array([], pa.null()) for c in ID_COLUMNS + STATUS_COLUMNS})
    return pa.Table.from_pylist(filled)


def _read_row(path: Path) -> dict | None:
    """The one row of a row file, or None when the file is not a readable one-row table."""
    try:
        rows = pq.read_table(path).to_pylist()
    except (pa.ArrowException, OSError, ValueError):
        return None
    return rows[0] if len(rows) == 1 and isinstance(rows[0], dict) else None


class RowStore:
    """The rows of one campaign folder: loads what is there, adds rows atomically."""

    def __init__(self, out_dir: str | Path) -> None:
        self.out_dir = Path(out_dir)
        self.rows_dir = self.out_dir / ROWS_DIR
        self.rows_dir.mkdir(parents=True, exist_ok=True)
        self.results_path = self.out_dir / RESULTS_FILE
        self.rows: dict[str, dict] = {}
        self.set_aside: list[Path] = []  # unreadable row files renamed *.corrupt by _load
        self._load()

    def _load(self) -> None:
        for tmp in self.rows_dir.glob(f"*{TMP_SUFFIX}"):  # torn writes of a killed run
            tmp.unlink(missing_ok=True)
        for tmp in self.out_dir.glob(f"{RESULTS_FILE}*{TMP_SUFFIX}"):
            tmp.unlink(missing_ok=True)
        for f in sorted(self.rows_dir.glob(f"*{ROW_SUFFIX}")):
            row = _read_row(f)
            if row is None or row.get("flight_id") != f.name.removesuffix(ROW_SUFFIX):
                # damaged (a disk error, a hand edit): kept for a look, its flight flown again
                aside = f.with_name(f.name + CORRUPT_SUFFIX)
                os.replace(f, aside)
                self.set_aside.append(aside)
                continue
            self.rows[row["flight_id"]] = row

    def __contains__(self, fid: str) -> bool:
        return fid in self.rows

    def add(self, row: dict, rewrite: bool = True) -> None:
        """Write the row's own file, then (``rewrite``) the combined results.parquet."""
        fid = row["flight_id"]
        _atomic_write_table(pa.Table.from_pylist([row]), self.rows_dir / f"{fid}{ROW_SUFFIX}")
        self.rows[fid] = row
        if rewrite:
            self.write_results()

    def table(self, flight_ids: set[str] | None = None) -> pa.Table:
        rows = self.rows.values()
        if flight_ids is not None:
            rows = [r for r in rows if r["flight_id"] in flight_ids]
        return combine(list(rows))

    def write_results(self, flight_ids: set[str] | None = None) -> pa.Table:
        t = self.table(flight_ids)
        _atomic_write_table(t, self.results_path)
        return t
