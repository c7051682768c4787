"""Two-dimensional flight-path selection: the flowchart of Fig. 3 (Sec. II.A, third block).

Each guidance cycle (Fig. 3, top to bottom):
1. "The guidance begins by checking for a clear path directly to the reference point. If the
   path exists, it would be selected."                                     -> ``Mode.DIRECT``
2. "If the path to the reference point is blocked, the guidance starts searching first to the
   left for a clear path to some turning point ... followed by a similar search for a clear
   path to the right", within "some maximum deviation from the reference point bearing".
3. Neither: "the guidance commands a hover-and-turn maneuver toward the reference point
   bearing"                                                                -> ``HOVER_TURN``
   "If there is still no clear path when the vehicle is pointing directly at the reference
   point, it simply commands a path directly to the reference point" (contour flight, the
   altitude profile climbs over)                                           -> ``CONTOUR``
4. One path: "that path is selected".                          -> ``TURN_LEFT`` / ``TURN_RIGHT``
5. Both: the one whose turning point "coincides with the path selected in the previous
   guidance cycle"; otherwise, if "the current ground-track angle ... falls in between the two
   paths", the one "with less deviation from the reference point bearing"; otherwise the one
   "with less deviation from the current ground-track angle".

Definitions (docs/guidance.md):
- "Clear path" to a point at distance L on bearing beta: no range-map obstacle in the corridor
  of half-width w = body.half_width_m + safety_margin_m ahead of the helicopter, i.e. in the
  set {along-track in (0, L], |cross-track| < w} plus the disc of radius w about the end.
  The corridor is convex and starts at the helicopter, so each azimuth's ray leaves it once,
  at t_exit(azimuth); the path is blocked iff some bin has range < t_exit. Obstacles abeam or
  behind (along-track <= 0) do not block: the helicopter is already past them.
- Turning point: an azimuth where the range jumps by turning_point_jump_m or more between
  adjacent bins (onto an obstacle: by turning_point_room_widths corridor widths when that is
  more, the room behind the edge that gives "the potential to go around some obstacle"). The
  near side is an obstacle edge E at range r; the path to pass it goes on the bearing tangent
  to the circle of radius w about E (edge bearing -/+ asin(w / r)), and the turning point is
  the tangent point plus turning_point_extend_m along that bearing. So the helicopter passes
  the edge with its half-width plus margin, and the segment is checked as a corridor like the
  direct path.
- A path is a "left" path when its bearing is left of (less than) the reference bearing, a
  "right" path otherwise; each search takes the clear candidate of least deviation.
- Interpretation, named: once in contour flight it stays in contour until the direct path to
  the reference point is clear again ("a switch to contour flight"; the guidance "prefer[s]
  contour flight in difficult spots over tenacious search for open paths"): no hover-turning
  again when the heading drifts while climbing over, and no weaving into gaps of the wood it
  is climbing over.
- Interpretation, named: one hover-turn per blockage. After a hover-turn, a lateral path found
  during or after it is followed, but if that path too ends in a dead end before the direct
  path to the reference point has been clear again, Fig. 3's next hover-turn is replaced by
  contour flight (``max_hover_turns``). The paper's guidance "was designed to prefer contour
  flight in difficult spots over tenacious search for open paths as in the maze problem";
  without this, closed-loop flights in dense woods alternated left and right turning paths
  with hover-turns between them until they timed out.
- The search is also "constrained to an envelope about the vehicle's centerline":
  candidates more than search_envelope_deg from the heading are not searched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight.frames import wrap_pi
from noeflight.guidance import _kernels
from noeflight.guidance.modes import Mode
from noeflight.guidance.params import GuidanceParams
from noeflight.guidance.range_map import RangeMap

_TINY_M = 1e-6  # a reference point closer than this is reached: the direct path is trivial
# cos(delta) above which an azimuth counts as ahead of the path: exactly abeam (cos = 6e-17 in
# floating point at 90 deg) is not ahead.
_AHEAD_COS = 1e-9


@dataclass(frozen=True)
class TurningPath:
    """A candidate path to a turning point (all W, north-east)."""

    side: str  # "left" | "right" (of the reference bearing)
    bearing_rad: float  # of the path
    length_m: float
    end_ne: tuple[float, float]  # the turning point
    edge_ne: tuple[float, float]  # the obstacle edge it passes
    deviation_rad: float  # bearing - reference bearing (wrapped; < 0 left)


@dataclass(frozen=True)
class Selection:
    """The 2D path selected this cycle."""

    mode: Mode
    end_ne: tuple[float, float]  # end of the 2D path segment (the hover point in hover_turn)
    bearing_rad: float  # of the path (the reference bearing in hover_turn and contour)
    edge_ne: tuple[float, float] | None = None  # obstacle edge passed (turn modes)
    left: TurningPath | None = None  # the clear paths found, for logs and plots
    right: TurningPath | None = None


def _exit_ranges(delta: np.ndarray, length: float, half_width: float) -> np.ndarray:
    """Range at which a ray at angle ``delta`` from the path leaves the corridor; 0 behind."""
    c = np.cos(delta)
    c = np.where(c > _AHEAD_COS, c, 0.0)
    s = np.abs(np.sin(delta))
    with np.errstate(divide="ignore", invalid="ignore"):
        side = np.where(s > 0.0, half_width / s, np.inf)
        front = np.where(c > 0.0, length / c, np.inf)
    rect = np.where(c > 0.0, np.minimum(side, front), 0.0)
    disc = half_width**2 - (length * s) ** 2
    cap = np.where(disc >= 0.0, length * c + np.sqrt(np.maximum(disc, 0.0)), 0.0)
    return np.where(c > 0.0, np.maximum(rect, cap), 0.0)


def _map_arrays(rmap: RangeMap) -> tuple[np.ndarray, np.ndarray] | None:
    """(bearing, range) as contiguous float64 for the kernels; None for other dtypes (then the
    numpy code runs, whose arithmetic would be in that dtype)."""
    b, r = rmap.bearing_rad, rmap.range_m
    if (
        isinstance(b, np.ndarray)
        and isinstance(r, np.ndarray)
        and b.dtype == np.float64
        and r.dtype == np.float64
    ):
        return np.ascontiguousarray(b), np.ascontiguousarray(r)
    return None


def corridor_is_clear(
    rmap: RangeMap, bearing_rad: float, length_m: float, half_width_m: float
) -> bool:
    """True when no obstacle of the map lies in the corridor to ``length_m`` on the bearing."""
    arrays = _map_arrays(rmap)
    if arrays is None:
        return _corridor_is_clear_numpy(rmap, bearing_rad, length_m, half_width_m)
    w = float(half_width_m)
    return _kernels.corridor_clear(
        *arrays,
        float(rmap.max_range_m),
        float(bearing_rad),
        float(length_m),
        w,
        w**2,
        _AHEAD_COS,
    )


def _corridor_is_clear_numpy(
    rmap: RangeMap, bearing_rad: float, length_m: float, half_width_m: float
) -> bool:
    """corridor_is_clear in numpy: the arithmetic the kernel follows (its reference)."""
    obstacle = rmap.range_m < rmap.max_range_m
    if not obstacle.any():
        return True
    delta = rmap.bearing_rad[obstacle] - bearing_rad
    t_exit = _exit_ranges(delta, length_m, half_width_m)
    return bool(np.all(rmap.range_m[obstacle] >= t_exit))


def corridor_free_length(rmap: RangeMap, bearing_rad: float, half_width_m: float) -> float:
    """How far the helicopter's disc of radius ``half_width_m`` can move along the bearing
    before it touches an obstacle of the map (``max_range_m`` when nothing is in the way)."""
    arrays = _map_arrays(rmap)
    if arrays is None:
        return _corridor_free_length_numpy(rmap, bearing_rad, half_width_m)
    w = float(half_width_m)
    free = _kernels.corridor_free_length(
        *arrays, float(rmap.max_range_m), float(bearing_rad), w, w**2, _AHEAD_COS
    )
    if not free.found:
        return float(rmap.max_range_m)
    return float(max(0.0, min(float(free.length_m), rmap.max_range_m)))


def _corridor_free_length_numpy(rmap: RangeMap, bearing_rad: float, half_width_m: float) -> float:
    """corridor_free_length in numpy: the arithmetic the kernel follows (its reference)."""
    r = rmap.range_m
    delta = rmap.bearing_rad - bearing_rad
    along = r * np.cos(delta)
    cross = r * np.abs(np.sin(delta))
    hit = (r < rmap.max_range_m) & (along > _AHEAD_COS * r) & (cross < half_width_m)
    if not hit.any():
        return float(rmap.max_range_m)
    x = along[hit] - np.sqrt(half_width_m**2 - cross[hit] ** 2)
    return float(max(0.0, min(float(x.min()), rmap.max_range_m)))


def turning_jump_m(params: GuidanceParams, half_width_m: float) -> float:
    """The range discontinuity onto an obstacle that makes a turning point (and ends the face
    a path passes): ``turning_point_jump_m``, or ``turning_point_room_widths`` widths of the
    turning path's corridor (half-width ``half_width_m``) when that is more: room behind the
    edge to turn into, "the potential to go around some obstacle"."""
    return max(
        float(params.turning_point_jump_m),
        float(params.turning_point_room_widths) * 2.0 * float(half_width_m),
    )


def turning_jumps(rmap: RangeMap, params: GuidanceParams, half_width_m: float) -> np.ndarray:
    """Per bin k, the rise onto bin k that makes an opening: ``turning_jump_m`` where bin k's
    range is an obstacle's (a pocket between obstacles must hold the corridor), and
    ``turning_point_jump_m`` where it is no obstacle within range or a cell never looked at
    (what lies behind is not known to be closed: the edge is a turning point as before)."""
    room = turning_jump_m(params, half_width_m)
    base = float(params.turning_point_jump_m)
    if room <= base:  # the rule off (the default): one threshold for every bin
        return np.full(rmap.n, base)
    r = rmap.range_m
    obstacle = r < rmap.max_range_m
    if rmap.obstacle_m is not None and rmap.unknown_m is not None:
        obstacle &= rmap.obstacle_m <= rmap.unknown_m
    return np.where(obstacle, room, base).astype(np.float64)


def turning_candidates(
    rmap: RangeMap,
    p_ne,
    ref_bearing_rad: float,
    half_width_m: float,
    params: GuidanceParams,
    heading_rad: float | None = None,
) -> tuple[list[TurningPath], list[TurningPath]]:
    """Candidate paths to turning points, (left, right), each in order of increasing deviation
    from the reference bearing, within the max-deviation envelope and (when ``heading_rad`` is
    given) within ``search_envelope_deg`` of the heading. Not yet checked clear."""
    arrays = _map_arrays(rmap)
    if arrays is None:
        return _turning_candidates_numpy(
            rmap, p_ne, ref_bearing_rad, half_width_m, params, heading_rad
        )
    bearing, r = arrays
    p = np.asarray(p_ne, dtype=float)[:2]
    out = np.empty((2 * len(r), 8))  # at most one candidate per bin and side
    count = _kernels.turning_candidates(
        r,
        bearing,
        float(rmap.max_range_m),
        float(rmap.step_rad),
        bool(rmap.full_circle),
        turning_jumps(rmap, params, half_width_m),
        float(p[0]),
        float(p[1]),
        float(ref_bearing_rad),
        float(half_width_m),
        math.radians(params.max_deviation_deg),
        heading_rad is not None,
        0.0 if heading_rad is None else float(heading_rad),
        math.radians(params.search_envelope_deg),
        float(params.turning_point_extend_m),
        out,
    )
    left: list[TurningPath] = []
    right: list[TurningPath] = []
    for b, length, end_n, end_e, edge_n, edge_e, dev, side in out[:count].tolist():
        if side == 0.0:
            left.append(TurningPath("left", b, length, (end_n, end_e), (edge_n, edge_e), dev))
        else:
            right.append(TurningPath("right", b, length, (end_n, end_e), (edge_n, edge_e), dev))
    left.sort(key=lambda t: abs(t.deviation_rad))
    right.sort(key=lambda t: abs(t.deviation_rad))
    return left, right


def _turning_candidates_numpy(
    rmap: RangeMap,
    p_ne,
    ref_bearing_rad: float,
    half_width_m: float,
    params: GuidanceParams,
    heading_rad: float | None = None,
) -> tuple[list[TurningPath], list[TurningPath]]:
    """turning_candidates in numpy and Python: the arithmetic the kernel follows (its
    reference)."""
    r = rmap.range_m
    jump = turning_jumps(rmap, params, half_width_m)
    half = 0.5 * rmap.step_rad
    if rmap.full_circle:
        r_prev, r_next = np.roll(r, 1), np.roll(r, -1)
        j_prev, j_next = np.roll(jump, 1), np.roll(jump, -1)
    else:
        r_prev = np.concatenate([[-np.inf], r[:-1]])
        r_next = np.concatenate([r[1:], [-np.inf]])
        j_prev = np.concatenate([[0.0], jump[:-1]])
        j_next = np.concatenate([jump[1:], [0.0]])
    # Edge with the opening on its left (the obstacle is passed on the helicopter's right).
    k_open_left = np.nonzero(r_prev - r >= j_prev)[0]
    # Edge with the opening on its right (the obstacle is passed on the helicopter's left).
    k_open_right = np.nonzero(r_next - r >= j_next)[0]
    p = np.asarray(p_ne, dtype=float)[:2]
    max_dev = math.radians(params.max_deviation_deg)
    envelope = math.radians(params.search_envelope_deg)
    left: list[TurningPath] = []
    right: list[TurningPath] = []
    n = rmap.n
    quarter = 0.5 * math.pi
    for ks, sign in ((k_open_left, -1.0), (k_open_right, 1.0)):
        # The obstacle lies on the far side of the edge from the opening: bins k, k + 1, ...
        # for an opening on the left (sign -1), k, k - 1, ... for one on the right.
        inward = 1 if sign < 0.0 else -1
        for k in ks:
            rk = float(r[k])
            edge_bearing = float(rmap.bearing_rad[k]) + sign * half
            # Pass the whole visible face of the obstacle, not only its edge: the bearing that
            # keeps every bin of the run from the edge to the next opening (a rise of
            # turning_point_jump_m or more) at half_width_m or more from the path line. The
            # edge alone is not enough at close range, where the near side of a crown lies
            # closer to the tangent through the edge than the edge itself (the corridor check
            # would then reject the very path built to pass it, as seen in closed-loop flights).
            bearing = edge_bearing + sign * _pass_offset(rk, half_width_m)
            j = k
            for _ in range(n - 1):
                j_next = j + inward
                if rmap.full_circle:
                    j_next %= n
                elif not 0 <= j_next < n:
                    break
                rj = float(r[j_next])
                if rj >= rmap.max_range_m or rj - float(r[j]) >= float(jump[j_next]):
                    break  # no obstacle, or an opening: the run ends
                a_j = float(rmap.bearing_rad[j_next]) + sign * half
                if abs(wrap_pi(a_j - edge_bearing)) > quarter:
                    break  # beyond abeam of the edge: behind any path that passes it
                b_j = a_j + sign * _pass_offset(rj, half_width_m)
                if sign * wrap_pi(b_j - bearing) > 0.0:
                    bearing = b_j
                j = j_next
            bearing = wrap_pi(bearing)
            dev = wrap_pi(bearing - ref_bearing_rad)
            if abs(dev) > max_dev:
                continue
            # "The search for these paths are constrained to an envelope about the vehicle's
            # centerline": no path that would turn the helicopter back on itself.
            if heading_rad is not None and abs(wrap_pi(bearing - heading_rad)) > envelope:
                continue
            # The turning point: turning_point_extend_m past the point abeam of the edge (the
            # tangent point when the edge alone sets the bearing).
            abeam = rk * math.cos(wrap_pi(edge_bearing - bearing))
            length = max(abeam, 0.0) + params.turning_point_extend_m
            u = (math.cos(bearing), math.sin(bearing))
            end = (float(p[0] + length * u[0]), float(p[1] + length * u[1]))
            edge = (
                float(p[0] + rk * math.cos(edge_bearing)),
                float(p[1] + rk * math.sin(edge_bearing)),
            )
            side = "left" if dev < 0.0 else "right"
            tp = TurningPath(side, bearing, length, end, edge, dev)
            (left if side == "left" else right).append(tp)
    left.sort(key=lambda t: abs(t.deviation_rad))
    right.sort(key=lambda t: abs(t.deviation_rad))
    return left, right


def _pass_offset(r_m: float, half_width_m: float) -> float:
    """Angle between the ray to a point at range r and the path that passes it at the
    half-width: asin(w / r) (a right angle when the point is within w already)."""
    return math.asin(min(1.0, half_width_m / r_m)) if r_m > 0.0 else 0.5 * math.pi


def first_clear(
    rmap: RangeMap, candidates: list[TurningPath], half_width_m: float
) -> TurningPath | None:
    """The first candidate whose segment is a clear corridor (Fig. 3: search left / right)."""
    for tp in candidates:
        if corridor_is_clear(rmap, tp.bearing_rad, tp.length_m, half_width_m):
            return tp
    return None


def _between(x: float, a: float, b: float) -> bool:
    """x within the arc from a (left) to b (right), all relative to the same reference."""
    return a <= x <= b


def select_path(
    rmap: RangeMap,
    p_ne,
    ref_ne,
    psi_rad: float,
    ground_track_rad: float,
    previous: Selection | None,
    half_width_m: float,
    params: GuidanceParams,
    hover_turn_allowed: bool = True,
    ref_is_goal: bool = False,
) -> Selection:
    """One pass of Fig. 3 (see the module docstring). ``half_width_m`` is the body's
    half-width; the safety margin is added here. ``hover_turn_allowed`` False: where Fig. 3
    would begin a hover-turn, contour flight is commanded instead (``PathSelector``: a second
    dead end met since the direct path was last clear). ``ref_is_goal``: the reference point is
    the route's end (``guidance.goal_unknown_direct``)."""
    w = half_width_m + params.safety_margin_m
    p = np.asarray(p_ne, dtype=float)[:2]
    ref = (float(ref_ne[0]), float(ref_ne[1]))
    d = np.asarray(ref) - p
    dist = float(np.hypot(*d))
    ref_bearing = math.atan2(d[1], d[0]) if dist > _TINY_M else psi_rad
    # Fig. 3: clear path directly to the reference point?
    if dist <= _TINY_M or corridor_is_clear(rmap, ref_bearing, dist, w):
        return Selection(Mode.DIRECT, ref, ref_bearing)
    # The goal, blocked only by cells never looked at: go to it, the safety layer turning the
    # nose first and pacing the speed to what has been seen. (A lateral path round the goal
    # circles it with the sensor looking along the circle, never at the goal: the forest-hills
    # battery timed out so, 30 m from a goal in a hollow no one had looked into.)
    if (
        ref_is_goal
        and params.goal_unknown_direct
        and _blocked_by_unknown_only(rmap, ref_bearing, dist, w)
    ):
        return Selection(Mode.DIRECT, ref, ref_bearing)
    # Contour flight, once switched to, lasts until the direct path is clear again: "The
    # guidance was designed to prefer contour flight in difficult spots over tenacious search
    # for open paths as in the maze problem." (Searching on while climbing over a wood found
    # short-lived gaps between its crowns and wove down into them, hover-turning among them.)
    if (
        params.contour_latch
        and previous is not None
        and previous.mode == Mode.CONTOUR
        and not _blocked_by_unknown_only(rmap, ref_bearing, dist, w)
    ):
        return Selection(Mode.CONTOUR, ref, ref_bearing)
    # Fig. 3: search left, then right, for a clear path to a turning point.
    # Paths are built to pass edges with a little more than the clear-path half-width
    # (turning_point_margin_m), and accepted with the clear-path half-width: a path followed
    # with a small tracking error is still clear next cycle (no flicker between decisions).
    cand_l, cand_r = turning_candidates(
        rmap, p, ref_bearing, w + params.turning_point_margin_m, params, psi_rad
    )
    left = first_clear(rmap, cand_l, w)
    right = first_clear(rmap, cand_r, w)
    if left is None and right is None and params.unknown_fallback:
        # Paths through seen space are preferred; when the only clear paths cross
        # space never looked at (a cold start: nothing but the first frame's cone is known),
        # the search takes them on the obstacles alone, and the safety layer turns the
        # helicopter into them only as fast as its sensor sees the way (guidance/safety.py).
        # Otherwise Fig. 3 would hover-turn or switch to contour flight before looking.
        obstacles = _obstacle_map(rmap)
        if obstacles is not None:
            left = first_clear(obstacles, cand_l, w)
            right = first_clear(obstacles, cand_r, w)
    if left is None and right is None:
        pointing = abs(wrap_pi(psi_rad - ref_bearing)) <= math.radians(
            params.hover_turn_tolerance_deg
        )
        already_turning = previous is not None and previous.mode == Mode.HOVER_TURN
        if pointing or not (hover_turn_allowed or already_turning):
            # Fig. 3: no clear path when pointing at the reference point: straight to it
            # (the altitude profile turns this into contour flight).
            return Selection(Mode.CONTOUR, ref, ref_bearing)
        # Fig. 3: hover and turn toward the reference point bearing.
        return Selection(Mode.HOVER_TURN, (float(p[0]), float(p[1])), ref_bearing)
    if left is None or right is None:
        chosen = left if left is not None else right  # Fig. 3: one path: take it
    else:
        chosen = _tie_break(left, right, previous, ground_track_rad, ref_bearing, params)
    mode = Mode.TURN_LEFT if chosen is left else Mode.TURN_RIGHT
    return Selection(mode, chosen.end_ne, chosen.bearing_rad, chosen.edge_ne, left, right)


