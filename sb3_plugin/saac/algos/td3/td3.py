"""``saac.TD3``: SB3's TD3 with the stochastic activation actor (SA-TD3), which no library offers."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch
from stable_baselines3 import TD3 as SB3TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.td3.policies import TD3Policy

from saac.algos.ddpg.ddpg import VARIANT_DEFAULT, BehaviourActorMixin
from saac.callbacks import LiveProbeMixin
from saac.defaults import FUJIMOTO_TD3, Hyperparams
from saac.policies.ddpg import TD3_FAMILY
from saac.registry import Variants


class TD3(BehaviourActorMixin, LiveProbeMixin, SB3TD3):
    """Twin delayed DDPG (Fujimoto et al.; SB3's TD3) with the actors of ``saac.DDPG``:

    ============  =============================================  ===============================
    variant       behaviour actor                                exploration by default
    ============  =============================================  ===============================
    ``"SA-TD3"``  SA actor, ``z`` sampled per behaviour action   the activations only
    ``"TD3"``     the same shapes with ``z = mu``                Gaussian action noise
                                                                 ``N(0, 0.1^2)`` (the TD3 paper)
    ``"PN-TD3"``  a perturbed copy of the LayerNorm actor        the parameter noise only
    ============  =============================================  ===============================

    The twin critics, the delayed actor update and the target policy smoothing are SB3's; the
    target actor and the actor loss read the MAP actor (``z = mu``), as in ``saac.DDPG``.

    :param policy: a variant name (``TD3.VARIANTS``) or a ``TD3Policy`` subclass.
    :param action_noise: an SB3 ``ActionNoise``, None, or ``"variant"`` (the table's default).
    :param bool probe: the live ``saac/`` scalars, as for ``saac.DDPG``.
    :param int probe_every: iterations between probes (default 1000).
    :param defaults: what fills the arguments not given: ``"sb3"`` (SB3's TD3 defaults) or
        ``"fujimoto"`` (Fujimoto et al. 2018: Adam lr 1e-3 for actor and critic, batch 100,
        tau 5e-3, replay 1M, gamma 0.99, 10k random steps first, 400-300 networks, target
        smoothing 0.2 clipped at 0.5, policy delay 2; ``saac.defaults.FUJIMOTO_TD3``). Given
        arguments and ``policy_kwargs`` entries win.
    Other arguments as ``stable_baselines3.TD3``; ``policy_kwargs`` and ``critic_learning_rate``
    as for ``saac.DDPG``.
    """

    probe_every_default: ClassVar[int] = 1000
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {v.policy.__name__: v.policy for v in TD3_FAMILY}
    variants: ClassVar[Variants] = TD3_FAMILY
    DEFAULT_SETS: ClassVar[dict[str, Hyperparams | None]] = {"sb3": None, "fujimoto": FUJIMOTO_TD3}

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule | None = None,
        buffer_size: int | None = None,
        learning_starts: int | None = None,
        batch_size: int | None = None,
        tau: float | None = None,
        gamma: float | None = None,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | str | None = VARIANT_DEFAULT,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        n_steps: int = 1,
        policy_delay: int | None = None,
        target_policy_noise: float | None = None,
        target_noise_clip: float | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
        *,
        defaults: str = "sb3",
        critic_learning_rate: float | Schedule | None = None,
        probe: bool = True,
        probe_every: int | None = None,
    ) -> None:
        # None: the defaults= set's value (SB3's TD3: learning_rate 1e-3, buffer_size 1M, learning_starts 100,
        # batch_size 256, tau 5e-3, gamma 0.99, policy_delay 2, target_policy_noise 0.2, target_noise_clip 0.5)
        from_set = dict(
            learning_rate=learning_rate, buffer_size=buffer_size, learning_starts=learning_starts, batch_size=batch_size,
            tau=tau, gamma=gamma, policy_delay=policy_delay, target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
        )  # fmt: skip
        super().__init__(
            policy, env, **{k: v for k, v in from_set.items() if v is not None}, train_freq=train_freq,
            gradient_steps=gradient_steps, action_noise=action_noise, replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs, optimize_memory_usage=optimize_memory_usage, n_steps=n_steps,
            stats_window_size=stats_window_size, tensorboard_log=tensorboard_log, policy_kwargs=policy_kwargs,
            verbose=verbose, seed=seed, device=device, _init_setup_model=_init_setup_model, defaults=defaults,
            critic_learning_rate=critic_learning_rate, probe=probe, probe_every=probe_every,
        )  # fmt: skip

    @staticmethod
    def default_action_noise(n_actions: int) -> ActionNoise:
        """TD3's exploration noise: Gaussian, mean 0, std 0.1 per action."""
        return NormalActionNoise(mean=np.zeros(n_actions), sigma=FUJIMOTO_TD3.exploration_noise * np.ones(n_actions))


__all__ = ["TD3"]
