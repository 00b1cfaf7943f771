"""The paper's A3C-LSTM settings and Lillicrap et al.'s DDPG settings, as ``saac.paper`` named them;
their home is ``saac.defaults`` (one module per source)."""

from saac.defaults import DDPG_DEFAULTS, LILLICRAP_DDPG, PAPER_A3C, A3CHyperparams, DDPGHyperparams, Hyperparams

__all__ = ["DDPG_DEFAULTS", "LILLICRAP_DDPG", "PAPER_A3C", "A3CHyperparams", "DDPGHyperparams", "Hyperparams"]
