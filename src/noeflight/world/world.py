"""The true world: terrain, coarse prior, obstacles and the Embree scene (Sec. III).

The paper renders polygons with graphics hardware and reads the depth buffer (Sec. III.B);
here the same polygons go to Embree, cast in packets by ``noeflight.world.embree_packets``
(``sensor.ray_caster = "packet"``, the default) or ray by ray by ``embreex`` (the reference
and the fallback); the caster's scene is built once per world, at its first use. Clearance and
collision use the exact analytic shapes instead (:mod:`noeflight.world.clearance`).

Coordinates: W is north-east-down (z down); every height answered here is up (-z).
"""

from __future__ import annotations

import itertools
import logging
import math
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex import rtcore_scene as _rtcs
from embreex.mesh_construction import TriangleMesh

from noeflight._jit import njit
from noeflight.scenario.schema import PRIOR_POSTING_M
from noeflight.sensing.params import RAY_CASTERS, SensorParams
from noeflight.world import clearance as C
from noeflight.world.embree_packets import PacketCasterUnavailable, PacketScene
from noeflight.world.obstacles import Solid
from noeflight.world.prims import PRIM_WIDTH, prim_top
from noeflight.world.terrain import GridTerrain, Terrain, sample_prior, terrain_eval

# Terrain triangulation: the largest height error allowed between the triangles and the
# analytic terrain (m). A tenth of a metre is far below the database's 2 m cells and the
# guidance's 3 m safety margin; the error actually obtained is measured at build time.
TERRAIN_MESH_TOL_M = 0.10
# Spacing limits (m) of the terrain triangles: 1 m at the finest (cost), 4 m at the
# coarsest (the brief's 2-4 m; a 128 x 128 frame at 250 m sees ~ 3.4 m between rays).
TERRAIN_SPACING_MIN_M = 1.0
TERRAIN_SPACING_MAX_M = 4.0
# Culling grid for clearance and surface queries: cells a bit larger than a tree crown, so
# that a query touches a handful of cells and a cell holds a handful of primitives.
CULL_CELL_M = 10.0
# Threaded ray casts (cast_rays): contiguous chunks per thread, taken as they come. More
# chunks balance better and each costs a Python call (~10 us); 8 measured best for a
# 128 x 128 frame (benchmarks/bench_loop.py). Batches below MIN_RAYS_PER_CHUNK per chunk
# run on the caller's thread alone.
CAST_CHUNKS_PER_THREAD = 8
CAST_MIN_RAYS_PER_CHUNK = 256
# How long the caller waits for a helper thread to start (a busy machine may not schedule it;
# the caller then starts alone and the helper joins when it can): ~ a thread wake-up.
CAST_START_WAIT_S = 0.5e-3
log = logging.getLogger(__name__)
_FALLBACKS_LOGGED: set[str] = set()  # each reason is logged once per process


def terrain_spacing(terrain: Terrain) -> float:
    """Largest triangle spacing whose interpolation error is within TERRAIN_MESH_TOL_M.

    For a triangle of the grid split (legs s), the linear interpolant's error is at most
    kappa r^2 / 2 with r = s / sqrt(2) the circumradius and kappa a bound on |h''|:
    s = sqrt(4 tol / kappa), clamped to [MIN, MAX]. A DEM is also never meshed coarser than
    its own posting.
    """
    kappa = terrain.curvature_bound()
    s = TERRAIN_SPACING_MAX_M if kappa <= 0 else math.sqrt(4.0 * TERRAIN_MESH_TOL_M / kappa)
    if isinstance(terrain, GridTerrain):
        s = min(s, terrain.dn, terrain.de)
    return float(min(TERRAIN_SPACING_MAX_M, max(TERRAIN_SPACING_MIN_M, s)))


