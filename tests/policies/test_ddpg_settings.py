"""What the DDPG family runs (paper section 4.2): how much each variant explores at initialisation,
Lillicrap et al.'s settings for the baseline "as in [20]" (and SB3's kept reachable), and
Plappert et al.'s LayerNorm critic for PN-DDPG "as in [32]"."""

from __future__ import annotations

import math
import re

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.td3.policies import MlpPolicy
from torch import nn

import saac
from saac.eval.exploration import ou_stationary_std, random_action_states, stationary_noise
from saac.policies.ddpg_critic import DDPGCritic

pytestmark = pytest.mark.usefixtures("one_torch_thread")

WALKER = "saac/BipedalWalker-v0"


def walker_states(n: int = 64, seed: int = 0) -> np.ndarray:
    """States of BipedalWalker under uniformly random actions (as the protocol measures on)."""
    env = gym.make(WALKER)
    states = random_action_states(env, n, seed)
    env.close()
    return states


# --- how much each variant explores ---------------------------------------------------------
def test_sddpg_explores_with_std_0_013_at_s_6_and_0_035_at_s_4_against_ddpgs_ou_0_38():
    states = walker_states()
    std = {
        s: saac.DDPG("SDDPG", WALKER, seed=0, policy_kwargs={"neg_log_var": s}).behaviour_action_std(states) for s in (6.0, 4.0)
    }
    assert std[6.0] == pytest.approx(0.0134, rel=0.1) and std[4.0] == pytest.approx(0.0351, rel=0.1)
    assert std[4.0] / std[6.0] == pytest.approx(math.e, rel=0.1)  # sigma = exp(-s / 2): s 6 -> 4 multiplies it by e
    ddpg = saac.DDPG("DDPG", WALKER, seed=0)  # SB3's OU: its stationary std, hardly clipped around a MAP action near 0
    assert ddpg.behaviour_action_std(states) == pytest.approx(0.365, rel=0.05)
    lillicrap = saac.DDPG("DDPG", WALKER, seed=0, defaults="lillicrap")
    assert lillicrap.behaviour_action_std(states) == pytest.approx(0.380, rel=0.05)
    # Lillicrap's U(+-3e-3) action head passes the activation noise on ~20x smaller than torch's init
    small_head = saac.DDPG("SDDPG", WALKER, seed=0, defaults="lillicrap", policy_kwargs={"neg_log_var": 4.0})
    assert small_head.behaviour_action_std(states) < 0.1 * std[4.0]
    assert saac.DDPG("DDPG", WALKER, seed=0, action_noise=None).behaviour_action_std(states) == 0.0


def test_pn_ddpgs_spread_comes_from_fresh_perturbations_and_grows_with_sigma():
    states = walker_states(16)
    spread = {
        s: saac.DDPG("PN-DDPG", WALKER, seed=0, policy_kwargs={"sigma0": s}).behaviour_action_std(states) for s in (0.01, 0.2)
    }
    assert 0.0 < spread[0.01] < 0.2 < spread[0.2]
    model = saac.DDPG("PN-DDPG", WALKER, seed=0, policy_kwargs={"sigma0": 0.2})
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    torch.manual_seed(5)
    model.behaviour_action_std(states)
    after_rng = torch.rand(1)
    torch.manual_seed(5)
    assert torch.equal(torch.rand(1), after_rng)  # training's generator is left as it was
    assert all(torch.equal(before[k], v) for k, v in model.policy.state_dict().items())  # no copy of the actor changed
    model.policy.noise_enabled = False
    assert model.behaviour_action_std(states) == 0.0


@pytest.mark.parametrize("dt", [0.1, 1.0])  # (dt 1e-2 decorrelates over ~700 steps: too slow to simulate here)
def test_the_ou_stationary_std_is_that_of_a_long_run_of_sb3s_process(dt):
    noise = OrnsteinUhlenbeckActionNoise(np.zeros(1), 0.2 * np.ones(1), theta=0.15, dt=dt)
    np.random.seed(0)
    path = np.array([noise()[0] for _ in range(200_000)])[2_000:]  # past its start at 0
    assert float(ou_stationary_std(noise)[0]) == pytest.approx(path.std(), rel=0.06)
    draws = stationary_noise(noise, 200_000, np.random.default_rng(0))
    assert draws.std() == pytest.approx(float(ou_stationary_std(noise)[0]), rel=0.01)
    assert float(ou_stationary_std(OrnsteinUhlenbeckActionNoise(np.zeros(1), 0.2 * np.ones(1), dt=1.0))[0]) == pytest.approx(
        0.2 / math.sqrt(1 - 0.85**2)
    )


