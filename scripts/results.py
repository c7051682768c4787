#!/usr/bin/env python
"""docs/results.md from campaign folders: the evidence, as rates.

    .venv/bin/python scripts/results.py noe-out/fig7-family noe-out/fig8-family ... \\
        --out docs/results.md

For each folder (a `noe campaign` output: its results.parquet and spec.toml's name), one
table of its cases: flights, reached, collided, near miss, contour, hover-turn (each a rate
with its 95 % Wilson interval), minimum clearance (median and 5th percentile over flights),
mean height above ground (exposure), flight time, path length over the route's, largest bank
and pitch, RMS jerk (ride; medians over flights); then each gate's crossing rate with its
interval. A folder that sweeps a random region's density and the speed (the forest battery)
also gets, per law, grids of success and exposure over spacing x speed, as tables and as one
PNG heat map per law (written beside the page, in ``results/``). The page names the command
and the commit that made it, so it can be made again. Nothing is tuned here: the folders hold
what the campaigns flew.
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
from noeflight.campaign.stats import Rate, case_stats, group_stats
from noeflight.scenario.families import ROTOR_RADIUS_M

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


def _median(rows: list[dict], key: str, scale=None) -> float:
    v = np.array([r.get(key, math.nan) for r in rows], dtype=float)
    if scale is not None:
        v = v * scale
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else math.nan


def _clearance_and_time(ok: list[dict]) -> tuple[float, float, float]:
    """Over the finished flights: the least clearance's median and 5th percentile, and the
    mean flight time."""
    clr = np.array([r["min_clearance_m"] for r in ok], dtype=float)
    clr = clr[np.isfinite(clr)]
    med = float(np.median(clr)) if clr.size else math.nan
    p5 = float(np.percentile(clr, 5)) if clr.size else math.nan
    ft = float(np.mean([r["flight_time_s"] for r in ok])) if ok else math.nan
    return med, p5, ft


def _path_ratio(rows: list[dict]) -> float:
    """Mean over the reached flights of the path flown over the route's length."""
    v = [
        r["distance_m"] / r["route_length_m"]
        for r in rows
        if r.get("outcome") == "reached" and r.get("route_length_m")
    ]
    return float(np.mean(v)) if v else math.nan


def _hover_turn_rate(rows: list[dict]) -> Rate:
    return Rate(sum(1 for r in rows if (r.get("counts_hover_turn") or 0) > 0), len(rows))


