"""Grouped layers: ``R`` independent networks of one architecture as one network, so that the
batch widens across runs (``R`` runs of batch 32 are one batched GEMM of ``R`` x 32 rows, one
grouped convolution) while each run keeps its own parameters, noise and algorithm.

Every grouped module holds ``R`` parameter sets stacked on a leading run axis, under the names
its ungrouped twin gives them (``weight`` ``(R, out, in)`` for ``nn.Linear``'s ``(out, in)``), and
takes and returns tensors with that leading run axis: run ``r``'s slice of the output is what run
``r``'s ungrouped module computes from run ``r``'s slice of the input, and nothing else reaches
it. The equality each keeps:

* :class:`GroupedLinear` (``nn.Linear``): ``baddbmm`` over the stacked weights, whose backward
  gives the weights' gradient in their own layout (autograd's would be copied into it). The
  forward, and the gradients of the weights, the bias and the input, equal ``R`` ``nn.Linear``
  calls to float rounding (a batched GEMM may sum a dot product in another order than ``mm``;
  float64 agrees to 1e-12).
* :class:`GroupedConv2d` (``nn.Conv2d``, MinAtar's 16-filter 3x3 convolution and any other with
  ``groups=1``): each run's own ``conv2d`` on its slice, the outputs stacked: the ungrouped
  convolution's values bit for bit (one ``conv2d`` with ``groups=R`` over the runs stacked on the
  channels took about twice as long on MinAtar's frames, ``benchmarks/grouped_update.py``'s shapes).
* :class:`GroupedLSTMCell` (``nn.LSTMCell``): torch's cell (gates ``i, f, g, o``) on grouped
  GEMMs; equal to float rounding.
* :class:`GroupedStochasticActivation` (:class:`saac.nn.StochasticActivation`, SA / FSA and the
  deterministic twin), :class:`GroupedNoisyLinear` (:class:`saac.nn.NoisyLinear`, factorised and
  independent noise) and :class:`GroupedHierarchicalPriorActivation`
  (:class:`saac.nn.HierarchicalPriorActivation`): the same maths, with run ``r``'s noise drawn
  from run ``r``'s own ``torch.Generator`` (``generators[r]``) in the order and shapes the
  ungrouped module draws it from torch's default generator, so the noise is bit for bit what
  the ungrouped module draws after ``torch.set_rng_state(generators[r].get_state())``, and the
  generator ends in the state the default one would. The layers of one run's network share that
  run's generator, as the ungrouped layers share the default one.

Building and writing back: ``GroupedX.from_modules([m_0, ..., m_{R-1}])`` stacks ``R`` ungrouped
modules of one configuration (copies: the grouped module owns its parameters);
``grouped.slice(r)`` is a fresh ungrouped module holding run ``r``'s parameters, buffers and noise
switch (its ``state_dict`` is the one today's checkpoints hold), and ``grouped.to_modules(into)``
writes every run's slice into ``R`` existing modules (or returns ``R`` new ones). Building a slice
leaves torch's default generator as it was.

A loss over runs should be each run's own loss (its mean over its batch), summed over runs: then
each run's gradient is the one its own loss gives, unscaled by ``R``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Generic, TypeVar

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from saac import validation
from saac.nn.units import HierarchicalPriorActivation, NoisyLinear, StochasticActivation

M = TypeVar("M", bound=nn.Module)


class _GroupedLinearFunction(torch.autograd.Function):
    """``baddbmm(b, x, W^T)`` whose backward gives ``dW = bmm(g^T, x)`` in ``W``'s own
    ``(R, out, in)`` layout: autograd's ``baddbmm`` backward gives the transposed ``(R, in, out)``
    product, which the gradient accumulation then copies into ``W``'s layout (a copy of every
    weight per backward, about as long as the GEMM itself on MinAtar's 1024 x 128 layer)."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
        ctx.save_for_backward(x, weight)
        ctx.has_bias = bias is not None
        wt = weight.transpose(1, 2)
        return torch.bmm(x, wt) if bias is None else torch.baddbmm(bias.unsqueeze(1), x, wt)

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor | None, torch.Tensor | None]:
        x, weight = ctx.saved_tensors
        need_x, need_w, need_b = ctx.needs_input_grad
        gx = torch.bmm(grad, weight) if need_x else None
        gw = torch.bmm(grad.transpose(1, 2), x) if need_w else None
        gb = grad.sum(1) if ctx.has_bias and need_b else None
        return gx, gw, gb


