"""The MinAtar games of saac's Rust core against the ``minatar`` package (1.0.15) itself, step for
step, and ``saac.MinAtarVecEnv`` against SB3's ``DummyVecEnv`` of the same ids."""

from __future__ import annotations

import copy
import traceback

import gymnasium as gym
import minatar
import numpy as np
import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

import saac
from saac import _core
from saac.envs.minatar import GAMES, MinAtarEnv, minatar_environment, minatar_seed
from saac.envs.minatar_vec import MinAtarVecEnv, native_minatar

CHANNEL_NAMES = {
    "Asterix": ["player", "enemy", "trail", "gold"],
    "Breakout": ["paddle", "ball", "trail", "brick"],
    "Freeway": ["chicken", "car", "speed1", "speed2", "speed3", "speed4", "speed5"],
    "Seaquest": ["sub_front", "sub_back", "friendly_bullet", "trail", "enemy_bullet", "enemy_fish", "enemy_sub",
                 "oxygen_guage", "diver_guage", "diver"],
    "SpaceInvaders": ["cannon", "alien", "alien_left", "alien_right", "friendly_bullet", "enemy_bullet"],
}  # fmt: skip


def scripted_action(game: str, state: np.ndarray, actions: list[int], rng: np.random.Generator) -> int:
    """Random actions mixed with a simple player (for Breakout, Freeway and SpaceInvaders), so
    that 10k steps reach what uniform random play never does: Breakout's brick refill, Freeway's
    crossings, SpaceInvaders' cleared waves (its ramp)."""
    explore = 0.02 if game == "Breakout" else 0.3
    if rng.random() < explore or game in ("Asterix", "Seaquest"):
        return int(actions[rng.integers(len(actions))])
    if game == "Breakout":  # the paddle follows the ball
        ball, paddle = np.argwhere(state[:, :, 1]), np.flatnonzero(state[9, :, 0])
        bx, px = ball[0][1], paddle[0]
        return 1 if bx < px else 3 if bx > px else 0
    if game == "Freeway":
        return 2
    # SpaceInvaders: dodge a bullet coming down, else walk to the nearest alien's column (not into a bullet's) and fire
    px, bullets = np.flatnonzero(state[9, :, 0])[0], state[:, :, 5]
    if bullets[5:9, px].any():
        for step, action in ((1, 3), (-1, 1)):
            if 0 <= px + step <= 9 and not bullets[5:9, px + step].any():
                return action
    aliens = np.flatnonzero(state[:, :, 1].any(axis=0))
    target = aliens[np.argmin(np.abs(aliens - px))]
    if target == px:
        return 5
    step, action = (-1, 1) if target < px else (1, 3)
    return 0 if bullets[4:10, px + step].any() else action


def first_difference(step: int, game: str, ours: np.ndarray, theirs: np.ndarray) -> str:
    c, r, x = np.argwhere(ours != theirs)[0]
    return (
        f"{game} step {step}: channel {c} ({CHANNEL_NAMES[game][c]}) cell (row {r}, col {x}): "
        f"native {ours[c, r, x]:.0f}, package {theirs[c, r, x]:.0f}"
    )


