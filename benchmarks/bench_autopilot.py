"""Autopilot + plant speed (one core): run as ``.venv/bin/python benchmarks/bench_autopilot.py``.

Prints
- the cost of one 100 Hz step of the closed loop autopilot + plant (us), split into the
  fast loop, the slow loop + force inverse (run at 20 Hz: reported per call), and the RK4
  plant step;
- the open-air demonstration flight (sim.openair.fly_demo, logging included): simulated
  seconds per wall second. Target: >= 300x real time.
"""

from __future__ import annotations

import time

import numpy as np

from noeflight.control.autopilot import Autopilot
from noeflight.control.command import PathCommand
from noeflight.control.params import AutopilotParams
from noeflight.rates import SimParams
from noeflight.sim.openair import DEMO_DURATION_S, fly_demo, hover_state
from noeflight.vehicle.model import Helicopter
from noeflight.vehicle.params import generic_helicopter

REPEATS = 5


def _best(fn, n):
    best = np.inf
    for _ in range(REPEATS):
        t = time.perf_counter()
        fn(n)
        best = min(best, (time.perf_counter() - t) / n)
    return best


def main() -> None:
    x0 = hover_state((0.0, 0.0, -10.0), 0.0)
    heli = Helicopter()
    heli.reset(x0)
    ap = Autopilot(AutopilotParams(), generic_helicopter(), base_rate_hz=SimParams.base_rate_hz)
    ap.reset(x0)
    cmd = PathCommand(end_ne=(100.0, 20.0), speed_mps=7.7, gamma_rad=0.02, r_zd_m=-12.0)
    # warm up (numba compiles or loads its cache)
    fly_demo()
    x = heli.x
    ap.slow_update(x, cmd)
    stick = ap.fast_update(x)
    heli.step(stick)

    def fast(n):
        for _ in range(n):
            ap.fast_update(x)

    def slow(n):
        for _ in range(n):
            ap.slow_update(x, cmd)

    def plant(n):
        h = Helicopter()
        h.reset(x0)
        for _ in range(n):
            h.step(stick)

    def loop(n):
        h = Helicopter()
        h.reset(x0)
        a = Autopilot(ap.params, ap.vehicle, base_rate_hz=SimParams.base_rate_hz)
        a.reset(x0)
        xx = h.x
        for k in range(n):
            xx = h.step(a.update(k, xx, cmd))

    t_fast = _best(fast, 2000)
    t_slow = _best(slow, 1000)
    t_plant = _best(plant, 2000)
    t_loop = _best(loop, 2000)
    print(f"fast loop (100 Hz)            {t_fast * 1e6:8.1f} us per call")
    print(f"slow loop + force inverse     {t_slow * 1e6:8.1f} us per call (20 Hz)")
    print(f"plant RK4 step (100 Hz)       {t_plant * 1e6:8.1f} us per call")
    print(f"autopilot + plant, one step   {t_loop * 1e6:8.1f} us per 10 ms step (mean)")
    print(f"  -> closed loop              {0.01 / t_loop:8.0f} x real time")
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        fly_demo()
        best = min(best, time.perf_counter() - t)
    print(
        f"open-air demo flight          {DEMO_DURATION_S / best:8.0f} x real time "
        f"({DEMO_DURATION_S:.0f} s simulated in {best:.3f} s, with logging)"
    )


if __name__ == "__main__":
    main()
