"""scripts/results.py: docs/results.md from campaign folders. The battery at a glance (every
flight per law) and the as-built against literal table, checked against the rows they come
from; the folders are flown by the stand-in flight (noeflight.testing), not the real loop."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pyarrow.parquet as pq

from noeflight.campaign.rows import RESULTS_FILE
from noeflight.campaign.runner import run_campaign
from noeflight.campaign.stats import Rate
from noeflight.testing import StandInFlight, standin_base_seed

ROOT = Path(__file__).resolve().parent.parent


def _results_module():
    spec = importlib.util.spec_from_file_location("results_page", ROOT / "scripts/results.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _campaign(tmp_path: Path, name: str, body: str) -> Path:
    spec = tmp_path / f"{name}.toml"
    spec.write_text(f'name = "{name}"\nbase = "fig7"\nflights_per_case = 8\n{body}')
    out = tmp_path / name
    run_campaign(spec, out, flight_fn=StandInFlight(), resolver=standin_base_seed,
                 progress="off", workers=1)  # fmt: skip
    return out


def test_the_glance_and_the_literal_tables_count_every_flight(tmp_path):
    built = _campaign(tmp_path, "fam", '[sweep]\n"guidance.law" = ["paper", "contour-only"]\n')
    lit = _campaign(tmp_path, "fam-literal", '[set]\n"guidance.contour_latch" = false\n')
    res = _results_module()
    out = tmp_path / "page.md"
    assert res.main([str(built), str(lit), "--out", str(out)]) == 0
    text = out.read_text()
    rows = pq.read_table(built / RESULTS_FILE).to_pylist()
    lit_rows = pq.read_table(lit / RESULTS_FILE).to_pylist()
    glance = text[text.index("## The battery at a glance") :].split("\n\n")[2].splitlines()
    by_law = {line.split(" | ")[0].lstrip("| "): line for line in glance[2:]}
    assert set(by_law) == {"paper", "contour-only", "paper, Fig. 3 read literally"}
    for law, got in (
        ("paper", [r for r in rows if r["guidance.law"] == "paper"]),
        ("contour-only", [r for r in rows if r["guidance.law"] == "contour-only"]),
        ("paper, Fig. 3 read literally", lit_rows),
    ):
        cells = by_law[law].split(" | ")
        assert int(cells[1]) == len(got) == 8
        k = sum(bool(r["collided"]) for r in got)
        assert cells[3].startswith(f"{k}: {res.fmt_rate(Rate(k, len(got)))}")
    # the literal section pairs the family with its literal folder, paper rows only
    lit_table = text[text.index("## Fig. 3 as built against") :].split("\n\n")[2].splitlines()
    assert [line.split(" | ")[1] for line in lit_table[2:]] == ["as built", "literal"]
    assert all(line.split(" | ")[2] == "8" for line in lit_table[2:])