def grouped_linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
    """``x @ weight[r].T + bias[r]`` for every run ``r``: ``x`` ``(R, *, in)``, ``weight``
    ``(R, out, in)``, ``bias`` ``(R, out)`` or None; output ``(R, *, out)``. Its backward gives
    the weight's gradient in the weight's layout (no copy)."""
    runs, lead = x.shape[0], x.shape[1:-1]
    x3 = x.reshape(runs, -1, x.shape[-1])
    y = _GroupedLinearFunction.apply(x3, weight, bias)
    return y.reshape(runs, *lead, weight.shape[1])


def check_generators(generators: Sequence[torch.Generator], runs: int) -> list[torch.Generator]:
    """``generators`` as a list of ``runs`` distinct ``torch.Generator`` objects, else a ValueError."""
    gens = list(generators) if isinstance(generators, Sequence) else None
    if gens is None or len(gens) != runs or not all(isinstance(g, torch.Generator) for g in gens):
        got = f"{len(gens)} item(s)" if gens is not None else repr(type(generators).__name__)
        raise ValueError(f"generators must be a sequence of {runs} torch.Generator objects (one per run), got {got}")
    if len({id(g) for g in gens}) != runs:
        raise ValueError("generators must be distinct torch.Generator objects, one per run (a shared one mixes the runs' noise)")
    return gens


def _check_runs(name: str, t: torch.Tensor, runs: int, min_dim: int = 2) -> None:
    if t.dim() < min_dim or t.shape[0] != runs:
        raise ValueError(f"{name} must have the run axis first, shape ({runs}, ...) with >= {min_dim} dims, got {tuple(t.shape)}")


def _activate(v: torch.Tensor, activation: str) -> torch.Tensor:
    """The non-linearities of :data:`saac.nn.ACTIVATIONS`, as the Rust core applies them."""
    if activation == "leaky_relu":
        return F.leaky_relu(v)
    if activation == "relu":
        return F.relu(v)
    if activation == "tanh":
        return torch.tanh(v)
    if activation == "crelu":
        return torch.cat([F.relu(v), F.relu(-v)], -1)
    return v


def _signed_sqrt(e: torch.Tensor) -> torch.Tensor:
    """``sgn(e) sqrt|e|`` with the correctly rounded square root (numpy's, as the Rust core's; on
    the CPU), so that factorised NoisyNet noise is the core's bit for bit."""
    if e.device.type == "cpu" and e.dtype in (torch.float32, torch.float64):
        a = e.numpy()
        return torch.from_numpy(np.copysign(np.sqrt(np.abs(a)), a))
    return e.sign() * e.abs().sqrt()


