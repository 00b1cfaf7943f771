"""The env's seed split checked against ale-py's own ``AtariEnv`` where ALE's seed matters.

``reset(seed=s)`` splits ``SeedSequence(s).generate_state(2)`` into (skip seed, ALE seed) as
``AtariEnv.seed_game`` does. With sticky actions (``repeat_action_probability=0.25``) ALE's own
RNG decides every repeated action, so only the right ALE seed reproduces ale-py's screens and
rewards. saac draws its skips with a native RNG (not numpy's), so the skip half is checked
against the native sampler seeded with the first word, and the ALE half against ``AtariEnv``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from ale_py.env import AtariEnv

from saac import _core
from saac.envs import facts
from tests.envs.reference import reference_frame

STICKY = 0.25
STEPS = 300


def saac_env(game: str, frame_skip, sticky_prob: float = STICKY) -> gym.Env:
    return gym.make(f"saac/{game}-v0", frame_skip=frame_skip, sticky_prob=sticky_prob, normalize="none", render_mode="rgb_array")


def ale_words(seed: int) -> tuple[int, int]:
    skip_seed, ale_seed = np.random.SeedSequence(seed).generate_state(2)
    return int(skip_seed), int(ale_seed)


def fixed_skip_pair(game: str, seed: int, ref_seed: int, skip: int = 4, sticky_prob: float = STICKY, steps: int = STEPS):
    """Steps saac's env (reset with ``seed``) and AtariEnv (reset with ``ref_seed``) with the same
    actions and a fixed skip; returns per-step (screens equal, saac reward, ale-py reward, worst
    preprocessing error in grey levels) until either episode ends."""
    env = saac_env(game, skip, sticky_prob)
    ref = AtariEnv(env.unwrapped.game, frameskip=skip, repeat_action_probability=sticky_prob, obs_type="rgb")
    rows = facts(env.unwrapped.game).rows
    obs, _ = env.reset(seed=seed)
    rgb, _ = ref.reset(seed=ref_seed)
    out = [(np.array_equal(env.render(), rgb), 0.0, 0.0, np.abs(obs - reference_frame(rgb, rows)).max() * 255)]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        a = int(rng.integers(env.action_space.n))
        obs, r, term, trunc, info = env.step(a)
        rgb, ref_r, ref_term, ref_trunc, ref_info = ref.step(a)
        same = np.array_equal(env.render(), rgb) and info["frame_number"] == ref_info["frame_number"]
        out.append((same, r, ref_r, np.abs(obs - reference_frame(rgb, rows)).max() * 255))
        if term or trunc or ref_term or ref_trunc:
            break
    return out


@pytest.mark.parametrize(
    "game,seed",
    [
        ("Breakout", 0),  # ALE word 3677149159 >= 2**31: the int32 wrap ale-py does
        ("Seaquest", 1),  # ALE word 1731038949 < 2**31
        ("Pong", 5),
    ],
)
def test_sticky_actions_replay_ale_pys_atari_env_with_the_same_seed(game, seed):
    steps = fixed_skip_pair(game, seed, seed)
    screens = [s for s, *_ in steps]
    rewards = np.array([(r, rr) for _, r, rr, _ in steps])
    worst = max(e for *_, e in steps)
    assert len(steps) > 150, len(steps)
    assert all(screens), f"raw screens differ at steps {[t for t, s in enumerate(screens) if not s][:10]}"
    np.testing.assert_array_equal(rewards[:, 0], rewards[:, 1])
    assert worst <= 1.0, worst  # saac's frames vs cv2 INTER_AREA on AtariEnv's screens, in grey levels


def test_another_seed_gives_other_screens_so_the_ale_seed_is_what_is_checked():
    other = fixed_skip_pair("Seaquest", 1, 2)  # same actions, ALE seeded from another seed
    differing = sum(not s for s, *_ in other)
    assert differing > 0.5 * len(other), (differing, len(other))
    # without sticky actions ALE's seed changes nothing: why the check needs sticky_prob > 0
    no_sticky = fixed_skip_pair("Seaquest", 1, 2, sticky_prob=0.0, steps=100)
    assert all(s for s, *_ in no_sticky)


@pytest.mark.parametrize("seed", [0, 4])
def test_stochastic_skips_use_the_first_word_and_ale_the_second(seed):
    """frame_skip=(2, 4): the skips are the native sampler's draws from the first word; stepping
    AtariEnv(frameskip=1) that many frames per step with the same seed gives the same screens."""
    env = saac_env("Breakout", (2, 4))
    ref = AtariEnv("breakout", frameskip=1, repeat_action_probability=STICKY, obs_type="rgb")
    skip_seed, ale_seed = ale_words(seed)
    sampler = _core.SkipSampler(2, 4, skip_seed)
    _, info = env.reset(seed=seed)
    rgb, ref_info = ref.reset(seed=seed)
    assert tuple(int(w) for w in ref_info["seeds"]) == (skip_seed, ale_seed)  # ale-py's own split
    np.testing.assert_array_equal(env.render(), rgb)
    rng = np.random.default_rng(seed)
    drawn, steps = [], 0
    for _ in range(STEPS):
        a = int(rng.integers(env.action_space.n))
        _, r, term, trunc, info = env.step(a)
        ref_r = 0.0
        for _ in range(info["skip"]):
            rgb, rr, *_ = ref.step(a)
            ref_r += rr
        assert r == ref_r
        np.testing.assert_array_equal(env.render(), rgb, err_msg=f"step {steps}")
        drawn.append(info["skip_drawn"])
        steps += 1
        if term or trunc:
            break
    assert steps > 100
    assert drawn == [sampler.sample() for _ in drawn]
    assert set(drawn) == {2, 3, 4}
