"""Range-sensor frame and database fusion on a fig6-like scene (~300 trees on hills).

Run: ``.venv/bin/python benchmarks/bench_sensor.py``. Prints, per configuration, the median
(and minimum) time of one sensor frame (rotation + cast + points to W), of embreex alone on
the same rays (the same run, interleaved pair by pair), their ratio, one database fusion of
the frame's points, and one database shift.
Targets: frame within 15 % of embreex alone; a fusion under 0.3 ms.

The scene is the world engineer's ``build_world`` on a scenario of 300 random trees on 8 m
hills (``FIG6_LIKE``); without ``noeflight.world``, triangles built here (hills as a 2.5 m
height-field mesh over 800 x 800 m and 300 cone-crowned trees with box trunks). "embreex
alone" is ``scene.run`` with the sensor's query (first hit within max_range_m) on the very
rays of the frame, split over the same number of threads.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from noeflight.frames import euler_to_quat, quat_to_dcm
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.params import DatabaseParams, SensorParams
from noeflight.sensing.rangefinder import RangeSensor

# the hand-built triangle scenes of the sensing tests (tests/triangle_scenes.py)
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from triangle_scenes import (  # noqa: E402
    TriangleScene,
    box_triangles,
    cone_triangles,
    heightfield_triangles,
)

SEED = 6  # fixed scene and flight
N_TREES = 300  # Fig. 6 shows a few hundred trees
HALF_M = 400.0  # scene half-extent
POSTING_M = 2.5  # terrain mesh spacing
FRAMES = 60  # poses timed per configuration (medians)
REPEAT = 5  # timing pairs per pose


def hills(n, e):
    """Smooth hills, ~8 m relief at ~250 m wavelength (the scenario example's values)."""
    return 4.0 * np.sin(2 * np.pi * n / 250.0) * np.cos(2 * np.pi * e / 310.0) + 2.0 * np.sin(
        2 * np.pi * (n + e) / 180.0
    )


FIG6_LIKE = {  # a scenario in the spec's terms: 300 random trees on hills (Fig. 6)
    "name": "bench-fig6-like",
    "seed": SEED,
    "flight": {"start": [-100.0, 0.0]},
    "route": {"waypoints": [[-100.0, 0.0], [400.0, 0.0]]},
    "terrain": {"kind": "hills", "amplitude_m": 8.0, "wavelength_m": 250.0},
    "region": [
        {
            "kind": "tree",
            "polygon": [[-50.0, -120.0], [350.0, -120.0], [350.0, 120.0], [-50.0, 120.0]],
            "count": N_TREES,
            "height_m": [8.0, 15.0],
            "crown_radius_m": [2.0, 4.0],
            "min_spacing_m": 6.0,
        }
    ],
}


def build_scene(rng: np.random.Generator):
    """(world, scene for embreex alone, ground height, prior height, description)."""
    try:
        from noeflight.scenario.load import scenario_from_dict
        from noeflight.world.build import build_world
    except ImportError:
        build_world = None
    if build_world is not None:
        w = build_world(scenario_from_dict(FIG6_LIKE))
        desc = f"noeflight.world: {w.n_triangles} triangles, {len(w.objects)} objects"
        return w, w.scene, w.ground_height, w.prior.height, desc
    tris = [heightfield_triangles(hills, (-HALF_M, HALF_M), (-HALF_M, HALF_M), POSTING_M)]
    # Trees in a band ahead of the flight path (north), as in Fig. 6's regions.
    for _ in range(N_TREES):
        n, e = rng.uniform(-50.0, 350.0), rng.uniform(-120.0, 120.0)
        g = float(hills(n, e))
        top = g + rng.uniform(8.0, 15.0)
        r = rng.uniform(2.0, 4.0)
        tris.append(cone_triangles((n, e), r, g + 2.0, top))
        tris.append(box_triangles((n, e), (0.3, 0.3), g - 0.5, g + 2.0))
    w = TriangleScene(np.concatenate(tris))
    return w, w.scene, hills, hills, f"own triangles: {len(w.triangles)}, {N_TREES} trees"


def median_us(samples) -> float:
    return float(np.median(samples)) * 1e6


def packet_vs_embreex(world, scene, poses, prm) -> None:
    """The packet caster (rtcIntersect16 from a compiled loop) against embreex
    (rtcIntersect1 per ray) on the very rays of each frame, one core, pair by pair; and the
    largest difference of their distances over every ray of every frame (goal <= 1e-4 m)."""
    if getattr(world, "ray_caster", None) != "packet":
        print(f"packet caster: not in use here ({getattr(world, 'ray_caster_fallback', '')})")
        return
    sensor = RangeSensor(prm, world, np.random.default_rng(1), threads=1)
    tfar = np.float32(prm.max_range_m)
    ratios, t_pk, t_em, worst, rays = [], [], [], 0.0, 0
    for p_W, R in poses:
        sensor.scan(p_W, R)
        o = np.ascontiguousarray(sensor._origins)
        d = np.ascontiguousarray(sensor._dirs_W)
        for _ in range(REPEAT):
            ref = np.full(len(o), tfar, dtype=np.float32)
            t0 = time.perf_counter()
            scene.run(o, d, dists=ref, query="DISTANCE")
            t1 = time.perf_counter()
            got = world.cast_rays(o, d, max_range_m=prm.max_range_m, caster="packet")
            t2 = time.perf_counter()
            t_em.append(t1 - t0)
            t_pk.append(t2 - t1)
            ratios.append((t1 - t0) / (t2 - t1))
        ref[ref >= tfar] = np.inf
        hit = np.isfinite(ref)
        if not np.array_equal(hit, np.isfinite(got)):
            raise SystemExit("packet caster: a ray hits with one caster and not the other")
        worst = max(worst, float(np.max(np.abs(got[hit].astype(float) - ref[hit]), initial=0)))
        rays += len(o)
    print(
        f"packet caster, one core: {median_us(t_pk):6.0f} us a frame against embreex "
        f"{median_us(t_em):6.0f} us on the same rays: {np.median(ratios):.2f}x faster "
        f"(median of pairs; goal >= 3x); largest difference {worst:.2e} m over {rays} rays "
        f"(goal <= 1e-4 m)"
    )


def main() -> None:
    rng = np.random.default_rng(SEED)
    world, scene, ground, prior, desc = build_scene(rng)
    print(f"scene: {desc}")
    print(f"load average: {os.getloadavg()[0]:.2f} (2 cores; above 1 the machine is shared)")
    prm = SensorParams()
    tfar = np.float32(prm.max_range_m)  # the sensor's query: first hit within max range
    poses = []
    for k in range(FRAMES):
        n = -100.0 + 5.0 * k
        e = 10.0 * math.sin(k / 7.0)
        h = float(ground(n, e)) + 4.0
        psi = 0.2 * math.sin(k / 5.0)
        R = quat_to_dcm(euler_to_quat(0.03 * math.sin(k), -0.05, psi))
        poses.append((np.array([n, e, -h]), R))

    for threads in (1, 2):
        sensor = RangeSensor(prm, world, np.random.default_rng(1), threads=threads)
        pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None
        t_frame, t_embree, t_fuse, n_pts = [], [], [], []
        db = InertialDatabase(prior, (0.0, 0.0), DatabaseParams())
        for p_W, R in poses:
            # The same rays as the frame, handed to embreex directly.
            frame = sensor.scan(p_W, R)
            o = np.ascontiguousarray(sensor._origins)
            d = np.ascontiguousarray(sensor._dirs_W)
            if pool is None:

                def alone(o=o, d=d):
                    out = np.full(len(o), tfar, dtype=np.float32)
                    return scene.run(o, d, dists=out, query="DISTANCE")
            else:
                cuts = np.linspace(0, len(o), threads + 1).astype(int)

                def alone(o=o, d=d, cuts=cuts, pool=pool, threads=threads):
                    out = np.full(len(o), tfar, dtype=np.float32)

                    def run(k):
                        a, b = cuts[k], cuts[k + 1]
                        scene.run(o[a:b], d[a:b], dists=out[a:b], query="DISTANCE")

                    list(pool.map(run, range(threads)))
                    return out

            for _ in range(REPEAT):
                t0 = time.perf_counter()
                alone()
                t1 = time.perf_counter()
                frame = sensor.scan(p_W, R)
                t2 = time.perf_counter()
                t_embree.append(t1 - t0)
                t_frame.append(t2 - t1)
            db.recenter(p_W[:2])
            t0 = time.perf_counter()
            db.fuse(frame.points_W)
            t_fuse.append(time.perf_counter() - t0)
            n_pts.append(len(frame.points_W))
        fr, em = median_us(t_frame), median_us(t_embree)
        # The machine is shared: the ratio is taken pair by pair (each frame right after
        # embreex alone on its rays), and also between the fastest of each.
        pair = float(np.median(np.array(t_frame) / np.array(t_embree)))
        best = min(t_frame) / min(t_embree)
        print(
            f"threads={threads}: frame {fr:6.0f} us (min {min(t_frame) * 1e6:5.0f})   "
            f"embreex alone {em:6.0f} us (min {min(t_embree) * 1e6:5.0f})   "
            f"ratio: median of pairs {pair:5.3f}, of minima {best:5.3f} (target <= 1.15)"
        )
        print(
            f"threads={threads}: fusion {median_us(t_fuse):4.0f} us (min {min(t_fuse) * 1e6:4.0f})"
            f" for {int(np.median(n_pts))} points (target < 300 us)"
        )
        if pool is not None:
            pool.shutdown()

    packet_vs_embreex(world, scene, poses, prm)

    # One database shift (copy of the overlap + the prior on the new strips), per direction.
    db = InertialDatabase(prior, (50.0, 50.0), DatabaseParams())
    for name, step in (("north", (100.0, 0.0)), ("north-east", (100.0, 100.0))):
        t = []
        p = np.array([50.0, 50.0])
        for _ in range(20):
            p = p + step
            t0 = time.perf_counter()
            db.recenter(p)
            t.append(time.perf_counter() - t0)
        print(f"database shift {name}: {median_us(t):6.0f} us")


if __name__ == "__main__":
    main()
