"""saac: stochastic activation actor-critic methods for Gymnasium and stable-baselines3.

The paper's Atari / CarRacing / BipedalWalker environments (section 5.1) and MinAtar on a native
core, registered with Gymnasium on import; the stochastic activation policies and the algorithms
that train them: ``A2C`` / ``PPO`` with noise replay, ``RecurrentA2C`` (the A3C-LSTM family),
``DDPG`` / ``TD3`` (SDDPG, PN-DDPG, SA-TD3), ``ACER`` (SACER, NN-ACER), ``DQN`` / ``QRDQN``
(SA-DQN, NN-DQN); ``saac.eval`` for inference and ``saac.bench`` for the paper's protocol.
"""

import importlib.metadata as _metadata

import torch as _torch  # noqa: F401  (libtorch must be loaded before the extension links against it)

from saac import _core, envs
from saac.algos import A2C, ACER, DDPG, DQN, PPO, QRDQN, TD3, NoiseRolloutBuffer, RecurrentA2C
from saac.callbacks import ActivationProbe
from saac.defaults import PAPER_A3C
from saac.envs import *  # noqa: F403  (the environments, wrappers and vector envs, as saac.envs lists them)
from saac.eval import value_variance
from saac.policies import (
    A3CLSTMPolicy,
    ACERPolicy,
    DeterministicActorPolicy,
    DeterministicQPolicy,
    DropoutA3CPolicy,
    FSA3CPolicy,
    FullyStochasticActPolicy,
    HPA3CPolicy,
    MinAtarConvTrunk,
    MinAtarTrunk,
    NNA3CPolicy,
    NNACERPolicy,
    NoisyNetPolicy,
    NoisyQPolicy,
    PaperConvTrunk,
    ParamNoisePolicy,
    RecurrentStochasticPolicy,
    SA3CPolicy,
    SACERPolicy,
    StochasticActor,
    StochasticActorPolicy,
    StochasticActPolicy,
    StochasticQPolicy,
)

CAR_RACING_ACTIONS = _core.ActionTable.car_racing().values
"""The default CarRacing table, rows [steer, gas, brake]; names in ``CAR_RACING_ACTION_NAMES``."""
CAR_RACING_ACTION_NAMES: list[str] = _core.ActionTable.car_racing_names()

__version__ = _metadata.version("saac")  # the wheel's, i.e. Cargo.toml's [workspace.package] version

__all__ = [
    "A2C",
    "ACER",
    "ACERPolicy",
    "NNACERPolicy",
    "SACERPolicy",
    "DDPG",
    "TD3",
    "DQN",
    "QRDQN",
    "DeterministicQPolicy",
    "NoisyQPolicy",
    "StochasticQPolicy",
    "DeterministicActorPolicy",
    "ParamNoisePolicy",
    "StochasticActor",
    "StochasticActorPolicy",
    "PAPER_A3C",
    "RecurrentA2C",
    "A3CLSTMPolicy",
    "DropoutA3CPolicy",
    "FSA3CPolicy",
    "HPA3CPolicy",
    "NNA3CPolicy",
    "RecurrentStochasticPolicy",
    "SA3CPolicy",
    "PPO",
    "FullyStochasticActPolicy",
    "NoiseRolloutBuffer",
    "NoisyNetPolicy",
    "MinAtarConvTrunk",
    "MinAtarTrunk",
    "PaperConvTrunk",
    "StochasticActPolicy",
    "value_variance",
    "CAR_RACING_ACTIONS",
    "CAR_RACING_ACTION_NAMES",
    "ActivationProbe",
]
__all__ += envs.__all__

envs.register_envs()
