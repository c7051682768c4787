"""Clearance between the helicopter's body and the true world, from the exact shapes.

The body (``noeflight.vehicle.geometry.BodyShape``) is convex cores, each swept by a
radius: the rotor disc (a flat disc, swept by its half-thickness), the fuselage (a segment,
swept by the capsule radius) and, when the body has them, the tail-rotor disc and the skid
tubes (segments). The clearance of a part is ``distance(core, world) - radius``; the body's
clearance is the smallest. The cores are kept in B (:func:`body_geometry`, once per body)
and posed in the compiled call (:func:`world_clearance`): no Python per call.

Distance from a core to a convex primitive: alternating projections between the two convex
sets (each step projects onto the other set, so |x - y| never increases), accelerated by a
conditional-gradient candidate (the core's support point against the current normal, which
solves the plane case in one step), stopped by the duality-gap certificate
``ub - lb < CERT_TOL_M`` where ``lb = min_core n.x - max_prim n.y`` for the separating
direction n (a lower bound for convex sets). The answer is the upper bound ``ub`` (a pair of
points realising it), so it is within CERT_TOL_M of the exact distance. Primitives are
culled by a grid and by their boxes grown by the best clearance so far (a valid bound).

Distance from a core to the terrain (a height field, not convex), two methods from the same
start, the lowest of a polar sampling of the core by vertical gap (or the core's support
point against the terrain normal there when lower):

- The reference (:func:`core_terrain_distance_reference`, flat and grid terrain, and the
  fallback): alternating projections with the terrain's exact closest point (Gauss-Newton
  on |x - (n, e, h(n, e))|^2, converged to ``GN_TOL_M``), stopped when the distance no
  longer decreases (``STALL_TOL_M``) or the local tangent-plane certificate closes. Exact
  when the terrain is flat or a plane. Its convergence is linear, slow when the core is
  nearly parallel to the terrain (every level flight state): it then stalls up to ~1 mm
  above the minimum on short steep hills.
- Hills (:func:`core_terrain_distance`): Newton's method on the joint problem
  min |x(s) - T(q)|^2 / 2 over the core's parameters s (a segment's arc length; a disc's
  in-plane coordinates, or its rim's arc length) and the terrain point
  T(q) = (q_n, q_e, -h(q)), with the terrain's second derivatives (:func:`_hills_eval2`),
  a diagonal shift where the Hessian is not positive definite, an Armijo line search, the
  segment's ends and the disc's rim as active constraints (KKT sign of the gradient). It
  stops when the Newton decrement is below ``NEWTON_DECREMENT_REL`` of |x - y|^2 / 2:
  quadratic convergence, 3-5 terrain evaluations, the local minimum to ~1e-12 relative. The
  answer is always a realised pair of points (never more room than there is) and never
  above the start's vertical gap (a descent method). The start samples cost a third of the
  reference's (:func:`_lowest_point_hills`: angle-sum formulas, same samples and choice).
  The reference decides instead whenever a sample is within ``CONTACT_FALLBACK_M`` of the
  ground, Newton ends there, or it does not converge: contact answers are the reference's.

Both find the local minimum nearest the start; on curved terrain that is checked against
brute-force dense sampling and an optimiser in the tests (to < 1 cm), and the two against
each other over thousands of flight and random poses (tests/test_clearance_speed.py: equal
within 1e-4 m, or the Newton one lower and above no realised pair). When a sample of the
core is at or below the ground the answer is minus the deepest vertical penetration
(contact).
"""

from __future__ import annotations

import math

import numpy as np

from noeflight._jit import njit
from noeflight.world.prims import prim_bbox, prim_project, prim_support
from noeflight.world.terrain import KIND_HILLS, terrain_eval

CORE_DISC = 0
CORE_SEGMENT = 1
CORE_WIDTH = 8  # [kind, c/a (3), m/b (3), R]

CERT_TOL_M = 1e-3  # duality gap at which a convex distance is accepted (1 mm << 1 cm)
STALL_TOL_M = 1e-7  # the monotone iteration stops when it gains less than this
MAX_ITER = 200
GN_TOL_M = 1e-7  # Gauss-Newton step size at which the terrain foot is accepted
GN_MAX_ITER = 30
CONTACT_TOL_M = 1e-9  # |x - y| below this: the sets touch
# Polar sampling of the disc used only to choose the terrain iteration's start:
N_RIM_SAMPLES = 16
N_MID_SAMPLES = 8
N_SEG_SAMPLES = 9
_RIM_COS = np.cos(2.0 * np.pi * np.arange(N_RIM_SAMPLES) / N_RIM_SAMPLES)
_RIM_SIN = np.sin(2.0 * np.pi * np.arange(N_RIM_SAMPLES) / N_RIM_SAMPLES)
_MID_COS = np.cos(2.0 * np.pi * np.arange(N_MID_SAMPLES) / N_MID_SAMPLES)
_MID_SIN = np.sin(2.0 * np.pi * np.arange(N_MID_SAMPLES) / N_MID_SAMPLES)
# Newton's method on the joint core-terrain problem (hills):
NEWTON_MAX_ITER = 40
NEWTON_GRAD_TOL_M = 1e-10  # |gradient of |x - y|^2 / 2| at which the minimum is accepted
# The Newton decrement (the quadratic model's predicted gain) below this fraction of
# |x - y|^2 / 2: converged, the distance then within ~ this fraction of the local minimum's
# (well above the rounding of |x - y|^2, ~1e-16 relative, so the line search can resolve it)
NEWTON_DECREMENT_REL = 1e-13
ARMIJO_C = 1e-4  # sufficient decrease of the line search
LINE_SEARCH_MAX_HALVINGS = 40
HESS_SHIFT_0 = 1e-8  # first diagonal shift tried when the Hessian is not positive definite
HESS_SHIFT_TRIES = 24  # shifts 0, 1e-8, ..., 1e14: the last one is a gradient step
CHOL_PIVOT_MIN = 1e-12  # a Cholesky pivot below this: not positive definite
RIM_REL_TOL = 1e-9  # a disc point this close (relative) to the rim counts as on it
END_SNAP_REL = 1e-9  # a segment point this close (relative) to an end counts as at it
# Below this distance the core may touch or cut the ground: the reference decides (it
# returns the penetration depth its own way); a flight never gets there without a collision.
CONTACT_FALLBACK_M = 1e-3