@pytest.mark.parametrize("game", list(GAMES))
def test_native_game_follows_the_package_step_for_step_over_10k_steps(game):
    seed = 11
    ref = minatar.Environment(GAMES[game].module, sticky_action_prob=0.1, difficulty_ramping=True)
    ref.seed(seed)
    ref.reset()
    native = _core.MinAtarCore(game, 0.1, True, seed)
    native.reset()
    actions = [int(a) for a in ref.minimal_action_set()]
    assert native.minimal_action_set == actions and native.channels == ref.state_shape()[2] == len(CHANNEL_NAMES[game])
    rng = np.random.default_rng(0)
    episodes, max_ramp, score, refills, scores = 0, 0, 0, 0, []
    for t in range(10_000):
        before = ref.state()
        a = scripted_action(game, before, actions, rng)
        r_ref, term_ref = ref.act(a)
        r_nat, term_nat = native.act(a)
        theirs = ref.state().transpose(2, 0, 1).astype(np.float32)
        ours = native.state()
        assert ours.dtype == np.float32 and ours.shape == theirs.shape
        if not np.array_equal(ours, theirs):
            pytest.fail(first_difference(t, game, ours, theirs))
        assert (r_nat, term_nat) == (int(r_ref), bool(term_ref)), f"{game} step {t}: reward/terminal"
        assert native.difficulty_ramp() == ref.env.difficulty_ramp(), f"{game} step {t}: difficulty ramp"
        max_ramp = max(max_ramp, native.difficulty_ramp() or 0)
        refills += game == "Breakout" and theirs[3].sum() > before[:, :, 3].sum()
        score += r_nat
        if term_nat:
            episodes, scores, score = episodes + 1, [*scores, score], 0
            ref.reset()
            native.reset()
    assert episodes >= 3, f"{game}: only {episodes} episodes"
    if game in ("Asterix", "Seaquest", "SpaceInvaders"):
        assert max_ramp >= 1, f"{game}: the difficulty ramp was never reached"
    if game == "Breakout":
        assert refills >= 1, "Breakout: the bricks never refilled"
    if game == "Freeway":
        assert max(scores) >= 10  # crossings re-draw the cars' speeds


def survives(env: minatar.Environment, actions: list[int], depth: int) -> bool:
    """Whether some ``depth`` actions keep the package's ``env`` alive (copies carry its generator:
    the search sees the spawns and sticky draws to come)."""
    if depth == 0:
        return True
    for a in actions:
        e = copy.deepcopy(env)
        if not e.act(a)[1] and survives(e, actions, depth - 1):
            return True
    return False


def hits(env: minatar.Environment, plan: tuple[int, ...], tail: int = 8) -> int:
    """SpaceInvaders: the aliens ``plan`` then ``tail`` no-ops kill; -1 for a death in the first 3 steps."""
    e, total = copy.deepcopy(env), 0
    for i, a in enumerate([*plan, *[0] * tail]):
        r, terminal = e.act(a)
        total += r
        if terminal:
            return -1 if i < 3 else total
    return total


def planned_action(game: str, env: minatar.Environment, actions: list[int], rng: np.random.Generator) -> int:
    """A player that looks ahead in copies of the package's game, so that episodes outlast the
    difficulty ramp: Asterix plays at random but never into a death it can see 3 steps ahead;
    SpaceInvaders takes the move after which a shot kills most (the scripted player's on ties);
    Seaquest plays at random (its ramp comes with surfacing, which random play reaches)."""
    preferred = scripted_action(game, env.state(), actions, rng)
    if game == "Seaquest":
        return preferred
    if game == "SpaceInvaders":
        return max([preferred, *(a for a in actions if a != preferred)], key=lambda a: hits(env, (a, 5)))
    for a in [preferred, *(a for a in actions if a != preferred)]:
        e = copy.deepcopy(env)
        if not e.act(a)[1] and survives(e, actions, 2):
            return a
    return preferred


def step_both(game: str, t: int, ref: minatar.Environment, native: _core.MinAtarCore, a: int) -> bool:
    """Step ``t``: action ``a`` in the package's game and in the native one, failing at the first
    difference (frame, reward, terminal, ramp level); whether the episode ended."""
    r_ref, term_ref = ref.act(a)
    r_nat, term_nat = native.act(a)
    theirs, ours = ref.state().transpose(2, 0, 1).astype(np.float32), native.state()
    if not np.array_equal(ours, theirs):
        pytest.fail(first_difference(t, game, ours, theirs))
    assert (r_nat, term_nat) == (int(r_ref), bool(term_ref)), f"{game} step {t}: reward/terminal"
    assert native.difficulty_ramp() == ref.env.difficulty_ramp(), f"{game} step {t}: difficulty ramp"
    return term_nat


