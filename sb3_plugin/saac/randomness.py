"""Measuring without moving a run: blocks after which the generators training draws from and the
samples the policy's modules remember are as they were before.

:func:`untouched_randomness` guards torch's generators and a policy's remembered samples (the
live TensorBoard probes run under it); :func:`forked_randomness` guards everything a training
run of an SB3 model draws from, for the protocol's validations, variance probes and tests: what
happens inside the block leaves the run's trajectory as it would have been without it, so a run
with probes and one without, or a run with a longer budget, train the same, bit for bit."""

from __future__ import annotations

import copy
import random
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from typing import Any

import numpy as np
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


_GENERATORS = (np.random.Generator, np.random.RandomState, torch.Generator)


def _generators(owner: Any) -> list[Any]:
    """The numpy and torch generators held directly in ``owner``'s attributes (ACER's replay
    draws, a module's own noise generator)."""
    return [value for value in vars(owner).values() if isinstance(value, _GENERATORS)]


def _generator_state(g: Any) -> Any:
    """A copy of a numpy ``Generator``'s, a ``RandomState``'s or a ``torch.Generator``'s state."""
    return copy.deepcopy(g.bit_generator.state) if isinstance(g, np.random.Generator) else g.get_state()


def _set_generator_state(g: Any, state: Any) -> None:
    if isinstance(g, np.random.Generator):
        g.bit_generator.state = state
    else:
        g.set_state(state)


@contextmanager
def forked_randomness(model: Any) -> Iterator[None]:
    """A measurement on ``model`` (an SB3 algorithm, or a bare policy) that leaves its training
    run alone: inside the block anything may draw (samples start from the generators' current
    states), and afterwards python's ``random``, numpy's global generator, torch's CPU and CUDA
    generators, the generators of the model's action and observation spaces and any numpy or
    torch generator the model or one of its policy's modules keeps, the policy's tensors
    (NoisyNet's noise, a perturbed actor are buffers), its modules' training flags and the
    samples they remember are as before. The envs the block steps must be its own (the
    protocol's validation env), not the training envs."""
    policy: nn.Module | None = getattr(model, "policy", model if isinstance(model, nn.Module) else None)
    python, numpy_state = random.getstate(), np.random.get_state()
    spaces = [s for s in (getattr(model, "action_space", None), getattr(model, "observation_space", None)) if s is not None]
    space_states = [(s, copy.deepcopy(s.np_random.bit_generator.state)) for s in spaces if s._np_random is not None]
    owners: list[Any] = [model] if not isinstance(model, nn.Module) else []
    if policy is not None:
        owners += list(policy.modules())
    generators = [(g, _generator_state(g)) for o in owners for g in _generators(o)]
    tensors = {k: v.detach().clone() for k, v in policy.state_dict().items()} if policy is not None else {}
    modes = [(m, m.training) for m in policy.modules()] if policy is not None else []
    try:
        with untouched_randomness(policy) if policy is not None else nullcontext():
            yield
    finally:
        random.setstate(python)
        np.random.set_state(numpy_state)
        for space, state in space_states:
            space.np_random.bit_generator.state = state
        for g, state in generators:
            _set_generator_state(g, state)
        if policy is not None:
            with torch.no_grad():
                for k, v in policy.state_dict().items():  # in place: the optimizers keep their parameters
                    if not torch.equal(v, tensors[k]):
                        v.copy_(tensors[k])
            for m, flag in modes:
                m.training = flag


__all__ = ["REMEMBERED", "forked_randomness", "untouched_randomness"]
