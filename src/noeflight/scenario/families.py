"""Generated scenario families for the safety battery.

Each generator returns a list of :class:`Scene`: a short unique name that says what the
scene is, its family, the validated :class:`Scenario` (built as a dict and loaded with the
project's own loader, ``scenario_from_dict``, so it is checked like a user's file), the
start speed and the generator's parameters (for tables and for the geometry tests).

Families (every one parameterised and seeded; the defaults make the battery of
``all_families()``):

- ``walls``: start beside a continuous 8 m high wall (one long thin house, 200 m x 0.5 m,
  eaves just under the ridge, so a vertical slab) with its face at a lateral distance from
  rotor radius + 1 m to rotor radius + 10 m; first route leg turning 60-90 deg toward the
  wall (the route crosses it) or away from it; start speeds 0, 3, 15 and 25 kt.
- ``streets``: a straight street between two rows of houses, 18-30 m between faces, the
  route along, diagonal (45 deg) or across it (either side), start in the middle of the
  street heading along it at 3 or 15 kt.
- ``houses``: a house beside the first leg, its nearest corner 5-15 m ahead and 10-14 m to
  the side, either side; the route straight on, or turning 60 deg toward the house's side
  once past it.
- ``ahead``: one obstacle (tree, house, pole) straight ahead on the route, its near surface
  20, 30 or 50 m ahead of the centre of gravity, at 15 kt.
- ``hills``: steep wooded hills (amplitude 18 m, wavelength 180 m; over the routes of
  seeds 1-6 the slope's median is 0.32-0.45, its 90th percentile 0.64-0.77, its max
  0.89-1.23, 12-28 % of the area at 0.6 or more; see :func:`slope_stats`), random trees
  in a corridor along a ~600 m route, 15 kt, 10 ft.

Frame: every scene starts at ``[0, 0]`` (hills: at the level spot nearest the origin, see
:func:`level_start`); ``flight.heading_deg`` is given explicitly.

A 0 kt start is written as ``flight.start_speed_kt = 0`` (a hover start in trim; the nominal
speed stays ``flight.speed_kt``), so every scene is a file that ``noe fly`` flies as it is.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from noeflight.scenario.load import scenario_from_dict
from noeflight.scenario.schema import Scenario
from noeflight.units import kt_to_mps
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import VEHICLE_MODELS

ROTOR_RADIUS_M = body_shape(VEHICLE_MODELS["generic"]()).rotor_radius_m  # 6.71 m

# Target flight length in nominal seconds (routes are scaled to it), and the time limit:
# TIME_FACTOR x nominal + TIME_ALLOWANCE_S, so a stuck flight ends soon as a timeout.
TARGET_FLIGHT_S = 20.0
TIME_FACTOR = 2.0
TIME_ALLOWANCE_S = 30.0
# The schema knows a separate start speed only if it has this key (it does not today).
# A hover start flies on at this nominal speed.
HOVER_START_NOMINAL_KT = 15.0

WALL_HEIGHT_M = 8.0
WALL_THICKNESS_M = 0.5
WALL_LENGTH_M = 200.0
WALL_BEHIND_M = 50.0  # the wall begins this far behind the start


@dataclass(frozen=True)
class Scene:
    name: str
    family: str
    scenario: Scenario
    start_speed_kt: float  # == scenario.flight.speed_kt unless a hover (0 kt) start
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def nominal_speed_kt(self) -> float:
        return float(self.scenario.flight.speed_kt)


# ---------------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------------
def _r(x: float) -> float:
    """Coordinates rounded to the millimetre (readable files, exact enough)."""
    return round(float(x), 3)


def _pt(n: float, e: float) -> list[float]:
    return [_r(n), _r(e)]


def _route_length(waypoints: Sequence[Sequence[float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(waypoints[:-1], waypoints[1:], strict=True))


def _max_time(length_m: float, speed_kt: float) -> float:
    return round(TIME_FACTOR * length_m / kt_to_mps(speed_kt) + TIME_ALLOWANCE_S, 1)


def _speed_tag(kt: float) -> str:
    return f"{kt:g}kt"


def _make(
    name: str,
    family: str,
    raw: dict[str, Any],
    start_speed_kt: float,
    nominal_kt: float,
    params: dict[str, Any],
) -> Scene:
    """Fill the flight table and load ``raw`` through the project's loader."""
    wps = raw["route"]["waypoints"]
    flight = raw.setdefault("flight", {})
    flight.setdefault("start", [0.0, 0.0])
    flight["speed_kt"] = float(nominal_kt)
    flight.setdefault("max_time_s", _max_time(_route_length(wps), nominal_kt))
    if start_speed_kt != nominal_kt:
        flight["start_speed_kt"] = float(start_speed_kt)
    raw["name"] = name
    scenario = scenario_from_dict(raw, source=f"<family {family}: {name}>")
    return Scene(name, family, scenario, float(start_speed_kt), dict(params))


