"""Revisiting Rainbow's DQN settings for MinAtar: ``saac.DQN(..., defaults="revisiting_rainbow")``,
``saac.QRDQN(..., defaults="revisiting_rainbow")`` and ``saac.bench``'s ``dqn-minatar5`` preset read
them from here.

Source: Obando-Ceron & Castro 2021, "Revisiting Rainbow: Promoting more insightful and inclusive
deep reinforcement learning research" (ICML), their repository's ``Configs/dqn_<game>.gin`` for
the five MinAtar games (the same values in all five) and the defaults of Dopamine's
``JaxDQNAgent`` that those files do not override (the epsilon schedule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from saac.defaults.base import Hyperparams
from saac.defaults.minatar_dqn import dqn_algorithm_kwargs


@dataclass(frozen=True)
class RevisitingRainbowDQNHyperparams(Hyperparams):
    """DQN as Revisiting Rainbow trained it on MinAtar: an update every ``train_freq`` (their
    ``update_period``) frames, a quarter of MinAtar's own rate, with Adam (``learning_rate``,
    ``adam_eps``); the Huber loss, no gradient clipping; replay of ``buffer_size`` transitions,
    minibatches of ``batch_size``; the target network copied every ``target_update_interval``
    frames (``target_update_period``); ``learning_starts`` frames before training
    (``min_replay_history``: epsilon is 1 there, the random phase of saac's DQN); epsilon annealed
    linearly from ``exploration_initial_eps`` to ``exploration_final_eps`` (Dopamine's
    ``epsilon_train``) over ``exploration_steps`` frames after them (``epsilon_decay_period``);
    discount ``gamma``; ``frames`` per run (10 iterations of 1M steps). Their network is one
    16-filter 3x3 convolution and the Q head (``hidden_layer = 0``); saac keeps MinAtar's
    ``conv_filters`` conv and ``hidden`` layer for every model (SA-DQN's SA layer is that layer),
    and torch's layer init where they use Xavier-uniform.
    """

    learning_rate: float = 2.5e-4
    adam_eps: float = 3.125e-4
    buffer_size: int = 100_000
    batch_size: int = 32
    train_freq: int = 4
    gradient_steps: int = 1
    target_update_interval: int = 1_000
    learning_starts: int = 1_000
    exploration_initial_eps: float = 1.0
    exploration_final_eps: float = 0.01
    exploration_steps: int = 250_000
    gamma: float = 0.99
    max_grad_norm: float = math.inf
    conv_filters: int = 16
    hidden: int = 128
    frames: int = 10_000_000

    def optimizer(self) -> tuple[type, dict[str, Any]]:
        """``torch.optim.Adam`` and its keywords besides the learning rate."""
        import torch

        return torch.optim.Adam, dict(eps=self.adam_eps)

    def algorithm_kwargs(self) -> dict[str, Any]:
        """Everything but epsilon's schedule (which only epsilon-greedy variants take) and the
        optimizer (``saac.DQN`` adds Adam unless another optimizer is given)."""
        return dqn_algorithm_kwargs(self)


REVISITING_RAINBOW_DQN = RevisitingRainbowDQNHyperparams()
"""Revisiting Rainbow's DQN settings for MinAtar."""

__all__ = ["REVISITING_RAINBOW_DQN", "RevisitingRainbowDQNHyperparams"]
