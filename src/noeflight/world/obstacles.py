"""Obstacles: trees, houses, telephone poles and wires (Sec. III: "trees, houses, and
telephone poles to represent different kinds of obstacles").

The specs (``Tree``, ``House``, ``Pole``, ``Wire``) are plain frozen dataclasses in scenario
terms: horizontal points ``(north, east)`` in metres, heights up above the ground; their
defaults are the scenario schema's (``noeflight.scenario.schema``), and ``world.build`` passes
every size of a validated scenario explicitly.
``spec.solid(terrain)`` stands the object on the terrain and returns a :class:`Solid`, the
object in W made of convex primitives (:mod:`noeflight.world.prims`), which gives its
triangle mesh (for Embree), its exact distance from points, its top height over points and
its bounding box.

Standing on the terrain: the base is at the terrain height at ``at``. A house stands on the
lowest terrain under its footprint (sampled on a grid of at most ``HOUSE_FOOTPRINT_STEP_M``
plus the corners), so it never floats; on a slope its floor is partly buried, as a real
house with a dug-in foundation would be. A wire's ends are ``height_m`` above the ground at
each end point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from noeflight.scenario.schema import (
    CROWN_BASE_FRACTION,
    EAVE_FRACTION,
    POLE_RADIUS_M,
    TRUNK_RADIUS_M,
    WIRE_RADIUS_M,
)
from noeflight.world import prims as P
from noeflight.world.terrain import Terrain

# Sampling step for the lowest terrain under a house footprint (metres): finer than any
# footprint edge, and the terrain varies over tens of metres.
HOUSE_FOOTPRINT_STEP_M = 1.0


@dataclass(frozen=True)
class Tree:
    at: tuple[float, float]
    height_m: float  # top of the crown above the ground
    crown_radius_m: float
    trunk_radius_m: float = TRUNK_RADIUS_M
    crown_shape: str = "ellipsoid"  # "ellipsoid" | "cone"
    crown_base_m: float | None = None  # bottom of the crown above ground; None: the fraction

    @property
    def crown_base(self) -> float:
        if self.crown_base_m is None:
            return CROWN_BASE_FRACTION * self.height_m
        return self.crown_base_m

    def solid(self, terrain: Terrain) -> Solid:
        n, e = map(float, self.at)
        g = float(terrain.height(n, e))
        zg = -g
        cb = self.crown_base
        if not (0.0 <= cb < self.height_m):
            raise ValueError("crown base must be in [0, height)")
        # Trunk: ground to the crown base (into the crown's bottom for a cone, whose base
        # is flat; the ellipsoid's lowest point is on the axis, where the trunk ends).
        trunk = _row(P.CYL, n, e, zg, n, e, zg - cb, self.trunk_radius_m)
        ch = self.height_m - cb
        if self.crown_shape == "cone":
            crown = _row(P.CONE, n, e, zg - cb, self.crown_radius_m, ch)
        elif self.crown_shape == "ellipsoid":
            crown = _row(P.SPHEROID, n, e, zg - cb - 0.5 * ch, self.crown_radius_m, 0.5 * ch)
        else:
            raise ValueError(f"unknown crown shape {self.crown_shape!r}")
        rows = [trunk, crown] if cb > 0.0 else [crown]
        return Solid(self, np.array(rows), g)


@dataclass(frozen=True)
class House:
    at: tuple[float, float]
    size_m: tuple[float, float]  # length, width
    height_m: float  # ridge height above the floor
    heading_deg: float = 0.0  # direction of the length axis, clockwise from north
    eave_height_m: float | None = None  # None: EAVE_FRACTION x height_m

    @property
    def eave(self) -> float:
        if self.eave_height_m is None:
            return EAVE_FRACTION * self.height_m
        return self.eave_height_m

    def footprint(self) -> np.ndarray:
        """The four corners (4, 2) [north, east]."""
        n, e = map(float, self.at)
        psi = math.radians(self.heading_deg)
        c, s = math.cos(psi), math.sin(psi)
        hl, hw = 0.5 * self.size_m[0], 0.5 * self.size_m[1]
        uv = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
        return np.stack([n + uv[:, 0] * c - uv[:, 1] * s, e + uv[:, 0] * s + uv[:, 1] * c], 1)

    def solid(self, terrain: Terrain) -> Solid:
        n, e = map(float, self.at)
        psi = math.radians(self.heading_deg)
        hl, hw = 0.5 * self.size_m[0], 0.5 * self.size_m[1]
        if not (0.0 < self.eave <= self.height_m):
            raise ValueError("eave height must be in (0, height]")
        # lowest terrain under the footprint (named: the house never floats)
        nu = max(2, math.ceil(2 * hl / HOUSE_FOOTPRINT_STEP_M) + 1)
        nv = max(2, math.ceil(2 * hw / HOUSE_FOOTPRINT_STEP_M) + 1)
        u, v = np.meshgrid(np.linspace(-hl, hl, nu), np.linspace(-hw, hw, nv), indexing="ij")
        c, s = math.cos(psi), math.sin(psi)
        g = float(np.min(terrain.height(n + u * c - v * s, e + u * s + v * c)))
        row = _row(P.PRISM, n, e, -g, psi, hl, hw, self.eave, self.height_m)
        return Solid(self, np.array([row]), g)


@dataclass(frozen=True)
class Pole:
    at: tuple[float, float]
    height_m: float
    radius_m: float = POLE_RADIUS_M

    def solid(self, terrain: Terrain) -> Solid:
        n, e = map(float, self.at)
        g = float(terrain.height(n, e))
        row = _row(P.CYL, n, e, -g, n, e, -g - self.height_m, self.radius_m)
        return Solid(self, np.array([row]), g)


@dataclass(frozen=True)
class Wire:
    from_: tuple[float, float]
    to: tuple[float, float]
    height_m: float  # above the ground at each end
    radius_m: float = WIRE_RADIUS_M

    def solid(self, terrain: Terrain) -> Solid:
        n0, e0 = map(float, self.from_)
        n1, e1 = map(float, self.to)
        g = terrain.height(np.array([n0, n1]), np.array([e0, e1]))
        z0 = -float(g[0]) - self.height_m
        z1 = -float(g[1]) - self.height_m
        # Named simplification: a straight wire (no catenary sag).
        row = _row(P.CYL, n0, e0, z0, n1, e1, z1, self.radius_m)
        return Solid(self, np.array([row]), float(min(g)))


Spec = Tree | House | Pole | Wire


def _row(kind: int, *vals: float) -> np.ndarray:
    r = np.zeros(P.PRIM_WIDTH)
    r[0] = kind
    r[1 : 1 + len(vals)] = vals
    return r


@dataclass
class Solid:
    """An obstacle stood on the terrain: convex primitives (rows) in W."""

    spec: Spec
    prims: np.ndarray  # (k, PRIM_WIDTH)
    ground_m: float  # terrain height the object stands on (up)
    bbox: np.ndarray = field(init=False)  # [n_min, n_max, e_min, e_max, z_min, z_max] (NED)

    def __post_init__(self):
        self.prims = np.ascontiguousarray(self.prims, dtype=float)
        boxes = np.empty((len(self.prims), 6))
        for k, p in enumerate(self.prims):
            P.prim_bbox(p, boxes[k])
        self.bbox = np.array(
            [
                boxes[:, 0].min(),
                boxes[:, 1].max(),
                boxes[:, 2].min(),
                boxes[:, 3].max(),
                boxes[:, 4].min(),
                boxes[:, 5].max(),
            ]
        )

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (V, 3) W, triangles (T, 3) int) of every primitive."""
        vs, ts, off = [], [], 0
        for p in self.prims:
            v, t = P.prim_mesh(p)
            vs.append(v)
            ts.append(t + off)
            off += len(v)
        return np.concatenate(vs), np.concatenate(ts)

    @property
    def mesh_tolerance_m(self) -> float:
        """Bound on the distance between the mesh and the true surface."""
        return max(P.mesh_tolerance(p) for p in self.prims)

    def distance(self, p_W: np.ndarray) -> np.ndarray:
        """Exact Euclidean distance from points (N, 3) W to the solid (0 inside)."""
        pts = np.ascontiguousarray(np.atleast_2d(p_W), dtype=float)
        out = np.empty(len(pts))
        P.prims_distance(self.prims, pts, out)
        return out

    def top_height(self, n, e) -> np.ndarray:
        """Height (up) of the highest surface of the object over (n, e), or -inf."""
        n_arr, e_arr = np.broadcast_arrays(np.asarray(n, dtype=float), np.asarray(e, dtype=float))
        out = np.empty(n_arr.size)
        P.prims_top(self.prims, n_arr.ravel().copy(), e_arr.ravel().copy(), out)
        return out.reshape(n_arr.shape)
