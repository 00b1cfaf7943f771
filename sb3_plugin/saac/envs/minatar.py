"""MinAtar 1.0.15 (Young & Tian 2019), the field's CPU-sized Atari, as Gymnasium environments.

``saac/MinAtar-<Game>-v0`` runs the five games in saac's Rust core (``backend="native"``, the
default), which follows the ``minatar`` package's rules and its random draws exactly: one seed
gives the package's trajectory step for step (``backend="minatar"`` steps the package itself,
the reference the tests compare against). Channel-first float32 ``(C, 10, 10)`` frames in
{0, 1}, the minimal action set of MinAtar's ``-v1`` ids, MinAtar's sticky actions (0.1) and
difficulty ramping. The step limit is Gymnasium's ``TimeLimit`` from the registration
(``MAX_EPISODE_STEPS``); ``gym.make(id, max_episode_steps=n)`` changes it and ``-1`` removes it.
:class:`saac.MinAtarVecEnv` steps many envs of one game in one native call.
"""

from __future__ import annotations

import re
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from saac import _core, validation
from saac.envs import _checks


class MinAtarGame(NamedTuple):
    """One MinAtar game: its module under ``minatar.environments``, its observation channels, the
    size of its minimal action set and that set (indices into MinAtar's full set of 6 actions)."""

    module: str
    channels: int
    n_actions: int
    minimal_action_set: tuple[int, ...]


