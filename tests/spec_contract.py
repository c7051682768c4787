"""What docs/spec/cli.md promises, written once for the tests that check it."""

from __future__ import annotations

# "What noe fly writes": summary.json keys and the log.parquet columns named there.
SUMMARY_KEYS = (
    "scenario",
    "outcome",
    "collided",
    "flight_time_s",
    "distance_m",
    "min_clearance_m",
    "mean_agl_m",
    "max_agl_m",
    "max_cross_track_m",
    "max_bank_deg",
    "max_pitch_deg",
    "max_accel_mps2",
    "events",
    "counts",
    "wall_time_s",
    "realtime_factor",
    "version",
)
LOG_COLUMNS = ("t_s", "north_m", "east_m", "h_m", "h_agl_m", "speed_mps", "mode")
EVENT_KINDS = ("direct", "turn_left", "turn_right", "hover_turn", "contour", "database_shift")
OUTCOMES = ("reached", "collided", "timeout", "diverged")
