"""At the terminal: a progress bar while flying and a summary table at the end (rich).

- On a terminal: a live bar of simulated time against ``max_time_s``, the decisions so far,
  the ETA and the simulated-time rate.
- Not a terminal (a pipe, a file, CI): no live output; one line per flight when it ends.
- ``quiet=True`` (``--quiet``): nothing at all.

The CLI wires it::

    with FlightProgress(name, quiet=quiet) as progress:
        result = fly(scenario, on_step=lambda t, tmax, n: progress.update(t, tmax, n))
    print_summary(result.summary)
"""

from __future__ import annotations

import contextlib
import time

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

# Redraws of the live bar per second: a few are enough to read, and costs nothing per step.
REFRESH_PER_SECOND = 4


class FlightProgress:
    """Context manager: ``update(t_s, max_time_s, decisions)`` as the flight goes on."""

    def __init__(
        self, name: str = "flight", *, quiet: bool = False, console: Console | None = None
    ):
        self.name = name
        self.quiet = quiet
        self.console = console or Console()
        self.live = (not quiet) and self.console.is_terminal
        self._progress: Progress | None = None
        self._task = None
        self.t_s = 0.0
        self.max_time_s = 0.0
        self.decisions = 0
        self._wall0 = 0.0

    def __enter__(self) -> FlightProgress:
        self._wall0 = time.perf_counter()
        if self.live:
            self._progress = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                TextColumn("{task.completed:7.1f} / {task.total:.0f} s simulated"),
                TextColumn("{task.fields[decisions]} decisions"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=self.console,
                refresh_per_second=REFRESH_PER_SECOND,
                transient=False,
            )
            self._progress.start()
            # total is a placeholder until the first update() says max_time_s
            self._task = self._progress.add_task(self.name, total=1.0, decisions=0)
        return self

    def update(self, t_s: float, max_time_s: float, decisions: int) -> None:
        self.t_s, self.max_time_s, self.decisions = float(t_s), float(max_time_s), int(decisions)
        if self._progress is not None:
            self._progress.update(
                self._task, completed=self.t_s, total=self.max_time_s, decisions=self.decisions
            )

    def finish(self, summary: dict) -> None:
        """The flight's own summary: its ``wall_time_s`` is the one wall time printed (the
        line at the end and the table show the same number)."""
        wall = summary.get("wall_time_s")
        if isinstance(wall, int | float):
            self.wall_s = float(wall)

    wall_s: float | None = None

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
        if self.quiet or self.live:
            return
        wall = self.wall_s if self.wall_s is not None else time.perf_counter() - self._wall0
        status = "failed" if exc_type is not None else "done"
        self.console.print(
            f"{self.name}: {status}, {self.t_s:.1f} s simulated, {self.decisions} decisions, "
            f"{wall:.1f} s wall",
            highlight=False,
            soft_wrap=True,
        )


# The summary table: (key, label, format) in the spec's order (docs/spec/cli.md).
SUMMARY_ROWS = (
    ("scenario", "scenario", "{}"),
    ("outcome", "outcome", "{}"),
    ("collided", "collided", "{}"),
    ("flight_time_s", "flight time (s)", "{:.1f}"),
    ("distance_m", "distance (m)", "{:.1f}"),
    ("min_clearance_m", "min clearance (m)", "{:.2f}"),
    ("mean_agl_m", "mean AGL (m)", "{:.2f}"),
    ("max_agl_m", "max AGL (m)", "{:.2f}"),
    ("max_cross_track_m", "max cross-track (m)", "{:.2f}"),
    ("max_bank_deg", "max bank (deg)", "{:.1f}"),
    ("max_pitch_deg", "max pitch (deg)", "{:.1f}"),
    ("max_accel_mps2", "max |a_c| (m/s²)", "{:.2f}"),
    ("wall_time_s", "wall time (s)", "{:.1f}"),
    ("realtime_factor", "real-time factor", "{:.1f}x"),
)


def summary_table(summary: dict) -> Table:
    table = Table(title=f"noe: {summary.get('scenario', '')}", show_header=False)
    table.add_column("key", style="bold")
    table.add_column("value", justify="right")
    for key, label, fmt in SUMMARY_ROWS:
        if key in summary:
            v = summary[key]
            table.add_row(label, fmt.format(v) if v is not None else "-")
    counts = summary.get("counts") or {}
    if counts:
        table.add_row("events", ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return table


@contextlib.contextmanager
def stage(what: str, *, quiet: bool = False, console: Console | None = None):
    """Say what is being done while it takes a while (the pictures, the movie): a spinner on
    a terminal, one line otherwise, nothing when quiet; then how long it took."""
    console = console or Console()
    t0 = time.perf_counter()
    if quiet:
        yield
        return
    if console.is_terminal:
        with console.status(f"{what} ..."):
            yield
    else:
        console.print(f"{what} ...", highlight=False, soft_wrap=True)
        yield
    console.print(f"{what}: done in {time.perf_counter() - t0:.1f} s", highlight=False)


def print_summary(summary: dict, *, quiet: bool = False, console: Console | None = None) -> None:
    """The summary table at the end of a flight (nothing when quiet)."""
    if quiet:
        return
    (console or Console()).print(summary_table(summary))
