"""``saac.nn.grouped`` and the grouped optimizers of ``saac.optim`` against their ungrouped twins:
for R = 1 and R = 4 runs, each grouped layer's forward and backward equal R ungrouped modules
(float64 to 1e-12, float32 to 1e-6, each relative to the largest magnitude of the tensor compared:
a batched GEMM or grouped convolution sums a dot product in another order than ``mm`` or one
convolution does, and an element that ends near 0 after summing terms of the tensor's size carries
an error of the order of those terms' rounding, not its own), each run's noise is the one its own
generator gives the ungrouped module bit for bit, the optimizers step as R separate ones bit for
bit (the maths is elementwise), per-run clipping is each run's own ``clip_grad_norm_``, and R
MinAtar Q-networks trained grouped follow the R trained alone."""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import gymnasium as gym
import numpy as np
import pytest
import torch
from torch import nn
from torch.nn import functional as F

from saac.nn import HierarchicalPriorActivation, NoisyLinear, StochasticActivation
from saac.nn.grouped import (
    GroupedConv2d,
    GroupedHierarchicalPriorActivation,
    GroupedLinear,
    GroupedLSTMCell,
    GroupedNoisyLinear,
    GroupedStochasticActivation,
)
from saac.optim import GroupedAdam, GroupedRMSprop, RMSprop, clip_grad_norm_per_run_
from saac.policies.minatar import MinAtarConvTrunk, MinAtarTrunk

pytestmark = pytest.mark.usefixtures("one_torch_thread")

RUNS = [1, 4]
DTYPES = [torch.float64, torch.float32]
REL = {torch.float64: 1e-12, torch.float32: 1e-6}


def assert_close(got: torch.Tensor, want: torch.Tensor, what: str) -> None:
    """Equal to ``REL`` of the largest magnitude of ``want`` (see the module docstring)."""
    rel = REL[want.dtype]
    torch.testing.assert_close(got, want, rtol=rel, atol=rel * want.abs().max().item(), msg=lambda m: f"{what}: {m}")


MINATAR = gym.spaces.Box(0.0, 1.0, (4, 10, 10), dtype=np.float32)
"""Breakout's frame: 4 channels of 10 x 10."""
DQN_RMSPROP: dict[str, Any] = dict(lr=2.5e-4, alpha=0.95, momentum=0.95, eps=0.01, centered=True)
"""MinAtar's DQN optimizer."""


def generators(runs: int, seed: int = 100) -> list[torch.Generator]:
    return [torch.Generator().manual_seed(seed + r) for r in range(runs)]


@dataclass
class Case:
    """One grouped layer: its ungrouped module, the inputs of one run, and how each is called."""

    make: Callable[[], nn.Module]
    grouped: Any
    """the grouped class."""
    inputs: Callable[[torch.Generator, torch.dtype], tuple[torch.Tensor, ...]]
    """one run's inputs (a batch of 5), from a generator."""
    call: Callable[[nn.Module, tuple[torch.Tensor, ...]], tuple[torch.Tensor, ...]] = lambda m, a: (m(*a),)
    """the module's outputs on its inputs (the same function calls both twins)."""
    noisy: bool = False
    """takes one generator per run."""


def _randn(*shape: int) -> Callable[[torch.Generator, torch.dtype], tuple[torch.Tensor, ...]]:
    return lambda g, dt: (torch.randn(shape, generator=g, dtype=dt),)