def package_and_native(game: str, ramping: bool, seed: int = 11) -> tuple[minatar.Environment, _core.MinAtarCore]:
    """The package's game and the native one, seeded alike and reset."""
    ref = minatar.Environment(GAMES[game].module, sticky_action_prob=0.1, difficulty_ramping=ramping)
    ref.seed(seed)
    ref.reset()
    native = _core.MinAtarCore(game, 0.1, ramping, seed)
    native.reset()
    return ref, native


@pytest.mark.parametrize("game", ["Asterix", "SpaceInvaders"])
def test_the_difficulty_ramp_reaches_its_floor_and_stops_there_as_in_the_package(game):
    # Asterix: 9 levels, one every 102 steps, until enemies move and spawn every step (intervals 1, 1); then
    # 110 steps more, past the next level's time. SpaceInvaders: a level per cleared wave until the aliens
    # move every 6 steps (after 6 waves); then a 7th wave cleared. Each step as the package's
    ref, native = package_and_native(game, True)
    actions, rng = [int(a) for a in ref.minimal_action_set()], np.random.default_rng(0)
    at_floor = waves = 0
    for t in range(4_000):
        aliens = ref.state()[:, :, 1].sum()
        if step_both(game, t, ref, native, planned_action(game, ref, actions, rng)):
            ref.reset(), native.reset()
            at_floor = waves = 0
        g = ref.env
        if game == "Asterix":
            at_floor += (g.move_speed, g.spawn_speed) == (1, 1)
            if at_floor >= 110:
                break
        else:
            waves += ref.state()[:, :, 1].sum() > aliens  # the aliens came back: a wave cleared
            if waves >= 7:
                break
    else:
        pytest.fail(f"{game}: the floor of the difficulty ramp was not played through (at floor {at_floor}, waves {waves})")
    if game == "Asterix":
        assert (native.difficulty_ramp(), g.move_speed, g.spawn_speed) == (9, 1, 1)
    else:
        assert (native.difficulty_ramp(), g.enemy_move_interval) == (6, 6)


@pytest.mark.parametrize(("game", "steps"), [("Asterix", 400), ("Seaquest", 1_000), ("SpaceInvaders", 500)])
def test_without_difficulty_ramping_the_games_stay_at_level_0_as_in_the_package(game, steps):
    ref, native = package_and_native(game, False)
    ramping = minatar.Environment(GAMES[game].module, sticky_action_prob=0.1, difficulty_ramping=True)
    ramping.seed(11)
    ramping.reset()  # a twin that ramps: the same game until its first level, which the play must reach
    actions, rng, twin_ramped = [int(a) for a in ref.minimal_action_set()], np.random.default_rng(0), None
    for t in range(steps):
        a = planned_action(game, ref, actions, rng)
        if twin_ramped is None:
            ramping.act(a)
            twin_ramped = t if ramping.env.difficulty_ramp() else None
        if step_both(game, t, ref, native, a):
            ref.reset(), native.reset()
            if twin_ramped is None:
                ramping.reset()
        assert native.difficulty_ramp() == 0
    assert twin_ramped is not None and twin_ramped < steps - 100, f"{game}: no ramp was due (twin {twin_ramped})"


@pytest.mark.parametrize("game", ["Breakout", "Seaquest"])
def test_native_and_package_backends_of_the_gym_id_agree(game):
    a = gym.make(f"saac/MinAtar-{game}-v0")
    b = gym.make(f"saac/MinAtar-{game}-v0", backend="minatar")
    assert a.unwrapped.backend == "native" and b.unwrapped.backend == "minatar"
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    rng = np.random.default_rng(1)
    for _ in range(2000):
        np.testing.assert_array_equal(oa, ob)
        act = int(rng.integers(a.action_space.n))
        oa, ra, ta, ua, _ = a.step(act)
        ob, rb, tb, ub, _ = b.step(act)
        assert (ra, ta, ua) == (rb, tb, ub)
        if ta or ua:
            oa, _ = a.reset()
            ob, _ = b.reset()
    assert a.unwrapped.difficulty_ramp() == b.unwrapped.difficulty_ramp()


