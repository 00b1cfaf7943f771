"""A small memory task for recurrent agents on vector observations."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from saac import validation


class CueRecall(gym.Env[np.ndarray, np.int64]):
    """Cue recall: a cue in {0, .., n_cues - 1} is shown (one-hot) at the first step, then
    ``delay`` blank steps follow, then a query step asks for it. Answering the cue at the query
    earns +1, anything else -1; the other steps give 0 whatever the action. A feed-forward
    policy sees the same blank observation at the query whatever the cue, so its expected return
    is at most ``2 / n_cues - 1`` (0 for two cues); remembering the cue earns 1.

    Observation: ``[one-hot cue (shown at step 0 only), query flag]``.
    """

    metadata = {"render_modes": []}

    def __init__(self, n_cues: int = 2, delay: int = 4) -> None:
        validation.integer("n_cues", n_cues, low=2)
        validation.integer("delay", delay, low=0)
        self.n_cues, self.delay = n_cues, delay
        self.observation_space = spaces.Box(0.0, 1.0, (n_cues + 1,), np.float32)
        self.action_space = spaces.Discrete(n_cues)
        self._t = 0
        self._cue = 0

    def _obs(self) -> np.ndarray:
        o = np.zeros(self.n_cues + 1, np.float32)
        if self._t == 0:
            o[self._cue] = 1.0
        if self._t == self.delay + 1:
            o[-1] = 1.0
        return o

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._t = 0
        self._cue = int(self.np_random.integers(self.n_cues))
        return self._obs(), {"cue": self._cue}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(int(action)):
            raise ValueError(f"action {action!r} is outside the action space {self.action_space}")
        query = self._t == self.delay + 1
        reward = (1.0 if int(action) == self._cue else -1.0) if query else 0.0
        self._t += 1
        return self._obs(), reward, query, False, {"cue": self._cue}
