"""Learning in the real SB3 loop, on budgets that fit CI (2 cores): each run stops as soon as
the mean greedy (MAP) return over 20 evaluation episodes reaches the threshold."""

from __future__ import annotations

import gymnasium as gym
import pytest
import stable_baselines3 as sb3
from stable_baselines3.common.callbacks import EvalCallback, StopTrainingOnRewardThreshold
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor

import saac

A2C_CARTPOLE = dict(n_steps=8, learning_rate=1e-3, ent_coef=0.0)
PPO_CARTPOLE = dict(n_steps=32, batch_size=256, gae_lambda=0.8, gamma=0.98, n_epochs=10, ent_coef=0.0, learning_rate=1e-3)
SMALL = dict(latent_dim=64)


def best_eval_return(model, env_id: str, threshold: float, budget: int, eval_every: int) -> float:
    stop = StopTrainingOnRewardThreshold(reward_threshold=threshold, verbose=0)
    cb = EvalCallback(
        Monitor(gym.make(env_id)), n_eval_episodes=20, eval_freq=max(eval_every // model.n_envs, 1),
        callback_on_new_best=stop, deterministic=True, verbose=0,
    )  # fmt: skip
    model.learn(budget, callback=cb)
    return float(cb.best_mean_reward)


@pytest.mark.parametrize(
    "algo,policy,hyper",
    [
        (saac.A2C, "StochasticActPolicy", A2C_CARTPOLE),
        (saac.A2C, "FullyStochasticActPolicy", A2C_CARTPOLE),
        (saac.A2C, "NoisyNetPolicy", A2C_CARTPOLE),
        (saac.PPO, "StochasticActPolicy", PPO_CARTPOLE),
    ],
    ids=["a2c-sa", "a2c-fsa", "a2c-noisynet", "ppo-sa"],
)
def test_cartpole_reaches_475(algo, policy, hyper):
    model = algo(policy, make_vec_env("CartPole-v1", n_envs=8, seed=0), seed=0, policy_kwargs=SMALL, **hyper)
    assert best_eval_return(model, "CartPole-v1", 475, budget=150_000, eval_every=10_000) >= 475


def test_plain_sb3_a2c_runs_and_learns_with_the_policy():
    """SB3's own A2C resamples the noise in the update instead of replaying it; it still learns."""
    model = sb3.A2C(
        saac.StochasticActPolicy, make_vec_env("CartPole-v1", n_envs=8, seed=0), seed=0, policy_kwargs=SMALL, **A2C_CARTPOLE
    )
    assert best_eval_return(model, "CartPole-v1", 475, budget=150_000, eval_every=10_000) >= 475


def test_pendulum_box_actions_learn_with_ppo():
    model = saac.PPO(
        "StochasticActPolicy", make_vec_env("Pendulum-v1", n_envs=4, seed=0), seed=0,
        n_steps=1024, gae_lambda=0.95, gamma=0.9, n_epochs=10, ent_coef=0.0, learning_rate=1e-3,
        policy_kwargs=dict(latent_dim=64, sigma=0.05),
    )  # fmt: skip
    # a random policy scores about -1200; -400 is a pendulum swung up and held most of the time
    assert best_eval_return(model, "Pendulum-v1", -400, budget=100_000, eval_every=12_288) >= -400