def test_sticky_actions_repeat_the_previous_action_at_the_set_rate():
    # Freeway at sticky 1.0: the first action (n, the initial last action) repeats forever, so 'up' never moves
    def steps_off_the_start_row(p: float) -> int:
        env = MinAtarEnv("Freeway", sticky_action_prob=p)
        env.reset(seed=0)
        return sum(env.step(1)[0][0, 9, 4] == 0.0 for _ in range(200))

    assert steps_off_the_start_row(1.0) == 0
    assert steps_off_the_start_row(0.0) > 50


def infos_without_time(infos: list[dict]) -> list[dict]:
    out = []
    for info in infos:
        info = dict(info)
        if "episode" in info:
            info["episode"] = {k: v for k, v in info["episode"].items() if k != "t"}
        info.pop("terminal_observation", None)
        if info == {"TimeLimit.truncated": False} and "episode" not in info:
            info = {}  # an env that goes on: DummyVecEnv's info says TimeLimit.truncated False, ours is empty
        out.append(info)
    return out


@pytest.mark.parametrize("game", list(GAMES))
def test_vec_env_equals_dummy_vec_env_of_the_ids_with_the_same_seeds_and_actions(game):
    n, limit = 6, 12 if game == "Breakout" else 40  # some episodes end, some are cut
    ours = MinAtarVecEnv(game, n, seed=3, max_episode_steps=limit)
    theirs = make_vec_env(f"saac/MinAtar-{game}-v0", n_envs=n, seed=3, env_kwargs={"max_episode_steps": limit})
    assert isinstance(theirs, DummyVecEnv) and ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(0)
    ended = truncated = 0
    for t in range(1500):
        actions = rng.integers(ours.action_space.n, size=n)
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = theirs.step(actions)
        assert o1.dtype == np.float32 and r1.dtype == np.float32 and d1.dtype == bool
        np.testing.assert_array_equal(o1, o2, err_msg=f"step {t}")
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        assert infos_without_time(i1) == infos_without_time(i2), f"step {t}"
        for a, b in zip(i1, i2):
            assert ("terminal_observation" in a) == ("terminal_observation" in b)
            if "terminal_observation" in a:
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
                ended += 1
                truncated += a["TimeLimit.truncated"]
    assert ended > 0 and truncated > 0  # episodes ended both ways
    # reset() without new seeds continues every env's stream, as DummyVecEnv's envs do
    np.testing.assert_array_equal(ours.reset(), theirs.reset())


def test_recurrent_a2c_trains_bit_for_bit_the_same_on_the_vec_env_and_on_dummy_vec_env():
    torch.set_num_threads(1)

    def train(env):
        model = saac.RecurrentA2C(
            "SA3C", env, n_steps=5, seed=0, learning_rate=1e-3,
            policy_kwargs={"features_extractor_class": saac.MinAtarTrunk, "lstm_hidden_size": 32, "head_dim": 32},
        )  # fmt: skip
        model.learn(8 * 5 * 30)
        return model

    a = train(MinAtarVecEnv("Breakout", 8))
    b = train(make_vec_env("saac/MinAtar-Breakout-v0", n_envs=8))
    for (name, p), q in zip(a.policy.state_dict().items(), b.policy.state_dict().values()):
        assert torch.equal(p, q), name
    assert [e["r"] for e in a.ep_info_buffer] == [e["r"] for e in b.ep_info_buffer] and len(a.ep_info_buffer) > 0


