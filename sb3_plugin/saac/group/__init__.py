"""Many runs in one process: ``R`` runs of one algorithm and one set of settings trained as one
batched network (``saac.nn.grouped``), each run with its own envs, seeds, generators, buffer,
callbacks and checkpoints, so that each run trains as it would alone (to float rounding) while
the CPU works on batches ``R`` times wider.

``group_for(models, randomness)`` gives the group of saac models that can train together
(:class:`DQNGroup` for ``saac.DQN``'s DQN, greedy DQN, SA-DQN and NN-DQN; :class:`QRDQNGroup`
for ``saac.QRDQN``'s QRDQN, SA-QRDQN and NN-QRDQN; :class:`RecurrentA2CGroup` for the A3C-LSTM
family of ``saac.RecurrentA2C``); ``can_group(model)``
says whether a model's algorithm and policy can. ``randomness[r]`` is run ``r``'s generators,
:meth:`RunRandomness.capture` taken right after its model was built or loaded::

    import gymnasium as gym
    import saac
    from saac.group import RunRandomness, group_for

    models, rngs = [], []
    for seed in range(3):
        models.append(saac.DQN("SA-DQN", saac.MinAtarVecEnv("saac/MinAtar-Breakout-v0", 1), defaults="minatar",
                               learning_starts=100, seed=seed))
        rngs.append(RunRandomness.capture())
    group_for(models, rngs).learn(400)
    print([m.num_timesteps for m in models])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from saac.group import dqn, recurrent
from saac.group.base import RunRandomness, group_modules, on_cpu, reads_model
from saac.group.dqn import DQNGroup, QRDQNGroup
from saac.group.recurrent import RecurrentA2CGroup

ALGORITHMS = ("DQN", "QRDQN", "RecurrentA2C")
"""The saac algorithms whose runs can train in a group (by class name, as ``saac.bench``'s
models name them)."""


def _groups() -> list[tuple[type, type, Any]]:
    from saac.algos.dqn import DQN
    from saac.algos.qrdqn import QRDQN
    from saac.algos.recurrent_a2c import RecurrentA2C

    return [(DQN, DQNGroup, dqn.groupable), (QRDQN, QRDQNGroup, dqn.groupable),
            (RecurrentA2C, RecurrentA2CGroup, recurrent.groupable)]  # fmt: skip


def can_group(model: Any) -> bool:
    """Whether ``model`` (a saac algorithm) can train in a group (``group_for``): its algorithm is
    one of :data:`ALGORITHMS`, its policy has grouped layers and it trains on the CPU."""
    return on_cpu(model) and any(type(model) is algo and ok(model) for algo, _, ok in _groups())


def group_for(models: Sequence[Any], randomness: Sequence[RunRandomness]) -> Any:
    """The group that trains ``models`` (one algorithm, one set of settings) together;
    ``randomness[r]``: run ``r``'s generators. ValueError where they cannot group."""
    models = list(models)
    if not models:
        raise ValueError("models must hold at least one model")
    for algo, group, _ in _groups():
        if all(type(m) is algo for m in models):
            return group(models, randomness)
    kinds = sorted({type(m).__name__ for m in models})
    raise ValueError(
        f"models of {kinds} cannot train in a group: groups train saac.DQN (DQN, Greedy-DQN, SA-DQN, NN-DQN), "
        "saac.QRDQN and saac.RecurrentA2C models, all of one algorithm; train the others alone (group 1)"
    )


__all__ = [
    "ALGORITHMS",
    "DQNGroup",
    "QRDQNGroup",
    "RecurrentA2CGroup",
    "RunRandomness",
    "can_group",
    "group_for",
    "group_modules",
    "reads_model",
]
