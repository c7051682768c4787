"""The comments and docstrings of the package, the tests, the scripts and the benchmarks
explain the code, not its tracker history: no "issue N" (the commit log keeps which change
came from where). A project other than ours may be named with its own tracker
(``JSBSim issue 1322``)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src" / "noeflight"
# the package, and the tests, scripts and benchmarks beside it (not this file, which must
# write the pattern out to test it)
FILES = sorted(
    p
    for folder in (SRC, ROOT / "tests", ROOT / "scripts", ROOT / "benchmarks")
    for p in folder.rglob("*.py")
    if p.resolve() != Path(__file__).resolve()
)
TRACKER = re.compile(r"(?<!JSBSim )\bissues? (?:#)?\d+", re.IGNORECASE)


def test_no_tracker_numbers_in_the_code():
    found = [
        f"{p.relative_to(ROOT)}:{n}: {line.strip()}"
        for p in FILES
        for n, line in enumerate(p.read_text().splitlines(), 1)
        if TRACKER.search(line)
    ]
    assert found == []


def test_the_pattern_sees_a_tracker_number():
    assert TRACKER.search("# the safety layer (issue 9)")
    assert TRACKER.search("Issue 12: gates")
    assert not TRACKER.search("rotor rpm collapses, JSBSim issue 1322")
