"""``render_mode="rgb_array"`` for saac/CueRecall-v0 and the MinAtar ids, and videos of them
through gymnasium's ``RecordVideo``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import RecordVideo

import saac
from saac.envs.memory import CELL_PIXELS, CUE_COLOURS, QUERY, RIGHT, WRONG


def read_video(path) -> list[np.ndarray]:
    """The frames of an mp4 (a loop, not list(): the reader reports an infinite length)."""
    import imageio.v2 as imageio

    with imageio.get_reader(str(path), format="FFMPEG") as reader:
        return [frame for frame in reader]


def cell(frame: np.ndarray, row: int, col: int) -> np.ndarray:
    """The colour of one grid cell (every pixel of it, checked equal)."""
    block = frame[row * CELL_PIXELS : (row + 1) * CELL_PIXELS, col * CELL_PIXELS : (col + 1) * CELL_PIXELS]
    assert (block == block[0, 0]).all()
    return block[0, 0]


@pytest.mark.parametrize("action_is_cue", [True, False])
def test_cue_recall_draws_the_cue_the_query_and_the_answer(action_is_cue):
    env = gym.make("saac/CueRecall-v0", n_cues=3, delay=2, render_mode="rgb_array")
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] > 0
    _, info = env.reset(seed=1)
    frame = env.render()
    assert frame.shape == (3 * CELL_PIXELS, 4 * CELL_PIXELS, 3) and frame.dtype == np.uint8  # max(3 + 1, 2 + 2) cells wide
    cue = info["cue"]
    np.testing.assert_array_equal(cell(frame, 0, cue), CUE_COLOURS[cue])  # step 0 shows the cue
    assert cell(frame, 1, 0).any() and not cell(frame, 1, 1).any()  # the clock at step 0
    for _ in range(3):  # cue, two blanks
        env.step(0)
    frame = env.render()
    assert not frame[:CELL_PIXELS, : 3 * CELL_PIXELS].any()  # the cue is gone at the query
    np.testing.assert_array_equal(cell(frame, 0, 3), QUERY)
    answer = cue if action_is_cue else (cue + 1) % 3
    _, reward, terminated, _, _ = env.step(answer)
    assert terminated and reward == (1.0 if action_is_cue else -1.0)
    np.testing.assert_array_equal(cell(env.render(), 2, answer), RIGHT if action_is_cue else WRONG)


def test_cue_recall_renders_nothing_without_a_mode_and_names_a_bad_one():
    env = gym.make("saac/CueRecall-v0")
    env.reset(seed=0)
    assert env.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        saac.CueRecall(render_mode="ansi")


@pytest.mark.parametrize("env_id,shape", [("saac/CueRecall-v0", (48, 96, 3)), ("saac/MinAtar-Breakout-v0", (160, 160, 3))])
def test_record_video_writes_a_video_of_an_episode(env_id, shape, tmp_path):
    env = RecordVideo(
        gym.make(env_id, render_mode="rgb_array"), str(tmp_path / "videos"), episode_trigger=lambda e: e == 0, disable_logger=True
    )
    env.reset(seed=0)
    env.action_space.seed(0)
    steps, done = 0, False
    while not done and steps < 200:  # one episode, at most 200 steps
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps, done = steps + 1, terminated or truncated
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    frames = read_video(video)
    assert len(frames) == steps + 1 and frames[0].shape == shape  # the reset frame, then one per step
    assert max(f.max() for f in frames) > 0  # something is drawn
