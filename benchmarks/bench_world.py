"""Benchmark of the true world's hot paths on a Fig. 6-like scene (about 300 trees on hills,
a 1 km route): World.cast_rays against embreex alone on the same scene (1 and 2 threads),
World.clearance near trees, and World.clearance against the reference path it replaced
(``clearance.reference_clearance``) on the same flight-like poses, as a ratio (the
flight's body: rotor, fuselage, tail rotor, skids).

Run: .venv/bin/python benchmarks/bench_world.py
"""

from __future__ import annotations

import math
import time

import numpy as np

from noeflight.frames import euler_to_quat, quat_to_dcm
from noeflight.scenario.load import loads_scenario
from noeflight.vehicle.geometry import BodyShape, body_shape
from noeflight.vehicle.params import VEHICLE_MODELS
from noeflight.world import clearance as C
from noeflight.world.build import build_world

SCENARIO = """
name = "bench-fig6"
seed = 6
[route]
waypoints = [[0, 0], [400, 0], [700, 300], [1000, 300]]
[terrain]
kind = "hills"
amplitude_m = 6
wavelength_m = 300
[[region]]
kind = "tree"
polygon = [[50, -120], [1050, -120], [1050, 420], [50, 420]]
count = 300
height_m = [8, 15]
crown_radius_m = [2, 4]
crown_shape = ["ellipsoid", "cone"]
min_spacing_m = 8
"""
PIXELS = 128
FOV_DEG = 60.0
REPEAT = 50
CLEARANCE_ROUNDS = 7  # new and reference alternated, the median of each printed
BODY = BodyShape((0.0, 0.0, -1.5), 6.7, 0.1, (4.0, 0.0, 0.3), (-8.0, 0.0, -0.6), 0.9, 1.2)


def frame_rays(p, heading):
    """Pinhole rays of a PIXELS x PIXELS, FOV_DEG image looking along heading, level."""
    half = math.tan(math.radians(FOV_DEG / 2))
    u = np.linspace(-half, half, PIXELS)
    uu, vv = np.meshgrid(u, u, indexing="ij")
    d_b = np.stack([np.ones_like(uu), uu, vv + 0.18], -1).reshape(-1, 3)  # ~10 deg down
    d_b /= np.linalg.norm(d_b, axis=1, keepdims=True)
    c, s = math.cos(heading), math.sin(heading)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    d = (d_b @ R.T).astype(np.float32)
    o = np.tile(np.asarray(p, np.float32), (len(d), 1))
    return o, d


def timed(fn, repeat=REPEAT):
    fn()
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - t) / repeat)
    return best


def main():
    t0 = time.perf_counter()
    world = build_world(loads_scenario(SCENARIO, source="bench"))
    print(
        f"build: {time.perf_counter() - t0:.2f} s, {len(world.objects)} objects, "
        f"{world.n_triangles} triangles ({world.n_terrain_triangles} terrain, spacing "
        f"{world.terrain_spacing_m:.2f} m, measured mesh error "
        f"{100 * world.terrain_mesh_error_m:.1f} cm)"
    )
    h0 = float(world.ground_height(0.0, 0.0))
    o, d = frame_rays((0.0, 0.0, -h0 - 6.0), 0.0)
    hits = np.isfinite(world.cast_rays(o, d)).mean()
    print(f"frame: {len(o)} rays, {100 * hits:.0f} % hit")

    def raw():
        out = np.full(len(o), np.inf, np.float32)
        world.scene.run(o, d, dists=out, query="DISTANCE")

    t_raw = timed(raw)
    t1 = timed(lambda: world.cast_rays(o, d))
    t2 = timed(lambda: world.cast_rays(o, d, threads=2))
    t250 = timed(lambda: world.cast_rays(o, d, max_range_m=250.0))
    print(f"embreex alone:            {1e3 * t_raw:7.3f} ms / frame")
    over = 100 * (t1 / t_raw - 1)
    print(f"World.cast_rays, 1 thread: {1e3 * t1:7.3f} ms / frame ({over:+.1f} %)")
    print(f"World.cast_rays, 2 threads: {1e3 * t2:6.3f} ms / frame (x{t1 / t2:.2f} vs 1 thread)")
    print(f"World.cast_rays, 250 m cap: {1e3 * t250:6.3f} ms / frame")

    # clearance: poses among the trees (hub 2-6 m from the nearest crown) and in the open
    rng = np.random.default_rng(0)
    trees = [o_.spec for o_ in world.objects]
    poses = []
    for k in range(200):
        tr = trees[k % len(trees)]
        ang = rng.uniform(0, 2 * math.pi)
        r = tr.crown_radius_m + BODY.rotor_radius_m + rng.uniform(1, 5)
        n, e = tr.at[0] + r * math.cos(ang), tr.at[1] + r * math.sin(ang)
        p = np.array([n, e, -float(world.ground_height(n, e)) - rng.uniform(4, 12)])
        poses.append(p)
    R = np.eye(3)
    world.clearance(poses[0], R, BODY)
    t = time.perf_counter()
    vals = [world.clearance(p, R, BODY) for p in poses]
    t_c = (time.perf_counter() - t) / len(poses)
    print(
        f"clearance among trees:     {1e6 * t_c:7.1f} us / query (median clearance "
        f"{np.median(vals):.2f} m)"
    )

    clearance_vs_reference(world)


def clearance_vs_reference(world):
    """Per-call World.clearance and the reference on the same poses: along the route at
    NOE heights (skids 2-8 m up) with flight-like attitudes, alternated CLEARANCE_ROUNDS
    times (the machine's load reaches both alike); medians and their ratio."""
    body = body_shape(VEHICLE_MODELS["generic"]())
    rng = np.random.default_rng(1)
    wps = np.array([[0, 0], [400, 0], [700, 300], [1000, 300]], float)
    poses = []
    for k in range(600):
        leg = k % 3
        t = rng.uniform()
        n, e = wps[leg] + t * (wps[leg + 1] - wps[leg]) + rng.normal(0, 5, 2)
        psi = math.atan2(*(wps[leg + 1] - wps[leg])[::-1])
        up = float(world.ground_height(n, e)) + body.skid_below_cg_m + rng.uniform(2, 8)
        R = quat_to_dcm(euler_to_quat(*rng.normal(0, 0.08, 2), psi + rng.normal(0, 0.1)))
        poses.append((np.array([n, e, -up]), R))
    new = [world.clearance(p, R, body) for p, R in poses]
    ref = [C.reference_clearance(world, p, R, body) for p, R in poses]
    t_new, t_ref = [], []
    for _ in range(CLEARANCE_ROUNDS):
        t = time.perf_counter()
        for p, R in poses:
            world.clearance(p, R, body)
        t_new.append((time.perf_counter() - t) / len(poses))
        t = time.perf_counter()
        for p, R in poses:
            C.reference_clearance(world, p, R, body)
        t_ref.append((time.perf_counter() - t) / len(poses))
    tn, tr = float(np.median(t_new)), float(np.median(t_ref))
    diff = np.abs(np.subtract(new, ref)).max()
    print(
        f"clearance, flight poses:   {1e6 * tn:7.1f} us / call, reference {1e6 * tr:.1f} us "
        f"(x{tr / tn:.2f} faster; {len(poses)} poses, largest difference {diff:.1e} m)"
    )


if __name__ == "__main__":
    main()
