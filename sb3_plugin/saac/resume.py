"""What a continued run needs beyond ``model.save``: the *training state*.

``model.save`` keeps the weights, the optimizers, the counters and the action noise (SB3 pickles
it with the model: OU's last value included; parameter noise's sigma and perturbed copy are
buffers and modules of the policy), but not the replay buffer, the random generators, the
recurrent state or the envs' episodes, so a run continued from it trains on an almost empty
buffer with other random numbers. :class:`ResumableMixin` (in the bases of ``saac.DDPG``,
``saac.TD3``, ``saac.ACER``, ``saac.DQN`` and ``saac.QRDQN``) and :class:`RolloutResumableMixin`
(``saac.RecurrentA2C``, ``saac.A2C``, ``saac.PPO``) save and restore the rest with
:meth:`~ResumableMixin.save_training_state` / :meth:`~ResumableMixin.load_training_state`:

- the replay buffer (SB3's ``save_replay_buffer`` for the DDPG and DQN families; ACER's trajectory buffer
  with the behaviour probabilities, SACER's activation noise and the LSTM states at the segments'
  starts) and what an algorithm keeps beside it (ACER: the LSTM state the next step starts from
  and the generator of the replay draws; RecurrentA2C: the LSTM state the next rollout starts
  from); an on-policy algorithm has no buffer to keep (its rollout buffer is refilled from each
  rollout's start);
- python's, numpy's (SB3's replay sampling and action noise draw from it) and torch's generators
  (CPU and CUDA: the activation noise and the perturbations), and the action space's (the random
  actions before ``learning_starts``); SB3's episode statistics (``ep_info_buffer``);
- the last observations and episode starts, and the envs:

  - a VecEnv that saves its envs exactly (:class:`ExactStateVecEnv`: ``saac.MinAtarVecEnv``,
    whose native games save every env's episode, its generator and sticky action), under
    ``VecMonitor`` / ``VecTransposeImage`` at most, is saved whole: every env goes on exactly,
    mid-episode or not;
  - otherwise, where the training envs are wrapped in :class:`ResumableEnv`, an env whose episode
    had just begun is reset again from the generator it was reset with, which redraws the same
    episode; one in the middle of an episode (whose simulator state cannot be saved in general)
    starts a new episode from its generator's current state (the action noise is reset and a
    perturbed actor re-drawn for it, as at an episode end).

A model loaded from a checkpoint and given the training state saved with it trains on exactly as
the uninterrupted model would have on MinAtar, and elsewhere when every env was at an episode
start (fixed-length episodes that end with the iterations, e.g. Pendulum's 200 steps), bit for
bit; otherwise the episodes in flight restart. Generators an env keeps outside Gymnasium's
``np_random`` (ALE's emulator, ``StochasticFrameSkip``'s native sampler) are not saved: such an
env's episodes after the resume differ. An on-policy training state must be saved between
rollouts (the protocol saves it at a rollout's start): the rollout in progress is not kept.
"""

from __future__ import annotations

import copy
import functools
import pickle
import random
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.noise import VectorizedActionNoise
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor, VecTransposeImage

TRAINING_STATE_FORMAT = 1
"""The format of a training-state file (a pickle stream: a header dict, then the replay buffer)."""


def rng_state() -> dict[str, Any]:
    """Python's, numpy's and torch's global generators (CUDA's too once CUDA is in use)."""
    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_initialized() else None,
    }


def set_rng_state(state: dict[str, Any]) -> None:
    """Restores what :func:`rng_state` returned."""
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    if state.get("cuda") is not None and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


