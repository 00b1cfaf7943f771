"""One way to choose, name and build a variant in every family: the variant's name as ``policy``,
case-insensitive, unknown names answered with the family's names (closest first), settings that
do not apply refused, ``defaults=`` on TD3, the value variance on the DDPG family, MinAtar's
network in every family, explicit SB3 arguments in the signatures, TensorBoard runs named
after the variant, and recurrent state mistakes that say what was expected."""

from __future__ import annotations

import inspect
import math

import gymnasium as gym
import numpy as np
import pytest
import sb3_contrib
import stable_baselines3 as sb3
import torch

import saac
from saac.bench.models import FAMILIES, MODELS
from saac.policies.minatar import MinAtarConvTrunk, MinAtarTrunk

pytestmark = pytest.mark.usefixtures("one_torch_thread")

CLASSES = {"A2C": saac.A2C, "PPO": saac.PPO, "RecurrentA2C": saac.RecurrentA2C, "DDPG": saac.DDPG, "TD3": saac.TD3,
           "ACER": saac.ACER, "DQN": saac.DQN, "QRDQN": saac.QRDQN}  # fmt: skip
CONTINUOUS = ("DDPG", "TD3")
SMALL = {"A2C": {"net_arch": [8], "latent_dim": 8}, "PPO": {"net_arch": [8], "latent_dim": 8},
         "RecurrentA2C": {"lstm_hidden_size": 8, "head_dim": 8}, "DDPG": {"net_arch": [8, 8]}, "TD3": {"net_arch": [8, 8]},
         "ACER": {"net_arch": [8], "latent_dim": 8}, "DQN": {"net_arch": [8]}, "QRDQN": {"net_arch": [8]}}  # fmt: skip


def env_for(algo: str) -> str:
    return "Pendulum-v1" if algo in CONTINUOUS else "CartPole-v1"


@pytest.mark.parametrize("algo", list(CLASSES))
def test_every_variant_is_chosen_by_its_name_in_any_case(algo):
    cls = CLASSES[algo]
    for variant in cls.variants:
        for name in (variant.name, variant.name.lower(), variant.name.upper()):
            model = cls(name, env_for(algo), policy_kwargs=dict(SMALL[algo]))
            assert type(model.policy) is variant.policy and model.variant_name == variant.name
            for key, value in variant.policy_kwargs.items():  # the settings that make it this variant
                assert getattr(model.policy, key) == value


BENCH_MODELS = {
    "RecurrentA2C": (["A3C-LSTM", "SA3C", "FSA3C", "HPA3C", "NN-A3C", "Dropout-A3C"], ["SA3C", "FSA3C", "HPA3C", "Dropout-A3C"]),
    "A2C": (["A2C", "SA-A2C", "FSA-A2C", "HP-A2C", "NN-A2C", "Dropout-A2C"], ["SA-A2C", "FSA-A2C", "HP-A2C", "Dropout-A2C"]),
    "DDPG": (["DDPG", "SDDPG", "PN-DDPG"], ["SDDPG"]),
    "TD3": (["TD3", "SA-TD3", "PN-TD3"], ["SA-TD3"]),
    "ACER": (["ACER", "SACER", "NN-ACER"], ["SACER"]),
    "DQN": (["DQN", "SA-DQN", "NN-DQN", "Greedy-DQN", "Eps10k-DQN"], ["SA-DQN"]),
    "QRDQN": (["QRDQN", "SA-QRDQN", "NN-QRDQN"], ["SA-QRDQN"]),
}
"""The protocol's models, written out: each family's names in order and the ones tested under every
inference scheme (noise in the activations: Gaussian or dropout)."""


@pytest.mark.parametrize("algo", list(BENCH_MODELS))
def test_the_bench_models_are_each_familys_variants_trained_by_its_algorithm(algo):
    names, stochastic = BENCH_MODELS[algo]
    assert list(getattr(saac, algo).VARIANTS) == names == [v.name for v in FAMILIES[algo]]
    for name in names:
        spec = MODELS[name]
        assert (spec.algo, spec.policy) == (algo, name)
        assert spec.stochastic_activation == (name in stochastic)
    assert list(MODELS) == [n for names, _ in BENCH_MODELS.values() for n in names]


@pytest.mark.parametrize(
    "cls,env,name,closest",
    [(saac.DDPG, "Pendulum-v1", "sddpgg", "SDDPG"), (saac.A2C, "CartPole-v1", "SA-A2", "SA-A2C"),
     (saac.RecurrentA2C, "CartPole-v1", "SA4C", "SA3C"), (saac.DQN, "CartPole-v1", "greedydqn", "Greedy-DQN")],
)  # fmt: skip
def test_an_unknown_name_lists_the_family_closest_first_with_a_did_you_mean(cls, env, name, closest):
    with pytest.raises(ValueError, match=rf"one of \['{closest}', .*got '{name}'; did you mean '{closest}'\?") as e:
        cls(name, env)
    assert all(f"'{v}'" in str(e.value) for v in cls.VARIANTS)


