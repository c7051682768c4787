"""Progress and summary at the terminal: live bar on a terminal, one line otherwise, quiet."""

from __future__ import annotations

import io
import re

from rich.console import Console

from noeflight.viz.terminal import FlightProgress, print_summary, stage


def _console(tty: bool) -> tuple[Console, io.StringIO]:
    buf = io.StringIO()
    return Console(file=buf, force_terminal=tty, width=120), buf


def _fly(progress: FlightProgress) -> None:
    with progress as p:
        for k in range(1, 51):
            p.update(k * 0.1 * 8, 400.0, k // 10)


def test_not_a_terminal_gives_one_line():
    console, buf = _console(tty=False)
    _fly(FlightProgress("fig6", console=console))
    lines = buf.getvalue().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("fig6: done, 40.0 s simulated, 5 decisions")


def test_quiet_prints_nothing():
    console, buf = _console(tty=False)
    _fly(FlightProgress("fig6", quiet=True, console=console))
    print_summary({"scenario": "fig6", "outcome": "reached"}, quiet=True, console=console)
    assert buf.getvalue() == ""


def test_terminal_shows_the_bar_with_time_and_decisions():
    console, buf = _console(tty=True)
    _fly(FlightProgress("fig6", console=console))
    out = buf.getvalue()
    assert "fig6" in out
    assert "40.0 / 400 s simulated" in out
    assert "5 decisions" in out
    assert "ETA" in out


def test_summary_table_formats_the_spec_keys():
    console, buf = _console(tty=False)
    summary = {
        "scenario": "fig6",
        "outcome": "reached",
        "flight_time_s": 123.456,
        "min_clearance_m": 2.5,
        "realtime_factor": 61.24,
        "counts": {"turn_left": 3, "direct": 4},
    }
    print_summary(summary, console=console)
    out = buf.getvalue()
    assert "reached" in out
    assert "123.5" in out
    assert "2.50" in out
    assert "61.2x" in out
    assert "direct 4, turn_left 3" in out


def test_a_long_stage_says_what_it_does_before_and_how_long_after():
    # The pictures and the movie take up to ~35 s (the bar once froze, `noe report
    # --movie` was silent): the stage is named before the work starts, then timed.
    console, buf = _console(tty=False)
    with stage("writing the movie", console=console):
        assert buf.getvalue() == "writing the movie ...\n"  # said before the work
    lines = buf.getvalue().splitlines()
    assert len(lines) == 2 and re.fullmatch(r"writing the movie: done in \d+\.\d s", lines[1])
    console, buf = _console(tty=True)
    with stage("writing the movie", console=console):
        pass
    assert "writing the movie: done in" in buf.getvalue()
    console, buf = _console(tty=False)
    with stage("writing the movie", quiet=True, console=console):
        pass
    assert buf.getvalue() == ""
