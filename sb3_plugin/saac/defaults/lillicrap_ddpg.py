"""Lillicrap et al. 2016's DDPG settings, the paper's DDPG baseline: ``saac.DDPG(...,
defaults="lillicrap")`` and ``saac.bench``'s ``ddpg`` presets read them from here.

Source: Lillicrap et al., "Continuous control with deep reinforcement learning", ICLR 2016, section 7.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from saac.defaults.base import Hyperparams


@dataclass(frozen=True)
class DDPGHyperparams(Hyperparams):
    """DDPG as Lillicrap et al. 2016 ran it on low-dimensional inputs (their section 7), which the
    paper's DDPG baseline "follows exactly" (section 4.2): ``saac.DDPG(..., defaults="lillicrap")``
    and ``saac.bench``'s ``ddpg`` preset read them from here.

    Adam with ``actor_learning_rate`` / ``critic_learning_rate``, soft target updates ``tau``,
    minibatch ``batch_size``, replay ``buffer_size``, discount ``gamma``; hidden layers
    ``net_arch`` in actor and critic, the action entering the critic at hidden layer
    ``critic_action_layer`` (1: after the first, "actions were not included until the 2nd
    hidden layer of Q"); L2 weight decay ``critic_weight_decay`` on the critic's weights;
    the final layers' weights and biases drawn from U(-``final_layer_init``, +``final_layer_init``);
    Ornstein-Uhlenbeck exploration with ``ou_theta`` and ``ou_sigma``. Lillicrap gives no time
    step: ``ou_dt`` = 1 is ours (``theta`` per env step, rllab's ``OUStrategy``): the noise reaches
    its stationary std (0.38) within ~10 steps of an episode start and decorrelates over ~7 steps
    (0.14 s of BipedalWalker at 50 fps, the "momentum" time scale Lillicrap motivates OU with);
    SB3's and OpenAI Baselines' dt = 1e-2 decorrelates over ~700 steps and starts each episode
    near 0 (std 0.2 after 100 steps). Not reproduced: Lillicrap's batch normalisation.
    """

    actor_learning_rate: float = 1e-4
    critic_learning_rate: float = 1e-3
    tau: float = 1e-3
    batch_size: int = 64
    buffer_size: int = 1_000_000
    gamma: float = 0.99
    net_arch: tuple[int, ...] = (400, 300)
    critic_action_layer: int = 1
    critic_weight_decay: float = 1e-2
    final_layer_init: float = 3e-3
    ou_theta: float = 0.15
    ou_sigma: float = 0.2
    ou_dt: float = 1.0

    def algorithm_kwargs(self) -> dict[str, Any]:
        return dict(
            learning_rate=self.actor_learning_rate, critic_learning_rate=self.critic_learning_rate, tau=self.tau,
            batch_size=self.batch_size, buffer_size=self.buffer_size, gamma=self.gamma,
        )  # fmt: skip

    def policy_kwargs(self) -> dict[str, Any]:
        return dict(
            critic_action_layer=self.critic_action_layer, critic_weight_decay=self.critic_weight_decay,
            final_layer_init=self.final_layer_init,
        )  # fmt: skip


LILLICRAP_DDPG = DDPGHyperparams()
"""Lillicrap et al.'s DDPG settings (the paper's "[20]")."""
DDPG_DEFAULTS = ("sb3", "lillicrap")
"""``saac.DDPG``'s ``defaults``: SB3's DDPG defaults, or :data:`LILLICRAP_DDPG`."""

__all__ = ["DDPG_DEFAULTS", "LILLICRAP_DDPG", "DDPGHyperparams"]
