"""The GPU path: the Rust units on CUDA tensors (gradcheck, noise drawn on the device), every saac
algorithm with ``device="cuda"``, and the async rollout on CUDA. Skipped without a CUDA device;
``benchmarks/gpu_check.sh`` runs these and a Seaquest training check on a GPU machine."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.env_util import make_vec_env

import saac
from saac import _core
from saac.nn import DropoutActivation, HierarchicalPriorActivation, NoisyLinear, StochasticActivation
from saac.policies import VARIANTS

pytestmark = pytest.mark.skipif(
    not torch.cuda.is_available(), reason="no CUDA device: the GPU path tests need one (benchmarks/gpu_check.sh runs them)"
)

CUDA = torch.device("cuda")
D = torch.float64
SMALL = dict(lstm_hidden_size=32, head_dim=32, net_arch=[32])


def unit_calls(device: torch.device) -> dict[str, tuple[Callable[..., Any], tuple[torch.Tensor, ...]]]:
    """Every Rust unit as a function of its differentiable inputs, float64, with the same numbers
    (the same eps and masks) on ``device`` whatever it is: drawn on the CPU from one seed, then moved."""
    gen = torch.Generator().manual_seed(0)

    def x(*shape: int, grad: bool = True) -> torch.Tensor:
        return torch.randn(*shape, dtype=D, generator=gen).to(device).requires_grad_(grad)

    h, w, b = x(5, 6), x(8, 6), x(8)
    eps4, mask = x(5, 4, grad=False), (torch.arange(20).reshape(5, 4) % 3 > 0).to(D).to(device)
    noise_w, noise_b = x(3, 6, grad=False), x(3, grad=False)
    calls: dict[str, tuple[Callable[..., Any], tuple[torch.Tensor, ...]]] = {
        "gaussian_activation": (lambda mu: _core.gaussian_activation(mu, 0.3, eps4), (x(5, 4),)),
        "crelu": (_core.crelu, (x(5, 4),)),
        "bernoulli_dropout": (lambda v: _core.bernoulli_dropout(v, 0.25, mask)[0], (x(5, 4),)),
        "noisy_linear": (lambda v, mw, sw, mb, sb: _core.noisy_linear(v, mw, sw, mb, sb, noise_w, noise_b),
                         (x(5, 6), x(3, 6), x(3, 6), x(3), x(3))),
    }  # fmt: skip
    for mode, width in (("half", 4), ("full", 8), ("none", 0)):
        eps = None if mode == "none" else x(5, width, grad=False)
        calls[f"stochastic_activation {mode}"] = (
            lambda h, w, b, mode=mode, eps=eps: _core.stochastic_activation(h, w, b, 4, 0.3, mode, "tanh", eps)[0],
            (h, w, b),
        )
    torch.manual_seed(0)  # the same layer weights on every device
    hp = HierarchicalPriorActivation(6, 8, neg_log_var=4.0).to(device=device, dtype=D)
    hp_eps, z_prev = x(5, 4, grad=False), x(5, 4)

    def hp_out(h: torch.Tensor, z_prev: torch.Tensor) -> tuple[torch.Tensor, ...]:
        weights = tuple(p for layer in (hp.x, hp.mu, hp.logvar, hp.prior) for p in (layer.weight, layer.bias))
        out, z, kl, _ = _core.hierarchical_prior(h, weights, z_prev, hp.prior_logvar, (-50.0, 50.0), False, "tanh", hp_eps)  # type: ignore[arg-type]
        return out, z, kl

    calls["hierarchical_prior"] = (hp_out, (h, z_prev))
    return calls


def _outputs(fn: Callable[..., Any], inputs: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    out = fn(*inputs)
    return out if isinstance(out, tuple) else (out,)


def test_every_unit_passes_gradcheck_on_cuda_and_gives_the_cpu_output_for_the_same_eps():
    on_gpu, on_cpu = unit_calls(CUDA), unit_calls(torch.device("cpu"))
    assert on_gpu.keys() == on_cpu.keys()
    for name, (fn, inputs) in on_gpu.items():
        got, want = _outputs(fn, inputs), _outputs(*on_cpu[name])
        assert len(got) == len(want), name
        for out, ref in zip(got, want):
            assert out.device.type == "cuda", f"{name}: output on {out.device}"
            torch.testing.assert_close(out.cpu(), ref, rtol=1e-10, atol=1e-12, msg=name)
        assert torch.autograd.gradcheck(fn, inputs), name


def test_units_draw_their_noise_on_the_device_from_torch_generator():
    h = torch.randn(4, 6, device=CUDA)
    for layer in (StochasticActivation(6, 8), StochasticActivation(6, 8, "full"), DropoutActivation(6, 8)):
        layer = layer.to(CUDA)
        torch.cuda.manual_seed(3)
        a = layer(h)
        assert layer.last_eps is not None and layer.last_eps.device.type == "cuda"
        torch.cuda.manual_seed(3)
        torch.testing.assert_close(layer(h), a)  # the CUDA generator: same seed, same noise
    hp = HierarchicalPriorActivation(6, 8).to(CUDA)
    out, z, kl = hp(h, torch.zeros(4, 4, device=CUDA))
    assert {t.device.type for t in (out, z, kl, hp.last_eps)} == {"cuda"}
    noisy = NoisyLinear(6, 3).to(CUDA)
    before = noisy.eps_w.clone()
    noisy.reset_noise()
    assert noisy.eps_w.device.type == "cuda" and not torch.equal(before, noisy.eps_w)
    assert noisy(h).device.type == "cuda"


def _params_on_cuda(model) -> None:
    devices = {p.device.type for p in model.policy.parameters()}
    assert devices == {"cuda"}, devices


def output_devices(model) -> set[str]:
    """The devices of what the trained policy computes on an observation, and of what the
    algorithm keeps between steps (the LSTM state, ACER's replayed segments)."""
    policy = model.policy
    obs, _ = policy.obs_to_tensor(model.observation_space.sample()[None])
    with torch.no_grad():
        if hasattr(policy, "actor"):  # the DDPG family
            outs = [policy.actor(obs), policy.behaviour_actions(obs), policy.critic.q1_forward(obs, policy.actor(obs))]
        elif isinstance(model, saac.ACER):
            seg = model.replay_buffer.latest()
            run = policy.evaluate_segment(seg.obs, seg.episode_starts, seg.initial_state, seg.noise)
            outs = [seg.obs, run.logits, run.q, model._last_state.h]
        else:
            outs = [policy.predict_values(obs), policy.get_distribution(obs).distribution.probs]
    return {t.device.type for t in [obs, *outs]}


@pytest.mark.parametrize("variant", VARIANTS)
def test_recurrent_a2c_trains_on_cuda(variant):
    env = make_vec_env("saac/CueRecall-v0", n_envs=4, seed=0, env_kwargs={"delay": 2})
    model = saac.RecurrentA2C(variant, env, n_steps=5, seed=0, device="cuda", policy_kwargs=SMALL)
    model.learn(60)
    _params_on_cuda(model)
    assert model._last_state is not None and model._last_state.h.device.type == "cuda"


def test_feed_forward_and_off_policy_algorithms_train_on_cuda():
    cartpole = make_vec_env("CartPole-v1", n_envs=2, seed=0)
    models = [
        saac.A2C("StochasticActPolicy", cartpole, n_steps=5, seed=0, device="cuda"),
        saac.PPO("StochasticActPolicy", cartpole, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cuda"),
        saac.PPO("NoisyNetPolicy", cartpole, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cuda"),
    ]
    # replay from 40 stored transitions: from the second iteration (2 envs x 20 steps) on, replayed updates run on the device
    models += [saac.ACER(name, cartpole, seed=0, device="cuda", replay_start=40) for name in saac.ACER.VARIANTS]
    for algo in (saac.DDPG, saac.TD3):
        models += [
            algo(v, "Pendulum-v1", seed=0, learning_starts=20, buffer_size=500, batch_size=16, device="cuda",
                 policy_kwargs={"net_arch": [16, 16]})
            for v in algo.VARIANTS
        ]  # fmt: skip
    for model in models:
        model.learn(200)
        _params_on_cuda(model)
        assert output_devices(model) == {"cuda"}, type(model).__name__
        if isinstance(model, saac.ACER):
            assert model._n_updates > 5, "5 iterations and no replayed update"  # one on-policy update each, then Poisson(4)


def test_async_rollout_on_cuda_gives_the_synchronous_trajectory():
    def buffers(async_rollout: bool) -> list[dict[str, np.ndarray]]:
        env = make_vec_env(
            "saac/CueRecall-v0", n_envs=6, seed=0, env_kwargs={"delay": 2},
            vec_env_cls=saac.GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": 2},
        )  # fmt: skip
        model = saac.RecurrentA2C("SA3C", env, n_steps=5, seed=0, device="cuda", policy_kwargs=SMALL, async_rollout=async_rollout)
        out = []
        try:
            for _ in range(2):
                model.learn(30, reset_num_timesteps=False)
                buf = model.rollout_buffer
                out.append({k: np.copy(getattr(buf, k)) for k in ("obs", "actions", "rewards", "noise")})
        finally:
            env.close()
        return out

    for a, b in zip(buffers(False), buffers(True)):
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_a_box_action_space_samples_on_the_device():
    env = make_vec_env(lambda: gym.wrappers.TimeLimit(gym.make("Pendulum-v1"), 20), n_envs=2, seed=0)
    model = saac.RecurrentA2C("SA3C", env, n_steps=5, seed=0, device="cuda", policy_kwargs=SMALL)
    model.learn(20)
    assert np.all(np.abs(model.rollout_buffer.actions) < 50)
