"""The time history: one row per autopilot (slow-loop) step, in preallocated arrays."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

# The flown state, the sticks and the commanded acceleration: the first part of every time
# history (the closed loop's log.parquet and the open-air demonstration's openair.parquet).
STATE_COLUMNS = (
    "t_s",
    "north_m",
    "east_m",
    "h_m",  # altitude of the centre of gravity, up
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
)

# Numeric columns of log.parquet, SI with the unit in the name (degrees only for display
# angles). The spec requires t_s, north_m, east_m, h_m, h_agl_m, speed_mps and mode.
NUMERIC_COLUMNS = (
    *STATE_COLUMNS[:4],
    "h_agl_m",  # centre of gravity above the true ground
    "skid_agl_m",  # lowest point of the body (skids) above the true ground
    *STATE_COLUMNS[4:],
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
    "room_m",  # the safety layer's known-free room along the commanded direction (issue 9)
    "room_velocity_m",  # ... along the velocity (NaN at a hover)
    "tilt_max_deg",  # the safety layer's NOE attitude limit
    "nose_turn",  # 1 when the safety layer turned the nose to the commanded direction
    "h_terrain_m",  # true terrain under the helicopter
    "h_db_m",  # inertial-database altitude under the helicopter
    "clearance_m",  # body to true world (NaN where not evaluated)
    "cross_track_m",
)

# The autopilot's inner commands, logged after the columns above when the flight asks for
# them (``sim.loop.FlightSetup.log_autopilot``: the open-air flights' openair.parquet).
AUTOPILOT_COLUMNS = (
    "envelope_case",  # control.envelope.EnvelopeCase value (Eqs. 6-16)
    "phi_cmd_deg",  # attitude command of the force inverse
    "theta_cmd_deg",
    "psi_cmd_deg",
    "coll_cmd",  # collective stick of the force inverse
    "wind_weight",  # force inverse: 0 heading frame, 1 wind frame
)


class Recorder:
    """Preallocated columns (one contiguous float64 array each, rows of one 2D block) and
    the mode per row; ``columns``: the numeric columns in their order (default
    ``NUMERIC_COLUMNS``, the log.parquet of docs/spec/cli.md).

    Two ways to add a row: ``append(mode, {column: value})``, or, on the closed loop's hot
    path, ``append_values(mode, index, values)`` with ``index = recorder.index(columns)``
    computed once: one fancy-index store instead of a dict and a loop (the row costs ~3 us
    instead of ~20 us; the stored values are the same).
    """

    def __init__(self, capacity: int, columns: tuple[str, ...] = NUMERIC_COLUMNS):
        self._cap = max(1, int(capacity))
        self._columns = tuple(columns)
        self._col = {c: k for k, c in enumerate(self._columns)}
        self._alloc(self._cap)
        self._mode = np.empty(self._cap, dtype=object)
        self.n = 0

    def _alloc(self, cap: int) -> None:
        block = np.full((len(self._columns), cap), np.nan)
        if hasattr(self, "_block"):
            block[:, : self._block.shape[1]] = self._block
        self._block = block
        self._data = {c: block[k] for c, k in self._col.items()}

    def reset(self) -> None:
        self._block.fill(np.nan)
        self.n = 0

    def _grow(self) -> None:
        """Double the capacity (rare: capacity is sized from max_time_s)."""
        self._alloc(2 * self._cap)
        self._mode = np.concatenate([self._mode, np.empty(self._cap, dtype=object)])
        self._cap *= 2

    def index(self, columns) -> np.ndarray:
        """Row positions of ``columns`` for ``append_values``."""
        return np.array([self._col[c] for c in columns], dtype=np.intp)

    def append(self, mode: str, values: dict[str, float]) -> None:
        i = self.n
        if i >= self._cap:
            self._grow()
        data = self._data
        for c, v in values.items():
            data[c][i] = v
        self._mode[i] = mode
        self.n = i + 1

    def append_values(self, mode: str, index: np.ndarray, values) -> None:
        """A row: ``values[k]`` into column ``index[k]`` (the others stay NaN)."""
        i = self.n
        if i >= self._cap:
            self._grow()
        self._block[index, i] = values
        self._mode[i] = mode
        self.n = i + 1

    def set_last(self, index: np.ndarray, values) -> None:
        """More values for the last row (e.g. the guidance's, when there is a guidance)."""
        self._block[index, self.n - 1] = values

    def last(self, column: str) -> float:
        return float(self._data[column][self.n - 1])

    def array(self, column: str) -> np.ndarray:
        return self._data[column][: self.n]

    @property
    def columns(self) -> tuple[str, ...]:
        return self._columns

    def set_column(self, column: str, values: np.ndarray) -> None:
        """Fill a whole column at the end (values computed vectorised over the flight)."""
        self._data[column][: self.n] = values

    def to_table(self) -> pa.Table:
        """The log as an Arrow table: float64 columns and ``mode`` dictionary-encoded (its
        values in order of first appearance). Built from the buffers: ``pa.array`` of a
        numpy array or a list makes pyarrow import pandas to check for pandas types (0.3-0.8
        s of a ``noe fly``); the table is the same (tests/test_recorder.py)."""
        n = self.n
        names = list(self._data)
        cols = [_float_array(self._data[c][:n]) for c in names]
        modes = self._mode[:n]
        if not all(isinstance(m, str) for m in modes):
            cols.append(pa.array(list(modes), type=pa.string()).dictionary_encode())
        else:
            first: dict[str, int] = {}
            codes = np.fromiter((first.setdefault(m, len(first)) for m in modes), np.int32, n)
            words = [m.encode("utf-8") for m in first]
            offsets = np.zeros(len(words) + 1, dtype=np.int32)
            offsets[1:] = np.cumsum([len(w) for w in words])
            values = pa.StringArray.from_buffers(
                len(words), pa.py_buffer(offsets), pa.py_buffer(b"".join(words))
            )
            indices = pa.Array.from_buffers(pa.int32(), n, [None, pa.py_buffer(codes)])
            cols.append(pa.DictionaryArray.from_arrays(indices, values))
        return pa.Table.from_arrays(cols, names=[*names, "mode"])


def _float_array(a: np.ndarray) -> pa.Array:
    """A float64 Arrow array of ``a`` (NaN stays NaN, no nulls), without ``pa.array``."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return pa.Array.from_buffers(pa.float64(), len(a), [None, pa.py_buffer(a)])
