"""saac/CarRacing-v0 and saac/BipedalWalker-v0 on real Box2D."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.box2d.car_racing import CarRacing

import saac
from tests.envs.reference import reference_frame


def test_car_racing_check_env_and_spaces():
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make("saac/CarRacing-v0")
    assert env.action_space == gym.spaces.Discrete(len(saac.CAR_RACING_ACTIONS))
    assert len(saac.CAR_RACING_ACTIONS) > 5  # richer than gymnasium's discrete CarRacing
    sb3_check(env, warn=False)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 80, 80) and obs.dtype == np.float32
    gym_check(gym.make("saac/CarRacing-v0").env, skip_render_check=True)


def test_car_racing_table_maps_indices_to_actions():
    table = saac.CAR_RACING_ACTIONS
    names = saac.CAR_RACING_ACTION_NAMES
    assert table.shape == (len(names), 3)
    assert {"nothing", "gas", "brake", "left", "right", "left+gas", "right+gas"} <= set(names)
    steer, gas, brake = table.T
    assert np.all((-1 <= steer) & (steer <= 1)) and np.all((0 <= gas) & (gas <= 1)) and np.all((0 <= brake) & (brake <= 1))
    w = saac.DiscretizeActions(CarRacing())
    for i, row in enumerate(table):
        np.testing.assert_array_equal(w.action(i), row)
    with pytest.raises(
        ValueError, match=rf"action must be an integer in \[0, {len(table) - 1}\] \({len(table)} actions\), got {len(table)}"
    ):
        w.action(len(table))
    with pytest.raises(TypeError, match=r"action must be an integer in \[0, 8\] .*got 0.5 of type float"):
        w.action(0.5)


def test_user_action_table_is_checked_against_the_space():
    custom = np.array([[0.0, 1.0, 0.0], [0.3, 0.0, 0.2]], np.float32)
    env = gym.make("saac/CarRacing-v0", actions=custom)
    assert env.action_space.n == 2
    with pytest.raises(ValueError, match="action_table"):
        saac.DiscretizeActions(CarRacing(), np.array([[0.0, 2.0, 0.0]]))
    with pytest.raises(ValueError, match="table"):
        saac.DiscretizeActions(CarRacing(), np.zeros((2, 4)))


def test_car_racing_frames_match_cv2_reference_with_and_without_the_bar():
    for cut_bar, rows in ((True, (0, 84)), (False, (0, 96))):
        raw = saac.DiscretizeActions(CarRacing())
        env = saac.CropResize(saac.DiscretizeActions(CarRacing()), crop=rows, normalize="none")
        assert saac.make_car_racing(cut_bar=cut_bar, normalize="none").crop == (*rows, 0, 96)
        o_raw, _ = raw.reset(seed=4)
        o, _ = env.reset(seed=4)
        for _ in range(40):
            np.testing.assert_allclose(o, reference_frame(o_raw, rows), atol=1.0 / 255)
            o_raw, *_ = raw.step(3)
            o, *_ = env.step(3)


def test_car_racing_is_reproducible_from_the_seed():
    def run(seed):
        env = gym.make("saac/CarRacing-v0")
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for t in range(30):
            obs, *_ = env.step(t % env.action_space.n)
            out.append(obs)
        return np.stack(out)

    np.testing.assert_array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))


def test_bipedal_walker_passes_through():
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make("saac/BipedalWalker-v0")
    assert env.observation_space.shape == (24,) and env.action_space.shape == (4,)
    assert env.spec.max_episode_steps == 1600
    gym_check(env.env, skip_render_check=True)
    sb3_check(env, warn=False)
    hard = gym.make("saac/BipedalWalker-v0", hardcore=True)
    assert hard.unwrapped.hardcore is True


@pytest.mark.parametrize("env_id,setting", [("saac/CarRacing-v0", "cut_bar"), ("saac/BipedalWalker-v0", "hardcore")])
def test_a_flag_that_is_not_a_bool_raises_naming_it(env_id, setting):
    # "no" would have been truthy: the bar cut, the hardcore course built
    with pytest.raises(ValueError, match=f"^{setting} must be True or False, got 'no'$"):
        gym.make(env_id, **{setting: "no"})
