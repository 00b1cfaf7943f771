"""Optimizers whose step runs fused in the Rust core.

``saac.optim.RMSprop`` is ``torch.optim.RMSprop`` (same arguments, state and ``state_dict``) whose
step reads and writes each parameter and its state once, in one pass of the Rust core, instead of
torch's nine tensor ops per parameter. It is MinAtar's DQN optimizer (centered, with momentum), so
it is what ``saac.DQN(..., defaults="minatar")`` and the ``dqn`` preset train with: there the
optimizer is about a fifth of an update (``benchmarks/optim_step.py`` measures both steps).

``GroupedAdam`` and ``GroupedRMSprop`` step parameters stacked over ``R`` runs (the grouped
modules of ``saac.nn.grouped``) as ``R`` separate optimizers would, each run's gradients clipped
by its own norm (``clip_grad_norm_per_run_``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import torch
from torch.autograd.graph import increment_version
from torch.optim.rmsprop import rmsprop as torch_rmsprop

from saac import _core, validation

FUSED_DTYPES = (torch.float32, torch.float64)
"""The dtypes the fused step runs on; others (and tensors off the CPU) take torch's own step."""


def _fusable(tensors: list[torch.Tensor]) -> bool:
    return all(
        t.device.type == "cpu" and t.dtype in FUSED_DTYPES and t.is_contiguous() and t.layout == torch.strided for t in tensors
    )


class RMSprop(torch.optim.RMSprop):
    """RMSprop (Tieleman & Hinton 2012; centered as Graves 2013, eq. 38-40), torch's algorithm
    with its step fused into one pass per parameter on CPU float32 and float64 tensors.

    Per parameter, with gradient ``g`` (negated when ``maximize``; ``+ weight_decay * p``):
    ``v = alpha v + (1 - alpha) g^2``; centered: ``m = alpha m + (1 - alpha) g`` and
    ``d = sqrt(v - m^2) + eps``, else ``d = sqrt(v) + eps``; with momentum ``b = momentum b + g / d``
    and ``p = p - lr b``, else ``p = p - lr g / d``. The terms are torch's, in torch's order, so the
    parameters follow ``torch.optim.RMSprop``'s to float rounding (tests/nn/test_optim.py holds
    them to it over many steps); the state (``step``, ``square_avg``, ``grad_avg``,
    ``momentum_buffer``) and ``state_dict`` are torch's too, so either class loads the other's.

    A parameter group torch's step must run (a tensor off the CPU, another dtype, a
    non-contiguous parameter or state, ``capturable`` or ``differentiable``) takes
    ``torch.optim.RMSprop``'s own step.
    """

    def step(self, closure: Callable[[], float] | None = None) -> float | None:  # type: ignore[override]
        """One optimization step (``closure`` re-evaluates the loss, as torch's)."""
        if any(g["differentiable"] or g["capturable"] for g in self.param_groups):
            return super().step(closure)
        loss = None
        if closure is not None:
            with torch.enable_grad():
                loss = closure()
        with torch.no_grad():
            for group in self.param_groups:
                self._group_step(group)
        return loss

    def _group_step(self, group: dict) -> None:
        params: list[torch.Tensor] = []
        grads: list[torch.Tensor] = []
        square_avgs: list[torch.Tensor] = []
        grad_avgs: list[torch.Tensor] = []
        buffers: list[torch.Tensor] = []
        steps: list[torch.Tensor] = []
        has_complex = self._init_group(group, params, grads, square_avgs, buffers, grad_avgs, steps)
        if not params:
            return
        if has_complex or not _fusable(params + grads + square_avgs + grad_avgs + buffers):
            torch_rmsprop(
                params, grads, square_avgs, grad_avgs, buffers, steps, lr=group["lr"], alpha=group["alpha"],
                eps=group["eps"], weight_decay=group["weight_decay"], momentum=group["momentum"],
                centered=group["centered"], foreach=group["foreach"], maximize=group["maximize"],
                differentiable=False, capturable=False, has_complex=has_complex,
            )  # fmt: skip
            return
        torch._foreach_add_(steps, 1)
        _core.rmsprop_step(
            params, grads, square_avgs, grad_avgs, buffers, lr=float(group["lr"]), alpha=float(group["alpha"]),
            eps=float(group["eps"]), weight_decay=float(group["weight_decay"]), momentum=float(group["momentum"]),
            centered=bool(group["centered"]), maximize=bool(group["maximize"]),
        )  # fmt: skip
        # the core wrote through the tensors' memory, past autograd's version counters: bump them as
        # torch's in-place ops would, so that a graph that saved a parameter still sees it changed
        increment_version(params + square_avgs + grad_avgs + buffers)


def _stacked_parameters(parameters: Iterable[torch.Tensor] | Iterable[dict], runs: int) -> list[torch.Tensor]:
    params: list[torch.Tensor] = []
    for item in parameters:
        params.extend(item["params"] if isinstance(item, dict) else [item])
    for p in params:
        if p.dim() < 1 or p.shape[0] != runs:
            raise ValueError(f"parameters must be stacked over the runs: each of shape ({runs}, ...), got {tuple(p.shape)}")
    return params


