"""The one translation from the validated scenario (pydantic models of
``noeflight.scenario.schema``) to a :class:`~noeflight.world.world.World`.

Seeds: ``np.random.SeedSequence(scenario.seed).spawn(1 + n_regions)``; child 0 draws the
hills, child 1 + i places region i. A caller that shares the scenario seed among several
components may pass its own ``seed_sequence`` (e.g. a child it spawned for the world).
"""

from __future__ import annotations

import numpy as np

from noeflight.scenario.errors import ScenarioError
from noeflight.world.obstacles import House, Pole, Tree, Wire
from noeflight.world.placement import PlacementError, count_from_density, place_region
from noeflight.world.terrain import FlatTerrain, HillsTerrain, Terrain, load_dem
from noeflight.world.world import DEFAULT_PRIOR_POSTING_M, World

# Region keys that carry sizes, per kind (the agreed scenario additions).
REGION_SIZE_KEYS = {
    "tree": ("height_m", "crown_radius_m", "trunk_radius_m", "crown_shape"),
    "house": ("height_m", "length_m", "width_m", "heading_deg"),
    "pole": ("height_m", "radius_m"),
}


def _get(obj, key, default=None):
    if obj is None:
        return default
    if isinstance(obj, dict):
        return obj.get(key, default)
    return getattr(obj, key, default)


def _source(scenario) -> str:
    for key in ("source", "source_path", "path", "file"):
        v = _get(scenario, key)
        if v:
            return str(v)
    return str(_get(scenario, "name", "scenario"))


def _terrain(scenario, ss: np.random.SeedSequence, src: str) -> tuple[Terrain, float]:
    t = _get(scenario, "terrain")
    kind = _get(t, "kind", "flat")
    elevation = float(_get(t, "elevation_m", 0.0) or 0.0)
    posting = float(_get(t, "prior_posting_m", DEFAULT_PRIOR_POSTING_M) or DEFAULT_PRIOR_POSTING_M)
    if kind == "flat":
        return FlatTerrain(elevation), posting
    if kind == "hills":
        return (
            HillsTerrain(
                float(_get(t, "amplitude_m")),
                float(_get(t, "wavelength_m")),
                np.random.default_rng(ss),
                elevation_m=elevation,
            ),
            posting,
        )
    if kind == "dem":
        path = str(_get(t, "path"))  # the schema resolves it against the scenario file
        origin = _get(t, "origin")
        try:
            return load_dem(path, None if origin is None else tuple(origin)), posting
        except Exception as exc:  # rasterio / value errors: a user error naming the key
            raise ScenarioError([f"{src}: terrain.path: cannot read DEM {path!r}: {exc}"]) from exc
    raise ScenarioError([f"{src}: terrain.kind: unknown kind {kind!r}"])


def _specs(scenario):
    specs = []
    for t in _get(scenario, "tree", None) or []:
        kw = {}
        for k in ("trunk_radius_m", "crown_shape", "crown_base_m"):
            v = _get(t, k)
            if v is not None:
                kw[k] = v
        specs.append(
            Tree(
                at=tuple(_get(t, "at")),
                height_m=float(_get(t, "height_m")),
                crown_radius_m=float(_get(t, "crown_radius_m")),
                **kw,
            )
        )
    for h in _get(scenario, "house", None) or []:
        kw = {}
        for k in ("heading_deg", "eave_height_m"):
            v = _get(h, k)
            if v is not None:
                kw[k] = float(v)
        specs.append(
            House(
                at=tuple(_get(h, "at")),
                size_m=tuple(_get(h, "size_m")),
                height_m=float(_get(h, "height_m")),
                **kw,
            )
        )
    for p in _get(scenario, "pole", None) or []:
        kw = {}
        if _get(p, "radius_m") is not None:
            kw["radius_m"] = float(_get(p, "radius_m"))
        specs.append(Pole(at=tuple(_get(p, "at")), height_m=float(_get(p, "height_m")), **kw))
    for w in _get(scenario, "wire", None) or []:
        kw = {}
        if _get(w, "radius_m") is not None:
            kw["radius_m"] = float(_get(w, "radius_m"))
        frm = _get(w, "from_")
        if frm is None:
            frm = _get(w, "from")
        specs.append(
            Wire(
                from_=tuple(frm), to=tuple(_get(w, "to")), height_m=float(_get(w, "height_m")), **kw
            )
        )
    return specs


def route_extent(scenario, margin_m: float) -> tuple[float, float, float, float]:
    """Bounding box of the start and the route's waypoints, grown by margin_m."""
    pts = [tuple(_get(_get(scenario, "flight"), "start", (0.0, 0.0)) or (0.0, 0.0))]
    pts += [tuple(p) for p in _get(_get(scenario, "route"), "waypoints", []) or []]
    a = np.asarray(pts, dtype=float)
    return (
        float(a[:, 0].min() - margin_m),
        float(a[:, 0].max() + margin_m),
        float(a[:, 1].min() - margin_m),
        float(a[:, 1].max() + margin_m),
    )


def build_world(
    scenario, extent_margin_m: float = 400.0, seed_sequence: np.random.SeedSequence | None = None
) -> World:
    """The true world of a scenario: terrain, hand-placed and random objects, Embree scene.

    Raises ScenarioError (one line per problem) for a region that cannot hold its objects or
    a DEM that cannot be read.
    """
    src = _source(scenario)
    regions = list(_get(scenario, "region", None) or [])
    ss = (
        seed_sequence
        if seed_sequence is not None
        else np.random.SeedSequence(int(_get(scenario, "seed", 0) or 0))
    )
    children = ss.spawn(1 + len(regions))
    terrain, posting = _terrain(scenario, children[0], src)
    specs = _specs(scenario)
    centres = [tuple(s.at) for s in specs if hasattr(s, "at")]
    problems = []
    for i, reg in enumerate(regions):
        kind = _get(reg, "kind")
        polygon = _get(reg, "polygon")
        count = _get(reg, "count")
        if count is None:
            count = count_from_density(float(_get(reg, "density_per_ha")), polygon)
        sizes = {k: _get(reg, k) for k in REGION_SIZE_KEYS.get(kind, ())}
        spacing = float(_get(reg, "min_spacing_m", 0.0) or 0.0)
        rng = np.random.default_rng(children[1 + i])
        try:
            placed = place_region(
                kind,
                polygon,
                int(count),
                spacing,
                sizes,
                rng,
                np.asarray(centres, dtype=float).reshape(-1, 2),
            )
        except PlacementError as exc:
            problems.append(f"{src}: region[{i}].count: {exc}")
            continue
        specs += placed
        centres += [tuple(s.at) for s in placed]
    if problems:
        raise ScenarioError(problems)
    solids = [s.solid(terrain) for s in specs]
    return World(terrain, solids, route_extent(scenario, extent_margin_m), prior_posting_m=posting)
