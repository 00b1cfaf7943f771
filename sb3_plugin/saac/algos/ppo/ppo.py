"""``saac.PPO``: SB3's PPO with the rollout's activation noise replayed in every epoch."""

from __future__ import annotations

from typing import Any, ClassVar

import torch
from stable_baselines3 import PPO as SB3PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from saac.algos.variant import VariantMixin
from saac.callbacks import LiveProbeMixin
from saac.noise_replay import NoiseReplayMixin
from saac.policies import POLICY_ALIASES
from saac.policies.feedforward import PPO_FAMILY
from saac.registry import Variants
from saac.resume import RolloutResumableMixin


class PPO(VariantMixin, RolloutResumableMixin, LiveProbeMixin, NoiseReplayMixin, SB3PPO):
    """Proximal policy optimisation (SB3's PPO) for stochastic activation policies.

    Same arguments as ``stable_baselines3.PPO``. The noise behind each stored action is
    replayed in every epoch (``saac.noise_replay``), so with an unchanged policy every ratio is
    1 (the clipped objective then measures the change of the policy, not of the noise).
    NoisyNet noise is fixed for the whole update.

    :param policy: a variant name (``PPO.VARIANTS``: ``"PPO"``, ``"SA-PPO"``, ``"FSA-PPO"``,
        ``"HP-PPO"``, ``"NN-PPO"``, ``"Dropout-PPO"``), an alias, or a policy class.
    :param bool probe: with a ``tensorboard_log``, log the ``saac/`` scalars (value variance, policy
        disagreement, noise scales; ``saac.callbacks``) on a fixed probe batch; False: off.
    :param int probe_every: iterations (rollout + epochs of updates) between probes (default 10).
    """

    probe_every_default: ClassVar[int] = 10

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {**SB3PPO.policy_aliases, **POLICY_ALIASES}
    variants: ClassVar[Variants] = PPO_FAMILY

    def __init__(
        self,
        policy: str | type[ActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 3e-4,
        n_steps: int = 2048,
        batch_size: int = 64,
        n_epochs: int = 10,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        clip_range: float | Schedule = 0.2,
        clip_range_vf: float | Schedule | None = None,
        normalize_advantage: bool = True,
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        max_grad_norm: float = 0.5,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        rollout_buffer_class: type[RolloutBuffer] | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        target_kl: float | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: torch.device | str = "auto",
        _init_setup_model: bool = True,
        *,
        probe: bool = True,
        probe_every: int | None = None,
    ) -> None:
        settings: dict[str, Any] = {"policy_kwargs": policy_kwargs}
        policy, self.variant_name = self.choose_variant(policy, settings, BasePolicy)
        super().__init__(
            policy, env, learning_rate=learning_rate, n_steps=n_steps, batch_size=batch_size, n_epochs=n_epochs,
            gamma=gamma, gae_lambda=gae_lambda, clip_range=clip_range, clip_range_vf=clip_range_vf,
            normalize_advantage=normalize_advantage, ent_coef=ent_coef, vf_coef=vf_coef, max_grad_norm=max_grad_norm,
            use_sde=use_sde, sde_sample_freq=sde_sample_freq, rollout_buffer_class=self._buffer_class(rollout_buffer_class),
            rollout_buffer_kwargs=rollout_buffer_kwargs, target_kl=target_kl, stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log, policy_kwargs=settings["policy_kwargs"], verbose=verbose, seed=seed,
            device=device, _init_setup_model=_init_setup_model, probe=probe, probe_every=probe_every,
        )  # fmt: skip


__all__ = ["PPO"]
