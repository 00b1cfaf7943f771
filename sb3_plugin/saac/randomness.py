"""Measuring without moving a run: blocks after which torch's generators and the samples the
policy's modules remember are as they were before."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch
from torch import nn

REMEMBERED = ("last_eps", "last_kl", "last_mask", "last_forward_noise", "last_aux_loss", "_shared")
"""Attributes in which units and policies keep their last sample; a probe leaves them as it found them."""


@contextmanager
def untouched_randomness(policy: nn.Module) -> Iterator[None]:
    """Inside the block samples come from torch's generator as usual; afterwards the CPU and
    CUDA generators and the samples that ``policy``'s modules remember are as before."""
    cpu = torch.get_rng_state()
    cuda = torch.cuda.get_rng_state_all() if torch.cuda.is_initialized() else None
    saved = [(m, name, m.__dict__[name]) for m in policy.modules() for name in REMEMBERED if name in m.__dict__]
    try:
        yield
    finally:
        torch.set_rng_state(cpu)
        if cuda is not None:
            torch.cuda.set_rng_state_all(cuda)
        for m, name, value in saved:
            m.__dict__[name] = value


__all__ = ["REMEMBERED", "untouched_randomness"]
