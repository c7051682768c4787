"""The packet ray caster (noeflight.world.embree_packets) against embreex, the reference."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from noeflight.frames import euler_to_quat, quat_to_dcm
from noeflight.scenario.errors import ScenarioError
from noeflight.scenario.load import load_scenario
from noeflight.sensing.params import SensorParams
from noeflight.sensing.rangefinder import RangeSensor
from noeflight.world import embree_packets as EP
from noeflight.world import world as W
from noeflight.world.build import build_world
from noeflight.world.terrain import FlatTerrain

TOL_M = 1e-4  # every ray within 1e-4 m of embreex


@pytest.fixture(scope="module")
def fig6_world():
    world = build_world(load_scenario("fig6"))
    yield world
    world.close()


def _poses(world, count):
    """The poses of benchmarks/bench_sensor.py: along the first leg, weaving, 4 m up."""
    for k in range(count):
        n = -100.0 + 5.0 * k
        e = 10.0 * math.sin(k / 7.0)
        h = float(world.ground_height(np.array([n]), np.array([e]))[0]) + 4.0
        R = quat_to_dcm(euler_to_quat(0.03 * math.sin(k), -0.05, 0.2 * math.sin(k / 5.0)))
        yield np.array([n, e, -h]), R


def _same(a: np.ndarray, b: np.ndarray) -> None:
    hit_a, hit_b = np.isfinite(a), np.isfinite(b)
    assert np.array_equal(hit_a, hit_b)  # the same rays hit something
    assert np.max(np.abs(a[hit_a].astype(float) - b[hit_b]), initial=0.0) <= TOL_M


def test_default_is_the_packet_caster(fig6_world):
    assert SensorParams().ray_caster == "packet"
    assert fig6_world.ray_caster == "packet"
    assert fig6_world.ray_caster_fallback is None


def test_sensor_frames_equal_embreex(fig6_world):
    sensor = RangeSensor(SensorParams(), fig6_world, np.random.default_rng(0))
    hits = 0
    for p, R in _poses(fig6_world, 30):
        frame = sensor.scan(p, R)
        ref = fig6_world.cast_rays(
            sensor._origins, sensor._dirs_W, max_range_m=250.0, caster="embreex"
        )
        _same(frame.ranges.ravel(), ref)
        hits += int(np.isfinite(ref).sum())
    assert hits > 30 * 5000  # ground and trees in view, not an empty sky


@pytest.mark.parametrize("n", [1, 15, 16, 17, 1000])
def test_any_batch_size(fig6_world, n):
    """Partial packets (idle lanes) and rays from anywhere, in any direction."""
    rng = np.random.default_rng(n)
    o = np.column_stack(
        [rng.uniform(-100, 900, n), rng.uniform(-150, 150, n), rng.uniform(-40, -5, n)]
    ).astype(np.float32)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d.astype(np.float32)
    for max_range in (np.inf, 120.0):
        got = fig6_world.cast_rays(o, d, max_range_m=max_range)
        ref = fig6_world.cast_rays(o, d, max_range_m=max_range, caster="embreex")
        _same(got, ref)
        split = np.concatenate(
            [fig6_world.cast_rays(o[:k], d[:k], max_range_m=max_range) for k in (n // 2,)]
            + [fig6_world.cast_rays(o[n // 2 :], d[n // 2 :], max_range_m=max_range)]
        )
        assert split.tobytes() == got.tobytes()  # a ray's distance does not depend on its batch


def test_caster_thread_and_caller_give_the_same_frame(fig6_world):
    sensor = RangeSensor(SensorParams(), fig6_world, np.random.default_rng(0), threads=2)
    for k, (p, R) in enumerate(_poses(fig6_world, 8)):
        ref = sensor.scan(p, R).ranges.copy()
        pending = sensor.scan_start(p, R)
        if k % 2:  # let the caster thread take it, or finish at once (the caller casts)
            import time

            time.sleep(0.005)
        assert pending.finish().ranges.tobytes() == ref.tobytes()
    fig6_world.stop_threads()  # and a new start after a stop starts the thread again
    p, R = next(_poses(fig6_world, 1))
    assert sensor.scan_start(p, R).finish().ranges.tobytes() == sensor.scan(p, R).ranges.tobytes()
    fig6_world.stop_threads()


def test_packet_scene_refuses_misuse(fig6_world):
    scene = fig6_world._packets
    o = np.zeros((4, 3), np.float32)
    with pytest.raises(ValueError):
        scene.start(o, o, np.zeros(4))  # float64 out
    with pytest.raises(RuntimeError):
        scene.finish()  # nothing started


def test_fallback_to_embreex_is_logged_once(monkeypatch, caplog):
    def unavailable():
        raise EP.PacketCasterUnavailable("no libembree4 (test)")

    monkeypatch.setattr(EP, "_LIB", None)
    monkeypatch.setattr(EP, "library_path", unavailable)
    monkeypatch.setattr(W, "_FALLBACKS_LOGGED", set())
    ext = (-50.0, 50.0, -50.0, 50.0)
    o = np.array([[0.0, 0.0, -12.0]], np.float32)
    d = np.array([[0.0, 0.0, 1.0]], np.float32)
    with caplog.at_level(logging.WARNING, logger="noeflight.world.world"):
        worlds = [W.World(FlatTerrain(2.0), [], ext) for _ in range(2)]
        for w in worlds:
            assert w.ray_caster == "embreex"
            assert "no libembree4 (test)" in w.ray_caster_fallback
            assert w.cast_rays(o, d)[0] == pytest.approx(10.0, abs=1e-4)
            with pytest.raises(RuntimeError, match="packet caster is not loaded"):
                w.cast_rays(o, d, caster="packet")
            w.close()
    records = [r for r in caplog.records if "packet ray caster unavailable" in r.getMessage()]
    assert len(records) == 1
    assert "no libembree4 (test)" in records[0].getMessage()


def test_scenario_key():
    sc = load_scenario("fig6", overrides=['sensor.ray_caster="embreex"'])
    assert sc.sensor_params().ray_caster == "embreex"
    world = build_world(sc)
    assert world.ray_caster == "embreex"
    world.close()
    with pytest.raises(ScenarioError, match="sensor.ray_caster"):
        load_scenario("fig6", overrides=['sensor.ray_caster="optix"'])


@pytest.mark.slow
def test_same_flight_with_either_caster():
    """The demo flight with the packet caster is the embreex flight bit for bit (the same
    distances, so the same database, guidance and log)."""
    from noeflight.sim.loop import fly

    logs = []
    for caster in ("packet", "embreex"):
        sc = load_scenario("demo", overrides=[f'sensor.ray_caster="{caster}"'])
        r = fly(sc)
        log = {c: r.log.column(c).to_numpy().tobytes() for c in r.log.column_names if c != "mode"}
        log["mode"] = r.log.column("mode").to_pylist()
        logs.append(log)
    assert logs[0] == logs[1]
