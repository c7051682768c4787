"""Reference point prediction (Sec. II.A, first block of Fig. 2).

"Tracking of the nominal trajectory is accomplished by continuously predicting a 'reference
point' on the nominal trajectory and tracking this reference point. ... the reference point is
computed on the nominal trajectory at a certain distance away from the helicopter,
corresponding to the distance traveled at a constant speed for a period of a few seconds. If,
however, the helicopter is too far away from the nominal trajectory, the reference point may
lie somewhere between the helicopter and the nominal trajectory so as to lead the helicopter
back to the nominal trajectory."

The route is piecewise linear and horizontal (the paper's evaluation). Definitions used:
- the helicopter's progress ``s`` is the arc length of its closest point on the route, searched
  between a given ``s_min`` and ``s_min + window`` (the guidance passes the previous progress,
  so a route that doubles back past itself does not make the point jump back or ahead);
- the on-route point lies ``lookahead_m`` further along the route (around corners: the
  distance is arc length), and stops at the last waypoint;
- beyond ``far_off_route_m`` of cross-track distance the point is pulled towards the
  helicopter, onto the line from the helicopter to that on-route point, at the distance it has
  on a straight leg at exactly ``far_off_route_m`` off, sqrt(far^2 + lookahead^2): the point
  is then between the helicopter and the route, and continuous at the threshold on straight legs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from noeflight._jit import njit

_EPS_M = 1e-9  # legs shorter than this are dropped (repeated waypoints)


@dataclass(frozen=True)
class ReferencePoint:
    point_ne: tuple[float, float]  # the reference point (W, north-east)
    progress_m: float  # arc length of the helicopter's closest point on the route
    cross_track_m: float  # distance from the helicopter to that closest point
    leading_back: bool  # True when the point lies off the route, leading the helicopter back


@dataclass(frozen=True)
class PreparedRoute:
    """A route's arrays, built once: ``route_array`` and its ``route_arc_lengths``."""

    waypoints_ne: np.ndarray  # (N, 2), repeated points removed
    s_cum_m: np.ndarray  # (N,) arc length at each waypoint

    @staticmethod
    def of(route) -> PreparedRoute:
        w = route_array(route)
        w.flags.writeable = False  # shared by every call: nobody may change it
        s_cum = route_arc_lengths(w)
        s_cum.flags.writeable = False
        return PreparedRoute(w, s_cum)


def route_array(route) -> np.ndarray:
    """(N, 2) float64 waypoints with repeated points removed."""
    w = np.asarray(route, dtype=float).reshape(-1, 2)
    if len(w) == 0:
        raise ValueError("the route needs at least one waypoint")
    keep = [0]
    for k in range(1, len(w)):
        if np.hypot(*(w[k] - w[keep[-1]])) > _EPS_M:
            keep.append(k)
    return w[keep]


def route_arc_lengths(route_w: np.ndarray) -> np.ndarray:
    """Cumulative arc length at each waypoint, (N,)."""
    seg = np.hypot(*np.diff(route_w, axis=0).T) if len(route_w) > 1 else np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(seg)])


def point_at(route_w: np.ndarray, s_cum: np.ndarray, s: float) -> np.ndarray:
    """The route point at arc length ``s`` (clamped to the route's ends)."""
    n, e = point_at_kernel(route_w, s_cum, float(s))
    return np.array([n, e])


@njit(cache=True)
def point_at_kernel(route_w, s_cum, s):
    """``point_at`` compiled: (north, east)."""
    last = route_w.shape[0] - 1
    if last == 0 or s <= 0.0:
        return route_w[0, 0], route_w[0, 1]
    if s >= s_cum[last]:
        return route_w[last, 0], route_w[last, 1]
    k = np.searchsorted(s_cum, s, side="right") - 1
    t = (s - s_cum[k]) / (s_cum[k + 1] - s_cum[k])
    return (
        route_w[k, 0] + t * (route_w[k + 1, 0] - route_w[k, 0]),
        route_w[k, 1] + t * (route_w[k + 1, 1] - route_w[k, 1]),
    )


def project_on_route(
    route_w: np.ndarray,
    s_cum: np.ndarray,
    p_ne,
    s_min: float = 0.0,
    s_max: float = math.inf,
) -> tuple[float, np.ndarray, float]:
    """Closest point of the route's part with arc length in [s_min, s_max]: (s, point, dist)."""
    p = np.asarray(p_ne, dtype=float)[:2]
    if len(route_w) == 1:
        return 0.0, route_w[0].copy(), float(np.hypot(*(p - route_w[0])))
    s, qn, qe, dist = project_kernel(
        route_w, s_cum, float(p[0]), float(p[1]), float(s_min), float(s_max)
    )
    return s, np.array([qn, qe]), dist