@torch.no_grad()
def clip_grad_norm_per_run_(parameters: Iterable[torch.Tensor], max_norm: float, runs: int) -> torch.Tensor:
    """``torch.nn.utils.clip_grad_norm_`` for each run alone, on parameters stacked over ``runs``
    (run ``r``'s parameter ``p`` is ``p[r]``): run ``r``'s gradients are scaled by
    ``min(1, max_norm / (n_r + 1e-6))``, ``n_r`` the 2-norm of run ``r``'s slices of every
    gradient together. The norms of the slices are torch's ``_foreach_norm`` over tensors of the
    ungrouped shapes, as ``clip_grad_norm_`` takes them, so each run's clipped gradient is, bit
    for bit, the one ``clip_grad_norm_`` gives that run's module on the same gradient. Returns
    the ``(runs,)`` norms before clipping."""
    runs = validation.integer("runs", runs, low=1)
    if not (isinstance(max_norm, (int, float)) and not isinstance(max_norm, bool) and max_norm >= 0):
        raise ValueError(f"max_norm must be a number >= 0 (math.inf: no clipping), got {max_norm!r}")
    grads = [p.grad for p in _stacked_parameters(parameters, runs) if p.grad is not None]
    if not grads:
        return torch.zeros(runs)
    slices = [s for g in grads for s in g.unbind(0)]  # parameter-major: slice i * runs + r
    norms = torch.stack(torch._foreach_norm(slices, 2.0)).view(len(grads), runs)
    totals = torch.stack([torch.linalg.vector_norm(norms[:, r].contiguous(), 2.0) for r in range(runs)])
    coef = torch.clamp(float(max_norm) / (totals + 1e-6), max=1.0)
    for g in grads:
        g.mul_(coef.view(runs, *([1] * (g.dim() - 1))).to(g.dtype))
    return totals


class _PerRun(torch.optim.Optimizer):
    """What the grouped optimizers add to their ungrouped base: the run count, per-run clipping
    before each step, and each run's own ``state_dict``."""

    runs: int
    max_grad_norm: float | None
    last_grad_norms: torch.Tensor | None

    def __init__(
        self, params: Iterable[torch.Tensor] | Iterable[dict], runs: int, max_grad_norm: float | None = None, **kwargs: Any
    ) -> None:
        plist: list[Any] = list(params)
        runs = validation.integer("runs", runs, low=1)
        _stacked_parameters(plist, runs)
        super().__init__(plist, **kwargs)  # the ungrouped optimizer, next in the subclass's bases
        self.runs = runs
        if max_grad_norm is not None and not (
            isinstance(max_grad_norm, (int, float)) and not isinstance(max_grad_norm, bool) and max_grad_norm >= 0
        ):
            raise ValueError(f"max_grad_norm must be None (no clipping) or a number >= 0, got {max_grad_norm!r}")
        self.max_grad_norm = None if max_grad_norm is None else float(max_grad_norm)
        self.last_grad_norms = None

    def step(self, closure: Callable[[], float] | None = None) -> float | None:  # type: ignore[override]
        """Clip each run's gradients (``max_grad_norm``), then one step of the ungrouped optimizer."""
        loss = None
        if closure is not None:
            with torch.enable_grad():
                loss = closure()
        if self.max_grad_norm is not None:
            params = [p for group in self.param_groups for p in group["params"]]
            self.last_grad_norms = clip_grad_norm_per_run_(params, self.max_grad_norm, self.runs)
        super().step()
        return loss

    def run_state_dict(self, r: int) -> dict[str, Any]:
        """The ``state_dict`` of the ungrouped optimizer of run ``r`` (over run ``r``'s slices of
        the parameters, in this optimizer's order): every stacked state tensor's slice ``r``
        (copies), the step counts and hyperparameters as they are; it loads into that optimizer."""
        r = validation.integer("r (the run)", r, low=0, high=self.runs - 1)
        sd = self.state_dict()
        state = {
            k: {
                n: (v[r].clone() if isinstance(v, torch.Tensor) and v.dim() >= 1 and v.shape[0] == self.runs else v)
                for n, v in s.items()
            }
            for k, s in sd["state"].items()
        }
        groups = [{k: v for k, v in g.items() if k not in ("runs", "max_grad_norm")} for g in sd["param_groups"]]
        return {"state": state, "param_groups": groups}


class GroupedAdam(_PerRun, torch.optim.Adam):
    """``torch.optim.Adam`` over parameters stacked over ``runs`` (each ``(runs, ...)``; the
    parameters of grouped modules such as ``saac.nn.grouped``'s), each run's gradients clipped to
    ``max_grad_norm`` alone (:func:`clip_grad_norm_per_run_`) before the step when it is not None.

    Adam is elementwise, so on the same gradients each run's slice follows ``torch.optim.Adam`` on
    that run's ungrouped parameters bit for bit (the same tensor ops on the same values); the step
    count is shared, the runs stepping together. Other arguments are ``torch.optim.Adam``'s."""


class GroupedRMSprop(_PerRun, RMSprop):
    """:class:`RMSprop` (the fused step; MinAtar's DQN runs it centered, with momentum) over
    parameters stacked over ``runs``, each run's gradients clipped to ``max_grad_norm`` alone
    before the step when it is not None. The fused step is elementwise, so each run's slice
    follows :class:`RMSprop` on that run's ungrouped parameters bit for bit on the same
    gradients. Other arguments are ``torch.optim.RMSprop``'s."""


__all__ = ["FUSED_DTYPES", "GroupedAdam", "GroupedRMSprop", "RMSprop", "clip_grad_norm_per_run_"]
