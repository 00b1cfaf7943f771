"""Optimizers whose step runs fused in the Rust core.

``saac.optim.RMSprop`` is ``torch.optim.RMSprop`` (same arguments, state and ``state_dict``) whose
step reads and writes each parameter and its state once, in one pass of the Rust core, instead of
torch's nine tensor ops per parameter. It is MinAtar's DQN optimizer (centered, with momentum), so
it is what ``saac.DQN(..., defaults="minatar")`` and the ``dqn`` preset train with: there the
optimizer is about a fifth of an update (``benchmarks/optim_step.py`` measures both steps).
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch.autograd.graph import increment_version
from torch.optim.rmsprop import rmsprop as torch_rmsprop

from saac import _core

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


__all__ = ["FUSED_DTYPES", "RMSprop"]
