"""A bounded run of scripts/fuzz_inputs.py: mutated built-in scenarios and example
campaign specs through `noe check`, `noe fly` and `noe campaign`, each in its own process.
Every run must end with exit 0 or 2 (one line per problem, no traceback) within its budget;
`scripts/fuzz_inputs.py` runs the long version and prints the figures."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "fuzz_inputs.py"
spec = importlib.util.spec_from_file_location("fuzz_inputs", SCRIPT)
fuzz = importlib.util.module_from_spec(spec)
sys.modules["fuzz_inputs"] = fuzz  # its dataclasses look their module up
spec.loader.exec_module(fuzz)

# Budgets per run (s): far above what a run takes here (check ~1-3 s, a 2 s flight with its
# pictures ~15 s, a one-flight campaign ~10 s), far below a hang.
TIMEOUTS = {"check": 60.0, "fly": 150.0, "campaign": 150.0}
SEED = 10  # fixed: the same examples in every run of the suite


def _problems(results):
    bad = []
    for r in results:
        if r.outcome not in ("accepted", "refused"):
            last = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
            bad.append(f"{r.case.kind} {r.outcome}: {r.case.what}: {last[:200]}")
        elif r.outcome == "refused":
            lines = r.stderr.strip().splitlines()
            # one line per problem, each naming where it is ("FILE: KEY: message")
            if not lines or not all(": " in line for line in lines):
                bad.append(f"{r.case.kind} refused without a located line: {r.case.what}")
    return bad


def test_the_mutator_is_seeded_and_covers_every_command():
    a = fuzz.cases(SEED, 20, 2, 4)
    b = fuzz.cases(SEED, 20, 2, 4)
    assert [(c.kind, c.what, c.text, c.args) for c in a] == [
        (c.kind, c.what, c.text, c.args) for c in b
    ]
    assert {c.kind for c in a} == {"check", "fly", "campaign"}


def test_the_classifier_sees_a_traceback_and_a_crash(tmp_path, monkeypatch):
    """The figures can fail: a traceback (exit 1) and a signal are told from a refusal."""
    case = fuzz.Case("check", "x", b'name = "x"\n', [])
    for code, expect in (("raise SystemExit(2)", "traceback"), ("import os; os.abort()", "crash")):
        fake = tmp_path / "noe"
        fake.write_text(f"#!/usr/bin/env python3\n{code}\n")
        fake.chmod(0o755)
        monkeypatch.setattr(fuzz.sys, "executable", str(tmp_path / "python"))
        out = fuzz.run_case(case, tmp_path, 10.0, 4.0)
        assert out.outcome == expect  # exit 2 with nothing said is not a clean refusal


@pytest.mark.parametrize("kind", ["check", "fly", "campaign"])
def test_mutated_inputs_are_flown_or_refused_cleanly(kind):
    n = {"check": 12, "fly": 1, "campaign": 3}
    counts = {k: (n[k] if k == kind else 0) for k in n}
    cases = fuzz.cases(SEED, counts["check"], counts["fly"], counts["campaign"])
    results = fuzz.run(cases, TIMEOUTS, memory_gib=8.0)
    assert _problems(results) == []
