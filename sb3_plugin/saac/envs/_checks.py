"""Checks of the environments' own settings (frame skip, crop, size, colour, actions) and their
seed split, on the package-wide checks of ``saac.validation``: each error names the parameter
and the values it allows."""

from __future__ import annotations

import inspect
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from saac import validation

COLORS = ("rgb", "gray")
NORMALIZE_MODES = ("fixed", "running", "none")


def frame_skip_bounds(frame_skip: Any) -> tuple[int, int]:
    """``int k`` -> ``(k, k)``; ``(low, high)`` inclusive, ``1 <= low <= high``."""
    allowed = "an int >= 1 or a (low, high) pair of ints with 1 <= low <= high"
    if isinstance(frame_skip, numbers.Integral) and not isinstance(frame_skip, bool):
        low = high = int(frame_skip)
    elif (
        isinstance(frame_skip, (tuple, list))
        and len(frame_skip) == 2
        and all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in frame_skip)
    ):
        low, high = int(frame_skip[0]), int(frame_skip[1])
    else:
        raise ValueError(f"frame_skip must be {allowed}, got {frame_skip!r}")
    if low < 1 or low > high:
        raise ValueError(f"frame_skip must be {allowed}, got {frame_skip!r}")
    return low, high


def size_pair(size: Any) -> tuple[int, int]:
    """``int s`` -> ``(s, s)``; or a ``(height, width)`` pair of positive ints."""
    if isinstance(size, numbers.Integral) and not isinstance(size, bool):
        size = (int(size), int(size))
    if (
        not isinstance(size, (tuple, list))
        or len(size) != 2
        or not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) and int(v) >= 1 for v in size)
    ):
        raise ValueError(f"size must be a positive int or a (height, width) pair of positive ints, got {size!r}")
    return int(size[0]), int(size[1])


def crop_window(crop: Any, shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """``(top, bottom)`` rows or ``(top, bottom, left, right)``, half-open, inside ``shape``."""
    h, w = shape
    allowed = f"(top, bottom) or (top, bottom, left, right) with 0 <= top < bottom <= {h} and 0 <= left < right <= {w}"
    if (
        not isinstance(crop, (tuple, list))
        or len(crop) not in (2, 4)
        or not all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in crop)
    ):
        raise ValueError(f"crop must be {allowed}, got {crop!r}")
    top, bottom = int(crop[0]), int(crop[1])
    left, right = (int(crop[2]), int(crop[3])) if len(crop) == 4 else (0, w)
    if not (0 <= top < bottom <= h and 0 <= left < right <= w):
        raise ValueError(f"crop must be {allowed}, got {tuple(crop)!r}")
    return top, bottom, left, right


def check_size_fits(size: tuple[int, int], window: tuple[int, int, int, int]) -> None:
    top, bottom, left, right = window
    if size[0] > bottom - top or size[1] > right - left:
        raise ValueError(
            f"size must be at most the crop's {bottom - top}x{right - left} (area resize only shrinks), got {size!r}"
        )


def color_mode(color: Any) -> str:
    return validation.choice("color", color, COLORS)


def normalize_mode(normalize: Any) -> str:
    return validation.choice("normalize", normalize, NORMALIZE_MODES)


def channels(color: str) -> int:
    """Channels of a frame in ``color`` mode: 3 for ``"rgb"``, 1 for ``"gray"``."""
    return {"rgb": 3, "gray": 1}[color_mode(color)]


def seed_split(seed: int | None) -> tuple[int, int]:
    """One seed -> (frame-skip seed, seed of the emulator or wrapped env), the split ale-py's
    ``AtariEnv`` does (``SeedSequence(seed).generate_state(2)``); None draws fresh entropy."""
    skip_seed, inner_seed = np.random.SeedSequence(seed).generate_state(n_words=2)
    return int(skip_seed), int(inner_seed)