class ResumableEnv(gym.Wrapper):
    """Remembers how the current episode was reset (the seed, the options, and a copy of the
    env's ``np_random`` before the reset) and how many steps it has run, so that a resumed run can
    redraw an episode that had just begun (:meth:`episode_state`, :meth:`restore_episode`).
    Steps and resets pass through unchanged."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._steps = 0
        self._reset: dict[str, Any] = {"seed": None, "options": None, "rng": None}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        # the inner env's own generator, read without creating one (np_random would seed it at random)
        self._reset = {"seed": seed, "options": options, "rng": copy.deepcopy(self.env.unwrapped._np_random)}
        self._steps = 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        self._steps += 1
        return self.env.step(action)

    def episode_state(self) -> dict[str, Any]:
        """The steps of the current episode, how it was reset, and the generator's state now."""
        return {"steps": self._steps, "reset": copy.deepcopy(self._reset), "rng": copy.deepcopy(self.env.unwrapped._np_random)}

    def restore_episode(self, state: dict[str, Any]) -> tuple[Any, bool]:
        """Redraws the episode of ``state`` if it had run no step (returns its first observation
        and True); otherwise starts a new episode from the generator's saved state (False)."""
        if state["steps"] == 0:
            reset = state["reset"]
            self.env.unwrapped._np_random = copy.deepcopy(reset["rng"])
            obs, _ = self.reset(seed=reset["seed"], options=reset["options"])
            return obs, True
        self.env.unwrapped._np_random = copy.deepcopy(state["rng"])
        obs, _ = self.reset()
        return obs, False


def vec_env_episodes(env: VecEnv) -> list[dict[str, Any]] | None:
    """Every env's :meth:`ResumableEnv.episode_state`, or None unless all are wrapped in it."""
    if not all(env.env_is_wrapped(ResumableEnv)):
        return None
    return env.env_method("episode_state")


def _observation_transform(env: VecEnv) -> Callable[[Any], Any] | None:
    """What ``env``'s VecEnv wrappers do to a batch of its envs' observations (VecMonitor
    nothing, VecTransposeImage its transpose); None where another wrapper changes them."""
    steps = []
    while isinstance(env, VecEnvWrapper):
        if isinstance(env, VecTransposeImage):
            steps.append(env.transpose_observations)
        elif not isinstance(env, VecMonitor):
            return None
        env = env.venv
    return lambda batch: functools.reduce(lambda b, f: f(b), reversed(steps), batch)


def restore_vec_env_episodes(env: VecEnv, episodes: list[dict[str, Any]], last_obs: Any) -> tuple[Any, np.ndarray] | None:
    """Restores every env's episode (:meth:`ResumableEnv.restore_episode`); returns the
    observations to act on next (``last_obs`` where the episode was redrawn) and a mask of the
    envs that started a new episode instead (also where a redrawn first observation differs
    from ``last_obs``: the env draws from a generator of its own). None (nothing restored) where
    a VecEnv wrapper changes the observations in a way not known here."""
    transform = _observation_transform(env)
    if transform is None or len(episodes) != env.num_envs:
        return None
    restarted = np.zeros(env.num_envs, dtype=bool)
    obs = copy.deepcopy(last_obs)
    for i, state in enumerate(episodes):
        raw, redrawn = env.env_method("restore_episode", state, indices=[i])[0]
        first = transform({k: np.asarray(v)[None] for k, v in raw.items()} if isinstance(raw, dict) else np.asarray(raw)[None])
        if isinstance(obs, dict):
            same = all(np.array_equal(first[k][0], obs[k][i]) for k in obs)
            for k in obs:
                obs[k][i] = first[k][0]
        else:
            same = np.array_equal(first[0], obs[i])
            obs[i] = first[0]
        restarted[i] = not (redrawn and same)
    return obs, restarted


@runtime_checkable
class ExactStateVecEnv(Protocol):
    """A VecEnv that saves and restores its envs exactly, the simulators' state and generators
    included (``saac.MinAtarVecEnv``: the native games)."""

    def save_env_state(self) -> dict[str, Any]: ...

    def restore_env_state(self, state: dict[str, Any]) -> np.ndarray: ...


def _exact_chain(env: VecEnv) -> tuple[list[VecEnvWrapper], ExactStateVecEnv] | None:
    """``env``'s VecEnv wrappers (outermost first) and the innermost VecEnv, when that one saves
    its state exactly and every wrapper is one whose state is known here (VecMonitor's episode
    counters; VecTransposeImage has none); None otherwise."""
    wrappers: list[VecEnvWrapper] = []
    while isinstance(env, VecEnvWrapper):
        if not isinstance(env, (VecMonitor, VecTransposeImage)):
            return None
        wrappers.append(env)
        env = env.venv
    return (wrappers, env) if isinstance(env, ExactStateVecEnv) else None


