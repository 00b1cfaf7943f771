"""The A3C-LSTM family and saac.RecurrentA2C in the real SB3 machinery."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env
from torch.distributions import Normal, kl_divergence

import saac
from saac.policies import VARIANTS, PaperConvTrunk, RecurrentState

SMALL = dict(lstm_hidden_size=32, head_dim=32, net_arch=[32])


def cue_env(n_envs: int = 16, seed: int = 0, delay: int = 2):
    return make_vec_env("saac/CueRecall-v0", n_envs=n_envs, seed=seed, env_kwargs={"delay": delay})


def greedy_return(model, episodes: int = 50, delay: int = 2) -> float:
    env = gym.make("saac/CueRecall-v0", delay=delay)
    total = 0.0
    for ep in range(episodes):
        obs, _ = env.reset(seed=10_000 + ep)
        state, start, done = None, np.ones(1), False
        while not done:
            action, state = model.predict(obs, state, start, deterministic=True)
            start = np.zeros(1)
            obs, r, term, trunc, _ = env.step(int(action))
            total += r
            done = term or trunc
    return total / episodes


def test_a_feed_forward_policy_cannot_solve_cue_recall():
    env = saac.CueRecall(delay=2)
    queries = set()
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        for _ in range(3):
            obs, *_ = env.step(0)
        queries.add(obs.tobytes())
    assert len(queries) == 1  # the query looks the same whatever the cue: E[return] <= 0 without memory


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_variant_learns_cue_recall(variant):
    model = saac.RecurrentA2C(variant, cue_env(), seed=0, n_steps=8, learning_rate=2e-3, policy_kwargs=SMALL)
    best = -1.0
    for _ in range(12):  # at most 12 x 5000 steps; stop once solved
        model.learn(5_000, reset_num_timesteps=False)
        best = max(best, greedy_return(model))
        if best >= 0.9:
            break
    assert best >= 0.9, f"{variant}: best greedy return {best}"


def test_value_loss_alone_trains_the_conv_trunk_and_the_lstm():
    space = gym.spaces.Box(-3.0, 3.0, (3, 80, 80), np.float32)
    policy = saac.SA3CPolicy(space, gym.spaces.Discrete(6), lambda _: 1e-3)
    assert isinstance(policy.features_extractor, PaperConvTrunk)
    t_len, n = 3, 2
    obs = torch.randn(t_len, n, 3, 80, 80)
    values, *_ = policy.evaluate_sequence(
        obs, torch.zeros(t_len, n, dtype=torch.long), torch.zeros(t_len, n), policy.initial_state(n), None
    )
    policy.zero_grad()
    values.pow(2).sum().backward()
    assert policy.features_extractor.cnn[0].weight.grad.abs().sum() > 0
    assert policy.lstm.weight_ih.grad.abs().sum() > 0 and policy.lstm.weight_hh.grad.abs().sum() > 0


def test_state_resets_exactly_at_episode_starts_per_env():
    space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    policy = saac.A3CLSTMPolicy(space, gym.spaces.Discrete(2), lambda _: 1e-3, **SMALL)
    feats = policy.features(torch.randn(2, 3))
    warm = RecurrentState(torch.randn(2, 32), torch.randn(2, 32), torch.zeros(2, 0))
    out = policy.recur(feats, warm, torch.tensor([1.0, 0.0]))
    fresh = policy.recur(feats, policy.initial_state(2), torch.zeros(2))
    carried = policy.recur(feats, warm, torch.zeros(2))
    torch.testing.assert_close(out.h[0], fresh.h[0])
    torch.testing.assert_close(out.h[1], carried.h[1])
    assert not torch.allclose(out.h[1], fresh.h[1])


def test_hpa3c_prior_reads_the_previous_sample_and_kl_matches_torch():
    space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    policy = saac.HPA3CPolicy(space, gym.spaces.Discrete(2), lambda _: 1e-3, **SMALL)
    obs = torch.randn(2, 2, 3)
    eps = torch.randn(2, 2, 16)
    init = policy.initial_state(2)
    _, _, _, kl = policy.evaluate_sequence(obs, torch.zeros(2, 2, dtype=torch.long), torch.zeros(2, 2), init, eps)
    # recompute step by step with torch.distributions
    head = policy.head
    state = policy.initial_state(2)
    z_prev = state.z
    for t in range(2):
        state = policy.recur(policy.features(obs[t]), state, torch.zeros(2))
        mu = head.mu(state.h)
        logvar = head.logvar(state.h).clamp(*head.logvar_range)
        z = mu + torch.exp(0.5 * logvar) * eps[t]
        prior = Normal(head.prior(z_prev), math.exp(0.5 * head.prior_logvar))
        want = kl_divergence(Normal(mu, torch.exp(0.5 * logvar)), prior).sum(-1)
        torch.testing.assert_close(kl[t], want, rtol=1e-4, atol=1e-4)
        z_prev = z
        state = RecurrentState(state.h, state.c, z)


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_second_rollout_replays_from_the_state_the_first_one_left(variant):
    # episodes last 4 steps and rollouts 3: the second rollout starts mid-episode, so its replay
    # is right only if it starts from the LSTM (and HPA3C z) state the first rollout ended in
    model = saac.RecurrentA2C(variant, cue_env(4, delay=2), seed=0, n_steps=3, policy_kwargs={**SMALL, "sigma": 0.5})
    if variant != "NN-A3C":  # NoisyNet heads start with O(1) logits already
        with torch.no_grad():
            model.policy.action_net.weight.mul_(300.0)  # logits that depend strongly on the state
    seen = []
    original = model.policy.evaluate_sequence

    def spy(obs, actions, starts, state, eps):
        out = original(obs, actions, starts, state, eps)
        buf = model.rollout_buffer
        with torch.no_grad():
            zero = original(obs, actions, starts, model.policy.initial_state(4), eps)[1]
        seen.append((out[1].detach().numpy().copy(), buf.log_probs.copy(), zero.numpy(), buf.episode_starts.copy(), state))
        return out

    model.policy.evaluate_sequence = spy
    ends = []
    from stable_baselines3.common.callbacks import BaseCallback

    class EndState(BaseCallback):
        def _on_rollout_end(self) -> None:
            ends.append(self.model._last_state)

        def _on_step(self) -> bool:
            return True

    model.learn(24, callback=EndState())
    assert len(seen) == 2
    replayed, rollout, from_zero, starts, initial = seen[1]
    np.testing.assert_allclose(replayed, rollout, atol=1e-5)
    assert starts[0].sum() == 0  # no env starts an episode at the second rollout's first step
    assert np.abs(from_zero[0] - rollout[0]).max() > 1e-3  # a zero start state would be caught
    for got, want in zip(initial, ends[0]):
        torch.testing.assert_close(got, want.detach())
    assert initial.h.abs().sum() > 0


def test_nn_a3c_uses_mean_weights_at_test_and_resamples_per_update():
    model = saac.RecurrentA2C("NN-A3C", cue_env(4), seed=0, n_steps=4, policy_kwargs=SMALL)
    heads = model.policy.noisy_layers()
    assert len(heads) == 2
    obs = np.eye(3, dtype=np.float32)[:2]
    a1, _ = model.predict(obs, deterministic=True)
    heads[0].eps_w.mul_(1e3)
    a2, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a1, a2)
    before = heads[0].eps_w.clone()
    model.learn(32)
    assert not torch.equal(before, heads[0].eps_w)


def test_save_load_reproduces_actions_and_state_handling(tmp_path):
    model = saac.RecurrentA2C("SA3C", cue_env(4), seed=0, n_steps=4, policy_kwargs={**SMALL, "inference": "vote", "n_votes": 3})
    model.learn(64)
    model.save(tmp_path / "sa3c")
    loaded = saac.RecurrentA2C.load(tmp_path / "sa3c")
    assert loaded.policy.variant == "SA3C" and loaded.policy.inference == "vote"
    obs = np.eye(3, dtype=np.float32)[[0, 1, 2, 2]]
    for det in (True, False):
        torch.manual_seed(9)
        s1, s2 = None, None
        a_hist, b_hist = [], []
        for t in range(4):
            start = np.ones(4) if t == 0 else np.zeros(4)
            a, s1 = model.predict(obs, s1, start, det)
            a_hist.append(a)
        torch.manual_seed(9)
        for t in range(4):
            start = np.ones(4) if t == 0 else np.zeros(4)
            b, s2 = loaded.predict(obs, s2, start, det)
            b_hist.append(b)
        np.testing.assert_array_equal(np.stack(a_hist), np.stack(b_hist))
        for x, y in zip(s1, s2):
            np.testing.assert_allclose(x, y)


@pytest.mark.parametrize("variant", VARIANTS)
def test_one_update_of_every_variant_on_seaquest(variant):
    model = saac.RecurrentA2C(variant, gym.make("saac/Seaquest-v0"), seed=0, n_steps=3, clip_reward=1.0)
    assert isinstance(model.policy.features_extractor, PaperConvTrunk)
    assert model.policy.lstm.hidden_size == 512 and model.policy.head.out_features == 1024
    model.learn(3)
    assert model._n_updates == 1


def test_bad_settings_name_the_parameter():
    env = cue_env(1)
    with pytest.raises(ValueError, match="variant"):
        saac.RecurrentA2C(saac.RecurrentStochasticPolicy, env, policy_kwargs={"variant": "XA3C"})
    with pytest.raises(ValueError, match="inference"):
        saac.RecurrentA2C("SA3C", env, policy_kwargs={"inference": "median"})
    with pytest.raises(ValueError, match="n_votes"):
        saac.RecurrentA2C("SA3C", env, policy_kwargs={"n_votes": 0})
    with pytest.raises(ValueError, match="sigma"):
        saac.RecurrentA2C("SA3C", env, policy_kwargs={"sigma": -1.0})
    with pytest.raises(ValueError, match="clip_reward"):
        saac.RecurrentA2C("SA3C", env, clip_reward=0.0)


def test_works_with_subproc_vec_env_callbacks_and_progress_bar():
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import SubprocVecEnv

    class Count(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.calls = 0

        def _on_step(self) -> bool:
            self.calls += 1
            return True

    env = make_vec_env("saac:saac/CueRecall-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    try:
        count = Count()
        model = saac.RecurrentA2C("HPA3C", env, n_steps=5, seed=0, policy_kwargs=SMALL)
        model.learn(40, callback=count, progress_bar=True)
        assert count.calls == 20 and model._n_updates == 4
    finally:
        env.close()


class _FivePerStep(gym.Env):
    """Reward 5 at every step, never terminating: only a time limit ends an episode."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.ones(3, np.float32), {}

    def step(self, action):
        return np.ones(3, np.float32), 5.0, False, False, {}


