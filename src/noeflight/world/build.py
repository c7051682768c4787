"""The one translation from the validated scenario (pydantic models of
``noeflight.scenario.schema``) to a :class:`~noeflight.world.world.World`.

Seeds: ``np.random.SeedSequence(scenario.seed).spawn(1 + n_regions)``; child 0 draws the
hills, child 1 + i places region i. A caller that shares the scenario seed among several
components may pass its own ``seed_sequence`` (e.g. a child it spawned for the world).
"""

from __future__ import annotations

import math

import numpy as np

from noeflight.guidance.params import stopping_distance
from noeflight.scenario import schema
from noeflight.scenario.errors import ScenarioError
from noeflight.scenario.schema import MAX_TIME_S, Scenario
from noeflight.world.obstacles import House, Pole, Spec, Tree, Wire
from noeflight.world.placement import PlacementError, count_from_density, place_region
from noeflight.world.terrain import FlatTerrain, HillsTerrain, Terrain, load_dem
from noeflight.world.world import CULL_CELL_M, World, terrain_spacing

# What a world may cost: its arrays are estimated before they are made, and a
# scenario whose world would need more is refused with the estimate. 2 GiB: several flights
# (a campaign's workers) fit on a small machine.
WORLD_MEMORY_BUDGET_BYTES = 2 * 2**30
# Peak bytes per terrain mesh vertex while the scene is built (float64 grids n, e, z and the
# vertex stack, float32 vertices, int64 and int32 triangle indices, two triangles a vertex,
# and Embree's BVH over them): the peak resident size grew by 515 B per vertex building
# fig6's hills over a 3.8 x 3.8 km route (0.9 M vertices); rounded up.
BYTES_PER_MESH_VERTEX = 600
BYTES_PER_PRIOR_POST = 48  # float64 n, e and height grids, and the GridTerrain copy
BYTES_PER_CULL_CELL = 16  # cell start index and the items' share
MAX_OBJECTS = 50_000  # hand-placed and random objects of one world


def build_terrain(scenario: Scenario, ss: np.random.SeedSequence) -> Terrain:
    """The true terrain of a scenario; ``ss`` draws the hills (``build_world`` passes the first
    child of the scenario's seed sequence)."""
    t = scenario.terrain
    if isinstance(t, schema.FlatTerrain):
        return FlatTerrain(t.elevation_m)
    if isinstance(t, schema.HillsTerrain):
        return HillsTerrain(
            t.amplitude_m, t.wavelength_m, np.random.default_rng(ss), elevation_m=t.elevation_m
        )
    try:  # a DEM: the schema resolved its path against the scenario file
        return load_dem(t.path, t.origin)
    except Exception as exc:  # rasterio / value errors: a user error naming the key
        raise ScenarioError(
            [scenario.problem("terrain.path", f"cannot read DEM {t.path!r}: {exc}")]
        ) from exc


def _specs(scenario: Scenario) -> list[Spec]:
    """The hand-placed objects, every size as the validated scenario gives it."""
    specs: list[Spec] = [
        Tree(
            at=t.at,
            height_m=t.height_m,
            crown_radius_m=t.crown_radius_m,
            trunk_radius_m=t.trunk_radius_m,
            crown_shape=t.crown_shape,
            crown_base_m=t.crown_base_m,
        )
        for t in scenario.tree
    ]
    specs += [
        House(
            at=h.at,
            size_m=h.size_m,
            height_m=h.height_m,
            heading_deg=h.heading_deg,
            eave_height_m=h.eave_height_m,
        )
        for h in scenario.house
    ]
    specs += [Pole(at=p.at, height_m=p.height_m, radius_m=p.radius_m) for p in scenario.pole]
    specs += [
        Wire(from_=w.from_, to=w.to, height_m=w.height_m, radius_m=w.radius_m)
        for w in scenario.wire
    ]
    return specs


