"""``saac.DQN``: SB3's DQN with SA-DQN, NN-DQN and DQN (exploration noise in the Q-network)."""

from saac.algos.dqn.dqn import DQN, QExplorationMixin
from saac.defaults import DQN_DEFAULTS, MINATAR_DQN
from saac.policies.dqn import DQN_VARIANTS

__all__ = ["DQN", "DQN_DEFAULTS", "DQN_VARIANTS", "MINATAR_DQN", "QExplorationMixin"]
