"""The three seams of the closed loop: ``GuidanceLaw``, ``Plant`` and ``RangeSensor``.

The loop (``noeflight.sim.loop``) names only these: whatever has the methods below plugs in
without the loop knowing its class. They are ``typing.Protocol`` s (structural: nothing needs
to inherit from them) and ``runtime_checkable``, so ``isinstance(obj, GuidanceLaw)`` checks
that the methods and attributes are there (not their signatures).

In the order of a base tick (Fig. 1 and Fig. 2, left to right):

- ``RangeSensor`` (Sec. III.B): at each sensor tick the loop calls ``scan(p_W, R_WB)``, or with
  the sensor pipeline ``scan_start(p_W, R_WB)`` and, one sensor period later, ``finish()`` on
  what it returned. Either gives a ``noeflight.sensing.rangefinder.RangeFrame``: the loop
  fuses its ``points_W`` into the inertial database, carves free space from its ``origin_W``
  and keeps its ``ranges`` for snapshots. ``settle()`` waits for a frame still being cast.
  Built in: ``sensing.rangefinder.RangeSensor`` (the ray-cast range image) and
  ``sensing.true_map.TrueMapSensor`` (the gym's true map).
- ``GuidanceLaw`` (Sec. II.A, the first four blocks of Fig. 2): at each guidance cycle the
  loop calls ``update(p_W, v_W, psi_rad, database)`` and hands the returned
  ``noeflight.guidance.guidance.GuidanceOutput`` to the safety layer (``guidance.safety``),
  then to the autopilot; ``reset()`` forgets the law's memory. Built in: the laws of
  ``guidance.params.KNOWN_LAWS``; a user's own law is named by import path
  (``guidance.law = "package.module:ClassName"``) and built as ``ClassName(setup)`` from a
  ``LawSetup`` (below).
- ``Plant`` (Sec. III.A): at each base tick the loop calls ``step(stick, dt)`` with the
  autopilot's stick ``[long, lat, coll, ped]`` and reads the state it returns (the layout of
  ``vehicle/state.py``); ``params`` is the model the autopilot inverts. Built in:
  ``vehicle.model.Helicopter`` and ``vehicle.jsbsim_plant.JSBSimPlant``
  (``vehicle.plant.start_plant`` picks one by ``vehicle.model``).

Inputs, as every built-in uses them: ``p_W`` (3,) and ``v_W`` (3,) north-east-down in metres
and m/s, ``psi_rad`` the heading from north, ``R_WB`` (3, 3) body to W; ``database`` the
inertial database (``sensing.database.InertialDatabase``: ``heights``, ``seen``, ``prior``,
``origin_ne``, ``cell_m``, ``height_at_point``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:
    import numpy as np

    from noeflight.control.params import AutopilotParams
    from noeflight.guidance.guidance import GuidanceOutput
    from noeflight.guidance.params import GuidanceParams, PilotParams
    from noeflight.sensing.rangefinder import RangeFrame
    from noeflight.vehicle.geometry import BodyShape
    from noeflight.vehicle.params import HelicopterParams


@runtime_checkable
class GuidanceLaw(Protocol):
    """A guidance law: one ``PathCommand`` (inside a ``GuidanceOutput``) per guidance cycle.

    The output's ``mode`` is a ``noeflight.guidance.modes.Mode``, one of the decision kinds of
    docs/spec/cli.md (``direct``, ``turn_left``, ``turn_right``, ``hover_turn``, ``contour``):
    it is the log's ``mode`` column. Its ``events`` are ``(kind, detail)`` pairs the loop adds
    to the flight's events (the built-in laws emit one at each change of mode). The safety
    layer limits the command afterwards, whatever the law: a user's law is as safe as the
    paper's.
    """

    def reset(self) -> None:
        """Forget the memory of earlier cycles (route progress, previous choices)."""

    def update(self, p_W: np.ndarray, v_W: np.ndarray, psi_rad: float, database) -> GuidanceOutput:
        """This cycle's command from the state and the inertial database."""


@runtime_checkable
class Plant(Protocol):
    """A helicopter the loop can fly: reset to a state, step with a stick held, read back."""

    params: HelicopterParams  # the model the autopilot inverts (vehicle/plant.py)

    def reset(self, x0) -> None:
        """Put the plant in state x0 (layout: state.py), actuators at x0's positions."""

    @property
    def x(self) -> np.ndarray:
        """The current state (a copy)."""

    def step(self, stick, dt: float) -> np.ndarray:
        """Advance dt seconds with the pilot's stick held; returns the new state."""

    def derivatives(self, x, stick) -> np.ndarray:
        """dx/dt at state x for stick (pure: the plant's own state is not changed)."""


@runtime_checkable
class PendingFrame(Protocol):
    """A range image being taken (``RangeSensor.scan_start``)."""

    def finish(self) -> RangeFrame:
        """Wait for the frame and return it (the frame ``scan`` would have given)."""


@runtime_checkable
class RangeSensor(Protocol):
    """A range sensor: one range image of the true world per sensor tick."""

    def scan(self, p_W: np.ndarray, R_WB: np.ndarray) -> RangeFrame:
        """The range image from the centre of gravity at ``p_W`` with attitude ``R_WB``."""

    def scan_start(self, p_W: np.ndarray, R_WB: np.ndarray) -> PendingFrame:
        """Start the frame of ``scan(p_W, R_WB)`` and return at once (the sensor pipeline);
        one frame at a time."""

    def settle(self) -> None:
        """Wait for a frame still being taken (a flight stopped between the two calls)."""


@dataclass(frozen=True)
class LawSetup:
    """What a user's guidance law is built from: ``ClassName(setup)``.

    ``params`` is the law's own parameter dataclass (the class attribute ``Params``), filled
    from the scenario's ``[guidance.params]`` table and validated against it when the file
    loads (unknown keys and wrong types refused as ``guidance.params.KEY``); None when the
    class declares no ``Params``. ``guidance`` holds the ``[guidance]`` table's shared keys
    (``rate_hz``, the range map's and the safe speed's parameters, ...), so a law can call the
    built-in blocks (``guidance.range_map.compute_range_map``, ``guidance.safe_speed``, ...)
    with the scenario's values.
    """

    params: Any  # an instance of the law's Params, or None
    guidance: GuidanceParams
    body: BodyShape  # the helicopter's shape (half_width_m, skid_below_cg_m, ...)
    route: tuple[tuple[float, float], ...]  # waypoints [north, east] (m)
    speed_mps: float  # the nominal speed (flight.speed_kt)
    clearance_m: float  # the nominal clearance of the skids (flight.clearance_ft)
    autopilot: AutopilotParams
    pilot: PilotParams | None = None  # the scenario's [pilot], or None


__all__ = ["GuidanceLaw", "LawSetup", "PendingFrame", "Plant", "RangeSensor"]
