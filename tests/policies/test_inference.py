"""Inference over sampled activations (saac.eval.inference): votes with explicit samples, NoisyNet's
mean weights, the public ``sample_latents`` of both policy families, and HP's KL in the gradient."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from stable_baselines3.common.distributions import CategoricalDistribution, DiagGaussianDistribution
from stable_baselines3.common.env_util import make_vec_env
from torch.distributions import Normal, kl_divergence

import saac
from saac.eval import mean_weights, vote

SMALL = dict(lstm_hidden_size=32, head_dim=32, net_arch=[32])


def cartpole(n_envs: int = 4):
    return make_vec_env("CartPole-v1", n_envs=n_envs, seed=0)


def test_vote_counts_each_sample_once_and_breaks_ties_by_mean_probability():
    dist = CategoricalDistribution(3)
    # three distinct sampled policies for two states: greedy actions (2, 1, 1) and (0, 2, 1)
    logits = torch.tensor(
        [
            [[0.0, 1.0, 3.0], [5.0, 0.0, 0.0]],
            [[0.0, 2.0, 1.0], [0.0, 0.0, 0.1]],
            [[0.0, 4.0, 3.9], [0.0, 0.2, 0.0]],
        ]
    )
    got = vote(logits, dist)
    assert got[0].item() == 1  # two votes for 1 beat one for 2 (whose mean probability is higher)
    # state 1 is a three-way tie: the highest mean probability (action 0, by the 5.0 logit) wins
    mean_prob = torch.softmax(logits[:, 1], -1).mean(0)
    assert mean_prob.argmax().item() == 0 and got[1].item() == 0
    # a two-way tie decided by the mean probability, not by the order of the samples
    tie = torch.tensor([[[0.0, 1.0]], [[3.0, 0.0]]])
    assert vote(tie, CategoricalDistribution(2)).item() == 0
    assert vote(tie.flip(0), CategoricalDistribution(2)).item() == 0
    # 25 copies of one sample vote as that sample alone, 25 different samples do not
    one = logits[:1].expand(25, -1, -1)
    assert vote(one, dist).tolist() == logits[0].argmax(-1).tolist()


def test_vote_on_box_actions_is_the_mean_of_the_sampled_means():
    means = torch.tensor([[[0.5, -1.0]], [[1.5, 0.0]], [[-0.5, 2.0]]])
    torch.testing.assert_close(vote(means, DiagGaussianDistribution(2)), torch.tensor([[0.5, 1.0 / 3.0]]))
    with pytest.raises(ValueError, match="head_out"):
        vote(means[0], DiagGaussianDistribution(2))


@pytest.mark.parametrize("stochastic", ["half", "full", "hp", "dropout"])
def test_feed_forward_vote_is_the_majority_of_distinct_samples(stochastic):
    env = cartpole()
    model = saac.A2C(
        "StochasticActPolicy",
        env,
        seed=0,
        policy_kwargs={"sigma": 2.0, "stochastic": stochastic, "inference": "vote", "n_votes": 9},
    )
    p = model.policy
    obs = np.random.default_rng(1).normal(size=(64, 4)).astype(np.float32)
    obs_t = torch.as_tensor(obs)
    torch.manual_seed(11)
    with torch.no_grad():
        latents = p.sample_latents(obs_t, 9)
    assert latents.shape == (9, 64, p.mlp_extractor.latent_dim_pi)
    # the samples are distinct rows of noise, not copies of one
    for i in range(1, 9):
        assert not torch.allclose(latents[0], latents[i])
    want = vote(p.action_net(latents), p.action_dist).numpy()
    torch.manual_seed(11)
    got, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(got, want)
    greedy = p.action_net(latents).argmax(-1)  # (9, 64)
    counts = torch.nn.functional.one_hot(greedy, 2).sum(0)
    assert torch.all(counts[torch.arange(64), torch.as_tensor(got)] >= counts.max(1).values)
    assert (greedy != greedy[0]).any(), "with sigma 2 the sampled policies must disagree somewhere"


def test_map_is_z_equals_mu_and_sample_is_one_draw():
    model = saac.A2C("StochasticActPolicy", cartpole(), seed=0, policy_kwargs={"sigma": 3.0})
    p = model.policy
    obs = np.random.default_rng(4).normal(size=(128, 4)).astype(np.float32)
    with torch.no_grad():
        h = p.mlp_extractor.trunk(p.extract_features(torch.as_tensor(obs)))
        w_x, b_x, w_mu, b_mu = p.sa.split_parameters()
        latent = torch.nn.functional.leaky_relu(torch.cat([h @ w_x.T + b_x, h @ w_mu.T + b_mu], -1))
        want = p.action_net(latent).argmax(-1).numpy()
    got, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(got, want)
    p.inference = "sample"
    torch.manual_seed(2)
    with torch.no_grad():
        one = p.sample_latents(torch.as_tensor(obs), 1)[0]
    torch.manual_seed(2)
    sampled, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(sampled, p.action_net(one).argmax(-1).numpy())
    assert (sampled != got).any()


def assert_greedy_uses_mean_weights(policy, latent, want, greedy) -> None:
    """Across 4 noise resets with the action head's noise scaled 300x, ``greedy()`` stays ``want``
    (the mean-weight map of ``latent``), the noise switches are restored, and the noisy head would
    have chosen otherwise somewhere (else the check proves nothing)."""
    head = policy.action_net
    differed = False
    for _ in range(4):
        policy.reset_noise()
        head.eps_w.mul_(300.0)
        head.eps_b.mul_(300.0)
        np.testing.assert_array_equal(greedy(), want)
        with torch.no_grad():
            differed |= bool((head(latent).argmax(-1).numpy() != want).any())
        assert all(m.noise_enabled for m in policy.noisy_layers())  # switch restored
    assert differed, "the scaled noise must change some greedy action, else this test proves nothing"


def test_noisynet_greedy_actions_are_the_mean_weight_map_whatever_the_noise():
    model = saac.A2C("NoisyNetPolicy", cartpole(), seed=0)
    p = model.policy
    obs = np.random.default_rng(5).normal(size=(256, 4)).astype(np.float32) * 3
    head = p.action_net
    with torch.no_grad():
        latent = p.sample_latents(torch.as_tensor(obs), 1)[0]  # the deterministic shared layer
        want = torch.nn.functional.linear(latent, head.mu_w, head.mu_b).argmax(-1).numpy()
    assert_greedy_uses_mean_weights(p, latent, want, lambda: model.predict(obs, deterministic=True)[0])


def test_mean_weights_restores_each_layer_even_on_error():
    model = saac.A2C("NoisyNetPolicy", cartpole(), seed=0)
    layers = model.policy.noisy_layers()
    layers[1].noise_enabled = False
    with pytest.raises(RuntimeError), mean_weights(model.policy):
        assert not any(m.noise_enabled for m in layers)
        raise RuntimeError("boom")
    assert [m.noise_enabled for m in layers] == [True, False]


def test_nn_a3c_greedy_actions_are_the_mean_weight_map_whatever_the_noise():
    model = saac.RecurrentA2C("NN-A3C", make_vec_env("saac/CueRecall-v0", n_envs=2, seed=0), seed=0, policy_kwargs=SMALL)
    p = model.policy
    obs = np.random.default_rng(6).normal(size=(128, 3)).astype(np.float32) * 3
    state = p.initial_state(128)
    state = saac.policies.RecurrentState(torch.randn_like(state.h), torch.randn_like(state.c), state.z)
    head = p.action_net
    with torch.no_grad():
        latent = p.sample_latents(torch.as_tensor(obs), 1, state, np.zeros(128))[0]
        want = torch.nn.functional.linear(latent, head.mu_w, head.mu_b).argmax(-1).numpy()
    assert_greedy_uses_mean_weights(
        p, latent, want, lambda: model.predict(obs, state.numpy(), np.zeros(128), deterministic=True)[0]
    )


@pytest.mark.parametrize("variant", ["SA3C", "FSA3C", "HPA3C"])
def test_recurrent_vote_and_sample_follow_the_sampled_latents(variant):
    model = saac.RecurrentA2C(variant, make_vec_env("saac/CueRecall-v0", n_envs=2, seed=0), seed=0,
                              policy_kwargs={**SMALL, "sigma": 2.0, "inference": "vote", "n_votes": 7})  # fmt: skip
    p = model.policy
    rng = np.random.default_rng(7)
    obs = rng.normal(size=(64, 3)).astype(np.float32)
    init = p.initial_state(64)
    state = tuple(rng.normal(size=tuple(t.shape)).astype(np.float32) for t in init)
    starts = np.zeros(64)
    starts[:8] = 1  # these envs start an episode: their state is zeroed first
    torch.manual_seed(3)
    with torch.no_grad():
        latents = p.sample_latents(torch.as_tensor(obs), 7, state, starts)
    assert not torch.allclose(latents[0], latents[1])
    torch.manual_seed(3)
    got, _ = model.predict(obs, state, starts, deterministic=True)
    np.testing.assert_array_equal(got, vote(p.action_net(latents), p.action_dist).numpy())
    # the 'sample' scheme: the greedy action of one sampled activation
    p.inference = "sample"
    torch.manual_seed(4)
    with torch.no_grad():
        one = p.sample_latents(torch.as_tensor(obs), 1, state, starts)[0]
    torch.manual_seed(4)
    got, _ = model.predict(obs, state, starts, deterministic=True)
    np.testing.assert_array_equal(got, p.action_net(one).argmax(-1).numpy())
    # an episode start zeroes the state: those rows equal the rows computed from a zero state
    zero = tuple(np.zeros_like(s) for s in state)
    with torch.no_grad():
        p.inference = "map"
        a, _ = model.predict(obs[:8], tuple(s[:8] for s in state), np.ones(8), deterministic=True)
        b, _ = model.predict(obs[:8], tuple(s[:8] for s in zero), np.zeros(8), deterministic=True)
    np.testing.assert_array_equal(a, b)


def test_value_variance_of_a_recurrent_policy_takes_its_state():
    model = saac.RecurrentA2C(
        "SA3C", make_vec_env("saac/CueRecall-v0", n_envs=2, seed=0), seed=0, policy_kwargs={**SMALL, "sigma": 1.0}
    )
    twin = saac.RecurrentA2C("A3C-LSTM", make_vec_env("saac/CueRecall-v0", n_envs=2, seed=0), seed=0, policy_kwargs=SMALL)
    obs = np.random.default_rng(8).normal(size=(5, 3)).astype(np.float32)
    v = saac.value_variance(model, obs, n=5, episode_start=np.ones(5))
    assert v.shape == (5,) and np.all(v > 0)
    np.testing.assert_allclose(saac.value_variance(twin, obs, n=5), 0.0, atol=1e-12)
    with pytest.raises(TypeError, match="model"):
        saac.value_variance(object(), obs)


def _independent_hp_loss(p, obs, actions, eps, upstream, kl_coef):
    """The HP policy's value loss plus psi * KL, built from the layer's parameters with
    torch.distributions (no saac unit involved)."""
    sa = p.mlp_extractor.sa
    h = p.mlp_extractor.trunk(p.extract_features(obs))
    mu = sa.mu(h)
    logvar = sa.logvar(h).clamp(*sa.logvar_range)
    std = torch.exp(0.5 * logvar)
    z = mu + std * eps
    latent = torch.nn.functional.leaky_relu(torch.cat([sa.x(h), z], -1))
    values = p.value_net(latent)
    prior = Normal(sa.prior(torch.zeros_like(z)), math.exp(0.5 * sa.prior_logvar))
    kl = kl_divergence(Normal(mu, std), prior).sum(-1)
    return upstream * values.sum() + kl_coef * kl.mean()


@pytest.mark.parametrize("kl_coef", [0.5, 2.0])
def test_hp_kl_enters_the_gradient_once_whatever_the_upstream_gradient(kl_coef):
    model = saac.A2C(
        "StochasticActPolicy", cartpole(), seed=0, policy_kwargs={"stochastic": "hp", "kl_coef": kl_coef, "latent_dim": 16}
    )
    p = model.policy
    obs = torch.randn(6, 4)
    actions = torch.randint(0, 2, (6,))
    eps = torch.randn(6, 8)
    upstream = 3.0  # a loss that scales the values: the KL's gradient must not be scaled with it
    p.pin_noise(eps)
    values, _, _ = p.evaluate_actions(obs, actions)
    p.unpin_noise()
    p.zero_grad()
    (upstream * values.sum()).backward()
    got = {n: q.grad.clone() for n, q in p.named_parameters() if q.grad is not None}
    p.zero_grad()
    _independent_hp_loss(p, obs, actions, eps, upstream, kl_coef).backward()
    for name in (
        "mlp_extractor.sa.logvar.weight",
        "mlp_extractor.sa.mu.weight",
        "mlp_extractor.sa.prior.bias",
        "mlp_extractor.trunk.0.weight",
    ):
        torch.testing.assert_close(got[name], dict(p.named_parameters())[name].grad, rtol=1e-4, atol=2e-5)
    assert got["mlp_extractor.sa.prior.bias"].abs().sum() > 0  # only the KL reaches the prior
    assert float(p.last_aux_loss) > 0
