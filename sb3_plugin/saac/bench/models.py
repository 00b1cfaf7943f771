"""The models the protocol compares (paper sections 4-5): the recurrent A3C-LSTM family on
``saac.RecurrentA2C`` and the feed-forward policies on ``saac.A2C``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from saac import validation


@dataclass(frozen=True)
class ModelSpec:
    """One model of the comparison.

    :param recurrent: trained by ``RecurrentA2C`` (else ``saac.A2C``).
    :param policy: the policy name or alias the algorithm takes.
    :param policy_kwargs: fixed keyword arguments that make the variant.
    :param stochastic_activation: it samples activations (value variance, votes and the sampled
        schemes of Table 3 are meaningful).
    """

    name: str
    recurrent: bool
    policy: str
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    stochastic_activation: bool = False


MODELS: dict[str, ModelSpec] = {
    s.name: s
    for s in (
        ModelSpec("A3C-LSTM", True, "A3C-LSTM"),
        ModelSpec("SA3C", True, "SA3C", stochastic_activation=True),
        ModelSpec("FSA3C", True, "FSA3C", stochastic_activation=True),
        ModelSpec("HPA3C", True, "HPA3C", stochastic_activation=True),
        ModelSpec("NN-A3C", True, "NN-A3C"),
        ModelSpec("A2C", False, "StochasticActPolicy", {"stochastic": "none"}),
        ModelSpec("SA-A2C", False, "StochasticActPolicy", {"stochastic": "half"}, True),
        ModelSpec("FSA-A2C", False, "StochasticActPolicy", {"stochastic": "full"}, True),
        ModelSpec("HP-A2C", False, "StochasticActPolicy", {"stochastic": "hp"}, True),
        ModelSpec("NN-A2C", False, "NoisyNetPolicy"),
    )
}
"""Every model name ``saac.bench`` accepts."""


def model_spec(name: str) -> ModelSpec:
    return MODELS[validation.choice("model", name, sorted(MODELS))]
