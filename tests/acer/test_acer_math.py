"""ACER's estimators against hand-computed values (Wang et al. 2017), and what the algorithm
stores and replays: the average network's update, the LSTM state a replay restarts from, and
SACER's behaviour probabilities and replayed noise."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import saac
from saac.algos.acer import acer as acer_module
from saac.algos.acer import (
    acer_loss,
    acer_policy_objective,
    kl_gradient,
    retrace_targets,
    truncated_importance_weights,
    trust_region_projection,
)
from saac.policies.acer import ACERState

pytestmark = pytest.mark.usefixtures("one_torch_thread")

SMALL = dict(latent_dim=16, net_arch=[16])
LSTM_SMALL = dict(SMALL, lstm=True, lstm_hidden_size=16)


def col(*values: float) -> torch.Tensor:
    """A (T, 1) column: T steps of one env."""
    return torch.tensor(values).reshape(-1, 1)


def test_retrace_on_three_steps_cuts_the_return_at_the_terminal():
    # step 1 ends its episode; gamma 0.9, V(x_3) = 4
    rewards, dones = col(1.0, 2.0, 3.0), col(0.0, 1.0, 0.0)
    q_taken, values, rho = col(0.5, 1.0, 2.0), col(0.4, 0.8, 1.5), col(0.5, 2.0, 0.25)
    q_ret = retrace_targets(rewards, dones, q_taken, values, rho, torch.tensor([4.0]), 0.9)
    # t=2: 3 + 0.9 * 4 = 6.6;             carried: min(1, .25)(6.6 - 2) + 1.5 = 2.65
    # t=1: terminal, 2 + 0 = 2.0;          carried: min(1, 2)(2 - 1) + 0.8 = 1.8
    # t=0: 1 + 0.9 * 1.8 = 2.62
    torch.testing.assert_close(q_ret, col(2.62, 2.0, 6.6))
    # the terminal cuts everything after it: another bootstrap moves only step 2
    other = retrace_targets(rewards, dones, q_taken, values, rho, torch.tensor([-10.0]), 0.9)
    torch.testing.assert_close(other[:2], q_ret[:2])
    assert other[2].item() == pytest.approx(3.0 - 9.0)
    # without the terminal step 1 sees the bootstrap through min(1, rho_2) = 0.25
    free = retrace_targets(rewards, torch.zeros(3, 1), q_taken, values, rho, torch.tensor([4.0]), 0.9)
    assert free[1].item() == pytest.approx(2.0 + 0.9 * 2.65)


def test_truncated_weight_and_bias_correction():
    rho = torch.tensor([0.5, 10.0, 20.0, 40.0])
    truncated, correction = truncated_importance_weights(rho, c=10.0)
    torch.testing.assert_close(truncated, torch.tensor([0.5, 10.0, 10.0, 10.0]))
    torch.testing.assert_close(correction, torch.tensor([0.0, 0.0, 0.5, 0.75]))
    # together unbiased for any rho: min(c, rho) + [1 - c/rho]_+ rho = rho
    torch.testing.assert_close(truncated + correction * rho, rho)


def test_policy_gradient_in_f_is_the_truncated_term_plus_the_bias_correction():
    # f = (0.25, 0.75), mu = (0.5, 0.5): rho = (0.5, 1.5); a = 0, Q = (1, 3), V = 2.5, Q_ret = 2, c = 1.2
    f = torch.tensor([[0.25, 0.75]], requires_grad=True)
    mu, q, a, q_ret = torch.tensor([[0.5, 0.5]]), torch.tensor([[1.0, 3.0]]), torch.tensor([0]), torch.tensor([2.0])
    (g,) = torch.autograd.grad(acer_policy_objective(f, a, q, mu, q_ret, c=1.2).sum(), f)
    # truncated: min(1.2, 0.5) (2 - 2.5) / f(0) = -1.0 on action 0
    # bias correction: only action 1 has rho > c: (1 - 1.2/1.5) f(1) (3 - 2.5) / f(1) = 0.1
    torch.testing.assert_close(g, torch.tensor([[-1.0, 0.1]]), atol=1e-5, rtol=1e-5)


def test_acer_loss_backpropagates_g_through_the_softmax():
    """The same sample through acer_loss (no trust region, no entropy, no Q loss): d loss / d logits = -J^T g."""
    f0 = torch.tensor([0.25, 0.75])
    logits = torch.zeros(2, 1, 2)
    logits[0, 0] = f0.log()
    logits.requires_grad_(True)
    q = torch.tensor([[[1.0, 3.0]], [[0.0, 0.0]]])
    # a terminal after step 0 with reward 2 makes Q_ret = 2
    out = acer_loss(logits, q, None, torch.tensor([[0]]), col(2.0), col(1.0), torch.tensor([[[0.5, 0.5]]]),
                    gamma=0.99, c=1.2, delta=1.0, q_coef=0.0, ent_coef=0.0)  # fmt: skip
    out.loss.backward()
    g = torch.tensor([-1.0, 0.1])
    jacobian = torch.diag(f0) - torch.outer(f0, f0)  # d softmax / d logits
    torch.testing.assert_close(logits.grad[0, 0], -(jacobian @ g), atol=1e-5, rtol=1e-5)
    assert out.rho == pytest.approx(0.5, abs=1e-5)  # rho = f / (mu + 1e-6)


def test_kl_gradient_is_the_derivative_of_kl_avg_to_f():
    f_avg = torch.tensor([[0.2, 0.5, 0.3]])
    f = torch.tensor([[0.4, 0.4, 0.2]], requires_grad=True)
    kl = (f_avg * (f_avg.log() - f.log())).sum()
    (auto,) = torch.autograd.grad(kl, f)
    torch.testing.assert_close(kl_gradient(f_avg, f), auto, atol=1e-5, rtol=1e-5)


def test_trust_region_projection_meets_the_linearised_kl_bound():
    # active: k.g = 3 > delta = 1, |k|^2 = 2: z = g - (3 - 1)/2 k = (0, 1), and k.z = delta
    g, k = torch.tensor([[1.0, 2.0]]), torch.tensor([[1.0, 1.0]])
    z = trust_region_projection(g, k, 1.0)
    torch.testing.assert_close(z, torch.tensor([[0.0, 1.0]]))
    # inactive: k.g = 0.5 <= delta: unchanged (exactly)
    g_in = torch.tensor([[0.2, 0.3]])
    assert torch.equal(trust_region_projection(g_in, k, 1.0), g_in)
    # random rows: active ones land on k.z = delta and move only along k; the others stay put
    gen = torch.Generator().manual_seed(0)
    g, k = torch.randn(256, 6, generator=gen) * 3, torch.randn(256, 6, generator=gen)
    z = trust_region_projection(g, k, 0.5)
    active = (k * g).sum(-1) > 0.5
    assert 20 < int(active.sum()) < 236
    torch.testing.assert_close((k * z).sum(-1)[active], torch.full((int(active.sum()),), 0.5), atol=1e-5, rtol=1e-5)
    assert torch.equal(z[~active], g[~active])
    step = g - z
    torch.testing.assert_close(
        step[active], (step * k).sum(-1, keepdim=True)[active] / (k * k).sum(-1, keepdim=True)[active] * k[active]
    )


def test_acer_loss_backpropagates_the_projected_step_through_the_softmax():
    """A policy far from its average: per sample, d loss / d logits = -J^T z* / B with
    z* = trust_region_projection(g, k, delta), g from the objective, k = grad_f KL(f_avg || f)."""
    torch.manual_seed(0)
    logits = torch.randn(6, 3, 4) * 3
    q, actions = torch.randn(6, 3, 4), torch.randint(0, 4, (5, 3))
    rewards, dones, mu = torch.randn(5, 3), torch.zeros(5, 3), torch.full((5, 3, 4), 0.25)
    average = torch.randn(5, 3, 4) * 3
    x = logits.clone().requires_grad_(True)
    out = acer_loss(x, q, average, actions, rewards, dones, mu, 0.99, 10.0, 0.1, q_coef=0.0, ent_coef=0.0)
    out.loss.backward()
    # the same by hand, outside acer_loss
    f = torch.softmax(logits[:5], -1).requires_grad_(True)
    with torch.no_grad():
        values = (f * q[:5]).sum(-1)
        rho = (f / mu).gather(-1, actions.unsqueeze(-1)).squeeze(-1)
        bootstrap = (torch.softmax(logits[5], -1) * q[5]).sum(-1)
        q_ret = retrace_targets(rewards, dones, q[:5].gather(-1, actions.unsqueeze(-1)).squeeze(-1), values, rho, bootstrap, 0.99)
    (g,) = torch.autograd.grad(acer_policy_objective(f, actions, q[:5], mu, q_ret, 10.0).sum(), f)
    k = kl_gradient(torch.softmax(average, -1), f)
    z = trust_region_projection(g, k, 0.1)
    active = (k * g).sum(-1) > 0.1
    assert out.trust_region_active == pytest.approx(active.float().mean().item())
    assert 0.3 < out.trust_region_active < 1.0
    fd = f.detach()
    jacobian = torch.diag_embed(fd) - fd.unsqueeze(-1) * fd.unsqueeze(-2)
    want = -(jacobian @ z.unsqueeze(-1)).squeeze(-1) / 15
    torch.testing.assert_close(x.grad[:5], want, atol=1e-6, rtol=1e-4)
    # the bound changed the gradient: without it the rows where it is active differ
    y = logits.clone().requires_grad_(True)
    acer_loss(y, q, None, actions, rewards, dones, mu, 0.99, 10.0, 0.1, q_coef=0.0, ent_coef=0.0).loss.backward()
    assert (y.grad[:5][active] - x.grad[:5][active]).abs().max() > 1e-4
    torch.testing.assert_close(y.grad[:5][~active], x.grad[:5][~active])


def test_the_entropy_bonus_is_projected_with_the_rest_of_the_policy_objective():
    """One sample by hand, the earlier g = (-1, 0.1) (f = (0.25, 0.75), a = 0, Q_ret = 2) with an
    average policy f_avg = (0.75, 0.25) far from f: k = -f_avg / f = (-3, -1/3), |k|^2 = 82/9.
    grad_f H = -(log f + 1) = (0.386294, -0.712318); with ent_coef 0.1 the whole g is
    (-0.961371, 0.028768), k.g = 2.874511 > delta = 1, so z* = g - (1.874511 / 9.111111) k
    = (-0.344151, 0.097348). Projecting g alone and adding the entropy after it (the old order)
    would give (-0.313811, 0.100719)."""
    f0 = torch.tensor([0.25, 0.75])
    logits = torch.zeros(2, 1, 2)
    logits[0, 0] = f0.log()
    average = torch.tensor([[[0.75, 0.25]]]).log()
    q = torch.tensor([[[1.0, 3.0]], [[0.0, 0.0]]])
    jacobian = torch.diag(f0) - torch.outer(f0, f0)

    def grad(ent_coef: float, avg: torch.Tensor | None) -> torch.Tensor:
        x = logits.clone().requires_grad_(True)
        acer_loss(x, q, avg, torch.tensor([[0]]), col(2.0), col(1.0), torch.tensor([[[0.5, 0.5]]]),
                  gamma=0.99, c=1.2, delta=1.0, q_coef=0.0, ent_coef=ent_coef).loss.backward()  # fmt: skip
        return x.grad[0, 0]

    whole = torch.tensor([-0.344151, 0.097348])
    torch.testing.assert_close(grad(0.1, average), -(jacobian @ whole), atol=2e-6, rtol=1e-5)
    after = torch.tensor([-0.313811, 0.100719])
    assert (grad(0.1, average) + jacobian @ after).abs().max() > 5e-3
    # without the trust region the entropy's gradient is added as it is: -J^T (g + 0.1 grad H)
    torch.testing.assert_close(grad(0.1, None), -(jacobian @ torch.tensor([-0.961371, 0.028768])), atol=2e-6, rtol=1e-5)


def test_the_entropy_terms_gradient_changes_with_the_trust_region_on_a_policy_away_from_its_average():
    """A batch: d loss / d logits = -J^T z* / B with z* the projection of the objective's gradient
    plus ent_coef grad_f H; the entropy's share of the gradient differs with the trust region on."""
    torch.manual_seed(1)
    logits, q, actions = torch.randn(6, 3, 4) * 3, torch.randn(6, 3, 4), torch.randint(0, 4, (5, 3))
    rewards, dones, mu = torch.randn(5, 3), torch.zeros(5, 3), torch.full((5, 3, 4), 0.25)
    average = torch.randn(5, 3, 4) * 3

    def grad(ent_coef: float, avg: torch.Tensor | None) -> torch.Tensor:
        x = logits.clone().requires_grad_(True)
        acer_loss(x, q, avg, actions, rewards, dones, mu, 0.99, 10.0, 0.1, q_coef=0.0, ent_coef=ent_coef).loss.backward()
        return x.grad[:5]

    f = torch.softmax(logits[:5], -1).requires_grad_(True)
    with torch.no_grad():
        values = (f * q[:5]).sum(-1)
        rho = (f / mu).gather(-1, actions.unsqueeze(-1)).squeeze(-1)
        bootstrap = (torch.softmax(logits[5], -1) * q[5]).sum(-1)
        q_ret = retrace_targets(rewards, dones, q[:5].gather(-1, actions.unsqueeze(-1)).squeeze(-1), values, rho, bootstrap, 0.99)
    entropy = -(f * torch.log(f + 1e-6)).sum(-1)
    (g,) = torch.autograd.grad((acer_policy_objective(f, actions, q[:5], mu, q_ret, 10.0) + 0.5 * entropy).sum(), f)
    z = trust_region_projection(g, kl_gradient(torch.softmax(average, -1), f), 0.1)
    fd = f.detach()
    jacobian = torch.diag_embed(fd) - fd.unsqueeze(-1) * fd.unsqueeze(-2)
    torch.testing.assert_close(grad(0.5, average), -(jacobian @ z.unsqueeze(-1)).squeeze(-1) / 15, atol=1e-6, rtol=1e-4)
    share_projected = grad(0.5, average) - grad(0.0, average)
    share_free = grad(0.5, None) - grad(0.0, None)
    assert (share_projected - share_free).abs().max() > 1e-3


