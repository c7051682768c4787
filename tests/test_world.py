"""World: rays (planes, misses, threads), surface heights, and clearance from the exact
shapes against brute-force dense sampling (to 1 cm)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from noeflight.frames import euler_to_quat, quat_to_dcm
from noeflight.vehicle.geometry import BodyShape
from noeflight.world import prims as P
from noeflight.world.obstacles import House, Pole, Tree, Wire
from noeflight.world.terrain import FlatTerrain, GridTerrain, HillsTerrain
from noeflight.world.world import World

BODY = BodyShape(
    rotor_center_B=(0.0, 0.0, -1.5),
    rotor_radius_m=5.0,
    rotor_half_thickness_m=0.1,
    fuselage_a_B=(3.0, 0.0, 0.2),
    fuselage_b_B=(-7.0, 0.0, -0.5),
    fuselage_radius_m=0.8,
    skid_below_cg_m=1.2,
)
EXT = (-60.0, 60.0, -60.0, 60.0)


def _R(phi, theta, psi):
    return quat_to_dcm(euler_to_quat(phi, theta, psi))


def _body_samples(p, R, body, spacing):
    """Dense samples of the disc (square lattice, covering radius spacing / sqrt 2) and of
    the fuselage segment, with their swept radii."""
    hub = p + R @ np.asarray(body.rotor_center_B)
    e1, e2 = R[:, 0], R[:, 1]
    g = np.arange(-body.rotor_radius_m, body.rotor_radius_m + spacing, spacing)
    u, v = np.meshgrid(g, g, indexing="ij")
    keep = u**2 + v**2 <= body.rotor_radius_m**2
    disc = hub + u[keep][:, None] * e1 + v[keep][:, None] * e2
    ang = np.linspace(0, 2 * math.pi, 2000, endpoint=False)
    rim = hub + body.rotor_radius_m * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)
    disc = np.concatenate([disc, rim])
    a = p + R @ np.asarray(body.fuselage_a_B)
    b = p + R @ np.asarray(body.fuselage_b_B)
    t = np.linspace(0, 1, int(np.linalg.norm(b - a) / spacing) + 2)
    seg = a + t[:, None] * (b - a)
    return disc, seg


def _brute_objects(world, p, R, body, spacing=0.014):
    disc, seg = _body_samples(p, R, body, spacing)
    out_d = np.empty(len(disc))
    out_s = np.empty(len(seg))
    P.prims_distance(world.prims, disc, out_d)
    P.prims_distance(world.prims, seg, out_s)
    return min(out_d.min() - body.rotor_half_thickness_m, out_s.min() - body.fuselage_radius_m)


# covering radius of the lattice + the 1 mm certificate
TOL_BRUTE = 0.014 / math.sqrt(2) + 0.002


def _check(world, p, R, brute):
    c = world.clearance(p, R, BODY)
    assert c <= brute + 2e-3  # the brute force is an upper bound of the exact distance
    assert c >= brute - TOL_BRUTE
    return c


@pytest.mark.parametrize(
    "solid_fn, pose",
    [
        # rotor rim beside a trunk, tilted
        (
            lambda: Tree(at=(0.0, 0.0), height_m=12.0, crown_radius_m=3.0, trunk_radius_m=0.4),
            ((0.0, -5.7, -2.0), (0.1, -0.05, 0.3)),
        ),
        # rotor over an ellipsoid crown
        (
            lambda: Tree(at=(0.0, 0.0), height_m=12.0, crown_radius_m=3.0),
            ((1.0, 2.0, -15.5), (0.05, 0.08, 1.0)),
        ),
        # fuselage beside a cone crown
        (
            lambda: Tree(at=(0.0, 0.0), height_m=10.0, crown_radius_m=3.0, crown_shape="cone"),
            ((2.0, -6.0, -6.0), (0.0, 0.1, 0.2)),
        ),
        # rotor above a gable roof (disc nearly parallel to a roof plane)
        (
            lambda: House(at=(0.0, 0.0), size_m=(12.0, 8.0), height_m=7.0, heading_deg=30.0),
            ((1.0, 2.0, -10.5), (0.3, 0.0, 0.0)),
        ),
        # beside a pole's top
        (lambda: Pole(at=(0.0, 0.0), height_m=10.0), ((3.0, 5.0, -10.5), (0.05, 0.05, 2.0))),
        # a wire under the rotor, across the fuselage
        (
            lambda: Wire(from_=(-20.0, 3.0), to=(20.0, -2.0), height_m=9.5),
            ((0.0, 0.0, -12.5), (0.02, -0.04, 0.7)),
        ),
    ],
)
def test_clearance_against_brute_force(solid_fn, pose):
    solid = solid_fn().solid(FlatTerrain(0.0))
    world = World(FlatTerrain(-100.0), [solid], EXT, terrain_spacing_m=60.0)
    p = np.array(pose[0])
    R = _R(*pose[1])
    brute = _brute_objects(world, p, R, BODY)
    c = _check(world, p, R, brute)
    assert c < 3.0  # the pose is a close one


def test_disc_just_touching_a_trunk():
    # level rotor at the trunk's height, hub 5 m + 0.4 m + gap from the axis
    tree = Tree(at=(0.0, 0.0), height_m=12.0, crown_radius_m=3.0, trunk_radius_m=0.4)
    world = World(FlatTerrain(-100.0), [tree.solid(FlatTerrain(0.0))], EXT, terrain_spacing_m=60)
    for gap in (0.3, 0.101, 0.099, -0.2):
        p = np.array([0.0, -(0.4 + 5.0 + gap), -2.0 + 1.5])  # hub at 2 m up
        c = world.clearance(p, np.eye(3), BODY)
        # the fuselage is along north, 5.4 m away: the rim is nearest, minus half-thickness
        assert c == pytest.approx(gap - 0.1, abs=1e-3) or (gap < 0 and c <= 0)
        assert world.collided(p, np.eye(3), BODY) == (gap <= 0.1)


def test_wire_under_the_rotor():
    wire = Wire(from_=(0.0, -30.0), to=(0.0, 30.0), height_m=10.0)
    world = World(FlatTerrain(-100.0), [wire.solid(FlatTerrain(0.0))], EXT, terrain_spacing_m=60)
    # level, heading north, crossing the wire (along east at n = 0, 10 m up). The fuselage
    # axis runs from a = (3, 0, 0.2) to b = (-7, 0, -0.5) in B: a line in the n-h plane with
    # slope 0.07; the wire is perpendicular to that plane, so the distance is the distance
    # from the point (n = 0, h = 10) to the fuselage line: vertical gap x cos(atan(0.07)).
    p = np.array([0.0, 0.0, -12.0])
    h_axis = 12.0 - 0.2 + 0.3 * 0.7  # fuselage axis height over n = 0 (30 % from a to b)
    want = (h_axis - 10.0) * math.cos(math.atan(0.07)) - 0.01 - 0.8
    assert world.clearance(p, np.eye(3), BODY) == pytest.approx(want, abs=1e-3)
    # lower by 1.3 m: the wire is 0.0x m from the capsule: the rotor disc is far above
    p2 = p + np.array([0.0, 0.0, 1.3])
    assert world.clearance(p2, np.eye(3), BODY) == pytest.approx(
        (h_axis - 1.3 - 10.0) * math.cos(math.atan(0.07)) - 0.81, abs=1e-3
    )
    assert world.collided(p + np.array([0.0, 0.0, 1.25]), np.eye(3), BODY)


def test_clearance_over_flat_and_inclined_terrain():
    # flat: skids are not part of the body; lowest body point is the fuselage capsule
    world = World(FlatTerrain(5.0), [], EXT)
    p = np.array([0.0, 0.0, -5.0 - 3.0])
    R = np.eye(3)
    c = world.clearance(p, R, BODY)
    # fuselage a at z_B 0.2 (down) -> height 2.8 above ground, minus 0.8
    assert c == pytest.approx(2.8 - 0.8, abs=1e-6)
    # inclined plane h = 0.2 n + 0.1 e (exact as a bilinear grid)
    n = np.linspace(-200, 200, 5)
    nn, ee = np.meshgrid(n, n, indexing="ij")
    plane = GridTerrain(-200, -200, 100, 100, 0.2 * nn + 0.1 * ee)
    world = World(plane, [], EXT)
    p = np.array([3.0, -2.0, -(0.2 * 3 - 0.1 * 2) - 6.0])
    R = _R(0.1, -0.15, 0.4)
    normal = np.array([-0.2, -0.1, -1.0]) / math.sqrt(1.05)  # up normal, NED
    disc, seg = _body_samples(p, R, BODY, 0.01)

    def plane_dist(x):
        return (-x[:, 2] - 0.2 * x[:, 0] - 0.1 * x[:, 1]) / math.sqrt(1.05)

    # exact: a plane's distance is linear, its minimum over the disc is at the support point
    hub = p + R @ np.asarray(BODY.rotor_center_B)
    m = R[:, 2] * -1
    u = -normal - np.dot(-normal, m) * m
    low = hub - BODY.rotor_radius_m * u / np.linalg.norm(u) * -1
    want = min(plane_dist(low[None])[0] - 0.1, plane_dist(seg).min() - 0.8)
    assert world.clearance(p, R, BODY) == pytest.approx(want, abs=1e-4)
    assert want <= plane_dist(disc).min() - 0.1 + 1e-9


def _optimised_terrain_distance(terrain, p, R, body, rng, starts=6):
    """Independent method: the joint problem min |B(w) - T(q)| over body points w and
    terrain points q = (n, e, -h(n, e)), by SciPy's SLSQP / L-BFGS-B from many starts."""
    hub = p + R @ np.asarray(body.rotor_center_B)
    e1, e2 = R[:, 0], R[:, 1]
    a = p + R @ np.asarray(body.fuselage_a_B)
    b = p + R @ np.asarray(body.fuselage_b_B)

    def tpt(q):
        return np.array([q[0], q[1], -float(terrain.height(q[0], q[1]))])

    def f_disc(x):
        bp = hub + x[0] * e1 + x[1] * e2
        return float(np.sum((bp - tpt(x[2:])) ** 2))

    def f_seg(x):
        bp = a + x[0] * (b - a)
        return float(np.sum((bp - tpt(x[1:])) ** 2))

    rr = body.rotor_radius_m
    cons = [{"type": "ineq", "fun": lambda x: rr**2 - x[0] ** 2 - x[1] ** 2}]
    best_d = np.inf
    for _ in range(starts):
        r, ang = rr * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        u, v = r * math.cos(ang), r * math.sin(ang)
        x0 = hub + u * e1 + v * e2
        res = minimize(
            f_disc,
            [u, v, x0[0], x0[1]],
            method="SLSQP",
            constraints=cons,
            options={"ftol": 1e-14, "maxiter": 500},
        )
        if rr**2 - res.x[0] ** 2 - res.x[1] ** 2 >= -1e-9:
            best_d = min(best_d, math.sqrt(res.fun) - body.rotor_half_thickness_m)
        t = rng.uniform()
        x0 = a + t * (b - a)
        res = minimize(
            f_seg,
            [t, x0[0], x0[1]],
            method="L-BFGS-B",
            bounds=[(0, 1), (None, None), (None, None)],
            options={"ftol": 1e-15, "gtol": 1e-12},
        )
        best_d = min(best_d, math.sqrt(res.fun) - body.fuselage_radius_m)
    return best_d


