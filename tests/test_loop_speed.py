"""The closed loop's fast paths give what the plain paths give.

Each fast path is checked against the slower, original way of computing the same thing,
bit for bit: the threaded and the background ray casts against one thread, the pending scan
against ``scan``, the scalar database look-up against the vectorised one, the log row against
the dict row, the compiled divergence test against the Python one. The sensor pipeline
(a named latency) is checked for determinism and for the latency itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.frames import euler_to_quat, quat_to_dcm
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.params import DatabaseParams, SensorParams
from noeflight.sensing.rangefinder import RangeSensor
from noeflight.sim.loop import _diverged, _diverged_code
from noeflight.sim.recorder import Recorder
from noeflight.vehicle.state import N_STATE, SL_Q, SL_V
from noeflight.world.obstacles import Tree
from noeflight.world.terrain import HillsTerrain
from noeflight.world.world import World

EXT = (-300.0, 300.0, -300.0, 300.0)


@pytest.fixture(scope="module")
def woods():
    terrain = HillsTerrain(4.0, 150.0, np.random.default_rng(2))
    rng = np.random.default_rng(3)
    trees = [
        Tree(at=(float(n), float(e)), height_m=float(h), crown_radius_m=3.0).solid(terrain)
        for n, e, h in zip(
            rng.uniform(20, 250, 40), rng.uniform(-80, 80, 40), rng.uniform(8, 15, 40), strict=True
        )
    ]
    world = World(terrain, trees, EXT)
    yield world
    world.close()


def _R(phi_deg, theta_deg, psi_deg):
    return quat_to_dcm(
        euler_to_quat(math.radians(phi_deg), math.radians(theta_deg), math.radians(psi_deg))
    )


def _pose(world, k):
    n, e = 5.0 * k, 3.0 * (k % 5)
    h = float(world.ground_height(np.array([n]), np.array([e]))[0]) + 4.0
    return np.array([n, e, -h]), _R(2.0 * (k % 3), -3.0, 7.0 * k)


def test_threaded_and_background_casts_equal_one_thread(woods):
    sensor = RangeSensor(SensorParams(), woods, np.random.default_rng(0))
    for k in range(6):
        p, R = _pose(woods, k)
        sensor.scan(p, R)  # fills the sensor's ray buffers for this pose
        o, d = sensor._origins.copy(), sensor._dirs_W.copy()
        ref = woods.cast_rays(o, d, threads=1, max_range_m=250.0)
        assert np.isfinite(ref).sum() > 1000  # trees and hills in view
        for threads in (2, 3):
            got = woods.cast_rays(o, d, threads=threads, max_range_m=250.0)
            assert got.tobytes() == ref.tobytes()
        job = woods.cast_rays_start(o, d, helpers=1, max_range_m=250.0)
        assert job.finish().tobytes() == ref.tobytes()
        assert job.finish() is job.finish()  # finishing twice returns the same result


def test_pending_scan_is_the_frame_scan_gives(woods):
    prm = SensorParams(noise_m=0.3)
    a = RangeSensor(prm, woods, np.random.default_rng(5), threads=1)
    b = RangeSensor(prm, woods, np.random.default_rng(5), threads=1)
    for k in range(4):
        p, R = _pose(woods, k)
        fa = a.scan(p, R)
        pending = b.scan_start(p, R)
        with pytest.raises(RuntimeError):
            b.scan(p, R)  # the buffers are in use until the pending frame is finished
        with pytest.raises(RuntimeError):
            b.scan_start(p, R)
        fb = pending.finish()
        assert fa.ranges.tobytes() == fb.ranges.tobytes()
        assert fa.points_W.tobytes() == fb.points_W.tobytes()
        assert np.array_equal(fa.valid, fb.valid)


def test_scalar_height_equals_vectorised_height():
    def prior(n, e):
        return 0.01 * np.asarray(n) - 0.02 * np.asarray(e) + 3.0

    db = InertialDatabase(prior, (10.0, -20.0), DatabaseParams())
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(-100, 100, 60), rng.uniform(-100, 100, 60)])
    db.fuse(np.column_stack([pts, -rng.uniform(5, 15, 60)]))
    # inside, on cell edges, outside the 700 m window, and non-finite
    n = np.concatenate([pts[:, 0], [db.origin_ne[0], 2000.0, -5000.0, np.nan, np.inf]])
    e = np.concatenate([pts[:, 1], [db.origin_ne[1], 0.0, 1.0, 0.0, 0.0]])
    with np.errstate(invalid="ignore"):  # the vectorised path casts NaN to an index
        vec = db.height_at(n, e)
    one = np.array([db.height_at_point(a, b) for a, b in zip(n, e, strict=True)])
    assert vec.tobytes() == one.tobytes()


def test_log_row_by_index_equals_dict_row():
    cols = ("t_s", "north_m", "speed_mps", "clearance_m")
    a, b = Recorder(2), Recorder(2)  # too small: both grow
    idx = b.index(cols)
    for i in range(5):
        vals = [0.05 * i, 1.0 + i, np.float64(7.5) / (i + 1), math.nan if i == 2 else 0.1 * i]
        a.append("turn_left" if i % 2 else "direct", dict(zip(cols, vals, strict=True)))
        b.append_values("turn_left" if i % 2 else "direct", idx, vals)
    ta, tb = a.to_table(), b.to_table()
    assert ta.column_names == tb.column_names
    for c in ta.column_names:  # bit for bit, NaN in the untouched columns alike
        if c == "mode":
            assert ta.column(c).to_pylist() == tb.column(c).to_pylist()
        else:
            assert ta.column(c).to_numpy().tobytes() == tb.column(c).to_numpy().tobytes()
    assert b.array("north_m").tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert math.isnan(b.array("h_m")[0])


@pytest.mark.parametrize(
    "case",
    ["level", "nan", "roll 81", "pitch -81", "roll 79", "speed 121", "speed 119", "inf vel"],
)
def test_compiled_divergence_test_agrees(case):
    x = np.zeros(N_STATE)
    phi, theta, speed = 0.0, 0.0, 10.0
    if case.startswith("roll"):
        phi = float(case.split()[1])
    if case.startswith("pitch"):
        theta = float(case.split()[1])
    if case.startswith("speed"):
        speed = float(case.split()[1])
    x[SL_Q] = euler_to_quat(math.radians(phi), math.radians(theta), 0.3)
    x[SL_V] = speed * np.array([0.6, 0.0, 0.8])
    if case == "nan":
        x[0] = np.nan
    if case == "inf vel":
        x[SL_V][1] = np.inf
    lim = math.radians(80.0)
    message = _diverged(x, lim)
    assert bool(_diverged_code(x, lim, 120.0)) == bool(message)
    assert bool(message) == (case in ("nan", "roll 81", "pitch -81", "speed 121", "inf vel"))


# ---------------------------------------------------------------- the sensor pipeline
def _short_fig6(max_time_s: float):
    from noeflight.scenario.load import load_scenario

    return load_scenario("fig6", overrides=[("flight.max_time_s", max_time_s)])


def test_pipeline_fuses_each_frame_one_sensor_period_later():
    from noeflight.sim.loop import fly

    sc = _short_fig6(0.5)
    plain = fly(sc, snapshots=(0.0, 0.1), sensor_pipeline=False)
    piped = fly(sc, snapshots=(0.0, 0.1), sensor_pipeline=True)
    a0, a1 = plain.snapshots
    b0, b1 = piped.snapshots
    # the first frame is cast at once in both (the sensor was on before the flight began)
    assert a0.t == 0.0 and b0.t == 0.0
    assert a0.range_image.tobytes() == b0.range_image.tobytes()
    # the next one: taken at t = 0.1 from the same pose, fused one period later when piped
    assert a1.t == pytest.approx(0.1) and b1.t == pytest.approx(0.2)
    assert a1.range_image.tobytes() == b1.range_image.tobytes()
    assert a1.db_heights.tobytes() == b1.db_heights.tobytes()
    assert np.isfinite(a1.range_image).sum() > 1000


@pytest.mark.slow
def test_pipeline_flight_is_deterministic():
    from noeflight.sim.loop import fly

    sc = _short_fig6(20.0)
    r1 = fly(sc, sensor_pipeline=True)
    r2 = fly(sc, sensor_pipeline=True, sensor_threads=1)
    for c in r1.log.column_names:
        x, y = r1.log.column(c), r2.log.column(c)
        if c == "mode":
            assert x.to_pylist() == y.to_pylist()
        else:
            assert x.to_numpy().tobytes() == y.to_numpy().tobytes()
    assert r1.events == r2.events


def test_background_cast_chunks_halve_and_cover_the_batch():
    from noeflight.world.world import _halving_bounds

    b = _halving_bounds(16384, 256)
    assert b.tolist() == [0, 8192, 12288, 14336, 15360, 15872, 16128, 16384]
    assert _halving_bounds(100, 256).tolist() == [0, 100]
    assert _halving_bounds(0, 256).tolist() == [0]
