"""The closed loop end to end: outputs as docs/spec/cli.md lists them, determinism, and
flights over scenes the built-in scenarios were not tuned for (tests/data/scenarios/).

Flights are slow (several seconds each): each is flown once per module and shared.
"""

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly
from noeflight.sim.result import FlightResult
from spec_contract import EVENT_KINDS, LOG_COLUMNS, OUTCOMES, SUMMARY_KEYS

DATA = Path(__file__).parent / "data" / "scenarios"

# Wall-clock quantities differ between two runs of the same flight.
WALL_KEYS = ("wall_time_s", "realtime_factor", "timing_s")


def _same_bits(a, b) -> bool:
    """Two columns identical bit for bit (NaN included, which == and .equals refuse)."""
    if a.type == "string" or str(a.type).startswith("dictionary"):
        return a.to_pylist() == b.to_pylist()
    x, y = a.to_numpy(), b.to_numpy()
    return x.dtype == y.dtype and x.tobytes() == y.tobytes()


def _fly(name: str) -> FlightResult:
    return fly(load_scenario(DATA / f"{name}.toml"))


@pytest.fixture(scope="module")
def gap_row(tmp_path_factory):
    result = _fly("gap_row")
    out = result.save(tmp_path_factory.mktemp("gap_row"))
    return result, out


@pytest.fixture(scope="module")
def gap_row_again(tmp_path_factory):
    result = _fly("gap_row")
    out = result.save(tmp_path_factory.mktemp("gap_row_again"))
    return result, out


# ---------------------------------------------------------------- outputs (cli.md)
@pytest.mark.slow
def test_summary_has_every_key_of_the_spec(gap_row):
    _, out = gap_row
    summary = json.loads((out / "summary.json").read_text())
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    assert missing == []
    assert summary["scenario"] == "gap-row"
    assert summary["outcome"] in OUTCOMES
    assert summary["collided"] is (summary["outcome"] == "collided")
    for e in summary["events"]:
        assert set(e) == {"t", "kind", "detail"}
    kinds = [e["kind"] for e in summary["events"]]
    assert summary["counts"] == {k: kinds.count(k) for k in sorted(set(kinds))}
    assert set(kinds) <= set(EVENT_KINDS) | {"pilot_alert"}
    assert summary["realtime_factor"] == pytest.approx(
        summary["flight_time_s"] / summary["wall_time_s"]
    )


@pytest.mark.slow
def test_log_has_the_named_columns_and_agrees_with_the_summary(gap_row):
    _, out = gap_row
    log = pq.read_table(out / "log.parquet")
    assert [c for c in LOG_COLUMNS if c not in log.column_names] == []
    summary = json.loads((out / "summary.json").read_text())
    t = log.column("t_s").to_numpy()
    n, e = log.column("north_m").to_numpy(), log.column("east_m").to_numpy()
    # One row per slow-loop step (20 Hz), time from 0 to the end of the flight.
    assert t[0] == 0.0 and np.allclose(np.diff(t[:-1]), 0.05)
    assert t[-1] == pytest.approx(summary["flight_time_s"])
    # Independent recomputation of summary values from the log: the summary is the flight's,
    # every plant tick (docs/outputs.md), the log's rows every fifth tick, so they agree to
    # what changes within a tick; a maximum over every tick is at least the rows' maximum.
    chords = np.sum(np.hypot(np.diff(n), np.diff(e)))
    assert chords <= summary["distance_m"] == pytest.approx(chords, rel=1e-4)
    agl = log.column("h_agl_m").to_numpy()
    assert np.nanmax(agl) <= summary["max_agl_m"] == pytest.approx(np.nanmax(agl), abs=0.01)
    assert summary["mean_agl_m"] == pytest.approx(np.mean(agl), abs=0.01)
    assert np.all(np.isfinite(log.column("h_m").to_numpy()))
    # The mode column carries the decision in force, as in the event kinds.
    modes = set(log.column("mode").to_pylist())
    assert modes <= {"direct", "turn_left", "turn_right", "hover_turn", "contour"}
    # Route along east = 0: the cross track is |east| (over every tick: at least the rows').
    xt = np.max(np.abs(e))
    assert xt - 1e-9 <= summary["max_cross_track_m"] == pytest.approx(xt, abs=0.01)


