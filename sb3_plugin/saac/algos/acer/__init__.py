"""``saac.ACER``: actor-critic with experience replay and the paper's SACER / NN-ACER (section 4.2)."""

from saac.algos.acer import losses
from saac.algos.acer.acer import ACER, ACER_DEFAULTS, REPLAY_NOISE, ACERHyperparams
from saac.algos.acer.buffer import SegmentSamples, TrajectoryReplayBuffer
from saac.algos.acer.losses import *  # noqa: F403  (ACER's estimators, as losses lists them)

__all__ = ["ACER", "ACER_DEFAULTS", "ACERHyperparams", "REPLAY_NOISE", "SegmentSamples", "TrajectoryReplayBuffer"]
__all__ += losses.__all__
