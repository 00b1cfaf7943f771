"""SB3 policies: feed-forward actor-critic with stochastic activations, NoisyNet heads, the
A3C-LSTM family, the DDPG actors, ACER and the DQN family's Q-networks; each family's name aliases sit beside it (``POLICY_ALIASES``)."""

from saac.policies.acer import ACER_POLICY_ALIASES, ACER_VARIANTS, ACERPolicy, NNACERPolicy, SACERPolicy
from saac.policies.ddpg import (
    DDPG_POLICY_ALIASES,
    DDPG_VARIANTS,
    TD3_POLICY_ALIASES,
    TD3_VARIANTS,
    DeterministicActorPolicy,
    ParamNoisePolicy,
    StochasticActor,
    StochasticActorPolicy,
)
from saac.policies.dqn import (
    DQN_POLICY_ALIASES,
    DQN_VARIANTS,
    QRDQN_POLICY_ALIASES,
    QRDQN_VARIANTS,
    DeterministicQPolicy,
    DeterministicQuantilePolicy,
    NoisyQPolicy,
    NoisyQuantilePolicy,
    StochasticQNetwork,
    StochasticQPolicy,
    StochasticQuantilePolicy,
)
from saac.policies.feedforward import (
    POLICY_ALIASES,
    FullyStochasticActPolicy,
    NoisyNetPolicy,
    StochasticActPolicy,
    StochasticLatent,
)
from saac.policies.minatar import MinAtarConvTrunk, MinAtarTrunk
from saac.policies.recurrent import (
    POLICY_ALIASES as RECURRENT_POLICY_ALIASES,
)
from saac.policies.recurrent import (
    VARIANTS,
    A3CLSTMPolicy,
    DropoutA3CPolicy,
    FSA3CPolicy,
    HPA3CPolicy,
    NNA3CPolicy,
    RecurrentState,
    RecurrentStochasticPolicy,
    SA3CPolicy,
)
from saac.policies.trunks import PaperConvTrunk

__all__ = [
    "ACER_POLICY_ALIASES",
    "ACER_VARIANTS",
    "ACERPolicy",
    "NNACERPolicy",
    "SACERPolicy",
    "A3CLSTMPolicy",
    "DropoutA3CPolicy",
    "DDPG_POLICY_ALIASES",
    "DDPG_VARIANTS",
    "DeterministicActorPolicy",
    "DeterministicQPolicy",
    "DeterministicQuantilePolicy",
    "DQN_POLICY_ALIASES",
    "DQN_VARIANTS",
    "FSA3CPolicy",
    "FullyStochasticActPolicy",
    "HPA3CPolicy",
    "NNA3CPolicy",
    "NoisyNetPolicy",
    "NoisyQPolicy",
    "NoisyQuantilePolicy",
    "MinAtarConvTrunk",
    "MinAtarTrunk",
    "PaperConvTrunk",
    "ParamNoisePolicy",
    "POLICY_ALIASES",
    "QRDQN_POLICY_ALIASES",
    "QRDQN_VARIANTS",
    "RECURRENT_POLICY_ALIASES",
    "RecurrentState",
    "RecurrentStochasticPolicy",
    "SA3CPolicy",
    "StochasticActor",
    "StochasticActorPolicy",
    "StochasticActPolicy",
    "StochasticQNetwork",
    "StochasticQPolicy",
    "StochasticQuantilePolicy",
    "StochasticLatent",
    "TD3_POLICY_ALIASES",
    "TD3_VARIANTS",
    "VARIANTS",
]
