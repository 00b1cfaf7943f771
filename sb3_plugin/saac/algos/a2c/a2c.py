"""``saac.A2C``: SB3's A2C with the rollout's activation noise replayed in the update."""

from __future__ import annotations

from typing import Any, ClassVar

from stable_baselines3 import A2C as SB3A2C
from stable_baselines3.common.policies import BasePolicy

from saac.algos.variant import VariantMixin
from saac.callbacks import LiveProbeMixin
from saac.noise_replay import NoiseReplayMixin
from saac.policies import POLICY_ALIASES
from saac.policies.feedforward import A2C_FAMILY
from saac.registry import Variants


class A2C(VariantMixin, LiveProbeMixin, NoiseReplayMixin, SB3A2C):
    """Advantage actor-critic (SB3's A2C, synchronous A3C) for stochastic activation policies.

    Same arguments as ``stable_baselines3.A2C`` and every SB3 policy works. What differs: the
    noise sampled while acting is stored with each transition (``NoiseRolloutBuffer``) and
    replayed in ``train()``, so the recomputed log-probability is that of the action taken and
    the value is that of the same activation (``saac.noise_replay``). With plain SB3's A2C a
    stochastic policy samples fresh noise in the update instead (it still learns; the gradient
    is noisier).

    Policy aliases: ``"StochasticActPolicy"``, ``"FullyStochasticActPolicy"``, ``"NoisyNetPolicy"``
    next to SB3's ``"MlpPolicy"``, ``"CnnPolicy"``, ``"MultiInputPolicy"``.

    :param bool probe: with a ``tensorboard_log``, log the ``saac/`` scalars (value variance, policy
        disagreement, noise scales; ``saac.callbacks``) on a fixed probe batch; False: off.
    :param int probe_every: iterations (rollout + update) between probes (default 100).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {**SB3A2C.policy_aliases, **POLICY_ALIASES}
    variants: ClassVar[Variants] = A2C_FAMILY

    def __init__(self, policy: Any, env: Any, *args: Any, rollout_buffer_class: type | None = None, **kwargs: Any) -> None:
        policy, self.variant_name = self.choose_variant(policy, kwargs, BasePolicy)
        # rollout_buffer_class is keyword-only here, so *args never reaches its position
        super().__init__(policy, env, *args, rollout_buffer_class=self._buffer_class(rollout_buffer_class), **kwargs)


__all__ = ["A2C"]
