"""ACER, SACER and NN-ACER learn CartPole-v1 in the real SB3 loop at fixed seeds, on one torch
thread: each run stops as soon as the greedy (MAP; mean weights for NN-ACER) mean return over 10
seeded evaluation episodes reaches its threshold, checked every 6,000 steps.

Settings (ACER's defaults except the network's size): 4 envs, n_steps 20, replay ratio 4 from 1,000
stored steps, buffer 50,000, c 10, delta 1, alpha 0.99, RMSprop lr 7e-4, q_coef 0.5, entropy 0.01,
clip 10, gamma 0.99; an MLP [64, 64] and a shared layer of 64 (SACER's sigma the paper's 0.0498).
Budget 120,000 steps each. Measured at seed 0 on one busy shared core (SACER replaying the stored
noise, the entropy bonus inside the trust region): ACER reaches 490 at 42,000 steps (about 50 s),
SACER 494 at 54,000 (about 65 s), NN-ACER 431 at 30,000 (about 45 s); seeds 1 and 2 pass too, all
within 54,000 steps.
"""

from __future__ import annotations

import gymnasium as gym
import pytest
from stable_baselines3.common.callbacks import EvalCallback, StopTrainingOnRewardThreshold
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import saac

pytestmark = pytest.mark.usefixtures("one_torch_thread")

CARTPOLE = dict(n_steps=20, policy_kwargs=dict(latent_dim=64, net_arch=[64, 64]))
BUDGET, EVAL_EVERY, EPISODES = 120_000, 6_000, 10


def best_eval_return(model: saac.ACER, threshold: float) -> float:
    stop = StopTrainingOnRewardThreshold(reward_threshold=threshold, verbose=0)
    eval_env = DummyVecEnv([lambda: Monitor(gym.make("CartPole-v1"))])
    eval_env.seed(1)  # seeded evaluation episodes: training and its stopping point are reproducible
    cb = EvalCallback(
        eval_env, n_eval_episodes=EPISODES, eval_freq=EVAL_EVERY // model.n_envs,
        callback_on_new_best=stop, deterministic=True, verbose=0,
    )  # fmt: skip
    model.learn(BUDGET, callback=cb)
    return float(cb.best_mean_reward)


@pytest.mark.parametrize("variant,threshold", [("ACER", 475), ("SACER", 475), ("NN-ACER", 400)])
def test_cartpole_is_solved(variant, threshold):
    model = saac.ACER(variant, make_vec_env("CartPole-v1", n_envs=4, seed=0), seed=0, **CARTPOLE)
    assert best_eval_return(model, threshold) >= threshold