def cartpole_model(variant: str, **kwargs):
    kwargs.setdefault("policy_kwargs", SMALL)
    return saac.ACER(variant, make_vec_env("CartPole-v1", n_envs=2, seed=0), seed=0, n_steps=20, **kwargs)


def test_average_network_update_is_the_exponential_average():
    model = cartpole_model("ACER", replay_ratio=0.0)
    p = model.policy
    before = [a.detach().clone() for a in p.average_net.parameters()]
    for a, w in zip(before, p.net.parameters()):
        assert torch.equal(a, w)  # the average starts as a copy
    model.learn(40)  # two on-policy updates
    after = [w.detach().clone() for w in p.net.parameters()]
    assert any(not torch.equal(a, w) for a, w in zip(before, after))
    # one more update by hand: theta_a <- 0.99 theta_a + 0.01 theta (with the new theta)
    theta_a = [a.detach().clone() for a in p.average_net.parameters()]
    model.update(model.replay_buffer.latest(), on_policy=True)
    for old, new_theta, avg in zip(theta_a, p.net.parameters(), p.average_net.parameters()):
        torch.testing.assert_close(avg, 0.99 * old + 0.01 * new_theta.detach())
    # and the arithmetic alone
    with torch.no_grad():
        for w in p.net.parameters():
            w.fill_(1.0)
        for a in p.average_net.parameters():
            a.fill_(3.0)
    p.update_average(0.75)
    assert all(torch.allclose(a, torch.full_like(a, 2.5)) for a in p.average_net.parameters())


