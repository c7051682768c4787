"""The range sensor (Sec. III.B): pixel geometry, a pole at a known bearing, flat ground, noise.

The scenes are a few triangles in embreex (``tests/triangle_scenes.py``); the expected
images are worked out analytically (plane and ray intersections), independent of the code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.frames import euler_to_quat, quat_to_dcm
from noeflight.sensing.params import SensorParams
from noeflight.sensing.rangefinder import RangeSensor, pixel_rays_S
from triangle_scenes import TriangleScene, box_triangles

GROUND_HALF = 2000.0


def flat_ground(h: float = 0.0) -> np.ndarray:
    L = GROUND_HALF
    z = -h
    return np.array(
        [[[-L, -L, z], [L, -L, z], [L, L, z]], [[-L, -L, z], [L, L, z], [-L, L, z]]],
        dtype=np.float32,
    )


def R_of(phi_deg=0.0, theta_deg=0.0, psi_deg=0.0) -> np.ndarray:
    return quat_to_dcm(
        euler_to_quat(math.radians(phi_deg), math.radians(theta_deg), math.radians(psi_deg))
    )


def sensor_plane(P: int, fov_deg: float):
    """Image-plane coordinates (u right, v down) of the pixel centres and the focal length."""
    f = (P / 2) / math.tan(math.radians(fov_deg) / 2)
    c = np.arange(P) + 0.5 - P / 2
    return f, c[None, :] + 0 * c[:, None], c[:, None] + 0 * c[None, :]


def test_pixel_rays_by_hand():
    # P = 4, fov = 90 deg: f = 2 / tan 45 = 2, centres at -1.5, -0.5, 0.5, 1.5.
    d = pixel_rays_S(4, math.radians(90.0))
    az = np.degrees(np.arctan2(d[..., 1], d[..., 0]))
    # Equal tangent spacing: atan(0.75) = 36.870 deg, atan(0.25) = 14.036 deg; every row alike.
    np.testing.assert_allclose(
        az, np.tile([-36.8699, -14.0362, 14.0362, 36.8699], (4, 1)), atol=1e-4
    )
    # Row 0 is the top (z_S down < 0), column 0 the left (y_S < 0).
    assert (d[0, :, 2] < 0).all() and (d[-1, :, 2] > 0).all() and (d[:, 0, 1] < 0).all()
    # Unit vectors; the ray through (row 1, col 2) is normalise([2, 0.5, -0.5]).
    np.testing.assert_allclose(np.linalg.norm(d, axis=2), 1.0)
    np.testing.assert_allclose(d[1, 2], np.array([2, 0.5, -0.5]) / math.sqrt(4.5))


def test_flat_ground_range_per_row_is_h_over_sin_depression():
    P, ld, H, fov = 65, 10.0, 5.0, 60.0  # odd P: an exact centre column (u = 0)
    prm = SensorParams(pixels=P, look_down_deg=ld, fov_deg=fov, max_range_m=150.0)
    world = TriangleScene(flat_ground(0.0))
    s = RangeSensor(prm, world, np.random.default_rng(0))
    psi = 37.0
    fr = s.scan(np.array([10.0, -3.0, -H]), R_of(0, 0, psi))
    h_s = H - prm.mount_down_m  # level: the mount is mount_down below the CG
    f, u, v = sensor_plane(P, fov)
    dep = np.radians(ld) + np.arctan(v[:, 0] / f)  # depression of each row, centre column
    expect = np.where(dep > 0, h_s / np.sin(np.where(dep > 0, dep, 1.0)), np.inf)
    expect = np.where(expect <= prm.max_range_m, expect, np.inf)
    col = fr.ranges[:, P // 2]
    np.testing.assert_allclose(col, expect, rtol=2e-5)
    # Hand check of one row: the bottom row is 30 - 30/65 deg below the boresight (by
    # tangent: atan(32 f' / 32.5) with f' = 32.5 / tan 30), i.e. depression 39.62 deg.
    assert math.isclose(float(col[-1]), h_s / math.sin(math.radians(10 + 29.6196)), rel_tol=1e-4)
    # The top rows see the sky, the rows above ~1.9 deg depression are beyond 150 m.
    assert np.isinf(col[:20]).all() and np.isfinite(col[-30:]).all()
    # All returns are ground points at h = 0, at their range from the sensor origin.
    np.testing.assert_allclose(fr.points_W[:, 2], 0.0, atol=2e-4)
    np.testing.assert_allclose(
        np.linalg.norm(fr.points_W - fr.origin_W, axis=1), fr.ranges[fr.valid], rtol=1e-5
    )
    assert fr.points_W.shape == (int(fr.valid.sum()), 3)
    assert fr.ranges.dtype == np.float32 and fr.ranges.shape == (P, P)
    # Every pixel, any column: h / sin(depression) with the pinhole ray's depression.
    c, sn = math.cos(math.radians(ld)), math.sin(math.radians(ld))
    sin_dep = (sn * f + c * v) / np.sqrt(f * f + u * u + v * v)
    full = np.where(sin_dep > 0, h_s / np.where(sin_dep > 0, sin_dep, 1.0), np.inf)
    full = np.where(full <= prm.max_range_m, full, np.inf)
    np.testing.assert_allclose(fr.ranges, full, rtol=2e-5)
    np.testing.assert_array_equal(fr.valid, np.isfinite(full))


@pytest.mark.parametrize("beta_deg", [10.0, -20.0])
def test_pole_lands_on_the_expected_pixels(beta_deg):
    """A square pole (1.2 m wide, 12 m tall) 40 m away at bearing beta off the heading.

    The helicopter is pitched up by the look-down angle so the boresight is level (this
    also checks that mount tilt and attitude compose); heading 30 deg.
    """
    P, fov, ld, psi = 128, 60.0, 10.0, 30.0
    prm = SensorParams(pixels=P, fov_deg=fov, look_down_deg=ld)
    H, D_f, a, depth, top = 4.0, 40.0, 0.6, 1.2, 12.0
    R = R_of(0.0, ld, psi)
    p_W = np.array([100.0, 200.0, -H])
    probe = RangeSensor(prm, TriangleScene(flat_ground()), np.random.default_rng(0))
    o = probe.origin_W(p_W, R)
    h_s = -o[2]
    brg = math.radians(psi + beta_deg)
    ctr = (o[0] + (D_f + depth / 2) * math.cos(brg), o[1] + (D_f + depth / 2) * math.sin(brg))
    tris = np.concatenate([flat_ground(), box_triangles(ctr, (depth / 2, a), 0.0, top, brg)])
    fr = RangeSensor(prm, TriangleScene(tris), np.random.default_rng(0)).scan(p_W, R)

    # Expected, analytically: the sensor frame is level and yawed by psi.
    f, u, v = sensor_plane(P, fov)
    dlt = np.arctan(u / f) - math.radians(beta_deg)  # horizontal angle off the pole's bearing
    el = np.arctan2(-v, np.sqrt(f * f + u * u))  # elevation of the ray
    horiz = D_f / np.cos(dlt)  # horizontal distance to the pole's front face
    lateral = D_f * np.tan(dlt)
    z_hit = h_s + horiz * np.tan(el)
    on_pole = (np.abs(lateral) < a) & (z_hit >= 0.0) & (z_hit <= top)
    r_pole = np.where(on_pole, horiz / np.cos(el), np.inf)
    r_ground = np.where(el < 0, h_s / np.sin(np.where(el < 0, -el, 1.0)), np.inf)
    expect = np.minimum(r_pole, r_ground)
    expect = np.where(expect <= prm.max_range_m, expect, np.inf)
    clear = (np.abs(np.abs(lateral) - a) > 0.01) & (np.abs(z_hit - top) > 0.01)
    np.testing.assert_allclose(fr.ranges[clear], expect[clear], rtol=3e-5)

    # Columns from the bearing: those whose azimuth is within atan(a / D_f) of beta.
    j_c = np.arange(P)
    az_j = np.degrees(np.arctan((j_c + 0.5 - P / 2) / f))
    cols = j_c[np.abs(D_f * np.tan(np.radians(az_j - beta_deg))) < a]
    assert len(cols) >= 2
    # The pole's pixels: those that differ from the image of the ground alone.
    bare = probe.scan(p_W, R)
    near_pole = ~np.isclose(fr.ranges, bare.ranges, rtol=1e-4)
    # Front face: slant 40 / (cos(az) cos(el)), el up to atan(8.2 / 40) = 11.6 deg: < 40.9 m.
    assert ((fr.ranges[near_pole] >= D_f) & (fr.ranges[near_pole] < D_f + 0.9)).all()
    hit_cols = np.unique(np.nonzero(near_pole)[1])
    np.testing.assert_array_equal(hit_cols, cols)
    assert (cols > P / 2).all() if beta_deg > 0 else (cols < P / 2).all()
    # Rows from the elevation of the top and of the bottom, in the pole's middle column.
    jm = cols[len(cols) // 2]
    d_h = D_f / math.cos(math.radians(az_j[jm] - beta_deg))
    el_top = math.atan((top - h_s) / d_h)
    el_bot = math.atan((0.0 - h_s) / d_h)
    el_i = np.arctan2(-(np.arange(P) + 0.5 - P / 2), math.hypot(f, jm + 0.5 - P / 2))
    rows = np.nonzero((el_i < el_top) & (el_i > el_bot))[0]
    np.testing.assert_array_equal(np.nonzero(near_pole[:, jm])[0], rows)
    # The pole spans atan(8 / 40) + atan(3.7 / 40) ~ 16.6 deg: about 36 rows of 0.47 deg.
    assert 33 <= len(rows) <= 38


def test_noise_statistics_and_seed_reproducibility():
    P, noise = 128, 0.5
    # A vertical wall 60 m ahead, facing the sensor: every pixel returns.
    wall = box_triangles((65.0, 0.0), (5.0, 300.0), -200.0, 200.0)
    world = TriangleScene(wall)
    R = np.eye(3)
    p_W = np.array([0.0, 0.0, -10.0])
    clean = RangeSensor(SensorParams(pixels=P), world, np.random.default_rng(0)).scan(p_W, R)
    assert clean.valid.all()
    prm = SensorParams(pixels=P, noise_m=noise)
    a = RangeSensor(prm, world, np.random.default_rng(42)).scan(p_W, R)
    b = RangeSensor(prm, world, np.random.default_rng(42)).scan(p_W, R)
    c = RangeSensor(prm, world, np.random.default_rng(43)).scan(p_W, R)
    np.testing.assert_array_equal(a.ranges, b.ranges)
    np.testing.assert_array_equal(a.points_W, b.points_W)
    assert not np.array_equal(a.ranges, c.ranges)
    err = (a.ranges.astype(float) - clean.ranges).ravel()
    n = err.size
    assert abs(err.mean()) < 4 * noise / math.sqrt(n)  # 4 sigma of the mean: 0.016 m
    assert abs(err.std() / noise - 1) < 4 / math.sqrt(2 * n)  # 4 sigma of the std: 2.2 %
    # The noisy points are on their (noisy) rays.
    np.testing.assert_allclose(
        np.linalg.norm(a.points_W - a.origin_W, axis=1), a.ranges[a.valid], rtol=1e-5
    )


def test_max_range_and_no_return():
    P = 16
    prm = SensorParams(pixels=P, max_range_m=250.0, look_down_deg=0.0)
    R = np.eye(3)
    p_W = np.array([0.0, 0.0, -10.0])
    f, u, v = sensor_plane(P, 60.0)  # f = 8 / tan 30 = 13.8564
    for x_wall in (240.0, 265.0):
        # A wide wall whose front face (north = x_wall - 5) faces the sensor.
        world = TriangleScene(box_triangles((x_wall, 0.0), (5.0, 500.0), -500.0, 500.0))
        fr = RangeSensor(prm, world, np.random.default_rng(0)).scan(p_W, R)
        face = x_wall - 5.0 - prm.mount_forward_m
        true = face * np.sqrt(f * f + u * u + v * v) / f  # plane at `face` along the boresight
        inside = true <= prm.max_range_m
        np.testing.assert_array_equal(fr.valid, inside)
        np.testing.assert_allclose(fr.ranges[inside], true[inside], rtol=1e-5)
        assert np.isinf(fr.ranges[~inside]).all()
        assert fr.points_W.shape == (int(inside.sum()), 3)
        if x_wall == 240.0:
            # face 230.5 m: the centre pixels return, the corners (at 1.32 x) do not.
            assert inside[7:9, 7:9].all() and not inside[0, 0]
        else:
            assert not inside.any()  # face 255.5 m > 250 m: nothing returns


def test_two_threads_give_the_same_image():
    world = TriangleScene(
        np.concatenate([flat_ground(), box_triangles((50.0, 5.0), (2.0, 2.0), 0.0, 9.0)])
    )
    prm = SensorParams(noise_m=0.2)
    R = R_of(3.0, -4.0, 12.0)
    p_W = np.array([0.0, 0.0, -4.0])
    a = RangeSensor(prm, world, np.random.default_rng(1), threads=1).scan(p_W, R)
    b = RangeSensor(prm, world, np.random.default_rng(1), threads=2).scan(p_W, R)
    np.testing.assert_array_equal(a.ranges, b.ranges)
    np.testing.assert_array_equal(a.points_W, b.points_W)
    assert a.valid.sum() > 5000


def test_real_world_pole_on_flat_ground():
    """The world engineer's World: a 0.5 m telephone pole 40 m away, 15 deg right of the
    heading; its pixels and ranges against the analytic cylinder (mesh within 1 % of r)."""
    from noeflight.world.obstacles import Pole
    from noeflight.world.terrain import FlatTerrain
    from noeflight.world.world import World

    P, fov, ld, psi, beta = 128, 60.0, 10.0, -40.0, 15.0
    prm = SensorParams(pixels=P, fov_deg=fov, look_down_deg=ld)
    H, D, r, top = 4.0, 40.0, 0.5, 10.0
    R = R_of(0.0, ld, psi)  # pitched up by the look-down: the boresight is level
    p_W = np.array([20.0, -30.0, -H])
    terrain = FlatTerrain(0.0)
    EXTENT = (-400.0, 400.0, -400.0, 400.0)  # the ground within max range is all meshed
    bare = World(terrain, [], EXTENT)
    o = RangeSensor(prm, bare, np.random.default_rng(0)).origin_W(p_W, R)
    h_s = -o[2]
    brg = math.radians(psi + beta)
    at = (float(o[0] + D * math.cos(brg)), float(o[1] + D * math.sin(brg)))
    world = World(terrain, [Pole(at, top, r).solid(terrain)], EXTENT)
    fr = RangeSensor(prm, world, np.random.default_rng(0)).scan(p_W, R)
    fr0 = RangeSensor(prm, bare, np.random.default_rng(0)).scan(p_W, R)

    f, u, v = sensor_plane(P, fov)
    dlt = np.arctan(u / f) - math.radians(beta)
    el = np.arctan2(-v, np.sqrt(f * f + u * u))
    off = D * np.sin(dlt)  # the ray's horizontal miss distance from the axis
    horiz = D * np.cos(dlt) - np.sqrt(np.clip(r * r - off * off, 0.0, None))
    z_hit = h_s + horiz * np.tan(el)
    on_pole = (np.abs(off) < r) & (z_hit >= 0.0) & (z_hit <= top)
    r_ground = np.where(el < 0, h_s / np.sin(np.where(el < 0, -el, 1.0)), np.inf)
    expect = np.minimum(np.where(on_pole, horiz / np.cos(el), np.inf), r_ground)
    expect = np.where(expect <= prm.max_range_m, expect, np.inf)
    # Away from the silhouette (the 16-sided mesh is within 5 mm of the cylinder).
    clear = (np.abs(np.abs(off) - r) > 0.03) & (np.abs(z_hit - top) > 0.03)
    np.testing.assert_allclose(fr.ranges[clear], expect[clear], rtol=1e-4, atol=0.03)
    seen_pole = ~np.isclose(fr.ranges, fr0.ranges, rtol=1e-4)
    np.testing.assert_array_equal(seen_pole[clear], on_pole[clear])
    # Columns from the bearing: u = f tan 15 = 29.70 puts the axis at column 93.2; the pole's
    # half-width asin(0.5 / 40) = 0.72 deg is 1.39 px: centres 91.8..94.6 -> 92, 93, 94.
    cols = np.unique(np.nonzero(seen_pole)[1])
    np.testing.assert_array_equal(cols, [92, 93, 94])
    # Rows of column 93: from the top's elevation atan((10 - h_s) / d) to the base's
    # atan(-h_s / d), d the horizontal distance to the hit (39.5 m); row centres at
    # v = -hypot(f, u) tan(el) below the image centre (row 63.5).
    u93 = 93 + 0.5 - P / 2
    off93 = D * math.sin(math.atan(u93 / f) - math.radians(beta))
    d_h = D * math.cos(math.atan(u93 / f) - math.radians(beta)) - math.sqrt(r * r - off93**2)
    g = math.hypot(f, u93)
    i_top = P / 2 - 0.5 - g * (top - h_s) / d_h  # 47.49
    i_bot = P / 2 - 0.5 + g * h_s / d_h  # 76.53
    rows = np.nonzero(seen_pole[:, 93])[0]
    np.testing.assert_array_equal(rows, np.arange(math.ceil(i_top), math.floor(i_bot) + 1))
