"""Many MinAtar envs of one game stepped in one native call: an SB3 ``VecEnv`` with no Python
object per env on the hot path (EnvPool's split: the Rust core steps, writes the observations
into one float32 array and auto-resets; Python owns the spaces, the checks and SB3's API)."""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from saac import _core, validation
from saac.envs import _checks
from saac.envs.minatar import GAMES, KEYWORD_HINTS, MAX_EPISODE_STEPS, MinAtarEnv, action_meanings, minatar_seed, render_state


class _EnvView:
    """What ``get_attr`` / ``env_method`` see of env ``i``: the settings of ``MinAtarEnv`` and
    its ``render``."""

    def __init__(self, venv: MinAtarVecEnv, i: int) -> None:
        self._venv, self._i = venv, i
        self.game = venv.game
        self.sticky_action_prob = venv.sticky_action_prob
        self.difficulty_ramping = venv.difficulty_ramping
        self.max_episode_steps = venv.max_episode_steps
        self.render_mode = venv.render_mode
        self.observation_space = venv.observation_space
        self.action_space = venv.action_space
        self.actions = list(venv._minimal_action_set)
        self.metadata = MinAtarEnv.metadata

    def get_action_meanings(self) -> list[str]:
        return action_meanings(self.game)

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        return render_state(self._venv._last_obs[self._i])