def frozen_segments(variant: str, **policy_kwargs):
    """Two consecutive segments collected with a frozen network (learning rate 0, no replay): a
    replay must reproduce the rollout exactly."""
    model = cartpole_model(variant, learning_rate=0.0, replay_ratio=0.0, policy_kwargs={**SMALL, **policy_kwargs})
    with torch.no_grad():  # a sharper policy than the near-uniform initial one, so the probabilities show the state
        model.policy.net.policy_head.weight.mul_(300.0)
    model.learn(160)
    buf = model.replay_buffer
    return model, buf.segment(2), buf.segment(3)


def test_replayed_lstm_restarts_from_the_rollouts_state_and_resets_at_episode_starts():
    model, seg, nxt = frozen_segments("SACER", lstm=True, lstm_hidden_size=16, sigma=0.5)
    p, t_len = model.policy, seg.actions.shape[0]
    assert seg.episode_starts[1:t_len].any(), "the segment should hold an episode start (random CartPole)"
    assert seg.initial_state.h.abs().sum() > 0  # the state carried in from the previous segment
    with torch.no_grad():
        out = p.evaluate_segment(seg.obs, seg.episode_starts, seg.initial_state, seg.noise)
        # the state after the segment's last step is the one the next segment stored as its start
        torch.testing.assert_close(out.states.h[t_len - 1], nxt.initial_state.h)
        torch.testing.assert_close(out.states.c[t_len - 1], nxt.initial_state.c)
        # and the replay gives the rollout's behaviour probabilities step by step
        torch.testing.assert_close(torch.softmax(out.logits[:t_len], -1), seg.behaviour_probs, atol=1e-5, rtol=1e-4)
        # neither holds if the stored start state or the resets inside the segment are dropped
        zero_start = p.evaluate_segment(seg.obs, seg.episode_starts, p.initial_state(2), seg.noise)
        no_resets = p.evaluate_segment(seg.obs, torch.zeros_like(seg.episode_starts), seg.initial_state, seg.noise)
    for wrong in (zero_start, no_resets):
        assert (torch.softmax(wrong.logits[:t_len], -1) - seg.behaviour_probs).abs().max() > 1e-4


