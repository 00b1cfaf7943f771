"""Feature extractors: the paper's conv trunk for 3x80x80 frames (section 5.2)."""

from __future__ import annotations

from typing import cast

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

PAPER_FRAME_SHAPE = (3, 80, 80)


class PaperConvTrunk(BaseFeaturesExtractor):
    """The A3C-LSTM conv trunk of the paper's code (leaky ReLU after each layer), 3x80x80 -> 1024:
    5x5/1 (32), 3x3/2 (32), 5x5/1 (32), 3x3/2 (32), 3x3/1 (64), 3x3/2 (64), 3x3/1 no pad (64),
    3x3/2 (64) -> 64x4x4. Observations are used as given (saac's envs already normalise them)."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 1024) -> None:
        if tuple(observation_space.shape) != PAPER_FRAME_SHAPE:
            raise ValueError(
                f"observation_space must have shape {PAPER_FRAME_SHAPE} for PaperConvTrunk, got {observation_space.shape}"
            )
        super().__init__(observation_space, features_dim)
        layers: list[nn.Module] = []
        spec = [(3, 32, 5, 1, 2), (32, 32, 3, 2, 1), (32, 32, 5, 1, 2), (32, 32, 3, 2, 1),
                (32, 64, 3, 1, 1), (64, 64, 3, 2, 1), (64, 64, 3, 1, 0), (64, 64, 3, 2, 1)]  # fmt: skip
        for c_in, c_out, k, s, p in spec:
            conv = nn.Conv2d(c_in, c_out, k, stride=s, padding=p)
            nn.init.xavier_uniform_(conv.weight)  # the paper code's Glorot init, zero bias
            nn.init.zeros_(cast(torch.Tensor, conv.bias))  # Conv2d has a bias unless bias=False
            layers += [conv, nn.LeakyReLU()]
        self.cnn = nn.Sequential(*layers, nn.Flatten())
        if features_dim != 1024:
            raise ValueError(f"features_dim of PaperConvTrunk is 1024 (64x4x4), got {features_dim}")

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return self.cnn(observations.float())