@njit(cache=True)
def _grid_error(kind, fp, waves, grid, n, e, z):
    """Largest |mesh - terrain| at the triangles' centroids and the diagonal midpoints."""
    worst = 0.0
    for i in range(n.shape[0] - 1):
        for j in range(e.shape[0] - 1):
            z00, z10, z01, z11 = z[i, j], z[i + 1, j], z[i, j + 1], z[i + 1, j + 1]
            # triangles (00, 10, 11) and (00, 11, 01)
            for k in range(3):
                if k == 0:
                    pn = (2 * n[i] + 2 * n[i + 1]) / 4.0
                    pe = (2 * e[j] + 2 * e[j + 1]) / 4.0
                    zm = 0.5 * (z00 + z11)
                elif k == 1:
                    pn = (n[i] + 2 * n[i + 1]) / 3.0
                    pe = (2 * e[j] + e[j + 1]) / 3.0
                    zm = (z00 + z10 + z11) / 3.0
                else:
                    pn = (2 * n[i] + n[i + 1]) / 3.0
                    pe = (e[j] + 2 * e[j + 1]) / 3.0
                    zm = (z00 + z11 + z01) / 3.0
                h = terrain_eval(kind, fp, waves, grid, pn, pe).h
                err = abs(h - zm)
                if err > worst:
                    worst = err
    return worst


@njit(cache=True)
def _surface_many(n, e, kind, fp, waves, grid, prims, cell_start, cell_items, gp, out):
    nn = int(gp[3])
    ne = int(gp[4])
    for q in range(n.shape[0]):
        h = terrain_eval(kind, fp, waves, grid, n[q], e[q]).h
        i = min(max(int(math.floor((n[q] - gp[0]) / gp[2])), 0), nn - 1)
        j = min(max(int(math.floor((e[q] - gp[1]) / gp[2])), 0), ne - 1)
        c = i * ne + j
        for k in range(cell_start[c], cell_start[c + 1]):
            t = prim_top(prims[cell_items[k]], n[q], e[q])
            if t > h:
                h = t
        out[q] = h