@njit(cache=True)
def core_project(core, x, out):
    if core[0] == CORE_DISC:
        cx, cy, cz = core[1], core[2], core[3]
        mx, my, mz = core[4], core[5], core[6]
        dx, dy, dz = x[0] - cx, x[1] - cy, x[2] - cz
        t = dx * mx + dy * my + dz * mz
        wx, wy, wz = dx - t * mx, dy - t * my, dz - t * mz
        r = math.sqrt(wx * wx + wy * wy + wz * wz)
        s = 1.0
        if r > core[7]:
            s = core[7] / r
        out[0], out[1], out[2] = cx + s * wx, cy + s * wy, cz + s * wz
        return
    ax, ay, az = core[1], core[2], core[3]
    ux, uy, uz = core[4] - ax, core[5] - ay, core[6] - az
    L2 = ux * ux + uy * uy + uz * uz
    t = 0.0
    if L2 > 0.0:
        t = ((x[0] - ax) * ux + (x[1] - ay) * uy + (x[2] - az) * uz) / L2
        t = min(1.0, max(0.0, t))
    out[0], out[1], out[2] = ax + t * ux, ay + t * uy, az + t * uz


@njit(cache=True)
def core_support(core, d, out):
    if core[0] == CORE_DISC:
        mx, my, mz = core[4], core[5], core[6]
        t = d[0] * mx + d[1] * my + d[2] * mz
        px, py, pz = d[0] - t * mx, d[1] - t * my, d[2] - t * mz
        m = math.sqrt(px * px + py * py + pz * pz)
        out[0], out[1], out[2] = core[1], core[2], core[3]
        if m > 1e-15:
            out[0] += core[7] * px / m
            out[1] += core[7] * py / m
            out[2] += core[7] * pz / m
        return
    va = d[0] * core[1] + d[1] * core[2] + d[2] * core[3]
    vb = d[0] * core[4] + d[1] * core[5] + d[2] * core[6]
    if va >= vb:
        out[0], out[1], out[2] = core[1], core[2], core[3]
    else:
        out[0], out[1], out[2] = core[4], core[5], core[6]


@njit(cache=True)
def _dist(x, y):
    return math.sqrt((x[0] - y[0]) ** 2 + (x[1] - y[1]) ** 2 + (x[2] - y[2]) ** 2)


@njit(cache=True)
def core_prim_distance(core, prim):
    """Distance between a core and a convex primitive (0 when they meet), +- CERT_TOL_M."""
    x = np.empty(3)
    y = np.empty(3)
    xa = np.empty(3)
    ya = np.empty(3)
    xb = np.empty(3)
    yb = np.empty(3)
    nv = np.empty(3)
    s1 = np.empty(3)
    s2 = np.empty(3)
    # start: the core point nearest some interior point of the primitive
    c = np.empty(3)
    prim_support(prim, np.array([1.0, 0.0, 0.0]), s1)
    prim_support(prim, np.array([-1.0, 0.0, 0.0]), s2)
    for i in range(3):
        c[i] = 0.5 * (s1[i] + s2[i])
    prim_project(prim, c, y)
    core_project(core, y, x)
    prim_project(prim, x, y)
    ub = _dist(x, y)
    for _ in range(MAX_ITER):
        if ub <= CONTACT_TOL_M:
            return 0.0
        for i in range(3):
            nv[i] = (x[i] - y[i]) / ub  # from the primitive to the core
        # certificate: lb = min over core of n.x - max over prim of n.y
        for i in range(3):
            s1[i] = -nv[i]
        core_support(core, s1, s2)
        lo_core = nv[0] * s2[0] + nv[1] * s2[1] + nv[2] * s2[2]
        prim_support(prim, nv, s1)
        hi_prim = nv[0] * s1[0] + nv[1] * s1[1] + nv[2] * s1[2]
        if ub - (lo_core - hi_prim) < CERT_TOL_M:
            return ub
        # candidates: alternating projection, conditional gradient (support point s2)
        core_project(core, y, xa)
        prim_project(prim, xa, ya)
        da = _dist(xa, ya)
        for i in range(3):
            xb[i] = s2[i]
        prim_project(prim, xb, yb)
        db = _dist(xb, yb)
        if db < da:
            da = db
            for i in range(3):
                xa[i] = xb[i]
                ya[i] = yb[i]
        if da > ub - STALL_TOL_M:
            return ub
        ub = da
        for i in range(3):
            x[i] = xa[i]
            y[i] = ya[i]
    return ub


@njit(cache=True)
def terrain_foot(kind, fp, waves, grid, x, out):
    """Closest point of the terrain surface to a point x above it (Gauss-Newton)."""
    qn = x[0]
    qe = x[1]
    xh = -x[2]
    for _ in range(GN_MAX_ITER):
        t = terrain_eval(kind, fp, waves, grid, qn, qe)
        h, gn, ge = t.h, t.dh_dn, t.dh_de
        rn = qn - x[0]
        re = qe - x[1]
        rh = h - xh
        # J = [[1, 0], [0, 1], [gn, ge]]; solve (I + g g^T) s = J^T r
        bn = rn + rh * gn
        be = re + rh * ge
        a11 = 1.0 + gn * gn
        a12 = gn * ge
        a22 = 1.0 + ge * ge
        det = a11 * a22 - a12 * a12
        sn = (a22 * bn - a12 * be) / det
        se = (a11 * be - a12 * bn) / det
        qn -= sn
        qe -= se
        if sn * sn + se * se < GN_TOL_M * GN_TOL_M:
            break
    h = terrain_eval(kind, fp, waves, grid, qn, qe).h
    out[0], out[1], out[2] = qn, qe, -h


