"""How the DQN family's noise acts and what its update sees (real SB3 loops, torch autograd):
SA-DQN samples its activations when acting and reads z = mu in the update; NN-DQN draws new
noise for every acting step and independent noise for the online and the target network in
every update (Fortunato et al. 2018, Algorithm 1); MAP / sample / vote inference."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env

import saac
from saac.eval.exploration import random_action_states
from saac.nn import NoisyLinear
from saac.policies.dqn import StochasticQNetwork

SMALL = dict(net_arch=[32, 32])
FAST = dict(buffer_size=2_000, batch_size=32)
SA_VARIANTS = [(saac.DQN, "SA-DQN"), (saac.QRDQN, "SA-QRDQN")]
NN_VARIANTS = [(saac.DQN, "NN-DQN"), (saac.QRDQN, "NN-QRDQN")]

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def cartpole_obs(n: int, seed: int = 0) -> np.ndarray:
    """``n`` CartPole states along a random-action trajectory."""
    return random_action_states(gym.make("CartPole-v1"), n, seed)


def noise_of(net: StochasticQNetwork) -> list[torch.Tensor]:
    return [t.clone() for m in net.noisy_layers() for t in (m.eps_w, m.eps_b)]


def record_noise(net: StochasticQNetwork) -> tuple[list[list[torch.Tensor]], list]:
    """The noise every forward pass of ``net``'s noisy layers used, one list per forward of its first layer."""
    seen: list[list[torch.Tensor]] = []
    layers = net.noisy_layers()

    def hook(module: NoisyLinear, _args) -> None:
        if module is layers[0]:
            seen.append([])
        seen[-1].append(module.eps_w.clone())

    return seen, [m.register_forward_pre_hook(hook) for m in layers]


def warmed_up(algo, variant: str, seed: int = 3, **policy_kwargs):
    """A model with 300 random-action transitions in its replay buffer (learning_starts not reached)."""
    model = algo(variant, "CartPole-v1", seed=seed, learning_starts=10_000, policy_kwargs={**SMALL, **policy_kwargs}, **FAST)
    model.learn(300)
    return model


# --- SA-DQN: sampled activations while acting, MAP in the update --------------------------------
@pytest.mark.parametrize("algo,variant", SA_VARIANTS)
def test_sa_actions_vary_across_draws_at_a_fixed_state_and_map_actions_do_not(algo, variant):
    model = algo(variant, "CartPole-v1", seed=0, learning_starts=0, policy_kwargs=dict(SMALL, sigma=2.0), **FAST)
    obs = cartpole_obs(64)
    draws = np.stack([model.predict(obs, deterministic=False)[0] for _ in range(20)])  # (20, 64)
    varied = np.mean([len(set(draws[:, i])) > 1 for i in range(64)])
    assert varied > 0.25  # sigma 2: a quarter of the states at least see both actions over 20 draws
    assert model.exploration_rate == 0.0  # no epsilon-greedy: the variation is the activations'
    maps = np.stack([model.predict(obs, deterministic=True)[0] for _ in range(5)])
    assert (maps == maps[0]).all()
    model.policy.noise_enabled = False
    assert np.array_equal(model.predict(obs, deterministic=False)[0], maps[0])


def test_sa_dqn_samples_one_eps_per_observation_from_torch_generator():
    model = saac.DQN("SA-DQN", "CartPole-v1", seed=0, policy_kwargs=dict(SMALL, sigma=1.0))
    obs = torch.as_tensor(np.repeat(cartpole_obs(1), 8, axis=0))
    net = model.q_net
    torch.manual_seed(5)
    q1 = net.q_values(obs, sample=True)
    eps1 = net.sa.last_eps
    torch.manual_seed(5)
    q2 = net.q_values(obs, sample=True)
    assert torch.equal(q1, q2) and torch.equal(eps1, net.sa.last_eps)  # reproducible from torch's seed
    assert eps1.shape == (8, 16)  # one row of z-noise per observation (the layer's 32 = x 16 + z 16)
    assert not torch.equal(q1[0], q1[1])  # the same state, two draws