def test_the_issues_examples_run_as_written():
    minatar = saac.MinAtarVecEnv("Breakout", 2)
    cartpole, pendulum = "CartPole-v1", "Pendulum-v1"
    assert saac.A2C("SA-A2C", cartpole).policy.stochastic == "half"
    assert saac.PPO("SA-PPO", cartpole).policy.stochastic == "half"
    assert saac.RecurrentA2C("SA3C", cartpole).policy.variant == "SA3C"
    assert saac.DDPG("SDDPG", pendulum).policy.explores
    assert saac.TD3("SA-TD3", pendulum, defaults="fujimoto").batch_size == 100
    assert saac.ACER("SACER", cartpole).policy.variant == "SACER"
    assert not saac.DQN("Greedy-DQN", cartpole).epsilon_greedy
    assert isinstance(saac.RecurrentA2C("SA3C", minatar).policy.features_extractor, MinAtarTrunk)
    minatar.close()


@pytest.mark.parametrize(
    "make,message",
    [
        (lambda: saac.RecurrentA2C("SA3C", "CartPole-v1", policy_kwargs={"stochastic": "full"}),
         r"policy_kwargs \['stochastic'\] are not settings of 'SA3C'"),
        (lambda: saac.A2C("SA-A2C", "CartPole-v1", policy_kwargs={"stochastic": "full"}),
         r"policy_kwargs\['stochastic'\] = 'full' contradicts the variant 'SA-A2C'"),
        (lambda: saac.A2C("NoisyNetPolicy", "CartPole-v1", policy_kwargs={"stochastic": "half"}),
         r"stochastic='half' does not apply here"),
        (lambda: saac.A2C("SA-A2C", "CartPole-v1", policy_kwargs={"kl_coef": 1e-3}),
         r"kl_coef=0.001 does not apply here: it is a setting of stochastic='hp' \(HP-A2C, HP-PPO\) only"),
        (lambda: saac.PPO("SA-PPO", "CartPole-v1", policy_kwargs={"n_votes": 9}),
         r"n_votes=9 does not apply here: it is a setting of inference='vote' only"),
        (lambda: saac.A2C("SA-A2C", "CartPole-v1", policy_kwargs={"dropout_rate": 0.5}), r"dropout_rate=0.5 does not apply"),
        (lambda: saac.RecurrentA2C("SA3C", "CartPole-v1", policy_kwargs={"kl_coef": 1e-3}),
         r"kl_coef=0.001 does not apply here: it is a setting of HPA3C only"),
        (lambda: saac.RecurrentA2C("A3C-LSTM", "CartPole-v1", policy_kwargs={"sigma0": 0.5}), r"sigma0=0.5 .* NN-A3C only"),
        (lambda: saac.DQN("Greedy-DQN", "CartPole-v1", epsilon_greedy=True),
         r"epsilon_greedy=True contradicts the variant 'Greedy-DQN', which is epsilon_greedy=False"),
        (lambda: saac.TD3("TD3", "Pendulum-v1", defaults="lillicrap"), r"defaults must be one of \('sb3', 'fujimoto'\)"),
    ],
)  # fmt: skip
def test_a_setting_that_does_not_apply_raises_naming_it(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_a_setting_at_its_default_is_accepted_so_saved_models_load(tmp_path):
    model = saac.A2C("SA-A2C", "CartPole-v1", policy_kwargs={"kl_coef": 1e-5, "n_votes": 5})  # the defaults: harmless
    model.save(tmp_path / "m.zip")
    assert saac.A2C.load(tmp_path / "m.zip").policy.stochastic == "half"


def test_td3_takes_fujimotos_settings_and_given_arguments_win():
    model = saac.TD3("SA-TD3", "Pendulum-v1", defaults="fujimoto", tau=0.01)
    c = saac.defaults.FUJIMOTO_TD3
    assert (model.learning_rate, model.batch_size, model.buffer_size, model.learning_starts) == (
        c.learning_rate, c.batch_size, c.buffer_size, c.learning_starts)  # fmt: skip
    assert (model.policy_delay, model.target_policy_noise, model.target_noise_clip, model.tau) == (2, 0.2, 0.5, 0.01)
    assert model.policy.net_arch == [400, 300] and model.defaults == "fujimoto"
    plain = saac.TD3("TD3", "Pendulum-v1")  # SB3's defaults
    assert (plain.batch_size, plain.learning_starts) == (256, 100) and plain.action_noise is not None
    assert np.allclose(plain.action_noise._sigma, c.exploration_noise)


def test_value_variance_covers_the_ddpg_family():
    env = gym.make("Pendulum-v1")
    obs = np.stack([env.reset(seed=i)[0] for i in range(6)])
    kwargs = dict(policy_kwargs={"net_arch": [16, 16], "neg_log_var": -2.0}, seed=0)  # sigma e: a visible spread
    for cls, name in ((saac.DDPG, "SDDPG"), (saac.TD3, "SA-TD3")):
        var = saac.value_variance(cls(name, env, **kwargs), obs, n=8)
        assert var.shape == (6,) and (var > 0).all()
    deterministic = saac.value_variance(saac.DDPG("DDPG", env, policy_kwargs={"net_arch": [16, 16]}), obs)
    assert np.allclose(deterministic, 0.0, atol=1e-10)  # the same action each draw (a batched matmul's last bits aside)
    model = saac.DDPG("SDDPG", env, **kwargs)
    q = model.policy.sample_action_values(torch.as_tensor(obs), 4)  # Q_1(s, pi_z(s)) per draw
    with torch.no_grad():
        a = model.policy.actor.sample_actions(torch.as_tensor(obs), 1)[0]
        assert q.shape == (4, 6) and model.policy.critic.q1_forward(torch.as_tensor(obs), a).shape == (6, 1)


@pytest.mark.parametrize("algo,variant", [("RecurrentA2C", "SA3C"), ("A2C", "SA-A2C"), ("PPO", "NN-PPO"), ("ACER", "SACER"),
                                          ("DQN", "SA-DQN"), ("QRDQN", "QRDQN")])  # fmt: skip
def test_minatar_frames_get_minatars_network_in_every_family(algo, variant):
    env = saac.MinAtarVecEnv("Breakout", 2)
    model = CLASSES[algo](variant, env)
    trunks = [m for m in model.policy.modules() if isinstance(m, (MinAtarTrunk, MinAtarConvTrunk))]
    assert trunks, [type(m).__name__ for m in model.policy.modules()][:8]
    env.close()


@pytest.mark.parametrize(
    "ours,theirs",
    [(saac.A2C, sb3.A2C), (saac.PPO, sb3.PPO), (saac.DDPG, sb3.DDPG), (saac.TD3, sb3.TD3), (saac.DQN, sb3.DQN),
     (saac.QRDQN, sb3_contrib.QRDQN)],
)  # fmt: skip
def test_the_signatures_show_sb3s_arguments_with_sb3s_defaults(ours, theirs):
    mine = inspect.signature(ours.__init__).parameters
    sb3s = inspect.signature(theirs.__init__).parameters
    assert set(sb3s) <= set(mine), set(sb3s) - set(mine)
    assert not any(p.kind is p.VAR_KEYWORD or p.kind is p.VAR_POSITIONAL for p in mine.values())
    for name, p in sb3s.items():
        if name in ("self", "policy", "env"):
            continue
        # None: filled from the defaults= set (SB3's own without one); action_noise: the variant's own
        if (mine[name].default is None and p.default is not None) or name == "action_noise":
            continue
        assert mine[name].default == p.default or (math.isnan(p.default) if isinstance(p.default, float) else False), name


@pytest.mark.parametrize("cls,name,env", [(saac.DDPG, "SDDPG", "Pendulum-v1"), (saac.A2C, "SA-A2C", "CartPole-v1"),
                                          (saac.DQN, "greedy-dqn", "CartPole-v1")])  # fmt: skip
def test_tensorboard_runs_carry_the_variant(cls, name, env, tmp_path):
    model = cls(name, env, tensorboard_log=str(tmp_path), learning_starts=10, policy_kwargs={"net_arch": [8]}) if cls is not saac.A2C \
        else cls(name, env, tensorboard_log=str(tmp_path), n_steps=8, policy_kwargs={"net_arch": [8]})  # fmt: skip
    model.learn(32)
    model.learn(32, tb_log_name="mine")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"{model.variant_name}_1", "mine_1"])


