"""Open-air flights of the autopilot alone (no obstacles, no guidance): the issue-2 demo.

``fly_open_air`` closes the loop autopilot + helicopter at the base rate, with the path
commands coming from any callable (the path feeder, or a fixed command for a hover-turn),
and returns the time history, one row per slow-loop step. ``run_open_air_demo`` flies the
demonstration path (from hover, 15 kt, 90-degree corners, a 10 m climb, back to hover) and
writes it as ``openair.parquet``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from noeflight.control.autopilot import Autopilot
from noeflight.control.command import PathCommand
from noeflight.control.params import AutopilotParams
from noeflight.control.path_feeder import PathFeeder, PathFeederParams
from noeflight.frames import quat_to_euler
from noeflight.sim.recorder import STATE_COLUMNS
from noeflight.units import KT_TO_MPS, RAD_TO_DEG
from noeflight.vehicle.model import BASE_DT_S, Helicopter, derivatives_compiled
from noeflight.vehicle.params import HelicopterParams, generic_helicopter, pack
from noeflight.vehicle.plant import Plant, start_plant
from noeflight.vehicle.state import (
    I_PD,
    I_PE,
    I_PN,
    I_VD,
    I_VE,
    I_VN,
    SL_OMEGA,
    SL_P,
    SL_Q,
    SL_V,
)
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

COLUMNS = (
    *STATE_COLUMNS,
    "ad_n_mps2",  # desired acceleration a_d (Eqs. 3-4)
    "ad_e_mps2",
    "ad_d_mps2",
    "af_n_mps2",  # flown specific force (plant acceleration minus gravity)
    "af_e_mps2",
    "af_d_mps2",
    "k_envelope",  # k of Eq. (9)
    "envelope_case",  # control.envelope.EnvelopeCase value
    "phi_cmd_deg",  # attitude command of the force inverse
    "theta_cmd_deg",
    "psi_cmd_deg",
    "coll_cmd",
    "wind_weight",  # force inverse: 0 heading frame, 1 wind frame
    "path_end_n_m",
    "path_end_e_m",
    "h_cmd_m",  # -r_zd
    "speed_cmd_mps",  # V_d
)


def hover_state(p_W=(0.0, 0.0, -10.0), heading_rad: float = 0.0, vehicle=None) -> np.ndarray:
    """The plant's trimmed hover at p_W (north-east-down)."""
    vehicle = vehicle if vehicle is not None else generic_helicopter()
    return trim(vehicle, 0.0, heading_rad, p_W=p_W).x


def fly_open_air(
    x0: np.ndarray,
    commands: Callable[[float, np.ndarray], PathCommand],
    duration_s: float,
    autopilot_params: AutopilotParams | None = None,
    vehicle: HelicopterParams | None = None,
    plant: Plant | None = None,
) -> dict[str, np.ndarray]:
    """Fly autopilot + plant from state x0 for duration_s; ``commands(t_s, x)`` is called at
    every slow-loop step. Returns the time history (columns ``COLUMNS``).

    ``plant``: any Plant (vehicle/plant.py), reset to x0 here, its ``params`` the model the
    autopilot inverts; None: the generic model of ``vehicle``. The flown specific force
    is the generic model's derivative, or a central difference of the plant's velocity."""
    if plant is not None:
        return _fly_plant(plant, x0, commands, duration_s, autopilot_params)
    vehicle = vehicle if vehicle is not None else generic_helicopter()
    ap = Autopilot(autopilot_params, vehicle, base_rate_hz=1.0 / BASE_DT_S)
    heli = Helicopter(vehicle)
    heli.reset(x0)
    ap.reset(heli.x)
    P = pack(vehicle)
    period = round(1.0 / (BASE_DT_S * ap.params.slow_rate_hz))
    n = int(round(duration_s / BASE_DT_S))
    rows = np.full((n // period + 1, len(COLUMNS)), np.nan)
    x = heli.x
    cmd = None
    g = vehicle.g_mps2
    j = 0
    for k in range(n + 1):
        if k % period == 0:
            t = k * BASE_DT_S
            cmd = commands(t, x)
        stick = ap.update(k, x, cmd)
        if k % period == 0:
            xd = derivatives_compiled(x, stick, P)
            e = quat_to_euler(np.ascontiguousarray(x[SL_Q]))
            ec = ap.attitude_cmd_rad
            v = x[SL_V]
            rows[j] = (
                t,
                x[I_PN],
                x[I_PE],
                -x[I_PD],
                math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2),
                v[0],
                v[1],
                v[2],
                e[0] * RAD_TO_DEG,
                e[1] * RAD_TO_DEG,
                e[2] * RAD_TO_DEG,
                *(x[SL_OMEGA] * RAD_TO_DEG),
                *stick,
                *ap.a_c_W,
                *ap.a_d_W,
                xd[I_VN],
                xd[I_VE],
                xd[I_VD] - g,
                ap.k,
                float(ap.envelope_case),
                ec[0] * RAD_TO_DEG,
                ec[1] * RAD_TO_DEG,
                ec[2] * RAD_TO_DEG,
                ap.collective_cmd,
                ap.wind_weight,
                cmd.end_ne[0],
                cmd.end_ne[1],
                -cmd.r_zd_m,
                cmd.speed_mps,
            )
            j += 1
        if k < n:
            x = heli.step(stick)
    rows = rows[:j]
    if not np.all(np.isfinite(x)):
        raise FloatingPointError("open-air flight diverged (non-finite state)")
    return {c: rows[:, i] for i, c in enumerate(COLUMNS)}


def _row(t, x, stick, ap, cmd, af) -> tuple:
    e = quat_to_euler(np.ascontiguousarray(x[SL_Q]))
    ec = ap.attitude_cmd_rad
    v = x[SL_V]
    return (
        t,
        x[I_PN],
        x[I_PE],
        -x[I_PD],
        math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2),
        v[0],
        v[1],
        v[2],
        e[0] * RAD_TO_DEG,
        e[1] * RAD_TO_DEG,
        e[2] * RAD_TO_DEG,
        *(x[SL_OMEGA] * RAD_TO_DEG),
        *stick,
        *ap.a_c_W,
        *ap.a_d_W,
        *af,
        ap.k,
        float(ap.envelope_case),
        ec[0] * RAD_TO_DEG,
        ec[1] * RAD_TO_DEG,
        ec[2] * RAD_TO_DEG,
        ap.collective_cmd,
        ap.wind_weight,
        cmd.end_ne[0],
        cmd.end_ne[1],
        -cmd.r_zd_m,
        cmd.speed_mps,
    )