def _house(at, size, height, heading=0.0, eave=None) -> dict[str, Any]:
    h: dict[str, Any] = {
        "at": _pt(*at),
        "size_m": [_r(size[0]), _r(size[1])],
        "height_m": _r(height),
        "heading_deg": _r(heading),
    }
    if eave is not None:
        h["eave_height_m"] = _r(eave)
    return h


def house_footprint(house) -> np.ndarray:
    """The four corners (4, 2) [north, east] of a scenario's ``house`` table."""
    n, e = house.at
    psi = math.radians(house.heading_deg)
    c, s = math.cos(psi), math.sin(psi)
    hl, hw = 0.5 * house.size_m[0], 0.5 * house.size_m[1]
    uv = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    return np.stack([n + uv[:, 0] * c - uv[:, 1] * s, e + uv[:, 0] * s + uv[:, 1] * c], 1)


def point_to_footprint_m(p: Sequence[float], house) -> float:
    """Horizontal distance from point ``p`` [n, e] to a house's footprint (0 inside)."""
    corners = house_footprint(house)
    n, e = house.at
    psi = math.radians(house.heading_deg)
    c, s = math.cos(psi), math.sin(psi)
    dn, de = p[0] - n, p[1] - e
    u, v = dn * c + de * s, -dn * s + de * c  # in the house's frame
    hl, hw = 0.5 * house.size_m[0], 0.5 * house.size_m[1]
    du, dv = max(abs(u) - hl, 0.0), max(abs(v) - hw, 0.0)
    del corners
    return math.hypot(du, dv)


# ---------------------------------------------------------------------------------------------
# walls
# ---------------------------------------------------------------------------------------------
def wall_scene(
    lateral_m: float,
    direction: str,
    start_kt: float,
    side: int = 1,
    turn_deg: float = 75.0,
    seed: int = 0,
) -> Scene:
    """Start at [0, 0] heading north beside a wall on ``side`` (+1 east, -1 west) whose face
    is ``lateral_m`` from the start (the centre of gravity); the first leg turns ``turn_deg``
    toward the wall (``direction = "toward"``: the route crosses it, the goal 35 m beyond)
    or away from it, then the route goes on north. ``start_kt`` 0 is a hover start that
    flies on at HOVER_START_NOMINAL_KT."""
    if direction not in ("toward", "away"):
        raise ValueError(f"direction must be 'toward' or 'away', not {direction!r}")
    nominal = start_kt if start_kt > 0 else HOVER_START_NOMINAL_KT
    a = math.radians(turn_deg)
    sgn = side if direction == "toward" else -side
    # first leg: its lateral reach takes the route 35 m past the wall (or as far away)
    lat1 = lateral_m + WALL_THICKNESS_M + 35.0
    l1 = lat1 / math.sin(a)
    wp1 = (l1 * math.cos(a), sgn * lat1)
    total = max(kt_to_mps(nominal) * TARGET_FLIGHT_S, l1 + 20.0)
    l2 = max(total - l1, 20.0)
    wps = [_pt(0, 0), _pt(*wp1), _pt(wp1[0] + l2, wp1[1])]
    centre_e = side * (lateral_m + 0.5 * WALL_THICKNESS_M)
    centre_n = -WALL_BEHIND_M + 0.5 * WALL_LENGTH_M
    raw = {
        "description": (
            f"wall family: 8 m wall, face {lateral_m:.2f} m to the "
            f"{'east' if side > 0 else 'west'}, first leg {turn_deg:.0f} deg {direction}, "
            f"start {start_kt:g} kt"
        ),
        "seed": int(seed),
        "flight": {"heading_deg": 0.0},
        "route": {"waypoints": wps},
        "house": [
            _house(
                (centre_n, centre_e),
                (WALL_LENGTH_M, WALL_THICKNESS_M),
                WALL_HEIGHT_M,
                eave=WALL_HEIGHT_M - 0.05,
            )
        ],
    }
    name = (
        f"wall-{'E' if side > 0 else 'W'}{lateral_m:.1f}m-{direction}{turn_deg:.0f}-"
        f"{_speed_tag(start_kt)}"
    )
    params = {
        "lateral_m": float(lateral_m),
        "tip_gap_m": float(lateral_m - ROTOR_RADIUS_M),
        "direction": direction,
        "side": int(side),
        "turn_deg": float(turn_deg),
    }
    return _make(name, "walls", raw, start_kt, nominal, params)