def test_reward_clipping_leaves_the_truncation_bootstrap_whole():
    env = make_vec_env(lambda: gym.wrappers.TimeLimit(_FivePerStep(), max_episode_steps=3), n_envs=1)
    model = saac.RecurrentA2C("A3C-LSTM", env, seed=0, n_steps=3, gamma=0.95, clip_reward=1.0, policy_kwargs=SMALL)
    with torch.no_grad():  # V = 40 everywhere: the bootstrap of the truncated step is 0.95 * 40
        model.policy.value_net.weight.zero_()
        model.policy.value_net.bias.fill_(40.0)
    model.learn(3)
    rewards = model.rollout_buffer.rewards[:, 0]
    # the env's 5 is clipped to 1; the truncated last step adds gamma * V(s_T) unclipped (not clipped to 1)
    np.testing.assert_allclose(rewards, [1.0, 1.0, 1.0 + 0.95 * 40.0], rtol=1e-6)


def test_a_continued_learn_keeps_the_recurrent_state_and_a_fresh_one_restarts_it():
    from stable_baselines3.common.callbacks import BaseCallback

    seen: list[torch.Tensor] = []

    class StateAtRollout(BaseCallback):
        def _on_rollout_start(self) -> None:
            seen.append(self.model._last_state.h.clone())

        def _on_step(self) -> bool:
            return True

    model = saac.RecurrentA2C("SA3C", cue_env(n_envs=4, delay=6), n_steps=3, seed=0, policy_kwargs=SMALL)
    model.learn(12)  # one rollout of 3 steps: mid-episode (episodes last 8 steps)
    end = model._last_state.h.clone()
    assert end.abs().sum() > 0
    model.learn(12, callback=StateAtRollout(), reset_num_timesteps=False)  # SB3 passes this positionally
    torch.testing.assert_close(seen[0], end, rtol=0, atol=0)
    model.learn(12, callback=StateAtRollout(), reset_num_timesteps=True)
    assert seen[1].abs().sum() == 0


