"""A scenario as a family: the ``[variation]`` table drawn from the flight's seed.

A scene that was placed by hand is one sample. With ``[variation]`` every flight of the
scenario draws its own version of it from ``seed``, so a campaign over seeds flies a family
of scenes that nobody adjusted (docs/scenarios.md, "[variation]"):

- every hand-placed tree, house, pole and wire is moved by an offset drawn uniformly in the
  disc of radius ``object_shift_m`` and scaled, every length of it, by a factor drawn
  uniformly in ``size_scale``. A wire end within ``WIRE_ON_POLE_M`` of a pole is strung on
  it: it moves with that pole, and the wire's height scales with the poles it hangs on. Random
  ``[[region]]`` placements are already drawn from the seed and are not varied again.
- the start is moved by an offset drawn uniformly in the disc of radius ``start_shift_m``,
  and the start heading (``flight.heading_deg``, or the first leg's direction) turned by an
  angle drawn uniformly in ``[-heading_deg, heading_deg]``;
- the nominal speed (and ``flight.start_speed_kt`` when given) is scaled by a factor drawn
  uniformly in ``speed_scale``.

Seeds: every object draws from its own stream,
``SeedSequence(seed, spawn_key=(VARIATION_STREAM_KEY, kind, index))``, and the flight from
``(VARIATION_STREAM_KEY, 0)``, so adding an object to a scene does not change the draws of
the others, and the world's own streams (regions, hills, the sensor's noise) are untouched.

``realize(scenario)`` returns the drawn scenario, with no ``[variation]`` table (so it is a
concrete scene: a flight's saved ``scenario.toml`` flies that same scene again) and the draws
(``VariationDraws``, written to ``summary.json`` as ``variation``). Without a ``[variation]``
table it returns the scenario itself: every scenario without one flies as before, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import ValidationError

from noeflight.scenario.errors import ScenarioError
from noeflight.scenario.schema import Flight, House, Pole, Scenario, Tree, Variation, Wire

VARIATION_STREAM_KEY = 0x7661_7279  # "vary": a spawn key no other stream of a flight uses
WIRE_ON_POLE_M = 1.0  # a wire end this near a pole's axis is strung on that pole
_KIND_CODE = {"tree": 1, "house": 2, "pole": 3, "wire": 4}
_FLIGHT_CODE = 0


@dataclass(frozen=True)
class ObjectDraw:
    """What one hand-placed object drew: its offset [north, east] (m) and size factor."""

    kind: str  # "tree" | "house" | "pole" | "wire"
    index: int  # in the scenario's array of that kind
    shift_ne: tuple[float, float]
    scale: float


@dataclass(frozen=True)
class VariationDraws:
    """Everything one flight drew from its ``[variation]`` table."""

    objects: tuple[ObjectDraw, ...]
    start_shift_ne: tuple[float, float]
    heading_delta_deg: float
    speed_scale: float

    def as_dict(self) -> dict[str, Any]:
        """For ``summary.json``: the flight's draws, objects as parallel lists."""
        return {
            "start_shift_ne_m": list(self.start_shift_ne),
            "heading_delta_deg": self.heading_delta_deg,
            "speed_scale": self.speed_scale,
            "objects": [
                {"kind": o.kind, "index": o.index, "shift_ne_m": list(o.shift_ne), "scale": o.scale}
                for o in self.objects
            ],
        }


