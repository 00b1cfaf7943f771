"""saac.ACER's public face: variant names, the checks on bad settings, SB3's machinery (VecEnvs,
callbacks, progress bar, logger, save/load) and saac.eval's inference schemes on ACER policies."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.vec_env import DummyVecEnv

import saac
from saac.eval import play, probe, value_variance, vote
from saac.nn import NoisyLinear
from saac.policies import PaperConvTrunk

pytestmark = pytest.mark.usefixtures("one_torch_thread")

ROOT = Path(__file__).resolve().parents[2]
SMALL = dict(latent_dim=16, net_arch=[16])
LSTM = dict(SMALL, lstm=True, lstm_hidden_size=16)


def cartpole(n_envs: int = 2):
    return make_vec_env("CartPole-v1", n_envs=n_envs, seed=0)


def cartpole_obs(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(scale=0.5, size=(n, 4)).astype(np.float32)


class TinyFrameEnv(gym.Env):
    """3x80x80 float frames (the paper's input shape), 3 actions, 10-step episodes."""

    observation_space = spaces.Box(-1.0, 1.0, (3, 80, 80), np.float32)
    action_space = spaces.Discrete(3)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.t = 0
        return self.observation_space.sample(), {}

    def step(self, action):
        self.t += 1
        return self.observation_space.sample(), float(action == 1), self.t >= 10, False, {}


@pytest.mark.parametrize("name,cls", [("ACER", saac.ACERPolicy), ("SACER", saac.SACERPolicy), ("NN-ACER", saac.NNACERPolicy)])
def test_variant_names_and_classes_resolve_to_their_policies(name, cls):
    by_name = saac.ACER(name, cartpole(), policy_kwargs=SMALL)
    by_class = saac.ACER(cls, cartpole(), policy_kwargs=SMALL)
    for model in (by_name, by_class):
        p = model.policy
        assert type(p) is cls and p.variant == name
        assert isinstance(p.net.features_extractor, FlattenExtractor)
        assert p.net.sa.stochastic == ("half" if name == "SACER" else "none")
        noisy = isinstance(p.net.policy_head, NoisyLinear) and isinstance(p.net.q_head, NoisyLinear)
        assert noisy == (name == "NN-ACER")
        assert p.net.q_head(torch.zeros(1, p.net.sa.out_features)).shape == (1, 2)  # one Q per action
        # the optimizer trains the network only, not its average
        trained = {id(w) for group in p.optimizer.param_groups for w in group["params"]}
        assert trained == {id(w) for w in p.net.parameters()}
        assert not any(w.requires_grad for w in p.average_net.parameters())
    assert saac.ACER.VARIANTS == ("ACER", "SACER", "NN-ACER")


def test_defaults_are_acers():
    model = saac.ACER("ACER", cartpole())
    assert (model.n_steps, model.gamma, model.replay_ratio, model.c, model.delta, model.alpha) == (20, 0.99, 4.0, 10.0, 1.0, 0.99)
    assert (model.q_coef, model.ent_coef, model.max_grad_norm, model.learning_rate) == (0.5, 0.01, 10.0, 7e-4)
    assert (model.replay_noise, model.lr_decay_steps) == ("stored", None)  # exact importance weights, no decay
    opt = model.policy.optimizer
    assert isinstance(opt, RMSpropTFLike)  # TensorFlow's RMSprop, as ACER was tuned with
    assert (opt.defaults["alpha"], opt.defaults["eps"]) == (0.99, 1e-5)


def test_image_observations_go_through_the_paper_conv_trunk_and_train():
    env = DummyVecEnv([TinyFrameEnv] * 2)
    model = saac.ACER("SACER", env, n_steps=5, replay_start=10, buffer_size=100, seed=0, policy_kwargs=dict(latent_dim=32))
    assert isinstance(model.policy.net.features_extractor, PaperConvTrunk)
    assert model.policy.net_arch == []
    before = {k: v.clone() for k, v in model.policy.net.named_parameters()}
    model.learn(30)
    assert model.replay_buffer.obs.shape == (10, 6, 2, 3, 80, 80) and model.replay_buffer.obs.dtype == np.float32
    # it trained: every layer moved, the conv trunk's first filters (which only the gradient reaches) included
    moved = {k for k, v in model.policy.net.named_parameters() if not torch.equal(v, before[k])}
    assert moved == set(before), sorted(set(before) - moved)
    assert model._n_updates > 3  # 3 on-policy updates and, from 10 stored transitions on, replayed ones


BAD = [
    (dict(replay_ratio=-1.0), "replay_ratio must be a finite number >= 0"),
    (dict(c=0.0), "c must be a finite number > 0"),
    (dict(delta=0.0), "delta must be a finite number > 0"),
    (dict(delta=-1.0), "delta must be a finite number > 0"),
    (dict(alpha=1.0), r"alpha \(the average network's decay\) must be in \[0, 1\)"),
    (dict(buffer_size=39), r"buffer_size must hold at least one segment, n_steps \* n_envs = 20 \* 2 = 40"),
    (dict(replay_start=81, buffer_size=99), r"replay_start must be <= the buffer's capacity \(80 transitions"),
    (dict(n_steps=0), "n_steps must be an int >= 1"),
    (dict(gamma=1.5), r"gamma must be a probability in \[0, 1\]"),
    (dict(q_coef=-0.5), "q_coef must be a finite number >= 0"),
    (dict(max_grad_norm=0.0), "max_grad_norm must be a finite number > 0"),
    (dict(trust_region="yes"), "trust_region must be True or False"),
    (dict(replay_noise="old"), r"replay_noise must be one of \('stored', 'fresh'\), got 'old'"),
    (dict(lr_decay_steps=0), "lr_decay_steps must be None or an int >= 1, got 0"),
    (dict(policy_kwargs=dict(variant="FOO")), r"policy_kwargs\['variant'\] = 'FOO' contradicts the variant 'SACER'"),
    (dict(policy_kwargs=dict(inference="best")), r"inference must be one of \('map', 'sample', 'vote'\)"),
    (dict(policy_kwargs=dict(lstm="yes")), "lstm must be True or False"),
    (dict(policy_kwargs=dict(sigma=0.0)), "sigma must be a finite number > 0"),
    (dict(policy_kwargs=dict(net_arch=[0])), "net_arch must be a list of ints >= 1"),
]


@pytest.mark.parametrize("kwargs,message", BAD, ids=[next(iter(k)) + "-" + str(i) for i, (k, _) in enumerate(BAD)])
def test_bad_settings_raise_naming_the_setting_before_training(kwargs, message):
    with pytest.raises(ValueError, match=message):
        saac.ACER("SACER", cartpole(), **kwargs)


def test_bad_policies_and_spaces_raise():
    with pytest.raises(ValueError, match=r"policy must be a variant name of ACER or a policy class: one of \[.*'SACER'"):
        saac.ACER("MlpPolicy", cartpole())
    with pytest.raises(ValueError, match=r"variant must be one of \('ACER', 'SACER', 'NN-ACER'\)"):
        saac.ACER(saac.ACERPolicy, cartpole(), policy_kwargs=dict(variant="FOO"))  # the policy class checks its own
    with pytest.raises(ValueError, match=r"action_space must be gymnasium\.spaces\.Discrete for ACER.*Box"):
        saac.ACER("ACER", make_vec_env("Pendulum-v1", n_envs=1))
    with pytest.raises(TypeError, match=r"observation_space must be a gymnasium\.spaces\.Box"):
        saac.ACER("ACER", make_vec_env("FrozenLake-v1", n_envs=1))


def test_replay_starts_at_replay_start_and_uses_the_whole_buffer():
    model = saac.ACER("ACER", cartpole(), n_steps=10, replay_start=60, buffer_size=100, seed=0, policy_kwargs=SMALL)
    replays, segments = [], []

    class Count(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            replays.append(self.model.logger.name_to_value.get("train/n_replays"))

        def _on_rollout_end(self) -> None:  # the segment this rollout wrote
            segments.append(self.model.replay_buffer.latest().obs.clone())

    model.learn(200, callback=Count())  # 10 segments of 2 envs x 10 steps into a ring of 5
    buf = model.replay_buffer
    assert buf.n_segments == 5 and buf.n_transitions == 100 and buf.pos == 0
    # replays only once 60 transitions (3 segments) are stored: after the 3rd rollout
    assert replays[1:3] == [0, 0] and sum(replays[3:]) > 0
    # the ring: the last 5 segments, each in the slot of its turn (segment 5 + i overwrote segment i)
    for i in range(5):
        assert torch.equal(buf.segment(i).obs, segments[5 + i]) and not torch.equal(segments[i], segments[5 + i])
    # a replayed segment is drawn uniformly from the complete ones (the one being written is left out)
    buf.complete[2] = False
    rng, counts = np.random.default_rng(0), np.zeros(5, int)
    for _ in range(4000):
        drawn = buf.sample(rng).obs
        (slot,) = [i for i in range(5) if torch.equal(drawn, torch.as_tensor(buf.obs[i]))]
        counts[slot] += 1
    assert counts[2] == 0 and counts.sum() == 4000
    # 1000 expected per slot, binomial sd 25: within 4 sd each
    assert np.all(np.abs(counts[[0, 1, 3, 4]] - 1000) < 100), counts


def test_linear_learning_rate_decay_counts_env_steps_and_carries_over_a_continued_learn():
    """2 envs x 20 steps = 40 steps an iteration, decay over 200: the iteration starting after t
    steps uses 7e-4 (1 - t / 200), i.e. 1, 0.8, 0.6, ... of it, also when learn() is resumed
    (SB3's progress schedules restart with each learn call)."""
    lrs: list[float] = []

    class Record(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            if self.model.num_timesteps:  # the learning rate the previous iteration trained with
                lrs.append(self.model.policy.optimizer.param_groups[0]["lr"])

    model = saac.ACER("ACER", cartpole(), seed=0, replay_ratio=0.0, lr_decay_steps=200, policy_kwargs=SMALL)
    model.learn(80, callback=Record())
    model.learn(120, callback=Record(), reset_num_timesteps=False)
    lrs.append(model.policy.optimizer.param_groups[0]["lr"])
    assert lrs == pytest.approx([7e-4, 0.8 * 7e-4, 0.6 * 7e-4, 0.4 * 7e-4, 0.2 * 7e-4], rel=1e-12)
    assert model.logger.name_to_value["train/learning_rate"] == pytest.approx(0.2 * 7e-4)
    model.learn(80, reset_num_timesteps=False)  # past the decay: 0, not negative
    assert model.policy.optimizer.param_groups[0]["lr"] == 0.0


def test_two_env_dummy_vec_env_callbacks_progress_bar_and_tensorboard(tmp_path):
    env = DummyVecEnv([lambda: gym.make("CartPole-v1")] * 2)
    model = saac.ACER("NN-ACER", env, seed=0, replay_start=40, tensorboard_log=str(tmp_path), policy_kwargs=SMALL)
    calls = {"step": 0, "rollout_end": 0}

    class Count(BaseCallback):
        def _on_step(self) -> bool:
            calls["step"] += 1
            return True

        def _on_rollout_end(self) -> None:
            calls["rollout_end"] += 1

    model.learn(200, callback=Count(), progress_bar=True, log_interval=1)
    assert model.num_timesteps == 200 and calls == {"step": 100, "rollout_end": 5}
    assert model.replay_buffer.actions.shape[1:] == (20, 2)
    assert list(tmp_path.glob("NN-ACER_1/events.out.tfevents.*"))  # the run is named after the variant

    class Stop(BaseCallback):
        def _on_step(self) -> bool:
            return self.n_calls < 7

    model.learn(1000, callback=Stop(), reset_num_timesteps=False)
    assert model.num_timesteps == 214  # stopped inside a rollout; the unfinished segment is not replayed
    assert model.replay_buffer.n_transitions == 200


@pytest.mark.parametrize("variant,kwargs", [("ACER", SMALL), ("SACER", SMALL), ("NN-ACER", SMALL), ("SACER", LSTM)],
                         ids=["acer", "sacer", "nn-acer", "sacer-lstm"])  # fmt: skip
def test_save_load_round_trip_predicts_the_same(variant, kwargs, tmp_path):
    model = saac.ACER(variant, cartpole(), seed=0, replay_start=40, policy_kwargs=kwargs)
    model.learn(200)
    model.save(tmp_path / "acer.zip")
    loaded = saac.ACER.load(tmp_path / "acer.zip", env=cartpole())
    assert type(loaded.policy) is type(model.policy) and loaded.policy.lstm == model.policy.lstm
    for k, v in model.policy.state_dict().items():
        assert torch.equal(v, loaded.policy.state_dict()[k]), k
    obs = cartpole_obs(32)
    starts = np.ones(32, dtype=bool)
    a, state = model.predict(obs, episode_start=starts, deterministic=True)
    b, loaded_state = loaded.predict(obs, episode_start=starts, deterministic=True)
    np.testing.assert_array_equal(a, b)
    if model.policy.lstm:
        a2, _ = model.predict(obs, state=state, episode_start=~starts, deterministic=True)
        b2, _ = loaded.predict(obs, state=loaded_state, episode_start=~starts, deterministic=True)
        np.testing.assert_array_equal(a2, b2)
    assert loaded.c == model.c and loaded.replay_ratio == model.replay_ratio
    loaded.learn(40)  # and it trains on


def test_lstm_predict_carries_the_state_and_resets_it_at_episode_starts():
    model = saac.ACER("ACER", cartpole(), seed=0, policy_kwargs=LSTM)
    obs = cartpole_obs(4)
    _, state = model.predict(obs, episode_start=np.ones(4, dtype=bool))
    assert state is not None and state[0].shape == (4, 16)
    _, again = model.predict(obs, state=state, episode_start=np.ones(4, dtype=bool))
    np.testing.assert_allclose(again[0], state[0])  # a start zeroes the carried state first
    _, carried = model.predict(obs, state=state, episode_start=np.zeros(4, dtype=bool))
    assert np.abs(carried[0] - state[0]).max() > 1e-4
    no_lstm = saac.ACER("ACER", cartpole(), seed=0, policy_kwargs=SMALL)
    assert no_lstm.predict(obs)[1] is None


@pytest.mark.parametrize("kwargs", [SMALL, LSTM], ids=["mlp", "lstm"])
def test_vote_is_the_majority_of_sampled_activations(kwargs):
    model = saac.ACER("SACER", cartpole(), seed=0, policy_kwargs={**kwargs, "sigma": 2.0, "inference": "vote", "n_votes": 9})
    p = model.policy
    with torch.no_grad():
        p.net.policy_head.weight.mul_(100.0)  # sharp policies, so distinct samples vote differently
    obs = cartpole_obs(64, seed=1)
    torch.manual_seed(3)
    with torch.no_grad():
        latents = p.sample_latents(torch.as_tensor(obs), 9)
    assert latents.shape == (9, 64, p.net.sa.out_features)
    assert not torch.allclose(latents[0], latents[1])
    want = vote(p.action_net(latents), p.action_dist).numpy()
    torch.manual_seed(3)
    got, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(got, want)
    greedy = p.action_net(latents).argmax(-1)
    assert (greedy != greedy[0]).any(), "the samples should disagree somewhere"
    # MAP (z = mu) is deterministic and no sample at all
    p.inference = "map"
    m1, _ = model.predict(obs, deterministic=True)
    m2, _ = model.predict(obs, deterministic=True)
    with torch.no_grad():
        h = p._step(torch.as_tensor(obs), p.initial_state(64), torch.ones(64)).h
        np.testing.assert_array_equal(m1, p.action_net(p.net.sa(h, deterministic=True)).argmax(-1).numpy())
    np.testing.assert_array_equal(m1, m2)


def test_nn_acer_acts_greedily_with_the_mean_weights():
    model = saac.ACER("NN-ACER", cartpole(), seed=0, policy_kwargs=dict(SMALL, sigma0=5.0))
    p = model.policy
    obs = cartpole_obs(128)
    with torch.no_grad():
        feats = p._step(torch.as_tensor(obs), p.initial_state(128), torch.ones(128)).h
        latent = p.net.sa(feats, deterministic=True)
        head = p.net.policy_head
        mean_greedy = torch.nn.functional.linear(latent, head.mu_w, head.mu_b).argmax(-1).numpy()
        noisy_greedy = head(latent).argmax(-1).numpy()
    assert (mean_greedy != noisy_greedy).any(), "sigma0 5 should move some greedy actions"
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], mean_greedy)
    assert head.noise_enabled  # restored after predict


@pytest.mark.parametrize("variant,kwargs", [("SACER", SMALL), ("SACER", LSTM), ("ACER", SMALL), ("NN-ACER", LSTM)],
                         ids=["sacer", "sacer-lstm", "acer", "nn-acer-lstm"])  # fmt: skip
def test_eval_schemes_and_value_variance_run_on_acer_policies(variant, kwargs):
    model = saac.ACER(variant, cartpole(), seed=0, policy_kwargs={**kwargs, "sigma": 0.5})
    env = gym.make("CartPole-v1")
    for scheme in ("map", "sample", "vote5"):
        returns = play(model, env, seed=1, n_episodes=2, scheme=scheme, max_steps=60)
        assert len(returns) == 2 and all(1 <= r <= 60 for r in returns)
    assert model.policy.inference == "map"  # restored
    obs = cartpole_obs(8)
    state = {} if not model.policy.lstm else {"state": None, "episode_start": np.ones(8, dtype=bool)}
    var = value_variance(model, obs, n=6, **state)
    assert var.shape == (8,)
    if variant == "SACER":
        assert (var > 0).all()
    else:
        np.testing.assert_array_equal(var, 0.0)  # a deterministic activation: identical samples
    pr = probe(model, env, seed=2, n_samples=4, max_steps=30)
    assert pr.values.shape[1] == 4 and pr.votes is not None and len(pr.actions) == len(pr.rewards) <= 30


def test_throughput_benchmark_runs_and_prints_its_table():
    argv = ["benchmarks/acer_throughput.py", "--n-envs", "1", "--n-steps", "2", "--rounds", "1", "--iterations", "1",
            "--latent-dim", "32"]  # fmt: skip
    out = subprocess.run([sys.executable, *argv], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "SACER / ACER" in out.stdout and "env share" in out.stdout
