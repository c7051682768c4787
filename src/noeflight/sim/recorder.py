"""The time history: one row per autopilot (slow-loop) step, in preallocated arrays."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

# Numeric columns of log.parquet, SI with the unit in the name (degrees only for display
# angles). The spec requires t_s, north_m, east_m, h_m, h_agl_m, speed_mps and mode.
NUMERIC_COLUMNS = (
    "t_s",
    "north_m",
    "east_m",
    "h_m",  # altitude of the centre of gravity, up
    "h_agl_m",  # centre of gravity above the true ground
    "skid_agl_m",  # lowest point of the body (skids) above the true ground
    "speed_mps",  # ground speed, 3D
    "vn_mps",
    "ve_mps",
    "vd_mps",
    "phi_deg",
    "theta_deg",
    "psi_deg",
    "p_dps",
    "q_dps",
    "r_dps",
    "stick_long",
    "stick_lat",
    "stick_coll",
    "stick_ped",
    "ac_n_mps2",  # commanded acceleration a_c (Eq. 5, after the envelope), W
    "ac_e_mps2",
    "ac_d_mps2",
    "ad_n_mps2",  # desired acceleration a_d (Eqs. 3-4), before the envelope
    "ad_e_mps2",
    "ad_d_mps2",
    "af_n_mps2",  # flown specific force (acceleration minus gravity), W
    "af_e_mps2",
    "af_d_mps2",
    "k_envelope",  # the k of Eq. (9) (1 when the envelope left a_d untouched)
    "ref_n_m",  # reference point
    "ref_e_m",
    "path_end_n_m",  # end of the selected 2D path segment
    "path_end_e_m",
    "h_cmd_m",  # commanded altitude (-r_zd)
    "speed_cmd_mps",  # V_d after the safe-speed limit
    "safe_speed_mps",
    "h_terrain_m",  # true terrain under the helicopter
    "h_db_m",  # inertial-database altitude under the helicopter
    "clearance_m",  # body to true world (NaN where not evaluated)
    "cross_track_m",
)


class Recorder:
    def __init__(self, capacity: int):
        self._cap = int(capacity)
        self._data = {c: np.full(self._cap, np.nan) for c in NUMERIC_COLUMNS}
        self._mode = np.empty(self._cap, dtype=object)
        self.n = 0

    def reset(self) -> None:
        for a in self._data.values():
            a.fill(np.nan)
        self.n = 0

    def append(self, mode: str, values: dict[str, float]) -> None:
        i = self.n
        if i >= self._cap:  # grow (rare: capacity is sized from max_time_s)
            for c, a in self._data.items():
                self._data[c] = np.concatenate([a, np.full(self._cap, np.nan)])
            self._mode = np.concatenate([self._mode, np.empty(self._cap, dtype=object)])
            self._cap *= 2
        data = self._data
        for c, v in values.items():
            data[c][i] = v
        self._mode[i] = mode
        self.n = i + 1

    def last(self, column: str) -> float:
        return float(self._data[column][self.n - 1])

    def array(self, column: str) -> np.ndarray:
        return self._data[column][: self.n]

    @property
    def columns(self) -> tuple[str, ...]:
        return NUMERIC_COLUMNS

    def set_column(self, column: str, values: np.ndarray) -> None:
        """Fill a whole column at the end (values computed vectorised over the flight)."""
        self._data[column][: self.n] = values

    def to_table(self) -> pa.Table:
        cols = {c: pa.array(a[: self.n]) for c, a in self._data.items()}
        cols["mode"] = pa.array(list(self._mode[: self.n]), type=pa.string()).dictionary_encode()
        return pa.table(cols)