class _Grouped(nn.Module, Generic[M]):
    """What every grouped module shares: the run count, ``slice`` and ``to_modules``."""

    runs: int

    def __init__(self, modules: Sequence[M], kind: type[M]) -> None:
        super().__init__()
        mods = list(modules)
        if not mods or not all(isinstance(m, kind) for m in mods):
            raise ValueError(
                f"modules must be a non-empty sequence of {kind.__name__} modules, got {[type(m).__name__ for m in mods]}"
            )
        self.runs = len(mods)
        self._kind = kind
        config = self._config(mods[0])
        for i, m in enumerate(mods[1:], 1):
            if self._config(m) != config:
                raise ValueError(f"modules must share one configuration: module {i} has {self._config(m)}, module 0 {config}")
        states = [m.state_dict() for m in mods]
        for name, ref in states[0].items():
            for i, s in enumerate(states[1:], 1):
                t = s[name]
                if t.shape != ref.shape or t.dtype != ref.dtype or t.device != ref.device:
                    raise ValueError(
                        f"modules must share shapes, dtypes and devices: {name} of module {i} is {tuple(t.shape)} {t.dtype} "
                        f"on {t.device}, of module 0 {tuple(ref.shape)} {ref.dtype} on {ref.device}"
                    )
        if len({getattr(m, "noise_enabled", True) for m in mods}) > 1:
            raise ValueError("modules must share noise_enabled (all True or all False): the group has one noise switch")
        self._template_config = config
        self._blank = self._blank_factory(mods[0])

    def _config(self, module: M) -> Any:
        """The settings two modules must share to be grouped (shapes are checked apart)."""
        raise NotImplementedError

    def _blank_factory(self, module: M) -> Callable[[], M]:
        """A maker of fresh ungrouped modules of ``module``'s configuration."""
        raise NotImplementedError

    def _stack_from(self, modules: Sequence[M], names: Sequence[str], parameters: bool = True) -> None:
        """Registers each of ``names`` (a parameter or buffer of the modules, dotted names not
        allowed) as the stack of the modules' tensors."""
        for name in names:
            tensors = [getattr(m, name) for m in modules]
            if tensors[0] is None:
                setattr(self, name, None) if parameters else self.register_buffer(name, None)
                continue
            stacked = torch.stack([t.detach() for t in tensors]).clone()
            if parameters:
                setattr(self, name, nn.Parameter(stacked, requires_grad=tensors[0].requires_grad))
            else:
                self.register_buffer(name, stacked)

    def _check_run(self, r: int) -> int:
        return validation.integer("r (the run)", r, low=0, high=self.runs - 1)

    @torch.no_grad()
    def slice(self, r: int) -> M:
        """A fresh ungrouped module holding run ``r``'s parameters and buffers (copies)."""
        r = self._check_run(r)
        with torch.random.fork_rng(devices=[]):  # its own init draws leave the default generator as it was
            module = self._blank()
        self._write(r, module)
        return module

    @torch.no_grad()
    def to_modules(self, into: Sequence[M] | None = None) -> list[M]:
        """Every run's slice: written into the ``R`` modules ``into`` (of this configuration), or
        ``R`` new modules; returns them."""
        if into is None:
            return [self.slice(r) for r in range(self.runs)]
        mods = list(into)
        if len(mods) != self.runs or not all(isinstance(m, self._kind) for m in mods):
            raise ValueError(f"into must be {self.runs} {self._kind.__name__} modules (one per run), got {len(mods)}")
        for r, m in enumerate(mods):
            if self._config(m) != self._template_config:
                raise ValueError(f"into[{r}] has configuration {self._config(m)}, the group {self._template_config}")
            self._write(r, m)
        return mods

    def _write(self, r: int, module: M) -> None:
        state = {k: v[r] for k, v in self.state_dict().items()}
        module.load_state_dict(state)
        if hasattr(self, "noise_enabled"):
            module.noise_enabled = self.noise_enabled

    def extra_repr(self) -> str:
        return f"runs={self.runs}, {self._template_config}"


class GroupedLinear(_Grouped[nn.Linear]):
    """``R`` ``nn.Linear`` layers as one: ``weight`` ``(R, out, in)``, ``bias`` ``(R, out)`` (or
    None); ``forward(x)`` maps ``(R, *, in)`` to ``(R, *, out)`` by ``baddbmm``."""

    weight: nn.Parameter
    bias: nn.Parameter | None

    def __init__(self, modules: Sequence[nn.Linear]) -> None:
        super().__init__(modules, nn.Linear)
        self.in_features, self.out_features = modules[0].in_features, modules[0].out_features
        self._stack_from(modules, ["weight", "bias"])

    @classmethod
    def from_modules(cls, modules: Sequence[nn.Linear]) -> GroupedLinear:
        """The group of ``modules`` (copies of their parameters)."""
        return cls(modules)

    def _config(self, module: nn.Linear) -> Any:
        return {"in_features": module.in_features, "out_features": module.out_features, "bias": module.bias is not None}

    def _blank_factory(self, module: nn.Linear) -> Callable[[], nn.Linear]:
        i, o, b = module.in_features, module.out_features, module.bias is not None
        dtype, device = module.weight.dtype, module.weight.device
        return lambda: nn.Linear(i, o, bias=b, dtype=dtype, device=device)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        _check_runs("x", x, self.runs)
        return grouped_linear(x, self.weight, self.bias)