def _region_sizes(region: schema.Region) -> dict[str, object]:
    """The size ranges of a region's objects, by the keys ``place_region`` draws them from."""
    if isinstance(region, schema.TreeRegion):
        return {
            "height_m": region.height_m,
            "crown_radius_m": region.crown_radius_m,
            "trunk_radius_m": region.trunk_radius_m,
            "crown_shape": region.crown_shape,
        }
    if isinstance(region, schema.HouseRegion):
        return {
            "height_m": region.height_m,
            "length_m": region.length_m,
            "width_m": region.width_m,
            "heading_deg": region.heading_deg,
        }
    return {"height_m": region.height_m, "radius_m": region.radius_m}


def _region_count(region: schema.Region) -> int:
    if region.count is not None:
        return region.count
    return count_from_density(region.density_per_ha, region.polygon)


def route_extent(scenario: Scenario, margin_m: float) -> tuple[float, float, float, float]:
    """Bounding box of the start and the route's waypoints, grown by margin_m."""
    a = np.asarray([scenario.flight.start, *scenario.route.waypoints], dtype=float)
    return (
        float(a[:, 0].min() - margin_m),
        float(a[:, 0].max() + margin_m),
        float(a[:, 1].min() - margin_m),
        float(a[:, 1].max() + margin_m),
    )


def build_world(
    scenario: Scenario,
    extent_margin_m: float = 400.0,
    seed_sequence: np.random.SeedSequence | None = None,
) -> World:
    """The true world of a scenario: terrain, hand-placed and random objects, Embree scene.

    Raises ScenarioError (one line per problem) for a region that cannot hold its objects,
    a DEM that cannot be read, or a flight that cannot start (``start_problems``).
    """
    src = scenario.source
    regions = scenario.region
    ss = seed_sequence if seed_sequence is not None else np.random.SeedSequence(scenario.seed)
    children = ss.spawn(1 + len(regions))
    _check_object_count(scenario)
    terrain = build_terrain(scenario, children[0])
    posting = scenario.terrain.prior_posting_m
    extent = route_extent(scenario, extent_margin_m)
    _check_memory(terrain, extent, posting, src)
    specs = _specs(scenario)
    centres = [s.at for s in specs if not isinstance(s, Wire)]
    problems = []
    for i, reg in enumerate(regions):
        rng = np.random.default_rng(children[1 + i])
        try:
            placed = place_region(
                reg.kind,
                reg.polygon,
                _region_count(reg),
                reg.min_spacing_m,
                _region_sizes(reg),
                rng,
                np.asarray(centres, dtype=float).reshape(-1, 2),
            )
        except PlacementError as exc:
            problems.append(f"{src}: region[{i}].count: {exc}")
            continue
        specs += placed
        centres += [s.at for s in placed]
    if problems:
        raise ScenarioError(problems)
    solids = [s.solid(terrain) for s in specs]
    sensor = scenario.sensor
    if isinstance(sensor, tuple):  # a [[sensor]] suite: one world, the first's caster
        sensor = sensor[0]
    world = World(
        terrain,
        solids,
        extent,
        prior_posting_m=posting,
        ray_caster=sensor.ray_caster,
    )
    problems = start_problems(scenario, world, src)
    if problems:
        world.close()
        raise ScenarioError(problems)
    return world


def _check_object_count(scenario: Scenario) -> None:
    total = len(scenario.tree) + len(scenario.house) + len(scenario.pole) + len(scenario.wire)
    total += sum(_region_count(reg) for reg in scenario.region)
    if total > MAX_OBJECTS:
        raise ScenarioError(
            [
                scenario.problem(
                    "region",
                    f"{total} objects in all, more than the {MAX_OBJECTS} a world may hold",
                )
            ]
        )


def world_memory_bytes(terrain: Terrain, extent, posting_m: float) -> tuple[int, float]:
    """(estimated peak bytes of the world's arrays, the terrain mesh spacing in m)."""
    n_min, n_max, e_min, e_max = extent
    s = terrain_spacing(terrain)
    vertices = (math.ceil((n_max - n_min) / s) + 1) * (math.ceil((e_max - e_min) / s) + 1)
    posts = ((n_max - n_min) / posting_m + 3) * ((e_max - e_min) / posting_m + 3)
    cells = ((n_max - n_min) / CULL_CELL_M + 1) * ((e_max - e_min) / CULL_CELL_M + 1)
    total = (
        vertices * BYTES_PER_MESH_VERTEX
        + posts * BYTES_PER_PRIOR_POST
        + cells * BYTES_PER_CULL_CELL
    )
    return int(total), s


