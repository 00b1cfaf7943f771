"""saac/<Game>-v0 on the real ALE: API conformance, seeding, frame skip, preprocessing, errors."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from ale_py.env import AtariEnv
from gymnasium.error import ResetNeeded
from scipy import stats

import saac
from saac.envs import atari_env_ids, facts, seed_split
from saac.envs.games import PAPER_GAMES
from tests.envs.reference import RunningReference, reference_frame


def rollout(env: gym.Env, seed: int, n: int, action_seed: int = 0):
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    frames, rewards, skips = [obs], [], []
    for _ in range(n):
        obs, r, term, trunc, info = env.step(int(rng.integers(env.action_space.n)))
        frames.append(obs)
        rewards.append(r)
        skips.append(info["skip"])
        if term or trunc:
            obs, _ = env.reset()
            frames.append(obs)
    return np.stack(frames), np.array(rewards), np.array(skips)


def test_registers_every_ale_game_and_the_paper_games():
    ids = atari_env_ids()
    assert len(ids) >= 100
    for name in ["Seaquest", "BeamRider", "MsPacman", "Boxing", "Breakout", "Qbert", "Freeway", "Pong"]:
        assert f"saac/{name}-v0" in gym.registry
    assert len(PAPER_GAMES) == 7


@pytest.mark.parametrize("env_id", ["saac/Seaquest-v0", "saac/Freeway-v0"])
def test_gymnasium_and_sb3_check_env(env_id):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make(env_id)
    gym_check(env.unwrapped, skip_render_check=True)
    sb3_check(env.unwrapped, warn=False)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (3, 80, 80) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)


def test_fresh_interpreter_make_with_module_prefix():
    code = "import gymnasium as gym; e = gym.make('saac:saac/Seaquest-v0'); o, _ = e.reset(seed=0); print(o.shape)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "(3, 80, 80)" in out.stdout


def test_same_seed_same_actions_identical_for_1000_steps_and_seeds_differ():
    a = rollout(gym.make("saac/Seaquest-v0"), seed=11, n=1000)
    b = rollout(gym.make("saac/Seaquest-v0"), seed=11, n=1000)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    c = rollout(gym.make("saac/Seaquest-v0"), seed=12, n=1000)
    assert not np.array_equal(a[2], c[2]), "different seeds must draw different skips"
    # a second seeded reset on the same env replays the same stream
    env = gym.make("saac/Seaquest-v0")
    rollout(env, seed=5, n=50)
    d1 = rollout(env, seed=11, n=200)
    np.testing.assert_array_equal(d1[0], a[0][: len(d1[0])])


def test_skips_are_uniform_over_2_3_4():
    env = gym.make("saac/Seaquest-v0")
    _, _, skips = rollout(env, seed=0, n=10_000)
    drawn = skips[skips > 0]
    counts = np.array([(drawn == k).sum() for k in (2, 3, 4)])
    assert counts.sum() >= 9_990  # a step only ends early at game over
    assert set(np.unique(drawn)) <= {1, 2, 3, 4}
    p = stats.chisquare(counts).pvalue
    assert p > 1e-3, (counts, p)


def test_fixed_skip_and_frame_numbers():
    env = gym.make("saac/Breakout-v0", frame_skip=3)
    _, info = env.reset(seed=0)
    start = info["frame_number"]
    total = 0
    for _ in range(50):
        _, _, term, trunc, info = env.step(1)
        total += info["skip"]
        assert info["skip"] == 3 or term
        assert "lives" in info
        if term or trunc:
            break
    assert info["frame_number"] - start == total


def paired_reference_run(game: str, seed: int, steps: int, **kwargs):
    """Step saac's env and ale-py's AtariEnv (frameskip=1, same seed split) through the same
    frames; yield (saac obs, last RGB frame, previous RGB frame)."""
    env = saac.SaacAtariEnv(game, **kwargs)
    ref = AtariEnv(game, frameskip=1, repeat_action_probability=0.0, obs_type="rgb")
    assert seed_split(seed)[1] == int(np.random.SeedSequence(seed).generate_state(2)[1])
    obs, _ = env.reset(seed=seed)
    rgb, _ = ref.reset(seed=seed)
    yield obs, rgb, None
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        a = int(rng.integers(env.action_space.n))
        obs, r, term, trunc, info = env.step(a)
        prev = rgb
        ref_r = 0.0
        for _ in range(info["skip"]):
            prev = rgb
            rgb, rr, *_ = ref.step(a)
            ref_r += rr
        assert r == ref_r
        yield obs, rgb, prev
        if term or trunc:
            break


@pytest.mark.parametrize(
    "game,color,normalize",
    [
        ("seaquest", "rgb", "none"),
        ("seaquest", "rgb", "fixed"),
        ("qbert", "rgb", "none"),  # (12, 40): 188 rows -> 80, fractional area weights
        ("ms_pacman", "gray", "none"),
        ("freeway", "gray", "none"),
    ],
)
def test_frames_match_cv2_reference(game, color, normalize):
    f = facts(game)
    mean = std = None
    if normalize == "fixed":
        mean, std = np.array(f.mean).reshape(1, 1, 3), np.array(f.std).reshape(1, 1, 3)
    worst = 0.0
    for obs, rgb, _ in paired_reference_run(game, seed=7, steps=150, color=color, normalize=normalize):
        want = reference_frame(rgb, f.rows, color=color, mean=mean, std=std)
        scale = 1.0 if std is None else np.asarray(f.std).reshape(3, 1, 1)
        err = np.abs((obs - want) * scale).max() * 255.0  # in grey levels
        worst = max(worst, err)
    assert worst <= 1.0, worst


def test_max_pool_matches_reference():
    f = facts("seaquest")
    for obs, rgb, prev in paired_reference_run("seaquest", seed=3, steps=80, normalize="none", max_pool=True):
        frame = rgb if prev is None else np.maximum(rgb, prev)
        want = reference_frame(frame, f.rows)
        assert np.abs(obs - want).max() * 255.0 <= 1.0


def test_running_normaliser_matches_paper_code():
    f = facts("freeway")
    ref = RunningReference()
    env_frames = []
    want = []
    for obs, rgb, _ in paired_reference_run("freeway", seed=1, steps=60, normalize="running"):
        env_frames.append(obs)
        want.append(ref(reference_frame(rgb, f.rows)))
    # compare in units of the running std: within one grey level of the unnormalised frame
    for o, w in zip(env_frames, want):
        assert np.abs(o - w).max() * ref.std / (1 - ref.alpha**ref.n) * 255.0 <= 1.0


def test_custom_crop_size_and_gray_shapes():
    env = gym.make("saac/Pong-v0", crop=(34, 194, 0, 160), size=(40, 60), color="gray", normalize="none")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (1, 40, 60)
    assert 0.0 <= obs.min() and obs.max() <= 1.0


@pytest.mark.parametrize(
    "kwargs,param",
    [
        ({"frame_skip": (4, 2)}, "frame_skip"),
        ({"frame_skip": (0, 3)}, "frame_skip"),
        ({"frame_skip": 0}, "frame_skip"),
        ({"frame_skip": 2.5}, "frame_skip"),
        ({"crop": (0, 300)}, "crop"),
        ({"crop": (100, 50)}, "crop"),
        ({"crop": (0, 40)}, "size"),
        ({"size": 0}, "size"),
        ({"color": "hsv"}, "color"),
        ({"normalize": "batch"}, "normalize"),
        ({"sticky_prob": 1.5}, "sticky_prob"),
        ({"game": "not_a_game"}, "game"),
    ],
)
def test_bad_settings_name_the_parameter(kwargs, param):
    kw = {"game": "seaquest", **kwargs}
    with pytest.raises(ValueError, match=param):
        saac.SaacAtariEnv(**kw)


def test_fixed_normalisation_needs_known_statistics():
    with pytest.raises(ValueError, match="normalize"):
        saac.SaacAtariEnv("freeway", normalize="fixed")


def test_unknown_env_id_is_a_gymnasium_error():
    with pytest.raises(gym.error.Error):
        gym.make("saac/NotAGame-v0")


def test_bad_actions_and_stepping_after_the_end():
    env = saac.SaacAtariEnv("seaquest")
    with pytest.raises(ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    n = int(env.action_space.n)
    allowed = rf"^action must be an integer in \[0, {n - 1}\] \({n} actions: NOOP, FIRE, UP, .*DOWNLEFTFIRE\), got"
    with pytest.raises(ValueError, match=allowed + f" {n}$"):
        env.step(env.action_space.n)
    with pytest.raises(ValueError, match=allowed + " -1$"):
        env.step(-1)
    for bad in (1.5, "0", None, True, np.array([1, 2])):
        with pytest.raises(TypeError, match=allowed):
            env.step(bad)
    env.step(np.int64(1))
    env.step(np.array(2))
    # play to the end, then stepping must raise until reset
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(0)
        done = term or trunc
    with pytest.raises(ResetNeeded):
        env.step(0)
    env.reset()
    env.step(0)


def test_sticky_actions_change_the_stream():
    a = rollout(gym.make("saac/Breakout-v0", frame_skip=3), seed=2, n=300)
    b = rollout(gym.make("saac/Breakout-v0", frame_skip=3, sticky_prob=0.5), seed=2, n=300)
    assert not np.array_equal(a[0], b[0])


def test_subproc_vec_env_runs_saac_envs():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # worker processes start fresh: the "saac:" prefix makes gymnasium import saac there
    venv = make_vec_env("saac:saac/Seaquest-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        obs = venv.reset()
        assert obs.shape == (2, 3, 80, 80)
        for _ in range(20):
            obs, _, _, info = venv.step(np.array([1, 2]))
        assert all("skip" in i for i in info)
    finally:
        venv.close()
