"""What the pictures need to know about the world, in one small neutral form.

Every drawing function of ``noeflight.viz`` takes a :class:`Scene`: the route, a terrain
height function and the obstacles as simple analytic shapes (plus, optionally, triangle
meshes per kind). A Scene is made

- from a ``noeflight.world`` World and the validated Scenario it was built from
  (:func:`scene_from_world`), or
- from a flight result alone (:func:`scene_from_result`): the scenario text it carries is
  loaded again (``noeflight.scenario.load``) and the world rebuilt from it,
  deterministically (same seed, same trees), or
- by hand in tests (a small fake world).

Heights are *up* (``h``), horizontal points are ``(north, east)`` in metres, as in the
scenario files (docs/spec/scenario.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from noeflight.control.params import AutopilotParams
from noeflight.scenario.load import loads_scenario
from noeflight.scenario.schema import POLE_RADIUS_M, TRUNK_RADIUS_M, Scenario
from noeflight.units import DEG_TO_RAD
from noeflight.world import obstacles


@dataclass(frozen=True)
class Tree:
    n: float
    e: float
    ground_h: float  # terrain altitude at the foot
    height_m: float  # top of the crown above the ground
    crown_radius_m: float
    trunk_radius_m: float = TRUNK_RADIUS_M


@dataclass(frozen=True)
class House:
    n: float
    e: float
    ground_h: float
    length_m: float
    width_m: float
    height_m: float  # ridge above the ground
    eave_height_m: float  # eaves above the ground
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
    radius_m: float = POLE_RADIUS_M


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
    goal_radius_m: float
    clearance_m: float
    speed_mps: float
    autopilot: AutopilotParams
    trees: list[Tree] = field(default_factory=list)
    houses: list[House] = field(default_factory=list)
    poles: list[Pole] = field(default_factory=list)
    wires: list[Wire] = field(default_factory=list)
    meshes: dict[str, Mesh] = field(default_factory=dict)  # optional, per kind
    rotor_radius_m: float | None = None  # None: VizParams.rotor_radius_m
    notes: list[str] = field(default_factory=list)  # what could not be shown, and why

    def object_count(self) -> int:
        return len(self.trees) + len(self.houses) + len(self.poles) + len(self.wires)


# -- from a flight result ------------------------------------------------------------------
def scene_from_result(result, world=None) -> Scene:
    """The scene of a flight, from its result object alone: its scenario text loaded again
    and, unless ``world`` (the flight's world) is given, the world rebuilt from it."""
    scenario = loads_scenario(result.scenario_toml, source=f"{result.scenario_name}.toml")
    if world is None:
        from noeflight.world.build import build_world  # Embree's scene: built only when needed

        world = build_world(scenario)
    return scene_from_world(world, scenario)


def scene_from_world(world, scenario: Scenario) -> Scene:
    """Adapt a ``noeflight.world`` World and the validated scenario it was built from."""
    terrain_height = world.terrain.height
    scene = Scene(
        name=scenario.name,
        route_ne=np.asarray(scenario.route.waypoints, dtype=float).reshape(-1, 2),
        height=lambda n, e: np.asarray(terrain_height(np.asarray(n), np.asarray(e)), dtype=float),
        goal_radius_m=scenario.route.goal_radius_m,
        clearance_m=scenario.flight.clearance_m,
        speed_mps=scenario.flight.speed_mps,
        autopilot=scenario.autopilot_params(),
    )
    _objects_from_world(world, scene)
    return scene


_KINDS = {obstacles.Tree: "tree", obstacles.House: "house", obstacles.Pole: "pole"}


def _objects_from_world(world, scene: Scene) -> None:
    """Fill the scene's objects from ``world.objects``: each a world Solid, whose ``spec`` is
    the object as the scenario gives it (``noeflight.world.obstacles``), ``ground_m`` the
    terrain height it stands on and ``mesh()`` its vertices in W (NED) and triangles. The
    meshes are merged per kind for the 3D view."""
    meshes: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for o in world.objects:
        spec = o.spec
        if isinstance(spec, obstacles.Wire):
            kind = "wire"
            ends = [(float(p[0]), float(p[1])) for p in (spec.from_, spec.to)]
            # each end at height_m above its own ground (scenario.md: "at each end")
            hs = [
                float(scene.height(np.array([n]), np.array([e]))[0]) + spec.height_m
                for n, e in ends
            ]
            scene.wires.append(Wire((*ends[0], hs[0]), (*ends[1], hs[1])))
        else:
            kind = _KINDS[type(spec)]
            n, e = (float(x) for x in spec.at)
            g = float(o.ground_m)
            if isinstance(spec, obstacles.Tree):
                scene.trees.append(
                    Tree(n, e, g, spec.height_m, spec.crown_radius_m, spec.trunk_radius_m)
                )
            elif isinstance(spec, obstacles.House):
                length, width = (float(x) for x in spec.size_m)
                scene.houses.append(
                    House(
                        n,
                        e,
                        g,
                        length,
                        width,
                        spec.height_m,
                        spec.eave,
                        spec.heading_deg * DEG_TO_RAD,
                    )
                )
            else:
                scene.poles.append(Pole(n, e, g, spec.height_m, spec.radius_m))
        v, f = o.mesh()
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
