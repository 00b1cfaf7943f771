"""ACER's common settings, ``saac.ACER``'s signature.

Source: Wang et al. 2017, "Sample Efficient Actor-Critic with Experience Replay", and its public
reimplementations' common defaults.
"""

from __future__ import annotations

from dataclasses import dataclass

from saac.defaults.base import Hyperparams


@dataclass(frozen=True)
class ACERHyperparams(Hyperparams):
    """ACER's common defaults (Wang et al. 2017 and its public reimplementations), ``saac.ACER``'s
    signature: segments of ``n_steps``; ``replay_ratio`` replayed updates per on-policy one
    (Poisson); replay from ``replay_start`` stored transitions; truncation ``c``; trust region
    ``delta`` against the average network, ``theta_a <- alpha theta_a + (1 - alpha) theta``;
    loss ``policy + q_coef Q - ent_coef H``; RMSprop (the policy's) with ``learning_rate``,
    gradient norm clipped to ``max_grad_norm``."""

    learning_rate: float = 7e-4
    n_steps: int = 20
    gamma: float = 0.99
    replay_ratio: float = 4.0
    replay_start: int = 1_000
    buffer_size: int = 50_000
    c: float = 10.0
    delta: float = 1.0
    alpha: float = 0.99
    q_coef: float = 0.5
    ent_coef: float = 0.01
    max_grad_norm: float = 10.0


ACER_DEFAULTS = ACERHyperparams()
"""The defaults of ``saac.ACER``."""

__all__ = ["ACER_DEFAULTS", "ACERHyperparams"]
