"""summary.json from a flight's log and events (keys of docs/spec/cli.md)."""

from __future__ import annotations

from collections import Counter

import numpy as np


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
    log: dict[str, np.ndarray],
    events: list,
    min_clearance_m: float,
    flight_time_s: float,
    wall_time_s: float,
    version: str,
    message: str = "",
) -> dict:
    n, e = log["north_m"], log["east_m"]
    distance = float(np.sum(np.hypot(np.diff(n), np.diff(e)))) if n.size > 1 else 0.0
    agl = log["h_agl_m"]
    ac = np.sqrt(log["ac_n_mps2"] ** 2 + log["ac_e_mps2"] ** 2 + log["ac_d_mps2"] ** 2)
    kinds = Counter(ev.kind for ev in events)

    def fmax(a: np.ndarray) -> float:
        a = a[np.isfinite(a)]
        return float(np.max(a)) if a.size else 0.0

    return {
        "scenario": scenario,
        "outcome": outcome,
        "outcome_message": message,
        "collided": outcome == "collided",
        "flight_time_s": round(float(flight_time_s), 6),
        "distance_m": distance,
        "min_clearance_m": float(min_clearance_m),
        "mean_agl_m": float(np.mean(agl)) if agl.size else 0.0,
        "max_agl_m": fmax(agl),
        "min_skid_agl_m": float(np.min(log["skid_agl_m"])) if agl.size else 0.0,
        "max_cross_track_m": fmax(log["cross_track_m"]),
        "max_bank_deg": fmax(np.abs(log["phi_deg"])),
        "max_pitch_deg": fmax(np.abs(log["theta_deg"])),
        "max_accel_mps2": fmax(ac),
        "events": [ev.to_dict() for ev in events],
        "counts": dict(sorted(kinds.items())),
        "wall_time_s": float(wall_time_s),
        "realtime_factor": float(flight_time_s / wall_time_s) if wall_time_s > 0 else 0.0,
        "version": version,
    }
