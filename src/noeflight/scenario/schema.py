"""The scenario file's schema (docs/spec/scenario.md): pydantic v2 models.

Every model refuses unknown keys (``extra="forbid"``) and coerces nothing: a number must be a
TOML number (an integer is accepted where a float is expected), a string a TOML string, and
NaN / infinities are refused everywhere. Points ``[north, east]`` are metres in W (north-east),
heights are *up*. The models are frozen; sequences are tuples, so a ``Scenario`` is hashable.

Derived defaults are resolved when a file is validated, so consumers always read numbers:
``flight.start`` (the first waypoint), ``tree.crown_base_m`` (``CROWN_BASE_FRACTION`` of the
height) and ``house.eave_height_m`` (``EAVE_FRACTION`` of the ridge height).

The ``[sensor]``, ``[database]``, ``[pilot]``, ``[guidance]``, ``[autopilot]`` and ``[sim]``
tables are built from the frozen dataclasses ``SensorParams``, ``DatabaseParams``,
``PilotParams``, ``GuidanceParams``, ``AutopilotParams`` and ``SimParams``: their fields, types
and defaults, so the defaults live in one place and a new field appears here by itself. Value
checks for those fields are listed in ``SENSOR_CHECKS`` etc. below; every value check of a
scenario is made here, when the file loads (the rates with ``noeflight.rates.rate_problem``),
so the code built from a validated ``Scenario`` reads its attributes and checks nothing again.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    StrictBool,
    StrictFloat,
    StrictInt,
    StrictStr,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    WrapValidator,
    create_model,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError, PydanticKnownError

from noeflight.control.params import LAG_SPEEDUP_MAX, AutopilotParams
from noeflight.guidance.params import KNOWN_LAWS, PILOT_RESPONSES, GuidanceParams, PilotParams
from noeflight.guidance.plugins import LawError, law_params_class, plugin_law
from noeflight.rates import SimParams, rate_problem
from noeflight.sensing.params import (
    RAY_CASTERS,
    SENSOR_PARAMS_OF_KIND,
    DatabaseParams,
    FusionParams,
    SensorParams,
)
from noeflight.units import ft_to_m, kt_to_mps

# ---------------------------------------------------------------------------------------------
# Named defaults (the one place they live; the world builder reads the fractions too)
# ---------------------------------------------------------------------------------------------
SPEED_KT = 15.0  # Sec. IV: the examples are flown at a nominal 15 kt
CLEARANCE_FT = 10.0  # Sec. IV: nominal ground clearance 10 ft
GOAL_RADIUS_M = 15.0  # "reached": within this of the last waypoint (about one rotor diameter),
# with the progress along the route within this of its length (sim.flight_stats)
HILLS_AMPLITUDE_M = 8.0  # gentle NOE relief; the spec's example value
HILLS_WAVELENGTH_M = 250.0  # the spec's example value
PRIOR_POSTING_M = 30.0  # Sec. III.C: a-priori terrain data ("DMA data") at ~30 m posting
TRUNK_RADIUS_M = 0.3  # a 0.6 m trunk: a mature deciduous tree
CROWN_BASE_FRACTION = 0.3  # crown bottom at 30 % of the tree height (a broad-leaf tree's bole)
EAVE_FRACTION = 0.6  # eaves at 60 % of the ridge height (a pitched roof of ~35-40 deg)
POLE_RADIUS_M = 0.15  # a 0.3 m wooden telephone pole
WIRE_RADIUS_M = 0.01  # a 2 cm cable
# The defaults derived from an object's height_m: (array, key) -> fraction of height_m
DERIVED_FRACTIONS = {
    ("tree", "crown_base_m"): CROWN_BASE_FRACTION,
    ("house", "eave_height_m"): EAVE_FRACTION,
}
HOUSE_REGION_HEADING_DEG = (0.0, 360.0)  # random houses face any direction by default
SQM_PER_HECTARE = 10_000.0

# Polygons: vertices closer than this (m) count as the same point; areas below this^2 as zero.
GEOMETRY_EPS_M = 1e-9

# ---------------------------------------------------------------------------------------------
# Physical ranges: every number of a scenario has a lower and an upper bound, here
# and in the *_CHECKS tables below (docs/scenarios.md lists them all, "Ranges"). They come from
# the vehicle's envelope (NOE speeds and heights), the size of the world a flight can cross,
# and what a value costs (memory, ticks); anything beyond is refused when the file loads.
# ---------------------------------------------------------------------------------------------
WORLD_HALF_SIZE_M = 50_000.0  # every point within 50 km of the scenario origin (north, east)
SPEED_MAX_KT = 60.0  # NOE flight: the paper's 15 kt nominal; 60 kt is fast contour flight
CLEARANCE_MAX_FT = 500.0  # above that it is low-level flight, not nap-of-the-earth
MAX_TIME_S = 3600.0  # one flight: an hour of simulated time (360 000 ticks at 100 Hz)
GOAL_RADIUS_MAX_M = 500.0
MAX_WAYPOINTS = 1000
ELEVATION_RANGE_M = (-500.0, 9000.0)  # the Dead Sea shore to above Everest
HILLS_AMPLITUDE_MAX_M = 1000.0
CRS_COORD_MAX = 2.0e7  # a DEM origin in its CRS: degrees, or metres (half the equator)
HILLS_WAVELENGTH_RANGE_M = (10.0, 100_000.0)
PRIOR_POSTING_RANGE_M = (1.0, 1000.0)
MIN_SIZE_M = 0.001  # the smallest dimension of an object (a 1 mm wire radius)
TREE_HEIGHT_MAX_M = 120.0  # the tallest living trees stand about 116 m
TREE_CROWN_RADIUS_MAX_M = 50.0
TREE_TRUNK_RADIUS_MAX_M = 10.0
HOUSE_SIZE_MAX_M = 500.0  # a hangar or a warehouse
HOUSE_HEIGHT_MAX_M = 200.0
POLE_HEIGHT_MAX_M = 200.0  # a transmission tower
POLE_RADIUS_MAX_M = 10.0
WIRE_HEIGHT_MAX_M = 300.0
WIRE_RADIUS_MAX_M = 1.0
HEADING_RANGE_DEG = (-360.0, 360.0)
MAX_POLYGON_VERTICES = 1000
REGION_COUNT_MAX = 10_000  # objects of one region
DENSITY_MAX_PER_HA = 2_500.0  # a young plantation, 2 m apart
SPACING_MAX_M = 1000.0
BASE_RATE_RANGE_HZ = (1.0, 1000.0)
RATE_MIN_HZ = 0.01  # any other rate: one per 100 s at least (it must divide the base rate too)
GATE_ABOVE_MAX_M = 1000.0  # a gate's height: within the NOE band (500 ft) and well beyond
# [variation] (a scenario as a family): a shift beyond this is another scene, not a variation
VARIATION_SHIFT_MAX_M = 100.0
VARIATION_SCALE_RANGE = (0.1, 10.0)
SEED_MAX = 2**63 - 1  # a Parquet int64 column (campaign rows)
NAME_MAX_CHARS = 200


# ---------------------------------------------------------------------------------------------
# Base model and scalar types
# ---------------------------------------------------------------------------------------------
_CONFIG = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, populate_by_name=False)


class _Model(BaseModel):
    model_config = _CONFIG


Real = StrictFloat  # a TOML float or integer; not a bool, not a string, finite (config)
PositiveReal = Annotated[StrictFloat, Field(gt=0)]
NonNegReal = Annotated[StrictFloat, Field(ge=0)]
NonNegInt = Annotated[StrictInt, Field(ge=0)]
Text = StrictStr


def between(lo: float, hi: float, *, lo_open: bool = False, integer: bool = False) -> Any:
    """A number in [lo, hi] ((lo, hi] with ``lo_open``): the physical range of a key."""
    base = StrictInt if integer else StrictFloat
    return Annotated[base, Field(gt=lo) if lo_open else Field(ge=lo), Field(le=hi)]


Coord = between(-WORLD_HALF_SIZE_M, WORLD_HALF_SIZE_M)
Point = tuple[Coord, Coord]  # [north, east] in metres, within the world
Size = between(MIN_SIZE_M, HOUSE_SIZE_MAX_M)
Heading = between(*HEADING_RANGE_DEG)
CrownShape = Literal["ellipsoid", "cone"]


def _scalar_to_range(value: Any) -> Any:
    """A range key accepts one number for a fixed value: ``8`` means ``[8, 8]``."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (value, value)
    return value


