"""Campaign machinery: spec validation, rows, resume, failures, pool vs Dask, SIGKILL, Wilson.

The flights are ``StandInFlight``: a deterministic summary from (source, overrides, seed),
so every row can be checked against ``standin_summary`` computed directly.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from noeflight.campaign.rows import ROWS_DIR, combine, flatten, flight_id
from noeflight.campaign.runner import plan, run_campaign, scenario_base_seed
from noeflight.campaign.spec import load_spec
from noeflight.campaign.stats import case_stats, wilson_interval
from noeflight.scenario.errors import ScenarioError
from noeflight.testing import (
    STANDIN_BASE_SEED,
    StandInFlight,
    standin_base_seed,
    standin_summary,
)

SPEC = """\
base = "fig6"
flights_per_case = 3
[sweep]
"flight.speed_kt" = [10, 20]
"guidance.law" = ["paper", "contour-only"]
"""
N_FLIGHTS = 2 * 2 * 3
WALL_COLUMNS = ("task_wall_s", "wall_time_s", "realtime_factor")
WALL_PREFIX = "timing_"  # the real loop's per-stage wall times (summary "timing_s" table)


def is_wall(column: str) -> bool:
    return column in WALL_COLUMNS or column.startswith(WALL_PREFIX)


def write_spec(tmp_path: Path, text: str = SPEC, name: str = "spec.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def run(spec, out, **kw):
    kw.setdefault("flight_fn", StandInFlight())
    kw.setdefault("resolver", standin_base_seed)
    kw.setdefault("progress", "off")
    kw.setdefault("workers", 1)
    return run_campaign(spec, out, **kw)


def rows_without_wall(table) -> list[dict]:
    return [{k: v for k, v in r.items() if not is_wall(k)} for r in table.to_pylist()]


# ----------------------------------------------------------------------------------- spec
def test_spec_cases_are_the_product_in_order(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    cases = spec.cases()
    assert [c.values for c in cases] == [
        (("flight.speed_kt", 10), ("guidance.law", "paper")),
        (("flight.speed_kt", 10), ("guidance.law", "contour-only")),
        (("flight.speed_kt", 20), ("guidance.law", "paper")),
        (("flight.speed_kt", 20), ("guidance.law", "contour-only")),
    ]
    assert cases[1].overrides == ("flight.speed_kt=10", 'guidance.law="contour-only"')
    assert cases[0].source == "fig6"


def test_spec_files_are_resolved_relative_to_the_spec(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a.toml").write_text("")
    (tmp_path / "b.toml").write_text("")
    p = write_spec(tmp_path / "sub", 'files = ["a.toml", "../b.toml"]\n', "c.toml")
    spec = load_spec(p)
    cases = spec.cases()
    assert [c.source for c in cases] == [
        str((tmp_path / "sub" / "a.toml").resolve()),
        str((tmp_path / "b.toml").resolve()),
    ]
    assert [dict(c.values)["file"] for c in cases] == ["a.toml", "../b.toml"]
    assert spec.flights_per_case == 1


def test_spec_problems_are_all_reported_one_line_each(tmp_path):
    p = write_spec(
        tmp_path,
        'base = "fig6"\nflight_per_case = 3\nflights_per_case = 0\n'
        '[sweep]\n"flight.speed_kt" = []\n"bad key!" = [1]\n"region[0].count" = [1, {a = 1}]\n',
        "bad.toml",
    )
    with pytest.raises(ScenarioError) as ei:
        load_spec(p)
    probs = ei.value.problems
    assert len(probs) == 5, probs
    assert all(line.startswith("bad.toml: ") for line in probs)
    joined = "\n".join(probs)
    assert "flight_per_case: unknown key" in joined
    assert "flights_per_case: must be at least 1" in joined
    assert 'sweep."flight.speed_kt": must be a non-empty list' in joined
    assert 'sweep."bad key!": not a key in the --set syntax' in joined
    assert 'sweep."region[0].count"[1]: must be a number' in joined


def test_spec_needs_exactly_one_of_base_and_files(tmp_path):
    for text in ("flights_per_case = 2\n", 'base = "fig6"\nfiles = ["x.toml"]\n'):
        with pytest.raises(ScenarioError) as ei:
            load_spec(write_spec(tmp_path, text))
        assert any("exactly one of base" in line for line in ei.value.problems)
    with pytest.raises(ScenarioError) as ei:
        load_spec(write_spec(tmp_path, 'files = ["missing.toml"]\n'))
    assert ei.value.problems[0].startswith("spec.toml: files[0]: scenario file not found")


def test_cases_refused_by_the_scenario_loader_are_reported_before_flying(tmp_path):
    p = write_spec(
        tmp_path, 'base = "fig6"\n[sweep]\n"bad.key" = [1, 2]\n"flight.speed_kt" = [5]\n'
    )
    with pytest.raises(ScenarioError) as ei:
        run(p, tmp_path / "out")
    assert ei.value.problems == [
        "spec.toml: case 0 (bad.key=1 flight.speed_kt=5): fig6: bad.key: unknown key",
        "spec.toml: case 1 (bad.key=2 flight.speed_kt=5): fig6: bad.key: unknown key",
    ]
    assert not (tmp_path / "out" / ROWS_DIR).exists() or not any(
        (tmp_path / "out" / ROWS_DIR).iterdir()
    )


def test_seeds_are_the_base_seed_plus_the_flight_index(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    planned = plan(spec, tmp_path, standin_base_seed, keep_flights=False)
    assert len(planned) == N_FLIGHTS
    assert [pf.task.seed for pf in planned[:4]] == [
        STANDIN_BASE_SEED,
        STANDIN_BASE_SEED + 1,
        STANDIN_BASE_SEED + 2,
        STANDIN_BASE_SEED,
    ]
    assert len({pf.task.flight_id for pf in planned}) == N_FLIGHTS


# ------------------------------------------------------------------------------------ rows
def test_flatten_joins_tables_and_keeps_lists_as_json():
    s = {"a": 1, "counts": {"contour": 2, "direct": 1}, "events": [{"t": 1.0, "kind": "x"}]}
    f = flatten(s)
    assert f == {
        "a": 1,
        "counts_contour": 2,
        "counts_direct": 1,
        "events": '[{"t":1.0,"kind":"x"}]',
    }
    assert json.loads(f["events"]) == s["events"]


def test_combine_fills_counts_a_flight_never_saw_with_zero_and_sorts():
    base = {"flight_id": "x", "case_label": "c", "seed": 0, "error": ""}
    rows = [
        {**base, "case": 1, "flight": 0, "status": "ok", "counts_contour": 2},
        {**base, "case": 0, "flight": 1, "status": "ok", "counts_direct": 1},
        {**base, "case": 0, "flight": 0, "status": "failed"},
    ]
    t = combine(rows).to_pylist()
    assert [(r["case"], r["flight"]) for r in t] == [(0, 0), (0, 1), (1, 0)]
    assert [r["counts_contour"] for r in t] == [None, 0, 2]
    assert [r["counts_direct"] for r in t] == [None, 1, 0]


def test_rows_hold_the_summary_of_each_flight(tmp_path):
    p = write_spec(tmp_path)
    res = run(p, tmp_path / "out")
    assert (res.flown, res.skipped, res.failed) == (N_FLIGHTS, 0, 0)
    on_disk = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert len(on_disk) == N_FLIGHTS
    r = on_disk[4]  # case 1 (speed 10, contour-only), flight 1
    assert (r["case"], r["flight"], r["seed"]) == (1, 1, STANDIN_BASE_SEED + 1)
    assert (r["flight.speed_kt"], r["guidance.law"]) == (10, "contour-only")
    expect = standin_summary(
        "fig6", ("flight.speed_kt=10", 'guidance.law="contour-only"'), STANDIN_BASE_SEED + 1
    )
    assert r["outcome"] == expect["outcome"]
    assert r["min_clearance_m"] == expect["min_clearance_m"]
    assert r["counts_contour"] == expect["counts"].get("contour", 0)
    assert json.loads(r["events"]) == expect["events"]
    assert r["status"] == "ok" and r["error"] == ""
    assert r["flight_id"] == flight_id("fig6", expect_overrides(r), r["seed"])
    assert (tmp_path / "out" / "summary.md").read_text().startswith("# Campaign spec")
    assert sorted(x.name for x in res.plots) == [
        "plot_flight_speed_kt.png",
        "plot_guidance_law.png",
    ]


def expect_overrides(r):
    return (f"flight.speed_kt={r['flight.speed_kt']}", f'guidance.law="{r["guidance.law"]}"')


def test_a_failing_flight_is_recorded_and_the_others_finish(tmp_path):
    p = write_spec(tmp_path)
    bad = STANDIN_BASE_SEED + 1
    res = run(p, tmp_path / "out", flight_fn=StandInFlight(fail_seeds=(bad,)))
    rows = res.table.to_pylist()
    assert len(rows) == N_FLIGHTS
    failed = [r for r in rows if r["status"] == "failed"]
    assert [r["seed"] for r in failed] == [bad] * 4  # one per case
    assert all("RuntimeError: stand-in flight fails for seed 101" in r["error"] for r in failed)
    assert all(r["outcome"] is None for r in failed)
    assert all(r["outcome"] is not None for r in rows if r["status"] == "ok")
    assert res.failed == 4
    assert [g.failed for g in res.cases] == [1, 1, 1, 1]
    assert [g.reached.n for g in res.cases] == [2, 2, 2, 2]
    # A second run does not fly the failed ones again, unless asked to.
    again = run(p, tmp_path / "out", flight_fn=StandInFlight())
    assert again.flown == 0 and again.failed == 4
    healed = run(p, tmp_path / "out", flight_fn=StandInFlight(), retry_failed=True)
    assert healed.flown == 4 and healed.failed == 0


def test_a_second_run_flies_only_what_is_missing(tmp_path):
    p = write_spec(tmp_path)
    out = tmp_path / "out"
    first = run(p, out)
    rows_dir = out / ROWS_DIR
    victims = sorted(rows_dir.iterdir())[:5]
    for v in victims:
        v.unlink()
    (rows_dir / "torn.parquet123.tmp").write_bytes(b"PAR1 half a file")
    second = run(p, out)
    assert (second.flown, second.skipped) == (5, N_FLIGHTS - 5)
    assert rows_without_wall(second.table) == rows_without_wall(first.table)
    assert not list(rows_dir.glob("*.tmp"))


def test_local_pool_and_dask_give_the_same_rows(tmp_path):
    from distributed import LocalCluster

    p = write_spec(tmp_path)
    fn = StandInFlight(fail_seeds=(STANDIN_BASE_SEED + 2,))
    serial = run(p, tmp_path / "serial", flight_fn=fn, workers=1)
    pool = run(p, tmp_path / "pool", flight_fn=fn, workers=2)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        dask = run(p, tmp_path / "dask", flight_fn=fn, scheduler=cluster.scheduler_address)
    assert len(serial.table) == N_FLIGHTS
    assert rows_without_wall(pool.table) == rows_without_wall(serial.table)
    assert rows_without_wall(dask.table) == rows_without_wall(serial.table)


KILL_SCRIPT = """
import sys
from noeflight.campaign.runner import run_campaign
from noeflight.testing import StandInFlight, standin_base_seed
run_campaign(sys.argv[1], sys.argv[2], workers=2, progress="lines",
             flight_fn=StandInFlight(sleep_s=0.25), resolver=standin_base_seed)