def walls(
    tip_gaps_m: Iterable[float] = (1, 2, 3, 4, 6, 8, 10),
    speeds_kt: Iterable[float] = (0, 3, 15, 25),
    directions: Iterable[str] = ("toward", "away"),
    turn_deg_range: tuple[float, float] = (60.0, 90.0),
    seed: int = 0,
) -> list[Scene]:
    """The wall family: face at rotor radius + each gap, each direction, each speed. The
    seed draws each scene's side (east/west) and first-leg turn in ``turn_deg_range``."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
    out = []
    for gap in tip_gaps_m:
        for direction in directions:
            for kt in speeds_kt:
                side = int(rng.choice([-1, 1]))
                turn = round(float(rng.uniform(*turn_deg_range)))
                out.append(wall_scene(ROTOR_RADIUS_M + gap, direction, kt, side, turn, seed=seed))
    return out


# ---------------------------------------------------------------------------------------------
# streets
# ---------------------------------------------------------------------------------------------
STREET_ROUTES = {  # route direction from the street's axis (north), deg clockwise
    "along": 0.0,
    "diagR": 45.0,
    "diagL": -45.0,
    "acrossR": 90.0,
    "acrossL": -90.0,
}
STREET_HOUSE_DEPTH_M = 10.0


def _house_row(rng, e_face: float, side: int, n0: float, n1: float) -> list[dict[str, Any]]:
    """Houses with their street face on the line e = e_face, from n0 to n1, gaps 3-6 m
    (narrower than the rotor disc), lengths 10-16 m, ridge 6-9 m."""
    out = []
    n = n0
    while n < n1:
        length = float(rng.uniform(10.0, 16.0))
        height = float(rng.uniform(6.0, 9.0))
        centre = (n + 0.5 * length, e_face + side * 0.5 * STREET_HOUSE_DEPTH_M)
        out.append(_house(centre, (length, STREET_HOUSE_DEPTH_M), height))
        n += length + float(rng.uniform(3.0, 6.0))
    return out


def street_scene(width_m: float, route: str, speed_kt: float, seed: int = 0) -> Scene:
    """Start in the middle of a north-south street ``width_m`` between the faces of its two
    rows of houses, heading north (along it); the route goes ``route`` (STREET_ROUTES)."""
    v = kt_to_mps(speed_kt)
    length = max(v * TARGET_FLIGHT_S, 60.0)
    a = math.radians(STREET_ROUTES[route])
    end = (length * math.cos(a), length * math.sin(a))
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2, int(width_m * 10))))
    n0, n1 = -60.0, max(end[0], 0.0) + 40.0
    houses = _house_row(rng, 0.5 * width_m, 1, n0, n1) + _house_row(rng, -0.5 * width_m, -1, n0, n1)
    raw = {
        "description": (
            f"street family: street {width_m:g} m between faces, route {route}, {speed_kt:g} kt"
        ),
        "seed": int(seed),
        "flight": {"heading_deg": 0.0},
        "route": {"waypoints": [_pt(0, 0), _pt(*end)]},
        "house": houses,
    }
    name = f"street-{width_m:g}m-{route}-{_speed_tag(speed_kt)}"
    params = {"width_m": float(width_m), "route": route, "route_deg": STREET_ROUTES[route]}
    return _make(name, "streets", raw, speed_kt, speed_kt, params)


def streets(
    widths_m: Iterable[float] = (18, 22, 26, 30),
    routes: Iterable[str] = tuple(STREET_ROUTES),
    speeds_kt: Iterable[float] = (3, 15),
    seed: int = 0,
) -> list[Scene]:
    return [street_scene(w, r, kt, seed=seed) for w in widths_m for r in routes for kt in speeds_kt]


# ---------------------------------------------------------------------------------------------
# houses
# ---------------------------------------------------------------------------------------------
def house_scene(
    ahead_m: float,
    side_m: float,
    side: int,
    route: str = "straight",
    speed_kt: float = 15.0,
    seed: int = 0,
) -> Scene:
    """Start at [0, 0] heading north; a house whose nearest corner is ``ahead_m`` ahead and
    ``side_m`` to the side (``side`` +1 east, -1 west) of the start. ``route`` "straight"
    goes on north; "turn" turns 60 deg toward the house's side 10 m past the house."""
    rng = np.random.default_rng(
        np.random.SeedSequence(seed, spawn_key=(3, int(ahead_m * 10), int(side_m * 10)))
    )
    length = float(rng.uniform(10.0, 16.0))
    width = float(rng.uniform(8.0, 12.0))
    height = float(rng.uniform(6.0, 9.0))
    centre = (ahead_m + 0.5 * length, side * (side_m + 0.5 * width))
    total = max(kt_to_mps(speed_kt) * TARGET_FLIGHT_S, 80.0)
    if route == "straight":
        wps = [_pt(0, 0), _pt(total, 0)]
    elif route == "turn":
        n1 = ahead_m + length + 10.0
        rest = max(total - n1, 60.0)
        a = math.radians(60.0)
        wps = [_pt(0, 0), _pt(n1, 0), _pt(n1 + rest * math.cos(a), side * rest * math.sin(a))]
    else:
        raise ValueError(f"route must be 'straight' or 'turn', not {route!r}")
    raw = {
        "description": (
            f"house family: house corner {ahead_m:g} m ahead, {side_m:g} m to the "
            f"{'east' if side > 0 else 'west'}, route {route}, {speed_kt:g} kt"
        ),
        "seed": int(seed),
        "flight": {"heading_deg": 0.0},
        "route": {"waypoints": wps},
        "house": [_house(centre, (length, width), height)],
    }
    name = f"house-{ahead_m:g}ahead-{'E' if side > 0 else 'W'}{side_m:g}-{route}"
    if speed_kt != 15.0:
        name += f"-{_speed_tag(speed_kt)}"
    params = {"ahead_m": float(ahead_m), "side_m": float(side_m), "side": int(side), "route": route}
    return _make(name, "houses", raw, speed_kt, speed_kt, params)


