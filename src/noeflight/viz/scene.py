"""What the pictures need to know about the world, in one small neutral form.

Every drawing function of ``noeflight.viz`` takes a :class:`Scene`: the route, a terrain
height function and the obstacles as simple analytic shapes (plus, optionally, triangle
meshes per kind). A Scene is made

- from a real ``noeflight.world`` World (:func:`scene_from_world`), or
- from a flight result alone (:func:`scene_from_result`): the scenario text it carries is
  loaded again and the world rebuilt from it, deterministically (same seed, same trees), or
- by hand in tests (a small fake world).

Heights are *up* (``h``), horizontal points are ``(north, east)`` in metres, as in the
scenario files (docs/spec/scenario.md).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from noeflight.control.params import AutopilotParams
from noeflight.units import DEG_TO_RAD, FT_TO_M, KT_TO_MPS

# Defaults the scenario contract gives by example (docs/spec/scenario.md), used only when
# the scene is read from the TOML text without the scenario loader (see _scene_from_toml).
_SPEC_SPEED_KT = 15.0  # [flight] speed_kt, the paper's 15 kt
_SPEC_CLEARANCE_FT = 10.0  # [flight] clearance_ft, the paper's 10 ft
_SPEC_GOAL_RADIUS_M = 15.0  # [route] goal_radius_m of the example
_SPEC_TRUNK_RADIUS_M = 0.3  # [[tree]] trunk_radius_m of the example
_SPEC_POLE_RADIUS_M = 0.15  # [[pole]] radius_m of the example


@dataclass(frozen=True)
class Tree:
    n: float
    e: float
    ground_h: float  # terrain altitude at the foot
    height_m: float  # top of the crown above the ground
    crown_radius_m: float
    trunk_radius_m: float = _SPEC_TRUNK_RADIUS_M


@dataclass(frozen=True)
class House:
    n: float
    e: float
    ground_h: float
    length_m: float
    width_m: float
    height_m: float  # ridge above the ground
    heading_rad: float = 0.0  # direction of the length axis from north, clockwise

    def footprint_ne(self) -> np.ndarray:
        """The four corners (north, east), counter-clockwise seen from above."""
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        u = np.array([c, s]) * 0.5 * self.length_m  # along the length axis
        v = np.array([-s, c]) * 0.5 * self.width_m  # across it
        p = np.array([self.n, self.e])
        return np.array([p - u - v, p + u - v, p + u + v, p - u + v])


@dataclass(frozen=True)
class Pole:
    n: float
    e: float
    ground_h: float
    height_m: float
    radius_m: float = _SPEC_POLE_RADIUS_M


@dataclass(frozen=True)
class Wire:
    a_neh: tuple[float, float, float]  # (north, east, altitude up) of each end
    b_neh: tuple[float, float, float]


@dataclass(frozen=True)
class Mesh:
    """Triangles in (north, east, altitude up) coordinates."""

    vertices_neh: np.ndarray  # (V, 3)
    faces: np.ndarray  # (F, 3) int indices


@dataclass
class Scene:
    name: str
    route_ne: np.ndarray  # (K, 2) waypoints
    height: Callable[[np.ndarray, np.ndarray], np.ndarray]  # terrain altitude up, vectorised
    goal_radius_m: float = _SPEC_GOAL_RADIUS_M
    clearance_m: float = _SPEC_CLEARANCE_FT * FT_TO_M
    speed_mps: float = _SPEC_SPEED_KT * KT_TO_MPS
    trees: list[Tree] = field(default_factory=list)
    houses: list[House] = field(default_factory=list)
    poles: list[Pole] = field(default_factory=list)
    wires: list[Wire] = field(default_factory=list)
    meshes: dict[str, Mesh] = field(default_factory=dict)  # optional, per kind
    autopilot: AutopilotParams = field(default_factory=AutopilotParams)
    rotor_radius_m: float | None = None  # None: VizParams.rotor_radius_m
    notes: list[str] = field(default_factory=list)  # what could not be shown, and why

    def object_count(self) -> int:
        return len(self.trees) + len(self.houses) + len(self.poles) + len(self.wires)


# -- from a flight result ------------------------------------------------------------------
def scene_from_result(result, world=None) -> Scene:
    """The scene of a flight, from its result object alone (or from ``world`` if given)."""
    if world is not None:
        return scene_from_world(world, scenario=_load_scenario_or_none(result.scenario_toml))
    try:
        from noeflight.scenario.load import loads_scenario
        from noeflight.world.build import build_world
    except ImportError:  # the world package is not there yet: read the text ourselves
        scene = _scene_from_toml(result.scenario_toml)
        scene.notes.append(
            "noeflight.world is not available: terrain and objects read from the scenario "
            "text only (flat terrain, hand-placed objects, no random regions)"
        )
        return scene
    scenario = loads_scenario(result.scenario_toml, source=f"{result.scenario_name}.toml")
    return scene_from_world(build_world(scenario), scenario=scenario)


def _load_scenario_or_none(text: str):
    try:
        from noeflight.scenario.load import loads_scenario
    except ImportError:
        return None
    return loads_scenario(text)


def scene_from_world(world, scenario=None) -> Scene:
    """Adapt a ``noeflight.world`` World (and its scenario) to a Scene.

    Duck-typed on the names the world package exposes; see _objects_from_world.
    """
    route = _route_from(world, scenario)
    height = _height_function(world)
    scene = Scene(name=str(_first_attr(scenario, ("name",), "")), route_ne=route, height=height)
    flight = _first_attr(scenario, ("flight",), None)
    if flight is not None:
        kt = _first_attr(flight, ("speed_kt",), None)
        ft = _first_attr(flight, ("clearance_ft",), None)
        if kt is not None:
            scene.speed_mps = float(kt) * KT_TO_MPS
        if ft is not None:
            scene.clearance_m = float(ft) * FT_TO_M
    r = _first_attr(scenario, ("route",), None)
    if r is not None and _first_attr(r, ("goal_radius_m",), None) is not None:
        scene.goal_radius_m = float(r.goal_radius_m)
    ap = _first_attr(scenario, ("autopilot",), None)
    if isinstance(ap, AutopilotParams):
        scene.autopilot = ap
    elif hasattr(ap, "model_dump"):  # the schema's [autopilot] table: AutopilotParams' names
        scene.autopilot = AutopilotParams(**ap.model_dump(exclude_none=True))
    _objects_from_world(world, scene)
    return scene


def _first_attr(obj, names, default):
    if obj is None:
        return default
    for n in names:
        if isinstance(obj, dict) and n in obj:
            return obj[n]
        if hasattr(obj, n):
            return getattr(obj, n)
    return default


def _route_from(world, scenario) -> np.ndarray:
    for src in (world, scenario, _first_attr(scenario, ("route",), None)):
        wp = _first_attr(src, ("route_ne", "waypoints"), None)
        if wp is not None:
            return np.asarray(wp, dtype=float).reshape(-1, 2)
    raise ValueError("no route in the world or the scenario")


def _height_function(world):
    terrain = _first_attr(world, ("terrain",), None)
    for obj in (terrain, world):
        f = _first_attr(obj, ("height",), None)
        if callable(f):
            return lambda n, e, f=f: np.asarray(f(np.asarray(n), np.asarray(e)), dtype=float)
    raise ValueError("the world has no terrain height(n, e)")


def _objects_from_world(world, scene: Scene) -> None:
    """Fill the scene's objects from ``world.objects``.

    Each object is a world Solid (``spec``: the object as the scenario gives it, with the
    scenario's field names ``at``, ``height_m``, ``crown_radius_m``, ``size_m``, ...;
    ``ground_m``: the terrain height it stands on; ``mesh()``: vertices in W (NED) and
    triangles), or a bare spec. The meshes are merged per kind for the 3D view.
    """
    meshes: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for o in _first_attr(world, ("objects",), None) or []:
        spec = getattr(o, "spec", o)
        kind = str(_first_attr(spec, ("kind",), type(spec).__name__)).lower()
        ground = _first_attr(o, ("ground_m",), None)

        def ground_at(n, e, ground=ground):
            if ground is not None:
                return float(ground)
            return float(scene.height(np.array([n]), np.array([e]))[0])

        if kind == "wire":
            a = _first_attr(spec, ("from_", "from"), None)
            b = _first_attr(spec, ("to",), None)
            hw = float(spec.height_m)
            ends = [(float(p[0]), float(p[1])) for p in (a, b)]
            # each end at height_m above its own ground (scenario.md: "at each end")
            hs = [float(scene.height(np.array([n]), np.array([e]))[0]) + hw for n, e in ends]
            scene.wires.append(Wire((*ends[0], hs[0]), (*ends[1], hs[1])))
        else:
            n, e = (float(x) for x in spec.at)
            g = ground_at(n, e)
            if kind == "tree":
                tr = float(_first_attr(spec, ("trunk_radius_m",), _SPEC_TRUNK_RADIUS_M))
                scene.trees.append(
                    Tree(n, e, g, float(spec.height_m), float(spec.crown_radius_m), tr)
                )
            elif kind == "house":
                length, width = (float(x) for x in spec.size_m)
                hd = float(_first_attr(spec, ("heading_deg",), 0.0)) * DEG_TO_RAD
                scene.houses.append(House(n, e, g, length, width, float(spec.height_m), hd))
            elif kind == "pole":
                r = float(_first_attr(spec, ("radius_m",), _SPEC_POLE_RADIUS_M))
                scene.poles.append(Pole(n, e, g, float(spec.height_m), r))
        mesh = _first_attr(o, ("mesh",), None)
        if callable(mesh):
            v, f = mesh()
            v = np.asarray(v, dtype=float) * np.array([1.0, 1.0, -1.0])  # NED to (n, e, up)
            meshes.setdefault(kind, []).append((v, np.asarray(f, dtype=np.int64)))
    for kind, parts in meshes.items():
        scene.meshes[kind] = merge_meshes(parts)


def merge_meshes(parts: list[tuple[np.ndarray, np.ndarray]]) -> Mesh:
    """One mesh from many (vertex indices offset), for one plotly trace per kind."""
    vs, fs, off = [], [], 0
    for v, f in parts:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    return Mesh(np.concatenate(vs), np.concatenate(fs))


# -- from the scenario text alone (no world package) ---------------------------------------
def _scene_from_toml(text: str) -> Scene:
    doc = tomllib.loads(text)
    flight = doc.get("flight", {})
    route = doc.get("route", {})
    terrain = doc.get("terrain", {})
    elevation = float(terrain.get("elevation_m", 0.0))
    notes = []
    if terrain.get("kind", "flat") != "flat":
        notes.append(f"terrain kind {terrain.get('kind')!r} drawn flat at {elevation:g} m")

    def height(n, e, z=elevation):
        return np.full(np.broadcast(np.asarray(n), np.asarray(e)).shape, z)

    autopilot = AutopilotParams(**doc.get("autopilot", {}))
    scene = Scene(
        name=str(doc.get("name", "")),
        route_ne=np.asarray(route["waypoints"], dtype=float),
        height=height,
        goal_radius_m=float(route.get("goal_radius_m", _SPEC_GOAL_RADIUS_M)),
        clearance_m=float(flight.get("clearance_ft", _SPEC_CLEARANCE_FT)) * FT_TO_M,
        speed_mps=float(flight.get("speed_kt", _SPEC_SPEED_KT)) * KT_TO_MPS,
        autopilot=autopilot,
        notes=notes,
    )
    for t in doc.get("tree", []):
        n, e = t["at"]
        scene.trees.append(
            Tree(
                n,
                e,
                elevation,
                t["height_m"],
                t["crown_radius_m"],
                t.get("trunk_radius_m", _SPEC_TRUNK_RADIUS_M),
            )
        )
    for h in doc.get("house", []):
        n, e = h["at"]
        length, width = h["size_m"]
        hd = float(h.get("heading_deg", 0.0)) * DEG_TO_RAD
        scene.houses.append(House(n, e, elevation, length, width, h["height_m"], hd))
    for p in doc.get("pole", []):
        n, e = p["at"]
        scene.poles.append(
            Pole(n, e, elevation, p["height_m"], p.get("radius_m", _SPEC_POLE_RADIUS_M))
        )
    for w in doc.get("wire", []):
        (an, ae), (bn, be) = w["from"], w["to"]
        hh = elevation + float(w["height_m"])
        scene.wires.append(Wire((an, ae, hh), (bn, be, hh)))
    if doc.get("region"):
        scene.notes.append(f"{len(doc['region'])} random region(s) not drawn")
    return scene
