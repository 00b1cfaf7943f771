"""The pipeline wrappers on a user's own environments."""

from __future__ import annotations

import threading

import gymnasium as gym
import numpy as np
import pytest
from ale_py.env import AtariEnv

import saac
from saac import _core
from tests.envs.reference import RunningReference, reference_frame


def test_stochastic_frame_skip_on_a_user_env_sums_rewards_and_reseeds():
    def run(seed):
        env = saac.StochasticFrameSkip(AtariEnv("breakout", frameskip=1, repeat_action_probability=0.0), (2, 4))
        inner = AtariEnv("breakout", frameskip=1, repeat_action_probability=0.0)
        env.reset(seed=seed)
        inner_seed = int(np.random.SeedSequence(seed).generate_state(2)[1])
        inner.reset(seed=inner_seed)
        skips = []
        for t in range(300):
            a = t % 4
            obs, r, term, trunc, info = env.step(a)
            want_r = 0.0
            for _ in range(info["skip"]):
                want_obs, rr, *_ = inner.step(a)
                want_r += rr
            assert r == want_r
            np.testing.assert_array_equal(obs, want_obs)
            skips.append(info["skip"])
            if term or trunc:
                break
        return skips

    a, b, c = run(1), run(1), run(2)
    assert a == b and a != c
    assert set(a[:-1]) <= {2, 3, 4} and len(set(a[:-1])) == 3  # only a final step ends early


def test_frame_skip_max_pool_returns_elementwise_max():
    env = saac.StochasticFrameSkip(AtariEnv("seaquest", frameskip=1, repeat_action_probability=0.0), 2, max_pool=True)
    inner = AtariEnv("seaquest", frameskip=1, repeat_action_probability=0.0)
    env.reset(seed=0)
    inner.reset(seed=int(np.random.SeedSequence(0).generate_state(2)[1]))
    for _ in range(40):
        obs, *_ = env.step(1)
        f1, *_ = inner.step(1)
        f2, *_ = inner.step(1)
        np.testing.assert_array_equal(obs, np.maximum(f1, f2))


def test_crop_resize_matches_reference_and_checks_its_input():
    inner = AtariEnv("pong", frameskip=4, repeat_action_probability=0.0)
    env = saac.CropResize(AtariEnv("pong", frameskip=4, repeat_action_probability=0.0), crop=(34, 194), size=80)
    o, _ = env.reset(seed=0)
    raw, _ = inner.reset(seed=0)
    for _ in range(30):
        assert np.abs(o - reference_frame(raw, (34, 194))).max() * 255 <= 1.0
        o, *_ = env.step(2)
        raw, *_ = inner.step(2)
    with pytest.raises(ValueError, match="observation_space"):
        saac.CropResize(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="crop"):
        saac.CropResize(inner, crop=(0, 400))
    with pytest.raises(ValueError, match="mean and std"):
        saac.CropResize(inner, normalize="fixed")
    pre = _core.FramePreprocessor((210, 160), (0, 160, 0, 160), (80, 80))
    with pytest.raises(ValueError, match="frame"):
        pre(np.zeros((10, 10, 3), np.uint8))


def test_observation_normalizer_running_and_fixed():
    env = saac.ObservationNormalizer(
        saac.CropResize(AtariEnv("freeway", frameskip=4, repeat_action_probability=0.0), crop=(34, 194)), "running"
    )
    plain = saac.CropResize(AtariEnv("freeway", frameskip=4, repeat_action_probability=0.0), crop=(34, 194))
    ref = RunningReference()
    o, _ = env.reset(seed=3)
    p, _ = plain.reset(seed=3)
    for _ in range(25):
        np.testing.assert_allclose(o, ref(p.astype(np.float64)), rtol=1e-4, atol=1e-4)
        o, *_ = env.step(0)
        p, *_ = plain.step(0)
    fixed = _core.Normalizer("fixed", 3, [0.1, 0.2, 0.3], [0.5, 0.5, 0.5])
    x = np.full((3, 2, 2), 0.6, np.float32)
    np.testing.assert_allclose(fixed(x)[:, 0, 0], [1.0, 0.8, 0.6], rtol=1e-6)
    with pytest.raises(ValueError, match="normalize"):
        _core.Normalizer("batch", 3)
    with pytest.raises(ValueError, match="channel"):
        fixed(np.zeros((2, 4, 4), np.float32))


def test_gil_is_released_while_frames_are_processed_threads_agree():
    frame = np.random.default_rng(0).integers(0, 255, (210, 160, 3), dtype=np.uint8)
    want = _core.FramePreprocessor((210, 160), (30, 190, 0, 160), (80, 80))(frame)
    results = []

    def work():
        pre = _core.FramePreprocessor((210, 160), (30, 190, 0, 160), (80, 80))
        results.append(all(np.array_equal(pre(frame), want) for _ in range(200)))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [True] * 4


def test_skip_sampler_rejects_bad_bounds():
    with pytest.raises(ValueError, match="frame_skip"):
        _core.SkipSampler(0, 2, 0)
    with pytest.raises(ValueError, match="frame_skip"):
        saac.StochasticFrameSkip(gym.make("CartPole-v1"), (3, 2))
    with pytest.raises(OverflowError):
        _core.SkipSampler(-1, 2, 0)


def test_grouped_subproc_vec_env_matches_dummy_vec_env():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    grouped = make_vec_env(
        "saac:saac/Seaquest-v0", n_envs=4, seed=3, vec_env_cls=saac.GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": 2}
    )
    dummy = make_vec_env("saac/Seaquest-v0", n_envs=4, seed=3, vec_env_cls=DummyVecEnv)
    try:
        np.testing.assert_array_equal(grouped.reset(), dummy.reset())
        for t in range(30):
            a = np.array([t % 5, 1, 2, 3])
            g, d = grouped.step(a), dummy.step(a)
            for x, y in zip(g[:3], d[:3]):
                np.testing.assert_array_equal(x, y)
            assert [i["skip"] for i in g[3]] == [i["skip"] for i in d[3]]
        assert grouped.get_attr("frame_skip") == [(2, 4)] * 4
        assert grouped.env_method("get_wrapper_attr", "game", indices=[3]) == ["seaquest"]
    finally:
        grouped.close()
    with pytest.raises(ValueError, match="n_workers"):
        saac.GroupedSubprocVecEnv([lambda: gym.make("CartPole-v1")], n_workers=2)
