"""The models the protocol compares (paper sections 4-5): the recurrent A3C-LSTM family on
``saac.RecurrentA2C``, the feed-forward policies on ``saac.A2C``, the DDPG family
(DDPG, SDDPG, PN-DDPG) on ``saac.DDPG`` with its TD3 twins on ``saac.TD3``, and the ACER family
(ACER, SACER, NN-ACER) on ``saac.ACER``, and the DQN family (DQN, SA-DQN, NN-DQN) on ``saac.DQN``
with its QR-DQN twins on ``saac.QRDQN``."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from saac import validation

ALGOS = ("RecurrentA2C", "A2C", "DDPG", "TD3", "ACER", "DQN", "QRDQN")
"""The saac algorithms a model can be trained by."""
ON_POLICY = ("RecurrentA2C", "A2C")
"""The algorithms of the on-policy models (the A3C family, the feed-forward policies)."""
DDPG_ALGOS = ("DDPG", "TD3")
"""The DDPG family's algorithms: replay on a Box action space, a deterministic actor."""
ACER_ALGOS = ("ACER",)
"""The ACER family's algorithm: on-policy segments and their replay, on a Discrete action space."""
VALUE_BASED = ("DQN", "QRDQN")
"""The DQN family's algorithms: a Q-network from a replay buffer, on a Discrete action space."""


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
        """The A3C-LSTM family on ``saac.RecurrentA2C``."""
        return self.algo == "RecurrentA2C"

    @property
    def ddpg_family(self) -> bool:
        """The DDPG family (DDPG, TD3 and their variants, Table 4's left half): a deterministic actor
        trained from a replay buffer, on a Box action space only."""
        return self.algo in DDPG_ALGOS

    @property
    def acer_family(self) -> bool:
        """The ACER family (ACER, SACER, NN-ACER, Table 4's right half): on-policy segments replayed
        from a buffer, on a Discrete action space only."""
        return self.algo in ACER_ALGOS

    @property
    def value_based(self) -> bool:
        """The DQN family: a Q-network trained from a replay buffer, on a Discrete action space only;
        its values are ``max_a Q``."""
        return self.algo in VALUE_BASED

    @property
    def probes(self) -> bool:
        """Fig. 3-5's probes apply: sampled activations read by a value head (on-policy models; the DQN
        family's value is ``max_a Q``)."""
        return self.stochastic_activation and not self.ddpg_family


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


def settings_family(spec: ModelSpec) -> str:
    """The family whose algorithm settings ``spec`` reads (``saac.bench.config.schema.SETTINGS_FAMILIES``)."""
    if spec.recurrent:
        return "a3c"
    if spec.ddpg_family:
        return "ddpg"
    if spec.acer_family:
        return "acer"
    if spec.value_based:
        return "dqn"
    return "a2c"


def settings_families(models: Iterable[str]) -> list[str]:
    """The families of ``models`` (names of ``MODELS``; an unknown name adds none), sorted."""
    return sorted({settings_family(MODELS[m]) for m in models if m in MODELS})


def model_spec(name: str) -> ModelSpec:
    return MODELS[validation.choice("model", name, sorted(MODELS))]


def variant_of(spec: ModelSpec) -> Any:
    """The registry's variant behind a model (``saac.registry.Variant``)."""
    return FAMILIES[spec.algo].get(spec.policy)
