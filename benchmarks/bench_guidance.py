"""Guidance cycle cost (10 Hz): the 2D range map and a whole Guidance.update.

Plain script: prints microseconds per call. A forest of random trees (the Fig. 6 kind) in a
real InertialDatabase, the helicopter flying through it.
"""

from __future__ import annotations

import time

import numpy as np

from noeflight.guidance import Guidance, GuidanceParams
from noeflight.guidance.range_map import compute_range_map
from noeflight.sensing.database import InertialDatabase
from noeflight.vehicle.geometry import BodyShape

N_CALLS = 200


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

    return InertialDatabase(h, (0.0, 0.0))


def main() -> None:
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
    n_bins = int(round(360.0 / params.range_map_step_deg))
    print(f"range map ({n_bins} bins, {params.range_map_max_m:.0f} m): {t_map * 1e6:8.1f} us/call")
    print(f"Guidance.update (paper law, forest):      {t_upd * 1e6:8.1f} us/call")
    print(f"guidance share of one simulated second at {params.rate_hz:.0f} Hz: "
          f"{t_upd * params.rate_hz * 1e3:.2f} ms")  # fmt: skip


if __name__ == "__main__":
    main()
