"""Open-air flights of the autopilot (no obstacles, no avoidance): the autopilot's demonstration.

Every open-air flight is flown by the closed loop (``sim.loop``), the one loop ``noe fly``
flies, over flat empty ground at 0 m and with no range sensor: its guidance law hands the
autopilot a ``PathCommand`` at every slow-loop step, either the path feeder's along 3D
waypoints (``PathFeederLaw``, ``control/path_feeder.py``) or one from any function of (time,
state) (``fly_open_air``). The loop does not end the flight at the route's end: it lasts its
duration (the demonstration's closing hover is flown), unless the body touches the ground
(collided: the time history ends there) or the state diverges (``FloatingPointError``).

The time history is the loop's log (one row per slow-loop step, ``COLUMNS`` among its
columns) with the autopilot's inner commands (``recorder.AUTOPILOT_COLUMNS``); the flown
specific force ``af_*`` is the loop's, a central difference of the logged velocity.
``run_open_air_demo`` flies the demonstration path (from hover, 15 kt, 90-degree corners, a
10 m climb, back to hover) and writes it as ``openair.parquet`` with ``alt_err_m``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from noeflight.control.command import PathCommand
from noeflight.control.params import AutopilotParams
from noeflight.control.path_feeder import PathFeeder, PathFeederParams
from noeflight.frames import quat_to_euler
from noeflight.guidance.base import GuidanceOutput
from noeflight.guidance.modes import Mode
from noeflight.scenario.load import scenario_from_dict
from noeflight.sim.loop import flight_cycles, prepare
from noeflight.sim.metrics import cross_track
from noeflight.sim.outcome import Outcome
from noeflight.sim.recorder import AUTOPILOT_COLUMNS, STATE_COLUMNS
from noeflight.units import KT_TO_MPS
from noeflight.vehicle.model import Helicopter
from noeflight.vehicle.params import HelicopterParams, generic_helicopter
from noeflight.vehicle.plant import Plant, PlantStart, start_plant
from noeflight.vehicle.state import I_PE, I_PN, SL_Q
from noeflight.vehicle.trim import trim

# The demonstration path: [north, east, h up] in metres. From a hover at 10 m, 150 m legs
# joined by 90-degree corners; the second leg climbs 10 m; the flight ends in a hover over
# the start. The paper's nominal speed is 15 kt (Sec. IV).
DEMO_WAYPOINTS_NEH = (
    (0.0, 0.0, 10.0),
    (150.0, 0.0, 10.0),
    (150.0, 150.0, 20.0),
    (0.0, 150.0, 20.0),
    (0.0, 0.0, 20.0),
)
DEMO_SPEED_KT = 15.0
# 600 m at 7.7 m/s is 78 s; 22 s more to accelerate, round the corners and settle.
DEMO_DURATION_S = 100.0
# The route of a flight driven by commands alone (``fly_open_air`` without ``route_ne``):
# a leg this long from the start along its heading. The loop needs a route for its progress
# and cross-track figures; such a flight follows none, so its time history drops
# cross_track_m.
COMMAND_ROUTE_M = 1.0

# The columns every open-air time history has (the demonstration's openair.parquet adds
# cross_track_m and alt_err_m; the loop's other columns come too).
COLUMNS = (
    *STATE_COLUMNS,
    "ad_n_mps2",  # desired acceleration a_d (Eqs. 3-4)
    "ad_e_mps2",
    "ad_d_mps2",
    "af_n_mps2",  # flown specific force (plant acceleration minus gravity)
    "af_e_mps2",
    "af_d_mps2",
    "k_envelope",  # k of Eq. (9)
    *AUTOPILOT_COLUMNS,
    "path_end_n_m",
    "path_end_e_m",
    "h_cmd_m",  # -r_zd
    "speed_cmd_mps",  # V_d
)

CommandFn = Callable[[float, np.ndarray], PathCommand]


def _output(cmd: PathCommand) -> GuidanceOutput:
    """An open-air law's cycle as the loop takes it: the command flown straight, its path end
    as the reference point, no decisions (no events)."""
    return GuidanceOutput(
        command=cmd,
        mode=Mode.DIRECT,
        reference_ne=cmd.end_ne,
        path_end_ne=cmd.end_ne,
        safe_speed_mps=cmd.speed_mps,
        h_cmd_m=-cmd.r_zd_m,
        events=(),
    )


class PathFeederLaw:
    """Guidance law of the open-air demonstration: at every cycle the path feeder's command
    for the helicopter where it is (``control/path_feeder.py``: a carrot a few seconds
    ahead along the polyline, its height profile, the stop at its end)."""

    def __init__(self, feeder: PathFeeder) -> None:
        self.feeder = feeder

    def reset(self) -> None:
        self.feeder.reset()

    def update(self, p_W, v_W, psi_rad: float, database) -> GuidanceOutput:
        return _output(self.feeder.update(p_W, v_W))


class _DrivenLaw:
    """Guidance law whose command is set before each cycle by whoever drives the loop
    (``fly_open_air``: ``commands(t, x)`` at each ``GuidanceTick``)."""

    command: PathCommand

    def reset(self) -> None:
        pass

    def update(self, p_W, v_W, psi_rad: float, database) -> GuidanceOutput:
        return _output(self.command)


def hover_state(p_W=(0.0, 0.0, -10.0), heading_rad: float = 0.0, vehicle=None) -> np.ndarray:
    """The plant's trimmed hover at p_W (north-east-down)."""
    vehicle = vehicle if vehicle is not None else generic_helicopter()
    return trim(vehicle, 0.0, heading_rad, p_W=p_W).x


