"""summary.json from a flight's own figures and events (keys of docs/spec/cli.md); the
log's cross-track column."""

from __future__ import annotations

from collections import Counter

import numpy as np

from noeflight.sim.flight_stats import FlightStats


def cross_track(n: np.ndarray, e: np.ndarray, route_ne: np.ndarray) -> np.ndarray:
    """Horizontal distance of each point from the piecewise-linear route (vectorised)."""
    p = np.stack([n, e], axis=1)[:, None, :]  # (N, 1, 2)
    a = route_ne[:-1][None, :, :]  # (1, S, 2)
    b = route_ne[1:][None, :, :]
    ab = b - a
    L2 = np.sum(ab * ab, axis=2)
    s = np.clip(np.sum((p - a) * ab, axis=2) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    d = p - (a + s[..., None] * ab)
    return np.sqrt(np.min(np.sum(d * d, axis=2), axis=1))


def summarise(
    *,
    scenario: str,
    outcome: str,
    stats: FlightStats,
    mode_time_s: dict[str, float],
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
        "mode_time_s": {k: round(v, 6) for k, v in sorted(mode_time_s.items())},
        "contour_frac": mode_time_s.get("contour", 0.0) / flown if flown > 0.0 else 0.0,
        "events": [ev.to_dict() for ev in events],
        "counts": dict(sorted(kinds.items())),
        "wall_time_s": float(wall_time_s),
        "realtime_factor": float(flight_time_s / wall_time_s) if wall_time_s > 0 else 0.0,
        "version": version,
    }
