"""Run every benchmark: ``python -m benchmarks [NAME ...]`` (``make bench``).

Each ``bench_*.py`` is a plain script that prints its figures; they run one after the other
(never in parallel, so that they do not disturb each other's timings).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    scripts = sorted(HERE.glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if any(a in s.stem for a in argv)]
    status = 0
    for s in scripts:
        print(f"=== {s.stem}", flush=True)
        r = subprocess.run([sys.executable, str(s)], cwd=HERE.parent)
        status = status or r.returncode
    return status


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
