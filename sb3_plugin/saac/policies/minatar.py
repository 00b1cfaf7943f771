"""MinAtar's reference network as a features extractor (Young & Tian 2019, section 4)."""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from saac import validation

MINATAR_GRID = 10


def is_minatar_frame(observation_space: gym.Space) -> bool:
    """Whether ``observation_space`` holds MinAtar frames, ``(C, 10, 10)``."""
    shape = tuple(getattr(observation_space, "shape", None) or ())
    return len(shape) == 3 and shape[1:] == (MINATAR_GRID, MINATAR_GRID)


def minatar_shape(observation_space: gym.Space, trunk: str) -> tuple[int, ...]:
    """The ``(C, 10, 10)`` shape of ``observation_space``, or a ValueError naming ``trunk``."""
    shape = tuple(getattr(observation_space, "shape", None) or ())
    if not is_minatar_frame(observation_space):
        raise ValueError(f"observation_space must have shape (C, {MINATAR_GRID}, {MINATAR_GRID}) for {trunk}, got {shape}")
    return shape


class MinAtarTrunk(BaseFeaturesExtractor):
    """MinAtar's network before its heads: one 16-filter 3x3 conv (stride 1, no padding) and a
    ReLU on the ``(C, 10, 10)`` frame, flattened (16x8x8 = 1024), then a 128-wide layer and a ReLU.

    For the A3C family the LSTM reads its output: ``policy_kwargs={"features_extractor_class":
    MinAtarTrunk}`` (the policy then adds no MLP layers of its own)."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 128, filters: int = 16) -> None:
        shape = minatar_shape(observation_space, "MinAtarTrunk")
        validation.integer("features_dim", features_dim, low=1)
        validation.integer("filters", filters, low=1)
        super().__init__(observation_space, features_dim)
        side = MINATAR_GRID - 2
        self.cnn = nn.Sequential(nn.Conv2d(shape[0], filters, 3, stride=1), nn.ReLU(), nn.Flatten())
        self.linear = nn.Sequential(nn.Linear(filters * side * side, features_dim), nn.ReLU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.linear(self.cnn(observations.float()))


class MinAtarConvTrunk(BaseFeaturesExtractor):
    """MinAtar's convolution alone: one 16-filter 3x3 conv (stride 1, no padding) and a ReLU on the
    ``(C, 10, 10)`` frame, flattened (16x8x8 = 1024 features).

    For heads that bring MinAtar's 128-wide hidden layer themselves: the DQN family puts its SA
    layer or its noisy layer there (MinAtar's ``QNetwork``: conv, a 128 layer, the output)."""

    def __init__(self, observation_space: gym.spaces.Box, filters: int = 16) -> None:
        shape = minatar_shape(observation_space, "MinAtarConvTrunk")
        validation.integer("filters", filters, low=1)
        side = MINATAR_GRID - 2
        super().__init__(observation_space, filters * side * side)
        self.cnn = nn.Sequential(nn.Conv2d(shape[0], filters, 3, stride=1), nn.ReLU(), nn.Flatten())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.cnn(observations.float())


__all__ = ["MinAtarConvTrunk", "MinAtarTrunk", "is_minatar_frame"]