# --- Lillicrap et al.'s settings --------------------------------------------------------------
def test_lillicraps_settings_reach_the_networks_and_the_optimisers(tmp_path):
    model = saac.DDPG("DDPG", WALKER, seed=0, defaults="lillicrap", learning_starts=32)
    policy = model.policy
    assert (model.learning_rate, model.critic_learning_rate, model.tau, model.batch_size) == (1e-4, 1e-3, 1e-3, 64)
    assert (model.buffer_size, model.gamma) == (1_000_000, 0.99)
    # the action enters the critic after its first hidden layer: 24 observations in, then 400 + 4
    q = policy.critic.q_networks[0]
    assert isinstance(policy.critic, DDPGCritic) and len(policy.critic.q_networks) == 1
    assert [m.in_features for m in q.modules() if isinstance(m, nn.Linear)] == [24, 404, 300]
    assert q.obs_net[0].out_features == 400 and not any(isinstance(m, nn.LayerNorm) for m in q.modules())
    # final layers U(+-3e-3): weights and biases, actor and critic, targets equal
    for layer in (policy.actor.head[0], q.joint_net[-1]):
        for p in (layer.weight, layer.bias):
            assert float(p.detach().abs().max()) <= 3e-3
        assert float(layer.weight.detach().std()) == pytest.approx(3e-3 / math.sqrt(3), rel=0.2)
    assert torch.equal(policy.actor_target.head[0].weight, policy.actor.head[0].weight)
    assert float(policy.actor.trunk[0].weight.detach().abs().max()) > 0.1  # the hidden layers keep torch's fan-in init
    # L2 1e-2 on the critic's linear weights only
    decayed, rest = policy.critic.optimizer.param_groups
    linear_weights = {id(m.weight) for m in policy.critic.modules() if isinstance(m, nn.Linear)}
    assert decayed["weight_decay"] == 1e-2 and {id(p) for p in decayed["params"]} == linear_weights
    assert rest["weight_decay"] == 0 and all(p.dim() == 1 for p in rest["params"])
    assert policy.actor.optimizer.param_groups[0]["weight_decay"] == 0
    # OU theta 0.15, sigma 0.2, our dt 1
    noise = model.action_noise
    assert isinstance(noise, OrnsteinUhlenbeckActionNoise)
    assert (noise._theta, noise._dt) == (0.15, 1.0) and np.allclose(noise._sigma, 0.2)
    # the two learning rates survive SB3's per-train update of every optimizer, and a save / load
    model.learn(40)
    assert [g["lr"] for g in policy.actor.optimizer.param_groups] == [1e-4]
    assert [g["lr"] for g in policy.critic.optimizer.param_groups] == [1e-3, 1e-3]
    model.save(tmp_path / "m")
    loaded = saac.DDPG.load(tmp_path / "m")
    assert loaded.defaults == "lillicrap" and loaded.critic_learning_rate == 1e-3
    assert [g["weight_decay"] for g in loaded.policy.critic.optimizer.param_groups] == [1e-2, 0]
    assert isinstance(loaded.policy.critic, DDPGCritic) and loaded.action_noise._dt == 1.0


def test_sb3s_defaults_stay_the_default_and_given_arguments_win_over_lillicraps():
    sb3 = saac.DDPG("DDPG", WALKER, seed=0)
    assert (sb3.defaults, sb3.learning_rate, sb3.critic_learning_rate, sb3.tau, sb3.batch_size) == ("sb3", 1e-3, None, 0.005, 256)
    assert type(sb3.policy.critic) is ContinuousCritic and sb3.policy.critic.q_networks[0][0].in_features == 28
    assert [g["lr"] for g in sb3.policy.critic.optimizer.param_groups] == [1e-3]
    assert sb3.action_noise._dt == 1e-2
    given = saac.DDPG("DDPG", WALKER, seed=0, defaults="lillicrap", tau=0.01, learning_rate=3e-4,
                      policy_kwargs={"critic_action_layer": 0, "final_layer_init": None})  # fmt: skip
    assert (given.tau, given.learning_rate, given.critic_learning_rate, given.batch_size) == (0.01, 3e-4, 1e-3, 64)
    critic = given.policy.critic  # SB3's critic again, still with Lillicrap's L2 on its weights
    assert type(critic) is ContinuousCritic and critic.q_networks[0][0].in_features == 28
    assert [g["weight_decay"] for g in critic.optimizer.param_groups] == [1e-2, 0]
    assert float(given.policy.actor.head[0].weight.detach().abs().max()) > 3e-3
    # the critic's own rate, a schedule too, on SB3's defaults
    sched = saac.DDPG("SDDPG", WALKER, seed=0, critic_learning_rate=lambda progress: 1e-2 * progress, learning_starts=10)
    sched.learn(20)
    assert sched.policy.critic.optimizer.param_groups[0]["lr"] == pytest.approx(1e-2 * sched._current_progress_remaining)
    assert sched.policy.actor.optimizer.param_groups[0]["lr"] == 1e-3