@pytest.mark.parametrize("variant", ["SA3C", "HPA3C", "NN-A3C"])
def test_the_default_foreach_adam_trains_bit_for_bit_as_the_single_tensor_one(variant):
    """The recurrent family's default Adam is torch's multi-tensor (foreach) one; the weights it
    trains to are the single-tensor update's, bit for bit."""
    from saac.policies.recurrent import ADAM_DEFAULTS

    def trained(foreach: bool | None) -> tuple[torch.optim.Optimizer, dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        env = make_vec_env("saac/CueRecall-v0", n_envs=4, seed=0)
        kwargs = dict(lstm_hidden_size=16, head_dim=16, net_arch=[16])
        if foreach is not None:
            kwargs["optimizer_kwargs"] = {**ADAM_DEFAULTS, "foreach": foreach}
        model = saac.RecurrentA2C(variant, env, n_steps=5, seed=7, policy_kwargs=kwargs)
        start = {k: v.clone() for k, v in model.policy.state_dict().items()}
        model.learn(400)
        return model.policy.optimizer, start, {k: v.clone() for k, v in model.policy.state_dict().items()}

    (opt, start, a), (single, _, b) = trained(None), trained(False)
    assert type(opt) is torch.optim.Adam and opt.defaults["foreach"] is True and opt.defaults["eps"] == 1e-3
    assert single.defaults["foreach"] is False
    assert any(not torch.equal(a[k], start[k]) for k in a)  # training moved the weights
    for k in a:
        assert torch.equal(a[k], b[k]), k
