"""``saac.group.DQNGroup``: run r of a group acts and learns as the same run alone.

A group of one is the run alone bit for bit (a batched GEMM of one matrix is the GEMM). In a
group of R > 1 the batched GEMMs (``bmm`` / ``baddbmm``, a grouped convolution) may sum each dot
product in another order than the unbatched ones, so float32 results differ in their last bits:
after the first 50 updates the parameters agree within ``EARLY_TOL`` = 1e-6 (measured: ~3e-8).
Later the difference can grow by steps: a ReLU whose input lies within that rounding of 0 passes
a gradient in one run and not in the other, and RMSprop turns the tiny difference of a rarely
active weight into a step of about the learning rate (measured: 3e-5 after 150 updates, 3e-3
after 300, on one run of three). So the parameters are compared after the first updates, and
the actions and rewards of every step of the first ``K`` (a greedy action flips only where two
Q-values tie within that difference)."""

from __future__ import annotations

import io
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback

import saac
from saac.group import RunRandomness, can_group, group_for

ENV = "saac/MinAtar-Breakout-v0"
STEPS, START = 300, 100
EARLY = START + 50  # the env step after the first 50 updates (one per step after the START random steps)
EARLY_TOL = 1e-6
K = STEPS


def make(variant: str, seed: int, **kw: object) -> saac.DQN:
    extra: dict[str, object] = {"exploration_steps": 200} if variant in ("DQN",) else {}
    extra.update({"target_update_interval": 100, **kw})
    return saac.DQN(
        variant, saac.MinAtarVecEnv(ENV, 1), defaults="minatar", learning_starts=START, buffer_size=2000, seed=seed, **extra
    )


def params(m: saac.DQN) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in m.policy.parameters()])


def built(
    variant: str, seeds: list[int], maker: Callable[..., Any] | None = None, **kw: object
) -> tuple[list[Any], list[RunRandomness]]:
    models, rngs = [], []
    for s in seeds:
        models.append((maker or make)(variant, s, **kw))
        rngs.append(RunRandomness.capture())  # right after building: the globals hold what the run alone starts from
    return models, rngs


class Early(BaseCallback):
    """The online and target parameters at env step ``EARLY`` (it reads the model: no ``reads_model``)."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: list[torch.Tensor] = []

    def _on_step(self) -> bool:
        if self.num_timesteps == EARLY:
            self.seen = [
                params(self.model),
                torch.cat([p.detach().flatten() for p in self.model.policy.target.parameters()]),
            ]
        return True


def assert_same_runs(
    alone: list[saac.DQN], grouped: list[saac.DQN], early: list[tuple[Early, Early]], tol: float = EARLY_TOL
) -> None:
    for (a, g), (ea, eg) in zip(zip(alone, grouped), early):
        assert a.num_timesteps == g.num_timesteps and a._n_updates == g._n_updates
        assert a.exploration_rate == g.exploration_rate
        pos = min(a.replay_buffer.pos, K)
        np.testing.assert_array_equal(a.replay_buffer.actions[:pos], g.replay_buffer.actions[:pos])
        np.testing.assert_array_equal(a.replay_buffer.rewards[:pos], g.replay_buffer.rewards[:pos])
        np.testing.assert_array_equal(a.replay_buffer.dones[:pos], g.replay_buffer.dones[:pos])
        assert ea.seen and eg.seen
        for x, y in zip(ea.seen, eg.seen):
            assert (x - y).abs().max().item() <= tol


def trained_alone(
    variant: str, seeds: list[int], steps: int = STEPS, maker: Callable[..., Any] | None = None, **kw: object
) -> tuple[list[Any], list[Early]]:
    models, early = [], []
    for s in seeds:
        m, cb = (maker or make)(variant, s, **kw), Early()
        m.learn(steps, callback=cb)
        models.append(m)
        early.append(cb)
    return models, early


@pytest.mark.parametrize("variant", ["DQN", "Greedy-DQN", "SA-DQN", "NN-DQN"])
def test_group_of_four_trains_each_run_as_alone(variant: str) -> None:
    torch.set_num_threads(1)
    alone, early_alone = trained_alone(variant, [0, 1, 2, 3])
    models, rngs = built(variant, [0, 1, 2, 3])
    early = [Early() for _ in models]
    group_for(models, rngs).learn(STEPS, callbacks=early)
    assert_same_runs(alone, models, list(zip(early_alone, early)))
    # the runs differ from one another (each its own seed): the comparison is not of four copies
    assert (params(models[0]) - params(models[1])).abs().max().item() > 1e-3


def test_group_of_one_is_the_run_alone_bit_for_bit() -> None:
    alone, early_alone = trained_alone("SA-DQN", [7], steps=300)
    models, rngs = built("SA-DQN", [7])
    early = [Early()]
    group_for(models, rngs).learn(300, callbacks=early)
    assert_same_runs(alone, models, list(zip(early_alone, early)), tol=0.0)
    assert torch.equal(params(alone[0]), params(models[0]))


class Snapshots(BaseCallback):
    """Copies the online parameters at every 20th rollout start (no ``reads_model``: the group
    must write the model before each of its events)."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: list[torch.Tensor] = []
        self.rollouts = 0

    def _on_rollout_start(self) -> None:
        self.rollouts += 1
        if self.rollouts % 20 == 0:
            self.seen.append(params(self.model).clone())

    def _on_step(self) -> bool:
        return True


