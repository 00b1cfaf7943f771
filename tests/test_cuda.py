"""The GPU path: the Rust units on CUDA tensors (gradcheck, noise drawn on the device), every saac
algorithm with ``device="cuda"``, and the async rollout on CUDA. Skipped without a CUDA device;
``benchmarks/gpu_check.sh`` runs these and a Seaquest training check on a GPU machine."""

from __future__ import annotations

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


def on_cuda(*shape: int, grad: bool = True) -> torch.Tensor:
    return torch.randn(*shape, dtype=D, device=CUDA, requires_grad=grad)


def test_every_unit_passes_gradcheck_on_cuda():
    torch.manual_seed(0)
    h, w, b = on_cuda(5, 6), on_cuda(8, 6), on_cuda(8)
    checks = {
        "gaussian_activation": (lambda mu: _core.gaussian_activation(mu, 0.3, torch.ones_like(mu)), (on_cuda(5, 4),)),
        "crelu": (_core.crelu, (on_cuda(5, 4),)),
        "bernoulli_dropout": (lambda x: _core.bernoulli_dropout(x, 0.25, (torch.arange(20, device=CUDA).reshape(5, 4) % 3 > 0).to(D))[0], (on_cuda(5, 4),)),
        "noisy_linear": (lambda x, mw, sw, mb, sb: _core.noisy_linear(x, mw, sw, mb, sb, torch.ones_like(mw), torch.ones_like(mb)),
                         (on_cuda(5, 6), on_cuda(3, 6), on_cuda(3, 6), on_cuda(3), on_cuda(3))),
    }  # fmt: skip
    for mode, width in (("half", 4), ("full", 8), ("none", 0)):
        eps = None if mode == "none" else torch.randn(5, width, dtype=D, device=CUDA)
        checks[f"stochastic_activation {mode}"] = (
            lambda h, w, b, mode=mode, eps=eps: _core.stochastic_activation(h, w, b, 4, 0.3, mode, "tanh", eps)[0],
            (h, w, b),
        )
    hp = HierarchicalPriorActivation(6, 8, neg_log_var=4.0).to(device=CUDA, dtype=D)
    hp_eps = torch.randn(5, 4, dtype=D, device=CUDA)

    def hp_out(h: torch.Tensor, z_prev: torch.Tensor) -> tuple[torch.Tensor, ...]:
        weights = tuple(p for layer in (hp.x, hp.mu, hp.logvar, hp.prior) for p in (layer.weight, layer.bias))
        out, z, kl, _ = _core.hierarchical_prior(h, weights, z_prev, hp.prior_logvar, (-50.0, 50.0), False, "tanh", hp_eps)  # type: ignore[arg-type]
        return out, z, kl

    checks["hierarchical_prior"] = (hp_out, (h, on_cuda(5, 4)))
    for name, (fn, inputs) in checks.items():
        outputs = fn(*inputs)
        for out in outputs if isinstance(outputs, tuple) else (outputs,):
            assert out.device.type == "cuda", f"{name}: output on {out.device}"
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
    models += [saac.ACER(name, cartpole, seed=0, device="cuda") for name in saac.ACER.VARIANTS]
    for algo in (saac.DDPG, saac.TD3):
        models += [
            algo(v, "Pendulum-v1", seed=0, learning_starts=20, buffer_size=500, batch_size=16, device="cuda",
                 policy_kwargs={"net_arch": [16, 16]})
            for v in algo.VARIANTS
        ]  # fmt: skip
    for model in models:
        model.learn(80)
        _params_on_cuda(model)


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
