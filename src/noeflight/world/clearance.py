"""Clearance between the helicopter's body and the true world, from the exact shapes.

The body (``noeflight.vehicle.geometry.BodyShape``) is two convex cores, each swept by a
radius: the rotor disc (a flat disc, swept by its half-thickness) and the fuselage
(a segment, swept by the capsule radius). The clearance of a part is
``distance(core, world) - radius``; the body's clearance is the smaller of the two.

Distance from a core to a convex primitive: alternating projections between the two convex
sets (each step projects onto the other set, so |x - y| never increases), accelerated by a
conditional-gradient candidate (the core's support point against the current normal, which
solves the plane case in one step), stopped by the duality-gap certificate
``ub - lb < CERT_TOL_M`` where ``lb = min_core n.x - max_prim n.y`` for the separating
direction n (a lower bound for convex sets). The answer is the upper bound ``ub`` (a pair of
points realising it), so it is within CERT_TOL_M of the exact distance.

Distance from a core to the terrain (a height field, not convex): the same iteration with
the terrain's exact closest point (Gauss-Newton on |x - (n, e, h(n, e))|^2, converged to
``GN_TOL_M``), started from the lowest of a polar sampling of the core by vertical gap.
The iteration stops when the distance no longer decreases (``STALL_TOL_M``) or the local
tangent-plane certificate closes. Exact when the terrain is flat or a plane; on curved
terrain it finds the local minimum nearest the lowest sample (checked against brute-force
dense sampling in the tests, to < 1 cm). When a sample of the core is at or below the
ground the answer is minus the deepest vertical penetration (contact).
"""

from __future__ import annotations

import math

import numpy as np

from noeflight._jit import njit
from noeflight.world.prims import prim_bbox, prim_project, prim_support
from noeflight.world.terrain import terrain_eval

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
def core_terrain_distance(core, kind, fp, waves, grid):
    """Distance between a core and the terrain surface; minus the deepest vertical
    penetration when part of the core is below the ground."""
    x = np.empty(3)
    y = np.empty(3)
    xa = np.empty(3)
    ya = np.empty(3)
    xb = np.empty(3)
    yb = np.empty(3)
    nv = np.empty(3)
    s = np.empty(3)
    best_gap = 1e300
    # samples: disc centre, mid ring, rim; or points along the segment
    if core[0] == CORE_DISC:
        mx, my, mz = core[4], core[5], core[6]
        # an orthonormal in-plane pair
        if abs(mz) < 0.9:
            hx, hy, hz = 0.0, 0.0, 1.0
        else:
            hx, hy, hz = 1.0, 0.0, 0.0
        e1x = my * hz - mz * hy
        e1y = mz * hx - mx * hz
        e1z = mx * hy - my * hx
        m1 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
        e1x, e1y, e1z = e1x / m1, e1y / m1, e1z / m1
        e2x = my * e1z - mz * e1y
        e2y = mz * e1x - mx * e1z
        e2z = mx * e1y - my * e1x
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
def world_clearance(cores, radii, kind, fp, waves, grid, prims, boxes, cell_start, cell_items, gp):
    """Smallest (distance - radius) over the body's cores against terrain and primitives.

    gp = [n0, e0, cell_m, n_cells_n, n_cells_e] of the uniform culling grid; cell c holds
    the primitives cell_items[cell_start[c]:cell_start[c + 1]].
    """
    best = 1e300
    for k in range(cores.shape[0]):
        d = core_terrain_distance(cores[k], kind, fp, waves, grid) - radii[k]
        if d < best:
            best = d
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