@njit(cache=True)
def project_kernel(route_w, s_cum, pn, pe, s_min, s_max):
    """``project_on_route`` compiled (a route of two or more points): (s, north, east,
    distance) of the closest point of the legs with arc length in [s_min, s_max]. A leg
    partly inside the window is searched only on that part; the first of equal distances
    wins. Called every guidance cycle and every plant tick (``sim.flight_stats``): the
    numpy form of the same arithmetic cost 80-110 us a call on its small arrays."""
    total = s_cum[s_cum.shape[0] - 1]
    s_min = min(max(s_min, 0.0), total)
    s_max = max(s_max, s_min)
    best_d = math.inf
    best_s, best_n, best_e = s_min, route_w[0, 0], route_w[0, 1]
    for k in range(route_w.shape[0] - 1):
        if s_cum[k + 1] < s_min or s_cum[k] > s_max:
            continue  # a leg outside the window
        an, ae = route_w[k, 0], route_w[k, 1]
        dn, de = route_w[k + 1, 0] - an, route_w[k + 1, 1] - ae
        seg = s_cum[k + 1] - s_cum[k]
        t_lo = min(max((s_min - s_cum[k]) / seg, 0.0), 1.0)
        t_hi = min(max((s_max - s_cum[k]) / seg, 0.0), 1.0)
        t = ((pn - an) * dn + (pe - ae) * de) / (seg * seg)
        t = min(max(t, t_lo), t_hi)
        qn, qe = an + t * dn, ae + t * de
        d = math.hypot(pn - qn, pe - qe)
        if d < best_d:
            best_d, best_s, best_n, best_e = d, s_cum[k] + t * seg, qn, qe
    return best_s, best_n, best_e, best_d


def point_at_distance(
    route_w: np.ndarray, s_cum: np.ndarray, p_ne, s_from: float, distance_m: float
) -> np.ndarray:
    """The first route point beyond arc length ``s_from`` that lies ``distance_m`` from
    ``p_ne`` (the literal reading of "on the nominal trajectory at a certain distance away from
    the helicopter"); the last waypoint when the route ends nearer than that."""
    p = np.asarray(p_ne, dtype=float)[:2]
    if len(route_w) == 1:
        return route_w[0].copy()
    r2 = distance_m * distance_m
    for k in range(len(route_w) - 1):
        if s_cum[k + 1] <= s_from:
            continue
        a, d = route_w[k], route_w[k + 1] - route_w[k]
        seg = float(s_cum[k + 1] - s_cum[k])
        t0 = max(0.0, (s_from - float(s_cum[k])) / seg)
        q = a - p  # |q + t d|^2 = r^2: the larger root is where the leg leaves the circle
        dd = float(d @ d)
        b = float(q @ d)
        c = float(q @ q) - r2
        disc = b * b - dd * c
        if disc < 0.0:
            continue  # the leg passes wholly outside the circle
        t = (-b + math.sqrt(disc)) / dd
        if t0 <= t <= 1.0:
            return a + t * d
    return route_w[-1].copy()


def reference_point(
    route,
    p_ne,
    lookahead_m: float,
    far_off_route_m: float,
    s_min: float = 0.0,
    window_m: float = math.inf,
    from_position: bool = False,
) -> ReferencePoint:
    """The reference point for a helicopter at ``p_ne`` (see the module docstring).

    The helicopter's closest point is searched on the route between arc lengths ``s_min`` and
    ``s_min + window_m`` (the guidance passes its last progress and
    ``GuidanceParams.progress_window_m``). ``route`` may be a ``PreparedRoute`` (built once:
    the guidance's, as rebuilding the arrays cost a third of this call).

    ``from_position`` (``GuidanceParams.reference_from = "position"``): the on-route point is
    the one ``lookahead_m`` away from the helicopter itself (``point_at_distance``), the
    paper's words read literally, instead of ``lookahead_m`` of arc length past the
    helicopter's closest route point. The two agree on a straight leg with the helicopter on
    it; off the route the literal point is nearer along the route, round a corner further."""
    if isinstance(route, PreparedRoute):
        w, s_cum = route.waypoints_ne, route.s_cum_m
    else:
        w = route_array(route)
        s_cum = route_arc_lengths(w)
    p = np.asarray(p_ne, dtype=float)[:2]
    s, _, dist = project_on_route(w, s_cum, p, s_min, s_min + window_m)
    if from_position and dist < lookahead_m:
        on_route = point_at_distance(w, s_cum, p, s, lookahead_m)
    else:
        on_route = point_at(w, s_cum, s + lookahead_m)
    if dist <= far_off_route_m:
        return ReferencePoint((float(on_route[0]), float(on_route[1])), s, dist, False)
    # Too far off: between the helicopter and the route, leading back to it.
    to_route = on_route - p
    length = float(np.hypot(*to_route))
    lead = math.hypot(far_off_route_m, lookahead_m)
    pt = p + to_route * min(1.0, lead / length) if length > 0.0 else on_route
    return ReferencePoint((float(pt[0]), float(pt[1])), s, dist, True)
