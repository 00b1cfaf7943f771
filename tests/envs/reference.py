"""A plain cv2/numpy reference of the paper's input pipeline, for the tests only."""

from __future__ import annotations

import cv2
import numpy as np


def reference_frame(
    rgb: np.ndarray,
    rows: tuple[int, int],
    size: int | tuple[int, int] = 80,
    color: str = "rgb",
    mean=None,
    std=None,
    cols: tuple[int, int] | None = None,
) -> np.ndarray:
    """Crop rows (and columns), gray via cv2, INTER_AREA resize to ``size`` (side, or (height, width)),
    /255, optional (x - mean) / std, CHW."""
    height, width = (size, size) if isinstance(size, int) else size
    crop = rgb[rows[0] : rows[1], slice(*cols) if cols else slice(None)]
    if color == "gray":
        crop = cv2.cvtColor(np.ascontiguousarray(crop), cv2.COLOR_RGB2GRAY)[..., None]
    small = cv2.resize(np.ascontiguousarray(crop), (width, height), interpolation=cv2.INTER_AREA)  # cv2 takes (w, h)
    if small.ndim == 2:
        small = small[..., None]
    x = small.astype(np.float64) / 255.0
    if mean is not None:
        x = (x - np.asarray(mean)) / np.asarray(std)
    return x.transpose(2, 0, 1)


class RunningReference:
    """The paper code's running normaliser (EMA of frame mean and std, bias-corrected)."""

    def __init__(self, alpha: float = 0.9999) -> None:
        self.alpha, self.mean, self.std, self.n = alpha, 0.0, 0.0, 0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.n += 1
        self.mean = self.mean * self.alpha + x.mean() * (1 - self.alpha)
        self.std = self.std * self.alpha + x.std() * (1 - self.alpha)
        corr = 1 - self.alpha**self.n
        return (x - self.mean / corr) / (self.std / corr + 1e-8)