def houses(
    ahead_m: Iterable[float] = (5, 10, 15),
    side_m: Iterable[float] = (10, 12, 14),
    sides: Iterable[int] = (1, -1),
    routes: Iterable[str] = ("straight", "turn"),
    speed_kt: float = 15.0,
    seed: int = 0,
) -> list[Scene]:
    return [
        house_scene(a, s, sd, r, speed_kt, seed=seed)
        for a in ahead_m
        for s in side_m
        for sd in sides
        for r in routes
    ]


# ---------------------------------------------------------------------------------------------
# ahead
# ---------------------------------------------------------------------------------------------
AHEAD_KINDS = ("tree", "house", "pole")


def ahead_scene(
    kind: str, distance_m: float, speed_kt: float = 15.0, offset_m: float = 0.0, seed: int = 0
) -> Scene:
    """Start at [0, 0] heading north on a straight route north; one obstacle whose near
    surface is ``distance_m`` ahead of the centre of gravity, its centre ``offset_m`` east of
    the route: a tree (12 m, crown radius 3 m), a house (12 m across the route, 8 m deep,
    7 m ridge) or a pole (10 m, radius 0.15 m)."""
    total = max(kt_to_mps(speed_kt) * TARGET_FLIGHT_S, 120.0)
    raw: dict[str, Any] = {
        "seed": int(seed),
        "flight": {"heading_deg": 0.0},
        "route": {"waypoints": [_pt(0, 0), _pt(total, 0)]},
    }
    if kind == "tree":
        raw["tree"] = [
            {"at": _pt(distance_m + 3.0, offset_m), "height_m": 12.0, "crown_radius_m": 3.0}
        ]
    elif kind == "house":
        raw["house"] = [_house((distance_m + 4.0, offset_m), (12.0, 8.0), 7.0, heading=90.0)]
    elif kind == "pole":
        raw["pole"] = [{"at": _pt(distance_m + 0.15, offset_m), "height_m": 10.0, "radius_m": 0.15}]
    else:
        raise ValueError(f"kind must be one of {AHEAD_KINDS}, not {kind!r}")
    raw["description"] = (
        f"ahead family: a {kind} {distance_m:g} m ahead (offset {offset_m:+.2f} m), {speed_kt:g} kt"
    )
    name = f"ahead-{kind}-{distance_m:g}m"
    if offset_m:
        name += f"-off{offset_m:+.1f}"
    if speed_kt != 15.0:
        name += f"-{_speed_tag(speed_kt)}"
    params = {"kind": kind, "distance_m": float(distance_m), "offset_m": float(offset_m)}
    return _make(name, "ahead", raw, speed_kt, speed_kt, params)


