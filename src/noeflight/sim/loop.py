"""The closed loop (Fig. 1 and Fig. 2 end to end): one function flies one scenario.

Order within a base tick, written once in ``_FlightLoop.run``:
sense (range image, Sec. III.B) -> map (inertial database: recentre, fuse, Sec. III.C) ->
guide (reference point, 2D range map, Fig. 3 path selection, Fig. 4 altitude profile) ->
slow loop (Eqs. 1-16, force inverse) -> fast loop (attitude law, kinematic inverse) ->
integrate (6-DOF helicopter, RK4) -> judge (collision against the true world, goal, envelope).

What the summary says of the flight is gathered at every base tick (``sim.flight_stats``),
never from the log's rows; "reached" means the route has been flown to its end: within
``goal_radius_m`` of the last waypoint *and* the progress along the route (monotone, the
guidance's definition) within ``goal_radius_m`` of the route's length, so a route that
returns to its start is not reached at t = 0.

Every component runs on integer ticks of the base rate (``noeflight.rates``); time is ``k * dt``.
Randomness: the world draws from ``SeedSequence(seed)`` (so a saved scenario rebuilds the
same world for the report); the sensor noise from an independent stream of the same seed.

Speed (``benchmarks/bench_loop.py`` prints where the time goes): per 0.1 s of fig6 flight
the range image costs ~0.7-1.2 ms (Embree packets, 16384 rays: ``world.embree_packets``),
the guidance cycle ~0.85 ms, two log rows ~0.24 ms (the clearance query, against the
terrain mostly), ten autopilot + plant ticks ~0.14 ms. ``summary["timing_s"]`` holds the
totals per stage (and ``setup``: world, trim, components). The sensor pipeline (scenario
``sim.sensor_pipeline``, on by default) casts each frame on a helper thread while the rest
runs and fuses it one sensor period later: a named one-frame latency (0.1 s), deterministic.
With the packet caster that helper is the caster's own thread, which never takes the GIL.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

import noeflight
from noeflight import protocols
from noeflight.control.autopilot import Autopilot
from noeflight.control.command import PathCommand
from noeflight.frames import quat_to_dcm, quat_to_euler
from noeflight.guidance.guidance import make_guidance
from noeflight.guidance.modes import Mode
from noeflight.guidance.reference_point import PreparedRoute
from noeflight.guidance.safety import SafetyLayer, occupy_body, tail_parts
from noeflight.rates import RateSchedule
from noeflight.scenario.load import dump_scenario
from noeflight.scenario.schema import Scenario
from noeflight.scenario.variation import VariationDraws, realize
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.rangefinder import RangeSensor
from noeflight.sensing.suite import SensorSuite
from noeflight.sim.flight_stats import FS_PROGRESS, FlightStats, gather_tick, new_accumulator
from noeflight.sim.gates import GateJudge
from noeflight.sim.metrics import cross_track, summarise
from noeflight.sim.outcome import Outcome
from noeflight.sim.recorder import STATE_COLUMNS, Recorder
from noeflight.sim.result import Event, FlightResult, Snapshot
from noeflight.units import RAD_TO_DEG
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import VEHICLE_MODELS
from noeflight.vehicle.plant import start_plant
from noeflight.vehicle.state import I_PD, I_PE, I_PN, I_VD, I_VE, I_VN, SL_OMEGA, SL_P, SL_Q, SL_V
from noeflight.world.build import build_world

# The sensor-noise stream: a spawn key far from the world's children (0, 1, ... one per
# region), so adding a region never changes the noise and the noise never moves a tree.
SENSOR_STREAM_KEY = 1 << 20
# Divergence: the attitude envelope beyond which the flight is stopped as "diverged"
# (the autopilot keeps |phi| <= phi_max; 80 deg means control is lost, not a manoeuvre).
DIVERGED_ATTITUDE_DEG = 80.0
DIVERGED_SPEED_MPS = 120.0
# Near misses (summary "near_misses"): episodes with clearance under this (m).
NEAR_MISS_M = 1.5
# Collision and clearance are judged by conservative advancement (``_FlightLoop.run``): after
# a clearance c the next check comes before the body could have closed c - NEAR_MISS_M at the
# fastest any of its points moves (|v| + |omega| r_body), and at every base tick below
# NEAR_MISS_M; so no contact and no near miss falls between two checks, at any log rate. The
# judge also checks at every slow-loop tick (rates "judge"), so min_clearance_m samples the
# same ticks whatever sim.log_rate_hz (the log's own rows only fill its clearance_m column).
# Default max_time_s when the scenario leaves it open: the route at the nominal speed,
# times this factor, plus a fixed allowance for hover-turns and climbs.
TIMEOUT_FACTOR = 2.5
TIMEOUT_ALLOWANCE_S = 60.0
# Progress callback cadence (simulated seconds).
PROGRESS_EVERY_S = 1.0

ProgressFn = Callable[[float, float, int], None]

# The log row of _FlightLoop._log, in this order (recorder.NUMERIC_COLUMNS documents them);
# the remaining columns are filled at the end, vectorised over the flight.
_STATE_COLUMNS = (
    *STATE_COLUMNS,
    "ad_n_mps2",
    "ad_e_mps2",
    "ad_d_mps2",
    "k_envelope",
    "h_db_m",
    "clearance_m",
)
_GUIDANCE_COLUMNS = (
    "ref_n_m",
    "ref_e_m",
    "path_end_n_m",
    "path_end_e_m",
    "h_cmd_m",
    "speed_cmd_mps",
    "safe_speed_mps",
    "room_m",
    "room_velocity_m",
    "tilt_max_deg",
    "nose_turn",
)


class GuidanceTick(NamedTuple):
    """Where ``_FlightLoop.cycles`` pauses: a guidance cycle about to run (base tick ``k``,
    ``t_s = k * dt``, the plant state ``x`` (read only), heading ``psi_rad``, the near-miss
    episodes counted so far)."""

    k: int
    t_s: float
    x: np.ndarray
    psi_rad: float
    near_misses: int


@dataclass
class FlightSetup:
    """Everything one flight is built from (exposed for tests and benchmarks)."""

    scenario: Scenario
    world: object
    body: object
    helicopter: protocols.Plant
    sensor: protocols.RangeSensor
    database: InertialDatabase
    guidance: protocols.GuidanceLaw
    safety: SafetyLayer | None
    autopilot: Autopilot
    schedule: RateSchedule
    x0: np.ndarray
    max_time_s: float
    variation: VariationDraws | None = None  # what the scenario's [variation] drew
    suite: SensorSuite | None = None  # a [[sensor]] list (then ``sensor`` is unused)


def default_max_time_s(scenario: Scenario) -> float:
    if scenario.flight.max_time_s is not None:
        return float(scenario.flight.max_time_s)
    route = np.asarray(scenario.route.waypoints, dtype=float)
    start = np.asarray(scenario.flight.start, dtype=float)
    length = float(np.linalg.norm(route[0] - start)) + scenario.route.length_m()
    return TIMEOUT_FACTOR * length / scenario.flight.speed_mps + TIMEOUT_ALLOWANCE_S


def prepare(scenario: Scenario, *, sensor_threads: int = 2, world=None) -> FlightSetup:
    """Build the world, the helicopter in trim at the start, the sensor, the database, the
    guidance and the autopilot for one flight. A scenario with a ``[variation]`` table is
    first drawn from its seed (``scenario.variation.realize``): the setup holds that scene.
    ``world``: that scene's world already built (``build_world(realize(scenario)[0])``: it
    holds no flight's state, so flights of one scenario and seed may share it)."""
    scenario, variation = realize(scenario)
    world = build_world(scenario) if world is None else world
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
            # the judge's fixed sampling (NEAR_MISS_M): the slow loop's rate, never the log's
            "judge": ap.slow_rate_hz,
        },
    )
    # Start: at the flight's clearance above the true ground (skids at clearance_ft), in
    # steady level flight at flight.start_speed_kt (default: the nominal speed) along the
    # initial heading. On a slope the clearance is kept under the whole body: the ground is
    # the highest within the body's reach of the start (the tail rotor is ~9 m from the CG).
    n0, e0 = (float(v) for v in scenario.flight.start)
    heading = scenario.initial_heading_rad()
    ground = _highest_ground_near(world, n0, e0, _body_extent(body))
    h0 = ground + scenario.flight.clearance_m + body.skid_below_cg_m
    # The plant of vehicle.model in steady flight there at flight.start_speed_kt (default:
    # the nominal speed; vehicle/plant.py); the autopilot inverts its model (the generic data
    # sheet, or the one identified from JSBSim).
    start = start_plant(
        scenario.vehicle,
        scenario.flight.start_speed_mps,
        heading,
        (n0, e0, -h0),
        world.ground_height,
    )
    sensor_rng = np.random.default_rng(
        np.random.SeedSequence(scenario.seed, spawn_key=(SENSOR_STREAM_KEY,))
    )
    sensor = RangeSensor(sp, world, sensor_rng, threads=sensor_threads)
    if hasattr(world, "prepare_caster"):
        world.prepare_caster()  # the ray caster's scene, built here rather than in frame 0
    database = InertialDatabase(
        world.prior.height,
        (n0, e0),
        params=scenario.database_params(),
        prior_posting_m=getattr(world.prior, "dn", None),
    )
    guidance = make_guidance(
        gp,
        body,
        scenario.route.waypoints,
        scenario.flight.speed_mps,
        scenario.flight.clearance_m,
        pilot=scenario.pilot_params(),
        autopilot=ap,
    )
    safety = None
    if gp.safety_layer:
        safety = SafetyLayer(
            gp,
            body,
            fov_rad=math.radians(sp.fov_deg),
            mount_forward_m=sp.mount_forward_m,
            speed_mps=scenario.flight.speed_mps,
            phi_max_rad=math.radians(ap.phi_max_deg),
        )
    autopilot = Autopilot(ap, start.model, base_rate_hz=base_hz)
    autopilot.reset(start.x0, heading_rad=heading)
    suite = _make_suite(scenario, world, database, body, gp, base_hz)
    return FlightSetup(
        scenario=scenario,
        world=world,
        body=body,
        helicopter=start.plant,
        sensor=sensor,
        database=database,
        guidance=guidance,
        safety=safety,
        autopilot=autopilot,
        schedule=schedule,
        x0=start.x0.copy(),
        max_time_s=default_max_time_s(scenario),
        variation=variation,
        suite=suite,
    )


