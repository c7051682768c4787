"""A synthetic flight result: test input for the pictures, and a size/time yardstick.

Not a simulation: a made-up but self-consistent time history (a track along a straight
route over flat ground that swerves round the trees on it), with events and a snapshot,
in exactly the form the closed loop returns (``noeflight.sim.result.FlightResult``).
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from noeflight.guidance.modes import Mode
from noeflight.sim.recorder import NUMERIC_COLUMNS
from noeflight.sim.result import Event, FlightResult, Snapshot
from noeflight.units import FT_TO_M, KT_TO_MPS, RAD_TO_DEG

LOG_RATE_HZ = 20.0  # one row per slow-loop step (AutopilotParams.slow_rate_hz)
SPEED_KT = 15.0  # the paper's nominal speed
CLEARANCE_FT = 10.0  # the paper's nominal clearance
SWERVE_HALF_LENGTH_M = 30.0  # the track leaves the route this far before a tree
SWERVE_SIDE_M = 4.0  # ... and passes it at crown radius plus this
DB_CELLS = 350  # the inertial database, Sec. III.C: 350 x 350 cells of 2 m
DB_CELL_M = 2.0
SENSOR_PIXELS = 128  # Sec. III.B: 128 x 128


def _toml(name: str, length_m: float, trees: list[tuple[float, float, float, float]]) -> str:
    lines = [
        f'name = "{name}"',
        'description = "synthetic test flight: straight route over flat ground"',
        "seed = 1",
        "",
        "[flight]",
        f"speed_kt = {SPEED_KT:g}",
        f"clearance_ft = {CLEARANCE_FT:g}",
        "start = [0, 0]",
        "max_time_s = 600",
        "",
        "[route]",
        f"waypoints = [[0, 0], [{length_m:g}, 0]]",
        "goal_radius_m = 15",
        "",
        "[terrain]",
        'kind = "flat"',
        "elevation_m = 0",
    ]
    for n, e, h, r in trees:
        lines += ["", "[[tree]]", f"at = [{n:g}, {e:g}]", f"height_m = {h:g}"]
        lines += [f"crown_radius_m = {r:g}"]
    return "\n".join(lines) + "\n"


def synthetic_result(
    *,
    n_trees: int = 2,
    length_m: float = 300.0,
    seed: int = 0,
    n_snapshots: int = 1,
    name: str = "synthetic",
) -> FlightResult:
    """A flight along north from (0, 0) to (length_m, 0) past ``n_trees`` trees.

    With the default two trees, one stands on the route at 1/3 of the way (the track swerves
    right round it) and one beside the route at 2/3 (the track passes it straight).
    """
    rng = np.random.default_rng(seed)
    trees: list[tuple[float, float, float, float]] = []
    if n_trees >= 1:
        trees.append((length_m / 3.0, 0.0, 12.0, 3.0))
    if n_trees >= 2:
        trees.append((2.0 * length_m / 3.0, -15.0, 10.0, 2.5))
    for _ in range(max(0, n_trees - 2)):  # more trees, off the route, in two bands
        side = rng.choice([-1.0, 1.0])
        trees.append(
            (
                round(float(rng.uniform(0.0, length_m)), 2),
                round(float(side * rng.uniform(20.0, 120.0)), 2),
                round(float(rng.uniform(8.0, 15.0)), 2),
                round(float(rng.uniform(2.0, 4.0)), 2),
            )
        )
    v = SPEED_KT * KT_TO_MPS
    duration = length_m / v
    t = np.arange(0.0, duration, 1.0 / LOG_RATE_HZ)
    north = v * t
    # Swerve right (east) round the first tree: a raised-cosine bump in east over +-30 m.
    east = np.zeros_like(t)
    if trees:
        tn, _te, _th, tr = trees[0]
        s = (north - tn) / SWERVE_HALF_LENGTH_M
        bump = np.where(np.abs(s) < 1.0, 0.5 * (1.0 + np.cos(np.pi * s)), 0.0)
        east = (tr + SWERVE_SIDE_M) * bump
    clearance = CLEARANCE_FT * FT_TO_M
    h = clearance + 0.3 * np.sin(2 * np.pi * t / 20.0)
    dt = 1.0 / LOG_RATE_HZ
    vn = np.gradient(north, dt)
    ve = np.gradient(east, dt)
    vd = -np.gradient(h, dt)
    psi = np.arctan2(ve, vn)
    an, ae = np.gradient(vn, dt), np.gradient(ve, dt)
    phi = np.arctan2(an * -np.sin(psi) + ae * np.cos(psi), 9.80665)
    cols = {c: np.full(t.size, np.nan) for c in NUMERIC_COLUMNS}
    cols.update(
        t_s=t,
        north_m=north,
        east_m=east,
        h_m=h,
        h_agl_m=h,
        skid_agl_m=h - 1.2,
        speed_mps=np.sqrt(vn**2 + ve**2 + vd**2),
        vn_mps=vn,
        ve_mps=ve,
        vd_mps=vd,
        phi_deg=phi * RAD_TO_DEG,
        theta_deg=np.full(t.size, -2.0),
        psi_deg=psi * RAD_TO_DEG,
        p_dps=np.gradient(phi * RAD_TO_DEG, dt),
        q_dps=np.zeros(t.size),
        r_dps=np.gradient(np.unwrap(psi) * RAD_TO_DEG, dt),
        stick_long=0.05 * np.ones(t.size),
        stick_lat=0.3 * np.tanh(phi * 5),
        stick_coll=0.5 + 0.02 * np.sin(2 * np.pi * t / 20.0),
        stick_ped=0.1 * np.tanh(np.gradient(psi, dt)),
        ac_n_mps2=an,
        ac_e_mps2=ae,
        ac_d_mps2=np.full(t.size, -9.80665),
        ad_n_mps2=an * 1.1,
        ad_e_mps2=ae * 1.1,
        ad_d_mps2=np.full(t.size, -9.80665),
        af_n_mps2=np.roll(an, 4),
        af_e_mps2=np.roll(ae, 4),
        af_d_mps2=np.full(t.size, -9.80665) + 0.05 * np.sin(t),
        k_envelope=np.ones(t.size),
        ref_n_m=north + v * 4.0,
        ref_e_m=np.zeros(t.size),
        path_end_n_m=north + v * 4.0,
        path_end_e_m=east,
        h_cmd_m=np.full(t.size, clearance),
        speed_cmd_mps=np.full(t.size, v),
        safe_speed_mps=np.full(t.size, 1.5 * v),
        h_terrain_m=np.zeros(t.size),
        h_db_m=np.where(t > 2.0, 0.0, np.nan),
        clearance_m=np.full(t.size, 5.0),
        cross_track_m=np.abs(east),
    )
    # Decisions: direct, then turn right round the first tree, then direct again.
    modes = np.array([Mode.DIRECT] * t.size, dtype=object)
    events = [Event(0.0, Mode.DIRECT, "clear path to the reference point")]
    if trees:
        t_turn = (trees[0][0] - SWERVE_HALF_LENGTH_M) / v
        t_back = (trees[0][0] + 0.5 * SWERVE_HALF_LENGTH_M) / v
        modes[(t >= t_turn) & (t < t_back)] = Mode.TURN_RIGHT
        events += [
            Event(
                round(t_turn, 3), Mode.TURN_RIGHT, "reference point blocked; right turning point"
            ),
            Event(round(t_back, 3), Mode.DIRECT, "clear path to the reference point"),
        ]
    events.append(Event(round(0.5 * duration, 3), "database_shift", "north by 100 m"))
    events.sort(key=lambda ev: ev.t)
    table_cols = {c: pa.array(a) for c, a in cols.items()}
    table_cols["mode"] = pa.array(list(modes), type=pa.string()).dictionary_encode()
    log = pa.table(table_cols)

    snapshots = []
    for k in range(n_snapshots):
        ts = duration * (k + 1) / (n_snapshots + 1)
        i = int(np.searchsorted(t, ts))
        p = np.array([north[i], east[i], -h[i]])
        # Range image: ground ahead (rows below the horizon), no return above it (inf).
        rows = np.arange(SENSOR_PIXELS)[:, None] * np.ones((1, SENSOR_PIXELS))
        rng_img = np.where(rows > 40, 250.0 * 40.0 / np.maximum(rows, 41.0), np.inf)
        origin = (float(north[i] - 350.0), float(east[i] - 350.0))
        dbh = np.zeros((DB_CELLS, DB_CELLS))
        seen = np.zeros((DB_CELLS, DB_CELLS), dtype=bool)
        seen[175:260, 150:200] = True  # a wedge ahead of the helicopter
        for tn, te, th, tr in trees:  # the trees into the database as discs of their height
            ii = (tn - origin[0]) / DB_CELL_M
            jj = (te - origin[1]) / DB_CELL_M
            I, J = np.ogrid[:DB_CELLS, :DB_CELLS]
            disc = (I - ii) ** 2 + (J - jj) ** 2 <= (tr / DB_CELL_M) ** 2
            dbh[disc] = th
        snapshots.append(Snapshot(float(t[i]), rng_img, dbh, seen, origin, p))

    from collections import Counter

    summary = {
        "scenario": name,
        "outcome": "reached",
        "outcome_message": "came within goal_radius_m of the last waypoint",
        "collided": False,
        "flight_time_s": float(t[-1]),
        "distance_m": float(np.sum(np.hypot(np.diff(north), np.diff(east)))),
        "min_clearance_m": 5.0,
        "mean_agl_m": float(np.mean(h)),
        "max_agl_m": float(np.max(h)),
        "max_cross_track_m": float(np.max(np.abs(east))),
        "max_bank_deg": float(np.max(np.abs(phi)) * RAD_TO_DEG),
        "max_pitch_deg": 2.0,
        "max_accel_mps2": float(np.max(np.sqrt(an**2 + ae**2 + 9.80665**2))),
        "events": [ev.to_dict() for ev in events],
        "counts": dict(sorted(Counter(ev.kind for ev in events).items())),
        "wall_time_s": 1.0,
        "realtime_factor": float(t[-1]),
        "version": "0.1.0",
    }
    return FlightResult(name, _toml(name, length_m, trees), log, events, summary, snapshots)