@pytest.mark.slow
def test_same_scenario_twice_same_outputs_bit_for_bit(gap_row, gap_row_again):
    (_, a), (_, b) = gap_row, gap_row_again
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    for k in WALL_KEYS:
        sa.pop(k, None)
        sb.pop(k, None)
    assert sa == sb
    ta, tb = pq.read_table(a / "log.parquet"), pq.read_table(b / "log.parquet")
    assert ta.column_names == tb.column_names
    for c in ta.column_names:
        assert _same_bits(ta.column(c), tb.column(c)), c


@pytest.mark.slow
def test_saved_flight_loads_back(gap_row):
    result, out = gap_row
    back = FlightResult.load(out)
    assert back.summary == json.loads((out / "summary.json").read_text())
    assert [ev.kind for ev in back.events] == [ev.kind for ev in result.events]
    again = pq.read_table(out / "log.parquet")
    assert all(_same_bits(back.log.column(c), again.column(c)) for c in again.column_names)
    assert all(_same_bits(result.log.column(c), again.column(c)) for c in again.column_names)


# ---------------------------------------------------------------- scenes not tuned for
@pytest.mark.slow
def test_row_with_one_gap_goes_through_the_gap(gap_row):
    result, _ = gap_row
    s = result.summary
    assert s["outcome"] == "reached" and not s["collided"] and s["min_clearance_m"] > 0.0
    n, e = result.column("north_m"), result.column("east_m")
    # Crossing the row (north 118..126, crowns to 122 +- 4.5): inside the gap, east 0..40
    # less the crowns (the trees are placed in east <= 0 and >= 40, radius up to 4.5 m).
    at_row = (n > 117.0) & (n < 127.0)
    assert at_row.any()
    assert np.all((e[at_row] > 4.5) & (e[at_row] < 35.5))
    assert s["counts"].get("contour", 0) == 0  # a lateral way exists: no climb


@pytest.fixture(scope="module")
def closed_row():
    return _fly("closed_row")


@pytest.mark.slow
def test_row_with_no_gap_is_climbed_over(closed_row):
    s = closed_row.summary
    assert s["outcome"] == "reached" and not s["collided"]
    assert s["counts"].get("contour", 0) >= 1
    n, h_agl = closed_row.column("north_m"), closed_row.column("h_agl_m")
    over = (n > 116.0) & (n < 124.0)
    # Over the 10 m crowns the centre of gravity is higher than the crowns.
    assert over.any() and np.min(h_agl[over]) > 10.0


@pytest.fixture(scope="module")
def u_dead_end():
    return _fly("u_dead_end")


@pytest.mark.slow
def test_visible_u_dead_end_is_gone_around(u_dead_end):
    s = u_dead_end.summary
    assert s["outcome"] == "reached" and not s["collided"]
    assert s["counts"].get("contour", 0) == 0
    assert s["counts"].get("hover_turn", 0) == 0  # seen from outside: no stop in front of it
    n, e = u_dead_end.column("north_m"), u_dead_end.column("east_m")
    # Abeam the U (north 120..164) the track is outside its arms (|east| > 18 m).
    abeam = (n > 120.0) & (n < 164.0)
    assert abeam.any() and np.all(np.abs(e[abeam]) > 18.0)


@pytest.fixture(scope="module")
def hills_mixed():
    return _fly("hills_woods_houses")


@pytest.mark.slow
def test_hills_with_woods_houses_and_poles_reach_the_goal(hills_mixed):
    s = hills_mixed.summary
    assert s["outcome"] == "reached" and not s["collided"] and s["min_clearance_m"] > 0.0
    assert math.isfinite(s["max_bank_deg"]) and s["max_bank_deg"] < 45.0


# ---------------------------------------------------------------- the VFH+ baseline
@pytest.fixture(scope="module")
def gap_row_vfh():
    sc = load_scenario(DATA / "gap_row.toml")
    sc = sc.model_copy(update={"guidance": sc.guidance.model_copy(update={"law": "vfh"})})
    assert sc.guidance_params().law == "vfh"
    return fly(sc)


@pytest.mark.slow
def test_vfh_baseline_flies_the_gap_row_through_the_gap(gap_row_vfh):
    # make_guidance routes law "vfh" to VfhGuidance; the baseline finds the same gap
    # (east 4.5..35.5 between the crowns at the row, as test_row_with_one_gap_...).
    s = gap_row_vfh.summary
    assert s["outcome"] == "reached" and not s["collided"] and s["min_clearance_m"] > 0.0
    n, e = gap_row_vfh.column("north_m"), gap_row_vfh.column("east_m")
    at_row = (n > 117.0) & (n < 127.0)
    assert at_row.any() and np.all((e[at_row] > 4.5) & (e[at_row] < 35.5))
    assert s["counts"].get("contour", 0) == 0
