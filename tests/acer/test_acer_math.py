"""ACER's estimators against hand-computed values (Wang et al. 2017), and what the algorithm
stores and replays: the average network's update, the LSTM state a replay restarts from, and
SACER's behaviour probabilities and replayed noise."""

from __future__ import annotations

import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env

import saac
from saac.algos.acer import (
    acer_loss,
    acer_policy_objective,
    kl_gradient,
    retrace_targets,
    truncated_importance_weights,
    trust_region_projection,
)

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
def test_on_policy_update_sees_rho_one_and_replays_do_not(variant):
    """In real training (learning rate 7e-4), the on-policy update of each iteration acts on the
    rollout's own noise and parameters, so its rho is 1; a replayed update's is not."""
    model = cartpole_model(variant, replay_start=40, replay_ratio=4.0, policy_kwargs={**SMALL, "sigma": 1.0})
    model.learn(400)
    assert model.logger.name_to_value["train/rho"] == pytest.approx(1.0, abs=1e-5)
    assert model.logger.name_to_value["train/n_replays"] > 0, "seed 0 should draw replays in the last iteration"
    seg = model.replay_buffer.segment(0)  # written 9 iterations ago
    model.policy.reset_noise()  # as a replayed update does (NN-ACER)
    with torch.no_grad():
        f = torch.softmax(model.evaluate(seg, on_policy=False).logits[:-1], -1)
    rho = (f / seg.behaviour_probs).gather(-1, seg.actions.unsqueeze(-1))
    assert (rho - 1).abs().max() > 1e-2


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


def test_a_behaviour_probability_that_underflowed_to_zero_keeps_the_loss_finite():
    """A near-deterministic behaviour policy stores mu = 0 for untaken actions (softmax underflow):
    f / mu would be 0 / 0 there; the loss and its gradient stay finite."""
    logits = torch.tensor([[[30.0, -80.0, -80.0]]], requires_grad=True)
    logits_next = torch.zeros(1, 1, 3)
    q = torch.zeros(2, 1, 3)
    mu = torch.softmax(torch.tensor([[[120.0, 0.0, 0.0]]]), -1)
    assert (mu == 0).any()  # the underflow this guards against
    out = acer_loss(torch.cat([logits, logits_next]), q, torch.zeros(1, 1, 3), torch.tensor([[0]]), col(1.0), col(0.0), mu,
                    gamma=0.99, c=10.0, delta=1.0, q_coef=0.5, ent_coef=0.01)  # fmt: skip
    out.loss.backward()
    assert torch.isfinite(out.loss) and torch.isfinite(logits.grad).all()


def test_a_diverged_network_raises_a_clear_error():
    logits = torch.full((2, 1, 2), float("nan"), requires_grad=True)
    with pytest.raises(FloatingPointError, match="diverged"):
        acer_loss(logits, torch.zeros(2, 1, 2), None, torch.tensor([[0]]), col(1.0), col(0.0), torch.full((1, 1, 2), 0.5),
                  gamma=0.99, c=10.0, delta=1.0, q_coef=0.5, ent_coef=0.01)  # fmt: skip
