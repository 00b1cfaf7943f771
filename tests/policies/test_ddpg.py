"""saac.DDPG / saac.TD3 and their actors (paper section 4.2): activations sampled for behaviour
actions only, parameter noise with SB2's semantics, and the SB3 features all variants keep."""

from __future__ import annotations

import csv
import math
import re

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.torch_layers import FlattenExtractor, NatureCNN
from stable_baselines3.td3.policies import MlpPolicy

import saac
from saac.policies.ddpg import ParamNoisePolicy, StochasticActorPolicy, perturbable_parameters

SMALL = dict(net_arch=[32, 32])
FAST = dict(buffer_size=2_000, batch_size=32)
VARIANTS = [(saac.DDPG, v) for v in saac.DDPG.VARIANTS] + [(saac.TD3, v) for v in saac.TD3.VARIANTS]
IDS = [v for _, v in VARIANTS]


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def pendulum_obs(n: int, seed: int = 0) -> np.ndarray:
    space = gym.make("Pendulum-v1").observation_space
    space.seed(seed)
    return np.stack([space.sample() for _ in range(n)])


class TinyImageEnv(gym.Env):
    """36x36 RGB frames (NatureCNN's smallest input), two continuous actions, 20-step episodes."""

    observation_space = spaces.Box(0, 255, (36, 36, 3), np.uint8)
    action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self.observation_space.sample(), {}

    def step(self, action):
        self.t += 1
        return self.observation_space.sample(), -float(np.sum(np.square(action))), False, self.t >= 20, {}


# --- the update never sees sampled activations ------------------------------------------------
@pytest.mark.parametrize("algo,variant", [(saac.DDPG, "SDDPG"), (saac.TD3, "SA-TD3"), (saac.DDPG, "PN-DDPG")])
def test_update_is_bit_identical_with_behaviour_sampling_on_and_off(algo, variant):
    kw = dict(stochastic="full", sigma=1.0) if variant != "PN-DDPG" else dict(sigma0=1.0)
    models = []
    for noise in (True, False):
        m = algo(variant, "Pendulum-v1", seed=3, learning_starts=10_000, policy_kwargs={**SMALL, **kw}, **FAST)
        m.learn(400)  # warm-up only: identical random transitions in both replay buffers
        m.policy.noise_enabled = noise
        models.append(m)
    on, off = models
    obs = torch.as_tensor(pendulum_obs(8))
    with torch.no_grad():  # the switch really differs: behaviour actions move with sigma = 1
        assert not torch.equal(on.policy.behaviour_actions(obs), off.policy.behaviour_actions(obs))
        assert torch.equal(off.policy.behaviour_actions(obs), off.actor(obs))
    before = {k: v.clone() for k, v in on.policy.state_dict().items()}
    for m in models:
        torch.manual_seed(11)
        np.random.seed(11)
        m.train(gradient_steps=60, batch_size=32)  # 60 steps: PN-DDPG adapts sigma once in them
    a, b = on.policy.state_dict(), off.policy.state_dict()
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a), [k for k in a if not torch.equal(a[k], b[k])]
    critic_first = "critic.qf0.joint_net.0.weight" if variant == "PN-DDPG" else "critic.qf0.0.weight"  # its LayerNorm critic
    for k in ("actor.head.0.weight", "actor_target.sa.linear.weight", critic_first):
        assert not torch.equal(a[k], before[k]), k  # the update did train actor, target and critic


def actor_by_hand(actor, obs: torch.Tensor, eps: torch.Tensor | None = None, sigma: float = 0.0) -> torch.Tensor:
    """The [32, 32] SA actor from its weights: ``h = relu(W_1 s + b_1)``, ``[x; mu] = W h + b`` (x the
    first 16 rows), ``z = mu + sigma eps`` (``z = mu`` without eps), ``a = tanh(W_a relu(cat[x, z]) + b_a)``."""
    w1, b1 = actor.trunk[0].weight, actor.trunk[0].bias
    w, b = actor.sa.linear.weight, actor.sa.linear.bias
    wa, ba = actor.head[0].weight, actor.head[0].bias
    pre = torch.relu(obs @ w1.T + b1) @ w.T + b
    x, mu = pre[:, :16], pre[:, 16:]
    z = mu if eps is None else mu + sigma * eps  # eps (n, B, 16): n samples
    x = x if eps is None else x.expand(eps.shape[0], *x.shape)
    return torch.tanh(torch.relu(torch.cat([x, z], -1)) @ wa.T + ba)


