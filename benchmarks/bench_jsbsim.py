"""JSBSim plant speed: raw JSBSim steps per second, the adapter's 100 Hz tick, the start-up
(spin-up and trim), the identification, and the closed loop's real-time factor on JSBSim.

Run: ``.venv/bin/python benchmarks/bench_jsbsim.py`` (or ``python -m benchmarks jsbsim``).
Figures (one core):
- ``FGFDMExec.run``: JSBSim's own step at 200 Hz (no property I/O), steps per second;
- ``JSBSimPlant.step``: one 100 Hz tick (commands written, the ground written before each
  of its two JSBSim steps, the state read back), microseconds and x real time;
- start: a new plant spun up and trimmed at 15 kt (what ``prepare`` pays per flight);
- identification from scratch (what the cache saves);
- fig6 flown on JSBSim: the loop's real-time factor, and the plant's share of the wall time.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from noeflight.scenario.load import load_scenario  # noqa: E402
from noeflight.sim.loop import fly  # noqa: E402
from noeflight.units import KT_TO_MPS  # noqa: E402
from noeflight.vehicle import identify  # noqa: E402
from noeflight.vehicle.jsbsim_plant import JSBSIM_DT_S  # noqa: E402

N_TICKS = 2000  # 20 s of flight


def _flat(n, e):
    return np.zeros_like(np.asarray(n, dtype=float))


def main() -> None:
    ident = identify.identification()  # cached after the first run
    t0 = time.perf_counter()
    plant = identify.jsbsim_plant(ident=ident, ground_height=_flat)
    x0 = identify.start(plant, 15.0 * KT_TO_MPS, 0.0, (0.0, 0.0, -20.0))
    t_start = time.perf_counter() - t0
    stick = x0[16:20].copy()
    # raw JSBSim
    f = plant._fdm
    t0 = time.perf_counter()
    for _ in range(2 * N_TICKS):
        f.run()
    t_raw = time.perf_counter() - t0
    print(f"FGFDMExec.run (200 Hz)      {2 * N_TICKS / t_raw:9.0f} steps/s "
          f"  {2 * N_TICKS * JSBSIM_DT_S / t_raw:7.0f} x real time")  # fmt: skip
    plant.reset(x0)
    t0 = time.perf_counter()
    for _ in range(N_TICKS):
        plant.step(stick, 0.01)
    t_tick = time.perf_counter() - t0
    print(f"JSBSimPlant.step (100 Hz)   {t_tick / N_TICKS * 1e6:9.1f} us/tick "
          f"  {N_TICKS * 0.01 / t_tick:7.0f} x real time")  # fmt: skip
    print(f"start (spin-up 8 s, trim)   {t_start:9.2f} s")
    t0 = time.perf_counter()
    identify.run_identification()
    print(f"identification from scratch {time.perf_counter() - t0:9.2f} s")
    r = fly(load_scenario("fig6", [("vehicle.model", "jsbsim")]))
    s = r.summary
    print(
        f"fig6 on JSBSim: {s['outcome']} after {s['flight_time_s']:.1f} s, "
        f"{s['realtime_factor']:.1f} x real time, plant {s['timing_s']['plant']:.2f} s of "
        f"{s['wall_time_s']:.1f} s wall, setup {s['timing_s']['setup']:.2f} s"
    )


if __name__ == "__main__":
    main()
