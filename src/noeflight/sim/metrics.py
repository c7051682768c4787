"""summary.json from a flight's own figures and events (keys of docs/spec/cli.md); the
log's cross-track column."""

from __future__ import annotations

from collections import Counter

import numpy as np

from noeflight.guidance.modes import Mode
from noeflight.sim.flight_stats import FlightStats, polyline_distances


def cross_track(n: np.ndarray, e: np.ndarray, route_ne: np.ndarray) -> np.ndarray:
    """Horizontal distance of each point from the piecewise-linear route
    (``flight_stats.polyline_distance``, the one polyline distance)."""

    def f64(a):
        return np.ascontiguousarray(a, dtype=np.float64)

    return polyline_distances(f64(route_ne).reshape(-1, 2), f64(n).ravel(), f64(e).ravel())


def summarise(
    *,
    scenario: str,
    outcome: str,
    stats: FlightStats,
    mode_time_s: dict[Mode, float],
    route_length_m: float,
    events: list,
    min_clearance_m: float,
    flight_time_s: float,
    wall_time_s: float,
    version: str,
    message: str = "",
) -> dict:
    """The summary of a flight from its own figures (``sim.flight_stats``, gathered at every
    plant tick; ``mode_time_s``, the time each guidance mode was in force), never from the
    log's rows: the same flight logged at any ``sim.log_rate_hz`` has the same summary."""
    kinds = Counter(ev.kind for ev in events)
    flown = float(flight_time_s)
    return {
        "scenario": scenario,
        "outcome": outcome,
        "outcome_message": message,
        "collided": outcome == "collided",
        "flight_time_s": round(flown, 6),
        "distance_m": stats.distance_m,
        "route_length_m": float(route_length_m),
        "progress_m": stats.progress_m,
        "min_clearance_m": float(min_clearance_m),
        "mean_agl_m": stats.mean_agl_m,
        "max_agl_m": stats.max_agl_m,
        "min_skid_agl_m": stats.min_skid_agl_m,
        "mean_skid_agl_m": stats.mean_skid_agl_m,
        "max_cross_track_m": stats.max_cross_track_m,
        "max_bank_deg": stats.max_bank_deg,
        "max_pitch_deg": stats.max_pitch_deg,
        "max_speed_mps": stats.max_speed_mps,
        "max_accel_mps2": stats.max_accel_mps2,
        "rms_jerk_mps3": stats.rms_jerk_mps3,
        "mode_time_s": {k: round(v, 6) for k, v in sorted(mode_time_s.items())},
        "contour_frac": mode_time_s.get(Mode.CONTOUR, 0.0) / flown if flown > 0.0 else 0.0,
        "events": [ev.to_dict() for ev in events],
        "counts": dict(sorted(kinds.items())),
        "wall_time_s": float(wall_time_s),
        "realtime_factor": float(flight_time_s / wall_time_s) if wall_time_s > 0 else 0.0,
        "version": version,
    }


# Stick activity (the limit cycle of fig7's avoidance turns). A stick is at a
# travel limit within STICK_AT_LIMIT_FRAC of its travel of it; a *flip* is a move from one
# travel limit to the other within STICK_FLIP_WINDOW_S (a pilot never does that in a turn).
STICK_AT_LIMIT_FRAC = 0.02
STICK_FLIP_WINDOW_S = 0.5
STICK_CHANNELS = ("long", "lat", "coll", "ped")


def stick_activity(t: np.ndarray, stick: np.ndarray, lo: float, hi: float) -> dict[str, float]:
    """One stick's time history (uniform rows ``t``): ``flips`` (limit to limit within
    STICK_FLIP_WINDOW_S), ``at_limit_s`` (time within STICK_AT_LIMIT_FRAC of a limit),
    ``rate_rms`` (root mean square of the stick rate, travel units per second)."""
    t = np.asarray(t, dtype=float)
    s = np.asarray(stick, dtype=float)
    if t.size < 2:
        return {"flips": 0, "at_limit_s": 0.0, "rate_rms": 0.0}
    dt = float(np.median(np.diff(t)))
    tol = STICK_AT_LIMIT_FRAC * (hi - lo)
    side = np.where(s >= hi - tol, 1, np.where(s <= lo + tol, -1, 0))
    hits = np.flatnonzero(side)
    flips = 0
    for a, b in zip(hits[:-1], hits[1:], strict=True):
        if side[a] != side[b] and t[b] - t[a] <= STICK_FLIP_WINDOW_S:
            flips += 1
    rate = np.diff(s) / np.diff(t)
    return {
        "flips": flips,
        "at_limit_s": float(np.count_nonzero(side) * dt),
        "rate_rms": float(np.sqrt(np.mean(rate * rate))),
    }


def sticks_activity(log, lo, hi, t0: float = -np.inf, t1: float = np.inf) -> dict[str, dict]:
    """``stick_activity`` of the four sticks of a log (``log.parquet``'s columns) between t0
    and t1; ``lo``, ``hi``: the travel limits per channel (the vehicle's actuator_min/max)."""
    t = np.asarray(log.column("t_s").to_numpy(), dtype=float)
    m = (t >= t0) & (t <= t1)
    return {
        ch: stick_activity(t[m], log.column(f"stick_{ch}").to_numpy()[m], lo[i], hi[i])
        for i, ch in enumerate(STICK_CHANNELS)
    }
