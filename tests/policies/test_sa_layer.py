"""One settings type for the SA layer (``saac.policies.layers.SALayer``) and one policy keyword
for its width in every family (``sa_width``): it builds each family's SA variant as the family's
old name for the width did (``head_dim``, ``latent_dim``, ``net_arch[-1]``, still accepted), the
two names given together must agree, bad settings are refused naming the parameter and the
values it allows, and the protocol's ``head_dim`` reaches the policies through ``sa_width``."""

from __future__ import annotations

import dataclasses
import re
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch

import saac
from saac.bench.config import ProtocolConfig, policy_kwargs_of
from saac.bench.models import model_spec, variant_of
from saac.nn import HierarchicalPriorActivation, StochasticActivation
from saac.policies.layers import SALayer

pytestmark = pytest.mark.usefixtures("one_torch_thread")

W = 6
"""A width no family has by default."""
FAMILIES: dict[str, tuple[Any, str, str, dict[str, Any], dict[str, Any]]] = {
    # family: (algorithm, its SA variant, env, the old name's settings, the rest of the settings)
    "A2C": (saac.A2C, "SA-A2C", "CartPole-v1", {"latent_dim": W}, {"net_arch": [8]}),
    "PPO": (saac.PPO, "SA-PPO", "CartPole-v1", {"latent_dim": W}, {"net_arch": [8]}),
    "RecurrentA2C": (saac.RecurrentA2C, "SA3C", "CartPole-v1", {"head_dim": W}, {"lstm_hidden_size": 8, "net_arch": [8]}),
    "HPA3C": (saac.RecurrentA2C, "HPA3C", "CartPole-v1", {"head_dim": W}, {"lstm_hidden_size": 8, "crelu": True}),
    "ACER": (saac.ACER, "SACER", "CartPole-v1", {"latent_dim": W}, {"net_arch": [8], "lstm": True, "lstm_hidden_size": 8}),
    "DDPG": (saac.DDPG, "SDDPG", "Pendulum-v1", {"net_arch": {"pi": [400, W], "qf": [400, 300]}}, {}),
    "TD3": (saac.TD3, "SA-TD3", "Pendulum-v1", {"net_arch": {"pi": [400, W], "qf": [400, 300]}}, {}),
    "DQN": (saac.DQN, "SA-DQN", "CartPole-v1", {"net_arch": [64, W]}, {}),
    "QRDQN": (saac.QRDQN, "SA-QRDQN", "CartPole-v1", {"net_arch": [64, W]}, {}),
}  # fmt: skip
"""Each family's SA variant, and its width under the family's old name. The DDPG and DQN
families' old name is ``net_arch[-1]``: ``sa_width`` alone sets it on the default ``net_arch``
(the DDPG actor's only, the critic keeps SB3's ``[400, 300]``)."""


def build(family: str, width: dict[str, Any], **more: Any) -> Any:
    cls, variant, env, _, rest = FAMILIES[family]
    return cls(variant, env, seed=0, policy_kwargs={**rest, **width, **more}).policy


def sampled(policy: Any, obs: torch.Tensor) -> torch.Tensor:
    """Three sampled activations per observation (action values for the Q-networks), fixed seed."""
    torch.manual_seed(1)
    with torch.no_grad():
        if hasattr(policy, "sample_q_values"):
            return policy.sample_q_values(obs, 3)
        return policy.sample_latents(obs, 3)


def sa_module(policy: Any) -> torch.nn.Module:
    for name in ("mlp_extractor.sa", "head", "net.sa", "actor.sa", "q_net.sa", "quantile_net.sa"):
        try:
            return policy.get_submodule(name)
        except AttributeError:
            continue
    raise AssertionError(f"no SA layer in {type(policy).__name__}")


