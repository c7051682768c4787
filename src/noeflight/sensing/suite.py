"""A scenario's ``[[sensor]]`` list: each sensor at its own rate and latency, fused into the
one inertial database (Fig. 1's sensor suite and data fusion; Sec. III.C's "asynchronous
fusion of data from possibly hybrid sensors"). docs/sensing.md, "The sensor suite".

Timing (integer base ticks, as the closed loop counts them): sensor ``i`` captures a frame at
every ``k % period_i == 0`` (``period_i = base_hz / rate_hz``) from the pose, velocity and
latest guidance output of tick k, and that frame enters the database at tick
``k + latency_i`` (``latency_s`` in base ticks). Frames due at the same tick are fused in the
order they were captured (then in the list's order). The frames captured at tick 0 are fused
at once: the sensors were on before the flight began, so the first guidance cycle has data.

Randomness: sensor ``i`` draws from its own generator (``prepare`` spawns them from the
scenario's seed), so adding a sensor never changes another's draws.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pyarrow as pa

from noeflight.sensing.frame import SensorFrame
from noeflight.sensing.fusion import SuiteFusion
from noeflight.sensing.laser import LaserRanger
from noeflight.sensing.params import FusionParams, SensorParams
from noeflight.sensing.passive import PassiveRanger
from noeflight.sensing.rangefinder import RangeSensor

# sensors.parquet: one row per captured frame of every sensor
SENSOR_LOG_COLUMNS = (
    "t_s",
    "sensor",
    "kind",
    "emitted",
    "returns",
    "fused_t_s",
    "aim_n_m",
    "aim_e_m",
    "aim_h_m",
    "bore_az_deg",  # boresight azimuth relative to the body's heading (+ right)
    "bore_el_deg",  # boresight elevation (+ up)
)


class _Ideal:
    """The paper's sensor in a suite (``RangeSensor``), its frames as ``SensorFrame``."""

    def __init__(self, params, world, rng) -> None:
        self.params = params
        self.sensor = RangeSensor(params, world, rng, threads=1)

    def scan(self, p_W, R_WB, t_s) -> SensorFrame:
        f = self.sensor.scan(p_W, R_WB)
        dirs = f.points_W - f.origin_W[None, :]
        r = np.sqrt(np.einsum("ij,ij->i", dirs, dirs))
        with np.errstate(invalid="ignore", divide="ignore"):
            dirs = np.where(r[:, None] > 0, dirs / r[:, None], 0.0)
        bore = np.asarray(f.R_WB) @ self.sensor.R_BS[:, 0]
        return SensorFrame(
            name=self.params.name,
            kind="ideal",
            t_s=float(t_s),
            origin_W=np.asarray(f.origin_W, dtype=float),
            points_W=f.points_W,
            sigma_m=np.full(len(f.points_W), self.params.noise_m),
            dirs_W=dirs,
            image=f.ranges,
            boresight_W=bore,
        )


