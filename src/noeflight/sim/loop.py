"""The closed loop (Fig. 1 and Fig. 2 end to end): one function flies one scenario.

Order within a base tick, written once in ``_FlightLoop.run``:
sense (range image, Sec. III.B) -> map (inertial database: recentre, fuse, Sec. III.C) ->
guide (reference point, 2D range map, Fig. 3 path selection, Fig. 4 altitude profile) ->
slow loop (Eqs. 1-16, force inverse) -> fast loop (attitude law, kinematic inverse) ->
integrate (6-DOF helicopter, RK4) -> judge (collision against the true world, goal, envelope).

Every component runs on integer ticks of the base rate (``sim.rates``); time is ``k * dt``.
Randomness: the world draws from ``SeedSequence(seed)`` (so a saved scenario rebuilds the
same world for the report); the sensor noise from an independent stream of the same seed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

import noeflight
from noeflight.control.autopilot import Autopilot
from noeflight.control.command import PathCommand
from noeflight.frames import quat_to_dcm, quat_to_euler
from noeflight.guidance.guidance import make_guidance
from noeflight.scenario.load import dump_scenario
from noeflight.scenario.schema import Scenario
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.rangefinder import RangeSensor
from noeflight.sim.metrics import cross_track, summarise
from noeflight.sim.outcome import Outcome
from noeflight.sim.rates import RateSchedule
from noeflight.sim.recorder import Recorder
from noeflight.sim.result import Event, FlightResult, Snapshot
from noeflight.units import RAD_TO_DEG
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.model import Helicopter
from noeflight.vehicle.params import VEHICLE_MODELS
from noeflight.vehicle.state import SL_OMEGA, SL_P, SL_Q, SL_V
from noeflight.vehicle.trim import trim
from noeflight.world.build import build_world

# The sensor-noise stream: a spawn key far from the world's children (0, 1, ... one per
# region), so adding a region never changes the noise and the noise never moves a tree.
SENSOR_STREAM_KEY = 1 << 20
# Divergence: the attitude envelope beyond which the flight is stopped as "diverged"
# (the autopilot keeps |phi| <= phi_max; 80 deg means control is lost, not a manoeuvre).
DIVERGED_ATTITUDE_DEG = 80.0
DIVERGED_SPEED_MPS = 120.0
# Collision checks: at the log rate, and every base tick once the body is this close.
CLOSE_CLEARANCE_M = 3.0
# Default max_time_s when the scenario leaves it open: the route at the nominal speed,
# times this factor, plus a fixed allowance for hover-turns and climbs.
TIMEOUT_FACTOR = 2.5
TIMEOUT_ALLOWANCE_S = 60.0
# Progress callback cadence (simulated seconds).
PROGRESS_EVERY_S = 1.0

ProgressFn = Callable[[float, float, int], None]


@dataclass
class FlightSetup:
    """Everything one flight is built from (exposed for tests and benchmarks)."""

    scenario: Scenario
    world: object
    body: object
    helicopter: Helicopter
    sensor: RangeSensor
    database: InertialDatabase
    guidance: object
    autopilot: Autopilot
    schedule: RateSchedule
    x0: np.ndarray
    max_time_s: float


def default_max_time_s(scenario: Scenario) -> float:
    if scenario.flight.max_time_s is not None:
        return float(scenario.flight.max_time_s)
    route = np.asarray(scenario.route.waypoints, dtype=float)
    start = np.asarray(scenario.flight.start, dtype=float)
    length = float(np.linalg.norm(route[0] - start)) + scenario.route.length_m()
    return TIMEOUT_FACTOR * length / scenario.flight.speed_mps + TIMEOUT_ALLOWANCE_S


def prepare(scenario: Scenario, *, sensor_threads: int = 2) -> FlightSetup:
    """Build the world, the helicopter in trim at the start, the sensor, the database, the
    guidance and the autopilot for one flight."""
    world = build_world(scenario)
    vparams = VEHICLE_MODELS[scenario.vehicle.model]()
    body = body_shape(vparams)
    sp = scenario.sensor_params()
    gp = scenario.guidance_params()
    ap = scenario.autopilot_params()
    base_hz = float(scenario.sim.base_rate_hz)
    schedule = RateSchedule.build(
        base_hz,
        {
            "sensor": sp.rate_hz,
            "guidance": gp.rate_hz,
            "log": scenario.sim.log_rate_hz,
        },
    )
    # Start: at the flight's clearance above the true ground (skids at clearance_ft), in
    # steady level flight at the nominal speed along the initial heading.
    n0, e0 = (float(v) for v in scenario.flight.start)
    heading = scenario.initial_heading_rad()
    ground = float(world.ground_height(np.array([n0]), np.array([e0]))[0])
    h0 = ground + scenario.flight.clearance_m + body.skid_below_cg_m
    tr = trim(vparams, scenario.flight.speed_mps, heading_rad=heading, p_W=(n0, e0, -h0))
    helicopter = Helicopter(vparams)
    helicopter.reset(tr.x)
    sensor_rng = np.random.default_rng(
        np.random.SeedSequence(scenario.seed, spawn_key=(SENSOR_STREAM_KEY,))
    )
    sensor = RangeSensor(sp, world, sensor_rng, threads=sensor_threads)
    database = InertialDatabase(world.prior.height, (n0, e0))
    guidance = make_guidance(
        gp, body, scenario.route.waypoints, scenario.flight.speed_mps, scenario.flight.clearance_m
    )
    autopilot = Autopilot(ap, vparams, base_rate_hz=base_hz)
    autopilot.reset(tr.x, heading_rad=heading)
    return FlightSetup(
        scenario=scenario,
        world=world,
        body=body,
        helicopter=helicopter,
        sensor=sensor,
        database=database,
        guidance=guidance,
        autopilot=autopilot,
        schedule=schedule,
        x0=tr.x.copy(),
        max_time_s=default_max_time_s(scenario),
    )


def fly(
    scenario: Scenario,
    *,
    snapshots: Sequence[float] = (),
    progress: ProgressFn | None = None,
    sensor_threads: int = 2,
) -> FlightResult:
    """Fly one scenario to its end (reached, collided, timeout or diverged)."""
    wall0 = time.perf_counter()
    setup = prepare(scenario, sensor_threads=sensor_threads)
    return _FlightLoop(setup, snapshots, progress, wall0).run()


class _FlightLoop:
    def __init__(self, s: FlightSetup, snapshots, progress, wall0: float):
        self.s = s
        self.snap_times = sorted(float(t) for t in snapshots)
        self.progress = progress
        self.wall0 = wall0
        # timing of each stage (wall seconds), for the benchmark's breakdown
        self.timing = dict.fromkeys(
            ("sensing", "database", "guidance", "autopilot", "plant", "judge", "logging"), 0.0
        )

    def run(self) -> FlightResult:
        s = self.s
        sc = s.scenario
        sched = s.schedule
        dt = sched.dt
        world, body, heli, db = s.world, s.body, s.helicopter, s.database
        ap, guidance, sensor = s.autopilot, s.guidance, s.sensor
        goal = np.asarray(sc.route.waypoints[-1], dtype=float)
        goal_r2 = sc.route.goal_radius_m**2
        route_ne = np.asarray(sc.route.waypoints, dtype=float)
        n_ticks = int(math.ceil(s.max_time_s * sched.base_hz))
        log_period = sched.periods["log"]
        rec = Recorder(n_ticks // log_period + 2)
        events: list[Event] = []
        snapshots: list[Snapshot] = []
        snap_i = 0
        T = self.timing
        perf = time.perf_counter
        div_att = math.radians(DIVERGED_ATTITUDE_DEG)
        progress_every = max(1, int(round(PROGRESS_EVERY_S * sched.base_hz)))
        decisions = 0
        cmd: PathCommand | None = None
        gout = None
        frame = None
        min_clear = math.inf
        clear = math.inf
        outcome = Outcome.TIMEOUT
        message = Outcome.TIMEOUT.message
        k = 0
        x = heli.x
        while k <= n_ticks:
            t = k * dt
            p_W = x[SL_P]
            R_WB = quat_to_dcm(x[SL_Q])
            # -- sense and map (Sec. III.B, III.C)
            if sched.due("sensor", k):
                t0 = perf()
                for sh in db.recenter((p_W[0], p_W[1])):
                    events.append(Event(t, "database_shift", _shift_detail(sh)))
                t1 = perf()
                frame = sensor.scan(p_W, R_WB)
                t2 = perf()
                db.fuse(frame.points_W)
                t3 = perf()
                T["database"] += (t1 - t0) + (t3 - t2)
                T["sensing"] += t2 - t1
                while snap_i < len(self.snap_times) and self.snap_times[snap_i] <= t + 1e-9:
                    snapshots.append(
                        Snapshot(
                            t=t,
                            range_image=frame.ranges.copy(),
                            db_heights=np.array(db.heights, copy=True),
                            db_seen=np.array(db.seen, copy=True),
                            db_origin_ne=tuple(float(v) for v in db.origin_ne),
                            p_W=p_W.copy(),
                        )
                    )
                    snap_i += 1
            # -- guide (Sec. II.A, Fig. 2 first four blocks)
            if sched.due("guidance", k):
                t0 = perf()
                psi = float(quat_to_euler(x[SL_Q])[2])
                gout = guidance.update(p_W.copy(), x[SL_V].copy(), psi, db)
                cmd = gout.command
                for kind, detail in gout.events:
                    events.append(Event(t, kind, detail))
                    if kind != "pilot_alert":
                        decisions += 1
                T["guidance"] += perf() - t0
            # -- autopilot: slow loop, force inverse, fast loop (Sec. II.B)
            t0 = perf()
            stick = ap.update(k, x, cmd)
            t1 = perf()
            T["autopilot"] += t1 - t0
            # -- log one row per log tick (the autopilot's slow-loop rate by default)
            if k % log_period == 0:
                clear = float(world.clearance(p_W, R_WB, body))
                min_clear = min(min_clear, clear)
                self._log(rec, t, x, ap, gout, db, clear)
                T["logging"] += perf() - t1
                if clear <= 0.0:
                    outcome, message = Outcome.COLLIDED, _collision_message(t, p_W)
                    break
            if self.progress is not None and k % progress_every == 0:
                self.progress(t, s.max_time_s, decisions)
            # -- integrate (Sec. III.A)
            t0 = perf()
            x = heli.step(stick, dt)
            k += 1
            t1 = perf()
            T["plant"] += t1 - t0
            # -- judge: envelope, collision, goal
            bad = _diverged(x, div_att)
            if bad:
                outcome, message = Outcome.DIVERGED, f"t = {k * dt:.2f} s: {bad}"
                break
            if clear < CLOSE_CLEARANCE_M and k % log_period != 0:
                clear = float(world.clearance(x[SL_P], quat_to_dcm(x[SL_Q]), body))
                min_clear = min(min_clear, clear)
                if clear <= 0.0:
                    self._log(rec, k * dt, x, ap, gout, db, clear)
                    outcome, message = Outcome.COLLIDED, _collision_message(k * dt, x[SL_P])
                    break
            dn, de = x[0] - goal[0], x[1] - goal[1]
            if dn * dn + de * de <= goal_r2:
                self._log(rec, k * dt, x, ap, gout, db, math.nan)
                outcome, message = Outcome.REACHED, Outcome.REACHED.message
                break
            T["judge"] += perf() - t1
        flight_time = min(k, n_ticks) * dt
        if self.progress is not None:
            self.progress(flight_time, s.max_time_s, decisions)
        return self._result(
            rec, events, snapshots, outcome, message, flight_time, min_clear, route_ne
        )

    # ------------------------------------------------------------------ rows and the result
    def _log(self, rec: Recorder, t, x, ap: Autopilot, gout, db, clear: float) -> None:
        p, v = x[SL_P], x[SL_V]
        euler = quat_to_euler(x[SL_Q])
        omega = x[SL_OMEGA]
        act = ap.stick
        row = {
            "t_s": t,
            "north_m": p[0],
            "east_m": p[1],
            "h_m": -p[2],
            "speed_mps": math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]),
            "vn_mps": v[0],
            "ve_mps": v[1],
            "vd_mps": v[2],
            "phi_deg": euler[0] * RAD_TO_DEG,
            "theta_deg": euler[1] * RAD_TO_DEG,
            "psi_deg": euler[2] * RAD_TO_DEG,
            "p_dps": omega[0] * RAD_TO_DEG,
            "q_dps": omega[1] * RAD_TO_DEG,
            "r_dps": omega[2] * RAD_TO_DEG,
            "stick_long": act[0],
            "stick_lat": act[1],
            "stick_coll": act[2],
            "stick_ped": act[3],
            "ac_n_mps2": ap.a_c_W[0],
            "ac_e_mps2": ap.a_c_W[1],
            "ac_d_mps2": ap.a_c_W[2],
            "ad_n_mps2": ap.a_d_W[0],
            "ad_e_mps2": ap.a_d_W[1],
            "ad_d_mps2": ap.a_d_W[2],
            "k_envelope": ap.k,
            "h_db_m": float(db.height_at(np.array([p[0]]), np.array([p[1]]))[0]),
            "clearance_m": clear,
        }
        mode = "direct"
        if gout is not None:
            mode = gout.mode
            row["ref_n_m"], row["ref_e_m"] = gout.reference_ne
            row["path_end_n_m"], row["path_end_e_m"] = gout.path_end_ne
            row["h_cmd_m"] = gout.h_cmd_m
            row["speed_cmd_mps"] = gout.command.speed_mps
            row["safe_speed_mps"] = gout.safe_speed_mps
        rec.append(mode, row)

    def _result(self, rec, events, snapshots, outcome, message, flight_time, min_clear, route_ne):
        s = self.s
        sc = s.scenario
        n, e = rec.array("north_m"), rec.array("east_m")
        ground = s.world.ground_height(n, e)
        rec.set_column("h_terrain_m", ground)
        rec.set_column("h_agl_m", rec.array("h_m") - ground)
        rec.set_column("skid_agl_m", rec.array("h_m") - s.body.skid_below_cg_m - ground)
        rec.set_column("cross_track_m", cross_track(n, e, route_ne))
        # Flown specific force (acceleration less gravity, the quantity a_c commands, Eq. 5),
        # from the logged velocity by central differences.
        t = rec.array("t_s")
        g = self.s.helicopter.params.g_mps2
        for c, gz in (("n", 0.0), ("e", 0.0), ("d", g)):
            v = rec.array(f"v{c}_mps")
            a = np.gradient(v, t) if t.size > 2 else np.zeros_like(v)
            rec.set_column(f"af_{c}_mps2", a - gz)
        wall = time.perf_counter() - self.wall0
        log = {c: rec.array(c) for c in rec.columns}
        summary = summarise(
            scenario=sc.name,
            outcome=outcome.value,
            message=message,
            log=log,
            events=events,
            min_clearance_m=min_clear,
            flight_time_s=flight_time,
            wall_time_s=wall,
            version=noeflight.__version__,
        )
        summary["timing_s"] = {k: round(v, 6) for k, v in self.timing.items()}
        return FlightResult(
            scenario_name=sc.name,
            scenario_toml=dump_scenario(sc),
            log=rec.to_table(),
            events=events,
            summary=summary,
            snapshots=snapshots,
        )


def _diverged(x: np.ndarray, att_limit: float) -> str:
    if not np.all(np.isfinite(x)):
        return "the state became non-finite"
    euler = quat_to_euler(x[SL_Q])
    if abs(euler[0]) > att_limit or abs(euler[1]) > att_limit:
        return (
            f"attitude left the envelope (roll {math.degrees(euler[0]):.0f} deg, "
            f"pitch {math.degrees(euler[1]):.0f} deg)"
        )
    v = x[SL_V]
    if math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > DIVERGED_SPEED_MPS:
        return "speed left the envelope"
    return ""


def _shift_detail(sh) -> str:
    d = sh.detail() if callable(getattr(sh, "detail", None)) else {}
    return ", ".join(f"{k}={v}" for k, v in d.items()) if d else str(sh)


def _collision_message(t: float, p_W) -> str:
    return f"t = {t:.2f} s at north {p_W[0]:.1f} m, east {p_W[1]:.1f} m, h {-p_W[2]:.1f} m"


__all__ = ["FlightSetup", "default_max_time_s", "fly", "prepare"]
