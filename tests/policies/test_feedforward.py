"""Stochastic activation policies in the real SB3 loop: shared z, noise replay, inference modes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3 as sb3
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import FakeImageEnv
from stable_baselines3.common.torch_layers import NatureCNN

import saac
from saac.policies import PaperConvTrunk


def cartpole(n_envs: int = 4, seed: int = 0):
    return make_vec_env("CartPole-v1", n_envs=n_envs, seed=seed)


def test_pi_and_v_read_the_same_sample():
    model = saac.A2C("StochasticActPolicy", cartpole(), seed=0, policy_kwargs={"sigma": 1.0})
    p = model.policy
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(6, 4)), dtype=torch.float32)
    torch.manual_seed(3)
    _, values, _ = p(obs)
    eps = p.last_forward_noise
    p.pin_noise(eps)
    dist = p.get_distribution(obs)
    torch.testing.assert_close(p.predict_values(obs), values)
    p.unpin_noise()
    # get_distribution then predict_values on the same obs share one z, another obs does not
    d = p.get_distribution(obs)
    v = p.predict_values(obs)
    z = p.sa.last_eps
    p.pin_noise(z)
    torch.testing.assert_close(p.predict_values(obs), v)
    torch.testing.assert_close(p.get_distribution(obs).distribution.probs, d.distribution.probs)
    p.unpin_noise()
    other = obs.clone()
    p.predict_values(other)
    assert not torch.equal(p.sa.last_eps, z)
    assert dist is not None


def test_noise_stays_on_in_rollouts_although_sb3_uses_eval_mode():
    model = saac.A2C("StochasticActPolicy", cartpole(), seed=0, policy_kwargs={"sigma": 1.0})
    p = model.policy
    p.set_training_mode(False)
    obs = torch.zeros(3, 4)
    a = p(obs)[1]
    b = p(obs)[1]
    assert not torch.equal(a, b)
    p.noise_enabled = False
    torch.testing.assert_close(p(obs)[1], p(obs)[1])


def capture_first_ratio(model):
    """Run one learn() iteration; return exp(new_log_prob - rollout_log_prob) of the first batch."""
    seen = {}
    policy = model.policy
    original_eval = policy.evaluate_actions
    original_get = model.rollout_buffer.get

    def get(batch_size=None):
        for batch in original_get(batch_size):
            seen.setdefault("old", batch.old_log_prob.detach().clone())
            yield batch

    def evaluate(obs, actions):
        values, log_prob, ent = original_eval(obs, actions)
        seen.setdefault("new", log_prob.detach().clone())
        return values, log_prob, ent

    model.rollout_buffer.get = get
    policy.evaluate_actions = evaluate
    model.learn(model.n_steps * model.n_envs)
    return torch.exp(seen["new"] - seen["old"])


@pytest.mark.parametrize("algo", [saac.PPO, saac.A2C])
def test_replayed_noise_makes_the_first_ratio_exactly_one(algo):
    kw = {"n_steps": 16, "batch_size": 64} if algo is saac.PPO else {"n_steps": 16}
    model = algo("StochasticActPolicy", cartpole(), seed=0, policy_kwargs={"sigma": 0.5}, **kw)
    ratio = capture_first_ratio(model)
    torch.testing.assert_close(ratio, torch.ones_like(ratio), rtol=0, atol=1e-5)
    # without replay (plain SB3) the recomputed log-prob is that of another sample
    plain_cls = sb3.PPO if algo is saac.PPO else sb3.A2C
    plain = plain_cls(saac.StochasticActPolicy, cartpole(), seed=0, policy_kwargs={"sigma": 0.5}, **kw)
    assert (capture_first_ratio(plain) - 1).abs().max() > 1e-3


def test_noisynet_noise_is_fixed_within_an_update_and_resampled_between():
    model = saac.A2C("NoisyNetPolicy", cartpole(), seed=0, n_steps=8)
    heads = model.policy.noisy_layers()
    assert len(heads) == 2
    ratio = capture_first_ratio(model)
    torch.testing.assert_close(ratio, torch.ones_like(ratio), rtol=0, atol=1e-5)
    before = heads[0].eps_w.clone()
    model.learn(8 * 4)
    assert not torch.equal(before, heads[0].eps_w)


def test_inference_modes_map_sample_vote():
    env = cartpole()
    obs = np.random.default_rng(1).normal(size=(64, 4)).astype(np.float32)
    m = saac.A2C("StochasticActPolicy", env, seed=0, policy_kwargs={"sigma": 3.0})
    a, _ = m.predict(obs, deterministic=True)
    b, _ = m.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a, b)  # MAP is deterministic
    samples = np.stack([m.predict(obs, deterministic=False)[0] for _ in range(5)])
    assert (samples != samples[0]).any()
    # Box spaces vote by the mean action
    pend = saac.PPO("StochasticActPolicy", "Pendulum-v1", seed=0, policy_kwargs={"inference": "vote", "n_votes": 7})
    act, _ = pend.predict(np.zeros((3, 3), np.float32), deterministic=True)
    assert act.shape == (3, 1)


def test_value_variance_is_zero_for_the_twin_and_positive_with_noise():
    obs = np.random.default_rng(2).normal(size=(10, 4)).astype(np.float32)
    noisy = saac.A2C("StochasticActPolicy", cartpole(), seed=0, policy_kwargs={"sigma": 1.0})
    twin = saac.A2C("StochasticActPolicy", cartpole(), seed=0, policy_kwargs={"stochastic": "none"})
    v = saac.value_variance(noisy, obs, n=5)
    assert v.shape == (10,) and np.all(v > 0)
    np.testing.assert_allclose(saac.value_variance(twin, obs, n=5), 0.0, atol=1e-10)
    with pytest.raises(ValueError, match="n"):
        saac.value_variance(noisy, obs, n=1)


@pytest.mark.parametrize(
    "kwargs,param",
    [
        ({"sigma": 0.0}, "sigma"),
        ({"sigma": -0.1}, "sigma"),
        ({"stochastic": "quarter"}, "stochastic"),
        ({"inference": "median"}, "inference"),
        ({"n_votes": 0}, "n_votes"),
        ({"latent_dim": 1}, "latent_dim"),
        ({"stochastic": "dropout", "dropout_rate": 1.0}, "dropout_rate"),
        ({"stochastic": "dropout", "dropout_rate": -0.1}, "dropout_rate"),
    ],
)
def test_bad_settings_name_the_parameter(kwargs, param):
    with pytest.raises(ValueError, match=param):
        saac.A2C("StochasticActPolicy", cartpole(1), policy_kwargs=kwargs)


def test_save_load_round_trip_gives_the_same_actions(tmp_path):
    model = saac.PPO(
        "StochasticActPolicy", cartpole(), seed=0, n_steps=32, batch_size=64, policy_kwargs={"sigma": 0.5, "inference": "vote"}
    )
    model.learn(256)
    model.save(tmp_path / "m")
    loaded = saac.PPO.load(tmp_path / "m")
    assert loaded.policy.inference == "vote" and loaded.policy.sa.sigma == 0.5
    obs = np.random.default_rng(3).normal(size=(16, 4)).astype(np.float32)
    for det in (True, False):
        torch.manual_seed(5)
        a, _ = model.predict(obs, deterministic=det)
        torch.manual_seed(5)
        b, _ = loaded.predict(obs, deterministic=det)
        np.testing.assert_array_equal(a, b)


def test_named_policies_and_image_trunks():
    assert (
        saac.FullyStochasticActPolicy(gym.spaces.Box(-1, 1, (4,)), gym.spaces.Discrete(2), lambda _: 1e-3).sa.stochastic == "full"
    )
    env = gym.make("saac/Seaquest-v0")
    model = saac.A2C("StochasticActPolicy", env, n_steps=5, seed=0)
    assert isinstance(model.policy.features_extractor, PaperConvTrunk)
    model.learn(10)
    vec = gym.make("saac/Seaquest-v0", size=(84, 84), color="gray", normalize="none")
    other = saac.A2C("StochasticActPolicy", vec, n_steps=5, seed=0)
    assert isinstance(other.policy.features_extractor, NatureCNN)
    other.learn(10)


def test_gradients_of_the_update_reach_the_trunk():
    model = saac.A2C("StochasticActPolicy", cartpole(), seed=0, n_steps=8)
    first = model.policy.mlp_extractor.trunk[0].weight.detach().clone()
    model.learn(64)
    assert not torch.equal(first, model.policy.mlp_extractor.trunk[0].weight)


def test_hp_policy_logs_its_weighted_kl_and_replays_its_noise():
    # the KL's gradient itself: tests/policies/test_inference.py, against torch.distributions
    model = saac.A2C("StochasticActPolicy", cartpole(), seed=0, n_steps=8, policy_kwargs={"stochastic": "hp", "kl_coef": 0.5})
    model.learn(64)
    assert model.logger.name_to_value["train/aux_loss"] > 0
    ratio = capture_first_ratio(model)
    torch.testing.assert_close(ratio, torch.ones_like(ratio), rtol=0, atol=1e-5)


def seeded_image_env() -> gym.Env:
    """SB3's fake image env, its frames (draws of its space) seeded: the same frames in every instance."""
    env = FakeImageEnv(screen_height=40, screen_width=40, n_channels=1, discrete=True)
    env.observation_space.seed(0)
    return env


