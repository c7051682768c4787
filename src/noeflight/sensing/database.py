"""The inertial database (Sec. III.C): altitude as a function of (north, east), scrolling.

Format (Sec. III.C)
-------------------
- A 700 x 700 m grid, partitioned into 7 x 7 subgrids of 100 x 100 m, of 2 x 2 m cells
  (350 x 350). One altitude (height up, metres above the datum) per cell.
- ``heights[i, j]``: ``i`` is the north index, ``j`` the east index. ``origin_ne`` is the
  (north, east) of the grid's south-west corner; cell ``(i, j)`` covers
  ``[n0 + 2 i, n0 + 2 i + 2) x [e0 + 2 j, e0 + 2 j + 2)``.
- ``heights`` is float32: the cell is 2 m wide and the sensor's points are float32, so float64
  would carry no information (float32 resolves 0.06 mm at 1000 m) while doubling the memory
  traffic of the fusion and of the guidance's scans.
- ``seen[i, j]``: True once a sensor return has landed in the cell.
- ``prior[i, j]``: the prior's value at the cell centre when the cell entered the window (the
  coarse map's bare terrain; the guidance tells terrain from obstacles by the rise above it).
- ``ceiling[i, j]`` ("unknown is not free"): for a cell without a return, the lowest
  height at which a sensor ray has passed over it (free-space carving: nothing in the cell rises
  above a ray that crossed it without a return; the database's 2 m cell is the resolution) or
  at which the helicopter's own body passed over it (``occupy``); ``inf`` when neither has
  happened: the cell has never been looked at. ``known = seen | (ceiling < inf)``.

Scrolling (Sec. III.C: "the helicopter will always be in the center subgrid")
----------------------------------------------------------------------------
The subgrids sit on a fixed 100 m lattice of W (``origin_ne`` is always a multiple of 100 m),
so the database is a window onto one global tiling. When the helicopter leaves the centre
subgrid (cells 150..199 on each axis) the window moves by whole subgrids in that direction
(diagonals too; several at once after a jump). The overlapping part keeps its values
bit-exactly (an array-slice copy, in place: the arrays returned by ``heights`` and ``seen``
stay the same objects); the new strips are filled from the interpolated prior (the paper's
"interpolated DMA data") at the cell centres and are unseen.

Fusion (Sec. III.C: "the new sensor data will replace the old value only if the new value
represents a higher altitude")
-------------------------------------------------------------------------------------------
Points are binned to cells; per cell the maximum height is kept. Interpretation, named: the
max rule is applied between *sensor* values. The first return that lands in an unseen cell
replaces the prior's value (up or down), because the prior is a coarse estimate that the paper
says is "subsequently modified by sensor data"; with the literal rule a prior that
overestimates a valley would never be corrected. ``DatabaseParams.sensor_replaces_prior =
False`` gives the literal rule. Either way a seen cell never goes down: a noise spike or a
bird stays until the cell scrolls out (the format's limit, docs/sensing.md).

Carving (``carve``): after each frame's returns are fused, each return's ray is followed back
towards the sensor for ``DatabaseParams.carve_back_m`` (one sample per cell length) and every
unseen cell it crosses gets ``ceiling = min(ceiling, ray height there)``. A cell looked over
but never hit (the ground between two image rows far ahead, the ground too near below the
field of view's lower edge, a hollow behind a crest) is then known to hold nothing above that
height. Rays without a return are not carved (they end nowhere in the database).

The scatter is a numba loop: DESIGN.md measured 83 us for 16k points against 313-782 us for
``np.maximum.at``; ``benchmarks/bench_sensor.py`` measures ours.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from noeflight._jit import njit
from noeflight.sensing.params import DatabaseParams

PriorHeight = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class DatabaseShift:
    """One scroll of the database, for the closed loop's ``database_shift`` event.

    ``north_subgrids`` / ``east_subgrids``: how many subgrids the window moved (+ = north /
    east, e.g. (1, -1) is a shift to the north-west). ``origin_ne``: the new south-west
    corner; ``old_origin_ne``: the previous one.
    """

    north_subgrids: int
    east_subgrids: int
    origin_ne: tuple[float, float]
    old_origin_ne: tuple[float, float]

    def detail(self) -> dict:
        """A JSON-ready description for the event log."""
        return {
            "north_subgrids": self.north_subgrids,
            "east_subgrids": self.east_subgrids,
            "origin_ne": list(self.origin_ne),
            "old_origin_ne": list(self.old_origin_ne),
        }


@njit(cache=True)
def _fuse_points(points, n0, e0, inv_cell, heights, seen, stamp, tag, replace_prior):
    """Per-cell max of the points' heights (up = -down). Returns the number of cells changed.

    ``stamp``/``tag`` count each changed cell once per call without clearing an array.
    """
    ni, nj = heights.shape
    changed = 0
    for k in range(points.shape[0]):
        fi = (points[k, 0] - n0) * inv_cell
        fj = (points[k, 1] - e0) * inv_cell
        if not (fi >= 0.0 and fj >= 0.0):  # also rejects NaN
            continue
        i = int(fi)
        j = int(fj)
        if i >= ni or j >= nj:
            continue
        h = np.float32(-points[k, 2])
        if not seen[i, j]:
            seen[i, j] = True
            if replace_prior:
                if h != heights[i, j]:
                    heights[i, j] = h
                    if stamp[i, j] != tag:
                        stamp[i, j] = tag
                        changed += 1
                continue
        if h > heights[i, j]:  # Sec. III.C: replace only where higher
            heights[i, j] = h
            if stamp[i, j] != tag:
                stamp[i, j] = tag
                changed += 1
    return changed


@njit(cache=True)
def _carve_rays(points, ox, oy, oz, n0, e0, cell, back_m, stride, seen, ceiling):
    """Free-space carving (module docstring): lower ``ceiling`` of the unseen cells that the
    rays from the sensor origin (ox, oy, oz: W, down) to ``points`` cross, over the last
    ``back_m`` metres (horizontal) before each return. Returns the cells newly made known."""
    ni, nj = seen.shape
    inv = 1.0 / cell
    made = 0
    for k in range(0, points.shape[0], stride):
        pn = points[k, 0]
        pe = points[k, 1]
        pd = points[k, 2]
        dn = ox - pn
        de = oy - pe
        horiz = math.sqrt(dn * dn + de * de)
        if not horiz > 0.5 * cell:
            continue  # a near-vertical ray: its own cell holds the return
        un = dn / horiz
        ue = de / horiz
        slope = (oz - pd) / horiz  # change of "down" per metre towards the sensor
        reach = back_m if back_m < horiz else horiz
        s = 0.5 * cell  # the return's own cell holds the return: start half a cell back
        while s <= reach:
            fi = (pn + s * un - n0) * inv
            fj = (pe + s * ue - e0) * inv
            if fi >= 0.0 and fj >= 0.0:
                i = int(fi)
                j = int(fj)
                if i < ni and j < nj and not seen[i, j]:
                    h = np.float32(-(pd + s * slope))
                    c = ceiling[i, j]
                    if h < c:
                        if c == np.inf:
                            made += 1
                        ceiling[i, j] = h
            s += cell
    return made


@njit(cache=True)
def _occupy_disc(n0, e0, cell, pn, pe, radius, h_low, ceiling):
    """Cells whose centre lies within ``radius`` of (pn, pe): ceiling = min(ceiling, h_low)."""
    ni, nj = ceiling.shape
    i_lo = max(0, int(math.floor((pn - radius - n0) / cell)))
    i_hi = min(ni - 1, int(math.floor((pn + radius - n0) / cell)))
    j_lo = max(0, int(math.floor((pe - radius - e0) / cell)))
    j_hi = min(nj - 1, int(math.floor((pe + radius - e0) / cell)))
    r2 = radius * radius
    h = np.float32(h_low)
    for i in range(i_lo, i_hi + 1):
        dn = n0 + (i + 0.5) * cell - pn
        for j in range(j_lo, j_hi + 1):
            de = e0 + (j + 0.5) * cell - pe
            if dn * dn + de * de <= r2 and h < ceiling[i, j]:
                ceiling[i, j] = h


class InertialDatabase:
    """The scrolling 2.5D database of Sec. III.C (see the module docstring for the format).

    ``prior_height(n, e)`` is the coarse a-priori map (heights up, vectorised; e.g.
    ``World.prior.height``). ``center_ne`` places the first window (its centre subgrid holds
    the point).
    """

    def __init__(
        self,
        prior_height: PriorHeight,
        center_ne,
        params: DatabaseParams,
        prior_posting_m: float | None = None,
    ) -> None:
        self.params = params  # the scenario's [database] table (required: no silent default)
        p = self.params
        self._prior = prior_height
        # The prior's post spacing, for its interpolation error (prior_error); None: exact.
        self._posting = None if prior_posting_m is None else float(prior_posting_m)
        self._sub_cells = int(round(p.subgrid_m / p.cell_m))  # 50 cells per subgrid
        if not math.isclose(self._sub_cells * p.cell_m, p.subgrid_m):
            raise ValueError("subgrid_m must be a whole number of cells")
        if p.subgrids % 2 != 1:
            raise ValueError("subgrids must be odd so that one subgrid is the centre")
        self._half_sub = p.subgrids // 2  # 3: the centre subgrid's index
        self.n_cells = p.subgrids * self._sub_cells  # 350
        self.cell_m = float(p.cell_m)
        self.size_m = p.subgrids * p.subgrid_m
        self._heights = np.empty((self.n_cells, self.n_cells), dtype=np.float32)
        self._seen = np.zeros((self.n_cells, self.n_cells), dtype=np.bool_)
        self._prior_h = np.empty((self.n_cells, self.n_cells), dtype=np.float32)
        self._prior_err = np.zeros((self.n_cells, self.n_cells), dtype=np.float32)
        self._terrain_bar = np.empty((self.n_cells, self.n_cells), dtype=np.float32)
        self._ceiling = np.full((self.n_cells, self.n_cells), np.inf, dtype=np.float32)
        self._stamp = np.zeros((self.n_cells, self.n_cells), dtype=np.int64)
        self._tag = 0
        self._sub_ne = (0, 0)  # lattice index of the south-west subgrid
        # Further per-cell layers kept with the window (add_layer: e.g. the suite's passive
        # confirmation counts, sensing/fusion.py): (array, value of a new cell)
        self._layers: list[tuple[np.ndarray, float]] = []
        self.reset(center_ne)

    # ----------------------------------------------------------------------------- state
    @property
    def heights(self) -> np.ndarray:
        """(350, 350) float32, heights up; [i, j] = (north, east). Read-only by convention."""
        return self._heights

    @property
    def seen(self) -> np.ndarray:
        """(350, 350) bool: a sensor return has landed in the cell."""
        return self._seen

    @property
    def prior(self) -> np.ndarray:
        """(350, 350) float32: the prior at each cell centre (what an unseen cell was filled
        with)."""
        return self._prior_h

    @property
    def prior_error(self) -> np.ndarray:
        """(350, 350) float32: how far the true bare terrain may stand above or below the
        prior in each cell, estimated from the prior itself: a bilinear interpolation between
        posts P apart errs by about |f''| P^2 / 8 = |second difference over P| / 8 per axis;
        twice that, summed over the axes (the 99th percentile of the measured error on the
        steepest hills families, see docs/sensing.md). Zero for an exact prior."""
        return self._prior_err

    @property
    def terrain_bar(self) -> np.ndarray:
        """(350, 350) float32: ``prior + prior_error``, what a cell must rise above (by the
        guidance's ``obstacle_rise_m``) to be more than terrain; kept with the window."""
        return self._terrain_bar

    @property
    def ceiling(self) -> np.ndarray:
        """(350, 350) float32: for unseen cells, the lowest height a ray (or the body) has
        passed over them at; ``inf`` where nothing has (module docstring)."""
        return self._ceiling

    def known(self) -> np.ndarray:
        """(350, 350) bool: the cell has a return or has been looked over (a new array)."""
        return self._seen | np.isfinite(self._ceiling)

    @property
    def origin_ne(self) -> tuple[float, float]:
        """(north, east) of the south-west corner of cell (0, 0), metres."""
        s = self.params.subgrid_m
        return (self._sub_ne[0] * s, self._sub_ne[1] * s)

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """(north centres of rows i, east centres of columns j), each (350,) float64."""
        n0, e0 = self.origin_ne
        k = (np.arange(self.n_cells) + 0.5) * self.cell_m
        return n0 + k, e0 + k

    def cell_index(self, n, e) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(i, j, inside) of the cells containing the points (vectorised)."""
        n0, e0 = self.origin_ne
        i = np.floor((np.asarray(n, dtype=float) - n0) / self.cell_m).astype(np.int64)
        j = np.floor((np.asarray(e, dtype=float) - e0) / self.cell_m).astype(np.int64)
        inside = (i >= 0) & (i < self.n_cells) & (j >= 0) & (j < self.n_cells)
        return i, j, inside

    def height_at(self, n, e) -> np.ndarray:
        """Stored height of the cell containing each point; the prior outside the grid."""
        n_a, e_a = np.broadcast_arrays(np.asarray(n, dtype=float), np.asarray(e, dtype=float))
        i, j, inside = self.cell_index(n_a, e_a)
        out = np.empty(n_a.shape, dtype=float)
        out[inside] = self._heights[i[inside], j[inside]]
        if not inside.all():
            out_side = ~inside
            out[out_side] = self._prior(n_a[out_side], e_a[out_side])
        return out

    def height_at_point(self, n: float, e: float) -> float:
        """``height_at`` for one point, without the arrays (the closed loop's log, per row):
        the same arithmetic, so the same value."""
        n0, e0 = self.origin_ne
        fi = (float(n) - n0) / self.cell_m
        fj = (float(e) - e0) / self.cell_m
        if math.isfinite(fi) and math.isfinite(fj):
            i, j = math.floor(fi), math.floor(fj)
            if 0 <= i < self.n_cells and 0 <= j < self.n_cells:
                return float(self._heights[i, j])
        return float(np.asarray(self._prior(np.array([float(n)]), np.array([float(e)])))[0])

    # ---------------------------------------------------------------------------- update
    def reset(self, center_ne) -> None:
        """Place the window with ``center_ne`` in its centre subgrid; all cells from the prior."""
        self._sub_ne = self._window_for(center_ne)
        self._fill_prior(0, self.n_cells, 0, self.n_cells)
        self._seen[:] = False

    def recenter(self, p_ne) -> list[DatabaseShift]:
        """Scroll so that ``p_ne`` is in the centre subgrid. Returns the shift made, if any.

        At most one shift per call (a jump of several subgrids, or a diagonal, is one shift
        with those components); the list is empty when the point is already in the centre.
        """
        if not (math.isfinite(float(p_ne[0])) and math.isfinite(float(p_ne[1]))):
            return []  # a diverged state: the closed loop judges it; the window stays
        new_sub = self._window_for(p_ne)
        dn = new_sub[0] - self._sub_ne[0]
        de = new_sub[1] - self._sub_ne[1]
        if dn == 0 and de == 0:
            return []
        old_origin = self.origin_ne
        self._shift(dn, de)
        return [DatabaseShift(dn, de, self.origin_ne, old_origin)]

    def fuse(self, points_W: np.ndarray) -> int:
        """Bin W points (M, 3) into cells, keep the per-cell max height. Returns cells changed.

        Points outside the grid are ignored. Heights are up: ``h = -points_W[:, 2]``.
        """
        pts = np.ascontiguousarray(points_W)
        if pts.shape[0] == 0:
            return 0
        self._tag += 1
        n0, e0 = self.origin_ne
        return int(
            _fuse_points(
                pts,
                float(n0),
                float(e0),
                1.0 / self.cell_m,
                self._heights,
                self._seen,
                self._stamp,
                self._tag,
                self.params.sensor_replaces_prior,
            )
        )

    def carve(self, origin_W, points_W: np.ndarray) -> int:
        """Free-space carving of one frame (module docstring, "Carving"): ``origin_W`` the
        sensor origin (W), ``points_W`` its returns (call after ``fuse`` of the same points).
        Returns the cells newly made known."""
        pts = np.ascontiguousarray(points_W, dtype=np.float64)
        if pts.shape[0] == 0 or self.params.carve_back_m <= 0.0:
            return 0
        n0, e0 = self.origin_ne
        o = np.asarray(origin_W, dtype=float)
        return int(
            _carve_rays(
                pts,
                float(o[0]),
                float(o[1]),
                float(o[2]),
                float(n0),
                float(e0),
                self.cell_m,
                float(self.params.carve_back_m),
                int(self.params.carve_stride),
                self._seen,
                self._ceiling,
            )
        )

    def occupy(self, p_ne, radius_m: float, h_low_m: float) -> None:
        """The body has been here: the cells whose centre lies within ``radius_m`` of
        ``p_ne`` hold nothing above ``h_low_m`` (the body's lowest point, up), or the flight
        would have ended in a collision. Lowers their ceiling to it."""
        n0, e0 = self.origin_ne
        _occupy_disc(
            float(n0),
            float(e0),
            self.cell_m,
            float(p_ne[0]),
            float(p_ne[1]),
            float(radius_m),
            float(h_low_m),
            self._ceiling,
        )

    def add_layer(self, fill: float, dtype=np.float32, depth: int | None = None) -> np.ndarray:
        """A further per-cell array, (350, 350) or (350, 350, depth), that scrolls with the
        window: the overlap kept bit-exactly, new cells (and ``reset``) set to ``fill``.
        Returns it (the same object for the database's life)."""
        shape = (self.n_cells, self.n_cells) + (() if depth is None else (int(depth),))
        layer = np.full(shape, fill, dtype=dtype)
        self._layers.append((layer, fill))
        return layer

    # --------------------------------------------------------------------------- helpers
    def _window_for(self, p_ne) -> tuple[int, int]:
        """Lattice index of the south-west subgrid of the window centred on ``p_ne``'s subgrid."""
        s = self.params.subgrid_m
        sn = math.floor(float(p_ne[0]) / s)
        se = math.floor(float(p_ne[1]) / s)
        return (sn - self._half_sub, se - self._half_sub)

    def _fill_prior(self, i0: int, i1: int, j0: int, j1: int) -> None:
        """Cells [i0, i1) x [j0, j1) from the prior at their centres; unseen."""
        if i1 <= i0 or j1 <= j0:
            return
        n_c, e_c = self.cell_centers()
        nn, ee = np.meshgrid(n_c[i0:i1], e_c[j0:j1], indexing="ij")
        h = np.asarray(self._prior(nn, ee), dtype=float).reshape(nn.shape)
        self._heights[i0:i1, j0:j1] = h.astype(np.float32)
        self._prior_h[i0:i1, j0:j1] = self._heights[i0:i1, j0:j1]
        if self._posting is not None:
            P = self._posting
            h0 = np.asarray(h, dtype=float).reshape(nn.shape)
            d2 = np.zeros_like(h0)
            for dn, de in ((P, 0.0), (0.0, P)):
                hp = np.asarray(self._prior(nn + dn, ee + de), dtype=float).reshape(nn.shape)
                hm = np.asarray(self._prior(nn - dn, ee - de), dtype=float).reshape(nn.shape)
                d2 += np.abs(hp + hm - 2.0 * h0)
            self._prior_err[i0:i1, j0:j1] = (0.25 * d2).astype(np.float32)
        self._terrain_bar[i0:i1, j0:j1] = (
            self._prior_h[i0:i1, j0:j1] + self._prior_err[i0:i1, j0:j1]
        )
        self._seen[i0:i1, j0:j1] = False
        self._ceiling[i0:i1, j0:j1] = np.inf
        for layer, fill in getattr(self, "_layers", ()):
            layer[i0:i1, j0:j1] = fill

    def _shift(self, dn: int, de: int) -> None:
        """Move the window by (dn, de) subgrids: keep the overlap bit-exactly, fill the rest."""
        N = self.n_cells
        ci = dn * self._sub_cells  # rows the window moves north
        cj = de * self._sub_cells
        self._sub_ne = (self._sub_ne[0] + dn, self._sub_ne[1] + de)
        if abs(ci) >= N or abs(cj) >= N:  # no overlap left
            self._fill_prior(0, N, 0, N)
            return
        # Old cell (i, j) becomes new cell (i - ci, j - cj).
        src_i = slice(max(ci, 0), N + min(ci, 0))
        dst_i = slice(max(-ci, 0), N + min(-ci, 0))
        src_j = slice(max(cj, 0), N + min(cj, 0))
        dst_j = slice(max(-cj, 0), N + min(-cj, 0))
        # Copy the overlap first (overlapping source and destination in the same array).
        keep_h = self._heights[src_i, src_j].copy()
        keep_s = self._seen[src_i, src_j].copy()
        keep_p = self._prior_h[src_i, src_j].copy()
        keep_pe = self._prior_err[src_i, src_j].copy()
        keep_tb = self._terrain_bar[src_i, src_j].copy()
        keep_c = self._ceiling[src_i, src_j].copy()
        self._heights[dst_i, dst_j] = keep_h
        self._seen[dst_i, dst_j] = keep_s
        self._prior_h[dst_i, dst_j] = keep_p
        self._prior_err[dst_i, dst_j] = keep_pe
        self._terrain_bar[dst_i, dst_j] = keep_tb
        self._ceiling[dst_i, dst_j] = keep_c
        for layer, _ in self._layers:
            layer[dst_i, dst_j] = layer[src_i, src_j].copy()
        # New strips: full-width rows, then the remaining columns of the kept rows.
        if ci > 0:
            self._fill_prior(N - ci, N, 0, N)
        elif ci < 0:
            self._fill_prior(0, -ci, 0, N)
        if cj > 0:
            self._fill_prior(dst_i.start, dst_i.stop, N - cj, N)
        elif cj < 0:
            self._fill_prior(dst_i.start, dst_i.stop, 0, -cj)
