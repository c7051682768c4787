"""Small triangle scenes for the sensing tests and benchmark.

A stand-in for ``noeflight.world.World`` with the same ray-casting contract
(``cast_rays(origins_W, dirs_W, threads=1, max_range_m=inf) -> (N,) float32``, ``np.inf``
when nothing is hit), built directly on embreex from the triangles a test places exactly
where it wants them (a plane, a box, a cone), so that expected images can be worked out
by hand. It is not a world model: scenes are whatever the caller builds.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex import mesh_construction, rtcore_scene

EMBREE_MISS = 1e37  # embreex's distance for a ray that hits nothing


class TriangleScene:
    """Ray casting against a fixed set of triangles (T, 3, 3), W coordinates (z down)."""

    def __init__(self, triangles: np.ndarray) -> None:
        self.triangles = np.ascontiguousarray(triangles, dtype=np.float32)
        self.scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(self.scene, self.triangles)
        self._pool: ThreadPoolExecutor | None = None

    def _run(self, origins: np.ndarray, dirs: np.ndarray, tfar: float) -> np.ndarray:
        if np.isfinite(tfar):
            d = np.full(len(origins), tfar, dtype=np.float32)
            self.scene.run(origins, dirs, dists=d, query="DISTANCE")
            d[d >= np.float32(tfar)] = np.inf
            return d
        d = self.scene.run(origins, dirs, query="DISTANCE")
        d[d >= EMBREE_MISS] = np.inf
        return d

    def cast_rays(
        self,
        origins_W: np.ndarray,
        dirs_W: np.ndarray,
        threads: int = 1,
        max_range_m: float = np.inf,
    ) -> np.ndarray:
        o = np.ascontiguousarray(origins_W, dtype=np.float32)
        d = np.ascontiguousarray(dirs_W, dtype=np.float32)
        if threads <= 1 or len(o) < 2 * threads:
            return self._run(o, d, max_range_m)
        if self._pool is None or self._pool._max_workers != threads:
            self._pool = ThreadPoolExecutor(max_workers=threads)
        cuts = np.linspace(0, len(o), threads + 1).astype(int)
        parts = self._pool.map(
            lambda k: self._run(o[cuts[k] : cuts[k + 1]], d[cuts[k] : cuts[k + 1]], max_range_m),
            range(threads),
        )
        return np.concatenate(list(parts))


def heightfield_triangles(height, n_range, e_range, spacing: float) -> np.ndarray:
    """Triangles of the surface ``h = height(n, e)`` (up) sampled on a grid, (T, 3, 3) in W."""
    n = np.arange(n_range[0], n_range[1] + 0.5 * spacing, spacing)
    e = np.arange(e_range[0], e_range[1] + 0.5 * spacing, spacing)
    nn, ee = np.meshgrid(n, e, indexing="ij")
    v = np.stack([nn, ee, -np.asarray(height(nn, ee), dtype=float)], axis=-1)
    a, b = v[:-1, :-1], v[1:, :-1]
    c, d = v[1:, 1:], v[:-1, 1:]
    t1 = np.stack([a, b, c], axis=-2).reshape(-1, 3, 3)
    t2 = np.stack([a, c, d], axis=-2).reshape(-1, 3, 3)
    return np.concatenate([t1, t2]).astype(np.float32)


def box_triangles(center_ne, half_ne, bottom_h: float, top_h: float, heading_rad: float = 0.0):
    """A closed box: footprint centred at ``center_ne`` with half-sizes ``half_ne`` (along the
    rotated north / east axes), from height ``bottom_h`` to ``top_h`` (up). (12, 3, 3) in W."""
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    corners = []
    for zn, ze in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        dn, de = zn * half_ne[0], ze * half_ne[1]
        corners.append((center_ne[0] + c * dn - s * de, center_ne[1] + s * dn + c * de))
    lo = [(n, e, -bottom_h) for n, e in corners]
    hi = [(n, e, -top_h) for n, e in corners]
    tris = [
        (hi[0], hi[1], hi[2]),
        (hi[0], hi[2], hi[3]),
        (lo[0], lo[2], lo[1]),
        (lo[0], lo[3], lo[2]),
    ]
    for k in range(4):
        m = (k + 1) % 4
        tris += [(lo[k], lo[m], hi[m]), (lo[k], hi[m], hi[k])]
    return np.asarray(tris, dtype=np.float32)


def cone_triangles(center_ne, radius: float, base_h: float, top_h: float, sides: int = 12):
    """A tree-like cone (crown) from a circle of ``radius`` at ``base_h`` to an apex at
    ``top_h``, with its base disc. (2 sides, 3, 3) in W."""
    a = np.linspace(0.0, 2 * np.pi, sides + 1)
    ring = np.stack(
        [center_ne[0] + radius * np.cos(a), center_ne[1] + radius * np.sin(a), -base_h + 0 * a],
        axis=-1,
    )
    apex = np.array([center_ne[0], center_ne[1], -top_h])
    base = np.array([center_ne[0], center_ne[1], -base_h])
    tris = []
    for k in range(sides):
        tris.append((ring[k], ring[k + 1], apex))
        tris.append((ring[k], base, ring[k + 1]))
    return np.asarray(tris, dtype=np.float32)
