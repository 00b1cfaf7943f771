"""The paper's input pipeline (section 5.1) as wrappers for a user's own Gymnasium env.

``StochasticFrameSkip`` repeats each action for a random number of frames; ``CropResize`` crops,
area-averages and normalises image observations in the native kernel; ``ObservationNormalizer``
is the normaliser alone; ``DiscretizeActions`` turns a Box action space into a table of discrete
actions (the paper's CarRacing setting).
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from saac import _core, validation
from saac.envs import _checks


class StochasticFrameSkip(gym.Wrapper):
    """Stochastic frame skipping (paper section 5.1): each step repeats the action for
    ``k ~ U{low..high}`` frames (default 2..4), summing rewards and stopping at episode end.

    The skip RNG is reseeded from ``reset(seed=...)`` through the same seed split as ale-py
    (``SeedSequence(seed).generate_state(2)``; the second word seeds the inner env).
    ``info["skip"]`` holds the frames actually repeated. With ``max_pool`` the returned
    observation is the element-wise max of the last two frames.
    """

    def __init__(self, env: gym.Env, frame_skip: int | tuple[int, int] = (2, 4), max_pool: bool = False) -> None:
        super().__init__(env)
        low, high = _checks.frame_skip_bounds(frame_skip)
        self._sampler = _core.SkipSampler(low, high, _checks.seed_split(None)[0])
        self.max_pool = validation.boolean("max_pool", max_pool)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        inner_seed = None
        if seed is not None:
            skip_seed, inner_seed = _checks.seed_split(seed)
            self._sampler.reseed(skip_seed)
        return self.env.reset(seed=inner_seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        k = self._sampler.sample()
        total = 0.0
        prev: Any = None  # the inner env's observations, of whatever type it has
        obs: Any = None
        terminated = truncated = False
        info: dict[str, Any] = {}
        frames = 0
        for _ in range(k):
            prev = obs
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += float(reward)
            frames += 1
            if terminated or truncated:
                break
        if self.max_pool and prev is not None:
            obs = np.maximum(prev, obs)
        info = dict(info, skip=frames, skip_drawn=k)
        return obs, total, terminated, truncated, info


class _NativeObservation(gym.ObservationWrapper):
    """An observation wrapper over a native processor (``_native``) whose running statistics a
    seeded reset clears, so one seed reproduces the whole stream."""

    _native: Any
    _input_dtype: type = np.float32

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            self._native.reset_stats()
        return super().reset(seed=seed, options=options)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return self._native(np.asarray(observation, dtype=self._input_dtype))


class CropResize(_NativeObservation):
    """Crop to the play region, area-average to ``size`` (``cv2.INTER_AREA``), scale to [0, 1]
    and normalise (paper section 5.1), in one native pass with the GIL released.

    Takes ``(H, W, 3)`` uint8 observations; returns float32 ``(C, h, w)`` (C = 3 for
    ``color="rgb"``, 1 for ``"gray"``). ``normalize``: ``"none"`` (x / 255), ``"fixed"``
    (``(x - mean) / std`` per channel, ``mean``/``std`` given) or ``"running"`` (EMA of the
    frame mean and std, weight ``alpha``, bias-corrected: ``(x - m) / (s + 1e-8)``).
    """

    _input_dtype = np.uint8

    def __init__(
        self,
        env: gym.Env,
        crop: tuple[int, ...] | None = None,
        size: int | tuple[int, int] = 80,
        color: str = "rgb",
        normalize: str = "none",
        mean: tuple[float, ...] | None = None,
        std: tuple[float, ...] | None = None,
        alpha: float = 0.9999,
    ) -> None:
        super().__init__(env)
        h, w = _checks.rgb_image_shape(env.observation_space)
        window = _checks.crop_window((0, h) if crop is None else crop, (h, w))
        self.size = _checks.size_pair(size)
        _checks.check_size_fits(self.size, window)
        self.color = _checks.color_mode(color)
        self.normalize = _checks.normalize_mode(normalize)
        channels = _checks.channels(self.color)
        m = s = None
        if self.normalize == "fixed":
            if mean is None or std is None:
                raise ValueError("mean and std must be given with normalize='fixed' (allowed: one value per channel)")
            m, s = list(mean), list(std)
            if self.color == "gray" and len(m) == 3:
                m, s = _checks.gray_stats(m, s)
        self.crop = window
        self._native = _core.FramePreprocessor((h, w), window, self.size, self.color, self.normalize, m, s, float(alpha))
        low, high = _checks.unit_bounds(self.normalize, m, s, channels, self.size)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)


class ObservationNormalizer(_NativeObservation):
    """The paper code's observation normaliser alone (section 5.1), for channel-first float
    observations already in [0, 1]: ``fixed`` per-channel ``(x - mean) / std``, or ``running``
    EMA statistics (weight ``alpha``, bias-corrected by ``1 - alpha^n``): ``(x - m) / (s + 1e-8)``.
    """

    def __init__(
        self,
        env: gym.Env,
        normalize: str = "running",
        *,
        alpha: float = 0.9999,
        mean: tuple[float, ...] | None = None,
        std: tuple[float, ...] | None = None,
    ) -> None:
        super().__init__(env)
        space = _checks.channel_first_float(env.observation_space)
        self.normalize = _checks.normalize_mode(normalize)
        channels = int(space.shape[0])
        if self.normalize == "fixed" and (mean is None or std is None):
            raise ValueError("mean and std must be given with normalize='fixed' (allowed: one value per channel)")
        self._native = _core.Normalizer(
            self.normalize, channels, None if mean is None else list(mean), None if std is None else list(std), float(alpha)
        )
        if len(space.shape) == 3:
            low, high = _checks.unit_bounds(self.normalize, mean, std, channels, space.shape[1:])
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        else:
            self.observation_space = spaces.Box(-np.inf, np.inf, space.shape, np.float32)


class DiscretizeActions(gym.ActionWrapper):
    """A discrete action space over a table of continuous actions (paper section 5.1: CarRacing
    with discretised actions). ``table`` is ``(N, action_dim)``; every row must lie inside the
    wrapped Box space. Default: the CarRacing table (``saac.CAR_RACING_ACTIONS``), for 3-d
    [steer, gas, brake] spaces.
    """

    def __init__(self, env: gym.Env, table: np.ndarray | None = None) -> None:
        super().__init__(env)
        space = env.action_space
        if not (isinstance(space, spaces.Box) and len(space.shape) == 1):
            raise ValueError(f"env.action_space must be a 1-d Box, got {space}")
        low, high = space.low.astype(np.float32), space.high.astype(np.float32)
        if table is None:
            if space.shape != (3,):
                raise ValueError(f"table must be given for a {space.shape} action space (the default is CarRacing's 3-d table)")
            self._table = _core.ActionTable.car_racing()
        else:
            values = np.asarray(table, dtype=np.float32)
            if values.ndim != 2 or values.shape[1] != space.shape[0] or values.shape[0] < 1:
                raise ValueError(f"table must have shape (N >= 1, {space.shape[0]}), got {values.shape}")
            self._table = _core.ActionTable(np.ascontiguousarray(values), low.tolist(), high.tolist())
        lo, hi = _core.ActionTable.car_racing_bounds()
        if table is None and not (np.all(low <= np.asarray(lo)) and np.all(high >= np.asarray(hi))):
            raise ValueError(f"the default CarRacing table needs bounds covering {lo}..{hi}, got {space}")
        self.table: np.ndarray = self._table.values
        self._discrete = spaces.Discrete(len(self._table))
        self.action_space = self._discrete

    def action(self, action: Any) -> np.ndarray:
        return self._table[_checks.discrete_action(action, self._discrete)]
