"""Gymnasium environment ``noeflight/Noe-v0`` (the optional extra ``noeflight[gym]``).

    import gymnasium as gym
    import noeflight.gym  # registers noeflight/Noe-v0
    env = gym.make("noeflight/Noe-v0", scenarios="fig7")

(or ``gym.make("noeflight.gym:noeflight/Noe-v0", ...)``, which imports this module itself).
docs/gym.md: action, observation, reward, episodes, speed.
"""

from __future__ import annotations

try:
    import gymnasium
except ModuleNotFoundError as exc:  # pragma: no cover - the extra is not installed
    raise ModuleNotFoundError(
        "noeflight.gym needs gymnasium: pip install 'noeflight[gym]'", name=exc.name
    ) from None

from noeflight.gym.env import NoeEnv, load_sources
from noeflight.gym.law import CommandLaw, GuidanceCommand
from noeflight.gym.params import NoeEnvParams, RewardWeights, SensorMode
from noeflight.gym.policy import PaperLawPolicy

ENV_ID = "noeflight/Noe-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="noeflight.gym.env:NoeEnv")

__all__ = [
    "ENV_ID",
    "CommandLaw",
    "GuidanceCommand",
    "NoeEnv",
    "NoeEnvParams",
    "PaperLawPolicy",
    "RewardWeights",
    "SensorMode",
    "load_sources",
]