@njit(cache=True)
def _terrain_gap(kind, fp, waves, grid, x):
    h = terrain_eval(kind, fp, waves, grid, x[0], x[1]).h
    return -x[2] - h


@njit(cache=True)
def _disc_basis(core, e):
    """An orthonormal pair in a disc core's plane into e: (e1, e2) = e[0:3], e[3:6]."""
    mx, my, mz = core[4], core[5], core[6]
    if abs(mz) < 0.9:
        hx, hy, hz = 0.0, 0.0, 1.0
    else:
        hx, hy, hz = 1.0, 0.0, 0.0
    e1x = my * hz - mz * hy
    e1y = mz * hx - mx * hz
    e1z = mx * hy - my * hx
    m1 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
    e1x, e1y, e1z = e1x / m1, e1y / m1, e1z / m1
    e[0], e[1], e[2] = e1x, e1y, e1z
    e[3] = my * e1z - mz * e1y
    e[4] = mz * e1x - mx * e1z
    e[5] = mx * e1y - my * e1x


@njit(cache=True)
def _lowest_point(core, kind, fp, waves, grid, x, e):
    """The lowest of a sampling of the core by vertical gap, or the core's support point
    against the terrain normal there when that is lower; its gap is returned, the point put
    in x (and for a disc the in-plane basis e1, e2 used by the sampling in e)."""
    s = np.empty(3)
    xb = np.empty(3)
    nv = np.empty(3)
    best_gap = 1e300
    # samples: disc centre, mid ring, rim; or points along the segment
    if core[0] == CORE_DISC:
        _disc_basis(core, e)
        e1x, e1y, e1z, e2x, e2y, e2z = e[0], e[1], e[2], e[3], e[4], e[5]
        ns = 1 + N_MID_SAMPLES + N_RIM_SAMPLES
        for k in range(ns):
            if k == 0:
                r = 0.0
                ang = 0.0
            elif k <= N_MID_SAMPLES:
                r = 0.5 * core[7]
                ang = 2.0 * math.pi * (k - 1) / N_MID_SAMPLES
            else:
                r = core[7]
                ang = 2.0 * math.pi * (k - 1 - N_MID_SAMPLES) / N_RIM_SAMPLES
            ca = r * math.cos(ang)
            sa = r * math.sin(ang)
            s[0] = core[1] + ca * e1x + sa * e2x
            s[1] = core[2] + ca * e1y + sa * e2y
            s[2] = core[3] + ca * e1z + sa * e2z
            g = _terrain_gap(kind, fp, waves, grid, s)
            if g < best_gap:
                best_gap = g
                x[0], x[1], x[2] = s[0], s[1], s[2]
    else:
        for k in range(N_SEG_SAMPLES):
            t = k / (N_SEG_SAMPLES - 1.0)
            for i in range(3):
                s[i] = core[1 + i] + t * (core[4 + i] - core[1 + i])
            g = _terrain_gap(kind, fp, waves, grid, s)
            if g < best_gap:
                best_gap = g
                x[0], x[1], x[2] = s[0], s[1], s[2]
    # the lowest point against the local normal (conditional-gradient start)
    t = terrain_eval(kind, fp, waves, grid, x[0], x[1])
    gn, ge = t.dh_dn, t.dh_de
    w = math.sqrt(1.0 + gn * gn + ge * ge)
    nv[0], nv[1], nv[2] = -gn / w, -ge / w, -1.0 / w  # terrain normal, up (NED)
    for i in range(3):
        s[i] = -nv[i]
    core_support(core, s, xb)
    g = _terrain_gap(kind, fp, waves, grid, xb)
    if g < best_gap:
        best_gap = g
        x[0], x[1], x[2] = xb[0], xb[1], xb[2]
    return best_gap


@njit(cache=True)
def core_terrain_distance_reference(core, kind, fp, waves, grid):
    """Distance between a core and the terrain surface; minus the deepest vertical
    penetration when part of the core is below the ground (the alternating projections of
    the module docstring, kept as the reference of :func:`core_terrain_distance`)."""
    x = np.empty(3)
    y = np.empty(3)
    xa = np.empty(3)
    ya = np.empty(3)
    xb = np.empty(3)
    yb = np.empty(3)
    nv = np.empty(3)
    s = np.empty(3)
    e = np.empty(6)
    best_gap = _lowest_point(core, kind, fp, waves, grid, x, e)
    if best_gap <= 0.0:
        return best_gap
    terrain_foot(kind, fp, waves, grid, x, y)
    ub = _dist(x, y)
    for _ in range(MAX_ITER):
        for i in range(3):
            nv[i] = (x[i] - y[i]) / ub
            s[i] = -nv[i]
        core_support(core, s, xb)
        # tangent-plane certificate (exact for a plane)
        lo = nv[0] * (xb[0] - y[0]) + nv[1] * (xb[1] - y[1]) + nv[2] * (xb[2] - y[2])
        if ub - lo < CERT_TOL_M * 1e-2:
            break
        core_project(core, y, xa)
        da = 1e300
        if _terrain_gap(kind, fp, waves, grid, xa) > 0.0:
            terrain_foot(kind, fp, waves, grid, xa, ya)
            da = _dist(xa, ya)
        else:
            return _terrain_gap(kind, fp, waves, grid, xa)
        gb = _terrain_gap(kind, fp, waves, grid, xb)
        if gb <= 0.0:
            return gb
        terrain_foot(kind, fp, waves, grid, xb, yb)
        db = _dist(xb, yb)
        if db < da:
            da = db
            for i in range(3):
                xa[i] = xb[i]
                ya[i] = yb[i]
        if da > ub - STALL_TOL_M:
            break
        ub = da
        for i in range(3):
            x[i] = xa[i]
            y[i] = ya[i]
    return ub