def _make_suite(scenario, world, database, body, gp, base_hz) -> SensorSuite | None:
    """The [[sensor]] list's suite (sensing/suite.py), or None for a [sensor] table. Sensor i
    draws from the sensor stream's child i (child 0 is the single sensor's own stream)."""
    params = scenario.sensor_list()
    if params is None:
        return None
    rngs = [
        np.random.default_rng(
            np.random.SeedSequence(
                scenario.seed, spawn_key=(SENSOR_STREAM_KEY,) + ((i,) if i else ())
            )
        )
        for i in range(len(params))
    ]
    return SensorSuite(
        params,
        world,
        rngs,
        database,
        base_hz,
        fusion=scenario.fusion_params(),
        speed_mps=scenario.flight.speed_mps,
        half_width_m=float(body.half_width_m) + float(gp.safety_margin_m),
    )


def fly(
    scenario: Scenario,
    *,
    snapshots: Sequence[float] = (),
    progress: ProgressFn | None = None,
    sensor_threads: int = 2,
    sensor_pipeline: bool | None = None,
) -> FlightResult:
    """Fly one scenario to its end (reached, collided, timeout or diverged).

    ``sensor_threads``: threads sharing each range image's ray cast (Embree releases the
    GIL; the same image with any number). ``sensor_pipeline``: cast each frame on a helper
    thread while the rest of the loop runs, and fuse it one sensor period later (a named
    latency, so a different flight from the default; still the same flight for the same
    seed, bit for bit). None: the scenario's ``sim.sensor_pipeline`` (default on: a named
    one-frame latency, as a real range sensor and its processing have; off, the loop senses
    and guides in one cycle).
    """
    if sensor_pipeline is None:
        sensor_pipeline = scenario.sim.sensor_pipeline
    wall0 = time.perf_counter()
    setup = prepare(scenario, sensor_threads=sensor_threads)
    loop = _FlightLoop(setup, snapshots, progress, wall0, sensor_pipeline)
    loop.timing["setup"] = time.perf_counter() - wall0  # world, trim, components
    result = loop.run()
    if setup.variation is not None:
        result.summary["variation"] = setup.variation.as_dict()
    return result