@pytest.mark.parametrize(
    "ours,theirs,kwargs",
    [(saac.A2C, sb3.A2C, {"n_steps": 8}), (saac.PPO, sb3.PPO, {"n_steps": 16, "batch_size": 16, "n_epochs": 2})],
)
@pytest.mark.parametrize("alias", ["MlpPolicy", "CnnPolicy"])
def test_saac_algorithms_accept_every_sb3_policy(ours, theirs, kwargs, alias):
    # SB3's own policy under saac's algorithm: SB3's network, no noise to replay, trained bit for bit as SB3 trains it
    env = {"MlpPolicy": lambda: make_vec_env("CartPole-v1", n_envs=2, seed=0),
           "CnnPolicy": lambda: make_vec_env(seeded_image_env, n_envs=2, seed=0)}[alias]  # fmt: skip
    trained = []
    for cls in (theirs, ours):
        model = cls(alias, env(), seed=0, **kwargs)  # seeds the global generators, which its learn() draws from
        model.learn(64)
        trained.append(model)
    sb3_model, model = trained
    assert type(model.policy) is type(sb3_model.policy) and model.rollout_buffer.noise is None
    a, b = sb3_model.policy.state_dict(), model.policy.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a), [k for k in a if not torch.equal(a[k], b[k])]


@pytest.mark.parametrize("algo", [saac.A2C, saac.PPO])
def test_sb3s_multi_input_policy_trains_on_dict_observations(algo):
    from stable_baselines3.common.envs import SimpleMultiObsEnv

    extra = {"n_steps": 16, "batch_size": 16, "n_epochs": 1} if algo is saac.PPO else {"n_steps": 8}
    model = algo("MultiInputPolicy", SimpleMultiObsEnv(random_start=False), seed=0, **extra)
    model.learn(32)
    assert model.num_timesteps == 32 and type(model.rollout_buffer).__name__ == "DictRolloutBuffer"
