"""Obstacles: exact distances (vs dense sampling), meshes within their stated tolerance, and
ray casts through Embree against analytic intersections (cylinder, cone, box)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from noeflight.world import prims as P
from noeflight.world.obstacles import House, Pole, Tree, Wire
from noeflight.world.terrain import FlatTerrain
from noeflight.world.world import World

FLAT0 = FlatTerrain(0.0)
DEEP = FlatTerrain(-1000.0)  # ground far below: rays see only the object


def _surface_samples(prim, n=400):
    """Dense points on the true surface of a primitive, by its own parametrisation."""
    k = int(prim[0])
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    u, v = u.ravel(), v.ravel()
    if k == P.SPHEROID:
        cn, ce, zc, a, c = prim[1:6]
        th, ph = math.pi * u, 2 * math.pi * v
        return np.stack(
            [
                cn + a * np.sin(th) * np.cos(ph),
                ce + a * np.sin(th) * np.sin(ph),
                zc - c * np.cos(th),
            ],
            1,
        )
    if k == P.CONE:
        cn, ce, zb, R, H = prim[1:6]
        ph = 2 * math.pi * v
        side = np.stack(
            [cn + R * (1 - u) * np.cos(ph), ce + R * (1 - u) * np.sin(ph), zb - H * u], 1
        )
        base = np.stack([cn + R * u * np.cos(ph), ce + R * u * np.sin(ph), np.full_like(u, zb)], 1)
        return np.concatenate([side, base])
    if k == P.CYL:
        a, b, r = prim[1:4], prim[4:7], prim[7]
        ax = (b - a) / np.linalg.norm(b - a)
        h = np.array([0, 0, 1.0]) if abs(ax[2]) < 0.9 else np.array([1.0, 0, 0])
        e1 = np.cross(ax, h)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(ax, e1)
        ph = 2 * math.pi * v
        ring = np.cos(ph)[:, None] * e1 + np.sin(ph)[:, None] * e2
        side = a + u[:, None] * (b - a) + r * ring
        cap_a = a + r * u[:, None] * ring
        cap_b = b + r * u[:, None] * ring
        return np.concatenate([side, cap_a, cap_b])
    raise AssertionError


def _dist_to_samples(x, samples):
    return float(np.min(np.linalg.norm(samples - x, axis=1)))


@pytest.mark.parametrize(
    "prim",
    [
        np.array([P.SPHEROID, 3.0, -2.0, -8.0, 3.0, 4.5, 0, 0, 0, 0]),  # prolate
        np.array([P.SPHEROID, 0.0, 0.0, -5.0, 4.0, 2.0, 0, 0, 0, 0]),  # oblate
        np.array([P.CONE, 1.0, 2.0, -3.0, 3.0, 8.0, 0, 0, 0, 0]),
        np.array([P.CYL, 0.0, 0.0, 0.0, 0.0, 0.0, -10.0, 0.3, 0, 0]),
        np.array([P.CYL, 0.0, 0.0, -9.0, 40.0, 30.0, -11.0, 0.5, 0, 0]),  # slanted "wire"
    ],
)
def test_projection_matches_dense_sampling(prim):
    rng = np.random.default_rng(5)
    samples = _surface_samples(prim)
    bb = np.empty(6)
    P.prim_bbox(prim, bb)
    out = np.empty(1)
    y = np.empty(3)
    checked = 0
    for _ in range(60):
        x = rng.uniform(bb[0::2] - 3, bb[1::2] + 3)
        P.prim_project(prim, x, y)
        d = np.linalg.norm(x - y)
        if d < 1e-12:
            continue  # inside
        P.prims_distance(prim[None, :], x[None, :], out)
        ds = _dist_to_samples(x, samples)
        # sampling is coarse (a few cm between samples): the exact answer is at most the
        # sampled one and within the sample spacing of it
        spacing = 2 * math.pi * max(prim[4:8].max(), 1.0) / 400 + 0.05
        assert d <= ds + 1e-9
        assert d >= ds - spacing
        assert out[0] == pytest.approx(d)
        checked += 1
    assert checked > 20


def test_house_projection_box_and_roof():
    # a house as a box (eave = ridge) at heading 90 deg: length along east
    h = House(at=(0.0, 0.0), size_m=(10.0, 6.0), height_m=5.0, heading_deg=90.0, eave_height_m=5.0)
    s = h.solid(FLAT0)
    # point 4 m north of the north wall (width axis is north-south here), at mid height
    assert s.distance(np.array([[3.0 + 4.0, 0.0, -2.5]]))[0] == pytest.approx(4.0)
    # point above a corner: distance to the corner
    assert s.distance(np.array([[3.0 + 3.0, 5.0 + 4.0, -5.0]]))[0] == pytest.approx(5.0)
    # gable roof: ridge 7 m, eave 4 m, width 8 (hw 4) -> roof slope 3/4; a point straight
    # above the ridge by 2 m is 2 m away; a point normal to the roof plane by 1 m likewise
    g = House(
        at=(0.0, 0.0), size_m=(10.0, 8.0), height_m=7.0, heading_deg=0.0, eave_height_m=4.0
    ).solid(FLAT0)
    assert g.distance(np.array([[0.0, 0.0, -9.0]]))[0] == pytest.approx(2.0)
    # roof plane through (v=4, h=4) and (v=0, h=7): normal (3, 4)/5 in (v, h)
    pv, ph = 2.0 + 0.6, 5.5 + 0.8
    assert g.distance(np.array([[0.0, pv, -ph]]))[0] == pytest.approx(1.0)
    assert g.top_height(0.0, 2.0) == pytest.approx(5.5)
    assert g.top_height(0.0, 4.5) == -np.inf


def _mesh_points(verts, tris, rng, n=4000):
    t = tris[rng.integers(len(tris), size=n)]
    w = rng.dirichlet([1, 1, 1], size=n)
    return np.einsum("nk,nkj->nj", w, verts[t])


def test_meshes_within_stated_tolerance():
    rng = np.random.default_rng(2)
    # spheroid crown: normalised radius of mesh points within 1.3 % (stated 1.25 %)
    tree = Tree(at=(0.0, 0.0), height_m=12.0, crown_radius_m=3.0).solid(FLAT0)
    crown = tree.prims[1]
    v, t = P.prim_mesh(crown)
    pts = _mesh_points(v, t, rng)
    cn, ce, zc, a, c = crown[1:6]
    rho = np.sqrt(
        ((pts[:, 0] - cn) / a) ** 2 + ((pts[:, 1] - ce) / a) ** 2 + ((pts[:, 2] - zc) / c) ** 2
    )
    assert np.all(np.abs(rho - 1) <= 0.013)
    # cylinder side: radius within 1 %
    pole = Pole(at=(5.0, 5.0), height_m=10.0, radius_m=0.2).solid(FLAT0)
    v, t = pole.mesh()
    pts = _mesh_points(v, t, rng)
    r = np.hypot(pts[:, 0] - 5.0, pts[:, 1] - 5.0)
    side = (pts[:, 2] < -1e-6) & (pts[:, 2] > -10 + 1e-6)
    assert np.all(np.abs(r[side] / 0.2 - 1) <= 0.01)
    assert len(t) >= 4 * 16  # >= 16 sides
    # a wire's mesh is present and thin
    wire = Wire(from_=(0.0, 0.0), to=(0.0, 60.0), height_m=9.5).solid(FLAT0)
    v, _ = wire.mesh()
    assert np.ptp(v[:, 0]) <= 2 * 0.0102 and np.ptp(v[:, 1]) == pytest.approx(60.0, abs=0.03)


def _world(solid, size=60.0):
    return World(DEEP, [solid], (-size, size, -size, size), terrain_spacing_m=size)


def _ray_cylinder(o, d, c, r):
    """Analytic first hit of a horizontal ray with an infinite vertical cylinder."""
    f = o[:2] - c
    b = np.dot(f, d[:2])
    disc = b * b - (np.dot(f, f) - r * r)
    return -b - math.sqrt(disc)


@settings(max_examples=25, deadline=None)
@given(
    cn=st.floats(-5, 5),
    ce=st.floats(-5, 5),
    r=st.floats(0.1, 2.0),
    az=st.floats(0, 2 * math.pi),
    off=st.floats(-0.5, 0.5),
    dist=st.floats(5, 30),
    h=st.floats(1, 9),
)
def test_ray_vs_vertical_cylinder(cn, ce, r, az, off, dist, h):
    w = _world(Pole(at=(cn, ce), height_m=10.0, radius_m=r).solid(DEEP.__class__(0.0)))
    d = np.array([math.cos(az), math.sin(az), 0.0])
    perp = np.array([-d[1], d[0], 0.0])
    o = np.array([cn, ce, -h]) - dist * d + off * r * perp
    got = w.cast_rays(o[None].astype(np.float32), d[None].astype(np.float32))[0]
    want = _ray_cylinder(o, d, np.array([cn, ce]), r)
    # radial mesh error 1 % of r, seen at incidence <= 30 deg
    assert abs(got - want) <= 0.0101 * r / math.cos(math.asin(0.5)) + 1e-4


@settings(max_examples=25, deadline=None)
@given(
    R=st.floats(1.0, 4.0),
    H=st.floats(3.0, 10.0),
    frac=st.floats(0.05, 0.9),
    az=st.floats(0, 2 * math.pi),
    dist=st.floats(8, 30),
)
def test_ray_vs_cone(R, H, frac, az, dist):
    cone = Tree(
        at=(0.0, 0.0),
        height_m=H + 1.0,
        crown_radius_m=R,
        trunk_radius_m=0.05,
        crown_shape="cone",
        crown_base_m=1.0,
    ).solid(FlatTerrain(0.0))
    w = _world(cone)
    d = np.array([math.cos(az), math.sin(az), 0.0])
    hh = 1.0 + frac * H
    o = np.array([0.0, 0.0, -hh]) - dist * d
    got = w.cast_rays(o[None].astype(np.float32), d[None].astype(np.float32))[0]
    want = dist - R * (1 - frac)  # the cone's radius at that height
    slope = math.atan2(R, H)  # incidence of a horizontal ray on the slant surface
    assert abs(got - want) <= 0.0101 * R / math.cos(slope) + 1e-4


@settings(max_examples=25, deadline=None)
@given(
    psi=st.floats(0, 360),
    az=st.floats(0, 2 * math.pi),
    dist=st.floats(12, 30),
    h=st.floats(0.5, 4.5),
    hl=st.floats(3, 8),
    hw=st.floats(2, 5),
)
def test_ray_vs_box(psi, az, dist, h, hl, hw):
    house = House(
        at=(0.0, 0.0), size_m=(2 * hl, 2 * hw), height_m=5.0, heading_deg=psi, eave_height_m=5.0
    )
    w = _world(house.solid(FlatTerrain(0.0)))
    d = np.array([math.cos(az), math.sin(az), 0.0])
    o = np.array([0.0, 0.0, -h]) - dist * d
    got = w.cast_rays(o[None].astype(np.float32), d[None].astype(np.float32))[0]
    # slab method in the house's (u, v) frame
    c, s = math.cos(math.radians(psi)), math.sin(math.radians(psi))
    ou, ov = o[0] * c + o[1] * s, -o[0] * s + o[1] * c
    du, dv = d[0] * c + d[1] * s, -d[0] * s + d[1] * c
    t_near = -np.inf
    for oo, dd, half in ((ou, du, hl), (ov, dv, hw)):
        if abs(dd) < 1e-12:
            continue
        t_near = max(t_near, min((-half - oo) / dd, (half - oo) / dd))
    assert got == pytest.approx(t_near, abs=2e-4)


def test_top_heights():
    t = Tree(at=(0.0, 0.0), height_m=12.0, crown_radius_m=3.0).solid(FlatTerrain(2.0))
    # ellipsoid from 3.6 to 12 m above the ground (2 m): centre 7.8 + 2, c = 4.2
    assert t.top_height(0.0, 0.0) == pytest.approx(14.0)
    assert t.top_height(0.0, 3.0 * math.sqrt(0.75)) == pytest.approx(2 + 7.8 + 4.2 * 0.5)
    assert t.top_height(0.0, 3.01) == -np.inf
    w = Wire(from_=(0.0, 0.0), to=(0.0, 60.0), height_m=9.5).solid(FlatTerrain(0.0))
    assert w.top_height(0.0, 30.0) == pytest.approx(9.51)
    assert w.top_height(0.02, 30.0) == -np.inf