def _ordered_range(value: tuple[float, float]) -> tuple[float, float]:
    if value[0] > value[1]:
        raise PydanticCustomError(
            "range_order",
            "range [{a}, {b}]: the first value must not exceed the second",
            {"a": value[0], "b": value[1]},
        )
    return value


# A range [a, b] (uniform between a and b), a <= b; one number means a fixed value.
Range = Annotated[
    tuple[Real, Real], BeforeValidator(_scalar_to_range), AfterValidator(_ordered_range)
]


def bounded_range(lo: float, hi: float) -> Any:
    """A range ``[a, b]`` (or one number) whose ends lie in [lo, hi]."""
    return Annotated[
        tuple[between(lo, hi), between(lo, hi)],
        BeforeValidator(_scalar_to_range),
        AfterValidator(_ordered_range),
    ]


def _one_or_many(value: Any) -> Any:
    """``crown_shape = "cone"`` or ``crown_shape = ["cone", "ellipsoid"]`` (drawn from)."""
    return (value,) if isinstance(value, str) else value


ShapeChoice = Annotated[tuple[CrownShape, ...], BeforeValidator(_one_or_many), Field(min_length=1)]


# ---------------------------------------------------------------------------------------------
# Cross-field problems: raised as one ValidationError carrying every problem, each with the
# location of the key it is about (pydantic prefixes the enclosing location).
# ---------------------------------------------------------------------------------------------
class _Problems:
    def __init__(self) -> None:
        self.items: list[InitErrorDetails] = []

    def add(self, loc: tuple[str | int, ...], message: str, value: Any = None) -> None:
        self.items.append(
            InitErrorDetails(
                type=PydanticCustomError("scenario_value", "{message}", {"message": message}),
                loc=loc,
                input=value,
            )
        )

    def raise_if_any(self, title: str) -> None:
        if self.items:
            raise ValidationError.from_exception_data(title, self.items)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _fill(data: Any, key: str) -> bool:
    """``key`` is absent and can be derived from a valid (positive) ``height_m``; with an
    invalid height it stays unset, so the height's problem is reported once."""
    return (
        isinstance(data, dict)
        and key not in data
        and _is_number(data.get("height_m"))
        and data["height_m"] > 0
    )


def _is_point(value: Any) -> bool:
    return isinstance(value, list | tuple) and len(value) == 2 and all(map(_is_number, value))


# ---------------------------------------------------------------------------------------------
# [flight], [route], [vehicle] ([sim] is built from SimParams, below)
# ---------------------------------------------------------------------------------------------
class Flight(_Model):
    speed_kt: between(0, SPEED_MAX_KT, lo_open=True) = SPEED_KT  # type: ignore[valid-type]
    clearance_ft: between(0, CLEARANCE_MAX_FT, lo_open=True) = CLEARANCE_FT  # type: ignore[valid-type]
    # [north, east]; resolved to the first waypoint by Scenario when not given.
    start: Point = None  # type: ignore[assignment]
    heading_deg: Heading | None = None  # type: ignore[valid-type]  # None: along the first leg
    max_time_s: between(0, MAX_TIME_S, lo_open=True) | None = None  # type: ignore[valid-type]
    # The speed the flight starts at, in trim along the heading (0: a hover start).
    # None: the nominal speed_kt.
    start_speed_kt: between(0, SPEED_MAX_KT) | None = None  # type: ignore[valid-type]

    @property
    def speed_mps(self) -> float:
        return kt_to_mps(self.speed_kt)

    @property
    def start_speed_mps(self) -> float:
        return kt_to_mps(self.speed_kt if self.start_speed_kt is None else self.start_speed_kt)

    @property
    def clearance_m(self) -> float:
        return ft_to_m(self.clearance_ft)


class Route(_Model):
    waypoints: Annotated[tuple[Point, ...], Field(min_length=2, max_length=MAX_WAYPOINTS)]
    goal_radius_m: between(0, GOAL_RADIUS_MAX_M, lo_open=True) = GOAL_RADIUS_M  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _distinct(self) -> Route:
        problems = _Problems()
        for i in range(1, len(self.waypoints)):
            a, b = self.waypoints[i - 1], self.waypoints[i]
            if math.hypot(b[0] - a[0], b[1] - a[1]) <= GEOMETRY_EPS_M:
                problems.add(
                    ("waypoints", i), f"waypoint {i} repeats waypoint {i - 1} (a leg of length 0)"
                )
        problems.raise_if_any("Route")
        return self

    def length_m(self) -> float:
        return sum(
            math.hypot(b[0] - a[0], b[1] - a[1])
            for a, b in zip(self.waypoints[:-1], self.waypoints[1:], strict=True)
        )


class Vehicle(_Model):
    # "generic": the project's 6-DOF model (vehicle/model.py); "jsbsim": JSBSim's AH-1S
    # (vehicle/jsbsim_plant.py, the optional extra noeflight[jsbsim]).
    model: Literal["generic", "jsbsim"] = "generic"
    # JSBSim's own AFCS as the SCAS (pitch and roll channels); only with model = "jsbsim".
    jsbsim_scas: bool = False

    @model_validator(mode="after")
    def _plant_available(self) -> Vehicle:
        problems = _Problems()
        if self.model == "jsbsim" and importlib.util.find_spec("jsbsim") is None:
            problems.add(
                ("model",),
                'needs the optional JSBSim plant: pip install "noeflight[jsbsim]"',
            )
        if self.jsbsim_scas and self.model != "jsbsim":
            problems.add(("jsbsim_scas",), 'applies only with vehicle.model = "jsbsim"')
        problems.raise_if_any("Vehicle")
        return self


# ---------------------------------------------------------------------------------------------
# [terrain]: one model per kind, so a key of another kind is refused as an unknown key
# ---------------------------------------------------------------------------------------------
Elevation = between(*ELEVATION_RANGE_M)
CrsCoord = between(-CRS_COORD_MAX, CRS_COORD_MAX)
Posting = between(*PRIOR_POSTING_RANGE_M)


class FlatTerrain(_Model):
    kind: Literal["flat"]
    elevation_m: Elevation = 0.0  # type: ignore[valid-type]
    prior_posting_m: Posting = PRIOR_POSTING_M  # type: ignore[valid-type]