def _module(game: str) -> str:
    """The game's module under ``minatar.environments``: its name in snake case (``space_invaders``)."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", game).lower()


GAMES: dict[str, MinAtarGame] = {
    name: MinAtarGame(_module(name), channels, len(actions), tuple(actions)) for name, channels, actions in _core.minatar_games()
}
"""The five games, as the native core lists them (Asterix, Breakout, Freeway, Seaquest,
SpaceInvaders); channels and minimal action sets as MinAtar 1.0.15 reports them."""

MAX_EPISODE_STEPS = 10_000
"""Registered step limit: above Freeway's own end (2500 steps), and a cap on Breakout and
SpaceInvaders, whose boards refill so a good agent may play forever (MinAtar itself has no limit)."""

CELL_PIXELS = 16
"""Side of one of the 10x10 cells in ``render()`` (160x160 images)."""

PALETTE = np.array(
    [[0, 0, 0], [31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
     [140, 86, 75], [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]],
    dtype=np.uint8,
)  # fmt: skip
"""Background, then one colour per channel (up to Seaquest's 10); a cell shows its last set channel, as MinAtar's display."""


def env_ids() -> list[str]:
    """``saac/MinAtar-<Game>-v0`` for the five games."""
    return [f"saac/MinAtar-{g}-v0" for g in GAMES]


ACTION_NAMES = ("NOOP", "LEFT", "UP", "RIGHT", "DOWN", "FIRE")
"""MinAtar's full action set (its ``n, l, u, r, d, f``) in ALE's words; a game's action ``i`` is
``ACTION_NAMES[GAMES[game].minimal_action_set[i]]``."""


def action_meanings(game: str) -> list[str]:
    """The names of ``game``'s actions, in the order of its ``Discrete`` action space."""
    return [ACTION_NAMES[a] for a in GAMES[validation.choice("game", game, tuple(GAMES))].minimal_action_set]


_NO_SKIP = "not offered: MinAtar steps one frame per action"
KEYWORD_HINTS: dict[str, str] = {
    "sticky_prob": "saac's Atari envs' name; MinAtar's is sticky_action_prob, a probability in [0, 1]",
    "repeat_action_probability": "ALE's name; MinAtar's is sticky_action_prob, a probability in [0, 1]",
    "frame_skip": _NO_SKIP,
    "frameskip": _NO_SKIP,
    "full_action_space": "not offered: MinAtar's envs use the game's minimal action set (MinAtar's -v1 ids)",
    "difficulty": "ALE's name; MinAtar's setting is difficulty_ramping, a bool",
    "obs_type": "not offered: MinAtar's frames are (C, 10, 10) float32 channels in {0, 1}",
    "color": "not offered: MinAtar's frames are (C, 10, 10) float32 channels in {0, 1}",
}
"""Other envs' keywords (saac's Atari envs', ALE's) and what the MinAtar envs take instead, for the error they raise."""

BACKENDS = ("native", "minatar")
"""``native``: saac's Rust core; ``minatar``: the ``minatar`` package (the reference)."""


def render_state(state: np.ndarray) -> np.ndarray:
    """A ``(C, 10, 10)`` state as a ``(160, 160, 3)`` uint8 image: each cell the colour of its
    last set channel (as MinAtar's display), black where none is set."""
    c = state.shape[0]
    cell = np.max((state > 0) * np.arange(1, c + 1, dtype=np.uint8)[:, None, None], axis=0)
    return np.repeat(np.repeat(PALETTE[cell], CELL_PIXELS, axis=0), CELL_PIXELS, axis=1)


def minatar_seed(seed: int | None) -> int:
    """A ``reset`` seed -> the seed of MinAtar's ``RandomState`` (one 32-bit word of
    ``SeedSequence(seed)``, so any non-negative int works); None draws fresh entropy."""
    return int(np.random.SeedSequence(seed).generate_state(n_words=1)[0])


def minatar_environment(
    game: str, sticky_action_prob: float = 0.1, difficulty_ramping: bool = True, seed: int | None = None
) -> Any:
    """MinAtar's own ``Environment`` for ``game``, seeded with ``minatar_seed(seed)``: what
    ``MinAtarEnv`` steps, and the reference its tests compare against."""
    import minatar

    g = validation.choice("game", game, tuple(GAMES))
    p = validation.probability("sticky_action_prob", sticky_action_prob)
    env = minatar.Environment(
        GAMES[g].module, sticky_action_prob=p, difficulty_ramping=validation.boolean("difficulty_ramping", difficulty_ramping)
    )
    env.seed(minatar_seed(seed))
    return env


class _PackageGame:
    """The ``minatar`` package's ``Environment`` behind the native core's interface."""

    def __init__(self, game: str, sticky_action_prob: float, difficulty_ramping: bool, seed: int | None) -> None:
        self._env = minatar_environment(game, sticky_action_prob, difficulty_ramping, seed)
        self.minimal_action_set = [int(a) for a in self._env.minimal_action_set()]
        self.channels = int(self._env.state_shape()[2])

    def reset(self) -> None:
        self._env.reset()

    def act(self, action: int) -> tuple[int, bool]:
        reward, terminal = self._env.act(action)
        return int(reward), bool(terminal)

    def state(self) -> np.ndarray:
        return np.ascontiguousarray(self._env.state().transpose(2, 0, 1), dtype=np.float32)

    def difficulty_ramp(self) -> int | None:
        ramp = self._env.env.difficulty_ramp()
        return None if ramp is None else int(ramp)


class MinAtarEnv(gym.Env[np.ndarray, np.int64]):
    """A MinAtar game with Gymnasium's API.

    :param game: one of ``GAMES`` (Asterix, Breakout, Freeway, Seaquest, SpaceInvaders).
    :param sticky_action_prob: probability that the previous action repeats (MinAtar: 0.1).
    :param difficulty_ramping: MinAtar's speed-up as an episode goes on (MinAtar: on; Breakout and
        Freeway have none and ignore it).
    :param render_mode: None or ``"rgb_array"`` (a ``(160, 160, 3)`` uint8 image of the grid).
    :param backend: ``"native"`` (saac's Rust core, the default) or ``"minatar"`` (the package);
        both give the same frames, rewards and ends for the same seed and actions.

    Other envs' keywords (``sticky_prob``, ``repeat_action_probability``, ``frame_skip``, ...) raise
    a ``TypeError`` that names the equivalent here, if any (``KEYWORD_HINTS``).

    ``reset(seed=s)`` starts a fresh MinAtar ``Environment`` seeded with ``minatar_seed(s)``, so
    one seed gives the same frames whatever came before; ``reset()`` continues its stream (the
    sticky action carries over episodes, as in MinAtar). Rewards are MinAtar's (unclipped).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        game: str,
        sticky_action_prob: float = 0.1,
        difficulty_ramping: bool = True,
        render_mode: str | None = None,
        backend: str = "native",
        **unknown: Any,
    ) -> None:
        _checks.reject_keywords(type(self), unknown, KEYWORD_HINTS)
        self.game = validation.choice("game", game, tuple(GAMES))
        self.backend = validation.choice("backend", backend, BACKENDS)
        self.sticky_action_prob = validation.probability("sticky_action_prob", sticky_action_prob)
        self.difficulty_ramping = validation.boolean("difficulty_ramping", difficulty_ramping)
        if render_mode is not None:
            validation.choice("render_mode", render_mode, tuple(self.metadata["render_modes"]))
        self.render_mode = render_mode
        self._env = self._new(None)
        self.actions = list(self._env.minimal_action_set)  # our action i is MinAtar's actions[i]
        c = int(self._env.channels)
        self.observation_space = spaces.Box(0.0, 1.0, (c, 10, 10), np.float32)
        self._discrete = spaces.Discrete(len(self.actions))
        self.action_space = self._discrete

    def _new(self, seed: int | None) -> Any:
        if self.backend == "minatar":
            return _PackageGame(self.game, self.sticky_action_prob, self.difficulty_ramping, seed)
        return _core.MinAtarCore(self.game, self.sticky_action_prob, self.difficulty_ramping, minatar_seed(seed))

    def _obs(self) -> np.ndarray:
        return self._env.state()

    def difficulty_ramp(self) -> int | None:
        """The level of the game's difficulty ramp (None for Breakout and Freeway, which have none)."""
        return self._env.difficulty_ramp()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._env = self._new(seed)
        self._env.reset()
        return self._obs(), {}

    def get_action_meanings(self) -> list[str]:
        """The names of the actions, in the order of ``action_space`` (as ALE's ``get_action_meanings``)."""
        return action_meanings(self.game)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = _checks.discrete_action(action, self._discrete, self.get_action_meanings())
        reward, terminal = self._env.act(self.actions[a])
        return self._obs(), float(reward), bool(terminal), False, {}

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        return render_state(self._env.state())


__all__ = [
    "ACTION_NAMES",
    "BACKENDS",
    "CELL_PIXELS",
    "GAMES",
    "KEYWORD_HINTS",
    "MAX_EPISODE_STEPS",
    "MinAtarEnv",
    "MinAtarGame",
    "action_meanings",
    "env_ids",
    "minatar_environment",
    "minatar_seed",
    "render_state",
]
