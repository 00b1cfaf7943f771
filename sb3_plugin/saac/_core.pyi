"""Type stubs for the native extension ``saac._core`` (Rust, pyo3)."""

from typing import Any

import numpy as np
import numpy.typing as npt
import torch

class SkipSampler:
    """Per-step frame skip k ~ U{low..high} (inclusive), from an explicit seed."""

    def __init__(self, low: int, high: int, seed: int) -> None: ...
    def sample(self) -> int: ...
    def reseed(self, seed: int) -> None: ...
    @property
    def bounds(self) -> tuple[int, int]: ...

class FramePreprocessor:
    """Crop + INTER_AREA resize + normalise of (H, W, 3) uint8 frames into float32 CHW."""

    def __init__(
        self,
        in_shape: tuple[int, int],
        crop: tuple[int, int, int, int],
        size: tuple[int, int],
        color: str = "rgb",
        normalize: str = "none",
        mean: list[float] | None = None,
        std: list[float] | None = None,
        alpha: float = 0.9999,
    ) -> None: ...
    def __call__(self, frame: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]: ...
    def process_indexed(self, indices: npt.NDArray[np.uint8], palette: Palette) -> npt.NDArray[np.float32]: ...
    @property
    def running_stats(self) -> tuple[float, float, int] | None: ...
    def reset_stats(self) -> None: ...

class Palette:
    """Palette index -> RGB, learned from (getScreen, getScreenRGB) pairs of the same frame."""

    def __init__(self) -> None: ...
    def learn(self, indices: npt.NDArray[np.uint8], rgb: npt.NDArray[np.uint8]) -> None: ...
    def __contains__(self, index: int) -> bool: ...

class Normalizer:
    """The paper code's observation normaliser for channel-first float32 in [0, 1]."""

    def __init__(
        self, mode: str, channels: int, mean: list[float] | None = None, std: list[float] | None = None, alpha: float = 0.9999
    ) -> None: ...
    def __call__(self, obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]: ...
    @property
    def running_stats(self) -> tuple[float, float, int] | None: ...
    def reset_stats(self) -> None: ...

class ActionTable:
    """Discrete index -> continuous action rows, checked against bounds."""

    def __init__(self, values: npt.NDArray[np.float32], low: list[float], high: list[float]) -> None: ...
    @staticmethod
    def car_racing() -> ActionTable: ...
    @staticmethod
    def car_racing_names() -> list[str]: ...
    @staticmethod
    def car_racing_bounds() -> tuple[list[float], list[float]]: ...
    def __len__(self) -> int: ...
    def __getitem__(self, index: int) -> npt.NDArray[np.float32]: ...
    @property
    def values(self) -> npt.NDArray[np.float32]: ...

class AtariCore:
    """Stochastic frame skip + fused preprocessing over an ale-py ALEInterface."""

    def __init__(
        self,
        ale: Any,
        actions: list[Any],
        frame_skip: tuple[int, int],
        max_pool: bool,
        screen_shape: tuple[int, int],
        crop: tuple[int, int, int, int],
        size: tuple[int, int],
        color: str,
        normalize: str,
        mean: list[float] | None = None,
        std: list[float] | None = None,
        alpha: float = 0.9999,
        seed: int = 0,
    ) -> None: ...
    def seed(self, seed: int) -> None: ...
    def observe(self) -> npt.NDArray[np.float32]: ...
    def step(self, action: int) -> tuple[npt.NDArray[np.float32], float, bool, int, int]: ...
    @property
    def running_stats(self) -> tuple[float, float, int] | None: ...
    def reset_stats(self) -> None: ...

def gaussian_activation(mu: torch.Tensor, sigma: float, eps: torch.Tensor | None = None) -> torch.Tensor:
    """z = mu + sigma * eps computed by libtorch through tch; autograd flows into mu."""
