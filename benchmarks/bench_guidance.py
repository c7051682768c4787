"""Guidance cycle cost (10 Hz): the 2D range map, the compiled parts and a whole Guidance.update.

Plain script: prints microseconds per call. A forest of random trees (the Fig. 6 kind) in a
real InertialDatabase, the helicopter flying through it.

First it checks that every numba kernel of ``noeflight.guidance._kernels`` gives what the
numpy/Python code it replaced gives, bit for bit (the ``_*_numpy`` references kept next to
them), on random range maps (full circles and partial sectors, NaN and zero bins) and random
height grids (float32/float64, +0.0/-0.0, NaN): a faster kernel that changed a result would be
worthless. It stops with an error on the first difference.

Run: .venv/bin/python benchmarks/bench_guidance.py
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np

from noeflight.guidance import Guidance, GuidanceParams
from noeflight.guidance import altitude_profile as ap
from noeflight.guidance import path_selection as ps
from noeflight.guidance.range_map import RangeMap, _bin_bearings, compute_range_map, sector_layout
from noeflight.sensing.database import InertialDatabase
from noeflight.sensing.params import DatabaseParams
from noeflight.vehicle.geometry import BodyShape

N_CALLS = 200
N_CHECK_MAPS = 2000  # random range maps for the kernel-vs-numpy check
N_CHECK_GRIDS = 1000  # random height grids for the footprint check


def random_map(rng: np.random.Generator) -> tuple[RangeMap, GuidanceParams, float]:
    """A range map with a few obstacle runs of wandering range (a partial sector 30% of the
    time; NaN or zero bins now and then)."""
    full = rng.random() < 0.7
    sector = 360.0 if full else float(rng.choice([60.0, 120.0, 200.0]))
    params = GuidanceParams(range_map_sector_deg=sector)
    psi = float(rng.uniform(-math.pi, math.pi))
    az0, step, n, f = sector_layout(psi, params)
    r = np.full(n, float(params.range_map_max_m))
    for _ in range(int(rng.integers(0, 12))):
        c, w, base = int(rng.integers(0, n)), int(rng.integers(1, 30)), rng.uniform(0.5, 140)
        idx = (c + np.arange(w)) % n
        r[idx] = np.minimum(r[idx], base + rng.uniform(-3, 3, w).cumsum().clip(-base + 0.3))
    if rng.random() < 0.1:
        r[rng.integers(0, n, 3)] = np.nan
    if rng.random() < 0.1:
        r[rng.integers(0, n, 3)] = 0.0
    return (
        RangeMap(_bin_bearings(az0, step, n), r, float(params.range_map_max_m), step, f),
        params,
        psi,
    )


def check_path_selection(rng: np.random.Generator) -> int:
    """Kernels of path_selection against their numpy references; returns candidates seen."""
    seen = 0
    for t in range(N_CHECK_MAPS):
        m, params, psi = random_map(rng)
        p = rng.uniform(-500.0, 500.0, 2)
        ref = float(rng.uniform(-math.pi, math.pi))
        w = float(rng.uniform(1.0, 12.0))
        head = None if rng.random() < 0.2 else psi
        got = ps.turning_candidates(m, p, ref, w, params, head)
        want = ps._turning_candidates_numpy(m, p, ref, w, params, head)
        if repr(got) != repr(want):
            raise SystemExit(f"turning_candidates differs from numpy (map {t})")
        seen += len(got[0]) + len(got[1])
        paths = [(tp.bearing_rad, tp.length_m) for tp in got[0] + got[1]]
        paths += [(float(rng.uniform(-4, 4)), float(rng.uniform(0, 200))) for _ in range(4)]
        paths.append((float(rng.uniform(-4, 4)), 0.0))
        for b, length in paths:
            if ps.corridor_is_clear(m, b, length, w) != ps._corridor_is_clear_numpy(
                m, b, length, w
            ):
                raise SystemExit(f"corridor_is_clear differs from numpy (map {t})")
            got_f, want_f = (
                ps.corridor_free_length(m, b, w),
                ps._corridor_free_length_numpy(m, b, w),
            )
            if repr(got_f) != repr(want_f):
                raise SystemExit(f"corridor_free_length differs from numpy (map {t})")
    return seen


def check_footprint(rng: np.random.Generator) -> None:
    """footprint_heights against its numpy reference on random grids."""
    for t in range(N_CHECK_GRIDS):
        ni, nj = (int(v) for v in rng.integers(5, 60, 2))
        h = rng.normal(0.0, 5.0, (ni, nj)).astype(rng.choice([np.float32, np.float64]))
        if rng.random() < 0.3:
            h[rng.random((ni, nj)) < 0.3] = 0.0
        if rng.random() < 0.3:
            h[rng.random((ni, nj)) < 0.3] = -0.0
        if rng.random() < 0.2:
            h[rng.random((ni, nj)) < 0.02] = np.nan
        cell = float(rng.choice([1.0, 2.0, 2.5]))
        o = (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)))
        db = SimpleNamespace(heights=h, origin_ne=o, cell_m=cell)
        k = int(rng.integers(1, 80))
        pts = np.column_stack(
            [o[0] + rng.uniform(-10, ni * cell + 10, k), o[1] + rng.uniform(-10, nj * cell + 10, k)]
        )
        radius = float(rng.uniform(0.1, 12.0))
        got = ap.footprint_heights(db, pts, radius)
        want = ap._footprint_heights_numpy(db, pts, radius)
        if got.tobytes() != want.tobytes():
            raise SystemExit(f"footprint_heights differs from numpy (grid {t})")


def per_call(fn, n: int = N_CALLS) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def forest(seed: int = 7):
    rng = np.random.default_rng(seed)
    trees = np.column_stack([rng.uniform(20, 300, 150), rng.uniform(-60, 60, 150)])
    radius = rng.uniform(2.0, 4.0, 150)
    top = rng.uniform(8.0, 15.0, 150)

    def h(n, e):
        n, e = np.asarray(n, dtype=float), np.asarray(e, dtype=float)
        out = 2.0 * np.sin(n / 40.0) * np.cos(e / 55.0)  # gentle relief
        for (tn, te), r, t in zip(trees, radius, top, strict=True):
            out = np.where((n - tn) ** 2 + (e - te) ** 2 <= r * r, out + t, out)
        return out

    return InertialDatabase(h, (0.0, 0.0), DatabaseParams())


def main() -> None:
    rng = np.random.default_rng(2024)
    seen = check_path_selection(rng)
    check_footprint(rng)
    print(
        f"kernels == numpy bit for bit: {N_CHECK_MAPS} range maps ({seen} turning candidates), "
        f"{N_CHECK_GRIDS} height grids"
    )
    db = forest()
    params = GuidanceParams()
    body = BodyShape((0.0, 0.0, -2.0), 6.7, 0.2, (4.5, 0.0, 0.0), (-9.0, 0.0, 0.0), 1.2, 2.0)
    compute_range_map(db, (0.0, 0.0), 0.0, params)  # compile / load the numba cache
    t0 = time.perf_counter()
    for k in range(N_CALLS):
        compute_range_map(db, (0.3 * k, 0.1 * k), 0.01 * k, params)
    t_map = (time.perf_counter() - t0) / N_CALLS
    g = Guidance(params, body, [(0.0, 0.0), (400.0, 0.0)], 7.7166, 3.048)
    g.update(np.array([0.0, 0.0, -5.0]), np.array([7.7, 0.0, 0.0]), 0.0, db)
    t0 = time.perf_counter()
    for k in range(N_CALLS):
        p = np.array([0.77 * k, 0.0, -5.0])
        g.update(p, np.array([7.7, 0.0, 0.0]), 0.0, db)
    t_upd = (time.perf_counter() - t0) / N_CALLS
    # The compiled parts against the numpy code they replaced, on one forest map.
    rmap = compute_range_map(db, (100.0, 0.0), 0.0, params)
    w = body.half_width_m + params.safety_margin_m
    parts = (
        ("turning_candidates", ps.turning_candidates, ps._turning_candidates_numpy,
         (rmap, (100.0, 0.0), 0.0, w + params.turning_point_margin_m, params, 0.0)),
        ("corridor_is_clear", ps.corridor_is_clear, ps._corridor_is_clear_numpy,
         (rmap, 0.1, 46.0, w)),
        ("corridor_free_length", ps.corridor_free_length, ps._corridor_free_length_numpy,
         (rmap, 0.1, w)),
    )  # fmt: skip
    s = np.arange(95) * 1.0
    pts = np.column_stack([100.0 + s, np.zeros_like(s)])
    parts += (
        ("footprint_heights (95 pts)", ap.footprint_heights, ap._footprint_heights_numpy,
         (db, pts, body.half_width_m + 1.0)),
    )  # fmt: skip
    for name, fast, ref, args in parts:
        fast(*args)
        t_fast, t_ref = per_call(lambda: fast(*args)), per_call(lambda: ref(*args))  # noqa: B023
        print(f"{name:<28} compiled {t_fast * 1e6:7.1f} us/call   numpy {t_ref * 1e6:7.1f} us/call")
    n_bins = int(round(360.0 / params.range_map_step_deg))
    print(f"range map ({n_bins} bins, {params.range_map_max_m:.0f} m): {t_map * 1e6:8.1f} us/call")
    print(f"Guidance.update (paper law, forest):      {t_upd * 1e6:8.1f} us/call")
    print(f"guidance share of one simulated second at {params.rate_hz:.0f} Hz: "
          f"{t_upd * params.rate_hz * 1e3:.2f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
