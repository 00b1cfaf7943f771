"""MinAtar's DQN settings: ``saac.DQN(..., defaults="minatar")``, ``saac.QRDQN(...,
defaults="minatar")`` and ``saac.bench``'s ``dqn`` preset read them from here.

Source: Young & Tian 2019, MinAtar 1.0.15's ``examples/dqn.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from saac.defaults.base import Hyperparams


@dataclass(frozen=True)
class MinAtarDQNHyperparams(Hyperparams):
    """DQN as MinAtar's reference agent trains it (``examples/dqn.py`` of MinAtar 1.0.15).

    Centered RMSprop with ``learning_rate`` (its ``STEP_SIZE``), ``rmsprop_alpha`` (squared-gradient
    momentum), ``rmsprop_momentum`` (gradient momentum) and ``rmsprop_eps`` (minimum squared
    gradient, added outside the square root as torch does); the Huber loss (SB3's DQN already);
    no gradient clipping (``max_grad_norm`` infinite); replay of ``buffer_size`` transitions,
    minibatches of ``batch_size``, ``gradient_steps`` updates every ``train_freq`` frames; the
    target network copied every ``target_update_interval`` frames; ``learning_starts`` frames of
    uniformly random actions first, then epsilon-greedy with epsilon annealed linearly from
    ``exploration_initial_eps`` to ``exploration_final_eps`` over ``exploration_steps`` frames
    (counted from the end of the random phase) and constant after; discount ``gamma``; its
    network: ``conv_filters`` 3x3 filters and a ``hidden`` layer (``saac.MinAtarConvTrunk`` and
    ``net_arch=[128]``); ``frames`` per run (its ``NUM_FRAMES``). MinAtar acts on the full set
    of 6 actions (``Environment(game)``'s default); saac's ``saac/MinAtar-<Game>-v0`` ids have
    each game's minimal set (MinAtar's ``-v1``).
    """

    learning_rate: float = 2.5e-4
    rmsprop_alpha: float = 0.95
    rmsprop_momentum: float = 0.95
    rmsprop_eps: float = 0.01
    buffer_size: int = 100_000
    batch_size: int = 32
    train_freq: int = 1
    gradient_steps: int = 1
    target_update_interval: int = 1_000
    learning_starts: int = 5_000
    exploration_initial_eps: float = 1.0
    exploration_final_eps: float = 0.1
    exploration_steps: int = 100_000
    gamma: float = 0.99
    max_grad_norm: float = math.inf
    conv_filters: int = 16
    hidden: int = 128
    frames: int = 5_000_000

    def optimizer_kwargs(self) -> dict[str, Any]:
        """The keywords of ``torch.optim.RMSprop`` besides the learning rate."""
        return dict(alpha=self.rmsprop_alpha, momentum=self.rmsprop_momentum, eps=self.rmsprop_eps, centered=True)

    def optimizer(self) -> tuple[type, dict[str, Any]]:
        """saac's ``RMSprop`` (torch's, centered; fused where it can) and :meth:`optimizer_kwargs`."""
        from saac import optim

        return optim.RMSprop, self.optimizer_kwargs()

    def algorithm_kwargs(self) -> dict[str, Any]:
        """Everything but epsilon's schedule (which only epsilon-greedy variants take) and the
        optimizer (``saac.DQN`` adds centered RMSprop unless another optimizer is given)."""
        return dqn_algorithm_kwargs(self)


def dqn_algorithm_kwargs(c: Any) -> dict[str, Any]:
    """A MinAtar DQN settings set's keywords of ``saac.DQN`` (every set has these fields)."""
    names = ("learning_rate", "buffer_size", "batch_size", "learning_starts", "train_freq", "gradient_steps",
             "target_update_interval", "gamma", "max_grad_norm")  # fmt: skip
    return {n: getattr(c, n) for n in names}


MINATAR_DQN = MinAtarDQNHyperparams()
"""MinAtar's DQN settings."""
DQN_DEFAULTS = ("sb3", "minatar", "revisiting_rainbow")
"""``saac.DQN``'s and ``saac.QRDQN``'s ``defaults``: SB3's (sb3-contrib's) defaults, :data:`MINATAR_DQN`,
or Revisiting Rainbow's MinAtar settings (``saac.defaults.revisiting_rainbow_dqn``)."""

__all__ = ["DQN_DEFAULTS", "MINATAR_DQN", "MinAtarDQNHyperparams", "dqn_algorithm_kwargs"]
