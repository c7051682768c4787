"""The low-detectability active sensor of Fig. 1: a narrow laser rangefinder that the
guidance's own output points ("selective use of the guidance command to drive the active
sensor"). docs/sensing.md, "The steered laser", gives the reasons.

Each frame it may emit a raster of ``pixels`` x ``pixels`` beams over ``fov_deg`` (a pinhole
raster, as ``rangefinder.pixel_rays_S``) around its aim, accurate (``noise_m``) and long
(``max_range_m``). Its emissions are budgeted: it gains ``max_duty`` of a frame each frame,
starts with ``budget_at_start`` (none by default) and spends one frame per emission, emitting
as soon as it holds one; so from the start of the flight to any moment its emitting frames
are at most ``max_duty`` of its frames (plus ``budget_at_start`` frames).

Where it looks, when steered, the guidance's output of the cycle before (Fig. 3's selected 2D
path, from the helicopter towards the path segment's end: the reference point or the turning
point; Fig. 4's commanded altitude) decides, in turn:

- **the flight volume** (``volume_aim``): the point of the path ``aim_lookahead_s`` ahead at
  the nominal speed, at the altitude profile's commanded height: what the body will fly
  through, where a wire or a tree straight ahead stands at the passive imager's focus of
  expansion (no range there);
- **the corridor's unknown ground** (``aim_point``), when there is any (every emission when
  the helicopter is slower than ``GROUND_FIRST_MPS``, a hover): the nearest point, from a
  cell ahead of the mount out to the same look-ahead, of the path's centre line or its two
  edges (the helicopter's half-width plus the guidance's safety margin either side) whose
  database cell is still unknown (no return, never looked over), aimed at the ground there:
  the beams hit whatever stands in the corridor or land on the ground and carve it free back
  towards the helicopter.

Unsteered (``steered = false``: the "fixed forward laser") it looks along the body's x axis
tilted ``look_down_deg``.
"""

from __future__ import annotations

import math

import numpy as np

from noeflight.sensing.frame import SensorFrame
from noeflight.sensing.params import LaserSensorParams
from noeflight.sensing.rangefinder import R_BS_of, pixel_rays_S

# Aim samples along the path start one database cell ahead of the mount and are a cell
# apart: at a hover start the unknown ground that holds the helicopter back is the blind band
# just beyond the rotor tip (the rotor reaches 6.7 m ahead of the centre of gravity, 2.2 m
# ahead of the nose-mounted laser).
AIM_MIN_M = 2.0
# Slower than this the flight volume ahead is not coming closer (and a passive imager has no
# baseline): the corridor's unknown ground is looked at first, every emission.
GROUND_FIRST_MPS = 1.0
BUDGET_EPS = 1e-9  # float round-off of the budget's sum of max_duty steps


def frame_W(x_W: np.ndarray, right_hint_W: np.ndarray) -> np.ndarray:
    """R_WS of a sensor frame whose boresight is ``x_W`` (unit), y to the right (horizontal,
    z down): columns x, y, z. ``right_hint_W`` is used when the boresight is vertical."""
    y = np.cross(np.array([0.0, 0.0, 1.0]), x_W)
    ny = float(np.linalg.norm(y))
    y = right_hint_W / np.linalg.norm(right_hint_W) if ny < 1e-6 else y / ny
    z = np.cross(x_W, y)
    return np.column_stack([x_W, y, z])


def volume_aim(p_ne, path_end_ne, heading_rad: float, lookahead_m: float, h_cmd_m: float):
    """(north, east, height up): the selected path's point ``lookahead_m`` ahead (along the
    bearing of the path segment's end; the heading when the end is under the helicopter), at
    the commanded altitude."""
    p = np.asarray(p_ne, dtype=float)
    d = np.asarray(path_end_ne, dtype=float) - p
    length = float(np.hypot(d[0], d[1]))
    u = d / length if length > 1.0 else np.array([math.cos(heading_rad), math.sin(heading_rad)])
    q = p + lookahead_m * u
    return np.array([q[0], q[1], float(h_cmd_m)])


def aim_point(
    p_ne,
    path_end_ne,
    heading_rad: float,
    lookahead_m: float,
    half_width_m: float,
    database,
) -> tuple[np.ndarray, bool]:
    """((north, east, height up) to aim at, whether any of it is unknown) for the steered
    laser (module docstring): the nearest unknown sample of the path corridor, or its
    look-ahead point on the centre line when all is known."""
    p = np.asarray(p_ne, dtype=float)
    d = np.asarray(path_end_ne, dtype=float) - p
    length = float(np.hypot(d[0], d[1]))
    u = d / length if length > 1.0 else np.array([math.cos(heading_rad), math.sin(heading_rad)])
    w = np.array([-u[1], u[0]])  # to the left of the path
    reach = max(lookahead_m, AIM_MIN_M)
    s = np.arange(AIM_MIN_M, reach + 1e-9, database.cell_m)
    offsets = np.array([0.0, -half_width_m, half_width_m])
    pts = p[None, None, :] + s[:, None, None] * u + offsets[None, :, None] * w  # (S, 3, 2)
    flat = pts.reshape(-1, 2)
    i, j, inside = database.cell_index(flat[:, 0], flat[:, 1])
    unknown = np.zeros(len(flat), dtype=bool)
    ii, jj = i[inside], j[inside]
    unknown[inside] = ~database.seen[ii, jj] & ~np.isfinite(database.ceiling[ii, jj])
    k = int(np.argmax(unknown)) if unknown.any() else (len(s) - 1) * 3
    n, e = flat[k]
    h = float(database.height_at(np.array([n]), np.array([e]))[0])
    return np.array([n, e, h]), bool(unknown.any())


