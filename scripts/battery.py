#!/usr/bin/env python
"""Fly the whole battery of examples/campaigns/battery/ and make docs/results.md and
docs/results_forest.md from it: the evidence of the battery in one command.

    .venv/bin/python scripts/battery.py [--root noe-out] [--workers 2] [--only NAME ...]
                                        [--no-docs]

Each spec is flown by `noe campaign SPEC --out ROOT/NAME` (NAME: the spec's `name`); a folder
that already holds some of its flights flies only the missing ones (a killed run loses only
the flights in the air). Each folder gets `flown_at.txt`, the commit its flights were flown at
(with `+dirty` when the tree had changes). Then `scripts/results.py` writes the two pages from
the folders. 4080 flights: the fig7-fig9 families (3 x 180, and 3 x 60 read literally), the
forests on flat ground and on hills (2 x (1200 + 400)), the mixed family (120 + 40). On the
project's 2-core machine with 2 workers it takes about 1.6 h (docs/battery.md).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPECS = ROOT / "examples" / "campaigns" / "battery"
# docs/results.md: the scene families of Figs. 7-9; docs/results_forest.md: the rest
FIG_SPECS = [
    "fig7_family", "fig8_family", "fig9_family",
    "fig7_family_literal", "fig8_family_literal", "fig9_family_literal",
]  # fmt: skip
FOREST_SPECS = [
    "forest_flat", "forest_flat_literal", "mixed_hills", "mixed_hills_literal",
    "forest_hills", "forest_hills_literal",
]  # fmt: skip


def _commit() -> str:
    def git(*args: str) -> str:
        return subprocess.run(
            ["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True
        ).stdout.strip()

    try:
        rev = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError):
        return "(not a git checkout)"
    return rev + ("+dirty" if dirty else "")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--root", type=Path, default=Path("noe-out"), help="where the folders go")
    ap.add_argument("--workers", type=int, default=None, help="noe campaign --workers")
    ap.add_argument("--only", nargs="+", default=None, help="spec file stems to fly")
    ap.add_argument("--no-docs", action="store_true", help="do not write the two pages")
    args = ap.parse_args(argv)
    stems = FIG_SPECS + FOREST_SPECS
    unknown = sorted(set(args.only or ()) - set(stems))
    if unknown:
        print(f"--only: not a battery spec: {', '.join(unknown)}", file=sys.stderr)
        return 2
    noe = Path(sys.executable).with_name("noe")
    folders: dict[str, Path] = {}
    for stem in stems:
        spec = SPECS / f"{stem}.toml"
        name = tomllib.loads(spec.read_text())["name"]
        folders[stem] = args.root / name
        if args.only and stem not in args.only:
            continue
        cmd = [str(noe), "campaign", str(spec), "--out", str(folders[stem])]
        if args.workers:
            cmd += ["--workers", str(args.workers)]
        print(" ".join(cmd), flush=True)
        if subprocess.run(cmd).returncode != 0:
            print(f"{spec}: the campaign failed", file=sys.stderr)
            return 1
        (folders[stem] / "flown_at.txt").write_text(_commit() + "\n")
    if args.no_docs:
        return 0
    results = [sys.executable, str(ROOT / "scripts" / "results.py")]
    for page, group in (("results.md", FIG_SPECS), ("results_forest.md", FOREST_SPECS)):
        have = [str(folders[s]) for s in group if (folders[s] / "results.parquet").is_file()]
        if have:
            subprocess.run([*results, *have, "--out", str(ROOT / "docs" / page)], check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
