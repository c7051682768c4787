"""The fast clearance (Newton on the joint core-terrain problem, compiled cores) against the
reference path it replaced (``clearance.reference_clearance``: Python cores, alternating
projections), over thousands of poses: flight states of fig6 and of the steep wooded
hills, random poses near hills and trees (contact and penetration included) and the poses
of tests/test_world.py.

The rule: equal to the reference within EQUAL_TOL_M, or, where they differ, not above a
brute-force dense sampling (a realised pair of points: the body never gets more room than
there is) + EQUAL_TOL_M; and ``clearance <= 0`` (collision) agrees on every pose.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight._jit import njit
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import VEHICLE_MODELS
from noeflight.world import clearance as C
from noeflight.world import prims as P
from noeflight.world.obstacles import Tree
from noeflight.world.terrain import FlatTerrain, HillsTerrain, terrain_eval
from noeflight.world.world import World
from test_world import _R
from test_world import BODY as WORLD_TESTS_BODY  # tests/test_world.py's body and extent
from test_world import EXT as WORLD_TESTS_EXT

EQUAL_TOL_M = 1e-4
BRUTE_SPACING_M = 0.05  # lattice of the brute force's body samples
BODY = body_shape(VEHICLE_MODELS["generic"]())


@njit(cache=False)
def _terrain_signed(kind, fp, waves, grid, pts, out):
    """Per point: its distance to the terrain foot Gauss-Newton finds from straight below
    (a realised terrain point, so an upper bound), or minus its depth when below ground."""
    y = np.empty(3)
    for i in range(pts.shape[0]):
        gap = -pts[i, 2] - terrain_eval(kind, fp, waves, grid, pts[i, 0], pts[i, 1]).h
        if gap <= 0.0:
            out[i] = gap
            continue
        C.terrain_foot(kind, fp, waves, grid, pts[i], y)
        d = math.sqrt((pts[i, 0] - y[0]) ** 2 + (pts[i, 1] - y[1]) ** 2 + (pts[i, 2] - y[2]) ** 2)
        out[i] = min(d, gap)


def _core_samples(core, spacing):
    """Dense points of a core (W): a square lattice on a disc plus its rim, or a segment."""
    if core[0] == C.CORE_DISC:
        m = core[4:7]
        h = np.array([0.0, 0.0, 1.0]) if abs(m[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        e1 = np.cross(m, h)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(m, e1)
        rr = core[7]
        g = np.arange(-rr, rr + spacing, spacing)
        u, v = np.meshgrid(g, g, indexing="ij")
        keep = u**2 + v**2 <= rr**2
        ang = np.linspace(0.0, 2.0 * math.pi, int(2 * math.pi * rr / spacing) + 8, endpoint=False)
        uu = np.concatenate([u[keep], rr * np.cos(ang)])
        vv = np.concatenate([v[keep], rr * np.sin(ang)])
        return core[1:4] + uu[:, None] * e1 + vv[:, None] * e2
    a, b = core[1:4], core[4:7]
    t = np.linspace(0.0, 1.0, int(np.linalg.norm(b - a) / spacing) + 2)
    return a + t[:, None] * (b - a)


def _brute(world, p, R, body, spacing=BRUTE_SPACING_M):
    """Smallest (signed distance - radius) over dense samples of every core against the
    terrain and the primitives: never below the exact clearance but by sampling."""
    cores, radii = C.body_cores(p, R, body)
    r = world._trepr
    best = np.inf
    for core, rad in zip(cores, radii, strict=True):
        pts = np.ascontiguousarray(_core_samples(core, spacing))
        out = np.empty(len(pts))
        _terrain_signed(r.kind, r.fp, r.waves, r.grid, pts, out)
        best = min(best, out.min() - rad)
        if len(world.prims):
            P.prims_distance(world.prims, pts, out)
            best = min(best, out.min() - rad)
    return best


def _compare(world, poses, body):
    """Check the rule over poses [(p, R)]; returns (largest |new - ref|, how many differ)."""
    worst = 0.0
    n_differ = 0
    for p, R in poses:
        new = world.clearance(p, R, body)
        ref = C.reference_clearance(world, p, R, body)
        assert (new <= 0.0) == (ref <= 0.0), (p, R, new, ref)
        diff = abs(new - ref)
        worst = max(worst, diff)
        if diff > EQUAL_TOL_M:
            n_differ += 1
            assert new <= _brute(world, p, R, body) + EQUAL_TOL_M, (p, R, new, ref)
    return worst, n_differ


def _flight_poses(result):
    df = result.log.to_pandas()
    return [
        (np.array([n, e, -h]), _R(*np.radians([phi, th, psi])))
        for n, e, h, phi, th, psi in zip(
            df.north_m, df.east_m, df.h_m, df.phi_deg, df.theta_deg, df.psi_deg, strict=True
        )
    ]


def _wooded_hills():
    """Steep short hills (the optimiser test's) with trees among them."""
    hills = HillsTerrain(6.0, 60.0, np.random.default_rng(4))
    rng = np.random.default_rng(11)
    trees = [
        Tree(
            at=tuple(rng.uniform(-45, 45, 2)),
            height_m=float(rng.uniform(6, 14)),
            crown_radius_m=float(rng.uniform(1.5, 4)),
            crown_shape=("ellipsoid", "cone")[k % 2],
        ).solid(hills)
        for k in range(25)
    ]
    return World(hills, trees, (-60.0, 60.0, -60.0, 60.0), terrain_spacing_m=2.0)


def test_random_poses_near_hills_and_trees_with_contact():
    world = _wooded_hills()
    rng = np.random.default_rng(3)
    poses = []
    n_contact = 0
    for k in range(2500):
        n, e = rng.uniform(-50, 50, 2)
        if k % 3 == 0:  # beside a tree
            tr = world.objects[k % len(world.objects)].spec
            ang = rng.uniform(0, 2 * math.pi)
            rr = tr.crown_radius_m + BODY.rotor_radius_m + rng.uniform(-1, 3)
            n, e = tr.at[0] + rr * math.cos(ang), tr.at[1] + rr * math.sin(ang)
        # skids from 0.5 m under the ground to 10 m over it: contact and penetration included
        up = float(world.ground_height(n, e)) + BODY.skid_below_cg_m + rng.uniform(-0.5, 10.0)
        R = _R(*rng.uniform(-0.35, 0.35, 2), rng.uniform(0, 2 * math.pi))
        poses.append((np.array([n, e, -up]), R))
    worst, n_differ = _compare(world, poses, BODY)
    first = [world.clearance(p, R, BODY) for p, R in poses]
    for (p, R), c in zip(poses, first, strict=True):
        assert world.clearance(p, R, BODY) == c  # bit for bit
        n_contact += c <= 0.0
    # Newton's method itself: converged, in a few terrain evaluations, off the ground
    r = world._trepr
    evals = []
    for p, R in poses[::5]:
        for core in C.body_cores(p, R, BODY)[0]:
            x, e = np.empty(3), np.empty(6)
            if C._lowest_point_hills(core, r.fp, r.waves, x, e) <= C.CONTACT_FALLBACK_M:
                continue
            if core[0] == C.CORE_DISC:
                _, ok, n = C._disc_hills_newton(core, r.fp, r.waves, x, e)
            else:
                _, ok, n = C._segment_hills_newton(core, r.fp, r.waves, x)
            assert ok
            evals.append(n)
    assert len(evals) > 500 and np.median(evals) <= 6
    assert 200 < n_contact < len(poses) - 1000  # both kinds well represented
    assert worst < 2e-3 and n_differ <= 0.01 * len(poses)


def test_poses_of_the_world_tests():
    """The brute-force and optimiser poses of tests/test_world.py, with its body, on the
    flat terrain (the reference path itself) and on the optimiser test's hills."""
    hills = HillsTerrain(6.0, 60.0, np.random.default_rng(4))
    world = World(hills, [], WORLD_TESTS_EXT, terrain_spacing_m=2.0)
    rng = np.random.default_rng(1)
    poses = []
    for _ in range(400):
        n0, e0 = rng.uniform(-20, 20, 2)
        p = np.array([n0, e0, -float(hills.height(n0, e0)) - rng.uniform(0.5, 6.0)])
        poses.append((p, _R(*rng.uniform(-0.25, 0.25, 2), rng.uniform(0, 6))))
    worst, n_differ = _compare(world, poses, WORLD_TESTS_BODY)
    # on these short steep hills the reference stalls up to ~1 mm above the minimum now and
    # then (its linear convergence): the fast path is the lower one there, and the brute
    # force confirms it is room that exists
    assert worst < 2e-3 and n_differ <= 4
    tree = Tree(at=(0.0, 0.0), height_m=12.0, crown_radius_m=3.0, trunk_radius_m=0.4)
    flat = World(
        FlatTerrain(-100.0), [tree.solid(FlatTerrain(0.0))], WORLD_TESTS_EXT, terrain_spacing_m=60
    )
    poses = [
        (np.array([0.0, -5.7, -2.0]), _R(0.1, -0.05, 0.3)),
        (np.array([1.0, 2.0, -15.5]), _R(0.05, 0.08, 1.0)),
        (np.array([2.0, -6.0, -6.0]), _R(0.0, 0.1, 0.2)),
    ] + [(np.array([0.0, -(0.4 + 5.0 + gap), -0.5]), np.eye(3)) for gap in (0.3, 0.1, -0.2)]
    for p, R in poses:
        assert flat.clearance(p, R, WORLD_TESTS_BODY) == C.reference_clearance(
            flat, p, R, WORLD_TESTS_BODY
        )


@pytest.mark.slow
@pytest.mark.parametrize("which", ["fig6", "steep_hills"])
def test_flight_states(which):
    from noeflight.scenario.families import hills_scene
    from noeflight.scenario.load import load_scenario, scenario_from_dict, scenario_to_dict
    from noeflight.sim.loop import fly, prepare

    if which == "fig6":
        sc = load_scenario("fig6", [("flight.max_time_s", 60)])
    else:
        sc = scenario_from_dict(scenario_to_dict(hills_scene(1).scenario))
    result = fly(sc)
    s = prepare(sc, sensing=False)
    poses = _flight_poses(result)
    assert len(poses) > 1000
    worst, n_differ = _compare(s.world, poses, s.body)
    assert worst <= EQUAL_TOL_M and n_differ == 0