def test_update_paths_are_map_in_train_and_eval_mode():
    policy = saac.DDPG("SDDPG", "Pendulum-v1", seed=0, policy_kwargs=dict(SMALL, sigma=0.5)).policy
    with torch.no_grad():  # a target that differs from the actor, so that each is checked against its own weights
        for p in policy.actor_target.parameters():
            p.add_(0.1)
    obs = torch.as_tensor(pendulum_obs(16))
    for mode in (True, False):
        policy.set_training_mode(mode)
        with torch.no_grad():
            # the actor and its target as the updates read them: z = mu, computed here from the weights
            torch.testing.assert_close(policy.actor(obs), actor_by_hand(policy.actor, obs), rtol=1e-6, atol=1e-7)
            torch.testing.assert_close(policy.actor_target(obs), actor_by_hand(policy.actor_target, obs), rtol=1e-6, atol=1e-7)
            assert not torch.allclose(policy.actor_target(obs), policy.actor(obs))
            # behaviour actions sample in train and eval mode alike (SB3 acts in eval mode)
            behaviour = policy.behaviour_actions(obs)
            torch.testing.assert_close(behaviour, actor_by_hand(policy.actor, obs, policy.actor.sa.last_eps[None], 0.5)[0])
            assert (behaviour - policy.actor(obs)).abs().max() > 1e-3


# --- behaviour vs MAP actions ----------------------------------------------------------------
@pytest.mark.parametrize("algo,variant", [(saac.DDPG, "SDDPG"), (saac.TD3, "SA-TD3")])
def test_rollout_actions_vary_with_the_noise_and_map_ones_do_not(algo, variant):
    model = algo(
        variant, make_vec_env("Pendulum-v1", n_envs=4, seed=0), seed=0, learning_starts=0, policy_kwargs=dict(SMALL, sigma=0.5)
    )
    obs = model.env.reset()
    model._last_obs = obs
    model.policy.set_training_mode(False)  # as SB3's collect_rollouts
    first, _ = model._sample_action(0, None, 4)  # SB3's own rollout call
    second, _ = model._sample_action(0, None, 4)
    assert np.abs(first - second).max() > 1e-3
    map1, map2 = model.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    assert np.array_equal(map1, map2)
    model.policy.noise_enabled = False
    assert np.array_equal(model._sample_action(0, None, 4)[0], map1)


def test_deterministic_variants_act_with_map_and_ddpg_adds_ou_noise():
    model = saac.DDPG("DDPG", "Pendulum-v1", seed=0, learning_starts=0, policy_kwargs=SMALL)
    obs = model.env.reset()
    model._last_obs = obs
    assert np.array_equal(model.predict(obs, deterministic=False)[0], model.predict(obs, deterministic=True)[0])
    noisy, _ = model._sample_action(0, model.action_noise, 1)
    assert not np.array_equal(noisy, model.predict(obs, deterministic=True)[0])


def test_default_action_noise_follows_the_variant_and_a_given_one_is_kept():
    env = "Pendulum-v1"
    ddpg = saac.DDPG("DDPG", env, policy_kwargs=SMALL)
    assert isinstance(ddpg.action_noise, OrnsteinUhlenbeckActionNoise)
    assert np.allclose(ddpg.action_noise._sigma, 0.2) and np.allclose(ddpg.action_noise._mu, 0.0)
    td3 = saac.TD3("TD3", env, policy_kwargs=SMALL)
    assert isinstance(td3.action_noise, NormalActionNoise) and np.allclose(td3.action_noise._sigma, 0.1)
    for algo, variant in [(saac.DDPG, "SDDPG"), (saac.DDPG, "PN-DDPG"), (saac.TD3, "SA-TD3"), (saac.TD3, "PN-TD3")]:
        assert algo(variant, env, policy_kwargs=SMALL).action_noise is None
    given = NormalActionNoise(np.zeros(1), 0.3 * np.ones(1))
    assert saac.DDPG("SDDPG", env, action_noise=given, policy_kwargs=SMALL).action_noise is given
    assert saac.DDPG("DDPG", env, action_noise=None, policy_kwargs=SMALL).action_noise is None
    plain = saac.DDPG(MlpPolicy, env, policy_kwargs=dict(net_arch=[32, 32]))  # SB3's own actor
    assert isinstance(plain.action_noise, OrnsteinUhlenbeckActionNoise)
    assert plain.policy_kwargs["n_critics"] == 1


