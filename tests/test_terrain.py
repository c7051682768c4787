"""Terrain: flat, hills (deterministic, continuous, amplitude as stated), grids, the prior."""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.world.terrain import FlatTerrain, GridTerrain, HillsTerrain, sample_prior
from noeflight.world.world import TERRAIN_MESH_TOL_M, World


def _hills(seed=3, amp=8.0, lam=250.0):
    return HillsTerrain(amp, lam, np.random.default_rng(seed))


def test_flat():
    t = FlatTerrain(12.5)
    h = t.height(np.zeros((3, 2)), 5.0)
    assert h.shape == (3, 2) and np.all(h == 12.5)
    gn, ge = t.gradient([1.0], [2.0])
    assert gn[0] == 0 and ge[0] == 0


def test_hills_deterministic_from_the_seed():
    n = np.linspace(-500, 500, 101)
    a = _hills(3).height(n, n[::-1])
    b = _hills(3).height(n, n[::-1])
    c = _hills(4).height(n, n[::-1])
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_hills_amplitude_rms_is_amplitude_over_sqrt2():
    t = _hills(7, amp=8.0, lam=250.0)
    assert t.rms_m == pytest.approx(8.0 / math.sqrt(2))
    g = np.linspace(0, 20_000, 801)  # 80 wavelengths: the spatial mean of cross terms -> 0
    nn, ee = np.meshgrid(g, g, indexing="ij")
    h = t.height(nn, ee)
    assert h.std() == pytest.approx(8.0 / math.sqrt(2), rel=0.05)
    assert abs(h.mean()) < 0.3


def test_hills_continuous_gradient_matches_finite_differences():
    t = _hills(11)
    rng = np.random.default_rng(0)
    n, e = rng.uniform(-1000, 1000, (2, 200))
    d = 1e-3
    fd_n = (t.height(n + d, e) - t.height(n - d, e)) / (2 * d)
    fd_e = (t.height(n, e + d) - t.height(n, e - d)) / (2 * d)
    gn, ge = t.gradient(n, e)
    assert np.allclose(gn, fd_n, atol=1e-7)
    assert np.allclose(ge, fd_e, atol=1e-7)
    # continuity: a 1 cm step changes the height by at most slope_max * 1 cm
    slope_max = float(np.sum(t.repr().waves[:, 2] * np.hypot(*t.repr().waves[:, :2].T)))
    assert np.all(np.abs(t.height(n + 0.01, e) - t.height(n, e)) <= slope_max * 0.01)


def test_grid_bilinear_by_hand():
    z = np.array([[0.0, 1.0], [2.0, 5.0]])  # z[i along n, j along e]
    g = GridTerrain(10.0, 20.0, 2.0, 4.0, z)
    # centre: mean of the four; a quarter of the way along n on the e = 20 edge: 0.5
    assert g.height(11.0, 22.0) == pytest.approx(2.0)
    assert g.height(10.5, 20.0) == pytest.approx(0.5)
    assert g.height(11.0, 24.0) == pytest.approx(3.0)
    # outside: edge continued
    assert g.height(0.0, 0.0) == pytest.approx(0.0)
    assert g.height(100.0, 100.0) == pytest.approx(5.0)
    gn, ge = g.gradient(11.0, 22.0)
    assert gn == pytest.approx((2 + 5 - 0 - 1) / 2 / 2.0)
    assert ge == pytest.approx((1 + 5 - 0 - 2) / 2 / 4.0)


def test_prior_samples_the_terrain_at_posts_and_interpolates():
    t = _hills(5)
    prior = sample_prior(t, (-100.0, 250.0, -40.0, 130.0), 30.0)
    # posts on whole multiples of the posting
    assert prior.n0 % 30.0 == 0 and prior.e0 % 30.0 == 0
    b = prior.bounds
    assert b[0] <= -100 and b[1] >= 250 and b[2] <= -40 and b[3] >= 130
    n = np.array([0.0, 30.0, 60.0, -90.0])
    e = np.array([0.0, 60.0, 120.0, -30.0])
    assert np.allclose(prior.height(n, e), t.height(n, e), atol=1e-12)
    # mid-cell: the mean of the four posts
    posts = t.height(np.array([30.0, 60.0, 30.0, 60.0]), np.array([60.0, 60.0, 90.0, 90.0]))
    assert prior.height(45.0, 75.0) == pytest.approx(posts.mean())


def test_terrain_mesh_error_is_measured_and_within_tolerance():
    t = _hills(2, amp=8.0, lam=250.0)
    w = World(t, [], (-300.0, 300.0, -300.0, 300.0))
    assert 2.0 <= w.terrain_spacing_m <= 4.0
    assert 0.0 < w.terrain_mesh_error_m <= TERRAIN_MESH_TOL_M
    # independent check at random points: a vertical ray from above hits the triangles
    rng = np.random.default_rng(3)
    n, e = rng.uniform(-250, 250, (2, 500))
    o = np.stack([n, e, np.full(500, -100.0)], 1).astype(np.float32)
    d = np.tile(np.array([[0, 0, 1.0]], np.float32), (500, 1))
    mesh_h = 100.0 - w.cast_rays(o, d).astype(float)
    err = np.abs(mesh_h - t.height(n, e))
    assert err.max() <= w.terrain_mesh_error_m + 2e-3  # float32 ray arithmetic