class HillsTerrain(_Model):
    kind: Literal["hills"]
    elevation_m: Elevation = 0.0  # type: ignore[valid-type]  # the datum the hills stand on
    amplitude_m: between(0, HILLS_AMPLITUDE_MAX_M) = HILLS_AMPLITUDE_M  # type: ignore[valid-type]
    wavelength_m: between(*HILLS_WAVELENGTH_RANGE_M) = HILLS_WAVELENGTH_M  # type: ignore[valid-type]
    prior_posting_m: Posting = PRIOR_POSTING_M  # type: ignore[valid-type]


class DemTerrain(_Model):
    kind: Literal["dem"]
    # Relative to the scenario file; stored resolved (absolute), so a dumped scenario loads
    # back to the same file from anywhere.
    path: Text
    # [lat, lon] or [x, y] in the file's CRS (not metres of W: no world bound); None: its centre
    origin: tuple[CrsCoord, CrsCoord] | None = None  # type: ignore[valid-type]
    prior_posting_m: Posting = PRIOR_POSTING_M  # type: ignore[valid-type]

    @field_validator("path")
    @classmethod
    def _exists(cls, value: str, info: ValidationInfo) -> str:
        if not value:
            raise PydanticCustomError("scenario_value", "must name a file")
        base = Path((info.context or {}).get("base_dir") or ".")
        path = Path(value).expanduser()
        if not path.is_absolute():
            path = base / path
        if not path.is_file():
            raise PydanticCustomError("scenario_value", "no such file: {path}", {"path": str(path)})
        return str(path.resolve())


Terrain = Annotated[FlatTerrain | HillsTerrain | DemTerrain, Discriminator("kind")]
TERRAIN_KINDS = ("flat", "hills", "dem")


# ---------------------------------------------------------------------------------------------
# Hand-placed objects: [[tree]], [[house]], [[pole]], [[wire]]
# ---------------------------------------------------------------------------------------------
TreeHeight = between(MIN_SIZE_M, TREE_HEIGHT_MAX_M)
CrownRadius = between(MIN_SIZE_M, TREE_CROWN_RADIUS_MAX_M)
TrunkRadius = between(MIN_SIZE_M, TREE_TRUNK_RADIUS_MAX_M)
HouseHeight = between(MIN_SIZE_M, HOUSE_HEIGHT_MAX_M)
PoleHeight = between(MIN_SIZE_M, POLE_HEIGHT_MAX_M)
PoleRadius = between(MIN_SIZE_M, POLE_RADIUS_MAX_M)


class Tree(_Model):
    at: Point
    height_m: TreeHeight  # type: ignore[valid-type]  # top of the crown above the ground
    crown_radius_m: CrownRadius  # type: ignore[valid-type]
    trunk_radius_m: TrunkRadius = TRUNK_RADIUS_M  # type: ignore[valid-type]
    crown_shape: CrownShape = "ellipsoid"
    # Bottom of the crown above the ground; resolved to CROWN_BASE_FRACTION * height_m.
    # 0 (no trunk) or at least MIN_SIZE_M (a trunk of a few ulps has no axis).
    crown_base_m: between(0, TREE_HEIGHT_MAX_M) = None  # type: ignore[assignment,valid-type]

    @model_validator(mode="before")
    @classmethod
    def _default_crown_base(cls, data: Any) -> Any:
        if _fill(data, "crown_base_m"):
            data = {**data, "crown_base_m": CROWN_BASE_FRACTION * data["height_m"]}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> Tree:
        problems = _Problems()
        if 0 < self.crown_base_m < MIN_SIZE_M:
            problems.add(
                ("crown_base_m",),
                f"must be 0 (no trunk) or at least {MIN_SIZE_M:g} m (got {self.crown_base_m:g})",
                self.crown_base_m,
            )
        if self.crown_base_m >= self.height_m:
            problems.add(
                ("crown_base_m",),
                f"must be below height_m = {self.height_m:g} (got {self.crown_base_m:g})",
                self.crown_base_m,
            )
        if self.trunk_radius_m >= self.crown_radius_m:
            problems.add(
                ("trunk_radius_m",),
                f"must be smaller than crown_radius_m = {self.crown_radius_m:g} "
                f"(got {self.trunk_radius_m:g})",
                self.trunk_radius_m,
            )
        problems.raise_if_any("Tree")
        return self


class House(_Model):
    at: Point  # centre of the footprint
    size_m: tuple[Size, Size]  # type: ignore[valid-type]  # [length, width]
    height_m: HouseHeight  # type: ignore[valid-type]  # ridge height above the ground
    heading_deg: Heading = 0.0  # type: ignore[valid-type]  # of the length axis, from north
    # Eave height above the ground; resolved to EAVE_FRACTION * height_m.
    eave_height_m: HouseHeight = None  # type: ignore[assignment,valid-type]

    @model_validator(mode="before")
    @classmethod
    def _default_eaves(cls, data: Any) -> Any:
        if _fill(data, "eave_height_m"):
            data = {**data, "eave_height_m": EAVE_FRACTION * data["height_m"]}
        return data

    @model_validator(mode="after")
    def _consistent(self) -> House:
        problems = _Problems()
        if self.eave_height_m >= self.height_m:
            problems.add(
                ("eave_height_m",),
                f"must be below height_m = {self.height_m:g} (got {self.eave_height_m:g})",
                self.eave_height_m,
            )
        problems.raise_if_any("House")
        return self


class Pole(_Model):
    at: Point
    height_m: PoleHeight  # type: ignore[valid-type]
    radius_m: PoleRadius = POLE_RADIUS_M  # type: ignore[valid-type]


def _segment_with_length(model: Any, what: str) -> Any:
    """A ``from`` - ``to`` segment (a wire, a gate) must have a length."""
    problems = _Problems()
    a, b = model.from_, model.to
    if math.hypot(b[0] - a[0], b[1] - a[1]) <= GEOMETRY_EPS_M:
        problems.add(("to",), f"must differ from `from` (a {what} of length 0)", b)
    problems.raise_if_any(what.capitalize())
    return model


class Wire(_Model):
    from_: Point = Field(alias="from")  # `from` is a Python keyword
    to: Point
    height_m: between(MIN_SIZE_M, WIRE_HEIGHT_MAX_M)  # type: ignore[valid-type]  # at each end
    radius_m: between(MIN_SIZE_M, WIRE_RADIUS_MAX_M) = WIRE_RADIUS_M  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _not_degenerate(self) -> Wire:
        return _segment_with_length(self, "wire")


# ---------------------------------------------------------------------------------------------
# [[region]]: random placement in a polygon, one model per kind
# ---------------------------------------------------------------------------------------------
def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _on_segment(p: Point, a: Point, b: Point) -> bool:
    """p, known to be collinear with a-b, lies within the segment's bounding box."""
    return (
        min(a[0], b[0]) - GEOMETRY_EPS_M <= p[0] <= max(a[0], b[0]) + GEOMETRY_EPS_M
        and min(a[1], b[1]) - GEOMETRY_EPS_M <= p[1] <= max(a[1], b[1]) + GEOMETRY_EPS_M
    )