def vec_env_state(env: VecEnv) -> dict[str, Any] | None:
    """The exact state of ``env`` (:class:`ExactStateVecEnv`, under VecMonitor / VecTransposeImage
    at most, whose episode counters come along), or None where it has none."""
    chain = _exact_chain(env)
    if chain is None:
        return None
    wrappers, inner = chain
    monitors = [
        (m.episode_returns.copy(), m.episode_lengths.copy(), m.episode_count) for m in wrappers if isinstance(m, VecMonitor)
    ]
    return {"env": inner.save_env_state(), "monitors": monitors}


def restore_vec_env_state(env: VecEnv, state: dict[str, Any]) -> bool:
    """Restores what :func:`vec_env_state` returned into ``env`` (the same chain of VecEnvs);
    False (nothing restored) where ``env`` is not such a chain."""
    chain = _exact_chain(env)
    if chain is None:
        return False
    wrappers, inner = chain
    monitors = [m for m in wrappers if isinstance(m, VecMonitor)]
    if len(monitors) != len(state["monitors"]):
        return False
    inner.restore_env_state(state["env"])
    for m, (returns, lengths, count) in zip(monitors, state["monitors"]):
        m.episode_returns, m.episode_lengths, m.episode_count = returns.copy(), lengths.copy(), count
    return True


def _open(path: str | Path | IO[bytes], mode: str) -> tuple[IO[bytes], bool]:
    if isinstance(path, (str, Path)):
        return open(path, mode + "b"), True  # closed by the caller
    return path, False