def test_lstm_state_carries_over_a_continued_learn_and_restarts_with_a_reset_one():
    model = cartpole_model("ACER", replay_ratio=0.0, policy_kwargs=LSTM_SMALL)
    model.learn(40)
    carried = model._last_state
    assert carried is not None and carried.h.abs().sum() > 0
    model.learn(40, reset_num_timesteps=False)  # the env is not reset: neither is the state
    torch.testing.assert_close(model.replay_buffer.segment(1).initial_state.h, carried.h)
    model.learn(40)  # reset_num_timesteps=True resets the env, and the state with it
    assert model.replay_buffer.segment(2).initial_state.h.abs().sum() == 0


@pytest.mark.parametrize("lstm", [False, True], ids=["mlp", "lstm"])
def test_sacer_stores_the_probabilities_of_the_noise_behind_each_action(lstm):
    model, seg, _ = frozen_segments("SACER", lstm=lstm, lstm_hidden_size=16, sigma=1.0)
    p, t_len = model.policy, seg.actions.shape[0]
    assert seg.noise is not None and seg.noise.shape == (t_len, 2, p.noise_features)
    with torch.no_grad():
        replayed = model.evaluate(seg, on_policy=True)  # what the on-policy update computes
        model.replay_noise = "fresh"
        fresh = model.evaluate(seg, on_policy=False)  # a replayed update's fresh activations
    torch.testing.assert_close(replayed.eps[:t_len], seg.noise)
    probs = torch.softmax(replayed.logits[:t_len], -1)
    torch.testing.assert_close(probs, seg.behaviour_probs, atol=1e-5, rtol=1e-4)
    # the log-probability of each taken action is the rollout's: rho = 1
    a = seg.actions.unsqueeze(-1)
    torch.testing.assert_close(probs.gather(-1, a).log(), seg.behaviour_probs.gather(-1, a).log(), atol=1e-5, rtol=1e-4)
    # other noise gives other probabilities (sigma 1 matters), so the match is the stored noise's
    assert (torch.softmax(fresh.logits[:t_len], -1) - seg.behaviour_probs).abs().max() > 1e-3


