"""``saac.PPO``: SB3's PPO with the rollout's activation noise replayed in every epoch."""

from __future__ import annotations

from typing import Any, ClassVar

from stable_baselines3 import PPO as SB3PPO
from stable_baselines3.common.policies import BasePolicy

from saac.algos.variant import VariantMixin
from saac.callbacks import LiveProbeMixin
from saac.noise_replay import NoiseReplayMixin
from saac.policies import POLICY_ALIASES
from saac.policies.feedforward import PPO_FAMILY
from saac.registry import Variants


class PPO(VariantMixin, LiveProbeMixin, NoiseReplayMixin, SB3PPO):
    """Proximal policy optimisation (SB3's PPO) for stochastic activation policies.

    Same arguments as ``stable_baselines3.PPO``. The noise behind each stored action is
    replayed in every epoch (``saac.noise_replay``), so with an unchanged policy every ratio is
    1 (the clipped objective then measures the change of the policy, not of the noise).
    NoisyNet noise is fixed for the whole update.

    :param bool probe: with a ``tensorboard_log``, log the ``saac/`` scalars (value variance, policy
        disagreement, noise scales; ``saac.callbacks``) on a fixed probe batch; False: off.
    :param int probe_every: iterations (rollout + epochs of updates) between probes (default 10).
    """

    probe_every_default: ClassVar[int] = 10

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {**SB3PPO.policy_aliases, **POLICY_ALIASES}
    variants: ClassVar[Variants] = PPO_FAMILY

    def __init__(self, policy: Any, env: Any, *args: Any, rollout_buffer_class: type | None = None, **kwargs: Any) -> None:
        policy, self.variant_name = self.choose_variant(policy, kwargs, BasePolicy)
        # rollout_buffer_class is keyword-only here, so *args never reaches its position
        super().__init__(policy, env, *args, rollout_buffer_class=self._buffer_class(rollout_buffer_class), **kwargs)


__all__ = ["PPO"]
