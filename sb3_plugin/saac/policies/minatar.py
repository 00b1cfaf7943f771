"""MinAtar's reference network as a features extractor (Young & Tian 2019, section 4)."""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from saac import validation

MINATAR_GRID = 10


class MinAtarTrunk(BaseFeaturesExtractor):
    """MinAtar's network before its heads: one 16-filter 3x3 conv (stride 1, no padding) and a
    ReLU on the ``(C, 10, 10)`` frame, flattened (16x8x8 = 1024), then a 128-wide layer and a ReLU.

    For the A3C family the LSTM reads its output: ``policy_kwargs={"features_extractor_class":
    MinAtarTrunk}`` (the policy then adds no MLP layers of its own)."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 128, filters: int = 16) -> None:
        shape = tuple(observation_space.shape or ())
        if len(shape) != 3 or shape[1:] != (MINATAR_GRID, MINATAR_GRID):
            raise ValueError(
                f"observation_space must have shape (C, {MINATAR_GRID}, {MINATAR_GRID}) for MinAtarTrunk, got {shape}"
            )
        validation.integer("features_dim", features_dim, low=1)
        validation.integer("filters", filters, low=1)
        super().__init__(observation_space, features_dim)
        side = MINATAR_GRID - 2
        self.cnn = nn.Sequential(nn.Conv2d(shape[0], filters, 3, stride=1), nn.ReLU(), nn.Flatten())
        self.linear = nn.Sequential(nn.Linear(filters * side * side, features_dim), nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.linear(self.cnn(observations.float()))


__all__ = ["MinAtarTrunk"]
