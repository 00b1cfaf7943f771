"""RecurrentA2C's async rollout: half the envs step while the network acts for the other half,
and every env sees exactly the synchronous trajectory."""

from __future__ import annotations

import multiprocessing as mp

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import saac
from saac.envs.vec import GroupSteppingVecEnv

SMALL = dict(lstm_hidden_size=32, head_dim=32, net_arch=[32])
FORK = "fork" if "fork" in mp.get_all_start_methods() else None  # workers start in well under a second, not in seconds


def grouped_cue_env(n_envs: int = 8, n_workers: int = 2, time_limit: int | None = None):
    kwargs = (
        {} if time_limit is None else dict(wrapper_class=gym.wrappers.TimeLimit, wrapper_kwargs={"max_episode_steps": time_limit})
    )
    return make_vec_env(
        "saac/CueRecall-v0", n_envs=n_envs, seed=0, env_kwargs={"delay": 2},
        vec_env_cls=saac.GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": n_workers, "start_method": FORK}, **kwargs,
    )  # fmt: skip


def rollouts(variant: str, async_rollout: bool, updates: int = 3, **env_kwargs) -> tuple[list[dict[str, np.ndarray]], dict]:
    """The buffer of each of ``updates`` rollouts, and the parameters after them."""
    model = saac.RecurrentA2C(
        variant, grouped_cue_env(**env_kwargs), seed=0, n_steps=6, policy_kwargs=SMALL, async_rollout=async_rollout
    )
    out = []
    try:
        for _ in range(updates):
            model.learn(model.n_envs * model.n_steps, reset_num_timesteps=False)
            buf = model.rollout_buffer
            fields = ("obs", "actions", "rewards", "episode_starts", "values", "log_probs", "noise")
            out.append({k: np.copy(getattr(buf, k)) for k in fields if getattr(buf, k) is not None})
        return out, {k: v.clone() for k, v in model.policy.state_dict().items()}
    finally:
        model.env.close()


@pytest.mark.parametrize(
    ("variant", "env_kwargs"),
    [("SA3C", {}), ("HPA3C", {"time_limit": 3}), ("Dropout-A3C", {"n_envs": 7, "n_workers": 3})],
    ids=["SA3C", "HPA3C-time-limit", "Dropout-A3C-7-envs-3-workers"],
)
def test_async_rollout_gives_each_env_the_synchronous_trajectory(one_torch_thread, variant, env_kwargs):
    sync, sync_params = rollouts(variant, False, **env_kwargs)
    asyn, async_params = rollouts(variant, True, **env_kwargs)
    for t, (a, b) in enumerate(zip(sync, asyn)):
        assert a.keys() == b.keys()
        for k in ("obs", "actions", "rewards", "episode_starts", "noise"):
            if k in a:  # the same draws, actions and observations, step for step (rewards hold the truncation bootstrap)
                np.testing.assert_array_equal(a[k], b[k], err_msg=f"rollout {t}: {k}")
        for k in ("values", "log_probs"):  # half batches may round the GEMMs differently
            np.testing.assert_allclose(a[k], b[k], atol=1e-5, err_msg=f"rollout {t}: {k}")
    if env_kwargs.get("time_limit"):
        assert np.any(sync[0]["episode_starts"][1:]), "the time limit cut no episode"
    for k, v in sync_params.items():
        torch.testing.assert_close(async_params[k], v, atol=1e-5, rtol=1e-5)


def test_group_steps_match_a_whole_step():
    env, whole = grouped_cue_env(n_envs=6, n_workers=2), grouped_cue_env(n_envs=6, n_workers=2)
    try:
        assert isinstance(env, GroupSteppingVecEnv)
        assert env.step_groups == [range(0, 3), range(3, 6)]
        np.testing.assert_array_equal(env.reset(), whole.reset())
        rng = np.random.default_rng(0)
        for _ in range(10):
            actions = rng.integers(env.action_space.n, size=6)
            env.step_async_group(1, actions[3:])  # the second group first: the groups are independent
            env.step_async_group(0, actions[:3])
            first, second = env.step_wait_group(0), env.step_wait_group(1)
            obs, rewards, dones, _ = whole.step(actions)
            np.testing.assert_array_equal(np.concatenate([first[0], second[0]]), obs)
            np.testing.assert_array_equal(np.concatenate([first[1], second[1]]), rewards)
            np.testing.assert_array_equal(np.concatenate([first[2], second[2]]), dones)
        with pytest.raises(ValueError, match="step group 0 has 3 envs, got 2 actions"):
            env.step_async_group(0, actions[:2])
        with pytest.raises(ValueError, match="group must be an int in"):
            env.step_async_group(2, actions[:3])
    finally:
        env.close()
        whole.close()


def test_async_rollout_refuses_an_env_that_cannot_step_in_groups():
    env = make_vec_env("saac/CueRecall-v0", n_envs=4, seed=0)
    with pytest.raises(ValueError, match=r"GroupedSubprocVecEnv with n_workers >= 2.*got DummyVecEnv"):
        saac.RecurrentA2C("SA3C", env, async_rollout=True, policy_kwargs=SMALL)
    with pytest.raises(ValueError, match="async_rollout must be True or False"):
        saac.RecurrentA2C("SA3C", env, async_rollout="yes", policy_kwargs=SMALL)  # type: ignore[arg-type]


class _StopAt(BaseCallback):
    def __init__(self, step: int) -> None:
        super().__init__()
        self.stop_at = step

    def _on_step(self) -> bool:
        return self.n_calls < self.stop_at


def stopped_then_continued(async_rollout: bool, stop_at: int) -> tuple[int, np.ndarray, dict[str, np.ndarray]]:
    """A learn stopped by a callback at step ``stop_at``, then one more rollout: the steps done,
    the observation the stop left, and the continued rollout's buffer."""
    model = saac.RecurrentA2C("SA3C", grouped_cue_env(), seed=0, n_steps=6, policy_kwargs=SMALL, async_rollout=async_rollout)
    try:
        model.learn(1000, callback=_StopAt(stop_at))
        stopped, last_obs = model.num_timesteps, np.copy(model._last_obs)
        model.learn(model.n_envs * model.n_steps, reset_num_timesteps=False)
        assert model.rollout_buffer.pos == model.n_steps
        buf = model.rollout_buffer
        return stopped, last_obs, {k: np.copy(getattr(buf, k)) for k in ("obs", "actions", "rewards", "episode_starts", "noise")}
    finally:
        model.env.close()


@pytest.mark.parametrize(("stop_at", "in_flight"), [(3, True), (6, False)], ids=["mid-rollout", "last-step"])
def test_a_callback_stopping_an_async_rollout_leaves_the_envs_and_the_last_observation_in_step(
    one_torch_thread, stop_at, in_flight
):
    """Stopped at step 3 of 6, the envs' step 4 is in flight: it lands and counts, and the run goes
    on as a synchronous run stopped at step 4; at a rollout's last step nothing is in flight."""
    stopped, last_obs, buffer = stopped_then_continued(True, stop_at)
    sync_stopped, sync_obs, sync_buffer = stopped_then_continued(False, stop_at + in_flight)
    assert stopped == sync_stopped == (stop_at + in_flight) * 8
    np.testing.assert_array_equal(last_obs, sync_obs)
    for k, v in sync_buffer.items():  # the continued rollout, step for step
        np.testing.assert_array_equal(buffer[k], v, err_msg=k)