"""


def _campaign_with_rows(p: Path, out: Path, n_rows: int) -> subprocess.Popen:
    """KILL_SCRIPT's campaign started in a process group of its own, once it has written
    n_rows rows (a 60 s hang guard, not a timing assertion)."""
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(KILL_SCRIPT), str(p), str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: a killpg takes the pool workers too
    )
    rows_dir = out / ROWS_DIR
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        if rows_dir.is_dir() and len(list(rows_dir.glob("*.parquet"))) >= n_rows:
            return proc
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    raise AssertionError("the campaign ended, or wrote no rows, before it could be stopped")


def test_a_campaign_killed_mid_way_resumes_with_every_flight_once(tmp_path):
    p = write_spec(tmp_path)
    out = tmp_path / "out"
    proc = _campaign_with_rows(p, out, 3)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    rows_dir = out / ROWS_DIR
    done_before = {f.stem for f in rows_dir.glob("*.parquet")}
    assert 3 <= len(done_before) < N_FLIGHTS
    partial = pq.read_table(out / "results.parquet").to_pylist()  # readable after the kill
    assert {r["flight_id"] for r in partial} <= done_before

    res = run(p, out)
    assert res.flown == N_FLIGHTS - len(done_before)
    ids = [r["flight_id"] for r in res.table.to_pylist()]
    assert len(ids) == len(set(ids)) == N_FLIGHTS
    assert {f.stem for f in rows_dir.glob("*.parquet")} == set(ids)
    # Rows flown before the kill are the same as a clean campaign's.
    clean = run(p, tmp_path / "clean")
    assert rows_without_wall(res.table) == rows_without_wall(clean.table)


def test_keep_flights_passes_a_folder_per_flight(tmp_path):
    p = write_spec(tmp_path, 'base = "fig6"\nflights_per_case = 2\n')
    spec = load_spec(p)
    planned = plan(spec, tmp_path / "o", standin_base_seed, keep_flights=True)
    assert [pf.task.flight_dir for pf in planned] == [
        str(tmp_path / "o" / "flights" / "case000-seed100"),
        str(tmp_path / "o" / "flights" / "case000-seed101"),
    ]
    assert plan(spec, tmp_path / "o", standin_base_seed, False)[0].task.flight_dir is None


def test_progress_lines_print_one_line_per_flight(tmp_path, capsys):
    p = write_spec(tmp_path, 'base = "fig6"\nflights_per_case = 3\n')
    run(p, tmp_path / "out", progress="lines", flight_fn=StandInFlight(fail_seeds=(101,)))
    lines = [x for x in capsys.readouterr().out.splitlines() if " seed " in x]
    assert len(lines) == 3
    assert lines[1].startswith("2/3 case 0 seed 101: FAILED: RuntimeError")


# ----------------------------------------------------------------------------------- stats
@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        # The Wilson interval is the set of p where the score test does not reject:
        # (k/n - p)^2 = z^2 p (1 - p) / n, a quadratic in p whose roots were solved by hand
        # (z = 1.96) and checked with numpy.roots, e.g. k = 0: upper = z^2/(n + z^2).
        (0, 10, 0.0, 0.27753),
        (10, 10, 0.72247, 1.0),
        (5, 10, 0.23659, 0.76341),
        (1, 10, 0.01788, 0.40415),
        (17, 20, 0.63958, 0.94763),
    ],
)
def test_wilson_interval_against_hand_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=2e-5)
    assert got[1] == pytest.approx(hi, abs=2e-5)


def test_wilson_interval_contains_p_at_the_edges():
    for n in range(1, 60):
        assert wilson_interval(0, n)[0] == 0.0
        assert wilson_interval(n, n)[1] == 1.0


def test_wilson_interval_edge_cases():
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


def test_case_stats_count_outcomes_and_contour():
    def row(outcome, contour, clear, status="ok"):
        return {
            "case": 0,
            "case_label": "c",
            "status": status,
            "outcome": outcome if status == "ok" else None,
            "collided": outcome == "collided",
            "counts_contour": contour,
            "min_clearance_m": clear,
            "mean_agl_m": 3.0,
            "max_agl_m": None if clear is None else clear + 10,
            "max_cross_track_m": None if clear is None else 10.0 * clear,
        }

    rows = [
        row("reached", 0, 2.0),
        row("reached", 1, 4.0),
        row("collided", 0, -1.0),
        row(None, None, None, status="failed"),
    ]
    (g,) = case_stats(rows)
    assert (g.flights, g.failed) == (4, 1)
    assert (g.reached.k, g.reached.n, g.collided.k, g.contour.k) == (2, 3, 1, 1)
    assert g.min_clearance_min_m == -1.0
    assert g.min_clearance_mean_m == pytest.approx(5.0 / 3.0)
    assert g.max_agl_m == 14.0
    # deviation: each flight's largest cross-track, 20, 40 and -10 (a made-up value)
    assert g.cross_track_mean_m == pytest.approx(50.0 / 3.0)
    assert g.cross_track_max_m == 40.0


def test_the_real_loader_validates_every_case_before_anything_flies(tmp_path):
    text = 'base = "demo"\n[sweep]\n"flight.speed_kt" = [10, -5]\n"guidance.law" = ["nope"]\n'
    p = write_spec(tmp_path, text)
    with pytest.raises(ScenarioError) as ei:
        run(p, tmp_path / "out", resolver=scenario_base_seed)
    probs = ei.value.problems
    assert len(probs) == 3, probs
    assert probs[0].startswith("spec.toml: case 0 (flight.speed_kt=10 guidance.law=nope): demo")
    assert "guidance.law" in probs[0]
    assert sum("flight.speed_kt: must be greater than 0" in line for line in probs) == 1


REAL_SCENARIO = """\
name = "campaign-short"
seed = 5
[flight]
speed_kt = 15
clearance_ft = 10
max_time_s = 12
[route]
waypoints = [[0, 0], [200, 0]]
goal_radius_m = 15
[terrain]
kind = "flat"
[[tree]]
at = [40, 1]
height_m = 12
crown_radius_m = 3
"""


@pytest.mark.slow
def test_real_flights_through_the_pool_match_direct_calls(tmp_path):
    from noeflight.campaign.runner import FlightTask, fly_task

    (tmp_path / "short.toml").write_text(REAL_SCENARIO)
    p = write_spec(
        tmp_path,
        'base = "short.toml"\nflights_per_case = 2\n[sweep]\n"guidance.law" = ["paper"]\n',
    )
    res = run_campaign(p, tmp_path / "out", workers=2, progress="off", keep_flights=True)
    rows = res.table.to_pylist()
    assert [(r["status"], r["seed"]) for r in rows] == [("ok", 5), ("ok", 6)], rows[0]["error"]
    for r in rows:
        assert r["scenario"] == "campaign-short"
        assert r["outcome"] in ("reached", "collided", "timeout", "diverged")
        assert r["flight_time_s"] <= 12.0 + 1e-9
        assert json.loads(r["events"]) is not None
        folder = tmp_path / "out" / "flights" / f"case000-seed{r['seed']}"
        saved = json.loads((folder / "summary.json").read_text())
        assert saved["min_clearance_m"] == r["min_clearance_m"]
    # The same flight called directly, in this process: the same numbers (wall times aside).
    src = str((tmp_path / "short.toml").resolve())
    direct = flatten(fly_task(FlightTask("x", 0, 1, src, ('guidance.law="paper"',), 6)))
    for k, v in direct.items():
        if not is_wall(k):
            assert rows[1][k] == v, k


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def test_a_campaign_stopped_by_sigterm_stops_its_workers(tmp_path):
    """`kill` (SIGTERM) of `noe campaign` used to end the parent alone: its pool workers went
    on flying as orphans (one was found alive two hours later)."""
    proc = _campaign_with_rows(write_spec(tmp_path), tmp_path / "out", 2)
    deadline = time.monotonic() + 60.0  # a hang guard, not a timing assertion
    try:
        workers = [c for c in _children(proc.pid) if "spawn_main" in
                   Path(f"/proc/{c}/cmdline").read_bytes().decode(errors="replace")]  # fmt: skip
        assert len(workers) == 2
        os.kill(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=30) != 0
        while time.monotonic() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
            time.sleep(0.05)
        alive = []
        for w in workers:
            try:
                state = Path(f"/proc/{w}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state != "Z":  # a zombie has stopped (its parent, init, reaps it)
                alive.append(w)
        assert alive == []
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