def distance_to_polyline(points_ne: np.ndarray, waypoints_ne: np.ndarray) -> np.ndarray:
    """Horizontal distance of each (N, 2) point to the nearest leg of the polyline: the
    loop's cross-track (``sim.metrics.cross_track``)."""
    pts = np.asarray(points_ne, dtype=float).reshape(-1, 2)
    return cross_track(pts[:, 0], pts[:, 1], np.asarray(waypoints_ne, dtype=float))


def _plant_start(x0: np.ndarray, plant: Plant | None, vehicle: HelicopterParams | None):
    """The plant reset to x0: ``plant``, or the generic model of ``vehicle``."""
    if plant is None:
        vehicle = vehicle if vehicle is not None else generic_helicopter()
        plant = Helicopter(vehicle)
    plant.reset(np.asarray(x0, dtype=float))
    return PlantStart(plant=plant, x0=plant.x, model=plant.params)


def _model_name(plant: Plant) -> str:
    return "generic" if isinstance(plant, Helicopter) else "jsbsim"


def _fly(
    start: PlantStart,
    law,
    duration_s: float,
    autopilot_params: AutopilotParams | None,
    route_ne,
    commands: CommandFn | None = None,
) -> dict[str, np.ndarray]:
    """Fly ``law`` from ``start`` for ``duration_s`` through the closed loop; the numeric
    columns of its log."""
    ap = autopilot_params if autopilot_params is not None else AutopilotParams()
    x0 = start.x0
    # the flight as a scenario: flat empty ground at 0 m, the route, the duration; the law
    # every slow-loop step, the log every slow-loop step, no safety layer (nothing to see)
    raw = {
        "name": "openair",
        "description": "open air: the autopilot fed a path over flat empty ground",
        "flight": {
            "speed_kt": DEMO_SPEED_KT,  # read by no open-air law: each sets its own speed
            "start": [float(x0[I_PN]), float(x0[I_PE])],
            "start_speed_kt": 0.0,
            "max_time_s": float(duration_s),
        },
        "route": {"waypoints": [[float(n), float(e)] for n, e in route_ne]},
        "guidance": {"rate_hz": ap.slow_rate_hz, "safety_layer": False},
        "autopilot": dataclasses.asdict(ap),
        "vehicle": {"model": _model_name(start.plant)},
        "sim": {"log_rate_hz": ap.slow_rate_hz, "sensor_pipeline": False},
    }
    setup = prepare(scenario_from_dict(raw, source="<openair>"), start=start, sensing=False)
    setup.guidance = law
    setup.end_at_goal, setup.log_autopilot = False, True
    cycles = flight_cycles(setup, sensor_pipeline=False)
    try:
        while True:
            tick = next(cycles)
            if commands is not None:
                law.command = commands(tick.t_s, tick.x)
    except StopIteration as end:
        result = end.value
    if result.summary["outcome"] == Outcome.DIVERGED.value:
        raise FloatingPointError(f"open-air flight diverged: {result.summary['outcome_message']}")
    log = result.log
    return {c: log.column(c).to_numpy() for c in log.column_names if c != "mode"}


