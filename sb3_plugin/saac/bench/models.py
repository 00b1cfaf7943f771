"""The models the protocol compares (paper sections 4-5): the recurrent A3C-LSTM family on
``saac.RecurrentA2C``, the feed-forward policies on ``saac.A2C``, the DDPG family
(DDPG, SDDPG, PN-DDPG) on ``saac.DDPG`` with its TD3 twins on ``saac.TD3``, and the ACER family
(ACER, SACER, NN-ACER) on ``saac.ACER``, and the DQN family (DQN, SA-DQN, NN-DQN) on ``saac.DQN``
with its QR-DQN twins on ``saac.QRDQN``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from saac import validation

ALGOS = ("RecurrentA2C", "A2C", "DDPG", "TD3", "ACER", "DQN", "QRDQN")
"""The saac algorithms a model can be trained by."""
ON_POLICY = ("RecurrentA2C", "A2C")
OFF_POLICY = ("DDPG", "TD3")
DISCRETE_ONLY = ("ACER", "DQN", "QRDQN")
VALUE_BASED = ("DQN", "QRDQN")


@dataclass(frozen=True)
class ModelSpec:
    """One model of the comparison.

    :param algo: the ``saac`` algorithm that trains it (one of ``ALGOS``).
    :param policy: the variant name the algorithm takes as its ``policy`` (``saac.registry``).
    :param policy_kwargs: keyword arguments of the policy beyond the variant's own.
    :param stochastic_activation: it samples activations (the sampled schemes of Table 3 are
        meaningful; on-policy models also get the value variance and votes of Fig. 3-5).
    """

    name: str
    algo: str
    policy: str
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    stochastic_activation: bool = False

    @property
    def recurrent(self) -> bool:
        return self.algo == "RecurrentA2C"

    @property
    def off_policy(self) -> bool:
        """Trained from a replay buffer on a Box action space (the DDPG family, Table 4's left half)."""
        return self.algo in OFF_POLICY

    @property
    def discrete_only(self) -> bool:
        """Trained on Discrete action spaces only (the ACER family, Table 4's right half; the DQN family)."""
        return self.algo in DISCRETE_ONLY

    @property
    def value_based(self) -> bool:
        """A Q-network trained from a replay buffer (the DQN family): its values are ``max_a Q``."""
        return self.algo in VALUE_BASED

    @property
    def probes(self) -> bool:
        """Fig. 3-5's probes apply: sampled activations read by a value head (on-policy models; the DQN
        family's value is ``max_a Q``)."""
        return self.stochastic_activation and not self.off_policy


def _registry() -> dict[str, Any]:
    """Each algorithm's variant table (``saac.registry``), in ``ALGOS`` order."""
    from saac.policies.acer import ACER_FAMILY
    from saac.policies.ddpg import DDPG_FAMILY, TD3_FAMILY
    from saac.policies.dqn import DQN_FAMILY, QRDQN_FAMILY
    from saac.policies.feedforward import A2C_FAMILY
    from saac.policies.recurrent import RECURRENT_FAMILY

    return {"RecurrentA2C": RECURRENT_FAMILY, "A2C": A2C_FAMILY, "DDPG": DDPG_FAMILY, "TD3": TD3_FAMILY, "ACER": ACER_FAMILY,
            "DQN": DQN_FAMILY, "QRDQN": QRDQN_FAMILY}  # fmt: skip


FAMILIES = _registry()
"""The variant tables the models come from, by algorithm."""
MODELS: dict[str, ModelSpec] = {
    v.name: ModelSpec(v.name, algo, v.name, stochastic_activation=v.stochastic_activation)
    for algo, variants in FAMILIES.items()
    for v in variants
}
"""Every model name ``saac.bench`` accepts."""


def model_spec(name: str) -> ModelSpec:
    return MODELS[validation.choice("model", name, sorted(MODELS))]


def variant_of(spec: ModelSpec) -> Any:
    """The registry's variant behind a model (``saac.registry.Variant``)."""
    return FAMILIES[spec.algo].get(spec.policy)
