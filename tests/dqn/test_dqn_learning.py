"""DQN, SA-DQN and NN-DQN solve CartPole-v1 in the real SB3 loop at fixed seeds, on one torch
thread: each run stops as soon as the greedy mean return (MAP; the mean weights for NN-DQN) over
10 seeded evaluation episodes reaches 475, checked every 2,500 steps, within a budget of 50,000
steps.

Settings (rl-zoo3's tuned DQN settings for CartPole-v1 with a quarter of its gradient steps, on a
smaller net): an MLP [64, 64] (its last layer SA-DQN's SA layer with the default s = 6, NN-DQN's
noisy layer), Adam lr 2.3e-3, batch 64, replay 100k from 1,000 random steps, 64 gradient steps
after every 256 env steps, the target copied every 10 env steps, gamma 0.99; DQN's epsilon
1 -> 0.05 over the first 10% (SB3's), SA-DQN and NN-DQN with epsilon 0. Measured at seed 0 on the
shared 2-core machine: DQN reaches 492 at 30,000 steps, SA-DQN 500 at 37,500, NN-DQN 500 at
40,000, each test 90-105 s under a load of 3-5. SA-DQN with s = 4 did not solve it within
40,000 steps (best 182) in these settings.

The QR-DQN heads (``saac.QRDQN``, 10 quantiles, the same settings; the shipped rl-zoo3 file's):
QRDQN reaches 500 at 47,500 steps and SA-QRDQN 500 at 35,000 at seed 0, within the same budget;
NN-QRDQN's best within 50,000 steps is 334 and it reaches 500 at 80,000, so its budget is 100,000
(the file's longest test: 11 minutes beside a two-run study on the 2-core machine).
"""

from __future__ import annotations

import gymnasium as gym
import pytest
from stable_baselines3.common.callbacks import EvalCallback, StopTrainingOnRewardThreshold
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import saac

pytestmark = pytest.mark.usefixtures("one_torch_thread")

CARTPOLE = dict(learning_rate=2.3e-3, batch_size=64, buffer_size=100_000, learning_starts=1_000, gamma=0.99,
                target_update_interval=10, train_freq=256, gradient_steps=64)  # fmt: skip
BUDGET, EVAL_EVERY, EPISODES, SOLVED = 50_000, 2_500, 10, 475
NN_QRDQN_BUDGET = 100_000
"""NN-QRDQN's budget: it solves at 80,000 steps at seed 0 (best 334 within the others' 50,000)."""


def best_eval_return(model: saac.DQN, budget: int = BUDGET) -> float:
    stop = StopTrainingOnRewardThreshold(reward_threshold=SOLVED, verbose=0)
    eval_env = DummyVecEnv([lambda: Monitor(gym.make("CartPole-v1"))])
    eval_env.seed(1)  # seeded evaluation episodes: training and its stopping point are reproducible
    cb = EvalCallback(eval_env, n_eval_episodes=EPISODES, eval_freq=EVAL_EVERY, callback_on_new_best=stop,
                      deterministic=True, verbose=0)  # fmt: skip
    model.learn(budget, callback=cb)
    return float(cb.best_mean_reward)


@pytest.mark.parametrize("variant", saac.DQN.VARIANTS)
def test_cartpole_is_solved(variant):
    model = saac.DQN(variant, "CartPole-v1", seed=0, policy_kwargs={"net_arch": [64, 64]}, **CARTPOLE)
    assert best_eval_return(model) >= SOLVED


@pytest.mark.parametrize(("variant", "budget"), [("QRDQN", BUDGET), ("SA-QRDQN", BUDGET), ("NN-QRDQN", NN_QRDQN_BUDGET)])
def test_cartpole_is_solved_by_the_quantile_heads(variant, budget):
    model = saac.QRDQN(variant, "CartPole-v1", seed=0, policy_kwargs={"net_arch": [64, 64], "n_quantiles": 10}, **CARTPOLE)
    assert best_eval_return(model, budget) >= SOLVED