def _lstm_call(m: nn.Module, a: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    return tuple(m(a[0], (a[1], a[2])))


def _hpa_call(m: nn.Module, a: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    return tuple(m(a[0], a[1]))


def _noisy(factorised: bool) -> Callable[[], nn.Module]:
    def make() -> nn.Module:
        m = NoisyLinear(24, 10, factorised=factorised)
        with torch.no_grad():  # sigma of the order of mu, so that a noise error shows in the output
            m.sigma_w.uniform_(0.1, 0.3)
            m.sigma_b.uniform_(0.1, 0.3)
        return m

    return make


def _nonzero_bias(m: nn.Module) -> nn.Module:
    with torch.no_grad():
        for name, p in m.named_parameters():
            if "bias" in name or name.endswith("_b"):
                p.uniform_(-0.5, 0.5)
    return m


CASES: dict[str, Case] = {
    "linear": Case(lambda: nn.Linear(24, 10), GroupedLinear, _randn(5, 24)),
    "linear-no-bias": Case(lambda: nn.Linear(24, 10, bias=False), GroupedLinear, _randn(5, 24)),
    "minatar-conv": Case(lambda: MinAtarConvTrunk(MINATAR).cnn[0], GroupedConv2d, lambda g, dt: (torch.rand((5, 4, 10, 10), generator=g, dtype=dt),)),
    "lstm-cell": Case(lambda: nn.LSTMCell(16, 8), GroupedLSTMCell, lambda g, dt: tuple(torch.randn(s, generator=g, dtype=dt) for s in ((5, 16), (5, 8), (5, 8))), _lstm_call),
    "sa-half": Case(lambda: _nonzero_bias(StochasticActivation(24, 12, "half")), GroupedStochasticActivation, _randn(5, 24), noisy=True),
    "sa-full-crelu": Case(lambda: _nonzero_bias(StochasticActivation(24, 12, "full", sigma=0.5, activation="crelu")), GroupedStochasticActivation, _randn(5, 24), noisy=True),
    "sa-none-tanh": Case(lambda: _nonzero_bias(StochasticActivation(24, 12, "none", activation="tanh")), GroupedStochasticActivation, _randn(5, 24), noisy=True),
    "noisy-factorised": Case(_noisy(True), GroupedNoisyLinear, _randn(5, 24), noisy=True),
    "noisy-independent": Case(_noisy(False), GroupedNoisyLinear, _randn(5, 24), noisy=True),
    "hpa": Case(lambda: _nonzero_bias(HierarchicalPriorActivation(24, 12, sigma=0.3)), GroupedHierarchicalPriorActivation, lambda g, dt: tuple(torch.randn(s, generator=g, dtype=dt) for s in ((5, 24), (5, 6))), _hpa_call, noisy=True),
    "hpa-crelu-prior": Case(lambda: _nonzero_bias(HierarchicalPriorActivation(24, 12, crelu_prior=True, activation="relu")), GroupedHierarchicalPriorActivation, lambda g, dt: tuple(torch.randn(s, generator=g, dtype=dt) for s in ((5, 24), (5, 6))), _hpa_call, noisy=True),
}  # fmt: skip


def build(case: Case, runs: int, dtype: torch.dtype, seed: int = 0) -> tuple[list[Any], Any, list[torch.Generator]]:
    """``runs`` ungrouped modules (each initialised from its own seed), their group and the
    runs' generators."""
    mods = []
    for r in range(runs):
        torch.manual_seed(seed + r)
        mods.append(case.make().to(dtype))
    gens = generators(runs)
    grouped = case.grouped.from_modules(mods, gens) if case.noisy else case.grouped.from_modules(mods)
    return mods, grouped, gens


def run_inputs(case: Case, runs: int, dtype: torch.dtype) -> list[tuple[torch.Tensor, ...]]:
    g = torch.Generator().manual_seed(7)
    return [case.inputs(g, dtype) for _ in range(runs)]


def ungrouped_outputs(
    case: Case, mods: list[nn.Module], states: list[torch.Tensor], inputs: list[tuple[torch.Tensor, ...]]
) -> list[tuple[torch.Tensor, ...]]:
    """Each module's outputs, with torch's default generator in its run generator's state."""
    outs = []
    with torch.random.fork_rng(devices=[]):
        for m, s, a in zip(mods, states, inputs):
            torch.set_rng_state(s)
            if isinstance(m, NoisyLinear):
                m.reset_noise()
            outs.append(case.call(m, a))
    return outs


def grouped_outputs(case: Case, grouped: nn.Module, inputs: list[tuple[torch.Tensor, ...]]) -> tuple[torch.Tensor, ...]:
    if isinstance(grouped, GroupedNoisyLinear):
        grouped.reset_noise()
    stacked = tuple(torch.stack(t) for t in zip(*inputs))
    return case.call(grouped, stacked)


@pytest.mark.parametrize("dtype", DTYPES, ids=str)
@pytest.mark.parametrize("runs", RUNS)
@pytest.mark.parametrize("name", list(CASES))
def test_grouped_forward_and_backward_equal_the_ungrouped_modules(name: str, runs: int, dtype: torch.dtype) -> None:
    case = CASES[name]
    mods, grouped, gens = build(case, runs, dtype)
    states = [g.get_state() for g in gens]
    inputs = run_inputs(case, runs, dtype)
    leaves = [tuple(t.clone().requires_grad_() for t in a) for a in inputs]
    g_leaves = [tuple(t.clone().requires_grad_() for t in a) for a in inputs]
    want = ungrouped_outputs(case, mods, states, leaves)
    got = grouped_outputs(case, grouped, g_leaves)
    cot = torch.Generator().manual_seed(3)
    loss_u: Any = 0.0
    loss_g: Any = 0.0
    for r in range(runs):
        for i, w in enumerate(want[r]):
            assert_close(got[i][r], w, f"{name} run {r} output {i}")
            c = torch.randn(w.shape, generator=cot, dtype=dtype)  # a cotangent per output, so each output's gradient counts
            loss_u = loss_u + (w * c).sum()
            loss_g = loss_g + (got[i][r] * c).sum()
    loss_u.backward()
    loss_g.backward()
    grouped_params = dict(grouped.named_parameters())
    assert grouped_params, name
    for r, m in enumerate(mods):
        params = dict(m.named_parameters())
        assert params.keys() == grouped_params.keys(), "the grouped module names its parameters as the ungrouped one"
        for k, p in params.items():
            assert p.grad is not None, (name, k)
            assert_close(grouped_params[k].grad[r], p.grad, f"{name} run {r} d{k}")
        for i, (a, b) in enumerate(zip(leaves[r], g_leaves[r])):
            assert a.grad is not None and b.grad is not None
            assert_close(b.grad, a.grad, f"{name} run {r} d input {i}")


def test_grouped_linear_gives_the_weights_gradient_in_the_weights_layout() -> None:
    """No copy of every weight per backward: the raw gradient is ``(R, out, in)`` and contiguous,
    the layout the gradient accumulates into (``baddbmm``'s own backward gives a transposed one)."""
    lin = GroupedLinear.from_modules([nn.Linear(64, 16) for _ in range(3)])
    y = lin(torch.randn(3, 8, 64))
    (dw,) = torch.autograd.grad((y * torch.randn(y.shape)).sum(), [lin.weight])
    assert dw.shape == (3, 16, 64) and dw.is_contiguous()


def _sa_samples(m: nn.Module, a: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    return (m(a[0], n_samples=3),)


NOISE_CASES: dict[str, Case] = {
    "sa-half-samples": Case(lambda: StochasticActivation(24, 12, "half"), GroupedStochasticActivation, _randn(5, 24), _sa_samples, noisy=True),
    "sa-full": CASES["sa-full-crelu"],
    "noisy-factorised": CASES["noisy-factorised"],
    "noisy-independent": CASES["noisy-independent"],
    "hpa": CASES["hpa"],
}  # fmt: skip


def _noise_of(m: Any) -> torch.Tensor:
    if isinstance(m, (NoisyLinear, GroupedNoisyLinear)):
        return torch.cat([m.eps_w.flatten(-2), m.eps_b], -1)
    assert m.last_eps is not None
    return m.last_eps


@pytest.mark.parametrize("dtype", DTYPES, ids=str)
@pytest.mark.parametrize("runs", RUNS)
@pytest.mark.parametrize("name", list(NOISE_CASES))
def test_the_noise_of_run_r_is_its_own_generators_draw_bit_for_bit(name: str, runs: int, dtype: torch.dtype) -> None:
    case = NOISE_CASES[name]
    mods, grouped, gens = build(case, runs, dtype)
    inputs = run_inputs(case, runs, dtype)
    for draw in range(2):  # a second draw goes on from where each generator stood
        states = [g.get_state() for g in gens]
        after: list[torch.Tensor] = []
        with torch.random.fork_rng(devices=[]):
            for m, s, a in zip(mods, states, inputs):
                torch.set_rng_state(s)
                if isinstance(m, NoisyLinear):
                    m.reset_noise()
                case.call(m, a)
                after.append(torch.get_rng_state())
        default_before = torch.get_rng_state()
        grouped_outputs(case, grouped, inputs)
        assert torch.equal(torch.get_rng_state(), default_before), (
            "the grouped layer draws nothing from torch's default generator"
        )
        noise = _noise_of(grouped)
        for r, m in enumerate(mods):
            assert torch.equal(noise[r], _noise_of(m)), f"{name}: run {r}'s noise (draw {draw}) differs from its generator's"
            assert torch.equal(gens[r].get_state(), after[r]), f"{name}: run {r}'s generator drew other amounts than the module"
        for r in range(1, runs):
            assert not torch.equal(noise[r], noise[0]), "the runs' generators differ, so must their noise"


@pytest.mark.parametrize("name", ["sa-half", "hpa", "noisy-factorised"])
def test_deterministic_or_noise_off_draws_nothing_and_uses_the_mean(name: str) -> None:
    case = CASES[name]
    mods, grouped, gens = build(case, 4, torch.float64)
    states = [g.get_state() for g in gens]
    stacked = tuple(torch.stack(t) for t in zip(*run_inputs(case, 4, torch.float64)))
    for m in mods:
        m.noise_enabled = False
    grouped.noise_enabled = False
    got = case.call(grouped, stacked)
    for r, m in enumerate(mods):
        for i, w in enumerate(case.call(m, tuple(t[r] for t in stacked))):
            assert_close(got[i][r], w, f"{name} run {r} output {i}")
    if isinstance(grouped, GroupedStochasticActivation):
        grouped.noise_enabled = True
        deterministic = grouped(stacked[0], deterministic=True)
        torch.testing.assert_close(deterministic, got[0], rtol=0, atol=0)
    assert all(torch.equal(g.get_state(), s) for g, s in zip(gens, states))


def test_replayed_noise_gives_the_same_output() -> None:
    case = CASES["sa-half"]
    _, grouped, _ = build(case, 4, torch.float64)
    h = torch.stack([a[0] for a in run_inputs(case, 4, torch.float64)])
    first = grouped(h)
    assert grouped.last_eps is not None
    assert torch.equal(grouped(h, eps=grouped.last_eps.clone()), first)
    with pytest.raises(ValueError, match=r"eps must have shape \(4, 5, 6\)"):
        grouped(h, eps=torch.zeros(4, 5, 7, dtype=torch.float64))


@pytest.mark.parametrize("name", list(CASES))
def test_slices_are_the_modules_and_write_back(name: str) -> None:
    case = CASES[name]
    mods, grouped, _ = build(case, 4, torch.float32)
    default = torch.get_rng_state()
    for r, m in enumerate(mods):
        piece = grouped.slice(r)
        assert type(piece) is type(m)
        want, got = m.state_dict(), piece.state_dict()
        assert want.keys() == got.keys()
        assert all(torch.equal(want[k], got[k]) and got[k].dtype == want[k].dtype for k in want), (name, r)
    assert torch.equal(torch.get_rng_state(), default), "building slices leaves torch's default generator as it was"
    with torch.no_grad():
        for p in grouped.parameters():
            p.mul_(2.0)
    into = [copy.deepcopy(m) for m in mods]
    assert grouped.to_modules(into) is not None
    for r, m in enumerate(into):
        for k, v in m.state_dict().items():
            assert torch.equal(v, grouped.state_dict()[k][r]), (name, r, k)
    regrouped = (
        case.grouped.from_modules(grouped.to_modules(), generators(4))
        if case.noisy
        else case.grouped.from_modules(grouped.to_modules())
    )
    assert all(torch.equal(a, b) for a, b in zip(regrouped.state_dict().values(), grouped.state_dict().values()))


def test_bad_input_is_named() -> None:
    with pytest.raises(ValueError, match=r"modules must share one configuration: module 1 has \{'in_features': 4"):
        GroupedLinear.from_modules([nn.Linear(3, 2), nn.Linear(4, 2)])
    with pytest.raises(ValueError, match="modules must share shapes, dtypes and devices: weight of module 1"):
        GroupedLinear.from_modules([nn.Linear(3, 2), nn.Linear(3, 2).double()])
    with pytest.raises(ValueError, match="modules must share one configuration"):
        GroupedLinear.from_modules([nn.Linear(3, 2), nn.Linear(3, 2, bias=False)])
    with pytest.raises(ValueError, match="non-empty sequence of Linear"):
        GroupedLinear.from_modules([])
    with pytest.raises(ValueError, match="modules must share one configuration"):
        GroupedStochasticActivation.from_modules(
            [StochasticActivation(4, 4, "half"), StochasticActivation(4, 4, "full")], generators(2)
        )
    with pytest.raises(ValueError, match=r"generators must be a sequence of 2 torch\.Generator"):
        GroupedNoisyLinear.from_modules([NoisyLinear(3, 2), NoisyLinear(3, 2)], generators(3))
    quiet = NoisyLinear(3, 2)
    quiet.noise_enabled = False
    with pytest.raises(ValueError, match="modules must share noise_enabled"):
        GroupedNoisyLinear.from_modules([NoisyLinear(3, 2), quiet], generators(2))
    g = torch.Generator()
    with pytest.raises(ValueError, match="generators must be distinct"):
        GroupedNoisyLinear.from_modules([NoisyLinear(3, 2), NoisyLinear(3, 2)], [g, g])
    with pytest.raises(ValueError, match="groups=1"):
        GroupedConv2d.from_modules([nn.Conv2d(4, 4, 3, groups=2)])
    lin = GroupedLinear.from_modules([nn.Linear(3, 2), nn.Linear(3, 2)])
    with pytest.raises(ValueError, match=r"x must have the run axis first, shape \(2, ...\)"):
        lin(torch.zeros(3, 5, 3))
    with pytest.raises(ValueError, match=r"r \(the run\) must be an int in \[0, 1\]"):
        lin.slice(2)
    with pytest.raises(ValueError, match="into must be 2 Linear modules"):
        lin.to_modules([nn.Linear(3, 2)])
    with pytest.raises(ValueError, match="parameters must be stacked over the runs"):
        GroupedAdam([torch.zeros(3, 2, requires_grad=True)], runs=2)
    with pytest.raises(ValueError, match="max_grad_norm must be None"):
        GroupedRMSprop(lin.parameters(), runs=2, max_grad_norm=-1.0)
    with pytest.raises(ValueError, match="runs must be an int >= 1"):
        clip_grad_norm_per_run_(lin.parameters(), 1.0, runs=0)


# --- the optimizers ------------------------------------------------------------------------------

SHAPES = [(16, 4, 3, 3), (16,), (128, 1024), (3, 128), (7,)]
"""MinAtar's Q-network (conv, its bias, the 128 layer, a head) and a short tail."""
OPTIMIZERS: dict[str, tuple[Any, Any, dict[str, Any]]] = {
    "adam": (GroupedAdam, torch.optim.Adam, dict(lr=1e-2, eps=1e-3)),
    "rmsprop-dqn": (GroupedRMSprop, RMSprop, dict(DQN_RMSPROP, lr=1e-2)),
}


def stacked_and_separate(
    runs: int, dtype: torch.dtype, shapes: list[tuple[int, ...]] = SHAPES
) -> tuple[list[nn.Parameter], list[list[nn.Parameter]]]:
    g = torch.Generator().manual_seed(1)
    stacked = [nn.Parameter(torch.randn((runs, *s), generator=g, dtype=dtype)) for s in shapes]
    return stacked, [[nn.Parameter(p.detach()[r].clone()) for p in stacked] for r in range(runs)]


def set_grads(stacked: list[nn.Parameter], separate: list[list[nn.Parameter]], g: torch.Generator, scale: list[float]) -> None:
    """The same gradients on both, run ``r``'s scaled by ``scale[r]``."""
    runs = len(separate)
    s = torch.tensor(scale, dtype=stacked[0].dtype)
    for i, p in enumerate(stacked):
        p.grad = torch.randn(p.shape, generator=g, dtype=p.dtype) * s.view(runs, *([1] * (p.dim() - 1)))
        for r in range(runs):
            separate[r][i].grad = p.grad[r].clone()


@pytest.mark.parametrize("dtype", DTYPES, ids=str)
@pytest.mark.parametrize("runs", RUNS)
@pytest.mark.parametrize("name", list(OPTIMIZERS))
def test_grouped_optimizer_alone_steps_as_r_optimizers_bit_for_bit(name: str, runs: int, dtype: torch.dtype) -> None:
    grouped_cls, cls, kw = OPTIMIZERS[name]
    stacked, separate = stacked_and_separate(runs, dtype)
    opt = grouped_cls(stacked, runs=runs, **kw)
    opts = [cls(ps, **kw) for ps in separate]
    g = torch.Generator().manual_seed(2)
    for _ in range(10):
        set_grads(stacked, separate, g, [1.0] * runs)
        opt.step()
        for o in opts:
            o.step()
    for r in range(runs):
        for i, p in enumerate(stacked):
            assert torch.equal(p.detach()[r], separate[r][i].detach()), f"{name} run {r} parameter {i}"


@pytest.mark.parametrize("dtype", DTYPES, ids=str)
@pytest.mark.parametrize("name", list(OPTIMIZERS))
def test_per_run_clipping_is_each_runs_own_clip_grad_norm(name: str, dtype: torch.dtype) -> None:
    """Runs whose gradients are 1000 times apart: runs 1 and 3 clip, 0 and 2 do not, each by its
    own norm; bit for bit the separate optimizers after ``clip_grad_norm_`` each."""
    grouped_cls, cls, kw = OPTIMIZERS[name]
    runs, max_norm = 4, 40.0
    stacked, separate = stacked_and_separate(runs, dtype)
    opt = grouped_cls(stacked, runs=runs, max_grad_norm=max_norm, **kw)
    opts = [cls(ps, **kw) for ps in separate]
    g = torch.Generator().manual_seed(2)
    scale = [1e-3, 1.0, 2e-3, 3.0]  # total norms about 0.4, 360, 0.7, 1000
    for _ in range(5):
        set_grads(stacked, separate, g, scale)
        opt.step()
        norms = [torch.nn.utils.clip_grad_norm_(ps, max_norm) for ps in separate]
        for o in opts:
            o.step()
        assert opt.last_grad_norms is not None
        assert torch.equal(opt.last_grad_norms, torch.stack(norms)), "each run's norm is its own, as clip_grad_norm_ takes it"
        assert (opt.last_grad_norms > max_norm).tolist() == [False, True, False, True]
    for r in range(runs):
        for i, p in enumerate(stacked):
            assert torch.equal(p.detach()[r], separate[r][i].detach()), f"{name} run {r} parameter {i}"


def test_run_state_dict_loads_into_the_runs_own_optimizer() -> None:
    runs = 3
    stacked, separate = stacked_and_separate(runs, torch.float64)
    opt = GroupedRMSprop(stacked, runs=runs, **DQN_RMSPROP)
    g = torch.Generator().manual_seed(2)
    for _ in range(3):
        set_grads(stacked, separate, g, [1.0] * runs)
        opt.step()
    resumed = []
    for r in range(runs):
        params = [nn.Parameter(p.detach()[r].clone()) for p in stacked]
        o = RMSprop(params, **DQN_RMSPROP)
        o.load_state_dict(opt.run_state_dict(r))
        resumed.append((params, o))
    set_grads(stacked, [ps for ps, _ in resumed], g, [1.0] * runs)
    opt.step()
    for r, (params, o) in enumerate(resumed):
        o.step()
        assert all(torch.equal(p.detach()[r], q.detach()) for p, q in zip(stacked, params)), f"run {r}"


# --- end to end: R MinAtar Q-networks ------------------------------------------------------------


class QNet(nn.Module):
    """MinAtar's Q-network: saac's MinAtar trunk (conv 16 3x3 + ReLU + flatten + 128 + ReLU) and
    the head."""

    def __init__(self) -> None:
        super().__init__()
        self.trunk = MinAtarTrunk(MINATAR)
        self.head = nn.Linear(128, 3)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(self.trunk.linear(self.trunk.cnn(obs)))  # the trunk's forward casts to float32


def hidden_of(net: QNet) -> nn.Linear:
    return cast(nn.Linear, net.trunk.linear[0])


class GroupedQNet(nn.Module):
    """``R`` :class:`QNet` as one, from grouped layers."""

    def __init__(self, nets: list[QNet]) -> None:
        super().__init__()
        self.conv = GroupedConv2d.from_modules([cast(nn.Conv2d, n.trunk.cnn[0]) for n in nets])
        self.hidden = GroupedLinear.from_modules([hidden_of(n) for n in nets])
        self.head = GroupedLinear.from_modules([n.head for n in nets])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.head(F.relu(self.hidden(F.relu(self.conv(obs)).flatten(2))))


def dqn_loss(q: torch.Tensor, q_next: torch.Tensor, batch: dict[str, torch.Tensor]) -> torch.Tensor:
    """Each run's Huber TD loss, its mean over its batch (the last two axes are batch and action)."""
    target = batch["reward"] + 0.99 * (1.0 - batch["done"]) * q_next.max(-1).values
    chosen = q.gather(-1, batch["action"].unsqueeze(-1)).squeeze(-1)
    return F.smooth_l1_loss(chosen, target, reduction="none").mean(-1)


@pytest.mark.parametrize("dtype", DTYPES, ids=str)
def test_r_minatar_q_networks_trained_grouped_follow_the_r_trained_alone(dtype: torch.dtype) -> None:
    """20 DQN updates (batch 32, online and target forward, Huber loss, centered RMSprop) on fixed
    random batches: each run's loss is its own mean, summed over the runs, so no run's gradient
    is scaled by R. float64 to 1e-10, float32 to 1e-5: 20 steps carry the GEMMs' rounding."""
    runs, updates = 4, 20
    nets = []
    for r in range(runs):
        torch.manual_seed(r)
        nets.append(QNet().to(dtype))
    targets = [copy.deepcopy(n) for n in nets]
    grouped, grouped_target = GroupedQNet(nets), GroupedQNet(targets)
    opt = GroupedRMSprop(grouped.parameters(), runs=runs, **DQN_RMSPROP)
    opts = [RMSprop(n.parameters(), **DQN_RMSPROP) for n in nets]
    g = torch.Generator().manual_seed(5)
    for _ in range(updates):
        batch = {
            "obs": (torch.rand((runs, 32, 4, 10, 10), generator=g) < 0.1).to(dtype),
            "next_obs": (torch.rand((runs, 32, 4, 10, 10), generator=g) < 0.1).to(dtype),
            "action": torch.randint(0, 3, (runs, 32), generator=g),
            "reward": (torch.rand((runs, 32), generator=g) < 0.2).to(dtype),
            "done": (torch.rand((runs, 32), generator=g) < 0.05).to(dtype),
        }
        with torch.no_grad():
            q_next = grouped_target(batch["next_obs"])
        opt.zero_grad()
        dqn_loss(grouped(batch["obs"]), q_next, batch).sum().backward()
        opt.step()
        for r in range(runs):
            one = {k: v[r] for k, v in batch.items()}
            with torch.no_grad():
                q_next_r = targets[r](one["next_obs"])
            opts[r].zero_grad()
            dqn_loss(nets[r](one["obs"]), q_next_r, one).backward()
            opts[r].step()
    rtol, atol = (1e-10, 1e-12) if dtype == torch.float64 else (1e-5, 1e-6)
    moved = 0.0
    for r, piece in enumerate(grouped.conv.to_modules()):
        torch.testing.assert_close(piece.weight, cast(nn.Conv2d, nets[r].trunk.cnn[0]).weight, rtol=rtol, atol=atol)
    for r in range(runs):
        for mine, theirs, start in (
            (grouped.hidden.slice(r), hidden_of(nets[r]), hidden_of(targets[r])),
            (grouped.head.slice(r), nets[r].head, targets[r].head),
        ):
            torch.testing.assert_close(mine.weight, theirs.weight, rtol=rtol, atol=atol, msg=f"run {r}: weight")
            torch.testing.assert_close(mine.bias, theirs.bias, rtol=rtol, atol=atol, msg=f"run {r}: bias")
            moved = max(moved, (theirs.weight - start.weight).abs().max().item())
    assert moved > 1e-3, "the updates moved the weights"
