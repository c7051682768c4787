"""A random policy over noeflight/Noe-v0: a few episodes of uniformly drawn commands, with the
reward's named terms summed per episode.

    python examples/gym/random_policy.py [SCENARIO] [EPISODES]     # default fig7, 2
"""

from __future__ import annotations

import sys

import gymnasium as gym

import noeflight.gym  # noqa: F401  (registers noeflight/Noe-v0)
from noeflight.gym import NoeEnvParams, RewardWeights, SensorMode


def main(name: str = "fig7", episodes: str = "2") -> None:
    # the true map instead of the range sensor: the fast mode for training (docs/gym.md)
    env = gym.make(
        "noeflight/Noe-v0", scenarios=name, params=NoeEnvParams(sensor=SensorMode.TRUE_MAP)
    )
    env.action_space.seed(0)
    for episode in range(int(episodes)):
        obs, info = env.reset(seed=episode)
        seed = info["seed"]
        sums = dict.fromkeys(RewardWeights.names(), 0.0)
        total, steps, done = 0.0, 0, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            for k, v in info["reward_terms"].items():
                sums[k] += v
            total += reward
            steps += 1
            done = terminated or truncated
        terms = ", ".join(f"{k} {v:.1f}" for k, v in sums.items())
        print(f"episode {episode} (scenario seed {seed}): {info['outcome']} "
              f"after {steps} steps, return {total:.1f} ({terms})")  # fmt: skip
    env.close()


if __name__ == "__main__":
    main(*sys.argv[1:3])
