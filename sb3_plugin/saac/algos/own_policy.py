"""What saac's on-policy algorithms with a policy and a buffer of their own (``RecurrentA2C``,
``ACER``) share on top of SB3's ``OnPolicyAlgorithm``: the settings SB3's loop takes as they
are, and the policy built from ``policy_class`` and checked to be the family's."""

from __future__ import annotations

from typing import Any, ClassVar, TypedDict, Unpack, cast

import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule

from saac import validation
from saac.algos.variant import VariantMixin
from saac.callbacks import LiveProbeMixin


class LoopSettings(TypedDict, total=False):
    """The keyword settings SB3's on-policy loop and saac's probe take as they are (as SB3's A2C
    documents them; ``probe`` / ``probe_every`` as ``saac.callbacks.LiveProbeMixin``)."""

    stats_window_size: int
    tensorboard_log: str | None
    policy_kwargs: dict[str, Any] | None
    verbose: int
    seed: int | None
    device: torch.device | str
    probe: bool
    probe_every: int | None


class OwnPolicyAlgorithm(VariantMixin, LiveProbeMixin, OnPolicyAlgorithm):
    """SB3's on-policy loop (VecEnvs, callbacks, logger, progress bar, save/load) for an
    algorithm whose policy is a ``policy_base`` (a variant name of ``policy_aliases`` or a
    subclass) and which builds its own buffer in ``_setup_model`` (no SDE, no rollout buffer of
    SB3's), with a recurrent state ``_last_state`` that restarts with the envs and carries over a
    continued ``learn()``."""

    policy_base: ClassVar[type[BasePolicy]]
    policy_aliases: ClassVar[dict[str, type]]
    _last_state: Any  # the recurrent state the next step starts from (a NamedTuple with h), per env

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule,
        n_steps: int,
        gamma: float,
        gae_lambda: float,
        ent_coef: float,
        vf_coef: float,
        max_grad_norm: float,
        supported_action_spaces: tuple[type[spaces.Space], ...],
        **settings: Unpack[LoopSettings],
    ) -> None:
        policy_kwargs = settings.get("policy_kwargs")
        if policy_kwargs is not None and not isinstance(policy_kwargs, dict):
            raise TypeError(f"policy_kwargs must be a dict or None, got {type(policy_kwargs).__name__}")
        chosen = dict(settings)
        policy, self.variant_name = self.choose_variant(policy, chosen, self.policy_base)
        settings = cast(LoopSettings, chosen)
        validation.integer("n_steps", n_steps, low=1)
        super().__init__(
            policy, env, learning_rate=learning_rate, n_steps=n_steps, gamma=gamma, gae_lambda=gae_lambda, ent_coef=ent_coef,
            vf_coef=vf_coef, max_grad_norm=max_grad_norm, use_sde=False, sde_sample_freq=-1, _init_setup_model=False,
            supported_action_spaces=supported_action_spaces, **settings,
        )  # fmt: skip

    def _before_rollouts(self) -> None:
        """Called by ``learn`` once SB3 has set up the envs, before the recurrent state is checked."""

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        # SB3's learn() passes these positionally; the envs restart when the step count does or when
        # there is no last observation (a loaded model), and the recurrent state restarts with them
        fresh_envs = reset_num_timesteps or self._last_obs is None
        out = super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        self._before_rollouts()
        state = self._last_state
        if fresh_envs or state is None or state.h.shape[0] != self.n_envs:
            self._last_state = cast(Any, self.policy).initial_state(self.n_envs)  # the family's policy_base has it
        return out

    def _build_policy(self) -> None:
        """The learning-rate schedule, the seeds, and ``policy_class`` built on the device,
        refused unless it is a ``policy_base``."""
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        policy = self.policy_class(self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs)
        if not isinstance(policy, self.policy_base):
            raise TypeError(f"policy must be a {self.policy_base.__name__} (or a variant name), got {type(policy).__name__}")
        self.policy = policy.to(self.device)  # type: ignore[assignment]  # a policy_base, not SB3's ActorCriticPolicy


__all__ = ["LoopSettings", "OwnPolicyAlgorithm"]
