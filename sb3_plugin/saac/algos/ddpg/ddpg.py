"""``saac.DDPG``: SB3's DDPG with the paper's DDPG variants (section 4.2, Table 4) chosen by name."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import DDPG as SB3DDPG
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import FloatSchedule, update_learning_rate
from stable_baselines3.td3.policies import TD3Policy

from saac import validation
from saac.algos.ddpg.param_noise import ParamNoiseMixin
from saac.algos.variant import VariantMixin
from saac.callbacks import LiveProbeMixin, untouched_randomness
from saac.defaults import DDPG_DEFAULTS, LILLICRAP_DDPG, Hyperparams
from saac.eval.exploration import BEHAVIOUR_SAMPLES, behaviour_action_std
from saac.policies.ddpg import DDPG_FAMILY, ActorPolicy, ParamNoisePolicy
from saac.registry import Variants
from saac.resume import ResumableMixin

VARIANT_DEFAULT = "variant"
"""``action_noise``'s default: the variant's own choice (see each algorithm's docstring)."""


class BehaviourActorMixin(VariantMixin, ParamNoiseMixin, ResumableMixin):
    """What saac's TD3-family algorithms share (before the SB3 class in the bases): the policy is
    a variant name or a ``TD3Policy`` subclass; the env must have a Box action space; the
    variant picks the default action noise (:meth:`default_action_noise` unless the policy
    explores by itself); a copy of ``policy_kwargs`` is kept (SB3's DDPG writes into it);
    the parameter-noise schedule of :class:`ParamNoiseMixin`; the critic's own learning rate
    (``critic_learning_rate``; none: ``learning_rate``, SB3's one rate for both); the measured
    :meth:`behaviour_action_std`; the training state that a continued run needs beyond
    ``save`` (``save_training_state`` / ``load_training_state``: the replay buffer, the
    generators, the envs' episodes; ``saac.resume``)."""

    VARIANTS: ClassVar[tuple[str, ...]]
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]]
    policy: Any
    action_space: Any
    action_noise: ActionNoise | None

    lr_schedule: Schedule
    _current_progress_remaining: float

    @staticmethod
    def default_action_noise(n_actions: int) -> ActionNoise:
        raise NotImplementedError

    def variant_action_noise(self, n_actions: int) -> ActionNoise:
        """The action noise of ``action_noise="variant"`` for a policy that does not explore by itself."""
        return self.default_action_noise(n_actions)

    DEFAULT_SETS: ClassVar[dict[str, Hyperparams | None]]
    """``defaults``' names and their published settings (None: SB3's defaults)."""
    DEFAULTS_POLICY: ClassVar[dict[str, type]] = {}
    """The policy class a published set needs (its policy settings are that class's)."""

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: Any,
        *args: Any,
        defaults: str = "sb3",
        action_noise: ActionNoise | str | None = VARIANT_DEFAULT,
        critic_learning_rate: float | Schedule | None = None,
        **kwargs: Any,
    ) -> None:
        policy, self.variant_name = self.choose_variant(policy, kwargs, TD3Policy)
        self.defaults = validation.choice("defaults", defaults, tuple(self.DEFAULT_SETS))
        published = self.DEFAULT_SETS[self.defaults]
        if published is not None:
            kwargs = self._published_arguments(published, policy, args, kwargs, critic_learning_rate)
            critic_learning_rate = kwargs.pop("critic_learning_rate", None)
        if critic_learning_rate is not None and not callable(critic_learning_rate):
            critic_learning_rate = validation.number(
                "critic_learning_rate (None: learning_rate, or a schedule)", critic_learning_rate, low=0.0, low_open=True
            )
        self.critic_learning_rate = critic_learning_rate
        variant_noise = isinstance(action_noise, str) and action_noise == VARIANT_DEFAULT
        if not variant_noise and not isinstance(action_noise, (ActionNoise, type(None))):
            raise ValueError(
                f"action_noise must be an SB3 ActionNoise, None or {VARIANT_DEFAULT!r} (the variant's default), got {action_noise!r}"
            )
        if env is not None:
            env = maybe_make_env(env, kwargs.get("verbose", 0))
            if not isinstance(env.action_space, spaces.Box):
                raise ValueError(
                    f"the env's action_space must be a gymnasium.spaces.Box (continuous actions) for {type(self).__name__}, got {env.action_space}"
                )
        if kwargs.get("policy_kwargs") is not None:
            kwargs["policy_kwargs"] = dict(kwargs["policy_kwargs"])
        self._variant_action_noise = variant_noise
        super().__init__(policy, env, *args, action_noise=None if self._variant_action_noise else action_noise, **kwargs)  # type: ignore[call-arg]

    def _published_arguments(
        self, published: Hyperparams, policy: Any, args: tuple[Any, ...], kwargs: dict[str, Any], critic_lr: Any
    ) -> dict[str, Any]:
        """``kwargs`` with the published set's settings where they are not given."""
        name, cls = type(self).__name__, self.policy_aliases.get(policy, policy) if isinstance(policy, str) else policy
        if args:
            raise TypeError(f"with defaults={self.defaults!r} pass saac.{name}'s settings after env by keyword")
        needs = self.DEFAULTS_POLICY.get(self.defaults)
        if needs is not None and not (isinstance(cls, type) and issubclass(cls, needs)):
            raise ValueError(
                f"defaults={self.defaults!r} needs one of saac's {name} policies (a variant name {self.VARIANTS} or a "
                f"{needs.__name__} subclass) for its critic and initialisation, got {policy!r}"
            )
        if critic_lr is not None:
            kwargs["critic_learning_rate"] = critic_lr
        return published.fill(kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()  # type: ignore[misc]
        lr = getattr(self, "critic_learning_rate", None)  # a model saved before the setting existed has none
        self.critic_lr_schedule = self.lr_schedule if lr is None else FloatSchedule(lr)
        update_learning_rate(self.policy.critic.optimizer, self.critic_lr_schedule(1))
        if self._variant_action_noise:  # resolved once; a loaded model keeps the noise it saved
            explores = isinstance(self.policy, ActorPolicy) and self.policy.explores
            self.action_noise = None if explores else self.variant_action_noise(int(np.prod(self.action_space.shape)))
            self._variant_action_noise = False

    def _update_learning_rate(self, optimizers: list[torch.optim.Optimizer] | torch.optim.Optimizer) -> None:
        """SB3's schedule for every optimizer but the critic's, which follows ``critic_learning_rate``."""
        given = optimizers if isinstance(optimizers, list) else [optimizers]
        critic = self.policy.critic.optimizer
        super()._update_learning_rate([o for o in given if o is not critic])  # type: ignore[misc]
        if any(o is critic for o in given):
            lr = self.critic_lr_schedule(self._current_progress_remaining)
            self.logger.record("train/critic_learning_rate", lr)
            update_learning_rate(critic, lr)

    def _episodes_restarted(self, restarted: np.ndarray) -> None:
        super()._episodes_restarted(restarted)
        if restarted.any() and isinstance(self.policy, ParamNoisePolicy):  # a new episode gets a new perturbation
            self.policy.perturb_behaviour_actor()

    def behaviour_action_std(self, observations: np.ndarray, n_samples: int = BEHAVIOUR_SAMPLES, seed: int = 0) -> float:
        """How much the behaviour actions vary at ``observations``: the root mean (over states and
        action dimensions) of the variance (ddof 1) of ``n_samples`` behaviour actions per state,
        each from an independent draw of the exploration: the policy's own (sampled activations,
        a perturbed actor) plus a draw of the action noise from its stationary distribution,
        clipped to [-1, 1] as SB3 clips noisy actions (``saac.eval.exploration``). In the
        action space scaled to [-1, 1]; draws seeded by ``seed``, training randomness untouched."""
        obs_t, _ = self.policy.obs_to_tensor(observations)
        with torch.no_grad(), untouched_randomness(self.policy):
            torch.manual_seed(seed)
            return behaviour_action_std(self.policy, obs_t, self.action_noise, n_samples, np.random.default_rng(seed))


class DDPG(BehaviourActorMixin, LiveProbeMixin, SB3DDPG):
    """Deep deterministic policy gradient (SB3's DDPG) with the paper's variants (section 4.2):

    =============  ==========================================  ==================================
    variant        behaviour actor                             exploration by default
    =============  ==========================================  ==================================
    ``"SDDPG"``    SA actor: ``z = mu + sigma * eps`` sampled  the activations only (no action
                   for each behaviour action                   noise: the paper's SDDPG explores
                                                               through them)
    ``"DDPG"``     the same shapes with ``z = mu``             Ornstein-Uhlenbeck action noise,
                                                               ``OrnsteinUhlenbeckActionNoise(0,
                                                               0.2 * ones)`` (Lillicrap et al.)
    ``"PN-DDPG"``  a perturbed copy of the LayerNorm actor     the parameter noise only (sigma0 =
                   (Plappert et al.), adaptive sigma; a        delta = 0.2, re-perturbed at every
                   LayerNorm critic (their reference code)     episode end, adapted every 50
                                                               gradient steps)
    =============  ==========================================  ==================================

    The critic target, the actor loss and the target actor use the MAP actor (``z = mu``) in
    every variant: "stochastic activations [in] the behavior actor network and not [in]
    off-policy training". ``predict(deterministic=True)`` is MAP (the policy's ``inference``
    can make it ``"sample"`` or ``"vote"`` for SDDPG); ``predict(deterministic=False)`` gives
    behaviour actions (without the action noise, which SB3 adds in ``_sample_action``).
    Actor and critic keep separate features extractors (SB3's default, the paper's choice).

    :param policy: a variant name (``DDPG.VARIANTS``: ``"DDPG"``, ``"SDDPG"``, ``"PN-DDPG"``) or a
        ``TD3Policy`` subclass (``saac.policies.ddpg``'s, or SB3's own ``MlpPolicy``).
    :param defaults: what fills the arguments not given: ``"sb3"`` (SB3's DDPG defaults) or
        ``"lillicrap"`` (Lillicrap et al. 2016, the paper's "[20]"; ``saac.paper.LILLICRAP_DDPG``),
        ``"sb3"`` / ``"lillicrap"``:

        - learning rates: 1e-3 for actor and critic / actor 1e-4 (``learning_rate``), critic
          1e-3 (``critic_learning_rate``);
        - ``tau`` 0.005 / 1e-3; ``batch_size`` 256 / 64;
        - the critic: ``Q(cat[phi(s), a])`` / the action joining after its first hidden layer
          (``critic_action_layer=1``), with L2 weight decay 1e-2 on its linear weights
          (``critic_weight_decay``);
        - final layers of actor and critic: torch's init / U(+-3e-3) (``final_layer_init``);
        - ``"DDPG"``'s OU noise: theta 0.15, sigma 0.2, dt 1e-2 / theta 0.15, sigma 0.2, dt 1
          (Lillicrap gives no dt: ``saac.paper.DDPGHyperparams`` says why 1).

        Both keep SB3's buffer (1e6), gamma (0.99), ``learning_starts`` (100) and one gradient
        step per env step; given arguments and ``policy_kwargs`` entries win. ``"lillicrap"``
        needs one of saac's policies.
    :param action_noise: an SB3 ``ActionNoise`` (added to the behaviour actions of any variant),
        None, or ``"variant"``: the table's default (OU noise unless the policy explores by itself).
    :param critic_learning_rate: the critic's learning rate (a float or a schedule); none: the
        ``learning_rate`` (SB3's single rate, whose schedule then drives both).
    :param dict policy_kwargs: the policy's (``ActorPolicy``'s ``stochastic``, ``sigma`` /
        ``neg_log_var``, ``inference``, ``net_arch``, the critic's ``critic_action_layer``,
        ``critic_layer_norm``, ``critic_weight_decay``, ``final_layer_init``, ...;
        ``ParamNoisePolicy``'s ``sigma0``, ``delta``, ``adapt_every``); settings a variant cannot
        use raise ValueError.
    :param bool probe: with a ``tensorboard_log``, log the ``saac/`` scalars (``saac/q_variance``,
        ``saac/action_std`` over sampled actor activations, ``saac/behaviour_action_std``;
        ``saac.callbacks``); False: off.
    :param int probe_every: iterations (rollout + gradient steps) between probes (default 1000).
    Other arguments as ``stable_baselines3.DDPG`` (``n_critics`` is 1 unless given).
    """

    probe_every_default: ClassVar[int] = 1000
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {v.policy.__name__: v.policy for v in DDPG_FAMILY}
    variants: ClassVar[Variants] = DDPG_FAMILY
    DEFAULT_SETS: ClassVar[dict[str, Hyperparams | None]] = {"sb3": None, "lillicrap": LILLICRAP_DDPG}
    DEFAULTS_POLICY: ClassVar[dict[str, type]] = {"lillicrap": ActorPolicy}

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule | None = None,
        buffer_size: int | None = None,
        learning_starts: int = 100,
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
        # None: the defaults= set's value (SB3's DDPG: learning_rate 1e-3, buffer_size 1M, batch_size 256, tau 5e-3, gamma 0.99)
        from_set = dict(learning_rate=learning_rate, buffer_size=buffer_size, batch_size=batch_size, tau=tau, gamma=gamma)
        super().__init__(
            policy, env, **{k: v for k, v in from_set.items() if v is not None}, learning_starts=learning_starts,
            train_freq=train_freq, gradient_steps=gradient_steps, action_noise=action_noise,
            replay_buffer_class=replay_buffer_class, replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage, n_steps=n_steps, tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs, verbose=verbose, seed=seed, device=device, _init_setup_model=_init_setup_model,
            defaults=defaults, critic_learning_rate=critic_learning_rate, probe=probe, probe_every=probe_every,
        )  # fmt: skip

    @staticmethod
    def default_action_noise(n_actions: int) -> ActionNoise:
        """DDPG's Ornstein-Uhlenbeck noise, mean 0, sigma 0.2 per action (SB3's theta 0.15, dt 1e-2)."""
        return OrnsteinUhlenbeckActionNoise(mean=np.zeros(n_actions), sigma=0.2 * np.ones(n_actions))

    @staticmethod
    def lillicrap_action_noise(n_actions: int) -> ActionNoise:
        """Lillicrap et al.'s OU noise, theta 0.15, sigma 0.2, with our time step dt = 1 (``LILLICRAP_DDPG``)."""
        c = LILLICRAP_DDPG
        return OrnsteinUhlenbeckActionNoise(np.zeros(n_actions), c.ou_sigma * np.ones(n_actions), theta=c.ou_theta, dt=c.ou_dt)

    def variant_action_noise(self, n_actions: int) -> ActionNoise:
        if getattr(self, "defaults", "sb3") == "lillicrap":
            return self.lillicrap_action_noise(n_actions)
        return self.default_action_noise(n_actions)


__all__ = ["DDPG", "DDPG_DEFAULTS", "VARIANT_DEFAULT", "BehaviourActorMixin"]