@pytest.mark.parametrize("algo,variant", SA_VARIANTS)
def test_sa_update_is_bit_identical_with_sampling_on_and_off(algo, variant):
    models = []
    for noise in (True, False):
        m = warmed_up(algo, variant, sigma=1.0)
        m.policy.noise_enabled = noise
        models.append(m)
    on, off = models
    obs = torch.as_tensor(cartpole_obs(16))
    with torch.no_grad():  # the switch really differs while acting
        assert not torch.equal(on.policy.online.q_values(obs, True), off.policy.online.q_values(obs, True))
    before = {k: v.clone() for k, v in on.policy.state_dict().items()}
    for m in models:
        np.random.seed(11)
        rng = torch.get_rng_state()
        m.train(gradient_steps=30, batch_size=32)
        assert torch.equal(torch.get_rng_state(), rng)  # the MAP update draws no noise at all
    a, b = on.policy.state_dict(), off.policy.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a), [k for k in a if not torch.equal(a[k], b[k])]
    online = "q_net" if algo is saac.DQN else "quantile_net"
    assert not torch.equal(a[f"{online}.sa.linear.weight"], before[f"{online}.sa.linear.weight"])  # it did train


@pytest.mark.parametrize(
    "mode,online_sampled,target_sampled", [("map", False, False), ("online", True, False), ("both", True, True)]
)
def test_update_activations_say_which_network_samples_in_the_update(mode, online_sampled, target_sampled):
    model = saac.DQN("SA-DQN", "CartPole-v1", seed=0, policy_kwargs=dict(SMALL, sigma=1.0, update_activations=mode))
    obs = torch.as_tensor(cartpole_obs(16))
    with torch.no_grad():
        for net, sampled in ((model.q_net, online_sampled), (model.q_net_target, target_sampled)):
            assert net.update_sample is sampled
            assert torch.equal(net(obs), net(obs)) is not sampled  # forward() is what SB3's train() calls


def test_sampled_updates_differ_from_map_updates():
    trained = {}
    for mode in ("map", "both"):
        m = warmed_up(saac.DQN, "SA-DQN", sigma=1.0, update_activations=mode)
        np.random.seed(11)
        torch.manual_seed(11)
        m.train(gradient_steps=30, batch_size=32)
        trained[mode] = m.policy.state_dict()["q_net.head.weight"]
    assert not torch.equal(trained["map"], trained["both"])


# --- NN-DQN: new noise per acting step, independent noise per network in each update -----------
@pytest.mark.parametrize("algo,variant", NN_VARIANTS)
def test_nn_noise_is_fresh_for_every_acting_step(algo, variant):
    model = algo(variant, make_vec_env("CartPole-v1", n_envs=2, seed=0), seed=0, learning_starts=0, policy_kwargs=SMALL, **FAST)
    seen, hooks = record_noise(model.policy.online)
    model.learn(20, log_interval=None)  # acting steps of 2 envs, a gradient step after every 4th (SB3's train_freq)
    for h in hooks:
        h.remove()
    assert model._n_updates >= 2
    assert len(seen) == model.num_timesteps // 2 + model._n_updates  # one forward per acting step and per gradient step
    firsts = [draw[0] for draw in seen]
    assert all(not torch.equal(a, b) for i, a in enumerate(firsts) for b in firsts[i + 1 :])  # never the same draw twice
    obs = cartpole_obs(2)
    before = noise_of(model.policy.online)
    model.predict(obs, deterministic=False)  # one acting step: every layer's noise is new
    assert all(not torch.equal(x, y) for x, y in zip(before, noise_of(model.policy.online)))
    assert model.exploration_rate == 0.0  # no epsilon-greedy on top


@pytest.mark.parametrize("algo,variant", NN_VARIANTS)
def test_nn_update_draws_independent_noise_for_online_and_target_network(algo, variant):
    model = warmed_up(algo, variant)
    online_seen, h1 = record_noise(model.policy.online)
    target_seen, h2 = record_noise(model.policy.target)
    model.train(gradient_steps=3, batch_size=16)
    for h in h1 + h2:
        h.remove()
    assert len(online_seen) == len(target_seen) == 3  # one forward of each network per gradient step
    for t in range(3):
        for o, g in zip(online_seen[t], target_seen[t]):
            assert o.shape == g.shape and not torch.equal(o, g)  # independent draws, layer by layer
    for seen in (online_seen, target_seen):
        assert not torch.equal(seen[0][0], seen[1][0]) and not torch.equal(seen[1][0], seen[2][0])  # new every step