def fly_open_air(
    x0: np.ndarray,
    commands: CommandFn,
    duration_s: float,
    autopilot_params: AutopilotParams | None = None,
    vehicle: HelicopterParams | None = None,
    plant: Plant | None = None,
    route_ne=None,
) -> dict[str, np.ndarray]:
    """Fly autopilot + plant from state x0 for duration_s through the closed loop;
    ``commands(t_s, x)`` gives the path command at every slow-loop step. Returns the time
    history (``COLUMNS`` among its columns).

    ``plant``: any Plant (vehicle/plant.py), reset to x0 here, its ``params`` the model the
    autopilot inverts; None: the generic model of ``vehicle``. ``route_ne``: the polyline
    (north, east) the commands follow, for the cross_track_m column; None: no route
    (``COMMAND_ROUTE_M``)."""
    start = _plant_start(x0, plant, vehicle)
    return _fly_commands(start, commands, duration_s, autopilot_params, route_ne)


def _fly_commands(
    start: PlantStart,
    commands: CommandFn,
    duration_s: float,
    autopilot_params: AutopilotParams | None = None,
    route_ne=None,
) -> dict[str, np.ndarray]:
    """``fly_open_air`` from a plant already in its start state."""
    if route_ne is not None:
        return _fly(start, _DrivenLaw(), duration_s, autopilot_params, route_ne, commands)
    psi = float(quat_to_euler(np.ascontiguousarray(start.x0[SL_Q]))[2])
    n0, e0 = float(start.x0[I_PN]), float(start.x0[I_PE])
    leg = ((n0, e0), (n0 + COMMAND_ROUTE_M * math.cos(psi), e0 + COMMAND_ROUTE_M * math.sin(psi)))
    log = _fly(start, _DrivenLaw(), duration_s, autopilot_params, leg, commands)
    del log["cross_track_m"]  # the distance from a route it does not follow
    return log


@dataclasses.dataclass(frozen=True)
class _VehicleChoice:
    """The scenario's [vehicle] table's keys, for a flight without a scenario."""

    model: str
    jsbsim_scas: bool = False


def _flat_ground(n, e) -> np.ndarray:
    """The open-air flights' ground: flat at 0 m (the loop's world, written into JSBSim)."""
    return np.zeros_like(np.asarray(n, dtype=float))


def _start(model: str, p_W, heading_rad: float, vehicle: HelicopterParams | None = None):
    """Plant ``model`` reset to its trimmed hover at p_W (the generic one with ``vehicle``'s
    parameters; JSBSim trimmed on itself over the flat ground)."""
    if model == "generic":
        return _plant_start(hover_state(p_W, heading_rad, vehicle), None, vehicle)
    start = start_plant(_VehicleChoice(model), 0.0, heading_rad, p_W, _flat_ground)
    return _plant_start(start.x0, start.plant, None)