# --- PN-DDPG's critic -----------------------------------------------------------------------
def test_pn_ddpgs_critic_has_layer_norm_after_each_hidden_layer_as_plapperts_and_ddpgs_has_none():
    pn = saac.DDPG("PN-DDPG", WALKER, seed=0).policy
    q = pn.critic.q_networks[0]
    kinds = [type(m).__name__ for m in [*q.obs_net, *q.joint_net]]
    assert kinds == ["Linear", "LayerNorm", "ReLU", "Linear", "LayerNorm", "ReLU", "Linear"]
    assert [m.normalized_shape for m in q.modules() if isinstance(m, nn.LayerNorm)] == [(400,), (300,)]
    obs = torch.as_tensor(walker_states(8))
    act = torch.rand(8, 4) * 2 - 1
    lin = [m for m in q.modules() if isinstance(m, nn.Linear)]
    norm = [m for m in q.modules() if isinstance(m, nn.LayerNorm)]
    h = torch.relu(nn.functional.layer_norm(torch.cat([obs, act], 1) @ lin[0].weight.T + lin[0].bias, (400,)))
    h = torch.relu(nn.functional.layer_norm(h @ lin[1].weight.T + lin[1].bias, (300,)))  # LayerNorm's gain 1, bias 0 at init
    assert torch.allclose(pn.critic.q1_forward(obs, act), h @ lin[2].weight.T + lin[2].bias, atol=1e-5)
    assert norm[0].weight.requires_grad  # trained as the rest of the critic
    assert type(saac.DDPG("DDPG", WALKER, seed=0).policy.critic) is ContinuousCritic
    plain = saac.DDPG("PN-DDPG", WALKER, seed=0, policy_kwargs={"critic_layer_norm": False}).policy
    assert type(plain.critic) is ContinuousCritic
    # with Lillicrap's settings: LayerNorm, the action at the second layer, LayerNorm spared by the L2
    lil = saac.DDPG("PN-DDPG", WALKER, seed=0, defaults="lillicrap").policy
    q = lil.critic.q_networks[0]
    assert [type(m).__name__ for m in q.obs_net] == ["Linear", "LayerNorm", "ReLU"] and q.joint_net[0].in_features == 404
    decayed = {id(p) for p in lil.critic.optimizer.param_groups[0]["params"]}
    assert not any(id(p) in decayed for m in q.modules() if isinstance(m, nn.LayerNorm) for p in m.parameters())


BAD = [
    ({"defaults": "paper"}, {}, "defaults must be one of ('sb3', 'lillicrap')"),
    (
        {},
        {"critic_action_layer": 3},
        "critic_action_layer (0: with the input, up to the critic's 2 hidden layers) must be an int in [0, 2]",
    ),
    ({}, {"critic_weight_decay": -1.0}, "critic_weight_decay must be a finite number >= 0"),
    ({}, {"final_layer_init": 0.0}, "final_layer_init must be a finite number > 0"),
    ({}, {"critic_layer_norm": "yes"}, "critic_layer_norm must be True or False"),
    ({"critic_learning_rate": 0.0}, {}, "critic_learning_rate (None: learning_rate, or a schedule) must be a finite number > 0"),
]


@pytest.mark.parametrize("kwargs,policy_kwargs,message", BAD, ids=[b[-1][:40] for b in BAD])
def test_bad_settings_name_the_setting_and_its_values(kwargs, policy_kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        saac.DDPG("DDPG", "Pendulum-v1", policy_kwargs=policy_kwargs, **kwargs)


def test_lillicraps_defaults_need_saacs_policies():
    with pytest.raises(ValueError, match=re.escape("defaults='lillicrap' needs one of saac's DDPG policies")):
        saac.DDPG(MlpPolicy, "Pendulum-v1", defaults="lillicrap")
