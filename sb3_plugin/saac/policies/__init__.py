"""SB3 policies: feed-forward actor-critic with stochastic activations, NoisyNet heads."""

from saac.policies.feedforward import (
    INFERENCE_MODES,
    FullyStochasticActPolicy,
    NoisyNetPolicy,
    StochasticActPolicy,
    StochasticLatent,
    value_variance,
)
from saac.policies.trunks import PaperConvTrunk

__all__ = [
    "INFERENCE_MODES",
    "FullyStochasticActPolicy",
    "NoisyNetPolicy",
    "PaperConvTrunk",
    "StochasticActPolicy",
    "StochasticLatent",
    "value_variance",
]
