"""The [[sensor]] suite: passive motion-stereo ranging, the steered laser, their fusion.

Scenes are hand-placed triangles (``tests/triangle_scenes.py``); the expected statistics come
from the model's formulas worked by hand (docs/sensing.md, "Passive ranging"): the fraction of
pixels with a feature, sigma_r = r^2 sigma_a / (b sin theta), no range without a baseline.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from noeflight.scenario.load import loads_scenario
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.fusion import SuiteFusion
from noeflight.sensing.laser import LaserRanger, aim_point
from noeflight.sensing.params import (
    DatabaseParams,
    FusionParams,
    IdealSensorParams,
    LaserSensorParams,
    PassiveSensorParams,
)
from noeflight.sensing.passive import OTHER, TERRAIN, WIRE, PassiveRanger, world_classifier
from noeflight.sensing.suite import SensorSuite
from triangle_scenes import TriangleScene, box_triangles

L = 3000.0
IDENTITY = np.eye(3)


def ground(h: float = 0.0) -> np.ndarray:
    z = -h
    return np.array(
        [[[-L, -L, z], [L, -L, z], [L, L, z]], [[-L, -L, z], [L, L, z], [-L, L, z]]],
        dtype=np.float32,
    )


def wall_north(n: float, half: float = 500.0) -> np.ndarray:
    """A vertical plane facing south at north = n, from 500 m below to 500 m above."""
    return np.array(
        [
            [[n, -half, half], [n, half, half], [n, half, -half]],
            [[n, -half, half], [n, half, -half], [n, -half, -half]],
        ],
        dtype=np.float32,
    )


def everything_other(points):
    return np.full(len(points), OTHER, dtype=np.int8)


def ground_at_zero(points):
    cls = np.full(len(points), OTHER, dtype=np.int8)
    cls[np.abs(points[:, 2]) < 0.25] = TERRAIN
    return cls


def passive(scene, seed=0, classifier=everything_other, **kw) -> PassiveRanger:
    kw = {"mount_forward_m": 0.0, "mount_down_m": 0.0, "look_down_deg": 0.0, **kw}
    p = dataclasses.replace(PassiveSensorParams(name="p"), **kw)
    return PassiveRanger(p, scene, np.random.default_rng(seed), classifier)


def test_features_are_a_seeded_sparse_subset_of_density_feature_density():
    scene = TriangleScene(wall_north(50.0))
    s = passive(scene, feature_density=0.2, max_rel_sigma=1.0)
    # flying east, sideways to the wall: a baseline everywhere (theta near 90 deg)
    f = s.scan(np.zeros(3), IDENTITY, np.array([0.0, 8.0, 0.0]))
    n = s.params.pixels**2
    frac = np.isfinite(f.image).sum() / n  # every pixel sees the wall
    # binomial: 0.2 +- 4 sigma, sigma = sqrt(0.2 * 0.8 / 16384) = 0.0031
    assert abs(frac - 0.2) < 4 * math.sqrt(0.2 * 0.8 / n)
    g = passive(scene, feature_density=0.2, max_rel_sigma=1.0)
    f2 = g.scan(np.zeros(3), IDENTITY, np.array([0.0, 8.0, 0.0]))
    np.testing.assert_array_equal(f.image, f2.image)  # same seed, same frame
    h = passive(scene, seed=1, feature_density=0.2, max_rel_sigma=1.0)
    f3 = h.scan(np.zeros(3), IDENTITY, np.array([0.0, 8.0, 0.0]))
    assert not np.array_equal(np.isfinite(f.image), np.isfinite(f3.image))


def test_no_range_at_all_when_hovering():
    scene = TriangleScene(np.concatenate([wall_north(30.0), ground(-3.0)]))
    s = passive(scene, max_rel_sigma=1.0)
    for v in (np.zeros(3), np.array([0.2, 0.0, 0.0])):  # b = 0.2 m < min_baseline_m 0.5 m
        f = s.scan(np.zeros(3), IDENTITY, v)
        assert len(f.points_W) == 0 and not np.isfinite(f.image).any()
    assert len(s.scan(np.zeros(3), IDENTITY, np.array([0.0, 1.0, 0.0])).points_W) > 0


def test_range_error_grows_with_the_square_of_the_range():
    # a wall straight to the east; flying north: the wall's centre pixels are at theta ~ 90 deg
    v = np.array([5.0, 0.0, 0.0])
    R_east = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # nose east
    errors = {}
    for r0 in (20.0, 40.0):
        tris = wall_north(r0)[:, :, [1, 0, 2]]  # the plane east = r0
        scene = TriangleScene(np.ascontiguousarray(tris))
        s = passive(scene, feature_density=1.0, max_rel_sigma=1.0, fov_deg=10.0, pixels=32)
        e = []
        for _ in range(20):
            f = s.scan(np.zeros(3), R_east, v)
            true_r = r0 / f.dirs_W[:, 1]
            e.append(f.ranges_m - true_r)
            # the reported sigma is the model's: r^2 sigma_a / (b sin theta)
            sin_t = np.sqrt(1.0 - f.dirs_W[:, 0] ** 2)
            expect = true_r**2 * s.sigma_a_rad / (5.0 * 1.0 * sin_t)
            np.testing.assert_allclose(f.sigma_m, expect, rtol=1e-5)
        errors[r0] = float(np.std(np.concatenate(e)))
    # sigma_a = 0.5 px x 10 deg / 32 = 2.73 mrad, b = 5 m: 0.218 m at 20 m, 0.873 m at 40 m
    sig_a = 0.5 * math.radians(10.0) / 32
    assert errors[20.0] == pytest.approx(400 * sig_a / 5.0, rel=0.05)
    assert errors[40.0] / errors[20.0] == pytest.approx(4.0, rel=0.08)


def test_error_grows_towards_the_focus_of_expansion_and_vanishes_there():
    # flying north straight at a wall 40 m ahead: theta is the pixel's angle off the boresight
    scene = TriangleScene(wall_north(40.0))
    s = passive(scene, feature_density=1.0, max_rel_sigma=0.1, fov_deg=90.0, pixels=64)
    v = np.array([20.0, 0.0, 0.0])  # b = 20 m
    f = s.scan(np.zeros(3), IDENTITY, v)
    theta = np.degrees(np.arccos(np.clip(f.dirs_W[:, 0], -1, 1)))
    # kept only where r^2 sigma_a / (b sin theta) <= 0.1 r, i.e. sin theta >= r sigma_a / (0.1 b)
    sig_a = 0.5 * math.radians(90.0) / 64
    r = f.ranges_m
    assert theta.min() > 0
    r_true = 40.0 / f.dirs_W[:, 0]
    assert np.all(np.sin(np.radians(theta)) >= r_true * sig_a / (0.1 * 20.0) * (1 - 1e-6))
    # none near the FOE: sin(theta) >= (40 m / cos theta) x 12.3 mrad / 2 m, i.e. theta >= 14.6 deg
    assert theta.min() > 14.0
    # the measured error, scaled by b sin(theta) / r^2, has the disparity error's spread at
    # every angle off the direction of travel: the error itself grows as 1 / sin(theta)
    z = (r - r_true) * 20.0 * np.sin(np.radians(theta)) / r_true**2
    near, far = (theta > 14) & (theta < 22), theta > 32
    assert near.sum() > 300 and far.sum() > 300
    for band in (near, far):
        assert np.std(z[band]) == pytest.approx(sig_a, rel=0.1)
    assert np.std((r - r_true)[near]) > 1.5 * np.std((r - r_true)[far] / (r_true[far] / 40) ** 2)


def test_flat_ground_far_away_is_featureless():
    scene = TriangleScene(ground(-3.5))  # the ground 3.5 m below the sensor at h = 0
    s = passive(scene, classifier=lambda p: np.full(len(p), TERRAIN, np.int8), feature_density=0.5,
                max_rel_sigma=1.0, look_down_deg=10.0, ground_feature_range_m=60.0)  # fmt: skip
    counts = np.zeros(8)
    cand = np.zeros(8)
    for _ in range(10):
        f = s.scan(np.zeros(3), IDENTITY, np.array([0.0, 8.0, 0.0]))
        r = np.where(np.isfinite(f.image.ravel()), f.image.ravel(), np.nan)
        true = s.camera.scan(np.zeros(3), IDENTITY).ranges.ravel()
        assert np.all(np.isnan(r[true >= 60.0]))  # nothing beyond the texture range
        ok = np.isfinite(true)
        bins = np.clip((np.where(ok, true, 0.0) // 10).astype(int), 0, 7)
        np.add.at(cand, bins[ok], 1)
        np.add.at(counts, bins[ok & np.isfinite(r)], 1)
    frac = counts[1:5] / cand[1:5]  # 10-50 m: 0.5 x (1 - r/60) at the bin centres
    expect = 0.5 * (1 - (np.arange(1, 5) * 10 + 5) / 60.0)
    np.testing.assert_allclose(frac, expect, atol=0.03)


def test_wires_carry_few_features():
    from noeflight.scenario.load import loads_scenario
    from noeflight.world.build import build_world

    sc = loads_scenario(
        'name = "w"\n[route]\nwaypoints = [[0, 0], [200, 0]]\n'
        "[[pole]]\nat = [40, -20]\nheight_m = 10\n[[pole]]\nat = [40, 20]\nheight_m = 10\n"
        "[[wire]]\nfrom = [40, -20]\nto = [40, 20]\nheight_m = 9.5\nradius_m = 0.3\n"
    )
    world = build_world(sc)
    classify = world_classifier(world)
    pts = np.array([[40.0, 0.0, -9.5 + 0.3], [40.0, -20.0, -5.0 + 0.15], [10.0, 0.0, 0.0]])
    # on top of the wire (its radius below the axis), on the pole's side, on the ground
    pts[1] = [40.0 - 0.15, -20.0, -5.0]
    assert classify(pts).tolist() == [WIRE, OTHER, TERRAIN]


def fused_flat_flight(fusion: FusionParams, frames: int = 60, seed: int = 4):
    """A passive imager flown north at 8 m/s over flat empty ground, 3.5 m up, its frames
    fused with ``fusion``. Returns the database."""
    scene = TriangleScene(ground(0.0))
    s = passive(scene, seed=seed, classifier=ground_at_zero, feature_density=0.5,
                look_down_deg=10.0, disparity_sigma_px=1.0, max_rel_sigma=0.2)  # fmt: skip
    db = InertialDatabase(lambda n, e: np.zeros(np.shape(n)), (0.0, 0.0), DatabaseParams())
    fuser = SuiteFusion(db, fusion)
    for k in range(frames):
        p = np.array([0.8 * k - 40.0, 0.0, -3.5])
        fuser.fuse(s.scan(p, IDENTITY, np.array([8.0, 0.0, 0.0]), 0.1 * k))
    return db


def test_noisy_passive_returns_raise_no_phantom_obstacle():
    db = fused_flat_flight(FusionParams())
    assert db.seen.sum() > 200  # the ground near the track is mapped
    # no rise at all that the guidance could take for something standing (obstacle_rise_m is
    # 3 m; the altitude profile follows smaller rises): within 0.5 m above the true ground,
    # and no hole below the prior (exact here: prior_error 0)
    h = db.heights[db.seen]
    assert float(h.max()) < 0.5 and float(h.min()) >= 0.0
    # the literal max rule on the same returns (one return raises a cell) does raise some
    plain = fused_flat_flight(FusionParams(confirm_returns=1, height_sigmas=0.0))
    assert float(plain.heights[plain.seen].max()) > 1.0


def test_passive_carving_never_declares_an_obstacle_free():
    # a wall 30 m ahead across the route: every cell the database calls known (seen, or looked
    # over below a ceiling) must not claim the wall's cells lower than the wall's top
    tris = np.concatenate([ground(0.0), box_triangles((60.0, 0.0), (0.25, 40.0), 0.0, 8.0)])
    scene = TriangleScene(tris)
    s = passive(scene, seed=2, classifier=ground_at_zero, feature_density=0.5,
                look_down_deg=10.0, max_rel_sigma=0.2)  # fmt: skip
    db = InertialDatabase(lambda n, e: np.zeros(np.shape(n)), (0.0, 0.0), DatabaseParams())
    fusion = SuiteFusion(db)
    for k in range(40):
        p = np.array([0.8 * k, 2.0 * math.sin(0.3 * k), -3.5])
        fusion.fuse(s.scan(p, IDENTITY, np.array([8.0, 0.6 * math.cos(0.3 * k), 0.0]), 0.1 * k))
    i, j, _ = db.cell_index(np.array([60.0]), np.arange(-30.0, 30.0, 2.0))
    wall_cells_ceiling = db.ceiling[i, j]
    assert np.all(wall_cells_ceiling >= 8.0 - 1e-3)  # never carved below the top
    seen = db.seen[i, j]
    assert np.all(db.heights[i, j][seen] > 5.0)  # seen wall cells stand tall


def ideal_p(**kw):
    return IdealSensorParams(name="i", **kw)


def test_laser_budget_emissions_and_aim():
    scene = TriangleScene(ground(0.0))
    db = InertialDatabase(lambda n, e: np.zeros(np.shape(n)), (0.0, 0.0), DatabaseParams())
    p = LaserSensorParams(name="l", max_duty=0.1, steered=False)
    laser = LaserRanger(p, scene, np.random.default_rng(0), lookahead_m=30.0, half_width_m=9.7)
    emitted = [laser.scan(np.array([0, 0, -3.5]), IDENTITY, None, db).emitted for _ in range(95)]
    assert sum(emitted) == 9  # every tenth frame, never ahead of the budget
    assert all(sum(emitted[: k + 1]) <= 0.1 * (k + 1) + 1e-9 for k in range(95))
    # steered: the nearest unknown point of the corridor, on the ground
    aim, need = aim_point((0.0, 0.0), (100.0, 0.0), 0.0, 30.0, 9.7, db)
    assert need and aim.tolist() == [2.0, 0.0, 0.0]  # AIM_MIN_M: a cell ahead
    i, j, _ = db.cell_index(np.arange(0, 40.0, 1.0), np.zeros(40))
    db.ceiling[i, j] = 5.0  # the centre line is known out to 40 m: the left edge comes next
    aim, need = aim_point((0.0, 0.0), (100.0, 0.0), 0.0, 30.0, 9.7, db)
    assert need and aim.tolist() == [2.0, -9.7, 0.0]
    db.ceiling[:] = 5.0
    aim, need = aim_point((0.0, 0.0), (100.0, 0.0), 0.0, 30.0, 9.7, db)
    assert not need and aim[:2].tolist() == pytest.approx([30.0, 0.0])


def test_steered_laser_looks_at_the_flight_volume_and_the_unknown_ground_in_turn():
    scene = TriangleScene(ground(0.0))
    db = InertialDatabase(lambda n, e: np.zeros(np.shape(n)), (0.0, 0.0), DatabaseParams())

    class Out:  # the guidance's output: a path north, the altitude profile at 5 m
        path_end_ne = (100.0, 0.0)
        h_cmd_m = 5.0

    p = LaserSensorParams(name="l", max_duty=0.25)
    laser = LaserRanger(p, scene, np.random.default_rng(0), lookahead_m=46.0, half_width_m=9.7)
    pose = np.array([0.0, 0.0, -3.5])
    frames = [laser.scan(pose, IDENTITY, Out(), db) for _ in range(16)]
    assert [f.emitted for f in frames] == [False, False, False, True] * 4
    aims = [f.aim_W.tolist() for f in frames if f.emitted]
    # from the mount 4.5 m ahead: the unknown ground 2 m on, then the volume 46 m on at 5 m
    assert aims[0] == pytest.approx([6.5, 0.0, 0.0]) and aims[1] == pytest.approx([50.5, 0, 5])
    assert aims[2] == aims[0] and aims[3] == aims[1]
    ground_frame = next(f for f in frames if f.emitted)
    # its beams land on the ground around the aim point (noise 5 cm: within 5 sigma)
    assert np.abs(ground_frame.points_W[:, 2]).max() < 5 * 0.05
    central = int(np.argmax(ground_frame.dirs_W @ ground_frame.boresight_W))
    assert ground_frame.points_W[central, :2] == pytest.approx([6.5, 0.0], abs=0.3)
    # hovering (slower than GROUND_FIRST_MPS): the unknown ground at every emission
    hover = [laser.scan(pose, IDENTITY, Out(), db, v_W=np.zeros(3)) for _ in range(8)]
    assert [f.aim_W.tolist() for f in hover if f.emitted] == [pytest.approx([6.5, 0, 0])] * 2
    db.ceiling[:] = 5.0  # everything known: the flight volume only
    more = [laser.scan(pose, IDENTITY, Out(), db) for _ in range(8)]
    assert [f.aim_W.tolist() for f in more if f.emitted] == [pytest.approx([50.5, 0, 5])] * 2


def test_suite_fuses_each_sensor_after_its_latency():
    scene = TriangleScene(np.concatenate([ground(0.0), box_triangles((40.0, 0.0), (2, 2), 0, 6)]))
    db = InertialDatabase(lambda n, e: np.zeros(np.shape(n)), (0.0, 0.0), DatabaseParams())
    params = [ideal_p(rate_hz=5.0, latency_s=0.3), LaserSensorParams(name="l", steered=False)]
    suite = SensorSuite(params, scene, [np.random.default_rng(i) for i in range(2)], db, 100.0,
                        speed_mps=7.7, half_width_m=9.7)  # fmt: skip
    p = np.array([0.0, 0.0, -3.5])
    v = np.array([7.7, 0.0, 0.0])
    fused_at = {}
    for k in range(0, 61):
        if suite.due(k):
            for f in suite.tick(k, p, IDENTITY, v, None):
                fused_at.setdefault(f.name, []).append((round(f.t_s * 100), k))
    # the ideal sensor: captured every 20 ticks, fused 30 ticks later (tick 0 at once)
    assert fused_at["i"] == [(0, 0), (20, 50)]
    # the laser (10 Hz, no latency, 10 % duty) emits in its tenth frame (t = 0.9 s > 0.6 s:
    # none yet) and is fused with the frame it took, with no returns before
    assert [c for c, _ in fused_at["l"]] == [0, 10, 20, 30, 40, 50, 60]
    log = suite.log_table()
    assert log.num_rows == 4 + 7
    summary = suite.summary(0.6)
    assert summary["sensors"]["l"]["emitting_frames"] == 0 and summary["emission_frac"] == 0.0


def test_sensor_list_in_a_scenario():
    head = 'name = "s"\n[route]\nwaypoints = [[0, 0], [200, 0]]\n'
    s = loads_scenario(head + '[[sensor]]\nkind = "passive"\n[[sensor]]\nkind = "laser"\n')
    kinds = [p.kind for p in s.sensor_list()]
    assert kinds == ["passive", "laser"]
    assert s.sensor_params().fov_deg == PassiveSensorParams().fov_deg  # the primary
    assert [p.name for p in s.sensor_list()] == ["passive0", "laser1"]
    assert loads_scenario(head).sensor_list() is None  # no list: the one ideal sensor


SUITE_FLIGHT = """
name = "suite-flight"
seed = 5
[flight]
max_time_s = 8
[route]
waypoints = [[0, 0], [200, 0]]
[[tree]]
at = [60, 4]
height_m = 12
crown_radius_m = 3
[[sensor]]
kind = "passive"
[[sensor]]
kind = "laser"
max_duty = 0.2
"""


def test_a_suite_flight_is_seeded_budgeted_logged_and_saved(tmp_path):
    from noeflight.sim.loop import fly
    from noeflight.sim.result import FlightResult

    sc = loads_scenario(SUITE_FLIGHT)
    a = fly(sc, snapshots=[4.0], sensor_threads=1)
    b = fly(sc, snapshots=[4.0], sensor_threads=1)
    assert a.log.equals(b.log) and a.events == b.events  # same seed, same flight
    assert a.sensor_log.to_pandas().equals(b.sensor_log.to_pandas())  # (NaN aims equal)
    s = a.summary
    laser = s["sensors"]["laser1"]
    # 10 Hz for 8 s: 81 frames (t = 0 .. 8 s), at most 20 % of them emitting
    assert laser["frames"] == 81 and laser["emitting_frames"] == 16
    # emitting at t = 0.4, 0.9, 1.4, ... 7.9 s, 0.1 s each, over the 8 s flight
    assert s["emission_frac"] == pytest.approx(16 * 0.1 / 8.0)
    assert s["sensors"]["passive0"]["returns"] > 1000
    log = a.sensor_log.to_pydict()
    assert sum(log["emitted"]) == 16 and set(log["sensor"]) == {"passive0", "laser1"}
    # every passive frame enters the database latency_s = 0.2 s after it is taken (t = 0: at once)
    rows = zip(log["t_s"], log["fused_t_s"], log["kind"], strict=True)
    lag = [f - t for t, f, k in rows if k == "passive"]
    assert lag[0] == 0.0 and all(x == pytest.approx(0.2) for x in lag[1:])
    snap = a.snapshots[0]
    assert set(snap.sensor_images) == {"passive0", "laser1"} and len(snap.laser_aims) >= 7
    a.save(tmp_path)
    back = FlightResult.load(tmp_path)
    assert back.sensor_log.to_pandas().equals(a.sensor_log.to_pandas())
    np.testing.assert_array_equal(back.snapshots[0].sensor_images["laser1"],
                                  snap.sensor_images["laser1"])  # fmt: skip
    np.testing.assert_array_equal(back.snapshots[0].laser_aims, snap.laser_aims)


def test_the_spec_example_of_a_sensor_list_is_accepted():
    from pathlib import Path

    spec = (Path(__file__).parents[1] / "docs" / "spec" / "scenario.md").read_text()
    blocks = [b.split("```")[0] for b in spec.split("```toml\n")[1:]]
    example = next(b for b in blocks if "[[sensor]]" in b)
    s = loads_scenario('name = "x"\n[route]\nwaypoints = [[0, 0], [100, 0]]\n' + example)
    passive_p, laser_p = s.sensor_list()
    assert passive_p.kind == "passive" and laser_p.steered and laser_p.max_duty == 0.1


def test_a_budget_at_start_lets_the_laser_emit_in_its_first_frame():
    scene = TriangleScene(ground(0.0))
    db = InertialDatabase(lambda n, e: np.zeros(np.shape(n)), (0.0, 0.0), DatabaseParams())
    p = LaserSensorParams(name="l", max_duty=0.1, steered=False, budget_at_start=1.0)
    laser = LaserRanger(p, scene, np.random.default_rng(0), lookahead_m=46.0, half_width_m=9.7)
    emitted = [laser.scan(np.array([0, 0, -3.5]), IDENTITY, None, db).emitted for _ in range(30)]
    # frames 0, 9, 19, 29: one more than max_duty allows, never more
    assert [k for k, e in enumerate(emitted) if e] == [0, 9, 19, 29]
    assert all(sum(emitted[: k + 1]) <= 0.1 * (k + 1) + 1.0 + 1e-9 for k in range(30))


def test_the_report_shows_the_lasers_pointing_and_duty(tmp_path):
    # sensors.png (each laser's boresight at every frame, its emitting frames, its duty so far
    # against max_duty) is written with a suite and embedded in report.html's plots; the
    # snapshot shows every sensor's image.
    import base64

    from noeflight.sim.loop import fly
    from noeflight.viz.report import write_outputs

    r = fly(loads_scenario(SUITE_FLIGHT), snapshots=[4.0], sensor_threads=1)
    files = write_outputs(r, tmp_path)
    png = files["sensors"]
    assert png.name == "sensors.png" and png.stat().st_size > 10_000
    page = files["report"].read_text(encoding="utf-8")
    assert base64.b64encode(png.read_bytes()).decode("ascii") in page
    assert set(r.snapshots[0].sensor_images) == {"passive0", "laser1"}
