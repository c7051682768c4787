"""The inertial database (Sec. III.C): format, scrolling, the max rule, the seen mask."""

from __future__ import annotations

import numpy as np
import pytest

from noeflight.sensing.database import DatabaseShift, InertialDatabase
from noeflight.sensing.params import DatabaseParams

CELL = 2.0
N = 350


class BilinearPrior:
    """A coarse random map at 30 m posting, bilinearly interpolated (like the DMA prior).

    Only + and * on each element, so its value at a point does not depend on the shape of
    the array it is evaluated in (bit-exact comparisons are fair).
    """

    def __init__(self, seed: int = 3, posting: float = 30.0, half_extent: float = 3000.0):
        rng = np.random.default_rng(seed)
        self.posting = posting
        self.x0 = -half_extent
        k = int(2 * half_extent / posting) + 2
        self.z = rng.uniform(0.0, 20.0, size=(k, k))
        self.calls = 0

    def __call__(self, n, e):
        self.calls += 1
        n = np.asarray(n, dtype=float)
        e = np.asarray(e, dtype=float)
        u = (n - self.x0) / self.posting
        v = (e - self.x0) / self.posting
        i = np.floor(u).astype(int)
        j = np.floor(v).astype(int)
        fu = u - i
        fv = v - j
        z = self.z
        return (
            z[i, j] * (1 - fu) * (1 - fv)
            + z[i + 1, j] * fu * (1 - fv)
            + z[i, j + 1] * (1 - fu) * fv
            + z[i + 1, j + 1] * fu * fv
        )


def prior_grid(prior, origin_ne):
    """The prior at the centres of the 350 x 350 cells, computed independently (2 i + 1)."""
    i = np.arange(N)
    n_c = origin_ne[0] + CELL * i + 1.0
    e_c = origin_ne[1] + CELL * i + 1.0
    return prior(n_c[:, None] + 0 * e_c[None, :], 0 * n_c[:, None] + e_c[None, :]).astype(
        np.float32
    )


def test_reset_format_and_centre_subgrid():
    prior = BilinearPrior()
    db = InertialDatabase(prior, (123.0, -47.0), DatabaseParams())
    assert db.heights.shape == (N, N) and db.heights.dtype == np.float32
    assert db.seen.shape == (N, N) and not db.seen.any()
    assert db.cell_m == 2.0
    # The window is on the 100 m lattice with the point in the centre subgrid (cells 150..199).
    assert db.origin_ne == (100.0 - 300.0, -100.0 - 300.0)
    i, j, inside = db.cell_index(123.0, -47.0)
    assert inside and 150 <= i <= 199 and 150 <= j <= 199
    # Cell (i, j) covers [n0 + 2i, n0 + 2i + 2): (123 - -200) / 2 = 161.5 -> 161
    assert (int(i), int(j)) == (161, 176)
    np.testing.assert_array_equal(db.heights, prior_grid(prior, db.origin_ne))
    n_c, e_c = db.cell_centers()
    assert n_c[0] == -199.0 and e_c[-1] == -400.0 + 699.0


