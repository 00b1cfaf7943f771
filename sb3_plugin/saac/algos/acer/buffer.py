"""ACER's trajectory replay: whole segments of ``n_steps`` x ``n_envs``, kept in time order."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from saac import validation
from saac.policies.acer import ACERState


class SegmentSamples(NamedTuple):
    """One stored segment as tensors: ``obs`` ``(T + 1, N, *obs)`` (the last row is the bootstrap
    observation), ``actions``, ``rewards``, ``dones`` ``(T, N)`` (``dones[t]``: the episode ended
    after step t), ``episode_starts`` ``(T + 1, N)``, the behaviour probabilities
    ``mu(.|x_t)`` ``(T, N, A)``, the activation noise behind each action ``(T, N, w)`` (None when
    the policy samples none) and the LSTM state before the segment's first step."""

    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    dones: torch.Tensor
    episode_starts: torch.Tensor
    behaviour_probs: torch.Tensor
    noise: torch.Tensor | None
    initial_state: ACERState


class TrajectoryReplayBuffer:
    """A ring of ``n_segments`` segments, written step by step by the rollout and read whole.

    Per step it keeps the observation, action, reward, done flag, the behaviour policy's
    probabilities ``mu(.|x)`` (the importance weights' denominators) and, for SACER, the noise
    ``eps`` of the sampled activation the action came from; per segment the bootstrap observation
    and the LSTM state at its start (so a replay restarts the recurrence where the rollout had
    it). A segment being written is not sampled until it is complete.
    """

    def __init__(
        self,
        n_segments: int,
        n_steps: int,
        n_envs: int,
        obs_shape: tuple[int, ...],
        obs_dtype: np.dtype,
        n_actions: int,
        state_size: int,
        device: torch.device | str = "cpu",
    ) -> None:
        self.n_segments = validation.integer("n_segments", n_segments, low=1)
        self.n_steps, self.n_envs, self.device = n_steps, n_envs, torch.device(device)
        s, t, n = n_segments, n_steps, n_envs
        self.obs = np.zeros((s, t + 1, n, *obs_shape), dtype=obs_dtype)
        self.actions = np.zeros((s, t, n), np.int64)
        self.rewards = np.zeros((s, t, n), np.float32)
        self.dones = np.zeros((s, t, n), np.float32)
        self.episode_starts = np.zeros((s, t + 1, n), np.float32)
        self.behaviour_probs = np.zeros((s, t, n, n_actions), np.float32)
        self.initial_h = np.zeros((s, n, state_size), np.float32)
        self.initial_c = np.zeros((s, n, state_size), np.float32)
        self.noise: np.ndarray | None = None  # (s, t, n, w), allocated at the first noise row
        self.complete = np.zeros(s, dtype=bool)
        self.pos = 0  # the slot being written (or next to be written)
        self.latest_pos: int | None = None

    @property
    def n_transitions(self) -> int:
        """Transitions held in complete segments."""
        return int(self.complete.sum()) * self.n_steps * self.n_envs

    def begin_segment(self, initial_state: ACERState, episode_starts: np.ndarray) -> None:
        """Start writing the next slot: the LSTM state and episode-start flags before step 0."""
        self.complete[self.pos] = False
        h, c = initial_state.numpy()
        self.initial_h[self.pos], self.initial_c[self.pos] = h, c
        self.episode_starts[self.pos, 0] = episode_starts

    def add(
        self,
        t: int,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        dones: np.ndarray,
        probs: torch.Tensor,
        eps: torch.Tensor | None,
    ) -> None:
        """Step ``t`` of the slot being written (one row per env)."""
        p = self.pos
        self.obs[p, t] = np.asarray(obs).reshape(self.obs.shape[2:])
        self.actions[p, t] = actions
        self.rewards[p, t] = rewards
        self.dones[p, t] = dones
        self.episode_starts[p, t + 1] = dones
        self.behaviour_probs[p, t] = probs.detach().cpu().numpy()
        if eps is not None:
            flat = eps.detach().reshape(self.n_envs, -1).cpu().numpy()
            if self.noise is None:
                self.noise = np.zeros((self.n_segments, self.n_steps, self.n_envs, flat.shape[1]), np.float32)
            self.noise[p, t] = flat

    def end_segment(self, last_obs: np.ndarray) -> None:
        """Close the slot with its bootstrap observation; it becomes the latest and can be sampled."""
        self.obs[self.pos, self.n_steps] = np.asarray(last_obs).reshape(self.obs.shape[2:])
        self.complete[self.pos] = True
        self.latest_pos = self.pos
        self.pos = (self.pos + 1) % self.n_segments

    def segment(self, i: int) -> SegmentSamples:
        """Slot ``i`` as tensors on the buffer's device."""
        if not self.complete[i]:
            raise ValueError(f"segment {i} is not complete")

        def tensor(a: np.ndarray) -> torch.Tensor:
            return torch.as_tensor(a, device=self.device)

        return SegmentSamples(
            tensor(self.obs[i]), tensor(self.actions[i]), tensor(self.rewards[i]), tensor(self.dones[i]),
            tensor(self.episode_starts[i]), tensor(self.behaviour_probs[i]),
            None if self.noise is None else tensor(self.noise[i]),
            ACERState(tensor(self.initial_h[i]), tensor(self.initial_c[i])),
        )  # fmt: skip

    def latest(self) -> SegmentSamples:
        """The segment the last rollout wrote (the on-policy update's)."""
        if self.latest_pos is None:
            raise ValueError("the buffer holds no complete segment yet")
        return self.segment(self.latest_pos)

    def sample(self, rng: np.random.Generator) -> SegmentSamples:
        """A complete segment drawn uniformly (a replayed update's)."""
        slots = np.flatnonzero(self.complete)
        if slots.size == 0:
            raise ValueError("the buffer holds no complete segment yet")
        return self.segment(int(rng.choice(slots)))


__all__ = ["SegmentSamples", "TrajectoryReplayBuffer"]
