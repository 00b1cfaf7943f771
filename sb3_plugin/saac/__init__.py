"""saac: stochastic activation actor-critic methods for Gymnasium and stable-baselines3.

The paper's Atari / CarRacing / BipedalWalker environments (section 5.1) on a native core,
registered with Gymnasium on import.
"""

from __future__ import annotations

import torch  # noqa: F401  (libtorch must be loaded before the extension links against it)

from saac import _core
from saac.algos import A2C, PPO, NoiseRolloutBuffer, RecurrentA2C
from saac.envs import (
    CropResize,
    CueRecall,
    DiscretizeActions,
    GroupedSubprocVecEnv,
    ObservationNormalizer,
    SaacAtariEnv,
    StochasticFrameSkip,
    make_car_racing,
    register_envs,
)

from saac.policies import (
    A3CLSTMPolicy,
    FSA3CPolicy,
    FullyStochasticActPolicy,
    HPA3CPolicy,
    NNA3CPolicy,
    NoisyNetPolicy,
    PaperConvTrunk,
    RecurrentStochasticPolicy,
    SA3CPolicy,
    StochasticActPolicy,
    value_variance,
)

CAR_RACING_ACTIONS = _core.ActionTable.car_racing().values
"""The default CarRacing table, rows [steer, gas, brake]; names in ``CAR_RACING_ACTION_NAMES``."""
CAR_RACING_ACTION_NAMES: list[str] = _core.ActionTable.car_racing_names()

__version__ = "0.1.0"

__all__ = [
    "A2C",
    "RecurrentA2C",
    "A3CLSTMPolicy",
    "FSA3CPolicy",
    "HPA3CPolicy",
    "NNA3CPolicy",
    "RecurrentStochasticPolicy",
    "SA3CPolicy",
    "PPO",
    "FullyStochasticActPolicy",
    "NoiseRolloutBuffer",
    "NoisyNetPolicy",
    "PaperConvTrunk",
    "StochasticActPolicy",
    "value_variance",
    "CAR_RACING_ACTIONS",
    "CAR_RACING_ACTION_NAMES",
    "CropResize",
    "CueRecall",
    "DiscretizeActions",
    "GroupedSubprocVecEnv",
    "ObservationNormalizer",
    "SaacAtariEnv",
    "StochasticFrameSkip",
    "make_car_racing",
    "register_envs",
]

register_envs()
