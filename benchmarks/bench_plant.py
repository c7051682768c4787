"""Plant speed: microseconds per 100 Hz RK4 step, and sim seconds per wall second (one core).

Run: ``.venv/bin/python benchmarks/bench_plant.py`` (or ``python -m benchmarks plant``).
Three figures: the compiled step called from Python one step at a time (how the closed loop
calls it, through ``Helicopter.step``), the bare compiled step (``rk4_step_compiled``), and a
compiled loop of steps (the floor: no Python call per step).
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from noeflight.units import KT_TO_MPS  # noqa: E402
from noeflight.vehicle.model import (  # noqa: E402
    BASE_DT_S,
    Helicopter,
    rk4_step_compiled,
    rk4_steps_compiled,
)
from noeflight.vehicle.params import generic_helicopter, pack  # noqa: E402
from noeflight.vehicle.trim import trim  # noqa: E402

N_STEPS = 20000  # 200 s of flight
REPEATS = 5  # best of


def _best(fn) -> float:
    best = float("inf")
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    params = generic_helicopter()
    tr = trim(params, 15.0 * KT_TO_MPS)
    stick = tr.stick + np.array([0.02, -0.01, 0.01, 0.01])  # off trim: a manoeuvring flight
    P = pack(params)
    heli = Helicopter(params)

    def helicopter_step():
        heli.reset(tr.x)
        for _ in range(N_STEPS):
            heli.step(stick, BASE_DT_S)

    def bare_step():
        x = tr.x.copy()
        for _ in range(N_STEPS):
            x = rk4_step_compiled(x, stick, P, BASE_DT_S)

    def compiled_loop():
        rk4_steps_compiled(tr.x.copy(), stick, P, BASE_DT_S, N_STEPS)

    # warm up (numba compile or cache load)
    rk4_step_compiled(tr.x.copy(), stick, P, BASE_DT_S)
    rk4_steps_compiled(tr.x.copy(), stick, P, BASE_DT_S, 2)
    sim_s = N_STEPS * BASE_DT_S
    for name, fn in (
        ("Helicopter.step", helicopter_step),
        ("rk4_step_compiled", bare_step),
        ("rk4_steps_compiled loop", compiled_loop),
    ):
        t = _best(fn)
        print(f"{name:26s} {t / N_STEPS * 1e6:7.2f} us/step   {sim_s / t:9.0f} x real time")


if __name__ == "__main__":
    main()
