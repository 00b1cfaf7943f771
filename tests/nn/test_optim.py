"""``saac.optim.RMSprop`` (the fused step of the Rust core) against ``torch.optim.RMSprop``, the
reference: the same trajectory to float rounding over many steps, the same state and
``state_dict`` (each loads the other's), torch's own step where the fused one does not apply, the
version counters bumped, bad input named, and ``saac.DQN``'s MinAtar defaults training with it."""

from __future__ import annotations

import copy

import gymnasium as gym
import pytest
import torch

import saac
from saac import _core
from saac.optim import RMSprop

SETTINGS = {
    "minatar-dqn": dict(alpha=0.95, eps=0.01, momentum=0.95, centered=True),
    "plain": dict(),
    "momentum": dict(momentum=0.9),
    "centered": dict(centered=True, alpha=0.9),
    "decay-maximize": dict(weight_decay=0.1, maximize=True, momentum=0.5, centered=True),
}
SHAPES = [(16, 4, 3, 3), (16,), (64, 33), (), (0,), (7,)]
"""A conv kernel, a bias, a matrix whose size is no multiple of a vector's, a scalar, an empty
tensor and a short tail."""
TOL = {torch.float32: dict(rtol=1e-5, atol=2e-6), torch.float64: dict(rtol=1e-12, atol=1e-14)}
"""200 steps of lr 1e-2 on parameters of order 1: the sqrt of torch (not correctly rounded) and the
core's (correctly rounded) part by an ulp now and then."""
FMA_KERNELS = torch.backends.cpu.get_cpu_capability() in ("AVX2", "AVX512")
"""torch's vectorised kernels round addcmul and lerp with one fused multiply-add on these
processors, as the core does: there the averages match torch's bit for bit."""


def twins(dtype: torch.dtype, seed: int = 0) -> tuple[list[torch.nn.Parameter], list[torch.nn.Parameter]]:
    g = torch.Generator().manual_seed(seed)
    a = [torch.nn.Parameter(torch.randn(s, generator=g, dtype=dtype)) for s in SHAPES]
    return a, [torch.nn.Parameter(p.detach().clone()) for p in a]


def feed(a: list[torch.Tensor], b: list[torch.Tensor], g: torch.Generator) -> None:
    for x, y in zip(a, b, strict=True):
        x.grad = torch.randn(x.shape, generator=g, dtype=x.dtype)
        y.grad = x.grad.clone()


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("name", list(SETTINGS))
def test_the_fused_step_follows_torchs_rmsprop(name, dtype):
    a, b = twins(dtype)
    ref, fused = torch.optim.RMSprop(a, lr=1e-2, **SETTINGS[name]), RMSprop(b, lr=1e-2, **SETTINGS[name])
    g = torch.Generator().manual_seed(1)
    for _ in range(200):
        feed(a, b, g)
        ref.step()
        fused.step()
    for x, y in zip(a, b, strict=True):
        torch.testing.assert_close(y, x, **TOL[dtype])
        sr, sf = ref.state[x], fused.state[y]
        assert sr.keys() == sf.keys()
        assert torch.equal(sr["step"], sf["step"]) and sf["step"].dtype == sr["step"].dtype
        for key in sr.keys() - {"step"}:
            torch.testing.assert_close(sf[key], sr[key], **TOL[dtype])
        # without weight decay they depend on the gradients alone, which both got: torch's rounding, bit
        # for bit (with it, on the parameters too, which part by an ulp now and then)
        if FMA_KERNELS and not SETTINGS[name].get("weight_decay"):
            assert torch.equal(sf["square_avg"], sr["square_avg"])
            if "grad_avg" in sr:
                assert torch.equal(sf["grad_avg"], sr["grad_avg"])


def test_it_moves_the_parameters_as_torchs_and_not_trivially():
    a, b = twins(torch.float32)
    ref, fused = torch.optim.RMSprop(a, lr=0.1, **SETTINGS["minatar-dqn"]), RMSprop(b, lr=0.1, **SETTINGS["minatar-dqn"])
    before = [p.detach().clone() for p in b]
    g = torch.Generator().manual_seed(2)
    for _ in range(5):
        feed(a, b, g)
        ref.step()
        fused.step()
    moved = [not torch.equal(p, q) for p, q in zip(b, before, strict=True) if p.numel()]
    assert all(moved)
    torch.testing.assert_close(torch.cat([p.flatten() for p in b]), torch.cat([p.flatten() for p in a]), **TOL[torch.float32])