def _fly_plant(plant, x0, commands, duration_s, autopilot_params) -> dict[str, np.ndarray]:
    """fly_open_air on any Plant: the flown specific force from the velocity by central
    differences over one base step either side of the row."""
    vehicle = plant.params
    ap = Autopilot(autopilot_params, vehicle, base_rate_hz=1.0 / BASE_DT_S)
    plant.reset(x0)
    x = plant.x
    ap.reset(x)
    period = round(1.0 / (BASE_DT_S * ap.params.slow_rate_hz))
    n = int(round(duration_s / BASE_DT_S))
    rows = np.full((n // period + 1, len(COLUMNS)), np.nan)
    g = vehicle.g_mps2
    cmd = None
    v_prev = x[SL_V].copy()
    pending = None  # (row index, velocity one step before)
    j = 0
    i_af = COLUMNS.index("af_n_mps2")
    for k in range(n + 1):
        if k % period == 0:
            cmd = commands(k * BASE_DT_S, x)
        stick = ap.update(k, x, cmd)
        if k % period == 0:
            rows[j] = _row(k * BASE_DT_S, x, stick, ap, cmd, (math.nan,) * 3)
            pending = (j, v_prev)
            j += 1
        v_prev = x[SL_V].copy()
        if k < n:
            x = plant.step(stick, BASE_DT_S)
            if pending is not None:
                af = (x[SL_V] - pending[1]) / (2.0 * BASE_DT_S)
                af[2] -= g
                rows[pending[0], i_af : i_af + 3] = af
                pending = None
    rows = rows[:j]
    if not np.all(np.isfinite(x)):
        raise FloatingPointError("open-air flight diverged (non-finite state)")
    return {c: rows[:, i] for i, c in enumerate(COLUMNS)}


def feeder_commands(feeder: PathFeeder) -> Callable[[float, np.ndarray], PathCommand]:
    def commands(t_s: float, x: np.ndarray) -> PathCommand:
        return feeder.update(x[SL_P], x[SL_V])

    return commands


@dataclass(frozen=True)
class _VehicleChoice:
    """The scenario's [vehicle] table's keys, for a flight without a scenario."""

    model: str
    jsbsim_scas: bool = False


def _flat_ground(n, e) -> np.ndarray:
    """The open-air demo's ground: flat at 0 m."""
    return np.zeros_like(np.asarray(n, dtype=float))


def distance_to_polyline(points_ne: np.ndarray, waypoints_ne: np.ndarray) -> np.ndarray:
    """Horizontal distance of each point to the nearest leg of the polyline (cross-track)."""
    pts = np.asarray(points_ne, float)
    wp = np.asarray(waypoints_ne, float)
    best = np.full(len(pts), np.inf)
    for a, b in zip(wp[:-1], wp[1:], strict=True):
        d = b - a
        f = np.clip(((pts - a) @ d) / (d @ d), 0.0, 1.0)
        q = a + f[:, None] * d
        best = np.minimum(best, np.hypot(*(pts - q).T))
    return best


def fly_demo(
    autopilot_params: AutopilotParams | None = None,
    vehicle: HelicopterParams | None = None,
    feeder_params: PathFeederParams | None = None,
    model: str = "generic",
) -> tuple[dict[str, np.ndarray], PathFeeder]:
    """The demonstration flight (DEMO_WAYPOINTS_NEH at DEMO_SPEED_KT from a hover) on the
    plant ``model`` ("generic", with ``vehicle``'s parameters, or "jsbsim": JSBSim's AH-1S
    over flat ground at 0 m)."""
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
    heading = math.atan2(leg[1], leg[0])
    if model == "generic":
        x0 = hover_state(p0, heading, vehicle)
        log = fly_open_air(x0, feeder_commands(feeder), DEMO_DURATION_S, ap_params, vehicle)
    else:
        start = start_plant(_VehicleChoice(model), 0.0, heading, p0, _flat_ground)
        log = fly_open_air(
            start.x0, feeder_commands(feeder), DEMO_DURATION_S, ap_params, plant=start.plant
        )
    pts = np.column_stack([log["north_m"], log["east_m"]])
    log["cross_track_m"] = distance_to_polyline(pts, wp[:, :2])
    log["alt_err_m"] = log["h_m"] - log["h_cmd_m"]
    return log, feeder


def _start(model: str, p_W, heading_rad: float):
    return start_plant(_VehicleChoice(model), 0.0, heading_rad, p_W, _flat_ground)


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

    if model == "generic":
        return fly_open_air(hover_state(p0, 0.0), cmd, duration_s)
    start = _start(model, p0, 0.0)
    return fly_open_air(start.x0, cmd, duration_s, plant=start.plant)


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
