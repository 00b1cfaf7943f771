"""SB3 policies: feed-forward actor-critic with stochastic activations, NoisyNet heads, the
A3C-LSTM family, the DDPG actors, ACER and the DQN family's Q-networks; each family's variant
table (``saac.registry.Variants``) sits beside its policies (``A2C_FAMILY`` ... ``QRDQN_FAMILY``).
Every family's SA layer is configured by one settings type, :class:`SALayer`, its width by one
policy keyword, ``sa_width`` (:data:`SA_WIDTH`)."""

from saac.policies.acer import ACER_FAMILY, ACER_VARIANTS, ACERPolicy, NNACERPolicy, SACERPolicy
from saac.policies.ddpg import (
    DDPG_FAMILY,
    DDPG_VARIANTS,
    TD3_FAMILY,
    TD3_VARIANTS,
    ActorPolicy,
    DeterministicActorPolicy,
    ParamNoisePolicy,
    StochasticActor,
    StochasticActorPolicy,
)
from saac.policies.dqn import (
    DQN_FAMILY,
    DQN_VARIANTS,
    QRDQN_FAMILY,
    QRDQN_VARIANTS,
    DeterministicQPolicy,
    DeterministicQuantilePolicy,
    NoisyQPolicy,
    NoisyQuantilePolicy,
    QNetworkPolicy,
    QuantileNetworkPolicy,
    StochasticQNetwork,
    StochasticQPolicy,
    StochasticQuantilePolicy,
)
from saac.policies.feedforward import (
    A2C_FAMILY,
    POLICY_ALIASES,
    PPO_FAMILY,
    FullyStochasticActPolicy,
    NoisyNetPolicy,
    StochasticActPolicy,
    StochasticLatent,
)
from saac.policies.layers import SA_WIDTH, SALayer
from saac.policies.minatar import MinAtarConvTrunk, MinAtarTrunk
from saac.policies.recurrent import (
    RECURRENT_FAMILY,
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
    "A2C_FAMILY",
    "ACER_FAMILY",
    "DDPG_FAMILY",
    "DQN_FAMILY",
    "PPO_FAMILY",
    "QRDQN_FAMILY",
    "RECURRENT_FAMILY",
    "TD3_FAMILY",
    "ACER_VARIANTS",
    "ACERPolicy",
    "NNACERPolicy",
    "SACERPolicy",
    "A3CLSTMPolicy",
    "DropoutA3CPolicy",
    "DDPG_VARIANTS",
    "ActorPolicy",
    "DeterministicActorPolicy",
    "DeterministicQPolicy",
    "DeterministicQuantilePolicy",
    "DQN_VARIANTS",
    "FSA3CPolicy",
    "FullyStochasticActPolicy",
    "HPA3CPolicy",
    "NNA3CPolicy",
    "NoisyNetPolicy",
    "NoisyQPolicy",
    "NoisyQuantilePolicy",
    "QNetworkPolicy",
    "QuantileNetworkPolicy",
    "MinAtarConvTrunk",
    "MinAtarTrunk",
    "PaperConvTrunk",
    "ParamNoisePolicy",
    "POLICY_ALIASES",
    "QRDQN_VARIANTS",
    "RecurrentState",
    "RecurrentStochasticPolicy",
    "SA_WIDTH",
    "SA3CPolicy",
    "SALayer",
    "StochasticActor",
    "StochasticActorPolicy",
    "StochasticActPolicy",
    "StochasticQNetwork",
    "StochasticQPolicy",
    "StochasticQuantilePolicy",
    "StochasticLatent",
    "TD3_VARIANTS",
    "VARIANTS",
]