def test_vec_env_attributes_methods_images_and_wrapper_answers():
    venv = MinAtarVecEnv("saac/MinAtar-Seaquest-v0", 3, seed=0, render_mode="rgb_array")
    obs = venv.reset()
    assert venv.get_attr("game") == ["Seaquest"] * 3 and venv.get_attr("render_mode", indices=[1]) == ["rgb_array"]
    assert venv.get_attr("actions", 0) == [[0, 1, 2, 3, 4, 5]]
    assert MinAtarVecEnv("Breakout", 2).get_attr("actions", 1) == [[0, 1, 3]]  # n, l, r: not the full set
    images = venv.get_images()
    assert len(images) == 3 and images[0].shape == (160, 160, 3)
    np.testing.assert_array_equal(images[2][8::16, 8::16].any(axis=2), obs[2].any(axis=0))
    assert venv.env_method("render", indices=0)[0].shape == (160, 160, 3)
    assert venv.env_is_wrapped(Monitor) == [True] * 3
    with pytest.raises(AttributeError, match="settable"):
        venv.set_attr("game", "Breakout")
    assert MinAtarVecEnv("Breakout", 2).get_images() == [None, None]


MINIMAL_ACTION_SETS = {"Asterix": [0, 1, 2, 3, 4], "Breakout": [0, 1, 3], "Freeway": [0, 2, 4], "Seaquest": [0, 1, 2, 3, 4, 5],
                       "SpaceInvaders": [0, 1, 3, 5]}  # fmt: skip
"""MinAtar 1.0.15's minimal action sets (indices into n, l, u, r, d, f): only Seaquest's is all six."""


@pytest.mark.parametrize("game", list(GAMES))
def test_every_listing_of_a_games_minimal_action_set_is_the_packages(game):
    minimal = [int(a) for a in minatar.Environment(GAMES[game].module).minimal_action_set()]
    assert minimal == MINIMAL_ACTION_SETS[game]
    assert list(GAMES[game].minimal_action_set) == minimal and GAMES[game].n_actions == len(minimal)
    assert _core.MinAtarCore(game, 0.1, True, 0).minimal_action_set == minimal
    assert MinAtarVecEnv(game, 2).get_attr("actions") == [minimal, minimal] == [MinAtarEnv(game).actions] * 2


def follow_singles(venv: VecEnv, singles: list[MinAtarEnv], first: np.ndarray, actions: np.ndarray) -> None:
    """Steps ``venv`` and ``singles`` (already reset, ``first`` the vec env's observations) with
    ``actions`` (steps x envs) and requires the same observations, rewards and ends; an env whose
    episode ends goes on with ``reset()`` (its own stream), as the vec env's auto-reset."""
    np.testing.assert_array_equal(first, np.stack([e._obs() for e in singles]))
    for t, a in enumerate(actions):
        obs, rewards, dones, infos = venv.step(a)
        for i, env in enumerate(singles):
            o, r, term, _, _ = env.step(int(a[i]))
            assert (rewards[i], dones[i]) == (r, term), f"step {t} env {i}"
            np.testing.assert_array_equal(infos[i]["terminal_observation"] if term else obs[i], o, err_msg=f"step {t} env {i}")
            if term:
                np.testing.assert_array_equal(obs[i], env.reset()[0], err_msg=f"step {t} env {i}: the reset")


def trajectory(venv: VecEnv, steps: int = 100) -> np.ndarray:
    """Observations of ``steps`` steps of ``venv`` from its reset under fixed actions (all 'up' for Asterix)."""
    return np.stack([venv.reset(), *(venv.step(np.full(venv.num_envs, 2))[0] for _ in range(steps))])