def segments_intersect(a: Point, b: Point, c: Point, d: Point) -> bool:
    """Closed segments a-b and c-d share at least one point (touching counts)."""
    d1, d2 = _cross(c, d, a), _cross(c, d, b)
    d3, d4 = _cross(a, b, c), _cross(a, b, d)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    eps = GEOMETRY_EPS_M**2
    return (
        (abs(d1) <= eps and _on_segment(a, c, d))
        or (abs(d2) <= eps and _on_segment(b, c, d))
        or (abs(d3) <= eps and _on_segment(c, a, b))
        or (abs(d4) <= eps and _on_segment(d, a, b))
    )


def polygon_area_m2(polygon: Iterable[Point]) -> float:
    """Signed area by the shoelace formula (positive when the vertices turn north -> east)."""
    pts = list(polygon)
    return 0.5 * sum(
        pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
        for i in range(len(pts))
    )


def polygon_problem(polygon: tuple[Point, ...]) -> str | None:
    """Why ``polygon`` is not a simple polygon of positive area, or None when it is."""
    n = len(polygon)
    edges = [(polygon[i], polygon[(i + 1) % n]) for i in range(n)]
    for i, (a, b) in enumerate(edges):
        if math.hypot(b[0] - a[0], b[1] - a[1]) <= GEOMETRY_EPS_M:
            j = (i + 1) % n
            what = "repeats the first vertex" if j == 0 else f"repeats vertex {i}"
            return f"vertex {j} {what} (list each corner once; the polygon closes itself)"
    for i in range(n):
        for j in range(i + 1, n):
            (a, b), (c, d) = edges[i], edges[j]
            adjacent = j == i + 1 or (i == 0 and j == n - 1)
            if adjacent:
                # Adjacent edges share one vertex; they must not fold back along each other.
                shared, p, q = (b, a, d) if j == i + 1 else (a, b, c)
                collinear = abs(_cross(shared, p, q)) <= GEOMETRY_EPS_M**2
                same_way = (p[0] - shared[0]) * (q[0] - shared[0]) + (p[1] - shared[1]) * (
                    q[1] - shared[1]
                ) > 0
                if collinear and same_way and n > 3:
                    return f"edges {i} and {j} fold back onto each other"
            elif segments_intersect(a, b, c, d):
                return f"edges {i} and {j} cross (the polygon must not intersect itself)"
    if abs(polygon_area_m2(polygon)) <= GEOMETRY_EPS_M**2:
        return "has zero area"
    return None


class _Region(_Model):
    polygon: Annotated[tuple[Point, ...], Field(min_length=3, max_length=MAX_POLYGON_VERTICES)]
    count: between(0, REGION_COUNT_MAX, integer=True) | None = None  # type: ignore[valid-type]
    # objects per hectare (10 000 m^2); the count it gives is bounded as `count` is
    density_per_ha: between(0, DENSITY_MAX_PER_HA) | None = None  # type: ignore[valid-type]
    # centre to centre, between any two placed objects
    min_spacing_m: between(0, SPACING_MAX_M) = 0.0  # type: ignore[valid-type]

    @field_validator("polygon")
    @classmethod
    def _simple(cls, value: tuple[Point, ...]) -> tuple[Point, ...]:
        why = polygon_problem(value)
        if why is not None:
            raise PydanticCustomError("scenario_value", "{why}", {"why": why})
        return value

    @model_validator(mode="after")
    def _count_or_density(self) -> _Region:
        problems = _Problems()
        if (self.count is None) == (self.density_per_ha is None):
            where = ("count",) if self.count is not None else ()
            problems.add(where, "give exactly one of count and density_per_ha")
        elif self.density_per_ha is not None:
            implied = self.density_per_ha * self.area_ha
            if implied > REGION_COUNT_MAX:
                problems.add(
                    ("density_per_ha",),
                    f"{self.density_per_ha:g} per ha over {self.area_ha:.4g} ha is "
                    f"{implied:.4g} objects, more than the {REGION_COUNT_MAX} a region may hold",
                    self.density_per_ha,
                )
        self._check_ranges(problems)
        problems.raise_if_any("Region")
        return self

    def _check_ranges(self, problems: _Problems) -> None:
        """Cross-range checks of a kind (overridden)."""

    @property
    def area_m2(self) -> float:
        return abs(polygon_area_m2(self.polygon))

    @property
    def area_ha(self) -> float:
        return self.area_m2 / SQM_PER_HECTARE


class TreeRegion(_Region):
    kind: Literal["tree"]
    height_m: bounded_range(MIN_SIZE_M, TREE_HEIGHT_MAX_M)  # type: ignore[valid-type]
    crown_radius_m: bounded_range(MIN_SIZE_M, TREE_CROWN_RADIUS_MAX_M)  # type: ignore[valid-type]
    trunk_radius_m: bounded_range(MIN_SIZE_M, TREE_TRUNK_RADIUS_MAX_M) = (  # type: ignore[valid-type]
        TRUNK_RADIUS_M,
        TRUNK_RADIUS_M,
    )
    crown_shape: ShapeChoice = ("ellipsoid",)  # drawn uniformly from this list

    def _check_ranges(self, problems: _Problems) -> None:
        if self.trunk_radius_m[1] >= self.crown_radius_m[0]:
            problems.add(
                ("trunk_radius_m",),
                f"the largest trunk ({self.trunk_radius_m[1]:g}) must be smaller than the "
                f"smallest crown_radius_m ({self.crown_radius_m[0]:g})",
            )


class HouseRegion(_Region):
    kind: Literal["house"]
    height_m: bounded_range(MIN_SIZE_M, HOUSE_HEIGHT_MAX_M)  # type: ignore[valid-type]
    length_m: bounded_range(MIN_SIZE_M, HOUSE_SIZE_MAX_M)  # type: ignore[valid-type]
    width_m: bounded_range(MIN_SIZE_M, HOUSE_SIZE_MAX_M)  # type: ignore[valid-type]
    heading_deg: bounded_range(*HEADING_RANGE_DEG) = HOUSE_REGION_HEADING_DEG  # type: ignore[valid-type]


class PoleRegion(_Region):
    kind: Literal["pole"]
    height_m: bounded_range(MIN_SIZE_M, POLE_HEIGHT_MAX_M)  # type: ignore[valid-type]
    radius_m: bounded_range(MIN_SIZE_M, POLE_RADIUS_MAX_M) = (  # type: ignore[valid-type]
        POLE_RADIUS_M,
        POLE_RADIUS_M,
    )


Region = Annotated[TreeRegion | HouseRegion | PoleRegion, Discriminator("kind")]
REGION_KINDS = ("tree", "house", "pole")


