"""The paper's hyperparameters, in one place: ``RecurrentA2C``'s signature, the recurrent policy's
defaults and ``saac.bench``'s ``paper`` preset all read them from here.

Source: the paper's public A3C-LSTM code (section 5.2 gives the protocol, not every number).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any


@dataclass(frozen=True)
class Hyperparams:
    """A frozen table of settings (the families' defaults subclass it): :meth:`as_dict` gives them
    as the keyword arguments of the algorithm or preset that takes them."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class A3CHyperparams(Hyperparams):
    """Synchronous batched A3C-LSTM training as the paper's code runs it (section 3, 5.2).

    ``n_envs`` parallel envs x ``n_steps`` (t_max) per update, ``updates`` updates; Adam with
    ``learning_rate`` and a large ``adam_eps`` (the loss is summed over the envs); discount
    ``gamma``, GAE ``gae_lambda`` (tau); loss ``(policy + vf_coef value) / T`` with entropy weight
    ``ent_coef``; gradient-norm clip ``max_grad_norm``; Atari rewards clipped to
    ``clip_reward``; LSTMCell of ``lstm_hidden_size``, heads reading ``cat[x, z]`` of
    ``head_dim`` (half of it z); the layer default ``neg_log_var`` of s = -log variance (the
    published runs used 4); HPA3C's KL weight ``kl_coef`` (psi); a greedy validation episode
    every ``val_every`` updates.
    """

    n_envs: int = 64
    learning_rate: float = 5e-4
    n_steps: int = 20
    adam_eps: float = 1e-3
    updates: int = 150_000
    gamma: float = 0.95
    lstm_hidden_size: int = 512
    gae_lambda: float = 1.0
    head_dim: int = 1024
    ent_coef: float = 0.01
    val_every: int = 100
    vf_coef: float = 5.0
    max_grad_norm: float = 40.0
    clip_reward: float = 1.0
    neg_log_var: float = 6.0
    kl_coef: float = 1e-5


PAPER_A3C = A3CHyperparams()
"""The paper's A3C-LSTM settings."""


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


LILLICRAP_DDPG = DDPGHyperparams()
"""Lillicrap et al.'s DDPG settings (the paper's "[20]")."""
DDPG_DEFAULTS = ("sb3", "lillicrap")
"""``saac.DDPG``'s ``defaults``: SB3's DDPG defaults, or :data:`LILLICRAP_DDPG`."""

__all__ = ["DDPG_DEFAULTS", "LILLICRAP_DDPG", "PAPER_A3C", "A3CHyperparams", "DDPGHyperparams", "Hyperparams"]
