"""The paper's A3C-LSTM settings: ``RecurrentA2C``'s signature, the recurrent policy's defaults and
``saac.bench``'s ``paper`` preset read them from here.

Source: the paper's public A3C-LSTM code (section 5.2 gives the protocol, not every number).
"""

from __future__ import annotations

from dataclasses import dataclass

from saac.defaults.base import Hyperparams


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

__all__ = ["PAPER_A3C", "A3CHyperparams"]