def test_nn_noise_is_factorised_and_reproducible_from_torch_seed():
    policy = saac.DQN("NN-DQN", "CartPole-v1", seed=0, policy_kwargs=SMALL).policy
    net = policy.q_net
    layers = net.noisy_layers()
    assert [(m.in_features, m.out_features) for m in layers] == [(4, 32), (32, 32), (32, 2)]  # every fully connected layer
    assert all(m.factorised for m in layers)
    for m in layers:  # Fortunato et al.'s init: sigma0 / sqrt(p) with sigma0 = 0.5
        assert torch.allclose(m.sigma_w, torch.full_like(m.sigma_w, 0.5 / m.in_features**0.5))
    torch.manual_seed(7)
    net.reset_noise()
    first = noise_of(net)
    torch.manual_seed(7)
    net.reset_noise()
    assert all(torch.equal(a, b) for a, b in zip(first, noise_of(net)))
    for m in layers:  # eps_w = f(e_out) f(e_in)^T with eps_b = f(e_out): rank one, its column factor eps_b
        row = m.eps_w[0] / m.eps_b[0]
        assert torch.allclose(m.eps_w, m.eps_b[:, None] * row[None, :], atol=1e-5)


def test_nn_dqn_predicts_with_mean_weights_and_sample_q_keeps_the_stored_noise():
    model = saac.DQN("NN-DQN", "CartPole-v1", seed=0, policy_kwargs=SMALL)
    net = model.q_net
    obs = cartpole_obs(32)
    obs_t = torch.as_tensor(obs)
    with torch.no_grad():
        means = torch.nn.functional.linear(
            torch.relu(torch.nn.functional.linear(torch.relu(torch.nn.functional.linear(obs_t, *mean(net, 0))), *mean(net, 1))),
            *mean(net, 2),
        )
    assert np.array_equal(model.predict(obs, deterministic=True)[0], means.argmax(-1).numpy())
    kept = noise_of(net)
    draws = model.policy.sample_q_values(obs_t, 4)
    assert draws.shape == (4, 32, 2) and not torch.equal(draws[0], draws[1])
    assert all(torch.equal(a, b) for a, b in zip(kept, noise_of(net)))


def mean(net: StochasticQNetwork, i: int) -> tuple[torch.Tensor, torch.Tensor]:
    layer = net.noisy_layers()[i]
    return layer.mu_w, layer.mu_b


# --- inference: MAP, one sample, vote -----------------------------------------------------------
@pytest.mark.parametrize("algo,variant", [*SA_VARIANTS, *NN_VARIANTS])
def test_vote_is_the_majority_of_the_sampled_greedy_actions(algo, variant):
    kw = dict(sigma=2.0) if variant.startswith("SA") else dict(sigma0=2.0)
    model = algo(variant, "CartPole-v1", seed=0, policy_kwargs=dict(SMALL, inference="vote", n_votes=7, **kw))
    obs = cartpole_obs(64)
    torch.manual_seed(3)
    voted = model.predict(obs, deterministic=True)[0]
    torch.manual_seed(3)
    q = model.policy.sample_q_values(torch.as_tensor(obs), 7)  # the same 7 draws
    counts = torch.nn.functional.one_hot(q.argmax(-1), 2).sum(0)  # (64, 2), odd totals: no ties
    assert np.array_equal(voted, counts.argmax(-1).numpy())
    assert (counts.min(-1).values > 0).any()  # the draws disagree somewhere: the vote decides there


@pytest.mark.parametrize("algo,variant", [*SA_VARIANTS, *NN_VARIANTS])
def test_sample_inference_acts_on_one_draw_and_map_on_none(algo, variant):
    kw = dict(sigma=2.0) if variant.startswith("SA") else dict(sigma0=2.0)
    obs = cartpole_obs(64)
    models = {
        scheme: algo(variant, "CartPole-v1", seed=0, policy_kwargs=dict(SMALL, inference=scheme, **kw))
        for scheme in ("map", "sample")
    }
    sample, map_ = models["sample"], models["map"]
    with torch.no_grad():
        online = map_.policy.online
        map_actions = online.action_values(online.q_values(torch.as_tensor(obs), sample=False)).argmax(-1).numpy()
    acted = []
    for seed in range(5):
        torch.manual_seed(seed)
        acted.append(sample.predict(obs, deterministic=True)[0])
        torch.manual_seed(seed)
        one_draw = sample.policy.sample_q_values(torch.as_tensor(obs), 1)[0]  # the same draw of the noise
        assert np.array_equal(acted[-1], one_draw.argmax(-1).numpy()), seed
        assert np.array_equal(map_.predict(obs, deterministic=True)[0], map_actions)  # no draw: the mean
    assert not all(np.array_equal(a, acted[0]) for a in acted)  # fresh draws act differently
    assert any((a != map_actions).any() for a in acted)