# --- inference -------------------------------------------------------------------------------
def test_vote_is_the_mean_of_the_sampled_actions_and_sample_latents_has_one_row_per_sample():
    policy = saac.DDPG("SDDPG", "Pendulum-v1", seed=0, policy_kwargs=dict(SMALL, sigma=0.5, inference="vote", n_votes=7)).policy
    obs = torch.as_tensor(pendulum_obs(5))
    assert policy.sample_latents(obs, 7).shape == (7, 5, 32)
    with torch.no_grad():
        voted = policy._predict(obs, deterministic=True)
        eps = policy.actor.sa.last_eps  # the 7 draws per observation behind the vote
        assert eps.shape == (7, 5, 16) and not torch.equal(eps[0], eps[1])
        by_hand = actor_by_hand(policy.actor, obs, eps, 0.5)  # (7, 5, 1): the action of each sampled activation
    torch.testing.assert_close(voted, by_hand.mean(0), rtol=1e-6, atol=1e-7)
    assert (voted - policy.actor(obs)).abs().max() > 1e-4  # not the MAP action


def test_q_variance_is_positive_with_activation_noise_and_zero_without():
    policy = saac.DDPG("SDDPG", "Pendulum-v1", seed=0, policy_kwargs=dict(SMALL, sigma=0.5)).policy
    obs = pendulum_obs(6)
    var = policy.q_variance(obs, n=5)
    assert var.shape == (6,) and (var > 0).all()
    assert np.ndim(policy.q_variance(obs[0], n=5)) == 0
    policy.noise_enabled = False
    assert np.all(policy.q_variance(obs, n=5) < 1e-12)  # equal samples (float32 rounding aside)


# --- parameter noise -------------------------------------------------------------------------
def image_pn_policy(sigma0: float = 0.3) -> ParamNoisePolicy:
    obs_space = spaces.Box(0, 255, (3, 36, 36), np.uint8)
    return ParamNoisePolicy(obs_space, spaces.Box(-1, 1, (2,), np.float32), lambda _: 1e-3, net_arch=[64, 64], sigma0=sigma0)


def test_perturbed_actor_differs_by_the_sigma_it_reports_and_spares_layer_norm_and_the_extractor():
    torch.manual_seed(0)
    policy = image_pn_policy(sigma0=0.3)
    actor, perturbed = policy.actor, policy.perturbed_actor
    assert isinstance(actor.features_extractor, NatureCNN)
    assert policy.actor.features_extractor is not policy.critic.features_extractor  # separate encoders
    names = perturbable_parameters(actor)
    assert set(names) == {"trunk.0.weight", "trunk.0.bias", "sa.linear.weight", "sa.linear.bias", "head.0.weight", "head.0.bias"}
    src, dst = dict(actor.named_parameters()), dict(perturbed.named_parameters())
    for _ in range(2):  # at construction, and again after sigma moved
        diff = torch.cat([(dst[n] - src[n]).detach().flatten() for n in names])
        n = diff.numel()  # ~33k parameters: the std's relative sampling error is about 1 / sqrt(2n) = 0.4%
        assert abs(float(diff.std()) / policy.param_noise_std - 1) < 5 / math.sqrt(2 * n)
        assert abs(float(diff.mean())) < 5 * policy.param_noise_std / math.sqrt(n)
        for name in src:
            if name not in names:  # LayerNorm weights/biases and every NatureCNN parameter
                assert torch.equal(src[name], dst[name]), name
        assert any(".1.weight" in k or "post.0" in k for k in src if k not in names)  # LayerNorm is there
        for _ in range(30):
            policy.adapt(1.0)  # above delta: sigma shrinks
        policy.perturb_behaviour_actor()
    assert policy.param_noise_std == pytest.approx(0.3 / 1.01**60)


def test_adaptive_distance_is_the_rms_action_gap_of_the_adaptive_copy():
    torch.manual_seed(0)
    policy = image_pn_policy()
    obs = torch.randint(0, 256, (16, 3, 36, 36), dtype=torch.uint8)
    distance = policy.param_noise_distance(obs)
    with torch.no_grad():
        expected = torch.sqrt(torch.mean((policy.actor(obs) - policy.adaptive_actor(obs)) ** 2))
    assert distance == pytest.approx(float(expected), rel=1e-6) and distance > 0
    assert not torch.equal(policy.adaptive_actor.head[0].weight, policy.perturbed_actor.head[0].weight)


def test_sigma_is_divided_by_1_01_above_delta_and_multiplied_otherwise():
    policy = image_pn_policy(sigma0=0.2)
    assert policy.delta == 0.2 and policy.param_noise_std == 0.2
    assert policy.adapt(0.25) == pytest.approx(0.2 / 1.01)  # distance above delta
    assert policy.adapt(0.15) == pytest.approx(0.2)  # below delta
    assert policy.adapt(0.2) == pytest.approx(0.2 * 1.01)  # exactly delta is not above it