@pytest.mark.parametrize("variant", ["SACER", "NN-ACER"])
def test_with_frozen_weights_the_on_policy_rho_is_one_and_a_replay_with_fresh_noise_is_not(variant):
    """At learning rate 0 the weights cannot drift, so only the noise can move rho: the on-policy
    update replays the rollout's noise (rho = 1); a replayed update draws its own (SACER with
    replay_noise="fresh": new activations; NN-ACER: a new weight-noise sample), and the mean rho
    it logs is not 1."""
    kwargs = dict(learning_rate=0.0, replay_start=40, replay_ratio=4.0, policy_kwargs={**SMALL, "sigma": 1.0} if variant == "SACER"
                  else SMALL)  # fmt: skip
    model = cartpole_model(variant, replay_noise="fresh", **kwargs)
    head = model.policy.net.policy_head
    with torch.no_grad():  # noise that moves the probabilities: a sharp policy (SACER), a large weight noise (NN-ACER)
        (head.weight if variant == "SACER" else head.sigma_w).mul_(30.0)
    trained = {k: v.clone() for k, v in model.policy.net.named_parameters()}
    model.learn(400)
    assert all(torch.equal(v, trained[k]) for k, v in model.policy.net.named_parameters())  # frozen
    logged = model.logger.name_to_value
    assert logged["train/n_replays"] > 0, "seed 0 should draw replays in the last iteration"
    assert logged["train/rho"] == pytest.approx(1.0, abs=1e-5)
    assert abs(logged["train/replay_rho"] - 1.0) > 1e-2


def replayed_rho(model: saac.ACER, seg) -> torch.Tensor:
    """rho = f / mu of the taken actions, f as a replayed update computes it."""
    model.policy.reset_noise()
    with torch.no_grad():
        f = torch.softmax(model.evaluate(seg, on_policy=False).logits[:-1], -1)
    return (f / seg.behaviour_probs).gather(-1, seg.actions.unsqueeze(-1)).squeeze(-1)


@pytest.mark.parametrize("lstm", [False, True], ids=["mlp", "lstm"])
def test_sacer_replay_with_the_stored_noise_has_rho_one_at_learning_rate_zero_and_fresh_noise_does_not(lstm):
    """With unchanged weights the behaviour and target policies are the same function of (x, eps):
    replaying the stored eps gives the exact importance weight, 1; a fresh draw divides
    pi(a | x, eps') by mu(a | x, eps) and cuts Retrace's traces min(1, rho) below 1."""
    kwargs = dict(learning_rate=0.0, replay_start=40, replay_ratio=4.0, policy_kwargs={**LSTM_SMALL, "sigma": 1.0} if lstm
                  else {**SMALL, "sigma": 1.0})  # fmt: skip
    stored, fresh = cartpole_model("SACER", **kwargs), cartpole_model("SACER", replay_noise="fresh", **kwargs)
    assert stored.replay_noise == "stored"  # the default
    for model in (stored, fresh):
        with torch.no_grad():  # a sharp policy, so that the activation noise moves the probabilities
            model.policy.net.policy_head.weight.mul_(30.0)
        model.learn(200)
        assert model.logger.name_to_value["train/n_replays"] > 0, "seed 0 should draw replays in the last iteration"
    # the updates themselves: the mean replayed rho logged by the last iteration
    assert stored.logger.name_to_value["train/replay_rho"] == pytest.approx(1.0, abs=1e-5)
    for i in range(5):  # and every sample of every stored segment
        rho_stored = replayed_rho(stored, stored.replay_buffer.segment(i))
        torch.testing.assert_close(rho_stored, torch.ones_like(rho_stored), atol=1e-5, rtol=0.0)
        rho_fresh = replayed_rho(fresh, fresh.replay_buffer.segment(i))
        assert (rho_fresh - 1).abs().max() > 0.1
        assert (rho_fresh.clamp(max=1.0) < 0.99).float().mean() > 0.1  # a tenth of the traces cut or more


def test_bad_replay_noise_raises_naming_the_allowed_values():
    with pytest.raises(ValueError, match=r"replay_noise must be one of \('stored', 'fresh'\), got 'new'"):
        cartpole_model("SACER", replay_noise="new")


class RolloutValues(BaseCallback):
    """Records, at collection time, V(x_final) of each episode a time limit cut, with the
    network as it is then: {(iteration, t, env): value}."""

    def __init__(self) -> None:
        super().__init__()
        self.values: dict[tuple[int, int, int], float] = {}
        self.iteration = -1

    def _on_rollout_start(self) -> None:
        self.iteration += 1

    def _on_step(self) -> bool:
        out, infos, t = self.locals["out"], self.locals["infos"], self.locals["t"]
        for i, info in enumerate(infos):
            if info.get("TimeLimit.truncated", False):
                final = torch.as_tensor(info["terminal_observation"]).unsqueeze(0)
                state = ACERState(out.state.h[i : i + 1], out.state.c[i : i + 1])
                with torch.no_grad():
                    self.values[(self.iteration, t, i)] = float(self.model.policy.value(final, state, torch.zeros(1))[0])
        return True


