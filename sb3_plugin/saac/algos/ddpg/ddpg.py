"""``saac.DDPG``: SB3's DDPG with the paper's DDPG variants (section 4.2, Table 4) chosen by name."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from stable_baselines3 import DDPG as SB3DDPG
from stable_baselines3.common.base_class import maybe_make_env
from stable_baselines3.common.noise import ActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.td3.policies import TD3Policy

from saac import validation
from saac.algos.ddpg.param_noise import ParamNoiseMixin
from saac.callbacks import LiveProbeMixin
from saac.policies.ddpg import DDPG_POLICY_ALIASES, DDPG_VARIANTS, StochasticActorPolicy

VARIANT_DEFAULT = "variant"
"""``action_noise``'s default: the variant's own choice (see each algorithm's docstring)."""


class BehaviourActorMixin(ParamNoiseMixin):
    """What saac's TD3-family algorithms share (before the SB3 class in the bases): the policy is
    a variant name or a ``TD3Policy`` subclass; the env must have a Box action space; the
    variant picks the default action noise (:meth:`default_action_noise` unless the policy
    explores by itself); a copy of ``policy_kwargs`` is kept (SB3's DDPG writes into it);
    the parameter-noise schedule of :class:`ParamNoiseMixin`."""

    VARIANTS: ClassVar[tuple[str, ...]]
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]]
    policy: Any
    action_space: Any
    action_noise: ActionNoise | None

    @staticmethod
    def default_action_noise(n_actions: int) -> ActionNoise:
        raise NotImplementedError

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: Any,
        *args: Any,
        action_noise: ActionNoise | str | None = VARIANT_DEFAULT,
        **kwargs: Any,
    ) -> None:
        validation.policy_class(policy, self.policy_aliases, TD3Policy)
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

    def _setup_model(self) -> None:
        super()._setup_model()  # type: ignore[misc]
        if self._variant_action_noise:  # resolved once; a loaded model keeps the noise it saved
            explores = isinstance(self.policy, StochasticActorPolicy) and self.policy.explores
            self.action_noise = None if explores else self.default_action_noise(int(np.prod(self.action_space.shape)))
            self._variant_action_noise = False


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
                   (Plappert et al.), adaptive sigma           delta = 0.2, re-perturbed at every
                                                               episode end, adapted every 50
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
    :param action_noise: an SB3 ``ActionNoise`` (added to the behaviour actions of any variant),
        None, or ``"variant"``: the table's default (OU noise unless the policy explores by itself).
    :param dict policy_kwargs: the policy's (``StochasticActorPolicy``'s ``stochastic``, ``sigma`` /
        ``neg_log_var``, ``inference``, ``net_arch``, ...; ``ParamNoisePolicy``'s ``sigma0``,
        ``delta``, ``adapt_every``); settings a variant cannot use raise ValueError.
    :param bool probe: with a ``tensorboard_log``, log the ``saac/`` scalars (``saac/q_variance``,
        ``saac/action_std`` over sampled actor activations; ``saac.callbacks``); False: off.
    :param int probe_every: iterations (rollout + gradient steps) between probes (default 1000).
    Other arguments as ``stable_baselines3.DDPG`` (``n_critics`` is 1 unless given).
    """

    VARIANTS: ClassVar[tuple[str, ...]] = DDPG_VARIANTS
    probe_every_default: ClassVar[int] = 1000
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = dict(DDPG_POLICY_ALIASES)

    @staticmethod
    def default_action_noise(n_actions: int) -> ActionNoise:
        """DDPG's Ornstein-Uhlenbeck noise, mean 0, sigma 0.2 per action (SB3's theta 0.15, dt 1e-2)."""
        return OrnsteinUhlenbeckActionNoise(mean=np.zeros(n_actions), sigma=0.2 * np.ones(n_actions))


__all__ = ["DDPG", "VARIANT_DEFAULT", "BehaviourActorMixin"]