def _check_memory(terrain: Terrain, extent, posting_m: float, src: str) -> None:
    need, spacing = world_memory_bytes(terrain, extent, posting_m)
    if need > WORLD_MEMORY_BUDGET_BYTES:
        n_min, n_max, e_min, e_max = extent
        raise ScenarioError(
            [
                f"{src}: route.waypoints: the world around the route "
                f"({(n_max - n_min) / 1000:.3g} x {(e_max - e_min) / 1000:.3g} km, terrain "
                f"meshed at {spacing:g} m, prior posts at {posting_m:g} m) would need about "
                f"{_gib(need)} of memory, more than the {_gib(WORLD_MEMORY_BUDGET_BYTES)} "
                "allowed: shorten the route"
            ]
        )


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB" if n >= 2**30 else f"{n / 2**20:.3g} MiB"


# A flight's log in memory: ~41 float64 columns and the mode per row (~350 B measured with
# the growth by doubling). A million rows (~350 MB): 14 h at the default 20 Hz.
LOG_ROWS_MAX = 1_000_000


def duration_problems(scenario: Scenario, src: str) -> list[str]:
    """The flight's length and its log, from the scenario alone: without ``flight.max_time_s``
    the runner allows 2.5 x the route at the nominal speed + 60 s, which a slow speed on a
    long route makes days of simulated time (a hang); the log holds one row per log tick."""
    from noeflight.scenario.duration import default_max_time_s

    problems: list[str] = []
    t_max = default_max_time_s(scenario)
    if scenario.flight.max_time_s is None and t_max > MAX_TIME_S:
        problems.append(
            f"{src}: flight.speed_kt: at {scenario.flight.speed_kt:g} kt the route "
            f"({scenario.route.length_m():.0f} m) gives the flight up to {t_max:.0f} s, more "
            f"than the {MAX_TIME_S:g} s of one flight: fly faster, or set flight.max_time_s"
        )
    rows = t_max * scenario.sim.log_rate_hz
    if not problems and rows > LOG_ROWS_MAX:  # (a flight refused as too long: said once)
        problems.append(
            f"{src}: sim.log_rate_hz: {scenario.sim.log_rate_hz:g} Hz over {t_max:.0f} s is "
            f"{rows:.3g} log rows (about {_gib(rows * 350)}), more than {LOG_ROWS_MAX:.0e}"
        )
    return problems


def start_altitude_m(scenario: Scenario, world: World, body) -> float:
    """The centre of gravity's altitude at the start: the skids ``flight.clearance_ft`` above
    the highest true ground within the body's reach of the start point (on a slope the
    clearance is kept under the whole body: the tail rotor is ~9 m from the CG) and, at
    speed, ahead within the stopping distance (below). The one
    start height, for the start check and for the flight (``sim.loop.prepare``)."""
    n0, e0 = (float(v) for v in scenario.flight.start)
    pts, radii = body.sample_points_B()
    reach = float(np.max(np.linalg.norm(pts, axis=1) + radii))
    # a polar sampling, every 22.5 deg on rings at 1/4 .. all of the reach (3.5 m apart on
    # the outer ring at ~9 m: fine for terrain, whose features are tens of metres)
    az = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    rings = reach * np.array([0.25, 0.5, 0.75, 1.0])
    n = np.concatenate([[n0], (n0 + np.outer(rings, np.cos(az))).ravel()])
    e = np.concatenate([[e0], (e0 + np.outer(rings, np.sin(az))).ravel()])
    # A start at speed: the ground ahead along the initial heading, within the distance the
    # safe speed's stopping model needs to stop from the start speed (Sec. II.B: v t_r +
    # v^2 / (2 a_dec) + margin, guidance.stop_*) and the body's reach either side, is kept
    # under the skids too. The helicopter then starts where it could stop before any rise
    # without climbing, as if it had flown the altitude profile there: the safe start of the
    # safety layer holds from t = 0 on the prior alone. Without it a start at 30 kt facing a
    # hillside (forest hills seeds 104 and 113: 25 m of rise in 55 m) meets the slope in
    # ~1 s, before any guidance could stop or climb. At rest, or over level ground, the
    # start height is unchanged.
    v0 = scenario.flight.start_speed_mps
    if v0 > 0.0:
        gp = scenario.guidance_params()
        ahead = stopping_distance(v0, gp.stop_decel_mps2, gp.stop_reaction_s) + gp.stop_margin_m
        s = np.arange(0.0, ahead + 1.0, 2.0)
        lat = reach * np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
        psi = scenario.initial_heading_rad()
        c, sn = math.cos(psi), math.sin(psi)
        ss, ll = np.meshgrid(s, lat, indexing="ij")
        n = np.concatenate([n, (n0 + ss * c - ll * sn).ravel()])
        e = np.concatenate([e, (e0 + ss * sn + ll * c).ravel()])
    ground = float(np.max(world.ground_height(n, e)))
    return ground + scenario.flight.clearance_m + body.skid_below_cg_m