@pytest.mark.parametrize(
    "dn, de", [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
)
def test_shift_in_eight_directions_keeps_overlap_bit_exact(dn, de):
    prior = BilinearPrior()
    rng = np.random.default_rng(11)
    db = InertialDatabase(prior, (50.0, 50.0), DatabaseParams())
    o0 = db.origin_ne
    assert o0 == (-300.0, -300.0)
    h_ref = db.heights
    db.heights[:] = rng.uniform(-50, 50, size=(N, N)).astype(np.float32)
    db.seen[:] = rng.random((N, N)) < 0.5
    old_h = db.heights.copy()
    old_s = db.seen.copy()
    # Leave the centre subgrid [0, 100) x [0, 100) by a few metres in the direction.
    p = (50.0 + dn * 55.0, 50.0 + de * 55.0)
    shifts = db.recenter(p)
    assert shifts == [DatabaseShift(dn, de, (o0[0] + 100 * dn, o0[1] + 100 * de), o0)]
    assert db.heights is h_ref  # in place: readers keep their reference
    o1 = db.origin_ne
    # Global cell indices of the new window, and where they were in the old one.
    gi = np.arange(N) + int(o1[0] / CELL)
    gj = np.arange(N) + int(o1[1] / CELL)
    oi = gi - int(o0[0] / CELL)
    oj = gj - int(o0[1] / CELL)
    in_i = (oi >= 0) & (oi < N)
    in_j = (oj >= 0) & (oj < N)
    overlap = in_i[:, None] & in_j[None, :]
    assert overlap.sum() == (N - 50 * abs(dn)) * (N - 50 * abs(de))  # 600 m kept per axis
    old_at_new_h = old_h[np.clip(oi, 0, N - 1)[:, None], np.clip(oj, 0, N - 1)[None, :]]
    old_at_new_s = old_s[np.clip(oi, 0, N - 1)[:, None], np.clip(oj, 0, N - 1)[None, :]]
    np.testing.assert_array_equal(db.heights[overlap], old_at_new_h[overlap])
    np.testing.assert_array_equal(db.seen[overlap], old_at_new_s[overlap])
    # The new strips: the interpolated prior at the cell centres, unseen.
    fresh = prior_grid(prior, o1)
    np.testing.assert_array_equal(db.heights[~overlap], fresh[~overlap])
    assert not db.seen[~overlap].any()
    # The helicopter is back in the centre subgrid.
    i, j, inside = db.cell_index(*p)
    assert 150 <= i <= 199 and 150 <= j <= 199
    assert db.recenter(p) == []


def test_long_random_sequence_of_shifts_against_a_global_reference():
    """A random walk with jumps (1-8 subgrids, diagonals); a global model of what each cell
    must hold: values written while in the window, the prior once it scrolled out."""
    prior = BilinearPrior()
    rng = np.random.default_rng(5)
    G0 = -1800.0  # the reference covers [-1800, 1800) m on each axis
    G = int(3600 / CELL)

    def window_slices(origin):
        a = int((origin[0] - G0) / CELL)
        b = int((origin[1] - G0) / CELL)
        return slice(a, a + N), slice(b, b + N)

    # Reference: prior everywhere, computed the independent way (one big grid).
    gc = G0 + CELL * np.arange(G) + 1.0
    ref_prior = prior(gc[:, None] + 0 * gc[None, :], 0 * gc[:, None] + gc[None, :]).astype(
        np.float32
    )
    ref_h = ref_prior.copy()
    ref_s = np.zeros((G, G), dtype=bool)
    p = np.array([10.0, -20.0])
    db = InertialDatabase(prior, p, DatabaseParams())
    n_shifts = 0
    moved = set()
    for _ in range(150):
        si, sj = window_slices(db.origin_ne)
        np.testing.assert_array_equal(db.heights, ref_h[si, sj])
        np.testing.assert_array_equal(db.seen, ref_s[si, sj])
        # Write random values into random cells (as a sensor would), in both.
        mask = rng.random((N, N)) < 0.05
        vals = rng.uniform(-30, 60, size=int(mask.sum())).astype(np.float32)
        db.heights[mask] = vals
        db.seen[mask] = True
        ref_h[si, sj][mask] = vals
        ref_s[si, sj][mask] = True
        # Move: mostly small steps, sometimes a jump of several subgrids.
        step = rng.normal(0, 40, 2) if rng.random() < 0.8 else rng.uniform(-800, 800, 2)
        p = np.clip(p + step, -1000, 1000)
        old = db.origin_ne
        shifts = db.recenter(p)
        if shifts:
            (s,) = shifts
            n_shifts += 1
            moved.add((int(np.sign(s.north_subgrids)), int(np.sign(s.east_subgrids))))
            assert s.old_origin_ne == old and s.origin_ne == db.origin_ne
            assert s.origin_ne[0] - old[0] == 100 * s.north_subgrids
            assert s.origin_ne[1] - old[1] == 100 * s.east_subgrids
        # What scrolled out is forgotten: the reference reverts to the prior there.
        si, sj = window_slices(db.origin_ne)
        keep_h = ref_h[si, sj].copy()
        keep_s = ref_s[si, sj].copy()
        ref_h[:] = ref_prior
        ref_s[:] = False
        ref_h[si, sj] = keep_h
        ref_s[si, sj] = keep_s
        i, j, inside = db.cell_index(p[0], p[1])
        assert 150 <= i <= 199 and 150 <= j <= 199
    si, sj = window_slices(db.origin_ne)
    np.testing.assert_array_equal(db.heights, ref_h[si, sj])
    np.testing.assert_array_equal(db.seen, ref_s[si, sj])
    assert n_shifts > 40
    assert len(moved) == 8  # every direction, diagonals included, occurred


def test_shift_detail_and_non_finite_position():
    db = InertialDatabase(BilinearPrior(), (0.0, 0.0), DatabaseParams())
    (s,) = db.recenter((-150.0, 250.0))  # subgrid (-2, 2) from (0, 0)
    assert (s.north_subgrids, s.east_subgrids) == (-2, 2)
    assert s.detail() == {
        "north_subgrids": -2,
        "east_subgrids": 2,
        "origin_ne": [-500.0, -100.0],
        "old_origin_ne": [-300.0, -300.0],
    }
    assert db.recenter((np.nan, 0.0)) == [] and db.origin_ne == (-500.0, -100.0)


def test_jump_beyond_the_window_refills_everything():
    prior = BilinearPrior()
    db = InertialDatabase(prior, (0.0, 0.0), DatabaseParams())
    db.heights[:] = 99.0
    db.seen[:] = True
    (s,) = db.recenter((950.0, -20.0))  # 9 subgrids north, 1 west
    assert (s.north_subgrids, s.east_subgrids) == (9, -1)
    np.testing.assert_array_equal(db.heights, prior_grid(prior, db.origin_ne))
    assert not db.seen.any()


def cell_point(db, i, j, h, fi=0.5, fj=0.5):
    n0, e0 = db.origin_ne
    return [n0 + CELL * (i + fi), e0 + CELL * (j + fj), -h]


def test_max_rule_and_seen_mask():
    prior = BilinearPrior()
    db = InertialDatabase(prior, (0.0, 0.0), DatabaseParams())
    p0 = float(db.heights[10, 20])
    # First return in an unseen cell replaces the prior, even lower (the named interpretation).
    assert db.fuse(np.array([cell_point(db, 10, 20, p0 - 5.0)])) == 1
    assert db.heights[10, 20] == np.float32(p0 - 5.0) and db.seen[10, 20]
    assert db.seen.sum() == 1
    # Then only higher values replace (Sec. III.C).
    assert db.fuse(np.array([cell_point(db, 10, 20, p0 - 7.0)])) == 0
    assert db.heights[10, 20] == np.float32(p0 - 5.0)
    assert db.fuse(np.array([cell_point(db, 10, 20, p0 + 1.0)])) == 1
    assert db.heights[10, 20] == np.float32(p0 + 1.0)
    # Several points in one cell in one call: the max, counted once; corners of the cell
    # [n0 + 2i, n0 + 2i + 2) bin into it, the far edge into the next.
    pts = np.array(
        [
            cell_point(db, 30, 40, 3.0, 0.0, 0.0),
            cell_point(db, 30, 40, 9.0, 0.999, 0.999),
            cell_point(db, 30, 40, 4.0, 0.5, 0.1),
            cell_point(db, 30, 40, 1.0, 1.0, 0.5),  # = cell (31, 40)
        ]
    )
    assert db.fuse(pts) == 2
    assert db.heights[30, 40] == 9.0 and db.heights[31, 40] == 1.0
    # Outside the grid, or NaN: ignored.
    n0, e0 = db.origin_ne
    out = np.array(
        [[n0 - 0.01, e0 + 5, -50.0], [n0 + 5, e0 + 700.0, -50.0], [np.nan, e0 + 5, -50.0]]
    )
    before = db.heights.copy()
    assert db.fuse(out) == 0
    np.testing.assert_array_equal(db.heights, before)
    assert db.seen.sum() == 3
    assert db.fuse(np.empty((0, 3))) == 0


def test_literal_max_rule_against_prior():
    prior = BilinearPrior()
    db = InertialDatabase(prior, (0.0, 0.0), DatabaseParams(sensor_replaces_prior=False))
    p0 = float(db.heights[10, 20])
    assert db.fuse(np.array([cell_point(db, 10, 20, p0 - 5.0)])) == 0
    assert db.heights[10, 20] == np.float32(p0) and db.seen[10, 20]
    assert db.fuse(np.array([cell_point(db, 10, 20, p0 + 5.0)])) == 1


def test_fusion_matches_an_independent_scatter():
    prior = BilinearPrior()
    db = InertialDatabase(prior, (0.0, 0.0), DatabaseParams())
    rng = np.random.default_rng(2)
    n0, e0 = db.origin_ne
    M = 20000
    pts = np.column_stack(
        [
            rng.uniform(n0 - 50, n0 + 750, M),
            rng.uniform(e0 - 50, e0 + 750, M),
            -rng.uniform(-10, 40, M),
        ]
    ).astype(np.float32)
    h_before = db.heights.copy()
    changed = db.fuse(pts)
    # Independent: np.maximum.at over the points inside.
    i = np.floor((pts[:, 0].astype(float) - n0) / CELL).astype(int)
    j = np.floor((pts[:, 1].astype(float) - e0) / CELL).astype(int)
    ok = (i >= 0) & (i < N) & (j >= 0) & (j < N)
    best = np.full((N, N), -np.inf, dtype=np.float32)
    np.maximum.at(best, (i[ok], j[ok]), -pts[ok, 2])
    hit = np.isfinite(best)
    expect = np.where(hit, best, h_before)
    np.testing.assert_array_equal(db.heights, expect)
    np.testing.assert_array_equal(db.seen, hit)
    assert changed == int((expect != h_before).sum())


def test_height_at_inside_and_outside():
    prior = BilinearPrior()
    db = InertialDatabase(prior, (0.0, 0.0), DatabaseParams())
    db.heights[151, 152] = 42.0
    n0, e0 = db.origin_ne
    n = np.array([[n0 + 302.0, n0 + 303.9], [n0 - 1.0, n0 + 800.0]])
    e = np.array([[e0 + 304.0, e0 + 305.99], [e0 + 10.0, e0 + 10.0]])
    h = db.height_at(n, e)
    assert h.shape == (2, 2)
    assert h[0, 0] == 42.0 and h[0, 1] == 42.0
    np.testing.assert_array_equal(h[1], prior(n[1], e[1]))
    assert float(db.height_at(n0 + 1.0, e0 + 1.0)) == float(db.heights[0, 0])


# ------------------------------------------------------------------ flight over a known world
def _hills(n, e):
    return 3.0 * np.sin(2 * np.pi * n / 230.0) * np.cos(2 * np.pi * e / 290.0) + 0.01 * n


class KnownWorld:
    """Terrain mesh + boxes (houses) + cones (trees), with the exact max of the true surface
    over a rectangle (analytic for the objects) and the ground's min over it."""

    POSTING = 4.0  # the terrain mesh: the hills' curvature makes it differ by < 5 mm
    EDGE = 1e-3  # float32 rounding of a point on a cell edge (coordinates < 1000 m: 6e-5 m)

    def __init__(self):
        from triangle_scenes import (
            TriangleScene,
            box_triangles,
            cone_triangles,
            heightfield_triangles,
        )

        # (north, east, half_n, half_e, height above ground): off the path (east = 0).
        self.boxes = [(60.0, 18.0, 5.0, 4.0, 6.0), (170.0, -22.0, 6.0, 3.0, 4.5)]
        # (north, east, crown radius, crown base and top above ground)
        self.cones = [
            (90.0, -14.0, 3.0, 2.0, 12.0),
            (130.0, 16.0, 2.5, 2.0, 9.0),
            (240.0, 12.0, 3.5, 2.0, 14.0),
            (255.0, -15.0, 3.0, 2.0, 11.0),
        ]
        tris = [heightfield_triangles(_hills, (-500.0, 800.0), (-450.0, 450.0), self.POSTING)]
        for n, e, hn, he, h in self.boxes:
            g = float(_hills(n, e))
            tris.append(box_triangles((n, e), (hn, he), g - 1.0, g + h))
        for n, e, r, b, t in self.cones:
            g = float(_hills(n, e))
            tris.append(cone_triangles((n, e), r, g + b, g + t, sides=16))
            tris.append(box_triangles((n, e), (0.25, 0.25), g - 1.0, g + b))
        self.scene = TriangleScene(np.concatenate(tris))
        # The prior: the hills sampled at 30 m, bilinear (objects absent, like DMA data).
        self.prior = BilinearPrior()
        k = np.arange(self.prior.z.shape[0]) * self.prior.posting + self.prior.x0
        self.prior.z = _hills(k[:, None], k[None, :])

    def cast_rays(self, o, d, threads=1, max_range_m=np.inf):
        return self.scene.cast_rays(o, d, threads=threads, max_range_m=max_range_m)

    def _terrain_samples(self, n_lo, e_lo, size, k=9):
        t = np.linspace(0.0, size, k)
        return _hills(n_lo[..., None, None] + t[:, None], e_lo[..., None, None] + t[None, :])

    def ground_min_over_cell(self, n_lo, e_lo, size):
        return self._terrain_samples(n_lo, e_lo, size).min(axis=(-2, -1))

    def surface_max_over_cell(self, n_lo, e_lo, size):
        """Max over the cell [n_lo, n_lo + size] x [e_lo, e_lo + size] of the true highest
        surface (closed, and EDGE wider: a float32 point on a cell edge may bin either way)."""
        best = self._terrain_samples(n_lo, e_lo, size).max(axis=(-2, -1))
        eps = self.EDGE
        for n, e, hn, he, h in self.boxes:
            hit = (
                (n_lo - eps < n + hn)
                & (n_lo + size + eps > n - hn)
                & (e_lo - eps < e + he)
                & (e_lo + size + eps > e - he)
            )
            best = np.where(hit, np.maximum(best, _hills(n, e) + h), best)
        for n, e, r, b, t in self.cones:
            g = _hills(n, e)
            # The cone is highest at the cell's point nearest its axis.
            dn = np.clip(n, n_lo, n_lo + size) - n
            de = np.clip(e, e_lo, e_lo + size) - e
            rho = np.hypot(dn, de)
            h_cone = g + t - (t - b) * rho / r
            best = np.where(rho < r, np.maximum(best, h_cone), best)
        return best


def test_flight_long_scans_match_the_true_highest_surface():
    """60 s at 15 kt along north, 4 m above the hills, sensor at 10 Hz, passing houses and trees.

    Bound for a seen cell (noise-free sensor): every return is a point of some surface inside
    the cell, so  min over the cell of the ground <= stored <= max over the cell of the true
    highest surface. Below the max it misses what no ray touched: the tops hidden from a
    sensor lower than them, and up to one ray spacing (range x fov / pixels: 0.33 m at 40 m)
    on an edge; on open terrain the gap is at most the cell's relief.
    """
    from noeflight.sensing.params import SensorParams
    from noeflight.sensing.rangefinder import RangeSensor

    w = KnownWorld()
    prm = SensorParams()
    sensor = RangeSensor(prm, w, np.random.default_rng(0))
    speed = 15 * 1852 / 3600  # 15 kt
    p0 = np.array([-80.0, 0.0])
    db = InertialDatabase(w.prior, p0, DatabaseParams())
    shifts = []
    n_frames = int(60 * prm.rate_hz)
    for k in range(n_frames):
        ne = p0 + np.array([speed * k / prm.rate_hz, 0.0])
        h = float(_hills(*ne)) + 4.0
        # Pitch a few degrees nose-down as in forward flight; heading north.
        R = quat_to_dcm_321(0.0, np.radians(-3.0), 0.0)
        shifts += db.recenter(ne)
        frame = sensor.scan(np.array([ne[0], ne[1], -h]), R)
        db.fuse(frame.points_W)
    assert [(s.north_subgrids, s.east_subgrids) for s in shifts] == [(1, 0)] * len(shifts)
    assert len(shifts) == 4  # -80 m to 383 m: boundaries at 0, 100, 200, 300 m

    n0, e0 = db.origin_ne
    ii, jj = np.nonzero(db.seen)
    assert len(ii) > 5000
    n_lo = n0 + CELL * ii
    e_lo = e0 + CELL * jj
    stored = db.heights[ii, jj].astype(float)
    top = w.surface_max_over_cell(n_lo, e_lo, CELL)
    low = w.ground_min_over_cell(n_lo, e_lo, CELL)
    tol = 0.02  # the terrain mesh vs. the analytic hills, and float32
    assert (stored <= top + tol).all()
    assert (stored >= low - tol).all()
    # Open terrain (no object in the cell): within the cell's relief of its highest point,
    # and mostly much closer (measured: median 0.012 m, 99 % within 0.11 m).
    relief = top - low
    open_t = relief < 1.0
    assert open_t.sum() > 0.9 * len(ii)
    gap = top[open_t] - stored[open_t]
    assert (gap <= relief[open_t] + tol).all()
    assert np.median(gap) < 0.05
    # Each object's highest stored value: its top, less what the ray spacing can miss.
    # The sensor (at ~4.3 m) looks up at everything taller: the highest returns are on the
    # sides, within one ray spacing at the closest range the top was in view.
    for n, e, hn, he, hh in w.boxes:
        g = float(_hills(n, e))
        sel = (np.abs(n_lo + 1 - n) < hn + 1) & (np.abs(e_lo + 1 - e) < he + 1)
        best = stored[sel].max()
        assert g + hh - 0.3 <= best <= g + hh + tol, (n, e, best, g + hh)
    for n, e, r, _b, t in w.cones:
        g = float(_hills(n, e))
        sel = np.hypot(n_lo + 1 - n, e_lo + 1 - e) < r + 1.5
        best = stored[sel].max()
        assert g + t - 0.5 <= best <= g + t + tol, (n, e, best, g + t)
    # Unseen cells still hold the prior, seen ones left it (the first return replaced it).
    prior_now = prior_grid(w.prior, db.origin_ne)
    np.testing.assert_array_equal(db.heights[~db.seen], prior_now[~db.seen])


def quat_to_dcm_321(phi, theta, psi):
    from noeflight.frames import euler_to_quat, quat_to_dcm

    return quat_to_dcm(euler_to_quat(phi, theta, psi))


REAL_SCENE = {  # the scenario's own terms: hills, trees (both crown shapes), a house, a pole
    "name": "database-flight",
    "seed": 3,
    "flight": {"start": [-80.0, 0.0]},
    "route": {"waypoints": [[-80.0, 0.0], [400.0, 0.0]]},
    "terrain": {"kind": "hills", "amplitude_m": 5.0, "wavelength_m": 250.0},
    "tree": [
        {"at": [90.0, -14.0], "height_m": 12.0, "crown_radius_m": 3.0},
        {"at": [130.0, 16.0], "height_m": 9.0, "crown_radius_m": 2.5, "crown_shape": "cone"},
        {"at": [250.0, -12.0], "height_m": 14.0, "crown_radius_m": 3.5},
    ],
    "house": [{"at": [60.0, 20.0], "size_m": [12.0, 8.0], "height_m": 7.0, "heading_deg": 30.0}],
    "pole": [{"at": [200.0, 8.0], "height_m": 10.0}],
}


@pytest.mark.slow
def test_flight_over_the_real_world_matches_its_surface_height():
    """The same flight over the world engineer's World, checked against World.surface_height
    sub-sampled on a 9 x 9 grid of each seen cell (edges included).

    Bound: min of the ground <= stored <= max of surface_height over the cell, each widened
    by what the triangles may differ from the true shapes (the World's stated mesh
    tolerances) and by what the 0.25 m sub-sampling may miss of the true max (the largest
    step between neighbouring sub-samples in the cell).
    """
    from noeflight.frames import euler_to_quat, quat_to_dcm
    from noeflight.scenario.load import scenario_from_dict
    from noeflight.sensing.params import SensorParams
    from noeflight.sensing.rangefinder import RangeSensor
    from noeflight.world.build import build_world

    w = build_world(scenario_from_dict(REAL_SCENE), extent_margin_m=400.0)
    prm = SensorParams()
    sensor = RangeSensor(prm, w, np.random.default_rng(0))
    speed = 15 * 1852 / 3600
    p0 = np.array([-80.0, 0.0])
    db = InertialDatabase(w.prior.height, p0, DatabaseParams())
    R = quat_to_dcm(euler_to_quat(0.0, np.radians(-3.0), 0.0))
    n_shifts = 0
    for k in range(int(55 * prm.rate_hz)):
        ne = p0 + np.array([speed * k / prm.rate_hz, 0.0])
        h = float(w.ground_height(ne[0], ne[1])) + 4.0
        n_shifts += len(db.recenter(ne))
        db.fuse(sensor.scan(np.array([ne[0], ne[1], -h]), R).points_W)
    assert n_shifts == 4  # north across 0, 100, 200 and 300 m

    n0, e0 = db.origin_ne
    ii, jj = np.nonzero(db.seen)
    stored = db.heights[ii, jj].astype(float)
    t = np.linspace(0.0, CELL, 9)
    nn = (n0 + CELL * ii)[:, None, None] + t[None, :, None] + 0 * t[None, None, :]
    ee = (e0 + CELL * jj)[:, None, None] + 0 * t[None, :, None] + t[None, None, :]
    surf = w.surface_height(nn, ee)
    ground = w.ground_height(nn, ee)
    step = np.maximum(
        np.abs(np.diff(surf, axis=1)).max(axis=(1, 2)),
        np.abs(np.diff(surf, axis=2)).max(axis=(1, 2)),
    )
    mesh_tol = max(o.mesh_tolerance_m for o in w.objects) + w.terrain_mesh_error_m + 1e-3
    top = surf.max(axis=(1, 2))
    low = ground.min(axis=(1, 2))
    assert (stored <= top + step + mesh_tol).all()
    assert (stored >= low - w.terrain_mesh_error_m - 1e-3).all()
    # Open terrain: within the cell's relief of its highest point, mostly within centimetres.
    bare = (surf == ground).all(axis=(1, 2))
    assert bare.sum() > 0.9 * len(ii)
    gap = top[bare] - stored[bare]
    assert (gap <= top[bare] - low[bare] + w.terrain_mesh_error_m + 1e-3).all()
    assert np.median(np.abs(gap)) < 0.05
    # Every object's top is in the database, less at most one ray spacing (and its mesh).
    for o in w.objects:
        n, e = o.spec.at
        top_o = o.ground_m + o.spec.height_m
        near = np.hypot(n0 + CELL * ii + 1 - n, e0 + CELL * jj + 1 - e) < 8.0
        best = stored[near].max()
        assert top_o - 0.5 <= best <= top_o + o.mesh_tolerance_m + 1e-3, (o.spec, best, top_o)
