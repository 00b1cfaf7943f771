"""The native crop + area-resize kernel against OpenCV's ``cv2.resize(..., INTER_AREA)`` itself,
on column crops and non-square outputs, for random frames (the user wrapper) and for real ALE
screens (the Atari env's palette path)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from ale_py.env import AtariEnv

import saac
from tests.envs.reference import reference_frame

TOLERANCE = {"rgb": 0.5 + 1e-3, "gray": 1.0 + 1e-3}
"""Largest difference allowed, in grey levels. RGB: cv2 rounds its area averages to uint8 (half a
level) and saac keeps them exact. Gray: cv2 also rounds its gray input, so one level where a luma
sits on a rounding boundary (the reference tests' bound). Plus float32's rounding of ``x / 255``."""


class FrameSource(gym.Env):
    """An image env whose observations are given uint8 frames, one per step."""

    def __init__(self, frames: np.ndarray) -> None:
        self.frames = frames
        self.observation_space = gym.spaces.Box(0, 255, frames.shape[1:], np.uint8)
        self.action_space = gym.spaces.Discrete(1)
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.frames[0], {}

    def step(self, action):
        self.t += 1
        return self.frames[self.t], 0.0, self.t == len(self.frames) - 1, False, {}


CASES = [
    # (input (H, W), crop (top, bottom, left, right), size (h, w))
    ((210, 160), (30, 190, 8, 152), (84, 64)),  # 160x144 -> 84x64: fractional both ways
    ((210, 160), (12, 200, 0, 160), (50, 80)),  # 188x160 -> 50x80: fractional rows, exact 2x columns
    ((210, 160), (5, 205, 3, 117), (37, 23)),  # 200x114 -> 37x23: odd sizes, columns cropped on both sides
    ((96, 96), (0, 84, 6, 90), (42, 42)),  # 84x84 -> 42x42: cv2's integer-factor path
    ((250, 300), (10, 240, 20, 290), (60, 90)),  # a wide non-Atari frame
    ((210, 160), (100, 164, 40, 90), (64, 50)),  # size == crop: an exact copy
]


@pytest.mark.parametrize("color", ["rgb", "gray"])
@pytest.mark.parametrize("shape,crop,size", CASES)
def test_crop_resize_matches_cv2_inter_area_on_column_crops_and_non_square_sizes(shape, crop, size, color):
    frames = np.random.default_rng(sum(shape) + sum(crop) + sum(size)).integers(0, 256, (6, *shape, 3), dtype=np.uint8)
    env = saac.CropResize(FrameSource(frames), crop=crop, size=size, color=color)
    assert env.observation_space.shape == ((3 if color == "rgb" else 1), *size)
    obs, _ = env.reset(seed=0)
    got = [obs] + [env.step(0)[0] for _ in range(len(frames) - 1)]
    worst = 0.0
    for frame, o in zip(frames, got):
        want = reference_frame(frame, crop[:2], size=size, color=color, cols=crop[2:])
        assert o.shape == want.shape
        worst = max(worst, float(np.abs(o - want).max() * 255))
    assert worst <= TOLERANCE[color], (shape, crop, size, color, worst)
    if size == (crop[1] - crop[0], crop[3] - crop[2]) and color == "rgb":
        assert worst < 1e-3  # no resampling: the crop itself, divided by 255


def test_fixed_normalisation_keeps_channel_order_on_a_column_crop():
    frames = np.random.default_rng(7).integers(0, 256, (3, 210, 160, 3), dtype=np.uint8)
    mean, std = (0.1, 0.5, 0.9), (0.2, 0.3, 0.4)
    crop, size = (30, 190, 8, 152), (84, 64)
    env = saac.CropResize(FrameSource(frames), crop=crop, size=size, normalize="fixed", mean=mean, std=std)
    obs, _ = env.reset(seed=0)
    want = reference_frame(frames[0], crop[:2], size=size, cols=crop[2:],
                           mean=np.reshape(mean, (1, 1, 3)), std=np.reshape(std, (1, 1, 3)))  # fmt: skip
    err = np.abs(obs - want) * np.reshape(std, (3, 1, 1)) * 255  # back in grey levels
    assert err.max() <= TOLERANCE["rgb"], err.max()


@pytest.mark.parametrize("color", ["rgb", "gray"])
@pytest.mark.parametrize("crop,size", [((34, 194, 8, 152), (84, 64)), ((20, 200, 16, 160), (37, 23))])
def test_atari_env_column_crops_match_cv2_on_real_screens(crop, size, color):
    """The Atari env resizes from palette indices in one pass: the same numbers as cv2 on the
    RGB screen."""
    env = saac.SaacAtariEnv("pong", frame_skip=4, crop=crop, size=size, color=color, normalize="none", render_mode="rgb_array")
    obs, _ = env.reset(seed=3)
    worst = 0.0
    for t in range(60):
        want = reference_frame(env.render(), crop[:2], size=size, color=color, cols=crop[2:])
        assert obs.shape == want.shape
        worst = max(worst, float(np.abs(obs - want).max() * 255))
        obs, *_ = env.step(t % env.action_space.n)
    assert worst <= TOLERANCE[color], worst
    assert env.observation_space.shape == ((3 if color == "rgb" else 1), *size)


def test_crop_resize_matches_cv2_on_ale_pys_own_screens():
    crop, size = (34, 194, 8, 152), (50, 80)
    inner = AtariEnv("breakout", frameskip=4, repeat_action_probability=0.0, obs_type="rgb")
    env = saac.CropResize(AtariEnv("breakout", frameskip=4, repeat_action_probability=0.0, obs_type="rgb"), crop=crop, size=size)
    obs, _ = env.reset(seed=1)
    raw, _ = inner.reset(seed=1)
    for t in range(40):
        assert np.abs(obs - reference_frame(raw, crop[:2], size=size, cols=crop[2:])).max() * 255 <= TOLERANCE["rgb"]
        obs, *_ = env.step(t % 4)
        raw, *_ = inner.step(t % 4)
