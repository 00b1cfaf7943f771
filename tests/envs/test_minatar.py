"""saac/MinAtar-<Game>-v0 against MinAtar 1.0.15 itself, and the MinAtar trunk in RecurrentA2C."""

from __future__ import annotations

import gymnasium as gym
import minatar
import numpy as np
import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env

import saac
from saac.envs.minatar import GAMES, MAX_EPISODE_STEPS, MinAtarEnv, env_ids, minatar_seed
from saac.policies.minatar import MinAtarTrunk

IDS = env_ids()
MINIMAL_ACTIONS = {"Asterix": 5, "Breakout": 3, "Freeway": 3, "Seaquest": 6, "SpaceInvaders": 4}  # MinAtar's -v1 ids
CHANNELS = {"Asterix": 4, "Breakout": 4, "Freeway": 7, "Seaquest": 10, "SpaceInvaders": 6}


def game_of(env_id: str) -> str:
    return env_id.removeprefix("saac/MinAtar-").removesuffix("-v0")


def rollout(env: gym.Env, seed: int, steps: int) -> tuple[list[np.ndarray], list[float], list[bool], list[int]]:
    """Frames, rewards, terminals and actions of ``steps`` uniform random actions from ``reset(seed)``;
    later episodes start with ``reset()``."""
    assert isinstance(env.action_space, gym.spaces.Discrete)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    frames, rewards, terminals, actions = [obs], [], [], []
    for _ in range(steps):
        a = int(rng.integers(env.action_space.n))
        obs, r, term, trunc, _ = env.step(a)
        frames.append(obs)
        rewards.append(float(r))
        terminals.append(bool(term))
        actions.append(a)
        if term or trunc:
            frames.append(env.reset()[0])
    return frames, rewards, terminals, actions


def test_the_five_games_are_registered_on_import_with_the_step_limit():
    assert IDS == [f"saac/MinAtar-{g}-v0" for g in ("Asterix", "Breakout", "Freeway", "Seaquest", "SpaceInvaders")]
    for env_id in IDS:
        assert gym.spec(env_id).max_episode_steps == MAX_EPISODE_STEPS == 10_000


@pytest.mark.parametrize("env_id", IDS)
def test_every_id_passes_gymnasium_and_sb3_env_checkers(env_id):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    gym_check(gym.make(env_id, render_mode="rgb_array").unwrapped)
    sb3_check(gym.make(env_id), warn=False)


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_are_channel_first_floats_and_actions_are_minatars_minimal_set(env_id):
    game = game_of(env_id)
    env = gym.make(env_id)
    reference = minatar.Environment(GAMES[game].module)
    assert env.unwrapped.actions == list(reference.minimal_action_set())
    assert env.action_space == gym.spaces.Discrete(MINIMAL_ACTIONS[game]) and GAMES[game].n_actions == MINIMAL_ACTIONS[game]
    assert env.observation_space == gym.spaces.Box(0.0, 1.0, (CHANNELS[game], 10, 10), np.float32)
    assert GAMES[game].channels == reference.state_shape()[2] == CHANNELS[game]
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and set(np.unique(obs)) <= {0.0, 1.0} and obs.any()


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_gives_the_same_frames_and_another_seed_differs(env_id):
    env = gym.make(env_id)
    a = rollout(env, 7, 300)
    b = rollout(env, 7, 300)  # the same env, after 300 steps of history
    c = rollout(gym.make(env_id), 8, 300)
    assert all(np.array_equal(x, y) for x, y in zip(a[0], b[0])) and a[1:] == b[1:]
    assert not (len(a[0]) == len(c[0]) and all(np.array_equal(x, y) for x, y in zip(a[0], c[0])))


@pytest.mark.parametrize("backend", ["native", "minatar"])
@pytest.mark.parametrize("env_id", IDS)
def test_frames_rewards_terminals_equal_minatars_environment_with_the_derived_seed(env_id, backend):
    game, seed = game_of(env_id), 3
    frames, rewards, terminals, actions = rollout(gym.make(env_id, backend=backend), seed, 400)
    ref = minatar.Environment(GAMES[game].module, sticky_action_prob=0.1, difficulty_ramping=True)
    ref.seed(minatar_seed(seed))
    ref.reset()
    minimal = ref.minimal_action_set()
    ref_frames, ref_rewards, ref_terminals = [ref.state()], [], []
    for a in actions:
        r, term = ref.act(minimal[a])
        ref_frames.append(ref.state())
        ref_rewards.append(float(r))
        ref_terminals.append(bool(term))
        if term:
            ref.reset()
            ref_frames.append(ref.state())
    assert rewards == ref_rewards and terminals == ref_terminals
    assert len(frames) == len(ref_frames)
    for ours, theirs in zip(frames, ref_frames):
        np.testing.assert_array_equal(ours, theirs.transpose(2, 0, 1).astype(np.float32))
    if game != "Freeway":  # Freeway's only episode lasts 2500 steps; the others end under random play
        assert any(terminals)


def test_the_derived_seed_is_one_32_bit_word_of_the_seed_sequence():
    assert minatar_seed(3) == int(np.random.SeedSequence(3).generate_state(1)[0])
    assert minatar_seed(3) != minatar_seed(4) and 0 <= minatar_seed(2**40) < 2**32