class GroupedConv2d(_Grouped[nn.Conv2d]):
    """``R`` ``nn.Conv2d`` layers (``groups=1``, zero padding; MinAtar's 16-filter 3x3 one) as one
    module: ``weight`` ``(R, out, in, kh, kw)``, ``bias`` ``(R, out)``; ``forward(x)`` maps
    ``(R, B, C, H, W)`` to ``(R, B, out, H', W')``, each run's slice by its own ``conv2d`` (on
    the CPU faster than one ``conv2d`` with ``groups=R``: oneDNN's grouped kernel took about twice
    as long as ``R`` plain ones on MinAtar's 10 x 10 frames at batch 1 to 32)."""

    weight: nn.Parameter
    bias: nn.Parameter | None

    def __init__(self, modules: Sequence[nn.Conv2d]) -> None:
        super().__init__(modules, nn.Conv2d)
        m = modules[0]
        if m.groups != 1 or m.padding_mode != "zeros" or isinstance(m.padding, str):
            raise ValueError(
                f"modules must be convolutions with groups=1, padding_mode='zeros' and numeric padding, got "
                f"groups={m.groups}, padding_mode={m.padding_mode!r}, padding={m.padding!r}"
            )
        self.stride, self.padding, self.dilation = m.stride, m.padding, m.dilation
        self.in_channels, self.out_channels = m.in_channels, m.out_channels
        self._stack_from(modules, ["weight", "bias"])

    @classmethod
    def from_modules(cls, modules: Sequence[nn.Conv2d]) -> GroupedConv2d:
        """The group of ``modules`` (copies of their parameters)."""
        return cls(modules)

    def _config(self, module: nn.Conv2d) -> Any:
        return {
            "in_channels": module.in_channels, "out_channels": module.out_channels, "kernel_size": module.kernel_size,
            "stride": module.stride, "padding": module.padding, "dilation": module.dilation, "groups": module.groups,
            "bias": module.bias is not None, "padding_mode": module.padding_mode,
        }  # fmt: skip

    def _blank_factory(self, module: nn.Conv2d) -> Callable[[], nn.Conv2d]:
        m = module
        kw = dict(stride=m.stride, padding=m.padding, dilation=m.dilation, bias=m.bias is not None)
        dtype, device = m.weight.dtype, m.weight.device
        return lambda: nn.Conv2d(m.in_channels, m.out_channels, m.kernel_size, **kw, dtype=dtype, device=device)  # type: ignore[arg-type]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        _check_runs("x", x, self.runs, min_dim=5)
        if x.shape[2] != self.in_channels:
            raise ValueError(f"x must have {self.in_channels} channels (shape (R, B, C, H, W)), got {tuple(x.shape)}")
        biases = [None] * self.runs if self.bias is None else self.bias.unbind(0)
        runs = zip(x.unbind(0), self.weight.unbind(0), biases)
        return torch.stack([F.conv2d(xr, w, b, self.stride, self.padding, self.dilation) for xr, w, b in runs])


