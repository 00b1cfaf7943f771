"""``saac.QRDQN``: sb3-contrib's QR-DQN with the DQN family's exploration noise (SA-QRDQN, NN-QRDQN, QRDQN)."""

from __future__ import annotations

from typing import Any, ClassVar

import torch
from sb3_contrib import QRDQN as ContribQRDQN
from sb3_contrib.qrdqn.policies import QRDQNPolicy
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from saac.algos.dqn.dqn import QExplorationMixin
from saac.callbacks import LiveProbeMixin
from saac.defaults import MINATAR_DQN, Hyperparams
from saac.policies.dqn import QRDQN_FAMILY
from saac.registry import Variants


class QRDQN(QExplorationMixin, LiveProbeMixin, ContribQRDQN):
    """Quantile regression DQN (Dabney et al. 2018; sb3-contrib's QRDQN) with ``saac.DQN``'s heads:

    ==============  ============================================  ==============================
    variant         quantile network                              exploration by default
    ==============  ============================================  ==============================
    ``"SA-QRDQN"``  the SA layer as its last hidden layer         the activations (epsilon 0)
    ``"NN-QRDQN"``  NoisyNet layers in the fully connected part   the noise (epsilon 0)
    ``"QRDQN"``     the SA layer's shapes with ``z = mu``          epsilon-greedy (sb3-contrib's:
                                                                  1 -> 0.01 over 0.5% of the budget)
    ==============  ============================================  ==============================

    Greedy actions maximise the mean of the ``n_quantiles`` quantiles (a policy setting, 200 by
    default); the noise, its treatment in the update, inference and the ``saac/`` probes are
    ``saac.DQN``'s (``saac.policies.dqn``). The quantile Huber loss, replay and the target
    network are sb3-contrib's.

    :param policy: a variant name (``QRDQN.VARIANTS``) or a ``QRDQNPolicy`` subclass.
    :param defaults: ``"sb3"`` (sb3-contrib's QR-DQN defaults) or ``"minatar"`` (MinAtar's DQN
        settings, as for ``saac.DQN``; MinAtar ships no QR-DQN).
    :param epsilon_greedy: as for ``saac.DQN``.
    :param exploration_steps: as for ``saac.DQN``.
    :param bool probe: the live ``saac/`` scalars, as for ``saac.DQN``.
    :param int probe_every: iterations between probes (default 1000).
    Other arguments as ``sb3_contrib.QRDQN``, by keyword.
    """

    probe_every_default: ClassVar[int] = 1000

    def __init__(
        self,
        policy: str | type[QRDQNPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule | None = None,
        buffer_size: int | None = None,
        learning_starts: int | None = None,
        batch_size: int | None = None,
        tau: float = 1.0,
        gamma: float | None = None,
        train_freq: int | tuple[int, str] | None = None,
        gradient_steps: int | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        target_update_interval: int | None = None,
        exploration_fraction: float | None = None,
        exploration_initial_eps: float | None = None,
        exploration_final_eps: float | None = None,
        max_grad_norm: float | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
        *,
        defaults: str = "sb3",
        epsilon_greedy: bool | None = None,
        exploration_steps: int | None = None,
        probe: bool = True,
        probe_every: int | None = None,
    ) -> None:
        # None: the defaults= set's value, else sb3-contrib's QR-DQN's (learning_rate 5e-5, buffer_size 1M, learning_starts 100, batch_size 32, gamma 0.99, train_freq 4, gradient_steps 1, target_update_interval 10000, epsilon 1 -> 0.01 over 0.5% of the budget, no gradient clipping); the epsilon settings are
        # refused (not ignored) on a variant without epsilon-greedy, so only the given ones pass on
        from_set = dict(
            learning_rate=learning_rate, buffer_size=buffer_size, learning_starts=learning_starts, batch_size=batch_size,
            gamma=gamma, train_freq=train_freq, gradient_steps=gradient_steps, target_update_interval=target_update_interval,
            exploration_fraction=exploration_fraction, exploration_initial_eps=exploration_initial_eps,
            exploration_final_eps=exploration_final_eps, max_grad_norm=max_grad_norm,
        )  # fmt: skip
        super().__init__(
            policy, env, defaults=defaults, epsilon_greedy=epsilon_greedy, exploration_steps=exploration_steps,
            **{k: v for k, v in from_set.items() if v is not None}, tau=tau, replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs, optimize_memory_usage=optimize_memory_usage, n_steps=n_steps,
            stats_window_size=stats_window_size, tensorboard_log=tensorboard_log, policy_kwargs=policy_kwargs,
            verbose=verbose, seed=seed, device=device, _init_setup_model=_init_setup_model, probe=probe,
            probe_every=probe_every,
        )  # fmt: skip

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **ContribQRDQN.policy_aliases,
        **{v.policy.__name__: v.policy for v in QRDQN_FAMILY},
    }
    variants: ClassVar[Variants] = QRDQN_FAMILY
    DEFAULT_SETS: ClassVar[dict[str, Hyperparams | None]] = {"sb3": None, "minatar": MINATAR_DQN}
    policy_base: ClassVar[type[BasePolicy]] = QRDQNPolicy


__all__ = ["QRDQN"]
