"""The paper's guidance law as a policy over noeflight/Noe-v0, against `noe fly` on the same
scenario: flies both and prints the largest distance between the two tracks at equal times.

    python examples/gym/paper_law_policy.py [SCENARIO]      # default fig7
"""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np

import noeflight.gym  # noqa: F401  (registers noeflight/Noe-v0)
from noeflight.gym import NoeEnvParams, PaperLawPolicy
from noeflight.scenario.load import load_scenario
from noeflight.sim.loop import fly


def fly_policy(name: str, exact_segment: bool = False):
    """One episode of the paper-law policy; returns the environment's FlightResult.
    ``exact_segment``: pass the paper's segment end too (``NoeEnv.step_command``)."""
    env = gym.make("noeflight/Noe-v0", scenarios=name, params=NoeEnvParams(reseed=False))
    policy = PaperLawPolicy(env)
    obs, info = env.reset(seed=0)
    total, steps, done = 0.0, 0, False
    while not done:
        if exact_segment:
            step = env.unwrapped.step_command(policy.command())
        else:
            step = env.step(policy(obs))
        obs, reward, terminated, truncated, info = step
        total += reward
        steps += 1
        done = terminated or truncated
    result = env.unwrapped.last_result
    env.close()
    print(f"policy: {info['outcome']} after {steps} steps, return {total:.1f}")
    return result


def track_difference(a, b) -> tuple[float, float]:
    """(largest horizontal distance, largest height difference) between two logs, at the
    times both have (the log rows are on the same 20 Hz ticks)."""
    ta, tb = a.column("t_s"), b.column("t_s")
    common, ia, ib = np.intersect1d(np.round(ta, 6), np.round(tb, 6), return_indices=True)
    dn = a.column("north_m")[ia] - b.column("north_m")[ib]
    de = a.column("east_m")[ia] - b.column("east_m")[ib]
    dh = a.column("h_m")[ia] - b.column("h_m")[ib]
    return float(np.max(np.hypot(dn, de))), float(np.max(np.abs(dh)))


def main(name: str = "fig7") -> None:
    ref = fly(load_scenario(name))
    print(f"noe fly: {ref.summary['outcome']} after {ref.summary['flight_time_s']:.2f} s")
    for exact in (False, True):
        env_result = fly_policy(name, exact_segment=exact)
        how = "with the paper's segment end" if exact else "the Box action alone"
        horizontal, vertical = track_difference(env_result, ref)
        same = ref.log.column("north_m").equals(env_result.log.column("north_m"))
        print(
            f"policy ({how}): {env_result.summary['outcome']} after "
            f"{env_result.summary['flight_time_s']:.2f} s; largest track difference "
            f"{horizontal:.3g} m horizontal, {vertical:.3g} m in height"
            + ("; north column bit-identical" if same else "")
        )


if __name__ == "__main__":
    main(*sys.argv[1:2])
