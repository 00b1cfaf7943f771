"""CarRacing with discretised actions and the paper's pixel pipeline (section 5.1)."""

from __future__ import annotations

from typing import Any, cast

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.envs.box2d.car_racing import CarRacing

from saac import validation
from saac.envs.wrappers import CropResize, DiscretizeActions

INDICATOR_ROWS = 12
"""CarRacing's bottom rows hold the speed/steer indicator bar."""


def make_car_racing(
    actions: np.ndarray | None = None,
    cut_bar: bool = True,
    size: int | tuple[int, int] = 80,
    color: str = "rgb",
    normalize: str = "running",
    mean: tuple[float, ...] | None = None,
    std: tuple[float, ...] | None = None,
    **car_racing_kwargs: Any,
) -> gym.Env:
    """``CarRacing-v3`` with a discrete action table (default ``saac.CAR_RACING_ACTIONS``) and
    observations cropped (``cut_bar`` removes the 12-row indicator bar), area-resized to ``size``
    and normalised (``"running"`` by default, or ``"fixed"``/``"none"``), float32 channel-first.
    Other keyword arguments (``lap_complete_percent``, ``domain_randomize``, ``render_mode``)
    go to ``CarRacing``.
    """
    if car_racing_kwargs.get("continuous", True) is not True:
        raise ValueError("continuous must stay True: saac discretises the continuous CarRacing through its action table")
    validation.boolean("cut_bar", cut_bar)
    car_racing_kwargs["continuous"] = True
    env: gym.Env = CarRacing(**car_racing_kwargs)
    env = DiscretizeActions(env, actions)
    h = cast(spaces.Box, env.observation_space).shape[0]
    crop = (0, h - INDICATOR_ROWS) if cut_bar else (0, h)
    return CropResize(env, crop=crop, size=size, color=color, normalize=normalize, mean=mean, std=std)
