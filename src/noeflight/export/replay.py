"""What a replay shows, read from a saved flight folder (``noe fly``'s, docs/outputs.md).

The folder holds the time history (``log.parquet``), the events (``summary.json``) and the
scenario with every default explicit (``scenario.toml``), from which the world is rebuilt
(deterministic: same seed, same trees). The range images and the inertial database over time
are not saved by ``noe fly`` (only at ``--snapshots`` times); the replay flies the scenario
again through the same loop (``sim.loop.flight_cycles``) and records them, then checks that the
flight it re-flew is the saved one, bit for bit (``log.parquet``'s ``north_m``, ``east_m``,
``h_m``): a folder written by another version of the code is refused, not shown with images of
a different flight. ``sensor=False`` skips the re-flight (meshes, track and events only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from noeflight.scenario.errors import ScenarioError
from noeflight.scenario.load import load_scenario
from noeflight.scenario.schema import Scenario
from noeflight.sensing.rangefinder import pixel_rays_S
from noeflight.sim.loop import flight_cycles, prepare
from noeflight.sim.result import LOG_FILE, SCENARIO_FILE, FlightResult


@dataclass(frozen=True)
class ExportParams:
    """How much of the flight a replay carries (the one place of these defaults)."""

    range_image_period_s: float = 0.5  # every 5th range image (the sensor's 10 Hz)
    database_period_s: float = 2.0  # the 350 x 350 database height map
    pose_period_s: float = 0.05  # every log row (the autopilot's 20 Hz)


@dataclass
class RangeImageRecord:
    t_s: float
    depth_m: np.ndarray  # (P, P) float32 z-depth along the boresight, 0 where no return
    p_W: np.ndarray  # centre of gravity (W) at the frame's pose
    R_WB: np.ndarray


@dataclass
class DatabaseRecord:
    t_s: float
    heights_m: np.ndarray  # (N, N) float32, up; [i, j] = (north, east)
    seen: np.ndarray  # (N, N) bool: known (a return or looked over)
    origin_ne: tuple[float, float]
    cell_m: float


@dataclass
class Replay:
    folder: Path
    result: FlightResult
    scenario: Scenario
    world: object
    body: object
    sensor_params: object
    range_images: list[RangeImageRecord] = field(default_factory=list)
    databases: list[DatabaseRecord] = field(default_factory=list)

    def focal_px(self) -> float:
        sp = self.sensor_params
        return 0.5 * sp.pixels / math.tan(0.5 * math.radians(sp.fov_deg))


class _RecordingSensor:
    """The flight's sensor, keeping a copy of every ``every``-th frame. The loop calls
    ``scan`` or ``scan_start`` once per sensor tick from t = 0, so the n-th call is at
    n sensor periods (a pipelined frame is kept with the time and pose it was cast at)."""

    def __init__(self, sensor, every: int, cos_boresight: np.ndarray, period_s: float) -> None:
        self._sensor = sensor
        self._every = every
        self._cos = cos_boresight
        self._period_s = period_s
        self._calls = 0
        self.frames: list[RangeImageRecord] = []

    def _next(self) -> tuple[float, bool]:
        n = self._calls
        self._calls += 1
        return n * self._period_s, n % self._every == 0

    def _keep(self, frame, t_s: float) -> None:
        depth = np.where(np.isfinite(frame.ranges), frame.ranges * self._cos, 0.0)
        R = np.asarray(frame.R_WB, dtype=float)
        p = np.asarray(frame.origin_W, dtype=float) - R @ self._sensor.mount_B
        self.frames.append(RangeImageRecord(t_s, depth.astype(np.float32), p, R))

    def scan(self, p_W, R_WB):
        t_s, keep = self._next()
        frame = self._sensor.scan(p_W, R_WB)
        if keep:
            self._keep(frame, t_s)
        return frame

    def scan_start(self, p_W, R_WB):
        t_s, keep = self._next()
        return _Kept(self, self._sensor.scan_start(p_W, R_WB), t_s if keep else None)

    def settle(self) -> None:
        self._sensor.settle()


class _Kept:
    def __init__(self, owner: _RecordingSensor, pending, t_s: float | None) -> None:
        self._owner, self._pending, self._t_s = owner, pending, t_s

    def finish(self):
        frame = self._pending.finish()
        if self._t_s is not None:
            self._owner._keep(frame, self._t_s)
            self._t_s = None
        return frame


def load_replay(folder: Path, params: ExportParams | None = None, sensor: bool = True) -> Replay:
    """The replay of a flight folder (module docstring). Raises ``ScenarioError`` (one line,
    naming the file) for a folder that is not a whole flight folder or a different flight."""

    P = params if params is not None else ExportParams()
    folder = Path(folder)
    if not folder.is_dir():
        raise ScenarioError([f"{folder}: not a folder (give a flight folder of `noe fly`)"])
    result = FlightResult.load(folder)
    scenario = load_scenario(str(folder / SCENARIO_FILE))
    setup = prepare(scenario)
    replay = Replay(folder, result, scenario, setup.world, setup.body, scenario.sensor_params())
    if not sensor:
        return replay
    sp = replay.sensor_params
    cos = pixel_rays_S(sp.pixels, math.radians(sp.fov_deg))[:, :, 0].astype(np.float32)
    every = max(1, int(round(P.range_image_period_s * sp.rate_hz)))
    rec = _RecordingSensor(setup.sensor, every, cos, 1.0 / sp.rate_hz)
    setup.sensor = rec
    db_every = max(1, int(round(P.database_period_s / setup.schedule.dt)))
    cycles = flight_cycles(setup)
    db = setup.database
    next_db = 0
    try:
        while True:
            tick = next(cycles)
            if tick.k >= next_db:
                replay.databases.append(
                    DatabaseRecord(
                        tick.t_s,
                        np.array(db.heights, copy=True),
                        db.known(),
                        tuple(float(v) for v in db.origin_ne),
                        float(db.cell_m),
                    )
                )
                next_db = tick.k + db_every
    except StopIteration as end:
        again: FlightResult = end.value
    _same_flight(folder / LOG_FILE, result, again)
    replay.range_images = rec.frames
    return replay


def _same_flight(path: Path, saved: FlightResult, again: FlightResult) -> None:
    for col in ("north_m", "east_m", "h_m"):
        a, b = saved.column(col), again.column(col)
        if a.shape != b.shape or a.tobytes() != b.tobytes():
            raise ScenarioError(
                [
                    f"{path}: the flight flown again from {SCENARIO_FILE} is not this one "
                    f"(column {col} differs: another noeflight version?); "
                    "export with --no-sensor for the saved track without range images"
                ]
            )


def dcm_to_xyzw(R: np.ndarray) -> list[float]:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    tr = float(np.trace(R))
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        w, x = 0.25 * s, (R[2, 1] - R[1, 2]) / s
        y, z = (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x = (R[2, 1] - R[1, 2]) / s, 0.25 * s
        y, z = (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s
        y, z = 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s
        y, z = (R[1, 2] + R[2, 1]) / s, 0.25 * s
    return [float(x), float(y), float(z), float(w)]
