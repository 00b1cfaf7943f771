"""The noise-replay contract: the update sees the activations the rollout acted with.

SB3's on-policy ``train()`` recomputes log-probabilities and values from the stored observations.
A stochastic activation layer would draw a fresh ``eps`` there, so the log-probability would be
that of another sample than the one that chose the action (PPO's first ratio would not be 1).
The contract that fixes this, used by every saac algorithm family:

1. A policy that follows :class:`NoiseReplayPolicy` exposes the noise of its last forward pass
   (``last_forward_noise``, one row per observation, or None when nothing was sampled), takes a
   pinned noise tensor for the next forwards (``pin_noise``) and forgets it (``unpin_noise``).
2. While acting, the algorithm stores that noise with each transition (:class:`NoiseStore`,
   used by :class:`NoiseRolloutBuffer` here and by the recurrent family's sequence buffer).
3. In ``train()``, each batch pins its rows of noise before the policy is evaluated, and the
   noise is released when ``train()`` ends, even on an error (:class:`NoiseReplayMixin`).

Auxiliary losses: HPA3C's weighted KL must enter SB3's gradient, which ``A2C.train()`` and
``PPO.train()`` build without a hook. :func:`with_auxiliary_loss` returns the values unchanged
through an identity whose backward also sends gradient 1 into the scalar loss term, so
``loss.backward()`` adds ``d(aux)`` once, before SB3 clips the gradient; this holds because SB3's
loss reads the values exactly once (tested with a non-unit upstream gradient).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer
from stable_baselines3.common.type_aliases import RolloutBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


@runtime_checkable
class NoiseReplayPolicy(Protocol):
    """A policy whose forward noise can be read, pinned and released (the contract above).

    ``last_aux_loss`` is the weighted auxiliary loss of the last evaluation (HPA3C's
    ``psi * KL``), or None.
    """

    last_forward_noise: torch.Tensor | None
    last_aux_loss: torch.Tensor | None

    def pin_noise(self, eps: torch.Tensor | None) -> None: ...

    def unpin_noise(self) -> None: ...


class _AuxiliaryGradient(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, values: torch.Tensor, aux: torch.Tensor) -> torch.Tensor:
        return values.clone()

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return grad, torch.ones((), dtype=grad.dtype, device=grad.device)


def with_auxiliary_loss(values: torch.Tensor, aux: torch.Tensor) -> torch.Tensor:
    """``values`` unchanged; a loss that reads the result once gets ``+ aux`` in its gradient
    (whatever the upstream gradient on ``values`` is)."""
    if aux.dim() != 0:
        raise ValueError(f"aux must be a scalar tensor, got shape {tuple(aux.shape)}")
    return _AuxiliaryGradient.apply(values, aux)


class NoiseStore:
    """Noise rows per transition, ``(n_steps, n_envs, width)`` float32, allocated at the first
    sample (the width is the policy's); ``data`` stays None for policies that sample nothing."""

    def __init__(self, n_steps: int, n_envs: int) -> None:
        self.n_steps, self.n_envs = n_steps, n_envs
        self.data: np.ndarray | None = None

    def reset(self) -> None:
        self.data = None

    def put(self, t: int, eps: torch.Tensor | None) -> None:
        """Store step ``t``'s noise (one row per env)."""
        if eps is None:
            return
        flat = eps.detach().reshape(self.n_envs, -1).cpu().numpy()
        if self.data is None:
            self.data = np.zeros((self.n_steps, self.n_envs, flat.shape[1]), dtype=np.float32)
        self.data[t] = flat


class NoiseRolloutBuffer(RolloutBuffer):
    """SB3's ``RolloutBuffer`` plus the noise ``eps`` the policy sampled for each transition.

    ``add`` reads the attached policy's ``last_forward_noise`` (the sample behind the stored
    action); every batch handed to ``train()`` pins its rows of noise in the policy, so
    ``evaluate_actions`` recomputes the log-probability of the action actually taken.
    Policies outside the contract store nothing and behave as with SB3's buffer.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.policy: NoiseReplayPolicy | None = None
        super().__init__(*args, **kwargs)

    @property
    def noise(self) -> np.ndarray | None:
        """The stored noise, ``(buffer_size, n_envs, width)`` (flattened once ``get`` started), or None."""
        return self._store.data

    def attach(self, policy: Any) -> None:
        """The policy whose noise is stored and replayed (ignored unless it follows the contract)."""
        self.policy = policy if isinstance(policy, NoiseReplayPolicy) else None

    def reset(self) -> None:
        super().reset()
        self._store = NoiseStore(self.buffer_size, self.n_envs)

    def add(self, *args: Any, **kwargs: Any) -> None:
        if self.policy is not None:
            self._store.put(self.pos, self.policy.last_forward_noise)
        super().add(*args, **kwargs)

    def get(self, batch_size: int | None = None) -> Generator[RolloutBufferSamples, None, None]:
        if self._store.data is not None and not self.generator_ready:
            self._store.data = self.swap_and_flatten(self._store.data)
        yield from super().get(batch_size)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> RolloutBufferSamples:
        if self._store.data is not None and self.policy is not None:
            self.policy.pin_noise(torch.as_tensor(self._store.data[batch_inds], device=self.device))
        return super()._get_samples(batch_inds, env)


class NoiseReplayMixin:
    """For SB3 on-policy algorithms (before the SB3 class in the bases): a
    :class:`NoiseRolloutBuffer` by default, attached to the policy; the pinned noise released
    after ``train()``; the policy's auxiliary loss logged as ``train/aux_loss``."""

    rollout_buffer: Any
    policy: Any
    logger: Any
    rollout_buffer_class: type | None
    observation_space: spaces.Space

    @staticmethod
    def _buffer_class(rollout_buffer_class: type | None) -> type:
        return NoiseRolloutBuffer if rollout_buffer_class is None else rollout_buffer_class

    def _setup_model(self) -> None:
        if self.rollout_buffer_class is NoiseRolloutBuffer and isinstance(self.observation_space, spaces.Dict):
            # Dict observations (SB3's MultiInputPolicy, which replays no noise): SB3's own buffer for them
            self.rollout_buffer_class = DictRolloutBuffer
        super()._setup_model()  # type: ignore[misc]
        if isinstance(self.rollout_buffer, NoiseRolloutBuffer):
            self.rollout_buffer.attach(self.policy)

    def train(self) -> None:
        replaying = isinstance(self.policy, NoiseReplayPolicy)
        try:
            super().train()  # type: ignore[misc]
        finally:
            if replaying:
                self.policy.unpin_noise()
        if replaying and self.policy.last_aux_loss is not None:
            self.logger.record("train/aux_loss", float(self.policy.last_aux_loss))


__all__ = ["NoiseReplayMixin", "NoiseReplayPolicy", "NoiseRolloutBuffer", "NoiseStore", "with_auxiliary_loss"]