class SensorSuite:
    """The sensors of a ``[[sensor]]`` list and their fusion into ``database``.

    ``rngs``: one generator per sensor. ``speed_mps``: the nominal speed (a steered laser
    looks ``aim_lookahead_s`` of it ahead along the path, as the altitude profile's look-ahead,
    Fig. 4); ``half_width_m``: the path corridor's half-width (sensing/laser.py).
    """

    def __init__(
        self,
        params: Sequence[SensorParams],
        world,
        rngs: Sequence[np.random.Generator],
        database,
        base_hz: float,
        *,
        fusion: FusionParams | None = None,
        speed_mps: float,
        half_width_m: float,
    ) -> None:
        self.params = tuple(params)
        self.database = database
        self.fusion = SuiteFusion(database, fusion)
        self.sensors = []
        for p, rng in zip(self.params, rngs, strict=True):
            if p.kind == "passive":
                self.sensors.append(PassiveRanger(p, world, rng))
            elif p.kind == "laser":
                ahead = p.aim_lookahead_s * float(speed_mps)
                lr = LaserRanger(p, world, rng, lookahead_m=ahead, half_width_m=half_width_m)
                self.sensors.append(lr)
            else:
                self.sensors.append(_Ideal(p, world, rng))
        self.periods = [max(1, int(round(base_hz / p.rate_hz))) for p in self.params]
        self.latencies = [int(round(p.latency_s * base_hz)) for p in self.params]
        self.dt = 1.0 / base_hz
        self._queue: list[tuple[int, int, int, SensorFrame]] = []  # (due, capture k, i, frame)
        self._rows: dict[str, list] = {c: [] for c in SENSOR_LOG_COLUMNS}
        # each sensor's last frame, a laser's last emitting one (the pictures)
        self.latest: dict[str, SensorFrame] = {}
        self.laser_looks: list[tuple[float, np.ndarray]] = []  # (t, aim) of emitted frames
        self.frames = [0] * len(self.sensors)
        self.emitted = [0] * len(self.sensors)
        self.emit_times: list[list[float]] = [[] for _ in self.sensors]  # emitting frames' t
        self.returns = [0] * len(self.sensors)

    @property
    def primary(self) -> SensorParams:
        """The first sensor that is not a laser (the field of view the nose keeps within)."""
        return next((p for p in self.params if p.kind != "laser"), self.params[0])

    def due(self, k: int) -> bool:
        """Anything to capture or fuse at tick ``k``."""
        if any(k % per == 0 for per in self.periods):
            return True
        return bool(self._queue) and self._queue[0][0] <= k

    def tick(self, k: int, p_W, R_WB, v_W, gout) -> list[SensorFrame]:
        """Capture the frames due at tick ``k`` and fuse every frame due by then (call after
        the database's recentring). Returns the frames fused."""
        t = k * self.dt
        for i, (sensor, per) in enumerate(zip(self.sensors, self.periods, strict=True)):
            if k % per:
                continue
            frame = self._capture(sensor, p_W, R_WB, v_W, gout, t)
            due = k if k == 0 else k + self.latencies[i]
            self._queue.append((due, k, i, frame))
            self._record(i, frame, R_WB, due * self.dt)
        self._queue.sort(key=lambda q: (q[0], q[1], q[2]))
        fused = []
        while self._queue and self._queue[0][0] <= k:
            _, _, i, frame = self._queue.pop(0)
            self.fusion.fuse(frame)
            fused.append(frame)
        return fused

    def _capture(self, sensor, p_W, R_WB, v_W, gout, t) -> SensorFrame:
        if isinstance(sensor, PassiveRanger):
            return sensor.scan(p_W, R_WB, v_W, t)
        if isinstance(sensor, LaserRanger):
            return sensor.scan(p_W, R_WB, gout, self.database, t, v_W)
        return sensor.scan(p_W, R_WB, t)

    def _record(self, i: int, frame: SensorFrame, R_WB, fused_t: float) -> None:
        self.frames[i] += 1
        self.emitted[i] += int(frame.emitted)
        if frame.emitted:
            self.emit_times[i].append(frame.t_s)
        self.returns[i] += len(frame.points_W)
        if frame.kind != "laser" or frame.emitted or frame.name not in self.latest:
            self.latest[frame.name] = frame  # a laser's: its last emitting frame
        if frame.emitted and frame.aim_W is not None:
            self.laser_looks.append((frame.t_s, frame.aim_W.copy()))
        rows = self._rows
        rows["t_s"].append(frame.t_s)
        rows["sensor"].append(frame.name)
        rows["kind"].append(frame.kind)
        rows["emitted"].append(bool(frame.emitted))
        rows["returns"].append(len(frame.points_W))
        rows["fused_t_s"].append(fused_t)
        aim = frame.aim_W if frame.aim_W is not None else np.full(3, math.nan)
        rows["aim_n_m"].append(float(aim[0]))
        rows["aim_e_m"].append(float(aim[1]))
        rows["aim_h_m"].append(float(aim[2]))
        az, el = math.nan, math.nan
        if frame.boresight_W is not None:
            b_B = np.asarray(R_WB, dtype=float).T @ frame.boresight_W
            az = math.degrees(math.atan2(b_B[1], b_B[0]))
            el = math.degrees(math.atan2(-frame.boresight_W[2], math.hypot(*frame.boresight_W[:2])))
        rows["bore_az_deg"].append(az)
        rows["bore_el_deg"].append(el)

    def log_table(self) -> pa.Table:
        """The sensor log (``sensors.parquet``): one row per captured frame."""
        return pa.table({c: self._rows[c] for c in SENSOR_LOG_COLUMNS})

    def summary(self, flight_time_s: float) -> dict:
        """summary.json's sensing figures: ``emission_frac``, the fraction of the flight time
        a laser was emitting (each emitting frame emits for one frame period, the last one
        cut at the flight's end; with several lasers, the largest): covertness; and per
        sensor its frames, emitting frames, duty (emitting frames over frames) and returns."""
        per = {}
        frac = 0.0
        for p, per_k, f, e, r, times in zip(
            self.params,
            self.periods,
            self.frames,
            self.emitted,
            self.returns,
            self.emit_times,
            strict=True,
        ):
            per[p.name] = {
                "kind": p.kind,
                "frames": int(f),
                "emitting_frames": int(e),
                "duty": (e / f) if f else 0.0,
                "returns": int(r),
            }
            if p.kind == "laser" and flight_time_s > 0:
                period = per_k * self.dt
                on = sum(min(period, max(0.0, flight_time_s - t)) for t in times)
                frac = max(frac, on / flight_time_s)
        return {"emission_frac": frac, "sensors": per}