def test_state_dicts_load_into_each_other():
    a, b = twins(torch.float32)
    kw = SETTINGS["minatar-dqn"]
    ref, fused = torch.optim.RMSprop(a, lr=1e-2, **kw), RMSprop(b, lr=1e-2, **kw)
    g = torch.Generator().manual_seed(3)
    for _ in range(10):
        feed(a, b, g)
        ref.step()
        fused.step()
    # torch's state continues in the fused class, and the fused class's in torch's
    c, d = [torch.nn.Parameter(p.detach().clone()) for p in a], [torch.nn.Parameter(p.detach().clone()) for p in b]
    fused_from_torch, torch_from_fused = RMSprop(c, lr=1e-2, **kw), torch.optim.RMSprop(d, lr=1e-2, **kw)
    # deep copies, as a round trip through torch.save gives: torch's load_state_dict keeps the very
    # state tensors it is handed where their dtype and device fit
    fused_from_torch.load_state_dict(copy.deepcopy(ref.state_dict()))
    torch_from_fused.load_state_dict(copy.deepcopy(fused.state_dict()))
    for _ in range(10):
        grads = [torch.randn(p.shape, generator=g) for p in a]
        for params in (a, b, c, d):
            for p, grad in zip(params, grads, strict=True):
                p.grad = grad.clone()
        for opt in (ref, fused, fused_from_torch, torch_from_fused):
            opt.step()
    for params in (b, c, d):
        for x, y in zip(a, params, strict=True):
            torch.testing.assert_close(y, x, **TOL[torch.float32])
    assert fused_from_torch.state[c[0]]["step"].item() == 20 and torch_from_fused.state[d[0]]["step"].item() == 20


def test_what_the_fused_step_cannot_take_runs_torchs_step_bit_for_bit():
    base = torch.randn(5, 3, dtype=torch.float64)
    cases = {
        "non-contiguous": lambda: torch.nn.Parameter(base.clone().t()),
        "float16": lambda: torch.nn.Parameter(base.clone().half()),
        "complex": lambda: torch.nn.Parameter(torch.complex(base, base.flip(0))),
    }
    for name, make in cases.items():
        a, b = [make()], [make()]
        assert torch.equal(a[0], b[0])
        ref, fused = (
            torch.optim.RMSprop(a, lr=1e-2, momentum=0.9, centered=True),
            RMSprop(b, lr=1e-2, momentum=0.9, centered=True),
        )
        for i in range(5):
            grad = torch.full_like(a[0], 0.1 * (i + 1)) + torch.arange(a[0].numel()).view(a[0].shape).to(a[0].dtype) * 1e-2
            a[0].grad, b[0].grad = grad.clone(), grad.clone()
            ref.step()
            fused.step()
        assert torch.equal(b[0], a[0]), name


def test_differentiable_groups_take_torchs_step():
    # a differentiable step records the update in autograd's graph: the core cannot, torch's step does
    leaf = torch.randn(4, requires_grad=True)
    x, y = leaf.clone(), leaf.clone()
    ref, fused = torch.optim.RMSprop([x], lr=1e-2, differentiable=True), RMSprop([y], lr=1e-2, differentiable=True)
    x.grad, y.grad = torch.ones(4), torch.ones(4)
    ref.step()
    fused.step()
    assert torch.equal(y, x) and not torch.equal(y.detach(), leaf.detach())
    (g,) = torch.autograd.grad(y.sum(), leaf)
    assert torch.equal(g, torch.ones(4))


def test_a_closure_is_evaluated_once_and_its_loss_returned():
    x = torch.nn.Parameter(torch.ones(3))
    opt = RMSprop([x], lr=1e-2)
    calls = []

    def closure() -> torch.Tensor:
        calls.append(1)
        opt.zero_grad()
        loss = (x**2).sum()
        loss.backward()
        return loss

    loss = opt.step(closure)
    assert len(calls) == 1 and loss.item() == 3.0
    assert torch.all(x < 1)


