"""The closed loop (Fig. 1 and Fig. 2 end to end): one function flies one scenario.

Order within a base tick, written once in ``_FlightLoop.cycles``, one named step each:
sense (range image, Sec. III.B) -> fuse (inertial database: recentre, fuse, carve, Sec. III.C)
-> guide (reference point, 2D range map, Fig. 3 path selection, Fig. 4 altitude profile; the
safety layer) -> slow loop (Eqs. 1-16, force inverse) -> fast loop (attitude law, kinematic
inverse) -> integrate (6-DOF helicopter, RK4) -> judge the state reached (envelope, goal,
clearance to the true world: the one collision path). The start state is judged before the
first tick. Each stage's wall time is taken by one context manager (``_StageClock``).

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
the guidance cycle ~0.85 ms, two log rows and the judge's clearance queries ~0.24 ms
(against the terrain mostly; timed as "judge", and as "logging" only for a log row the
judge skipped), ten autopilot + plant ticks ~0.14 ms. ``summary["timing_s"]`` holds the
totals per stage (``STAGES``; ``setup``: world, trim, components). The sensor pipeline (scenario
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

from noeflight import protocols
from noeflight._jit import njit
from noeflight._version import __version__
from noeflight.control.autopilot import Autopilot
from noeflight.control.command import PathCommand
from noeflight.frames import quat_to_dcm, quat_to_euler
from noeflight.guidance.guidance import make_guidance
from noeflight.guidance.modes import Mode
from noeflight.guidance.reference_point import PreparedRoute
from noeflight.guidance.safety import SafetyLayer, occupy_body, tail_parts
from noeflight.rates import RateSchedule
from noeflight.scenario.duration import default_max_time_s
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
from noeflight.sim.recorder import AUTOPILOT_COLUMNS, NUMERIC_COLUMNS, STATE_COLUMNS, Recorder
from noeflight.sim.result import Event, FlightResult, Snapshot
from noeflight.units import RAD_TO_DEG
from noeflight.vehicle.geometry import body_shape
from noeflight.vehicle.params import VEHICLE_MODELS
from noeflight.vehicle.plant import PlantStart, start_plant
from noeflight.vehicle.state import I_PD, I_PE, I_PN, I_VD, I_VE, I_VN, SL_OMEGA, SL_P, SL_Q, SL_V
from noeflight.world.build import build_world, start_altitude_m

# The sensor-noise stream: a spawn key far from the world's children (0, 1, ... one per
# region), so adding a region never changes the noise and the noise never moves a tree.
SENSOR_STREAM_KEY = 1 << 20
# Divergence: the attitude envelope beyond which the flight is stopped as "diverged"
# (the autopilot keeps |phi| <= phi_max; 80 deg means control is lost, not a manoeuvre).
DIVERGED_ATTITUDE_DEG = 80.0
DIVERGED_SPEED_MPS = 120.0
# Near misses (summary "near_misses"): episodes with clearance under this (m).
NEAR_MISS_M = 1.5
# Collision and clearance are judged by conservative advancement (``_FlightLoop._judge``): after
# a clearance c the next check comes before the body could have closed c - NEAR_MISS_M at the
# fastest any of its points moves (|v| + |omega| r_body), and at every base tick below
# NEAR_MISS_M; so no contact and no near miss falls between two checks, at any log rate. The
# judge also checks at every slow-loop tick (rates "judge"), so min_clearance_m samples the
# same ticks whatever sim.log_rate_hz (the log's own rows only fill its clearance_m column).
# Progress callback cadence (simulated seconds).
PROGRESS_EVERY_S = 1.0

ProgressFn = Callable[[float, float, int], None]
# The stages of summary["timing_s"] (wall seconds; setup: world, trim, components).
STAGES = ("setup", "sensing", "database", "guidance", "autopilot", "plant", "judge", "logging")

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
    """Everything one flight is built from (exposed for tests and benchmarks). ``sensor``
    None: a flight that senses nothing (the open-air flights, ``sim.openair``)."""

    scenario: Scenario
    world: object
    body: object
    helicopter: protocols.Plant
    sensor: protocols.RangeSensor | None
    database: InertialDatabase
    guidance: protocols.GuidanceLaw
    safety: SafetyLayer | None
    autopilot: Autopilot
    schedule: RateSchedule
    x0: np.ndarray
    max_time_s: float
    variation: VariationDraws | None = None  # what the scenario's [variation] drew
    suite: SensorSuite | None = None  # a [[sensor]] list (then ``sensor`` is unused)
    # False: the flight lasts max_time_s, never ended at the route's end (the open-air
    # flights: their closing hover is flown)
    end_at_goal: bool = True
    # the autopilot's inner commands in the log too (recorder.AUTOPILOT_COLUMNS)
    log_autopilot: bool = False


def prepare(
    scenario: Scenario,
    *,
    sensor_threads: int = 2,
    world=None,
    start: PlantStart | None = None,
    sensing: bool = True,
) -> FlightSetup:
    """Build the world, the helicopter in trim at the start, the sensor, the database, the
    guidance and the autopilot for one flight. A scenario with a ``[variation]`` table is
    first drawn from its seed (``scenario.variation.realize``): the setup holds that scene.
    ``world``: that scene's world already built (``build_world(realize(scenario)[0])``: it
    holds no flight's state, so flights of one scenario and seed may share it). ``start``:
    the plant already in the state to fly from (``vehicle.plant.PlantStart``), instead of
    the scenario's start; the autopilot then holds that state's own heading. ``sensing``
    False: no range sensor (``FlightSetup.sensor`` None) and no ray caster built."""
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
    if start is None:
        h0 = start_altitude_m(scenario, world, body)
        # The plant of vehicle.model in steady flight there at flight.start_speed_kt
        # (default: the nominal speed; vehicle/plant.py); the autopilot inverts its model
        # (the generic data sheet, or the one identified from JSBSim).
        start = start_plant(
            scenario.vehicle,
            scenario.flight.start_speed_mps,
            heading,
            (n0, e0, -h0),
            world.ground_height,
        )
    else:
        heading = None  # the hover heading of the given state
    sensor_rng = np.random.default_rng(
        np.random.SeedSequence(scenario.seed, spawn_key=(SENSOR_STREAM_KEY,))
    )
    sensor = None
    if sensing:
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
    suite = _make_suite(scenario, world, database, body, gp, base_hz) if sensing else None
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
    result = fly_setup(setup, snapshots=snapshots, progress=progress,
                       sensor_pipeline=sensor_pipeline, wall0=wall0)  # fmt: skip
    if setup.variation is not None:
        result.summary["variation"] = setup.variation.as_dict()
    return result


def fly_setup(
    setup: FlightSetup,
    *,
    snapshots: Sequence[float] = (),
    progress: ProgressFn | None = None,
    sensor_pipeline: bool | None = None,
    wall0: float | None = None,
) -> FlightResult:
    """The closed loop of ``fly`` on a prepared setup (``prepare``, whose parts the caller
    may have replaced), to its end. ``wall0``: when the setup began (``perf_counter``), for
    summary timing_s["setup"]; None: now."""
    if sensor_pipeline is None:
        sensor_pipeline = setup.scenario.sim.sensor_pipeline
    now = time.perf_counter()
    loop = _FlightLoop(setup, snapshots, progress, now if wall0 is None else wall0, sensor_pipeline)
    loop.timing["setup"] = now - loop.wall0  # world, trim, components
    return loop.run()


def flight_cycles(
    setup: FlightSetup, *, sensor_pipeline: bool | None = None
) -> Generator[GuidanceTick, None, FlightResult]:
    """The closed loop of ``fly`` on a prepared setup (``prepare``, whose guidance and sensor
    the caller may have replaced), paused at each guidance cycle (``_FlightLoop.cycles``).
    ``sensor_pipeline`` as in ``fly``."""
    if sensor_pipeline is None:
        sensor_pipeline = setup.scenario.sim.sensor_pipeline
    return _FlightLoop(setup, (), None, time.perf_counter(), sensor_pipeline).cycles()


class _StageClock:
    """The loop's one timing mechanism: ``with clock("plant"): ...`` adds the block's wall time
    to that stage's total (``summary["timing_s"]``, ``benchmarks/bench_loop.py``). Not
    re-entrant: stages do not nest."""

    __slots__ = ("totals", "_stage", "_t0")

    def __init__(self, stages: Sequence[str]) -> None:
        self.totals = dict.fromkeys(stages, 0.0)
        self._stage = ""
        self._t0 = 0.0

    def __call__(self, stage: str) -> _StageClock:
        self._stage = stage
        return self

    def __enter__(self) -> None:
        self._t0 = time.perf_counter()

    def __exit__(self, *exc) -> None:
        self.totals[self._stage] += time.perf_counter() - self._t0


class _FlightLoop:
    def __init__(
        self, s: FlightSetup, snapshots, progress, wall0: float, sensor_pipeline: bool = False
    ):
        self.s = s
        self.sensor_pipeline = bool(sensor_pipeline)
        self.snap_times = sorted(float(t) for t in snapshots)
        self.progress = progress
        self.wall0 = wall0
        self.clock = _StageClock(STAGES)
        self.timing = self.clock.totals  # wall seconds per stage (setup: set by fly)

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

        Yields a ``GuidanceTick`` after sensing, fusing and marking the body's footprint and
        just before ``guidance.update``: whoever drives the loop one cycle at a time (the gym
        environment: ``noeflight.gym``) reads the state and the database there and sets its
        law's command; ``run`` just goes on. Returns the ``FlightResult`` at the end.
        """
        s = self.s
        sched = s.schedule
        dt = sched.dt
        heli, ap, sensor = s.helicopter, s.autopilot, s.sensor
        clock = self.clock
        self._begin()
        sensor_period = sched.periods["sensor"]
        guidance_period = sched.periods["guidance"]
        log_period = sched.periods["log"]
        progress = self.progress
        progress_every = max(1, int(round(PROGRESS_EVERY_S * sched.base_hz)))
        x = heli.x
        gout = None
        cmd: PathCommand | None = None
        pc = time.perf_counter
        t_ap = t_plant = t_judge = t_log = 0.0  # the base ticks' stages since the last flush
        k = 0
        end = self._judge_start(x)
        while end is None:
            t = k * dt
            if s.suite is not None:
                # -- sense and fuse, a [[sensor]] list: each sensor at its own rate and
                # latency (sensing/suite.py), the laser aimed by the last guidance output
                if s.suite.due(k):
                    with clock("sensing"):
                        self._sense_suite(k, t, x, gout)
            elif sensor is not None and k % sensor_period == 0:
                # -- sense: the range image (Sec. III.B)
                with clock("sensing"):
                    frame = self._sense(k, x)
                # -- fuse: the inertial database recentred, the frame fused (Sec. III.C)
                with clock("database"):
                    self._fuse(t, x, frame)
                self._snapshot(t, x, frame)
            if k % guidance_period == 0:
                # -- guide: reference point, 2D range map, Fig. 3 path selection, Fig. 4
                # altitude profile (Sec. II.A), then the safety layer
                with clock("guidance"):
                    psi = self._occupy(x)
                yield GuidanceTick(k, t, x, psi, self.near_misses)
                with clock("guidance"):
                    gout = self._guide(t, x, psi)
                cmd = gout.command
            # -- slow loop (Eqs. 1-16, force inverse) and fast loop (attitude law, kinematic
            # inverse), each at its own rate (Sec. II.B): the stick
            # (the base tick's stages are timed inline: three `with clock(...)` blocks cost
            # ~4 us a tick, 2-4 % of the loop)
            c0 = pc()
            stick = ap.update(k, x, cmd)
            c1 = pc()
            t_ap += c1 - c0
            if k % log_period == 0:
                self._log(t, x, gout, self._clearance_at(k, x))
                c0, c1 = c1, pc()
                t_log += c1 - c0
            if progress is not None and k % progress_every == 0:
                progress(t, s.max_time_s, self.decisions)
                c1 = pc()
            # -- integrate: the 6-DOF helicopter over one base tick (Sec. III.A)
            x = self._integrate(k, t, x, stick, gout)
            c2 = pc()
            t_plant += c2 - c1
            k += 1
            # -- judge the state reached: envelope, goal, clearance to the true world
            end = self._judge(k, x)
            t_judge += pc() - c2
            if end is not None or k % guidance_period == 0:
                tot = clock.totals
                tot["autopilot"] += t_ap
                tot["plant"] += t_plant
                tot["judge"] += t_judge
                tot["logging"] += t_log
                t_ap = t_plant = t_judge = t_log = 0.0
        return self._finish(k, x, gout, *end)

    # ------------------------------------------------------------------ the steps
    def _begin(self) -> None:
        """The flight's memory: the log, the events, the judge's and the figures' state."""
        s = self.s
        sc = s.scenario
        sched = s.schedule
        self.dt = sched.dt
        self.n_ticks = int(math.ceil(s.max_time_s * sched.base_hz))
        self.judge_period = sched.periods["judge"]
        self.pending = None  # the sensor pipeline's frame being cast
        self.events: list[Event] = []
        self.snapshots: list[Snapshot] = []
        self.snap_i = 0
        self.decisions = 0
        self.mode_ticks: dict[Mode, int] = {}
        columns = NUMERIC_COLUMNS + (AUTOPILOT_COLUMNS if s.log_autopilot else ())
        self.rec = Recorder(self.n_ticks // sched.periods["log"] + 2, columns)
        state_columns = _STATE_COLUMNS + (AUTOPILOT_COLUMNS if s.log_autopilot else ())
        self._idx_state = self.rec.index(state_columns)
        self._idx_all = self.rec.index(state_columns + _GUIDANCE_COLUMNS)
        self.safety_state = None
        self.tail = tail_parts(s.body, s.body.half_width_m)
        self.gates = GateJudge(sc.gate, s.world.ground_height)
        # the judge (conservative advancement, see NEAR_MISS_M)
        self.div_att = math.radians(DIVERGED_ATTITUDE_DEG)
        self.r_body = _body_extent(s.body)
        self.next_check = 0
        self.clear_tick, self.clear = -1, math.inf  # the last clearance judged, its tick
        self.min_clear = math.inf
        self.near_misses = 0
        self.in_near = False
        self.near_t0 = 0.0
        self.near_min = math.inf
        # the flight's own figures, every base tick (sim.flight_stats), and the progress
        # along the route that "reached" needs: its end within goal_radius_m
        self.goal = np.asarray(sc.route.waypoints[-1], dtype=float)
        self.goal_r2 = sc.route.goal_radius_m**2 if s.end_at_goal else -1.0
        route = PreparedRoute.of(sc.route.waypoints)
        self.route_w, self.s_cum = route.waypoints_ne, route.s_cum_m
        self.route_length_m = float(self.s_cum[-1])
        self.progress_goal = self.route_length_m - sc.route.goal_radius_m
        self.window = float(sc.guidance_params().progress_window_m)
        self.tr = s.world.terrain.repr()
        self.skid = float(s.body.skid_below_cg_m)
        self.acc = new_accumulator(self.dt)

    def _sense(self, k: int, x: np.ndarray):
        """The range image at this pose; with the sensor pipeline (a named latency of one
        sensor period), the frame cast from the previous sensor tick's pose, and this tick's
        frame started on a helper thread (cast while the guidance, the autopilot and the
        plant run; joined, always, at the next sensor tick). The first frame is cast at once
        with the pipeline too: the sensor was on before the flight began."""
        sensor = self.s.sensor
        p_W, R_WB = x[SL_P], quat_to_dcm(x[SL_Q])
        if self.sensor_pipeline and k > 0:
            frame = self.pending.finish() if self.pending is not None else None
            self.pending = sensor.scan_start(p_W, R_WB)
            return frame
        return sensor.scan(p_W, R_WB)

    def _fuse(self, t: float, x: np.ndarray, frame) -> None:
        """The database recentred on the helicopter (its shifts are events), then the frame's
        points fused and the free space along its rays carved (Sec. III.C)."""
        db = self.s.database
        for sh in db.recenter((x[I_PN], x[I_PE])):
            self.events.append(Event(t, "database_shift", _shift_detail(sh)))
        if frame is not None:
            db.fuse(frame.points_W)
            db.carve(frame.origin_W, frame.points_W)

    def _snapshot(self, t: float, x: np.ndarray, frame) -> None:
        """The snapshots due by now (``fly(snapshots=...)``): the range image and the
        database as they are after this sensor tick."""
        times = self.snap_times
        while frame is not None and self.snap_i < len(times) and times[self.snap_i] <= t + 1e-9:
            db = self.s.database
            self.snapshots.append(
                Snapshot(
                    t=t,
                    range_image=frame.ranges.copy(),
                    db_heights=np.array(db.heights, copy=True),
                    db_seen=np.array(db.seen, copy=True),
                    db_origin_ne=tuple(float(v) for v in db.origin_ne),
                    p_W=x[SL_P].copy(),
                )
            )
            self.snap_i += 1

    def _occupy(self, x: np.ndarray) -> float:
        """The body is here: nothing in its footprint rises above its lowest point (the
        database's cells under it). Returns the heading."""
        psi = float(quat_to_euler(x[SL_Q])[2])
        occupy_body(self.s.database, self.s.body, self.tail, x[SL_P], psi)
        return psi

    def _guide(self, t: float, x: np.ndarray, psi: float):
        """The guidance law's cycle, then the safety layer; its events recorded."""
        s = self.s
        p_W, v_W = x[SL_P], x[SL_V]
        gout = s.guidance.update(p_W.copy(), v_W.copy(), psi, s.database)
        if s.safety is not None:
            gout, self.safety_state = s.safety.apply(gout, p_W, v_W, psi, s.database)
        for kind, detail in gout.events:
            self.events.append(Event(t, kind, detail))
            if kind != "pilot_alert":
                self.decisions += 1
        return gout

    def _integrate(self, k: int, t: float, x: np.ndarray, stick, gout) -> np.ndarray:
        """One base tick of the plant with the stick held; the tick counted in the mode in
        force (summary mode_time_s) and the [[gate]] crossings of the tick (sim/gates.py)."""
        x_prev0, x_prev1, x_prev2 = x[I_PN], x[I_PE], x[I_PD]
        x = self.s.helicopter.step(stick, self.dt)
        if k < self.n_ticks:
            mode = gout.mode
            self.mode_ticks[mode] = self.mode_ticks.get(mode, 0) + 1
        if self.gates:
            self.gates.step(t, self.dt, x_prev0, x_prev1, -x_prev2, x[I_PN], x[I_PE], -x[I_PD])
        return x

    def _judge_start(self, x: np.ndarray):
        """The start state: into the figures (no acceleration commanded yet) and judged for
        clearance as every state is."""
        gather_tick(self.acc, x, np.zeros(3), self.tr.kind, self.tr.fp, self.tr.waves,
                    self.tr.grid, self.skid, self.route_w, self.s_cum, self.window)  # fmt: skip
        return self._judge_clearance(0, x)

    def _judge(self, k: int, x: np.ndarray):
        """The verdict on the state reached at base tick ``k``, or None to fly on, in this
        order: the envelope (diverged); the goal (reached: the route flown to its end; the
        state at the goal is not judged further); the time (timeout: past the last tick);
        the clearance to the true world (collided)."""
        div_att = self.div_att
        if _diverged_code(x, div_att, DIVERGED_SPEED_MPS):
            bad = _diverged(x, div_att)
            if bad:
                return Outcome.DIVERGED, f"t = {k * self.dt:.2f} s: {bad}"
        # the state reached, with the a_c that was in force on the way (flight_stats)
        tr = self.tr
        gather_tick(self.acc, x, self.s.autopilot.a_c_W, tr.kind, tr.fp, tr.waves, tr.grid,
                    self.skid, self.route_w, self.s_cum, self.window)  # fmt: skip
        dn, de = x[I_PN] - self.goal[0], x[I_PE] - self.goal[1]
        if dn * dn + de * de <= self.goal_r2 and self.acc[FS_PROGRESS] >= self.progress_goal:
            return Outcome.REACHED, Outcome.REACHED.message
        if k > self.n_ticks:
            return Outcome.TIMEOUT, Outcome.TIMEOUT.message
        return self._judge_clearance(k, x)

    def _judge_clearance(self, k: int, x: np.ndarray):
        """Collision and near misses (the one collision path): the body's clearance to the
        true world at every slow-loop tick and whenever conservative advancement says it
        might have closed to NEAR_MISS_M (see there); collided at a clearance <= 0."""
        if not (k % self.judge_period == 0 or k >= self.next_check):
            return None
        t = k * self.dt
        clear = float(self.s.world.clearance(x[SL_P], quat_to_dcm(x[SL_Q]), self.s.body))
        self.clear_tick, self.clear = k, clear
        self.min_clear = min(self.min_clear, clear)
        self.next_check = k + _ticks_until_check(clear, x, self.r_body, self.dt)
        if clear < NEAR_MISS_M:
            if not self.in_near:
                # (an episode under way at t = 0 is the scene's start, not the flight's)
                self.near_misses += 1 if k > 0 else 0
                self.in_near = True
                self.near_min = clear
                self.near_t0 = t
            self.near_min = min(self.near_min, clear)
        elif self.in_near:
            self.in_near = False
            if self.near_t0 > 0.0:
                self.events.append(
                    Event(t, "near_miss", _near_detail(self.near_t0, t, self.near_min))
                )
        if clear <= 0.0:
            return Outcome.COLLIDED, _collision_message(t, x[SL_P])
        return None

    def _clearance_at(self, k: int, x: np.ndarray) -> float:
        """The clearance of the state of tick ``k`` for its log row: the judged one, or (a
        log tick the judge skipped) measured for the row alone."""
        if self.clear_tick == k:
            return self.clear
        return float(self.s.world.clearance(x[SL_P], quat_to_dcm(x[SL_Q]), self.s.body))

    def _finish(self, k: int, x: np.ndarray, gout, outcome: Outcome, message: str):
        """The end: the last state logged when the flight ended on it (reached: no clearance
        judged there; collided: the clearance that ended it), helpers stopped, the result."""
        s = self.s
        t = k * self.dt
        if outcome is Outcome.REACHED:
            self._log(t, x, gout, math.nan)
        elif outcome is Outcome.COLLIDED:
            self._log(t, x, gout, self.clear)
        if self.pending is not None:
            self.pending.finish()  # never leave a helper casting into the sensor's buffers
        if hasattr(s.world, "stop_threads"):
            s.world.stop_threads()  # no idle caster thread outlives the flight
        if self.in_near and self.near_t0 > 0.0:
            self.events.append(Event(t, "near_miss", _near_detail(self.near_t0, t, self.near_min)))
        self.stats = FlightStats.of(self.acc, self.skid)
        self.mode_time_s = {m: n * self.dt for m, n in self.mode_ticks.items()}
        flight_time = min(k, self.n_ticks) * self.dt
        if self.progress is not None:
            self.progress(flight_time, s.max_time_s, self.decisions)
        return self._result(outcome, message, flight_time)

    def _sense_suite(self, k: int, t: float, x: np.ndarray, gout) -> None:
        """A [[sensor]] suite's tick: the database recentred (its shifts are events), then
        every sensor due casts and every frame due is fused (sensing/suite.py); the snapshots
        due by now show the primary sensor's image, every sensor's latest image, and where
        the lasers looked."""
        suite, db = self.s.suite, self.s.database
        p_W = x[SL_P]
        for sh in db.recenter((p_W[0], p_W[1])):
            self.events.append(Event(t, "database_shift", _shift_detail(sh)))
        suite.tick(k, p_W, quat_to_dcm(x[SL_Q]), x[SL_V], gout)
        times = self.snap_times
        while self.snap_i < len(times) and times[self.snap_i] <= t + 1e-9:
            images = {name: f.image.copy() for name, f in suite.latest.items()}
            primary = images.get(suite.primary.name)
            looks = [a for tl, a in suite.laser_looks if tl <= t + 1e-9]
            self.snapshots.append(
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
            self.snap_i += 1

    # ------------------------------------------------------------------ rows and the result
    def _log(self, t, x, gout, clear: float) -> None:
        """The one log row builder: the values of _STATE_COLUMNS (and AUTOPILOT_COLUMNS when
        the setup asks for them), then _GUIDANCE_COLUMNS once there is a guidance output
        (NaN before)."""
        ap, db, rec = self.s.autopilot, self.s.database, self.rec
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
        if self.s.log_autopilot:
            att = ap.attitude_cmd_rad
            row += [
                float(ap.envelope_case),
                att[0] * RAD_TO_DEG,
                att[1] * RAD_TO_DEG,
                att[2] * RAD_TO_DEG,
                ap.collective_cmd,
                ap.wind_weight,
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

    def _result(self, outcome: Outcome, message: str, flight_time: float) -> FlightResult:
        s = self.s
        sc = s.scenario
        rec = self.rec
        n, e = rec.array("north_m"), rec.array("east_m")
        ground = s.world.ground_height(n, e)
        rec.set_column("h_terrain_m", ground)
        rec.set_column("h_agl_m", rec.array("h_m") - ground)
        rec.set_column("skid_agl_m", rec.array("h_m") - s.body.skid_below_cg_m - ground)
        rec.set_column("cross_track_m", cross_track(n, e, self.route_w))
        # Flown specific force (acceleration less gravity, the quantity a_c commands, Eq. 5),
        # from the logged velocity by central differences.
        t = rec.array("t_s")
        g = s.helicopter.params.g_mps2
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
            events=self.events,
            min_clearance_m=self.min_clear,
            flight_time_s=flight_time,
            wall_time_s=wall,
            version=__version__,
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
            events=self.events,
            summary=summary,
            snapshots=self.snapshots,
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
    "fly_setup",
    "prepare",
]