def flight_cycles(
    setup: FlightSetup, *, sensor_pipeline: bool | None = None
) -> Generator[GuidanceTick, None, FlightResult]:
    """The closed loop of ``fly`` on a prepared setup (``prepare``, whose guidance and sensor
    the caller may have replaced), paused at each guidance cycle (``_FlightLoop.cycles``).
    ``sensor_pipeline`` as in ``fly``."""
    if sensor_pipeline is None:
        sensor_pipeline = setup.scenario.sim.sensor_pipeline
    return _FlightLoop(setup, (), None, time.perf_counter(), sensor_pipeline).cycles()


class _FlightLoop:
    def __init__(
        self, s: FlightSetup, snapshots, progress, wall0: float, sensor_pipeline: bool = False
    ):
        self.s = s
        self.sensor_pipeline = bool(sensor_pipeline)
        self.snap_times = sorted(float(t) for t in snapshots)
        self.progress = progress
        self.wall0 = wall0
        # timing of each stage (wall seconds), for the benchmark's breakdown
        self.timing = dict.fromkeys(
            ("setup", "sensing", "database", "guidance", "autopilot", "plant", "judge", "logging"),
            0.0,
        )

    def run(self) -> FlightResult:
        """Fly to the end: every guidance cycle of ``cycles()`` in turn."""
        cycles = self.cycles()
        while True:
            try:
                next(cycles)
            except StopIteration as end:
                return end.value

    def cycles(self) -> Generator[GuidanceTick, None, FlightResult]:
        """The closed loop, paused at each guidance cycle (the loop's order, written once).

        Yields a ``GuidanceTick`` after sensing, mapping and marking the body's footprint and
        just before ``guidance.update``: whoever drives the loop one cycle at a time (the gym
        environment: ``noeflight.gym``) reads the state and the database there and sets its
        law's command; ``run`` just goes on. Returns the ``FlightResult`` at the end.
        """
        s = self.s
        sc = s.scenario
        sched = s.schedule
        dt = sched.dt
        world, body, heli, db = s.world, s.body, s.helicopter, s.database
        ap, guidance, sensor, safety = s.autopilot, s.guidance, s.sensor, s.safety
        suite = s.suite
        goal = np.asarray(sc.route.waypoints[-1], dtype=float)
        goal_r2 = sc.route.goal_radius_m**2
        route_ne = np.asarray(sc.route.waypoints, dtype=float)
        # the flight's own figures, every base tick (sim.flight_stats), and the progress
        # along the route that "reached" needs: its end within goal_radius_m
        route = PreparedRoute.of(sc.route.waypoints)
        route_w, s_cum = route.waypoints_ne, route.s_cum_m
        self.route_length_m = float(s_cum[-1])
        progress_goal = self.route_length_m - sc.route.goal_radius_m
        window = float(sc.guidance_params().progress_window_m)
        tr = world.terrain.repr()
        skid = float(body.skid_below_cg_m)
        stats = new_accumulator(dt)
        no_accel = np.zeros(3)
        x = heli.x
        gather_tick(stats, x, no_accel, tr.kind, tr.fp, tr.waves, tr.grid,
                    skid, route_w, s_cum, window)  # fmt: skip
        mode_ticks: dict[Mode, int] = {}
        n_ticks = int(math.ceil(s.max_time_s * sched.base_hz))
        log_period = sched.periods["log"]
        judge_period = sched.periods["judge"]
        sensor_period = sched.periods["sensor"]
        guidance_period = sched.periods["guidance"]
        rec = Recorder(n_ticks // log_period + 2)
        self._idx_state = rec.index(_STATE_COLUMNS)
        self._idx_all = rec.index(_STATE_COLUMNS + _GUIDANCE_COLUMNS)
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
        # the judge (conservative advancement, see NEAR_MISS_M): next tick to check
        next_check = 0
        r_body = _body_extent(body)
        tail = tail_parts(body, body.half_width_m)
        near_misses = 0
        in_near = False
        near_t0 = 0.0
        near_min = math.inf
        gates = GateJudge(sc.gate, world.ground_height)
        self.gates = gates
        self.safety_state = None
        outcome = Outcome.TIMEOUT
        message = Outcome.TIMEOUT.message
        k = 0
        pipeline = self.sensor_pipeline
        pending = None
        while k <= n_ticks:
            t = k * dt
            p_W = x[SL_P]
            R_WB = None  # the attitude matrix, only on the ticks that use it
            # -- sense and map (Sec. III.B, III.C)
            if suite is not None:
                # a [[sensor]] list: each sensor at its own rate and latency (sensing/suite.py)
                if suite.due(k):
                    R_WB = quat_to_dcm(x[SL_Q])
                    t0 = perf()
                    for sh in db.recenter((p_W[0], p_W[1])):
                        events.append(Event(t, "database_shift", _shift_detail(sh)))
                    suite.tick(k, p_W, R_WB, x[SL_V], gout)
                    T["sensing"] += perf() - t0
                    snap_i = self._suite_snapshots(snapshots, snap_i, t, p_W)
            elif k % sensor_period == 0:
                R_WB = quat_to_dcm(x[SL_Q])
                t0 = perf()
                for sh in db.recenter((p_W[0], p_W[1])):
                    events.append(Event(t, "database_shift", _shift_detail(sh)))
                t1 = perf()
                if pipeline and k > 0:
                    # SENSOR PIPELINE (a named latency of one sensor period): fuse the
                    # frame cast from the pose of the previous sensor tick, then start this
                    # tick's frame on a helper thread; it is cast while the guidance, the
                    # autopilot and the plant run, and joined (always) at the next sensor
                    # tick. The guidance therefore sees the world as of one frame ago.
                    frame = pending.finish() if pending is not None else None
                    pending = sensor.scan_start(p_W, R_WB)
                else:
                    # (with the pipeline, the first frame too: the sensor was on before the
                    # flight began, so the first guidance cycle has a frame)
                    frame = sensor.scan(p_W, R_WB)
                t2 = perf()
                if frame is not None:
                    db.fuse(frame.points_W)
                    db.carve(frame.origin_W, frame.points_W)
                t3 = perf()
                T["database"] += (t1 - t0) + (t3 - t2)
                T["sensing"] += t2 - t1
                while (
                    frame is not None
                    and snap_i < len(self.snap_times)
                    and self.snap_times[snap_i] <= t + 1e-9
                ):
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
            if k % guidance_period == 0:
                t0 = perf()
                psi = float(quat_to_euler(x[SL_Q])[2])
                # the body is here: nothing in its footprint rises above its lowest point
                occupy_body(db, body, tail, p_W, psi)
                T["guidance"] += perf() - t0
                yield GuidanceTick(k, t, x, psi, near_misses)
                t0 = perf()
                gout = guidance.update(p_W.copy(), x[SL_V].copy(), psi, db)
                if safety is not None:
                    gout, self.safety_state = safety.apply(gout, p_W, x[SL_V], psi, db)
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
            # -- judge the clearance (every slow-loop tick, and by conservative advancement:
            # the same ticks at any log rate) and log one row per log tick (the slow-loop
            # rate by default: then every log row is a judged one)
            judged = k % judge_period == 0 or k >= next_check
            logged = k % log_period == 0
            if judged or logged:
                if R_WB is None:
                    R_WB = quat_to_dcm(x[SL_Q])
                clear = float(world.clearance(p_W, R_WB, body))
            if judged:
                min_clear = min(min_clear, clear)
                next_check = k + _ticks_until_check(clear, x, r_body, dt)
                if clear < NEAR_MISS_M:
                    if not in_near:
                        # (an episode under way at t = 0 is the scene's start, not the flight's)
                        near_misses += 1 if k > 0 else 0
                        in_near = True
                        near_min = clear
                        near_t0 = t
                    near_min = min(near_min, clear)
                elif in_near:
                    in_near = False
                    if near_t0 > 0.0:
                        events.append(Event(t, "near_miss", _near_detail(near_t0, t, near_min)))
            if logged or (judged and clear <= 0.0):
                self._log(rec, t, x, ap, gout, db, clear)
            if judged or logged:
                T["logging"] += perf() - t1
            if judged and clear <= 0.0:
                outcome, message = Outcome.COLLIDED, _collision_message(t, p_W)
                break
            if self.progress is not None and k % progress_every == 0:
                self.progress(t, s.max_time_s, decisions)
            # -- integrate (Sec. III.A)
            t0 = perf()
            x_prev0, x_prev1, x_prev2 = x[I_PN], x[I_PE], x[I_PD]
            x = heli.step(stick, dt)
            if k < n_ticks:  # the tick flown, in the mode in force (summary mode_time_s)
                mode = gout.mode
                mode_ticks[mode] = mode_ticks.get(mode, 0) + 1
            k += 1
            if gates:  # the [[gate]] crossings of this tick (sim/gates.py)
                gates.step(t, dt, x_prev0, x_prev1, -x_prev2, x[I_PN], x[I_PE], -x[I_PD])
            t1 = perf()
            T["plant"] += t1 - t0
            # -- judge: envelope, collision, goal
            bad = _diverged(x, div_att) if _diverged_code(x, div_att, DIVERGED_SPEED_MPS) else ""
            if bad:
                outcome, message = Outcome.DIVERGED, f"t = {k * dt:.2f} s: {bad}"
                break
            # the state reached, with the a_c that was in force on the way (flight_stats)
            gather_tick(stats, x, ap.a_c_W, tr.kind, tr.fp, tr.waves, tr.grid,
                        skid, route_w, s_cum, window)  # fmt: skip
            dn, de = x[I_PN] - goal[0], x[I_PE] - goal[1]
            if dn * dn + de * de <= goal_r2 and stats[FS_PROGRESS] >= progress_goal:
                self._log(rec, k * dt, x, ap, gout, db, math.nan)
                outcome, message = Outcome.REACHED, Outcome.REACHED.message
                break
            T["judge"] += perf() - t1
        if pending is not None:
            pending.finish()  # never leave a helper casting into the sensor's buffers
        if hasattr(s.world, "stop_threads"):
            s.world.stop_threads()  # no idle caster thread outlives the flight
        if in_near and near_t0 > 0.0:
            events.append(Event(k * dt, "near_miss", _near_detail(near_t0, k * dt, near_min)))
        self.near_misses = near_misses
        self.stats = FlightStats.of(stats, skid)
        self.mode_time_s = {m: n * dt for m, n in mode_ticks.items()}
        flight_time = min(k, n_ticks) * dt
        if self.progress is not None:
            self.progress(flight_time, s.max_time_s, decisions)
        return self._result(
            rec, events, snapshots, outcome, message, flight_time, min_clear, route_ne
        )

    def _suite_snapshots(self, snapshots, snap_i: int, t: float, p_W) -> int:
        """The snapshots due by ``t`` with a suite: the primary sensor's image as the range
        image, every sensor's latest image, and where the lasers looked."""
        suite, db = self.s.suite, self.s.database
        while snap_i < len(self.snap_times) and self.snap_times[snap_i] <= t + 1e-9:
            images = {name: f.image.copy() for name, f in suite.latest.items()}
            primary = images.get(suite.primary.name)
            looks = [a for tl, a in suite.laser_looks if tl <= t + 1e-9]
            snapshots.append(
                Snapshot(
                    t=t,
                    range_image=primary if primary is not None else np.zeros((0, 0)),
                    db_heights=np.array(db.heights, copy=True),
                    db_seen=np.array(db.seen, copy=True),
                    db_origin_ne=tuple(float(v) for v in db.origin_ne),
                    p_W=p_W.copy(),
                    sensor_images=images,
                    laser_aims=np.array(looks, dtype=float).reshape(-1, 3),
                )
            )
            snap_i += 1
        return snap_i

    # ------------------------------------------------------------------ rows and the result
    def _log(self, rec: Recorder, t, x, ap: Autopilot, gout, db, clear: float) -> None:
        """One row: the values of _STATE_COLUMNS, then _GUIDANCE_COLUMNS once there is a
        guidance output (NaN before)."""
        p, v = x[SL_P], x[SL_V]
        p0, p1, p2 = float(p[0]), float(p[1]), float(p[2])
        v0, v1, v2 = float(v[0]), float(v[1]), float(v[2])
        euler = quat_to_euler(x[SL_Q])
        omega = x[SL_OMEGA]
        act = ap.stick
        a_c, a_d = ap.a_c_W, ap.a_d_W
        row = [
            t,
            p0,
            p1,
            -p2,
            math.sqrt(v0 * v0 + v1 * v1 + v2 * v2),
            v0,
            v1,
            v2,
            euler[0] * RAD_TO_DEG,
            euler[1] * RAD_TO_DEG,
            euler[2] * RAD_TO_DEG,
            omega[0] * RAD_TO_DEG,
            omega[1] * RAD_TO_DEG,
            omega[2] * RAD_TO_DEG,
            act[0],
            act[1],
            act[2],
            act[3],
            a_c[0],
            a_c[1],
            a_c[2],
            a_d[0],
            a_d[1],
            a_d[2],
            ap.k,
            db.height_at_point(p0, p1),
            clear,
        ]
        if gout is None:
            rec.append_values(Mode.DIRECT, self._idx_state, row)
            return
        ref_n, ref_e = gout.reference_ne
        end_n, end_e = gout.path_end_ne
        row += [
            ref_n,
            ref_e,
            end_n,
            end_e,
            gout.h_cmd_m,
            gout.command.speed_mps,
            gout.safe_speed_mps,
        ]
        st = self.safety_state
        if st is None:
            row += [math.nan, math.nan, math.nan, math.nan]
        else:
            rv = st.room_velocity_m
            tilt = st.tilt_max_rad * RAD_TO_DEG
            row += [st.room_m, rv if rv < math.inf else math.nan, tilt, float(st.nose_turn)]
        rec.append_values(gout.mode, self._idx_all, row)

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
        summary = summarise(
            scenario=sc.name,
            outcome=outcome.value,
            message=message,
            stats=self.stats,
            mode_time_s=self.mode_time_s,
            route_length_m=self.route_length_m,
            events=events,
            min_clearance_m=min_clear,
            flight_time_s=flight_time,
            wall_time_s=wall,
            version=noeflight.__version__,
        )
        summary["timing_s"] = {k: round(v, 6) for k, v in self.timing.items()}
        summary["near_misses"] = int(self.near_misses)
        summary["near_miss_threshold_m"] = NEAR_MISS_M
        if sc.gate:
            summary.update(self.gates.summary())
        if s.suite is not None:
            summary.update(s.suite.summary(flight_time))
        return FlightResult(
            scenario_name=sc.name,
            scenario_toml=dump_scenario(sc),
            log=rec.to_table(),
            events=events,
            summary=summary,
            snapshots=snapshots,
            world=s.world,
            sensor_log=None if s.suite is None else s.suite.log_table(),
        )


@njit(cache=True)
def _diverged_code(x, att_limit, speed_limit) -> bool:
    """The test of ``_diverged`` compiled (per base tick: ~1 us instead of ~8 us); True when
    ``_diverged`` has a message. Same quantities (``quat_to_euler``), same comparisons."""
    for v in x:
        if not math.isfinite(v):
            return True
    euler = quat_to_euler(x[SL_Q])
    if abs(euler[0]) > att_limit or abs(euler[1]) > att_limit:
        return True
    v0, v1, v2 = x[I_VN], x[I_VE], x[I_VD]
    return math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) > speed_limit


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


