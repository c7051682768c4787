"""DEM round trip: a GeoTIFF (projected CRS) and a DTED file (geographic) written here with
rasterio, read back as terrain, placed by their origin, sampled bilinearly, built into a
World through a scenario, and flown over by rays."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rasterio
import rasterio.shutil
from rasterio.transform import Affine

from noeflight.scenario.errors import ScenarioError
from noeflight.scenario.load import load_scenario
from noeflight.world.build import build_world
from noeflight.world.terrain import load_dem

RES_M = 10.0


def _bilinear_field(n, e):
    """A field that bilinear interpolation reproduces exactly (has a twist term)."""
    return 100.0 + 0.05 * n - 0.02 * e + 1e-4 * n * e


@pytest.fixture
def geotiff(tmp_path):
    rows, cols = 40, 60
    x0, y0 = 500_000.0, 5_000_000.0  # top-left corner, UTM zone 33N
    tr = Affine(RES_M, 0.0, x0, 0.0, -RES_M, y0)
    xc = x0 + (np.arange(cols) + 0.5) * RES_M
    yc = y0 - (np.arange(rows) + 0.5) * RES_M
    # origin of the scenario at pixel centre (row 20, col 30)
    ox, oy = xc[30], yc[20]
    nn = (yc - oy)[:, None] * np.ones(cols)
    ee = np.ones(rows)[:, None] * (xc - ox)
    z = _bilinear_field(nn, ee).astype(np.float32)
    path = tmp_path / "valley.tif"
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        width=cols,
        height=rows,
        count=1,
        dtype="float32",
        crs="EPSG:32633",
        transform=tr,
    ) as ds:
        ds.write(z, 1)
    return path, (ox, oy)


def test_geotiff_posts_and_bilinear(geotiff):
    path, origin = geotiff
    t = load_dem(str(path), origin)
    assert t.dn == pytest.approx(RES_M) and t.de == pytest.approx(RES_M)
    rng = np.random.default_rng(0)
    n = rng.uniform(-180, 180, 300)
    e = rng.uniform(-280, 280, 300)
    assert np.allclose(t.height(n, e), _bilinear_field(n, e), atol=2e-4)  # float32 file
    assert t.height(0.0, 0.0) == pytest.approx(100.0, abs=1e-4)


def _dted(tmp_path):
    res = 1.0 / 120.0  # DTED level 0 at this latitude: 121 x 121 posts per degree
    i = np.arange(121)[:, None]
    j = np.arange(121)[None, :]
    z = (2 * i + j).astype(np.int16)  # row 0 is the north edge
    tr = Affine(res, 0.0, 10.0 - res / 2, 0.0, -res, 46.0 + res / 2)
    mem = tmp_path / "src.tif"
    with rasterio.open(
        mem,
        "w",
        driver="GTiff",
        width=121,
        height=121,
        count=1,
        dtype="int16",
        crs="EPSG:4326",
        transform=tr,
    ) as ds:
        ds.write(z, 1)
    path = tmp_path / "tile.dt0"
    rasterio.shutil.copy(mem, path, driver="DTED")
    with rasterio.open(path) as ds:
        assert ds.driver == "DTED"
    return path, res


def _wgs84_radii(lat_deg):
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    s2 = math.sin(math.radians(lat_deg)) ** 2
    return a * (1 - e2) / (1 - e2 * s2) ** 1.5, a / math.sqrt(1 - e2 * s2)


def test_dted_geographic_local_tangent_plane(tmp_path):
    path, res = _dted(tmp_path)
    lat0, lon0 = 45.5, 10.5  # the post at row 60, column 60
    t = load_dem(str(path), (lat0, lon0))
    M, N = _wgs84_radii(lat0)
    # post (row i, col j) is at lat 46 - i res, lon 10 + j res; its height is 2 i + j
    for i, j in [(60, 60), (10, 100), (75, 3), (119, 118)]:
        n = math.radians(46.0 - i * res - lat0) * M
        e = math.radians(10.0 + j * res - lon0) * N * math.cos(math.radians(lat0))
        assert t.height(n, e) == pytest.approx(2 * i + j, abs=1e-6)
    # half-way between four posts: their mean (bilinear)
    n = math.radians(46.0 - 60.5 * res - lat0) * M
    e = math.radians(10.0 + 60.5 * res - lon0) * N * math.cos(math.radians(lat0))
    assert t.height(n, e) == pytest.approx(2 * 60.5 + 60.5, abs=1e-6)
    assert t.dn == pytest.approx(math.radians(res) * M)


def _scenario(tmp_path, dem_path, origin):
    text = f"""
