"""Convex primitive solids, the building blocks of every obstacle (compiled geometry).

A primitive is one row of ``PRIM_WIDTH`` floats; column 0 is its kind. All coordinates are
in W (north-east-down, z down); the vertical-axis kinds keep "up" heights internally.

- CYL      [kind, ax, ay, az, bx, by, bz, r]: solid cylinder between points a and b
           (trunks, poles: vertical; wires: any direction, at their true radius).
- CONE     [kind, cn, ce, zb, R, H]: vertical solid cone, base disc of radius R in the plane
           z = zb (NED), apex H above it (conical crowns).
- SPHEROID [kind, cn, ce, zc, a, c]: solid spheroid, horizontal semi-axis a, vertical c
           (ellipsoidal crowns).
- PRISM    [kind, cn, ce, zg, psi, hl, hw, he, hr]: a house: footprint 2 hl x 2 hw centred
           at (cn, ce), length axis at heading psi (clockwise from north), floor at z = zg,
           walls up to eave height he, a gable roof up to the ridge height hr above the floor
           along the length axis. Convex (a pentagonal prism), so one primitive.

Per primitive: the exact projection (closest point) of a point, the support point in a
direction (for distance certificates), the highest surface over a horizontal point, and an
axis-aligned bounding box. The solids are convex, which makes the distance computations
in :mod:`noeflight.world.clearance` exact with a certificate.
"""

from __future__ import annotations

import math

import numpy as np

from noeflight._jit import njit

CYL = 0
CONE = 1
SPHEROID = 2
PRISM = 3
PRIM_WIDTH = 10

NEG_INF = -np.inf


@njit(cache=True)
def _norm3(x, y, z):
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True)
def _proj_triangle_rz(rho, h, R, H):
    """Closest point of the right triangle (0,0), (R,0), (0,H) in the (rho, up) half-plane."""
    # inside test
    if rho >= 0.0 and h >= 0.0 and rho / R + h / H <= 1.0:
        return rho, h
    best_d = 1e300
    br = 0.0
    bh = 0.0
    # three edges: base (0,0)-(R,0), slant (R,0)-(0,H), axis (0,0)-(0,H)
    for k in range(3):
        if k == 0:
            x0, y0, x1, y1 = 0.0, 0.0, R, 0.0
        elif k == 1:
            x0, y0, x1, y1 = R, 0.0, 0.0, H
        else:
            x0, y0, x1, y1 = 0.0, 0.0, 0.0, H
        dx = x1 - x0
        dy = y1 - y0
        t = ((rho - x0) * dx + (h - y0) * dy) / (dx * dx + dy * dy)
        t = min(1.0, max(0.0, t))
        px = x0 + t * dx
        py = y0 + t * dy
        d = (rho - px) ** 2 + (h - py) ** 2
        if d < best_d:
            best_d = d
            br = px
            bh = py
    return br, bh


@njit(cache=True)
def _proj_ellipse_q1(x, y, a, b):
    """Closest point of the ellipse x^2/a^2 + y^2/b^2 = 1 to an OUTSIDE point (x, y >= 0).

    The Lagrange condition gives p = (a^2 x / (t + a^2), b^2 y / (t + b^2)) with t the root of
    F(t) = (a x / (t + a^2))^2 + (b y / (t + b^2))^2 - 1, decreasing on (-min(a, b)^2, inf);
    F(S) <= 0 for S = |(a x, b y)|, so bisection on [-min(a, b)^2, S] finds it to machine
    precision. On an axis the outward normal's foot is the answer (convex curve, outside).
    """
    if x <= 0.0:
        return 0.0, b
    if y <= 0.0:
        return a, 0.0
    a2 = a * a
    b2 = b * b
    lo = -min(a2, b2)
    hi = math.sqrt(a2 * x * x + b2 * y * y)
    for _ in range(200):
        t = 0.5 * (lo + hi)
        fx = a * x / (t + a2)
        fy = b * y / (t + b2)
        if fx * fx + fy * fy > 1.0:
            lo = t
        else:
            hi = t
        if hi - lo <= 1e-15 * (abs(lo) + abs(hi)):
            break
    t = 0.5 * (lo + hi)
    return a2 * x / (t + a2), b2 * y / (t + b2)