# ---------------------------------------------------------------------------------------------
# [sensor], [database], [pilot], [guidance], [autopilot], [sim]: models built from the
# parameter dataclasses
# ---------------------------------------------------------------------------------------------
# Value checks by field name (pydantic Field constraints). A listed field gets exactly its
# constraints ({} = any value of its type). A field not listed gets the rule of its unit
# suffix (SUFFIX_CHECKS), so a field added to a dataclass is checked at once.
# tests/test_scenario_schema.py fails when a listed name is no longer a field.
SUFFIX_CHECKS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("_hz", {"ge": RATE_MIN_HZ, "le": BASE_RATE_RANGE_HZ[1]}),  # a rate (it divides the base)
    ("_mps2", {"ge": 0, "le": 50}),  # accelerations (5 g), speeds (~200 kt), angular rates,
    ("_mps", {"ge": 0, "le": 100}),  # lengths (the 700 m database and beyond) and times (ten
    ("_deg_s", {"ge": 0, "le": 360}),  # minutes) that are magnitudes (limits, margins,
    ("_rad_s", {"ge": 0, "le": 100}),  # windows, time constants); a signed quantity must be
    ("_m", {"ge": 0, "le": 1000}),  # listed with its own range (e.g. the sensor's mount)
    ("_s", {"ge": 0, "le": 600}),
)
SENSOR_CHECKS: dict[str, dict[str, Any]] = {
    "mount_forward_m": {"ge": -20, "le": 20},  # offsets in B: either sign, on the airframe
    "mount_right_m": {"ge": -20, "le": 20},
    "mount_down_m": {"ge": -20, "le": 20},
    # 512 x 512 = 262 144 rays a frame, 16 x the paper's 128 x 128; beyond, a frame costs
    # seconds of ray casting and the database fusion's memory grows as pixels^2
    "pixels": {"ge": 2, "le": 512},
    "fov_deg": {"ge": 1, "le": 170},
    # the 700 m database reaches 350 m from its centre; a longer range is cut there (and the
    # ray caster's float32 distances need a finite bound)
    "max_range_m": {"gt": 0, "le": 1000},
    "noise_m": {"ge": 0, "le": 100},
    "look_down_deg": {"gt": -90, "lt": 90},
}
# The inertial database keeps the paper's structure (an odd number of square subgrids, 2 m
# cells in the paper): a window of at most 1500 cells a side (2.25 M cells, ~45 MB with its
# layers), subgrids a shift step of 20-500 m.
DATABASE_CHECKS: dict[str, dict[str, Any]] = {
    "subgrids": {"ge": 3, "le": 15},
    "subgrid_m": {"ge": 20, "le": 500},
    "cell_m": {"ge": 0.5, "le": 10},
    "carve_back_m": {"ge": 0, "le": 1000},
    "carve_stride": {"ge": 1, "le": 64},
}
DATABASE_MAX_CELLS_PER_SIDE = 1500
PILOT_CHECKS: dict[str, dict[str, Any]] = {
    "decline_deviation_deg": {"gt": 0, "le": 180},
}
GUIDANCE_CHECKS: dict[str, dict[str, Any]] = {
    "reference_lookahead_s": {"gt": 0, "le": 60},
    "far_off_route_m": {"gt": 0, "le": 1000},
    "range_map_sector_deg": {"gt": 0, "le": 360},
    "range_map_step_deg": {"ge": 0.1, "le": 10},  # 3600 bearings at most
    "range_map_max_m": {"gt": 0, "le": 350},  # the database's half-size
    "obstacle_rise_m": {"gt": 0, "le": 100},
    "obstacle_rise_window_m": {"ge": 0, "le": 350},
    "safety_margin_m": {"ge": 0, "le": 50},
    "max_deviation_deg": {"gt": 0, "le": 180},
    "search_envelope_deg": {"gt": 0, "le": 180},
    "turning_point_margin_m": {"ge": 0, "le": 50},
    "turning_point_jump_m": {"gt": 0, "le": 350},
    "turning_point_room_widths": {"ge": 0, "le": 10},
    "turning_point_extend_m": {"ge": 0, "le": 350},
    "turning_point_match_m": {"ge": 0, "le": 350},
    "hover_turn_tolerance_deg": {"gt": 0, "lt": 180},
    "max_hover_turns": {"ge": 0, "le": 100},
    "steer_within_seen_steps": {"ge": 0, "le": 32},  # room kernel calls a cycle at most
    "profile_lookahead_s": {"gt": 0, "le": 60},
    "max_climb_rate_mps": {"gt": 0, "le": 20},
    "climb_speed_recovery_mps2": {"ge": 0, "le": 100},
    "max_descent_rate_mps": {"gt": 0, "le": 20},
    "stop_decel_mps2": {"gt": 0, "le": 20},
    "stop_reaction_s": {"ge": 0, "le": 10},
    "ground_track_min_speed_mps": {"ge": 0, "le": 10},
    # the safety layer: angles within the sensor's half field of view, a tilt
    "nose_margin_deg": {"ge": 0, "lt": 90},
    "yaw_check_deg": {"ge": 0, "le": 180},
    "min_tilt_deg": {"ge": 0, "lt": 90},
    # [guidance.params] is checked against the law's own Params even when absent (its
    # defaults must make a valid Params): _guidance_params
    "params": {"validate_default": True},
}
SIM_CHECKS: dict[str, dict[str, Any]] = {
    "base_rate_hz": {"ge": BASE_RATE_RANGE_HZ[0], "le": BASE_RATE_RANGE_HZ[1]},
}
AUTOPILOT_CHECKS: dict[str, dict[str, Any]] = {
    "tau_v_s": {"gt": 0, "le": 60},
    "k_r": {"gt": 0, "le": 100},
    "k_v": {"gt": 0, "le": 100},
    "a_min_mps2": {"ge": 0, "le": 50},
    "a_max_mps2": {"gt": 0, "le": 50},
    "phi_max_deg": {"gt": 0, "lt": 90},
    "descent_rate_max_mps": {"gt": 0, "le": 100},
    "descent_stop_fraction": {"gt": 0, "le": 1},
    "fast_omega_rad_s": {"gt": 0, "le": 100},
    "fast_zeta": {"gt": 0, "le": 10},
    "attitude_ref_omega_rad_s": {"gt": 0, "le": 100},
    "attitude_prefilter_tau_s": {"ge": 0, "le": 1},
    "yaw_accel_max_deg_s2": {"ge": 0, "le": 10000},
    "brake_reserve_mps2": {"ge": 0, "le": 10},
    "lag_speedup": {"ge": 1, "le": LAG_SPEEDUP_MAX},  # (control/params.py: its stability)
    "hover_turn_rate_deg_s": {"gt": 0, "le": 360},
    "max_heading_rate_deg_s": {"gt": 0, "le": 360},
}
# Fields whose value must be one of a fixed set of names.
CHOICES: dict[tuple[str, str], tuple[str, ...]] = {
    ("pilot", "response"): PILOT_RESPONSES,
    ("guidance", "reference_from"): ("route", "position"),
    ("sensor", "ray_caster"): RAY_CASTERS,
}

_STRICT = {float: StrictFloat, int: StrictInt, str: StrictStr, bool: StrictBool}


def _strict(tp: Any) -> Any:
    """The strict version of a dataclass field's type (recursing into tuples and unions)."""
    if tp in _STRICT:
        return _STRICT[tp]
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is tuple:
        return tuple[tuple(_strict(a) if a is not Ellipsis else a for a in args)]  # type: ignore[misc]
    if origin in (typing.Union, types.UnionType):
        return typing.Union[tuple(_strict(a) for a in args)]  # noqa: UP007
    return tp