def test_sticky_actions_and_ramping_default_to_minatars_and_are_settable():
    default = gym.make("saac/MinAtar-Seaquest-v0").unwrapped
    assert (default.sticky_action_prob, default.difficulty_ramping, default.backend) == (0.1, True, "native")
    package = gym.make("saac/MinAtar-Seaquest-v0", backend="minatar").unwrapped
    assert package._env._env.sticky_action_prob == 0.1 and package._env._env.env.ramping is True
    env = gym.make("saac/MinAtar-Seaquest-v0", sticky_action_prob=0.0, difficulty_ramping=False, backend="minatar").unwrapped
    assert env._env._env.sticky_action_prob == 0.0 and env._env._env.env.ramping is False
    # without ramping the native game's difficulty stays at 0 where the ramping one climbs
    for ramping, climbs in ((True, True), (False, False)):
        native, rng, highest = MinAtarEnv("Asterix", difficulty_ramping=ramping), np.random.default_rng(0), 0
        native.reset(seed=0)
        for _ in range(3000):
            if native.step(int(rng.integers(5)))[2]:
                native.reset()
            highest = max(highest, native.difficulty_ramp())
        assert (highest > 0) == climbs


def test_max_episode_steps_truncates():
    env = gym.make("saac/MinAtar-Freeway-v0", max_episode_steps=50)
    env.reset(seed=0)
    for t in range(50):
        _, _, term, trunc, _ = env.step(0)
        assert not term and trunc == (t == 49)


def test_render_draws_each_channel_in_its_colour():
    env = gym.make("saac/MinAtar-Seaquest-v0", render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    img = env.render()
    assert isinstance(img, np.ndarray) and img.dtype == np.uint8 and img.shape == (160, 160, 3)
    cells = img[8::16, 8::16]  # the centre pixel of each of the 10x10 cells
    np.testing.assert_array_equal(cells.any(axis=2), obs.any(axis=0))
    assert len({tuple(c) for c in cells.reshape(-1, 3)}) >= 3  # background and at least two channels' colours
    assert gym.make("saac/MinAtar-Seaquest-v0").unwrapped.render() is None


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"game": "Pong"}, "game"),
        ({"game": "Breakout", "sticky_action_prob": 1.5}, "sticky_action_prob"),
        ({"game": "Breakout", "difficulty_ramping": "yes"}, "difficulty_ramping"),
        ({"game": "Breakout", "render_mode": "human"}, "render_mode"),
        ({"game": "Breakout", "backend": "ale"}, "backend"),
    ],
)
def test_bad_settings_raise_naming_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        MinAtarEnv(**kwargs)


def test_bad_actions_raise():
    env = gym.make("saac/MinAtar-Breakout-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"^action must be an integer in \[0, 2\] \(3 actions: NOOP, LEFT, RIGHT\), got 3$"):
        env.step(3)
    with pytest.raises(TypeError, match=r"^action must be an integer in \[0, 2\] .*got 0\.5 of type float"):
        env.step(0.5)


def test_minatar_trunk_is_minatars_network():
    trunk = MinAtarTrunk(gym.spaces.Box(0.0, 1.0, (4, 10, 10), np.float32))
    assert trunk.features_dim == 128
    assert trunk(torch.zeros(5, 4, 10, 10)).shape == (5, 128)
    conv, linear = trunk.cnn[0], trunk.linear[0]
    assert (conv.in_channels, conv.out_channels, conv.kernel_size, conv.stride, conv.padding) == (4, 16, (3, 3), (1, 1), (0, 0))
    assert (linear.in_features, linear.out_features) == (16 * 8 * 8, 128)
    with pytest.raises(ValueError, match="observation_space"):
        MinAtarTrunk(gym.spaces.Box(0.0, 1.0, (3, 80, 80), np.float32))


def test_sa3c_with_the_minatar_trunk_trains_on_breakout():
    env = make_vec_env("saac/MinAtar-Breakout-v0", n_envs=16, seed=0)
    model = saac.RecurrentA2C(
        "SA3C",
        env,
        n_steps=5,
        seed=0,
        policy_kwargs={"features_extractor_class": MinAtarTrunk, "lstm_hidden_size": 128, "head_dim": 128},
    )
    policy = model.policy
    assert isinstance(policy.features_extractor, MinAtarTrunk) and len(policy.trunk) == 0  # no MLP on top of the trunk
    before = [p.detach().clone() for p in policy.features_extractor.parameters()]
    model.learn(16 * 5 * 3)
    assert model.num_timesteps == 240
    assert all(not torch.equal(b, p) for b, p in zip(before, policy.features_extractor.parameters()))
    env.close()


def test_minatar_preset_passes_the_trunk_and_no_mlp_and_a_bad_trunk_is_refused(tmp_path):
    from saac.bench.config import from_preset, validate
    from saac.bench.runner import ProtocolRun

    cfg = from_preset("minatar")
    validate(cfg)
    assert cfg.envs == ["saac/MinAtar-Breakout-v0", "saac/MinAtar-Freeway-v0", "saac/MinAtar-SpaceInvaders-v0"]
    assert (cfg.models, cfg.runs, cfg.n_envs, cfg.lstm_hidden_size, cfg.head_dim) == (
        ["A3C-LSTM", "SA3C", "NN-A3C"],
        3,
        16,
        128,
        128,
    )
    kw = ProtocolRun(cfg, cfg.envs[0], "SA3C", 0, tmp_path).policy_kwargs()
    assert kw["features_extractor_class"] is MinAtarTrunk and "net_arch" not in kw
    with pytest.raises(ValueError, match="trunk"):
        validate(from_preset("minatar", trunk="resnet"), make_envs=False)