def test_training_adapts_sigma_every_50_gradient_steps_and_logs_it(tmp_path):
    model = saac.DDPG("PN-DDPG", "Pendulum-v1", seed=0, learning_starts=100, policy_kwargs=SMALL, **FAST)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    adaptations: list[tuple[int, float, float]] = []  # (gradient steps done, sigma before, distance measured)
    adapt = model.policy.adapt_param_noise

    def counted(obs):
        sigma = model.policy.param_noise_std
        distance = adapt(obs)
        adaptations.append((model._n_updates, sigma, distance))
        return distance

    model.policy.adapt_param_noise = counted
    model.learn(1000)  # steps 101..1000 train: one gradient step each
    assert model._n_updates == 900
    assert [n for n, _, _ in adaptations] == list(range(50, 901, 50))  # 18 adaptations, one per 50 gradient steps
    sigmas = [0.2]  # sigma0; each step / 1.01 above delta = 0.2, * 1.01 otherwise
    for _, before, distance in adaptations:
        assert before == pytest.approx(sigmas[-1], rel=1e-12)
        sigmas.append(sigmas[-1] / 1.01 if distance > 0.2 else sigmas[-1] * 1.01)
    assert model.policy.param_noise_std == pytest.approx(sigmas[-1], rel=1e-12)
    # every dump logs the sigma after the adaptations of its gradient steps, and the distance last measured
    with open(tmp_path / "progress.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("train/param_noise_std")]
    assert rows
    for r in rows:
        done = int(r["train/n_updates"]) // 50
        assert float(r["train/param_noise_std"]) == pytest.approx(sigmas[done], rel=1e-6)
        assert float(r["train/param_noise_distance"]) == pytest.approx(adaptations[done - 1][2], rel=1e-6)


@pytest.mark.parametrize("n_envs", [1, 2])
def test_perturbed_actor_is_fixed_within_an_episode_and_redrawn_when_one_ends(n_envs):
    model = saac.DDPG(
        "PN-DDPG", make_vec_env("Pendulum-v1", n_envs=n_envs, seed=0), seed=0, learning_starts=10_000, policy_kwargs=SMALL, **FAST
    )
    weights = lambda: model.policy.perturbed_actor.head[0].weight.clone()  # noqa: E731
    model.learn(150 * n_envs)  # Pendulum episodes last 200 steps
    start = weights()
    model.learn(40 * n_envs, reset_num_timesteps=False)  # step 190: no episode has ended
    assert torch.equal(weights(), start)
    model.learn(20 * n_envs, reset_num_timesteps=False)  # step 210: the episodes ended at 200
    assert not torch.equal(weights(), start)


def test_save_load_restores_sigma_and_the_perturbed_copies(tmp_path):
    model = saac.DDPG("PN-DDPG", "Pendulum-v1", seed=0, learning_starts=100, policy_kwargs=SMALL, **FAST)
    model.learn(500)  # 400 gradient steps: sigma moved 8 times (up and down: they may cancel)
    model.policy.adapt(1.0 if model.policy.param_noise_std <= 0.2 else 0.0)  # one more step away from sigma0
    assert model.policy.param_noise_std != 0.2
    model.save(tmp_path / "pn")
    loaded = saac.DDPG.load(tmp_path / "pn")
    assert isinstance(loaded.policy, ParamNoisePolicy)
    assert loaded.policy.param_noise_std == model.policy.param_noise_std
    for copy in ("perturbed_actor", "adaptive_actor", "actor"):
        a, b = getattr(model.policy, copy).state_dict(), getattr(loaded.policy, copy).state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a), copy
    obs = pendulum_obs(4)
    assert np.array_equal(loaded.predict(obs, deterministic=False)[0], model.predict(obs, deterministic=False)[0])


@pytest.mark.parametrize("algo,variant", VARIANTS, ids=IDS)
def test_every_variant_trains_on_vec_envs_with_callbacks_tensorboard_progress_bar_and_saves(algo, variant, tmp_path):
    class Count(BaseCallback):
        calls = 0

        def _on_step(self) -> bool:
            Count.calls += 1
            return True

    env = make_vec_env("Pendulum-v1", n_envs=2, seed=0)
    model = algo(variant, env, seed=0, learning_starts=64, gradient_steps=-1, train_freq=4,
                 tensorboard_log=str(tmp_path / "tb"), policy_kwargs=SMALL, **FAST)  # fmt: skip
    model.learn(200, callback=Count(), progress_bar=True)
    model.learn(100, reset_num_timesteps=False)
    assert Count.calls == 100 and model.num_timesteps == 304 and model._n_updates > 0
    assert any((tmp_path / "tb").rglob("events.out.tfevents*"))
    model.save(tmp_path / "m")
    loaded = algo.load(tmp_path / "m", env=env)
    obs = env.reset()
    assert np.array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    assert type(loaded.policy) is type(model.policy) and type(loaded.action_noise) is type(model.action_noise)
    loaded.learn(50, reset_num_timesteps=False)