def _obstacle_map(rmap: RangeMap) -> RangeMap | None:
    """The map of the obstacles alone (no unknown part), or None when there is none apart."""
    if rmap.obstacle_m is None or rmap.unknown_m is None:
        return None
    return RangeMap(rmap.bearing_rad, rmap.obstacle_m, rmap.max_range_m, rmap.step_rad,
                    rmap.full_circle)  # fmt: skip


def _blocked_by_unknown_only(rmap: RangeMap, bearing: float, length: float, w: float) -> bool:
    """The corridor is blocked, but only by cells never looked at: the contour latch
    is for climbing over obstacles, so it does not hold then (the search looks again)."""
    obstacles = _obstacle_map(rmap)
    return obstacles is not None and corridor_is_clear(obstacles, bearing, length, w)


def _tie_break(
    left: TurningPath,
    right: TurningPath,
    previous: Selection | None,
    ground_track_rad: float,
    ref_bearing: float,
    params: GuidanceParams,
) -> TurningPath:
    """Fig. 3, both paths clear: previous choice, then ground track between, then ground track."""
    # "test if any of these turning points coincides with the path selected in the previous
    # guidance cycle": the turning points themselves are compared. (Comparing the obstacle
    # edges instead matched the right edge of a tree to its left edge when the crown is
    # narrower than turning_point_match_m, and flipped a left turn to the right mid-way.)
    if previous is not None and previous.edge_ne is not None:
        prev = np.asarray(previous.end_ne)
        d_l = float(np.hypot(*(np.asarray(left.end_ne) - prev)))
        d_r = float(np.hypot(*(np.asarray(right.end_ne) - prev)))
        match = params.turning_point_match_m
        if min(d_l, d_r) <= match:
            return left if d_l <= d_r else right
    chi = wrap_pi(ground_track_rad - ref_bearing)
    if _between(chi, left.deviation_rad, right.deviation_rad):
        # Ground track between the paths: less deviation from the reference bearing.
        return left if abs(left.deviation_rad) <= abs(right.deviation_rad) else right
    # Otherwise: less deviation from the current ground track.
    dl = abs(wrap_pi(left.bearing_rad - ground_track_rad))
    dr = abs(wrap_pi(right.bearing_rad - ground_track_rad))
    return left if dl <= dr else right


class PathSelector:
    """Fig. 3 with its one piece of memory: the previous cycle's selection."""

    def __init__(self, params: GuidanceParams, half_width_m: float) -> None:
        self.params = params
        self.half_width_m = float(half_width_m)
        self.previous: Selection | None = None
        self.hover_turns = 0  # hover-turns begun since the direct path was last clear

    def reset(self) -> None:
        self.previous = None
        self.hover_turns = 0

    def update(
        self,
        rmap: RangeMap,
        p_ne,
        ref_ne,
        psi_rad: float,
        ground_track_rad: float,
        ref_is_goal: bool = False,
    ) -> Selection:
        sel = select_path(
            rmap,
            p_ne,
            ref_ne,
            psi_rad,
            ground_track_rad,
            self.previous,
            self.half_width_m,
            self.params,
            hover_turn_allowed=self.hover_turns < self.params.max_hover_turns,
            ref_is_goal=ref_is_goal,
        )
        if sel.mode == Mode.DIRECT:
            self.hover_turns = 0
        elif sel.mode == Mode.HOVER_TURN and (
            self.previous is None or self.previous.mode != sel.mode
        ):
            self.hover_turns += 1
        self.previous = sel
        return sel