def _highest_ground_near(world, n0: float, e0: float, reach_m: float) -> float:
    """The highest true ground at the point and on rings of it out to ``reach_m``: a
    polar sampling (every 22.5 deg; rings at 1/4, 1/2, 3/4 and all of the reach), fine enough
    at a body's reach (~9 m: 3.5 m between samples on the outer ring) for terrain, whose
    features are tens of metres."""
    az = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    rings = reach_m * np.array([0.25, 0.5, 0.75, 1.0])
    n = np.concatenate([[n0], (n0 + np.outer(rings, np.cos(az))).ravel()])
    e = np.concatenate([[e0], (e0 + np.outer(rings, np.sin(az))).ravel()])
    return float(np.max(world.ground_height(n, e)))


def _body_extent(body) -> float:
    """Largest distance of any point of the body from the centre of gravity (m)."""
    pts, radii = body.sample_points_B()
    return float(np.max(np.linalg.norm(pts, axis=1) + radii))


def _ticks_until_check(clear: float, x: np.ndarray, r_body: float, dt: float) -> int:
    """Conservative advancement (see NEAR_MISS_M): base ticks that may pass before the body,
    no point of which moves faster than |v| + |omega| r_body, could have closed the clearance
    down to NEAR_MISS_M; 1 (every tick) below it."""
    margin = clear - NEAR_MISS_M
    if not margin > 0.0:
        return 1
    v = x[SL_V]
    w = x[SL_OMEGA]
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    rate = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    bound = speed + rate * r_body
    if not bound > 0.0:
        return 1 << 30
    return max(1, int(margin / (bound * dt)))


def _near_detail(t0: float, t1: float, c_min: float) -> str:
    return f"clearance under {NEAR_MISS_M:g} m from {t0:.2f} s to {t1:.2f} s, least {c_min:.2f} m"


def _shift_detail(sh) -> str:
    return ", ".join(f"{k}={v}" for k, v in sh.detail().items())


def _collision_message(t: float, p_W) -> str:
    return f"t = {t:.2f} s at north {p_W[0]:.1f} m, east {p_W[1]:.1f} m, h {-p_W[2]:.1f} m"


__all__ = [
    "FlightSetup",
    "GuidanceTick",
    "default_max_time_s",
    "flight_cycles",
    "fly",
    "prepare",
]