def test_vec_env_reset_seeds_match_single_envs_and_seed_none_draws_fresh_entropy():
    # seed(10) after play starts each env afresh, its sticky action (the previous action) included: env i as
    # MinAtarEnv.reset(seed=10 + i). At sticky 0.9 the old last action ('l') would repeat in the first steps
    p, left = 0.9, 1
    venv = MinAtarVecEnv("Asterix", 2, seed=0, sticky_action_prob=p)
    venv.reset()
    for _ in range(20):
        venv.step(np.full(2, left))
    venv.seed(10)
    first = venv.reset()
    singles = [MinAtarEnv("Asterix", sticky_action_prob=p) for _ in range(2)]
    for i, env in enumerate(singles):
        env.reset(seed=10 + i)
    actions = np.random.default_rng(0).integers(5, size=(50, 2))
    actions[:5] = 0  # no-ops first: a kept 'l' would move the player
    follow_singles(venv, singles, first, actions)
    # the check sees a kept last action: the package's game seeded so but with 'l' as its last action goes elsewhere
    kept = minatar_environment("Asterix", p, True, seed=10)
    kept.last_action = left
    kept.reset()
    fresh = MinAtarEnv("Asterix", sticky_action_prob=p)
    fresh.reset(seed=10)
    differs = False
    for a in actions[:, 0]:
        kept.act(GAMES["Asterix"].minimal_action_set[a])
        differs |= not np.array_equal(fresh.step(int(a))[0], kept.state().transpose(2, 0, 1))
    assert differs
    # no seed: fresh entropy for every env and every vec env (minatar_seed(None) draws, SB3's seed(None) too)
    assert minatar_seed(None) != minatar_seed(None)
    a, b = trajectory(MinAtarVecEnv("Asterix", 2)), trajectory(MinAtarVecEnv("Asterix", 2))
    assert not np.array_equal(a[:, 0], a[:, 1]) and not np.array_equal(a, b)
    c, d = MinAtarVecEnv("Asterix", 2, seed=1), MinAtarVecEnv("Asterix", 2, seed=1)
    assert np.array_equal(trajectory(c), trajectory(d))  # the same seed: the same games
    seeds = c.seed(None), d.seed(None)
    assert all(isinstance(s, int) for s in seeds[0]) and seeds[0] != seeds[1]
    assert not np.array_equal(trajectory(c), trajectory(d))
    e, f = MinAtarEnv("Asterix"), MinAtarEnv("Asterix")
    assert not np.array_equal(
        [e.reset()[0], *(e.step(2)[0] for _ in range(100))], [f.reset()[0], *(f.step(2)[0] for _ in range(100))]
    )


def test_the_zoos_swap_to_the_native_vec_env_keeps_the_seeds_settings_and_trajectories():
    # rl-zoo3 builds make_vec_env(id, n_envs, seed) and hands it to the vec_env_wrapper (native_minatar): the
    # swapped env plays the games DummyVecEnv would have, step limit and sticky actions included
    def built() -> VecEnv:
        kwargs = {"max_episode_steps": 25, "sticky_action_prob": 0.3}
        return make_vec_env("saac/MinAtar-Breakout-v0", n_envs=3, seed=7, env_kwargs=kwargs)

    dummy, swapped = built(), native_minatar(built())
    assert isinstance(dummy, DummyVecEnv) and isinstance(swapped, MinAtarVecEnv)
    assert (swapped.max_episode_steps, swapped.sticky_action_prob) == (25, 0.3)
    np.testing.assert_array_equal(swapped.reset(), dummy.reset())
    rng, cut = np.random.default_rng(2), 0
    for t in range(200):
        actions = rng.integers(3, size=3)
        o1, r1, d1, i1 = swapped.step(actions)
        o2, r2, d2, i2 = dummy.step(actions)
        np.testing.assert_array_equal(o1, o2, err_msg=f"step {t}")
        assert r1.tolist() == r2.tolist() and d1.tolist() == d2.tolist(), f"step {t}"
        cut += sum(info.get("TimeLimit.truncated", False) for info in i1)
        assert [i.get("TimeLimit.truncated", False) for i in i1] == [i.get("TimeLimit.truncated", False) for i in i2]
    assert cut > 0  # the step limit came along
    assert native_minatar(make_vec_env("CartPole-v1", n_envs=2)).__class__ is DummyVecEnv  # others unchanged


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"game": "Pong"}, "game must be one of .*Asterix.*Breakout.*Freeway.*Seaquest.*SpaceInvaders"),
        ({"game": "Breakout", "n_envs": 0}, "n_envs"),
        ({"game": "Breakout", "n_envs": 2.5}, "n_envs"),
        ({"game": "Breakout", "max_episode_steps": 0}, "max_episode_steps"),
        ({"game": "Breakout", "sticky_action_prob": -0.1}, "sticky_action_prob"),
        ({"game": "Breakout", "render_mode": "human"}, "render_mode"),
    ],
)
def test_bad_vec_env_settings_raise_naming_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MinAtarVecEnv(**kwargs)


