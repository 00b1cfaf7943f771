"""``defaults="revisiting_rainbow"``: Revisiting Rainbow's MinAtar DQN settings (Obando-Ceron &
Castro 2021: Adam lr 2.5e-4 eps 3.125e-4, an update every 4 frames, the target copied every 1000,
1000 random frames, epsilon 1 -> 0.01 over the next 250k) fill what is not given, for saac.DQN and
saac.QRDQN; the ``dqn-minatar5`` preset that uses them runs end to end at a tiny budget."""

from __future__ import annotations

import pytest
import torch

import saac
from saac import MinAtarVecEnv
from saac.bench import RunOptions, from_preset, run
from saac.defaults import REVISITING_RAINBOW_DQN


@pytest.mark.parametrize("algo", [saac.DQN, saac.QRDQN])
def test_the_set_fills_optimizer_schedule_and_replay_where_not_given(algo):
    model = algo("DQN" if algo is saac.DQN else "QRDQN", MinAtarVecEnv("Breakout", 1, seed=0), defaults="revisiting_rainbow")
    c = REVISITING_RAINBOW_DQN
    opt = model.policy.optimizer
    assert type(opt) is torch.optim.Adam and opt.defaults["eps"] == c.adam_eps and opt.defaults["lr"] == c.learning_rate
    assert (model.train_freq.frequency, model.gradient_steps, model.target_update_interval) == (4, 1, 1000)
    assert (model.learning_starts, model.buffer_size, model.batch_size, model.gamma) == (1000, 100_000, 32, 0.99)
    assert (model.exploration_initial_eps, model.exploration_final_eps, model.exploration_steps) == (1.0, 0.01, 250_000)
    assert model.max_grad_norm == float("inf")
    given = algo(
        "DQN" if algo is saac.DQN else "QRDQN", MinAtarVecEnv("Breakout", 1), defaults="revisiting_rainbow",
        target_update_interval=50, policy_kwargs={"optimizer_class": torch.optim.SGD},
    )  # fmt: skip
    assert given.target_update_interval == 50 and type(given.policy.optimizer) is torch.optim.SGD


def test_epsilon_follows_the_250k_schedule_after_the_random_frames():
    model = saac.DQN("DQN", MinAtarVecEnv("Breakout", 1, seed=0), defaults="revisiting_rainbow", seed=0)
    model.learn(1)  # sets up the logger and the schedules
    for t, eps in ((1000, 1.0), (1000 + 125_000, 0.505), (1000 + 250_000, 0.01), (2_000_000, 0.01)):
        model.num_timesteps = t
        model._on_step()
        assert model.exploration_rate == pytest.approx(eps)


def test_the_noise_variants_take_the_set_without_epsilon():
    model = saac.DQN("SA-DQN", MinAtarVecEnv("Breakout", 1, seed=0), defaults="revisiting_rainbow")
    assert not model.epsilon_greedy and type(model.policy.optimizer) is torch.optim.Adam


def test_the_five_games_preset_runs_every_model_end_to_end(tmp_path):
    cfg = from_preset(
        "dqn-minatar5", envs=["saac/MinAtar-Freeway-v0"], runs=1, frames=400, learning_starts=100, buffer_size=500,
        val_every=50, val_episodes=1, test_seeds=1, test_episodes=1, max_eval_steps=30, variance_checkpoints=2,
        variance_steps=10, vote_states=2,
    )  # fmt: skip
    assert cfg.models == ["DQN", "Greedy-DQN", "SA-DQN", "NN-DQN"] and cfg.dqn_defaults == "revisiting_rainbow"
    out = run(cfg, tmp_path, RunOptions(executor="inline", progress=False))
    assert [o["status"] for o in out] == ["done"] * 4
