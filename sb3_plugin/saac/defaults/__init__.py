"""Every named set of settings, one module per source, over one :class:`Hyperparams` base:
the paper's A3C-LSTM (``paper_a3c``), Lillicrap et al.'s DDPG (``lillicrap_ddpg``), Fujimoto et
al.'s TD3 (``fujimoto_td3``), MinAtar's DQN (``minatar_dqn``), Revisiting Rainbow's MinAtar DQN (``revisiting_rainbow_dqn``) and ACER's (``acer``). SB3's own
defaults are the ``"sb3"`` set of every ``defaults=``."""

from saac.defaults.acer import ACER_DEFAULTS, ACERHyperparams
from saac.defaults.base import Hyperparams
from saac.defaults.fujimoto_td3 import FUJIMOTO_TD3, TD3_DEFAULTS, TD3Hyperparams
from saac.defaults.lillicrap_ddpg import DDPG_DEFAULTS, LILLICRAP_DDPG, DDPGHyperparams
from saac.defaults.minatar_dqn import DQN_DEFAULTS, MINATAR_DQN, MinAtarDQNHyperparams
from saac.defaults.paper_a3c import PAPER_A3C, A3CHyperparams
from saac.defaults.revisiting_rainbow_dqn import REVISITING_RAINBOW_DQN, RevisitingRainbowDQNHyperparams

__all__ = [
    "ACER_DEFAULTS",
    "DDPG_DEFAULTS",
    "DQN_DEFAULTS",
    "FUJIMOTO_TD3",
    "LILLICRAP_DDPG",
    "MINATAR_DQN",
    "PAPER_A3C",
    "REVISITING_RAINBOW_DQN",
    "TD3_DEFAULTS",
    "A3CHyperparams",
    "ACERHyperparams",
    "DDPGHyperparams",
    "Hyperparams",
    "MinAtarDQNHyperparams",
    "RevisitingRainbowDQNHyperparams",
    "TD3Hyperparams",
]
