"""The DDPG family learns Pendulum-v1 in the real SB3 loop, on budgets that fit CI (2 cores).

Each run stops as soon as the mean greedy (MAP) return over 10 evaluation episodes reaches
-250 (a random policy scores about -1200; -250 is the pendulum swung up and held from most
starts). With the settings below seeds 0, 1 and 2 of every variant got there within 4k-7k
steps; the budget of 15k leaves room for slower seeds.
"""

from __future__ import annotations

import gymnasium as gym
import pytest
from stable_baselines3.common.callbacks import EvalCallback, StopTrainingOnRewardThreshold
from stable_baselines3.common.monitor import Monitor

import saac

PENDULUM = dict(learning_rate=1e-3, gamma=0.98, learning_starts=1_000, batch_size=128, buffer_size=50_000)
THRESHOLD, BUDGET = -250.0, 15_000


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def best_eval_return(model) -> float:
    stop = StopTrainingOnRewardThreshold(reward_threshold=THRESHOLD, verbose=0)
    cb = EvalCallback(Monitor(gym.make("Pendulum-v1")), n_eval_episodes=10, eval_freq=1_000,
                      callback_on_new_best=stop, deterministic=True, verbose=0)  # fmt: skip
    model.learn(BUDGET, callback=cb)
    return float(cb.best_mean_reward)


@pytest.mark.parametrize(
    "algo,variant",
    [(saac.DDPG, "DDPG"), (saac.DDPG, "SDDPG"), (saac.DDPG, "PN-DDPG"), (saac.TD3, "SA-TD3")],
    ids=["ddpg-ou", "sddpg", "pn-ddpg", "sa-td3"],
)
def test_pendulum_reaches_minus_250_within_15k_steps(algo, variant):
    """Each variant with its default exploration: OU noise, sampled activations (sigma 0.0498),
    adaptive parameter noise (sigma0 = delta = 0.2), sampled activations with TD3's updates."""
    model = algo(variant, "Pendulum-v1", seed=0, policy_kwargs=dict(net_arch=[64, 64]), **PENDULUM)
    assert best_eval_return(model) >= THRESHOLD