def test_the_dqn_twin_has_no_noise_and_zero_value_variance():
    model = saac.DQN("DQN", "CartPole-v1", seed=0, policy_kwargs=SMALL)
    obs = cartpole_obs(16)
    assert model.q_net.sa is not None and model.q_net.sa.stochastic == "none" and not model.q_net.noisy_layers()
    assert np.array_equal(saac.value_variance(model, obs), np.zeros(16, np.float32))
    assert model.exploration_initial_eps == 1.0 and model.exploration_final_eps == 0.05  # SB3's epsilon-greedy


@pytest.mark.parametrize("variant", ["SA-DQN", "NN-DQN"])
def test_value_variance_is_the_variance_of_max_q_over_draws(variant):
    kw = dict(sigma=1.0) if variant == "SA-DQN" else {}
    model = saac.DQN(variant, "CartPole-v1", seed=0, policy_kwargs=dict(SMALL, **kw))
    obs = cartpole_obs(16)
    torch.manual_seed(2)
    var = saac.value_variance(model, obs, n=6)
    torch.manual_seed(2)
    q = model.policy.sample_q_values(torch.as_tensor(obs), 6)
    assert np.allclose(var, q.max(-1).values.var(0).numpy())
    assert (var > 0).all()
    assert model.policy.q_variance(obs[0], n=6).shape == ()


def test_greedy_disagreement_is_epsilons_share_or_the_noises_and_leaves_randomness_alone():
    from saac.eval.exploration import greedy_disagreement

    env = gym.make("CartPole-v1")
    dqn = saac.DQN("DQN", "CartPole-v1", policy_kwargs=SMALL, seed=0, **FAST)
    sa = saac.DQN("SA-DQN", "CartPole-v1", policy_kwargs={**SMALL, "neg_log_var": -4.0}, seed=0, **FAST)  # sigma e^2
    greedy = saac.DQN("DQN", "CartPole-v1", policy_kwargs=SMALL, epsilon_greedy=False, seed=0, **FAST)
    dqn.exploration_rate = 1.0  # a uniformly random behaviour action: it leaves the greedy one half the time
    before = (np.random.get_state()[1].copy(), torch.get_rng_state().clone(), dqn.action_space.np_random.bit_generator.state)
    rate = greedy_disagreement(dqn, env, seed=3, max_steps=400)
    after = (np.random.get_state()[1], torch.get_rng_state(), dqn.action_space.np_random.bit_generator.state)
    assert 0.3 < rate < 0.7
    assert np.array_equal(before[0], after[0]) and torch.equal(before[1], after[1]) and before[2] == after[2]
    assert greedy_disagreement(dqn, env, seed=3, max_steps=400) == rate  # the same draws again: nothing moved
    dqn.exploration_rate = 0.0
    assert greedy_disagreement(dqn, env, seed=3) == 0.0
    assert greedy_disagreement(greedy, env, seed=3) == 0.0  # no epsilon, no noise
    assert greedy_disagreement(sa, env, seed=3) > 0.0  # the sampled activations move the argmax
    nn_dqn = saac.DQN("NN-DQN", "CartPole-v1", policy_kwargs=SMALL, seed=0, **FAST)
    noise = {k: v.clone() for k, v in nn_dqn.policy.state_dict().items()}
    assert greedy_disagreement(nn_dqn, env, seed=3) > 0.0  # a new noise draw at every behaviour action
    assert all(torch.equal(v, nn_dqn.policy.state_dict()[k]) for k, v in noise.items())  # and the old noise back
    with pytest.raises(ValueError, match="max_steps"):
        greedy_disagreement(dqn, env, seed=3, max_steps=0)