@pytest.mark.slow
def test_clearance_over_hills_against_an_optimiser():
    hills = HillsTerrain(6.0, 60.0, np.random.default_rng(4))  # short hills: curvature
    world = World(hills, [], EXT, terrain_spacing_m=2.0)
    rng = np.random.default_rng(1)
    for _ in range(4):
        n0, e0 = rng.uniform(-20, 20, 2)
        p = np.array([n0, e0, -float(hills.height(n0, e0)) - 4.0])
        R = _R(*rng.uniform(-0.25, 0.25, 2), rng.uniform(0, 6))
        c = world.clearance(p, R, BODY)
        opt = _optimised_terrain_distance(hills, p, R, BODY, rng)
        assert c == pytest.approx(opt, abs=0.01)
        # and never more than a realised pair of points: a coarse upper bound
        disc, seg = _body_samples(p, R, BODY, 0.25)
        gaps = np.concatenate(
            [
                -disc[:, 2] - hills.height(disc[:, 0], disc[:, 1]) - 0.1,
                -seg[:, 2] - hills.height(seg[:, 0], seg[:, 1]) - 0.8,
            ]
        )
        assert c <= gaps.min() + 1e-9


def test_rays_planes_miss_and_threads():
    world = World(FlatTerrain(2.0), [], EXT)
    o = np.array([[0.0, 0.0, -12.0], [5.0, 5.0, -12.0], [0.0, 0.0, -12.0]], np.float32)
    d = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.0, -1.0]], np.float32)
    r = world.cast_rays(o, d)
    assert r[0] == pytest.approx(10.0, abs=1e-4)
    assert r[1] == pytest.approx(10.0 / 0.8, abs=1e-4)
    assert r[2] == np.inf and r.dtype == np.float32
    # beyond max range: inf
    assert world.cast_rays(o, d, max_range_m=5.0)[0] == np.inf
    # inclined plane h = 0.3 n: a ray straight down from (n, e, h0) hits at h0 - 0.3 n
    n = np.linspace(-200, 200, 3)
    nn, ee = np.meshgrid(n, n, indexing="ij")
    world = World(GridTerrain(-200, -200, 200, 200, 0.3 * nn), [], EXT, terrain_spacing_m=3.0)
    rng = np.random.default_rng(0)
    N = 5000
    o = np.stack([rng.uniform(-50, 50, N), rng.uniform(-50, 50, N), np.full(N, -40.0)], 1)
    d = rng.normal(size=(N, 3))
    d[:, 2] = np.abs(d[:, 2]) + 0.5
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o32, d32 = o.astype(np.float32), d.astype(np.float32)
    r1 = world.cast_rays(o32, d32)
    # analytic: -(o_z + t d_z) = 0.3 (o_n + t d_n)
    t = (-o[:, 2] - 0.3 * o[:, 0]) / (d[:, 2] + 0.3 * d[:, 0])
    hit_inside = np.all(np.abs((o + t[:, None] * d)[:, :2]) < 59.0, axis=1)
    assert np.allclose(r1[hit_inside], t[hit_inside], atol=2e-3)
    r2 = world.cast_rays(o32, d32, threads=2)
    assert np.array_equal(r1, r2)
    world.close()


def test_surface_height_and_extent():
    trees = [
        Tree(at=(10.0, 0.0), height_m=12.0, crown_radius_m=3.0).solid(FlatTerrain(1.0)),
        House(at=(-20.0, 5.0), size_m=(10.0, 6.0), height_m=6.0).solid(FlatTerrain(1.0)),
    ]
    world = World(FlatTerrain(1.0), trees, EXT)
    h = world.surface_height([10.0, 10.0, 30.0, -20.0], [0.0, 2.0, 0.0, 5.0])
    c = 0.5 * (12 - 3.6)
    assert h[0] == pytest.approx(13.0)
    assert h[1] == pytest.approx(1 + 3.6 + c + c * math.sqrt(1 - (2 / 3) ** 2))
    assert h[2] == pytest.approx(1.0)
    assert h[3] == pytest.approx(7.0)
    assert world.extent == EXT
    assert world.ground_height(0.0, 0.0) == pytest.approx(1.0)
    assert world.terrain_mesh_error_m == pytest.approx(0.0, abs=1e-9)