@pytest.mark.parametrize("family", list(FAMILIES))
def test_sa_width_builds_every_familys_sa_variant_as_its_old_name_did(family):
    old = build(family, FAMILIES[family][3])
    new = build(family, {"sa_width": W})
    assert new.sa_width == old.sa_width == W
    layer = sa_module(new)
    assert isinstance(layer, (StochasticActivation, HierarchicalPriorActivation))
    assert (layer.out_features == W) if isinstance(layer, StochasticActivation) else (layer.z_features == W // 2)
    a, b = old.state_dict(), new.state_dict()
    assert list(a) == list(b) and all(a[k].shape == b[k].shape and torch.equal(a[k], b[k]) for k in a)
    obs = torch.as_tensor(np.stack([new.observation_space.sample() for _ in range(4)]), dtype=torch.float32)
    assert torch.equal(sampled(old, obs), sampled(new, obs))


@pytest.mark.parametrize("family,old", [("A2C", "latent_dim"), ("RecurrentA2C", "head_dim"), ("ACER", "latent_dim")])
def test_the_old_name_still_reads_the_width_and_a_saved_model_with_it_loads(family, old, tmp_path):
    cls, variant, env, _, rest = FAMILIES[family]
    model = cls(variant, env, seed=0, policy_kwargs={**rest, old: W})
    assert getattr(model.policy, old) == model.policy.sa_width == W
    model.save(tmp_path / "m.zip")  # its policy_kwargs keep the old name, as committed runs' do
    loaded = cls.load(tmp_path / "m.zip")
    assert loaded.policy.sa_width == W and loaded.policy_kwargs[old] == W
    assert all(torch.equal(p, q) for p, q in zip(model.policy.parameters(), loaded.policy.parameters()))


@pytest.mark.parametrize("family", ["A2C", "TD3", "DQN"])
def test_a_saved_policy_keeps_its_sa_width(family, tmp_path):
    policy = build(family, {"sa_width": W})
    policy.save(tmp_path / "policy.pt")
    loaded = type(policy).load(tmp_path / "policy.pt")
    assert loaded.sa_layer == policy.sa_layer and loaded.sa_width == W
    assert all(torch.equal(p, q) for p, q in zip(policy.state_dict().values(), loaded.state_dict().values()))


@pytest.mark.parametrize(
    "family,old,value",
    [("A2C", "latent_dim", 8), ("RecurrentA2C", "head_dim", 8), ("ACER", "latent_dim", 8),
     ("DDPG", "net_arch[-1]", [400, 8]), ("TD3", "net_arch['pi'][-1]", {"pi": [400, 8], "qf": [400, 300]}),
     ("DQN", "net_arch[-1]", [64, 8]), ("QRDQN", "net_arch[-1]", [64, 8])],
)  # fmt: skip
def test_sa_width_and_the_old_name_must_agree(family, old, value):
    key = "net_arch" if old.startswith("net_arch") else old
    with pytest.raises(ValueError, match=rf"sa_width={W}, {re.escape(old)}=8 disagree: .*give one of them"):
        build(family, {"sa_width": W, key: value})
    assert build(family, {"sa_width": 8, key: value}).sa_width == 8  # the same width twice is fine


@pytest.mark.parametrize("family", ["PPO", "RecurrentA2C", "DDPG", "DQN"])
@pytest.mark.parametrize("bad", [1, 0, 8.0, "8", True])
def test_a_bad_sa_width_is_refused_naming_it_and_the_allowed_values(family, bad):
    with pytest.raises(ValueError, match=rf"^sa_width must be an int >= 2, got {re.escape(repr(bad))}$"):
        build(family, {"sa_width": bad})


def test_a_bad_old_name_is_refused_naming_it_as_the_old_name_of_sa_width():
    with pytest.raises(ValueError, match=r"^head_dim \(the old name of sa_width\) must be an int >= 2, got 1$"):
        build("RecurrentA2C", {"head_dim": 1})


@pytest.mark.parametrize(
    "settings,message",
    [({"width": 1}, r"^width \(the SA layer's units, the policy keyword sa_width\) must be an int >= 2, got 1$"),
     ({"width": 2.5}, r"^width .* must be an int >= 2, got 2.5$"),
     ({"sigma": 0.0}, r"^sigma must be a finite number > 0, got 0.0$"),
     ({"sigma": float("nan")}, r"^sigma must be a finite number > 0, got nan$"),
     ({"neg_log_var": "4"}, r"^neg_log_var must be a finite number, got '4'$"),
     ({"sigma": 0.1, "neg_log_var": 4.0}, r"^give sigma or neg_log_var, not both$"),
     ({"stochastic": "quarter"}, r"^stochastic must be one of \('half', 'full', 'none', 'hp', 'dropout'\), got 'quarter'$"),
     ({"activation": "gelu"}, r"^activation must be one of \('leaky_relu', 'relu', 'tanh', 'identity', 'crelu'\), got 'gelu'$")],
)  # fmt: skip
def test_the_settings_type_refuses_bad_settings_naming_the_parameter_and_the_allowed_values(settings, message):
    with pytest.raises(ValueError, match=message):
        SALayer(**settings)


def test_the_settings_type_is_frozen_and_builds_the_layer_it_describes():
    layer = SALayer(8, "full", sigma=0.3, activation="tanh")
    with pytest.raises(dataclasses.FrozenInstanceError):
        layer.width = 4
    torch.manual_seed(0)
    built = layer.build(5)
    torch.manual_seed(0)
    direct = StochasticActivation(5, 8, "full", 0.3, None, "tanh")
    assert isinstance(built, StochasticActivation) and (built.stochastic, built.sigma, built.activation) == ("full", 0.3, "tanh")
    assert all(torch.equal(p, q) for p, q in zip(built.parameters(), direct.parameters()))
    with pytest.raises(ValueError, match=r"sa.stochastic \(a Q-network's SA layer\) must be one of \('half', 'full', 'none'\)"):
        saac.policies.dqn.QLayer(sa=SALayer(64, "hp"))


@pytest.mark.parametrize(
    "family,settings,want",
    [("A2C", {"sigma": 0.2, "activation": "tanh"}, SALayer(W, "half", 0.2, None, "tanh")),
     ("RecurrentA2C", {"neg_log_var": 4.0}, SALayer(W, "half", None, 4.0, "leaky_relu")),
     ("HPA3C", {}, SALayer(W, "hp", None, None, "crelu")),
     ("ACER", {"sigma": 0.1}, SALayer(W, "half", 0.1, None, "leaky_relu")),
     ("TD3", {"stochastic": "full"}, SALayer(W, "full", None, None, "relu")),
     ("DQN", {"neg_log_var": 2.0}, SALayer(W, "half", None, 2.0, "relu"))],
)  # fmt: skip
def test_every_policy_holds_its_sa_layers_settings_in_the_one_type(family, settings, want):
    assert build(family, {"sa_width": W}, **settings).sa_layer == want


def test_td3s_fujimoto_defaults_take_sa_width_for_the_actors_last_layer_only():
    policy = saac.TD3("SA-TD3", "Pendulum-v1", defaults="fujimoto", policy_kwargs={"sa_width": W}).policy
    assert policy.net_arch == {"pi": [400, W], "qf": [400, 300]} and policy.actor.sa.out_features == W
    assert saac.TD3("SA-TD3", "Pendulum-v1", defaults="fujimoto").policy.net_arch == [400, 300]


@pytest.mark.parametrize("model", ["SA3C", "SA-A2C", "SACER", "SDDPG", "SA-DQN"])
def test_the_protocols_head_dim_reaches_the_policy_as_sa_width_and_the_models_own_width_wins(model):
    cfg = ProtocolConfig(head_dim=24)
    spec = model_spec(model)
    kwargs = policy_kwargs_of(cfg, spec, "CartPole-v1")
    takes_head_dim = not spec.ddpg_family and not spec.value_based  # the others' SA layer: net_arch[-1]
    assert kwargs.get("sa_width") == (24 if takes_head_dim else None)
    assert not {"head_dim", "latent_dim"} & set(kwargs)
    old = {"SA3C": "head_dim", "SA-A2C": "latent_dim", "SACER": "latent_dim"}.get(model)
    if old is not None:  # a model's own width under its old name: no clash with the protocol's
        own = ProtocolConfig(head_dim=24, model_policy_kwargs={model: {old: 12}})
        kwargs = policy_kwargs_of(own, spec, "CartPole-v1")
        assert kwargs[old] == 12 and "sa_width" not in kwargs
        env = gym.make("CartPole-v1")
        variant = variant_of(spec)
        policy = variant.policy(env.observation_space, env.action_space, lambda _: 1e-3, **{**variant.policy_kwargs, **kwargs})
        assert policy.sa_width == 12