def start_problems(scenario: Scenario, world: World, src: str) -> list[str]:
    """Why the flight cannot start as the scenario says (empty when it can):

    - a DEM's data does not cover the start or a waypoint (the terrain beyond the file is
      only its edge values continued: a flight there would fly over invented ground);
    - the vehicle does not trim at ``flight.speed_kt``;
    - the helicopter at its start pose (trim attitude, ``flight.clearance_ft`` above the
      highest ground under the body, ``start_altitude_m``) touches an object or the ground."""
    from noeflight.frames import quat_to_dcm
    from noeflight.vehicle.geometry import body_shape
    from noeflight.vehicle.params import VEHICLE_MODELS
    from noeflight.vehicle.state import SL_P, SL_Q
    from noeflight.vehicle.trim import TrimError, trim

    problems = duration_problems(scenario, src)
    start = tuple(float(v) for v in scenario.flight.start)
    terrain = world.terrain
    if isinstance(scenario.terrain, schema.DemTerrain):
        n_lo, n_hi, e_lo, e_hi = terrain.bounds
        points = [("flight.start", start)] + [
            (f"route.waypoints[{i}]", tuple(p)) for i, p in enumerate(scenario.route.waypoints)
        ]
        for where, (n, e) in points:
            if not (n_lo <= n <= n_hi and e_lo <= e <= e_hi):
                problems.append(
                    f"{src}: {where}: [{n:g}, {e:g}] is outside the DEM's data (north "
                    f"{n_lo:.0f} .. {n_hi:.0f} m, east {e_lo:.0f} .. {e_hi:.0f} m)"
                )
    vparams = VEHICLE_MODELS[scenario.vehicle.model]()
    body = body_shape(vparams)
    h0 = start_altitude_m(scenario, world, body)
    heading = scenario.initial_heading_rad()
    p_W = np.array([start[0], start[1], -h0])
    start_speed = scenario.flight.start_speed_mps
    if scenario.vehicle.model == "generic":
        # the generic model's own trim, as the flight starts (the pose: its trim attitude)
        try:
            tr = trim(vparams, start_speed, heading_rad=heading, p_W=tuple(p_W))
        except TrimError as exc:
            key = "flight.start_speed_kt" if start_speed != scenario.flight.speed_mps else None
            problems.append(
                f"{src}: {key or 'flight.speed_kt'}: the helicopter does not trim at it: {exc}"
            )
            return problems
        R_WB = quat_to_dcm(tr.x[SL_Q])
        p_W = tr.x[SL_P]
    else:  # another plant trims itself when it starts: the pose checked is level
        c, s_ = math.cos(heading), math.sin(heading)
        R_WB = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
    clearance = world.clearance(p_W, R_WB, body)
    if clearance <= 0.0:
        problems.append(
            f"{src}: flight.start: the helicopter at the start ({scenario.flight.clearance_ft:g} "
            f"ft above the ground) touches an obstacle (clearance {clearance:.2f} m): move the "
            "start or the objects"
        )
    return problems