class LaserRanger:
    """The laser of a suite. ``scan(p_W, R_WB, guidance_output, database)`` -> SensorFrame."""

    def __init__(
        self,
        params: LaserSensorParams,
        world,
        rng: np.random.Generator,
        *,
        lookahead_m: float,
        half_width_m: float,
    ) -> None:
        self.params = params
        self.world = world
        self.rng = rng
        self.lookahead_m = float(lookahead_m)
        self.half_width_m = float(half_width_m)
        self.d_S = pixel_rays_S(params.pixels, math.radians(params.fov_deg)).reshape(-1, 3)
        self.R_BS = R_BS_of(math.radians(params.look_down_deg))
        self.mount_B = np.array([params.mount_forward_m, params.mount_right_m, params.mount_down_m])
        self.reset()

    def reset(self) -> None:
        self.budget = self.params.budget_at_start  # frames of emission in hand
        self.frames = 0
        self.emissions = 0
        self._ground_next = True  # the turn of the corridor's unknown ground (module doc)

    def scan(self, p_W, R_WB, gout, database, t_s: float = 0.0, v_W=None) -> SensorFrame:
        """One frame from the pose (``p_W``, ``R_WB``), the guidance's last output ``gout``
        (None before the first cycle), the database and the velocity ``v_W`` (None: in
        flight)."""
        P = self.params
        R_WB = np.asarray(R_WB, dtype=float)
        origin = np.asarray(p_W, dtype=float) + R_WB @ self.mount_B
        self.frames += 1
        self.budget += P.max_duty
        emit = self.budget >= 1.0 - BUDGET_EPS
        aim = None
        if P.steered and gout is not None:
            psi = math.atan2(R_WB[1, 0], R_WB[0, 0])
            aim = volume_aim(origin[:2], gout.path_end_ne, psi, self.lookahead_m, gout.h_cmd_m)
            if emit:
                ground, need = aim_point(origin[:2], gout.path_end_ne, psi, self.lookahead_m,
                                         self.half_width_m, database)  # fmt: skip
                slow = v_W is not None and float(np.linalg.norm(v_W)) < GROUND_FIRST_MPS
                if need and (self._ground_next or slow):
                    aim = ground
                self._ground_next = not (need and self._ground_next)
            target = np.array([aim[0], aim[1], -aim[2]])
            x = target - origin
            nx = float(np.linalg.norm(x))
            R_WS = frame_W(x / nx, R_WB[:, 1]) if nx > 1e-6 else R_WB @ self.R_BS
        else:
            R_WS = R_WB @ self.R_BS
        n = P.pixels * P.pixels
        image = np.full(n, np.inf, dtype=np.float32)
        bore = R_WS[:, 0].copy()
        if not emit:
            return self._frame(origin, image, np.zeros((0, 3)), np.zeros((0, 3)), t_s, False,
                               aim, bore)  # fmt: skip
        self.budget -= 1.0
        self.emissions += 1
        dirs = self.d_S @ R_WS.T
        o32 = np.ascontiguousarray(np.broadcast_to(origin, (n, 3)), dtype=np.float32)
        d32 = np.ascontiguousarray(dirs, dtype=np.float32)
        dist = np.asarray(self.world.cast_rays(o32, d32, max_range_m=P.max_range_m), dtype=float)
        hit = np.flatnonzero(dist <= P.max_range_m)
        r = dist[hit]
        if P.noise_m > 0.0:
            r = np.maximum(r + P.noise_m * self.rng.standard_normal(len(r)), 0.0)
        image[hit] = r
        d_hit = d32[hit].astype(float)
        points = origin[None, :] + r[:, None] * d_hit
        return self._frame(origin, image, points, d_hit, t_s, True, aim, bore)

    def _frame(self, origin, image, points, dirs, t_s, emitted, aim, bore) -> SensorFrame:
        P = self.params
        return SensorFrame(
            name=P.name,
            kind="laser",
            t_s=float(t_s),
            origin_W=origin,
            points_W=points,
            sigma_m=np.full(len(points), P.noise_m),
            dirs_W=dirs,
            image=image.reshape(P.pixels, P.pixels),
            emitted=bool(emitted),
            aim_W=aim,
            boresight_W=bore,
        )