@njit(cache=True)
def _prism_section_proj(v, h, hw, he, hr):
    """Closest point of the convex pentagon (-hw,0),(hw,0),(hw,he),(0,hr),(-hw,he)."""
    # inside?
    inside = abs(v) <= hw and h >= 0.0 and h <= he + (hr - he) * (1.0 - abs(v) / hw)
    if inside:
        return v, h
    best = 1e300
    bv = 0.0
    bh = 0.0
    for k in range(5):
        if k == 0:
            x0, y0, x1, y1 = -hw, 0.0, hw, 0.0
        elif k == 1:
            x0, y0, x1, y1 = hw, 0.0, hw, he
        elif k == 2:
            x0, y0, x1, y1 = hw, he, 0.0, hr
        elif k == 3:
            x0, y0, x1, y1 = 0.0, hr, -hw, he
        else:
            x0, y0, x1, y1 = -hw, he, -hw, 0.0
        dx = x1 - x0
        dy = y1 - y0
        t = ((v - x0) * dx + (h - y0) * dy) / (dx * dx + dy * dy)
        t = min(1.0, max(0.0, t))
        px = x0 + t * dx
        py = y0 + t * dy
        d = (v - px) ** 2 + (h - py) ** 2
        if d < best:
            best = d
            bv = px
            bh = py
    return bv, bh


@njit(cache=True)
def prim_project(p, x, out):
    """Closest point of primitive p to point x (x itself when inside), written to out."""
    kind = int(p[0])
    if kind == CYL:
        ax, ay, az = p[1], p[2], p[3]
        dx, dy, dz = p[4] - ax, p[5] - ay, p[6] - az
        L = _norm3(dx, dy, dz)
        ux, uy, uz = dx / L, dy / L, dz / L
        rx, ry, rz = x[0] - ax, x[1] - ay, x[2] - az
        t = rx * ux + ry * uy + rz * uz
        qx, qy, qz = rx - t * ux, ry - t * uy, rz - t * uz
        rho = _norm3(qx, qy, qz)
        t = min(L, max(0.0, t))
        s = 1.0
        if rho > p[7]:
            s = p[7] / rho
        out[0] = ax + t * ux + s * qx
        out[1] = ay + t * uy + s * qy
        out[2] = az + t * uz + s * qz
        return
    if kind == CONE or kind == SPHEROID:
        cn, ce = p[1], p[2]
        dn = x[0] - cn
        de = x[1] - ce
        rho = math.sqrt(dn * dn + de * de)
        if kind == CONE:
            h = p[3] - x[2]  # up, from the base plane
            pr, ph = _proj_triangle_rz(rho, h, p[4], p[5])
            zc = p[3] - ph
        else:
            h = p[3] - x[2]  # up, from the centre
            a, c = p[4], p[5]
            if (rho / a) ** 2 + (h / c) ** 2 <= 1.0:
                pr, ph = rho, h
            else:
                pr, ph = _proj_ellipse_q1(rho, abs(h), a, c)
                if h < 0.0:
                    ph = -ph
            zc = p[3] - ph
        if rho > 0.0:
            out[0] = cn + dn * (pr / rho)
            out[1] = ce + de * (pr / rho)
        else:
            out[0] = cn + pr
            out[1] = ce
        out[2] = zc
        return
    # PRISM
    cn, ce, zg, psi, hl, hw, he, hr = p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    c, s = math.cos(psi), math.sin(psi)
    dn = x[0] - cn
    de = x[1] - ce
    u = dn * c + de * s  # along the length axis
    v = -dn * s + de * c  # across (to the right)
    h = zg - x[2]
    u = min(hl, max(-hl, u))
    v, h = _prism_section_proj(v, h, hw, he, hr)
    out[0] = cn + u * c - v * s
    out[1] = ce + u * s + v * c
    out[2] = zg - h