def fly_demo(
    autopilot_params: AutopilotParams | None = None,
    vehicle: HelicopterParams | None = None,
    feeder_params: PathFeederParams | None = None,
    model: str = "generic",
) -> tuple[dict[str, np.ndarray], PathFeeder]:
    """The demonstration flight (DEMO_WAYPOINTS_NEH at DEMO_SPEED_KT from a hover) on the
    plant ``model`` ("generic", with ``vehicle``'s parameters, or "jsbsim": JSBSim's AH-1S),
    its law the path feeder (``PathFeederLaw``)."""
    ap_params = autopilot_params if autopilot_params is not None else AutopilotParams()
    wp = np.array(DEMO_WAYPOINTS_NEH)
    feeder = PathFeeder(
        wp,
        DEMO_SPEED_KT * KT_TO_MPS,
        feeder_params if feeder_params is not None else PathFeederParams(),
        period_s=1.0 / ap_params.slow_rate_hz,
    )
    leg = wp[1, :2] - wp[0, :2]
    p0 = (wp[0, 0], wp[0, 1], -wp[0, 2])
    start = _start(model, p0, math.atan2(leg[1], leg[0]), vehicle)
    log = _fly(start, PathFeederLaw(feeder), DEMO_DURATION_S, ap_params, wp[:, :2])
    log["alt_err_m"] = log["h_m"] - log["h_cmd_m"]
    return log, feeder


def fly_hover_turn(model: str = "generic", duration_s: float = 20.0) -> dict[str, np.ndarray]:
    """A 180 deg hover-turn at 10 m over (20, 30) on plant ``model``: the heading commanded
    to pi, approached at the autopilot's hover-turn rate; position held as the path feeder
    ends a route (speed towards the point = its distance / stop_time_s)."""
    p0 = (20.0, 30.0, -10.0)
    stop = PathFeederParams().stop_time_s

    def cmd(t, x):
        d = math.hypot(x[I_PN] - p0[0], x[I_PE] - p0[1])
        return PathCommand(
            end_ne=(p0[0], p0[1]), speed_mps=d / stop, gamma_rad=0.0, r_zd_m=p0[2],
            heading_rad=math.pi,
        )  # fmt: skip

    return _fly_commands(_start(model, p0, 0.0), cmd, duration_s)


def tracking_figures(model: str = "generic") -> dict[str, float]:
    """The open-air figures of plant ``model``: the demonstration path's cross-track RMS on
    the straight legs (> 40 m from a corner, past the first 40 m, above 5 m/s) and max, the
    largest altitude error, the largest bank, the hover error at the end; the 180 deg
    hover-turn's heading error after 20 s and its drift."""
    log, _ = fly_demo(model=model)
    n, e = log["north_m"], log["east_m"]
    wp = np.array(DEMO_WAYPOINTS_NEH)
    corners = wp[1:-1, :2]
    d_corner = np.min(np.hypot(n[:, None] - corners[:, 0], e[:, None] - corners[:, 1]), axis=1)
    flown = np.hypot(n - wp[0, 0], e - wp[0, 1]) > 40.0
    straight = (d_corner > 40.0) & (log["t_s"] > 5.0) & flown & (log["speed_mps"] > 5.0)
    xt = log["cross_track_m"]
    turn = fly_hover_turn(model)
    err = (np.radians(turn["psi_deg"][-1]) - math.pi + math.pi) % (2 * math.pi) - math.pi
    return {
        "cross_track_rms_straight_m": float(math.sqrt(np.mean(xt[straight] ** 2))),
        "cross_track_max_m": float(np.max(xt)),
        "alt_err_max_m": float(np.max(np.abs(log["alt_err_m"]))),
        "alt_err_rms_m": float(math.sqrt(np.mean(log["alt_err_m"] ** 2))),
        "max_bank_deg": float(np.max(np.abs(log["phi_deg"]))),
        "end_hover_error_m": float(math.hypot(n[-1] - wp[-1, 0], e[-1] - wp[-1, 1])),
        "hover_turn_heading_error_deg": float(abs(math.degrees(err))),
        "hover_turn_drift_m": float(
            np.max(np.hypot(turn["north_m"] - 20.0, turn["east_m"] - 30.0))
        ),
        "hover_turn_alt_err_max_m": float(np.max(np.abs(turn["h_m"] - 10.0))),
    }


def run_open_air_demo(out_dir: Path, model: str = "generic") -> Path:
    """Fly the demonstration path on plant ``model`` and write its time history to
    ``out_dir/openair.parquet`` (one row per slow-loop step; units in the column names).
    Returns the file's path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    log, _ = fly_demo(model=model)
    path = out_dir / "openair.parquet"
    pq.write_table(pa.table(log), path)
    return path
