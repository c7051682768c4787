"""The safety layer: every guidance law's command goes through it.

DESIGN.md's block between the guidance and the autopilot: "known-free room along the velocity,
nose within the field of view, speed and heading clipped so it can always stop in seen space".
It is one block that every law passes (paper, contour-only, vfh, a user's own), applied by the
closed loop to whatever ``GuidanceOutput`` a law returns, so a user's law is as safe as the
paper's. Each guidance cycle:

1. **Unknown is not free: the known-free room.** Along a direction from the helicopter, the
   room is how far its body (the disc of ``body.half_width_m`` about the centre of gravity, the
   rotor's reach) can move before it would touch, or come nearer than it is now to, a
   *blocking* cell of the inertial database. A cell blocks when
   - it has never been looked at (no return, no ray and not the body has passed over it:
     ``database.seen`` / ``database.ceiling``), or
   - what may stand in it (its highest return, or for a cell only looked over the lowest ray
     that crossed it) is above the body's lowest point now and more than ``obstacle_rise_m``
     above the prior terrain (terrain is left to the altitude profile's climb- and
     descent-limited speeds, which slow for what cannot be climbed or followed).
   The body's distance to a cell is measured to the cell's square (2 m: the database's
   resolution; a face can be up to a cell nearer than it is). "Nearer than it is now": a cell
   the body is already within ``half_width_m`` of (a wall beside the start) blocks only motion
   that brings the body closer to it, so flying along or away from it is allowed.
   The rooms along the commanded direction and along the velocity limit V_d by the stopping
   model of the safe speed (Sec. II.B): ``v t_r + v^2 / (2 a) + margin <= room``. So at every
   cycle the helicopter can stop inside space that has been seen, at any speed, hover taxi
   included.
2. **The nose leads.** When the commanded direction lies outside the sensor's field of view less
   ``nose_margin_deg`` (the nose cone), the helicopter is sent along the cone's edge nearest to
   it instead (the same segment length), and the heading is commanded to the direction: in
   forward flight the wind frame turns the nose with the velocity, so the turn proceeds as fast
   as the sensor sweeps the way ahead; below the autopilot's wind-frame blend speed the nose
   turns on the spot at the hover-turn rate while the body moves only along the cone's edge.
   Translation stays limited by the room along the edge, i.e. by what has been seen there, and
   the room along the velocity stops a slide towards unseen space.
   Named exception, the sensor's blind band: straight ahead, the part of the rotor's swept band
   nearer than ``mount_forward + half_width / tan(fov / 2 - nose_margin)`` (~20 m) lies outside
   the nose-mounted field of view and cannot be seen from the nose at all; in steady flight it
   was seen from farther back, but at a cold start (or just after a turn on the spot) it has
   not been. Unknown cells there do not block motion within the nose cone (they still block a
   turn or a slide towards them). Without the exception no start could ever move.
3. **A safe start** follows from 1 and 2: the first cycles have only the first frame's cone
   (and the body's own footprint, ``InertialDatabase.occupy``) known.
4. **A NOE attitude limit.** The largest bank and pitch the autopilot may command is limited by
   the height above the database's ground so that the lowest point of the body (the tail boom
   and tail rotor when the nose pitches up, the rotor disc's tip in a bank) keeps
   ``attitude_clearance_m`` from it (``PathCommand.tilt_max_rad``), never below
   ``min_tilt_deg`` (the attitude the stopping model's deceleration needs). The height is
   taken above what stands, or may stand, under the body's reach when that is higher than the
   ground (``tilt_over_obstacles``): the crowns of a wood under a flare or a dive.
5. **Turns on the spot** sweep the tail over known-free cells only (``yaw_sweep``).
6. **Descend only into seen space** (``descent_room_check``): a commanded descent is held
   while the room at the commanded height would not stop the speed; a sink under way is
   arrested where the room below would not; and the body never goes down below what may
   stand under its reach (``floor_kernel``: a cell flown over without a return may hold
   anything up to the height it was passed at).
7. **Look at what blocks** (``look_at_unknown``): nearly stopped with the way ended by a cell
   never looked at, the nose is turned towards that cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from noeflight._jit import njit
from noeflight.control.command import PathCommand
from noeflight.frames import wrap_pi
from noeflight.guidance.params import GuidanceParams, stopping_distance
from noeflight.guidance.safe_speed import safe_speed
from noeflight.vehicle.geometry import BodyShape

_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)
CONE_EPS_RAD = 1e-9  # a bearing on the nose cone's edge is inside it


@dataclass(frozen=True)
class SafetyState:
    """What the safety layer did this cycle (for logs, tests and the report)."""

    room_m: float  # known-free room along the commanded direction
    room_velocity_m: float  # ... along the velocity (inf when hovering)
    speed_limit_mps: float  # the limit the rooms set on V_d
    nose_turn: bool  # the heading was commanded to the direction (nose leads)
    tilt_max_rad: float  # NOE attitude limit commanded
    yaw_blocked: int = 0  # the tail's sweep was blocked (1 by an obstacle, 2/3 by the unknown)
    descent_held: bool = False  # a descent (or a sink) was held at the present height (6.)


@njit(cache=True, nogil=True)
def _square_dist(cn, ce, half, pn, pe):
    dn = abs(pn - cn) - half
    de = abs(pe - ce) - half
    if dn < 0.0:
        dn = 0.0
    if de < 0.0:
        de = 0.0
    return math.sqrt(dn * dn + de * de)


@njit(cache=True, nogil=True)
def _blocking(heights, seen, ceiling, prior, i, j, h_low, rise, v_tol):
    """0: free; 1: a seen return above the body's lowest point (an obstacle); 3: looked over
    (or flown over) but what is under the ray may stand above the body's lowest point (more
    than ``v_tol`` above); 2: never looked at. Rises of at most ``rise`` above the prior are
    terrain, left to the altitude profile."""
    if seen[i, j]:
        top = heights[i, j]
        return 1 if (top > h_low and top - prior[i, j] > rise) else 0
    c = ceiling[i, j]
    if c == np.inf:
        return 2
    return 3 if (c > h_low + v_tol and c - prior[i, j] > rise) else 0


@njit(cache=True, nogil=True)
def _first_approach(cn, ce, half, pn, pe, un, ue, s_max, thr):
    """The first s in [0, s_max] at which the distance from (pn, pe) + s u to the square of
    centre (cn, ce) falls below thr (the distance is convex in s), or -1 when it never does."""
    if _square_dist(cn, ce, half, pn, pe) < thr:
        return 0.0
    lo = 0.0
    hi = s_max
    a = hi - _GOLDEN * (hi - lo)
    b = lo + _GOLDEN * (hi - lo)
    fa = _square_dist(cn, ce, half, pn + a * un, pe + a * ue)
    fb = _square_dist(cn, ce, half, pn + b * un, pe + b * ue)
    for _ in range(40):
        if hi - lo < 0.02:
            break
        if fa <= fb:
            hi = b
            b = a
            fb = fa
            a = hi - _GOLDEN * (hi - lo)
            fa = _square_dist(cn, ce, half, pn + a * un, pe + a * ue)
        else:
            lo = a
            a = b
            fa = fb
            b = lo + _GOLDEN * (hi - lo)
            fb = _square_dist(cn, ce, half, pn + b * un, pe + b * ue)
    s_min = lo if fa <= fb else hi
    if _square_dist(cn, ce, half, pn + s_min * un, pe + s_min * ue) >= thr:
        return -1.0
    lo = 0.0
    hi = s_min
    for _ in range(40):
        if hi - lo < 0.02:
            break
        mid = 0.5 * (lo + hi)
        if _square_dist(cn, ce, half, pn + mid * un, pe + mid * ue) < thr:
            hi = mid
        else:
            lo = mid
    return lo


class RoomCore(NamedTuple):
    """What ``known_room_kernel`` returns: the room (m) and the cell that ends it (its centre
    north, east, m, and its ``_blocking`` code; NaN and 0 when nothing within ``max_len``)."""

    room: float
    block_n: float
    block_e: float
    block_code: int


@njit(cache=True, nogil=True)
def known_room_kernel(
    heights,
    seen,
    ceiling,
    prior,
    n0,
    e0,
    cell,
    pn,
    pe,
    bearing,
    radius,
    max_len,
    h_low,
    rise,
    psi,
    blind_len,
    use_blind,
    v_tol,
    d_tol,
    margin,
    obstacles_only=False,
):
    """The known-free room (module docstring, 1) along ``bearing``, at most ``max_len``.

    Distances are to the cells' squares. A seen obstacle (code 1) stops the body where it
    would come within min(radius + margin, the body's present distance to the nearest seen
    obstacle less ``d_tol``): flying along a wall already within reach is allowed, nearing it
    is not.
    Any other blocking cell (codes 2, 3) stops it where it would come within min(radius, its
    own present distance less ``d_tol``). ``use_blind``: cells never looked at ahead of the
    centre of gravity along the heading ``psi`` and nearer than ``blind_len`` do not block
    (the blind band)."""
    ni, nj = seen.shape
    half = 0.5 * cell
    un = math.cos(bearing)
    ue = math.sin(bearing)
    hn = math.cos(psi)
    he = math.sin(psi)
    reach = max_len + radius + cell
    i_lo = max(0, int(math.floor((pn - reach - n0) / cell)))
    i_hi = min(ni - 1, int(math.floor((pn + reach - n0) / cell)))
    j_lo = max(0, int(math.floor((pe - reach - e0) / cell)))
    j_hi = min(nj - 1, int(math.floor((pe + reach - e0) / cell)))
    diag = half * math.sqrt(2.0)
    # The body's present distance to the nearest cell that may hold something (within reach).
    r_near = radius + margin + diag
    d_obst = np.inf
    ii_lo = max(0, int(math.floor((pn - r_near - n0) / cell)))
    ii_hi = min(ni - 1, int(math.floor((pn + r_near - n0) / cell)))
    jj_lo = max(0, int(math.floor((pe - r_near - e0) / cell)))
    jj_hi = min(nj - 1, int(math.floor((pe + r_near - e0) / cell)))
    for i in range(ii_lo, ii_hi + 1):
        cn = n0 + (i + 0.5) * cell
        for j in range(jj_lo, jj_hi + 1):
            if _blocking(heights, seen, ceiling, prior, i, j, h_low, rise, v_tol) == 1:
                d0 = _square_dist(cn, e0 + (j + 0.5) * cell, half, pn, pe)
                if d0 < d_obst:
                    d_obst = d0
    r_obst = radius + margin
    thr_obst = r_obst if r_obst < d_obst - d_tol else d_obst - d_tol
    best = max_len
    blk_n = math.nan
    blk_e = math.nan
    blk_code = 0
    for i in range(i_lo, i_hi + 1):
        cn = n0 + (i + 0.5) * cell
        qn = cn - pn
        for j in range(j_lo, j_hi + 1):
            ce = e0 + (j + 0.5) * cell
            qe = ce - pe
            along = qn * un + qe * ue
            if along < -(r_obst + diag) or along - diag - r_obst > best:
                continue  # behind, or beyond what is already found
            cross = abs(-qn * ue + qe * un)
            if cross > r_obst + diag:
                continue  # the swept band never reaches it
            code = _blocking(heights, seen, ceiling, prior, i, j, h_low, rise, v_tol)
            if code == 0 or (obstacles_only and code != 1):
                continue
            if code == 1:
                thr = thr_obst
            else:
                if code == 2 and use_blind:
                    a_h = qn * hn + qe * he
                    if 0.0 < a_h < blind_len:
                        continue
                d0 = _square_dist(cn, ce, half, pn, pe)
                thr = radius if radius < d0 - d_tol else d0 - d_tol
            if thr <= 0.0:
                continue  # touching already (the closed loop judges contact)
            s = _first_approach(cn, ce, half, pn, pe, un, ue, best, thr)
            if s >= 0.0 and s < best:
                best = s
                blk_n = cn
                blk_e = ce
                blk_code = code
    return RoomCore(best, blk_n, blk_e, blk_code)


@njit(cache=True, nogil=True)
def floor_kernel(heights, seen, ceiling, prior, n0, e0, cell, pn, pe, radius, rise):
    """The highest thing that may stand under the body: over the cells whose square comes
    within ``radius`` of (pn, pe), the seen return's height, or for a cell without one its
    ceiling (looked over or flown over: unknown below it; ``inf`` if never looked at);
    heights at most ``rise`` above the prior terrain (``prior``) do not count."""
    ni, nj = seen.shape
    half = 0.5 * cell
    i_lo = max(0, int(math.floor((pn - radius - n0) / cell)))
    i_hi = min(ni - 1, int(math.floor((pn + radius - n0) / cell)))
    j_lo = max(0, int(math.floor((pe - radius - e0) / cell)))
    j_hi = min(nj - 1, int(math.floor((pe + radius - e0) / cell)))
    top = -np.inf
    for i in range(i_lo, i_hi + 1):
        cn = n0 + (i + 0.5) * cell
        for j in range(j_lo, j_hi + 1):
            if _square_dist(cn, e0 + (j + 0.5) * cell, half, pn, pe) >= radius:
                continue
            v = heights[i, j] if seen[i, j] else ceiling[i, j]
            if v - prior[i, j] <= rise:
                continue  # terrain (or what a rise no larger hides): the profile's to follow
            if v > top:
                top = v
    return top


@njit(cache=True, nogil=True)
def yaw_sweep_kernel(
    heights, seen, ceiling, prior, n0, e0, cell, pn, pe, psi0, dpsi, parts, h_low, rise, v_tol,
    margin,
):  # fmt: skip
    """The worst blocking code (0 free, 1 a seen obstacle, 2 never looked at, 3 looked over
    but maybe occupied; 1 wins) of the cells that the body's parts beyond the rotor disc (the
    tail boom's end, the tail rotor: ``parts`` rows (x_B, y_B, radius)) sweep while the heading
    turns from ``psi0`` by ``dpsi`` (either sign) about the centre of gravity, in 2 deg steps."""
    ni, nj = seen.shape
    half = 0.5 * cell
    n_steps = int(abs(dpsi) / math.radians(2.0)) + 1
    worst = 0
    for k in range(n_steps + 1):
        a = psi0 + dpsi * k / n_steps
        ca = math.cos(a)
        sa = math.sin(a)
        for q in range(parts.shape[0]):
            x = parts[q, 0]
            y = parts[q, 1]
            r = parts[q, 2] + margin
            qn = pn + ca * x - sa * y
            qe = pe + sa * x + ca * y
            i_lo = max(0, int(math.floor((qn - r - n0) / cell)))
            i_hi = min(ni - 1, int(math.floor((qn + r - n0) / cell)))
            j_lo = max(0, int(math.floor((qe - r - e0) / cell)))
            j_hi = min(nj - 1, int(math.floor((qe + r - e0) / cell)))
            for i in range(i_lo, i_hi + 1):
                cn = n0 + (i + 0.5) * cell
                for j in range(j_lo, j_hi + 1):
                    ce = e0 + (j + 0.5) * cell
                    if _square_dist(cn, ce, half, qn, qe) > r:
                        continue
                    code = _blocking(heights, seen, ceiling, prior, i, j, h_low, rise, v_tol)
                    if code == 1:
                        return 1
                    if code > worst:
                        worst = code
    return worst


def tail_parts(body: BodyShape, inside_m: float) -> np.ndarray:
    """(x_B, y_B, radius) of points of the body's tail (the fuselage capsule's aft part and the
    tail rotor's horizontal extent) that reach beyond ``inside_m`` from the centre of gravity:
    what a turn on the spot sweeps outside the rotor disc."""
    rows = []
    a = np.asarray(body.fuselage_a_B, dtype=float)
    b = np.asarray(body.fuselage_b_B, dtype=float)
    for t in np.linspace(0.0, 1.0, 15):
        c = a + t * (b - a)
        if math.hypot(c[0], c[1]) + body.fuselage_radius_m > inside_m:
            rows.append((c[0], c[1], body.fuselage_radius_m))
    if body.tail_rotor_radius_m > 0.0:
        c = np.asarray(body.tail_rotor_center_B, dtype=float)
        for dx in np.linspace(-body.tail_rotor_radius_m, body.tail_rotor_radius_m, 5):
            rows.append((c[0] + dx, c[1], body.tail_rotor_half_thickness_m))
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def occupy_body(database, body: BodyShape, tail: np.ndarray, p_W, psi_rad: float) -> None:
    """The body is here (``InertialDatabase.occupy``): the cells under its rotor disc and
    under its tail (``tail``: ``tail_parts(body, body.half_width_m)``) hold nothing above its
    lowest point."""
    pn, pe = float(p_W[0]), float(p_W[1])
    h_low = -float(p_W[2]) - body.skid_below_cg_m
    database.occupy((pn, pe), body.half_width_m, h_low)
    c, s_ = math.cos(psi_rad), math.sin(psi_rad)
    for x, y, r in tail:
        database.occupy((pn + c * x - s_ * y, pe + s_ * x + c * y), float(r), h_low)


def _tilt_table(body: BodyShape, max_deg: float = 60.0, step_deg: float = 0.5):
    """Lowest point of the body below the centre of gravity (m, down) against a nose-up pitch,
    a nose-down pitch and a bank (each alone), on a grid of angles: (angles, up, down, bank)."""
    ang = np.radians(np.arange(0.0, max_deg + 1e-9, step_deg))
    pts, radii = body.sample_points_B()
    out = []
    for axis, sign in (("pitch", 1.0), ("pitch", -1.0), ("roll", 1.0)):
        low = np.empty(len(ang))
        for k, a in enumerate(ang):
            c, s = math.cos(sign * a), math.sin(sign * a)
            if axis == "pitch":  # nose up = +theta: x forward goes up (z down gets -x s)
                z = -pts[:, 0] * s + pts[:, 2] * c
            else:  # right bank: y right goes down
                z = pts[:, 1] * s + pts[:, 2] * c
            low[k] = float((z + radii).max())
        out.append(low)
    return ang, out[0], out[1], out[2]


@njit(cache=True)
def _tilt_index(low, room):
    """The last index of the table ``low`` (the body's lowest point at each tilt, from 0)
    before the first entry that does not fit in ``room``; 0 when the first does not."""
    for k in range(low.shape[0]):
        if not low[k] <= room:
            return max(k - 1, 0)
    return low.shape[0] - 1


class SafetyLayer:
    """The safety layer of the module docstring, one per flight (it keeps no memory but the
    body's tilt table)."""

    def __init__(
        self,
        params: GuidanceParams,
        body: BodyShape,
        *,
        fov_rad: float,
        mount_forward_m: float,
        speed_mps: float,
        phi_max_rad: float,
    ) -> None:
        self.params = params
        self.body = body
        self.radius_m = float(body.half_width_m)
        self.speed_mps = float(speed_mps)
        cone = 0.5 * fov_rad - math.radians(params.nose_margin_deg)
        self.cone_rad = max(cone, math.radians(1.0))
        self.blind_m = float(mount_forward_m) + self.radius_m / math.tan(self.cone_rad)
        self.phi_max_rad = float(phi_max_rad)
        self._ang, self._low_up, self._low_down, self._low_bank = _tilt_table(body)
        self._tail = tail_parts(body, self.radius_m)
        pts, radii = body.sample_points_B()
        # the body's largest horizontal reach (the tail rotor's far edge)
        self.reach_m = float(np.max(np.hypot(pts[:, 0], pts[:, 1]) + radii))
        # within this angle of the nose the tail stays inside the rotor disc's swept band
        tail_r = (
            float(np.max(np.hypot(self._tail[:, 0], self._tail[:, 1]))) if len(self._tail) else 0.0
        )
        side = self.radius_m - (float(np.max(self._tail[:, 2])) if len(self._tail) else 0.0)
        self.tail_cone_rad = math.asin(min(1.0, side / tail_r)) if tail_r > 0.0 else math.pi

    # ------------------------------------------------------------------ pieces
    @staticmethod
    def _grid(database) -> tuple:
        """The database's arrays and geometry as the kernels take them."""
        n0, e0 = database.origin_ne
        bar = getattr(database, "terrain_bar", database.prior)
        return (database.heights, database.seen, database.ceiling, bar,
                float(n0), float(e0), float(database.cell_m))  # fmt: skip

    def yaw_sweep(self, database, p_ne, psi: float, dpsi: float, h_low: float) -> int:
        """The worst blocking code the tail sweeps turning the heading by ``dpsi``."""
        return int(
            yaw_sweep_kernel(
                *self._grid(database),
                float(p_ne[0]),
                float(p_ne[1]),
                float(psi),
                float(dpsi),
                self._tail,
                float(h_low),
                float(self.params.obstacle_rise_m),
                float(self.params.room_height_tolerance_m),
                float(self.params.room_obstacle_margin_m),
            )
        )

    def room(
        self,
        database,
        p_ne,
        bearing: float,
        h_low: float,
        psi: float,
        max_len: float,
        obstacles_only: bool = False,
    ) -> float:
        """Known-free room (m) along ``bearing`` from ``p_ne`` for a body whose lowest point is
        at ``h_low`` (up), heading ``psi``; the blind band applies when the bearing is within
        the nose cone. Beyond ``tail_cone_rad`` off the nose the tail would leave the rotor
        disc's swept band (a sideways move), so the body's whole reach is swept instead."""
        return self.room_core(database, p_ne, bearing, h_low, psi, max_len, obstacles_only).room

    def room_core(
        self,
        database,
        p_ne,
        bearing: float,
        h_low: float,
        psi: float,
        max_len: float,
        obstacles_only: bool = False,
    ) -> RoomCore:
        """``room`` with the cell that ends it (``RoomCore``)."""
        off = abs(wrap_pi(bearing - psi))
        # (+ CONE_EPS_RAD: the nose leading sends the helicopter along the cone's edge,
        # psi +- cone_rad, which the subtraction above may put a rounding error outside)
        use_blind = off <= self.cone_rad + CONE_EPS_RAD
        radius = self.radius_m if off <= self.tail_cone_rad else self.reach_m
        return known_room_kernel(
            *self._grid(database),
            float(p_ne[0]),
            float(p_ne[1]),
            float(bearing),
            radius,
            float(max_len),
            float(h_low),
            float(self.params.obstacle_rise_m),
            float(psi),
            self.blind_m,
            use_blind,
            float(self.params.room_height_tolerance_m),
            float(self.params.room_distance_tolerance_m),
            float(self.params.room_obstacle_margin_m),
            bool(obstacles_only),
        )

    def tilt_limit(self, h_cg_agl_m: float) -> float:
        """The NOE attitude limit (module docstring, 4) at a centre-of-gravity height above the
        ground: the largest angle at which no part of the body comes within
        ``attitude_clearance_m`` of the ground, for nose up, nose down and bank alike."""
        P = self.params
        room = float(h_cg_agl_m - P.attitude_clearance_m)
        lim = self.phi_max_rad
        for low in (self._low_up, self._low_down, self._low_bank):
            lim = min(lim, float(self._ang[_tilt_index(low, room)]))
        return max(lim, math.radians(P.min_tilt_deg))

    # ------------------------------------------------------------------ the cycle
    def apply(self, gout, p_W, v_W, psi_rad: float, database):
        """The law's ``GuidanceOutput`` made safe: its command's V_d limited by the rooms, its
        heading commanded where the nose must lead, its tilt limited near the ground.
        Returns (GuidanceOutput, SafetyState)."""
        P = self.params
        cmd: PathCommand = gout.command
        pn, pe = float(p_W[0]), float(p_W[1])
        h_cg = -float(p_W[2])
        h_low = h_cg - self.body.skid_below_cg_m
        vn, ve = float(v_W[0]), float(v_W[1])
        speed_h = math.hypot(vn, ve)
        dn, de = cmd.end_ne[0] - pn, cmd.end_ne[1] - pe
        dist = math.hypot(dn, de)
        if dist > 0.5:
            beta = math.atan2(de, dn)
        elif cmd.heading_rad is not None:
            beta = float(cmd.heading_rad)
        else:
            beta = psi_rad
        v_stop = max(self.speed_mps, speed_h, cmd.speed_mps)
        max_len = (
            stopping_distance(v_stop, P.stop_decel_mps2, P.stop_reaction_s) + P.stop_margin_m + 1.0
        )
        # 1. The room along the commanded direction.
        core_d = self.room_core(database, (pn, pe), beta, h_low, psi_rad, max_len)
        room_d = core_d.room
        limit = safe_speed(room_d, math.inf, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m)
        # 2. The nose leads: a direction outside the nose cone that has not been seen far enough
        # for the speed flown is approached through the cone's edge (the helicopter turns
        # towards it as fast as the sensor sweeps the way), and the heading is commanded to it
        # (honoured below the wind-frame blend speed).
        heading = cmd.heading_rad
        nose_turn = False
        end_ne = cmd.end_ne
        # the speed a direction's room must allow for it to be flown as it is (2 and 2b)
        need = min(float(cmd.speed_mps), max(speed_h, P.nose_free_speed_mps))
        off = wrap_pi(beta - psi_rad)
        if abs(off) > self.cone_rad and dist > 0.5:
            nose_turn = True
            if heading is None:
                heading = beta
            if limit < need:
                beta = wrap_pi(psi_rad + math.copysign(self.cone_rad, off))
                end_ne = (pn + dist * math.cos(beta), pe + dist * math.sin(beta))
                core_d = self.room_core(database, (pn, pe), beta, h_low, psi_rad, max_len)
                room_d = core_d.room
                limit = safe_speed(
                    room_d, math.inf, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m
                )
        elif heading is not None and abs(wrap_pi(heading - psi_rad)) > self.cone_rad:
            nose_turn = True  # a hover-turn of the law's
        # 2b. Steer within what has been seen: a command inside the nose cone whose room
        # unknown cells (never looked at, or looked over too high) cut below the speed flown,
        # while a direction nearer the nose, where the sensor has looked, has the room: that
        # direction is flown at the speed instead (the nearest to the command of
        # steer_within_seen_steps equal steps towards the nose). The room along it is the
        # kernel's, so nothing unseen is entered; only the braking for a direction the sensor
        # could not have looked along is saved (a cold start's cells beside the body).
        n_steps = int(P.steer_within_seen_steps)
        if (
            n_steps > 0
            and not nose_turn
            and dist > 0.5
            and limit < need
            and core_d.block_code in (2, 3)
        ):
            off = wrap_pi(beta - psi_rad)
            for k in range(1, n_steps + 1):
                b_k = wrap_pi(beta - off * k / n_steps)
                core_k = self.room_core(database, (pn, pe), b_k, h_low, psi_rad, max_len)
                lim_k = safe_speed(
                    core_k.room, math.inf, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m
                )
                if lim_k >= need:
                    beta, core_d, room_d, limit = b_k, core_k, core_k.room, lim_k
                    end_ne = (pn + dist * math.cos(beta), pe + dist * math.sin(beta))
                    break
        room_v = math.inf
        if speed_h > P.ground_track_min_speed_mps:
            chi = math.atan2(ve, vn)
            room_v = self.room(database, (pn, pe), chi, h_low, psi_rad, max_len)
            limit = min(
                limit,
                safe_speed(room_v, math.inf, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m),
            )
        speed = min(float(cmd.speed_mps), limit)
        r_zd = cmd.r_zd_m
        gamma = cmd.gamma_rad
        braking = False
        room_min = min(room_d, room_v)
        d_emergency = (
            speed_h * P.emergency_reaction_s
            + speed_h * speed_h / (2.0 * P.emergency_decel_mps2)
            + P.stop_margin_m
        )
        if speed_h > limit + P.brake_tolerance_mps and d_emergency > room_min:
            # Faster than the room allows, so much that even braking at emergency_decel_mps2
            # would not stop in it: brake as hard as the autopilot can (V_d = 0 makes
            # Eq. (3) ask for v / tau_v, within the envelope), not merely towards the limit;
            # and climb by brake_climb_m meanwhile, no more: the NOE attitude limit grows with
            # the height (more pitch to brake with), while the envelope (Fig. 5) serves the
            # vertical first, so a steep climb demand would leave no thrust to brake with.
            speed = 0.0
            r_zd = max(float(r_zd), float(p_W[2]) - P.brake_climb_m)
            chi = math.atan2(ve, vn)
            if d_emergency - P.stop_margin_m > room_min and (
                self.room(database, (pn, pe), chi, h_low, psi_rad, max_len, True) <= room_v + 0.5
            ):
                # not even the emergency stop fits, and a seen obstacle (not unknown space)
                # is what it must stop short of: climb by brake_climb_m while braking
                r_zd = min(float(r_zd), float(p_W[2]) - P.brake_climb_m)
            gamma = 0.0
            braking = True
        # 6. Descend only into seen space: a cell looked over blocks only where what may
        # stand in it reaches the body's lowest point, so a descent makes cells ahead block
        # that did not (the crowns of a wood the helicopter sinks into). (a) The command may
        # go below the present height only if the room at the commanded height stops the
        # present speed; otherwise the present height is commanded. (b) A sink already under
        # way reaches ``v_down t_r + v_down^2 / (2 a_dec)`` lower before it is arrested: when
        # the room at that height would not stop the speed either, the sink is arrested (the
        # present height commanded) rather than braked for: braking at 30 kt over a wood,
        # 22 deg nose up, came within 0.31 m of the crowns. ("Stops the speed": the room's
        # safe speed there is at least the horizontal speed and the commanded one.)
        descent_held = False
        if P.descent_room_check:
            v_down = max(float(v_W[2]), 0.0)
            h_sink = h_low - (v_down * P.stop_reaction_s
                              + v_down * v_down / (2.0 * P.stop_decel_mps2))  # fmt: skip
            h_cmd = h_low - max(float(r_zd) - float(p_W[2]), 0.0)
            tol = P.room_height_tolerance_m
            chi = math.atan2(ve, vn)
            moving = speed_h > P.ground_track_min_speed_mps

            def room_at(h: float) -> float:
                r = self.room(database, (pn, pe), beta, h, psi_rad, max_len)
                if moving:
                    r = min(r, self.room(database, (pn, pe), chi, h, psi_rad, max_len))
                return r

            def v_at(h: float) -> float:
                return safe_speed(
                    room_at(h), math.inf, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m
                )

            need = max(speed_h, speed)
            sinking = h_sink < h_low - tol
            v_sink = v_at(h_sink) if sinking else math.inf  # used by (a) and (b)
            if h_cmd < h_low - tol and (v_sink if h_sink <= h_cmd else v_at(h_cmd)) < need:
                r_zd = min(float(r_zd), float(p_W[2]))
                gamma = 0.0  # level at the held height (Eq. 2's feed-forward off)
                descent_held = True
            # (c) Straight down: not below what may stand under the body (within its reach
            # and the obstacle margin): a cell flown over without a return may hold anything
            # up to the height the body passed it at.
            h_cmd = h_low - max(float(r_zd) - float(p_W[2]), 0.0)
            if h_cmd < h_low:
                g = self._grid(database)
                top = float(floor_kernel(*g, pn, pe, self.radius_m + P.room_obstacle_margin_m,
                                         P.obstacle_rise_m))  # fmt: skip
                floor = min(top + P.room_height_tolerance_m, h_low)
                if h_cmd < floor:
                    r_zd = float(r_zd) - (floor - h_cmd)
                    gamma = 0.0
                    descent_held = True
            if sinking and v_sink < need:
                r_zd = min(float(r_zd), float(p_W[2]))  # arrest the sink here
                gamma = 0.0
                descent_held = True
        # 7. Look at what blocks: nearly stopped, with the way along the command ended by a
        # cell never looked at (or looked over too high), the nose is turned towards that
        # cell so the sensor sees it (a hover start beside the unknown would otherwise wait
        # there for ever: nothing new is seen while nothing moves).
        if (
            P.look_at_unknown
            and heading is None
            and speed_h < P.yaw_check_speed_mps
            and speed < P.creep_speed_mps
            and limit < float(cmd.speed_mps)
            and core_d.block_code in (2, 3)
        ):
            look = math.atan2(core_d.block_e - pe, core_d.block_n - pn)
            if abs(wrap_pi(look - psi_rad)) > math.radians(P.yaw_check_deg):
                heading = look
                nose_turn = True
        # 5. Turning on the spot sweeps the tail outside the rotor disc: wherever the heading is
        # commanded (a hover-turn, the nose leading; the autopilot honours it as it slows) the
        # next yaw_check_deg of turn must sweep only known-free cells. A seen obstacle there: the
        # heading is held. Unknown there (behind the helicopter at a start): held too, and the
        # helicopter may creep ahead along the nose (the blind band) to see round itself.
        yaw_blocked = 0
        if braking and speed_h >= P.yaw_check_speed_mps:
            # no turn while braking hard at speed: the autopilot has no authority to spare and
            # a yaw then slews the body sideways (a wall beside the start)
            heading = None
            nose_turn = False
        if heading is not None:
            err = wrap_pi(float(heading) - psi_rad)
            step = math.copysign(min(abs(err), math.radians(P.yaw_check_deg)), err)
            if abs(step) > math.radians(0.5):
                yaw_blocked = self.yaw_sweep(database, (pn, pe), psi_rad, step, h_low)
            if yaw_blocked:
                heading = None  # the autopilot holds the heading (or the wind frame carries it)
                nose_turn = False
                if (
                    yaw_blocked != 1
                    and speed < P.creep_speed_mps
                    and speed_h < P.yaw_check_speed_mps
                ):
                    room_n = self.room(database, (pn, pe), psi_rad, h_low, psi_rad, max_len)
                    v_n = safe_speed(
                        room_n, P.creep_speed_mps, P.stop_decel_mps2, P.stop_reaction_s,
                        P.stop_margin_m,
                    )  # fmt: skip
                    if v_n > speed:
                        speed = v_n
                        end_ne = (
                            pn + P.creep_distance_m * math.cos(psi_rad),
                            pe + P.creep_distance_m * math.sin(psi_rad),
                        )
        # 4. The NOE attitude limit, from the ground, or from what stands (or may stand) under
        # the body's reach when that is higher: a wood's crowns under a flare or a dive
        h_ground = float(database.height_at_point(pn, pe))
        if P.tilt_over_obstacles:
            g = self._grid(database)
            top = float(floor_kernel(*g, pn, pe, self.reach_m, P.obstacle_rise_m))
            if top > h_ground and top < h_cg:
                h_ground = top
        tilt = self.tilt_limit(h_cg - h_ground)
        new_cmd = replace(
            cmd,
            end_ne=end_ne,
            speed_mps=speed,
            gamma_rad=gamma,
            r_zd_m=r_zd,
            heading_rad=heading,
            tilt_max_rad=tilt,
        )
        state = SafetyState(room_d, room_v, limit, nose_turn, tilt, yaw_blocked, descent_held)
        out = replace(
            gout,
            command=new_cmd,
            path_end_ne=end_ne,
            safe_speed_mps=min(gout.safe_speed_mps, speed),
        )
        return out, state
