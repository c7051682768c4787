"""Steps per second of the gym environment against `noe fly`'s loop on the same scenario.

One environment step is one guidance cycle (0.1 s of flight), so `noe fly`'s loop is
counted in guidance cycles per wall second of the loop (setup excluded, as the environment's
reset is). Flown in one run, one after the other, on fig7 (57 s, 570 cycles):

- ``noe fly``: ``sim.loop.fly`` (the loop alone: ``wall_time_s - timing_s["setup"]``);
- env, range sensor, a fixed action (along the reference bearing at the nominal speed): the
  environment's own cost (observation, reward) over the loop, no policy;
- env, range sensor, the paper-law policy (``PaperLawPolicy``, its segment end passed: the
  very flight of `noe fly`, checked), so the policy's guidance cycle is in the time too;
- the same two with ``sensor = "true-map"`` (no ray casting).

A warm-up flight first, so that no configuration pays numba's compilation.

Run: .venv/bin/python benchmarks/bench_gym.py [SCENARIO]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from noeflight.gym import NoeEnv, NoeEnvParams, PaperLawPolicy, SensorMode
from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly


def run_env(name: str, sensor: SensorMode, policy: str) -> dict:
    env = NoeEnv(name, NoeEnvParams(reseed=False, sensor=sensor))
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=0)
    t_reset = time.perf_counter() - t0
    paper = PaperLawPolicy(env) if policy == "paper" else None
    fixed = np.array([0.0, env.setup.scenario.flight.speed_mps, 0.0])
    steps = 0
    t0 = time.perf_counter()
    while True:
        if paper is not None:
            out = env.step_command(paper.command())
        else:
            out = env.step(fixed)
        steps += 1
        if out[2] or out[3]:
            break
    wall = time.perf_counter() - t0
    result = env.last_result
    env.close()
    return {"steps": steps, "wall": wall, "reset": t_reset, "result": result}


def main(name: str = "fig7") -> None:
    fly(load_scenario(name))  # warm-up: numba's compiled kernels loaded (or compiled) first
    ref = fly(load_scenario(name))
    loop_wall = ref.summary["wall_time_s"] - ref.summary["timing_s"]["setup"]
    cycles = int(round(ref.summary["flight_time_s"] * 10.0))
    fly_rate = cycles / loop_wall
    print(f"{name}: {ref.summary['outcome']} after {ref.summary['flight_time_s']:.2f} s")
    print(f"noe fly loop: {cycles} guidance cycles in {loop_wall:.2f} s = {fly_rate:.0f} /s "
          f"(setup {ref.summary['timing_s']['setup']:.2f} s)")  # fmt: skip
    for sensor in (SensorMode.RANGE, SensorMode.TRUE_MAP):
        for policy in ("fixed", "paper"):
            r = run_env(name, sensor, policy)
            rate = r["steps"] / r["wall"]
            note = ""
            if policy == "paper" and sensor is SensorMode.RANGE:
                same = r["result"].column("north_m").tobytes() == ref.column("north_m").tobytes()
                note = "; the same flight as noe fly" if same else "; NOT the same flight"
            print(
                f"env {sensor.value:>8}, {policy:>5} action: {r['steps']} steps in "
                f"{r['wall']:.2f} s = {rate:.0f} steps/s = {rate / fly_rate:.2f} x noe fly "
                f"(reset {r['reset']:.2f} s; {r['result'].summary['outcome']}{note})"
            )


if __name__ == "__main__":
    main(*sys.argv[1:2])
