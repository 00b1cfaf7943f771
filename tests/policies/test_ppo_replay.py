"""saac.PPO replays the rollout's activation noise in every epoch and every minibatch.

With ``learning_rate=0`` the policy never changes during ``train()``, so every probability ratio
``exp(log pi_new - log pi_old)`` PPO computes must be exactly 1, in every minibatch of every
epoch, when the noise behind each stored action is replayed. Plain SB3's PPO samples fresh noise
in each ``evaluate_actions`` call instead, so its ratios are not 1.
"""

from __future__ import annotations

import pytest
import stable_baselines3 as sb3
import torch
from stable_baselines3.common.env_util import make_vec_env

import saac

N_ENVS, N_STEPS, BATCH, EPOCHS = 4, 32, 32, 3
MINIBATCHES = N_ENVS * N_STEPS // BATCH  # 4 per epoch


def record_ratios(model) -> list[torch.Tensor]:
    """Runs one rollout and one ``train()``; returns ``log pi_new - log pi_old`` of every
    minibatch, pairing each ``evaluate_actions`` call with the batch the buffer just handed out."""
    batches, diffs = [], []
    buffer, policy = model.rollout_buffer, model.policy
    original_get, original_evaluate = buffer.get, policy.evaluate_actions

    def get(batch_size=None):
        for samples in original_get(batch_size):  # SB3's RolloutBufferSamples
            batches.append(samples)
            yield samples

    def evaluate_actions(obs, actions):
        values, log_prob, entropy = original_evaluate(obs, actions)
        samples = batches[-1]
        assert obs is samples.observations, "evaluate_actions must read the batch just handed out"
        diffs.append((log_prob.detach() - samples.old_log_prob).cpu())
        return values, log_prob, entropy

    buffer.get = get
    policy.evaluate_actions = evaluate_actions
    before = {k: v.clone() for k, v in policy.state_dict().items()}
    model.learn(N_ENVS * N_STEPS)
    for k, v in policy.state_dict().items():
        if k in before and v.is_floating_point() and not k.endswith(("eps_w", "eps_b")):
            assert torch.equal(before[k], v), f"{k} changed with learning_rate=0"
    assert len(diffs) == EPOCHS * MINIBATCHES, len(diffs)
    assert all(d.shape == (BATCH,) for d in diffs)
    return diffs


def ppo(algo, policy, **policy_kwargs):
    env = make_vec_env("CartPole-v1", n_envs=N_ENVS, seed=0)
    kwargs = {"latent_dim": 64, **policy_kwargs}
    return algo(policy, env, learning_rate=0.0, n_steps=N_STEPS, batch_size=BATCH, n_epochs=EPOCHS, seed=0, policy_kwargs=kwargs)


@pytest.mark.parametrize(
    "policy,policy_kwargs",
    [
        ("StochasticActPolicy", {"stochastic": "half", "sigma": 0.5}),
        ("StochasticActPolicy", {"stochastic": "full", "sigma": 0.5}),
        ("StochasticActPolicy", {"stochastic": "hp", "sigma": 0.5}),
        ("StochasticActPolicy", {"stochastic": "dropout", "dropout_rate": 0.3}),
        ("NoisyNetPolicy", {"sigma0": 0.5}),
    ],
    ids=["half", "full", "hp", "dropout", "noisynet"],
)
def test_every_ratio_of_every_epoch_and_minibatch_is_one(policy, policy_kwargs):
    diffs = record_ratios(ppo(saac.PPO, policy, **policy_kwargs))
    worst = [float(d.abs().max()) for d in diffs]
    assert max(worst) < 1e-5, [f"{w:.2e}" for w in worst]


def test_plain_sb3_ppo_samples_fresh_noise_so_its_ratios_are_not_one():
    diffs = record_ratios(ppo(sb3.PPO, saac.StochasticActPolicy, stochastic="half", sigma=0.5))
    worst = [float(d.abs().max()) for d in diffs]
    assert min(worst) > 1e-3, [f"{w:.2e}" for w in worst]  # every minibatch, not only the first