def table_model(
    table: str,
    params_cls: type,
    checks: dict[str, dict[str, Any]],
    validators: dict[str, Any] | None = None,
) -> type[BaseModel]:
    """A strict, closed pydantic model with the fields, types and defaults of ``params_cls``."""
    hints = typing.get_type_hints(params_cls)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(params_cls):
        tp = _strict(hints[f.name])
        if f.name in checks:
            constraints = dict(checks[f.name])
        else:
            suffix_rules = (rule for suffix, rule in SUFFIX_CHECKS if f.name.endswith(suffix))
            constraints = dict(next(suffix_rules, {}))
        if (table, f.name) in CHOICES:
            tp = Literal[CHOICES[(table, f.name)]]  # type: ignore[valid-type]
        if f.default is not dataclasses.MISSING:
            info = Field(default=f.default, **constraints)
        elif f.default_factory is not dataclasses.MISSING:
            info = Field(default_factory=f.default_factory, **constraints)
        else:
            info = Field(**constraints)
        fields[f.name] = (tp, info)
    model = create_model(
        f"{table.capitalize()}Table",
        __config__=_CONFIG,
        __validators__=validators or {},
        **fields,
    )
    model.__doc__ = f"The [{table}] table: the fields of {params_cls.__name__}."
    return model


def _autopilot_consistent(self: Any) -> Any:
    problems = _Problems()
    if self.a_min_mps2 >= self.a_max_mps2:
        problems.add(
            ("a_min_mps2",),
            f"must be below a_max_mps2 = {self.a_max_mps2:g} (got {self.a_min_mps2:g})",
            self.a_min_mps2,
        )
    lo, hi = getattr(self, "blend_lo_mps", None), getattr(self, "blend_hi_mps", None)
    if lo is not None and hi is not None and lo >= hi:
        problems.add(("blend_lo_mps",), f"must be below blend_hi_mps = {hi:g} (got {lo:g})", lo)
    problems.raise_if_any("Autopilot")
    return self


def _database_consistent(self: Any) -> Any:
    problems = _Problems()
    if self.subgrids % 2 == 0:
        why = f"must be odd, so that one subgrid is the centre (got {self.subgrids})"
        problems.add(("subgrids",), why, self.subgrids)
    per_side = self.subgrids * self.subgrid_m / self.cell_m
    if per_side > DATABASE_MAX_CELLS_PER_SIDE:
        problems.add(
            ("cell_m",),
            f"{self.subgrids} x {self.subgrid_m:g} m in {self.cell_m:g} m cells is "
            f"{per_side:.0f} cells a side, more than {DATABASE_MAX_CELLS_PER_SIDE}",
            self.cell_m,
        )
    if abs(self.subgrid_m / self.cell_m - round(self.subgrid_m / self.cell_m)) > 1e-9:
        problems.add(("cell_m",), f"must divide subgrid_m = {self.subgrid_m:g}", self.cell_m)
    problems.raise_if_any("Database")
    return self


def _guidance_law(cls: Any, value: str) -> str:
    """``guidance.law``: a built-in law's name, or the import path of a user's law class
    (imported here, so ``noe check`` says when it does not import or is not a law)."""
    if value not in KNOWN_LAWS:
        try:
            plugin_law(value)
        except LawError as exc:
            raise PydanticCustomError("scenario_value", "{why}", {"why": str(exc)}) from None
    return value


_LAW_TABLES: dict[type, type[BaseModel]] = {}  # a law's Params -> its [guidance.params] model


def _guidance_params(cls: Any, value: Any, info: ValidationInfo) -> Any:
    """``[guidance.params]``: validated by the law's own ``Params`` dataclass (its fields,
    types and defaults, strict and closed like every table; the unit-suffix ranges of
    SUFFIX_CHECKS; then its own ``__post_init__``). Stored as that dataclass's instance."""
    law = info.data.get("law")
    if law is None:  # the law was refused: its own line says why
        return None
    own = law_params_class(law)
    if own is not None and isinstance(value, own):
        return value  # built in Python
    if value is not None and not isinstance(value, dict):
        raise PydanticKnownError("dict_type")
    if own is None:
        problems = _Problems()
        for key in value or {}:
            problems.add((key,), f"unknown key: the law {law!r} has no parameters of its own")
        problems.raise_if_any("GuidanceParams")
        return None
    if own not in _LAW_TABLES:
        _LAW_TABLES[own] = table_model("params", own, {})
    table = _LAW_TABLES[own].model_validate(value or {})
    try:
        return own(**{key: getattr(table, key) for key in type(table).model_fields})
    except (TypeError, ValueError) as exc:
        raise PydanticCustomError("scenario_value", "{why}", {"why": str(exc)}) from None


SensorTable = table_model("sensor", SensorParams, SENSOR_CHECKS)
GuidanceTable = table_model(
    "guidance",
    GuidanceParams,
    GUIDANCE_CHECKS,
    validators={
        "_law": field_validator("law")(_guidance_law),
        "_params": field_validator("params")(_guidance_params),
    },
)
PilotTable = table_model("pilot", PilotParams, PILOT_CHECKS)
DatabaseTable = table_model(
    "database",
    DatabaseParams,
    DATABASE_CHECKS,
    validators={"_consistent": model_validator(mode="after")(_database_consistent)},
)
AutopilotTable = table_model(
    "autopilot",
    AutopilotParams,
    AUTOPILOT_CHECKS,
    {"_consistent": model_validator(mode="after")(_autopilot_consistent)},
)
Sim = table_model("sim", SimParams, SIM_CHECKS)


# ---------------------------------------------------------------------------------------------
# [[sensor]]: the sensor suite (sensing/suite.py), one table per sensor, its kind first
# ---------------------------------------------------------------------------------------------
# A [sensor] table (one ideal sensor, as before) or a [[sensor]] list: every entry checked as
# [sensor] is, plus the keys of its kind (the dataclasses of sensing.params).
SUITE_SENSOR_CHECKS: dict[str, dict[str, Any]] = {
    **SENSOR_CHECKS,
    "name": {"max_length": NAME_MAX_CHARS},
    "latency_s": {"ge": 0, "le": 10},
    "feature_density": {"gt": 0, "le": 1},
    "ground_feature_range_m": {"gt": 0, "le": 1000},
    "wire_feature_frac": {"ge": 0, "le": 1},
    "disparity_sigma_px": {"gt": 0, "le": 20},
    "baseline_s": {"gt": 0, "le": 10},
    "min_baseline_m": {"ge": 0, "le": 100},
    "max_rel_sigma": {"gt": 0, "le": 1},
    "max_duty": {"ge": 0, "le": 1},
    "budget_at_start": {"ge": 0, "le": 10},
    "aim_lookahead_s": {"gt": 0, "le": 60},
}
FUSION_CHECKS: dict[str, dict[str, Any]] = {
    "confirm_returns": {"ge": 1, "le": 50},
    "carve_sigmas": {"ge": 0, "le": 10},
    "height_sigmas": {"ge": 0, "le": 10},
}


def _sensor_entry(kind: str) -> type[BaseModel]:
    """The [[sensor]] table of ``kind``: its dataclass's fields, ``kind`` required."""
    base = table_model("sensor", SENSOR_PARAMS_OF_KIND[kind], SUITE_SENSOR_CHECKS)
    model = create_model(
        f"{kind.capitalize()}SensorTable",
        __base__=base,
        kind=(Literal[kind], Field()),  # type: ignore[valid-type]
    )
    model.__doc__ = f"A [[sensor]] table of kind {kind!r}."
    return model


IdealSensorTable = _sensor_entry("ideal")
PassiveSensorTable = _sensor_entry("passive")
LaserSensorTable = _sensor_entry("laser")
SensorEntry = Annotated[
    IdealSensorTable | PassiveSensorTable | LaserSensorTable,  # type: ignore[valid-type]
    Discriminator("kind"),
]
FusionTable = table_model("fusion", FusionParams, FUSION_CHECKS)
SensorSuite = Annotated[tuple[SensorEntry, ...], Field(min_length=1)]
_SUITE = TypeAdapter(SensorSuite)


