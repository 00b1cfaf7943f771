"""SB3's own pieces on saac's envs (CnnPolicy, make_atari_env's wrappers), the uint8 image frames
they need, and the errors other libraries' keywords get."""

from __future__ import annotations

import re

import cv2
import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3 as sb3
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.env_util import make_atari_env, make_vec_env
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import NatureCNN
from stable_baselines3.common.vec_env import VecFrameStack, VecTransposeImage

import saac
from saac.envs.minatar_vec import MinAtarVecEnv


def _opencv_frame(screen: np.ndarray, crop: tuple[int, int, int, int], size: tuple[int, int], color: str) -> np.ndarray:
    """The crop of ALE's uint8 screen, grey through OpenCV where asked, resized by OpenCV's INTER_AREA: (h, w, C) uint8."""
    top, bottom, left, right = crop
    img = np.ascontiguousarray(screen[top:bottom, left:right])
    if color == "gray":
        img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    small = cv2.resize(img, (size[1], size[0]), interpolation=cv2.INTER_AREA)
    return small if small.ndim == 3 else small[..., None]


@pytest.mark.parametrize("game,color", [("pong", "rgb"), ("breakout", "gray"), ("space_invaders", "rgb")])
def test_uint8_frames_are_opencvs_area_resize_of_the_screen(game, color):
    # exact where the crop is a multiple of the size (160 rows -> 80); Space Invaders' 188 rows within one level
    env = saac.SaacAtariEnv(game, frame_skip=1, color=color, obs_dtype="uint8", render_mode="rgb_array")
    channels = 3 if color == "rgb" else 1
    assert env.observation_space == gym.spaces.Box(0, 255, (80, 80, channels), np.uint8)
    assert is_image_space(env.observation_space)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(60):
        assert obs.dtype == np.uint8 and obs.flags.c_contiguous and env.observation_space.contains(obs)
        ref = _opencv_frame(env.render(), env.crop, env.size, color)
        if env.crop[1] - env.crop[0] == 160:
            np.testing.assert_array_equal(obs, ref)
        else:
            assert np.abs(obs.astype(int) - ref).max() <= 1
        obs, _, term, trunc, _ = env.step(int(rng.integers(env.action_space.n)))
        if term or trunc:
            obs, _ = env.reset()


@pytest.mark.parametrize("kwargs", [{"frame_skip": (2, 4), "max_pool": True}, {"size": 84, "color": "gray"}])
def test_uint8_frames_are_the_unnormalised_float_frames_rounded(kwargs):
    # the same seed and actions: uint8 / 255 is normalize="none"'s float frame to within half a level, channel-last
    ints = saac.SaacAtariEnv("seaquest", obs_dtype="uint8", **kwargs)
    floats = saac.SaacAtariEnv("seaquest", normalize="none", **kwargs)
    u, _ = ints.reset(seed=5)
    x, _ = floats.reset(seed=5)
    for t in range(40):
        assert u.shape == x.shape[1:] + x.shape[:1]
        assert np.abs(u.transpose(2, 0, 1) / 255.0 - x).max() <= 0.5 / 255 + 1e-6
        (u, ru, *_), (x, rx, *_) = ints.step(t % 18), floats.step(t % 18)
        assert ru == rx


def test_uint8_frames_refuse_a_normaliser_and_bad_dtypes_name_the_parameter():
    with pytest.raises(ValueError, match=r"normalize must be 'none' or left out with obs_dtype='uint8'.*got 'running'"):
        saac.SaacAtariEnv("pong", obs_dtype="uint8", normalize="running")
    with pytest.raises(ValueError, match=r"obs_dtype.*'float32', 'uint8'.*got 'uint16'"):
        gym.make("saac/Pong-v0", obs_dtype="uint16")
    assert saac.SaacAtariEnv("pong", obs_dtype="uint8", normalize="none").normalize == "none"


def test_sb3_checks_the_uint8_env():
    check_env(saac.SaacAtariEnv("pong", obs_dtype="uint8"), warn=False, skip_render_check=True)


def test_cnn_policy_learns_on_uint8_frames(one_torch_thread):
    venv = make_vec_env("saac/Pong-v0", n_envs=2, seed=0, env_kwargs={"obs_dtype": "uint8"})
    model = saac.A2C("CnnPolicy", venv, n_steps=4, device="cpu", seed=0)
    assert isinstance(model.get_env(), VecTransposeImage)  # SB3 turns the channel-last frames to channel-first
    assert isinstance(model.policy.features_extractor, NatureCNN)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(8)
    assert model.num_timesteps == 8
    assert any(not np.array_equal(b.numpy(), p.detach().numpy()) for b, p in zip(before, model.policy.parameters()))
    # the paper's float frames are not images to SB3: its CNN policies refuse them (the README says so)
    with pytest.raises(AssertionError, match="NatureCNN only with images"):
        saac.A2C("CnnPolicy", make_vec_env("saac/Pong-v0", n_envs=1), device="cpu")
    saac.A2C("MlpPolicy", make_vec_env("saac/Pong-v0", n_envs=1), device="cpu")  # which takes them as vectors


