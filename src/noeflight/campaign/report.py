"""The campaign summary: a rich table, ``summary.md`` and one PNG per swept key."""

from __future__ import annotations

import math
import re
from pathlib import Path

from noeflight.campaign.stats import GroupStats, Rate

SUMMARY_MD = "summary.md"
PLOT_PREFIX = "plot_"
HEADERS = (
    "case",
    "flights",
    "failed",
    "reached",
    "collided",
    "near miss",
    "climbed over",
    "min clearance (min / mean) m",
    "AGL mean / max m",
    "cross-track mean / max m",
)


def _pct(x: float) -> str:
    return "-" if math.isnan(x) else f"{100 * x:.0f}%"


def fmt_rate(r: Rate) -> str:
    """``"85% [64%, 95%]"``: the rate and its 95 % Wilson interval."""
    if r.n == 0:
        return "-"
    lo, hi = r.interval
    return f"{_pct(r.p)} [{_pct(lo)}, {_pct(hi)}]"


def _m(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.1f}"


def row_cells(g: GroupStats) -> list[str]:
    return [
        g.label,
        str(g.flights),
        str(g.failed),
        fmt_rate(g.reached),
        fmt_rate(g.collided),
        fmt_rate(g.near_miss),
        fmt_rate(g.contour),
        f"{_m(g.min_clearance_min_m)} / {_m(g.min_clearance_mean_m)}",
        f"{_m(g.mean_agl_m)} / {_m(g.max_agl_m)}",
        f"{_m(g.cross_track_mean_m)} / {_m(g.cross_track_max_m)}",
    ]


# Below this console width the table numbers the cases and lists their labels under it, so
# that the columns a reader compares fit (80 columns) and no label is cut short ("guida…").
# "climbed": climbed over; "clr m": the worst flight's minimum clearance.
NARROW_WIDTH = 140
NARROW_HEADERS = ("#", "n", "fail", "reached", "collided", "climbed", "clr m")


def rich_table(stats: list[GroupStats], title: str, width: int | None = None):
    """The per-case table for the console; ``width`` (default: the terminal's) below
    ``NARROW_WIDTH`` gives the narrow form (case numbers, then ``#: label`` lines)."""
    import shutil

    from rich import box
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    if width is None:
        width = shutil.get_terminal_size((80, 24)).columns
    narrow = width < NARROW_WIDTH
    # narrow: no vertical rules (SIMPLE_HEAD), so a rate and its interval stay on one line
    t = Table(title=title, box=box.SIMPLE_HEAD if narrow else box.HEAVY_HEAD, pad_edge=not narrow)
    for h in NARROW_HEADERS if narrow else HEADERS:
        left = h in ("case", "#")
        rate = h in ("reached", "collided", "climbed")
        t.add_column(
            h,
            justify="left" if left else "right",
            overflow="fold",
            min_width=len("100% [44%, 100%]") if narrow and rate else None,
        )
    for i, g in enumerate(stats):
        cells = row_cells(g)
        if narrow:
            cells = [str(i), *cells[1:6], _m(g.min_clearance_min_m)]
        t.add_row(*cells)
    if not narrow:
        return t
    legend = Text("\n".join(f"{i}: {g.label}" for i, g in enumerate(stats)), overflow="fold")
    return Group(t, legend)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")  # a Markdown table cell


def gate_table(stats: list[GroupStats]) -> list[str]:
    """The Markdown rows of each case's gate rates (none when no case has a gate)."""
    rows = [
        f"| {_cell(g.label)} | {gr.gate} | {fmt_rate(gr.crossed)} | "
        f"{'-' if gr.above is None else fmt_rate(gr.above)} |"
        for g in stats
        for gr in g.gates
    ]
    if not rows:
        return []
    return [
        "| case | gate | crossed | crossed above its height |",
        "| --- | --- | --- | --- |",
        *rows,
    ]


def markdown(stats: list[GroupStats], title: str, note: str = "", level: int = 1) -> str:
    lines = [f"{'#' * level} {title}", ""]
    if note:
        lines += [note, ""]
    lines.append("| " + " | ".join(HEADERS) + " |")
    lines.append("| " + " | ".join("---" for _ in HEADERS) + " |")
    for g in stats:
        cells = [_cell(c) for c in row_cells(g)]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Rates over the flights that finished, with 95 % Wilson score intervals. "
        "Climbed over: the flight switched to contour flight at least once. "
        "Near miss: the body came within 1.5 m of the world at least once (summary near_misses).",
        "",
    ]
    table = gate_table(stats)
    if table:
        lines += [f"{'#' * (level + 1)} Gates", "", *table]
        lines += [
            "",
            "A gate's rate: the flights that crossed its segment at least once (summary gates); "
            "above: at least once with the centre of gravity above the gate's `above_m`.",
            "",
        ]
    return "\n".join(lines)


def plot_name(key: str) -> str:
    return PLOT_PREFIX + re.sub(r"[^A-Za-z0-9_]+", "_", key).strip("_") + ".png"


def plot_against(key: str, stats: list[GroupStats], path: Path) -> Path:
    """Rates (with Wilson intervals) and clearance against one swept key's values."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    values = [g.values[0][1] for g in stats]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    x = np.array(values, dtype=float) if numeric else np.arange(len(values), dtype=float)
    fig, (ax_r, ax_c) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True)
    series = (("reached", "tab:green"), ("collided", "tab:red"), ("contour", "tab:orange"))
    for name, colour in series:
        rates = [getattr(g, name) for g in stats]
        p = np.array([r.p for r in rates])
        lo = np.array([r.interval[0] for r in rates])
        hi = np.array([r.interval[1] for r in rates])
        label = "climbed over" if name == "contour" else name
        # rounding can put an interval end a few ulps inside the rate: no negative bar
        yerr = [np.maximum(p - lo, 0.0), np.maximum(hi - p, 0.0)]
        # categories (a law, a file) are not joined by a line: there is nothing between them
        ax_r.errorbar(
            x,
            p,
            yerr=yerr,
            marker="o",
            capsize=4,
            color=colour,
            label=label,
            linestyle="-" if numeric else "none",
        )
    ax_r.set_ylim(-0.03, 1.03)
    ax_r.set_ylabel("rate (95 % Wilson)")
    ax_r.legend(loc="best")
    ax_r.grid(alpha=0.3)
    mean_c = np.array([g.min_clearance_mean_m for g in stats])
    min_c = np.array([g.min_clearance_min_m for g in stats])
    style = "-" if numeric else "none"
    ax_c.plot(x, mean_c, marker="o", linestyle=style, label="min clearance, mean over flights")
    ax_c.plot(x, min_c, marker="v", linestyle=style, label="min clearance, worst flight")
    ax_c.axhline(0.0, color="k", lw=0.8)
    ax_c.set_ylabel("clearance (m)")
    ax_c.set_xlabel(key)
    ax_c.legend(loc="best")
    ax_c.grid(alpha=0.3)
    if not numeric:
        ax_c.set_xticks(x, [str(v) for v in values])
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