@pytest.mark.parametrize("lstm", [False, True], ids=["mlp", "lstm"])
def test_time_limit_bootstrap_is_recomputed_with_the_network_being_trained(lstm):
    """Episodes cut at 7 steps: the buffer keeps the env's reward and the final observation; an
    update adds gamma V(x_final) of the current network, the rollout's value while the weights
    have not moved and, once the Q head's bias moves by +1 (V = sum pi Q moves by exactly 1),
    gamma more, where a reward folded in at collection time would have gone stale."""
    env = make_vec_env("CartPole-v1", n_envs=2, seed=0, env_kwargs=dict(max_episode_steps=7))
    model = saac.ACER("ACER", env, seed=0, n_steps=20, learning_rate=0.0, replay_ratio=0.0,
                      policy_kwargs=LSTM_SMALL if lstm else SMALL)  # fmt: skip
    recorder = RolloutValues()
    model.learn(40, callback=recorder)
    seg = model.replay_buffer.segment(0)
    cut = {(t, i): v for (_, t, i), v in recorder.values.items()}
    assert len(cut) >= 4, "7-step episodes should be cut several times in 20 steps"
    assert sorted(cut) == [tuple(r) for r in seg.truncated_index.tolist()]
    assert torch.equal(seg.rewards, torch.ones(20, 2))  # CartPole's rewards, nothing folded in
    t, i = seg.truncated_index[:, 0], seg.truncated_index[:, 1]
    with torch.no_grad():
        rewards = model.bootstrapped_rewards(seg, model.evaluate(seg, on_policy=True))
    want = torch.tensor([1.0 + 0.99 * cut[k] for k in sorted(cut)])
    torch.testing.assert_close(rewards[t, i], want, atol=1e-5, rtol=1e-5)
    untouched = torch.ones(20, 2, dtype=torch.bool)
    untouched[t, i] = False
    assert torch.equal(rewards[untouched], seg.rewards[untouched])
    with torch.no_grad():
        model.policy.net.q_head.bias.add_(1.0)
        moved = model.bootstrapped_rewards(seg, model.evaluate(seg, on_policy=False))
    torch.testing.assert_close(moved[t, i] - rewards[t, i], torch.full((len(cut),), 0.99), atol=1e-5, rtol=0.0)


class NoiseRecordingACER(saac.ACER):
    """ACER that records the policy head's NoisyNet noise at each rollout's end and at the start
    of each update."""

    def _setup_model(self) -> None:
        super()._setup_model()
        self.rollout_noise: list[torch.Tensor] = []
        self.update_noise: list[tuple[bool, torch.Tensor]] = []

    def collect_rollouts(self, *args, **kwargs) -> bool:
        ok = super().collect_rollouts(*args, **kwargs)
        self.rollout_noise.append(self.policy.net.policy_head.eps_w.clone())
        return ok

    def evaluate(self, segment, on_policy):
        self.update_noise.append((on_policy, self.policy.net.policy_head.eps_w.clone()))
        return super().evaluate(segment, on_policy)


def test_nn_acer_draws_noise_per_update_and_keeps_the_rollouts_for_the_on_policy_one():
    model = NoiseRecordingACER("NN-ACER", make_vec_env("CartPole-v1", n_envs=2, seed=0), seed=0, replay_start=40,
                               policy_kwargs=SMALL)  # fmt: skip
    model.learn(400)
    on = [eps for on_policy, eps in model.update_noise if on_policy]
    replayed = [eps for on_policy, eps in model.update_noise if not on_policy]
    assert len(model.rollout_noise) == len(on) == 10 and len(replayed) > 10
    # each on-policy update acts with its rollout's noise ...
    for acted, updated in zip(model.rollout_noise, on):
        assert torch.equal(acted, updated)
    # ... and every rollout and every replayed update has a noise sample of its own
    draws = [*model.rollout_noise, *replayed]
    assert all(not torch.equal(a, b) for i, a in enumerate(draws) for b in draws[i + 1 :])