def test_bad_actions_raise_naming_the_argument_and_step_nothing():
    venv = MinAtarVecEnv("Breakout", 2, seed=0)
    obs = venv.reset()
    with pytest.raises(ValueError, match=r"actions\[1\] must be an integer in \[0, 2\]"):
        venv.step(np.array([0, 3]))
    with pytest.raises(ValueError, match=r"actions\[0\] must be an integer in \[0, 2\]"):
        venv.step(np.array([-1, 0]))
    with pytest.raises(ValueError, match=r"actions.*shape"):
        venv.step(np.array([0, 1, 2]))
    with pytest.raises(ValueError, match=r"actions\[0\] must be an integer in \[0, 2\].*got 0\.5"):
        venv.step(np.array([0.5, 1.0]))
    np.testing.assert_array_equal(venv._core.observe(), obs)  # nothing stepped
    venv.step(np.array([1.0, 2.0]))  # whole floats are actions
    with pytest.raises(ValueError, match="game"):
        _core.MinAtarCore("Pong", 0.1, True, 0)
    with pytest.raises(ValueError, match="action"):
        _core.MinAtarCore("Breakout", 0.1, True, 0).act(6)
    with pytest.raises(OverflowError):
        _core.MinAtarCore("Breakout", 0.1, True, -1)


@pytest.mark.parametrize("game", ["Breakout", "Seaquest"])
def test_single_and_vec_envs_give_one_action_error(game):
    # one message for MinAtarEnv and MinAtarVecEnv, inclusive bounds and the actions' names, for SB3's
    # own int64 actions too (those the core checks, before it steps anything); nothing is stepped
    n = GAMES[game].n_actions
    names = ", ".join(saac.envs.minatar.action_meanings(game))
    allowed = f"must be an integer in [0, {n - 1}] ({n} actions: {names}), got {n}"
    env = MinAtarEnv(game)
    env.reset(seed=0)
    with pytest.raises(ValueError) as single:
        env.step(n)
    assert str(single.value) == f"action {allowed}"
    assert len(env.get_action_meanings()) == env.action_space.n == n
    venv = MinAtarVecEnv(game, 3, seed=0)
    obs = venv.reset()
    for actions in (np.array([0, 0, n], dtype=np.int64), [0, 0, n], np.array([0.0, 0.0, n])):
        with pytest.raises(ValueError) as vec:
            venv.step(actions)
        assert str(vec.value) == f"actions[2] {allowed}"
        assert "invalid actions" not in "".join(traceback.format_exception(vec.value))  # not the core's words, not even chained
    with pytest.raises(ValueError, match=r"^actions\[2\] must be"):
        venv.step_async([0, 0, n])  # actions that need converting are checked at once
    np.testing.assert_array_equal(venv._core.observe(), obs)
    assert venv.env_method("get_action_meanings", indices=0) == [env.get_action_meanings()]


def test_minatar_action_names_are_minatars_minimal_sets():
    # MinAtar's own action map is n, l, u, r, d, f; its -v1 minimal sets index into it
    for game in GAMES:
        ref = minatar.Environment(GAMES[game].module)
        letters = [ref.env.action_map[a] for a in ref.minimal_action_set()]
        words = {"n": "NOOP", "l": "LEFT", "u": "UP", "r": "RIGHT", "d": "DOWN", "f": "FIRE"}
        assert saac.envs.minatar.action_meanings(game) == [words[x] for x in letters], game
