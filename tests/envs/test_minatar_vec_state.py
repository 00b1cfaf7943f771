"""``MinAtarVecEnv.save_env_state`` / ``restore_env_state``: a vec env restored mid-episode goes
on exactly as the saved one (observations, rewards, dones, the finished episodes' returns and
lengths), and a model's training state carries it, so an on-policy run (A2C, PPO,
RecurrentA2C) resumed from ``model.save`` + ``save_training_state`` equals the uninterrupted run."""

from __future__ import annotations

import io

import numpy as np
import pytest
import torch

import saac
from saac import MinAtarVecEnv


def _steps(env: MinAtarVecEnv, actions: np.ndarray) -> list:
    out = []
    for a in actions:
        obs, rew, done, infos = env.step(a)
        out.append((obs, rew, done, [(i.get("episode", {}).get("r"), i.get("episode", {}).get("l")) for i in infos]))
    return out


@pytest.mark.parametrize("game", ["Breakout", "Seaquest", "SpaceInvaders"])
def test_a_restored_vec_env_goes_on_exactly_as_the_saved_one(game):
    rng = np.random.default_rng(0)
    n_actions = MinAtarVecEnv(game).action_space.n
    env = MinAtarVecEnv(game, 3, seed=1, max_episode_steps=200)
    env.reset()
    _steps(env, rng.integers(0, n_actions, (250, 3)))
    state = env.save_env_state()
    other = MinAtarVecEnv(game, 3, seed=99, max_episode_steps=200)
    other.reset()
    obs = other.restore_env_state(state)
    assert np.array_equal(obs, env._last_obs)
    actions = rng.integers(0, n_actions, (600, 3))
    a, b = _steps(env, actions), _steps(other, actions)
    assert sum(d.sum() for _, _, d, _ in a) >= 3  # episodes ended (and were reset) after the restore
    for t, (x, y) in enumerate(zip(a, b)):
        assert np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1]) and np.array_equal(x[2], y[2]), t
        assert x[3] == y[3], t  # the finished episodes' returns and lengths count the steps before the restore


def test_the_seeds_pending_for_the_next_reset_come_along():
    env = MinAtarVecEnv("Breakout", 2)
    env.seed(5)
    state = env.save_env_state()
    other = MinAtarVecEnv("Breakout", 2)
    other.restore_env_state(state)
    assert np.array_equal(other.reset(), MinAtarVecEnv("Breakout", 2, seed=5).reset())


def test_a_state_of_another_vec_env_is_refused_naming_the_state():
    state = MinAtarVecEnv("Breakout", 2, seed=0).save_env_state()
    for other in (
        MinAtarVecEnv("Asterix", 2),
        MinAtarVecEnv("Breakout", 3),
        MinAtarVecEnv("Breakout", 2, sticky_action_prob=0.0),
    ):
        with pytest.raises(ValueError, match="invalid state"):
            other.restore_env_state(state)
    with pytest.raises(ValueError, match="invalid state"):
        MinAtarVecEnv("Breakout", 2).restore_env_state({"core": state["core"][:-3], "seeds": [None, None]})
    with pytest.raises(ValueError, match="invalid state"):
        MinAtarVecEnv("Breakout", 2).restore_env_state("not a state")  # type: ignore[arg-type]


ON_POLICY = {
    "A2C": (saac.A2C, "SA-A2C", {"n_steps": 5}),
    "PPO": (saac.PPO, "MlpPolicy", {"n_steps": 16, "batch_size": 16, "n_epochs": 2}),
    "RecurrentA2C": (saac.RecurrentA2C, "SA3C", {"n_steps": 5}),
}


@pytest.mark.parametrize("name", list(ON_POLICY))
def test_an_on_policy_model_resumed_mid_episode_equals_the_uninterrupted_one(name):
    algo, variant, kwargs = ON_POLICY[name]
    model = algo(variant, MinAtarVecEnv("Breakout", 2, seed=3), seed=1, **kwargs)
    model.learn(160)
    checkpoint, training_state = io.BytesIO(), io.BytesIO()
    model.save(checkpoint)
    model.save_training_state(training_state)
    assert not all(model._last_episode_starts)  # episodes under way at the checkpoint
    model.learn(320, reset_num_timesteps=False)
    checkpoint.seek(0)
    training_state.seek(0)
    resumed = algo.load(checkpoint, env=MinAtarVecEnv("Breakout", 2, seed=3))
    restarted = resumed.load_training_state(training_state)
    assert not restarted.any()
    resumed.learn(320, reset_num_timesteps=False)
    want, got = model.policy.state_dict(), resumed.policy.state_dict()
    unequal = [k for k in want if not torch.equal(want[k], got[k])]
    assert not unequal, unequal