def test_image_observations_use_nature_cnn_with_separate_encoders_and_train():
    model = saac.DDPG("SDDPG", TinyImageEnv(), seed=0, learning_starts=32, buffer_size=200, batch_size=8,
                      policy_kwargs=dict(net_arch=[16, 16]))  # fmt: skip
    assert isinstance(model.actor.features_extractor, NatureCNN)
    assert model.actor.features_extractor is not model.critic.features_extractor
    model.learn(64)
    assert model._n_updates == 32
    pn = saac.DDPG(
        "PN-DDPG", TinyImageEnv(), seed=0, learning_starts=8, buffer_size=200, batch_size=8, policy_kwargs=dict(net_arch=[16, 16])
    )
    pn.learn(60)  # crosses an adaptation (50 steps) on image batches
    assert pn.policy.param_noise_std != 0.2


def test_vector_observations_flatten_and_default_to_sb3_widths():
    policy = saac.DDPG("SDDPG", "Pendulum-v1").policy
    assert isinstance(policy.actor.features_extractor, FlattenExtractor)
    assert policy.actor.net_arch == [400, 300] and policy.actor.sa.z_features == 150
    assert isinstance(policy, StochasticActorPolicy) and policy.stochastic == "half"
    assert policy.actor.sa.sigma == pytest.approx(math.exp(-3))


# --- bad settings ----------------------------------------------------------------------------
BAD = [
    (saac.DDPG, "XDDPG", {}, {}, "policy must be a variant name of DDPG or a policy class: one of ['DDPG', "),
    (saac.TD3, "SDDPG", {}, {}, "policy must be a variant name of TD3 or a policy class: one of ['SA-TD3', "),
    (saac.DDPG, "DDPG", {"stochastic": "half"}, {}, "stochastic must not be set"),
    (saac.DDPG, "PN-DDPG", {"stochastic": "half"}, {}, "stochastic must not be set"),
    (saac.DDPG, "DDPG", {"sigma": 0.1}, {}, "sigma must not be set"),
    (saac.DDPG, "SDDPG", {"stochastic": "most"}, {}, "stochastic must be one of ('half', 'full', 'none')"),
    (saac.DDPG, "SDDPG", {"sigma": 0.0}, {}, "sigma must be a finite number > 0"),
    (saac.DDPG, "PN-DDPG", {"sigma0": 0.0}, {}, "sigma0 must be a finite number > 0"),
    (saac.DDPG, "PN-DDPG", {"delta": -0.1}, {}, "delta must be a finite number > 0"),
    (saac.DDPG, "PN-DDPG", {"layer_norm": False}, {}, "layer_norm must be True"),
    (saac.DDPG, "PN-DDPG", {"adapt_every": 0}, {}, "adapt_every must be an int >= 1"),
    (saac.DDPG, "DDPG", {"inference": "vote"}, {}, "inference must be one of ('map',)"),
    (saac.DDPG, "SDDPG", {"inference": "mode"}, {}, "inference must be one of ('map', 'sample', 'vote')"),
    (saac.DDPG, "SDDPG", {"net_arch": []}, {}, "net_arch for the actor must end with a hidden layer"),
    (saac.DDPG, "SDDPG", {}, {"action_noise": "ou"}, "action_noise must be an SB3 ActionNoise"),
]


@pytest.mark.parametrize("algo,variant,policy_kwargs,kwargs,message", BAD, ids=[b[-1][:40] for b in BAD])
def test_bad_settings_name_the_setting(algo, variant, policy_kwargs, kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        algo(variant, "Pendulum-v1", policy_kwargs=policy_kwargs, **kwargs)


@pytest.mark.parametrize("algo,variant", [(saac.DDPG, "SDDPG"), (saac.TD3, "TD3")])
def test_discrete_action_spaces_are_refused(algo, variant):
    with pytest.raises(ValueError, match=re.escape("action_space must be a gymnasium.spaces.Box")):
        algo(variant, "CartPole-v1")