@njit(cache=True)
def prim_support(p, d, out):
    """A point of primitive p maximising d . y, written to out."""
    kind = int(p[0])
    if kind == CYL:
        ax, ay, az = p[1], p[2], p[3]
        bx, by, bz = p[4], p[5], p[6]
        ux, uy, uz = bx - ax, by - ay, bz - az
        L = _norm3(ux, uy, uz)
        ux, uy, uz = ux / L, uy / L, uz / L
        dd = d[0] * ux + d[1] * uy + d[2] * uz
        if dd >= 0.0:
            ox, oy, oz = bx, by, bz
        else:
            ox, oy, oz = ax, ay, az
        px, py, pz = d[0] - dd * ux, d[1] - dd * uy, d[2] - dd * uz
        m = _norm3(px, py, pz)
        if m > 1e-15:
            ox += p[7] * px / m
            oy += p[7] * py / m
            oz += p[7] * pz / m
        out[0], out[1], out[2] = ox, oy, oz
        return
    if kind == CONE:
        cn, ce, zb, R, H = p[1], p[2], p[3], p[4], p[5]
        m = math.sqrt(d[0] * d[0] + d[1] * d[1])
        rn = 0.0
        re = 0.0
        if m > 1e-15:
            rn = R * d[0] / m
            re = R * d[1] / m
        # candidates: apex and the base rim point
        v_apex = d[0] * cn + d[1] * ce + d[2] * (zb - H)
        v_rim = d[0] * (cn + rn) + d[1] * (ce + re) + d[2] * zb
        if v_apex >= v_rim:
            out[0], out[1], out[2] = cn, ce, zb - H
        else:
            out[0], out[1], out[2] = cn + rn, ce + re, zb
        return
    if kind == SPHEROID:
        cn, ce, zc, a, c = p[1], p[2], p[3], p[4], p[5]
        m = _norm3(a * d[0], a * d[1], c * d[2])
        if m < 1e-300:
            out[0], out[1], out[2] = cn, ce, zc
            return
        out[0] = cn + a * a * d[0] / m
        out[1] = ce + a * a * d[1] / m
        out[2] = zc + c * c * d[2] / m
        return
    # PRISM: the best of its 10 vertices
    cn, ce, zg, psi, hl, hw, he, hr = p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    c, s = math.cos(psi), math.sin(psi)
    best = -1e300
    for iu in range(2):
        u = -hl if iu == 0 else hl
        for k in range(5):
            if k == 0:
                v, h = -hw, 0.0
            elif k == 1:
                v, h = hw, 0.0
            elif k == 2:
                v, h = hw, he
            elif k == 3:
                v, h = 0.0, hr
            else:
                v, h = -hw, he
            yn = cn + u * c - v * s
            ye = ce + u * s + v * c
            yz = zg - h
            val = d[0] * yn + d[1] * ye + d[2] * yz
            if val > best:
                best = val
                out[0], out[1], out[2] = yn, ye, yz


@njit(cache=True)
def prim_top(p, n, e):
    """Height (up) of the highest surface of primitive p over (n, e), or -inf."""
    kind = int(p[0])
    if kind == CYL:
        ax, ay, az = p[1], p[2], p[3]
        bx, by, bz = p[4], p[5], p[6]
        r = p[7]
        dxh = bx - ax
        dyh = by - ay
        Lh2 = dxh * dxh + dyh * dyh
        if Lh2 <= (1e-9 * r) ** 2 + 1e-24:
            # vertical: the top cap
            if (n - ax) ** 2 + (e - ay) ** 2 <= r * r:
                return -min(az, bz)
            return NEG_INF
        # wire-like: nearest point of the horizontal projection of the axis.
        # Named simplification: exact for a horizontal axis; for a slope angle g the
        # top is underestimated by at most r (1/cos g - 1) (1 mm for a 1 cm wire at 60 deg).
        t = ((n - ax) * dxh + (e - ay) * dyh) / Lh2
        if t < 0.0 or t > 1.0:
            return NEG_INF
        qn = ax + t * dxh - n
        qe = ay + t * dyh - e
        d2 = qn * qn + qe * qe
        if d2 > r * r:
            return NEG_INF
        return -(az + t * (bz - az)) + math.sqrt(r * r - d2)
    if kind == CONE:
        rho = math.sqrt((n - p[1]) ** 2 + (e - p[2]) ** 2)
        if rho > p[4]:
            return NEG_INF
        return -p[3] + p[5] * (1.0 - rho / p[4])
    if kind == SPHEROID:
        rho2 = (n - p[1]) ** 2 + (e - p[2]) ** 2
        q = 1.0 - rho2 / (p[4] * p[4])
        if q < 0.0:
            return NEG_INF
        return -p[3] + p[5] * math.sqrt(q)
    cn, ce, zg, psi, hl, hw, he, hr = p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    c, s = math.cos(psi), math.sin(psi)
    u = (n - cn) * c + (e - ce) * s
    v = -(n - cn) * s + (e - ce) * c
    if abs(u) > hl or abs(v) > hw:
        return NEG_INF
    return -zg + he + (hr - he) * (1.0 - abs(v) / hw)


