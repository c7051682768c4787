"""Fusion of a sensor suite's frames into the inertial database (Sec. III.C: the inertial
format chosen "to facilitate asynchronous fusion of data from possibly hybrid sensors").
docs/sensing.md, "Fusion", says why.

- **Ideal and laser returns** (accurate: one return is a surface) enter as the single sensor's
  do: ``database.fuse`` (the paper's max rule, "replace only if higher") and
  ``database.carve`` (free space back along each return's ray).
- **Passive returns** (sparse, with a range error ``sigma_r`` each) do not raise a cell on
  their own. Each cell keeps its ``confirm_returns`` highest passive heights (a layer of the
  database, scrolled with it); the cell's passive height is the lowest of them, i.e. the
  highest height that ``confirm_returns`` passive returns reach. Only once that many returns
  have landed in it does the cell take that height (``seen``; the prior replaced as by a first
  return, the max rule against what it holds after). It is the paper's max rule applied to an
  order statistic: a lone outlier cannot raise a cell, ``confirm_returns`` of them must agree.
  With ``confirm_returns = 1`` it is exactly the max rule. Each passive height enters less
  ``height_sigmas`` times its own height uncertainty (``sigma_r |d_z|``, the range error
  along a ray of vertical component d_z): a ray grazing flat ground, whose range error moves
  its point up or down, can raise a cell only where it is confidently above; a ray meeting a
  tree's or a wall's side (d_z ~ 0) keeps its height, its range error moving it along the
  ground instead (the obstacle blurred by sigma_r, never lowered). A passive confirmation
  never puts a cell below the prior less its stated error (``prior - prior_error``): a range
  overestimated along a grazing ray ends below the ground, and a cell confirmed by three such
  returns would be a hole in the terrain the altitude profile follows.
- **Passive carving** stops ``carve_sigmas`` sigma_r short of the measured range: the surface
  may be nearer than measured, and a ray carved past it would declare an obstacle's cell free.
  A cell is made known by a passive ray only along its measured part.

Data of equal quality meet exactly as in the paper: the max rule between confirmed values.
"""

from __future__ import annotations

import numpy as np

from noeflight._jit import njit
from noeflight.sensing.frame import SensorFrame
from noeflight.sensing.params import FusionParams


@njit(cache=True)
def _fuse_passive(points, lower, n0, e0, inv_cell, top, heights, seen, floor, replace_prior):
    """Insert each point's height less ``lower`` (its height uncertainty's margin) into its
    cell's top-K (descending) and, where K returns have landed, apply the K-th highest with the
    max rule. Returns the cells raised or first seen."""
    ni, nj, K = top.shape
    changed = 0
    for k in range(points.shape[0]):
        fi = (points[k, 0] - n0) * inv_cell
        fj = (points[k, 1] - e0) * inv_cell
        if not (fi >= 0.0 and fj >= 0.0):
            continue
        i = int(fi)
        j = int(fj)
        if i >= ni or j >= nj:
            continue
        h = np.float32(-points[k, 2] - lower[k])
        if not h > top[i, j, K - 1]:
            continue
        m = K - 1  # insertion: shift the lower ones down
        while m > 0 and top[i, j, m - 1] < h:
            top[i, j, m] = top[i, j, m - 1]
            m -= 1
        top[i, j, m] = h
        c = top[i, j, K - 1]
        if c == -np.inf:
            continue  # fewer than K returns so far
        if c < floor[i, j]:
            c = floor[i, j]  # not below what the prior's own error allows
        if not seen[i, j]:
            seen[i, j] = True
            if replace_prior or c > heights[i, j]:
                heights[i, j] = c
            changed += 1
        elif c > heights[i, j]:
            heights[i, j] = c
            changed += 1
    return changed


class SuiteFusion:
    """The suite's way into one ``InertialDatabase`` (module docstring). ``fuse(frame)``."""

    def __init__(self, database, params: FusionParams | None = None) -> None:
        self.db = database
        self.params = params if params is not None else FusionParams()
        self.top = database.add_layer(-np.inf, np.float32, depth=self.params.confirm_returns)

    @property
    def floor(self) -> np.ndarray:
        """The lowest height a passive confirmation may give a cell: the prior less its stated
        error (module docstring)."""
        return self.db.prior - self.db.prior_error

    def fuse(self, frame: SensorFrame) -> int:
        """One frame into the database; returns the cells whose value changed or were first
        seen (passive) / changed (the database's count, accurate sensors)."""
        db = self.db
        pts = np.ascontiguousarray(frame.points_W, dtype=np.float64)
        if len(pts) == 0:
            return 0
        if frame.kind != "passive":
            changed = db.fuse(pts)
            db.carve(frame.origin_W, pts)
            return changed
        n0, e0 = db.origin_ne
        changed = int(
            _fuse_passive(
                pts,
                self.params.height_sigmas * frame.sigma_m * np.abs(frame.dirs_W[:, 2]),
                float(n0),
                float(e0),
                1.0 / db.cell_m,
                self.top,
                db.heights,
                db.seen,
                self.floor,
                db.params.sensor_replaces_prior,
            )
        )
        r = frame.ranges_m
        short = r - self.params.carve_sigmas * frame.sigma_m
        ok = short > 0.0
        if ok.any():
            carve_to = frame.origin_W[None, :] + short[ok, None] * frame.dirs_W[ok]
            db.carve(frame.origin_W, np.ascontiguousarray(carve_to))
        return changed