class GroupedLSTMCell(_Grouped[nn.LSTMCell]):
    """``R`` ``nn.LSTMCell`` cells as one: ``weight_ih`` ``(R, 4H, in)``, ``weight_hh``
    ``(R, 4H, H)``, ``bias_ih`` and ``bias_hh`` ``(R, 4H)``; ``forward(x, hx=None)`` with ``x``
    ``(R, B, in)`` and ``hx = (h, c)``, each ``(R, B, H)`` (zeros when None), returns the next
    ``(h, c)`` by torch's cell: gates ``i, f, g, o``, ``c' = f c + i g``, ``h' = o tanh(c')``."""

    weight_ih: nn.Parameter
    weight_hh: nn.Parameter
    bias_ih: nn.Parameter | None
    bias_hh: nn.Parameter | None

    def __init__(self, modules: Sequence[nn.LSTMCell]) -> None:
        super().__init__(modules, nn.LSTMCell)
        self.input_size, self.hidden_size = modules[0].input_size, modules[0].hidden_size
        self._stack_from(modules, ["weight_ih", "weight_hh", "bias_ih", "bias_hh"])

    @classmethod
    def from_modules(cls, modules: Sequence[nn.LSTMCell]) -> GroupedLSTMCell:
        """The group of ``modules`` (copies of their parameters)."""
        return cls(modules)

    def _config(self, module: nn.LSTMCell) -> Any:
        return {"input_size": module.input_size, "hidden_size": module.hidden_size, "bias": module.bias}

    def _blank_factory(self, module: nn.LSTMCell) -> Callable[[], nn.LSTMCell]:
        i, h, b = module.input_size, module.hidden_size, module.bias
        dtype, device = module.weight_ih.dtype, module.weight_ih.device
        return lambda: nn.LSTMCell(i, h, bias=b, dtype=dtype, device=device)

    def forward(self, x: torch.Tensor, hx: tuple[torch.Tensor, torch.Tensor] | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        _check_runs("x", x, self.runs, min_dim=3)
        if hx is None:
            zeros = x.new_zeros(self.runs, x.shape[1], self.hidden_size)
            hx = (zeros, zeros)
        h, c = hx
        _check_runs("hx[0] (h)", h, self.runs, min_dim=3)
        _check_runs("hx[1] (c)", c, self.runs, min_dim=3)
        gates = grouped_linear(x, self.weight_ih, self.bias_ih) + grouped_linear(h, self.weight_hh, self.bias_hh)
        i, f, g, o = gates.chunk(4, -1)
        c_next = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
        return torch.sigmoid(o) * torch.tanh(c_next), c_next


class GroupedStochasticActivation(_Grouped[StochasticActivation]):
    """``R`` SA layers (:class:`saac.nn.StochasticActivation`: SA3C's ``"half"``, FSA3C's
    ``"full"``, the deterministic ``"none"``) as one, run ``r`` drawing its noise from
    ``generators[r]``.

    ``linear`` is a :class:`GroupedLinear` (``W_x`` over ``W_mu``, as the ungrouped layer's);
    ``forward(h, eps=None, n_samples=None, deterministic=False)`` takes ``h`` ``(R, B, in)`` and
    returns ``(R, B, out)`` (``(R, n, B, out)`` with ``n_samples``); ``eps`` ``(R, ...)`` replays
    each run's noise; ``last_eps`` is the noise used, stacked (None when none was).
    """

    def __init__(self, modules: Sequence[StochasticActivation], generators: Sequence[torch.Generator]) -> None:
        super().__init__(modules, StochasticActivation)
        m = modules[0]
        self.generators = check_generators(generators, self.runs)
        self.stochastic, self.sigma, self.activation = m.stochastic, m.sigma, m.activation
        self.z_features, self.x_features, self.out_features = m.z_features, m.x_features, m.out_features
        self.linear = GroupedLinear([mod.linear for mod in modules])
        self.noise_enabled = bool(m.noise_enabled)
        self.last_eps: torch.Tensor | None = None

    @classmethod
    def from_modules(
        cls, modules: Sequence[StochasticActivation], generators: Sequence[torch.Generator]
    ) -> GroupedStochasticActivation:
        """The group of ``modules`` (copies of their parameters); ``generators``: one per run."""
        return cls(modules, generators)

    def _config(self, module: StochasticActivation) -> Any:
        return {"stochastic": module.stochastic, "sigma": module.sigma, "activation": module.activation}

    def _blank_factory(self, module: StochasticActivation) -> Callable[[], StochasticActivation]:
        i, o = module.linear.in_features, module.linear.out_features
        mode, sigma, act = module.stochastic, module.sigma, module.activation
        dtype, device = module.linear.weight.dtype, module.linear.weight.device
        return lambda: StochasticActivation(i, o, mode, sigma=sigma, activation=act).to(dtype=dtype, device=device)

    @property
    def noise_features(self) -> int:
        """Width of one noise sample of one run (``z`` for SA, ``cat[x, z]`` for FSA, 0 for none)."""
        return {"half": self.z_features, "full": self.x_features + self.z_features, "none": 0}[self.stochastic]

    def forward(
        self, h: torch.Tensor, eps: torch.Tensor | None = None, n_samples: int | None = None, deterministic: bool = False
    ) -> torch.Tensor:
        validation.optional_integer("n_samples", n_samples, low=1)
        _check_runs("h", h, self.runs)
        mode = self.stochastic
        if deterministic or not self.noise_enabled:
            mode, eps = "none", None
        pre = self.linear(h)
        if n_samples is not None:
            pre = pre.unsqueeze(1).repeat(1, n_samples, *([1] * (pre.dim() - 1)))
        if mode == "none":
            if eps is not None:
                raise ValueError("eps must be None for stochastic='none' (the layer takes no noise)")
            self.last_eps = None
            return _activate(pre, self.activation)
        width = self.noise_features
        shape = (*pre.shape[1:-1], width)
        if eps is None:
            eps = torch.stack([torch.randn(shape, generator=g, dtype=pre.dtype, device=pre.device) for g in self.generators])
        elif tuple(eps.shape) != (self.runs, *shape):
            raise ValueError(f"eps must have shape {(self.runs, *shape)} (runs first), got {tuple(eps.shape)}")
        self.last_eps = eps
        if mode == "half":
            x, mu = pre.split([self.x_features, self.z_features], -1)
            pre = torch.cat([x, mu + eps * self.sigma], -1)
        else:
            pre = pre + eps * self.sigma
        return _activate(pre, self.activation)


class GroupedNoisyLinear(_Grouped[NoisyLinear]):
    """``R`` NoisyNet layers (:class:`saac.nn.NoisyLinear`, factorised or independent noise) as
    one: ``mu_w``, ``sigma_w`` ``(R, out, in)``, ``mu_b``, ``sigma_b`` ``(R, out)``, the noise
    buffers ``eps_w``, ``eps_b`` likewise. ``reset_noise()`` draws run ``r``'s noise from
    ``generators[r]`` as the ungrouped layer draws it (factorised: ``e_in`` then ``e_out``,
    ``f(e) = sgn(e) sqrt|e|``; independent: ``eps_w`` then ``eps_b``); building the group keeps
    the modules' current noise. ``forward(x)``: ``(R, *, in)`` to ``(R, *, out)``."""

    mu_w: nn.Parameter
    mu_b: nn.Parameter
    sigma_w: nn.Parameter
    sigma_b: nn.Parameter
    eps_w: torch.Tensor
    eps_b: torch.Tensor

    def __init__(self, modules: Sequence[NoisyLinear], generators: Sequence[torch.Generator]) -> None:
        super().__init__(modules, NoisyLinear)
        m = modules[0]
        self.generators = check_generators(generators, self.runs)
        self.in_features, self.out_features, self.factorised = m.in_features, m.out_features, m.factorised
        self._stack_from(modules, ["mu_w", "mu_b", "sigma_w", "sigma_b"])
        self._stack_from(modules, ["eps_w", "eps_b"], parameters=False)
        self.noise_enabled = bool(m.noise_enabled)

    @classmethod
    def from_modules(cls, modules: Sequence[NoisyLinear], generators: Sequence[torch.Generator]) -> GroupedNoisyLinear:
        """The group of ``modules`` (copies of their parameters and noise); ``generators``: one per run."""
        return cls(modules, generators)

    def _config(self, module: NoisyLinear) -> Any:
        return {"in_features": module.in_features, "out_features": module.out_features, "factorised": module.factorised}

    def _blank_factory(self, module: NoisyLinear) -> Callable[[], NoisyLinear]:
        i, o, fac = module.in_features, module.out_features, module.factorised
        dtype, device = module.mu_w.dtype, module.mu_w.device
        return lambda: NoisyLinear(i, o, factorised=fac).to(dtype=dtype, device=device)

    @torch.no_grad()
    def reset_noise(self, runs: Sequence[int] | None = None) -> None:
        """Draw new weight noise for every run (or for the runs ``runs``) from its own generator."""
        dtype, device = self.eps_w.dtype, self.eps_w.device
        for r in range(self.runs) if runs is None else runs:
            g = self.generators[r]
            if self.factorised:
                e_in = _signed_sqrt(torch.randn(self.in_features, generator=g, dtype=dtype, device=device))
                e_out = _signed_sqrt(torch.randn(self.out_features, generator=g, dtype=dtype, device=device))
                torch.outer(e_out, e_in, out=self.eps_w[r])
                self.eps_b[r].copy_(e_out)
            else:
                self.eps_w[r].normal_(0.0, 1.0, generator=g)
                self.eps_b[r].normal_(0.0, 1.0, generator=g)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        _check_runs("x", x, self.runs)
        if not self.noise_enabled:
            return grouped_linear(x, self.mu_w, self.mu_b)
        # a product then a sum, as the core's noisy_linear (no fused multiply-add)
        w = self.mu_w + self.sigma_w * self.eps_w
        b = self.mu_b + self.sigma_b * self.eps_b
        return grouped_linear(x, w, b)


class GroupedHierarchicalPriorActivation(_Grouped[HierarchicalPriorActivation]):
    """``R`` HPA3C layers (:class:`saac.nn.HierarchicalPriorActivation`) as one, run ``r``
    drawing its noise from ``generators[r]``; ``x``, ``mu``, ``logvar`` and ``prior`` are
    :class:`GroupedLinear` layers.

    ``forward(h, z_prev, eps=None, deterministic=False) -> (act(cat[x, z]), z, kl)`` with ``h``
    ``(R, B, in)``, ``z_prev`` ``(R, B, z)``: outputs ``(R, B, out)``, ``(R, B, z)``, ``(R, B)``,
    each run's the ungrouped layer's maths term for term (the core's order of operations).
    """

    x: GroupedLinear
    mu: GroupedLinear
    logvar: GroupedLinear
    prior: GroupedLinear

    def __init__(self, modules: Sequence[HierarchicalPriorActivation], generators: Sequence[torch.Generator]) -> None:
        super().__init__(modules, HierarchicalPriorActivation)
        m = modules[0]
        self.generators = check_generators(generators, self.runs)
        self.activation, self.prior_logvar, self.logvar_range = m.activation, m.prior_logvar, m.logvar_range
        self.crelu_prior, self.z_features, self.out_features = m.crelu_prior, m.z_features, m.out_features
        for name in ("x", "mu", "logvar", "prior"):
            setattr(self, name, GroupedLinear([getattr(mod, name) for mod in modules]))
        self.noise_enabled = bool(m.noise_enabled)
        self.last_eps: torch.Tensor | None = None

    @classmethod
    def from_modules(
        cls, modules: Sequence[HierarchicalPriorActivation], generators: Sequence[torch.Generator]
    ) -> GroupedHierarchicalPriorActivation:
        """The group of ``modules`` (copies of their parameters); ``generators``: one per run."""
        return cls(modules, generators)

    def _config(self, module: HierarchicalPriorActivation) -> Any:
        return {
            "activation": module.activation, "prior_logvar": module.prior_logvar,
            "logvar_range": module.logvar_range, "crelu_prior": module.crelu_prior,
        }  # fmt: skip

    def _blank_factory(self, module: HierarchicalPriorActivation) -> Callable[[], HierarchicalPriorActivation]:
        m = module
        i, o = m.x.in_features, m.x.out_features + m.mu.out_features
        sigma = math.exp(m.prior_logvar / 2.0)
        kw = dict(sigma=sigma, logvar_range=m.logvar_range, crelu_prior=m.crelu_prior, activation=m.activation)
        dtype, device = m.x.weight.dtype, m.x.weight.device

        def blank() -> HierarchicalPriorActivation:
            fresh = HierarchicalPriorActivation(i, o, **kw).to(dtype=dtype, device=device)  # type: ignore[arg-type]
            fresh.prior_logvar = m.prior_logvar  # exactly, not through exp and log
            return fresh

        return blank

    def forward(
        self, h: torch.Tensor, z_prev: torch.Tensor, eps: torch.Tensor | None = None, deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        _check_runs("h", h, self.runs)
        x = self.x(h)
        mu = self.mu(h)
        if tuple(z_prev.shape) != tuple(mu.shape):
            raise ValueError(f"z_prev must have shape {tuple(mu.shape)} (runs first), got {tuple(z_prev.shape)}")
        lo, hi = self.logvar_range
        logvar = self.logvar(h).clamp(lo, hi)
        shape = tuple(mu.shape[1:])
        if deterministic or not self.noise_enabled:
            eps = torch.zeros_like(mu)
        elif eps is None:
            eps = torch.stack([torch.randn(shape, generator=g, dtype=mu.dtype, device=mu.device) for g in self.generators])
        elif tuple(eps.shape) != tuple(mu.shape):
            raise ValueError(f"eps must have shape {tuple(mu.shape)} (runs first), got {tuple(eps.shape)}")
        self.last_eps = eps
        z = mu + (logvar * 0.5).exp() * eps
        prior_in = torch.cat([F.relu(z_prev), F.relu(-z_prev)], -1) if self.crelu_prior else z_prev
        mu_p = self.prior(prior_in)
        inv_var_p = math.exp(-self.prior_logvar)  # libm's exp, as the core's
        kl = ((-logvar + (self.prior_logvar - 1.0)) + (logvar.exp() + (mu - mu_p).square()) * inv_var_p).sum(-1) * 0.5
        return _activate(torch.cat([x, z], -1), self.activation), z, kl


__all__ = [
    "GroupedConv2d",
    "GroupedHierarchicalPriorActivation",
    "GroupedLSTMCell",
    "GroupedLinear",
    "GroupedNoisyLinear",
    "GroupedStochasticActivation",
    "check_generators",
    "grouped_linear",
]