name = "dem-test"
seed = 1
[route]
waypoints = [[-100, -100], [100, 100]]
[terrain]
kind = "dem"
path = "{dem_path}"
origin = [{float(origin[0])!r}, {float(origin[1])!r}]
prior_posting_m = 30
"""
    p = tmp_path / "dem.toml"
    p.write_text(text)
    return load_scenario(str(p))


def test_dem_world_flown_over(tmp_path, geotiff):
    path, origin = geotiff
    world = build_world(_scenario(tmp_path, path, origin), extent_margin_m=50.0)
    assert world.extent == (-150.0, 150.0, -150.0, 150.0)
    rng = np.random.default_rng(1)
    n, e = rng.uniform(-140, 140, (2, 400))
    o = np.stack([n, e, np.full(400, -300.0)], 1).astype(np.float32)
    d = np.tile(np.array([[0, 0, 1.0]], np.float32), (400, 1))
    h = 300.0 - world.cast_rays(o, d).astype(float)
    # the triangles of a bilinear field with a small twist: within the measured error
    assert np.allclose(h, _bilinear_field(n, e), atol=world.terrain_mesh_error_m + 2e-3)
    assert world.terrain_mesh_error_m < 0.01
    assert world.prior.height(0.0, 0.0) == pytest.approx(100.0, abs=1e-4)


def test_unreadable_dem_is_a_scenario_error(tmp_path):
    bad = tmp_path / "not-a-dem.tif"
    bad.write_text("this is not a raster")
    sc = _scenario(tmp_path, bad, (0.0, 0.0))
    with pytest.raises(ScenarioError) as err:
        build_world(sc)
    assert "terrain.path" in str(err.value) and "dem.toml" in str(err.value)


def test_a_route_beyond_the_dem_data_is_refused(tmp_path, geotiff):
    """40 x 60 posts at 10 m, the origin on the post of row 20, column 30 (rows run south):
    north -190 .. 200 m, east -300 .. 290 m. A waypoint 1 km north lies beyond them, over
    ground the file does not have."""
    path, origin = geotiff
    _scenario(tmp_path, path, origin)
    sc = load_scenario(str(tmp_path / "dem.toml"), ["route.waypoints=[[-100, -100], [1000, 0]]"])
    with pytest.raises(ScenarioError) as err:
        build_world(sc, extent_margin_m=50.0)
    (line,) = err.value.problems
    assert "route.waypoints[1]: [1000, 0] is outside the DEM's data" in line
    assert "north -190 .. 200 m, east -300 .. 290 m" in line


def test_a_picture_is_not_a_dem(tmp_path):
    """A PNG opens in GDAL, but it has no georeferencing: refused, not flown as terrain."""
    pic = tmp_path / "photo.png"
    with rasterio.open(pic, "w", driver="PNG", width=8, height=8, count=1, dtype="uint8") as ds:
        ds.write(np.zeros((8, 8), np.uint8), 1)
    sc = _scenario(tmp_path, pic, (0.0, 0.0))
    with pytest.raises(ScenarioError) as err:
        build_world(sc)
    (line,) = err.value.problems
    assert "terrain.path" in line and "a PNG raster without georeferencing" in line
