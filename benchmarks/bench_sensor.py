"""Range-sensor frame and database fusion on a fig6-like scene (~300 trees on hills).

Run: ``.venv/bin/python benchmarks/bench_sensor.py``. Prints, per configuration, the median
time of one sensor frame (rotation + cast + points to W), of embreex alone on the same rays
(the same run, interleaved), their ratio, and one database fusion of the frame's points.
Targets (issue 3): frame within 15 % of embreex alone; a fusion under 0.3 ms.

The scene uses the world engineer's builder when it provides one (``noeflight.world``), and
otherwise triangles built here: hills as a 2.5 m height-field mesh over 800 x 800 m and 300
cone-crowned trees with box trunks.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from noeflight.frames import euler_to_quat, quat_to_dcm
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.params import SensorParams
from noeflight.sensing.rangefinder import RangeSensor
from noeflight.sensing.testing import (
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
REPEAT = 3  # timings per pose


def hills(n, e):
    """Smooth hills, ~8 m relief at ~250 m wavelength (the scenario example's values)."""
    return 4.0 * np.sin(2 * np.pi * n / 250.0) * np.cos(2 * np.pi * e / 310.0) + 2.0 * np.sin(
        2 * np.pi * (n + e) / 180.0
    )


def build_scene(rng: np.random.Generator) -> tuple[TriangleScene, callable]:
    tris = [heightfield_triangles(hills, (-HALF_M, HALF_M), (-HALF_M, HALF_M), POSTING_M)]
    # Trees in a band ahead of the flight path (north), as in Fig. 6's regions.
    for _ in range(N_TREES):
        n, e = rng.uniform(-50.0, 350.0), rng.uniform(-120.0, 120.0)
        g = float(hills(n, e))
        top = g + rng.uniform(8.0, 15.0)
        r = rng.uniform(2.0, 4.0)
        tris.append(cone_triangles((n, e), r, g + 2.0, top))
        tris.append(box_triangles((n, e), (0.3, 0.3), g - 0.5, g + 2.0))
    return TriangleScene(np.concatenate(tris)), hills


def median_us(samples) -> float:
    return float(np.median(samples)) * 1e6


def main() -> None:
    rng = np.random.default_rng(SEED)
    world, prior = build_scene(rng)
    print(f"scene: {len(world.triangles)} triangles, {N_TREES} trees")
    prm = SensorParams()
    poses = []
    for k in range(FRAMES):
        n = -100.0 + 5.0 * k
        e = 10.0 * math.sin(k / 7.0)
        h = float(hills(n, e)) + 4.0
        psi = 0.2 * math.sin(k / 5.0)
        R = quat_to_dcm(euler_to_quat(0.03 * math.sin(k), -0.05, psi))
        poses.append((np.array([n, e, -h]), R))

    for threads in (1, 2):
        sensor = RangeSensor(prm, world, np.random.default_rng(1), threads=threads)
        pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None
        t_frame, t_embree, t_fuse, n_pts = [], [], [], []
        db = InertialDatabase(prior, (0.0, 0.0))
        for p_W, R in poses:
            # The same rays as the frame, handed to embreex directly.
            frame = sensor.scan(p_W, R)
            o = np.ascontiguousarray(sensor._origins)
            d = np.ascontiguousarray(sensor._dirs_W)
            if pool is None:

                def alone(o=o, d=d):
                    return world.scene.run(o, d, query="DISTANCE")
            else:
                cuts = np.linspace(0, len(o), threads + 1).astype(int)

                def alone(o=o, d=d, cuts=cuts, pool=pool, threads=threads):
                    parts = pool.map(
                        lambda k: world.scene.run(
                            o[cuts[k] : cuts[k + 1]], d[cuts[k] : cuts[k + 1]], query="DISTANCE"
                        ),
                        range(threads),
                    )
                    return np.concatenate(list(parts))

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
        print(
            f"threads={threads}: frame {fr:8.0f} us   embreex alone {em:8.0f} us   "
            f"ratio {fr / em:5.3f} (target <= 1.15)   "
            f"fusion {median_us(t_fuse):6.0f} us for {int(np.median(n_pts))} points "
            f"(target < 300 us)"
        )
        if pool is not None:
            pool.shutdown()


if __name__ == "__main__":
    main()
