"""SB3 policies: feed-forward actor-critic with stochastic activations, NoisyNet heads."""

from saac.policies.feedforward import (
    INFERENCE_MODES,
    FullyStochasticActPolicy,
    NoisyNetPolicy,
    StochasticActPolicy,
    StochasticLatent,
    value_variance,
)
from saac.policies.recurrent import (
    POLICIES as RECURRENT_POLICIES,
    VARIANTS,
    A3CLSTMPolicy,
    FSA3CPolicy,
    HPA3CPolicy,
    NNA3CPolicy,
    RecurrentState,
    RecurrentStochasticPolicy,
    SA3CPolicy,
)
from saac.policies.trunks import PaperConvTrunk

__all__ = [
    "RECURRENT_POLICIES",
    "VARIANTS",
    "A3CLSTMPolicy",
    "FSA3CPolicy",
    "HPA3CPolicy",
    "NNA3CPolicy",
    "RecurrentState",
    "RecurrentStochasticPolicy",
    "SA3CPolicy",
    "INFERENCE_MODES",
    "FullyStochasticActPolicy",
    "NoisyNetPolicy",
    "PaperConvTrunk",
    "StochasticActPolicy",
    "StochasticLatent",
    "value_variance",
]