def folder_section(folder: Path, out_dir: Path) -> list[str]:
    rows = pq.read_table(folder / RESULTS_FILE).to_pylist()
    name = folder.name
    flown = folder / FLOWN_AT_FILE
    at = f" Flown at commit `{flown.read_text().strip()}`." if flown.is_file() else ""
    lines = [f"## {name}", "", f"`{folder}`: {len(rows)} flights.{at}", ""]
    lines += [
        "| case | flights | reached | collided (upper 95 %) | near miss | contour | hover-turn | "
        "min clearance m, median / 5 % | mean AGL m | flight time s | path / route | "
        "max bank / pitch deg | RMS jerk m/s^3 |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    stats = case_stats(rows)
    for g in stats:
        ok = [r for r in rows if r["case_label"] == g.label and r.get("status") == STATUS_OK]
        med, p5, ft = _clearance_and_time(ok)
        label = g.label.replace("|", "\\|")
        lines.append(
            f"| {label} | {g.flights} | {fmt_rate(g.reached)} | {fmt_rate(g.collided)} "
            f"({_upper(g.collided)}) | {fmt_rate(g.near_miss)} | {fmt_rate(g.contour)} | "
            f"{fmt_rate(_hover_turn_rate(ok))} | {_m(med)} / {_m(p5)} | {_m(g.mean_agl_m)} | "
            f"{_m(ft)} | {_m(_path_ratio(ok))} | {_m(_median(ok, 'max_bank_deg'))} / "
            f"{_m(_median(ok, 'max_pitch_deg'))} | {_m(_median(ok, 'rms_jerk_mps3'))} |"
        )
    table = gate_table(stats)
    if table:
        lines += ["", *table]
    if rows and DENSITY_KEY in rows[0] and SPEED_KEY in rows[0]:
        lines += ["", *grid_section(name, rows, out_dir)]
    return [*lines, ""]


# A folder may name the commit its flights were flown at (one line; written by whoever ran
# the campaign, e.g. `git rev-parse --short HEAD > DIR/flown_at.txt`).
FLOWN_AT_FILE = "flown_at.txt"
DENSITY_KEY = "region[0].density_per_ha"
SPEED_KEY = "flight.speed_kt"
LAW_KEY = "guidance.law"


def spacing_diameters(density_per_ha: float) -> float:
    """The mean spacing of a random forest (100 / sqrt(n) m) in rotor diameters."""
    return 100.0 / math.sqrt(density_per_ha) / (2.0 * ROTOR_RADIUS_M)


def _grid(rows, densities, speeds, value, dtype=float):
    out = np.full((len(densities), len(speeds)), math.nan, dtype=dtype)
    for i, d in enumerate(densities):
        for j, v in enumerate(speeds):
            cell = [
                r
                for r in rows
                if r[DENSITY_KEY] == d and r[SPEED_KEY] == v and r.get("status") == STATUS_OK
            ]
            if cell:
                out[i, j] = value(cell)
    return out


def grid_section(name: str, rows: list[dict], out_dir: Path) -> list[str]:
    """Success and exposure over spacing x speed, per law: tables and one heat map per law."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    densities = sorted({r[DENSITY_KEY] for r in rows}, reverse=True)  # tight first
    speeds = sorted({r[SPEED_KEY] for r in rows})
    laws = sorted({r.get(LAW_KEY, "paper") for r in rows}) if LAW_KEY in rows[0] else [None]
    lines = [f"### {name}: success and exposure over spacing x speed", ""]
    head = "| spacing (D) | trees/ha | " + " | ".join(f"{v:g} kt" for v in speeds) + " |"
    rule = "| --- | --- |" + " --- |" * len(speeds)
    out_dir.mkdir(parents=True, exist_ok=True)
    for law in laws:
        sub = [r for r in rows if law is None or r.get(LAW_KEY) == law]
        reached = _grid(
            sub,
            densities,
            speeds,
            lambda c: Rate(sum(r["outcome"] == "reached" for r in c), len(c)),
            object,
        )
        agl = _grid(sub, densities, speeds, lambda c: float(np.mean([r["mean_agl_m"] for r in c])))
        title = f"law = {law}" if law else "as specified"
        lines += [
            f"{title}: reached, with its 95 % interval; then mean height above ground (m)",
            "",
            head,
            rule,
        ]
        for i, d in enumerate(densities):
            cells = " | ".join(fmt_rate(x) if isinstance(x, Rate) else "-" for x in reached[i])
            lines.append(f"| {spacing_diameters(d):.1f} | {d:g} | {cells} |")
        lines += ["", head, rule]
        for i, d in enumerate(densities):
            cells = " | ".join(_m(x) for x in agl[i])
            lines.append(f"| {spacing_diameters(d):.1f} | {d:g} | {cells} |")
        lines.append("")
        succ = np.array(
            [
                [x.k / x.n if isinstance(x, Rate) and x.n else math.nan for x in row]
                for row in reached
            ]
        )
        hit = _grid(
            sub,
            densities,
            speeds,
            lambda c: 100.0 * float(np.mean([r["outcome"] == "collided" for r in c])),
        )
        fig, axes = plt.subplots(1, 3, figsize=(13.0, 3.4), constrained_layout=True)
        for ax, grid, label, cmap, lim in (
            (axes[0], 100.0 * succ, "reached %", "RdYlGn", (0.0, 100.0)),
            (axes[1], hit, "collided %", "Reds", (0.0, 100.0)),
            (axes[2], agl, "mean height above ground (m)", "viridis", (None, None)),
        ):
            im = ax.imshow(grid, cmap=cmap, vmin=lim[0], vmax=lim[1], aspect="auto")
            ax.set_xticks(range(len(speeds)), [f"{v:g}" for v in speeds])
            ax.set_yticks(
                range(len(densities)), [f"{spacing_diameters(d):.1f} D" for d in densities]
            )
            ax.set_xlabel("speed (kt)")
            ax.set_ylabel("mean tree spacing")
            for i in range(grid.shape[0]):
                for j in range(grid.shape[1]):
                    if math.isfinite(grid[i, j]):
                        ax.text(
                            j,
                            i,
                            f"{grid[i, j]:.0f}" if lim[1] else f"{grid[i, j]:.1f}",
                            ha="center",
                            va="center",
                            fontsize=8,
                        )
            ax.set_title(label, fontsize=9)
            fig.colorbar(im, ax=ax, shrink=0.8)
        fig.suptitle(f"{name}, {title}", fontsize=10)
        png = out_dir / f"{name}_{law or 'all'}.png"
        fig.savefig(png, dpi=110)
        plt.close(fig)
        lines += [f"![{name}, {title}]({out_dir.name}/{png.name})", ""]
    return lines


LITERAL_SUFFIX = "-literal"  # a battery folder of Fig. 3 read literally (its spec's name)


def _law(folder: Path, row: dict) -> str:
    """The law a row flew: its swept ``guidance.law`` (default the paper's as built), or the
    paper read literally for a ``*-literal`` folder."""
    if folder.name.endswith(LITERAL_SUFFIX):
        return "paper, Fig. 3 read literally"
    return str(row.get(LAW_KEY) or "paper")


def _rows(folder: Path) -> list[dict]:
    return pq.read_table(folder / RESULTS_FILE).to_pylist()


def glance_section(folders: list[Path]) -> list[str]:
    """Every flight of the folders, per law: the battery's safety in one table."""
    by_law: dict[str, list[dict]] = {}
    for f in folders:
        for r in _rows(f):
            by_law.setdefault(_law(f, r), []).append(r)
    lines = [
        "## The battery at a glance",
        "",
        "Every flight of the folders below, per law (the paper's law as built, read literally, "
        "and the baselines): rates over the flights that finished, with 95 % Wilson intervals.",
        "",
        "| law | flights | reached | collided: flights, rate (upper 95 %) | near miss: flights, "
        "rate | least clearance m |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for law in sorted(by_law, key=lambda k: (k != "paper", k)):
        g = group_stats(law, (), by_law[law])
        lines.append(
            f"| {law} | {g.flights} | {fmt_rate(g.reached)} | {g.collided.k}: "
            f"{fmt_rate(g.collided)} ({_upper(g.collided)}) | {g.near_miss.k}: "
            f"{fmt_rate(g.near_miss)} | {_m(g.min_clearance_min_m)} |"
        )
    return [*lines, ""]


def literal_section(folders: list[Path]) -> list[str]:
    """Each family flown both ways: the paper's law as built against Fig. 3 read literally
    (docs/guidance.md, "Readings of Fig. 3"), over the same scenes (same seeds)."""
    by_name = {f.name: f for f in folders}
    pairs = [
        (by_name[n[: -len(LITERAL_SUFFIX)]], f)
        for n, f in by_name.items()
        if n.endswith(LITERAL_SUFFIX) and n[: -len(LITERAL_SUFFIX)] in by_name
    ]
    if not pairs:
        return []
    lines = [
        "## Fig. 3 as built against Fig. 3 read literally",
        "",
        "The same scenes (seeds) flown by the paper's law as built and as read literally; rates "
        "with 95 % Wilson intervals; the least clearance as median and 5th percentile over "
        "flights, the height above ground and the flight time as means over flights.",
        "",
        "| family | reading | flights | reached | collided | near miss | contour | hover-turn | "
        "min clearance m, median / 5 % | mean AGL m | flight time s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    gate_lines: list[str] = []
    for built, lit in pairs:
        for reading, folder, keep in (
            ("as built", built, lambda r: str(r.get(LAW_KEY) or "paper") == "paper"),
            ("literal", lit, lambda r: True),
        ):
            rows = [r for r in _rows(folder) if keep(r)]
            ok = [r for r in rows if r.get("status") == STATUS_OK]
            g = group_stats(reading, (), rows)
            med, p5, ft = _clearance_and_time(ok)
            lines.append(
                f"| {built.name} | {reading} | {g.flights} | {fmt_rate(g.reached)} | "
                f"{g.collided.k}: {fmt_rate(g.collided)} | {g.near_miss.k}: "
                f"{fmt_rate(g.near_miss)} | {fmt_rate(g.contour)} | "
                f"{fmt_rate(_hover_turn_rate(ok))} | {_m(med)} / {_m(p5)} | "
                f"{_m(g.mean_agl_m)} | {_m(ft)} |"
            )
            for gr in g.gates:
                above = "-" if gr.above is None else fmt_rate(gr.above)
                gate_lines.append(
                    f"| {built.name} | {reading} | `{gr.gate}` | {fmt_rate(gr.crossed)} | {above} |"
                )
    if gate_lines:
        lines += [
            "",
            "| family | reading | gate | crossed | crossed above its height |",
            "| --- | --- | --- | --- | --- |",
            *gate_lines,
        ]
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
        "Contour: at least one switch to contour flight; hover-turn likewise. A gate's rate: "
        "the flights that crossed its segment (docs/scenarios.md, `[[gate]]`).",
        "",
    ]
    lines += glance_section(args.folders)
    lines += literal_section(args.folders)
    for f in args.folders:
        lines += folder_section(f, args.out.parent / "results")
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
