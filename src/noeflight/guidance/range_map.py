"""Two-dimensional range map generation (Sec. II.A, second block of Fig. 2).

"To extract the 2D range map, the minimum range to obstacles is determined for each azimuth
angle in a discretized set defined over a sector about the heading of the vehicle. ... In the
current approach where the inertial database stores altitude as a function of (x, y)
location, however, the local-slope criterion reduces to one that detects a sufficiently large
increase in altitude along the given azimuth bearing."

What "sufficiently large" means here (docs/guidance.md gives the argument at length):

    cell c at range r on bearing b is an obstacle when
        h(c) - min{ h(p + (r - k d) u_b) : k = 1..K, clamped at the helicopter } > obstacle_rise_m
    with d = the cell size, K = ceil(obstacle_rise_window_m / d), u_b the unit vector of b.

- Relative to the terrain being followed: the baseline is the lowest ground on the last
  ``obstacle_rise_window_m`` of the bearing before the cell, i.e. the ground the terrain
  follower would be flying over just before reaching it. It is a local-slope test (rise over a
  fixed run), as the paper's Ref. 3 criterion, so a hill is not an obstacle however high it
  gets, while a tree, a house or a cliff is.
- Relative to the flight altitude: not used. An obstacle is something to go *around* in NOE
  flight; whether the helicopter is momentarily higher (on a crest, or climbing over
  something) does not change that a tree in the next valley would have to be climbed.
- Relative to the prior terrain ("terrain is not an obstacle"): the cell must also
  stand more than ``obstacle_rise_m`` above the prior (the coarse bare-terrain map the cell was
  filled with, ``database.prior``). A steep hillside rises fast over the window but lies on the
  prior (within its interpolation error); a tree, a house or a wall stands above both. On
  steep wooded hills (slopes to 0.66) the window test alone called every bearing blocked.
- Unknown is not free: a cell that has never been looked at (no return, and no
  ray or the body has passed over it: ``database.seen`` and ``database.ceiling``) is blocked
  at its range, ``unknown_m[k]``, from ``unknown_blind_m`` on. Nearer than that the sensor
  cannot have seen the sides of a corridor yet (the nose-mounted 60 deg field of view spans
  a corridor's 9.7 m half-width only from ~22 m ahead of the centre of gravity), so there the
  safety layer (``guidance.safety``) keeps the body inside what has been seen instead.
  ``range_m`` is the nearer of the two, so Fig. 3 treats an unknown cell as an obstacle.
- Relative to the helicopter's size: the rise threshold is the clearance (10 ft): a smaller
  rise passes below the skids while the altitude profile follows the lower ground. The
  helicopter's width enters the path selection (corridor of half-width + margin), not this test.

Geometry, conservative by construction: every database cell within ``range_map_max_m`` is
visited (a thin pole in one cell cannot fall between two rays); an obstacle cell counts in
every azimuth bin its angular extent overlaps (its half-extent is asin(half-diagonal / r)
plus half a bin), at the range of its nearest possible point, r - half-diagonal. The map is
therefore never farther than the true range, and at most a half-diagonal (1.41 m) nearer.

Cost: one numba loop over the ~150 x 150 cells around the helicopter, most rejected by a
block lower bound before their baseline is sampled (measured in
``benchmarks/bench_guidance.py`` and ``benchmarks/bench_loop.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight._jit import njit
from noeflight.guidance.params import GuidanceParams

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class RangeMap:
    """Minimum range to an obstacle per azimuth bin.

    ``bearing_rad[k]``: bin centre, absolute (from north, clockwise: the W frame's heading
    convention), wrapped to [-pi, pi); bins are ordered left to right (increasing bearing).
    ``range_m[k]``: minimum range (m) to an obstacle or an unknown cell, ``max_range_m`` when
    none is within it: what Fig. 3 plans on.
    ``full_circle``: the bins close on themselves (the last is adjacent to the first).
    ``obstacle_m`` / ``unknown_m``: the two parts of ``range_m`` (None: no unknown part).
    """

    bearing_rad: np.ndarray
    range_m: np.ndarray
    max_range_m: float
    step_rad: float
    full_circle: bool
    obstacle_m: np.ndarray | None = None
    unknown_m: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.range_m)

    @property
    def first_bearing_rad(self) -> float:
        return float(self.bearing_rad[0])

    def bin_of(self, bearing_rad: float) -> int | None:
        """Index of the bin nearest to a bearing, or None outside a partial sector."""
        d = (bearing_rad - self.first_bearing_rad) % _TWO_PI
        k = int(round(d / self.step_rad))
        if self.full_circle:
            return k % self.n
        if k < self.n:
            return k
        # Just left of the first bin (d wrapped close to 2 pi)?
        if _TWO_PI - d <= 0.5 * self.step_rad:
            return 0
        return None

    @staticmethod
    def clear(psi_rad: float, params: GuidanceParams) -> RangeMap:
        """A map with no obstacle (every bin at max range): the layout of compute_range_map."""
        az0, step, n, full = sector_layout(psi_rad, params)
        bearings = _bin_bearings(az0, step, n)
        m = float(params.range_map_max_m)
        return RangeMap(bearings, np.full(n, m), m, step, full)


def _bin_bearings(az0: float, step: float, n: int) -> np.ndarray:
    return (az0 + step * np.arange(n) + math.pi) % _TWO_PI - math.pi


def sector_layout(psi_rad: float, params: GuidanceParams) -> tuple[float, float, int, bool]:
    """(first bin bearing, step, number of bins, full circle) of the sector about the heading."""
    step = math.radians(params.range_map_step_deg)
    sector = math.radians(params.range_map_sector_deg)
    if sector >= _TWO_PI - 1e-9:
        n = int(round(_TWO_PI / step))
        return psi_rad - math.pi, _TWO_PI / n, n, True
    n = int(round(sector / step)) + 1
    return psi_rad - 0.5 * (n - 1) * step, step, n, False


@njit(cache=True, nogil=True)
def _block_floor(heights, i_lo, i_hi, j_lo, j_hi, nb, bmax, bfloor):
    """Per block of ``nb`` x ``nb`` cells: the highest cell and a lower bound of every
    cell's baseline.

    Blocks tile the cells [i_lo, i_hi) x [j_lo, j_hi), counted from (i_lo, j_lo).
    ``bmax[a, b]``: the highest cell of block (a, b) (NaN when it holds a NaN: such a block
    is never skipped, as a NaN cell is never rejected by the baseline test).
    ``bfloor[a, b]``: the lowest cell of the 3 x 3 blocks around (a, b). The baseline samples
    of a cell lie within ``n_back`` cells of it on each axis (sample m is m cells from the
    cell along the bearing, or the helicopter's own cell when nearer: both within
    ``n_back``), so with ``nb >= n_back`` they lie in those 3 x 3 blocks and ``bfloor`` is
    <= the cell's baseline.
    """
    na, nbb = bmax.shape
    bmin = np.empty((na, nbb), dtype=heights.dtype)
    for a in range(na):
        i0 = i_lo + a * nb
        i1 = min(i_hi, i0 + nb)
        for b in range(nbb):
            j0 = j_lo + b * nb
            j1 = min(j_hi, j0 + nb)
            lo = np.inf
            hi = -np.inf
            for i in range(i0, i1):
                for j in range(j0, j1):
                    h = heights[i, j]
                    if h < lo:
                        lo = h
                    if h > hi or h != h:
                        hi = h
            bmin[a, b] = lo
            bmax[a, b] = hi
    for a in range(na):
        for b in range(nbb):
            m = bmin[a, b]
            for da in range(max(0, a - 1), min(na, a + 2)):
                for db in range(max(0, b - 1), min(nbb, b + 2)):
                    if bmin[da, db] < m:
                        m = bmin[da, db]
            bfloor[a, b] = m


@njit(cache=True, nogil=True)
def _range_map_kernel(
    heights, prior, n0, e0, cell, pn, pe, az0, step, nbins, full, max_range, rise, n_back, out
):
    """Fill ``out`` (nbins,) with the minimum obstacle range per bin (see module docstring).

    Speed (same result bit for bit): the cells are visited block by block
    (``_block_floor``); a block whose highest cell is within ``rise`` of the lowest ground
    around it holds no obstacle and is skipped whole, and in the other blocks a cell within
    ``rise`` of that floor is skipped before its baseline is sampled (its baseline is no
    lower). The minimum per bin does not depend on the order of the cells. On fig6's
    databases: 0.58 ms -> 0.14 ms per 360-bin map (best of 300, one core); maps identical
    bit for bit to the cell-by-cell kernel (NaN cells, partial sectors, grid edges too).
    """
    ni, nj = heights.shape
    half_diag = cell * math.sqrt(0.5)
    ic = int(math.floor((pn - n0) / cell))
    jc = int(math.floor((pe - e0) / cell))
    reach = int(math.ceil((max_range + half_diag) / cell)) + 1
    for k in range(nbins):
        out[k] = max_range
    i_lo = max(0, ic - reach)
    i_hi = min(ni, ic + reach + 1)
    j_lo = max(0, jc - reach)
    j_hi = min(nj, jc + reach + 1)
    if i_hi <= i_lo or j_hi <= j_lo:
        return
    # Baseline samples reach n_back cells beyond the scanned cells: blocks cover them too.
    nb = max(n_back, 1)
    bi_lo = max(0, i_lo - n_back)
    bj_lo = max(0, j_lo - n_back)
    bi_hi = min(ni, i_hi + n_back)
    bj_hi = min(nj, j_hi + n_back)
    na = (bi_hi - bi_lo + nb - 1) // nb
    nbb = (bj_hi - bj_lo + nb - 1) // nb
    bmax = np.empty((na, nbb), dtype=heights.dtype)
    bfloor = np.empty((na, nbb), dtype=heights.dtype)
    _block_floor(heights, bi_lo, bi_hi, bj_lo, bj_hi, nb, bmax, bfloor)
    icf = (pn - n0) / cell  # the helicopter's position in (fractional) cell units
    jcf = (pe - e0) / cell
    # Block by block (the minimum per bin does not depend on the order of the cells);
    # a block whose highest cell is within rise of its floor holds no obstacle.
    for a in range(na):
        for bb in range(nbb):
            floor = bfloor[a, bb]
            if bmax[a, bb] - floor <= rise:
                continue
            for i in range(max(i_lo, bi_lo + a * nb), min(i_hi, bi_lo + (a + 1) * nb)):
                dn = n0 + (i + 0.5) * cell - pn
                di = i + 0.5 - icf
                for j in range(max(j_lo, bj_lo + bb * nb), min(j_hi, bj_lo + (bb + 1) * nb)):
                    h = heights[i, j]
                    if h - floor <= rise:
                        continue  # no baseline can be low enough (see _block_floor)
                    if not h - prior[i, j] > rise:
                        continue  # on the prior terrain: a hillside, not an obstacle
                    _cell_into_bins(
                        heights, i, j, h, dn, di, n0, e0, cell, pe, icf, jcf, half_diag, az0,
                        step, nbins, full, max_range, rise, n_back, out,
                    )  # fmt: skip


@njit(cache=True, nogil=True)
def _cell_into_bins(
    heights, i, j, h, dn, di, n0, e0, cell, pe, icf, jcf, half_diag, az0, step, nbins, full,
    max_range, rise, n_back, out,
):  # fmt: skip
    """One candidate cell (i, j) of height h: the baseline test and, for an obstacle within
    range, the minimum into every bin its angular extent overlaps."""
    ni, nj = heights.shape
    two_pi = 2.0 * math.pi
    de = e0 + (j + 0.5) * cell - pe
    r = math.sqrt(dn * dn + de * de)
    r_near = r - half_diag
    if r_near >= max_range:
        return
    # Baseline: the lowest ground on the window of the bearing before the cell,
    # sampled every cell towards the helicopter (its own cell included when reached).
    dj = j + 0.5 - jcf
    base = h
    inv_r = cell / r if r > 0.0 else 0.0
    for m in range(1, n_back + 1):
        f = 1.0 - m * inv_r
        if f < 0.0:
            f = 0.0
        bi = int(math.floor(icf + f * di))
        bj = int(math.floor(jcf + f * dj))
        if 0 <= bi < ni and 0 <= bj < nj:
            hb = heights[bi, bj]
            if hb < base:
                base = hb
        if f == 0.0:
            break
    if h - base <= rise:
        return
    if r_near < 0.0:
        r_near = 0.0
    if r <= half_diag:  # the cell holds the helicopter's position: every bin
        for k in range(nbins):
            if r_near < out[k]:
                out[k] = r_near
        return
    spread = math.asin(half_diag / r)
    b = math.atan2(de, dn)
    d = (b - az0) % two_pi
    if not full and d > two_pi - 0.5 * step - spread:
        d -= two_pi  # just left of the first bin
    k_lo = int(math.ceil((d - spread) / step - 0.5))
    k_hi = int(math.floor((d + spread) / step + 0.5))
    for kk in range(k_lo, k_hi + 1):
        if full:
            k = kk % nbins
        elif kk < 0 or kk >= nbins:
            continue
        else:
            k = kk
        if r_near < out[k]:
            out[k] = r_near


@njit(cache=True, nogil=True)
def _unknown_kernel(seen, ceiling, n0, e0, cell, pn, pe, bearings, blind, max_range, out):
    """Per bin: the range at which its centre ray first meets a cell never looked at
    (``not seen and ceiling == inf``), sampled every half cell from ``blind`` on, less the
    cell's half-diagonal (its nearest possible point); ``max_range`` when none."""
    ni, nj = seen.shape
    half_diag = cell * math.sqrt(0.5)
    ds = 0.5 * cell
    # Dividing by a power of two and multiplying by its reciprocal round the same (both
    # exact scalings): the 2 m cell takes the multiplication, 12-14 % off this kernel's time
    # (fig6's databases, one core).
    pow2 = math.frexp(cell)[0] == 0.5
    inv = 1.0 / cell
    for k in range(bearings.shape[0]):
        out[k] = max_range
        cb = math.cos(bearings[k])
        sb = math.sin(bearings[k])
        s = blind
        while s < max_range + half_diag:
            if pow2:
                fi = (pn + s * cb - n0) * inv
                fj = (pe + s * sb - e0) * inv
            else:
                fi = (pn + s * cb - n0) / cell
                fj = (pe + s * sb - e0) / cell
            if not (fi >= 0.0 and fj >= 0.0 and fi < ni and fj < nj):
                out[k] = max(0.0, min(max_range, s - half_diag))  # off the grid: unknown
                break
            i = int(fi)
            j = int(fj)
            if not seen[i, j] and ceiling[i, j] == np.inf:
                out[k] = max(0.0, min(max_range, s - half_diag))
                break
            s += ds