class ResumableMixin:
    """Saves and restores an off-policy model's training state (the module docstring says what);
    before the SB3 class in an algorithm's bases. An algorithm adds what it keeps beyond SB3's
    attributes through :meth:`_extra_training_state` / :meth:`_set_extra_training_state` and
    its own buffer through :meth:`_dump_replay_buffer` / :meth:`_load_replay_buffer`."""

    num_timesteps: int
    policy: Any  # the algorithm's policy, an nn.Module (each SB3 class narrows the type)
    env: VecEnv | None
    action_space: gym.Space
    replay_buffer: Any
    _last_obs: Any
    _last_original_obs: Any
    _last_episode_starts: Any
    ep_info_buffer: Any
    ep_success_buffer: Any

    def _extra_training_state(self) -> dict[str, Any]:
        return {}

    def _set_extra_training_state(self, state: dict[str, Any]) -> None:
        pass

    def _dump_replay_buffer(self, f: IO[bytes]) -> None:
        self.save_replay_buffer(f)  # type: ignore[attr-defined]  # SB3's off-policy algorithms

    def _load_replay_buffer(self, f: IO[bytes]) -> None:
        self.load_replay_buffer(f)  # type: ignore[attr-defined]

    def _episodes_restarted(self, restarted: np.ndarray) -> None:
        """Envs that started a new episode on resume: their action noise restarts, as at an episode end."""
        noise = getattr(self, "action_noise", None)  # the on-policy loop (ACER's) has none
        if isinstance(noise, VectorizedActionNoise):
            noise.reset(indices=[int(i) for i in np.flatnonzero(restarted)])
        elif noise is not None and restarted.any():
            noise.reset()

    def save_training_state(self, path: str | Path | IO[bytes]) -> None:
        """Writes the training state (the module docstring says what) to ``path`` (a file name
        or a binary file object), to pair with the ``model.save`` made at the same step."""
        env_state = vec_env_state(self.env) if self.env is not None else None
        header = {
            "format": TRAINING_STATE_FORMAT,
            "algorithm": type(self).__name__,
            "num_timesteps": int(self.num_timesteps),
            "rng": rng_state(),
            "action_space_rng": copy.deepcopy(self.action_space._np_random),
            "last_obs": self._last_obs,
            "last_original_obs": self._last_original_obs,
            "last_episode_starts": self._last_episode_starts,
            "env_state": env_state,
            "episodes": vec_env_episodes(self.env) if self.env is not None and env_state is None else None,
            "ep_info_buffer": copy.deepcopy(getattr(self, "ep_info_buffer", None)),
            "ep_success_buffer": copy.deepcopy(getattr(self, "ep_success_buffer", None)),
            # NoisyNet draws its noise when the policy leaves training mode: a resumed rollout must not draw again
            "policy_training": bool(self.policy.training),
            "extra": self._extra_training_state(),
        }
        f, own = _open(path, "w")
        try:
            pickle.dump(header, f, protocol=pickle.HIGHEST_PROTOCOL)
            self._dump_replay_buffer(f)
        finally:
            if own:
                f.close()

    def load_training_state(self, path: str | Path | IO[bytes]) -> np.ndarray:
        """Restores a training state written by :meth:`save_training_state` into this model,
        loaded from the checkpoint of the same step (and its env, when the state has episodes);
        returns the mask of envs whose episode restarted (all, without saved episodes: their
        next ``learn`` resets the env). Raises ValueError for another algorithm or step."""
        f, own = _open(path, "r")
        try:
            header = pickle.load(f)
            if not isinstance(header, dict) or header.get("format") != TRAINING_STATE_FORMAT:
                raise ValueError(f"{path!r} is not a saac training state of format {TRAINING_STATE_FORMAT}")
            if header["algorithm"] != type(self).__name__ or header["num_timesteps"] != self.num_timesteps:
                raise ValueError(
                    f"the training state {path!r} is of {header['algorithm']} at step {header['num_timesteps']}, "
                    f"this model is {type(self).__name__} at step {self.num_timesteps}: load the checkpoint saved with it"
                )
            self._load_replay_buffer(f)
        finally:
            if own:
                f.close()
        self._set_extra_training_state(header["extra"])
        self.policy.train(header["policy_training"])  # nn.Module's flag only: no noise is drawn
        self.action_space._np_random = copy.deepcopy(header["action_space_rng"])
        episodes, env_state, restored = header["episodes"], header.get("env_state"), None
        if self.env is not None and header["last_obs"] is not None:
            if env_state is not None and restore_vec_env_state(self.env, env_state):
                restored = header["last_obs"], np.zeros(self.env.num_envs, dtype=bool)  # every env goes on exactly
            elif episodes is not None:
                restored = restore_vec_env_episodes(self.env, episodes, header["last_obs"])
        for name in ("ep_info_buffer", "ep_success_buffer"):  # the episode statistics SB3 logs
            if header.get(name) is not None:
                setattr(self, name, header[name])
        if restored is None:
            self._last_obs = None  # the next learn() resets the env
            restarted = np.ones(self.env.num_envs if self.env is not None else 1, dtype=bool)
        else:
            self._last_obs, restarted = restored
            self._last_original_obs = header["last_original_obs"]
            if header["last_episode_starts"] is not None:
                self._last_episode_starts = np.asarray(header["last_episode_starts"], dtype=bool) | restarted
        set_rng_state(header["rng"])  # last: restoring the envs draws from their own generators only
        if self._last_obs is not None:
            self._episodes_restarted(restarted)
        return restarted


class RolloutResumableMixin(ResumableMixin):
    """:class:`ResumableMixin` for an on-policy algorithm (``saac.RecurrentA2C``, ``saac.A2C``,
    ``saac.PPO``): no replay buffer to keep. Its rollout buffer is refilled from each rollout's
    start, so a training state saved between rollouts (the protocol saves at a rollout's start)
    resumes the run exactly where the envs save their state (:class:`ExactStateVecEnv`)."""

    def _dump_replay_buffer(self, f: IO[bytes]) -> None:
        pass

    def _load_replay_buffer(self, f: IO[bytes]) -> None:
        pass


__all__ = [
    "ExactStateVecEnv",
    "RolloutResumableMixin",
    "TRAINING_STATE_FORMAT",
    "ResumableEnv",
    "ResumableMixin",
    "restore_vec_env_episodes",
    "restore_vec_env_state",
    "rng_state",
    "set_rng_state",
    "vec_env_episodes",
    "vec_env_state",
]