def _rng(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng(
        np.random.SeedSequence(seed, spawn_key=(VARIATION_STREAM_KEY, *key))
    )


def _in_disc(rng: np.random.Generator, radius: float) -> tuple[float, float]:
    """An offset drawn uniformly (in area) in the disc of ``radius``; both draws are made
    whatever the radius, so a stream's later draws do not depend on it."""
    u, v = rng.random(2)
    r = radius * math.sqrt(float(u))
    a = 2.0 * math.pi * float(v)
    return (r * math.cos(a), r * math.sin(a))


def _in_range(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    lo, hi = lo_hi
    return float(lo + (hi - lo) * rng.random())


def _draw(seed: int, kind: str, index: int, v: Variation) -> ObjectDraw:
    rng = _rng(seed, _KIND_CODE[kind], index)
    shift = _in_disc(rng, v.object_shift_m)
    return ObjectDraw(kind, index, shift, _in_range(rng, v.size_scale))


def _moved(p, shift) -> tuple[float, float]:
    return (float(p[0]) + shift[0], float(p[1]) + shift[1])


def _tree(t: Tree, d: ObjectDraw) -> dict[str, Any]:
    f = d.scale
    return {
        **t.model_dump(by_alias=True),
        "at": _moved(t.at, d.shift_ne),
        "height_m": t.height_m * f,
        "crown_radius_m": t.crown_radius_m * f,
        "trunk_radius_m": t.trunk_radius_m * f,
        "crown_base_m": t.crown_base_m * f,
    }


def _house(h: House, d: ObjectDraw) -> dict[str, Any]:
    f = d.scale
    return {
        **h.model_dump(by_alias=True),
        "at": _moved(h.at, d.shift_ne),
        "size_m": (h.size_m[0] * f, h.size_m[1] * f),
        "height_m": h.height_m * f,
        "eave_height_m": h.eave_height_m * f,
    }


def _pole(p: Pole, d: ObjectDraw) -> dict[str, Any]:
    f = d.scale
    return {
        **p.model_dump(by_alias=True),
        "at": _moved(p.at, d.shift_ne),
        "height_m": p.height_m * f,
        "radius_m": p.radius_m * f,
    }


def _pole_under(end, poles: tuple[Pole, ...]) -> int | None:
    """The pole a wire end is strung on (the nearest within WIRE_ON_POLE_M), or None."""
    best, best_d = None, WIRE_ON_POLE_M
    for k, p in enumerate(poles):
        d = math.hypot(float(end[0]) - p.at[0], float(end[1]) - p.at[1])
        if d <= best_d:
            best, best_d = k, d
    return best


def _wire(w: Wire, d: ObjectDraw, poles: tuple[Pole, ...], pole_draws) -> dict[str, Any]:
    ends, factors = [], []
    for end in (w.from_, w.to):
        k = _pole_under(end, poles)
        if k is None:
            ends.append(_moved(end, d.shift_ne))
        else:
            ends.append(_moved(end, pole_draws[k].shift_ne))
            factors.append(pole_draws[k].scale)
    f = float(np.mean(factors)) if factors else d.scale
    return {
        **w.model_dump(by_alias=True),
        "from": ends[0],
        "to": ends[1],
        "height_m": w.height_m * f,
    }


def realize(scenario: Scenario) -> tuple[Scenario, VariationDraws | None]:
    """The scene this flight flies (module docstring): the scenario drawn from its seed, with
    no ``[variation]`` table, and the draws; ``(scenario, None)`` without a ``[variation]``.

    Raises ``ScenarioError`` (one line naming the file, the seed and the key) when a draw
    leaves a key's range (a tree scaled past its maximum height, a start pushed off the world).
    """
    v = scenario.variation
    if v is None:
        return scenario, None
    seed = int(scenario.seed)
    draws = {kind: [_draw(seed, kind, i, v) for i in range(len(getattr(scenario, kind)))]
             for kind in _KIND_CODE}  # fmt: skip
    rng = _rng(seed, _FLIGHT_CODE)
    start_shift = _in_disc(rng, v.start_shift_m)
    heading_delta = float(v.heading_deg * (2.0 * rng.random() - 1.0))
    speed_scale = _in_range(rng, v.speed_scale)

    fl = scenario.flight
    flight: dict[str, Any] = {
        **fl.model_dump(by_alias=True),
        "start": _moved(fl.start, start_shift),
    }
    if v.heading_deg > 0.0:
        heading = math.degrees(scenario.initial_heading_rad()) + heading_delta
        flight["heading_deg"] = (heading + 180.0) % 360.0 - 180.0
    flight["speed_kt"] = fl.speed_kt * speed_scale
    if fl.start_speed_kt is not None:
        flight["start_speed_kt"] = fl.start_speed_kt * speed_scale
    built: dict[str, Any] = {}
    where = "flight"
    try:
        built["flight"] = Flight.model_validate(flight)
        for kind, model, make in (
            ("tree", Tree, _tree),
            ("house", House, _house),
            ("pole", Pole, _pole),
        ):
            items = []
            for i, (obj, d) in enumerate(zip(getattr(scenario, kind), draws[kind], strict=True)):
                where = f"{kind}[{i}]"
                items.append(model.model_validate(make(obj, d)))
            built[kind] = tuple(items)
        wires = []
        for i, (w, d) in enumerate(zip(scenario.wire, draws["wire"], strict=True)):
            where = f"wire[{i}]"
            wires.append(Wire.model_validate(_wire(w, d, scenario.pole, draws["pole"])))
        built["wire"] = tuple(wires)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"])
        raise ScenarioError(
            [
                f"{scenario.source}: variation: seed {seed} draws {where}.{key} out of its "
                f"range ({err['msg']}); narrow [variation] or move the object"
            ]
        ) from None
    realized = scenario.model_copy(update={**built, "variation": None})
    objects = tuple(d for kind in _KIND_CODE for d in draws[kind])
    return realized, VariationDraws(objects, start_shift, heading_delta, speed_scale)
