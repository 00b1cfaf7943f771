"""``saac.group.RecurrentA2CGroup`` against the same runs alone (real SB3 loops, MinAtar
Breakout, torch autograd): for A3C-LSTM, SA3C, FSA3C, HPA3C (CReLU, as the minatar-study preset)
and NN-A3C, run ``r`` of a group takes every action the run alone takes and ends with its
parameters to ``PARAM_TOL``; so do a group of one, the episode loss norm with clamped
probabilities, episodes cut by a time limit (their bootstrap reads the run's written model), a
run that stops early (the others go on) and a callback that reads its run's model. Runs that
cannot group are refused, and a diverged run is named.

``PARAM_TOL`` (absolute, on float32 parameters of magnitude up to about 1): the group's batched
GEMMs and grouped convolution sum in another order than the ungrouped ``mm`` and convolution,
and its LSTM cell adds its two GEMMs apart where torch's fused cell does not, so each update's
gradient differs in the last bits; over the updates here the parameters stay within about
1e-7 of the runs alone. A rounding difference can also cross a kink of the network (a CReLU or
ReLU input at 0: one seen at 8e-9 in HPA3C's tenth update of seed 0) and change that element's
gradient, after which Adam moves the parameters apart by up to the learning rate per update;
the budgets here (8 updates) stay short of the one seen."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback

import saac
from saac.group import RecurrentA2CGroup, RunRandomness, can_group, group_for
from saac.policies.minatar import MinAtarTrunk

pytestmark = pytest.mark.usefixtures("one_torch_thread")

PARAM_TOL = 1e-6
"""How far a grouped run's parameters may end from the run alone (see the module docstring)."""
N_ENVS, N_STEPS = 4, 5
STEPS = 8 * N_ENVS * N_STEPS  # 8 updates
SMALL = {"features_extractor_class": MinAtarTrunk, "lstm_hidden_size": 32, "sa_width": 32}
VARIANTS = ["A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C"]