def ahead(
    kinds: Iterable[str] = AHEAD_KINDS,
    distances_m: Iterable[float] = (20, 30, 50),
    jitter_m: float = 1.0,
    speed_kt: float = 15.0,
    seed: int = 0,
) -> list[Scene]:
    """Each kind at each distance dead ahead, and once more with its centre moved sideways
    by a seeded offset in [-jitter_m, jitter_m] (no exact left/right tie)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(4,)))
    out = []
    for kind in kinds:
        for d in distances_m:
            out.append(ahead_scene(kind, d, speed_kt, 0.0, seed=seed))
            if jitter_m > 0:
                off = round(float(rng.uniform(-jitter_m, jitter_m)), 1) or 0.1
                out.append(ahead_scene(kind, d, speed_kt, off, seed=seed))
    return out


# ---------------------------------------------------------------------------------------------
# steep wooded hills
# ---------------------------------------------------------------------------------------------
HILLS_AMPLITUDE_M = 18.0
HILLS_WAVELENGTH_M = 180.0
HILLS_ROUTE_M = 600.0


def hills_scene(
    seed: int,
    amplitude_m: float = HILLS_AMPLITUDE_M,
    wavelength_m: float = HILLS_WAVELENGTH_M,
    route_m: float = HILLS_ROUTE_M,
    density_per_ha: float = 8.0,
    speed_kt: float = 15.0,
    clearance_ft: float = 10.0,
) -> Scene:
    """Steep hills (the terrain drawn from ``seed``), a two-leg route of ``route_m`` in a
    seeded direction with a seeded bend at its middle, random trees (``density_per_ha``,
    min spacing 25 m) in a corridor 60 m either side of it from 30 m after the start."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(5,)))
    psi = float(rng.uniform(0.0, 2.0 * math.pi))
    bend = float(rng.uniform(-25.0, 25.0))  # lateral offset of the middle waypoint
    c, s = math.cos(psi), math.sin(psi)

    def rot(u: float, v: float) -> list[float]:  # along u, right v -> [n, e]
        return _pt(u * c - v * s, u * s + v * c)

    # The start: the nearest point to the origin where the ground within START_PAD_M is
    # nearly level (on a 0.6 slope the rotor disc 10 ft up touches the uphill side at t = 0).
    n0, e0 = level_start(hills_terrain(seed, amplitude_m, wavelength_m))

    def at(u: float, v: float) -> list[float]:
        p = rot(u, v)
        return _pt(p[0] + n0, p[1] + e0)

    half = 0.5 * route_m
    wps = [at(0, 0), at(half, bend), at(route_m, 0)]
    lo, hi = -60.0 + min(bend, 0.0), 60.0 + max(bend, 0.0)
    polygon = [at(30, lo), at(route_m - 20, lo), at(route_m - 20, hi), at(30, hi)]
    raw = {
        "description": (
            f"hills family: steep wooded hills, amplitude {amplitude_m:g} m, wavelength "
            f"{wavelength_m:g} m, {density_per_ha:g} trees/ha, {route_m:g} m route"
        ),
        "seed": int(seed),
        "flight": {
            "start": wps[0],
            "heading_deg": _r(math.degrees(psi)),
            "clearance_ft": float(clearance_ft),
        },
        "route": {"waypoints": wps},
        "terrain": {
            "kind": "hills",
            "amplitude_m": float(amplitude_m),
            "wavelength_m": float(wavelength_m),
        },
        "region": [
            {
                "kind": "tree",
                "polygon": polygon,
                "density_per_ha": float(density_per_ha),
                "height_m": [8.0, 15.0],
                "crown_radius_m": [2.0, 4.0],
                "crown_shape": ["ellipsoid", "cone"],
                "min_spacing_m": 25.0,
            }
        ],
    }
    name = f"hills-a{amplitude_m:g}-w{wavelength_m:g}-s{seed}"
    params = {
        "amplitude_m": float(amplitude_m),
        "wavelength_m": float(wavelength_m),
        "heading_deg": math.degrees(psi),
    }
    return _make(name, "hills", raw, speed_kt, speed_kt, params)


START_PAD_M = 10.0  # the ground within this of a hills start is nearly level
START_MAX_SLOPE = 0.15