@njit(cache=True)
def prim_bbox(p, out):
    """[n_min, n_max, e_min, e_max, z_min, z_max] (NED) of primitive p into out."""
    kind = int(p[0])
    if kind == CYL:
        ax, ay, az = p[1], p[2], p[3]
        bx, by, bz = p[4], p[5], p[6]
        r = p[7]
        L = _norm3(bx - ax, by - ay, bz - az)
        ux, uy, uz = (bx - ax) / L, (by - ay) / L, (bz - az) / L
        # a disc of radius r normal to u extends r sqrt(1 - u_i^2) along axis i
        ex = r * math.sqrt(max(0.0, 1.0 - ux * ux))
        ey = r * math.sqrt(max(0.0, 1.0 - uy * uy))
        ez = r * math.sqrt(max(0.0, 1.0 - uz * uz))
        out[0] = min(ax, bx) - ex
        out[1] = max(ax, bx) + ex
        out[2] = min(ay, by) - ey
        out[3] = max(ay, by) + ey
        out[4] = min(az, bz) - ez
        out[5] = max(az, bz) + ez
        return
    if kind == CONE:
        out[0], out[1] = p[1] - p[4], p[1] + p[4]
        out[2], out[3] = p[2] - p[4], p[2] + p[4]
        out[4], out[5] = p[3] - p[5], p[3]
        return
    if kind == SPHEROID:
        out[0], out[1] = p[1] - p[4], p[1] + p[4]
        out[2], out[3] = p[2] - p[4], p[2] + p[4]
        out[4], out[5] = p[3] - p[5], p[3] + p[5]
        return
    cn, ce, zg, psi, hl, hw, hr = p[1], p[2], p[3], p[4], p[5], p[6], p[8]
    c, s = abs(math.cos(psi)), abs(math.sin(psi))
    en = hl * c + hw * s
    ee = hl * s + hw * c
    out[0], out[1] = cn - en, cn + en
    out[2], out[3] = ce - ee, ce + ee
    out[4], out[5] = zg - hr, zg


@njit(cache=True)
def prims_distance(prims, pts, out):
    """Unsigned distance (0 inside) from each point to the union of the primitives."""
    y = np.empty(3)
    for i in range(pts.shape[0]):
        best = 1e300
        for k in range(prims.shape[0]):
            prim_project(prims[k], pts[i], y)
            d = _norm3(pts[i, 0] - y[0], pts[i, 1] - y[1], pts[i, 2] - y[2])
            if d < best:
                best = d
        out[i] = best


@njit(cache=True)
def prims_top(prims, n, e, out):
    """Highest surface (up) of the union of the primitives over each (n, e), or -inf."""
    for i in range(n.shape[0]):
        best = NEG_INF
        for k in range(prims.shape[0]):
            t = prim_top(prims[k], n[i], e[i])
            if t > best:
                best = t
        out[i] = best


# ---------------------------------------------------------------------------------------
# Triangle meshes (numpy; built once per world)

# Facets per full turn of a round surface. With N facets the chord of an inscribed polygon
# sags 1 - cos(pi / N) of the radius (1.9 % at N = 16); placing the vertices at
# RADIAL_SCALE(N) = 2 / (1 + cos(pi / N)) times the radius splits that error evenly, so the
# mesh is within +/- 1 % of the true radius (the 2 % requirement, with margin).
N_ROUND = 16
# Spheroid: longitude and latitude segments (pole to pole); a quad's centre sags by
# 1 - cos(pi/N_LON) cos(pi/(2 N_LAT)), split evenly by the radial scale: +/- 1.25 % at 20 x 10
# (measured by dense sampling of the mesh, tests/test_obstacles.py).
N_LON = 20
N_LAT = 10


def _radial_scale(n: int) -> float:
    return 2.0 / (1.0 + math.cos(math.pi / n))


def _ring(n: int) -> tuple[np.ndarray, np.ndarray]:
    t = 2.0 * np.pi * np.arange(n) / n
    return np.cos(t), np.sin(t)


