"""``saac.TD3``: SB3's TD3 with the stochastic activation actor (SA-TD3), which no library offers."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from stable_baselines3 import TD3 as SB3TD3
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise
from stable_baselines3.common.policies import BasePolicy

from saac.algos.ddpg.ddpg import BehaviourActorMixin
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

    @staticmethod
    def default_action_noise(n_actions: int) -> ActionNoise:
        """TD3's exploration noise: Gaussian, mean 0, std 0.1 per action."""
        return NormalActionNoise(mean=np.zeros(n_actions), sigma=FUJIMOTO_TD3.exploration_noise * np.ones(n_actions))


__all__ = ["TD3"]
