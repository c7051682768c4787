"""The true terrain (flat, hills, DEM) and the coarse prior map (the paper's "DMA data").

Every terrain answers vectorised ``height(n, e)`` (metres up, arrays in, arrays out) and
``gradient(n, e)``. For compiled code (clearance, surface queries) each terrain also gives a
plain-array representation, :class:`TerrainRepr`, evaluated by :func:`terrain_eval`.

Kinds of terrain:
- ``FlatTerrain``: a constant datum height.
- ``HillsTerrain``: smooth random relief, a sum of ``N_WAVES`` random-phase 2D cosines.
- ``GridTerrain``: heights on a regular north/east grid, sampled bilinearly (a DEM, or the
  coarse prior). Outside its grid the edge values are continued (clamped), a named
  simplification so that a world extent larger than the file still has a ground.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from noeflight._jit import njit

# Numeric kind codes for compiled code
KIND_FLAT = 0
KIND_HILLS = 1
KIND_GRID = 2

# Hills: number of cosine components. A few dozen make the relief look irregular (no visible
# lattice) while a height query stays cheap (32 cosines per point).
N_WAVES = 32
# Hills: component wavelengths are log-uniform in [wavelength / F, wavelength * F], so the
# typical distance between hill tops is `wavelength_m` (the scenario's meaning of the key).
WAVELENGTH_SPREAD = 1.5

# GDAL drivers of pictures: a file they read is refused as a DEM even when it carries a
# geotransform in a side file (a PNG, JPEG, GIF or BMP is not elevation data).
PICTURE_DRIVERS = frozenset({"PNG", "JPEG", "GIF", "BMP", "WEBP"})
# Posts of a DEM read whole (float64 heights, the nodata mask, the fill indices: ~40 B each).
DEM_MAX_POSTS = 50_000_000

# WGS-84 ellipsoid (for the local tangent-plane approximation of geographic DEMs)
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563


@dataclass(frozen=True)
class TerrainRepr:
    """Plain arrays describing a terrain for compiled code (see :func:`terrain_eval`).

    kind: KIND_*; fp: float params (FLAT/HILLS: [datum_m]; GRID: [n0, e0, dn, de]);
    waves: (K, 4) rows [k_n, k_e, amplitude, phase] (HILLS); grid: (I, J) heights (GRID).
    """

    kind: int
    fp: np.ndarray
    waves: np.ndarray
    grid: np.ndarray


class TerrainSample(NamedTuple):
    """The terrain at one point (what ``terrain_eval`` returns)."""

    h: float  # height, up, m
    dh_dn: float  # its gradient
    dh_de: float


@njit(cache=True)
def terrain_eval(kind, fp, waves, grid, n, e):
    """Height (up, m) and its gradient (dh/dn, dh/de) at one point."""
    if kind == KIND_FLAT:
        return TerrainSample(fp[0], 0.0, 0.0)
    if kind == KIND_HILLS:
        h = fp[0]
        hn = 0.0
        he = 0.0
        for k in range(waves.shape[0]):
            kn = waves[k, 0]
            ke = waves[k, 1]
            a = waves[k, 2]
            arg = kn * n + ke * e + waves[k, 3]
            h += a * math.cos(arg)
            s = -a * math.sin(arg)
            hn += s * kn
            he += s * ke
        return TerrainSample(h, hn, he)
    # KIND_GRID: bilinear on cell centres n0 + i*dn, e0 + j*de, clamped outside
    ni = grid.shape[0]
    nj = grid.shape[1]
    u = (n - fp[0]) / fp[2]
    v = (e - fp[1]) / fp[3]
    du = 1.0 / fp[2]
    dv = 1.0 / fp[3]
    if u <= 0.0:
        u = 0.0
        du = 0.0
    elif u >= ni - 1:
        u = ni - 1.0
        du = 0.0
    if v <= 0.0:
        v = 0.0
        dv = 0.0
    elif v >= nj - 1:
        v = nj - 1.0
        dv = 0.0
    i = min(int(u), ni - 2) if ni > 1 else 0
    j = min(int(v), nj - 2) if nj > 1 else 0
    fu = u - i
    fv = v - j
    i1 = min(i + 1, ni - 1)
    j1 = min(j + 1, nj - 1)
    z00 = grid[i, j]
    z10 = grid[i1, j]
    z01 = grid[i, j1]
    z11 = grid[i1, j1]
    h = (z00 * (1 - fu) + z10 * fu) * (1 - fv) + (z01 * (1 - fu) + z11 * fu) * fv
    hu = (z10 - z00) * (1 - fv) + (z11 - z01) * fv
    hv = (z01 - z00) * (1 - fu) + (z11 - z10) * fu
    return TerrainSample(h, hu * du, hv * dv)


@njit(cache=True)
def _eval_many(kind, fp, waves, grid, n, e, out_h, out_hn, out_he):
    for i in range(n.shape[0]):
        s = terrain_eval(kind, fp, waves, grid, n[i], e[i])
        out_h[i] = s.h
        out_hn[i] = s.dh_dn
        out_he[i] = s.dh_de


class Terrain:
    """Base: vectorised height and gradient through the compiled :func:`terrain_eval`."""

    def repr(self) -> TerrainRepr:  # pragma: no cover - abstract
        raise NotImplementedError

    def _eval(self, n, e):
        n_arr, e_arr = np.broadcast_arrays(np.asarray(n, dtype=float), np.asarray(e, dtype=float))
        shape = n_arr.shape
        nf = np.ascontiguousarray(n_arr, dtype=float).ravel()
        ef = np.ascontiguousarray(e_arr, dtype=float).ravel()
        h = np.empty_like(nf)
        hn = np.empty_like(nf)
        he = np.empty_like(nf)
        r = self.repr()
        _eval_many(r.kind, r.fp, r.waves, r.grid, nf, ef, h, hn, he)
        return h.reshape(shape), hn.reshape(shape), he.reshape(shape)

    def height(self, n, e) -> np.ndarray:
        """Terrain height (m, up) at north n, east e (arrays broadcast)."""
        return self._eval(n, e)[0]

    def gradient(self, n, e) -> tuple[np.ndarray, np.ndarray]:
        """(dh/dn, dh/de) at north n, east e."""
        _, hn, he = self._eval(n, e)
        return hn, he

    def curvature_bound(self) -> float:
        """An upper bound on |second directional derivative| of the height (1/m)."""
        raise NotImplementedError  # pragma: no cover


_EMPTY2 = np.zeros((0, 4))
_EMPTY_GRID = np.zeros((1, 1))


class FlatTerrain(Terrain):
    def __init__(self, elevation_m: float = 0.0):
        self.elevation_m = float(elevation_m)
        self._repr = TerrainRepr(KIND_FLAT, np.array([self.elevation_m]), _EMPTY2, _EMPTY_GRID)

    def repr(self) -> TerrainRepr:
        return self._repr

    def curvature_bound(self) -> float:
        return 0.0


class HillsTerrain(Terrain):
    """Smooth random hills: h = datum + sum_k a cos(k_k . [n, e] + phase_k).

    Amplitude convention (stated, and tested): each of the K components has amplitude
    a = amplitude_m / sqrt(K), so the relief's RMS over the plane is exactly
    amplitude_m / sqrt(2), the RMS of a single cosine of amplitude ``amplitude_m``: "hills of
    amplitude A" rise and fall about A around the datum; isolated peaks reach ~2-2.5 A.
    Directions are uniform, phases uniform, wavelengths log-uniform about ``wavelength_m``.
    Deterministic from the generator; C-infinity continuous.
    """

    def __init__(
        self,
        amplitude_m: float,
        wavelength_m: float,
        rng: np.random.Generator,
        elevation_m: float = 0.0,
        n_waves: int = N_WAVES,
    ):
        self.amplitude_m = float(amplitude_m)
        self.wavelength_m = float(wavelength_m)
        self.elevation_m = float(elevation_m)
        log_f = math.log(WAVELENGTH_SPREAD)
        lam = self.wavelength_m * np.exp(rng.uniform(-log_f, log_f, n_waves))
        theta = rng.uniform(0.0, 2.0 * math.pi, n_waves)
        phase = rng.uniform(0.0, 2.0 * math.pi, n_waves)
        k = 2.0 * math.pi / lam
        a = np.full(n_waves, self.amplitude_m / math.sqrt(n_waves))
        waves = np.stack([k * np.cos(theta), k * np.sin(theta), a, phase], axis=1)
        self._repr = TerrainRepr(KIND_HILLS, np.array([self.elevation_m]), waves, _EMPTY_GRID)

    def repr(self) -> TerrainRepr:
        return self._repr

    @property
    def rms_m(self) -> float:
        """The relief's RMS over the whole plane (= amplitude_m / sqrt(2), by construction)."""
        return float(np.sqrt(0.5 * np.sum(self._repr.waves[:, 2] ** 2)))

    def curvature_bound(self) -> float:
        w = self._repr.waves
        return float(np.sum(np.abs(w[:, 2]) * (w[:, 0] ** 2 + w[:, 1] ** 2)))


