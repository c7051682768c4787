"""Random placement in regions: counts, spacing, inside the polygon, reproducible, density,
the impossible refused (through the scenario, with the agreed error line)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from noeflight.scenario.errors import ScenarioError
from noeflight.scenario.load import loads_scenario
from noeflight.scenario.schema import TRUNK_RADIUS_M
from noeflight.world.build import build_world
from noeflight.world.obstacles import Tree
from noeflight.world.placement import (
    PlacementError,
    count_from_density,
    place_region,
    points_in_polygon,
    polygon_area,
)

L_SHAPE = [[0, 0], [100, 0], [100, 40], [40, 40], [40, 100], [0, 100]]  # area 6400 m^2


def test_area_and_inside():
    assert polygon_area(L_SHAPE) == pytest.approx(100 * 40 + 40 * 60)
    inside = points_in_polygon([[20, 20], [70, 70], [70, 20], [20, 90], [-1, 5]], L_SHAPE)
    assert inside.tolist() == [True, False, True, True, False]
    assert count_from_density(30.0, L_SHAPE) == round(30 * 0.64)


def _place(seed, count=40, spacing=6.0, existing=None):
    return place_region(
        "tree",
        L_SHAPE,
        count,
        spacing,
        {
            "height_m": (8, 15),
            "crown_radius_m": (2, 4),
            "trunk_radius_m": TRUNK_RADIUS_M,
            "crown_shape": ("ellipsoid", "cone"),
        },
        np.random.default_rng(seed),
        existing,
    )


def test_count_spacing_inside_sizes_and_reproducible():
    trees = _place(1)
    assert len(trees) == 40 and all(isinstance(t, Tree) for t in trees)
    at = np.array([t.at for t in trees])
    assert points_in_polygon(at, L_SHAPE).all()
    d = np.linalg.norm(at[:, None] - at[None], axis=2) + np.eye(40) * 1e9
    assert d.min() >= 6.0
    hs = np.array([t.height_m for t in trees])
    assert hs.min() >= 8 and hs.max() <= 15
    assert {t.crown_shape for t in trees} == {"ellipsoid", "cone"}
    assert trees == _place(1)
    assert trees != _place(2)


def test_spacing_kept_from_existing_objects():
    existing = np.array([[20.0, 20.0], [80.0, 20.0], [20.0, 80.0]])
    trees = _place(3, count=30, spacing=10.0, existing=existing)
    at = np.array([t.at for t in trees])
    assert np.linalg.norm(at[:, None] - existing[None], axis=2).min() >= 10.0


def test_impossible_request_is_refused():
    # at 30 m spacing the 100 x 40 + 40 x 60 L holds at most 16 by the packing bound (more
    # is refused at once, see below) and ~12 by hexagonal packing; random addition jams
    # before 15: refused after the whole candidate budget
    with pytest.raises(PlacementError) as err:
        _place(0, count=15, spacing=30.0)
    assert err.value.placed < 15 and err.value.attempts == 15 * 1000


SCEN = """
name = "wood"
seed = {seed}
[route]
waypoints = [[0, 0], [300, 0]]
[[tree]]
at = [150, 0]
height_m = 10
crown_radius_m = 3
[[region]]
kind = "tree"
polygon = [[100, -50], [200, -50], [200, 50], [100, 50]]
density_per_ha = 20
height_m = [8, 15]
crown_radius_m = [2, 4]
min_spacing_m = 8
[[region]]
kind = "pole"
polygon = [[100, -50], [200, -50], [200, 50], [100, 50]]
count = {poles}
height_m = [8, 10]
min_spacing_m = 8
"""


def test_scenario_regions_density_spacing_across_regions_and_seed():
    sc = loads_scenario(SCEN.format(seed=5, poles=10), source="wood.toml")
    w = build_world(sc, extent_margin_m=50.0)
    assert len(w.objects) == 1 + 20 + 10  # density 20/ha x 1 ha
    at = np.array([o.spec.at for o in w.objects])
    d = np.linalg.norm(at[:, None] - at[None], axis=2) + np.eye(len(at)) * 1e9
    assert d.min() >= 8.0  # trees, poles and the hand-placed tree all apart
    w2 = build_world(loads_scenario(SCEN.format(seed=5, poles=10), source="wood.toml"), 50.0)
    assert [o.spec for o in w.objects] == [o.spec for o in w2.objects]
    w3 = build_world(loads_scenario(SCEN.format(seed=6, poles=10), source="wood.toml"), 50.0)
    assert [o.spec for o in w.objects] != [o.spec for o in w3.objects]
    # objects stand on the ground
    for o in w.objects:
        assert o.ground_m == pytest.approx(0.0)


def test_scenario_impossible_region_error_line():
    # 200 poles: below the packing bound (210), beyond what random addition reaches
    sc = loads_scenario(SCEN.format(seed=5, poles=200), source="wood.toml")
    with pytest.raises(ScenarioError) as err:
        build_world(sc)
    (line,) = err.value.problems
    want = "wood.toml: region[1].count: cannot place 200 poles at min_spacing_m = 8 in the polygon"
    assert line.startswith(want)
    assert "after 200000 attempts" in line
    assert math.isfinite(float(line.split("(placed ")[1].split()[0]))


def test_a_count_beyond_the_densest_packing_is_refused_at_once():
    """A 100 x 100 m square at 10 m spacing: the 5 m discs about the centres lie in the square
    grown by 5 m, of area at most 10^4 + 400 x 5 + 25 pi = 12 078.5 m^2 (Steiner); times
    pi / sqrt(12) over 25 pi: floor(139.47) = 139. 140 trees are refused with no draw."""
    import math

    import numpy as np

    from noeflight.world.placement import PlacementError, packing_bound, place_region

    square = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]])
    grown = 1e4 + 400 * 5 + 25 * math.pi
    assert packing_bound(square, 10.0) == math.floor(
        math.pi / math.sqrt(12) * grown / (25 * math.pi)
    )
    assert packing_bound(square, 10.0) == 139
    assert packing_bound(square, 0.0) == math.inf
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    with pytest.raises(PlacementError, match="at most 139 fit"):
        place_region("tree", square, 140, 10.0, {}, rng)
    assert rng.bit_generator.state == state  # refused before any draw