def _one_or_suite(value: Any, _handler: Any) -> Any:
    """A [sensor] table (a dict) is the one ideal sensor; a [[sensor]] list is a suite. Each
    form is validated alone (not as a union, whose errors would name both forms), so that an
    error names ``sensor.KEY`` or ``sensor[i].KEY``."""
    if isinstance(value, list | tuple):
        return _SUITE.validate_python(value)
    if isinstance(value, SensorTable):
        return value
    return SensorTable.model_validate(value)


SensorField = Annotated[
    SensorTable | SensorSuite,  # type: ignore[valid-type]
    WrapValidator(_one_or_suite),
]


# ---------------------------------------------------------------------------------------------
# [[gate]]: named segments whose crossings summary.json lists (sim/gates.py)
# ---------------------------------------------------------------------------------------------
class Gate(_Model):
    name: Annotated[StrictStr, Field(min_length=1, max_length=NAME_MAX_CHARS)]
    from_: Point = Field(alias="from")  # [north, east]
    to: Point
    # the crossing is also judged "above" when the centre of gravity is more than this above
    # the ground there (e.g. over trees of that height); None: not judged
    above_m: between(0, GATE_ABOVE_MAX_M) | None = None  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _not_degenerate(self) -> Gate:
        return _segment_with_length(self, "gate")


# ---------------------------------------------------------------------------------------------
# [variation]: the scenario as a family, drawn from its seed (scenario/variation.py)
# ---------------------------------------------------------------------------------------------
class Variation(_Model):
    """Each flight draws its own version of the scene from ``seed`` (docs/scenarios.md)."""

    # every hand-placed tree, house, pole and wire moved by an offset drawn uniformly in the
    # disc of this radius (m); a wire's end on a pole moves with the pole
    object_shift_m: between(0, VARIATION_SHIFT_MAX_M) = 0.0  # type: ignore[valid-type]
    # and scaled (every length of it) by a factor drawn uniformly in this range
    size_scale: bounded_range(*VARIATION_SCALE_RANGE) = (1.0, 1.0)  # type: ignore[valid-type]
    # the start moved by an offset drawn uniformly in the disc of this radius (m)
    start_shift_m: between(0, VARIATION_SHIFT_MAX_M) = 0.0  # type: ignore[valid-type]
    # the start heading turned by an angle drawn uniformly in [-this, this] (deg)
    heading_deg: between(0, 180) = 0.0  # type: ignore[valid-type]
    # the nominal speed (and flight.start_speed_kt) scaled by a factor drawn in this range
    speed_scale: bounded_range(*VARIATION_SCALE_RANGE) = (1.0, 1.0)  # type: ignore[valid-type]