def test_a_behaviour_probability_that_underflowed_to_zero_gives_the_hand_computed_gradient():
    """A near-deterministic behaviour policy stores mu = (1, 0, 0) (softmax(120, 0, 0) underflows):
    f / mu would be 0 / 0 and inf there. With f = softmax(2, 0, 0) = (0.786986, 0.106507, 0.106507),
    a = 0, Q = (0, 1, 2) (V = f.Q = 0.319521), Q_ret = r = 1 (the bootstrap row's V is 0), c = 10:
    rho = f / (mu + 1e-6) = (0.786985, 106507, 106507); g_f = min(c, rho_0)(Q_ret - V) / f_0 on
    action 0 = 0.680478, and the bias correction [1 - c / rho_b]_+ = 0.999906 times (Q_b - V) on
    the others = (0.680409, 1.680306); plus 0.01 grad_f H = 0.01 (-(log f + 1)): g = (0.672873,
    0.692804, 1.692701). The average is uniform, k = -f_avg / f, k.g = -7.75 < delta: no projection.
    d loss / d logits = -J^T g = (0.087152, 0.009672, -0.096824); d loss / d Q = q_coef (Q(a) - Q_ret)
    = -0.5 at the taken action, 0 elsewhere."""
    logits = torch.tensor([[[2.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]]], requires_grad=True)
    q = torch.tensor([[[0.0, 1.0, 2.0]], [[0.0, 0.0, 0.0]]], requires_grad=True)
    mu = torch.softmax(torch.tensor([[[120.0, 0.0, 0.0]]]), -1)
    assert torch.equal(mu, torch.tensor([[[1.0, 0.0, 0.0]]]))  # the underflow this guards against
    out = acer_loss(logits, q, torch.zeros(1, 1, 3), torch.tensor([[0]]), col(1.0), col(0.0), mu,
                    gamma=0.99, c=10.0, delta=1.0, q_coef=0.5, ent_coef=0.01)  # fmt: skip
    out.loss.backward()
    torch.testing.assert_close(logits.grad[0, 0], torch.tensor([0.087152, 0.009672, -0.096824]), atol=2e-6, rtol=0.0)
    assert torch.equal(logits.grad[1], torch.zeros(1, 3)) and out.trust_region_active == 0.0
    torch.testing.assert_close(q.grad, torch.tensor([[[-0.5, 0.0, 0.0]], [[0.0, 0.0, 0.0]]]))


def test_the_q_loss_gradient_is_q_coef_times_q_minus_its_retrace_target_over_the_batch_at_the_taken_action_only():
    """Two steps of one env, gamma 0.5, f = mu uniform (rho = 1), Q = ((1, 3), (2, 0)), the bootstrap
    row's Q = (4, 2): V = (2, 1), V(x_2) = 3; Retrace: Q_ret_1 = 1 + 0.5 * 3 = 2.5, carried
    (2.5 - Q(x_1, a_1) = 0) + V_1 = 3.5, Q_ret_0 = 1 + 0.5 * 3.5 = 2.75. d loss / d Q(x_t, a_t) =
    q_coef (Q - Q_ret) / B, B = 2: 0.5 (1 - 2.75) / 2 = -0.4375 and 0.5 (0 - 2.5) / 2 = -0.625; 0
    for the untaken actions and the bootstrap row (its V is a constant of the target), whatever
    the entropy bonus; and the Q loss adds nothing to the policy's logits."""
    q0 = torch.tensor([[[1.0, 3.0]], [[2.0, 0.0]], [[4.0, 2.0]]])
    actions, rewards, dones, mu = torch.tensor([[0], [1]]), col(1.0, 1.0), col(0.0, 0.0), torch.full((2, 1, 2), 0.5)

    def grads(q_coef: float, ent_coef: float) -> tuple[torch.Tensor, torch.Tensor]:
        logits, q = torch.zeros(3, 1, 2, requires_grad=True), q0.clone().requires_grad_(True)
        acer_loss(logits, q, torch.zeros(2, 1, 2), actions, rewards, dones, mu, gamma=0.5, c=10.0, delta=1.0, q_coef=q_coef,
                  ent_coef=ent_coef).loss.backward()  # fmt: skip
        return q.grad, logits.grad

    q_grad, logits_grad = grads(0.5, 0.01)
    torch.testing.assert_close(q_grad, torch.tensor([[[-0.4375, 0.0]], [[0.0, -0.625]], [[0.0, 0.0]]]))
    assert torch.equal(grads(0.5, 0.3)[0], q_grad)  # the entropy bonus does not reach Q
    assert torch.equal(grads(0.0, 0.01)[1], logits_grad)  # nor the Q loss the policy


