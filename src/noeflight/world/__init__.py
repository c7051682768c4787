"""The true world: terrain (flat, hills, DEM), the coarse prior, obstacles, random placement,
and :class:`World` (Embree ray casts for the sensor, exact clearance for collisions)."""

from noeflight.world.build import build_world
from noeflight.world.obstacles import House, Pole, Solid, Tree, Wire
from noeflight.world.terrain import FlatTerrain, GridTerrain, HillsTerrain, load_dem, sample_prior
from noeflight.world.world import World

__all__ = [
    "FlatTerrain",
    "GridTerrain",
    "HillsTerrain",
    "House",
    "Pole",
    "Solid",
    "Tree",
    "Wire",
    "World",
    "build_world",
    "load_dem",
    "sample_prior",
]
