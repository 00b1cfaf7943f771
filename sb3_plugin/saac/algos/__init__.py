"""Algorithm extensions SB3 lacks for stochastic activations."""

from saac.algos.a2c import A2C
from saac.algos.buffers import NoiseRolloutBuffer
from saac.algos.ppo import PPO
from saac.algos.recurrent_a2c import RecurrentA2C

__all__ = ["A2C", "PPO", "NoiseRolloutBuffer", "RecurrentA2C"]
