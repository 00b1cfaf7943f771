"""BipedalWalker-v3 for the paper's DDPG experiments (section 5.3), as Gymnasium builds it."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium.envs.box2d.bipedal_walker import BipedalWalker

from saac import validation


def make_bipedal_walker(hardcore: bool = False, **kwargs: Any) -> gym.Env:
    """``BipedalWalker-v3`` (``hardcore`` passes through), rewards as Python floats so that
    SB3's ``check_env`` accepts it (the Box2D env returns numpy scalars)."""
    env = BipedalWalker(hardcore=validation.boolean("hardcore", hardcore), **kwargs)
    return gym.wrappers.TransformReward(env, float)
