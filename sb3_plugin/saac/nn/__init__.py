"""Torch modules that own the parameters of the stochastic units; the Rust core computes.

Every unit takes its noise from torch's default generator (``torch.manual_seed`` and SB3's
``set_random_seed`` control it) or from an explicit tensor, to replay a rollout's samples.
Noise has its own switch, ``noise_enabled``, independent of ``train()`` / ``eval()``: SB3 runs
rollouts in eval mode, where the paper's agents still sample.
"""

from saac.nn.units import (
    ACTIVATIONS,
    STOCHASTIC_MODES,
    BernoulliDropout,
    CReLU,
    DropoutActivation,
    HierarchicalPriorActivation,
    NoisyLinear,
    StochasticActivation,
    sigma_from,
)

__all__ = [
    "ACTIVATIONS",
    "STOCHASTIC_MODES",
    "BernoulliDropout",
    "CReLU",
    "DropoutActivation",
    "HierarchicalPriorActivation",
    "NoisyLinear",
    "StochasticActivation",
    "sigma_from",
]