def compute_range_map(database, p_ne, psi_rad: float, params: GuidanceParams) -> RangeMap:
    """The 2D range map about heading ``psi_rad`` from the helicopter at ``p_ne``.

    ``database`` follows ``noeflight.sensing.database.InertialDatabase``: ``heights`` (i north,
    j east, heights up), ``origin_ne`` (south-west corner), ``cell_m``, and for the prior test
    and the unknown cells ``prior``, ``seen`` and ``ceiling`` (a database without them, such as
    a synthetic one in a test, is all known and has no prior test).
    """
    az0, step, n, full = sector_layout(psi_rad, params)
    out = np.empty(n)
    cell = float(database.cell_m)
    n_back = int(math.ceil(params.obstacle_rise_window_m / cell))
    n0, e0 = database.origin_ne
    heights = database.heights
    # prior + its interpolation error (InertialDatabase.terrain_bar), or the bare prior
    prior = getattr(database, "terrain_bar", getattr(database, "prior", None))
    if prior is None or not params.obstacle_above_prior:
        prior = np.full(np.shape(heights), -np.inf, dtype=np.asarray(heights).dtype)
    _range_map_kernel(
        heights,
        prior,
        float(n0),
        float(e0),
        cell,
        float(p_ne[0]),
        float(p_ne[1]),
        az0,
        step,
        n,
        full,
        float(params.range_map_max_m),
        float(params.obstacle_rise_m),
        n_back,
        out,
    )
    bearings = _bin_bearings(az0, step, n)
    max_range = float(params.range_map_max_m)
    seen = getattr(database, "seen", None)
    ceiling = getattr(database, "ceiling", None)
    if seen is None or ceiling is None or not params.unknown_is_blocked:
        return RangeMap(bearings, out, max_range, step, full, out, None)
    unknown = np.empty(n)
    _unknown_kernel(
        seen,
        ceiling,
        float(n0),
        float(e0),
        cell,
        float(p_ne[0]),
        float(p_ne[1]),
        bearings,
        float(params.unknown_blind_m),
        max_range,
        unknown,
    )
    return RangeMap(bearings, np.minimum(out, unknown), max_range, step, full, out, unknown)
