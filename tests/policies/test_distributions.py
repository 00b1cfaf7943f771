"""saac's policies build torch's Categorical without argument checks: the same values as SB3's
checked one bit for bit (draws, log-probs, entropies, whole training runs), and a network that
diverges still stops with an error."""

from __future__ import annotations

import pytest
import torch
from stable_baselines3 import A2C
from stable_baselines3.common.distributions import CategoricalDistribution, DiagGaussianDistribution
from stable_baselines3.common.env_util import make_vec_env

import saac
from saac.policies.distributions import UncheckedCategoricalDistribution, unchecked


def logits(seed: int = 0) -> torch.Tensor:
    return torch.randn(64, 6, generator=torch.Generator().manual_seed(seed), dtype=torch.float32) * 3


def test_unchecked_categorical_gives_sb3s_values_bit_for_bit():
    ours, sb3s = UncheckedCategoricalDistribution(6), CategoricalDistribution(6)
    x = logits()
    ours.proba_distribution(x)
    sb3s.proba_distribution(x)
    assert ours.distribution._validate_args is False and sb3s.distribution._validate_args is True
    torch.manual_seed(3)
    a = ours.get_actions(deterministic=False)
    torch.manual_seed(3)
    b = sb3s.get_actions(deterministic=False)
    assert torch.equal(a, b) and len(set(a.tolist())) > 1  # the same draws from torch's generator
    assert torch.equal(ours.get_actions(deterministic=True), sb3s.get_actions(deterministic=True))
    assert torch.equal(ours.log_prob(a), sb3s.log_prob(a))
    assert torch.equal(ours.entropy(), sb3s.entropy())
    assert torch.equal(ours.distribution.probs, sb3s.distribution.probs)


def test_nan_logits_still_raise_when_an_action_is_drawn():
    bad = logits()
    bad[3, 2] = float("nan")
    with pytest.raises(RuntimeError, match="nan"):
        UncheckedCategoricalDistribution(6).proba_distribution(bad).get_actions(deterministic=False)


def test_unchecked_replaces_only_the_categorical_case():
    assert type(unchecked(CategoricalDistribution(4))) is UncheckedCategoricalDistribution
    assert unchecked(CategoricalDistribution(4)).action_dim == 4
    gauss = DiagGaussianDistribution(2)
    assert unchecked(gauss) is gauss


def test_every_discrete_policy_family_acts_through_the_unchecked_categorical():
    cartpole = make_vec_env("CartPole-v1", n_envs=2, seed=0)
    small = dict(lstm_hidden_size=16, head_dim=16, net_arch=[16])
    models = [
        saac.RecurrentA2C("SA3C", cartpole, n_steps=5, policy_kwargs=small),
        A2C(saac.StochasticActPolicy, cartpole, n_steps=5, policy_kwargs=dict(net_arch=[16], latent_dim=16)),
        saac.ACER("SACER", cartpole, n_steps=5, policy_kwargs=dict(net_arch=[16], latent_dim=16)),
    ]
    for model in models:
        assert type(model.policy.action_dist) is UncheckedCategoricalDistribution, type(model).__name__
    box = saac.RecurrentA2C("SA3C", make_vec_env("Pendulum-v1", n_envs=2, seed=0), n_steps=5, policy_kwargs=small)
    assert type(box.policy.action_dist) is DiagGaussianDistribution


@pytest.mark.parametrize("variant", ["SA3C", "HPA3C"])
def test_a_recurrent_run_is_bit_identical_with_torchs_checks_on(variant):
    """The checks only read the logits and actions: training with SB3's checked Categorical swapped
    back in ends at the same weights, bit for bit."""

    def trained(checked: bool) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        env = make_vec_env("saac/CueRecall-v0", n_envs=4, seed=0)
        model = saac.RecurrentA2C(
            variant, env, n_steps=5, seed=7, policy_kwargs=dict(lstm_hidden_size=16, head_dim=16, net_arch=[16])
        )
        if checked:
            model.policy.action_dist = CategoricalDistribution(model.policy.action_dist.action_dim)
        start = {k: v.clone() for k, v in model.policy.state_dict().items()}
        model.learn(400)
        return start, {k: v.clone() for k, v in model.policy.state_dict().items()}

    (start, a), (_, b) = trained(False), trained(True)
    assert a.keys() == b.keys()
    assert any(not torch.equal(a[k], start[k]) for k in a)  # training moved the weights
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_a_diverged_recurrent_network_stops_at_the_update_with_a_clear_error():
    env = make_vec_env("CartPole-v1", n_envs=2, seed=0)
    model = saac.RecurrentA2C(
        "A3C-LSTM", env, n_steps=5, seed=0, policy_kwargs=dict(lstm_hidden_size=16, head_dim=16, net_arch=[16])
    )
    with torch.no_grad():
        next(p for p in model.policy.value_net.parameters()).fill_(float("nan"))
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    with pytest.raises(FloatingPointError, match=r"not finite at update 1 .*diverged"):
        model.learn(20)
    after = model.policy.state_dict()
    for k in before:  # the error comes before the step: no NaN spread into the other weights
        assert torch.equal(before[k], after[k]) or torch.isnan(before[k]).all(), k