# ---------------------------------------------------------------------------------------------
# The scenario
# ---------------------------------------------------------------------------------------------
class Scenario(_Model):
    """One validated scenario file. See docs/scenarios.md for every key."""

    name: Annotated[StrictStr, Field(min_length=1, max_length=NAME_MAX_CHARS)]
    description: Text = ""
    seed: between(0, SEED_MAX, integer=True) = 0  # type: ignore[valid-type]  # all random draws
    flight: Flight = Flight()
    route: Route
    terrain: Terrain = FlatTerrain(kind="flat")
    tree: tuple[Tree, ...] = ()
    house: tuple[House, ...] = ()
    pole: tuple[Pole, ...] = ()
    wire: tuple[Wire, ...] = ()
    region: tuple[Region, ...] = ()
    variation: Variation | None = None
    gate: tuple[Gate, ...] = ()
    # [sensor]: the one ideal sensor; [[sensor]]: a suite (sensor_list)
    sensor: SensorField = SensorTable()  # type: ignore[valid-type]
    fusion: FusionTable | None = None  # type: ignore[valid-type]  # None: FusionParams()
    database: DatabaseTable = DatabaseTable()  # type: ignore[valid-type]
    pilot: PilotTable | None = None  # type: ignore[valid-type]  # None: no pilot
    guidance: GuidanceTable = GuidanceTable()  # type: ignore[valid-type]
    autopilot: AutopilotTable = AutopilotTable()  # type: ignore[valid-type]
    vehicle: Vehicle = Vehicle()
    sim: Sim = Sim()  # type: ignore[valid-type]

    # Where it came from, for error lines (not part of the scenario: equality ignores it).
    _source: str = PrivateAttr(default="<scenario>")

    @model_validator(mode="before")
    @classmethod
    def _resolve_defaults(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        data = dict(data)
        terrain = data.get("terrain")
        if isinstance(terrain, dict) and "kind" not in terrain:
            data["terrain"] = {"kind": "flat", **terrain}  # the default terrain is flat
        # flight.start defaults to the first waypoint (from a file's dict, or from models
        # passed in Python).
        flight, route = data.setdefault("flight", {}), data.get("route")
        waypoints = route.get("waypoints") if isinstance(route, dict) else None
        if isinstance(route, Route):
            waypoints = route.waypoints
        if isinstance(waypoints, list | tuple) and waypoints and _is_point(waypoints[0]):
            if isinstance(flight, dict) and "start" not in flight:
                data["flight"] = {**flight, "start": waypoints[0]}
            elif isinstance(flight, Flight) and flight.start is None:
                data["flight"] = flight.model_copy(update={"start": tuple(waypoints[0])})
        return data

    @model_validator(mode="after")
    def _rates_divide_base(self) -> Scenario:
        # DESIGN: the loop counts integer ticks of the base rate, so every rate divides it.
        problems = _Problems()
        base = self.sim.base_rate_hz
        for loc, hz in self.rates_hz().items():
            why = rate_problem(base, hz)
            if why is not None:
                problems.add(loc, why, hz)
        problems.raise_if_any("Scenario")
        return self

    @model_validator(mode="after")
    def _sensor_list_consistent(self) -> Scenario:
        # each sensor's latency is a whole number of base ticks (the loop counts ticks), and
        # the names that the pictures and the sensor log use are distinct
        problems = _Problems()
        if not isinstance(self.sensor, tuple):
            if self.fusion is not None:
                problems.add(("fusion",), "applies to a [[sensor]] list only (there is none)")
            problems.raise_if_any("Scenario")
            return self
        base = self.sim.base_rate_hz
        names: set[str] = set()
        for i, s in enumerate(self.sensor):
            ticks = s.latency_s * base
            if abs(ticks - round(ticks)) > 1e-6:
                problems.add(
                    ("sensor", i, "latency_s"),
                    f"{s.latency_s:g} s is not a whole number of base ticks "
                    f"(sim.base_rate_hz = {base:g} Hz)",
                    s.latency_s,
                )
            name = s.name or f"{s.kind}{i}"
            if name in names:
                problems.add(("sensor", i, "name"), f"{name!r} names an earlier sensor too")
            names.add(name)
        problems.raise_if_any("Scenario")
        return self

    @model_validator(mode="after")
    def _database_holds_the_range_map(self) -> Scenario:
        # the helicopter stays in the centre subgrid, up to half a subgrid off the window's
        # centre; the range map reaches range_map_max_m beyond it
        problems = _Problems()
        db = self.database
        half = db.subgrids * db.subgrid_m / 2.0
        need = self.guidance.range_map_max_m + db.subgrid_m / 2.0
        if half < need:
            problems.add(
                ("database", "subgrids"),
                f"a window of {2 * half:g} m does not hold guidance.range_map_max_m = "
                f"{self.guidance.range_map_max_m:g} m from anywhere in its centre subgrid "
                f"(needs a half-size of {need:g} m)",
                db.subgrids,
            )
        problems.raise_if_any("Scenario")
        return self

    @model_validator(mode="after")
    def _gate_names_unique(self) -> Scenario:
        problems = _Problems()
        seen: set[str] = set()
        for i, g in enumerate(self.gate):
            if g.name in seen:
                problems.add(("gate", i, "name"), f"{g.name!r} names an earlier gate too")
            seen.add(g.name)
        problems.raise_if_any("Scenario")
        return self

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.__dict__ == other.__dict__

    def __hash__(self) -> int:
        return hash(tuple(self.__dict__.values()))

    def rates_hz(self) -> dict[tuple[str, str], float]:
        """Every rate of the configuration that must divide ``sim.base_rate_hz``."""
        rates: dict[tuple[str, str], float] = {("sim", "log_rate_hz"): self.sim.log_rate_hz}
        tables = [(("guidance",), self.guidance), (("autopilot",), self.autopilot)]
        if isinstance(self.sensor, tuple):
            tables[:0] = [(("sensor", i), s) for i, s in enumerate(self.sensor)]
        else:
            tables[:0] = [(("sensor",), self.sensor)]
        for loc, table in tables:
            for key, value in table.model_dump().items():
                if key.endswith("_hz"):
                    rates[(*loc, key)] = value
        return rates

    @property
    def source(self) -> str:
        """The file (or built-in) this scenario was loaded from, as error lines name it."""
        return self._source

    def problem(self, location: str, message: str) -> str:
        """One error line ``FILE: LOCATION: message``, e.g. for ``ScenarioError([...])``."""
        return f"{self._source}: {location}: {message}"

    def sensor_params(self) -> SensorParams:
        """The [sensor] table's parameters; with a [[sensor]] list, the primary sensor's
        (``sensor_list``: the first that is not a laser), whose field of view the safety layer
        keeps the nose within."""
        if isinstance(self.sensor, tuple):
            suite = self.sensor_list()
            return next((p for p in suite if p.kind != "laser"), suite[0])
        return SensorParams(**self.sensor.model_dump())

    def sensor_list(self) -> tuple[SensorParams, ...] | None:
        """The [[sensor]] list as its kinds' dataclasses (sensing.params), names filled in
        (``"<kind><index>"`` where a table gives none); None for a [sensor] table."""
        if not isinstance(self.sensor, tuple):
            return None
        out = []
        for i, s in enumerate(self.sensor):
            d = s.model_dump()
            d["name"] = d["name"] or f"{d['kind']}{i}"
            out.append(SENSOR_PARAMS_OF_KIND[d["kind"]](**d))
        return tuple(out)

    def fusion_params(self) -> FusionParams:
        return FusionParams() if self.fusion is None else FusionParams(**self.fusion.model_dump())

    def pilot_params(self) -> PilotParams | None:
        return None if self.pilot is None else PilotParams(**self.pilot.model_dump())

    def database_params(self) -> DatabaseParams:
        return DatabaseParams(**self.database.model_dump())

    def guidance_params(self) -> GuidanceParams:
        own = self.guidance.params  # the law's Params instance, kept as it is
        return GuidanceParams(**self.guidance.model_dump(exclude={"params"}), params=own)

    def autopilot_params(self) -> AutopilotParams:
        return AutopilotParams(**self.autopilot.model_dump())

    def initial_heading_rad(self) -> float:
        """``flight.heading_deg`` in radians, or the first route leg's direction (from north)."""
        if self.flight.heading_deg is not None:
            return math.radians(self.flight.heading_deg)
        (n0, e0), (n1, e1) = self.route.waypoints[0], self.route.waypoints[1]
        return math.atan2(e1 - e0, n1 - n0)


# ---------------------------------------------------------------------------------------------
# The ranges, as docs/scenarios.md lists them (generated, so the page cannot drift)
# ---------------------------------------------------------------------------------------------
_TABLE_OF = {
    "FlatTerrain": "terrain (flat)",
    "HillsTerrain": "terrain (hills)",
    "DemTerrain": "terrain (dem)",
    "TreeRegion": "region (tree)",
    "HouseRegion": "region (house)",
    "PoleRegion": "region (pole)",
}


def _bound_text(node: dict[str, Any]) -> str | None:
    """``[lo, hi]`` / ``(lo, hi]`` of a JSON-schema number node, or None when it has none."""
    if node.get("type") not in ("number", "integer"):
        return None
    lo = node.get("minimum", node.get("exclusiveMinimum"))
    hi = node.get("maximum", node.get("exclusiveMaximum"))
    left = "(" if "exclusiveMinimum" in node else "["
    right = ")" if "exclusiveMaximum" in node else "]"

    def show(v: float | None, inf: str) -> str:
        return inf if v is None else (str(v) if isinstance(v, int) else f"{v:g}")

    return f"{left}{show(lo, '-inf')}, {show(hi, 'inf')}{right}"


def number_ranges() -> dict[str, str]:
    """Every number of the schema -> its range, e.g. ``"tree.height_m": "[0.001, 120]"``.

    Walks the JSON schema of ``Scenario`` (so the constraints shown are the ones enforced);
    elements of points and ranges are shown once (``tree.at[]``). An unbounded end shows as
    ``inf``; tests/test_scenario_schema.py requires none."""
    schema = Scenario.model_json_schema()
    defs = schema.get("$defs", {})
    out: dict[str, str] = {}

    def walk(node: dict[str, Any], where: str) -> None:
        if "$ref" in node:
            name = node["$ref"].rsplit("/", 1)[-1]
            walk(defs[name], _TABLE_OF.get(name, where))
            return
        for alt in node.get("anyOf", []) + node.get("oneOf", []):
            walk(alt, where)
        if "properties" in node:
            for key, sub in node["properties"].items():
                walk(sub, f"{where}.{key}" if where else key)
        for sub in node.get("prefixItems", []):
            walk(sub, f"{where}[]")
        if isinstance(node.get("items"), dict):
            walk(node["items"], f"{where}[]")
        text = _bound_text(node)
        if text is not None:
            out.setdefault(where, text)

    for key, sub in schema["properties"].items():
        if "$ref" in sub and "items" not in sub:
            name = sub["$ref"].rsplit("/", 1)[-1]
            walk(defs[name], _TABLE_OF.get(name, key))
        elif "items" in sub or "anyOf" in sub:
            target = sub.get("items", sub)
            for alt in target.get("anyOf", []) + target.get("oneOf", []) or [target]:
                if "$ref" in alt:
                    name = alt["$ref"].rsplit("/", 1)[-1]
                    walk(defs[name], _TABLE_OF.get(name, key))
                else:
                    walk(alt, key)
        else:
            walk(sub, key)
    return out


def ranges_markdown() -> str:
    """The "Ranges" table of docs/scenarios.md."""
    rows = [f"| `{key}` | {text} |" for key, text in number_ranges().items()]
    return "\n".join(["| key | range |", "| --- | --- |", *rows])