class StopAt(BaseCallback):
    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        return self.num_timesteps < self.steps

    def reads_model(self, event: str) -> bool:
        return False


def test_a_callback_sees_the_runs_current_model_and_a_stopped_run_leaves_the_others() -> None:
    alone_cb, alone = Snapshots(), make("SA-DQN", 3)
    alone.learn(EARLY + 20, callback=alone_cb)
    stopper = make("SA-DQN", 4)
    stopper.learn(STEPS, callback=StopAt(130))
    models, rngs = built("SA-DQN", [3, 4])
    group_cb = Snapshots()
    group_for(models, rngs).learn(EARLY + 20, callbacks=[group_cb, StopAt(130)])
    assert len(group_cb.seen) == len(alone_cb.seen) >= 5
    for a, g in zip(alone_cb.seen, group_cb.seen):
        assert (a - g).abs().max().item() <= EARLY_TOL
    assert models[1].num_timesteps == stopper.num_timesteps == 130
    assert (params(models[1]) - params(stopper)).abs().max().item() <= EARLY_TOL  # written out as it stopped
    assert models[0].num_timesteps == EARLY + 20


def test_a_group_resumes_from_its_runs_checkpoints_and_training_states(tmp_path) -> None:
    first, rngs = built("NN-DQN", [5, 6])
    group_for(first, rngs).learn(START + 30)
    models, resumed = [], []
    for r, m in enumerate(first):
        with rngs[r].active():  # the run's own generators are the ones its training state records
            m.save(tmp_path / f"run{r}.zip")
            buf = io.BytesIO()
            m.save_training_state(buf)
        loaded = saac.DQN.load(tmp_path / f"run{r}.zip", env=saac.MinAtarVecEnv(ENV, 1))
        buf.seek(0)
        loaded.load_training_state(buf)
        models.append(loaded)
        resumed.append(RunRandomness.capture())
    early = [Early() for _ in models]
    group_for(models, resumed).learn(EARLY - START - 30 + 20, callbacks=early, reset_num_timesteps=False)  # SB3: that many more
    going_on, early_alone = trained_alone("NN-DQN", [5, 6], steps=EARLY + 20)
    for m in models:
        assert m.num_timesteps == EARLY + 20
    assert_same_runs(going_on, models, list(zip(early_alone, early)))


def test_runs_that_cannot_group_are_refused_with_the_setting_named() -> None:
    a, b = make("SA-DQN", 0), make("SA-DQN", 1, batch_size=16)
    with pytest.raises(ValueError, match="batch_size"):
        group_for([a, b], [RunRandomness.capture(), RunRandomness.capture()])
    with pytest.raises(ValueError, match="one RunRandomness per model"):
        group_for([a], [])
    c = make("NN-DQN", 2)
    with pytest.raises(ValueError, match="variant_name"):
        group_for([a, c], [RunRandomness.capture(), RunRandomness.capture()])
    qr = saac.QRDQN("SA-QRDQN", saac.MinAtarVecEnv(ENV, 1), learning_starts=10)
    assert can_group(a) and can_group(qr)
    with pytest.raises(ValueError, match="cannot train in a group"):  # one algorithm per group
        group_for([a, qr], [RunRandomness.capture(), RunRandomness.capture()])
    with pytest.raises(ValueError, match="n_quantiles"):
        qr2 = saac.QRDQN("SA-QRDQN", saac.MinAtarVecEnv(ENV, 1), learning_starts=10, policy_kwargs={"n_quantiles": 8})
        group_for([qr, qr2], [RunRandomness.capture(), RunRandomness.capture()])
    with pytest.raises(ValueError, match="callbacks must hold one callback"):
        group_for([a], [RunRandomness.capture()]).learn(10, callbacks=[None, None])
    a.device = torch.device("cuda")  # as a model built on a GPU says it (nothing runs there)
    assert not can_group(a)
    with pytest.raises(ValueError, match="a group trains on the CPU"):
        group_for([a], [RunRandomness.capture()])


def make_qr(variant: str, seed: int) -> saac.QRDQN:
    extra: dict[str, object] = {"exploration_steps": 200} if variant == "QRDQN" else {}
    return saac.QRDQN(variant, saac.MinAtarVecEnv(ENV, 1), defaults="minatar", learning_starts=START, buffer_size=2000,
                      seed=seed, target_update_interval=100, policy_kwargs={"n_quantiles": 16}, **extra)  # fmt: skip


@pytest.mark.parametrize("variant", ["QRDQN", "SA-QRDQN", "NN-QRDQN"])
def test_a_qrdqn_group_of_four_trains_each_run_as_alone(variant: str) -> None:
    torch.set_num_threads(1)
    alone, early_alone = trained_alone(variant, [0, 1, 2, 3], maker=make_qr)
    models, rngs = built(variant, [0, 1, 2, 3], maker=make_qr)
    early = [Early() for _ in models]
    group_for(models, rngs).learn(STEPS, callbacks=early)
    assert_same_runs(alone, models, list(zip(early_alone, early)))
    assert (params(models[0]) - params(models[1])).abs().max().item() > 1e-3
    assert all(a._n_updates == g._n_updates > 0 for a, g in zip(alone, models))
