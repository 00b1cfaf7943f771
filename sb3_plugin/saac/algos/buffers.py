"""A rollout buffer that stores each step's activation noise and replays it in ``train()``."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.type_aliases import RolloutBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


class NoiseRolloutBuffer(RolloutBuffer):
    """SB3's ``RolloutBuffer`` plus the noise ``eps`` the policy sampled for each transition.

    ``add`` reads the policy's ``last_forward_noise`` (the sample behind the stored action);
    every batch handed to ``train()`` pins its rows of noise in the policy, so
    ``evaluate_actions`` recomputes the log-probability of the action actually taken.
    Policies without stochastic units store nothing and behave as with SB3's buffer.
    """

    noise: np.ndarray | None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.policy: Any = None
        super().__init__(*args, **kwargs)

    def attach(self, policy: Any) -> None:
        """The policy whose noise is stored and replayed."""
        self.policy = policy

    def reset(self) -> None:
        super().reset()
        self.noise = None

    def add(self, *args: Any, **kwargs: Any) -> None:
        eps = getattr(self.policy, "last_forward_noise", None)
        if eps is not None:
            flat = eps.detach().reshape(self.n_envs, -1).cpu().numpy()
            if self.noise is None:
                self.noise = np.zeros((self.buffer_size, self.n_envs, flat.shape[1]), dtype=np.float32)
            self.noise[self.pos] = flat
        super().add(*args, **kwargs)

    def get(self, batch_size: int | None = None):  # type: ignore[override]
        if self.noise is not None and not self.generator_ready:
            self.noise = self.swap_and_flatten(self.noise)
        yield from super().get(batch_size)

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> RolloutBufferSamples:
        if self.noise is not None and hasattr(self.policy, "pin_noise"):
            self.policy.pin_noise(torch.as_tensor(self.noise[batch_inds], device=self.device))
        return super()._get_samples(batch_inds, env)