class GridTerrain(Terrain):
    """Heights z[i, j] at n = n0 + i dn, e = e0 + j de (dn, de > 0), bilinear in between.

    Outside the grid the edge is continued (clamped): named simplification, see module doc.
    """

    def __init__(self, n0: float, e0: float, dn: float, de: float, z: np.ndarray):
        z = np.ascontiguousarray(z, dtype=float)
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 2:
            raise ValueError("a grid terrain needs at least 2 x 2 posts")
        if not (dn > 0 and de > 0):
            raise ValueError("grid spacings must be positive")
        if not np.all(np.isfinite(z)):
            raise ValueError("grid heights must be finite")
        self.n0, self.e0, self.dn, self.de = float(n0), float(e0), float(dn), float(de)
        self.z = z
        self._repr = TerrainRepr(
            KIND_GRID, np.array([self.n0, self.e0, self.dn, self.de]), _EMPTY2, z
        )

    def repr(self) -> TerrainRepr:
        return self._repr

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(n_min, n_max, e_min, e_max) of the posts."""
        return (
            self.n0,
            self.n0 + (self.z.shape[0] - 1) * self.dn,
            self.e0,
            self.e0 + (self.z.shape[1] - 1) * self.de,
        )

    def curvature_bound(self) -> float:
        # bilinear: zero along the axes; the twist term |z_nn| = 0, |z_ne| <= max|twist|/(dn de)
        z = self.z
        tw = np.abs(z[1:, 1:] - z[1:, :-1] - z[:-1, 1:] + z[:-1, :-1])
        return float(tw.max() / (self.dn * self.de)) if tw.size else 0.0


def sample_prior(
    terrain: Terrain, extent: tuple[float, float, float, float], posting_m: float
) -> GridTerrain:
    """The coarse prior (the paper's "DMA data", Sec. III.C): the bare true terrain sampled at
    ``posting_m`` on a grid covering ``extent`` (n_min, n_max, e_min, e_max), posts aligned to
    whole multiples of the posting (so the prior does not depend on the extent's exact edges),
    interpolated bilinearly between posts. It knows no obstacles."""
    n_min, n_max, e_min, e_max = extent
    i0 = math.floor(n_min / posting_m) - 1
    i1 = math.ceil(n_max / posting_m) + 1
    j0 = math.floor(e_min / posting_m) - 1
    j1 = math.ceil(e_max / posting_m) + 1
    n = np.arange(i0, i1 + 1) * posting_m
    e = np.arange(j0, j1 + 1) * posting_m
    nn, ee = np.meshgrid(n, e, indexing="ij")
    z = terrain.height(nn, ee)
    return GridTerrain(n[0], e[0], posting_m, posting_m, z)


def _radii_of_curvature(lat_rad: float) -> tuple[float, float]:
    """WGS-84 meridional (M) and prime-vertical (N) radii of curvature at a latitude."""
    e2 = WGS84_F * (2.0 - WGS84_F)
    s2 = math.sin(lat_rad) ** 2
    w = math.sqrt(1.0 - e2 * s2)
    return WGS84_A_M * (1.0 - e2) / w**3, WGS84_A_M / w


def load_dem(path: str, origin: tuple[float, float] | None = None) -> GridTerrain:
    """A DEM (GeoTIFF, DTED, anything GDAL reads) as a :class:`GridTerrain` in local metres.

    ``origin`` is the file position of the scenario origin (n = e = 0): [lat, lon] in degrees
    for a geographic CRS (DTED is always geographic), else [x, y] in the file's CRS; None
    puts the origin at the centre of the raster.

    Geographic CRS -> local metres by a local tangent-plane (equirectangular) approximation
    about the origin: n = (lat - lat0) M(lat0), e = (lon - lon0) N(lat0) cos(lat0), with the
    WGS-84 radii of curvature M, N at the origin. Named simplification: the error grows as
    (distance / Earth radius)^2, about 1 cm at 10 km, far below DEM accuracy. A projected CRS
    is used as is (x east, y north, converted to metres), neglecting grid convergence.
    Values are at pixel centres (GDAL's convention, also for DTED posts). Nodata posts are
    filled from the nearest valid post (named simplification: voids become flat patches).
    Raises ValueError (or rasterio's errors) when the file cannot be used.
    """
    import rasterio
    import rasterio.errors
    from scipy import ndimage

    with warnings.catch_warnings():
        # a picture has no geotransform: refused below with a message of ours, not GDAL's
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        ds = rasterio.open(path)
    with ds:
        if ds.driver in PICTURE_DRIVERS or (ds.crs is None and ds.transform.is_identity):
            raise ValueError(
                f"a {ds.driver} raster without georeferencing (no CRS, no geotransform) is a "
                "picture, not a DEM: give a GeoTIFF or DTED file"
            )
        if ds.width * ds.height > DEM_MAX_POSTS:
            raise ValueError(
                f"{ds.width} x {ds.height} posts would need about "
                f"{ds.width * ds.height * 40 / 2**30:.3g} GiB; at most {DEM_MAX_POSTS:.3g} posts"
            )
        band = ds.read(1, masked=True)
        tr = ds.transform
        crs = ds.crs
    if abs(tr.b) > 0 or abs(tr.d) > 0:
        raise ValueError("rotated rasters are not supported (transform has rotation terms)")
    z = np.ma.filled(band.astype(float), np.nan)
    bad = ~np.isfinite(z)
    if bad.all():
        raise ValueError("the DEM has no valid heights")
    if bad.any():
        idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
        z = z[tuple(idx)]
    rows, cols = z.shape
    # pixel-centre coordinates in the file's CRS
    x = tr.c + (np.arange(cols) + 0.5) * tr.a
    y = tr.f + (np.arange(rows) + 0.5) * tr.e
    geographic = crs is not None and crs.is_geographic
    if origin is None:
        xc, yc = 0.5 * (x[0] + x[-1]), 0.5 * (y[0] + y[-1])
        origin = (yc, xc) if geographic else (xc, yc)
    ox, oy = float(origin[0]), float(origin[1])
    if geographic:
        lat0, lon0 = ox, oy  # origin = [lat, lon]
        m_r, n_r = _radii_of_curvature(math.radians(lat0))
        north = np.radians(y - lat0) * m_r
        east = np.radians(x - lon0) * n_r * math.cos(math.radians(lat0))
    else:
        factor = 1.0
        if crs is not None:
            try:
                factor = float(crs.linear_units_factor[1])
            except Exception:  # CRS without linear units: take metres
                factor = 1.0
        north = (y - oy) * factor
        east = (x - ox) * factor
    # rows along north, increasing
    if north[-1] < north[0]:
        north = north[::-1]
        z = z[::-1, :]
    if east[-1] < east[0]:
        east = east[::-1]
        z = z[:, ::-1]
    dn = (north[-1] - north[0]) / (rows - 1)
    de = (east[-1] - east[0]) / (cols - 1)
    return GridTerrain(north[0], east[0], dn, de, z)
