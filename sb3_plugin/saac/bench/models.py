"""The models the protocol compares (paper sections 4-5): the recurrent A3C-LSTM family on
``saac.RecurrentA2C``, the feed-forward policies on ``saac.A2C``, the DDPG family
(DDPG, SDDPG, PN-DDPG) on ``saac.DDPG`` with its TD3 twins on ``saac.TD3``, and the ACER family
(ACER, SACER, NN-ACER) on ``saac.ACER``, and the DQN family (DQN, SA-DQN, NN-DQN) on ``saac.DQN``
with its QR-DQN twins on ``saac.QRDQN``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from saac import validation

ALGOS = ("RecurrentA2C", "A2C", "DDPG", "TD3", "ACER", "DQN", "QRDQN")
"""The saac algorithms a model can be trained by."""
ON_POLICY = ("RecurrentA2C", "A2C")
OFF_POLICY = ("DDPG", "TD3")
DISCRETE_ONLY = ("ACER", "DQN", "QRDQN")
VALUE_BASED = ("DQN", "QRDQN")


@dataclass(frozen=True)
class ModelSpec:
    """One model of the comparison.

    :param algo: the ``saac`` algorithm that trains it (one of ``ALGOS``).
    :param policy: the policy name or variant the algorithm takes.
    :param policy_kwargs: fixed keyword arguments that make the variant.
    :param stochastic_activation: it samples activations (the sampled schemes of Table 3 are
        meaningful; on-policy models also get the value variance and votes of Fig. 3-5).
    :param algo_kwargs: fixed keyword arguments of the algorithm that make the model (the DQN
        family's exploration controls: ``epsilon_greedy``, the epsilon schedule).
    """

    name: str
    algo: str
    policy: str
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    stochastic_activation: bool = False
    algo_kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def recurrent(self) -> bool:
        return self.algo == "RecurrentA2C"

    @property
    def off_policy(self) -> bool:
        """Trained from a replay buffer on a Box action space (the DDPG family, Table 4's left half)."""
        return self.algo in OFF_POLICY

    @property
    def discrete_only(self) -> bool:
        """Trained on Discrete action spaces only (the ACER family, Table 4's right half; the DQN family)."""
        return self.algo in DISCRETE_ONLY

    @property
    def value_based(self) -> bool:
        """A Q-network trained from a replay buffer (the DQN family): its values are ``max_a Q``."""
        return self.algo in VALUE_BASED

    @property
    def probes(self) -> bool:
        """Fig. 3-5's probes apply: sampled activations read by a value head (on-policy models; the DQN
        family's value is ``max_a Q``)."""
        return self.stochastic_activation and not self.off_policy


MODELS: dict[str, ModelSpec] = {
    s.name: s
    for s in (
        ModelSpec("A3C-LSTM", "RecurrentA2C", "A3C-LSTM"),
        ModelSpec("SA3C", "RecurrentA2C", "SA3C", stochastic_activation=True),
        ModelSpec("FSA3C", "RecurrentA2C", "FSA3C", stochastic_activation=True),
        ModelSpec("HPA3C", "RecurrentA2C", "HPA3C", stochastic_activation=True),
        ModelSpec("NN-A3C", "RecurrentA2C", "NN-A3C"),
        ModelSpec("Dropout-A3C", "RecurrentA2C", "Dropout-A3C", stochastic_activation=True),
        ModelSpec("A2C", "A2C", "StochasticActPolicy", {"stochastic": "none"}),
        ModelSpec("SA-A2C", "A2C", "StochasticActPolicy", {"stochastic": "half"}, True),
        ModelSpec("FSA-A2C", "A2C", "StochasticActPolicy", {"stochastic": "full"}, True),
        ModelSpec("HP-A2C", "A2C", "StochasticActPolicy", {"stochastic": "hp"}, True),
        ModelSpec("NN-A2C", "A2C", "NoisyNetPolicy"),
        ModelSpec("Dropout-A2C", "A2C", "StochasticActPolicy", {"stochastic": "dropout"}, True),
        ModelSpec("DDPG", "DDPG", "DDPG"),
        ModelSpec("SDDPG", "DDPG", "SDDPG", stochastic_activation=True),
        ModelSpec("PN-DDPG", "DDPG", "PN-DDPG"),
        ModelSpec("TD3", "TD3", "TD3"),
        ModelSpec("SA-TD3", "TD3", "SA-TD3", stochastic_activation=True),
        ModelSpec("PN-TD3", "TD3", "PN-TD3"),
        ModelSpec("ACER", "ACER", "ACER"),
        ModelSpec("SACER", "ACER", "SACER", stochastic_activation=True),
        ModelSpec("NN-ACER", "ACER", "NN-ACER"),
        ModelSpec("DQN", "DQN", "DQN"),
        ModelSpec("SA-DQN", "DQN", "SA-DQN", stochastic_activation=True),
        ModelSpec("NN-DQN", "DQN", "NN-DQN"),
        # the DQN family's exploration controls: DQN's network acting greedily after the random warm-up frames
        # (no epsilon, no noise), and epsilon-greedy DQN with a short schedule (1 -> 0.01 over 10k frames)
        ModelSpec("Greedy-DQN", "DQN", "DQN", algo_kwargs={"epsilon_greedy": False}),
        ModelSpec("Eps10k-DQN", "DQN", "DQN", algo_kwargs={"exploration_final_eps": 0.01, "exploration_steps": 10_000}),
        ModelSpec("QRDQN", "QRDQN", "QRDQN"),
        ModelSpec("SA-QRDQN", "QRDQN", "SA-QRDQN", stochastic_activation=True),
        ModelSpec("NN-QRDQN", "QRDQN", "NN-QRDQN"),
    )
}
"""Every model name ``saac.bench`` accepts."""


def model_spec(name: str) -> ModelSpec:
    return MODELS[validation.choice("model", name, sorted(MODELS))]