class MinAtarVecEnv(VecEnv):
    """``n_envs`` MinAtar games stepped together by saac's Rust core (the GIL released while they
    run): what ``make_vec_env("saac/MinAtar-<Game>-v0", n_envs, seed=...)`` gives with
    ``DummyVecEnv`` (each env in ``Monitor`` and the registered ``TimeLimit``), at native speed.

    Each step returns observations as one fresh float32 ``(n_envs, C, 10, 10)`` array, rewards
    as float32 and dones as bool; an env whose episode ended is reset at once, its info holding
    ``terminal_observation``, ``TimeLimit.truncated`` and ``episode`` (``r``, ``l``, ``t``, as
    SB3's ``Monitor``), so ``ep_info_buffer``, the logger and ``saac.bench``'s curves work
    unchanged. The infos of envs that go on are empty (``DummyVecEnv`` also puts
    ``TimeLimit.truncated: False`` there; SB3 reads the key only when an episode ends, with
    ``.get(..., False)``), which keeps a 64-env step free of 64 small dicts.

    Seeding as SB3's vec envs: ``seed(s)`` gives env ``i`` the seed ``s + i`` at the next
    ``reset()``, which starts it afresh exactly as ``MinAtarEnv.reset(seed=s + i)``; later
    episodes continue each env's own stream (auto-resets, and ``reset()`` without new seeds).

    :param game: one of ``saac.envs.minatar.GAMES``, or a ``saac/MinAtar-<Game>-v0`` id.
    :param n_envs: number of envs (>= 1).
    :param seed: base seed (env ``i`` gets ``seed + i`` at the first reset); None for fresh entropy.
    :param max_episode_steps: step limit of an episode (the ids' ``TimeLimit``, 10000); None or
        -1 for none.
    :param sticky_action_prob: probability that the previous action repeats (MinAtar: 0.1).
    :param difficulty_ramping: MinAtar's speed-up as an episode goes on.
    :param render_mode: None or ``"rgb_array"`` (``get_images`` / ``render``).

    Other envs' keywords raise a ``TypeError`` naming the equivalent, as ``MinAtarEnv``'s.
    """

    def __init__(
        self,
        game: str,
        n_envs: int = 1,
        seed: int | None = None,
        max_episode_steps: int | None = MAX_EPISODE_STEPS,
        sticky_action_prob: float = 0.1,
        difficulty_ramping: bool = True,
        render_mode: str | None = None,
        **unknown: Any,
    ) -> None:
        _checks.reject_keywords(type(self), unknown, KEYWORD_HINTS)
        self.game = validation.choice("game", game_of(game), tuple(GAMES))
        if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise ValueError(f"invalid n_envs: {n_envs!r}; allowed: an int >= 1")
        if max_episode_steps == -1:
            max_episode_steps = None
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, (int, np.integer)) or max_episode_steps < 1
        ):
            raise ValueError(f"invalid max_episode_steps: {max_episode_steps!r}; allowed: an int >= 1, or None / -1 for no limit")
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.sticky_action_prob = validation.probability("sticky_action_prob", sticky_action_prob)
        self.difficulty_ramping = validation.boolean("difficulty_ramping", difficulty_ramping)
        if render_mode is not None:
            validation.choice("render_mode", render_mode, tuple(MinAtarEnv.metadata["render_modes"]))
        self._render_mode = render_mode
        n = int(n_envs)
        info = GAMES[self.game]
        observation_space = spaces.Box(0.0, 1.0, (info.channels, 10, 10), np.float32)
        action_space = spaces.Discrete(info.n_actions)
        self._minimal_action_set = info.minimal_action_set
        self._action_range = _checks.action_range(action_space, action_meanings(self.game))
        # placeholders until reset(): each env is seeded afresh there
        self._core = _core.MinAtarVecCore(
            self.game, [minatar_seed(None) for _ in range(n)], self.sticky_action_prob, self.difficulty_ramping,
            self.max_episode_steps,
        )  # fmt: skip
        self.observation_space, self.action_space, self.num_envs = observation_space, action_space, n
        self._views = [_EnvView(self, i) for i in range(n)]
        super().__init__(n, observation_space, action_space)
        self._actions = np.zeros(n, dtype=np.int64)
        self._last_obs = self._core.observe()
        self._t_start = time.time()
        if seed is not None:
            self.seed(seed)

    @property
    def render_mode(self) -> str | None:
        return self._render_mode

    @render_mode.setter
    def render_mode(self, value: str | None) -> None:
        self._render_mode = value

    def reset(self) -> VecEnvObs:
        seeds = [None if s is None else minatar_seed(s) for s in self._seeds]
        self._last_obs = self._core.reset(seeds)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return self._last_obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        if isinstance(actions, np.ndarray) and actions.dtype == np.int64 and actions.shape == (self.num_envs,):
            # SB3's own actions, the hot path: the core checks their range before it steps anything,
            # and step_wait puts its error in MinAtarEnv's words
            self._actions = actions
            return
        a = np.asarray(actions)
        if a.shape not in ((self.num_envs,), (self.num_envs, 1)):
            raise ValueError(f"invalid actions: shape {a.shape}; allowed: ({self.num_envs},), one action per env")
        a = a.reshape(self.num_envs)
        if not np.issubdtype(a.dtype, np.integer):
            whole = np.isfinite(a) & (np.mod(a, 1) == 0) if np.issubdtype(a.dtype, np.number) else np.zeros(a.shape, bool)
            if not whole.all():
                i = int(np.flatnonzero(~whole)[0])
                raise ValueError(f"actions[{i}] must be {self._action_range}, got {a[i].item()!r}")
        a = np.ascontiguousarray(a, dtype=np.int64)
        message = self._range_error(a)
        if message is not None:
            raise ValueError(message)
        self._actions = a

    def _range_error(self, actions: np.ndarray) -> str | None:
        """MinAtarEnv's action error for the first action outside the action space, or None."""
        bad = np.flatnonzero((actions < 0) | (actions >= self.action_space.n))  # type: ignore[attr-defined]
        return None if len(bad) == 0 else f"actions[{bad[0]}] must be {self._action_range}, got {int(actions[bad[0]])}"

    def step_wait(self) -> VecEnvStepReturn:
        try:
            obs, rewards, terminated, truncated, ended, final_obs, returns, lengths = self._core.step(self._actions)
        except ValueError:
            message = self._range_error(self._actions)  # the core stepped nothing
            if message is None:
                raise
            raise ValueError(message) from None
        self._last_obs = obs
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if len(ended):
            t = round(time.time() - self._t_start, 6)
            cut = truncated[ended].tolist()
            for j, (i, r, length) in enumerate(zip(ended.tolist(), returns.tolist(), lengths.tolist())):
                infos[i] = {
                    "TimeLimit.truncated": cut[j],
                    "terminal_observation": final_obs[j],
                    "episode": {"r": r, "l": length, "t": t},
                }
        return obs, rewards, terminated | truncated, infos

    def save_env_state(self) -> dict[str, Any]:
        """Everything the envs' future depends on: every game's episode so far (its generator
        before the episode's reset, the sticky action then and the actions since: the game state,
        the generator now, the sticky action, the return and length follow by replaying it) and
        the seeds pending for the next ``reset()``. :meth:`restore_env_state` takes it back; a
        resumed run saves it with its training state (``saac.resume``)."""
        return {"core": self._core.get_state(), "seeds": list(self._seeds), "options": copy.deepcopy(self._options)}

    def restore_env_state(self, state: dict[str, Any]) -> np.ndarray:
        """Restores what :meth:`save_env_state` returned (of a vec env of the same game, size
        and settings: ValueError otherwise, and nothing changes); every env then continues exactly
        as the saved one would have. Returns the current observations."""
        if not isinstance(state, dict) or not {"core", "seeds"} <= state.keys():
            raise ValueError(f"invalid state: {type(state).__name__}; allowed: a dict from MinAtarVecEnv.save_env_state()")
        if len(state["seeds"]) != self.num_envs:
            raise ValueError(f"invalid state: seeds for {len(state['seeds'])} envs; this vec env has {self.num_envs}")
        self._core.set_state(state["core"])
        self._seeds = list(state["seeds"])
        self._options = copy.deepcopy(state.get("options", [{} for _ in range(self.num_envs)]))
        self._last_obs = self._core.observe()
        return self._last_obs.copy()

    def close(self) -> None:
        pass

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [v.render() for v in self._views]

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return [int(i) for i in indices]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if not hasattr(self, "_views"):  # VecEnv.__init__ asks for render_mode before the views exist
            return [getattr(self, attr_name) for _ in self._indices(indices)]
        return [getattr(self._views[i], attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"MinAtarVecEnv's envs have no settable attributes (tried {attr_name!r}); make a new MinAtarVecEnv")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        return [getattr(self._views[i], method_name)(*method_args, **method_kwargs) for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        # each env behaves as Monitor(TimeLimit(MinAtarEnv)): say so for those two wrappers
        from gymnasium.wrappers import TimeLimit
        from stable_baselines3.common.monitor import Monitor

        wrapped = wrapper_class in (Monitor,) or (wrapper_class is TimeLimit and self.max_episode_steps is not None)
        return [wrapped for _ in self._indices(indices)]


def native_minatar(venv: VecEnv) -> VecEnv:
    """``venv``'s MinAtar envs (say rl-zoo3's ``DummyVecEnv`` of a ``saac/MinAtar-<Game>-v0`` id)
    as one :class:`MinAtarVecEnv` with the same game, settings, step limit, render mode and the
    seeds ``venv`` holds for its next reset; ``venv`` is closed. A vec env of anything else comes
    back unchanged. rl-zoo3's ``vec_env_wrapper`` hyperparameter takes it (saac's shipped files
    set it for the MinAtar ids)."""
    if isinstance(venv, MinAtarVecEnv):
        return venv
    try:
        units = venv.get_attr("unwrapped")
    except AttributeError:
        return venv
    if not units or not all(isinstance(u, MinAtarEnv) and u.backend == "native" for u in units):
        return venv
    first: MinAtarEnv = units[0]
    if any(
        (u.game, u.sticky_action_prob, u.difficulty_ramping) != (first.game, first.sticky_action_prob, first.difficulty_ramping)
        for u in units
    ):
        return venv
    try:
        limit = venv.get_attr("_max_episode_steps")[0]
    except AttributeError:
        limit = None
    native = MinAtarVecEnv(
        first.game, venv.num_envs, max_episode_steps=limit, sticky_action_prob=first.sticky_action_prob,
        difficulty_ramping=first.difficulty_ramping, render_mode=first.render_mode,
    )  # fmt: skip
    native._seeds = list(venv._seeds)
    venv.close()
    return native


def game_of(game_or_id: str) -> str:
    """``"Breakout"`` from ``"Breakout"``, ``"saac/MinAtar-Breakout-v0"`` or ``"saac:saac/MinAtar-Breakout-v0"``."""
    if not isinstance(game_or_id, str):
        raise ValueError(f"invalid game: {game_or_id!r}; allowed: one of {', '.join(GAMES)} or a saac/MinAtar-<Game>-v0 id")
    name = game_or_id.rpartition(":")[2]
    if name.startswith("saac/MinAtar-") and name.endswith("-v0"):
        return name[len("saac/MinAtar-") : -len("-v0")]
    return game_or_id


def is_minatar_id(env_id: str) -> bool:
    """Whether ``env_id`` is one of saac's ``saac/MinAtar-<Game>-v0`` ids (with or without a ``pkg:`` prefix)."""
    name = env_id.rpartition(":")[2] if isinstance(env_id, str) else ""
    return name.startswith("saac/MinAtar-") and name.endswith("-v0") and game_of(name) in GAMES


__all__ = ["MinAtarVecEnv", "game_of", "is_minatar_id", "native_minatar"]