def make(variant: str, seed: int, env_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> saac.RecurrentA2C:
    """A small MinAtar Breakout run of ``variant`` (the minatar-study preset's settings, shrunk)."""
    policy_kwargs = {**SMALL, **({"crelu": True} if variant == "HPA3C" else {}), **kwargs.pop("policy_kwargs", {})}
    env = saac.MinAtarVecEnv("saac/MinAtar-Breakout-v0", N_ENVS, **(env_kwargs or {}))
    return saac.RecurrentA2C(
        variant, env, n_steps=N_STEPS, learning_rate=1e-3, gamma=0.99, gae_lambda=1.0, seed=seed, policy_kwargs=policy_kwargs,
        **kwargs,
    )  # fmt: skip


class StepLog(BaseCallback):
    """Each step's actions, values and truncations, as ``_record_step`` hands them to the
    callbacks; returns False at step ``stop_at``. Reads no model (the group writes none for it)."""

    def __init__(self, stop_at: int | None = None) -> None:
        super().__init__()
        self.stop_at = stop_at
        self.actions: list[np.ndarray] = []
        self.values: list[torch.Tensor] = []
        self.truncations = 0

    def reads_model(self, event: str) -> bool:
        return False

    def _on_step(self) -> bool:
        self.actions.append(np.array(self.locals["acts"]))
        self.values.append(self.locals["values"].clone())
        self.truncations += sum(bool(i.get("TimeLimit.truncated")) for i in self.locals["infos"])
        return self.stop_at is None or self.n_calls < self.stop_at


class ModelReader(BaseCallback):
    """Snapshots its model's NN-A3C value head: the noise of the update at every rollout's start,
    the weights at every rollout's end (a callback without ``reads_model``: the group writes the
    model before each of its events)."""

    def __init__(self) -> None:
        super().__init__()
        self.noise: list[torch.Tensor] = []
        self.seen: list[torch.Tensor] = []

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        self.noise.append(self.model.policy.value_net.eps_w.clone())

    def _on_rollout_end(self) -> None:
        self.seen.append(self.model.policy.value_net.mu_w.detach().clone())


def alone_and_grouped(
    variant: str,
    seeds: list[int],
    steps: int = STEPS,
    callbacks: Callable[[], list[Any]] | None = None,
    prepare: Callable[[Any], None] | None = None,
    **kwargs: Any,
) -> tuple[list[Any], list[Any], list[Any], list[Any]]:
    """Each seed's run alone (built and learned on its own) and the same runs as one group:
    (models alone, their callbacks, models grouped, their callbacks); ``callbacks()`` makes the
    runs' callbacks (a list, one per seed; default a :class:`StepLog` each); ``prepare(model)``
    runs on every model once built (drawing nothing)."""
    make_cbs = callbacks or (lambda: [StepLog() for _ in seeds])
    alone, alone_cbs = [], make_cbs()
    for seed, cb in zip(seeds, alone_cbs):
        model = make(variant, seed, **kwargs)
        if prepare is not None:
            prepare(model)
        model.learn(steps, callback=cb)
        alone.append(model)
    grouped, rngs = [], []
    for seed in seeds:
        grouped.append(make(variant, seed, **kwargs))
        if prepare is not None:
            prepare(grouped[-1])
        rngs.append(RunRandomness.capture())
    group_cbs = make_cbs()
    group = group_for(grouped, rngs)
    assert isinstance(group, RecurrentA2CGroup)
    group.learn(steps, callbacks=group_cbs)
    return alone, alone_cbs, grouped, group_cbs


def assert_same_runs(alone: list[Any], alone_cbs: list[StepLog], grouped: list[Any], group_cbs: list[StepLog]) -> None:
    for r, (a, ca, g, cg) in enumerate(zip(alone, alone_cbs, grouped, group_cbs)):
        assert g.num_timesteps == a.num_timesteps and g._n_updates == a._n_updates, f"run {r}"
        assert len(cg.actions) == len(ca.actions), f"run {r}: {len(cg.actions)} steps grouped, {len(ca.actions)} alone"
        for t, (x, y) in enumerate(zip(ca.actions, cg.actions)):
            np.testing.assert_array_equal(y, x, err_msg=f"run {r}, step {t}: actions differ")
        np.testing.assert_allclose(torch.stack(cg.values).numpy(), torch.stack(ca.values).numpy(), atol=1e-5, err_msg=f"run {r}")
        np.testing.assert_array_equal(g._last_obs, a._last_obs, err_msg=f"run {r}")
        want, got = a.policy.state_dict(), g.policy.state_dict()
        for name in want:
            err = (got[name] - want[name]).abs().max().item()
            assert err <= PARAM_TOL, f"run {r}: {name} is {err:.2e} from the run alone"
        for name in ("h", "c", "z"):
            torch.testing.assert_close(getattr(g._last_state, name), getattr(a._last_state, name), rtol=0, atol=1e-5)
        ga, aa = g.policy.optimizer.state_dict()["state"], a.policy.optimizer.state_dict()["state"]
        assert ga.keys() == aa.keys() and all(float(ga[k]["step"]) == float(aa[k]["step"]) for k in aa), f"run {r}: Adam's state"


@pytest.mark.parametrize("variant", VARIANTS)
def test_each_run_of_a_group_acts_and_learns_as_the_run_alone(variant: str) -> None:
    assert_same_runs(*alone_and_grouped(variant, [0, 1, 2, 3]))


def test_a_group_of_one_is_the_run_alone() -> None:
    assert_same_runs(*alone_and_grouped("SA3C", [5]))


def test_episode_loss_norm_clamped_probabilities_and_clipping_are_each_run_s_own() -> None:
    # probabilities start near 1/3 (three actions): a clamp at 0.333 bites on some; a 0.5 norm clips every update
    runs = alone_and_grouped("SA3C", [0, 1], loss_norm="episode", max_grad_norm=0.5, policy_kwargs={"prob_clamp": 0.333})
    assert_same_runs(*runs)


def frozen_conv(model: Any) -> None:
    model.policy.features_extractor.cnn[0].requires_grad_(False)


def test_a_frozen_layer_stays_without_optimizer_state_as_alone() -> None:
    runs = alone_and_grouped("SA3C", [0, 1], steps=2 * N_ENVS * N_STEPS, prepare=frozen_conv)
    for m in runs[2]:
        conv = m.policy.features_extractor.cnn[0]
        assert conv.weight not in m.policy.optimizer.state and m.policy.lstm.weight_ih in m.policy.optimizer.state
    assert_same_runs(*runs)


def test_a_time_limit_s_bootstrap_reads_the_run_s_written_model() -> None:
    runs = alone_and_grouped("FSA3C", [0, 1], env_kwargs={"max_episode_steps": 7})
    assert all(cb.truncations > 0 for cb in runs[1]), "no episode was cut: the test checks nothing"
    assert_same_runs(*runs)


def test_a_run_that_stops_ends_as_alone_and_the_others_go_on() -> None:
    stop_at = 2 * N_STEPS + 3  # in its third rollout
    alone, alone_cbs, grouped, group_cbs = alone_and_grouped(
        "SA3C", [0, 1, 2], callbacks=lambda: [StepLog(), StepLog(stop_at), StepLog()]
    )
    assert grouped[1].num_timesteps == stop_at * N_ENVS and grouped[1]._n_updates == 2
    assert grouped[0].num_timesteps == grouped[2].num_timesteps == STEPS
    assert_same_runs(alone, alone_cbs, grouped, group_cbs)


def test_a_callback_that_reads_the_model_sees_its_run_s_parameters() -> None:
    _, alone_cbs, _, group_cbs = alone_and_grouped("NN-A3C", [0, 1], callbacks=lambda: [ModelReader(), ModelReader()])
    for r, (ca, cg) in enumerate(zip(alone_cbs, group_cbs)):
        assert len(cg.seen) == len(ca.seen) == STEPS // (N_ENVS * N_STEPS)
        for k, (x, y) in enumerate(zip(ca.seen, cg.seen)):
            assert (y - x).abs().max().item() <= PARAM_TOL, f"run {r}, rollout {k}: the model read is not the run's"
        for k, (x, y) in enumerate(zip(ca.noise, cg.noise)):
            torch.testing.assert_close(y, x, rtol=0, atol=0, msg=f"run {r}, rollout {k}: the update's noise is not the run's")


def test_runs_that_cannot_group_are_refused_naming_why() -> None:
    sa = make("SA3C", 0)
    dropout = make("Dropout-A3C", 0)
    box = saac.RecurrentA2C("SA3C", gym.make("Pendulum-v1"), n_steps=N_STEPS, seed=0, policy_kwargs={"lstm_hidden_size": 8})
    assert can_group(sa) and not can_group(dropout) and not can_group(box)
    rng = [RunRandomness.capture()]
    with pytest.raises(ValueError, match=r"variant must be one of .*'Dropout-A3C'"):
        RecurrentA2CGroup([dropout], rng)
    with pytest.raises(ValueError, match=r"action_space must be Discrete .*Box"):
        RecurrentA2CGroup([box], rng)
    sa.async_rollout = True
    assert not can_group(sa)
    with pytest.raises(ValueError, match="async_rollout must be False"):
        RecurrentA2CGroup([sa], rng)
    sa.async_rollout = False
    other = make("SA3C", 1, ent_coef=0.02)
    with pytest.raises(ValueError, match=r"ent_coef is 0\.02 in run 1"):
        RecurrentA2CGroup([sa, other], rng * 2)
    with pytest.raises(ValueError, match="randomness must hold one RunRandomness per model"):
        RecurrentA2CGroup([sa, make("SA3C", 1)], rng)


def test_a_diverged_run_is_named() -> None:
    models, rngs = [], []
    for seed in range(2):
        models.append(make("A3C-LSTM", seed))
        rngs.append(RunRandomness.capture())
    with torch.no_grad():
        models[1].policy.value_net.bias.fill_(float("nan"))
    with pytest.raises(FloatingPointError, match=r"run 1 of the group\): the loss is not finite at update 1"):
        group_for(models, rngs).learn(N_ENVS * N_STEPS)