def test_action_meanings_are_ales():
    for game, name in (("pong", "Pong"), ("breakout", "Breakout"), ("seaquest", "Seaquest")):
        env = saac.SaacAtariEnv(game)
        ale_env = gym.make(f"ALE/{name}-v5").unwrapped
        assert env.get_action_meanings() == ale_env.get_action_meanings(), game
        ale_env.close()
    full = saac.SaacAtariEnv("pong", full_action_space=True)
    assert full.get_action_meanings() == gym.make("ALE/Pong-v5", full_action_space=True).unwrapped.get_action_meanings()


def test_make_atari_env_wraps_saac_envs(one_torch_thread):
    # SB3's AtariWrapper (noop and fire resets, life loss, its own 4-frame skip and max, 84x84 grey, reward
    # clipping) over saac's uint8 frames with saac's skip turned off
    venv = VecFrameStack(
        make_atari_env("saac/Breakout-v0", n_envs=2, seed=0, env_kwargs={"obs_dtype": "uint8", "frame_skip": 1}), 4
    )
    obs = venv.reset()
    assert obs.shape == (2, 84, 84, 4) and obs.dtype == np.uint8
    frames = 0
    for _ in range(6):
        obs, rewards, _, infos = venv.step(np.array([1, 3]))
        assert obs.shape == (2, 84, 84, 4) and set(np.unique(rewards)) <= {-1.0, 0.0, 1.0}
        frames = infos[0]["episode_frame_number"]
    assert frames >= 6 * 4  # AtariWrapper's skip of 4, each of saac's steps one frame
    model = sb3.PPO("CnnPolicy", venv, n_steps=4, batch_size=8, n_epochs=1, device="cpu", seed=0)
    model.learn(8)
    # what the README says does not fit: the float frames, and gray ones (its gray conversion takes RGB)
    for kwargs in ({}, {"obs_dtype": "uint8", "color": "gray"}):
        with pytest.raises(cv2.error, match="channels"):
            make_atari_env("saac/Breakout-v0", n_envs=1, env_kwargs=kwargs).reset()


@pytest.mark.parametrize(
    "keyword,value,says",
    [
        ("frameskip", 4, "saac's is frame_skip"),
        ("frameskip", (2, 5), "frame_skip=(2, 4)"),
        ("repeat_action_probability", 0.25, "saac's is sticky_prob"),
        ("obs_type", "grayscale", "saac's is color, 'rgb' or 'gray'"),
        ("obs_type", "rgb", "obs_dtype, 'float32' or 'uint8'"),
        ("mode", 1, "not offered"),
        ("screen_size", 84, "saac's is size"),
        ("terminal_on_life_loss", True, "AtariWrapper"),
    ],
)
def test_other_libraries_atari_keywords_name_saacs(keyword, value, says):
    with pytest.raises(TypeError, match=rf"SaacAtariEnv got an unexpected keyword argument '{keyword}' \(.*{re.escape(says)}"):
        gym.make("saac/Pong-v0", **{keyword: value})


@pytest.mark.parametrize(
    "keyword,says",
    [
        ("sticky_prob", "MinAtar's is sticky_action_prob"),
        ("repeat_action_probability", "MinAtar's is sticky_action_prob"),
        ("frame_skip", "one frame per action"),
        ("full_action_space", "minimal action set"),
    ],
)
def test_other_envs_keywords_on_minatar_name_its_own(keyword, says):
    for make in (lambda **kw: gym.make("saac/MinAtar-Breakout-v0", **kw), lambda **kw: MinAtarVecEnv("Breakout", 2, **kw)):
        with pytest.raises(TypeError, match=rf"got an unexpected keyword argument '{keyword}' \(.*{says}"):
            make(**{keyword: 0.1})


def test_unknown_keywords_are_type_errors_listing_the_settings():
    with pytest.raises(TypeError, match=r"'sizee'\. SaacAtariEnv takes: game, frame_skip, .*obs_dtype\.$"):
        saac.SaacAtariEnv("pong", sizee=84)
    with pytest.raises(
        TypeError, match=r"arguments 'sizee', 'frameskip' \(ALE's name; saac's is frame_skip.*\)\. SaacAtariEnv takes"
    ):
        saac.SaacAtariEnv("pong", sizee=84, frameskip=4)
    with pytest.raises(
        TypeError, match=r"MinAtarEnv takes: game, sticky_action_prob, difficulty_ramping, render_mode, backend\.$"
    ):
        saac.MinAtarEnv("Breakout", speed=2)