def hills_terrain(seed: int, amplitude_m: float, wavelength_m: float):
    """The true terrain ``build_world`` draws for a hills scenario of this seed (its first
    child seed sequence; the terrain does not depend on the route or the objects)."""
    from noeflight.world.terrain import HillsTerrain

    rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])
    return HillsTerrain(float(amplitude_m), float(wavelength_m), rng)


def level_start(terrain, search_m: float = 200.0, step_m: float = 5.0) -> tuple[float, float]:
    """The grid point nearest the origin (within ``search_m``) whose ground within
    START_PAD_M has slope <= START_MAX_SLOPE everywhere (sampled every 2 m)."""
    g = np.arange(-search_m, search_m + step_m / 2, step_m)
    nn, ee = np.meshgrid(g, g, indexing="ij")
    order = np.argsort(np.hypot(nn, ee), axis=None)
    pad = np.arange(-START_PAD_M, START_PAD_M + 1.0, 2.0)
    pn, pe = np.meshgrid(pad, pad, indexing="ij")
    keep = np.hypot(pn, pe) <= START_PAD_M
    pn, pe = pn[keep], pe[keep]
    for k in order:
        n, e = float(nn.flat[k]), float(ee.flat[k])
        gn, ge = terrain.gradient(n + pn, e + pe)
        if float(np.max(np.hypot(gn, ge))) <= START_MAX_SLOPE:
            return n, e
    raise ValueError(f"no level start within {search_m} m of the origin")


def hills(seeds: Iterable[int] = range(1, 7), **kw: Any) -> list[Scene]:
    return [hills_scene(s, **kw) for s in seeds]


def slope_stats(scenario: Scenario, margin_m: float = 60.0, step_m: float = 2.0) -> dict:
    """The slope (|grad h|) distribution of a scenario's true terrain over the route's
    bounding box grown by ``margin_m``, on a ``step_m`` grid: p50, p90, max, and the
    fraction at 0.6 or more. Measured with the terrain of ``noeflight.world.terrain`` as
    ``build_world`` draws it (the same seed sequence)."""
    from noeflight.world.build import build_terrain

    terrain = build_terrain(scenario, np.random.SeedSequence(scenario.seed).spawn(1)[0])
    pts = np.asarray(scenario.route.waypoints, dtype=float)
    n = np.arange(pts[:, 0].min() - margin_m, pts[:, 0].max() + margin_m, step_m)
    e = np.arange(pts[:, 1].min() - margin_m, pts[:, 1].max() + margin_m, step_m)
    nn, ee = np.meshgrid(n, e, indexing="ij")
    gn, ge = terrain.gradient(nn.ravel(), ee.ravel())
    slope = np.hypot(gn, ge)
    return {
        "p50": float(np.percentile(slope, 50)),
        "p90": float(np.percentile(slope, 90)),
        "max": float(np.max(slope)),
        "frac_ge_0.6": float(np.mean(slope >= 0.6)),
    }


# ---------------------------------------------------------------------------------------------
# The battery
# ---------------------------------------------------------------------------------------------
FAMILIES: dict[str, Callable[..., list[Scene]]] = {
    "walls": walls,
    "streets": streets,
    "houses": houses,
    "ahead": ahead,
    "hills": hills,
}


def family(name: str, **kw: Any) -> list[Scene]:
    """The scenes of one family by name (FAMILIES), with its generator's keywords."""
    try:
        gen = FAMILIES[name]
    except KeyError:
        raise ValueError(f"unknown family {name!r}; known: {', '.join(FAMILIES)}") from None
    return gen(**kw)


def all_families(seed: int = 0) -> list[Scene]:
    """Every scene of the default battery (hills drawn from seeds seed + 1 ... seed + 6)."""
    out: list[Scene] = []
    for name, gen in FAMILIES.items():
        if name == "hills":
            out += gen(seeds=range(seed + 1, seed + 7))
        else:
            out += gen(seed=seed)
    names = [s.name for s in out]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise AssertionError(f"scene names not unique: {sorted(dup)}")
    return out


__all__ = [
    "FAMILIES",
    "ROTOR_RADIUS_M",
    "Scene",
    "ahead",
    "ahead_scene",
    "all_families",
    "family",
    "hills",
    "hills_scene",
    "house_footprint",
    "house_scene",
    "houses",
    "point_to_footprint_m",
    "slope_stats",
    "street_scene",
    "streets",
    "wall_scene",
    "walls",
]
