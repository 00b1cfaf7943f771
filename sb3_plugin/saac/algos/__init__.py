"""Algorithm extensions SB3 lacks for stochastic activations, one package per family
(``algos/<name>/<name>.py``, as SB3 lays them out)."""

from saac.algos.a2c import A2C
from saac.algos.acer import ACER
from saac.algos.ddpg import DDPG
from saac.algos.dqn import DQN
from saac.algos.ppo import PPO
from saac.algos.qrdqn import QRDQN
from saac.algos.recurrent_a2c import RecurrentA2C
from saac.algos.td3 import TD3
from saac.noise_replay import NoiseRolloutBuffer

__all__ = ["A2C", "ACER", "DDPG", "DQN", "PPO", "QRDQN", "NoiseRolloutBuffer", "RecurrentA2C", "TD3"]
