"""``saac.QRDQN``: sb3-contrib's QR-DQN with the DQN family's exploration noise (SA-QRDQN, NN-QRDQN, QRDQN)."""

from __future__ import annotations

from typing import ClassVar

from sb3_contrib import QRDQN as ContribQRDQN
from sb3_contrib.qrdqn.policies import QRDQNPolicy
from stable_baselines3.common.policies import BasePolicy

from saac.algos.dqn.dqn import QExplorationMixin
from saac.callbacks import LiveProbeMixin
from saac.defaults import MINATAR_DQN, REVISITING_RAINBOW_DQN, Hyperparams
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
    :param defaults: ``"sb3"`` (sb3-contrib's QR-DQN defaults), ``"minatar"`` (MinAtar's DQN
        settings, as for ``saac.DQN``; MinAtar ships no QR-DQN) or ``"revisiting_rainbow"``
        (Revisiting Rainbow's MinAtar DQN settings, as for ``saac.DQN``).
    :param epsilon_greedy: as for ``saac.DQN``.
    :param exploration_steps: as for ``saac.DQN``.
    :param bool probe: the live ``saac/`` scalars, as for ``saac.DQN``.
    :param int probe_every: iterations between probes (default 1000).
    Other arguments as ``sb3_contrib.QRDQN``, by keyword.
    """

    probe_every_default: ClassVar[int] = 1000

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **ContribQRDQN.policy_aliases,
        **{v.policy.__name__: v.policy for v in QRDQN_FAMILY},
    }
    variants: ClassVar[Variants] = QRDQN_FAMILY
    DEFAULT_SETS: ClassVar[dict[str, Hyperparams | None]] = {
        "sb3": None, "minatar": MINATAR_DQN, "revisiting_rainbow": REVISITING_RAINBOW_DQN,
    }  # fmt: skip
    policy_base: ClassVar[type[BasePolicy]] = QRDQNPolicy


__all__ = ["QRDQN"]