def _cylinder_mesh(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = p[1:4]
    b = p[4:7]
    r = p[7] * _radial_scale(N_ROUND)
    u = (b - a) / np.linalg.norm(b - a)
    # an orthonormal pair perpendicular to u
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    v1 = np.cross(u, helper)
    v1 /= np.linalg.norm(v1)
    v2 = np.cross(u, v1)
    c, s = _ring(N_ROUND)
    ring = c[:, None] * v1 + s[:, None] * v2
    verts = np.concatenate([a + r * ring, b + r * ring, a[None], b[None]])
    n = N_ROUND
    i = np.arange(n)
    j = (i + 1) % n
    side = np.concatenate([np.stack([i, j, n + j], 1), np.stack([i, n + j, n + i], 1)])
    cap_a = np.stack([np.full(n, 2 * n), j, i], 1)
    cap_b = np.stack([np.full(n, 2 * n + 1), n + i, n + j], 1)
    return verts, np.concatenate([side, cap_a, cap_b])


def _cone_mesh(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cn, ce, zb, R, H = p[1:6]
    r = R * _radial_scale(N_ROUND)
    c, s = _ring(N_ROUND)
    n = N_ROUND
    ring = np.stack([cn + r * c, ce + r * s, np.full(n, zb)], 1)
    verts = np.concatenate([ring, [[cn, ce, zb - H]], [[cn, ce, zb]]])
    i = np.arange(n)
    j = (i + 1) % n
    side = np.stack([i, j, np.full(n, n)], 1)
    base = np.stack([np.full(n, n + 1), j, i], 1)
    return verts, np.concatenate([side, base])


def _spheroid_mesh(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cn, ce, zc, a, c_ax = p[1:6]
    k = 2.0 / (1.0 + math.cos(math.pi / N_LON) * math.cos(math.pi / (2 * N_LAT)))
    lat = np.pi * np.arange(1, N_LAT) / N_LAT  # polar angle of the inner rings
    lon = 2.0 * np.pi * np.arange(N_LON) / N_LON
    st = np.sin(lat)[:, None]
    ct = np.cos(lat)[:, None]
    rings = np.stack(
        [
            (cn + k * a * st * np.cos(lon)[None, :]).ravel(),
            (ce + k * a * st * np.sin(lon)[None, :]).ravel(),
            (zc - k * c_ax * ct * np.ones_like(lon)[None, :]).ravel(),
        ],
        1,
    )
    top = [[cn, ce, zc - k * c_ax]]
    bot = [[cn, ce, zc + k * c_ax]]
    verts = np.concatenate([rings, top, bot])
    nr = N_LAT - 1
    it = nr * N_LON
    ib = it + 1
    tris = []
    j = np.arange(N_LON)
    j1 = (j + 1) % N_LON
    tris.append(np.stack([np.full(N_LON, it), j1, j], 1))
    for r in range(nr - 1):
        a0 = r * N_LON + j
        a1 = r * N_LON + j1
        b0 = (r + 1) * N_LON + j
        b1 = (r + 1) * N_LON + j1
        tris.append(np.stack([a0, a1, b1], 1))
        tris.append(np.stack([a0, b1, b0], 1))
    last = (nr - 1) * N_LON
    tris.append(np.stack([np.full(N_LON, ib), last + j, last + j1], 1))
    return verts, np.concatenate(tris)


def _prism_mesh(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    cn, ce, zg, psi, hl, hw, he, hr = p[1:9]
    c, s = math.cos(psi), math.sin(psi)
    sec = [(-hw, 0.0), (hw, 0.0), (hw, he), (0.0, hr), (-hw, he)]
    verts = []
    for u in (-hl, hl):
        for v, h in sec:
            verts.append([cn + u * c - v * s, ce + u * s + v * c, zg - h])
    verts = np.array(verts)
    tris = [
        [0, 1, 2],
        [0, 2, 4],
        [2, 3, 4],  # gable end at -hl
        [5, 7, 6],
        [5, 9, 7],
        [7, 9, 8],  # gable end at +hl
    ]
    for k in range(5):
        k1 = (k + 1) % 5
        tris.append([k, 5 + k, 5 + k1])
        tris.append([k, 5 + k1, k1])
    return verts, np.array(tris)


def prim_mesh(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) W, triangles (T, 3) int) of one primitive."""
    kind = int(p[0])
    if kind == CYL:
        return _cylinder_mesh(p)
    if kind == CONE:
        return _cone_mesh(p)
    if kind == SPHEROID:
        return _spheroid_mesh(p)
    return _prism_mesh(p)


def mesh_tolerance(p: np.ndarray) -> float:
    """The stated bound (m) on the distance between the mesh surface and the true surface."""
    kind = int(p[0])
    if kind == CYL:
        return 0.01 * p[7] * 1.001
    if kind == CONE:
        return 0.01 * p[4] * 1.001
    if kind == SPHEROID:
        return 0.013 * max(p[4], p[5])
    return 1e-6
