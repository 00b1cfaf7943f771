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
    after step t; ``rewards`` as the env gave them), ``episode_starts`` ``(T + 1, N)``, the
    behaviour probabilities ``mu(.|x_t)`` ``(T, N, A)``, the activation noise behind each action
    ``(T, N, w)`` (None when the policy samples none), the LSTM state before the segment's first
    step, and the episodes a time limit cut: ``truncated_index`` ``(K, 2)`` rows ``(t, env)`` and
    their final observations ``truncated_obs`` ``(K, *obs)``, whose value an update adds to the
    reward (``r + gamma V(x_final)``) with the network it trains."""

    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    dones: torch.Tensor
    episode_starts: torch.Tensor
    behaviour_probs: torch.Tensor
    noise: torch.Tensor | None
    initial_state: ACERState
    truncated_index: torch.Tensor
    truncated_obs: torch.Tensor


class TrajectoryReplayBuffer:
    """A ring of ``n_segments`` segments, written step by step by the rollout and read whole.

    Per step it keeps the observation, action, reward, done flag, the behaviour policy's
    probabilities ``mu(.|x)`` (the importance weights' denominators) and, for SACER, the noise
    ``eps`` of the sampled activation the action came from; per segment the bootstrap observation,
    the LSTM state at its start (so a replay restarts the recurrence where the rollout had it)
    and the final observations of episodes cut by a time limit (few: kept per slot, not as a
    dense array). A segment being written is not sampled until it is complete.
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
        self.truncated_obs: list[dict[tuple[int, int], np.ndarray]] = [{} for _ in range(s)]  # (t, env) -> x_final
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
        self.truncated_obs[self.pos] = {}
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
        truncated_obs: dict[int, np.ndarray] | None = None,
    ) -> None:
        """Step ``t`` of the slot being written (one row per env); ``truncated_obs`` maps the envs
        whose episode a time limit cut at this step to their final observation."""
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
        for env, final in (truncated_obs or {}).items():
            self.truncated_obs[p][(t, env)] = np.asarray(final, dtype=self.obs.dtype).reshape(self.obs.shape[3:])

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

        finals = self.truncated_obs[i]
        keys = sorted(finals)
        final_obs = np.stack([finals[k] for k in keys]) if keys else np.zeros((0, *self.obs.shape[3:]), self.obs.dtype)
        return SegmentSamples(
            tensor(self.obs[i]), tensor(self.actions[i]), tensor(self.rewards[i]), tensor(self.dones[i]),
            tensor(self.episode_starts[i]), tensor(self.behaviour_probs[i]),
            None if self.noise is None else tensor(self.noise[i]),
            ACERState(tensor(self.initial_h[i]), tensor(self.initial_c[i])),
            tensor(np.asarray(keys, dtype=np.int64).reshape(-1, 2)), tensor(final_obs),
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
