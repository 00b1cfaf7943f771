"""``saac.ACER``: actor-critic with experience replay and the paper's SACER / NN-ACER (section 4.2)."""

from saac.algos.acer.acer import ACER, ACER_DEFAULTS, ACERHyperparams
from saac.algos.acer.buffer import SegmentSamples, TrajectoryReplayBuffer
from saac.algos.acer.losses import (
    ACERLoss,
    acer_loss,
    acer_policy_objective,
    kl_gradient,
    retrace_targets,
    truncated_importance_weights,
    trust_region_projection,
)

__all__ = [
    "ACER",
    "ACER_DEFAULTS",
    "ACERHyperparams",
    "ACERLoss",
    "SegmentSamples",
    "TrajectoryReplayBuffer",
    "acer_loss",
    "acer_policy_objective",
    "kl_gradient",
    "retrace_targets",
    "trust_region_projection",
    "truncated_importance_weights",
]
