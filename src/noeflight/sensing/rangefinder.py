"""The range sensor at the nose (Sec. III.B): a pixels x pixels range image over the FOV.

Geometry
--------
The paper computes its range image from the depth buffer of a 128 x 128 graphics window with
a 60 deg field of view in azimuth and in elevation (Sec. III.B), i.e. a perspective
projection. We cast one ray per pixel through the same pinhole:

- Sensor frame S: x_S the boresight, y_S right, z_S down (like B). S is B pitched nose-down by
  ``look_down_deg`` about y_B: ``R_BS = R_y(-look_down)``, so the boresight in B is
  ``[cos ld, 0, sin ld]`` (z down, so below the body x axis).
- Focal length in pixels ``f = (P / 2) / tan(fov / 2)``. Pixel (row i, column j) has its
  centre at ``u_j = j + 0.5 - P / 2`` (right) and ``v_i = i + 0.5 - P / 2`` (down) on the image
  plane, and its ray is ``normalise([f, u_j, v_i])`` in S: equal spacing in tangent, like the
  depth buffer (not equal angles). Row 0 is the top (highest elevation), column 0 the left.
  The outer edges of the outer pixels are at exactly +-fov/2 in azimuth (at the centre row)
  and in elevation (at the centre column). Every ray of column j has the same azimuth in S,
  ``atan(u_j / f)``; row i at the centre column has elevation ``-atan(v_i / f)`` in S.
- The sensor's origin is the mount point ``p_W + R_WB @ [mount_forward, mount_right,
  mount_down]``.

Range values
------------
``ranges[i, j]`` is the slant range along the pixel's ray from the sensor origin to the first
surface (the depth buffer's z-depth turned back into range, as the paper does). No return -
nothing hit, or the true range beyond ``max_range_m`` - is ``np.inf`` (and ``valid`` False).
Noise: the returns get ``noise_m * N(0, 1)`` from the generator passed in (one draw per
return, in row-major pixel order; measured ranges are clipped at 0). The decision return / no
return is made on the true range. ``points_W[k]`` is the W point of the k-th valid pixel in
row-major order, i.e. ``points_W`` pairs with ``ranges[valid]``.

Default look-down (10 deg) for NOE flight
-----------------------------------------
At 10 ft clearance the sensor is ~3-4 m above the ground and the ground ahead that matters
(the few seconds of the altitude profile, 20-40 m at 15 kt) lies 4-11 deg below the
horizon. With the 60 deg vertical FOV a 10 deg tilt spans 20 deg above to 40 deg below the
body axis: the ground is seen from ~4 m ahead of the nose (h / tan 40), i.e. what the
helicopter is about to pass over, while 20 deg above the horizon still holds a 15 m tree
whole from ~32 m on (about 4 s ahead at 15 kt; closer than that the database already holds
its top from the earlier frames). At 15 kt the body pitches only a few degrees nose-down,
which moves the horizon by as much. docs/sensing.md gives the numbers.

Cost
----
Ray directions in B are computed once. A frame is one 3x3 rotation of the P^2 directions,
one ``world.cast_rays`` call, and one compiled pass that gates, adds noise and forms the
points (``benchmarks/bench_sensor.py`` measures it against embreex alone on the same rays).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from noeflight._jit import njit
from noeflight.sensing.params import SensorParams


class RayCaster(Protocol):
    """What the sensor needs of the world (``noeflight.world.World`` provides it)."""

    def cast_rays(
        self,
        origins_W: np.ndarray,
        dirs_W: np.ndarray,
        threads: int = 1,
        max_range_m: float = np.inf,
    ) -> np.ndarray:
        """Distances (N,) float32 to the first hit along unit rays, ``np.inf`` when none
        within ``max_range_m`` (Embree's tfar: traversal stops there)."""
        ...


@dataclass(frozen=True)
class RangeFrame:
    """One range image and its points.

    ranges: (P, P) float32 slant ranges, row 0 top, column 0 left; ``np.inf`` = no return.
    valid: (P, P) bool, True where there is a return.
    points_W: (M, 3) float64 W points of the returns, row-major pixel order (pairs with
        ``ranges[valid]``).
    origin_W: (3,) the sensor origin in W. R_WB: (3, 3) the body attitude used.
    """

    ranges: np.ndarray
    valid: np.ndarray
    points_W: np.ndarray
    origin_W: np.ndarray
    R_WB: np.ndarray


def pixel_rays_S(pixels: int, fov_rad: float) -> np.ndarray:
    """Unit ray directions in the sensor frame S, (P, P, 3) float64 (pinhole, see module)."""
    f = 0.5 * pixels / math.tan(0.5 * fov_rad)
    c = np.arange(pixels) + 0.5 - 0.5 * pixels
    d = np.empty((pixels, pixels, 3))
    d[:, :, 0] = f
    d[:, :, 1] = c[None, :]  # column j: right
    d[:, :, 2] = c[:, None]  # row i: down
    d /= np.linalg.norm(d, axis=2, keepdims=True)
    return d


def R_BS_of(look_down_rad: float) -> np.ndarray:
    """Sensor to body: pitch nose-down by ``look_down`` about y_B."""
    c, s = math.cos(look_down_rad), math.sin(look_down_rad)
    # R_y(theta) with theta = -look_down: x_S = [cos ld, 0, sin ld] in B (z down).
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


@njit(cache=True)
def _rays_W(dirs_B, R, origin, dirs_W, origins_W):
    """dirs_W[k] = R @ dirs_B[k]; origins_W[k] = origin (float32), in one pass.

    Written on the flat buffers with R and the origin in locals: measured 11 us for 16384
    rays, against 33 us indexing the (N, 3) arrays, 60-70 us for ``np.matmul(..., out=)``
    and 65 us for a broadcast fill of the origins alone.
    """
    n = dirs_B.shape[0]
    a = dirs_B.reshape(-1)
    b = dirs_W.reshape(-1)
    c = origins_W.reshape(-1)
    r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
    r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
    r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
    o0, o1, o2 = origin[0], origin[1], origin[2]
    for k in range(n):
        x = a[3 * k]
        y = a[3 * k + 1]
        z = a[3 * k + 2]
        b[3 * k] = r00 * x + r01 * y + r02 * z
        b[3 * k + 1] = r10 * x + r11 * y + r12 * z
        b[3 * k + 2] = r20 * x + r21 * y + r22 * z
        c[3 * k] = o0
        c[3 * k + 1] = o1
        c[3 * k + 2] = o2


@njit(cache=True)
def _gate(dist, max_range, ranges, valid):
    """Returns: finite and within max_range. Writes valid, ranges (inf elsewhere); returns M."""
    m = 0
    for k in range(dist.shape[0]):
        d = dist[k]
        if d <= max_range:  # False for inf and NaN
            valid[k] = True
            ranges[k] = d
            m += 1
        else:
            valid[k] = False
            ranges[k] = np.inf
    return m


@njit(cache=True)
def _points(ranges, valid, noise, noise_m, dirs_W, origin, points):
    """Adds noise to the returns (clipped at 0) and forms their W points, row-major."""
    d = dirs_W.reshape(-1)
    q = points.reshape(-1)
    o0, o1, o2 = origin[0], origin[1], origin[2]
    noisy = noise_m > 0.0
    m = 0
    for k in range(ranges.shape[0]):
        if valid[k]:
            r = ranges[k]
            if noisy:
                r = max(r + noise_m * noise[m], 0.0)
                ranges[k] = r
            q[3 * m] = o0 + r * d[3 * k]
            q[3 * m + 1] = o1 + r * d[3 * k + 1]
            q[3 * m + 2] = o2 + r * d[3 * k + 2]
            m += 1


class RangeSensor:
    """The nose-mounted range sensor of Sec. III.B.

    ``world`` provides ``cast_rays`` (see ``RayCaster``); ``rng`` supplies the range noise.
    ``threads`` is passed to ``world.cast_rays`` (Embree releases the GIL).
    The closed loop calls ``scan`` every ``period_s`` (``1 / rate_hz``).
    """

    def __init__(
        self,
        params: SensorParams,
        world: RayCaster,
        rng: np.random.Generator,
        threads: int = 1,
    ) -> None:
        if params.pixels < 1 or not (0.0 < params.fov_deg < 180.0):
            raise ValueError("pixels must be >= 1 and 0 < fov_deg < 180")
        self.params = params
        self.world = world
        self.rng = rng
        self.threads = int(threads)
        P = params.pixels
        self.R_BS = R_BS_of(math.radians(params.look_down_deg))
        self.mount_B = np.array([params.mount_forward_m, params.mount_right_m, params.mount_down_m])
        d_S = pixel_rays_S(P, math.radians(params.fov_deg)).reshape(-1, 3)
        # Ray directions in B, once (float32: Embree's precision).
        self.dirs_B = np.ascontiguousarray((d_S @ self.R_BS.T).astype(np.float32))
        n = P * P
        self._dirs_W = np.empty((n, 3), dtype=np.float32)
        self._origins = np.empty((n, 3), dtype=np.float32)
        self._pending: PendingScan | None = None

    @property
    def period_s(self) -> float:
        return 1.0 / self.params.rate_hz

    def origin_W(self, p_W: np.ndarray, R_WB: np.ndarray) -> np.ndarray:
        """The sensor origin (mount point) in W."""
        return np.asarray(p_W, dtype=float) + np.asarray(R_WB, dtype=float) @ self.mount_B

    def scan(self, p_W: np.ndarray, R_WB: np.ndarray) -> RangeFrame:
        """One range image from the CG position ``p_W`` and attitude ``R_WB`` (B to W)."""
        if self._pending is not None and self._pending._frame is None:
            raise RuntimeError("scan: a frame from scan_start is not finished")
        R_WB, o_W, o32 = self._prepare_rays(p_W, R_WB)
        dist = self.world.cast_rays(
            self._origins,
            self._dirs_W,
            threads=self.threads,
            max_range_m=self.params.max_range_m,
        )
        return self._frame(dist, R_WB, o_W, o32)

    def scan_start(self, p_W: np.ndarray, R_WB: np.ndarray) -> PendingScan:
        """Start the frame of ``scan(p_W, R_WB)`` on a helper thread and return at once
        (the closed loop's sensor pipeline); ``finish()`` gives the same frame ``scan``
        would have. One frame at a time: the previous one must be finished. A world
        without ``cast_rays_start``, or a sensor limited to one thread (a campaign worker,
        which has one core to itself), casts here, at once: the same frame, no helper."""
        if self._pending is not None and self._pending._frame is None:
            raise RuntimeError("scan_start: the previous frame is not finished")
        R_WB, o_W, o32 = self._prepare_rays(p_W, R_WB)
        start = getattr(self.world, "cast_rays_start", None)
        if start is None or self.threads <= 1:
            job = _Done(
                self.world.cast_rays(
                    self._origins, self._dirs_W, max_range_m=self.params.max_range_m
                )
            )
        else:
            job = start(
                self._origins,
                self._dirs_W,
                helpers=max(1, self.threads - 1),
                max_range_m=self.params.max_range_m,
            )
        self._pending = PendingScan(self, job, R_WB, o_W, o32)
        return self._pending

    def settle(self) -> None:
        """Wait for a frame still being cast (a flight stopped between ``scan_start`` and
        ``finish``, e.g. an environment reset mid-episode)."""
        if self._pending is not None:
            self._pending.finish()

    def _prepare_rays(self, p_W, R_WB):
        R_WB = np.array(R_WB, dtype=float)  # a copy: the frame keeps its own
        o_W = self.origin_W(p_W, R_WB)
        o32 = o_W.astype(np.float32)  # the rays start here: the points too
        _rays_W(self.dirs_B, R_WB.astype(np.float32), o32, self._dirs_W, self._origins)
        return R_WB, o_W, o32

    def _frame(self, dist, R_WB, o_W, o32) -> RangeFrame:
        """Gate, add the noise (the generator's draws, in frame order) and form the points."""
        P = self.params.pixels
        dist = np.asarray(dist, dtype=np.float32)
        ranges = np.empty(P * P, dtype=np.float32)
        valid = np.empty(P * P, dtype=np.bool_)
        m = _gate(dist, np.float32(self.params.max_range_m), ranges, valid)
        noise_m = float(self.params.noise_m)
        noise = self.rng.standard_normal(m) if noise_m > 0.0 else np.empty(0)
        points = np.empty((m, 3))
        _points(ranges, valid, noise, noise_m, self._dirs_W, o32.astype(float), points)
        return RangeFrame(
            ranges=ranges.reshape(P, P),
            valid=valid.reshape(P, P),
            points_W=points,
            origin_W=o_W,
            R_WB=R_WB,
        )


class _Done:
    def __init__(self, dist):
        self._dist = dist

    def finish(self):
        return self._dist


class PendingScan:
    """A frame being cast (``RangeSensor.scan_start``); ``finish()`` returns it."""

    def __init__(self, sensor: RangeSensor, job, R_WB, o_W, o32) -> None:
        self._sensor = sensor
        self._job = job
        self._args = (R_WB, o_W, o32)
        self._frame: RangeFrame | None = None

    def finish(self) -> RangeFrame:
        """Wait for the cast (helping with what is left) and form the frame."""
        if self._frame is None:
            self._frame = self._sensor._frame(self._job.finish(), *self._args)
        return self._frame