def test_parameters_without_gradients_are_left_alone():
    x, y = torch.nn.Parameter(torch.ones(3)), torch.nn.Parameter(torch.ones(2))
    opt = RMSprop([x, y], lr=1e-2)
    x.grad = torch.ones(3)
    opt.step()
    assert torch.equal(y.detach(), torch.ones(2)) and y not in opt.state
    assert torch.all(x < 1)


def test_the_step_bumps_the_version_counters_as_in_place_ops_do():
    x = torch.nn.Parameter(torch.ones(3))
    opt = RMSprop([x], lr=1e-2, momentum=0.9)
    x.grad = torch.ones(3)
    before = x._version
    saved = (x * x).sum()  # saves x for its backward
    opt.step()
    assert x._version > before
    with pytest.raises(RuntimeError, match="modified by an inplace operation"):
        saved.backward()


def test_sparse_gradients_are_refused_as_torch_refuses_them():
    x = torch.nn.Parameter(torch.ones(3))
    x.grad = torch.ones(3).to_sparse()
    with pytest.raises(RuntimeError, match="sparse"):
        RMSprop([x], lr=1e-2).step()


def test_the_core_names_bad_arguments_and_changes_nothing():
    p, g, v = torch.ones(4), torch.ones(4), torch.zeros(4)
    kw = dict(lr=0.1, alpha=0.9, eps=1e-8, weight_decay=0.0, momentum=0.0, centered=False, maximize=False)
    bad = {
        "grads": ([p], [g, g], [v], [], []),
        "square_avgs": ([p], [g], [torch.zeros(3)], [], []),
        "grad_avgs": ([p], [g], [v], [torch.zeros(4)], []),
        "momentum_buffers": ([p], [g], [v], [], [torch.zeros(4)]),
        "params": ([torch.ones(4, dtype=torch.int64)], [g], [v], [], []),
    }
    for name, args in bad.items():
        with pytest.raises(ValueError, match=name):
            _core.rmsprop_step(*args, **kw)
    with pytest.raises(ValueError, match=r"grads.*Double|grads.*Float"):
        _core.rmsprop_step([p], [g.double()], [v], [], [], **kw)
    with pytest.raises(ValueError, match="shares its memory"):
        _core.rmsprop_step([p], [p], [v], [], [], **kw)
    flat = torch.zeros(6)  # views into one buffer that overlap without starting at the same place
    with pytest.raises(ValueError, match="shares its memory"):
        _core.rmsprop_step([p], [g], [flat[:4]], [], [flat[2:]], **dict(kw, momentum=0.9))
    _core.rmsprop_step([torch.ones(3)], [torch.ones(3)], [flat[:3]], [], [flat[3:]], **dict(kw, momentum=0.9))  # adjacent: fine
    with pytest.raises(ValueError, match="non-contiguous"):
        _core.rmsprop_step([p], [g], [torch.zeros(8)[::2]], [], [], **kw)
    for setting, value in (("alpha", 1.5), ("lr", -1.0), ("eps", float("nan")), ("momentum", -0.1)):
        with pytest.raises(ValueError, match=setting):
            _core.rmsprop_step([p], [g], [v], [], [], **{**kw, setting: value})
    with pytest.raises(TypeError, match="params"):
        _core.rmsprop_step([[1.0]], [g], [v], [], [], **kw)
    assert torch.equal(p, torch.ones(4)) and torch.equal(v, torch.zeros(4))


def test_minatars_dqn_defaults_train_with_the_fused_rmsprop_and_save_it(tmp_path):
    env = gym.make("saac/MinAtar-Breakout-v0")
    model = saac.DQN("SA-DQN", env, defaults="minatar", learning_starts=50, buffer_size=500, seed=0)
    opt = model.policy.optimizer
    assert type(opt) is RMSprop and opt.defaults["centered"] and opt.defaults["momentum"] == 0.95
    model.learn(120)
    assert opt.state and all(s["step"].item() > 0 for s in opt.state.values())
    model.save(tmp_path / "m")
    loaded = saac.DQN.load(tmp_path / "m", env=env)
    assert type(loaded.policy.optimizer) is RMSprop
    for key, value in opt.state_dict()["state"].items():
        torch.testing.assert_close(loaded.policy.optimizer.state_dict()["state"][key]["square_avg"], value["square_avg"])