def retrace_numpy(rewards, dones, q_taken, values, rho, bootstrap, gamma):
    """Retrace's forward view (Munos et al. 2016) per env, in plain numpy: with the TD errors
    delta_s = r_s + gamma (1 - d_s) V_{s+1} - Q_s (V_T the bootstrap),
    Q_ret_t = Q_t + sum_{s >= t} [prod_{u=t+1..s} gamma (1 - d_{u-1}) min(1, rho_u)] delta_s."""
    t_len, n = rewards.shape
    v_next = np.vstack([values[1:], bootstrap[None]])
    delta = rewards + gamma * (1.0 - dones) * v_next - q_taken
    out = np.zeros((t_len, n))
    for env in range(n):
        for t in range(t_len):
            total, trace = 0.0, 1.0
            for s in range(t, t_len):
                if s > t:
                    trace *= gamma * (1.0 - dones[s - 1, env]) * min(1.0, rho[s, env])
                total += trace * delta[s, env]
            out[t, env] = q_taken[t, env] + total
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_retrace_equals_an_independent_numpy_forward_view_on_random_trajectories_with_dones_mid_segment(seed):
    rng = np.random.default_rng(seed)
    t_len, n = 9, 5
    rewards, q_taken, values = rng.normal(size=(t_len, n)), rng.normal(size=(t_len, n)), rng.normal(size=(t_len, n))
    rho = rng.lognormal(0.0, 1.0, size=(t_len, n))  # above and below 1
    dones = (rng.random((t_len, n)) < 0.25).astype(float)
    dones[3, 0] = dones[t_len - 1, 1] = 1.0  # mid-segment, and at the segment's end
    assert dones[1:-1].any() and (rho > 1).any() and (rho < 1).any()
    bootstrap = rng.normal(size=n)
    got = retrace_targets(
        *(torch.as_tensor(a, dtype=torch.float64) for a in (rewards, dones, q_taken, values, rho, bootstrap)), 0.97
    )
    np.testing.assert_allclose(
        got.numpy(), retrace_numpy(rewards, dones, q_taken, values, rho, bootstrap, 0.97), rtol=1e-12, atol=1e-12
    )


def test_the_update_feeds_the_average_network_the_noise_the_trained_one_gets(monkeypatch):
    """With theta_a = theta (update_average(0.0)) and the same noise, the average network's logits
    are the trained network's, bit for bit; a replayed SACER update with fresh noise feeds that
    fresh noise to both (the stored noise gives other logits)."""
    model = cartpole_model("SACER", replay_noise="fresh", replay_ratio=0.0, policy_kwargs={**SMALL, "sigma": 1.0})
    model.learn(80)
    model.policy.update_average(0.0)
    seen = []
    real = acer_module.acer_loss

    def spy(logits, q, average, *args, **kwargs):
        seen.append((logits.detach().clone(), average.clone()))
        return real(logits, q, average, *args, **kwargs)

    monkeypatch.setattr(acer_module, "acer_loss", spy)
    seg = model.replay_buffer.segment(0)
    p = model.policy
    with torch.no_grad():
        stored = p.evaluate_segment(seg.obs, seg.episode_starts, seg.initial_state, seg.noise).logits
        stored_average = p.evaluate_segment(seg.obs, seg.episode_starts, seg.initial_state, seg.noise, True).logits
    assert torch.equal(stored[:-1], stored_average[:-1])  # the same weights and noise: the same function
    model.update(seg, on_policy=False)
    ((logits, average),) = seen
    assert torch.equal(average, logits[:-1])
    assert not torch.equal(logits[:-1], stored[:-1])  # the noise was fresh, and the average saw it too


def kl_to_average(model: saac.ACER, seg) -> float:
    """The mean KL(f_avg || f) over a segment's steps."""
    p = model.policy
    with torch.no_grad():
        f_avg = torch.softmax(p.evaluate_segment(seg.obs, seg.episode_starts, seg.initial_state, None, True).logits[:-1], -1)
        f = torch.softmax(model.evaluate(seg, on_policy=True).logits[:-1], -1)
    return float((f_avg * (f_avg.log() - f.log())).sum(-1).mean())


def test_the_trust_region_lets_the_kl_to_the_average_grow_less_on_a_policy_moved_from_it():
    """A policy one plain SGD step away from its average (Q's bias at 30: every advantage negative,
    the policy gradient leads away from the average); the next step of the same size grows
    KL(f_avg || f) by 0.0084 with the trust region (it shortens the step where k.g > delta) and
    by 0.038 without."""
    growth = {}
    for on in (True, False):
        model = cartpole_model("ACER", replay_ratio=0.0, q_coef=0.0, max_grad_norm=1e6, learning_rate=0.1,
                               policy_kwargs=dict(SMALL, optimizer_class=torch.optim.SGD, optimizer_kwargs={}))  # fmt: skip
        model.learn(40)
        with torch.no_grad():
            model.policy.net.q_head.bias.fill_(30.0)
        seg = model.replay_buffer.latest()
        model.policy.update_average(0.0)
        model.alpha, model.trust_region = 1.0, False  # the average stays where the policy was
        model.update(seg, on_policy=True)
        model.trust_region = on

        before = kl_to_average(model, seg)
        out = model.update(seg, on_policy=True)
        growth[on] = (kl_to_average(model, seg) - before, out.trust_region_active)
    assert growth[True][1] > 0 and growth[False][1] == 0
    assert 0 < growth[True][0] < 0.5 * growth[False][0]


def test_a_diverged_network_raises_a_clear_error():
    logits = torch.full((2, 1, 2), float("nan"), requires_grad=True)
    with pytest.raises(FloatingPointError, match="diverged"):
        acer_loss(logits, torch.zeros(2, 1, 2), None, torch.tensor([[0]]), col(1.0), col(0.0), torch.full((1, 1, 2), 0.5),
                  gamma=0.99, c=10.0, delta=1.0, q_coef=0.5, ent_coef=0.01)  # fmt: skip