def _halving_bounds(n: int, min_chunk: int) -> np.ndarray:
    """Chunk bounds of a background cast: each chunk half of what is left (at least
    ``min_chunk`` rays). A helper casting while the caller runs Python gets the GIL back
    between two chunks only when CPython forces a switch (every 5 ms), so it must need it
    rarely: it casts the first half in one call. The caller, once at ``finish()``, takes
    the small chunks of the end (Embree releases the GIL, so the helper takes more then).
    Measured on fig6 with the sensor pipeline: 38x real time against 31x with 16 equal
    chunks (two runs each, 1 frame = 16384 rays)."""
    bounds = [0]
    while bounds[-1] < n:
        left = n - bounds[-1]
        bounds.append(bounds[-1] + min(left, max(min_chunk, left // 2)))
    return np.array(bounds)


class RayCastJob:
    """A ray cast running on helper threads (``World.cast_rays_start``)."""

    def __init__(self, world, o, d, out, bounds, nxt, futures, max_range_m, caster):
        self._world = world
        self._caster = caster
        self._args = (o, d, out, bounds, nxt)
        self._futures = futures
        self._max_range_m = max_range_m
        self._result: np.ndarray | None = None

    def finish(self) -> np.ndarray:
        """Help with the chunks left, wait for the helpers; the distances (float32)."""
        if self._result is None:
            if self._args[3] is None:  # the packet caster's thread (World.cast_rays_start)
                self._world._packets.finish()
            else:
                self._world._run_chunks(*self._args, None, self._caster)
            for f in self._futures:
                f.result()
            out = self._args[2]
            if np.isfinite(self._max_range_m):
                out[out >= np.float32(self._max_range_m)] = np.inf
            self._result = out
        return self._result


class World:
    """Terrain + prior + obstacles + the Embree scene; built once.

    ``extent`` = (n_min, n_max, e_min, e_max) in metres: the terrain is triangulated over it
    (the sensor sees no ground outside), the prior covers it. ``ray_caster`` (one of
    RAY_CASTERS) casts the sensor's rays; "packet" falls back to "embreex", logged once, when
    it cannot load (``ray_caster`` then says "embreex" and ``ray_caster_fallback`` why).
    """

    def __init__(
        self,
        terrain: Terrain,
        objects: list[Solid],
        extent: tuple[float, float, float, float],
        prior_posting_m: float = PRIOR_POSTING_M,
        terrain_spacing_m: float | None = None,
        ray_caster: str = SensorParams.ray_caster,
    ):
        if ray_caster not in RAY_CASTERS:
            raise ValueError(f"ray_caster must be one of {RAY_CASTERS} (got {ray_caster!r})")
        self.terrain = terrain
        self.objects = list(objects)
        self.extent = tuple(float(v) for v in extent)
        self.prior = sample_prior(terrain, self.extent, prior_posting_m)
        self._trepr = terrain.repr()
        # all primitives, and which object each belongs to
        if self.objects:
            self.prims = np.ascontiguousarray(np.concatenate([o.prims for o in self.objects]))
            self.prim_object = np.concatenate(
                [np.full(len(o.prims), k) for k, o in enumerate(self.objects)]
            )
        else:
            self.prims = np.zeros((0, PRIM_WIDTH))
            self.prim_object = np.zeros(0, dtype=int)
        self._boxes, self._cell_start, self._cell_items, self._gp = C.build_cull_grid(
            self.prims, self.extent, CULL_CELL_M
        )
        self._pool: ThreadPoolExecutor | None = None
        self._embreex_scene = None
        self._packets: PacketScene | None = None
        # (body, cores in B, radii) of the last clearance's body (C.body_geometry, once per body)
        self._clearance_body: tuple | None = None
        self._build_mesh(terrain_spacing_m)
        self.ray_caster_fallback: str | None = None
        self._caster_asked = ray_caster
        self._caster_in_use: str | None = None  # the scene is built on first use

    # ------------------------------------------------------------------ scene
    def _build_mesh(self, spacing: float | None) -> None:
        s = terrain_spacing(self.terrain) if spacing is None else float(spacing)
        n_min, n_max, e_min, e_max = self.extent
        ni = max(2, math.ceil((n_max - n_min) / s) + 1)
        nj = max(2, math.ceil((e_max - e_min) / s) + 1)
        n = n_min + s * np.arange(ni)
        e = e_min + s * np.arange(nj)
        nn, ee = np.meshgrid(n, e, indexing="ij")
        z = self.terrain.height(nn, ee)
        self.terrain_spacing_m = s
        self._mesh_axes = (n, e)  # for terrain_mesh_error_m, measured when first asked
        self._mesh_error_m: float | None = None
        verts = np.stack([nn.ravel(), ee.ravel(), -z.ravel()], 1)
        idx = np.arange(ni * nj).reshape(ni, nj)
        a = idx[:-1, :-1].ravel()
        b = idx[1:, :-1].ravel()
        c = idx[1:, 1:].ravel()
        d = idx[:-1, 1:].ravel()
        tris = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        vs, ts, off = [verts], [tris], len(verts)
        for o in self.objects:
            v, t = o.mesh()
            vs.append(v)
            ts.append(t + off)
            off += len(v)
        self._verts = np.ascontiguousarray(np.concatenate(vs), dtype=np.float32)
        self._tris = np.ascontiguousarray(np.concatenate(ts), dtype=np.int32)
        self.n_terrain_triangles = len(tris)
        self.n_triangles = len(self._tris)

    @property
    def ray_caster(self) -> str:
        """The caster the sensor's rays go to ("packet" or "embreex"; its scene is built on
        first use: a world built for a check or for the pictures never builds one)."""
        if self._caster_in_use is None:
            self._caster_in_use = self._load_caster(self._caster_asked)
        return self._caster_in_use

    def prepare_caster(self) -> str:
        """Build the ray caster's scene now (the closed loop's set-up), not at the first ray."""
        return self.ray_caster

    def _load_caster(self, name: str) -> str:
        """Build the scene of the caster ``name``; the packet caster falls back to embreex
        (logged once per reason). Returns the caster in use."""
        if name == "packet":
            try:
                self._packets = PacketScene.build(self._verts, self._tris)
                return "packet"
            except PacketCasterUnavailable as e:
                self.ray_caster_fallback = str(e)
                if str(e) not in _FALLBACKS_LOGGED:
                    _FALLBACKS_LOGGED.add(str(e))
                    log.warning(
                        "packet ray caster unavailable (%s): the sensor casts with embreex", e
                    )
        _ = self.scene  # build and commit now, not in the first frame
        return "embreex"

    @property
    def scene(self):
        """The ``embreex`` scene of the triangles (built and committed on first use: the
        reference caster, and the fallback)."""
        if self._embreex_scene is None:
            scene = _rtcs.EmbreeScene()
            self._mesh = TriangleMesh(scene, self._verts, self._tris)
            # commit now (embreex commits on the first run): one dummy ray
            scene.run(
                np.zeros((1, 3), np.float32),
                np.array([[0, 0, 1]], np.float32),
                dists=np.zeros(1, np.float32),
                query="DISTANCE",
            )
            self._embreex_scene = scene
        return self._embreex_scene

    def _caster_of(self, caster: str | None) -> str:
        if caster is None:
            return self.ray_caster
        if caster not in RAY_CASTERS:
            raise ValueError(f"caster must be one of {RAY_CASTERS} (got {caster!r})")
        if caster == "packet" and self._packets is None and self._caster_in_use is None:
            self.prepare_caster()
        if caster == "packet" and self._packets is None:
            raise RuntimeError(
                f"the packet caster is not loaded here ({self.ray_caster_fallback or 'not asked'})"
            )
        return caster

    def _cast(self, caster: str, o, d, out, i0: int, i1: int) -> None:
        """Rays i0:i1 with ``caster``: ``out`` holds their tfar and receives the distances."""
        if caster == "packet":
            self._packets.cast(o, d, out, i0, i1)
        else:
            # slices are views: Embree writes the distances into ``out`` in place
            self.scene.run(o[i0:i1], d[i0:i1], dists=out[i0:i1], query="DISTANCE")

    @property
    def terrain_mesh_error_m(self) -> float:
        """Largest |mesh - terrain| (m) at the triangles' centroids and diagonal midpoints.

        Measured on first use, not at build: it costs as much as the rest of the terrain
        mesh (0.22 s of a fig6 world's 0.6 s) and only tests and benchmarks read it."""
        if self._mesh_error_m is None:
            n, e = self._mesh_axes
            nn, ee = np.meshgrid(n, e, indexing="ij")
            z = self.terrain.height(nn, ee)
            r = self._trepr
            self._mesh_error_m = float(_grid_error(r.kind, r.fp, r.waves, r.grid, n, e, z))
        return self._mesh_error_m

    @property
    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """(vertices float32 (V, 3) W, triangles int32 (T, 3)) as given to Embree."""
        return self._verts, self._tris

    # ------------------------------------------------------------------ rays
    def cast_rays(
        self,
        origins_W: np.ndarray,
        dirs_W: np.ndarray,
        threads: int = 1,
        max_range_m: float = np.inf,
        caster: str | None = None,
    ) -> np.ndarray:
        """Distance (float32, m) along each unit ray to the first hit; inf when none within
        ``max_range_m``. origins_W, dirs_W: (N, 3) float32 (other dtypes are converted).
        ``caster``: one of RAY_CASTERS, None for the world's ``ray_caster``.

        ``threads`` > 1 shares the batch between that many threads (both casters release the
        GIL): the rays are cut into ``threads * CAST_CHUNKS_PER_THREAD`` contiguous chunks and
        each thread, the caller's included, casts the next chunk not yet taken until none is
        left. Taking chunks as they come balances the load: a sensor frame's sky rows cost
        far more than its ground rows (two fixed halves were measured no faster than one
        thread), and a thread the OS does not schedule delays nothing. Every ray is cast on
        its own (rtcIntersect1, or its own lane of a packet), so the distances do not depend
        on the split."""
        caster = self._caster_of(caster)
        if (
            threads <= 1
            or len(origins_W) < CAST_MIN_RAYS_PER_CHUNK * CAST_CHUNKS_PER_THREAD * threads
        ):
            o = np.ascontiguousarray(origins_W, dtype=np.float32)
            d = np.ascontiguousarray(dirs_W, dtype=np.float32)
            out = np.full(len(o), max_range_m, dtype=np.float32)
            self._cast(caster, o, d, out, 0, len(o))
            if np.isfinite(max_range_m):
                out[out >= np.float32(max_range_m)] = np.inf
            return out
        return self.cast_rays_start(
            origins_W,
            dirs_W,
            helpers=threads - 1,
            max_range_m=max_range_m,
            wait_start=True,
            caster=caster,
        ).finish()

    def cast_rays_start(
        self,
        origins_W: np.ndarray,
        dirs_W: np.ndarray,
        helpers: int = 1,
        max_range_m: float = np.inf,
        wait_start: bool = False,
        caster: str | None = None,
    ) -> RayCastJob:
        """Start casting on ``helpers`` background threads and return at once; the job's
        ``finish()`` casts what the helpers have not taken yet on the caller's thread, waits
        for them and returns what ``cast_rays`` returns (the same distances). The arrays
        must not change until ``finish()`` has returned. ``wait_start``: wait (at most
        CAST_START_WAIT_S) for each helper to hold the GIL before returning (``cast_rays``
        finishes at once: otherwise the caller takes every chunk, see ``cast_rays``)."""
        caster = self._caster_of(caster)
        o = np.ascontiguousarray(origins_W, dtype=np.float32)
        d = np.ascontiguousarray(dirs_W, dtype=np.float32)
        n = len(o)
        out = np.full(n, max_range_m, dtype=np.float32)
        if caster == "packet" and not wait_start:
            # The packet caster's own thread casts the whole frame without ever taking the
            # GIL (embree_packets, "The caster thread"): no hand-over with the guidance.
            self._packets.start(o, d, out)
            return RayCastJob(self, o, d, out, None, None, [], max_range_m, caster)
        helpers = max(1, int(helpers))
        if self._pool is None or self._pool._max_workers != helpers:
            if self._pool is not None:
                self._pool.shutdown()
            self._pool = ThreadPoolExecutor(max_workers=helpers)
        if wait_start:
            n_chunks = max(
                1, min((helpers + 1) * CAST_CHUNKS_PER_THREAD, n // CAST_MIN_RAYS_PER_CHUNK)
            )
            bounds = np.linspace(0, n, n_chunks + 1).astype(int)
        else:
            bounds = _halving_bounds(n, CAST_MIN_RAYS_PER_CHUNK)
        nxt = itertools.count()  # next(count) is atomic under the GIL
        started = threading.Semaphore(0)
        futs = [
            self._pool.submit(self._run_chunks, o, d, out, bounds, nxt, started, caster)
            for _ in range(helpers)
        ]
        if wait_start:
            # Let a helper take the GIL before the caller starts: otherwise CPython hands it
            # over only after the 5 ms switch interval, and the caller (its chunks take
            # 0.03-0.3 ms each, releasing and retaking the GIL) casts the whole frame alone.
            for _ in futs:
                started.acquire(timeout=CAST_START_WAIT_S)
        return RayCastJob(self, o, d, out, bounds, nxt, futs, max_range_m, caster)

    def _run_chunks(self, o, d, out, bounds, nxt, started, caster) -> None:
        if started is not None:
            started.release()
        while (c := next(nxt)) < len(bounds) - 1:
            self._cast(caster, o, d, out, int(bounds[c]), int(bounds[c + 1]))

    # ------------------------------------------------------------------ heights
    def ground_height(self, n, e) -> np.ndarray:
        """The analytic terrain height (m, up)."""
        return self.terrain.height(n, e)

    def surface_height(self, n, e) -> np.ndarray:
        """The true highest surface (m, up): max of the terrain and every object's top."""
        n_arr, e_arr = np.broadcast_arrays(np.asarray(n, dtype=float), np.asarray(e, dtype=float))
        nf = np.ascontiguousarray(n_arr, dtype=float).ravel()
        ef = np.ascontiguousarray(e_arr, dtype=float).ravel()
        out = np.empty(nf.size)
        r = self._trepr
        _surface_many(
            nf,
            ef,
            r.kind,
            r.fp,
            r.waves,
            r.grid,
            self.prims,
            self._cell_start,
            self._cell_items,
            self._gp,
            out,
        )
        return out.reshape(n_arr.shape)

    # ------------------------------------------------------------------ clearance
    def clearance(self, p_W, R_WB, body) -> float:
        """Smallest distance (m) between the body (rotor disc, fuselage capsule, and the tail
        rotor and skid tubes when it has them) at pose (p_W, R_WB) and the true world
        (terrain, every object), from the exact shapes.
        Zero or negative means contact."""
        # the body's cores in B, prepared once per body (a frozen dataclass: the same object
        # is the same shape)
        g = self._clearance_body
        if g is None or g[0] is not body:
            g = self._clearance_body = (body, *C.body_geometry(body))
        r = self._trepr
        return float(
            C.world_clearance(
                np.ascontiguousarray(p_W, dtype=float),
                np.ascontiguousarray(R_WB, dtype=float),
                g[1],
                g[2],
                r.kind,
                r.fp,
                r.waves,
                r.grid,
                self.prims,
                self._boxes,
                self._cell_start,
                self._cell_items,
                self._gp,
            )
        )

    def collided(self, p_W, R_WB, body) -> bool:
        return self.clearance(p_W, R_WB, body) <= 0.0

    def stop_threads(self) -> None:
        """Stop the threads the casts started (the pool's, the packet caster's); the next
        cast starts them again."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        if self._packets is not None:
            self._packets.stop_thread()

    def close(self) -> None:
        self.stop_threads()
        if self._packets is not None:
            self._packets.close()
            self._packets = None