@njit(cache=True)
def _hills_eval2(fp, waves, n, e):
    """Height of the hills terrain and its first and second derivatives at one point:
    (h, h_n, h_e, h_nn, h_ne, h_ee), the same sum as ``terrain_eval``'s, one sin and one cos
    per component."""
    h = fp[0]
    hn = 0.0
    he = 0.0
    hnn = 0.0
    hne = 0.0
    hee = 0.0
    for k in range(waves.shape[0]):
        kn = waves[k, 0]
        ke = waves[k, 1]
        a = waves[k, 2]
        arg = kn * n + ke * e + waves[k, 3]
        ac = a * math.cos(arg)
        as_ = a * math.sin(arg)
        h += ac
        hn -= as_ * kn
        he -= as_ * ke
        hnn -= ac * kn * kn
        hne -= ac * kn * ke
        hee -= ac * ke * ke
    return h, hn, he, hnn, hne, hee


@njit(cache=True)
def _lowest_point_hills(core, fp, waves, x, e):
    """:func:`_lowest_point` on the hills terrain, the same samples (same order, same
    choice) at about a third of the cost: the heights of points on a line or in symmetric
    pairs about a centre come from a few sines and cosines by the angle-sum formulas, where
    ``terrain_eval`` takes a sine and a cosine per point. The gaps agree with the reference's
    to rounding (~1e-13 m)."""
    nw = waves.shape[0]
    if core[0] == CORE_DISC:
        _disc_basis(core, e)  # the reference's in-plane pair
        e1x, e1y, e1z, e2x, e2y, e2z = e[0], e[1], e[2], e[3], e[4], e[5]
        rad = core[7]
        # heights: [centre, mid ring (N_MID), rim (N_RIM)], the reference's order
        hs = np.full(1 + N_MID_SAMPLES + N_RIM_SAMPLES, fp[0])
        for k in range(nw):
            kn, ke, a = waves[k, 0], waves[k, 1], waves[k, 2]
            arg = kn * core[1] + ke * core[2] + waves[k, 3]
            ca, sa = a * math.cos(arg), a * math.sin(arg)
            b1 = kn * e1x + ke * e1y
            b2 = kn * e2x + ke * e2y
            hs[0] += ca
            # mid ring angle i and i + N_MID/2 are opposite (argument offsets +-y); the rim
            # at the same angle has twice the offset (the double-angle formulas)
            for i in range(N_MID_SAMPLES // 2):
                y = 0.5 * rad * (b1 * _MID_COS[i] + b2 * _MID_SIN[i])
                cy, sy = math.cos(y), math.sin(y)
                hs[1 + i] += ca * cy - sa * sy
                hs[1 + i + N_MID_SAMPLES // 2] += ca * cy + sa * sy
                c2, s2 = 1.0 - 2.0 * sy * sy, 2.0 * sy * cy
                j = 2 * i
                hs[1 + N_MID_SAMPLES + j] += ca * c2 - sa * s2
                hs[1 + N_MID_SAMPLES + j + N_RIM_SAMPLES // 2] += ca * c2 + sa * s2
            for i in range(N_MID_SAMPLES // 2):  # the rim's odd angles, in opposite pairs
                j = 2 * i + 1
                y = rad * (b1 * _RIM_COS[j] + b2 * _RIM_SIN[j])
                cy, sy = math.cos(y), math.sin(y)
                hs[1 + N_MID_SAMPLES + j] += ca * cy - sa * sy
                hs[1 + N_MID_SAMPLES + j + N_RIM_SAMPLES // 2] += ca * cy + sa * sy
        best_gap = 1e300
        for k in range(hs.shape[0]):
            if k == 0:
                r, cs, sn = 0.0, 1.0, 0.0
            elif k <= N_MID_SAMPLES:
                r, cs, sn = 0.5 * rad, _MID_COS[k - 1], _MID_SIN[k - 1]
            else:
                r, cs, sn = rad, _RIM_COS[k - 1 - N_MID_SAMPLES], _RIM_SIN[k - 1 - N_MID_SAMPLES]
            pz = core[3] + r * cs * e1z + r * sn * e2z
            g = -pz - hs[k]
            if g < best_gap:
                best_gap = g
                x[0] = core[1] + r * cs * e1x + r * sn * e2x
                x[1] = core[2] + r * cs * e1y + r * sn * e2y
                x[2] = pz
    else:
        # points a + t (b - a), t = k / (N - 1): arguments in arithmetic progression
        hs = np.full(N_SEG_SAMPLES, fp[0])
        f = 1.0 / (N_SEG_SAMPLES - 1.0)
        for k in range(nw):
            kn, ke, a = waves[k, 0], waves[k, 1], waves[k, 2]
            arg = kn * core[1] + ke * core[2] + waves[k, 3]
            dlt = f * (kn * (core[4] - core[1]) + ke * (core[5] - core[2]))
            c, sn = math.cos(arg), math.sin(arg)
            cd, sd = math.cos(dlt), math.sin(dlt)
            for i in range(N_SEG_SAMPLES):
                hs[i] += a * c
                c, sn = c * cd - sn * sd, sn * cd + c * sd
        best_gap = 1e300
        for i in range(N_SEG_SAMPLES):
            t = i / (N_SEG_SAMPLES - 1.0)
            pz = core[3] + t * (core[6] - core[3])
            g = -pz - hs[i]
            if g < best_gap:
                best_gap = g
                x[0] = core[1] + t * (core[4] - core[1])
                x[1] = core[2] + t * (core[5] - core[2])
                x[2] = pz
    # the lowest point against the local normal (conditional-gradient start)
    _, gn, ge, _, _, _ = _hills_eval2(fp, waves, x[0], x[1])
    w = math.sqrt(1.0 + gn * gn + ge * ge)
    s = np.empty(3)
    xb = np.empty(3)
    s[0], s[1], s[2] = gn / w, ge / w, 1.0 / w  # down the terrain normal (NED)
    core_support(core, s, xb)
    g = -xb[2] - _hills_eval2(fp, waves, xb[0], xb[1])[0]
    if g < best_gap:
        best_gap = g
        x[0], x[1], x[2] = xb[0], xb[1], xb[2]
    return best_gap


@njit(cache=True)
def _newton_direction(H, g, n, L, d):
    """d = -(H + mu I)^-1 g on the leading n x n block, with mu the smallest of 0,
    HESS_SHIFT_0 * 10^k that makes the matrix positive definite (Cholesky pivots above
    CHOL_PIVOT_MIN): a descent direction whatever the curvature."""
    mu = 0.0
    ok = False
    for _ in range(HESS_SHIFT_TRIES):
        ok = True
        for j in range(n):
            sd = H[j, j] + mu
            for k in range(j):
                sd -= L[j, k] * L[j, k]
            if sd <= CHOL_PIVOT_MIN:
                ok = False
                break
            L[j, j] = math.sqrt(sd)
            for i in range(j + 1, n):
                v = H[i, j]
                for k in range(j):
                    v -= L[i, k] * L[j, k]
                L[i, j] = v / L[j, j]
        if ok:
            break
        mu = HESS_SHIFT_0 if mu == 0.0 else 10.0 * mu
    if not ok:
        for i in range(n):
            d[i] = -g[i]
        return
    for i in range(n):  # L y = -g
        v = -g[i]
        for k in range(i):
            v -= L[i, k] * d[k]
        d[i] = v / L[i, i]
    for i in range(n - 1, -1, -1):  # L^T d = y
        v = d[i]
        for k in range(i + 1, n):
            v -= L[k, i] * d[k]
        d[i] = v / L[i, i]


@njit(cache=True)
def _segment_hills_newton(core, fp, waves, x0):
    """Local minimum of |x(s) - T(q)|^2 / 2 over the segment's arc length s in [0, L] and
    the terrain point T(q) = (q_n, q_e, -h(q)), by Newton's method on the joint problem from
    the core point x0 (q from straight below it); (distance, converged, terrain evaluations)."""
    ax, ay, az = core[1], core[2], core[3]
    ux, uy, uz = core[4] - ax, core[5] - ay, core[6] - az
    ln = math.sqrt(ux * ux + uy * uy + uz * uz)
    if ln > 0.0:
        ux, uy, uz = ux / ln, uy / ln, uz / ln
    s = (x0[0] - ax) * ux + (x0[1] - ay) * uy + (x0[2] - az) * uz
    s = min(max(s, 0.0), ln)
    # a start within rounding of an end is at it (else a step out through it stalls)
    if s <= END_SNAP_REL * ln:
        s = 0.0
    elif s >= (1.0 - END_SNAP_REL) * ln:
        s = ln
    qn = ax + s * ux
    qe = ay + s * uy
    H = np.empty((4, 4))
    Lc = np.empty((4, 4))
    g = np.empty(4)
    d = np.empty(4)
    h, hn, he, hnn, hne, hee = _hills_eval2(fp, waves, qn, qe)
    n_eval = 1
    r0 = ax + s * ux - qn
    r1 = ay + s * uy - qe
    r2 = az + s * uz + h
    F = 0.5 * (r0 * r0 + r1 * r1 + r2 * r2)
    for _ in range(NEWTON_MAX_ITER):
        gs = r0 * ux + r1 * uy + r2 * uz
        gn = -(r0 - hn * r2)
        ge = -(r1 - he * r2)
        # s is held at an end while the distance grows inwards from it
        free = ln > 0.0 and not ((s <= 0.0 and gs > 0.0) or (s >= ln and gs < 0.0))
        gg = gn * gn + ge * ge + (gs * gs if free else 0.0)
        if gg <= NEWTON_GRAD_TOL_M * NEWTON_GRAD_TOL_M:
            return math.sqrt(2.0 * F), True, n_eval
        hqn = 1.0 + hn * hn + r2 * hnn
        hqx = hn * he + r2 * hne
        hqe = 1.0 + he * he + r2 * hee
        ds = 0.0
        for _attempt in range(2):
            if free:
                H[0, 0] = 1.0
                H[0, 1] = H[1, 0] = -(ux - hn * uz)
                H[0, 2] = H[2, 0] = -(uy - he * uz)
                H[1, 1], H[1, 2], H[2, 1], H[2, 2] = hqn, hqx, hqx, hqe
                g[0], g[1], g[2] = gs, gn, ge
                _newton_direction(H, g, 3, Lc, d)
                ds, dn, de = d[0], d[1], d[2]
                # a step out through the end it stands at: hold s there instead
                if (s <= 0.0 and ds < 0.0) or (s >= ln and ds > 0.0):
                    free = False
                    continue
                break
            H[0, 0], H[0, 1], H[1, 0], H[1, 1] = hqn, hqx, hqx, hqe
            g[0], g[1] = gn, ge
            _newton_direction(H, g, 2, Lc, d)
            ds, dn, de = 0.0, d[0], d[1]
            break
        dec = -(gs * ds + gn * dn + ge * de)  # the Newton decrement: the model's gain x 2
        if dec <= 2.0 * NEWTON_DECREMENT_REL * F:
            return math.sqrt(2.0 * F), True, n_eval
        # a step through an end stops at it (the direction stays a descent direction)
        alpha = 1.0
        s_end = -1.0
        if s + ds > ln:
            alpha = (ln - s) / ds
            s_end = ln
        elif s + ds < 0.0:
            alpha = -s / ds
            s_end = 0.0
        accepted = False
        for ls in range(LINE_SEARCH_MAX_HALVINGS):
            s1 = s_end if ls == 0 and s_end >= 0.0 else min(max(s + alpha * ds, 0.0), ln)
            qn1 = qn + alpha * dn
            qe1 = qe + alpha * de
            pred = gs * (s1 - s) + gn * (qn1 - qn) + ge * (qe1 - qe)
            h1, hn1, he1, hnn1, hne1, hee1 = _hills_eval2(fp, waves, qn1, qe1)
            n_eval += 1
            t0 = ax + s1 * ux - qn1
            t1 = ay + s1 * uy - qe1
            t2 = az + s1 * uz + h1
            F1 = 0.5 * (t0 * t0 + t1 * t1 + t2 * t2)
            if pred < 0.0 and F1 <= F + ARMIJO_C * pred:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            return math.sqrt(2.0 * F), False, n_eval
        s, qn, qe = s1, qn1, qe1
        h, hn, he, hnn, hne, hee = h1, hn1, he1, hnn1, hne1, hee1
        r0, r1, r2, F = t0, t1, t2, F1
    return math.sqrt(2.0 * F), False, n_eval


@njit(cache=True)
def _disc_hills_newton(core, fp, waves, x0, e):
    """Local minimum of |x - T(q)|^2 / 2 over the disc's points x and the terrain points
    T(q), by Newton's method on the joint problem from the core point x0 (q from straight
    below it). Inside, x = c + u e1 + v e2 (four unknowns: u, v, q); on the rim,
    x = c + R (cos th e1 + sin th e2) (three: the arc length R th, q). A point on the rim
    steps along it while the distance does not fall inwards (the rim's KKT condition) or
    while the interior step would leave the disc; an interior step that would leave the disc
    stops at the rim. (distance, converged, terrain evaluations)."""
    cx, cy, cz = core[1], core[2], core[3]
    rad = core[7]
    rim_in = rad * (1.0 - RIM_REL_TOL)
    e1x, e1y, e1z, e2x, e2y, e2z = e[0], e[1], e[2], e[3], e[4], e[5]
    u = (x0[0] - cx) * e1x + (x0[1] - cy) * e1y + (x0[2] - cz) * e1z
    v = (x0[0] - cx) * e2x + (x0[1] - cy) * e2y + (x0[2] - cz) * e2z
    th = math.atan2(v, u)
    if u * u + v * v >= rim_in * rim_in:
        u, v = rad * math.cos(th), rad * math.sin(th)
    qn = cx + u * e1x + v * e2x
    qe = cy + u * e1y + v * e2y
    H = np.empty((4, 4))
    Lc = np.empty((4, 4))
    g = np.empty(4)
    d = np.empty(4)
    h, hn, he, hnn, hne, hee = _hills_eval2(fp, waves, qn, qe)
    n_eval = 1
    r0 = cx + u * e1x + v * e2x - qn
    r1 = cy + u * e1y + v * e2y - qe
    r2 = cz + u * e1z + v * e2z + h
    F = 0.5 * (r0 * r0 + r1 * r1 + r2 * r2)
    for _ in range(NEWTON_MAX_ITER):
        gn = -(r0 - hn * r2)
        ge = -(r1 - he * r2)
        hqn = 1.0 + hn * hn + r2 * hnn
        hqx = hn * he + r2 * hne
        hqe = 1.0 + he * he + r2 * hee
        gu = r0 * e1x + r1 * e1y + r2 * e1z
        gv = r0 * e2x + r1 * e2y + r2 * e2z
        on_rim = u * u + v * v >= rim_in * rim_in
        # on the rim: held there while the distance grows inwards (u gu + v gv <= 0)
        use_rim = on_rim and u * gu + v * gv <= 0.0
        du = dv = dn = de = gs = 0.0
        for _attempt in range(2):
            if use_rim:
                th = math.atan2(v, u)
                c, sn = math.cos(th), math.sin(th)
                wx, wy, wz = c * e1x + sn * e2x, c * e1y + sn * e2y, c * e1z + sn * e2z
                tx, ty, tz = -sn * e1x + c * e2x, -sn * e1y + c * e2y, -sn * e1z + c * e2z
                gs = r0 * tx + r1 * ty + r2 * tz
                # along the rim x'' = -w / R: the curvature term r . x''
                H[0, 0] = 1.0 - (r0 * wx + r1 * wy + r2 * wz) / rad
                H[0, 1] = H[1, 0] = -(tx - hn * tz)
                H[0, 2] = H[2, 0] = -(ty - he * tz)
                H[1, 1], H[1, 2], H[2, 1], H[2, 2] = hqn, hqx, hqx, hqe
                g[0], g[1], g[2] = gs, gn, ge
                _newton_direction(H, g, 3, Lc, d)
                du, dv, dn, de = d[0], 0.0, d[1], d[2]
                break
            H[0, 0], H[0, 1], H[1, 0], H[1, 1] = 1.0, 0.0, 0.0, 1.0
            H[0, 2] = H[2, 0] = -(e1x - hn * e1z)
            H[0, 3] = H[3, 0] = -(e1y - he * e1z)
            H[1, 2] = H[2, 1] = -(e2x - hn * e2z)
            H[1, 3] = H[3, 1] = -(e2y - he * e2z)
            H[2, 2], H[2, 3], H[3, 2], H[3, 3] = hqn, hqx, hqx, hqe
            g[0], g[1], g[2], g[3] = gu, gv, gn, ge
            _newton_direction(H, g, 4, Lc, d)
            du, dv, dn, de = d[0], d[1], d[2], d[3]
            if on_rim and u * du + v * dv > 0.0:  # out through the rim: along it instead
                use_rim = True
                continue
            break
        if use_rim:
            dec = -(gs * du + gn * dn + ge * de)  # the Newton decrement: the model's gain x 2
        else:
            dec = -(gu * du + gv * dv + gn * dn + ge * de)
        if dec <= 2.0 * NEWTON_DECREMENT_REL * F:
            return math.sqrt(2.0 * F), True, n_eval
        alpha = 1.0
        if not use_rim:
            # a step out of the disc stops at the rim: alpha solving |(u, v) + alpha d| = R
            uu, vv = u + du, v + dv
            if uu * uu + vv * vv > rad * rad:
                a2 = du * du + dv * dv
                b1 = u * du + v * dv
                c0 = u * u + v * v - rad * rad
                alpha = max(0.0, (-b1 + math.sqrt(max(b1 * b1 - a2 * c0, 0.0))) / a2)
        accepted = False
        for _ in range(LINE_SEARCH_MAX_HALVINGS):
            qn1 = qn + alpha * dn
            qe1 = qe + alpha * de
            if use_rim:
                th1 = th + alpha * du / rad
                u1, v1 = rad * math.cos(th1), rad * math.sin(th1)
                # the first-order change along the rim (arc length), as the model predicts
                pred = alpha * (gs * du + gn * dn + ge * de)
            else:
                u1, v1 = u + alpha * du, v + alpha * dv
                rho1 = math.sqrt(u1 * u1 + v1 * v1)
                if rho1 > rad:  # rounding past the rim: back onto it
                    u1, v1 = u1 * rad / rho1, v1 * rad / rho1
                pred = gu * (u1 - u) + gv * (v1 - v) + gn * (qn1 - qn) + ge * (qe1 - qe)
            h1, hn1, he1, hnn1, hne1, hee1 = _hills_eval2(fp, waves, qn1, qe1)
            n_eval += 1
            t0 = cx + u1 * e1x + v1 * e2x - qn1
            t1 = cy + u1 * e1y + v1 * e2y - qe1
            t2 = cz + u1 * e1z + v1 * e2z + h1
            F1 = 0.5 * (t0 * t0 + t1 * t1 + t2 * t2)
            if pred < 0.0 and F1 <= F + ARMIJO_C * pred:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            return math.sqrt(2.0 * F), False, n_eval
        u, v, qn, qe = u1, v1, qn1, qe1
        h, hn, he, hnn, hne, hee = h1, hn1, he1, hnn1, hne1, hee1
        r0, r1, r2, F = t0, t1, t2, F1
    return math.sqrt(2.0 * F), False, n_eval


@njit(cache=True)
def core_terrain_distance(core, kind, fp, waves, grid):
    """Distance between a core and the terrain surface; minus the deepest vertical
    penetration when part of the core is below the ground. On the hills terrain, Newton's
    method on the joint problem from the reference's start; elsewhere, and whenever Newton
    does not converge or ends within CONTACT_FALLBACK_M of touching, the reference
    (:func:`core_terrain_distance_reference`)."""
    if kind != KIND_HILLS:
        return core_terrain_distance_reference(core, kind, fp, waves, grid)
    x = np.empty(3)
    e = np.empty(6)
    best_gap = _lowest_point_hills(core, fp, waves, x, e)
    # a sample at or near the ground: the reference decides, from its own samples
    if best_gap <= CONTACT_FALLBACK_M:
        return core_terrain_distance_reference(core, kind, fp, waves, grid)
    if core[0] == CORE_DISC:
        dist, ok, _ = _disc_hills_newton(core, fp, waves, x, e)
    else:
        dist, ok, _ = _segment_hills_newton(core, fp, waves, x)
    if not ok or dist < CONTACT_FALLBACK_M:
        return core_terrain_distance_reference(core, kind, fp, waves, grid)
    return dist


@njit(cache=True)
def core_bbox(core, out):
    if core[0] == CORE_DISC:
        for i in range(3):
            m = core[4 + i]
            ext = core[7] * math.sqrt(max(0.0, 1.0 - m * m))
            out[2 * i] = core[1 + i] - ext
            out[2 * i + 1] = core[1 + i] + ext
        return
    for i in range(3):
        out[2 * i] = min(core[1 + i], core[4 + i])
        out[2 * i + 1] = max(core[1 + i], core[4 + i])


@njit(cache=True)
def _box_gap(a, b):
    """Lower bound on the distance between two boxes [x0, x1, y0, y1, z0, z1]."""
    s = 0.0
    for i in range(3):
        g = max(a[2 * i] - b[2 * i + 1], b[2 * i] - a[2 * i + 1], 0.0)
        s += g * g
    return math.sqrt(s)


@njit(cache=True)
def _prims_clearance(cores, radii, best, prims, boxes, cell_start, cell_items, gp):
    """min(best, smallest (distance - radius) over the cores against the primitives).

    gp = [n0, e0, cell_m, n_cells_n, n_cells_e] of the uniform culling grid; cell c holds
    the primitives cell_items[cell_start[c]:cell_start[c + 1]].
    """
    nn = int(gp[3])
    ne = int(gp[4])
    stamp = np.zeros(prims.shape[0], dtype=np.int8)
    cb = np.empty(6)
    for k in range(cores.shape[0]):
        core_bbox(cores[k], cb)
        reach = max(best, 0.0) + radii[k]
        for i in range(6):
            if i % 2 == 0:
                cb[i] -= reach
            else:
                cb[i] += reach
        i0 = min(max(int(math.floor((cb[0] - gp[0]) / gp[2])), 0), nn - 1)
        i1 = min(max(int(math.floor((cb[1] - gp[0]) / gp[2])), 0), nn - 1)
        j0 = min(max(int(math.floor((cb[2] - gp[1]) / gp[2])), 0), ne - 1)
        j1 = min(max(int(math.floor((cb[3] - gp[1]) / gp[2])), 0), ne - 1)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                c = i * ne + j
                for q in range(cell_start[c], cell_start[c + 1]):
                    p = cell_items[q]
                    if stamp[p] == k + 1:
                        continue
                    stamp[p] = k + 1
                    # cb is the core's box grown by (best + radius): a gap means farther
                    if _box_gap(cb, boxes[p]) > 0.0:
                        continue
                    d = core_prim_distance(cores[k], prims[p]) - radii[k]
                    if d < best:
                        best = d
    return best


@njit(cache=True)
def world_clearance_reference(
    cores, radii, kind, fp, waves, grid, prims, boxes, cell_start, cell_items, gp
):
    """Smallest (distance - radius) over the body's cores against terrain and primitives,
    with the reference terrain distance (:func:`core_terrain_distance_reference`)."""
    best = 1e300
    for k in range(cores.shape[0]):
        d = core_terrain_distance_reference(cores[k], kind, fp, waves, grid) - radii[k]
        if d < best:
            best = d
    return _prims_clearance(cores, radii, best, prims, boxes, cell_start, cell_items, gp)


@njit(cache=True)
def _cores_at(p, R, geom, out):
    """The cores in W at pose (p, R) from their body-frame rows (:func:`body_geometry`)."""
    for k in range(geom.shape[0]):
        out[k, 0] = geom[k, 0]
        out[k, 7] = geom[k, 7]
        for i in range(3):
            a = R[i, 0] * geom[k, 1] + R[i, 1] * geom[k, 2] + R[i, 2] * geom[k, 3]
            b = R[i, 0] * geom[k, 4] + R[i, 1] * geom[k, 5] + R[i, 2] * geom[k, 6]
            out[k, 1 + i] = p[i] + a
            # a disc's normal turns with the body; a segment's far end moves with it
            out[k, 4 + i] = b if geom[k, 0] == CORE_DISC else p[i] + b


@njit(cache=True)
def world_clearance(
    p, R, geom, radii, kind, fp, waves, grid, prims, boxes, cell_start, cell_items, gp
):
    """The body's clearance at pose (p, R): smallest (distance - radius) over its cores
    (``geom``, ``radii`` from :func:`body_geometry`) against the terrain
    (:func:`core_terrain_distance`) and the primitives (culling grid gp, as in
    :func:`_prims_clearance`)."""
    cores = np.empty((geom.shape[0], CORE_WIDTH))
    _cores_at(p, R, geom, cores)
    best = 1e300
    for k in range(cores.shape[0]):
        d = core_terrain_distance(cores[k], kind, fp, waves, grid) - radii[k]
        if d < best:
            best = d
    return _prims_clearance(cores, radii, best, prims, boxes, cell_start, cell_items, gp)


def body_geometry(body) -> tuple[np.ndarray, np.ndarray]:
    """The body's cores in B, one row each as :func:`body_cores` gives them in W (a disc's
    normal in place of its W normal), and their swept radii: prepared once per body."""
    cores, radii = body_cores(np.zeros(3), np.eye(3), body)
    return np.ascontiguousarray(cores), np.ascontiguousarray(radii)


def build_cull_grid(prims: np.ndarray, extent, cell_m: float):
    """CSR uniform grid over extent (n_min, n_max, e_min, e_max); primitives outside are
    registered in the edge cells (indices clamped, as the queries are)."""
    n_min, n_max, e_min, e_max = extent
    nn = max(1, math.ceil((n_max - n_min) / cell_m))
    ne = max(1, math.ceil((e_max - e_min) / cell_m))
    boxes = np.empty((len(prims), 6))
    for k, p in enumerate(prims):
        prim_bbox(p, boxes[k])
    cells: list[list[int]] = [[] for _ in range(nn * ne)]
    for k, b in enumerate(boxes):
        i0 = min(max(math.floor((b[0] - n_min) / cell_m), 0), nn - 1)
        i1 = min(max(math.floor((b[1] - n_min) / cell_m), 0), nn - 1)
        j0 = min(max(math.floor((b[2] - e_min) / cell_m), 0), ne - 1)
        j1 = min(max(math.floor((b[3] - e_min) / cell_m), 0), ne - 1)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                cells[i * ne + j].append(k)
    counts = np.array([len(c) for c in cells], dtype=np.int64)
    start = np.zeros(nn * ne + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    items = np.array([k for c in cells for k in c], dtype=np.int64)
    gp = np.array([n_min, e_min, cell_m, nn, ne], dtype=float)
    return boxes, start, items, gp


def body_cores(p_W, R_WB, body) -> tuple[np.ndarray, np.ndarray]:
    """The body's cores in W and their swept radii: the rotor disc, the fuselage segment, and
    (when the body has them) the tail-rotor disc and the skid tubes."""
    p = np.asarray(p_W, dtype=float)
    R = np.asarray(R_WB, dtype=float)
    hub = p + R @ np.asarray(body.rotor_center_B, dtype=float)
    m = R @ np.array([0.0, 0.0, -1.0])  # disc normal -z_B
    a = p + R @ np.asarray(body.fuselage_a_B, dtype=float)
    b = p + R @ np.asarray(body.fuselage_b_B, dtype=float)
    cores = np.zeros((2, CORE_WIDTH))
    cores[0, 0] = CORE_DISC
    cores[0, 1:4] = hub
    cores[0, 4:7] = m
    cores[0, 7] = body.rotor_radius_m
    cores[1, 0] = CORE_SEGMENT
    cores[1, 1:4] = a
    cores[1, 4:7] = b
    radii = [body.rotor_half_thickness_m, body.fuselage_radius_m]
    extra = []
    tr = getattr(body, "tail_rotor_radius_m", 0.0)
    if tr > 0.0:
        core = np.zeros(CORE_WIDTH)
        core[0] = CORE_DISC
        core[1:4] = p + R @ np.asarray(body.tail_rotor_center_B, dtype=float)
        core[4:7] = R @ np.array([0.0, 1.0, 0.0])  # the disc's normal: y_B
        core[7] = tr
        extra.append(core)
        radii.append(body.tail_rotor_half_thickness_m)
    for a_B, b_B in getattr(body, "skid_tubes_B", ()):
        core = np.zeros(CORE_WIDTH)
        core[0] = CORE_SEGMENT
        core[1:4] = p + R @ np.asarray(a_B, dtype=float)
        core[4:7] = p + R @ np.asarray(b_B, dtype=float)
        extra.append(core)
        radii.append(body.skid_tube_radius_m)
    if extra:
        cores = np.vstack([cores, np.asarray(extra)])
    return cores, np.asarray(radii, dtype=float)


def reference_clearance(world, p_W, R_WB, body) -> float:
    """``world.clearance`` by the reference path (Python cores, the alternating-projection
    terrain distance): what the tests and benchmarks/bench_world.py compare against."""
    cores, radii = body_cores(p_W, R_WB, body)
    r = world._trepr
    return float(
        world_clearance_reference(
            cores,
            radii,
            r.kind,
            r.fp,
            r.waves,
            r.grid,
            world.prims,
            world._boxes,
            world._cell_start,
            world._cell_items,
            world._gp,
        )
    )
