"""``saac.A2C``: SB3's A2C with the rollout's activation noise replayed in the update."""

from __future__ import annotations

from typing import Any, ClassVar

import torch
from stable_baselines3 import A2C as SB3A2C
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from saac.algos.variant import VariantMixin
from saac.callbacks import LiveProbeMixin
from saac.noise_replay import NoiseReplayMixin
from saac.policies import POLICY_ALIASES
from saac.policies.feedforward import A2C_FAMILY
from saac.registry import Variants
from saac.resume import RolloutResumableMixin


class A2C(VariantMixin, RolloutResumableMixin, LiveProbeMixin, NoiseReplayMixin, SB3A2C):
    """Advantage actor-critic (SB3's A2C, synchronous A3C) for stochastic activation policies.

    Same arguments as ``stable_baselines3.A2C`` and every SB3 policy works. What differs: the
    noise sampled while acting is stored with each transition (``NoiseRolloutBuffer``) and
    replayed in ``train()``, so the recomputed log-probability is that of the action taken and
    the value is that of the same activation (``saac.noise_replay``). With plain SB3's A2C a
    stochastic policy samples fresh noise in the update instead (it still learns; the gradient
    is noisier).

    Policy aliases: ``"StochasticActPolicy"``, ``"FullyStochasticActPolicy"``, ``"NoisyNetPolicy"``
    next to SB3's ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"``.

    :param policy: a variant name (``A2C.VARIANTS``: ``"A2C"``, ``"SA-A2C"``, ``"FSA-A2C"``,
        ``"HP-A2C"``, ``"NN-A2C"``, ``"Dropout-A2C"``), an alias, or a policy class.
    :param bool probe: with a ``tensorboard_log``, log the ``saac/`` scalars (value variance, policy
        disagreement, noise scales; ``saac.callbacks``) on a fixed probe batch; False: off.
    :param int probe_every: iterations (rollout + update) between probes (default 100).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {**SB3A2C.policy_aliases, **POLICY_ALIASES}
    variants: ClassVar[Variants] = A2C_FAMILY

    def __init__(
        self,
        policy: str | type[ActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule = 7e-4,
        n_steps: int = 5,
        gamma: float = 0.99,
        gae_lambda: float = 1.0,
        ent_coef: float = 0.0,
        vf_coef: float = 0.5,
        max_grad_norm: float = 0.5,
        rms_prop_eps: float = 1e-5,
        use_rms_prop: bool = True,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        rollout_buffer_class: type[RolloutBuffer] | None = None,
        rollout_buffer_kwargs: dict[str, Any] | None = None,
        normalize_advantage: bool = False,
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
            policy, env, learning_rate=learning_rate, n_steps=n_steps, gamma=gamma, gae_lambda=gae_lambda,
            ent_coef=ent_coef, vf_coef=vf_coef, max_grad_norm=max_grad_norm, rms_prop_eps=rms_prop_eps,
            use_rms_prop=use_rms_prop, use_sde=use_sde, sde_sample_freq=sde_sample_freq,
            rollout_buffer_class=self._buffer_class(rollout_buffer_class), rollout_buffer_kwargs=rollout_buffer_kwargs,
            normalize_advantage=normalize_advantage, stats_window_size=stats_window_size, tensorboard_log=tensorboard_log,
            policy_kwargs=settings["policy_kwargs"], verbose=verbose, seed=seed, device=device,
            _init_setup_model=_init_setup_model, probe=probe, probe_every=probe_every,
        )  # fmt: skip


__all__ = ["A2C"]
