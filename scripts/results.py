#!/usr/bin/env python
"""docs/results.md from campaign folders (issue 12, item 6): the evidence, as rates.

    .venv/bin/python scripts/results.py noe-out/fig7-family noe-out/fig8-family ... \\
        --out docs/results.md

For each folder (a `noe campaign` output: its results.parquet and spec.toml's name), one
table of its cases: flights, reached, collided, near miss, contour (each a rate with its
95 % Wilson interval), minimum clearance (median and 5th percentile over flights), mean height
above ground, flight time; then each gate's crossing rate with its interval. The page names
the command and the commit that made it, so it can be made again. Nothing is tuned here: the
folders hold what the campaigns flew.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from noeflight.campaign.report import fmt_rate, gate_table
from noeflight.campaign.rows import RESULTS_FILE, STATUS_OK
from noeflight.campaign.stats import Rate, case_stats

ROOT = Path(__file__).resolve().parent.parent


def _commit() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        )
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "(not a git checkout)"


def _m(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.2f}"


def _upper(r: Rate) -> str:
    return "-" if r.n == 0 else f"{100 * r.interval[1]:.1f} %"


def folder_section(folder: Path) -> list[str]:
    rows = pq.read_table(folder / RESULTS_FILE).to_pylist()
    name = folder.name
    lines = [f"## {name}", "", f"`{folder}`: {len(rows)} flights.", ""]
    lines += [
        "| case | flights | reached | collided (upper 95 %) | near miss | contour | "
        "min clearance m, median / 5 % | mean AGL m | flight time s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    stats = case_stats(rows)
    for g in stats:
        ok = [r for r in rows if r["case_label"] == g.label and r.get("status") == STATUS_OK]
        clr = np.array([r["min_clearance_m"] for r in ok], dtype=float)
        clr = clr[np.isfinite(clr)]
        med = float(np.median(clr)) if clr.size else math.nan
        p5 = float(np.percentile(clr, 5)) if clr.size else math.nan
        ft = float(np.mean([r["flight_time_s"] for r in ok])) if ok else math.nan
        label = g.label.replace("|", "\\|")
        lines.append(
            f"| {label} | {g.flights} | {fmt_rate(g.reached)} | {fmt_rate(g.collided)} "
            f"({_upper(g.collided)}) | {fmt_rate(g.near_miss)} | {fmt_rate(g.contour)} | "
            f"{_m(med)} / {_m(p5)} | {_m(g.mean_agl_m)} | {_m(ft)} |"
        )
    table = gate_table(stats)
    if table:
        lines += ["", *table]
    return [*lines, ""]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("folders", nargs="+", type=Path, help="campaign output folders")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results.md")
    args = ap.parse_args(argv)
    for f in args.folders:
        if not (f / RESULTS_FILE).is_file():
            print(f"{f}: no {RESULTS_FILE}: not a campaign folder", file=sys.stderr)
            return 2
    cmd = "python scripts/results.py " + " ".join(str(f) for f in args.folders)
    lines = [
        "# Results: the paper's behaviours as rates",
        "",
        f"Made by `{cmd}` at commit `{_commit()}` from the campaign folders it names (the "
        "specs are in `examples/campaigns/battery/`). Rates are over the flights that "
        'finished, each with its 95 % Wilson score interval; "collided (upper 95 %)" is the '
        "interval's upper end. Near miss: the body within 1.5 m of the world at least once. "
        "Contour: at least one switch to contour flight. A gate's rate: the flights that "
        "crossed its segment (docs/scenarios.md, `[[gate]]`).",
        "",
    ]
    for f in args.folders:
        lines += folder_section(f)
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
