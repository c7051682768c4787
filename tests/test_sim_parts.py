"""The closed loop's small parts: rates, cross-track, recorder, flight-folder round trip."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow as pa
import pytest

from noeflight.rates import RateError, RateSchedule
from noeflight.sim.flight_stats import FlightStats
from noeflight.sim.metrics import cross_track, stick_activity, summarise
from noeflight.sim.recorder import NUMERIC_COLUMNS, Recorder
from noeflight.sim.result import Event, FlightResult, Snapshot
from spec_contract import SUMMARY_KEYS

SPEC_SUMMARY_KEYS = set(SUMMARY_KEYS)


def test_rates_divide_the_base_rate():
    s = RateSchedule.build(100.0, {"sensor": 10.0, "slow": 20.0, "fast": 100.0})
    assert s.periods == {"sensor": 10, "slow": 5, "fast": 1}
    assert [k for k in range(0, 31) if s.due("sensor", k)] == [0, 10, 20, 30]
    assert s.time(250) == 2.5  # k * dt, not accumulated


@pytest.mark.parametrize("hz", [30.0, 7.0, 150.0, 0.0])
def test_rates_that_do_not_divide_are_refused_by_name(hz):
    with pytest.raises(RateError, match="sensor"):
        RateSchedule.build(100.0, {"sensor": hz})


def test_cross_track_against_hand_values():
    route = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]])
    n = np.array([50.0, 100.0, 120.0, 50.0, -10.0])
    e = np.array([3.0, 50.0, 50.0, -4.0, 0.0])
    # abeam leg 1 at 3 m; on leg 2; 20 m past leg 2 (east side); 4 m west of leg 1;
    # 10 m behind the start (clamped to the first waypoint).
    np.testing.assert_allclose(cross_track(n, e, route), [3.0, 0.0, 20.0, 4.0, 10.0])


def test_summary_has_every_spec_key_and_hand_values():
    stats = FlightStats(
        ticks=1001,
        distance_m=70.0,
        mean_agl_m=4.0,
        max_agl_m=4.5,
        min_skid_agl_m=1.9,
        mean_skid_agl_m=4.0 - 2.03,
        max_cross_track_m=3.0,
        max_bank_deg=25.0,
        max_pitch_deg=8.0,
        max_speed_mps=7.5,
        max_accel_mps2=math.hypot(3.0, 9.0),
        rms_jerk_mps3=1.5,
        progress_m=69.0,
    )
    events = [Event(0.0, "direct"), Event(3.0, "turn_left", "x"), Event(5.0, "direct")]
    s = summarise(
        scenario="x",
        outcome="reached",
        stats=stats,
        mode_time_s={"direct": 8.0, "turn_left": 2.0},
        route_length_m=75.0,
        events=events,
        min_clearance_m=2.5,
        flight_time_s=10.0,
        wall_time_s=0.5,
        version="0",
    )
    assert SPEC_SUMMARY_KEYS <= set(s)
    assert s["distance_m"] == pytest.approx(70.0)
    assert s["max_bank_deg"] == pytest.approx(25.0)
    assert s["rms_jerk_mps3"] == 1.5
    assert s["max_accel_mps2"] == pytest.approx(math.hypot(3.0, 9.0))
    assert s["mode_time_s"] == {"direct": 8.0, "turn_left": 2.0}
    assert s["contour_frac"] == 0.0
    assert (s["route_length_m"], s["progress_m"]) == (75.0, 69.0)
    assert s["counts"] == {"direct": 2, "turn_left": 1}
    assert s["realtime_factor"] == pytest.approx(20.0)
    assert s["collided"] is False
    json.dumps(s)  # serialisable as it stands


def test_stick_activity_counts_flips_time_at_the_limits_and_the_rate():
    # 100 Hz: 0.2 s at +1, 0.1 s at -1 (a flip), 1 s in the middle, then +1 again 1.1 s after
    # the last -1 (not a flip: slower than STICK_FLIP_WINDOW_S).
    t = np.arange(200) * 0.01
    s = np.zeros(200)
    s[10:30] = 1.0
    s[30:40] = -1.0
    s[150:160] = 0.99  # within 2 % of the travel (2 x 0.02) of +1
    a = stick_activity(t, s, -1.0, 1.0)
    assert a["flips"] == 1
    assert a["at_limit_s"] == pytest.approx(0.4)
    rate = np.diff(s) / 0.01
    assert a["rate_rms"] == pytest.approx(float(np.sqrt(np.mean(rate**2))))


def test_recorder_grows_and_keeps_rows():
    rec = Recorder(2)
    for i in range(5):
        rec.append("direct" if i % 2 else "contour", {"t_s": i * 0.1, "north_m": float(i)})
    table = rec.to_table()
    assert table.num_rows == 5
    assert table.column("north_m").to_pylist() == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert table.column("mode").to_pylist() == ["contour", "direct"] * 2 + ["contour"]
    assert set(NUMERIC_COLUMNS) | {"mode"} == set(table.column_names)


def test_flight_folder_round_trip(tmp_path):
    rec = Recorder(4)
    for i in range(4):
        rec.append("direct", {"t_s": i * 0.05, "north_m": float(i)})
    snap = Snapshot(
        t=1.5,
        range_image=np.full((4, 4), np.inf, dtype=np.float32),
        db_heights=np.arange(9, dtype=np.float32).reshape(3, 3),
        db_seen=np.eye(3, dtype=bool),
        db_origin_ne=(-300.0, -200.0),
        p_W=np.array([1.0, 2.0, -3.0]),
    )
    events = [Event(0.0, "direct", ""), Event(0.1, "database_shift", "north_subgrids=1")]
    summary = {"scenario": "x", "events": [e.to_dict() for e in events], "outcome": "reached"}
    r = FlightResult("x", 'name = "x"\n', rec.to_table(), events, summary, [snap])
    r.save(tmp_path / "f")
    back = FlightResult.load(tmp_path / "f")
    assert back.events == events
    assert back.summary == summary
    assert back.scenario_toml == r.scenario_toml
    assert back.log.to_pandas().equals(r.log.to_pandas())  # NaN-aware, column by column
    (s2,) = back.snapshots
    np.testing.assert_array_equal(s2.db_heights, snap.db_heights)
    np.testing.assert_array_equal(s2.range_image, snap.range_image)
    assert s2.db_origin_ne == snap.db_origin_ne and s2.t == snap.t
    assert isinstance(back.log, pa.Table)
    assert not list((tmp_path / "f").glob("*.tmp*"))  # no temporary left behind