def rgb_image_shape(space: gym.Space) -> tuple[int, int]:
    """``(H, W)`` of a Box of ``(H, W, 3)`` uint8 images."""
    if not (isinstance(space, gym.spaces.Box) and space.dtype == np.uint8 and len(space.shape) == 3 and space.shape[2] == 3):
        raise ValueError(f"env.observation_space must be a Box of (H, W, 3) uint8 images, got {space}")
    return int(space.shape[0]), int(space.shape[1])


def channel_first_float(space: gym.Space) -> gym.spaces.Box:
    """A channel-first float32 Box."""
    if not (isinstance(space, gym.spaces.Box) and space.dtype == np.float32 and len(space.shape) >= 1):
        raise ValueError(f"env.observation_space must be a channel-first float32 Box, got {space}")
    return space


def action_range(space: gym.spaces.Discrete, names: Sequence[str] | None = None) -> str:
    """What a ``space`` action may be, in the words of every action error: ``"an integer in
    [0, 2] (3 actions: NOOP, LEFT, RIGHT)"`` (inclusive bounds; the names when given)."""
    start, n = int(space.start), int(space.n)
    listed = f": {', '.join(names)}" if names is not None and len(names) == n else ""
    return f"an integer in [{start}, {start + n - 1}] ({n} action{'s' if n != 1 else ''}{listed})"


def discrete_action(action: Any, space: gym.spaces.Discrete, names: Sequence[str] | None = None, param: str = "action") -> int:
    """An integer action inside ``space``; ``TypeError`` for non-integers, ``ValueError`` outside,
    both saying ``"<param> must be <action_range(space, names)>, got ..."``."""
    if isinstance(action, np.ndarray) and action.shape in ((), (1,)) and np.issubdtype(action.dtype, np.integer):
        action = action.reshape(()).item()
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (numbers.Integral, np.integer)):
        raise TypeError(f"{param} must be {action_range(space, names)}, got {action!r} of type {type(action).__name__}")
    a = int(action)
    start = int(space.start)
    if not start <= a < start + int(space.n):
        raise ValueError(f"{param} must be {action_range(space, names)}, got {a}")
    return a


def unit_bounds(normalize: str, mean: Any, std: Any, channels: int, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Observation bounds for frames scaled to [0, 1] then normalised, slightly widened for float error."""
    full = (channels, *shape)
    if normalize == "none":
        low, high = np.zeros(full, np.float32), np.ones(full, np.float32)
    elif normalize == "fixed":
        m = np.asarray(mean, np.float64).reshape(channels, 1, 1)
        s = np.asarray(std, np.float64).reshape(channels, 1, 1)
        low = np.broadcast_to((0.0 - m) / s, full).astype(np.float32)
        high = np.broadcast_to((1.0 - m) / s, full).astype(np.float32)
    else:
        return np.full(full, -np.inf, np.float32), np.full(full, np.inf, np.float32)
    pad = 1e-4 * (1.0 + np.maximum(np.abs(low), np.abs(high)))
    return (low - pad).astype(np.float32), (high + pad).astype(np.float32)


def gray_stats(mean: Any, std: Any) -> tuple[list[float], list[float]]:
    """RGB channel statistics -> one gray channel, through OpenCV's luma weights (an approximation
    for the std)."""
    from saac.envs.games import LUMA

    return [float(np.dot(LUMA, mean))], [float(np.dot(LUMA, std))]


def reject_keywords(owner: Callable[..., Any], given: Mapping[str, Any], hints: Mapping[str, str]) -> None:
    """A ``TypeError`` for keywords ``owner`` does not take, as Python's own but with a hint where
    the name is another library's spelling (``hints``: name -> what to use instead) and with the
    keywords ``owner`` does take; nothing when ``given`` is empty."""
    if not given:
        return
    name = getattr(owner, "__name__", type(owner).__name__)
    params = inspect.signature(owner).parameters.values()
    accepted = ", ".join(p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))
    notes = [f"{k!r} ({hints[k]})" if k in hints else repr(k) for k in given]
    what = f"an unexpected keyword argument {notes[0]}" if len(notes) == 1 else f"unexpected keyword arguments {', '.join(notes)}"
    raise TypeError(f"{name} got {what}. {name} takes: {accepted}.")
