"""saac.DQN / saac.QRDQN as SB3 users drive them: the variants by name, the checks on bad
settings, MinAtar's settings and network, epsilon schedules, save / load, callbacks, the
progress bar and the live TensorBoard probe."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import torch
from sb3_contrib import QRDQN as SB3QRDQN
from stable_baselines3 import DQN as SB3DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.dqn.policies import MlpPolicy
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

import saac
from saac.algos.dqn.settings import MINATAR_DQN
from saac.nn import NoisyLinear
from saac.policies.minatar import MinAtarConvTrunk
from saac.resume import ResumableEnv
from tests.dqn.test_dqn_acting import FAST, SMALL, cartpole_obs

pytestmark = pytest.mark.usefixtures("one_torch_thread")
ALL = [(saac.DQN, v) for v in saac.DQN.VARIANTS] + [(saac.QRDQN, v) for v in saac.QRDQN.VARIANTS]


# --- bad input ----------------------------------------------------------------------------------
def test_an_unknown_variant_lists_the_variants():
    with pytest.raises(
        ValueError, match=r"policy must be a variant name of DQN .* one of \['SA-DQN', .*got 'SADQN'; did you mean 'SA-DQN'\?"
    ):
        saac.DQN("SADQN", "CartPole-v1")
    with pytest.raises(ValueError, match=r"variant name of QRDQN or a policy class: one of \['SA-QRDQN'"):
        saac.QRDQN("SA-DQN", "CartPole-v1")


@pytest.mark.parametrize("algo", [saac.DQN, saac.QRDQN])
def test_a_box_action_space_is_refused_naming_the_space(algo):
    with pytest.raises(ValueError, match=r"action_space must be a gymnasium.spaces.Discrete .* got Box\(-2.0, 2.0, \(1,\)"):
        algo(algo.VARIANTS[1], "Pendulum-v1")


@pytest.mark.parametrize("variant", ["SA-DQN", "NN-DQN"])
@pytest.mark.parametrize(
    "setting", [dict(exploration_final_eps=0.01), dict(exploration_fraction=0.2), dict(exploration_steps=1000)]
)
def test_epsilon_settings_on_a_noise_variant_are_refused_as_ignored(variant, setting):
    (name,) = setting
    with pytest.raises(
        ValueError, match=rf"{name} would be ignored: '{variant}' acts without epsilon-greedy .*epsilon_greedy=True"
    ):
        saac.DQN(variant, "CartPole-v1", **setting)


def test_epsilon_greedy_on_top_of_the_noise_takes_the_settings():
    model = saac.DQN("NN-DQN", "CartPole-v1", seed=0, epsilon_greedy=True, exploration_final_eps=0.2, learning_starts=0,
                     exploration_fraction=0.5, policy_kwargs=SMALL, **FAST)  # fmt: skip
    rates: list[float] = []
    model.learn(100, callback=lambda _locals, _globals: rates.append(model.exploration_rate) or True)
    assert rates[0] == 0.0 and rates[25] == pytest.approx(1.0 - 0.8 * 25 / 50)  # rates[t]: after t steps; SB3 anneals over 50
    assert model.exploration_rate == pytest.approx(0.2)
    twin = saac.DQN("DQN", "CartPole-v1", epsilon_greedy=False, policy_kwargs=SMALL)  # a greedy twin: epsilon 0
    assert twin.exploration_initial_eps == twin.exploration_final_eps == 0.0


@pytest.mark.parametrize("value", ["4", math.nan, math.inf, True])
def test_a_bad_neg_log_var_names_the_parameter(value):
    with pytest.raises(ValueError, match=r"neg_log_var must be a finite number, got"):
        saac.DQN("SA-DQN", "CartPole-v1", policy_kwargs=dict(neg_log_var=value))
    sigma = saac.DQN("SA-DQN", "CartPole-v1", policy_kwargs=dict(neg_log_var=-2)).q_net.sa.sigma
    assert sigma == pytest.approx(math.e)  # any finite s is a variance: s = -2 is sigma e


@pytest.mark.parametrize(
    "variant,setting,message",
    [
        ("DQN", dict(neg_log_var=4), r"neg_log_var must not be set for DQN / QRDQN: its Q-network has no noise"),
        ("NN-DQN", dict(sigma=0.1), r"sigma must not be set for NN-DQN / NN-QRDQN: its noise is in the weights"),
        ("SA-DQN", dict(sigma0=0.5), r"sigma0 must not be set for SA-DQN / SA-QRDQN: .* takes \('stochastic', 'sigma'"),
        ("SA-DQN", dict(sigma=0.1, neg_log_var=4), r"give sigma or neg_log_var, not both"),
        ("SA-DQN", dict(update_activations="sampled"), r"update_activations must be one of \('map', 'online', 'both'\)"),
        ("SA-DQN", dict(stochastic="none"), r"stochastic \(the SA layer's noisy units\) must be one of \('half', 'full'\)"),
        ("DQN", dict(inference="vote"), r"inference must be one of \('map',\), got 'vote'"),
        ("SA-DQN", dict(net_arch=[]), r"net_arch must end with a hidden layer of width >= 2"),
        ("NN-DQN", dict(sigma0=0.0), r"sigma0 must be a finite number > 0"),
    ],
)
def test_settings_a_variant_cannot_use_raise_naming_them(variant, setting, message):
    with pytest.raises(ValueError, match=message):
        saac.DQN(variant, "CartPole-v1", policy_kwargs=setting)


def test_other_bad_algorithm_settings_raise():
    with pytest.raises(ValueError, match=r"defaults must be one of \('sb3', 'minatar', 'revisiting_rainbow'\), got 'nature'"):
        saac.DQN("DQN", "CartPole-v1", defaults="nature")
    with pytest.raises(ValueError, match=r"exploration_steps .* or exploration_fraction .*, not both"):
        saac.DQN("DQN", "CartPole-v1", exploration_steps=100, exploration_fraction=0.1)
    with pytest.raises(
        ValueError,
        match=r"exploration_steps \(env steps of epsilon's annealing after learning_starts\) must be None or an int >= 1",
    ):
        saac.DQN("DQN", "CartPole-v1", exploration_steps=0)
    with pytest.raises(ValueError, match=r"epsilon_greedy must be True or False, got 'yes'"):
        saac.DQN("SA-DQN", "CartPole-v1", epsilon_greedy="yes")


# --- MinAtar's settings and network -------------------------------------------------------------
def test_minatar_defaults_are_minatars_dqn_and_its_network():
    model = saac.DQN("SA-DQN", "saac/MinAtar-Breakout-v0", defaults="minatar", seed=0, policy_kwargs=dict(neg_log_var=4))
    assert (model.learning_rate, model.buffer_size, model.batch_size, model.learning_starts, model.gamma) == (
        2.5e-4,
        100_000,
        32,
        5_000,
        0.99,
    )
    assert (model.train_freq.frequency, model.gradient_steps, model.target_update_interval, model.tau) == (1, 1, 1_000, 1.0)
    assert model.max_grad_norm == math.inf
    opt = model.policy.optimizer
    assert isinstance(opt, torch.optim.RMSprop)
    group = opt.param_groups[0]
    assert (group["lr"], group["alpha"], group["momentum"], group["eps"], group["centered"]) == (2.5e-4, 0.95, 0.95, 0.01, True)
    net = model.q_net
    assert isinstance(net.features_extractor, MinAtarConvTrunk) and net.features_dim == 16 * 8 * 8
    assert net.sa.linear.in_features == 1024 and net.sa.linear.out_features == 128 and net.sa.z_features == 64
    assert net.sa.sigma == pytest.approx(math.exp(-2)) and net.head.out_features == 3  # Breakout's minimal action set
    assert model.exploration_initial_eps == model.exploration_final_eps == 0.0  # SA-DQN: its activations explore
    noisy = saac.DQN("NN-DQN", "saac/MinAtar-Breakout-v0", defaults="minatar").q_net
    assert [(m.in_features, m.out_features) for m in noisy.noisy_layers()] == [(1024, 128), (128, 3)]  # the conv stays plain
    assert not any(isinstance(m, NoisyLinear) for m in noisy.features_extractor.modules())


def test_minatar_epsilon_anneals_over_100k_steps_after_the_random_ones():
    model = saac.DQN("DQN", "saac/MinAtar-Breakout-v0", defaults="minatar")
    assert (model.exploration_initial_eps, model.exploration_final_eps, model.exploration_steps) == (1.0, 0.1, 100_000)
    model.set_logger(configure(None, []))  # learn() would set one up
    rates = {}
    for t in (0, 5_000, 55_000, 105_000, 400_000):
        model.num_timesteps = t
        model._on_step()  # SB3 calls it after every env step
        rates[t] = model.exploration_rate
    assert rates == pytest.approx({0: 1.0, 5_000: 1.0, 55_000: 0.55, 105_000: 0.1, 400_000: 0.1})


def test_exploration_steps_count_from_learning_starts_in_a_real_run():
    model = saac.DQN("DQN", "CartPole-v1", seed=0, learning_starts=100, exploration_steps=400, policy_kwargs=SMALL, **FAST)
    model.learn(300)
    assert model.exploration_rate == pytest.approx(1.0 + (0.05 - 1.0) * (300 - 100) / 400)


def test_given_settings_win_over_minatars():
    model = saac.DQN("DQN", "CartPole-v1", defaults="minatar", learning_starts=10, exploration_fraction=0.3,
                     policy_kwargs=dict(SMALL, optimizer_class=torch.optim.Adam))  # fmt: skip
    assert model.learning_starts == 10 and model.exploration_steps is None and model.exploration_fraction == 0.3
    assert isinstance(model.policy.optimizer, torch.optim.Adam) and model.target_update_interval == 1_000


def test_minatar_native_vector_env_trains_every_variant():
    for algo, variant in ALL:
        env = saac.MinAtarVecEnv("Breakout", 2, seed=0)
        model = algo(variant, env, defaults="minatar", learning_starts=50, buffer_size=500, seed=0,
                     policy_kwargs={"n_quantiles": 5} if algo is saac.QRDQN else None)  # fmt: skip
        model.learn(120)
        assert model.num_timesteps == 120 and model._n_updates > 0


# --- SB3's machinery ------------------------------------------------------------------------------
@pytest.mark.parametrize("algo,variant", ALL)
def test_save_and_load_keep_the_variant_its_settings_and_its_actions(algo, variant, tmp_path):
    kw = {"SA": dict(neg_log_var=2.0, update_activations="online"), "NN": dict(sigma0=0.4)}.get(variant[:2], {})
    model = algo(variant, "CartPole-v1", seed=0, learning_starts=50, policy_kwargs={**SMALL, **kw}, **FAST)
    model.learn(120)
    model.save(tmp_path / "m.zip")
    loaded = algo.load(tmp_path / "m.zip", env=model.get_env())
    assert type(loaded.policy) is type(model.policy) and loaded.epsilon_greedy == model.epsilon_greedy
    assert loaded.exploration_final_eps == model.exploration_final_eps
    assert loaded.policy.layer == model.policy.layer and loaded.policy.update_activations == model.policy.update_activations
    assert loaded.policy.online.update_sample == model.policy.online.update_sample
    a, b = model.policy.state_dict(), loaded.policy.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    obs = cartpole_obs(32)
    assert np.array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    loaded.learn(60, reset_num_timesteps=False)  # and it trains on
    assert loaded.num_timesteps == 180


@pytest.mark.parametrize("algo,variant", [(saac.DQN, "DQN"), (saac.QRDQN, "SA-QRDQN"), (saac.QRDQN, "NN-QRDQN")])
def test_a_model_resumed_from_its_checkpoint_and_training_state_trains_on_bit_for_bit(algo, variant, tmp_path):
    # CueRecall's episodes are 6 steps: the checkpoint at step 36 falls at an episode start
    def model() -> Any:
        env = make_vec_env("saac/CueRecall-v0", 1, seed=3, wrapper_class=ResumableEnv)
        return algo(variant, env, seed=0, learning_starts=12, buffer_size=30, batch_size=8, policy_kwargs=SMALL)

    whole = model()  # uninterrupted; the global generators are its own until it is done
    whole.learn(36)
    whole.learn(36, reset_num_timesteps=False)
    first = model()
    first.learn(36)
    first.save(tmp_path / "m.zip")
    first.save_training_state(tmp_path / "m.train.pkl")
    resumed = algo.load(tmp_path / "m.zip", env=make_vec_env("saac/CueRecall-v0", 1, seed=99, wrapper_class=ResumableEnv))
    restarted = resumed.load_training_state(tmp_path / "m.train.pkl")
    assert not restarted.any() and resumed.replay_buffer.size() == 30
    resumed.learn(36, reset_num_timesteps=False)
    a, b = whole.policy.state_dict(), resumed.policy.state_dict()
    assert resumed.num_timesteps == whole.num_timesteps == 72 and resumed._n_updates == whole._n_updates
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert np.array_equal(whole.replay_buffer.observations, resumed.replay_buffer.observations)
    bare = algo.load(tmp_path / "m.zip", env=make_vec_env("saac/CueRecall-v0", 1, seed=3, wrapper_class=ResumableEnv))
    bare.learn(36, reset_num_timesteps=False)  # without the training state: an empty buffer, other numbers
    assert not all(torch.equal(a[k], v) for k, v in bare.policy.state_dict().items())


def test_sb3s_own_policy_runs_under_saac_dqn_with_epsilon_greedy():
    # SB3's MlpPolicy under saac.DQN: SB3's epsilon-greedy DQN, step for step, 5 target copies included (each model
    # seeds the generators its learn() uses)
    trained = []
    for cls in (SB3DQN, saac.DQN):
        model = cls(MlpPolicy, "CartPole-v1", seed=0, learning_starts=50, train_freq=2, target_update_interval=50,
                    policy_kwargs=SMALL, **FAST)  # fmt: skip
        model.learn(300)
        trained.append(model)
    sb3_model, model = trained
    assert type(model.policy) is MlpPolicy and model.epsilon_greedy
    assert model.exploration_rate == sb3_model.exploration_rate > 0 and model._n_updates == sb3_model._n_updates > 0
    np.testing.assert_array_equal(model.replay_buffer.actions, sb3_model.replay_buffer.actions)
    a, b = sb3_model.policy.state_dict(), model.policy.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_callbacks_and_the_progress_bar_run_as_in_sb3():
    class Count(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.steps = 0

        def _on_step(self) -> bool:
            self.steps += 1
            return self.steps < 150

    cb = Count()
    model = saac.DQN("SA-DQN", "CartPole-v1", seed=0, learning_starts=50, policy_kwargs=SMALL, **FAST)
    model.learn(1_000, callback=cb, progress_bar=True)
    assert cb.steps == 150 and model.num_timesteps == 150  # the callback stopped training


@pytest.mark.parametrize(
    "ours,variant,theirs,net,extra",
    [(saac.DQN, "DQN", SB3DQN, "q_net", {}), (saac.QRDQN, "QRDQN", SB3QRDQN, "quantile_net", {"n_quantiles": 5})],
)
def test_the_twins_train_bit_for_bit_as_sb3s_dqn_and_sb3_contribs_qrdqn_from_the_same_weights(ours, variant, theirs, net, extra):
    # the same weights (online and target) and seeds: the same rollouts, replay samples, losses, gradient steps
    # and target copies, so after 1,000 steps (200 random, 400 updates, 10 target copies) the same networks
    kw = dict(seed=0, learning_starts=200, train_freq=4, gradient_steps=2, target_update_interval=100,
              exploration_fraction=0.5, policy_kwargs={**SMALL, **extra}, **FAST)  # fmt: skip
    sb3_model, twin = theirs("MlpPolicy", "CartPole-v1", **kw), ours(variant, "CartPole-v1", **kw)
    defaults = ours(variant, "CartPole-v1", policy_kwargs=extra), theirs("MlpPolicy", "CartPole-v1", policy_kwargs=extra)
    for setting in ("exploration_initial_eps", "exploration_final_eps", "exploration_fraction", "target_update_interval",
                    "learning_starts", "batch_size", "gamma", "max_grad_norm", "tau"):  # fmt: skip
        assert getattr(defaults[0], setting) == getattr(defaults[1], setting), setting
    nets = (net, f"{net}_target")
    with torch.no_grad():
        for name in nets:
            mine, sb3s = list(getattr(twin, name).parameters()), list(getattr(sb3_model, name).parameters())
            assert [p.shape for p in mine] == [p.shape for p in sb3s]
            for p, q in zip(mine, sb3s):
                p.copy_(q)
    start = [p.detach().clone() for p in getattr(twin, net).parameters()]
    for model in (sb3_model, twin):
        model.set_random_seed(0)  # numpy's global generator too: each learn() from the same state
        model.learn(1_000)
    assert twin._n_updates == sb3_model._n_updates == 400
    np.testing.assert_array_equal(twin.replay_buffer.observations, sb3_model.replay_buffer.observations)
    np.testing.assert_array_equal(twin.replay_buffer.actions, sb3_model.replay_buffer.actions)
    for name in nets:
        for (key, p), q in zip(getattr(twin, name).named_parameters(), getattr(sb3_model, name).parameters()):
            assert torch.equal(p, q), (name, key)
    trained, target = list(getattr(twin, net).parameters()), list(getattr(twin, nets[1]).parameters())
    assert not any(torch.equal(p, q) for p, q in zip(trained, start))  # it trained
    assert not all(torch.equal(p, q) for p, q in zip(trained, target))  # the target lags: copies, not a tie


def q_scalars(log_dir) -> dict[str, list[float]]:
    (run,) = [p for p in log_dir.iterdir() if p.is_dir()]
    events = EventAccumulator(str(run))
    events.Reload()
    return {k: [e.value for e in events.Scalars(k)] for k in events.Tags()["scalars"] if k.startswith("saac/")}


@pytest.mark.parametrize("algo,variant", [(saac.DQN, "SA-DQN"), (saac.DQN, "NN-DQN"), (saac.QRDQN, "SA-QRDQN")])
def test_the_live_probe_logs_q_variance_and_disagreement_and_leaves_training_alone(algo, variant, tmp_path):
    kw = dict(neg_log_var=0.0) if variant.startswith("SA") else {}
    extra = {"n_quantiles": 5} if algo is saac.QRDQN else {}
    models = []
    for probe in (True, False):
        m = algo(variant, "CartPole-v1", seed=0, learning_starts=50, tensorboard_log=str(tmp_path / str(probe)), probe=probe,
                 probe_every=40, policy_kwargs={**SMALL, **kw, **extra}, **FAST)  # fmt: skip
        m.learn(400)
        models.append(m)
    scalars = q_scalars(tmp_path / "True")
    expected = {"saac/q_variance", "saac/q_variance_max", "saac/policy_disagreement"}
    assert expected <= set(scalars) and (variant != "NN-DQN" or "saac/noisy_sigma_abs_mean" in scalars)
    assert all(v > 0 for v in scalars["saac/q_variance"]) and len(scalars["saac/q_variance"]) >= 2
    assert all(0.0 <= v <= 1.0 for v in scalars["saac/policy_disagreement"])
    a, b = (m.policy.state_dict() for m in models)
    assert all(torch.equal(a[k], b[k]) for k in a)  # the probe draws its samples without touching training's


def test_minatar_conv_trunk_is_minatars_convolution():
    obs_space = saac.MinAtarVecEnv("SpaceInvaders", 1).observation_space
    trunk = MinAtarConvTrunk(obs_space)
    assert trunk.features_dim == 1024 and trunk.cnn[0].in_channels == 6 and trunk.cnn[0].out_channels == MINATAR_DQN.conv_filters
    assert trunk(torch.zeros((2, *obs_space.shape))).shape == (2, 1024)
    with pytest.raises(ValueError, match=r"observation_space must have shape \(C, 10, 10\) for MinAtarConvTrunk, got \(4,\)"):
        MinAtarConvTrunk(saac.DQN("DQN", "CartPole-v1").observation_space)
