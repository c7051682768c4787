"""The VFH+ baseline (guidance law "vfh"): a polar-histogram obstacle avoider to compare with.

Implemented from the published description of VFH+ (I. Ulrich and J. Borenstein, "VFH+:
Reliable Obstacle Avoidance for Fast Mobile Robots", IEEE ICRA 1998), Secs. 2-5 there, on the
same inertial database the paper's guidance reads (Sec. III.C). Each guidance cycle:

1. Active window (U&B Sec. 2): the database cells within ``window_radius_m`` of the helicopter.
   A cell's *certainty* c (U&B's c_ij, a histogram-grid count there) comes from the database's
   height: the rise of the cell above the local ground (the lowest cell within
   ``ground_window_m``), ramped from 0 at ``GuidanceParams.obstacle_rise_m`` (the paper's
   "sufficiently large increase in altitude", the same test as the 2D range map) to 1 at
   ``rise_full_m``. Named adaptation: the database stores heights, not occupancy counts.
2. Primary polar histogram (U&B Eqs. 1-5): magnitude m = c^2 (a - b d^2) with
   a - b d_max^2 = 1; each cell is enlarged by r_rs = half-width + safety margin: it counts in
   every sector within gamma = asin(r_rs / d) of its bearing (gamma = 90 deg once d <= r_rs).
   Named discretisation: a sector counts when its *extent* overlaps [beta - gamma,
   beta + gamma] (U&B test the sector's centre), so an obstacle can never fall between sectors.
3. Binary polar histogram with hysteresis (U&B Eq. 6): blocked above ``threshold_high``, free
   below ``threshold_low``, unchanged in between.
4. Masked polar histogram (U&B Sec. 4): the helicopter's turning ability. At ground speed v
   with the envelope's bank limit phi_max (Eqs. 7, 12: lateral acceleration g tan phi_max) the
   turn radius is r = v^2 / (g tan phi_max); circles of that radius left and right of the
   ground track. An obstacle cell closer than r + r_rs to a circle's centre blocks every
   direction beyond its bearing on that side. At hover r = 0: nothing is masked (the
   helicopter can turn on the spot, unlike U&B's robot at speed).
5. Valleys and the cost function (U&B Sec. 5): runs of free sectors. A wide valley (more than
   ``wide_valley_deg``) gives candidates half that width inside each border, plus the target
   bearing when it lies between those two; a narrow valley gives its centre. The candidate of
   least g(c) = mu1 D(c, target) + mu2 D(c, ground track) + mu3 D(c, previous direction) is
   taken (U&B's goal-oriented weights 5, 2, 2, mu1 > mu2 + mu3).

The target is the paper's reference point (the same ``reference_point`` as law "paper"), so
both laws follow the route the same way; the altitude profile (Fig. 4), the safe speed
(Sec. II.B) and the ``PathCommand``/``GuidanceOutput`` are the paper guidance's own
(``noeflight.guidance.base``), so the closed loop swaps the laws without knowing.
Named simplification: when every direction is blocked (no valley) VFH+ has no answer; here the
helicopter then flies straight to the reference point and the altitude profile climbs over
(mode "contour"), as the paper's guidance ends up doing (Fig. 3's last branch), so that the
comparison is of the lateral decisions only. There is no hover-turn mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight.control.command import PathCommand
from noeflight.control.params import AutopilotParams
from noeflight.frames import wrap_pi
from noeflight.guidance.base import GuidanceOutput, _GuidanceBase
from noeflight.guidance.modes import Mode
from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.path_selection import Selection, corridor_free_length
from noeflight.guidance.range_map import compute_range_map
from noeflight.guidance.safe_speed import safe_speed
from noeflight.vehicle.geometry import BodyShape

G_MPS2 = 9.80665  # standard gravity
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class VfhParams:
    """VFH+ parameters (U&B 1998). The one place their defaults live."""

    sector_deg: float = 5.0  # alpha: angular resolution (U&B: 5 deg, 72 sectors)
    # Active window radius d_max: ~6.5 s of flight at 15 kt, beyond the paper's 4 s reference
    # look-ahead, well inside the 150 m range map and the database's 300 m half-size.
    window_radius_m: float = 50.0
    # a: magnitude of a cell at the helicopter relative to one at the window edge (U&B choose
    # a, b with a - b d_max^2 = 1); 4 makes a tree at 10 m count about 4x one at 50 m.
    near_weight: float = 4.0
    rise_full_m: float = 5.0  # rise over local ground at which certainty reaches 1 (> 10 ft)
    # Local ground: the lowest cell within this (square half-size): wider than a tree crown
    # (radius 2-4 m) and half a house, so that their tops are measured from the ground beside.
    ground_window_m: float = 10.0
    # Hysteresis thresholds (U&B tau_low, tau_high), in units of one fully certain cell at the
    # window edge (magnitude 1): any single certain cell in the window blocks (a pole is one
    # cell); a sector frees only when its magnitude falls below a third of that.
    threshold_high: float = 0.9
    threshold_low: float = 0.3
    mask_certainty: float = 0.5  # cells at least this certain take part in the turn mask
    # s_max: wider valleys give border candidates half this inside each border. U&B use
    # 16 sectors (80 deg) for a robot; 40 deg here as the enlargement already holds the margin.
    wide_valley_deg: float = 40.0
    mu_target: float = 5.0  # mu1 (U&B goal-oriented: mu1 > mu2 + mu3)
    mu_heading: float = 2.0  # mu2: current direction of motion
    mu_previous: float = 2.0  # mu3: previous selected direction

    @property
    def n_sectors(self) -> int:
        return int(round(360.0 / self.sector_deg))


# ---------------------------------------------------------------------------------- pieces
def window_cells(heights, origin_ne, cell_m, p_ne, vp: VfhParams, rise_min_m: float):
    """The active window's cells that hold some certainty: (dn, de, certainty) arrays, W offsets
    of the cell centres from ``p_ne``. Certainty = clip((rise - rise_min) / (rise_full -
    rise_min), 0, 1), rise = height - min height within ``ground_window_m`` (step 1)."""
    ni, nj = heights.shape
    n0, e0 = origin_ne
    reach = int(math.ceil(vp.window_radius_m / cell_m))
    g = int(math.ceil(vp.ground_window_m / cell_m))
    ic = int(math.floor((p_ne[0] - n0) / cell_m))
    jc = int(math.floor((p_ne[1] - e0) / cell_m))
    i0, i1 = max(0, ic - reach - g), min(ni, ic + reach + g + 1)
    j0, j1 = max(0, jc - reach - g), min(nj, jc + reach + g + 1)
    empty = (np.zeros(0), np.zeros(0), np.zeros(0))
    if i1 <= i0 or j1 <= j0:
        return empty
    # imported here: scipy.ndimage costs ~0.1-0.17 s to import, paid only by a vfh flight
    from scipy.ndimage import minimum_filter

    sub = np.asarray(heights[i0:i1, j0:j1], dtype=float)
    ground = minimum_filter(sub, size=2 * g + 1, mode="nearest")
    span = vp.rise_full_m - rise_min_m
    cert = np.clip((sub - ground - rise_min_m) / span, 0.0, 1.0)
    ii, jj = np.nonzero(cert > 0.0)
    dn = n0 + (i0 + ii + 0.5) * cell_m - p_ne[0]
    de = e0 + (j0 + jj + 0.5) * cell_m - p_ne[1]
    inside = np.hypot(dn, de) <= vp.window_radius_m
    if not inside.any():
        return empty
    return dn[inside], de[inside], cert[ii[inside], jj[inside]]


def sector_bearings(n_sectors: int) -> np.ndarray:
    """Centre bearing of each sector (from north, clockwise; sector 0 points north)."""
    return np.arange(n_sectors) * (_TWO_PI / n_sectors)


def primary_histogram(dn, de, certainty, vp: VfhParams, enlarge_m: float) -> np.ndarray:
    """H^p_k = sum of m_ij over the cells whose enlarged extent overlaps sector k (step 2)."""
    K = vp.n_sectors
    H = np.zeros(K)
    if len(dn) == 0:
        return H
    alpha = _TWO_PI / K
    d = np.hypot(dn, de)
    b = (vp.near_weight - 1.0) / vp.window_radius_m**2  # a - b d_max^2 = 1
    m = certainty**2 * (vp.near_weight - b * d * d)
    beta = np.arctan2(de, dn)
    gamma = np.arcsin(np.minimum(1.0, enlarge_m / np.maximum(d, 1e-9)))
    diff = np.abs((sector_bearings(K)[None, :] - beta[:, None] + math.pi) % _TWO_PI - math.pi)
    hit = diff <= (gamma + 0.5 * alpha)[:, None]
    return (hit * m[:, None]).sum(axis=0)


def binary_histogram(H: np.ndarray, previous: np.ndarray | None, vp: VfhParams) -> np.ndarray:
    """True = blocked (step 3): above high, free below low, the previous state in between."""
    prev = np.zeros(len(H), dtype=bool) if previous is None else previous
    return np.where(H > vp.threshold_high, True, np.where(H < vp.threshold_low, False, prev))


def turn_limits(dn, de, certainty, track_rad, turn_radius_m, enlarge_m, vp: VfhParams):
    """(left, right) limits of the reachable directions, relative to the ground track (step 4).

    Right turn circle centre r (cos(track+90), sin(track+90)); a cell closer than r + r_rs to
    it, on the right (relative bearing in [0, pi)), limits the right turns to its bearing; the
    same on the left. Returns (-pi, pi) when nothing masks.
    """
    left, right = -math.pi, math.pi
    if turn_radius_m <= 0.0 or len(dn) == 0:
        return left, right
    sel = certainty >= vp.mask_certainty
    dn, de = dn[sel], de[sel]
    rel = (np.arctan2(de, dn) - track_rad + math.pi) % _TWO_PI - math.pi
    reach2 = (turn_radius_m + enlarge_m) ** 2
    for side, sign in (("right", 1.0), ("left", -1.0)):
        cn = turn_radius_m * math.cos(track_rad + sign * 0.5 * math.pi)
        ce = turn_radius_m * math.sin(track_rad + sign * 0.5 * math.pi)
        close = (dn - cn) ** 2 + (de - ce) ** 2 < reach2
        on_side = (rel >= 0.0) if side == "right" else (rel < 0.0)
        r = rel[close & on_side]
        if r.size:
            if side == "right":
                right = min(right, float(r.min()))
            else:
                left = max(left, float(r.max()))
    return left, right


def masked_histogram(blocked, track_rad, left_rad, right_rad) -> np.ndarray:
    """Blocked, or outside [left, right] about the ground track (step 4)."""
    rel = (sector_bearings(len(blocked)) - track_rad + math.pi) % _TWO_PI - math.pi
    return blocked | (rel < left_rad) | (rel > right_rad)


def valleys(blocked: np.ndarray) -> list[tuple[int, int]]:
    """Runs of free sectors as (first, count), in increasing bearing from ``first`` (circular).

    All free: one run (0, K). All blocked: none.
    """
    K = len(blocked)
    if not blocked.any():
        return [(0, K)]
    if blocked.all():
        return []
    start = int(np.argmax(blocked))  # begin the scan on a blocked sector
    out = []
    k, n_free, first = 0, 0, None
    for step in range(1, K + 1):
        k = (start + step) % K
        if not blocked[k]:
            if first is None:
                first, n_free = k, 0
            n_free += 1
        elif first is not None:
            out.append((first, n_free))
            first = None
    if first is not None:
        out.append((first, n_free))
    return out


def candidates(blocked: np.ndarray, target_rad: float, vp: VfhParams) -> list[float]:
    """Candidate directions (bearings, rad) from the valleys of the masked histogram (step 5)."""
    K = len(blocked)
    alpha = _TWO_PI / K
    s_max = vp.wide_valley_deg / vp.sector_deg  # in sectors
    k_t = (target_rad % _TWO_PI) / alpha  # fractional sector of the target
    out: list[float] = []
    for first, n in valleys(blocked):
        if n == K:  # no obstacle at all: straight at the target
            return [wrap_pi(target_rad)]
        last = first + n - 1  # may exceed K (wraps)
        if n > s_max:
            # The borders are the run's outer sector edges, first - 1/2 and last + 1/2.
            c_l = first - 0.5 + 0.5 * s_max  # s_max/2 inside the left (low-bearing) border
            c_r = last + 0.5 - 0.5 * s_max  # s_max/2 inside the right border
            out += [wrap_pi(c_l * alpha), wrap_pi(c_r * alpha)]
            t = (k_t - first) % K + first  # the target, unwrapped into this run's frame
            if c_l <= t <= c_r:
                out.append(wrap_pi(target_rad))
        else:
            out.append(wrap_pi((first + 0.5 * (n - 1)) * alpha))
    return out


def _ang(a: float, b: float) -> float:
    return abs(wrap_pi(a - b))


def choose(
    cands: list[float], target_rad: float, track_rad: float, previous_rad: float | None, vp
) -> float | None:
    """The candidate of least g(c) (U&B Eq. for the cost; first one on a tie), or None."""
    prev = track_rad if previous_rad is None else previous_rad
    best, best_g = None, math.inf
    for c in cands:
        g = (
            vp.mu_target * _ang(c, target_rad)
            + vp.mu_heading * _ang(c, track_rad)
            + vp.mu_previous * _ang(c, prev)
        )
        if g < best_g - 1e-12:
            best, best_g = c, g
    return best


# ------------------------------------------------------------------------------ the avoider
@dataclass(frozen=True)
class VfhDecision:
    direction_rad: float | None  # selected bearing, None when every direction is blocked
    mode: Mode  # DIRECT, TURN_LEFT, TURN_RIGHT or CONTOUR (no hover-turn)
    primary: np.ndarray  # H^p (K,)
    blocked: np.ndarray  # binary histogram (K,), True = blocked
    masked: np.ndarray  # masked histogram (K,)
    limits_rad: tuple[float, float]  # (left, right) turn limits relative to the track


class VfhPlus:
    """Steps 1-5 with their memory: the binary histogram and the previous direction."""

    def __init__(self, vp: VfhParams, rise_min_m: float, enlarge_m: float, lat_accel_mps2):
        self.vp = vp
        self.rise_min_m = float(rise_min_m)
        self.enlarge_m = float(enlarge_m)
        self.lat_accel_mps2 = float(lat_accel_mps2)
        self.reset()

    def reset(self) -> None:
        self.binary: np.ndarray | None = None
        self.previous_rad: float | None = None

    def update(self, database, p_ne, track_rad: float, speed_mps: float, target_rad: float):
        vp = self.vp
        dn, de, c = window_cells(
            database.heights, database.origin_ne, float(database.cell_m), p_ne, vp, self.rise_min_m
        )
        H = primary_histogram(dn, de, c, vp, self.enlarge_m)
        self.binary = binary_histogram(H, self.binary, vp)
        r_turn = speed_mps * speed_mps / self.lat_accel_mps2
        left, right = turn_limits(dn, de, c, track_rad, r_turn, self.enlarge_m, vp)
        masked = masked_histogram(self.binary, track_rad, left, right)
        direction = choose(
            candidates(masked, target_rad, vp), target_rad, track_rad, self.previous_rad, vp
        )
        if direction is None:
            mode = Mode.CONTOUR
        else:
            dev = wrap_pi(direction - target_rad)
            half = 0.5 * math.radians(vp.sector_deg)
            if abs(dev) <= half:
                mode = Mode.DIRECT
            else:
                mode = Mode.TURN_LEFT if dev < 0 else Mode.TURN_RIGHT
            self.previous_rad = direction
        return VfhDecision(direction, mode, H, self.binary.copy(), masked, (left, right))


class VfhGuidance(_GuidanceBase):
    """Law "vfh": the paper's reference point, VFH+ for the direction, the paper's altitude
    profile and safe speed, the same ``GuidanceOutput`` as ``Guidance``."""

    def __init__(
        self,
        params: GuidanceParams,
        body: BodyShape,
        route,
        speed_mps: float,
        clearance_m: float,
        vfh: VfhParams | None = None,
        *,
        autopilot: AutopilotParams,
    ) -> None:
        ap = autopilot  # the scenario's: its bank limit sets VFH+'s turning circles
        self.vfh_params = vfh if vfh is not None else VfhParams()
        lat = G_MPS2 * math.tan(math.radians(ap.phi_max_deg))  # Eqs. (7), (12) at hover thrust
        self._avoider = VfhPlus(
            self.vfh_params,
            params.obstacle_rise_m,
            body.half_width_m + params.safety_margin_m,
            lat,
        )
        super().__init__(params, body, route, speed_mps, clearance_m)

    def reset(self) -> None:
        super().reset()
        self._avoider.reset()
        self.last_decision: VfhDecision | None = None

    def update(self, p_W, v_W, psi_rad: float, database) -> GuidanceOutput:
        P = self.params
        p_ne, h_cg, chi, speed_h, ref = self._situation(p_W, v_W, psi_rad)
        dist, target = self._range_and_bearing(p_ne, ref.point_ne)
        target = chi if target is None else target
        dec = self._avoider.update(database, p_ne, chi, speed_h, target)
        self.last_decision = dec
        rmap = compute_range_map(database, p_ne, psi_rad, P)
        w = self.half_width_m + P.safety_margin_m
        if dec.direction_rad is None:  # no valley: straight on and climb over (named above)
            bearing, end = target, ref.point_ne
            limit = self.speed_mps
        else:
            bearing = dec.direction_rad
            # The segment: as long as the reference look-ahead, along the chosen direction.
            length = max(dist, self.speed_mps * P.reference_lookahead_s)
            end = (p_ne[0] + length * math.cos(bearing), p_ne[1] + length * math.sin(bearing))
            room = corridor_free_length(rmap, bearing, w)
            limit = safe_speed(
                room, self.speed_mps, P.stop_decel_mps2, P.stop_reaction_s, P.stop_margin_m
            )
        v_d, alt = self._profile(database, p_ne, h_cg, bearing, limit, speed_h)
        cmd = PathCommand(end, v_d, alt.gamma_rad, alt.r_zd_m)
        detail = (
            f"ref bearing {math.degrees(target):.1f} deg, path bearing "
            f"{math.degrees(bearing):.1f} deg"
        )
        return GuidanceOutput(
            command=cmd,
            mode=dec.mode,
            reference_ne=ref.point_ne,
            path_end_ne=end,
            safe_speed_mps=v_d,
            h_cmd_m=alt.h_cg_cmd_m,
            events=self._mode_events(dec.mode, detail),
            range_map=rmap,
            selection=Selection(dec.mode, end, bearing),
            reference=ref,
        )
