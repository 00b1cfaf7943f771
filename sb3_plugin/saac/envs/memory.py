"""A small memory task for recurrent agents on vector observations."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from saac import validation

CELL_PIXELS = 16
"""Side of one cell in ``CueRecall.render()``."""

CUE_COLOURS = np.array(
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [148, 103, 189], [140, 86, 75], [227, 119, 194],
     [127, 127, 127], [188, 189, 34], [23, 190, 207]],
    dtype=np.uint8,
)  # fmt: skip
"""One colour per cue (cycled past nine); red and green are kept for the answer row."""
# the query cell, the clock's cell, a right and a wrong answer
QUERY, CLOCK, RIGHT, WRONG = (np.array(c, np.uint8) for c in ([255, 255, 255], [90, 90, 90], [0, 200, 0], [214, 39, 40]))


class CueRecall(gym.Env[np.ndarray, np.int64]):
    """Cue recall: a cue in {0, .., n_cues - 1} is shown (one-hot) at the first step, then
    ``delay`` blank steps follow, then a query step asks for it. Answering the cue at the query
    earns +1, anything else -1; the other steps give 0 whatever the action. A feed-forward
    policy sees the same blank observation at the query whatever the cue, so its expected return
    is at most ``2 / n_cues - 1`` (0 for two cues); remembering the cue earns 1.

    Observation: ``[one-hot cue (shown at step 0 only), query flag]``.

    :param n_cues: number of cues (and actions), at least 2.
    :param delay: blank steps between the cue and the query.
    :param render_mode: None or ``"rgb_array"``: a grid of ``CELL_PIXELS`` cells, three rows
        (what the agent sees: the cue's cell in its colour, the query cell in white; the clock:
        the current step's cell; the answer: the chosen cue's cell, green if right, red if wrong),
        ``max(n_cues + 1, delay + 2)`` cells wide.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, n_cues: int = 2, delay: int = 4, render_mode: str | None = None) -> None:
        validation.integer("n_cues", n_cues, low=2)
        validation.integer("delay", delay, low=0)
        if render_mode is not None:
            validation.choice("render_mode", render_mode, tuple(self.metadata["render_modes"]))
        self.render_mode = render_mode
        self.n_cues, self.delay = n_cues, delay
        self.observation_space = spaces.Box(0.0, 1.0, (n_cues + 1,), np.float32)
        self.action_space = spaces.Discrete(n_cues)
        self._t = 0
        self._cue = 0
        self._answer: int | None = None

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
        self._answer = None
        return self._obs(), {"cue": self._cue}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(int(action)):
            raise ValueError(f"action {action!r} is outside the action space {self.action_space}")
        query = self._t == self.delay + 1
        reward = (1.0 if int(action) == self._cue else -1.0) if query else 0.0
        if query:
            self._answer = int(action)
        self._t += 1
        return self._obs(), reward, query, False, {"cue": self._cue}

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        width = max(self.n_cues + 1, self.delay + 2)
        grid = np.zeros((3, width, 3), np.uint8)
        seen = self._obs()
        for i in np.flatnonzero(seen[: self.n_cues]):
            grid[0, i] = CUE_COLOURS[i % len(CUE_COLOURS)]
        if seen[-1]:
            grid[0, self.n_cues] = QUERY
        if self._t <= self.delay + 1:
            grid[1, self._t] = CLOCK
        if self._answer is not None:
            grid[2, self._answer] = RIGHT if self._answer == self._cue else WRONG
        return np.repeat(np.repeat(grid, CELL_PIXELS, axis=0), CELL_PIXELS, axis=1)