def test_recurrent_state_mistakes_name_what_was_expected():
    model = saac.RecurrentA2C("HPA3C", "CartPole-v1", policy_kwargs={"lstm_hidden_size": 8, "head_dim": 8})
    obs = np.zeros((2, 4), np.float32)
    _, state = model.predict(obs)
    with pytest.raises(
        ValueError, match=r"3 arrays \(h, c, z\) of shapes \[\(2, 8\), \(2, 8\), \(2, 4\)\] for 2 env\(s\), got tuple of 2"
    ):
        model.predict(obs, state=state[:2])
    with pytest.raises(ValueError, match=r"got shapes \[\(1, 8\), \(1, 8\), \(1, 4\)\] \(the number of envs"):
        model.predict(obs, state=tuple(s[:1] for s in state))
    with pytest.raises(ValueError, match=r"episode_start must hold one flag per env \(2 observation\(s\) given"):
        model.predict(obs, state=state, episode_start=np.zeros(3))


def test_the_docs_and_the_readme_carry_the_registrys_table_and_their_examples_run():
    from pathlib import Path

    from saac.algos.variant import variants_table

    root = Path(__file__).resolve().parents[1]
    table = variants_table([saac.A2C, saac.PPO, saac.RecurrentA2C, saac.DDPG, saac.TD3, saac.ACER, saac.DQN, saac.QRDQN])
    page, readme = (root / "docs/variants.md").read_text(), (root / "README.md").read_text()
    assert table in page and table in readme
    block = page.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(block, "docs/variants.md", "exec"), {})
