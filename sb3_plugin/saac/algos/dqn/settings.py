"""MinAtar's DQN settings as ``saac.algos.dqn.settings`` named them; their home is
``saac.defaults.minatar_dqn``."""

from saac.defaults.minatar_dqn import DQN_DEFAULTS, MINATAR_DQN, MinAtarDQNHyperparams

__all__ = ["DQN_DEFAULTS", "MINATAR_DQN", "MinAtarDQNHyperparams"]
